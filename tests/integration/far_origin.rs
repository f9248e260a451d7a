//! Far from the origin (issue 14, item 6): a scene 1e5 or 1e6 units out is
//! measured exactly like the same scene at the origin, because the loader
//! and `accuracy::translated` keep every position relative to an f64 anchor
//! (`Scene::anchor_for`) and only the truth adds it back, in f64.
//!
//! The negative control is the same far scene with its anchor folded into
//! its f32 positions, which is what the loader and `translated` produced
//! before: at 1e6 f32 keeps 1/16 unit, the camera, lights and instances snap
//! by centimetres, and the reflection term and its truth move with them
//! (measured on the built-in room at 256×144: one floor pixel that then sees
//! the point light's highlight on the chrome sphere carried 98% of the squared
//! error, RMSE 0.2117 against 0.0289).

use crate::common;

use glam::{DMat4, DVec3, Mat4};
use refllab::accuracy::{Config, GpuTerm, Technique, error_of, translated};
use refllab::passes::bake::Prefilter;
use refllab::scene::{Aabb, LightKind, Scene};
use refllab::truth::Truth;
use refllab::vk::{Context, ContextOptions};

const W: u32 = 128;
const H: u32 = 72;

/// The truth and the renderer's reflection term of `scene` (local 128 ggx64, the smooth mask), and their RMSE.
struct Measured {
    truth: Truth,
    term: Vec<[f32; 3]>,
    rmse: f64,
}

fn measure(ctx: &Context, scene: &Scene) -> Measured {
    let truth = refllab::truth::render(scene, &refllab::accuracy::truth_settings(W, H, 0.1)).expect("truth");
    let g = GpuTerm::with_bounces(ctx, scene, W, H, refllab::accuracy::BOUNCES).expect("reflection-free frame");
    let term = g.term(scene, &Config::new(Technique::Local, 128, Prefilter::GGX).apply(g.base())).expect("term");
    let rmse = error_of(&truth, &term).expect("metrics").rmse;
    Measured { truth, term, rmse }
}

/// The largest difference between two images, relative to 1 + the value (linear HDR).
fn worst(a: &[[f32; 3]], b: &[[f32; 3]]) -> f32 {
    a.iter().zip(b).flat_map(|(x, y)| (0..3).map(move |k| (x[k] - y[k]).abs() / (1.0 + x[k].abs()))).fold(0.0, f32::max)
}

/// How far `far` is from `near`: (truth, term, |Δ RMSE|), the masks equal or `None`.
fn distance(near: &Measured, far: &Measured) -> Option<(f32, f32, f64)> {
    (near.truth.mask == far.truth.mask)
        .then(|| (worst(&near.truth.reflection, &far.truth.reflection), worst(&near.term, &far.term), (near.rmse - far.rmse).abs()))
}

/// Within f32 rounding of scene-sized numbers: the same picture and the same error.
fn same(d: Option<(f32, f32, f64)>) -> bool {
    d.is_some_and(|(t, g, e)| t < 1e-3 && g < 1e-3 && e < 1e-4)
}

/// `scene` with its anchor folded into its f32 positions (anchor zero): what
/// the loader and `translated` stored before the anchor.
fn folded(scene: &Scene) -> Scene {
    let mut s = scene.clone();
    let a = DMat4::from_translation(scene.anchor);
    let m = |w: Mat4| (a * w.as_dmat4()).as_mat4();
    let p = |v: glam::Vec3| (v.as_dvec3() + scene.anchor).as_vec3();
    for i in &mut s.instances {
        i.world = m(i.world);
    }
    for l in &mut s.lights {
        if let LightKind::Point { position, .. } = &mut l.kind {
            *position = p(*position);
        }
    }
    for pr in &mut s.probes {
        pr.capture = p(pr.capture);
        pr.bounds = Aabb { min: p(pr.bounds.min), max: p(pr.bounds.max) };
    }
    s.camera.view = (scene.camera.view.as_dmat4() * a.inverse()).as_mat4();
    s.anchor = DVec3::ZERO;
    s
}

fn ctx() -> Context {
    Context::new(&ContextOptions::default()).expect("lavapipe: apt-get install mesa-vulkan-drivers")
}

