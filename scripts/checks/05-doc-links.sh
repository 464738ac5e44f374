#!/usr/bin/env bash
# Every relative link of every Markdown file in the repository resolves: the file (or folder) it
# names exists, and a `#fragment` names a heading of that page (GitHub's heading slugs). Links
# in fenced code blocks and inline code are not links; http(s)/mailto links are not checked (no
# network in CI). README.md and docs/README.md must each link every page of docs/. Fails listing
# each broken link as FILE:LINE: TARGET (why).
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
REPO="${REPO:-$(cd "$here/../.." && pwd)}"
PY="${PY:-python3}"
cd "$REPO"

mapfile -d '' mds < <(git ls-files -z -- '*.md')
"$PY" - "${mds[@]}" <<'EOF'
import os, re, subprocess, sys, urllib.parse

def strip_code(line):
    return re.sub(r"`[^`]*`", "", line)

def slug(heading):
    # GitHub: drop inline-code backticks and link syntax, lowercase, keep letters, digits,
    # spaces, hyphens and underscores, spaces become hyphens.
    text = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", heading).replace("`", "").strip().lower()
    text = "".join(c for c in text if c.isalnum() or c in " -_")
    return text.replace(" ", "-")

def lines_outside_code(path):
    fence = None
    with open(path, encoding="utf-8") as f:
        for number, line in enumerate(f, 1):
            stripped = line.lstrip()
            marker = re.match(r"(`{3,}|~{3,})", stripped)
            if marker:
                if fence is None:
                    fence = marker.group(1)[0]
                elif marker.group(1)[0] == fence:
                    fence = None
                continue
            if fence is None:
                yield number, line

anchor_cache = {}
def anchors(path):
    if path not in anchor_cache:
        seen, found = {}, set()
        for _, line in lines_outside_code(path):
            m = re.match(r"#{1,6}\s+(.*?)\s*#*\s*$", line)
            if m:
                s = slug(m.group(1))
                n = seen.get(s, 0)
                seen[s] = n + 1
                found.add(s if n == 0 else f"{s}-{n}")
        anchor_cache[path] = found
    return anchor_cache[path]

link = re.compile(r"!?\[(?:[^\]\[]|\[[^\]]*\])*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
files = sys.argv[1:]
if "README.md" not in files:
    sys.exit("doc links: git ls-files listed no README.md (not a git checkout?)")
broken, checked = [], 0
linked = {}  # page -> every file it links to (normalised)
for md in files:
    for number, line in lines_outside_code(md):
        for target in link.findall(strip_code(line)):
            if re.match(r"[a-z][a-z0-9+.-]*:", target, re.I):
                continue  # http:, https:, mailto:
            checked += 1
            path, _, fragment = target.partition("#")
            dest = os.path.normpath(os.path.join(os.path.dirname(md), urllib.parse.unquote(path))) if path else md
            where = f"{md}:{number}: {target}"
            linked.setdefault(md, set()).add(dest)
            if not os.path.exists(dest):
                broken.append(f"{where} (no such file: {dest})")
            elif fragment and dest.endswith(".md") and urllib.parse.unquote(fragment) not in anchors(dest):
                broken.append(f"{where} (no heading #{fragment} in {dest})")
# Both indexes list every page of docs/.
for index in ("README.md", "docs/README.md"):
    for page in sorted(f for f in files if os.path.dirname(f) == "docs" and f != "docs/README.md"):
        if page not in linked.get(index, set()):
            broken.append(f"{index}: does not link {page} (the index must list every page of docs/)")
print(f"doc links: {checked} relative links in {len(files)} Markdown files, {len(broken)} broken")
for b in broken:
    print(f"  broken: {b}")
sys.exit(1 if broken else 0)
EOF
