//! Tests of the report page.

use super::page::base64;
use super::*;

/// A 2×1 gray PNG (one black, one white pixel).
fn tiny_png() -> Png {
    Png::gray(2, 1, vec![0, 255])
}

fn full() -> ReportInput {
    let pic = |label: &str| Picture {
        label: label.into(),
        png: tiny_png(),
    };
    ReportInput {
        title: "Horse".into(),
        target_png: Some(tiny_png()),
        shadow_png: Some(tiny_png()),
        ideal_png: None,
        brightest_png: None,
        tolerance: vec![("layer 2 sideways ±0.50 mm".into(), "-0.93 dB".into())],
        cumulative: vec![pic("layer 0"), pic("layers 0–1")],
        layers: vec![pic("layer 0 · z 300 mm"), pic("layer 1 · z 200 mm")],
        convergence: (0..10)
            .map(|i| ConvergencePoint {
                iteration: i * 100,
                seconds: i as f64 * 0.5,
                energy: 1000.0 / (i + 1) as f64,
                psnr_db: 10.0 + i as f64,
            })
            .collect(),
        metrics: Some(Metrics {
            psnr_db: 21.347,
            ssim: 0.61234,
            energy: 123.4,
            psnr_srgb_db: 24.568,
            ssim_srgb: 0.70123,
            ciede2000_mean: 3.217,
        }),
        method: Some("paper".into()),
        seed: Some(7),
        iterations: Some(812),
        seconds: Some(9.71),
        scene: vec![("Lights".into(), "64 × 64".into())],
        postprocess: vec![("Cells changed".into(), "12".into())],
        stl: vec![StlRow {
            file: "stl/layer-00.stl".into(),
            triangles: 5000,
            bytes: 250_084,
        }],
        print_sizes: vec![PrintSize {
            item: "layer 0".into(),
            width_mm: 300.0,
            height_mm: 300.0,
            thickness_mm: Some(1.5),
        }],
        open_area_lost: vec![("layer 0".into(), 0.0312)],
        lego_parts: vec![("Brick 1 × 2".into(), 40), ("Plate 2 × 4".into(), 8)],
        sheet: Some(pic("layer 0 <as cut>")),
        files: vec![
            FileLink {
                path: "design.json".into(),
                bytes: Some(2048),
            },
            FileLink {
                path: "stl/layer-00.stl".into(),
                bytes: None,
            },
        ],
        build_it: None,
        lamp: Some(super::lamp::Lamp {
            lightings: vec![super::lamp::LampLighting {
                name: "white <all>".into(),
                pattern: pic("LED pattern"),
                shadow: Some(pic("predicted shadow")),
                current_a: 3.99,
            }],
            note: "a 16 × 16 WS2812B panel".into(),
        }),
        lightings: Vec::new(),
    }
}

#[test]
fn base64_matches_rfc4648_vectors() {
    for (plain, coded) in [
        ("", ""),
        ("f", "Zg=="),
        ("fo", "Zm8="),
        ("foo", "Zm9v"),
        ("foob", "Zm9vYg=="),
        ("fooba", "Zm9vYmE="),
        ("foobar", "Zm9vYmFy"),
    ] {
        assert_eq!(base64(plain.as_bytes()), coded, "{plain:?}");
    }
    assert_eq!(base64(&[0xff, 0xfe, 0xfd]), "//79");
}

#[test]
fn text_is_escaped_everywhere() {
    let evil = "<script>alert('x')</script> & \"q\"";
    let mut input = full();
    input.title = evil.into();
    input.method = Some(evil.into());
    input.layers[0].label = evil.into();
    input.lego_parts[0].0 = evil.into();
    input.files[0].path = evil.into();
    input.scene[0].1 = evil.into();
    let page = html(&input);
    assert!(!page.contains("<script"), "unescaped markup in the page");
    assert!(page.contains("&lt;script&gt;alert(&#39;x&#39;)&lt;/script&gt; &amp; &quot;q&quot;"));
}

