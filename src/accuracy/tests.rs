use super::report::{ErrorNumbers, EverySurface, Report, Row, SCHEMA, TruthSummary, pareto_front};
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
    // The truth, each configuration, the frame timing, the truth's refinement, the two offsets, every surface.
    assert_eq!(full.steps(), 3 + c.len() + 2 + 1);
    // Every surface at 128x72, the rows' main error over the smooth ones at 256x144.
    assert_eq!(full.every_surface_size(), Some((128, 72)));
    assert_eq!(full.main_error().truth.max_roughness, super::MASK_ROUGHNESS);
    assert_eq!(full.main_error().error_size, (256, 144));
    let smooth_only = SweepOptions { truth: crate::truth::TruthSettings { max_roughness: 0.1, ..full.truth.clone() }, ..full.clone() };
    assert_eq!(smooth_only.every_surface_size(), None);
    assert_eq!(smooth_only.main_error().truth.max_roughness, 0.1);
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
            frame_spread: None,
            every_surface_rmse: None,
            every_surface_flip_mean: None,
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
        every_surface: None,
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
    assert!(!md.contains("every surface RMSE"), "no every-surface columns without the measurement: {md}");
}

#[test]
fn every_surface_columns_and_their_truth_line() {
    let mut r = synthetic_report();
    for (i, row) in r.rows.iter_mut().enumerate() {
        (row.every_surface_rmse, row.every_surface_flip_mean) = (Some(0.05 + i as f64 / 100.0), Some(0.2));
    }
    let t = r.truth.clone();
    r.every_surface =
        Some(EverySurface { size: [128, 72], max_roughness: 1.0, pixels: 9216, truth: t, smallest_rmse: 0.05, noise_ratio: 0.02 });
    let md = r.to_markdown();
    let head = md.lines().find(|l| l.starts_with("| configuration")).expect("header");
    let rule = md.lines().find(|l| l.starts_with("|---")).expect("rule");
    assert!(head.contains("every surface RMSE (128x72) | every surface FLIP"), "{head}");
    // A header cell per rule cell, and per row cell.
    let cells = |l: &str| l.matches('|').count();
    assert_eq!(cells(head), cells(rule), "{md}");
    let local = md.lines().find(|l| l.contains("local 256 ggx64")).expect("row");
    assert_eq!(cells(local), cells(head), "{local}");
    assert!(local.contains("| 0.0700 | 0.2000 |"), "{local}");
    assert!(md.contains("over all 9216 reflective pixels of roughness up to 1 at 128x72"), "{md}");
    let dir = std::env::temp_dir().join(format!("refllab-accuracy-every-{}", std::process::id()));
    r.write(&dir).expect("write");
    assert_eq!(Report::load(&dir.join("report.json")).expect("read back"), r);
    let _ = std::fs::remove_dir_all(dir);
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

#[test]
fn configurations_that_differ_only_in_filter_share_a_frame_cost_class() {
    use super::cost::{CostClass, group};
    let c = |t, size, p| Config::new(t, size, p);
    let configs = [
        c(Technique::Local, 128, Prefilter::Gaussian),
        c(Technique::Local, 128, Prefilter::Ggx { samples: 16 }),
        c(Technique::Local, 128, Prefilter::Ggx { samples: 256 }),
        c(Technique::Infinite, 128, Prefilter::GGX),
        c(Technique::LocalDynamic, 128, Prefilter::GGX),
        c(Technique::Local, 256, Prefilter::Gaussian),
        c(Technique::Infinite, 128, Prefilter::Gaussian),
    ];
    let (classes, of) = group(&configs);
    // The three local 128 filters share one; infinite, local+dyn and the other size each have their own.
    assert_eq!(of, vec![0, 0, 0, 1, 2, 3, 1]);
    assert_eq!(classes.len(), 4);
    assert_eq!(classes[3], CostClass { technique: Technique::Local, probe_size: 256 });
    assert_eq!(classes[2].label(), "local+dyn 128");
    // The default sweep: technique × size, 3 × 5 classes for its 30 configurations.
    let full = SweepOptions::full(&crate::scene::builtin::room()).configs();
    assert_eq!(group(&full).0.len(), 15);
}

#[test]
fn the_spread_is_the_rounds_quartiles_and_the_paired_ratio() {
    use super::cost::{CostClass, spreads};
    let k = |size| CostClass { technique: Technique::Local, probe_size: size };
    // The host halves its speed in round 2: class 1 is always 1.5x class 0, which the paired ratio shows
    // exactly though each class's own quartiles swing with the host.
    let turns = vec![vec![10.0, 20.0, 10.0, 10.0, 20.0], vec![15.0, 30.0, 15.0, 15.0, 30.0]];
    let s = spreads(&[k(32), k(64)], &turns);
    assert_eq!((s[0].rounds, s[0].q1_ms, s[0].q3_ms), (5, 10.0, 20.0));
    assert_eq!((s[1].ratio_q1, s[1].ratio_median, s[1].ratio_q3), (1.5, 1.5, 1.5));
    assert_eq!((s[0].ratio_median, s[1].reference.as_str()), (1.0, "local 32"));
}

#[test]
fn marks_that_would_stack_share_one_label() {
    use super::placement::{cluster, group_label};
    // Two columns: three marks a few pixels apart in one, one far off; and a mark beside the column.
    let p = [(100, 50), (100, 60), (101, 75), (100, 300), (140, 55)];
    assert_eq!(cluster(&p, 4, 22), vec![vec![0, 1, 2], vec![3], vec![4]]);
    assert_eq!(group_label(&["L128 gauss", "L128 ggx16", "L128 ggx64", "L128 ggx256"]), "L128 gauss/ggx16/64/256");
    assert_eq!(group_label(&["L128 ggx64", "D128 ggx64"]), "L128 ggx64, D128 ggx64");
    assert_eq!(group_label(&["I32 ggx64"]), "I32 ggx64");
}

#[test]
fn a_label_takes_a_free_spot_or_moves_out_with_a_leader() {
    use super::placement::{Rect, place};
    let bounds = Rect { x: 0, y: 0, w: 400, h: 300 };
    let mark = Rect { x: 100, y: 100, w: 11, h: 11 };
    // Nothing in the way: right of the mark, no leader.
    let p = place(mark, (80, 8), &bounds, &[mark], 200).expect("spot");
    assert_eq!((p.rect.x, p.leader), (114, None));
    // Every near spot taken (a wall around the mark): further out, with a leader from the mark's centre.
    let wall = Rect { x: 0, y: 70, w: 250, h: 70 };
    let hole = [Rect { x: 0, y: 70, w: 100, h: 70 }, Rect { x: 111, y: 70, w: 139, h: 70 }, Rect { x: 100, y: 70, w: 11, h: 30 }];
    let p = place(mark, (80, 8), &bounds, &hole, 200).expect("spot");
    assert!(!p.rect.overlaps(&wall) && p.rect.inside(&bounds), "{p:?}");
    assert_eq!(p.leader.map(|l| l.0), Some((105, 105)));
    // No room at all: none.
    assert!(place(mark, (80, 8), &bounds, &[bounds], 200).is_none());
}

/// The default sweep's report (tests/data/accuracy): every label of the plot readable, none overlapping another.
#[test]
fn the_default_sweeps_plot_has_no_overlapping_labels() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/accuracy/report.json");
    let report = Report::load(&path).expect("tests/data/accuracy/report.json");
    assert!(report.rows.len() >= 30, "the default sweep's rows");
    let (w, h) = (1400, 600);
    let (_, labels) = super::plot::render(&report, w, h).expect("plot");
    let m = crate::profile::plot::Metrics::for_height(h);
    let boxes: Vec<_> = labels.iter().map(|l| super::plot::label_box(l, m)).collect();
    let image = super::placement::Rect { x: 0, y: 0, w: w as i32, h: h as i32 };
    for (i, a) in boxes.iter().enumerate() {
        assert!(a.inside(&image), "{:?} {a:?} leaves the image", labels[i].text);
        for (j, b) in boxes.iter().enumerate().skip(i + 1) {
            assert!(!a.overlaps(b), "{:?} {a:?} overlaps {:?} {b:?}", labels[i].text, labels[j].text);
        }
    }
    // Every configuration is named once in each panel, alone or in its group's label ("L128 gauss/ggx16/64").
    let mut named: Vec<String> = Vec::new();
    for part in labels.iter().flat_map(|l| l.text.split(", ")) {
        let Some((prefix, filters)) = part.split_once(' ') else { continue };
        for f in filters.split('/') {
            named.push(if f.starts_with(|c: char| c.is_ascii_digit()) { format!("{prefix} ggx{f}") } else { format!("{prefix} {f}") });
        }
    }
    for r in &report.rows {
        let short = r.label.replace("local+dyn ", "D").replace("local ", "L").replace("infinite ", "I");
        assert_eq!(named.iter().filter(|n| **n == short).count(), 2, "{short} in {named:?}");
    }
    let dir = std::env::temp_dir().join(format!("refllab-pareto-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    super::plot::plot(&report, &dir.join("pareto.png"), w, h).expect("png");
    assert_eq!(image::open(dir.join("pareto.png")).expect("png").to_rgb8().dimensions(), (w, h));
    eprintln!("plot of the default sweep: {}", dir.join("pareto.png").display());
}
