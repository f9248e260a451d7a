//! The planar reach on lavapipe, under validation: the planar pass cleared,
//! drawn and sampled only where the dynamic objects' mirror images can show
//! (`reflect::planar_reach`) gives the frame that renders and samples the
//! whole image, byte for byte, with the torus moving far between frames (so
//! the image keeps earlier frames' torus outside this frame's reach, which no
//! read may touch), on a polished floor and on a rough one (whose reads
//! reach four levels and a wider margin); and the reach is a small part of
//! the frame. A pre-rotated frame (what a tablet whose display the
//! swapchain's preTransform turns runs) is the upright frame turned, and its
//! reach, computed in the turned frame, changes no pixel either.

use crate::common;
use refllab::reflect::planar_reach::PlanarReach;
use refllab::render::RenderSettings;
use refllab::vk::{Context, ContextOptions, ForwardRenderer};

const W: u32 = 480;
const H: u32 = 270;

fn frame(room: &refllab::scene::Scene, dynamic_full_area: bool) -> (Vec<u8>, Option<PlanarReach>) {
    let settings = RenderSettings { width: W, height: H, frames: 6, dynamic_full_area, ..RenderSettings::default() };
    frame_with(room, &settings)
}

fn frame_with(room: &refllab::scene::Scene, settings: &RenderSettings) -> (Vec<u8>, Option<PlanarReach>) {
    let ctx = Context::new(&ContextOptions { validation: true, ..ContextOptions::default() }).expect("lavapipe with validation layers");
    let mut r = ForwardRenderer::new(&ctx, room, settings).expect("renderer");
    let out = r.render(room).expect("render");
    let reach = r.last_planar_reach();
    drop(r);
    assert_eq!(ctx.debug_log().error_count(), 0, "{:#?}", ctx.debug_log().messages());
    (out.ldr_rgba8, reach)
}

#[test]
fn the_planar_reach_changes_no_pixel_and_is_a_small_part_of_the_frame() {
    // Polished (level 0 alone, margin 6 texels), then rough (four levels, 34).
    for (floor_roughness, most) in [(None, 0.06), (Some(0.3), 0.4)] {
        // Two frames a second: the torus moves about its own size between frames.
        let room = common::room_with_floor(2.0, floor_roughness);
        let (cut, reach) = frame(&room, false);
        let (full, full_reach) = frame(&room, true);
        let reach = reach.expect("the torus is reflected in the floor");
        assert_eq!(full_reach, Some(PlanarReach::full((W, H), (W / 2, H / 2))));
        let differ = cut.chunks(4).zip(full.chunks(4)).filter(|(a, b)| a != b).count();
        assert_eq!(differ, 0, "floor {floor_roughness:?}: {differ} px differ between the reach {reach:?} and the whole image");
        let share = reach.frame.area() as f64 / f64::from(W * H);
        assert!(share > 0.0 && share < most, "floor {floor_roughness:?}: the reach {reach:?} is {:.1}% of the frame", 100.0 * share);
        // The image rectangle covers the frame rectangle's texels.
        let r = reach.frame.rescaled((W, H), (W / 2, H / 2));
        assert!(reach.image.x0 <= r.x0 && reach.image.y0 <= r.y0 && reach.image.x1 >= r.x1 && reach.image.y1 >= r.y1, "{reach:?}");
    }
}

/// `img` (`w` × `h`, RGBA8) turned back by `turns` quarter turns anticlockwise.
fn turned_back(img: &[u8], (w, h): (u32, u32), turns: u32) -> Vec<u8> {
    let start = image::RgbaImage::from_raw(w, h, img.to_vec()).expect("an RGBA8 frame of its size");
    (0..turns).fold(start, |img, _| image::imageops::rotate270(&img)).into_raw()
}

/// Mean absolute difference per channel, in codes, and the share of channels
/// more than 8 codes apart.
fn difference(a: &[u8], b: &[u8]) -> (f64, f64) {
    let d: Vec<u8> = a.iter().zip(b).map(|(x, y)| x.abs_diff(*y)).collect();
    let mean = d.iter().map(|&v| f64::from(v)).sum::<f64>() / d.len() as f64;
    (mean, d.iter().filter(|&&v| v > 8).count() as f64 / d.len() as f64)
}

#[test]
fn a_pre_rotated_frame_is_the_upright_one_turned_and_its_planar_reach_changes_no_pixel() {
    let room = common::room_with_floor(2.0, None);
    let upright = RenderSettings { width: W, height: H, frames: 6, dynamic_full_area: true, ..RenderSettings::default() };
    let (up, _) = frame_with(&room, &upright);
    for turns in 1..=3 {
        // At 90° and 270° the display's native size is the upright frame's
        // the other way round.
        let native = if turns % 2 == 1 { (H, W) } else { (W, H) };
        let turned = RenderSettings { width: native.0, height: native.1, quarter_turns: turns, ..upright.clone() };
        let (full, full_reach) = frame_with(&room, &turned);
        let (cut, reach) = frame_with(&room, &RenderSettings { dynamic_full_area: false, ..turned.clone() });
        assert_eq!(full_reach, Some(PlanarReach::full(native, (native.0 / 2, native.1 / 2))));
        let reach = reach.expect("the torus is reflected in the turned frame's floor");
        let differ = cut.chunks(4).zip(full.chunks(4)).filter(|(a, b)| a != b).count();
        assert_eq!(differ, 0, "{turns} turn(s): {differ} px differ between the reach {reach:?} and the whole image");
        assert!(reach.frame.x1 <= native.0 && reach.frame.y1 <= native.1 && reach.frame.area() > 0, "{reach:?}");
        // Turned back, the frame is the upright one: the same pixel centres,
        // so only the coarse derivatives' quads (and with them the mip
        // choice) and the edge tie-breaks may differ (measured: a mean of
        // 0.001 to 0.002 codes, no channel more than 8 codes off).
        let (mean, far) = difference(&turned_back(&cut, native, turns), &up);
        assert!(
            mean < 0.05 && far < 1e-4,
            "{turns} turn(s), turned back: mean {mean:.3} codes, {:.3}% of channels more than 8 codes off",
            100.0 * far
        );
        // The control: turned back half a turn too far, it is another picture.
        let (wrong, _) = difference(&turned_back(&cut, native, turns + 2), &up);
        assert!(wrong > 10.0, "{turns} turn(s): upside down it is only {wrong:.3} codes off on average");
    }
}
