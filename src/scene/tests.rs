use super::*;

#[test]
fn spec_example_parses_and_fills_defaults() {
    let s = Scene::from_json(&preset("paper-fig10").unwrap().to_json()).unwrap();
    assert_eq!(s.layers.len(), 3);
    assert_eq!(s.light_count(), 4096);
    assert_eq!(s.outside, Outside::Blocked);
}

#[test]
fn refuses_layer_at_light() {
    let mut s = preset("small").unwrap();
    s.layers[1].z = 1200.0;
    let e = Scene::new(s).unwrap_err().to_string();
    assert!(
        e.contains("layers[1].z") && e.contains("below every light"),
        "{e}"
    );
}

#[test]
fn refuses_unknown_field() {
    let text =
        preset("small")
            .unwrap()
            .to_json()
            .replacen("\"outside\"", "\"colour\": 1, \"outside\"", 1);
    let e = Scene::from_json(&text).unwrap_err().to_string();
    assert!(e.contains("unknown field"), "{e}");
}

#[test]
fn cell_lookup_matches_spec_corners() {
    let l = Layer {
        z: 1.0,
        size: [10.0, 20.0],
        cells: [10, 10],
        center: [0.0, 0.0],
    };
    assert_eq!(l.cell_at(-5.0, 10.0), Some((0, 0)));
    assert_eq!(l.cell_at(4.999, -9.999), Some((9, 9)));
    assert_eq!(l.cell_at(5.0, 0.0), None);
    assert_eq!(l.cell_at(0.0, 10.001), None);
}
