"""Physical check of an export (issue 6 item 6, issue 10 item 4): cast rays through the exported
STL meshes, placed at their layer heights, and compare with the renderer's prediction.

Usage: raycast_check.py DESIGN_DIR EXPORT_DIR [--housing model|lego|none] [--render R.png]
       [--light-step N] [--png OUT.png] [--json OUT.json]
       [--min-psnr DB] [--min-psnr-render DB] [--max-mean-rel R] [--max-target-gap DB]

Each STL is printed flat (z from 0 to its thickness); it is placed with its bottom at the
layer's z (the LEGO convention: a sheet rests on its course). A ray from a light to a pixel
centre is stopped by any triangle it meets, and by the housing chosen with --housing:

- `model` (the default, issue 6's check of the mesh geometry): the renderer's `outside: blocked`
  assumption, i.e. everything beyond each layer's frame at its mid-plane is opaque;
- `lego`: only the real LEGO body, the wall of EXPORT_DIR/lego/plan.json (inner rectangle
  `body_inner_mm` round `body_center_mm`, solid from the screen up to `wall_top_mm`; the tabs fill
  its gaps): a ray is stopped where it would pass through the wall;
- `none`: nothing but the meshes.

`lego` and `none` never use the model's own assumption, so light leaking past a frame shows.

Figures printed (and written with --json):
- cast vs ideal: the plane model of docs/format.md ("Physical brightness"), computed here with numpy for the
  same lights (with --light-step 1 and a scene without a `build` section it is checked to equal
  EXPORT_DIR/shadow.png exactly);
- cast vs render: with --render, the picture of `softshadow render --design DESIGN_DIR` (the
  engine's prediction, which models the scene's build once the engine does) — PSNR and mean
  brightness, and the largest excess of the cast over the render (light leaking round layers);
- both vs the design's target, and the PSNR the design itself reports (design.json metrics).

Pass thresholds (each optional; the check fails when one is missed):
--min-psnr (cast vs ideal), --min-psnr-render (cast vs render), --max-mean-rel (|mean cast −
mean render| ≤ R × mean render), --max-target-gap (|cast's PSNR vs target − the design's reported PSNR|
≤ DB). --light-step N uses every N-th light in each direction of a light grid (fewer rays; then
the render comparison is approximate and is refused with thresholds). --png writes
ideal | [render |] cast [| target] side by side.
"""

import argparse
import json
import math
import os
import sys
import time

import numpy as np
import trimesh
from PIL import Image


def axes(n, size, center):
    return center - size / 2 + (np.arange(n) + 0.5) * size / n


def lights_of(scene, step):
    """The light points and each one's weight: with the scene's `light_model`, every emitter
    sampled n x n over its square (or the samples inside its disc), from docs/format.md's
    definition, independently of the engine's tables."""
    lg = scene["lights"]
    if "grid" in lg:
        g = lg["grid"]
        xs = axes(g["count"][0], g["size"][0], g["center"][0])
        ys = axes(g["count"][1], g["size"][1], g["center"][1])[::-1]  # row 0 at +y
        pts = [(x, y, g["z"]) for y in ys[::step] for x in xs[::step]]
    else:
        pts = [tuple(p) for p in lg["points"][::step]]
    emitter = (scene.get("light_model") or {}).get("emitter")
    if not emitter:
        return np.array(pts, dtype=np.float64), np.ones(len(pts))
    k = emitter.get("samples", 2)
    size = emitter["size"]
    offs = [((i + 0.5) / k - 0.5) * size for i in range(k)]
    sub = [(dx, dy) for dy in offs for dx in offs]
    if emitter["shape"] == "disc":
        sub = [(dx, dy) for dx, dy in sub if dx * dx + dy * dy <= (size / 2) ** 2] or [(0.0, 0.0)]
    out = [(x + dx, y + dy, z) for (x, y, z) in pts for dx, dy in sub]
    return np.array(out, dtype=np.float64), np.full(len(out), 1.0 / len(sub))


