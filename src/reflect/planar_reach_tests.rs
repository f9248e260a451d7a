use glam::{Mat4, Vec3};
use proptest::prelude::*;

use super::*;
use crate::scene::Aabb;

fn rect() -> impl Strategy<Value = PixelRect> {
    (0u32..40, 0u32..40, 0u32..40, 0u32..40).prop_map(|(a, b, c, d)| PixelRect { x0: a.min(c), y0: b.min(d), x1: a.max(c), y1: b.max(d) })
}

proptest! {
    /// The bands and the inner rectangle tile the outer one: every pixel of
    /// `outer` lies in exactly one band or in `inner`, and no band leaves it.
    #[test]
    fn the_bands_tile_the_rectangle_less_the_inner_one(outer in rect(), inner in rect()) {
        let bands = outer.minus(inner);
        prop_assert!(bands.len() <= 4);
        for y in 0..42 {
            for x in 0..42 {
                let n = bands.iter().filter(|b| b.contains(x, y)).count();
                let want = usize::from(outer.contains(x, y) && !inner.contains(x, y));
                prop_assert_eq!(n, want, "pixel ({}, {}): bands {:?}", x, y, bands);
            }
        }
    }

    /// Rescaling rounds outward: a pixel's whole footprint in the image
    /// (its centre's texel and the texels it overlaps) stays inside.
    #[test]
    fn rescaling_keeps_every_covered_texel(r in rect(), tw in 1u32..45, th in 1u32..45) {
        let from = (40, 40);
        let s = r.rescaled(from, (tw, th));
        prop_assert!(s.x1 <= tw && s.y1 <= th);
        for y in r.y0..r.y1 {
            for x in r.x0..r.x1 {
                // The pixel spans [x, x + 1) of 40: texels floor(x tw / 40) to ceil((x + 1) tw / 40) - 1.
                let tx0 = x * tw / 40;
                let ty0 = y * th / 40;
                prop_assert!(s.contains(tx0, ty0), "pixel ({}, {}) -> texel ({}, {}) outside {:?}", x, y, tx0, ty0, s);
            }
        }
    }
}

#[test]
fn a_box_in_front_projects_to_its_pixels_and_one_behind_gives_the_whole_frame() {
    // An orthographic-like check with a perspective camera looking down -z.
    let proj = Mat4::perspective_infinite_reverse_rh(std::f32::consts::FRAC_PI_2, 1.0, 0.1);
    let view = Mat4::look_at_rh(Vec3::ZERO, Vec3::new(0.0, 0.0, -1.0), Vec3::Y);
    let vp = proj * view;
    // A unit box centred 10 m ahead, up and right of the axis: x, y in [1, 2] at z = -10.
    let b = Aabb { min: Vec3::new(1.0, 1.0, -10.0), max: Vec3::new(2.0, 2.0, -10.0) };
    let r = footprint(vp, &[b], (200, 200)).expect("in view");
    // x = 1 / 10 of the half-width right of centre: pixels 110..120; y up is toward row 0: 80..90.
    // Rounded outward by a pixel (and a float's error): within 2 of each exact edge, never inside it.
    let exact = PixelRect { x0: 110, y0: 80, x1: 120, y1: 90 };
    assert!(r.x0 <= exact.x0 && r.y0 <= exact.y0 && r.x1 >= exact.x1 && r.y1 >= exact.y1, "{r:?}");
    assert!(r.x0 + 2 >= exact.x0 && r.y0 + 2 >= exact.y0 && r.x1 <= exact.x1 + 2 && r.y1 <= exact.y1 + 2, "{r:?}");
    // Behind the eye: the whole frame (never a cut).
    let behind = Aabb { min: Vec3::new(-1.0, -1.0, -1.0), max: Vec3::new(1.0, 1.0, 1.0) };
    assert_eq!(footprint(vp, &[b, behind], (200, 200)), Some(PixelRect::full(200, 200)));
    // Out of the frame: nothing; no boxes: nothing.
    let aside = Aabb { min: Vec3::new(30.0, 0.0, -10.0), max: Vec3::new(31.0, 1.0, -10.0) };
    assert_eq!(footprint(vp, &[aside], (200, 200)), None);
    assert_eq!(footprint(vp, &[], (200, 200)), None);
    assert_eq!(footprint(vp, &[Aabb::EMPTY], (200, 200)), None);
}

#[test]
fn the_reach_covers_every_read_that_can_see_an_object_and_every_texel_such_a_read_touches() {
    let (frame, image) = ((1280u32, 720u32), (640u32, 360u32));
    let proj = Mat4::perspective_infinite_reverse_rh(1.0, 1280.0 / 720.0, 0.1);
    let view = Mat4::look_at_rh(Vec3::new(0.0, 1.0, 4.0), Vec3::ZERO, Vec3::Y);
    let b = Aabb { min: Vec3::new(-0.3, 0.2, -0.3), max: Vec3::new(0.3, 0.8, 0.3) };
    for made in 1..=4 {
        let seen = footprint(proj * view, &[b], frame).expect("in view");
        let r = reach(proj * view, &[b], frame, image, made).expect("in view");
        let m = read_margin(made);
        // A read by pixel p touches texels within m of p's texel: outside
        // the frame rectangle none of them is one the objects drew.
        let seen_img = seen.rescaled(frame, image);
        let (x0, y0) = (r.frame.x0 as i64 - 1, r.frame.y0 as i64 - 1);
        let (x1, y1) = (r.frame.x1 as i64, r.frame.y1 as i64);
        let ring = (x0..=x1).flat_map(|x| [(x, y0), (x, y1)]).chain((y0..=y1).flat_map(|y| [(x0, y), (x1, y)]));
        let mut outside = 0;
        for (px, py) in ring {
            if px < 0 || py < 0 || px >= i64::from(frame.0) || py >= i64::from(frame.1) {
                continue;
            }
            let (px, py) = (px as u32, py as u32);
            outside += 1;
            let (tx, ty) = (px * image.0 / frame.0, py * image.1 / frame.1);
            let window = PixelRect { x0: tx.saturating_sub(m), y0: ty.saturating_sub(m), x1: tx + m + 1, y1: ty + m + 1 };
            assert!(window.minus(seen_img) == vec![window], "made {made}: pixel ({px}, {py})'s reads reach the objects");
        }
        assert!(outside > 100, "made {made}: the ring outside {:?} lies off the frame", r.frame);
        // Inside it, every texel a read touches is in the image rectangle.
        for (px, py) in [(r.frame.x0, r.frame.y0), (r.frame.x1 - 1, r.frame.y1 - 1)] {
            let (tx, ty) = (px * image.0 / frame.0, py * image.1 / frame.1);
            let window = PixelRect {
                x0: tx.saturating_sub(m),
                y0: ty.saturating_sub(m),
                x1: (tx + m + 1).min(image.0),
                y1: (ty + m + 1).min(image.1),
            };
            assert!(window.minus(r.image).is_empty(), "made {made}: pixel ({px}, {py})'s reads leave {:?}", r.image);
        }
        // And the reach is a small part of the frame: what the cut is for.
        assert!(r.frame.area() * 4 < u64::from(frame.0 * frame.1), "made {made}: {:?}", r.frame);
    }
}
