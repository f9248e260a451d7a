//! The contained path (`box_project_contained`) against the general one and
//! the f64 reference, on the stiff cases of issue 3 §7, and the rule that
//! decides when a draw may take it (`contained_applies`).

use glam::Vec3;

use super::box_projection::*;
use super::box_projection_tests::{Rng, SPECIAL, angle, box_project_f64, d};

/// Boxes (min, max, capture) from a room to the extremes: aspect ratios 1e-4
/// and 1e4, a thousand times the scene, barely larger than a reflector, and
/// 1e5 from the origin.
fn boxes() -> Vec<(&'static str, Vec3, Vec3, Vec3)> {
    vec![
        ("room", Vec3::new(-5.0, 0.0, -6.0), Vec3::new(5.0, 3.5, 6.0), Vec3::new(0.5, 1.75, -1.0)),
        ("aspect 1e4", Vec3::new(-5000.0, 0.0, -5.0), Vec3::new(5000.0, 0.5, 5.0), Vec3::new(10.0, 0.25, 0.0)),
        ("aspect 1e-4", Vec3::new(-0.25, -0.25, -2500.0), Vec3::new(0.25, 0.25, 2500.0), Vec3::new(0.0, 0.1, 3.0)),
        ("huge", Vec3::splat(-4000.0), Vec3::splat(4000.0), Vec3::new(0.0, 1.0, 0.0)),
        ("tight", Vec3::new(-4.01, 0.0, -4.01), Vec3::new(4.01, 0.02, 4.01), Vec3::new(0.0, 0.01, 0.0)),
        ("far", Vec3::new(1e5 - 5.0, 0.0, -1e5 - 6.0), Vec3::new(1e5 + 5.0, 3.5, -1e5 + 6.0), Vec3::new(1e5, 1.75, -1e5)),
    ]
}

/// Directions: random, grazing each face pair, and with components replaced
/// by zero, ±1e-30, denormals and 1e-21 (below and above EPS).
fn directions(rng: &mut Rng) -> Vec<Vec3> {
    let mut dirs: Vec<Vec3> = (0..40).map(|_| rng.unit()).collect();
    for axis in 0..3 {
        for k in 0..6 {
            let mut r = rng.unit();
            r[axis] = 1e-7 * (k as f32 - 2.5);
            dirs.push(r.normalize());
        }
    }
    for &s in &SPECIAL {
        for axis in 0..3 {
            let mut r = rng.unit();
            r[axis] = s;
            dirs.push(r);
            let mut two = Vec3::splat(s);
            two[axis] = if rng.next_sign() { 1.0 } else { -1.0 };
            dirs.push(two);
        }
    }
    dirs
}

impl Rng {
    fn next_sign(&mut self) -> bool {
        self.range(0.0, 1.0) < 0.5
    }
}

#[test]
fn contained_path_matches_the_general_path_and_the_reference() {
    let mut rng = Rng(0x5eed_c0de);
    let mut worst_general = 0f64;
    let mut worst_ref = 0f64;
    let mut n = 0;
    for (name, lo, hi, c) in boxes() {
        assert!(contained_applies(lo, hi, lo, hi, c), "{name}: the box itself is contained");
        let dirs = directions(&mut rng);
        for k in 0..60 {
            // Interior points, then points on faces, edges and corners.
            let mut p = rng.inside(lo, hi);
            for axis in 0..3 {
                if k % 4 == axis + 1 || k % 7 == 0 {
                    p[axis] = if rng.next_sign() { lo[axis] } else { hi[axis] };
                }
            }
            for &r in &dirs {
                let what = format!("{name}: p {p} r {r:?}");
                let got = box_project_contained(p, r, lo, hi, c);
                assert!(got.is_finite() && got != Vec3::ZERO, "{what}: {got}");
                let general = box_project(p, r, lo, hi, c);
                let a = angle(d(got), d(general));
                worst_general = worst_general.max(a);
                assert!(a < 1e-6, "{what}: {a} rad from the general path ({got} vs {general})");
                // The reference wants a unit-length ray off the faces it leaves through.
                if r.length() > 0.5 {
                    let want = box_project_f64(d(p), d(r), d(lo), d(hi), d(c));
                    let a = angle(d(got), want);
                    worst_ref = worst_ref.max(a);
                    assert!(a < 1e-6, "{what}: {a} rad from the f64 reference");
                }
                n += 1;
            }
        }
    }
    eprintln!("{n} lookups: worst {worst_general:.2e} rad from the general path, {worst_ref:.2e} from the f64 reference");
}

#[test]
fn points_a_hair_outside_a_face_stay_close_to_the_general_path() {
    // Within the tolerance outside the floor and a wall: interpolation rounding.
    let (lo, hi, c) = (Vec3::new(-5.0, 0.0, -6.0), Vec3::new(5.0, 3.5, 6.0), Vec3::new(0.0, 1.75, 0.0));
    let tol = box_tolerance(lo, hi);
    let mut rng = Rng(7);
    for _ in 0..500 {
        let mut p = rng.inside(lo, hi);
        p.y = -0.9 * tol.y;
        if rng.next_sign() {
            p.x = hi.x + 0.9 * tol.x;
        }
        let r = rng.unit();
        let got = box_project_contained(p, r, lo, hi, c);
        let general = box_project(p, r, lo, hi, c);
        assert!(got.is_finite() && got != Vec3::ZERO);
        // Moving the point by at most tol moves the hit by about tol / |r|
        // along a grazing ray, so compare the hit points, not the angles.
        let gap = (got - general).abs().max_element();
        assert!(gap <= 2.0 * tol.max_element() / r.abs().max_element().max(1e-3), "p {p} r {r}: {got} vs {general}");
    }
}

#[test]
fn contained_applies_needs_the_bounds_in_the_box_and_the_capture_inside() {
    let (lo, hi, c) = (Vec3::new(-5.0, 0.0, -6.0), Vec3::new(5.0, 3.5, 6.0), Vec3::new(0.0, 1.75, 0.0));
    let tol = box_tolerance(lo, hi);
    // A floor on the box's bottom face, and one a rounding error below it.
    assert!(contained_applies(Vec3::new(-2.0, 0.0, -2.0), Vec3::new(2.0, 0.0, 2.0), lo, hi, c));
    assert!(contained_applies(Vec3::new(-2.0, -0.5 * tol.y, -2.0), Vec3::new(2.0, 0.0, 2.0), lo, hi, c));
    // Poking out of the box by more than the tolerance, on either side.
    assert!(!contained_applies(Vec3::new(-2.0, -2.0 * tol.y, -2.0), Vec3::new(2.0, 0.0, 2.0), lo, hi, c));
    assert!(!contained_applies(Vec3::new(-2.0, 0.0, -2.0), Vec3::new(5.1, 1.0, 2.0), lo, hi, c));
    // The capture on the boundary, or closer to it than the margin.
    let on_face = Vec3::new(0.0, 3.5, 0.0);
    assert!(!contained_applies(lo, hi, lo, hi, on_face));
    let near = Vec3::new(5.0 - 0.5 * 10.0 * CAPTURE_MARGIN, 1.0, 0.0);
    assert!(!contained_applies(lo, hi, lo, hi, near));
    let just_in = Vec3::new(5.0 - 2.0 * 10.0 * CAPTURE_MARGIN, 1.0, 0.0);
    assert!(contained_applies(lo, hi, lo, hi, just_in));
    // A flat box has no interior for the capture.
    let flat_hi = Vec3::new(5.0, 0.0, 6.0);
    assert!(!contained_applies(lo, flat_hi, lo, flat_hi, Vec3::ZERO));
}