def ray_weights(scene, pix, l):
    """Each ray's radiometric weight from light point l to the pixels `pix` (N x 3): the
    emission profile cos^n of the angle off straight down and, with falloff, the screen's
    cos / r^2; 1 for ideal points."""
    m = scene.get("light_model")
    if not m:
        return np.ones(len(pix))
    d = l[None, :] - pix
    r2 = np.sum(d * d, axis=1)
    c = d[:, 2] / np.sqrt(r2)
    prof = m.get("profile", "isotropic")
    if prof == "isotropic":
        n = 0.0
    elif prof == "lambertian":
        n = 1.0
    else:
        n = math.log(0.5) / math.log(math.cos(math.radians(prof["beam_angle"] / 2)))
    w = c ** n
    if m.get("falloff", False):
        w = w * c / r2
    return w


def flat_pixels(scene):
    xs, ys = pixel_centres(scene)
    px, py = np.meshgrid(xs, ys)
    return np.stack([px.ravel(), py.ravel(), np.zeros(px.size)], axis=1)


def brightest(scene, lights, base):
    """The brightest value any pixel can get (no layers): the divisor of brightness."""
    pix = flat_pixels(scene)
    total = np.zeros(len(pix))
    for l, b in zip(lights, base):
        total += b * ray_weights(scene, pix, l)
    return float(total.max())


def pixel_centres(scene):
    s = scene["screen"]
    nx, ny = s["pixels"]
    c = s.get("center", [0.0, 0.0])
    xs = c[0] - s["size"][0] / 2 + (np.arange(nx) + 0.5) * s["size"][0] / nx
    ys = c[1] + s["size"][1] / 2 - (np.arange(ny) + 0.5) * s["size"][1] / ny
    return xs, ys


def ideal(scene, grids, lights, base):
    """Lit sums of the plane model, separable in x and y for each light."""
    xs, ys = pixel_centres(scene)
    lit = np.zeros((len(ys), len(xs)), dtype=np.float64)
    pix = flat_pixels(scene)
    open_outside = scene.get("outside", "blocked") == "open"
    for l, b in zip(lights, base):
        ok = np.ones_like(lit, dtype=bool)
        for layer, grid in zip(scene["layers"], grids):
            z = layer["z"]
            cx = xs + (l[0] - xs) * (z / l[2])
            cy = ys + (l[1] - ys) * (z / l[2])
            w, h = layer["size"]
            nc, nr = layer["cells"]
            centre = layer.get("center", [0.0, 0.0])
            u = (cx - (centre[0] - w / 2)) * nc / w
            v = ((centre[1] + h / 2) - cy) * nr / h
            cu = np.floor(u).astype(np.int64)
            rv = np.floor(v).astype(np.int64)
            inx = (u >= 0) & (u < nc)
            iny = (v >= 0) & (v < nr)
            blk = grid[np.clip(rv, 0, nr - 1)[:, None], np.clip(cu, 0, nc - 1)[None, :]]
            inside = iny[:, None] & inx[None, :]
            ok &= np.where(inside, ~blk, open_outside)
        lit += ok * (b * ray_weights(scene, pix, l)).reshape(lit.shape)
    return lit


def crossing(pix, l, z):
    """Where the rays from light l to the pixels cross the plane z (x and y arrays)."""
    s = z / l[2]
    return pix[:, 0] + (l[0] - pix[:, 0]) * s, pix[:, 1] + (l[1] - pix[:, 1]) * s


