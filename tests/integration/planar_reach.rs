//! The planar reach on lavapipe, under validation: the planar pass cleared,
//! drawn and sampled only where the dynamic objects' mirror images can show
//! (`reflect::planar_reach`) gives the frame that renders and samples the
//! whole image, byte for byte, with the torus moving far between frames (so
//! the image keeps earlier frames' torus outside this frame's reach, which no
//! read may touch), on a polished floor and on a rough one (whose reads
//! reach four levels and a wider margin); and the reach is a small part of
//! the frame.

use crate::common;
use refllab::reflect::planar_reach::PlanarReach;
use refllab::render::RenderSettings;
use refllab::vk::{Context, ContextOptions, ForwardRenderer};

const W: u32 = 480;
const H: u32 = 270;

fn frame(room: &refllab::scene::Scene, dynamic_full_area: bool) -> (Vec<u8>, Option<PlanarReach>) {
    let ctx = Context::new(&ContextOptions { validation: true, ..ContextOptions::default() }).expect("lavapipe with validation layers");
    let settings = RenderSettings { width: W, height: H, frames: 6, dynamic_full_area, ..RenderSettings::default() };
    let mut r = ForwardRenderer::new(&ctx, room, &settings).expect("renderer");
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
