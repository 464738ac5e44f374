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
   must lego/bricklink.xml (read with ElementTree). From the reader's placements (position and
   rotation of every part, with each part's size from the table below) and the scene of
   export.json: a panel on a ledge rests on parts — near each of its four edges a part's top
   face lies at the board's underside (1.6 mm above the LED faces, the scene's light height)
   under at least 1 mm of the board's bare margin — no part is inside the board or an LED
   package, and no part's box (studs left out; the unit test counts them) meets the light from
   the LED packages to the screen; cross-beams must lie on the wall's top.
Prints one line per item; exits 1 if any check fails.
"""

import argparse
import collections
import json
import os
import re
import shutil
import sys
import tempfile
import xml.etree.ElementTree as ET

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from slice_stl import gcode_layers, layer_problems, slice_gcode  # noqa: E402

# The plan's part names → numbers (the same table as src/export/lego/parts.rs; the test
# compares counts by number, so a wrong table here fails rather than passes).
NUMBERS = {
    "brick 1×1": "3005", "brick 1×2": "3004", "brick 1×3": "3622", "brick 1×4": "3010",
    "brick 1×6": "3009", "brick 1×8": "3008", "plate 1×1": "3024", "plate 1×2": "3023",
    "plate 1×3": "3623", "plate 1×4": "3710", "plate 1×6": "3666", "plate 1×8": "3460",
    "plate 2×2": "3022", "plate 2×3": "3021", "plate 2×4": "3020", "plate 2×6": "3795",
    "plate 2×8": "3034", "plate 2×10": "3832", "plate 2×12": "2445", "plate 2×16": "4282",
    "brick 1×4 with 4 studs on 1 side": "30414", "tile 1×4": "2431",
}
# Part number → (width, length) in studs and height in LDU (brick 24, plate and tile 8): the
# part's own box, X along its length, Y down from its top face, Z across.
SIZES = {
    "3005": (1, 1, 24), "3004": (1, 2, 24), "3622": (1, 3, 24), "3010": (1, 4, 24),
    "3009": (1, 6, 24), "3008": (1, 8, 24), "3024": (1, 1, 8), "3023": (1, 2, 8),
    "3623": (1, 3, 8), "3710": (1, 4, 8), "3666": (1, 6, 8), "3460": (1, 8, 8),
    "3022": (2, 2, 8), "3021": (2, 3, 8), "3020": (2, 4, 8), "3795": (2, 6, 8),
    "3034": (2, 8, 8), "3832": (2, 10, 8), "2445": (2, 12, 8), "4282": (2, 16, 8),
    "30414": (1, 4, 24), "2431": (1, 4, 8),
}
LED_PACKAGE_MM, LED_HEIGHT_MM = 5.0, 1.6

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
    r, problems = slice_gcode(
        ["prusa-slicer", "--loglevel", "2", "--export-gcode", "-o", gcode, path], a.timeout)
    line = path
    if os.path.exists(gcode):
        heights, extrusions, (x0, y0, x1, y1) = gcode_layers(gcode)
        n, lh = pp["layers_per_part"], pp["layer_height_mm"]
        problems += layer_problems(heights, extrusions, n, lh)
        if abs(n * lh - pp["thickness_mm"]) > 0.01 * pp["thickness_mm"]:
            problems.append(f"{n} × {lh} mm is not the thickness {pp['thickness_mm']} mm")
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
    boxes = []
    with open(os.path.join(d, "lego", "body.ldr"), encoding="utf-8") as f:
        for line in f:
            for out in conv.convert_line(line):
                m = re.match(r"^\s*\[1,(\d+),(.*), ldraw_lib__(\w+)\(\)\],$", out)
                if m:
                    got[m.group(3)] += 1
                    if m.group(3) in SIZES:
                        boxes.append(part_box(m.group(3), [float(v) for v in m.group(2).split(",")]))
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
    if mount and mount["kind"] == "ledge":
        scene = json.load(open(os.path.join(d, "export.json")))["scene"]
        problems += check_ledge(scene, mount, boxes)
    elif mount:
        beams = [b for b in plan["bricks"] if b["bottom_mm"] >= plan["wall_top_mm"] - 1e-6]
        if not beams or min(b["bottom_mm"] for b in beams) != plan["wall_top_mm"]:
            problems.append("the cross-beams do not rest on the wall's top")
    report(f"{d}/lego: ldraw-to-scad reads {sum(got.values())} parts of {len(got)} kinds; "
           f"bricklink.xml {sum(bl.values())}; plan.json {sum(want.values())}", problems)


def part_box(number, m):
    """The lamp-mm box (lo, hi) of a part placed at LDraw position m[0:3] with rotation m[3:12]."""
    w, l, h = SIZES[number]
    pos, rot = m[0:3], m[3:12]
    lo, hi = [float("inf")] * 3, [float("-inf")] * 3
    for cx in (-10 * l, 10 * l):
        for cy in (0, h):
            for cz in (-10 * w, 10 * w):
                g = [pos[r] + rot[3 * r] * cx + rot[3 * r + 1] * cy + rot[3 * r + 2] * cz
                     for r in range(3)]
                # LDraw (X, Y, Z) = 2.5·(x, −z, y).
                p = (g[0] / 2.5, g[2] / 2.5, -g[1] / 2.5)
                lo = [min(a, b) for a, b in zip(lo, p)]
                hi = [max(a, b) for a, b in zip(hi, p)]
    return lo, hi


def meets_light(top, top_z, bottom, lo, hi, eps=1e-9):
    """Whether the box meets the hull of rectangle `top` at top_z and `bottom` at z = 0 (both
    (x0, y0, x1, y1)): its slice at t = (top_z − z)/top_z is top + t·(bottom − top)."""
    t0, t1 = max(0.0, (top_z - hi[2]) / top_z), min(1.0, (top_z - lo[2]) / top_z)
    if t0 >= t1:
        return False
    for a in range(2):
        # slice low edge < box high edge; slice high edge > box low edge: a + b·t > eps.
        for c0, c1 in ((hi[a] - top[a], -(bottom[a] - top[a])),
                       (top[a + 2] - lo[a], bottom[a + 2] - top[a + 2])):
            if abs(c1) < 1e-15:
                if c0 <= eps:
                    return False
            elif c1 > 0:
                t0 = max(t0, (eps - c0) / c1)
            else:
                t1 = min(t1, (eps - c0) / c1)
    return t0 < t1


def check_ledge(scene, mount, boxes):
    g = scene["lights"]["grid"]
    c = g.get("center", [0, 0])
    led_z = g["z"]
    rest = led_z + LED_HEIGHT_MM
    problems = []
    if abs(mount["rest_z_mm"] - rest) > 1e-6:
        problems.append(f"plan rests the board at {mount['rest_z_mm']}, the lights say {rest}")
    board = [c[0] - g["size"][0] / 2, c[1] - g["size"][1] / 2,
             c[0] + g["size"][0] / 2, c[1] + g["size"][1] / 2]
    pitch = [g["size"][a] / g["count"][a] for a in range(2)]
    leds = []
    for i in range(g["count"][0]):
        for j in range(g["count"][1]):
            x = board[0] + (i + 0.5) * pitch[0]
            y = board[1] + (j + 0.5) * pitch[1]
            h = LED_PACKAGE_MM / 2
            leds.append(([x - h, y - h, led_z], [x + h, y + h, rest]))
    hull = [min(l[0][0] for l in leds), min(l[0][1] for l in leds),
            max(l[1][0] for l in leds), max(l[1][1] for l in leds)]
    s = scene["screen"]
    sc = s.get("center", [0, 0])
    screen = [sc[0] - s["size"][0] / 2, sc[1] - s["size"][1] / 2,
              sc[0] + s["size"][0] / 2, sc[1] + s["size"][1] / 2]

    def inside(lo, hi, a, b):
        return all(lo[k] < b[k] - 1e-6 and hi[k] > a[k] + 1e-6 for k in range(3))

    for axis, sign in ((0, -1), (0, 1), (1, -1), (1, 1)):
        edge = board[axis + 2] if sign > 0 else board[axis]
        ok = False
        for lo, hi in boxes:
            under = (lo[0] < board[2] and hi[0] > board[0] and lo[1] < board[3]
                     and hi[1] > board[1])
            depth = edge - lo[axis] if sign > 0 else hi[axis] - edge
            if under and abs(hi[2] - rest) < 1e-6 and depth >= 1.0 - 1e-6:
                ok = True
        if not ok:
            problems.append(f"no part carries the board's {'+-'[sign < 0]}{'xy'[axis]} edge")
    top = [board[0], board[1], rest + 1e-6]
    for lo, hi in boxes:
        if inside(lo, hi, top, [board[2], board[3], led_z + 2.0]):
            problems.append(f"a part {lo}–{hi} is inside the board")
        if any(inside(lo, hi, a, b) for a, b in leds):
            problems.append(f"a part {lo}–{hi} is inside an LED")
        if meets_light(hull, led_z, screen, lo, hi):
            problems.append(f"a part {lo}–{hi} is in the light from the LEDs to the screen")
    return problems[:5]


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
