#!/usr/bin/env bash
# glTF scene: export scene.glb for fixture designs (two one-page layers; the `small` preset; the
# paper-fig10 preset; the light-group presets lego-lamp-halves and lego-lamp-rgb3, whose glTF
# has one more scene per lighting) and run the Khronos glTF validator on each: zero errors required. Also
# checks that the same design gives the same bytes. Uses `softshadow export` when that command
# exists, and always the library through `softshadow-dev glb` (one box per blocker cell as the
# layer meshes).
set -euo pipefail
source "$(dirname "$0")/lib.bash"
[ -d node_modules/gltf-validator ] || { echo "30-gltf: node_modules/gltf-validator missing (run scripts/setup)"; exit 1; }
tool=$(dev_tool)
scratch

files=()
for d in one small fig10 halves rgb3; do
  case $d in
    one) "$tool" design "$work/$d" --one-page --seed 3 ;;
    small) "$tool" design "$work/$d" --preset small --seed 4 ;;
    fig10) "$tool" design "$work/$d" --preset paper-fig10 --seed 5 ;;
    halves) "$tool" design "$work/$d" --preset lego-lamp-halves --seed 6 ;;
    rgb3) "$tool" design "$work/$d" --preset lego-lamp-rgb3 --seed 7 ;;
  esac
  "$tool" glb "$work/$d" "$work/$d.glb"
  files+=("$work/$d.glb")
done
"$tool" glb "$work/small" "$work/small-again.glb" 2>/dev/null
cmp "$work/small.glb" "$work/small-again.glb"
echo "-- deterministic: the same design gives identical scene.glb bytes"

if "$SOFTSHADOW" export --help >/dev/null 2>&1; then
  "$SOFTSHADOW" export --design "$work/small" -o "$work/cli"
  [ -f "$work/cli/scene.glb" ] || { echo "30-gltf: softshadow export wrote no scene.glb"; exit 1; }
  files+=("$work/cli/scene.glb")
else
  skip "-- softshadow export: not built on this branch, library path checked only"
fi
node scripts/validate_gltf.mjs "${files[@]}"
echo "30-gltf: ok"
