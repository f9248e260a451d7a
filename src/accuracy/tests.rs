use super::report::{ErrorNumbers, Report, Row, SCHEMA, TruthSummary, pareto_front};
use super::sweep::SweepOptions;
use super::{Config, Cost, FilterKind, Technique};
use crate::passes::bake::Prefilter;

#[test]
fn the_front_is_exactly_the_non_dominated_points() {
    // (cost, error): b dominates c; a and d trade cost for error; e ties a's cost with more error.
    let p = [(1.0, 0.5), (2.0, 0.2), (3.0, 0.3), (4.0, 0.1), (1.0, 0.6)];
    assert_eq!(pareto_front(&p), vec![true, true, false, true, false]);
    // Identical points do not dominate each other.
    assert_eq!(pareto_front(&[(1.0, 1.0), (1.0, 1.0)]), vec![true, true]);
}

#[test]
fn the_sweep_covers_every_size_filter_and_technique() {
    let room = crate::scene::builtin::room();
    let full = SweepOptions::full(&room);
    let c = full.configs();
    // The default sweep judges every reflective pixel, and the walls are rough: GGX 16, 64 and 256 plus gaussian
    // for local, one infinite and one local+dyn per size. Only the smooth surfaces (the quick mask) would not.
    assert!(!super::sweep::roughness_matters(&room, super::MASK_ROUGHNESS), "the floor and chrome are smooth");
    assert!(super::sweep::roughness_matters(&room, super::SWEEP_ROUGHNESS), "the walls are rough");
    assert_eq!(c.len(), 5 * (1 + 1 + 3 + 1));
    for size in [32, 64, 128, 256, 512] {
        assert!(c.contains(&Config::new(Technique::Infinite, size, Prefilter::GGX)));
        assert!(c.contains(&Config::new(Technique::Local, size, Prefilter::Gaussian)));
        for samples in [16, 64, 256] {
            assert!(c.contains(&Config::new(Technique::Local, size, Prefilter::Ggx { samples })));
        }
        assert!(c.contains(&Config::new(Technique::LocalDynamic, size, Prefilter::GGX)));
    }
    // The truth, each configuration, the truth's refinement, the two offsets.
    assert_eq!(full.steps(), 2 + c.len() + 2);
    let quick = SweepOptions::quick(&room);
    assert_eq!(quick.configs().len(), 3 * 4);
    assert_eq!(quick.truth.max_roughness, super::MASK_ROUGHNESS);
}

#[test]
fn labels_and_settings_follow_the_config() {
    let c = Config::new(Technique::Local, 128, Prefilter::Ggx { samples: 16 });
    assert_eq!(c.label(), "local 128 ggx16");
    assert_eq!((c.filter, c.ggx_samples), (FilterKind::Ggx, Some(16)));
    let s = c.apply(&crate::render::RenderSettings::default());
    assert_eq!(
        (s.probe_size, s.prefilter, s.reflections),
        (128, Prefilter::Ggx { samples: 16 }, crate::passes::forward::ReflectionMode::Local)
    );
    assert_eq!(Config::new(Technique::Infinite, 32, Prefilter::Gaussian).label(), "infinite 32 gauss");
    // Only local+dyn runs the dynamic-object pass, whatever the base says (the default is on).
    let base = crate::render::RenderSettings { dynamic: true, ..Default::default() };
    for (t, dynamic) in [(Technique::Infinite, false), (Technique::Local, false), (Technique::LocalDynamic, true)] {
        assert_eq!(Config::new(t, 128, Prefilter::Gaussian).apply(&base).dynamic, dynamic, "{t:?}");
        let off = crate::render::RenderSettings { dynamic: false, ..Default::default() };
        assert_eq!(Config::new(t, 128, Prefilter::Gaussian).apply(&off).dynamic, dynamic, "{t:?}");
    }
}

