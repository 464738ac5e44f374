//! Unit tests of the requests: the decisions between flags and a stage.

use super::*;

fn request() -> OptimizeRequest {
    OptimizeRequest {
        files: ProblemFiles {
            preset: "lego-lamp-halves".into(),
            ..ProblemFiles::default()
        },
        targets: Vec::new(),
        output: PathBuf::from("out"),
        options: OptimizeOptions::default(),
        error_space: None,
    }
}

#[test]
fn error_space_follows_the_method() {
    assert_eq!(default_error_space(Method::Exact), ErrorSpace::Srgb);
    assert_eq!(default_error_space(Method::Paper), ErrorSpace::Linear);
}

#[test]
fn new_keeps_the_options_in_step_with_the_inputs() {
    let files = ProblemFiles {
        gamma: Transfer::Gamma(1.0),
        ..ProblemFiles::default()
    };
    let paper = OptimizeOptions {
        method: Method::Paper,
        ..OptimizeOptions::default()
    };
    let r = OptimizeRequest::new(files.clone(), Vec::new(), "out".into(), paper, None);
    assert_eq!(r.options.gamma, Transfer::Gamma(1.0));
    assert_eq!(r.options.error_space, ErrorSpace::Linear);
    assert_eq!(r.error_space, None);
    let given = Some(ErrorSpace::Lstar);
    let r = OptimizeRequest::new(
        files,
        Vec::new(),
        "out".into(),
        OptimizeOptions::default(),
        given,
    );
    assert_eq!(
        (r.options.error_space, r.error_space),
        (ErrorSpace::Lstar, given)
    );
}

#[test]
fn groups_refuse_the_single_image_flags_in_order() {
    let r = request();
    assert_eq!(r.refused_with_groups(), None);
    let mut r2 = r.clone();
    r2.error_space = Some(ErrorSpace::Linear);
    assert_eq!(r2.refused_with_groups(), None, "linear is what it measures");
    r2.error_space = Some(ErrorSpace::Srgb);
    assert_eq!(
        r2.refused_with_groups(),
        Some("--error-space (its optimiser measures linear error)")
    );
    r2.files.edges = true;
    assert_eq!(r2.refused_with_groups(), Some("--edges"), "the first given");
    let mut r3 = r.clone();
    r3.options.exact.effort = Effort::Best;
    assert_eq!(r3.refused_with_groups(), Some("--effort"));
    let mut r4 = r;
    r4.options.method = Method::Paper;
    r4.files.flatten = true;
    assert_eq!(r4.refused_with_groups(), Some("--method paper"));
}

#[test]
fn a_single_lighting_scene_takes_exactly_one_target() {
    let mut r = request();
    r.files.preset = "small".into();
    r.targets = vec!["a.png".into(), "b.png".into()];
    let e = r.prepare().unwrap_err().to_string();
    assert!(e.starts_with("--target: the scene has one lighting"), "{e}");
    assert!(e.contains("not 2"), "{e}");
}

#[test]
fn a_groups_scene_refuses_before_reading_anything() {
    let mut r = request();
    r.files.edges = true;
    r.targets = vec!["missing.png".into()];
    let e = r.prepare().unwrap_err().to_string();
    assert!(e.starts_with("--edges: not available"), "{e}");
}

#[test]
fn lightings_are_written_beside_the_output() {
    let p = lighting_output(Path::new("dir/shadow.png"), 3);
    assert_eq!(p, PathBuf::from("dir/shadow-03.png"));
    assert_eq!(
        lighting_output(Path::new("x.png"), 0),
        PathBuf::from("x-00.png")
    );
}

#[test]
fn a_groups_design_renders_every_lighting_beside_the_output_and_refuses_other_models() {
    let scene = crate::scene::preset("lego-lamp-halves").unwrap();
    let layers = crate::testkit::layers_from(&scene, crate::testkit::comb);
    let design = crate::testkit::design(scene.clone(), layers);
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("d");
    let renderer = crate::render::Renderer::new(&scene);
    design.to_files(&renderer).commit(&dir).unwrap();
    let mut request = RenderRequest {
        files: RenderFiles {
            design: Some(dir),
            ..RenderFiles::default()
        },
        output: tmp.path().join("s.png"),
        model: Model::Ideal,
        cumulative: None,
        halftone: None,
        lights: LightsChoice::Model,
    };
    let e = request.read().unwrap_err().to_string();
    assert!(e.contains("only its physical image per lighting"), "{e}");
    request.model = Model::Physical;
    let (input, _) = request.read().unwrap();
    assert!(matches!(
        input,
        RenderInput::Lightings {
            with_targets: false,
            ..
        }
    ));
    let out = request.render(&input).unwrap();
    assert!(out.cumulative.is_none());
    let n = scene.lighting_count();
    assert_eq!(out.images.len(), n);
    for (l, image) in out.images.iter().enumerate() {
        assert_eq!(image.path, tmp.path().join(format!("s-{l:02}.png")));
        assert_eq!(
            image.text,
            format!("lighting {l}: {}\n", image.path.display())
        );
    }
}

#[test]
fn blank_targets_are_one_per_lighting_coloured_where_the_lighting_is() {
    let scene = crate::scene::preset("lego-lamp-rgb3").unwrap();
    let d = blank_targets(Design::binary(scene.clone(), Vec::new(), None));
    assert_eq!(d.targets.len(), scene.lighting_count());
    for (l, t) in d.targets.iter().enumerate() {
        assert_eq!(t.colour, is_colour_lighting(&scene, l));
        assert_eq!(t.encoded.len(), scene.pixel_count());
    }
}
