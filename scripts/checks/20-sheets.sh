#!/usr/bin/env bash
# Transparency sheets: rasterise sheets.pdf with pdftoppm and check, page by page, that every
# cell of every layer is black exactly where its layer PNG says blocker (to within a pixel), that
# the 100 mm scale bars and the 10 mm square measure true to ±0.2 mm, and that the registration
# marks are the same wherever two layers' sheets put them at the same place. Cases: one page per
# layer without the film frame (A4, 200 dpi), framed and mirrored on Letter (150 dpi), a tiled
# layer set (the `small` preset, 150 dpi), the SVG pages through headless chromium (192 dpi) when
# it is installed (required when CI is set), and `softshadow export` when that command exists.
# Then the proof: the lego-lamp-film and paper-fig10-film sheets rasterised at 600 dpi, each layer
# rebuilt from its pages (ink inside the cut outline passes the film's blocker transmittance,
# open air beyond the cut), rendered through the engine and compared with the design's shadow:
# at least 35 dB framed; the same sheets without the frame, cut at the crop marks, for the
# figure before the frame.
set -euo pipefail
source "$(dirname "$0")/lib.bash"
command -v pdftoppm >/dev/null || { echo "20-sheets: pdftoppm missing (run scripts/setup)"; exit 1; }
tool=$(dev_tool)
scratch

proof() { # DESIGN SHEETS_DIR DPI [--min-db X]
  local r="$work/p-$(basename "$2")"
  mkdir -p "$r"
  pdftoppm -r "$3" -gray "$2/sheets.pdf" "$r/page"
  echo "-- proof $(basename "$2") (pdftoppm, $3 dpi)"
  "$tool" proof "$1" "$2" "$r" "$3" "${@:4}" | tail -n 1
  rm -rf "$r"
}

check_pdf() { # DESIGN SHEETS_DIR DPI
  local r="$work/r-$(basename "$2")"
  mkdir -p "$r"
  pdftoppm -r "$3" -gray "$2/sheets.pdf" "$r/page"
  echo "-- $(basename "$2") (pdftoppm, $3 dpi)"
  "$tool" check "$1" "$2" "$r" "$3" | tail -n 1
}

"$tool" design "$work/one" --one-page --seed 7
"$tool" design "$work/small" --preset small --seed 8

"$tool" sheets "$work/one" "$work/one-a4" --no-frame
check_pdf "$work/one" "$work/one-a4" 200
"$tool" sheets "$work/one" "$work/one-letter-mirror" --page letter --mirror
check_pdf "$work/one" "$work/one-letter-mirror" 150
"$tool" sheets "$work/small" "$work/small-a4"
check_pdf "$work/small" "$work/small-a4" 150

# Same inputs, same bytes.
"$tool" sheets "$work/small" "$work/small-again" 2>/dev/null
cmp "$work/small-a4/sheets.pdf" "$work/small-again/sheets.pdf"
diff -r "$work/small-a4" "$work/small-again" >/dev/null
echo "-- deterministic: identical sheets.pdf, sheets.svg, sheets/*.svg, sheets.json"

if command -v chromium >/dev/null 2>&1; then
  # One CSS px is 1/96 in; at device scale 2 the screenshot has 192 px per inch.
  s="$work/svg"
  mkdir -p "$s"
  for f in "$work/one-a4"/sheets/*.svg; do
    n=$(basename "$f" .svg)
    timeout 60 chromium --headless --no-sandbox --disable-gpu --hide-scrollbars \
      --force-device-scale-factor=2 --window-size=794,1123 \
      --screenshot="$s/svg-$n.png" "file://$f" >/dev/null 2>&1
  done
  echo "-- one-a4 SVG pages (chromium, 192 dpi)"
  "$tool" check "$work/one" "$work/one-a4" "$s" 192 | tail -n 1
else
  skip "-- SVG pages: chromium not installed (run scripts/setup), skipped"
fi

if "$SOFTSHADOW" export --help >/dev/null 2>&1; then
  "$SOFTSHADOW" export --design "$work/one" -o "$work/cli"
  if [ -f "$work/cli/sheets.json" ]; then
    check_pdf "$work/one" "$work/cli" 200
  else
    echo "20-sheets: softshadow export wrote no sheets.json beside sheets.pdf"
    exit 1
  fi
else
  skip "-- softshadow export: not built on this branch, library path checked only"
fi
"$tool" design "$work/lego" --preset lego-lamp-film --seed 9
"$tool" design "$work/fig10" --preset paper-fig10-film --seed 10
for page in a3 a4; do
  "$tool" sheets "$work/lego" "$work/lego-$page" --page "$page" 2>/dev/null
  check_pdf "$work/lego" "$work/lego-$page" 300
  proof "$work/lego" "$work/lego-$page" 600 --min-db 35
done
"$tool" sheets "$work/lego" "$work/lego-before" --no-frame 2>/dev/null
proof "$work/lego" "$work/lego-before" 600
"$tool" sheets "$work/fig10" "$work/fig10-a3" --page a3 2>/dev/null
proof "$work/fig10" "$work/fig10-a3" 600 --min-db 35
"$tool" sheets "$work/fig10" "$work/fig10-before" --no-frame 2>/dev/null
proof "$work/fig10" "$work/fig10-before" 600
echo "20-sheets: ok"