pub(crate) fn synthetic_report() -> Report {
    let row = |t, size, e: f64, frame: f64| {
        let err = ErrorNumbers { pixels: 100, rmse: e, psnr_db: Some(20.0), flip_mean: e, flip_p95: e, flip_over: 0.0 };
        let config = Config::new(t, size, Prefilter::GGX);
        Row {
            label: config.label(),
            config,
            error: err,
            cost: Cost { bake_ms: size as f64 / 10.0, frame_ms: frame, gpu_ms: None },
            pareto: false,
            on_box_rmse: Some(e / 2.0),
        }
    };
    let mut rows = vec![row(Technique::Infinite, 64, 0.3, 1.0), row(Technique::Local, 64, 0.1, 1.2), row(Technique::Local, 256, 0.12, 1.5)];
    let front = pareto_front(&rows.iter().map(|r| (r.cost.frame_ms, r.error.rmse)).collect::<Vec<_>>());
    rows.iter_mut().zip(front).for_each(|(r, f)| r.pareto = f);
    Report {
        schema: SCHEMA.into(),
        scene: "test".into(),
        device: "none".into(),
        error_size: [8, 8],
        cost_size: [8, 8],
        warmup: 1,
        frames: 1,
        truth: TruthSummary {
            samples: 32,
            mean_samples: 32.0,
            noise_rmse: 0.001,
            noise_target: 0.001,
            converged: true,
            exact_pixels: 0,
            sampled_pixels: 100,
            seeds: [1, 2],
            seconds: 0.1,
        },
        rows,
        smallest_rmse: 0.1,
        noise_ratio: 0.01,
        no_reflection_rmse: 0.5,
        on_box_pixels: 50,
        max_roughness: 1.0,
        far: Vec::new(),
        notes: Vec::new(),
    }
}

#[test]
fn markdown_is_sorted_by_cost_with_the_front_in_bold() {
    let r = synthetic_report();
    let md = r.to_markdown();
    let lines: Vec<&str> = md.lines().filter(|l| l.starts_with("| ") && l.contains(" 64 ") || l.contains(" 256 ")).collect();
    assert_eq!(lines.len(), 3, "{md}");
    assert!(lines[0].contains("**infinite 64 ggx64**") && lines[1].contains("**local 64 ggx64**"), "{md}");
    // Dominated: more frame time and more error than local 64.
    assert!(lines[2].contains("| local 256 ggx64 |"), "{md}");
    assert!(md.contains("within the 1/10 budget"));
}

#[test]
fn the_json_reads_back_and_the_plot_is_a_png_of_its_size() {
    let r = synthetic_report();
    let dir = std::env::temp_dir().join(format!("refllab-accuracy-unit-{}", std::process::id()));
    let files = r.write(&dir).expect("write");
    assert_eq!(files.len(), 3);
    assert_eq!(Report::load(&dir.join("report.json")).expect("read back"), r);
    let png = image::open(dir.join("pareto.png")).expect("png").to_rgb8();
    assert_eq!(png.dimensions(), (1400, 600));
    // Marks and labels: some pixels are the local colour, some near-black text.
    assert!(png.pixels().any(|p| p.0 == [66, 133, 244]) && png.pixels().any(|p| p.0 == [0, 0, 0]));
    let leftovers =
        std::fs::read_dir(&dir).expect("ls").filter_map(|e| e.ok()).filter(|e| e.file_name().to_string_lossy().ends_with(".tmp")).count();
    assert_eq!(leftovers, 0);
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn translated_keeps_positions_exact_a_million_units_out() {
    use glam::DVec3;
    let room = crate::scene::builtin::room();
    // Off the anchor's grid, so positions are re-based, not only the anchor moved.
    let offset = DVec3::new(1e6 + 37.3, -1e6 + 0.7, 1e6 - 11.1);
    let far = super::translated(&room, offset);
    // Anchored near the room, as the loader anchors a far file: what is stored in f32 is scene-sized...
    assert!((far.anchor - offset).abs().max_element() < 64.0, "{}", far.anchor);
    // ...so every world position is the room's, moved, to f64 rounding (in f32 at 1e6 it snapped to 1/16 unit).
    let world = |s: &crate::scene::Scene, p: glam::Vec3| p.as_dvec3() + s.anchor;
    for (a, b) in room.instances.iter().zip(&far.instances) {
        let e = world(&far, b.world.w_axis.truncate()) - (world(&room, a.world.w_axis.truncate()) + offset);
        assert!(e.abs().max_element() < 1e-5, "{}: {e}", a.node);
    }
    let eye = |s: &crate::scene::Scene| s.camera.view.as_dmat4().inverse().w_axis.truncate() + s.anchor;
    assert!((eye(&far) - eye(&room) - offset).abs().max_element() < 1e-5);
    // The shading origin, relative to the anchor, stays scene-sized too.
    assert!(far.shading_origin().abs().max_element() < 64.0);
}