def cast(scene, meshes, housing, lights, base):
    """Lit counts with rays through the placed meshes and the chosen housing.

    housing: ("model", [frame rects], thickness) | ("lego", (x0, y0, x1, y1), wall_top) |
    ("none",)."""
    xs, ys = pixel_centres(scene)
    px, py = np.meshgrid(xs, ys)
    pix = np.stack([px.ravel(), py.ravel(), np.zeros(px.size)], axis=1)
    placed = []
    for layer, m in zip(scene["layers"], meshes):
        m = m.copy()
        m.apply_translation([0, 0, layer["z"]])
        placed.append(m)
    scene_mesh = trimesh.util.concatenate(placed)
    ray = scene_mesh.ray
    lit = np.zeros(len(pix), dtype=np.float64)
    kind = housing[0]
    for l, b in zip(lights, base):
        d = pix - l
        ok = ~ray.intersects_any(np.repeat(l[None, :], len(pix), axis=0), d)
        if kind == "model":
            for layer, r in zip(scene["layers"], housing[1]):
                cx, cy = crossing(pix, l, layer["z"] + housing[2] / 2)
                ok &= (cx > r[0]) & (cx < r[2]) & (cy > r[1]) & (cy < r[3])
        elif kind == "lego":
            # The wall's inside is a box from z = 0 to the wall's top: convex, so a segment
            # whose ends (the pixel, and the ray at the top or at the light, whichever is lower)
            # lie inside stays inside; any other ray goes through the wall.
            (x0, y0, x1, y1), top = housing[1], housing[2]
            for x, y in (crossing(pix, l, min(top, l[2])), (pix[:, 0], pix[:, 1])):
                ok &= (x > x0) & (x < x1) & (y > y0) & (y < y1)
        lit += ok * b * ray_weights(scene, pix, l)
    return lit.reshape(len(ys), len(xs))


def psnr(a, b):
    mse = float(np.mean((a - b) ** 2))
    return 99.0 if mse <= 1e-10 else min(99.0, 10 * np.log10(1.0 / mse))


def srgb_encode(v):
    """Linear light -> sRGB-encoded value (IEC 61966-2-1), as softshadow's colour module."""
    v = np.clip(v, 0.0, 1.0)
    return np.where(v <= 0.0031308, v * 12.92, 1.055 * np.power(v, 1 / 2.4) - 0.055)


def srgb_decode(v):
    v = np.clip(v, 0.0, 1.0)
    return np.where(v <= 0.04045, v / 12.92, np.power((v + 0.055) / 1.055, 2.4))


def to_gray8(v):
    """The 8-bit levels of the renderer's shadow PNGs: round(255·srgb(v)) with halves away
    from zero (numpy's round would take halves to even)."""
    x = srgb_encode(v) * 255.0
    r = np.trunc(x)
    return (r + ((x - r) >= 0.5)).astype(np.uint8)


def levels(path):
    return np.asarray(Image.open(path).convert("L")).astype(np.float64) / 255.0


def light(path):
    """A shadow PNG (sRGB-encoded) as linear light."""
    return srgb_decode(levels(path))


