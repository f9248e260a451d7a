//! The box projection's CPU twin against an f64 reference, and the stiff
//! cases of issue 3 §7: tiny and denormal components, extreme aspect
//! ratios, huge and tight boxes, scenes far from the origin, grazing rays,
//! captures on the boundary, points on faces, edges and corners, and points
//! outside.

use glam::{DVec3, Vec3};

use super::box_projection::*;

/// The textbook formula in f64, in world space (`P + t·R − C`), axes with
/// `|R_i| < EPS` skipped: their slab never ends, which is exact for `R_i = 0`
/// and the twin's documented policy below EPS (it differs from the exact
/// answer only for a point within EPS × the box size of such a face, see
/// `a_point_on_a_face_with_a_tiny_outward_component_travels_along_it`).
/// For inside points only.
pub(super) fn box_project_f64(p: DVec3, r: DVec3, bmin: DVec3, bmax: DVec3, c: DVec3) -> DVec3 {
    let mut t = f64::INFINITY;
    for i in 0..3 {
        if r[i].abs() >= f64::from(EPS) {
            let (ta, tb) = ((bmin[i] - p[i]) / r[i], (bmax[i] - p[i]) / r[i]);
            t = t.min(ta.max(tb));
        }
    }
    assert!(t.is_finite() && t >= 0.0, "reference: t = {t} for p {p} r {r}");
    p + r * t - c
}

pub(super) fn d(v: Vec3) -> DVec3 {
    v.as_dvec3()
}

/// Angle in radians between two directions.
pub(super) fn angle(a: DVec3, b: DVec3) -> f64 {
    a.cross(b).length().atan2(a.dot(b))
}

/// Deterministic generator (SplitMix64), uniform in [0, 1).
pub(super) struct Rng(pub(super) u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
    pub(super) fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.next()
    }
    pub(super) fn unit(&mut self) -> Vec3 {
        loop {
            let v = DVec3::new(self.range(-1.0, 1.0), self.range(-1.0, 1.0), self.range(-1.0, 1.0));
            let l = v.length();
            if l > 0.1 && l <= 1.0 {
                return (v / l).as_vec3();
            }
        }
    }
    /// A point inside [min, max] (in f64, rounded to f32 and clamped).
    pub(super) fn inside(&mut self, min: Vec3, max: Vec3) -> Vec3 {
        let p = DVec3::new(
            self.range(min.x as f64, max.x as f64),
            self.range(min.y as f64, max.y as f64),
            self.range(min.z as f64, max.z as f64),
        );
        p.as_vec3().clamp(min, max)
    }
}

/// The hit relative to the capture lies in the relative box, with at least one
/// component exactly on a face.
fn assert_on_boundary(h: Vec3, bmin: Vec3, bmax: Vec3, what: &str) {
    assert!(h.cmpge(bmin).all() && h.cmple(bmax).all(), "{what}: hit {h} outside the box {bmin}..{bmax}");
    let on = (0..3).any(|i| h[i] == bmin[i] || h[i] == bmax[i]);
    assert!(on, "{what}: hit {h} is not on a face of {bmin}..{bmax}");
}

/// Finite, non-zero, and (when corrected) on the box boundary along the ray.
fn check(p: Vec3, r: Vec3, box_min: Vec3, box_max: Vec3, c: Vec3, what: &str) -> Projected {
    let pr = box_project_traced(p, r, box_min, box_max, c);
    assert!(pr.dir.is_finite(), "{what}: not finite: {pr:?}");
    assert!(pr.dir != Vec3::ZERO, "{what}: zero direction: {pr:?}");
    assert!(pr.guarded.abs().cmpge(Vec3::splat(EPS)).all(), "{what}: guard left a tiny component: {pr:?}");
    assert_eq!(box_project(p, r, box_min, box_max, c), pr.dir, "{what}: traced and plain differ");
    if pr.outcome == Outcome::Corrected {
        let (bmin, bmax) = relative_box(box_min, box_max, c);
        assert_on_boundary(pr.hit_rel, bmin, bmax, what);
        assert!(pr.t >= 0.0 && pr.t.is_finite(), "{what}: t = {}", pr.t);
    }
    pr
}

pub(super) const SPECIAL: [f32; 9] = [0.0, -0.0, 1e-30, -1e-30, f32::MIN_POSITIVE / 2.0, -f32::MIN_POSITIVE / 2.0, 1e-45, -1e-45, 1e-21];