#[test]
fn every_section_is_present_and_filled() {
    let page = html(&full());
    assert!(
        !page.contains("{{"),
        "a template placeholder was left unfilled"
    );
    for id in [
        "shadow",
        "cumulative",
        "layers",
        "convergence",
        "metrics",
        "fabrication",
        "lamp",
        "files",
    ] {
        assert!(page.contains(&format!("<section id=\"{id}\">")), "{id}");
    }
    for needle in [
        "<h1>Horse</h1>",
        "21.35 dB",
        "0.6123",
        "PSNR, linear (irradiance vs linear target)",
        "PSNR, sRGB-encoded (as viewed)",
        "24.57 dB",
        "0.7012",
        "3.22",
        "9.7 s",
        "paper",
        "<td class=\"v\">7</td>",
        "Layer meshes (STL)",
        "<td class=\"n\">5000</td>",
        "244.2 KiB",
        "300.0 × 300.0",
        "3.12 %",
        "Brick 1 × 2",
        "<b>48</b>",
        "<a href=\"design.json\">design.json</a>",
        "<polyline class=\"line\"",
        "layers 0–1",
        "Lighting 0: white &lt;all&gt; <small>(3.99 A as capped)</small>",
    ] {
        assert!(page.contains(needle), "missing {needle:?}");
    }
    // Two main pictures, two cumulative, two layers, the film sheet as cut and the lamp's
    // pattern and shadow: all embedded, scaled 256× (2 px wide into a 512 box) with crisp pixels.
    assert_eq!(page.matches("src=\"data:image/png;base64,").count(), 9);
    assert!(page.contains("class=\"px\" alt=\"Target\" width=\"512\" height=\"256\""));
    assert!(!page.contains("class=\"empty\""));
}

#[test]
fn missing_parts_say_so() {
    let page = html(&ReportInput::default());
    assert!(!page.contains("{{"));
    for note in [
        "No target in this run.",
        "No physical shadow in this run.",
        "No cumulative shadows in this run.",
        "No layer images in this run.",
        "No convergence log in this run.",
        "No metrics in this run.",
        "This run made no fabrication files.",
        "No files listed.",
        "No LED plan in this run.",
    ] {
        assert!(page.contains(note), "{note}");
    }
}

#[test]
fn no_external_references() {
    let mut input = full();
    // A file name that looks like a URL must stay a relative link.
    input.files.push(FileLink {
        path: "http://example.com/x y.stl".into(),
        bytes: None,
    });
    let page = html(&input);
    assert!(page.contains("href=\"http%3A//example.com/x%20y.stl\""));
    let without_that_text = page.replace(">http://example.com/x y.stl<", "><");
    let lower = without_that_text.to_lowercase();
    for bad in [
        "http:", "https:", "//", "url(", "@import", "<script", "<link",
    ] {
        let hits: Vec<_> = lower.match_indices(bad).collect();
        // `//` occurs only inside base64 data and the percent-encoded href above.
        if bad == "//" {
            for (i, _) in hits {
                let before = &lower[..i];
                let in_data = before.rfind("base64,") > before.rfind('"');
                let in_href = lower[i.saturating_sub(7)..i].ends_with("http%3a");
                assert!(in_data || in_href, "stray // at {i}");
            }
        } else {
            assert!(hits.is_empty(), "page refers to {bad}");
        }
    }
    for (i, _) in page.match_indices("src=\"") {
        assert!(
            page[i + 5..].starts_with("data:"),
            "a src that is not a data URI"
        );
    }
}

#[test]
fn same_input_same_page() {
    assert_eq!(html(&full()), html(&full()));
}

#[test]
fn design_images_fill_pictures_metrics_and_setup() {
    use crate::design::Design;
    let scene = crate::scene::preset("small").unwrap();
    let renderer = crate::Renderer::new(&scene);
    let mut layers: Vec<_> = scene
        .layers
        .iter()
        .map(crate::LayerGrid::open_for)
        .collect();
    layers[1].flip(5);
    let design = Design {
        gray: Vec::new(),
        target: Some(vec![0.5; scene.pixel_count()]),
        scene: scene.clone(),
        layers,
        provenance: serde_json::Map::new(),
        extra: serde_json::Map::new(),
    };
    let images = design.images(&renderer);
    let files = design.files_with(&images);
    let input = ReportInput::for_design(&scene, &images);
    let bytes = |p: &Option<Png>| p.as_ref().map(|p| p.bytes.clone());
    // A design without `provenance.gamma` stores a linear target.png; the report shows it
    // sRGB-encoded like the shadow, and an sRGB design's target.png as it is.
    let view = bytes(&input.target_png).unwrap();
    let [w, h] = scene.screen.pixels;
    assert_ne!(Some(view.as_slice()), files.get("target.png"));
    assert_eq!(
        view,
        crate::imageio::encode_light_png(w, h, &vec![0.5; w * h])
    );
    let mut srgb = design.clone();
    srgb.provenance
        .insert(crate::design::GAMMA_KEY.into(), "srgb".into());
    let srgb_images = srgb.images(&renderer);
    let srgb_input = ReportInput::for_design(&scene, &srgb_images);
    assert_eq!(
        bytes(&srgb_input.target_png).as_deref(),
        srgb.files_with(&srgb_images).get("target.png")
    );
    assert_eq!(bytes(&input.shadow_png).as_deref(), files.get("shadow.png"));
    assert_eq!(input.layers.len(), 3);
    assert_eq!(input.layers[0].label, "layer 0 · z 300 mm · 32×32");
    assert_eq!(input.layers[1].label, "layer 1 · z 200 mm · 32×32");
    assert_eq!(
        (input.layers[0].png.width, input.layers[0].png.height),
        (32, 32)
    );
    let captions: Vec<&str> = input.cumulative.iter().map(|p| p.label.as_str()).collect();
    assert_eq!(captions, ["layer 0", "layers 0, 1", "layers 0, 1, 2"]);
    assert_eq!(input.metrics, design.metrics(&renderer));
    assert!(
        input
            .scene
            .iter()
            .any(|(k, v)| k == "Layer 2" && v.contains("366.67 × 366.67 mm"))
    );
    // The page of a design alone has its pictures and says the rest is missing.
    let page = html(&input);
    assert_eq!(page.matches("src=\"data:image/png;base64,").count(), 8);
    assert!(page.contains("This run made no fabrication files."));
}

