//! Animation loading: the Khronos samples and tests/data/cubic_spline.gltf
//! sampled at chosen times against hand-computed values, the dynamic
//! marking rules, what is warned about, and bad animations refused with
//! their pointer.

use std::f32::consts::FRAC_1_SQRT_2 as H;
use std::path::PathBuf;

use glam::Vec3;
use serde_json::{Value, json};

use super::load;
use super::tests::{TRI, doc, f32s, load_json, pointer};
use crate::scene::{Instance, Motion, Scene};

fn data(rel: &str) -> Scene {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data").join(rel);
    load(&p).unwrap_or_else(|e| panic!("{rel}: {e}"))
}

fn instance<'a>(s: &'a Scene, node: &str) -> &'a Instance {
    s.instances.iter().find(|i| i.node == node).unwrap_or_else(|| panic!("no instance of {node}"))
}

fn near(got: Vec3, want: Vec3, what: &str) {
    assert!((got - want).abs().max_element() < 1e-4, "{what}: got {got}, want {want}");
}

/// The angle about +Z (degrees) that `i` turns +X through at `t`.
fn z_angle(i: &Instance, t: f32) -> f32 {
    let x = i.world_at(t).transform_vector3(Vec3::X);
    x.y.atan2(x.x).to_degrees()
}

#[test]
fn animated_triangle_rotates_by_slerp() {
    // Keys at 0, .25, .5, .75, 1: 0°, 90°, 180°, 270° (stored as
    // (0,0,.707,-.707)), 360° (stored as identity, the far side of the
    // double cover from the previous key).
    let s = data("khronos/AnimatedTriangle.gltf");
    let tri = instance(&s, "/nodes/0");
    assert!(tri.is_dynamic() && !s.warnings.iter().any(|w| w.pointer.starts_with("/animations")), "{:?}", s.warnings);
    for (t, want) in [(-1.0, 0.0), (0.0, 0.0), (0.125, 45.0), (0.25, 90.0), (0.375, 135.0), (0.625, -135.0), (0.875, -45.0), (5.0, 0.0)] {
        let got = z_angle(tri, t);
        assert!((got - want).abs() < 0.05, "t = {t}: {got}° (want {want}°)");
    }
    assert!((z_angle(tri, 0.5).abs() - 180.0).abs() < 0.05);
}

#[test]
fn box_animated_moves_the_child_with_its_parent() {
    // Node 0 (translation: y 0 → 2.52 over 0..1.25, held to 2.5, back to 0
    // at 3.708) → node 1 → node 2 (rotation: identity at 1.25 to 180°
    // about X at 2.5, drawn by mesh 0). Node 3 is a static root.
    let s = data("khronos/BoxAnimated.gltf");
    let inner = instance(&s, "/nodes/2");
    assert!(matches!(inner.motion, Some(Motion::Animated(_))));
    assert!(!instance(&s, "/nodes/3").is_dynamic(), "the unanimated root sibling stays static");
    let at = |t: f32| (inner.world_at(t).transform_point3(Vec3::ZERO), inner.world_at(t).transform_vector3(Vec3::Y));
    let mid = (2.5 + 3.708_33) / 2.0;
    for (t, y, up) in [
        (0.0, 0.0, Vec3::Y),
        (0.625, 1.26, Vec3::Y),
        (1.25, 2.52, Vec3::Y),
        (1.875, 2.52, Vec3::Z), // halfway through the rotation: 90° about +X
        (2.5, 2.52, -Vec3::Y),
        (mid, 1.26, -Vec3::Y),
        (10.0, 0.0, -Vec3::Y),
    ] {
        let (origin, axis) = at(t);
        near(origin, Vec3::new(0.0, y, 0.0), &format!("origin at {t}"));
        near(axis, up, &format!("+Y at {t}"));
    }
}

