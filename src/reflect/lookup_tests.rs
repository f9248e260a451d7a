//! The box projection's small pieces, each against its definition: the
//! guard constants and the sign-preserving guard, `reflect` as WGSL defines
//! it, the roughness-to-LOD map, and the lookup that continues through a face
//! two probe boxes share (a doorway).

use glam::Vec3;

use super::box_projection::*;

#[test]
fn guard_uses_the_sign_bit() {
    assert_eq!(EPS, 2f32.powi(-64));
    assert_eq!(TOL_BOX, 2f32.powi(-13));
    assert_eq!(TOL_ULPS, 16.0 * f32::EPSILON);
    assert_eq!(TOL_MIN, 2f32.powi(-100));
    assert_eq!(T_NEVER, 2f32.powi(126));
    assert!((T_NEVER * EPS).is_finite());
    assert!(EPS.is_normal() && TOL_MIN.is_normal());
    let g = guard_direction(Vec3::new(0.0, -0.0, -f32::MIN_POSITIVE / 4.0));
    assert_eq!(g, Vec3::new(EPS, -EPS, -EPS));
    assert!(g.y.is_sign_negative());
    assert_eq!(guard_direction(Vec3::new(EPS, -EPS, 0.5)), Vec3::new(EPS, -EPS, 0.5));
}

#[test]
fn reflect_matches_the_wgsl_definition() {
    let (dv, n) = (Vec3::new(0.6, -0.8, 0.0), Vec3::Y);
    assert_eq!(reflect(dv, n), Vec3::new(0.6, 0.8, 0.0));
    let n = Vec3::new(1.0, 1.0, 0.0).normalize();
    assert!((reflect(Vec3::NEG_X, n) - Vec3::Y).length() < 1e-6);
}

#[test]
fn roughness_to_lod_endpoints_monotonicity_and_inverse() {
    for mips in [1u32, 2, 5, 9, 13] {
        let last = (mips - 1) as f32;
        assert_eq!(roughness_to_lod(0.0, mips), 0.0);
        assert_eq!(roughness_to_lod(1.0, mips), last);
        assert_eq!(roughness_to_lod(-3.0, mips), 0.0, "clamped below");
        assert_eq!(roughness_to_lod(7.0, mips), last, "clamped above");
        let mut prev = -1.0;
        for i in 0..=1000 {
            let r = i as f32 / 1000.0;
            let lod = roughness_to_lod(r, mips);
            assert!(lod >= prev && (0.0..=last).contains(&lod), "mips {mips} r {r}: {lod} after {prev}");
            prev = lod;
            if mips > 1 {
                assert!((lod_to_roughness(lod, mips) - r).abs() < 1e-6, "inverse at {r}");
            }
        }
    }
    assert_eq!(roughness_to_lod(0.5, 0), 0.0, "zero mips is one level");
    assert_eq!(lod_to_roughness(3.0, 1), 0.0);
    assert_eq!(roughness_to_lod(0.5, 9), 4.0);
}

/// Two rooms sharing the face x = 0: a floor ray in room A that leaves
/// through the shared face continues into room B, and the continued lookup,
/// box-projected from A's exit point, is where the ray really meets B's
/// walls (the union of the boxes is what a doorway makes of them). A ray
/// leaving through A's ceiling, and a point outside A, do not continue.
#[test]
fn a_lookup_leaving_through_a_shared_face_continues_in_the_next_box() {
    let (a_min, a_max, a_cap) = (Vec3::new(-5.0, 0.0, -5.0), Vec3::new(0.0, 4.0, 5.0), Vec3::new(-2.5, 2.0, 0.0));
    let (b_min, b_max, b_cap) = (Vec3::new(0.0, 0.0, -5.0), Vec3::new(5.0, 4.0, 5.0), Vec3::new(2.5, 2.0, 0.0));
    let (ta, tb) = (box_tolerance(a_min, a_max), box_tolerance(b_min, b_max));
    let p = Vec3::new(-1.0, 0.0, 0.3);
    let r = Vec3::new(1.0, 0.5, 0.1).normalize();
    let dir = box_project(p, r, a_min, a_max, a_cap);
    assert_eq!(probe_continues(p, dir, a_min, a_max, a_cap, ta, b_min, b_max, tb), 1.0);
    let cont = box_project(a_cap + dir, r, b_min, b_max, b_cap);
    // The ray from p meets B's far wall x = 5 at t = 6 / r.x.
    let truth = p + r * (6.0 / r.x) - b_cap;
    assert!((cont - truth).length() < 1e-5, "{cont} against {truth}");
    // Up through A's ceiling: the exit point is not in B.
    let up = Vec3::new(0.2, 1.0, 0.0).normalize();
    let dir_up = box_project(p, up, a_min, a_max, a_cap);
    assert_eq!(probe_continues(p, dir_up, a_min, a_max, a_cap, ta, b_min, b_max, tb), 0.0);
    // A point outside A takes the fallback: never continued.
    let out = Vec3::new(1.0, 0.0, 0.3);
    let dir_out = box_project(out, r, a_min, a_max, a_cap);
    assert_eq!(probe_continues(out, dir_out, a_min, a_max, a_cap, ta, b_min, b_max, tb), 0.0);
}
