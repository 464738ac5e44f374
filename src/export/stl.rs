//! Binary STL output of a [`TriMesh`] through `stl_io`, with normals computed from the winding
//! (stl_io writes whatever normal it is given).

use std::io::Write;

use super::TriMesh;

/// Write `mesh` as binary STL.
pub fn write_stl(mesh: &TriMesh, w: &mut impl Write) -> std::io::Result<()> {
    let tris = mesh.triangles.iter().map(|t| {
        let [a, b, c] = t.map(|i| mesh.vertices[i as usize]);
        let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
        let v = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
        let n = [
            u[1] * v[2] - u[2] * v[1],
            u[2] * v[0] - u[0] * v[2],
            u[0] * v[1] - u[1] * v[0],
        ];
        let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        let n = if len > 0.0 {
            n.map(|x| (x / len) as f32)
        } else {
            [0.0; 3]
        };
        stl_io::Triangle {
            normal: stl_io::Normal::new(n),
            vertices: [a, b, c].map(|p| stl_io::Vertex::new(p.map(|x| x as f32))),
        }
    });
    stl_io::write_stl(w, tris)
}

/// The binary STL bytes of `mesh`.
pub fn stl_bytes(mesh: &TriMesh) -> Vec<u8> {
    let mut out = Vec::with_capacity(84 + 50 * mesh.triangles.len());
    write_stl(mesh, &mut out).expect("writing into a Vec cannot fail");
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_triangle_has_exact_bytes() {
        let mesh = TriMesh {
            vertices: vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
            triangles: vec![[0, 1, 2]],
        };
        let b = stl_bytes(&mesh);
        assert_eq!(b.len(), 84 + 50);
        assert_eq!(&b[80..84], &1u32.to_le_bytes());
        // Normal +z, then the three vertices, as little-endian f32.
        let f = |o: usize| f32::from_le_bytes(b[o..o + 4].try_into().unwrap());
        assert_eq!([f(84), f(88), f(92)], [0.0, 0.0, 1.0]);
        assert_eq!([f(96 + 12), f(100 + 12)], [1.0, 0.0]);
        assert_eq!(&b[132..134], &[0, 0]);
    }
}

/// One exported layer: its mesh, its STL bytes and its topology counted on the cell grid.
#[derive(Debug, Clone)]
pub struct StlLayer {
    pub layer: usize,
    pub mesh: super::mesh::LayerMesh,
    pub topology: super::mesh::Topology,
    pub stl: Vec<u8>,
}

/// Mesh every layer of a scene (in parallel) with the frame and tabs of the LEGO body.
/// `opts` must have passed [`super::ExportOptions::check`] for `scene`.
pub fn layers(
    scene: &crate::scene::Scene,
    grids: &[crate::grid::LayerGrid],
    opts: &super::ExportOptions,
) -> Result<Vec<StlLayer>, super::ExportError> {
    use rayon::prelude::*;
    let body = super::lego::Body::for_scene(scene, opts);
    (0..scene.layers.len())
        .into_par_iter()
        .map(|k| {
            let fp = super::frame::footprint(scene, k, &body, opts);
            let mesh = super::mesh::layer_mesh(&scene.layers[k], &grids[k], &fp, opts)?;
            let topology = super::mesh::topology(&grids[k], fp.holes.len());
            let stl = stl_bytes(&mesh.mesh);
            Ok(StlLayer {
                layer: k,
                mesh,
                topology,
                stl,
            })
        })
        .collect()
}