#[test]
fn zero_tiny_and_denormal_components_are_finite_and_hit_the_boundary() {
    let (bmin, bmax) = (Vec3::new(-2.0, 0.0, -3.0), Vec3::new(4.0, 2.5, 3.0));
    let c = Vec3::new(0.5, 1.0, -0.25);
    let points = [c, Vec3::new(3.9, 0.1, 2.9), Vec3::new(-2.0, 0.0, 0.0), Vec3::new(4.0, 2.5, 3.0), Vec3::new(1.0, 0.0, 1.0)];
    let mut n = 0;
    for &s in &SPECIAL {
        for &big in &[1.0f32, -1.0, 0.6] {
            let other = (1.0 - big * big).max(0.0).sqrt();
            let dirs = [
                Vec3::new(s, s, big),
                Vec3::new(s, big, s),
                Vec3::new(big, s, s),
                Vec3::new(s, big, other),
                Vec3::new(other, s, big),
                Vec3::new(s, s, s),
            ];
            for &r in &dirs {
                for &p in &points {
                    let what = format!("p {p} r {r:?}");
                    let pr = check(p, r, bmin, bmax, c, &what);
                    assert_ne!(pr.outcome, Outcome::Outside, "{what}");
                    // The guard changed only components below EPS, by the sign bit.
                    for i in 0..3 {
                        if r[i].abs() < EPS {
                            assert_eq!(pr.guarded[i], EPS.copysign(r[i]), "{what}");
                        } else {
                            assert_eq!(pr.guarded[i], r[i], "{what}");
                        }
                    }
                    // The hit is on the guarded ray: q + t·g.
                    if pr.outcome == Outcome::Corrected && r.length() > 0.5 {
                        let q = (p - c).clamp(bmin - c, bmax - c);
                        let want = d(q) + d(pr.guarded) * f64::from(pr.t);
                        assert!((want - d(pr.hit_rel)).abs().max_element() < 1e-5, "{what}: {want} vs {}", pr.hit_rel);
                    }
                    n += 1;
                }
            }
        }
    }
    assert_eq!(n, SPECIAL.len() * 3 * 6 * 5);
}

#[test]
fn tiny_components_agree_with_the_exact_answer() {
    // A component of 1e-30 or a denormal is zero for all practical purposes:
    // the f64 reference (which divides by the true value) gives the same hit.
    let (bmin, bmax, c) = (Vec3::splat(-1.0), Vec3::splat(1.0), Vec3::new(0.1, -0.2, 0.3));
    let p = Vec3::new(0.25, 0.5, -0.125);
    for &s in &SPECIAL {
        let r = Vec3::new(s, -0.6, 0.8);
        let got = box_project(p, r, bmin, bmax, c);
        let want = box_project_f64(d(p), d(r), d(bmin), d(bmax), d(c));
        assert!((d(got) - want).abs().max_element() < 1e-6, "s {s:e}: {got} vs {want}");
    }
}

#[test]
fn random_rays_match_the_f64_reference_for_extreme_aspect_ratios() {
    let mut rng = Rng(1);
    let mut worst: f64 = 0.0;
    for case in 0..4000 {
        // Extents from 1e-4 to 1e4 per axis, independently: aspect ratios up to 1e8.
        let ext = Vec3::new(
            10f64.powf(rng.range(-4.0, 4.0)) as f32,
            10f64.powf(rng.range(-4.0, 4.0)) as f32,
            10f64.powf(rng.range(-4.0, 4.0)) as f32,
        );
        let centre = Vec3::new(rng.range(-10.0, 10.0) as f32, rng.range(-10.0, 10.0) as f32, rng.range(-10.0, 10.0) as f32);
        let (bmin, bmax) = (centre - ext * 0.5, centre + ext * 0.5);
        let c = rng.inside(bmin, bmax);
        let p = rng.inside(bmin, bmax);
        let r = rng.unit();
        let what = format!("case {case}: box {bmin}..{bmax} c {c} p {p} r {r}");
        let pr = check(p, r, bmin, bmax, c, &what);
        let want = box_project_f64(d(p), d(r), d(bmin), d(bmax), d(c));
        // Position error bounded by a few ulp of the box's size and of its distance from the origin.
        let scale = f64::from(ext.max_element()) + f64::from(bmin.abs().max(bmax.abs()).max_element());
        let err = (d(pr.hit_rel) - want).abs().max_element() / scale;
        worst = worst.max(err);
        assert!(err < 16.0 * f64::from(f32::EPSILON), "{what}: error {err:e} of the scale; got {} want {want}", pr.hit_rel);
        assert_eq!(pr.outcome, Outcome::Corrected, "{what}");
    }
    eprintln!("worst hit error: {worst:e} of the box scale ({:.2} f32 ulps)", worst / f64::from(f32::EPSILON));
}

