#!/usr/bin/env bash
# How well `--time-limit` is honoured: runs `optimize`, `postprocess` and `run` with a limit at
# several scales and both methods, and prints one table row per command: the limit, the wall
# time, one render's time of the same design (`softshadow render`, measured right after, on the
# machine as loaded then) and the overrun in renders, (wall − limit) / render. The bound
# `docs/reliability.md` promises is wall ≤ 1.1 · limit + one render; the last column says
# whether it held.
#
# With OLD set to a second binary, every command runs with OLD and then with this one, pair by
# pair (the same inputs: `postprocess` of each binary's own `optimize` folder), and the row
# gives both walls, both overruns and the bound before → after; the render is this binary's,
# timed right after the pair. Interleaving keeps a shared machine's changing load out of the
# comparison as far as it can; the load average is printed before and after.
#
# The last column also says when this binary warned up front that the limit is below the
# command's fixed part ("warned": a documented floor, not a miss of the clock).
#
# Usage: scripts/time_limits.sh [LIMIT...]   (seconds; default 0.25 and 2)
# Environment: SOFTSHADOW (the binary; default target/release/softshadow), OLD (a binary to
# compare with, optional), SCALES (default "small lego-lamp paper-fig10 fig10x2 points"),
# METHODS (default "exact paper"), COMMANDS (default "optimize postprocess run").
#
# Scales: the three presets; fig10x2 is paper-fig10 with twice the pixels and cells per axis
# (same 64² lights); points is 1024 point lights over 256² pixels and three 64² layers, where
# one render (the per-ray path) is longer than a small limit.
set -euo pipefail

here=$(cd "$(dirname "$0")/.." && pwd)
bin=${SOFTSHADOW:-$here/target/release/softshadow}
target=$here/fixtures/horse.png
limits=("$@")
[ ${#limits[@]} -gt 0 ] || limits=(0.25 2)
scales=${SCALES:-"small lego-lamp paper-fig10 fig10x2 points"}
methods=${METHODS:-"exact paper"}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

# The scene flags of a scale (writing its scene file when it is not a preset).
scene_of() {
    case $1 in
    fig10x2)
        "$bin" scene --preset paper-fig10 | python3 -c '
import json, sys
s = json.load(sys.stdin)
s["screen"]["pixels"] = [2 * v for v in s["screen"]["pixels"]]
for l in s["layers"]:
    l["cells"] = [2 * v for v in l["cells"]]
print(json.dumps(s))' >"$work/fig10x2.json"
        echo "--scene $work/fig10x2.json"
        ;;
    points)
        "$bin" scene --preset small | python3 -c '
import json, sys
s = json.load(sys.stdin)
n = 32
at = lambda i: -150.0 + 300.0 * (i + 0.5) / n
s["lights"] = {"points": [[at(i % n), at(i // n), 1200.0] for i in range(n * n)]}
s["screen"]["pixels"] = [256, 256]
base = s["layers"][0]
s["layers"] = [dict(base, z=300.0 + 200.0 * k, cells=[64, 64]) for k in range(3)]
print(json.dumps(s))' >"$work/points.json"
        echo "--scene $work/points.json"
        ;;
    *) echo "--preset $1" ;;
    esac
}

# Wall seconds of a command (its output discarded; a failure stops the script).
wall() {
    local t0 t1
    t0=$(date +%s.%N)
    "$@" >/dev/null 2>"$work/err" || {
        echo "failed: $*" >&2
        cat "$work/err" >&2
        exit 1
    }
    t1=$(date +%s.%N)
    echo "$t1 - $t0" | bc -l
}

row() { # command scale method limit wall render [old-wall]
    local warned=""
    grep -qE "below this (run|command)'s fixed part" "$work/err.new" 2>/dev/null && warned=", warned"
    WARNED=$warned python3 -c '
import os, sys
w = os.environ["WARNED"]
cmd, scale, method, limit, wall, render, *old = sys.argv[1:]
limit, wall, render = float(limit), float(wall), float(render)
over = lambda w: (w - limit) / render if render > 0 else float("inf")
ok = lambda w: "yes" if w <= 1.1 * limit + render else "NO"
if old:
    o = float(old[0])
    print(f"| {cmd} | {scale} | {method} | {limit:g} | {o:.2f} | {wall:.2f} | {render:.2f} | {over(o):+.1f} | {over(wall):+.1f} | {ok(o)} → {ok(wall)}{w} |")
else:
    print(f"| {cmd} | {scale} | {method} | {limit:g} | {wall:.2f} | {render:.2f} | {over(wall):+.1f} | {ok(wall)}{w} |")
' "$@"
}

old=${OLD:-}
commands=${COMMANDS:-"optimize postprocess run"}
has() { [[ " $commands " == *" $1 "* ]]; }
echo "load average before: $(cut -d" " -f1-3 /proc/loadavg)"
if [ -n "$old" ]; then
    echo "| command | scale | method | limit s | before wall s | after wall s | one render s | before overrun | after overrun | within 1.1·limit + render, before → after |"
    echo "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"
else
    echo "| command | scale | method | limit s | wall s | one render s | overrun (renders) | within 1.1·limit + render |"
    echo "| --- | --- | --- | --- | --- | --- | --- | --- |"
fi
for scale in $scales; do
    # shellcheck disable=SC2046 # the flags are words
    set -- $(scene_of "$scale")
    for method in $methods; do
        for limit in "${limits[@]}"; do
            d=$work/$scale-$method-$limit
            mkdir -p "$d"
            # `optimize` always runs (postprocess needs its folder); OLD's into o-old.
            ow=""
            if [ -n "$old" ]; then
                ow=$(wall "$old" optimize "$@" --target "$target" --method "$method" \
                    -o "$d/o-old" --time-limit "$limit")
            fi
            w=$(wall "$bin" optimize "$@" --target "$target" --method "$method" \
                -o "$d/o" --time-limit "$limit")
            cp "$work/err" "$work/err.new"
            if has optimize; then
                r=$(wall "$bin" render --design "$d/o" -o "$d/o.png")
                row optimize "$scale" "$method" "$limit" "$w" "$r" $ow
            fi
            if has postprocess; then
                ow=""
                if [ -n "$old" ]; then
                    ow=$(wall "$old" postprocess --design "$d/o-old" -o "$d/p-old" \
                        --time-limit "$limit")
                fi
                w=$(wall "$bin" postprocess --design "$d/o" -o "$d/p" --time-limit "$limit")
                cp "$work/err" "$work/err.new"
                r=$(wall "$bin" render --design "$d/p" -o "$d/p.png")
                row postprocess "$scale" "$method" "$limit" "$w" "$r" $ow
            fi
            if has run; then
                ow=""
                if [ -n "$old" ]; then
                    ow=$(wall "$old" run "$target" "$@" --method "$method" -o "$d/r-old" \
                        --time-limit "$limit")
                fi
                w=$(wall "$bin" run "$target" "$@" --method "$method" -o "$d/r" \
                    --time-limit "$limit")
                cp "$work/err" "$work/err.new"
                r=$(wall "$bin" render --design "$d/r/postprocess" -o "$d/r.png")
                row run "$scale" "$method" "$limit" "$w" "$r" $ow
            fi
        done
    done
done
echo "load average after: $(cut -d" " -f1-3 /proc/loadavg)"