def target_light(path, design):
    """A design's target.png as linear light: its provenance's gamma ("srgb" or a power;
    absent in designs made before colour management, whose targets are linear)."""
    g = design.get("provenance", {}).get("gamma", 1.0)
    v = levels(path)
    return srgb_decode(v) if g == "srgb" else np.power(v, float(g))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("design_dir")
    ap.add_argument("export_dir")
    ap.add_argument("--housing", choices=["model", "lego", "none"], default="model")
    ap.add_argument("--render", help="softshadow render --design DESIGN_DIR output (PNG)")
    ap.add_argument("--light-step", type=int, default=1)
    ap.add_argument("--png")
    ap.add_argument("--json")
    ap.add_argument("--min-psnr", type=float)
    ap.add_argument("--min-psnr-render", type=float)
    ap.add_argument("--max-mean-rel", type=float)
    ap.add_argument("--max-target-gap", type=float)
    a = ap.parse_args()
    summary = json.load(open(os.path.join(a.export_dir, "export.json")))
    design = json.load(open(os.path.join(a.design_dir, "design.json")))
    scene = summary["scene"]
    if [l["z"] for l in scene["layers"]] != [l["z"] for l in design["scene"]["layers"]]:
        print(f"note: the export moved the layers (--lego snapping) from the design's heights; "
              f"the render of the design is at the design's heights")
    grids = [np.asarray(Image.open(os.path.join(a.design_dir, p)).convert("L")) < 128
             for p in design["layers"]]
    opts = dict(summary["options"])
    # What was printed: the export's options, or (an export that takes them from the design's
    # build) the scene's printed build.
    printed = (scene.get("build") or {}).get("printed") or {}
    opts.setdefault("thickness_mm", printed.get("thickness"))
    opts.setdefault("growth_mm", printed.get("growth"))
    t0 = time.time()
    lights, base = lights_of(scene, a.light_step)
    n = len(lights)
    # Brightness is lit / scale: the light count for ideal points, the brightest pixel with no
    # layers under a light model (docs/lights.md).
    scale = brightest(scene, lights, base) if scene.get("light_model") else float(n)
    ideal_lit = ideal(scene, grids, lights, base)
    if a.light_step == 1 and "build" not in scene:
        ref = np.asarray(Image.open(os.path.join(a.export_dir, summary["shadow"])).convert("L"))
        mine = to_gray8(ideal_lit / scale)
        if not np.array_equal(mine, ref):
            print(f"FAIL ideal plane model differs from {summary['shadow']} "
                  f"at {(mine != ref).sum()} pixels")
            sys.exit(1)
    meshes, rects = [], []
    fw = opts["frame_width_mm"]
    for info, layer in zip(summary["layers"], scene["layers"]):
        meshes.append(trimesh.load_mesh(os.path.join(a.export_dir, info["file"])))
        w, h = layer["size"]
        cx, cy = layer.get("center", [0.0, 0.0])
        rects.append((cx - w / 2 - fw, cy - h / 2 - fw, cx + w / 2 + fw, cy + h / 2 + fw))
    if a.housing == "model":
        housing = ("model", rects, opts["thickness_mm"])
    elif a.housing == "lego":
        plan = json.load(open(os.path.join(a.export_dir, "lego", "plan.json")))
        (bx, by), (iw, ih) = plan["body_center_mm"], plan["body_inner_mm"]
        housing = ("lego", (bx - iw / 2, by - ih / 2, bx + iw / 2, by + ih / 2),
                   plan["wall_top_mm"])
    else:
        housing = ("none",)
    cast_lit = cast(scene, meshes, housing, lights, base)
    cast_img, ideal_img = cast_lit / scale, ideal_lit / scale
    engine = type(meshes[0].ray).__module__.split(".")[-1]
    fig = {
        "export_dir": a.export_dir,
        "lights": n,
        "pixels": int(ideal_lit.size),
        "housing": a.housing,
        "ray_engine": engine,
        "thickness_mm": opts["thickness_mm"],
        "growth_mm": opts["growth_mm"],
        "psnr_cast_vs_ideal_db": psnr(cast_img, ideal_img),
        "mean_ideal": float(ideal_img.mean()),
        "mean_cast": float(cast_img.mean()),
    }
    print(f"{a.export_dir}: {n} lights, {ideal_lit.size} pixels, housing {a.housing}, ray engine "
          f"{engine}, thickness {opts['thickness_mm']} mm, growth {opts['growth_mm']} mm: "
          f"PSNR cast vs ideal {fig['psnr_cast_vs_ideal_db']:.2f} dB, mean brightness ideal "
          f"{fig['mean_ideal']:.4f}, cast {fig['mean_cast']:.4f} ({time.time() - t0:.1f} s)")
    panels = [ideal_img]
    render_img = None
    if a.render:
        render_img = light(a.render)
        if render_img.shape != cast_img.shape:
            print(f"FAIL {a.render} is {render_img.shape[1]}×{render_img.shape[0]} pixels, the "
                  f"screen {cast_img.shape[1]}×{cast_img.shape[0]}")
            sys.exit(1)
        excess = cast_img - render_img
        fig.update({
            "psnr_cast_vs_render_db": psnr(cast_img, render_img),
            "mean_render": float(render_img.mean()),
            "mean_cast_minus_render": float(excess.mean()),
            "max_cast_minus_render": float(excess.max()),
            "min_cast_minus_render": float(excess.min()),
        })
        print(f"  vs render: PSNR cast vs render {fig['psnr_cast_vs_render_db']:.2f} dB, mean "
              f"brightness render {fig['mean_render']:.4f} -> cast {fig['mean_cast']:.4f} "
              f"({fig['mean_cast_minus_render']:+.4f}; per pixel {fig['min_cast_minus_render']:+.3f}"
              f" … {fig['max_cast_minus_render']:+.3f})")
        panels.append(render_img)
    panels.append(cast_img)
    target = design.get("target")
    if target:
        t = target_light(os.path.join(a.design_dir, target), design)
        fig["psnr_ideal_vs_target_db"] = psnr(ideal_img, t)
        fig["psnr_cast_vs_target_db"] = psnr(cast_img, t)
        reported = (design.get("metrics") or {}).get("psnr_db")
        fig["psnr_design_reports_db"] = reported
        line = (f"  vs target: ideal {fig['psnr_ideal_vs_target_db']:.2f} dB, cast "
                f"{fig['psnr_cast_vs_target_db']:.2f} dB")
        if render_img is not None:
            fig["psnr_render_vs_target_db"] = psnr(render_img, t)
            line += f", render {fig['psnr_render_vs_target_db']:.2f} dB"
        if reported is not None:
            line += f"; the design reports {reported:.2f} dB"
        print(line)
        panels.append(t)
    if a.png:
        both = np.concatenate(panels, axis=1)
        Image.fromarray(to_gray8(both), "L").save(a.png)
    if a.json:
        with open(a.json + ".tmp", "w") as f:
            json.dump(fig, f, indent=1)
            f.write("\n")
        os.replace(a.json + ".tmp", a.json)

    failures = []
    p = fig["psnr_cast_vs_ideal_db"]
    if a.min_psnr is not None and not p >= a.min_psnr:
        failures.append(f"PSNR cast vs ideal {p:.2f} dB below {a.min_psnr} dB")
    wants_render = a.min_psnr_render is not None or a.max_mean_rel is not None
    if wants_render and render_img is None:
        failures.append("--min-psnr-render and --max-mean-rel need --render")
    if wants_render and a.light_step != 1:
        failures.append("render thresholds need every light (--light-step 1)")
    if render_img is not None and a.min_psnr_render is not None:
        p = fig["psnr_cast_vs_render_db"]
        if not p >= a.min_psnr_render:
            failures.append(f"PSNR cast vs render {p:.2f} dB below {a.min_psnr_render} dB")
    if render_img is not None and a.max_mean_rel is not None:
        d = abs(fig["mean_cast"] - fig["mean_render"])
        if not d <= a.max_mean_rel * fig["mean_render"]:
            failures.append(f"mean brightness cast vs render differs by {d:.4f}, more than "
                            f"{a.max_mean_rel} × {fig['mean_render']:.4f}")
    if a.max_target_gap is not None:
        reported = fig.get("psnr_design_reports_db")
        if reported is None:
            failures.append("--max-target-gap needs a design with a target and metrics")
        else:
            gap = fig["psnr_cast_vs_target_db"] - reported
            if not abs(gap) <= a.max_target_gap:
                failures.append(f"cast vs target is {gap:+.2f} dB from the design's "
                                f"{reported:.2f} dB (allowed ±{a.max_target_gap} dB)")
    for f in failures:
        print(f"FAIL {f}")
    if failures:
        sys.exit(1)


if __name__ == "__main__":
    main()