#[test]
fn aspect_ratios_from_1e_minus_4_to_1e4() {
    // Fixed boxes: one thin axis, two thin axes, each orientation.
    for &(ex, ey, ez) in &[(1e4f32, 1.0, 1.0), (1.0, 1e-4, 1.0), (1e-4, 1e-4, 1.0), (1e4, 1e-4, 1.0), (1.0, 1.0, 1e-4), (1e4, 1e4, 1e-4)] {
        let ext = Vec3::new(ex, ey, ez);
        let (bmin, bmax) = (-ext * 0.5, ext * 0.5);
        let c = Vec3::ZERO;
        for r in [Vec3::X, Vec3::NEG_Y, Vec3::new(0.6, 0.0, 0.8), Vec3::new(0.577, 0.577, 0.577), Vec3::new(1e-3, -1.0, 1e-3).normalize()] {
            for p in [Vec3::ZERO, ext * 0.49, -ext * 0.5] {
                let what = format!("ext {ext} p {p} r {r}");
                let pr = check(p, r, bmin, bmax, c, &what);
                let want = box_project_f64(d(p), d(r), d(bmin), d(bmax), d(c));
                let err = (d(pr.dir) - want).abs().max_element() / f64::from(ext.max_element());
                assert!(err < 8.0 * f64::from(f32::EPSILON), "{what}: {} vs {want}", pr.dir);
            }
        }
    }
}

#[test]
fn box_a_thousand_times_the_scene_and_one_barely_larger_than_the_reflector() {
    let mut rng = Rng(7);
    // The scene: a unit sphere reflector. A 2000-unit box around it, and a box
    // 1e-5 larger than the sphere's bounds.
    for (bmin, bmax) in [(Vec3::splat(-1000.0), Vec3::splat(1000.0)), (Vec3::splat(-1.00001), Vec3::splat(1.00001))] {
        for case in 0..500 {
            let n = rng.unit();
            let p = n; // on the sphere
            let v = rng.unit();
            let r = reflect(v, n);
            let c = Vec3::new(0.0, 0.0, 0.0);
            let what = format!("box {bmin}..{bmax} case {case}: p {p} r {r}");
            let pr = check(p, r, bmin, bmax, c, &what);
            assert_eq!(pr.outcome, Outcome::Corrected, "{what}");
            let want = box_project_f64(d(p), d(r), d(bmin), d(bmax), d(c));
            let scale = f64::from(bmax.x);
            assert!((d(pr.dir) - want).abs().max_element() / scale < 8.0 * f64::from(f32::EPSILON), "{what}: {} vs {want}", pr.dir);
        }
    }
}

#[test]
fn scenes_translated_1e5_keep_their_precision() {
    // A 10 × 4 × 8 room at 1e5 on every axis, the capture off-centre. The
    // capture-relative order stays within 1e-5 rad of an f64 reference; the
    // textbook world-space order is shown to be far worse.
    let mut rng = Rng(3);
    let off = Vec3::splat(1e5);
    let (bmin, bmax) = (off + Vec3::new(-5.0, 0.0, -4.0), off + Vec3::new(5.0, 4.0, 4.0));
    let c = off + Vec3::new(1.5, 1.25, -0.75);
    let (mut worst, mut worst_naive): (f64, f64) = (0.0, 0.0);
    for case in 0..2000 {
        let p = rng.inside(bmin, bmax);
        let r = rng.unit();
        let what = format!("case {case}: p {p} r {r}");
        let pr = check(p, r, bmin, bmax, c, &what);
        let want = box_project_f64(d(p), d(r), d(bmin), d(bmax), d(c));
        if want.length() < 0.5 {
            continue; // a hit right next to the capture: direction ill-conditioned for any method
        }
        let e = angle(d(pr.dir), want);
        worst = worst.max(e);
        assert!(e < 1e-5, "{what}: angular error {e:e} rad");
        // The textbook order in f32: P + t·R in world space, then − C.
        let ta = (bmin - p) / r;
        let tb = (bmax - p) / r;
        let tf = ta.max(tb);
        let naive = p + r * tf.min_element() - c;
        worst_naive = worst_naive.max(angle(d(naive), want));
    }
    eprintln!("1e5 translation: worst angular error {worst:e} rad (textbook order: {worst_naive:e} rad)");
    assert!(worst_naive > 100.0 * worst, "the relative order should be much better: {worst:e} vs {worst_naive:e}");
}

