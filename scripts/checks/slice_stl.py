"""Slice every STL of a `softshadow export` folder with PrusaSlicer's command line, the way a
maker would (issue 10, item 4), and check what comes back.

Usage: slice_stl.py EXPORT_DIR [--layer-height MM] [--margin MM] [--keep DIR] [--timeout S]

For each layer of EXPORT_DIR/export.json:
1. `prusa-slicer --info` must find the mesh sound as exported: `manifold = yes`, no repair
   counters (open_edges, facets_reversed, backwards_edges, degenerate_facets, edges_fixed,
   facets_removed, facets_added, parts_...), as many parts as export.json's `bodies`, height
   equal to the export's thickness and volume equal to its `volume_mm3` (0.1 %).
2. It is sliced with `--export-gcode --center X,Y` on a bed just larger than the part (the
   layers carry the LEGO tabs and are in installation coordinates, off any bed; without
   --center PrusaSlicer 2.5 refuses them with "Objects could not fit on the bed"), with
   first layer = layer height = thickness / round(thickness / --layer-height) (1.2 mm →
   6 × 0.2 mm), so the print is exactly the model's thickness.
3. The run must exit 0 with no error or warning line, and the G-code must have that many
   layers (`;LAYER_CHANGE`), at heights k × layer height up to the thickness, extrusion on
   every layer, and every move inside the bed.
Prints one line per STL; exits 1 if any check fails.
"""

import argparse
import json
import math
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time

INFO_KEYS = {"size_x", "size_y", "size_z", "min_x", "min_y", "min_z", "max_x", "max_y",
             "max_z", "number_of_facets", "manifold", "number_of_parts", "volume"}


def info(stl, timeout):
    r = subprocess.run(["prusa-slicer", "--loglevel", "1", "--info", stl], capture_output=True,
                       text=True, timeout=timeout)
    vals = {}
    for line in r.stdout.splitlines():
        m = re.match(r"^\s*([a-z_]+)\s*=\s*(\S+)\s*$", line)
        if m:
            vals[m.group(1)] = m.group(2)
    return r.returncode, vals, r.stderr


def gcode_layers(path):
    """(layer heights, extruding moves per layer, (min x, min y, max x, max y) of all moves)."""
    heights, extrusions = [], []
    lo = [math.inf, math.inf]
    hi = [-math.inf, -math.inf]
    last_e = 0.0  # E is absolute (M82) unless M83 makes it relative
    relative = False
    with open(path) as f:
        for line in f:
            if line.startswith(";LAYER_CHANGE"):
                extrusions.append(0)
                continue
            if line.startswith(";Z:") and extrusions:
                heights.append(float(line[3:]))
                continue
            if line.startswith("G92") and " E" in line:
                last_e = float(line.split(" E")[1].split()[0])
            if line.startswith("M83"):
                relative = True
            elif line.startswith("M82"):
                relative = False
            if not (line.startswith("G1 ") or line.startswith("G0 ")):
                continue
            code = line.split(";", 1)[0].split()
            words = {w[0]: float(w[1:]) for w in code[1:] if len(w) > 1 and w[0] in "XYZEF"}
            if "X" in words:
                lo[0], hi[0] = min(lo[0], words["X"]), max(hi[0], words["X"])
            if "Y" in words:
                lo[1], hi[1] = min(lo[1], words["Y"]), max(hi[1], words["Y"])
            if "E" in words:
                e = words["E"]
                de = e if relative else e - last_e
                if not relative:
                    last_e = e
                if de > 0 and ("X" in words or "Y" in words) and extrusions:
                    extrusions[-1] += 1
    return heights, extrusions, (lo[0], lo[1], hi[0], hi[1])


def slice_gcode(cmd, timeout):
    """Run the slicer command line `cmd`: its result, and the problems it reported (a non-zero
    exit; up to three of its error, warning, fatal or terminate lines)."""
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    noise = [l for l in (r.stdout + r.stderr).splitlines()
             if re.search(r"\b(error|warning|fatal)\b", l, re.I) or "terminate" in l]
    problems = []
    if r.returncode != 0:
        problems.append(f"exit {r.returncode}")
    if noise:
        problems.append("; ".join(noise[:3]))
    return r, problems