#[test]
fn the_built_in_room_moved_far_away_measures_like_the_room_at_the_origin() {
    let ctx = ctx();
    let room = refllab::load_scene(None).expect("room");
    let near = measure(&ctx, &room);
    // Off the anchor's grid (64 units), so positions are re-based, not only the anchor moved.
    for d in [1e5, 1e6] {
        let offset = DVec3::new(d + 37.3, d + 0.7, d - 11.1);
        let moved = translated(&room, offset);
        assert!((moved.anchor - offset).abs().max_element() < 64.0, "anchored near the room: {}", moved.anchor);
        let far = distance(&near, &measure(&ctx, &moved));
        eprintln!("room moved {d:e}: (truth, term, |Δ RMSE|) {far:?} against the origin (RMSE {:.4})", near.rmse);
        assert!(same(far), "{d:e}: {far:?}");
        if d == 1e6 {
            // Control: the f32-snapped room is measurably another scene.
            let snapped = distance(&near, &measure(&ctx, &folded(&moved)));
            eprintln!("control, the room snapped in f32 at {d:e}: {snapped:?}");
            assert!(!same(snapped), "{snapped:?}");
        }
    }
}

/// tests/data/peer_room/room.gltf with every root node under one at `offset`
/// (its probe's world-space box moved with it), written to the test folder.
fn far_copy(offset: f64) -> std::path::PathBuf {
    let src = common::repo().join("tests/data/peer_room/room.gltf");
    let mut j: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(src).expect("room.gltf")).expect("json");
    let roots = j["scenes"][0]["nodes"].clone();
    let nodes = j["nodes"].as_array_mut().expect("nodes");
    for n in nodes.iter_mut() {
        if let Some(probe) = n.pointer_mut("/extras/refllab/probe") {
            for corner in ["box_min", "box_max"] {
                for c in probe[corner].as_array_mut().expect("corner") {
                    *c = serde_json::json!(c.as_f64().expect("number") + offset);
                }
            }
        }
    }
    nodes.push(serde_json::json!({ "name": "far_root", "translation": [offset, offset, offset], "children": roots }));
    let root = nodes.len() - 1;
    j["scenes"][0]["nodes"] = serde_json::json!([root]);
    let out = common::out_dir().join(format!("far_room_{offset:e}.gltf"));
    std::fs::write(&out, serde_json::to_string(&j).expect("json")).expect("write");
    out
}

#[test]
fn a_gltf_file_a_million_units_out_loads_anchored_and_renders_like_the_file_at_the_origin() {
    let ctx = ctx();
    let load = |p: &std::path::Path| refllab::scene::gltf_load::load(p).expect("load");
    let near_scene = load(&common::repo().join("tests/data/peer_room/room.gltf"));
    let far_scene = load(&far_copy(1e6));
    assert_eq!(near_scene.anchor, DVec3::ZERO);
    assert_eq!(far_scene.anchor, DVec3::splat(1e6), "the root's position");
    // Stored relative to the anchor: the same numbers as the file at the origin.
    for (a, b) in near_scene.instances.iter().zip(&far_scene.instances) {
        assert!(a.world.abs_diff_eq(b.world, 1e-6), "{} {:?} {:?}", a.node, a.world, b.world);
    }
    assert!(near_scene.camera.view.abs_diff_eq(far_scene.camera.view, 1e-5));
    let (p, q) = (&near_scene.probes[0], &far_scene.probes[0]);
    assert!(p.capture.abs_diff_eq(q.capture, 1e-6) && p.bounds.min.abs_diff_eq(q.bounds.min, 1e-6), "{p:?} {q:?}");
    let near = measure(&ctx, &near_scene);
    let far = distance(&near, &measure(&ctx, &far_scene));
    eprintln!("room.gltf at 1e6: (truth, term, |Δ RMSE|) {far:?} against the origin (RMSE {:.4})", near.rmse);
    assert!(same(far), "{far:?}");
    let snapped = distance(&near, &measure(&ctx, &folded(&far_scene)));
    eprintln!("control, room.gltf at 1e6 snapped in f32: {snapped:?}");
    assert!(!same(snapped), "{snapped:?}");
}
