#!/usr/bin/env bash
# The HTML report in a real browser (issue 7, item 2). Builds a report from fixture data
# (`softshadow-dev report-fixture`), opens it in Debian's headless Chromium through the DevTools
# protocol (report_browser.js: no console errors, no request off the page, every image decoded,
# every section there), checks that the screenshot shows pictures (png_stats.py) and that every
# link of the file list resolves. When the binary has the `run` command, does the same for the
# report of a real `softshadow run`.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
REPO="${REPO:-$(cd "$here/../.." && pwd)}"
PY="${PY:-python3}"
cd "$REPO"
source "$here/lib.bash"

scratch

# Every href of the page's file list must name a file beside the report.
check_links() {
  "$PY" - "$1" <<'EOF'
import re, sys, urllib.parse, pathlib
page = pathlib.Path(sys.argv[1])
text = page.read_text(encoding="utf-8")
listing = text[text.index('<ul class="files">'):] if '<ul class="files">' in text else ""
hrefs = re.findall(r'href="([^"]*)"', listing)
missing = [h for h in hrefs if not (page.parent / urllib.parse.unquote(h)).is_file()]
print(f"links: {len(hrefs)} files listed, {len(missing)} missing")
for h in missing:
    print(f"  missing: {h}")
sys.exit(1 if missing or not hrefs else 0)
EOF
}

check_page() { # REPORT.html SHOT.png MIN_PICTURE
  node "$here/report_browser.js" "$1" "$2" 1200 1600
  "$PY" "$here/png_stats.py" "$2" --min-picture "$3"
  check_links "$1"
}

echo "report: fixture"
tool=$(dev_tool)
"$tool" report-fixture "$work/fixture" 2000
check_page "$work/fixture/report.html" "$work/fixture.png" 0.10
# The checks must be able to fail: the same page with every image broken is refused by both
# the browser check and the blank-screenshot check.
sed 's|base64,[A-Za-z0-9+/=]*|base64,AAAA|g' "$work/fixture/report.html" > "$work/fixture/broken.html"
if node "$here/report_browser.js" "$work/fixture/broken.html" "$work/broken.png" 1200 1600 >/dev/null 2>&1; then
  echo "report: the browser check passed a page whose images are broken"; exit 1
fi
if "$PY" "$here/png_stats.py" "$work/broken.png" --min-picture 0.10 >/dev/null; then
  echo "report: the blank check passed a screenshot whose images are broken"; exit 1
fi
echo "report: a page with broken images is refused, as it should be"
# Keep the screenshot where a person can look at it after the run.
mkdir -p "$REPO/target/checks"
cp "$work/fixture.png" "$REPO/target/checks/report-fixture.png"

if [ -n "${SOFTSHADOW:-}" ] && "$SOFTSHADOW" run --help >/dev/null 2>&1; then
  echo "report: softshadow run --preset small"
  timeout 180 "$SOFTSHADOW" run fixtures/horse.png --preset small -o "$work/run" >/dev/null
  # A real run's pictures may be brighter than the fixture's: ask for less dark area.
  check_page "$work/run/report.html" "$work/run.png" 0.05
  cp "$work/run.png" "$REPO/target/checks/report-run.png"
  # A scene with light groups: the page shows every lighting (target, shadow, LED pattern).
  echo "report: softshadow run --preset lego-lamp-halves (two lightings)"
  timeout 300 "$SOFTSHADOW" run --preset lego-lamp-halves --target fixtures/horse.png \
    --target fixtures/astronaut.png --time-limit 20 -o "$work/groups" >/dev/null
  check_page "$work/groups/report.html" "$work/groups.png" 0.05
  for l in 0 1; do
    grep -q "predicted physical shadow under lighting $l" "$work/groups/report.html" ||
      { echo "report: lighting $l's shadow is not on the page"; exit 1; }
  done
  cp "$work/groups.png" "$REPO/target/checks/report-groups.png"
else
  skip "report: no 'softshadow run' command in this binary yet; checked the fixture only"
fi
echo "report: ok"
