#!/usr/bin/env bash
# Honest print (issue 11, items 3-4): optimise gray film designs (short --time-limit), export
# them (halftoned sheets at 600 dpi, timed), and render what the sheets print, dot by dot with
# every light-to-pixel beam integrated over the pixel (`softshadow render --halftone 600`).
# The gap checked is its PSNR vs target against the continuous prediction's (the optimiser's
# point-sampled image); the table also gives the continuous cells under the same beams, so
# the halftone's own share (printed − cells) and the beams' (cells − continuous) show apart.
# Set-ups: lego-lamp-film and paper-fig10-film (64×64 lights reduced to 16×16 over the same
# panel, for CI time: the beam render is pixels × lights × layers footprints; HALFTONE_FULL=1
# keeps the preset's lights).
# Pass thresholds are parameters:
#   HALFTONE_MAX_GAP      |printed PSNR − continuous PSNR| vs target, dB (goal 0.5)
#   HALFTONE_MAX_EXPORT_S export wall time, s (goal 10)
# Figures, pictures (target, printed) and calibration pages are kept under target/checks/halftone/.
# Uses SOFTSHADOW (release binary) and REPO; lib.bash fills in those unset.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/lib.bash"
max_gap=${HALFTONE_MAX_GAP:-0.5}
max_export=${HALFTONE_MAX_EXPORT_S:-10}
limit=${HALFTONE_TIME_LIMIT:-20}
picture=${HALFTONE_PICTURE:-$REPO/fixtures/astronaut.png}
kept halftone
scratch
cd "$work"

"$SOFTSHADOW" scene --preset lego-lamp-film > lego-lamp-film.json
"$SOFTSHADOW" scene --preset paper-fig10-film > paper-fig10-film.json
if [ "${HALFTONE_FULL:-0}" != 1 ]; then
  # The scene has no strings with spaces, so it can be compacted and edited as one line.
  tr -d ' \n\t' < paper-fig10-film.json | sed 's/"count":\[64,64\]/"count":[16,16]/' > p.json
  grep -q '"count":\[16,16\]' p.json || { echo "60-halftone: cannot reduce the lights"; exit 1; }
  mv p.json paper-fig10-film.json
fi

fail=0
printf 'setup\tcontinuous_db\tcells_beam_db\tprinted_db\tgap_db\texport_s\n' > "$keep/figures.tsv"
for setup in lego-lamp-film paper-fig10-film; do
  "$SOFTSHADOW" optimize --scene "$setup.json" --layers gray --target "$picture" \
    --time-limit "$limit" --seed 1 -o "$setup-d" > /dev/null
  t0=$(date +%s.%N)
  "$SOFTSHADOW" export --design "$setup-d" -o "$setup-x" --dpi 600 > /dev/null
  t1=$(date +%s.%N)
  out=$("$SOFTSHADOW" render --design "$setup-d" --halftone 600 -o "$keep/$setup-printed.png")
  cp "$setup-d/target.png" "$keep/$setup-target.png"
  cp "$setup-x/calibration.pdf" "$keep/$setup-calibration.pdf"
  printed=$(awk '$1 == "psnr_db" {print $2}' <<< "$out")
  cells=$(awk '$1 == "cells_psnr_db" {print $2}' <<< "$out")
  cont=$(awk '$1 == "continuous_psnr_db" {print $2}' <<< "$out")
  secs=$(awk -v a="$t0" -v b="$t1" 'BEGIN {printf "%.2f", b - a}')
  gap=$(awk -v a="$printed" -v b="$cont" 'BEGIN {d = a - b; if (d < 0) d = -d; printf "%.3f", d}')
  printf '%s\t%s\t%s\t%s\t%s\t%s\n' "$setup" "$cont" "$cells" "$printed" "$gap" "$secs" >> "$keep/figures.tsv"
  if awk -v g="$gap" -v m="$max_gap" 'BEGIN {exit !(g > m)}'; then
    echo "60-halftone: $setup: printed $printed dB vs continuous $cont dB, gap $gap > $max_gap dB"
    fail=1
  fi
  if awk -v s="$secs" -v m="$max_export" 'BEGIN {exit !(s > m)}'; then
    echo "60-halftone: $setup: export took $secs s > $max_export s"
    fail=1
  fi
done
column -t "$keep/figures.tsv"
exit $fail
