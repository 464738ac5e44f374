"""Validate the layer meshes of a `softshadow export` folder (issue 6, item 2).

Usage: validate_meshes.py EXPORT_DIR [--one-body] [--png DIR]

For every layer listed in EXPORT_DIR/export.json (and the LEGO coupon), the STL must be:
  watertight, winding consistent and a volume (trimesh), one body per predicted body
  (split(only_watertight=False)), a valid manifold (manifold3d status() NoError) with the same
  body count from decompose(), volumes agreeing (trimesh, manifold3d and the exporter's),
  no degenerate triangles, no T-junctions (no vertex inside an axis-parallel edge), vertices
  welded (no two distinct vertices closer than 1 µm), and an
  Euler number equal to 2·(C − H) predicted by the exporter from the layer grid.
--one-body additionally requires exactly one body per layer (post-processed designs).
--png DIR writes a top view of each mesh (DIR/layer-NN.png, coupon.png; black = solid).
Prints one line per layer and exits non-zero if any check failed.
"""

import argparse
import json
import os
import sys

import manifold3d
import numpy as np
import trimesh


def top_view(mesh, path, px_per_mm=2.0):
    from PIL import Image, ImageDraw

    lo, hi = mesh.bounds[0], mesh.bounds[1]
    w = int(np.ceil((hi[0] - lo[0]) * px_per_mm)) + 1
    h = int(np.ceil((hi[1] - lo[1]) * px_per_mm)) + 1
    img = Image.new("L", (w, h), 255)
    draw = ImageDraw.Draw(img)
    up = mesh.face_normals[:, 2] > 0.5
    for tri in mesh.triangles[up]:
        pts = [((p[0] - lo[0]) * px_per_mm, (hi[1] - p[1]) * px_per_mm) for p in tri]
        draw.polygon(pts, fill=0)
    img.save(path)


def t_junctions(mesh):
    """Vertices lying strictly inside an axis-parallel edge (the T-junctions that greedy cap
    merging leaves). Watertightness already rules them out; this counts them directly."""
    um = np.round(mesh.vertices * 1000).astype(np.int64)
    edges = mesh.edges_unique
    found = 0
    for a in range(3):
        o = [k for k in range(3) if k != a]
        p, q = um[edges[:, 0]], um[edges[:, 1]]
        along = (p[:, o[0]] == q[:, o[0]]) & (p[:, o[1]] == q[:, o[1]])
        if not along.any():
            continue
        lines = {}
        for v, key in enumerate(map(tuple, um[:, o])):
            lines.setdefault(key, []).append(um[v, a])
        lines = {k: np.sort(np.array(v)) for k, v in lines.items()}
        for e in np.nonzero(along)[0]:
            lo, hi = sorted((p[e, a], q[e, a]))
            pos = lines[tuple(p[e, o])]
            found += np.searchsorted(pos, hi, "left") - np.searchsorted(pos, lo, "right")
    return int(found)


def check_layer(path, info, one_body):
    errors = []
    mesh = trimesh.load_mesh(path, process=True)

    def need(ok, what):
        if not ok:
            errors.append(what)

    need(mesh.is_watertight, "not watertight")
    need(mesh.is_winding_consistent, "winding not consistent")
    need(mesh.is_volume, "not a volume")
    bodies = len(mesh.split(only_watertight=False))
    need(bodies == info["bodies"], f"{bodies} bodies, predicted {info['bodies']}")
    if one_body:
        need(bodies == 1, f"{bodies} bodies, not one")
    areas = mesh.area_faces
    need(areas.min() > 1e-9, f"degenerate triangle (area {areas.min():.3g} mm²)")
    need(len(mesh.faces) == info["triangles"], f"{len(mesh.faces)} triangles, exporter wrote {info['triangles']}")
    # Welded: the exporter's vertex count survives trimesh's merge, and no two vertices are
    # closer than 1 µm.
    need(len(mesh.vertices) == info["vertices"], f"{len(mesh.vertices)} vertices after merge, exporter wrote {info['vertices']}")
    keys = np.round(mesh.vertices * 1000).astype(np.int64)
    need(len(np.unique(keys, axis=0)) == len(keys), "vertices closer than 1 µm")
    tj = t_junctions(mesh)
    need(tj == 0, f"{tj} T-junctions")
    euler = mesh.euler_number
    need(euler == info["euler_number"], f"Euler number {euler}, predicted {info['euler_number']}")

    m = manifold3d.Manifold(manifold3d.Mesh(
        vert_properties=np.asarray(mesh.vertices, dtype=np.float32),
        tri_verts=np.asarray(mesh.faces, dtype=np.uint32)))
    status = m.status()
    need(status == manifold3d.Error.NoError, f"manifold3d status {status}")
    parts = len(m.decompose())
    need(parts == info["bodies"], f"manifold3d decompose() gives {parts} bodies, predicted {info['bodies']}")
    v_tm, v_mf, v_ex = mesh.volume, m.volume(), info["volume_mm3"]
    rel = max(abs(v_tm - v_mf), abs(v_tm - v_ex)) / max(abs(v_tm), 1e-9)
    need(rel < 1e-4, f"volumes disagree: trimesh {v_tm:.3f}, manifold3d {v_mf:.3f}, exporter {v_ex:.3f} mm³")
    line = (f"{os.path.basename(path)}: {len(mesh.faces)} triangles, {bodies} body(ies), "
            f"Euler {euler}, volume {v_tm:.1f} mm³, manifold3d {status.name}")
    return mesh, errors, line


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("export_dir")
    ap.add_argument("--one-body", action="store_true")
    ap.add_argument("--png")
    a = ap.parse_args()
    summary = json.load(open(os.path.join(a.export_dir, "export.json")))
    failed = 0
    entries = summary["layers"] + ([summary["coupon"]] if "coupon" in summary else [])
    for info in entries:
        path = os.path.join(a.export_dir, info["file"])
        mesh, errors, line = check_layer(path, info, a.one_body)
        if errors:
            failed += 1
            print(f"FAIL {line}: " + "; ".join(errors))
        else:
            print(f"ok   {line}")
        if a.png:
            os.makedirs(a.png, exist_ok=True)
            name = os.path.splitext(os.path.basename(info["file"]))[0]
            top_view(mesh, os.path.join(a.png, f"{name}.png"), 8.0 if "layer" not in info else 2.0)
    print(f"{a.export_dir}: {len(entries) - failed} passed, {failed} failed")
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
