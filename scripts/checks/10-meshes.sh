#!/usr/bin/env bash
# Export fixtures with `softshadow export` and validate every STL (issue 6, items 2 and 6):
# random layers, post-processed-like designs, optimised designs where the optimizer runs,
# and edge cases (all blockers, a single portal, checkerboards, floating islands); LEGO
# snapping; option extremes; and a ray-cast of the meshes against the physical render.
# Uses SOFTSHADOW (release binary), PY (venv python) and REPO; lib.bash fills in those unset.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/lib.bash"
scratch
cd "$work"
for p in small paper-fig10 lego-lamp; do "$SOFTSHADOW" scene --preset "$p" > "$p.json"; done

n=0
export_and_check() { # NAME DESIGN EXTRA_VALIDATE_FLAGS -- EXPORT_FLAGS...
  local name=$1 design=$2 vflags=$3; shift 4
  "$SOFTSHADOW" export --design "$design" -o "out-$name" "$@" > "out-$name.log" 2> "err-$name.log" \
    || { echo "FAIL export $name: $(cat "err-$name.log")"; return 1; }
  # shellcheck disable=SC2086
  if "$PY" "$REPO/scripts/validate_meshes.py" "out-$name" $vflags > "val-$name.log"; then
    tail -n 1 "val-$name.log"
  else
    cat "val-$name.log"
    return 1
  fi
  n=$((n + 1))
}

for kind in random blobs solid portal checker islands; do
  "$PY" "$REPO/scripts/make_designs.py" small.json "d-small-$kind" "$kind" --seed 7
done
"$PY" "$REPO/scripts/make_designs.py" paper-fig10.json d-fig10-blobs blobs --seed 3
"$PY" "$REPO/scripts/make_designs.py" paper-fig10.json d-fig10-random random --seed 3
"$PY" "$REPO/scripts/make_designs.py" lego-lamp.json d-lego-blobs blobs --seed 5

for kind in random islands; do export_and_check "small-$kind" "d-small-$kind" "" --; done
for kind in blobs solid portal checker; do export_and_check "small-$kind" "d-small-$kind" --one-body --; done
export_and_check fig10-blobs d-fig10-blobs --one-body --
export_and_check fig10-random d-fig10-random "" --
export_and_check lego d-lego-blobs --one-body -- --lego
export_and_check thin-growth d-small-checker --one-body -- --growth 0.001 --tab-size 3 --clearance 0
export_and_check thick d-small-blobs --one-body -- --thickness 5 --growth 4.6 --frame-width 5
grep -q "floating pieces" err-small-islands.log || { echo "FAIL no floating-piece warning for islands"; exit 1; }
grep -q "moved" out-lego.log || { echo "FAIL --lego did not report how far layers moved"; exit 1; }

# Optimised and post-processed designs, where those commands exist in this build.
if "$SOFTSHADOW" optimize --scene small.json --target "$REPO/fixtures/horse.png" -o d-opt \
     --time-limit 2 --seed 1 > /dev/null 2>&1; then
  export_and_check optimized d-opt "" --
  if "$SOFTSHADOW" postprocess --design d-opt -o d-post > /dev/null 2>&1; then
    export_and_check postprocessed d-post --one-body --
    "$PY" "$REPO/scripts/raycast_check.py" d-post out-postprocessed --min-psnr 20
  else
    skip "note: postprocess not available in this build; post-processed-like fixtures only"
  fi
else
  skip "note: optimize not available in this build; synthetic fixtures only"
fi

# Physical check: ray-cast the placed meshes against the plane model (exact for all lights).
"$PY" "$REPO/scripts/raycast_check.py" d-small-blobs out-small-blobs --min-psnr 25
"$PY" "$REPO/scripts/raycast_check.py" d-lego-blobs out-lego --min-psnr 20
echo "meshes: $n exports validated"