#[test]
fn grazing_reflections_hit_the_face_the_ray_leaves_through() {
    // A floor at y = 0 (the box bottom), rays nearly parallel to it.
    let (bmin, bmax) = (Vec3::new(-5.0, 0.0, -5.0), Vec3::new(5.0, 3.0, 5.0));
    let c = Vec3::new(0.0, 1.5, 0.0);
    for k in 1..=38 {
        let tiny = 10f32.powi(-k);
        for sign in [1.0f32, -1.0] {
            for p in [Vec3::new(0.0, 0.0, 0.0), Vec3::new(4.0, 1e-6, 0.0), Vec3::new(-4.999, 2.9999, 1.0)] {
                let r = Vec3::new(1.0, sign * tiny, 0.25);
                let what = format!("p {p} r {r:?}");
                let pr = check(p, r, bmin, bmax, c, &what);
                assert_eq!(pr.outcome, Outcome::Corrected, "{what}");
                let want = box_project_f64(d(p), d(r), d(bmin), d(bmax), d(c));
                // The face distances are exact near the floor, so even a ray 1e-3 off
                // parallel from 1e-6 above it (an amplification of 1000) hits at the right x.
                assert!((d(pr.dir) - want).abs().max_element() < 2e-6, "{what}: {} vs {want}", pr.dir);
                // Rays within 1e-6 of parallel to the floor leave through the x = 5 wall,
                // unless they start on the floor going down.
                if k >= 6 && !(p.y == 0.0 && sign < 0.0) {
                    assert_eq!(pr.hit_rel.x, bmax.x - c.x, "{what}");
                }
            }
        }
    }
}

#[test]
fn a_point_on_a_face_with_a_tiny_outward_component_travels_along_it() {
    // Exactly on the floor, R_y below EPS: treated as parallel (+0, −0, a
    // denormal or 1e-20 alike, and the same on a GPU that flushes denormals),
    // so the ray runs along the floor to the wall, as it does for every point
    // more than ~1e-19 above the floor. At R_y = −EPS and beyond it leaves at once.
    let (bmin, bmax, c) = (Vec3::new(-5.0, 0.0, -5.0), Vec3::new(5.0, 3.0, 5.0), Vec3::new(0.0, 1.5, 0.0));
    for ry in [0.0, -0.0, -1e-20, -f32::MIN_POSITIVE / 2.0, -1e-45] {
        let pr = check(Vec3::ZERO, Vec3::new(1.0, ry, 0.25), bmin, bmax, c, "along the floor");
        assert_eq!(pr.hit_rel, Vec3::new(5.0, -1.5, 1.25), "R_y {ry:e}");
    }
    let pr = check(Vec3::ZERO, Vec3::new(1.0, -EPS, 0.25), bmin, bmax, c, "out of the floor");
    assert_eq!((pr.t, pr.hit_rel), (0.0, Vec3::new(0.0, -1.5, 0.0)));
    // 1e-6 above the floor, the exact answer is along the floor too.
    let pr = check(Vec3::new(0.0, 1e-6, 0.0), Vec3::new(1.0, -1e-20, 0.25), bmin, bmax, c, "just above");
    assert_eq!(pr.hit_rel.x, 5.0);
}