#[test]
fn file_links_are_sorted_with_sizes() {
    let mut files = FileSet::new();
    files.add("stl/layer-00.stl", vec![0; 84]);
    files.add("design/design.json", vec![0; 3]);
    let links = file_links(&files);
    let paths: Vec<&str> = links.iter().map(|f| f.path.as_str()).collect();
    assert_eq!(paths, ["design/design.json", "stl/layer-00.stl"]);
    assert_eq!(links[1].bytes, Some(84));
}

#[test]
fn a_picture_without_a_size_still_embeds() {
    let png = Png {
        width: 0,
        height: 0,
        bytes: b"junk".to_vec(),
    };
    let tag = page::img(&png, "a", "", 512);
    assert!(tag.starts_with("<img class=\"\" alt=\"a\" src=\"data:image/png;base64,"));
}

#[test]
fn a_built_scene_shows_its_ideal_image_beside_the_built_one() {
    let plain = html(&full());
    assert!(plain.contains("Physical shadow") && !plain.contains("Ideal layers"));
    assert!(plain.contains("Build tolerances") && plain.contains("layer 2 sideways ±0.50 mm"));
    let built = html(&ReportInput {
        ideal_png: Some(Png::gray(2, 1, vec![255, 0])),
        ..full()
    });
    assert!(built.contains("Physical shadow as built"), "{built}");
    assert!(built.contains("Ideal layers (zero thickness)"));
    assert!(built.matches("<img").count() > plain.matches("<img").count());
    assert!(!plain.contains("Brightest image"));
    let modelled = html(&ReportInput {
        brightest_png: Some(Png::gray(2, 1, vec![255, 128])),
        ..full()
    });
    assert!(modelled.contains("Brightest image the lights can make (no layers)"));
}

#[test]
fn the_film_sheet_as_cut_is_shown_with_its_caption_escaped() {
    let page = html(&full());
    assert!(
        page.contains("<figure class=\"sheet\">"),
        "the sheet's figure"
    );
    assert!(page.contains("layer 0 &lt;as cut&gt; (white: cut away"));
    let none = html(&ReportInput {
        sheet: None,
        ..full()
    });
    assert!(!none.contains("class=\"sheet\""));
}

#[test]
fn a_light_group_design_shows_every_lighting_with_its_figures() {
    let pic = |label: &str| Picture {
        label: label.into(),
        png: tiny_png(),
    };
    let view = |l: usize, name: &str| LightingView {
        name: format!("lighting {l} ({name})"),
        target: pic(&format!("target {l}")),
        shadow: pic(&format!("shadow {l}")),
        pattern: Some(pic(&format!("LEDs {l}"))),
        psnr_db: 20.0 + l as f64,
        rows: vec![("PSNR R".into(), format!("{l}1.00 dB"))],
    };
    let page = html(&ReportInput {
        lightings: vec![view(0, "left <a>"), view(1, "right")],
        ..full()
    });
    assert!(page.contains("<h3>lighting 0 (left &lt;a&gt;)</h3>"));
    assert!(page.contains("<h3>lighting 1 (right)</h3>"));
    for l in 0..2 {
        for what in ["target", "shadow", "LEDs"] {
            assert!(
                page.contains(&format!("<figcaption>{what} {l}</figcaption>")),
                "{what} {l}"
            );
        }
        assert!(page.contains(&format!("{l}1.00 dB")));
        assert!(page.contains(&format!("PSNR lighting {l}")));
    }
    // The one target and shadow pair gives way to the lightings.
    assert!(!page.contains("<figcaption>Target</figcaption>"));
    assert!(html(&full()).contains("<figcaption>Target</figcaption>"));
}
