#!/usr/bin/env bash
# Proof on the real files (issue 10, item 4): optimise (short --time-limit), post-process and
# export designs of three set-ups, then
# - ray-cast the exported STLs with Embree (scripts/raycast_check.py), blocked only by the meshes
#   and the real housing — the LEGO body's wall from lego/plan.json for lego-lamp, nothing for the
#   others; never the model's `outside: blocked` — and compare with `softshadow render --design`
#   of the same design (PSNR, mean brightness) and with the target;
# - slice every exported STL with PrusaSlicer's command line (scripts/checks/slice_stl.py): no
#   errors or repairs, G-code with thickness / 0.2 mm layers;
# - check the kit (scripts/checks/kit_check.py): lib3mf reads print/*.3mf (every object
#   manifold), PrusaSlicer slices each plate's 3MF with the project's own settings (every part on
#   the bed, layers × layer height = thickness, filament within 15 % of the export's estimate),
#   ldraw-to-scad reads lego/body.ldr and it and bricklink.xml count the plan's parts;
# - print the design's tolerance table (`softshadow tolerance`).
# Set-ups: paper-fig10 with its 64×64 lights reduced to 16×16 over the same 320 mm panel (CI
# time: the ray-cast is pixels × lights rays), lego-lamp as preset (exported with --lego), and a
# 48-point-light scene (a sunflower spiral, 3 layers of 2.5 mm cells, a printed `build` section
# equal to the export defaults, so the render predicts the print once the engine models builds).
# BUILT_ALL=1 also ray-casts (without slicing again) every other fixtures/ picture on paper-fig10
# and lego-lamp, for the goal "every picture on both presets". A table of all figures ends the
# output.
# Figures and pictures (ideal | render | cast | target) are kept under target/checks/built/.
# Uses SOFTSHADOW (release binary), PY (venv python) and REPO; lib.bash fills in those unset.
#
# Pass thresholds are parameters. The defaults are floors that today's ideal-model engine meets,
# so the check catches a broken export or ray-cast; BUILT_GOALS=1 switches to issue 10's goals,
# to be made the defaults once the built-model engine is merged:
#   BUILT_MIN_PSNR_RENDER  ray-cast vs render, dB           (goal 35)
#   BUILT_MAX_TARGET_GAP   |ray-cast's PSNR vs target − the design's|, dB (goal 0.5)
#   BUILT_MAX_MEAN_REL     lego-lamp |Δ mean| / mean render  (goal 0.02)
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/lib.bash"
if [ "${BUILT_GOALS:-0}" = 1 ]; then
  min_render=${BUILT_MIN_PSNR_RENDER:-35}
  max_gap=${BUILT_MAX_TARGET_GAP:-0.5}
  max_mean=${BUILT_MAX_MEAN_REL:-0.02}
else
  min_render=${BUILT_MIN_PSNR_RENDER:-18}
  max_gap=${BUILT_MAX_TARGET_GAP:-6}
  max_mean=${BUILT_MAX_MEAN_REL:-0.10}
fi
limit=${BUILT_TIME_LIMIT:-10}
command -v prusa-slicer >/dev/null || { echo "50-built: prusa-slicer missing (run scripts/setup)"; exit 1; }
kept built
scratch
cd "$work"
start=$(date +%s)

"$SOFTSHADOW" scene --preset paper-fig10 | "$PY" -c '
import json, sys
s = json.load(sys.stdin)
s["lights"]["grid"]["count"] = [16, 16]
json.dump(s, open("fig10-16.json", "w"), indent=1)'
"$SOFTSHADOW" scene --preset lego-lamp > lego-lamp.json
"$PY" - <<'EOF'
import json, math
# 48 lights on a sunflower spiral of radius 60 mm at z = 400 mm: no grid, no symmetry.
pts = []
for i in range(48):
    r, a = 60 * math.sqrt((i + 0.5) / 48), i * 2.399963229728653
    pts.append([round(r * math.cos(a), 3), round(r * math.sin(a), 3), 400.0])
scene = {
    "screen": {"size": [160, 160], "pixels": [80, 80]},
    "lights": {"points": pts},
    "layers": [{"z": 120, "size": [120, 120], "cells": [48, 48]},
               {"z": 70, "size": [140, 140], "cells": [56, 56]},
               {"z": 25, "size": [155, 155], "cells": [62, 62]}],
    "build": {"printed": {"thickness": 1.2, "growth": 0.2}},
}
json.dump(scene, open("points.json", "w"), indent=1)
EOF

failed=0
# NAME SCENE TARGET HOUSING MEAN_REL SLICE(1|0) EXPORT_FLAGS...
check_case() {
  local name=$1 scene=$2 target=$3 housing=$4 mean_rel=$5 slice=$6
  shift 6
  echo "-- $name: optimise ${limit} s, post-process, export $*"
  "$SOFTSHADOW" optimize --scene "$scene" --target "$REPO/fixtures/$target.png" -o "$name-opt" \
    --time-limit "$limit" --seed 1 | tail -n 1
  "$SOFTSHADOW" postprocess --design "$name-opt" -o "$name" | tail -n 1
  "$SOFTSHADOW" export --design "$name" -o "$name-exp" "$@" > "$name-export.log"
  "$SOFTSHADOW" render --design "$name" -o "$name-render.png" > /dev/null
  local mean_flag=()
  [ "$mean_rel" = - ] || mean_flag=(--max-mean-rel "$mean_rel")
  "$PY" "$REPO/scripts/raycast_check.py" "$name" "$name-exp" --housing "$housing" \
    --render "$name-render.png" --png "$keep/$name.png" --json "$keep/$name.json" \
    --min-psnr-render "$min_render" --max-target-gap "$max_gap" "${mean_flag[@]}" || failed=1
  [ "$slice" = 0 ] && return
  "$PY" "$REPO/scripts/checks/slice_stl.py" "$name-exp" || failed=1
  "$PY" "$REPO/scripts/checks/kit_check.py" "$name-exp" --keep "$keep/$name-gcode" || failed=1
  "$SOFTSHADOW" tolerance --design "$name" -o "$keep/$name-tolerance.json" | sed -n '/most sensitive/,$p'
}

