use super::*;
use crate::scene::preset;

fn points(n: usize) -> Scene {
    let mut s = preset("small").unwrap();
    s.lights = Lights::Points((0..n).map(|i| [i as f64, 0.0, 1000.0]).collect());
    Scene::new(s).unwrap()
}

#[test]
fn white_balance_is_three_numbers() {
    assert_eq!(parse_white_balance("1, 0.9,0.8"), Ok([1.0, 0.9, 0.8]));
    for bad in ["1,1", "1,1,1,1", "1,x,1", ""] {
        let e = parse_white_balance(bad).unwrap_err();
        assert!(e.contains("is not three numbers R,G,B"), "{bad}: {e}");
    }
}

#[test]
fn serpentine_order_on_a_3_by_2_panel() {
    let m = Layout::Matrix {
        columns: 3,
        rows: 2,
    };
    // Scene order: row 0 (top) = 0 1 2, row 1 = 3 4 5.
    for (wiring, first, order) in [
        (Wiring::RowMajor, Corner::TopLeft, [0, 1, 2, 3, 4, 5]),
        (Wiring::Serpentine, Corner::TopLeft, [0, 1, 2, 5, 4, 3]),
        (Wiring::Serpentine, Corner::TopRight, [2, 1, 0, 3, 4, 5]),
        (Wiring::Serpentine, Corner::BottomLeft, [3, 4, 5, 2, 1, 0]),
        (Wiring::RowMajor, Corner::BottomRight, [5, 4, 3, 2, 1, 0]),
        (Wiring::Serpentine, Corner::BottomRight, [5, 4, 3, 0, 1, 2]),
    ] {
        assert_eq!(light_of_led(m, wiring, first), order, "{wiring} {first:?}");
    }
}

#[test]
fn every_order_is_a_permutation() {
    let m = Layout::Matrix {
        columns: 16,
        rows: 5,
    };
    for w in [Wiring::RowMajor, Wiring::Serpentine] {
        for c in Corner::ALL {
            let mut o = light_of_led(m, w, c);
            o.sort();
            assert_eq!(o, (0..80).collect::<Vec<_>>(), "{w} {c}");
            // Neighbours on the data line are neighbours on the panel (serpentine).
            if w == Wiring::Serpentine {
                let o = light_of_led(m, w, c);
                for p in o.windows(2) {
                    let (a, b) = (p[0], p[1]);
                    let d = (a % 16).abs_diff(b % 16) + (a / 16).abs_diff(b / 16);
                    assert_eq!(d, 1, "{w} {c}: {a} → {b}");
                }
            }
        }
    }
}

#[test]
fn corner_names_round_trip() {
    for c in Corner::ALL {
        assert_eq!(c.to_string().parse::<Corner>().unwrap(), c);
    }
    assert!("middle".parse::<Corner>().is_err());
}

#[test]
fn lego_lamp_full_white_is_capped_under_the_default_supply() {
    let scene = preset("lego-lamp").unwrap();
    let p = plan(&scene, &white_lighting(&scene), &LedOptions::default()).unwrap();
    assert_eq!(p.leds, 256);
    // 256 × 60 mA + 256 × 1 mA idle = 15.616 A at full white, 78 W.
    assert!((p.full_white_a() - 15.616).abs() < 1e-9);
    // (4000 − 256) · 255² / (20 · 256 · 765) = 62.2 → 62.
    assert_eq!(p.brightness, 62);
    let l = &p.lightings[0];
    assert!(l.leds.iter().all(|c| *c == [62, 62, 62]));
    assert!(l.current_a <= 4.0, "{}", l.current_a);
    // One step brighter would break the cap: the cap is tight.
    let over = (256 * 3 * 63) as f64 * 20.0 / 255.0 + 256.0;
    assert!(over > 4000.0);
    assert!((l.current_a - (256.0 * 3.0 * 62.0 * 20.0 / 255.0 + 256.0) / 1000.0).abs() < 1e-4);
}

#[test]
fn cap_follows_the_worst_lighting_and_balance_scales_channels() {
    let scene = points(4);
    let dim = vec![[0.25; 3]; 4];
    let bright = vec![[1.0, 0.5, 0.0], [1.0; 3], [0.0; 3], [1.0; 3]];
    let lightings = vec![("dim".to_string(), dim), ("bright".to_string(), bright)];
    let opts = LedOptions {
        max_current_a: Some(0.1),
        white_balance: [1.0, 0.8, 0.5],
        ..LedOptions::default()
    };
    let p = plan(&scene, &lightings, &opts).unwrap();
    assert_eq!(p.white_balance, [255, 204, 128]);
    // Bright: balanced sums 255+102+0 + 255+204+128 + 0 + 255+204+128 = 1531.
    assert_eq!(balanced(128, 204), 102);
    let b = brightness_for(1531, 4, 100);
    assert_eq!(b, ((100 - 4) * 255 * 255 / (20 * 1531)) as u8);
    assert_eq!(p.brightness, b);
    for l in &p.lightings {
        assert!(l.current_a <= 0.1, "{} draws {}", l.name, l.current_a);
    }
    assert_eq!(p.lightings[1].leds[1], [b, dimmed(204, b), dimmed(128, b)]);
    // A cap above the full draw leaves the colours as balanced.
    let loose = plan(
        &scene,
        &lightings,
        &LedOptions {
            max_current_a: Some(10.0),
            ..LedOptions::default()
        },
    )
    .unwrap();
    assert_eq!(loose.brightness, 255);
    assert_eq!(loose.lightings[0].leds[0], [64, 64, 64]);
}