#[test]
fn points_on_faces_edges_and_corners() {
    let (bmin, bmax) = (Vec3::new(-1.0, -2.0, -3.0), Vec3::new(1.0, 2.0, 3.0));
    let c = Vec3::new(0.25, -0.5, 0.5);
    let (rmin, rmax) = relative_box(bmin, bmax, c);
    // Every face centre, edge midpoint and corner (all 26 boundary positions).
    for i in 0..27 {
        let pick = |k: usize, a: f32, b: f32| match k {
            0 => a,
            1 => (a + b) * 0.5,
            _ => b,
        };
        let (kx, ky, kz) = (i % 3, i / 3 % 3, i / 9);
        if (kx, ky, kz) == (1, 1, 1) {
            continue;
        }
        let p = Vec3::new(pick(kx, bmin.x, bmax.x), pick(ky, bmin.y, bmax.y), pick(kz, bmin.z, bmax.z));
        // Outward from the box's interior: the hit is the point itself (t = 0).
        let outward = (p - (bmin + bmax) * 0.5).normalize();
        let pr = check(p, outward, bmin, bmax, c, &format!("outward at {p}"));
        assert_eq!((pr.outcome, pr.t), (Outcome::Corrected, 0.0), "outward at {p}");
        assert_eq!(pr.dir, p - c, "outward at {p}");
        // Inward through the centre: the hit is the opposite boundary point.
        let pr = check(p, -outward, bmin, bmax, c, &format!("inward at {p}"));
        let opposite = bmin + bmax - p - c;
        assert!((pr.dir - opposite).abs().max_element() < 1e-5, "inward at {p}: {} vs {opposite}", pr.dir);
        // Along each axis in both directions (tangent to faces, along edges).
        for r in [Vec3::X, Vec3::NEG_X, Vec3::Y, Vec3::NEG_Y, Vec3::Z, Vec3::NEG_Z] {
            let pr = check(p, r, bmin, bmax, c, &format!("axis {r} at {p}"));
            let want = box_project_f64(d(p), d(r), d(bmin), d(bmax), d(c));
            assert!((d(pr.dir) - want).abs().max_element() < 1e-6, "axis {r} at {p}: {} vs {want}", pr.dir);
            assert_on_boundary(pr.hit_rel, rmin, rmax, "axis");
        }
    }
}

#[test]
fn capture_on_the_box_boundary() {
    let (bmin, bmax) = (Vec3::new(-2.0, 0.0, -2.0), Vec3::new(2.0, 3.0, 2.0));
    let mut rng = Rng(11);
    // Captures on the floor, on an edge and at a corner.
    for c in [Vec3::new(0.0, 0.0, 0.0), Vec3::new(2.0, 0.0, 0.0), Vec3::new(2.0, 3.0, -2.0)] {
        for case in 0..300 {
            let p = rng.inside(bmin, bmax);
            let r = rng.unit();
            let what = format!("c {c} case {case}: p {p} r {r}");
            let pr = check(p, r, bmin, bmax, c, &what);
            let want = box_project_f64(d(p), d(r), d(bmin), d(bmax), d(c));
            match pr.outcome {
                Outcome::Corrected => assert!((d(pr.dir) - want).abs().max_element() < 1e-5, "{what}: {} vs {want}", pr.dir),
                Outcome::AtCapture => assert!(want.abs().max_element() < 1e-3, "{what}: fell back far from the capture: {want}"),
                Outcome::Outside => panic!("{what}: inside point treated as outside"),
            }
        }
        // A ray that hits the box exactly at the capture: H − C = 0 → fallback.
        let p = c * 0.5 + (bmin + bmax) * 0.25;
        let r = (c - p).normalize();
        let pr = check(p, r, bmin, bmax, c, &format!("straight at c {c}"));
        assert_eq!(pr.outcome, Outcome::AtCapture, "straight at c {c}: {pr:?}");
        assert_eq!(pr.dir, guard_direction(r), "the uncorrected direction, zeros guarded");
    }
}

