use super::*;
use crate::scene::preset;

#[test]
fn layer_height_divides_the_thickness() {
    assert_eq!(layer_height(1.2).unwrap(), (0.2, 6));
    assert_eq!(layer_height(1.0).unwrap(), (0.2, 5));
    assert_eq!(layer_height(0.77).unwrap(), (0.11, 7));
    assert_eq!(layer_height(100.0).unwrap(), (0.2, 500));
    // No 0.01 mm step makes 1.234 exactly: 4 × 0.31 = 1.24 is within 1 %.
    let (h, n) = layer_height(1.234).unwrap();
    assert!(((h * n as f64) - 1.234).abs() / 1.234 <= LAYER_TOLERANCE);
    for t in [0.04, 0.01, 0.057, 0.123] {
        let e = layer_height(t).unwrap_err().to_string();
        assert!(e.contains("no layer height"), "{t}: {e}");
    }
}

#[test]
fn bed_parses_and_refuses_nonsense() {
    assert_eq!(
        "250x210".parse::<Bed>().unwrap(),
        Bed {
            width_mm: 250.0,
            depth_mm: 210.0
        }
    );
    for s in ["250", "ax2", "0x10", "-5x10", "nanx10", "1e9x10"] {
        assert!(s.parse::<Bed>().is_err(), "{s}");
    }
}

fn part(name: &str, w: f64, h: f64) -> Part {
    Part {
        name: name.into(),
        layer: Some(0),
        size_mm: [w, h],
    }
}

#[test]
fn packing_keeps_parts_on_the_bed_apart_and_turns_what_only_fits_turned() {
    let bed = Bed::default();
    let parts = vec![
        part("a", 208.0, 208.0),
        part("b", 100.0, 100.0),
        part("c", 100.0, 100.0),
        part("d", 40.0, 12.0),
        part("e", 300.0, 10.0),
        part("f", 200.0, 240.0),
    ];
    let (plates, too_big) = pack::pack(&parts, &bed);
    assert_eq!(too_big.len(), 1);
    assert_eq!(too_big[0].name, "e");
    let placed: usize = plates.iter().map(|p| p.placements.len()).sum();
    assert_eq!(placed, 5);
    for pl in &plates {
        for (i, a) in pl.placements.iter().enumerate() {
            assert!(a.x_mm >= -1e-9 && a.y_mm >= -1e-9);
            assert!(a.x_mm + a.size_mm[0] <= bed.width_mm + 1e-6);
            assert!(a.y_mm + a.size_mm[1] <= bed.depth_mm + 1e-6);
            for b in &pl.placements[i + 1..] {
                let apart = a.x_mm + a.size_mm[0] + pack::SPACING_MM <= b.x_mm + 1e-6
                    || b.x_mm + b.size_mm[0] + pack::SPACING_MM <= a.x_mm + 1e-6
                    || a.y_mm + a.size_mm[1] + pack::SPACING_MM <= b.y_mm + 1e-6
                    || b.y_mm + b.size_mm[1] + pack::SPACING_MM <= a.y_mm + 1e-6;
                assert!(apart, "{} and {} overlap", a.name, b.name);
            }
        }
    }
    // f (200 × 240) fits only turned.
    let f = plates
        .iter()
        .flat_map(|p| &p.placements)
        .find(|p| p.name == "f")
        .unwrap();
    assert!(f.rotated && f.size_mm == [240.0, 200.0]);
    // The 40 × 12 coupon goes beside the 208 mm layer, turned, not on a plate of its own.
    let a_plate = plates
        .iter()
        .find(|p| p.placements.iter().any(|q| q.name == "a"))
        .unwrap();
    assert!(a_plate.placements.iter().any(|q| q.name == "d"));
}

#[test]
fn the_lamp_prints_on_a_250_by_210_bed_and_a_tiny_bed_is_refused() {
    let scene = preset("lego-lamp").unwrap();
    let opts = ExportOptions::default();
    check(&scene, &opts, Some(&Bed::default())).unwrap();
    for p in parts(&scene, &opts) {
        assert!(pack::fits(p.size_mm, &Bed::default()), "{}", p.name);
    }
    let tiny = Bed {
        width_mm: 150.0,
        depth_mm: 150.0,
    };
    let e = check(&scene, &opts, Some(&tiny)).unwrap_err().to_string();
    // Not given, the bed only reports what does not fit.
    check(&scene, &opts, None).unwrap();
    assert!(e.contains("no layer fits"), "{e}");
}

#[test]
fn the_3mf_is_a_zip_with_the_model_and_the_settings_and_repeats_byte_for_byte() {
    let scene = preset("lego-lamp").unwrap();
    let opts = ExportOptions::default();
    let cube = TriMesh {
        vertices: vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 1.2],
        ],
        triangles: vec![[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]],
    };
    let meshes = vec![cube; scene.layers.len() + 1];
    let (plan, files) = super::plan(&scene, &opts, &Bed::default(), &meshes).unwrap();
    let (plan2, files2) = super::plan(&scene, &opts, &Bed::default(), &meshes).unwrap();
    assert_eq!(plan, plan2);
    assert_eq!(files, files2);
    // Three 208 mm layers: a plate each, the coupon beside one of them.
    assert_eq!(plan.plates.len(), 3);
    assert_eq!(files.len(), 4);
    assert_eq!(plan.layers_per_part, 6);
    let bytes = &files[0].1;
    assert_eq!(&bytes[..2], b"PK");
    let mut zip = zip::ZipArchive::new(std::io::Cursor::new(bytes.clone())).unwrap();
    let mut read = |name: &str| {
        use std::io::Read;
        let mut s = String::new();
        zip.by_name(name).unwrap().read_to_string(&mut s).unwrap();
        s
    };
    let cfg = read("Metadata/Slic3r_PE.config");
    for line in [
        "; layer_height = 0.2",
        "; first_layer_height = 0.2",
        "; fill_density = 100%",
        "; support_material = 0",
        "; bed_shape = 0x0,250x0,250x210,0x210",
    ] {
        assert!(cfg.contains(line), "{line}");
    }
    let model = read("3D/3dmodel.model");
    assert!(model.contains("unit=\"millimeter\""));
    assert_eq!(model.matches("<object ").count(), 4);
    assert_eq!(model.matches("<item ").count(), 4);
    assert!(model.contains("layer-00 z=64.0mm top, nearest the lights"));
}
