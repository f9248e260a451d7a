//! Sampling against hand-computed values: STEP at and between keys,
//! clamping outside the keys, slerp across the double cover, the cubic
//! spline's interval-scaled tangents, and chains composing their links.

use std::f32::consts::FRAC_1_SQRT_2 as H;
use std::sync::Arc;

use glam::{Mat4, Quat, Vec3};

use super::*;

fn vec_track(interpolation: Interpolation, times: &[f32], values: &[[f32; 3]]) -> Track<Vec3> {
    Track { interpolation, times: times.to_vec(), values: values.iter().map(|&v| Vec3::from(v)).collect() }
}

#[test]
fn step_holds_a_key_until_the_next_and_switches_at_it() {
    let t = vec_track(Interpolation::Step, &[1.0, 2.0, 4.0], &[[1.0, 0.0, 0.0], [2.0, 0.0, 0.0], [3.0, 0.0, 0.0]]);
    let x = |time: f32| t.sample(time).x;
    assert_eq!([x(0.0), x(1.0), x(1.5), x(1.999), x(2.0), x(3.9), x(4.0), x(100.0)], [1.0, 1.0, 1.0, 1.0, 2.0, 2.0, 3.0, 3.0]);
}

#[test]
fn linear_clamps_outside_the_keys() {
    let t = vec_track(Interpolation::Linear, &[1.0, 3.0], &[[0.0, 2.0, 0.0], [4.0, 0.0, 0.0]]);
    assert_eq!(t.sample(-5.0), Vec3::new(0.0, 2.0, 0.0), "before the first key");
    assert_eq!(t.sample(f32::NAN), Vec3::new(0.0, 2.0, 0.0), "NaN time reads the first key");
    assert_eq!(t.sample(2.5), Vec3::new(3.0, 0.5, 0.0));
    assert_eq!(t.sample(9.0), Vec3::new(4.0, 0.0, 0.0), "after the last key");
    let one = vec_track(Interpolation::Linear, &[0.5], &[[7.0, 0.0, 0.0]]);
    assert_eq!([one.sample(0.0).x, one.sample(0.5).x, one.sample(3.0).x], [7.0; 3], "a single key is constant");
}

fn angle_z(q: Quat) -> f32 {
    let x = q * Vec3::X;
    x.y.atan2(x.x).to_degrees()
}

#[test]
fn slerp_takes_the_short_way_across_the_double_cover() {
    // 0° and 350° about Z, the second stored as -q: the short way is 10°
    // through 355°, not 350° back through 180°.
    let a = Quat::IDENTITY;
    let b = Quat::from_rotation_z(350f32.to_radians());
    for far in [b, -b] {
        let track = Track { interpolation: Interpolation::Linear, times: vec![0.0, 1.0], values: vec![a, far] };
        let mid = angle_z(track.sample(0.5));
        assert!((mid - -5.0).abs() < 1e-3, "midpoint {mid}° (q sign {})", far.w.signum());
        assert!((track.sample(0.5).length() - 1.0).abs() < 1e-6);
    }
    // Slerp has constant angular speed: a quarter of 90° is 22.5°.
    let q = slerp_shortest(Quat::IDENTITY, Quat::from_rotation_z(std::f32::consts::FRAC_PI_2), 0.25);
    assert!((angle_z(q) - 22.5).abs() < 1e-3, "{}", angle_z(q));
}

#[test]
fn cubic_tangents_are_scaled_by_the_interval() {
    // Keys at 0 and 4 (interval 4): value 0 → 1, out-tangent 1, in-tangent 0.
    // At s = 0.5: h00 = 0.5, h10 = 0.125, h01 = 0.5, h11 = -0.125, so
    // p = 0.5·0 + 4·0.125·1 + 0.5·1 + 4·(-0.125)·0 = 1.0 (0.625 unscaled).
    let t = vec_track(Interpolation::CubicSpline, &[0.0, 4.0], &[[9.0; 3], [0.0; 3], [1.0; 3], [0.0; 3], [1.0; 3], [9.0; 3]]);
    assert_eq!(t.sample(2.0), Vec3::splat(1.0));
    assert_eq!(t.sample(-1.0), Vec3::ZERO, "clamped to the first value, not its in-tangent");
    assert_eq!(t.sample(5.0), Vec3::splat(1.0), "clamped to the last value, not its out-tangent");
}

#[test]
fn cubic_rotations_are_normalised() {
    // 0° → 90° about Z with zero tangents: the midpoint of the Hermite
    // blend is (q0 + q1) / 2, whose length is cos(22.5°); normalised, 45°.
    let z = Quat::from_xyzw(0.0, 0.0, 0.0, 0.0);
    let values = vec![z, Quat::IDENTITY, z, z, Quat::from_xyzw(0.0, 0.0, H, H), z];
    let t = Track { interpolation: Interpolation::CubicSpline, times: vec![0.0, 1.0], values };
    let q = t.sample(0.5);
    assert!((q.length() - 1.0).abs() < 1e-6, "{}", q.length());
    assert!((angle_z(q) - 45.0).abs() < 1e-3, "{}", angle_z(q));
}

#[test]
fn a_chain_composes_animated_parents_with_fixed_children() {
    let parent = NodeTracks {
        node: "/nodes/0".into(),
        rest_translation: Vec3::ZERO,
        rest_rotation: Quat::IDENTITY,
        rest_scale: Vec3::splat(2.0),
        translation: Some(vec_track(Interpolation::Linear, &[0.0, 1.0], &[[0.0; 3], [10.0, 0.0, 0.0]])),
        rotation: None,
        scale: None,
    };
    let base = Mat4::from_translation(Vec3::new(0.0, 0.0, -1.0));
    let chain = Chain { base, links: vec![Link::Animated(Arc::new(parent))] };
    let child = chain.then(Link::Fixed(Mat4::from_translation(Vec3::Y))).then(Link::Fixed(Mat4::from_translation(Vec3::Y)));
    assert_eq!(child.links.len(), 2, "consecutive fixed links merge");
    // base · T(5,0,0) · S(2) · T(0,2,0): the origin lands at (5, 4, -1).
    assert_eq!(child.world_at(0.5).transform_point3(Vec3::ZERO), Vec3::new(5.0, 4.0, -1.0));
    assert_eq!(child.world_at(0.0).transform_point3(Vec3::ZERO), Vec3::new(0.0, 4.0, -1.0));
}