#[test]
fn outside_points_fall_back_to_r_and_near_misses_are_clamped() {
    let (bmin, bmax) = (Vec3::new(-1.0, 0.0, -1.0), Vec3::new(1.0, 2.0, 1.0));
    let c = Vec3::new(0.0, 1.0, 0.0);
    let tol = box_tolerance(bmin, bmax);
    assert_eq!(tol, Vec3::new(TOL_BOX * 2.0 + TOL_ULPS, TOL_BOX * 2.0 + TOL_ULPS * 2.0, TOL_BOX * 2.0 + TOL_ULPS));
    let r = Vec3::new(0.48, 0.6, -0.64);
    for p in [Vec3::new(1.5, 1.0, 0.0), Vec3::new(0.0, -0.01, 0.0), Vec3::new(0.0, 1.0, -1.0 - 2.0 * tol.z), Vec3::splat(1e6)] {
        let pr = check(p, r, bmin, bmax, c, &format!("outside {p}"));
        assert_eq!((pr.outcome, pr.dir), (Outcome::Outside, r), "outside {p}");
    }
    // Within the tolerance: corrected from the clamped point, continuously.
    for p in [Vec3::new(0.3, -0.5 * tol.y, 0.2), Vec3::new(1.0 + 0.9 * tol.x, 1.0, 0.0)] {
        let pr = check(p, r, bmin, bmax, c, &format!("near {p}"));
        assert_eq!(pr.outcome, Outcome::Corrected, "near {p}");
        let q = p.clamp(bmin, bmax);
        let from_q = box_project(q, r, bmin, bmax, c);
        assert!((pr.dir - from_q).abs().max_element() < 1e-6, "near {p}: {} vs {from_q} from the clamped point", pr.dir);
    }
    // A floor lying on the box bottom at 1e5 from the origin: rounding of the
    // world position by a few ulps must not make pixels fall back.
    let off = Vec3::splat(1e5);
    let (wmin, wmax, wc) = (bmin + off, bmax + off, c + off);
    let ulp = 1e5f32.next_up_f32() - 1e5;
    for k in -4..=4 {
        let p = Vec3::new(1e5 + 0.3, 1e5 + k as f32 * ulp, 1e5 - 0.2);
        let pr = check(p, r, wmin, wmax, wc, &format!("floor at 1e5, {k} ulps"));
        assert_eq!(pr.outcome, Outcome::Corrected, "floor at 1e5, {k} ulps: tol {}", box_tolerance(wmin, wmax));
    }
}

/// `f32::next_up` is newer than the crate's MSRV.
trait NextUp {
    fn next_up_f32(self) -> f32;
}
impl NextUp for f32 {
    fn next_up_f32(self) -> f32 {
        f32::from_bits(self.to_bits() + 1)
    }
}

#[test]
fn degenerate_inputs_stay_finite_and_non_zero() {
    let (bmin, bmax) = (Vec3::splat(-1.0), Vec3::splat(1.0));
    // All-zero R, at and away from the capture.
    for p in [Vec3::ZERO, Vec3::new(0.5, 0.0, 0.0), Vec3::ONE] {
        let pr = check(p, Vec3::ZERO, bmin, bmax, Vec3::ZERO, &format!("zero r at {p}"));
        assert!(pr.dir.abs().max_element() > 0.0);
    }
    // A box with zero width on one axis (refused for probes, but the math copes).
    let pr = check(
        Vec3::ZERO,
        Vec3::new(0.0, 1.0, 0.0),
        Vec3::new(-1.0, 0.0, -1.0),
        Vec3::new(1.0, 0.0, 1.0),
        Vec3::new(0.5, 0.0, 0.0),
        "flat box",
    );
    assert!(pr.dir.is_finite());
    // Huge coordinates and extents.
    let big = 1e18f32;
    check(Vec3::ZERO, Vec3::new(1e-30, 1.0, 0.0), Vec3::splat(-big), Vec3::splat(big), Vec3::splat(big * 0.5), "huge box");
}

#[test]
fn world_and_relative_forms_are_the_same_computation() {
    let mut rng = Rng(5);
    for _ in 0..500 {
        let off = Vec3::new(rng.range(-1e5, 1e5) as f32, rng.range(-1e5, 1e5) as f32, rng.range(-1e5, 1e5) as f32)
            * if rng.next() < 0.5 { 1e-4 } else { 1.0 };
        let (bmin, bmax) = (off - Vec3::new(3.0, 1.0, 2.0), off + Vec3::new(4.0, 2.0, 2.0));
        let c = rng.inside(bmin, bmax);
        let p = rng.inside(bmin - Vec3::splat(0.5), bmax + Vec3::splat(0.5));
        let r = rng.unit();
        let (rmin, rmax) = relative_box(bmin, bmax, c);
        let a = box_project_traced(p, r, bmin, bmax, c);
        let b = box_project_rel_traced(p - c, r, rmin, rmax, box_tolerance(bmin, bmax));
        assert_eq!(a.outcome, b.outcome);
        // The same computation but for the face distances: Bmin − P in the world
        // frame against (Bmin − C) − (P − C), which can differ by an ulp of |P − C|.
        assert!((a.dir - b.dir).abs().max_element() <= 1e-5, "{a:?} vs {b:?}");
        if off.abs().min_element() > 100.0 {
            // Far from the origin every difference is exact: the same bits.
            assert_eq!(a.dir.to_array().map(f32::to_bits), b.dir.to_array().map(f32::to_bits), "{a:?} vs {b:?}");
        }
    }
}
