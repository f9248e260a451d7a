//! The accuracy report's claims, each measured against the ray-traced
//! truth on lavapipe: `refllab accuracy --quick` writes a report whose JSON
//! holds every configuration and a non-dominated front, and from that one
//! sweep, the box projection beats the infinite lookup on the built-in room
//! and error does not grow with the probe size; a box room seen from the
//! capture point matches up to texel error; `--probe-size auto` sizes a
//! plain room smaller than the built-in one.
//!
//! Why one sweep for the built-in room's claims: its truth and renders are
//! the test's cost, and a second copy of them (as this file had) doubled it.
//! Images are small (the tracer runs in the test build) and the truth's mask
//! is limited to the polished floor and the chrome sphere
//! (`max_roughness` 0.1, the quick sweep's): the surfaces whose reflections
//! a viewer reads, and where the techniques differ most.

use crate::common;

use glam::Vec3;
use refllab::accuracy::{Config, GpuTerm, Technique, error_of};
use refllab::passes::bake::Prefilter;
use refllab::scene::Scene;
use refllab::truth::Truth;
use refllab::vk::{Context, ContextOptions};

const W: u32 = 128;
const H: u32 = 72;

fn ctx() -> Context {
    Context::new(&ContextOptions::default()).expect("lavapipe: apt-get install mesa-vulkan-drivers")
}

fn truth(scene: &Scene, budget: f64) -> Truth {
    refllab::truth::render(scene, &refllab::accuracy::truth_settings(W, H, budget)).expect("truth")
}

fn rmse(ctx: &Context, scene: &Scene, t: &Truth, c: Config) -> f64 {
    let gpu = GpuTerm::with_bounces(ctx, scene, W, H, refllab::accuracy::BOUNCES).expect("reflection-free frame");
    error_of(t, &gpu.term(scene, &c.apply(gpu.base())).expect("term")).expect("metrics").rmse
}

/// The box room (tests/common/box_room.rs) in flat colours, or, not `coloured`, one grey: nothing to reflect
/// but the room's corners, so a coarse probe holds it.
fn plain_room(eye: Vec3, target: Vec3, coloured: bool) -> Scene {
    let colours = if coloured {
        [[1.0, 0.2, 0.1], [0.1, 0.8, 0.2], [0.9, 0.9, 0.8], [0.0; 3], [0.9, 0.8, 0.1], [0.2, 0.3, 1.0]]
    } else {
        [[0.3; 3]; 6]
    };
    common::box_room::box_room(colours, eye, target)
}

#[test]
fn a_box_room_seen_from_the_capture_point_matches_the_truth_up_to_texel_error() {
    // The default probe captures at the box centre (0, 1.5, 0); the camera stands there.
    let ctx = ctx();
    let scene = plain_room(Vec3::new(0.0, 1.5, 0.0), Vec3::new(-2.0, 0.0, -4.0), true);
    let t = truth(&scene, 0.01);
    assert!(t.exact_pixels + t.sampled_pixels > (W * H / 4) as usize, "the mirror floor should fill much of the view");
    let e: Vec<f64> = [32, 512].iter().map(|&n| rmse(&ctx, &scene, &t, Config::new(Technique::Local, n, Prefilter::GGX))).collect();
    let infinite = rmse(&ctx, &scene, &t, Config::new(Technique::Infinite, 512, Prefilter::GGX));
    eprintln!("plain room from the capture point, RMSE: local 32 {:.4}, local 512 {:.4}, infinite 512 {infinite:.4}", e[0], e[1]);
    // Texel error only: the finer probe is closer, and at 512 the error is edge pixels' share.
    assert!(e[1] < e[0] && e[1] < 0.05, "{e:?}");
    // Control: the floor points are not at the capture point, so the infinite lookup's parallax shows.
    assert!(infinite > 3.0 * e[1], "{infinite}");
}

#[test]
fn auto_sizes_a_plain_room_smaller_than_the_built_in_one_and_both_meet_the_budget() {
    let ctx = ctx();
    // Between the built-in room's error at 32² (0.0319 at the analysis size, measured) and at 512².
    let budget = 0.031;
    let settings = refllab::render::RenderSettings { width: 320, height: 180, bake_bounces: 0, ..Default::default() };
    let plain = plain_room(Vec3::new(1.5, 1.6, 3.5), Vec3::new(-2.0, 0.3, -6.0), false);
    let room = refllab::load_scene(None).expect("room");
    let a = refllab::accuracy::auto::choose(&ctx, &plain, &settings, budget).expect("auto, plain room");
    let b = refllab::accuracy::auto::choose(&ctx, &room, &settings, budget).expect("auto, built-in room");
    // The grey room's floor error is mostly env_brdf_approx's fit (about 3% of what it reflects), which no size
    // changes: its grey is dim enough (0.3) for that to stay under the budget.
    eprintln!("auto at RMSE {budget}: plain room {:?}, built-in room {:?}", a.choices, b.choices);
    let (sa, sb) = (a.choices[0].size, b.choices[0].size);
    assert!(sa < sb, "plain {sa}, built-in {sb}");
    assert!(a.choices.iter().chain(&b.choices).all(|c| c.met && c.rmse <= budget));
    assert!(a.combined_rmse <= budget && b.combined_rmse <= budget);
}