check_case paper-fig10 fig10-16.json astronaut none - 1
check_case lego-lamp lego-lamp.json horse lego "$max_mean" 1 --lego
check_case points points.json camera none - 1
if [ "${BUILT_ALL:-0}" = 1 ]; then
  for picture in "$REPO"/fixtures/*.png; do
    p=$(basename "$picture" .png)
    [ "$p" = astronaut ] || check_case "paper-fig10-$p" fig10-16.json "$p" none - 0
    [ "$p" = horse ] || check_case "lego-lamp-$p" lego-lamp.json "$p" lego "$max_mean" 0 --lego
  done
fi

# The slicing check must be able to fail: a layer with one triangle taken out (open edges, which
# PrusaSlicer would repair) is refused.
cp -r lego-lamp-exp broken-exp
"$PY" -c '
import trimesh
m = trimesh.load_mesh("broken-exp/stl/layer-00.stl")
m.update_faces([i != 5 for i in range(len(m.faces))])
m.export("broken-exp/stl/layer-00.stl")'
if "$PY" "$REPO/scripts/checks/slice_stl.py" broken-exp > broken.log 2>&1; then
  echo "FAIL slice_stl.py passed a mesh with a hole"; cat broken.log; failed=1
else
  echo "-- a mesh with a hole is refused: $(grep -o 'repaired the mesh: [^|]*' broken.log | head -n 1)"
fi
# The kit check must be able to fail too: a body.ldr missing one brick is refused.
cp -r lego-lamp-exp broken-kit
sed -i '0,/^1 /{/^1 /d}' broken-kit/lego/body.ldr
if "$PY" "$REPO/scripts/checks/kit_check.py" broken-kit > broken-kit.log 2>&1; then
  echo "FAIL kit_check.py passed a body.ldr without one of its bricks"; cat broken-kit.log; failed=1
else
  echo "-- a body.ldr missing a brick is refused: $(grep -o 'body.ldr {[^}]*}' broken-kit.log | head -c 120)"
fi

"$PY" - "$keep" <<'EOF'
import glob, json, os, sys
print("| case (housing) | lights | design reports | render vs target | ray-cast vs target "
      "| ray-cast vs render | mean render → ray-cast | largest excess |")
print("|---|---|---|---|---|---|---|---|")
for f in sorted(glob.glob(os.path.join(sys.argv[1], "*.json"))):
    if f.endswith("-tolerance.json"):
        continue
    d = json.load(open(f))
    print(f"| {os.path.basename(f)[:-5]} ({d['housing']}) | {d['lights']} "
          f"| {d['psnr_design_reports_db']:.2f} dB | {d['psnr_render_vs_target_db']:.2f} dB "
          f"| {d['psnr_cast_vs_target_db']:.2f} dB | {d['psnr_cast_vs_render_db']:.2f} dB "
          f"| {d['mean_render']:.4f} → {d['mean_cast']:.4f} | {d['max_cast_minus_render']:+.3f} |")
EOF
# `outside: blocked` is a promise about the object: the exported frames must stop every ray the
# model stops beside a layer's grid. Ray-cast the STLs of a `small` design (400 mm screen, rays
# reaching far past the grids) with nothing but the meshes, and again with the model's own
# housing added: the two casts must be identical, pixel for pixel.
"$SOFTSHADOW" scene --preset small > small.json
"$PY" "$REPO/scripts/make_designs.py" small.json small blobs --seed 7 > /dev/null
"$SOFTSHADOW" export --design small -o small-exp > /dev/null
for h in none model; do
  "$PY" "$REPO/scripts/raycast_check.py" small small-exp --housing "$h" --png "small-$h.png" > /dev/null
done
"$PY" - <<'EOF' || failed=1
import numpy as np
from PIL import Image
cast = {}
for h in ("none", "model"):
    a = np.asarray(Image.open(f"small-{h}.png")).astype(int)
    n = a.shape[0]  # square screen, no target: the picture is ideal | cast
    cast[h] = a[:, n:2 * n]
diff = int(np.abs(cast["none"] - cast["model"]).max())
lit = int(cast["none"].sum())
ok = diff == 0 and lit > 0
print(f"-- frames keep outside: blocked: the meshes alone and the meshes + the model's housing "
      f"differ by at most {diff} gray levels (cast sum {lit})" + ("" if ok else ": FAIL"))
raise SystemExit(0 if ok else 1)
EOF

echo "50-built: $(($(date +%s) - start)) s; figures and pictures in target/checks/built/"
[ "$failed" -eq 0 ] && echo "50-built: ok"
exit "$failed"