#[test]
fn cubic_spline_with_non_uniform_keys() {
    // tests/data/cubic_spline.py: keys at 0, 0.5, 2.0. Node 0 translation x:
    // values 0, 1, 3; out-tangent 2 at key 0, in-tangent 1 and out-tangent
    // -1 at key 1. Node 1 (rest (0,1,0)) rotation about Z: 0°, 90°, 180°,
    // zero tangents. p(s) = h00·v_k + td·h10·b_k + h01·v_k+1 + td·h11·a_k+1.
    //  t = 0.25: td 0.5, s 1/2 → x = 0.0625·2 + 0.5·1 − 0.0625·1 = 0.5625;
    //            rotation (q0 + q1)/2 normalised = 45°.
    //  t = 1.0:  td 1.5, s 1/3 → x = 20/27 − (2/9)·1 + (7/27)·3 = 35/27;
    //            rotation ∝ (20/27)·(0,0,h,h) + (7/27)·(0,0,1,0), i.e. an
    //            angle of 2·atan2(20h + 7, 20h).
    //  t = 1.25: td 1.5, s 1/2 → x = 0.5 − 0.1875 + 1.5 = 1.8125.
    let s = data("cubic_spline.gltf");
    let turner = instance(&s, "/nodes/1");
    assert!(!instance(&s, "/nodes/2").is_dynamic());
    let a1 = (2.0 * (20.0 * H + 7.0).atan2(20.0 * H)).to_degrees();
    let a1_25 = {
        // s = 1/2: (q1 + q2)/2, angle 2·atan2(h + 1, h).
        (2.0 * (H + 1.0).atan2(H)).to_degrees()
    };
    for (t, x, angle) in
        [(-1.0, 0.0, 0.0), (0.25, 0.5625, 45.0), (0.5, 1.0, 90.0), (1.0, 35.0 / 27.0, a1), (1.25, 1.8125, a1_25), (3.0, 3.0, 180.0)]
    {
        let r = angle.to_radians();
        let want = Vec3::new(x + r.cos(), 1.0 + r.sin(), 0.0);
        near(turner.world_at(t).transform_point3(Vec3::X), want, &format!("t = {t}"));
    }
}

