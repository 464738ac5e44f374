"""Check the kit of a `softshadow export` folder with tools that are not softshadow (issue 16).

Usage: kit_check.py EXPORT_DIR [--timeout S] [--keep DIR] [--max-filament-rel R]

1. lib3mf (PyPI, strict mode) reads every print/*.3mf: no warning, unit millimetre, every
   object a manifold, oriented mesh, one build item per part of export.json's plates, each
   item's footprint inside the bed.
2. PrusaSlicer's command line slices each plate's 3MF (print/plate-N.3mf, or layers.3mf when
   there is one plate) with the project's own settings (no flag but -o): exit 0, no error or
   warning line, every move inside the bed, `layers_per_part` layers of `layer_height_mm` that
   add up to the thickness, extrusion on every layer; the G-code's filament (g) is within
   --max-filament-rel (0.15) of export.json's estimate for the same parts, and its time is shown
   beside the estimate.
3. ldraw-to-scad (PyPI), an independent LDraw reader, converts every line of lego/body.ldr; its
   part references are counted and must equal lego/plan.json's parts list by part number, as
   must lego/bricklink.xml (read with ElementTree); the cross-beams must lie on the wall's top.
Prints one line per item; exits 1 if any check fails.
"""

import argparse
import collections
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from slice_stl import gcode_layers  # noqa: E402

# The plan's part names → numbers (the same table as src/export/lego/parts.rs; the test
# compares counts by number, so a wrong table here fails rather than passes).
NUMBERS = {
    "brick 1×1": "3005", "brick 1×2": "3004", "brick 1×3": "3622", "brick 1×4": "3010",
    "brick 1×6": "3009", "brick 1×8": "3008", "plate 1×1": "3024", "plate 1×2": "3023",
    "plate 1×3": "3623", "plate 1×4": "3710", "plate 1×6": "3666", "plate 1×8": "3460",
    "plate 2×2": "3022", "plate 2×3": "3021", "plate 2×4": "3020", "plate 2×6": "3795",
    "plate 2×8": "3034", "plate 2×10": "3832", "plate 2×12": "2445", "plate 2×16": "4282",
}

failures = 0


def report(what, problems):
    global failures
    print(f"{what}: {'ok' if not problems else 'FAIL ' + ' | '.join(problems)}")
    failures += bool(problems)


def check_3mf(path, plate_parts, bed):
    import lib3mf
    w = lib3mf.get_wrapper()
    m = w.CreateModel()
    r = m.QueryReader("3mf")
    r.SetStrictModeActive(True)
    problems = []
    try:
        r.ReadFromFile(path)
    except Exception as e:  # lib3mf raises its own exception type
        report(path, [f"lib3mf refused it: {e}"])
        return
    for i in range(r.GetWarningCount()):
        problems.append(f"lib3mf warning {r.GetWarning(i)}")
    if m.GetUnit() != lib3mf.ModelUnit.MilliMeter:
        problems.append(f"unit {m.GetUnit()}")
    objects = {}
    it = m.GetMeshObjects()
    while it.MoveNext():
        o = it.GetCurrentMeshObject()
        objects[o.GetResourceID()] = o
        if not o.IsManifoldAndOriented():
            problems.append(f"{o.GetName()} is not manifold and oriented")
    items = 0
    bi = m.GetBuildItems()
    while bi.MoveNext():
        b = bi.GetCurrent()
        items += 1
        o = objects[b.GetObjectResourceID()]
        t = b.GetObjectTransform().Fields
        xs, ys = [], []
        for k in range(o.GetVertexCount()):
            v = o.GetVertex(k).Coordinates
            xs.append(v[0] * t[0][0] + v[1] * t[1][0] + t[3][0])
            ys.append(v[0] * t[0][1] + v[1] * t[1][1] + t[3][1])
        if bed and not (min(xs) >= -1e-3 and min(ys) >= -1e-3 and max(xs) <= bed[0] + 1e-3
                        and max(ys) <= bed[1] + 1e-3):
            problems.append(f"{o.GetName()} reaches ({min(xs):.1f}, {min(ys):.1f})–"
                            f"({max(xs):.1f}, {max(ys):.1f}), off the bed")
    if items != plate_parts:
        problems.append(f"{items} build items, export.json places {plate_parts}")
    report(f"{path}: lib3mf, {len(objects)} objects, {items} items", problems)


