//! Probe declarations (parsing, validation, messages), the default probe,
//! influence, blend weights and per-primitive selection.

use glam::{Mat4, Vec3};

use super::probe::*;
use crate::scene::{Aabb, SceneError, SceneWarning};

fn parse(extras: &str, world: Mat4) -> (Result<Option<Probe>, SceneError>, Vec<SceneWarning>) {
    let mut w = Vec::new();
    let r = probe_from_extras(extras, "/nodes/3", "room.gltf", world, glam::DVec3::ZERO, &mut w);
    (r, w)
}

fn probe_json(body: &str) -> String {
    format!(r#"{{"refllab": {{"probe": {body}}}}}"#)
}

fn err(extras: &str) -> String {
    match parse(extras, Mat4::IDENTITY).0 {
        Err(e) => e.to_string(),
        Ok(p) => panic!("{extras}: expected an error, got {p:?}"),
    }
}

fn aabb(min: [f32; 3], max: [f32; 3]) -> Aabb {
    Aabb { min: Vec3::from(min), max: Vec3::from(max) }
}

#[test]
fn a_probe_from_node_extras() {
    let world = Mat4::from_translation(Vec3::new(1.0, 2.0, 3.0)) * Mat4::from_rotation_y(0.7) * Mat4::from_scale(Vec3::splat(2.0));
    let (p, w) = parse(&probe_json(r#"{"box_min": [-4, 0, -5.5], "box_max": [6, 3.5, 5], "size": 512}"#), world);
    let p = p.unwrap().unwrap();
    assert!(w.is_empty(), "{w:?}");
    assert_eq!(p.node.as_deref(), Some("/nodes/3"));
    assert_eq!(p.capture, Vec3::new(1.0, 2.0, 3.0), "the node's world translation");
    assert_eq!(p.bounds, aabb([-4.0, 0.0, -5.5], [6.0, 3.5, 5.0]));
    assert_eq!(p.size, Some(512));
    assert_eq!(p.size_or(256), 512);
    assert!((p.blend_distance - 0.35).abs() < 1e-6, "10% of the smallest extent (3.5): {}", p.blend_distance);

    // Without size; size as an integer-valued float (what a Blender float property gives).
    let (p, _) = parse(&probe_json(r#"{"box_min": [0, 0, 0], "box_max": [1, 1, 1]}"#), Mat4::from_translation(Vec3::splat(0.5)));
    assert_eq!(p.unwrap().unwrap().size_or(256), 256);
    let (p, _) = parse(&probe_json(r#"{"box_min": [0, 0, 0], "box_max": [1, 1, 1], "size": 128.0}"#), Mat4::IDENTITY);
    assert_eq!(p.unwrap().unwrap().size, Some(128));
}

#[test]
fn extras_without_a_probe_are_not_a_probe() {
    for extras in
        [r#"{}"#, r#"{"refllab": {"reflection": 0.5}}"#, r#"{"other": {"probe": 1}}"#, "7", "[1, 2]", "not json", r#"{"refllab": 3}"#]
    {
        let (p, w) = parse(extras, Mat4::IDENTITY);
        assert!(matches!(p, Ok(None)), "{extras}: {p:?}");
        assert!(w.is_empty());
    }
}

#[test]
fn inverted_and_zero_volume_boxes_are_refused_naming_the_node() {
    assert_eq!(
        err(&probe_json(r#"{"box_min": [2, 0, 0], "box_max": [1, 1, 1]}"#)),
        "room.gltf: /nodes/3: probe box is inverted (box_min.x 2 > box_max.x 1)"
    );
    assert_eq!(
        err(&probe_json(r#"{"box_min": [0, 0, 0], "box_max": [1, 0, 1]}"#)),
        "room.gltf: /nodes/3: probe box has zero volume (box_min.y 0 = box_max.y 0)"
    );
    assert_eq!(
        err(&probe_json(r#"{"box_min": [0, 0, 5.5], "box_max": [1, 1, -2.25]}"#)),
        "room.gltf: /nodes/3: probe box is inverted (box_min.z 5.5 > box_max.z -2.25)"
    );
    // Distinct in f64 but equal in f32: zero volume where it matters.
    assert!(err(&probe_json(r#"{"box_min": [0, 0, 100000.0001], "box_max": [1, 1, 100000.0002]}"#)).contains("zero volume (box_min.z"));
    // The pointer is the node's, for tools that look it up.
    let (e, _) = parse(&probe_json(r#"{"box_min": [2, 0, 0], "box_max": [1, 1, 1]}"#), Mat4::IDENTITY);
    assert_eq!(e.unwrap_err().pointer(), Some("/nodes/3"));
}

#[test]
fn malformed_fields_are_refused_with_their_pointer() {
    let cases = [
        (r#""yes""#, "/nodes/3/extras/refllab/probe", "probe must be an object"),
        (r#"{"box_max": [1, 1, 1]}"#, "/nodes/3/extras/refllab/probe", "probe has no box_min"),
        (r#"{"box_min": [0, 0, 0]}"#, "/nodes/3/extras/refllab/probe", "probe has no box_max"),
        (r#"{"box_min": [0, 0], "box_max": [1, 1, 1]}"#, "/nodes/3/extras/refllab/probe/box_min", "box_min must be [x, y, z]"),
        (r#"{"box_min": [0, 0, 0], "box_max": {"x": 1}}"#, "/nodes/3/extras/refllab/probe/box_max", "box_max must be [x, y, z]"),
        (r#"{"box_min": [0, "a", 0], "box_max": [1, 1, 1]}"#, "/nodes/3/extras/refllab/probe/box_min", "box_min[1] must be a number"),
        (
            r#"{"box_min": [0, 0, 0], "box_max": [1, 1e39, 1]}"#,
            "/nodes/3/extras/refllab/probe/box_max",
            "box_max[1] = 1e+39 is beyond ±1e18",
        ),
        (r#"{"box_min": [-2e18, 0, 0], "box_max": [1, 1, 1]}"#, "/nodes/3/extras/refllab/probe/box_min", "beyond ±1e18"),
        (r#"{"box_min": [0, 0, 0], "box_max": [1, 1, 1], "size": 255}"#, "/nodes/3/extras/refllab/probe/size", "power of two"),
        (r#"{"box_min": [0, 0, 0], "box_max": [1, 1, 1], "size": 8}"#, "/nodes/3/extras/refllab/probe/size", "from 16 to 4096"),
        (r#"{"box_min": [0, 0, 0], "box_max": [1, 1, 1], "size": 8192}"#, "/nodes/3/extras/refllab/probe/size", "from 16 to 4096"),
        (r#"{"box_min": [0, 0, 0], "box_max": [1, 1, 1], "size": 256.5}"#, "/nodes/3/extras/refllab/probe/size", "whole number"),
        (r#"{"box_min": [0, 0, 0], "box_max": [1, 1, 1], "size": -256}"#, "/nodes/3/extras/refllab/probe/size", "whole number"),
        (r#"{"box_min": [0, 0, 0], "box_max": [1, 1, 1], "size": "256"}"#, "/nodes/3/extras/refllab/probe/size", "whole number"),
        (r#"{"box_min": [0, 0, 0], "box_max": [1, 1, 1], "size": 1e20}"#, "/nodes/3/extras/refllab/probe/size", "whole number"),
    ];
    for (body, pointer, text) in cases {
        let (r, _) = parse(&probe_json(body), Mat4::IDENTITY);
        let e = r.expect_err(body);
        assert_eq!(e.pointer(), Some(pointer), "{body}: {e}");
        assert!(e.to_string().starts_with(&format!("room.gltf: {pointer}: ")), "{body}: {e}");
        assert!(e.to_string().contains(text), "{body}: {e}");
    }
    assert!(check_size(16).is_ok() && check_size(4096).is_ok() && check_size(DEFAULT_SIZE).is_ok());
    assert!(check_size(0).is_err() && check_size(4097).is_err() && check_size(8).is_err());
}

#[test]
fn a_capture_outside_its_box_is_clamped_with_a_warning() {
    let (p, w) = parse(&probe_json(r#"{"box_min": [-1, 0, -1], "box_max": [1, 2, 1]}"#), Mat4::from_translation(Vec3::new(0.5, 5.0, -3.0)));
    let p = p.unwrap().unwrap();
    assert_eq!(p.capture, Vec3::new(0.5, 2.0, -1.0));
    assert_eq!(w.len(), 1, "{w:?}");
    assert_eq!(w[0].pointer, "/nodes/3");
    assert!(w[0].message.contains("outside its box") && w[0].message.contains("clamped"), "{}", w[0]);
    // On the boundary is inside: no warning.
    let (p, w) = parse(&probe_json(r#"{"box_min": [-1, 0, -1], "box_max": [1, 2, 1]}"#), Mat4::from_translation(Vec3::new(1.0, 0.0, 0.0)));
    assert_eq!(p.unwrap().unwrap().capture, Vec3::new(1.0, 0.0, 0.0));
    assert!(w.is_empty());
}

#[test]
fn unknown_probe_keys_are_warned_about() {
    let (p, w) = parse(&probe_json(r#"{"box_min": [0, 0, 0], "box_max": [1, 1, 1], "blend": 2, "boxmax": [3, 3, 3]}"#), Mat4::IDENTITY);
    assert!(p.unwrap().is_some());
    let ptrs: Vec<&str> = w.iter().map(|w| w.pointer.as_str()).collect();
    assert_eq!(ptrs, ["/nodes/3/extras/refllab/probe/blend", "/nodes/3/extras/refllab/probe/boxmax"]);
}

#[test]
fn the_default_probe_surrounds_the_static_geometry() {
    let b = aabb([-5.0, 0.0, -4.0], [5.0, 3.0, 4.0]);
    let p = default_probe(b);
    assert_eq!((p.node.clone(), p.capture, p.bounds, p.size), (None, Vec3::new(0.0, 1.5, 0.0), b, None));
    assert!((p.blend_distance - 0.3).abs() < 1e-6);
    // Declared probes win; none declared gives the default.
    assert_eq!(resolve_probes(&[], b), vec![p.clone()]);
    let declared = Probe::new(Some("/nodes/0".into()), Vec3::ZERO, aabb([-1.0; 3], [1.0; 3]), Some(64));
    assert_eq!(resolve_probes(std::slice::from_ref(&declared), b), vec![declared]);
}

#[test]
fn degenerate_default_bounds_are_inflated() {
    // A single flat quad: zero height → 1/1000 of its size, centred.
    let p = default_probe(aabb([-2.0, 1.0, -3.0], [2.0, 1.0, 3.0]));
    assert_eq!(p.capture, Vec3::new(0.0, 1.0, 0.0));
    assert_eq!((p.bounds.min.x, p.bounds.max.x, p.bounds.min.z, p.bounds.max.z), (-2.0, 2.0, -3.0, 3.0));
    assert!((p.bounds.extent().y - 6e-3).abs() < 1e-7, "{:?}", p.bounds);
    assert!(check_box(p.bounds.min, p.bounds.max).is_ok());
    assert!(p.blend_distance > 0.0);
    // A flat quad at 1e5: still distinct f32 faces, and the same relative thickness.
    let p = default_probe(aabb([1e5 - 2.0, 1e5, 1e5 - 3.0], [1e5 + 2.0, 1e5, 1e5 + 3.0]));
    assert!(check_box(p.bounds.min, p.bounds.max).is_ok(), "{:?}", p.bounds);
    assert!(p.bounds.extent().y >= 6e-3 && p.bounds.extent().y < 0.25, "{:?}", p.bounds.extent());
    // A line, a point, an empty scene, a point far away.
    for b in [aabb([0.0, 0.0, 0.0], [4.0, 0.0, 0.0]), aabb([3.0; 3], [3.0; 3]), Aabb::EMPTY, aabb([1e7; 3], [1e7; 3])] {
        let p = default_probe(b);
        assert!(check_box(p.bounds.min, p.bounds.max).is_ok(), "{b:?}: {:?}", p.bounds);
        assert!(p.bounds.min.cmple(p.capture).all() && p.capture.cmple(p.bounds.max).all());
        assert!(p.blend_distance > 0.0 && p.blend_distance.is_finite());
    }
    assert_eq!(default_probe(Aabb::EMPTY).bounds, aabb([-1.0; 3], [1.0; 3]));
    assert_eq!(default_probe(aabb([3.0; 3], [3.0; 3])).bounds, aabb([2.5; 3], [3.5; 3]));
}

fn room(min: [f32; 3], max: [f32; 3]) -> Probe {
    let b = aabb(min, max);
    Probe::new(None, b.center(), b, None)
}

fn sum(w: &ProbeWeights) -> f32 {
    w.probes[0].1 + w.probes[1].1 + w.env
}

#[test]
fn one_probe_full_inside_and_on_its_faces_fading_outside() {
    let probes = [room([-5.0, 0.0, -5.0], [5.0, 4.0, 5.0])];
    let b = probes[0].blend_distance;
    assert!((b - 0.4).abs() < 1e-6);
    for p in [Vec3::ZERO, Vec3::new(5.0, 0.0, -5.0), Vec3::new(0.0, 0.0, 0.0), Vec3::new(1.0, 4.0, 2.0)] {
        assert_eq!(probe_weights(p, &probes), ProbeWeights { probes: [(0, 1.0), (0, 0.0)], env: 0.0 }, "{p}");
    }
    let w = probe_weights(Vec3::new(0.0, -0.2, 0.0), &probes);
    assert!((w.probes[0].1 - 0.5).abs() < 1e-6 && (w.env - 0.5).abs() < 1e-6, "{w:?}");
    // Chebyshev distance: at a corner the fade follows the worst axis.
    let w = probe_weights(Vec3::new(5.1, -0.3, 5.2), &probes);
    assert!((w.probes[0].1 - 0.25).abs() < 1e-5, "{w:?}");
    assert_eq!(probe_weights(Vec3::new(0.0, 10.0, 0.0), &probes).env, 1.0);
    assert_eq!(probe_weights(Vec3::ZERO, &[]), ProbeWeights { probes: [(0, 0.0); 2], env: 1.0 });
}

/// Weights along a line through `probes`, in small steps: they sum to 1 and
/// never jump by more than the influence's slope allows.
fn assert_continuous(probes: &[Probe], from: Vec3, to: Vec3) {
    let steps = 20_000;
    let step_len = (to - from).length() / steps as f32;
    let slope = probes.iter().map(|p| 1.0 / p.blend_distance).fold(0.0f32, f32::max);
    let weight_of = |w: &ProbeWeights, k: usize| -> f32 { w.probes.iter().filter(|(i, _)| *i == k).map(|(_, w)| *w).sum() };
    let mut prev: Option<ProbeWeights> = None;
    for s in 0..=steps {
        let p = from + (to - from) * (s as f32 / steps as f32);
        let w = probe_weights(p, probes);
        assert!((sum(&w) - 1.0).abs() < 1e-6, "{p}: {w:?} sums to {}", sum(&w));
        assert!(w.probes.iter().all(|(_, x)| (0.0..=1.0).contains(x)) && (0.0..=1.0).contains(&w.env), "{p}: {w:?}");
        if let Some(q) = prev {
            // Each weight is a product of two influences: its slope is at most 2 × the steepest one.
            let bound = 2.0 * slope * step_len * 1.01 + 1e-6;
            for k in 0..probes.len() {
                let jump = (weight_of(&w, k) - weight_of(&q, k)).abs();
                assert!(jump <= bound, "{p}: probe {k} jumps by {jump} (bound {bound}): {q:?} → {w:?}");
            }
            assert!((w.env - q.env).abs() <= bound, "{p}: env jumps: {q:?} → {w:?}");
        }
        prev = Some(w);
    }
}

#[test]
fn blend_weights_are_continuous_across_box_faces() {
    // Two rooms sharing the face x = 0, the second bigger; a nested alcove
    // probe inside the first; a line crossing all of them and leaving both.
    let a = room([-6.0, 0.0, -3.0], [0.0, 3.0, 3.0]);
    let b = room([0.0, 0.0, -4.0], [10.0, 4.0, 4.0]);
    let alcove = room([-5.0, 0.5, -1.0], [-3.0, 2.0, 1.0]);
    let probes = [a.clone(), b.clone(), alcove];
    assert_continuous(&probes, Vec3::new(-8.0, 1.0, 0.3), Vec3::new(12.0, 1.2, -0.2));
    assert_continuous(&probes, Vec3::new(-4.0, -1.0, 0.0), Vec3::new(-4.0, 5.0, 0.0));
    assert_continuous(&probes[..2], Vec3::new(-1.0, 1.0, -5.0), Vec3::new(1.0, 1.0, 5.0));

    // On the shared face: the smaller room (a) over the bigger one.
    let w = probe_weights(Vec3::new(0.0, 1.0, 0.0), &probes);
    assert_eq!(w, ProbeWeights { probes: [(0, 1.0), (1, 0.0)], env: 0.0 });
    // Half-way through a's blend band, inside b: a half, b the rest, no env.
    let w = probe_weights(Vec3::new(a.blend_distance * 0.5, 1.0, 0.0), &probes);
    assert!((w.probes[0].1 - 0.5).abs() < 1e-5 && (w.probes[1].1 - 0.5).abs() < 1e-5 && w.env.abs() < 1e-6, "{w:?}");
    // Inside the alcove: the alcove alone, though it lies inside a.
    let w = probe_weights(Vec3::new(-4.0, 1.0, 0.0), &probes);
    assert_eq!(w.probes[0], (2, 1.0));
    assert_eq!(w.env, 0.0);
    assert_eq!(specificity_order(&probes), vec![2, 0, 1]);
}

#[test]
fn weights_sum_to_one_everywhere() {
    let probes =
        [room([-6.0, 0.0, -3.0], [0.0, 3.0, 3.0]), room([-1.0, 0.0, -4.0], [10.0, 4.0, 4.0]), room([-2.0, -1.0, -2.0], [2.0, 1.0, 2.0])];
    let mut s = 7u32;
    for _ in 0..20_000 {
        let mut next = || {
            s ^= s << 13;
            s ^= s >> 17;
            s ^= s << 5;
            s as f32 / u32::MAX as f32
        };
        let p = Vec3::new(next() * 20.0 - 9.0, next() * 8.0 - 2.0, next() * 10.0 - 5.0);
        let w = probe_weights(p, &probes);
        assert!((sum(&w) - 1.0).abs() < 1e-6, "{p}: {w:?}");
        assert!(w.probes[0].0 < probes.len() && w.probes[1].0 < probes.len());
    }
}

#[test]
fn blend_weights_twin() {
    assert_eq!(probe_blend_weights(1.0, 1.0), [1.0, 0.0, 0.0]);
    assert_eq!(probe_blend_weights(0.0, 1.0), [0.0, 1.0, 0.0]);
    assert_eq!(probe_blend_weights(0.0, 0.0), [0.0, 0.0, 1.0]);
    assert_eq!(probe_blend_weights(0.5, 0.5), [0.5, 0.25, 0.25]);
    assert_eq!(probe_influence(Vec3::new(1.5, 0.0, 0.0), Vec3::splat(-1.0), Vec3::splat(1.0), 1.0), 0.5);
}

#[test]
fn each_primitive_uses_the_probe_whose_box_contains_it() {
    let probes =
        [room([-6.0, 0.0, -3.0], [0.0, 3.0, 3.0]), room([0.0, 0.0, -4.0], [10.0, 4.0, 4.0]), room([-5.0, 0.5, -1.0], [-3.0, 2.0, 1.0])];
    // A floor lying on a's bottom face (and one a rounding error below it).
    assert_eq!(probe_for_bounds(aabb([-6.0, 0.0, -3.0], [0.0, 0.0, 3.0]), Vec3::ZERO, &probes), Some(0));
    assert_eq!(probe_for_bounds(aabb([-6.0, -1e-6, -3.0], [0.0, -1e-6, 3.0]), Vec3::ZERO, &probes), Some(0));
    assert_eq!(probe_for_bounds(aabb([2.0, 1.0, 0.0], [3.0, 2.0, 1.0]), Vec3::ZERO, &probes), Some(1));
    assert_eq!(
        probe_for_bounds(aabb([-4.5, 1.0, -0.5], [-3.5, 1.5, 0.5]), Vec3::ZERO, &probes),
        Some(2),
        "the alcove, not the room around it"
    );
    // Straddling a and b: neither contains it; its centre (x = 0.5) is in b.
    assert_eq!(probe_for_bounds(aabb([-1.0, 1.0, 0.0], [2.0, 2.0, 1.0]), Vec3::ZERO, &probes), Some(1));
    assert_eq!(probe_for_bounds(aabb([20.0; 3], [21.0; 3]), Vec3::ZERO, &probes), None);
    assert_eq!(probe_for_bounds(Aabb::EMPTY, Vec3::ZERO, &probes), None);
}

/// Two rooms of one size sharing the wall x = 0: both boxes contain either
/// face of that wall (a tie in specificity). Each face takes the room it
/// faces; a floor, facing neither, takes the lower index; a primitive with no
/// known facing too. Without the rule, room B's side of the wall took room A's
/// probe and reflected the wrong room.
#[test]
fn a_tie_in_specificity_goes_to_the_box_the_surface_faces() {
    let probes = [room([-5.0, 0.0, -5.0], [0.0, 4.0, 5.0]), room([0.0, 0.0, -5.0], [5.0, 4.0, 5.0])];
    let wall = aabb([0.0, 0.0, -5.0], [0.0, 4.0, -1.5]);
    assert_eq!(probe_for_bounds(wall, Vec3::NEG_X, &probes), Some(0), "the face looking into room A");
    assert_eq!(probe_for_bounds(wall, Vec3::X * 7.0, &probes), Some(1), "the face looking into room B");
    assert_eq!(probe_for_bounds(wall, Vec3::ZERO, &probes), Some(0));
    assert_eq!(probe_for_bounds(aabb([-0.5, 0.0, -1.0], [0.5, 0.0, 1.0]), Vec3::Y, &probes), Some(0), "a threshold: centre tie");
    // Facing never beats specificity: a smaller box containing the wall wins.
    let mut three = probes.to_vec();
    three.push(room([-0.5, 0.0, -5.0], [0.0, 4.0, 0.0]));
    assert_eq!(probe_for_bounds(wall, Vec3::X, &three), Some(2));
}

#[test]
fn shader_params_match_box_project() {
    let p = room([1e5 - 5.0, 1e5, 1e5 - 4.0], [1e5 + 5.0, 1e5 + 3.0, 1e5 + 4.0]);
    let s = p.shader_params();
    assert_eq!(s.box_min_rel, Vec3::new(-5.0, -1.5, -4.0));
    assert_eq!(s.box_max_rel, Vec3::new(5.0, 1.5, 4.0));
    let (pt, r) = (Vec3::new(1e5 + 1.0, 1e5 + 0.5, 1e5 - 2.0), Vec3::new(0.6, -0.8, 0.0));
    let a = super::box_project(pt, r, p.bounds.min, p.bounds.max, p.capture);
    let b = super::box_project_rel(pt - s.capture, r, s.box_min_rel, s.box_max_rel, s.tolerance);
    assert_eq!(a, b);
    assert!(p.volume() > 0.0 && p.volume() == 240.0);
}

#[test]
fn the_loader_refuses_a_bad_probe_naming_its_node() {
    let doc = serde_json::json!({
        "asset": {"version": "2.0"},
        "nodes": [
            {"name": "root", "children": [1]},
            {"name": "probe", "translation": [0, 1, 0],
             "extras": {"refllab": {"probe": {"box_min": [2, 0, 0], "box_max": [1, 1, 1]}}}}
        ],
        "scenes": [{"nodes": [0]}]
    });
    let dir = std::env::temp_dir().join(format!("refllab-probe-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("probe.gltf");
    std::fs::write(&path, serde_json::to_vec(&doc).unwrap()).unwrap();
    let e = crate::scene::gltf_load::load(&path).unwrap_err();
    assert_eq!(e.pointer(), Some("/nodes/1"), "{e}");
    assert!(e.to_string().ends_with("/nodes/1: probe box is inverted (box_min.x 2 > box_max.x 1)"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}
