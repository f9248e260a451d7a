//! The accuracy report's claims, each measured against the ray-traced
//! truth on lavapipe: the box projection beats the infinite lookup on the
//! built-in room, error does not grow with the probe size, a box room seen
//! from the capture point matches up to texel error, `--probe-size auto`
//! sizes a plain room smaller than the built-in one, and `refllab accuracy
//! --quick` writes a report whose JSON holds every configuration and a
//! non-dominated front.
//!
//! Images are small (the tracer runs in the test build) and the truth's mask
//! is limited to the polished floor and the chrome sphere
//! (`max_roughness` 0.1): the surfaces whose reflections a viewer reads,
//! and where the techniques differ most.

mod common;

use glam::{Mat4, Vec2, Vec3};
use refllab::accuracy::{Config, GpuTerm, Technique, error_of};
use refllab::passes::bake::Prefilter;
use refllab::scene::{Camera, Instance, Material, Projection, Scene, shapes};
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

#[test]
fn on_the_built_in_room_local_beats_infinite_and_error_does_not_grow_with_the_probe_size() {
    let (ctx, room) = (ctx(), refllab::load_scene(None).expect("room"));
    let t = truth(&room, 0.01);
    assert!(t.converged, "truth noise {} over {}", t.noise_rmse, t.noise_target);
    let local = |n| rmse(&ctx, &room, &t, Config::new(Technique::Local, n, Prefilter::GGX));
    let e = [local(32), local(128), local(512)];
    let infinite = rmse(&ctx, &room, &t, Config::new(Technique::Infinite, 128, Prefilter::GGX));
    eprintln!(
        "built-in room, RMSE: local at 32/128/512 {e:.4?}, infinite 128 {infinite:.4} ({:.2}x local 128), truth noise {:.1e}",
        infinite / e[1],
        t.noise_rmse
    );
    // The margin the README states: the infinite lookup's error is at least twice the local one.
    assert!(infinite > 2.0 * e[1], "local {}, infinite {infinite}", e[1]);
    // Error does not grow with size, within the truth's noise (both estimates carry it: 3σ of a difference)...
    let slack = 3.0 * 2f64.sqrt() * t.noise_rmse;
    assert!(e[1] <= e[0] + slack && e[2] <= e[1] + slack, "{e:?}");
    // ...and really falls from the coarsest to the finest (so the test could fail).
    assert!(e[2] < 0.9 * e[0], "{e:?}");
    // Negative control: a term that is all zero is far off.
    let zero = vec![[0.0f32; 3]; (W * H) as usize];
    assert!(error_of(&t, &zero).expect("metrics").rmse > 2.0 * e[1]);
}

/// A box room whose walls are the probe's box, flat emissive colours (or, not `coloured`, one grey: nothing to
/// reflect but the room's corners, so a coarse probe holds it), a mirror floor.
fn plain_room(eye: Vec3, target: Vec3, coloured: bool) -> Scene {
    let mut s = refllab::load_scene(None).expect("room");
    s.textures.clear();
    s.images.clear();
    s.lights.clear();
    let colours = if coloured {
        [[1.0, 0.2, 0.1], [0.1, 0.8, 0.2], [0.9, 0.9, 0.8], [0.0; 3], [0.9, 0.8, 0.1], [0.2, 0.3, 1.0]]
    } else {
        [[0.3; 3]; 6]
    };
    let emissive = |c: [f32; 3]| Material {
        base_color_factor: [0.0, 0.0, 0.0, 1.0],
        emissive_factor: c,
        roughness_factor: 1.0,
        metallic_factor: 0.0,
        reflection: Some(0.0),
        double_sided: true,
        ..Material::default()
    };
    s.materials = colours.iter().map(|&c| emissive(c)).collect();
    s.materials[3] = Material { metallic_factor: 1.0, roughness_factor: 0.0, double_sided: true, ..Material::default() };
    let (min, max) = (Vec3::new(-5.0, 0.0, -6.0), Vec3::new(5.0, 3.0, 6.0));
    let (c, h) = ((min + max) * 0.5, (max - min) * 0.5);
    let faces = [
        (Vec3::new(max.x, c.y, c.z), Vec3::Z * h.z, Vec3::Y * h.y),
        (Vec3::new(min.x, c.y, c.z), Vec3::NEG_Z * h.z, Vec3::Y * h.y),
        (Vec3::new(c.x, max.y, c.z), Vec3::X * h.x, Vec3::Z * h.z),
        (Vec3::new(c.x, min.y, c.z), Vec3::X * h.x, Vec3::NEG_Z * h.z),
        (Vec3::new(c.x, c.y, max.z), Vec3::NEG_X * h.x, Vec3::Y * h.y),
        (Vec3::new(c.x, c.y, min.z), Vec3::X * h.x, Vec3::Y * h.y),
    ];
    s.meshes = faces.iter().enumerate().map(|(i, &(o, u, v))| shapes::quad(&format!("face {i}"), o, u, v, Vec2::ONE, i)).collect();
    s.instances =
        (0..6).map(|i| Instance { mesh: i, world: Mat4::IDENTITY, mirrored: false, motion: None, node: format!("face {i}") }).collect();
    s.camera = Camera {
        name: "test".into(),
        view: Mat4::look_at_rh(eye, target, Vec3::Y),
        projection: Projection::Perspective { yfov: 1.2, aspect: None, znear: 0.05, zfar: None },
    };
    s.probes.clear();
    s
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

#[test]
fn accuracy_quick_writes_a_report_with_every_configuration_and_a_non_dominated_front() {
    let out = common::out_dir().join("accuracy-quick");
    let _ = std::fs::remove_dir_all(&out);
    let o = common::run(common::refllab().args(["accuracy", "--quick", "--out"]).arg(&out));
    assert!(o.status.success(), "{}", common::text(&o));
    let r = refllab::accuracy::report::Report::load(&out.join("report.json")).expect("report.json");
    let room = refllab::load_scene(None).expect("room");
    for c in refllab::accuracy::sweep::SweepOptions::quick(&room).configs() {
        assert_eq!(r.rows.iter().filter(|row| row.config == c).count(), 1, "{} missing or repeated", c.label());
    }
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
    let md = std::fs::read_to_string(out.join("report.md")).expect("report.md");
    assert!(md.contains("**"), "the front is bold");
    assert!(image::open(out.join("pareto.png")).is_ok());
}