def gcode_value(path, key):
    with open(path) as f:
        for line in f:
            if line.startswith(f"; {key} = "):
                return line.split(" = ", 1)[1].strip()
    return None


def minutes(text):
    total = 0
    for n, u in re.findall(r"(\d+)([dhms])", text or ""):
        total += int(n) * {"d": 1440, "h": 60, "m": 1, "s": 1 / 60}[u]
    return total


def slice_plate(path, plate, pp, work, a):
    bed = pp["bed_mm"]
    gcode = os.path.join(work, os.path.basename(path).replace(".3mf", ".gcode"))
    r = subprocess.run(["prusa-slicer", "--loglevel", "2", "--export-gcode", "-o", gcode, path],
                       capture_output=True, text=True, timeout=a.timeout)
    problems = []
    noise = [l for l in (r.stdout + r.stderr).splitlines()
             if re.search(r"\b(error|warning|fatal)\b", l, re.I) or "terminate" in l]
    if r.returncode != 0:
        problems.append(f"exit {r.returncode}")
    if noise:
        problems.append("; ".join(noise[:3]))
    line = path
    if os.path.exists(gcode):
        heights, extrusions, (x0, y0, x1, y1) = gcode_layers(gcode)
        n, lh = pp["layers_per_part"], pp["layer_height_mm"]
        want = [round(lh * (k + 1), 6) for k in range(n)]
        if [round(h, 6) for h in heights] != want:
            problems.append(f"{len(heights)} layers at {heights}, expected {n} at {want}")
        if abs(n * lh - pp["thickness_mm"]) > 0.01 * pp["thickness_mm"]:
            problems.append(f"{n} × {lh} mm is not the thickness {pp['thickness_mm']} mm")
        if any(e == 0 for e in extrusions):
            problems.append(f"a layer without extrusion: {extrusions}")
        if not (x0 >= 0 and y0 >= 0 and x1 <= bed[0] and y1 <= bed[1]):
            problems.append(f"moves reach ({x0:.1f}, {y0:.1f})–({x1:.1f}, {y1:.1f}), outside "
                            f"the {bed[0]}×{bed[1]} bed")
        for key, want_v in [("layer_height", f"{lh:g}"), ("first_layer_height", f"{lh:g}"),
                            ("fill_density", "100%"), ("support_material", "0")]:
            got = gcode_value(gcode, key)
            if got != want_v:
                problems.append(f"G-code {key} = {got}, the project says {want_v}")
        grams = float(gcode_value(gcode, "total filament used [g]") or "nan")
        t = minutes(gcode_value(gcode, "estimated printing time (normal mode)"))
        est = [pp["estimates"][q["part"]] for q in plate["placements"]]
        eg = sum(e["filament_g"] for e in est)
        em = sum(e["minutes"] for e in est)
        rel = abs(eg - grams) / grams if grams > 0 else float("inf")
        if not rel <= a.max_filament_rel:
            problems.append(f"filament estimate {eg:.1f} g vs G-code {grams:.1f} g "
                            f"({100 * rel:.1f} % off)")
        line = (f"{path}: PrusaSlicer {len(heights)} layers of {lh:g} mm, moves "
                f"({x0:.1f}, {y0:.1f})–({x1:.1f}, {y1:.1f}) on {bed[0]}×{bed[1]}; filament "
                f"{grams:.1f} g (estimate {eg:.1f} g, {100 * (eg - grams) / grams:+.1f} %), time "
                f"{t:.0f} min (estimate {em:.0f} min, {100 * (em - t) / t:+.1f} %)")
        if a.keep:
            os.makedirs(a.keep, exist_ok=True)
            shutil.copy(gcode, a.keep)
    elif r.returncode == 0:
        problems.append("no G-code written")
    report(line, problems)


