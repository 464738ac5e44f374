#!/usr/bin/env bash
# Driving the lamp (issue 13, item 5): export designs on a 16×16 panel (row-major, and
# serpentine from another corner with a white balance and a tighter cap) and on point lights (a
# strip), compile each leds/lamp/lamp.ino on the host with g++ against the stand-ins of Arduino.h
# and the Adafruit NeoPixel library in scripts/checks/arduino/, run it for a few simulated loop
# iterations, and check (check_leds.py) that every LED index gets the colour patterns.json says
# (after white balance and the cap), each lighting is held for the plan's cycle, and every
# frame's estimated draw stays under the cap; then the same with the sketch's MAX_CURRENT_MA
# edited by hand, which the sketch must honour by itself. The exports must be byte-identical.
# Uses SOFTSHADOW (release binary), PY (venv python, for make_designs.py) and REPO; lib.bash fills in those unset.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/lib.bash"
if ! command -v g++ > /dev/null; then
  skip "70-leds: g++ not found: the sketch is not compiled (apt-get install g++)"
  exit 0
fi
standins="$REPO/scripts/checks/arduino"
scratch
cd "$work"

"$SOFTSHADOW" scene --preset lego-lamp > lego-lamp.json
# A strip of 7 point lights over the small preset's layers.
"$SOFTSHADOW" scene --preset small | "$PY" -c '
import json, sys
s = json.load(sys.stdin)
s["lights"] = {"points": [[-60.0 + 20.0 * i, 10.0 * (i % 2), 1200.0] for i in range(7)]}
json.dump(s, sys.stdout)' > strip.json
"$PY" "$REPO/scripts/make_designs.py" lego-lamp.json d-lamp blobs --seed 5 > /dev/null
"$PY" "$REPO/scripts/make_designs.py" strip.json d-strip blobs --seed 5 > /dev/null

# NAME DESIGN EXPORT_FLAGS...: export, compile, run 6 loops, check byte for byte.
sketch_check() {
  local name=$1 design=$2; shift 2
  "$SOFTSHADOW" export --design "$design" -o "x-$name" "$@" > /dev/null
  g++ -std=c++17 -O1 -Wall -Wextra -Werror -I "$standins" \
    -DSKETCH="\"$work/x-$name/leds/lamp/lamp.ino\"" "$standins/harness.cpp" -o "run-$name"
  "./run-$name" 6 > "log-$name"
  echo -n "$name: "
  python3 "$standins/check_leds.py" "x-$name/leds/patterns.json" "log-$name"
}

sketch_check lamp d-lamp
sketch_check serpentine d-lamp --serpentine --led-first bottom-right --max-current 2.5 \
  --white-balance 1,0.85,0.7 --cycle-seconds 2
sketch_check strip d-strip --max-current 0.2

# The maker edits the cap in the sketch: it must still hold, with the colours it implies.
sed 's/^#define MAX_CURRENT_MA .*/#define MAX_CURRENT_MA 1500ULL/' x-lamp/leds/lamp/lamp.ino > edited.ino
grep -q '^#define MAX_CURRENT_MA 1500ULL' edited.ino || { echo "70-leds: cannot edit the cap"; exit 1; }
g++ -std=c++17 -O1 -Wall -Wextra -Werror -I "$standins" -DSKETCH="\"$work/edited.ino\"" \
  "$standins/harness.cpp" -o run-edited
./run-edited 4 > log-edited
echo -n "edited cap: "
python3 "$standins/check_leds.py" x-lamp/leds/patterns.json log-edited --cap-ma 1500

# Same design and flags, same bytes.
"$SOFTSHADOW" export --design d-lamp -o x-again > /dev/null
for f in leds/patterns.json leds/lamp/lamp.ino; do
  cmp -s "x-lamp/$f" "x-again/$f" || { echo "70-leds: $f differs between two identical exports"; exit 1; }
done
# The bill of materials sizes the supply from the same cap.
"$PY" - x-lamp/export.json x-serpentine/export.json <<'PY'
import json, sys
for path in sys.argv[1:]:
    s = json.load(open(path))
    p, l = s["bom"]["led_panel"], s["leds"]
    assert p["max_current_amps"] == l["max_current_a"], (p, l)
    worst = max(a for _, a in l["lightings"])
    assert p["capped_amps"] <= l["max_current_a"] and p["supply"][1] >= worst, (p, l)
    print(f"{path}: cap {l['max_current_a']} A, worst {worst} A, supply {p['supply'][1]} A")
PY
echo "70-leds: ok"