def layer_problems(heights, extrusions, n, lh):
    """What is wrong with a slice meant to be `n` layers of `lh` mm (from `gcode_layers`): a
    count or a height off k × lh, or a layer that extrudes nothing."""
    want = [round(lh * (k + 1), 6) for k in range(n)]
    problems = []
    if len(extrusions) != n or [round(h, 6) for h in heights] != want:
        problems.append(f"{len(extrusions)} layers at {heights}, expected {n} at {want}")
    if any(e == 0 for e in extrusions):
        problems.append(f"a layer without extrusion: {extrusions}")
    return problems


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("export_dir")
    ap.add_argument("--layer-height", type=float, default=0.2)
    ap.add_argument("--margin", type=float, default=15.0)
    ap.add_argument("--keep", help="copy the G-code files here")
    ap.add_argument("--timeout", type=float, default=300)
    a = ap.parse_args()
    if shutil.which("prusa-slicer") is None:
        print("FAIL prusa-slicer is not installed (run scripts/setup)")
        sys.exit(1)
    summary = json.load(open(os.path.join(a.export_dir, "export.json")))
    t = summary["options"]["thickness_mm"]
    n = max(1, round(t / a.layer_height))
    lh = t / n
    failures = 0
    work = tempfile.mkdtemp()
    if a.keep:
        os.makedirs(a.keep, exist_ok=True)
    for layer in summary["layers"]:
        stl = os.path.join(a.export_dir, layer["file"])
        name = os.path.basename(stl)
        problems = []
        rc, vals, err = info(stl, a.timeout)
        if rc != 0:
            problems.append(f"--info exit {rc}: {err.strip().splitlines()[-1:]}")
        extra = sorted(set(vals) - INFO_KEYS)
        if extra:
            problems.append("PrusaSlicer repaired the mesh: " +
                            ", ".join(f"{k} = {vals[k]}" for k in extra))
        if vals.get("manifold") != "yes":
            problems.append(f"manifold = {vals.get('manifold')}")
        if int(vals.get("number_of_parts", -1)) != layer["bodies"]:
            problems.append(f"{vals.get('number_of_parts')} parts, export.json says "
                            f"{layer['bodies']} bodies")
        size = [float(vals.get(k, "nan")) for k in ("size_x", "size_y", "size_z")]
        if not abs(size[2] - t) < 1e-4:
            problems.append(f"height {size[2]} mm, thickness {t} mm")
        vol = float(vals.get("volume", "nan"))
        if not abs(vol - layer["volume_mm3"]) <= 1e-3 * layer["volume_mm3"]:
            problems.append(f"volume {vol} mm³, export.json {layer['volume_mm3']:.3f} mm³")
        bed = [math.ceil(size[0] + 2 * a.margin), math.ceil(size[1] + 2 * a.margin)] \
            if all(math.isfinite(s) for s in size) else [400, 400]
        gcode = os.path.join(work, name.replace(".stl", ".gcode"))
        cmd = ["prusa-slicer", "--loglevel", "2", "--export-gcode",
               "--center", f"{bed[0] / 2:g},{bed[1] / 2:g}",
               "--bed-shape", f"0x0,{bed[0]}x0,{bed[0]}x{bed[1]},0x{bed[1]}",
               "--first-layer-height", f"{lh:g}", "--layer-height", f"{lh:g}",
               "-o", gcode, stl]
        t0 = time.time()
        r, said = slice_gcode(cmd, a.timeout)
        secs = time.time() - t0
        problems += said
        layers = 0
        if os.path.exists(gcode):
            heights, extrusions, (x0, y0, x1, y1) = gcode_layers(gcode)
            layers = len(heights)
            problems += layer_problems(heights, extrusions, n, lh)
            if not (x0 >= 0 and y0 >= 0 and x1 <= bed[0] and y1 <= bed[1]):
                problems.append(f"moves reach ({x0:.1f}, {y0:.1f})–({x1:.1f}, {y1:.1f}), "
                                f"outside the {bed[0]}×{bed[1]} bed")
            if a.keep:
                shutil.copy(gcode, os.path.join(a.keep, os.path.basename(gcode)))
        elif r.returncode == 0:
            problems.append("no G-code written")
        status = "ok" if not problems else "FAIL " + " | ".join(problems)
        print(f"{a.export_dir}/{layer['file']}: {vals.get('number_of_facets')} facets, "
              f"{size[0]:.1f} × {size[1]:.1f} × {size[2]:.2f} mm on a {bed[0]}×{bed[1]} bed, "
              f"{layers} layers of {lh:g} mm, sliced in {secs:.1f} s: {status}")
        failures += bool(problems)
    shutil.rmtree(work, ignore_errors=True)
    sys.exit(1 if failures else 0)


if __name__ == "__main__":
    main()