def check_lego(d):
    plan = json.load(open(os.path.join(d, "lego", "plan.json")))
    want = collections.Counter()
    for name, n in plan["parts"]:
        if name in NUMBERS:
            want[NUMBERS[name]] += n
    # The independent reader: ldraw-to-scad's converter, line by line (it needs no part library
    # for that); count the part references it emits.
    from ldraw_to_scad.ldrawconverter import LDrawConverter
    conv = LDrawConverter.__new__(LDrawConverter)
    conv.settings = {"commented": False}
    conv.filedep = (set(), set())
    got = collections.Counter()
    problems = []
    with open(os.path.join(d, "lego", "body.ldr"), encoding="utf-8") as f:
        for line in f:
            for out in conv.convert_line(line):
                m = re.match(r"^\s*\[1,(\d+),(.*), ldraw_lib__(\w+)\(\)\],$", out)
                if m:
                    got[m.group(3)] += 1
                    if m.group(1) != "0":
                        problems.append(f"colour {m.group(1)} (not black)")
    if got != want:
        problems.append(f"body.ldr {dict(got)} vs plan.json {dict(want)}")
    deps = {x.split(".")[0] for x in conv.get_deps()}
    if deps != set(want):
        problems.append(f"parts referenced {sorted(deps)} vs {sorted(want)}")
    xml = ET.parse(os.path.join(d, "lego", "bricklink.xml")).getroot()
    bl = collections.Counter()
    for item in xml.iter("ITEM"):
        bl[item.findtext("ITEMID")] += int(item.findtext("MINQTY"))
        if item.findtext("COLOR") != "11":
            problems.append(f"BrickLink colour {item.findtext('COLOR')}")
    if bl != want:
        problems.append(f"bricklink.xml {dict(bl)} vs plan.json {dict(want)}")
    mount = plan.get("mount")
    if plan.get("led_panel_mm") and not mount:
        problems.append("a panel and no mount")
    if mount:
        beams = [b for b in plan["bricks"] if b["bottom_mm"] >= plan["wall_top_mm"] - 1e-6]
        if not beams or min(b["bottom_mm"] for b in beams) != plan["wall_top_mm"]:
            problems.append("the cross-beams do not rest on the wall's top")
    report(f"{d}/lego: ldraw-to-scad reads {sum(got.values())} parts of {len(got)} kinds; "
           f"bricklink.xml {sum(bl.values())}; plan.json {sum(want.values())}", problems)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("export_dir")
    ap.add_argument("--timeout", type=float, default=300)
    ap.add_argument("--keep")
    ap.add_argument("--max-filament-rel", type=float, default=0.15)
    a = ap.parse_args()
    summary = json.load(open(os.path.join(a.export_dir, "export.json")))
    check_lego(a.export_dir)
    pp = summary.get("print")
    if pp is None:
        print(f"{a.export_dir}: no print (film)")
        sys.exit(1 if failures else 0)
    if shutil.which("prusa-slicer") is None:
        print("FAIL prusa-slicer is not installed (run scripts/setup)")
        sys.exit(1)
    plates = pp["plates"]
    total = sum(len(p["placements"]) for p in plates)
    check_3mf(os.path.join(a.export_dir, "print", "layers.3mf"), total, None)
    work = tempfile.mkdtemp()
    for k, plate in enumerate(plates):
        f = "layers.3mf" if len(plates) == 1 else f"plate-{k + 1}.3mf"
        path = os.path.join(a.export_dir, "print", f)
        check_3mf(path, len(plate["placements"]), pp["bed_mm"])
        slice_plate(path, plate, pp, work, a)
    for t in pp["too_big"]:
        print(f"{a.export_dir}: {t['name']} ({t['size_mm'][0]:.1f} × {t['size_mm'][1]:.1f} mm) "
              f"fits no bed: reported, not in the 3MF")
    shutil.rmtree(work, ignore_errors=True)
    sys.exit(1 if failures else 0)


if __name__ == "__main__":
    main()