/// A triangle plus one animation sampler: `times` and `values` (as
/// `out_type`) with `interp`, driving `path` of node 0.
fn animated(times: &[f32], values: &[f32], out_type: &str, interp: &str, path: &str) -> Value {
    let (mut buf, at_times) = (f32s(&TRI), 36);
    buf.extend(f32s(times));
    let at_values = buf.len();
    buf.extend(f32s(values));
    let n = match out_type {
        "VEC4" => 4,
        _ => 3,
    };
    doc(
        &buf,
        json!({
            "bufferViews": [
                {"buffer": 0, "byteLength": 36},
                {"buffer": 0, "byteOffset": at_times, "byteLength": 4 * times.len()},
                {"buffer": 0, "byteOffset": at_values, "byteLength": 4 * values.len()}
            ],
            "accessors": [
                {"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]},
                {"bufferView": 1, "componentType": 5126, "count": times.len(), "type": "SCALAR"},
                {"bufferView": 2, "componentType": 5126, "count": values.len() / n, "type": out_type}
            ],
            "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
            "nodes": [{"mesh": 0}],
            "scenes": [{"nodes": [0]}],
            "animations": [{"samplers": [{"input": 1, "output": 2, "interpolation": interp}], "channels": [{"sampler": 0, "target": {"node": 0, "path": path}}]}]
        }),
    )
}

fn set(d: &mut Value, ptr: &str, v: Value) {
    *d.pointer_mut(ptr).unwrap_or_else(|| panic!("{ptr}")) = v;
}

#[test]
fn step_translation_loads_and_holds_keys() {
    let d = animated(&[0.0, 1.0], &[0.0, 0.0, 0.0, 5.0, 0.0, 0.0], "VEC3", "STEP", "translation");
    let s = load_json("anim-step", &d).unwrap();
    let x = |t: f32| s.instances[0].world_at(t).w_axis.x;
    assert_eq!([x(0.0), x(0.99), x(1.0), x(2.0)], [0.0, 0.0, 5.0, 5.0]);
}

#[test]
fn bad_animations_are_refused_with_their_pointer() {
    let v3 = [0.0f32; 9];
    let cases: Vec<(&str, Value, &str, &str)> = vec![
        (
            "decreasing",
            animated(&[0.0, 2.0, 1.0], &v3, "VEC3", "LINEAR", "translation"),
            "/animations/0/samplers/0/input",
            "strictly increase",
        ),
        (
            "repeated",
            animated(&[0.0, 1.0, 1.0], &v3, "VEC3", "LINEAR", "translation"),
            "/animations/0/samplers/0/input",
            "strictly increase",
        ),
        ("negative", animated(&[-1.0, 1.0, 2.0], &v3, "VEC3", "LINEAR", "translation"), "/animations/0/samplers/0/input", "non-negative"),
        ("infinite", animated(&[0.0, f32::INFINITY], &v3[..6], "VEC3", "LINEAR", "scale"), "/animations/0/samplers/0/input", "finite"),
        (
            "count",
            animated(&[0.0, 1.0], &v3, "VEC3", "LINEAR", "translation"),
            "/animations/0/samplers/0/output",
            "has 3 elements; 2 keys need 2",
        ),
        ("cubic count", animated(&[0.0, 1.0], &v3[..6], "VEC3", "CUBICSPLINE", "translation"), "/animations/0/samplers/0/output", "need 6"),
        ("one cubic key", animated(&[0.0], &v3, "VEC3", "CUBICSPLINE", "translation"), "/animations/0/samplers/0/input", "at least 2"),
        (
            "rotation vec3",
            animated(&[0.0, 1.0], &v3[..6], "VEC3", "LINEAR", "rotation"),
            "/animations/0/samplers/0/output",
            "expected VEC4",
        ),
        ("zero quaternion", animated(&[0.0], &[0.0; 4], "VEC4", "LINEAR", "rotation"), "/animations/0/samplers/0/output", "zero length"),
        ("interpolation", animated(&[0.0], &v3[..3], "VEC3", "SMOOTH", "scale"), "/animations/0/samplers/0/interpolation", "unknown"),
        ("path", animated(&[0.0], &v3[..3], "VEC3", "LINEAR", "shear"), "/animations/0/channels/0/target/path", "unknown animation path"),
    ];
    for (tag, d, want_ptr, want_text) in cases {
        let e = load_json(&format!("anim-bad-{}", tag.replace(' ', "-")), &d).err().unwrap_or_else(|| panic!("{tag}: accepted"));
        assert_eq!(pointer(&e), want_ptr, "{tag}: {e}");
        assert!(e.to_string().contains(want_text), "{tag}: {e}");
    }
    // A finite key that throws the mesh beyond ±1e18 is refused at the node, like a rest transform.
    let d = animated(&[0.0, 1.0], &[0.0, 0.0, 0.0, 1e30, 0.0, 0.0], "VEC3", "LINEAR", "translation");
    let e = load_json("anim-bad-far", &d).unwrap_err();
    assert_eq!((pointer(&e).as_str(), e.to_string().contains("as animated: at t = 1 s")), ("/nodes/0", true), "{e}");
    let mut d = animated(&[0.0], &v3[..3], "VEC3", "LINEAR", "scale");
    set(&mut d, "/accessors/1/type", json!("VEC2"));
    set(&mut d, "/bufferViews/1/byteLength", json!(8));
    let e = load_json("anim-bad-input-type", &d).unwrap_err();
    assert_eq!((pointer(&e).as_str(), e.to_string().contains("expected SCALAR FLOAT")), ("/animations/0/samplers/0/input", true), "{e}");
    for (tag, at, v, want_ptr) in [
        ("sampler", "/animations/0/channels/0/sampler", json!(3), "/animations/0/channels/0/sampler"),
        ("node", "/animations/0/channels/0/target/node", json!(9), "/animations/0/channels/0/target/node"),
        ("matrix", "/nodes/0", json!({"mesh": 0, "matrix": [1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1]}), "/animations/0/channels/0/target/node"),
        ("output index", "/animations/0/samplers/0/output", json!(7), "/animations/0/samplers/0/output"),
    ] {
        let mut d = animated(&[0.0], &v3[..3], "VEC3", "LINEAR", "scale");
        set(&mut d, at, v);
        let e = load_json(&format!("anim-bad-{tag}"), &d).err().unwrap_or_else(|| panic!("{tag}: accepted"));
        assert_eq!(pointer(&e), want_ptr, "{tag}: {e}");
    }
}

#[test]
fn normalised_integer_rotations_are_read() {
    // SHORT normalised (0, 0, 32767, 32767): 90° about Z once normalised.
    let mut d = animated(&[0.0], &[0.0; 2], "VEC4", "LINEAR", "rotation");
    let shorts: Vec<u8> = [0i16, 0, 32767, 32767].iter().flat_map(|v| v.to_le_bytes()).collect();
    let mut buf = f32s(&TRI);
    buf.extend(f32s(&[0.0]));
    buf.extend(shorts);
    let fresh = doc(&buf, json!({}));
    set(&mut d, "/buffers", fresh["buffers"].clone());
    set(&mut d, "/accessors/2", json!({"bufferView": 2, "componentType": 5122, "normalized": true, "count": 1, "type": "VEC4"}));
    let s = load_json("anim-i16", &d).unwrap();
    let x = s.instances[0].world_at(0.0).transform_vector3(Vec3::X);
    near(x, Vec3::Y, "+X turned 90°");
    // The same data not normalised is refused (glTF §3.11).
    set(&mut d, "/accessors/2/normalized", json!(false));
    let e = load_json("anim-i16-raw", &d).unwrap_err();
    assert_eq!(pointer(&e), "/animations/0/samplers/0/output", "{e}");
}

#[test]
fn dynamic_marking_rules() {
    // 0 (animated) → 1; 2 root sibling; 3 extras dynamic → 4; 5 extras
    // with a non-boolean flag; 6 skinned and animated.
    let mut d = animated(&[0.0, 1.0], &[0.0, 0.0, 0.0, 1.0, 0.0, 0.0], "VEC3", "LINEAR", "translation");
    set(
        &mut d,
        "/nodes",
        json!([
            {"mesh": 0, "children": [1]},
            {"mesh": 0, "translation": [0, 1, 0]},
            {"mesh": 0, "translation": [3, 0, 0]},
            {"mesh": 0, "extras": {"refllab": {"dynamic": true}}, "children": [4]},
            {"mesh": 0},
            {"mesh": 0, "extras": {"refllab": {"dynamic": "yes"}}},
            {"mesh": 0, "skin": 0}
        ]),
    );
    set(&mut d, "/scenes/0/nodes", json!([0, 2, 3, 5, 6]));
    d["skins"] = json!([{"joints": [2]}]);
    d["animations"][0]["channels"].as_array_mut().unwrap().push(json!({"sampler": 0, "target": {"node": 6, "path": "translation"}}));
    let s = load_json("anim-marking", &d).unwrap();
    let dynamic = |n: usize| instance(&s, &format!("/nodes/{n}")).is_dynamic();
    assert_eq!((0..7).map(dynamic).collect::<Vec<_>>(), [true, true, false, true, true, false, false]);
    let child = instance(&s, "/nodes/1");
    assert_eq!(child.world_at(0.5).w_axis.truncate(), Vec3::new(0.5, 1.0, 0.0), "the child follows its animated parent");
    assert_eq!(instance(&s, "/nodes/3").world_at(0.5), instance(&s, "/nodes/3").world, "declared: drawn at rest");
    assert_eq!(instance(&s, "/nodes/6").world_at(0.5), instance(&s, "/nodes/6").world, "skinned: drawn at rest");
    let warned = |ptr: &str| s.warnings.iter().any(|w| w.pointer == ptr);
    assert!(warned("/nodes/5/extras/refllab/dynamic") && warned("/nodes/6/skin"), "{:?}", s.warnings);
    // The static bounds (what the bake sees) hold node 2 and the skinned 6 only.
    assert_eq!(s.static_bounds().max.x, 3.0 + 1.0);
    assert_eq!(s.static_bounds().min.x, 0.0);
}

#[test]
fn weights_pointer_and_nodeless_channels_warn_once() {
    let mut d = animated(&[0.0], &[1.0; 3], "VEC3", "LINEAR", "weights");
    let channels = json!([
        {"sampler": 0, "target": {"node": 0, "path": "weights"}},
        {"sampler": 0, "target": {"node": 0, "path": "weights"}},
        {"sampler": 0, "target": {"path": "pointer", "extensions": {"KHR_animation_pointer": {"pointer": "/materials/0/alphaCutoff"}}}},
        {"sampler": 0, "target": {"path": "scale"}},
        {"sampler": 0, "target": {"node": 0, "path": "scale"}},
        {"sampler": 0, "target": {"node": 0, "path": "scale"}}
    ]);
    set(&mut d, "/animations/0/channels", channels);
    let s = load_json("anim-warn", &d).unwrap();
    let at = |ptr: &str| s.warnings.iter().filter(|w| w.pointer == ptr).map(|w| w.message.clone()).collect::<Vec<_>>();
    let weights = at("/animations/0/channels/0");
    assert!(weights.len() == 1 && weights[0].starts_with("2 channel(s) ignored: morph target weights"), "{weights:?}");
    assert!(at("/animations/0/channels/1").is_empty(), "the second weights channel is counted, not warned again");
    assert_eq!(at("/animations/0/channels/2").len(), 1, "pointer");
    assert_eq!(at("/animations/0/channels/3").len(), 1, "no node");
    assert_eq!(at("/animations/0/channels/5").len(), 1, "duplicate target: the first wins");
    assert!(s.instances[0].is_dynamic(), "the scale channel still animates node 0");
}
