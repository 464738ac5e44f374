use super::*;
use crate::scene::preset;

#[test]
fn round_trip_through_a_folder() {
    let scene = preset("small").unwrap();
    let mut layers: Vec<LayerGrid> = scene.layers.iter().map(LayerGrid::open_for).collect();
    layers[1].set(3, 4, true);
    let target = Some(vec![0.5; scene.pixel_count()]);
    let d = Design::binary(scene.clone(), layers, target);
    let r = Renderer::new(&scene);
    let tmp = tempfile::tempdir().unwrap();
    d.to_files(&r).commit(tmp.path()).unwrap();
    let back = read_design(&tmp.path().join("design.json")).unwrap();
    assert_eq!(back.layers, d.layers);
    assert_eq!(
        back.target,
        d.target
            .map(|t| t.iter().map(|x| (x * 255.0f64).round() / 255.0).collect())
    );
    assert_eq!(back.scene, scene);
}

#[test]
fn the_target_is_stored_encoded_and_older_designs_read_as_linear() {
    use crate::colour::srgb_to_linear;
    let scene = preset("small").unwrap();
    let n = scene.pixel_count();
    let layers: Vec<LayerGrid> = scene.layers.iter().map(LayerGrid::open_for).collect();
    let level = |i: usize| (i % 256) as f64 / 255.0;
    let target: Vec<f64> = (0..n).map(|i| srgb_to_linear(level(i))).collect();
    let mut d = Design::binary(scene.clone(), layers, Some(target.clone()));
    d.provenance.insert(GAMMA_KEY.into(), "srgb".into());
    assert_eq!(d.target_transfer(), Transfer::Srgb);
    let r = Renderer::new(&scene);
    let tmp = tempfile::tempdir().unwrap();
    d.to_files(&r).commit(tmp.path()).unwrap();
    let back = read_design(tmp.path()).unwrap();
    assert_eq!(
        back.target.as_ref(),
        Some(&target),
        "exactly what was optimised for"
    );
    let stored = std::fs::read(tmp.path().join("target.png")).unwrap();
    let (_, _, v) = imageio::decode_gray(&stored, "t").unwrap();
    assert!(
        (0..n).all(|i| (v[i] - level(i)).abs() < 1e-9),
        "stored encoded"
    );

    // A design without the key (made before colour management): target.png is linear.
    let mut json: Value =
        serde_json::from_slice(&std::fs::read(tmp.path().join("design.json")).unwrap()).unwrap();
    json["provenance"]
        .as_object_mut()
        .unwrap()
        .remove(GAMMA_KEY);
    std::fs::write(tmp.path().join("design.json"), json.to_string()).unwrap();
    let old = read_design(tmp.path()).unwrap();
    assert_eq!(old.target_transfer(), Transfer::Gamma(1.0));
    let t = old.target.unwrap();
    assert!(
        (0..n).all(|i| (t[i] - level(i)).abs() < 1e-9),
        "read as linear"
    );

    json["provenance"][GAMMA_KEY] = "sRGB-ish".into();
    std::fs::write(tmp.path().join("design.json"), json.to_string()).unwrap();
    let e = read_design(tmp.path()).unwrap_err().to_string();
    assert!(e.contains("provenance.gamma"), "{e}");
}

#[test]
fn version_2_carries_the_build_and_version_1_still_reads() {
    let scene = preset("lego-lamp").unwrap();
    assert!(scene.build.is_some());
    let layers = scene.layers.iter().map(LayerGrid::open_for).collect();
    let d = Design::binary(scene.clone(), layers, None);
    let tmp = tempfile::tempdir().unwrap();
    d.to_files(&Renderer::new(&scene))
        .commit(tmp.path())
        .unwrap();
    let text = std::fs::read_to_string(tmp.path().join("design.json")).unwrap();
    assert!(text.contains("\"softshadow-design/2\"") && text.contains("\"printed\""));
    assert_eq!(read_design(tmp.path()).unwrap().scene, scene);

    // Version 1 (written before the build model, so without one) reads as the ideal model.
    let v1 = text.replace(FORMAT, FORMAT_V1);
    let mut value: Value = serde_json::from_str(&v1).unwrap();
    value["scene"].as_object_mut().unwrap().remove("build");
    std::fs::write(tmp.path().join("design.json"), value.to_string()).unwrap();
    let back = read_design(tmp.path()).unwrap();
    assert_eq!(back.scene.build, None);
    assert_eq!(back.scene.layers, scene.layers);

    std::fs::write(
        tmp.path().join("design.json"),
        v1.replace(FORMAT_V1, "softshadow-design/3"),
    )
    .unwrap();
    let e = read_design(tmp.path()).unwrap_err().to_string();
    assert!(e.contains("softshadow-design/3"), "{e}");
}