/// One quick sweep (CI's run of `refllab accuracy --quick`), and every claim about the built-in room read from
/// its report: every configuration present, the front non-dominated, the truth's noise within a tenth of the
/// smallest error, the box projection at least twice as close as the infinite lookup, and error that does not
/// grow with the probe size.
#[test]
fn accuracy_quick_on_the_built_in_room_local_beats_infinite_and_the_report_is_complete() {
    let out = common::out_dir().join("accuracy-quick");
    let _ = std::fs::remove_dir_all(&out);
    let o = common::run(common::refllab().args(["accuracy", "--quick", "--out"]).arg(&out));
    assert!(o.status.success(), "{}", common::text(&o));
    let r = refllab::accuracy::report::Report::load(&out.join("report.json")).expect("report.json");
    let room = refllab::load_scene(None).expect("room");
    for c in refllab::accuracy::sweep::SweepOptions::quick(&room).configs() {
        assert_eq!(r.rows.iter().filter(|row| row.config == c).count(), 1, "{} missing or repeated", c.label());
    }
    // Frame ms is timed per frame-cost class (technique and size): rows that differ only in filter share it, with
    // the class and its spread reported; each class has its own renderer, so the classes differ.
    let class = |row: &refllab::accuracy::report::Row| row.frame_spread.as_ref().map(|f| f.class.clone()).expect("frame spread");
    for a in &r.rows {
        let f = a.frame_spread.as_ref().expect("frame spread");
        assert_eq!(f.class, format!("{} {}", a.config.technique.name(), a.config.probe_size), "{}", a.label);
        assert!(f.rounds > 0 && f.q1_ms <= a.cost.frame_ms.max(f.q3_ms) && f.q1_ms <= f.q3_ms, "{}: {f:?}", a.label);
        for b in r.rows.iter().filter(|b| class(b) == class(a)) {
            assert_eq!((a.cost.frame_ms, a.cost.gpu_ms), (b.cost.frame_ms, b.cost.gpu_ms), "{} and {}", a.label, b.label);
        }
    }
    let gauss = |n| r.rows.iter().find(|row| row.config == Config::new(Technique::Local, n, Prefilter::Gaussian)).expect("row");
    assert_ne!(class(gauss(32)), class(gauss(128)));
    let front: Vec<_> = r.rows.iter().filter(|x| x.pareto).collect();
    assert!(!front.is_empty());
    for a in &r.rows {
        let dominated = r.rows.iter().any(|b| {
            b.cost.frame_ms <= a.cost.frame_ms
                && b.error.rmse <= a.error.rmse
                && (b.cost.frame_ms < a.cost.frame_ms || b.error.rmse < a.error.rmse)
        });
        assert_eq!(a.pareto, !dominated, "{}", a.label);
    }
    assert!(r.noise_ratio <= 0.1, "truth noise {} is {} of the smallest error", r.truth.noise_rmse, r.noise_ratio);
    let rmse = |t: Technique, n: u32| {
        let c = Config::new(t, n, Prefilter::GGX);
        r.rows.iter().find(|row| row.config == c).map(|row| row.error.rmse).expect("row")
    };
    let e = [rmse(Technique::Local, 32), rmse(Technique::Local, 128), rmse(Technique::Local, 512)];
    let infinite = rmse(Technique::Infinite, 128);
    let noise = r.truth.noise_rmse;
    eprintln!(
        "built-in room, RMSE: local at 32/128/512 {e:.4?}, infinite 128 {infinite:.4} ({:.2}x local 128), truth noise {noise:.1e}, \
         no reflection {:.4}",
        infinite / e[1],
        r.no_reflection_rmse
    );
    // The margin the README states: the infinite lookup's error is at least twice the local one.
    assert!(infinite > 2.0 * e[1], "local {}, infinite {infinite}", e[1]);
    // Error does not grow with size, within the truth's noise (both estimates carry it: 3σ of a difference)...
    let slack = 3.0 * 2f64.sqrt() * noise;
    assert!(e[1] <= e[0] + slack && e[2] <= e[1] + slack, "{e:?}");
    // ...and really falls from the coarsest to the finest (so the test could fail).
    assert!(e[2] < 0.9 * e[0], "{e:?}");
    // The same where the reflection lies on the probe box (error_does_not_grow_with_the_probe_size_where_...).
    let on_box = |n: u32| {
        let c = Config::new(Technique::Local, n, Prefilter::GGX);
        r.rows.iter().find(|row| row.config == c).and_then(|row| row.on_box_rmse).expect("on-box RMSE")
    };
    let b = [on_box(32), on_box(128), on_box(512)];
    eprintln!("on the box ({} pixels): local at 32/128/512 {b:.4?}", r.on_box_pixels);
    assert!(r.on_box_pixels > 0 && b[1] <= b[0] + slack && b[2] <= b[1] + slack && b[2] < 0.9 * b[0], "{b:?}");
    // Negative control: a term that is all zero is far off.
    assert!(r.no_reflection_rmse > 2.0 * e[1], "{}", r.no_reflection_rmse);
    let md = std::fs::read_to_string(out.join("report.md")).expect("report.md");
    assert!(md.contains("**"), "the front is bold");
    assert!(image::open(out.join("pareto.png")).is_ok());
}