#[test]
fn relative_strengths_above_one_scale_to_full() {
    let scene = points(2);
    let lightings = vec![
        ("strong".to_string(), vec![[2.0, 1.0, 0.0], [0.5, 0.0, 0.0]]),
        ("unit".to_string(), vec![[1.0, 0.5, 0.0], [0.25, 0.0, 0.0]]),
    ];
    let p = plan(&scene, &lightings, &LedOptions::default()).unwrap();
    // Each lighting on its own scale: the strongest channel is full, the rest in proportion.
    assert_eq!(p.lightings[0].design, vec![[255, 128, 0], [64, 0, 0]]);
    assert_eq!(p.lightings[1].design, p.lightings[0].design);
}

#[test]
fn bad_options_and_lightings_are_refused() {
    let scene = preset("lego-lamp").unwrap();
    let white = white_lighting(&scene);
    let refused = |o: LedOptions| plan(&scene, &white, &o).unwrap_err().to_string();
    assert!(
        refused(LedOptions {
            max_current_a: Some(0.2),
            ..LedOptions::default()
        })
        .contains("--max-current")
    );
    assert!(
        refused(LedOptions {
            white_balance: [1.0, 0.0, 1.0],
            ..LedOptions::default()
        })
        .contains("--white-balance")
    );
    assert!(
        refused(LedOptions {
            cycle_seconds: f64::NAN,
            ..LedOptions::default()
        })
        .contains("--cycle-seconds")
    );
    let short = vec![("x".to_string(), vec![[1.0; 3]; 3])];
    assert!(
        plan(&scene, &short, &LedOptions::default())
            .unwrap_err()
            .to_string()
            .contains("3 colours for 256 lights")
    );
    let strip = points(3);
    let serp = LedOptions {
        wiring: Wiring::Serpentine,
        ..LedOptions::default()
    };
    assert!(
        plan(&strip, &white_lighting(&strip), &serp)
            .unwrap_err()
            .to_string()
            .contains("--serpentine")
    );
}

#[test]
fn files_are_deterministic_and_carry_the_plan() {
    let scene = preset("lego-lamp").unwrap();
    let opts = LedOptions {
        wiring: Wiring::Serpentine,
        first: Corner::BottomRight,
        ..LedOptions::default()
    };
    let a = plan(&scene, &white_lighting(&scene), &opts).unwrap();
    let b = plan(&scene, &white_lighting(&scene), &opts).unwrap();
    assert_eq!(a.files(), b.files());
    let v: serde_json::Value = serde_json::from_str(&a.patterns_json()).unwrap();
    assert_eq!(v["format"], FORMAT);
    assert_eq!(v["wiring"], "serpentine");
    assert_eq!(v["first_led"], "bottom-right");
    assert_eq!(v["layout"]["columns"], 16);
    assert_eq!(v["light_of_led"][0], 255);
    assert_eq!(v["lightings"][0]["leds"].as_array().unwrap().len(), 256);
    assert_eq!(
        v["lightings"][0]["leds"][0],
        serde_json::json!([62, 62, 62])
    );
    let ino = a.sketch();
    assert!(!ino.contains("{{"), "a placeholder is left");
    assert!(ino.contains("#define NUM_LEDS 256"));
    assert!(ino.contains("#define MAX_CURRENT_MA 4000"));
    let png = a.pattern_png(0);
    assert_eq!((png.width, png.height), (96, 96));
    // LED 0 (light 255, bottom-right) is white, the gap between LEDs is the panel's.
    let img = image::load_from_memory(&png.bytes).unwrap().to_rgb8();
    assert_eq!(img.get_pixel(93, 93).0, [255, 255, 255]);
    assert_eq!(img.get_pixel(95, 95).0, [32, 33, 36]);
    assert_eq!(img.get_pixel(90, 93).0, [32, 33, 36]);
}

#[test]
fn names_cannot_break_the_sketch() {
    let scene = points(2);
    let l = vec![("a\"b\\c??=\n*/".to_string(), vec![[1.0; 3]; 2])];
    let ino = plan(&scene, &l, &LedOptions::default()).unwrap().sketch();
    assert!(ino.contains("\"a_b_c__=_*/\""), "{ino}");
    assert!(ino.contains("// lighting 0: a_b_c__=_*/ "), "{ino}");
}