/// At the default sweep's error size the built-in room's full-mask error is not monotone in the probe size
/// (local GGX 32/128/512: 0.0371, 0.0286, 0.0337). The extra error at 512² lies in the pixels that reflect geometry
/// off the probe box (`accuracy::on_probe_box`), which the capture point sees from another side: a sharper cube
/// shows a sharper wrong reflection. Where the reflection lies on the box, error does not grow with the size
/// within the truth's noise, and FLIP does not grow over the whole mask.
#[test]
fn error_does_not_grow_with_the_probe_size_where_the_reflection_lies_on_the_box() {
    let (w, h) = (256, 144);
    let ctx = ctx();
    let room = refllab::load_scene(None).expect("room");
    let t = refllab::truth::render(&room, &refllab::accuracy::truth_settings(w, h, 0.1)).expect("truth");
    let on_box = refllab::accuracy::on_probe_box(&room, w, h, refllab::accuracy::sweep::ON_BOX_TOLERANCE);
    let gpu = GpuTerm::with_bounces(&ctx, &room, w, h, refllab::accuracy::BOUNCES).expect("reflection-free frame");
    let split = |n: u32| {
        let term = gpu.term(&room, &Config::new(Technique::Local, n, Prefilter::GGX).apply(gpu.base())).expect("term");
        let over = |keep: bool| {
            let mask: Vec<bool> = t.mask.iter().zip(&on_box).map(|(m, b)| *m && *b == keep).collect();
            let o = refllab::truth::metrics::MetricOptions::default();
            refllab::truth::metrics::compare(&t.reflection, &term, &mask, w, h, &o).expect("metrics")
        };
        (over(true), over(false), error_of(&t, &term).expect("metrics"))
    };
    let rows: Vec<_> = [32, 128, 512].into_iter().map(split).collect();
    for (n, (on, off, all)) in [32, 128, 512].iter().zip(&rows) {
        eprintln!(
            "local {n}: on the box {} px RMSE {:.4}, off it {} px RMSE {:.4}, all RMSE {:.4} FLIP {:.4}",
            on.pixels, on.rmse, off.pixels, off.rmse, all.rmse, all.flip_mean
        );
    }
    assert!(rows[0].0.pixels > 5000 && rows[0].1.pixels > 1000, "both parts of the mask are populated");
    let slack = 3.0 * 2f64.sqrt() * t.noise_rmse;
    let on: Vec<f64> = rows.iter().map(|r| r.0.rmse).collect();
    assert!(on[1] <= on[0] + slack && on[2] <= on[1] + slack && on[2] < 0.7 * on[0], "on the box: {on:?}, slack {slack}");
    let flip: Vec<f64> = rows.iter().map(|r| r.2.flip_mean).collect();
    assert!(flip[1] <= flip[0] && flip[2] <= flip[1] + 0.002, "FLIP over the mask: {flip:?}");
}

#[test]
fn window_resolves_probe_size_auto_before_it_opens() {
    // Without --max-error: a usage error, before any window or device.
    let o = common::run(common::refllab().args(["window", "--probe-size", "auto", "--frames", "1"]));
    assert_eq!(o.status.code(), Some(2), "{}", common::text(&o));
    assert!(common::text(&o).contains("--max-error"), "{}", common::text(&o));
    // With a budget every size meets, auto picks the smallest, logged before the window is opened (here it
    // cannot be: no display, so the run then fails; the choice is what is checked).
    let o = common::run(
        common::refllab()
            .args(["window", "--probe-size", "auto", "--max-error", "1e9", "--size", "64x36", "--frames", "1"])
            .env("RUST_LOG", "info")
            .env_remove("DISPLAY")
            .env_remove("WAYLAND_DISPLAY"),
    );
    let text = common::text(&o);
    assert!(text.contains("probe size auto: ") && text.contains(": 32² (RMSE"), "{text}");
    // Control: a fixed size runs no measurement.
    let o = common::run(
        common::refllab()
            .args(["window", "--probe-size", "64", "--size", "64x36", "--frames", "1"])
            .env("RUST_LOG", "info")
            .env_remove("DISPLAY")
            .env_remove("WAYLAND_DISPLAY"),
    );
    assert!(!common::text(&o).contains("probe size auto"), "{}", common::text(&o));
}
