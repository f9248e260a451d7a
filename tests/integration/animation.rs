//! BoxAnimated on lavapipe with `--validate`: two frames differ where the
//! inner box moved and nowhere else, and the same frame rendered twice is
//! identical (the negative control: without it, "differs" could be noise).
//!
//! The inner box's screen rectangle at each time comes from the library's
//! own sampling (`Instance::world_at`) and the scene's camera, so the test
//! checks the renderer draws the pose the CPU samples, at the time `--fps`
//! gives frame N.

use crate::common;

use std::path::{Path, PathBuf};

use glam::Vec3;

const W: u32 = 160;
const H: u32 = 120;
/// Render BoxAnimated with `frames` frames at 10 fps (the last, written one
/// is at (frames − 1) / 10 s).
fn render(frames: u32, tag: &str) -> PathBuf {
    render_at(frames, 10, tag)
}

fn render_at(frames: u32, fps: u32, tag: &str) -> PathBuf {
    let out = common::out_dir().join(format!("animation-{tag}.png"));
    let scene = common::repo().join("tests/data/khronos/BoxAnimated.gltf");
    let o = common::run(
        common::refllab()
            .arg("render")
            .arg(&scene)
            .args([
                "--frames",
                &frames.to_string(),
                "--fps",
                &fps.to_string(),
                "--size",
                &format!("{W}x{H}"),
                "--probe-size",
                "16",
                "--validate",
                "--out",
            ])
            .arg(&out),
    );
    assert_eq!(o.status.code(), Some(0), "{}", common::text(&o));
    out
}

fn pixels(p: &Path) -> image::RgbaImage {
    image::open(p).expect("png").to_rgba8()
}

/// The inner box's (node 2) pixel rectangle at time `t`, widened by 2 px
/// for rasterisation at its edges: (x0, y0, x1, y1), inclusive.
fn inner_box_rect(t: f32) -> (i64, i64, i64, i64) {
    let s = refllab::scene::gltf_load::load(&common::repo().join("tests/data/khronos/BoxAnimated.gltf")).expect("load");
    let i = s.instances.iter().find(|i| i.node == "/nodes/2").expect("inner box");
    let b = s.meshes[i.mesh].bounds.transformed(i.world_at(t));
    let vp = s.camera.view_proj(W as f32 / H as f32);
    let (mut lo, mut hi) = (glam::Vec2::splat(f32::INFINITY), glam::Vec2::splat(f32::NEG_INFINITY));
    for k in 0..8 {
        let c = Vec3::new(
            if k & 1 == 0 { b.min.x } else { b.max.x },
            if k & 2 == 0 { b.min.y } else { b.max.y },
            if k & 4 == 0 { b.min.z } else { b.max.z },
        );
        let ndc = vp.project_point3(c);
        let px = glam::Vec2::new((ndc.x + 1.0) * 0.5 * W as f32, (1.0 - ndc.y) * 0.5 * H as f32);
        lo = lo.min(px);
        hi = hi.max(px);
    }
    (lo.x.floor() as i64 - 2, lo.y.floor() as i64 - 2, hi.x.ceil() as i64 + 2, hi.y.ceil() as i64 + 2)
}

fn inside(r: (i64, i64, i64, i64), x: u32, y: u32) -> bool {
    let (x, y) = (i64::from(x), i64::from(y));
    x >= r.0 && x <= r.2 && y >= r.1 && y <= r.3
}

#[test]
fn box_animated_differs_only_where_the_box_moved() {
    // Frame 0 (t = 0: the inner box inside the outer one) and frame 3
    // (t = 0.3 s: lifted 0.6048 m, 0.3 / 1.25 of its 2.52 m rise).
    let (a, b) = (render(1, "t0"), render(4, "t0.3"));
    let b_again = render(4, "t0.3-again");
    let (pa, pb, pb2) = (pixels(&a), pixels(&b), pixels(&b_again));
    assert_eq!(pb.as_raw(), pb2.as_raw(), "negative control: the same frame twice must be identical");

    let (ra, rb) = (inner_box_rect(0.0), inner_box_rect(0.3));
    assert!(rb.1 < ra.1, "the box rises on screen: {ra:?} -> {rb:?}");
    let (mut changed, mut changed_outside, mut changed_only_b) = (0usize, Vec::new(), 0usize);
    for (x, y, p) in pa.enumerate_pixels() {
        if p == pb.get_pixel(x, y) {
            continue;
        }
        changed += 1;
        if !inside(ra, x, y) && !inside(rb, x, y) {
            changed_outside.push((x, y));
        }
        if inside(rb, x, y) && !inside(ra, x, y) {
            changed_only_b += 1;
        }
    }
    println!("changed {changed} px; box rect at 0: {ra:?}, at 0.3: {rb:?}; {changed_only_b} changed px where only the moved box is");
    assert!(
        changed_outside.is_empty(),
        "{} px changed away from the box, e.g. {:?}",
        changed_outside.len(),
        &changed_outside[..changed_outside.len().min(5)]
    );
    assert!(changed >= 100, "only {changed} px changed: the box did not visibly move");
    assert!(changed_only_b >= 20, "nothing was drawn where the box moved to ({changed_only_b} px)");
}

#[test]
fn fps_outside_its_range_is_a_usage_error() {
    let scene = common::repo().join("tests/data/khronos/BoxAnimated.gltf");
    for bad in ["0", "-1", "1001", "nan", "fast"] {
        let o = common::run(common::refllab().arg("render").arg(&scene).args(["--fps", bad]));
        assert_eq!(o.status.code(), Some(2), "--fps {bad}: {}", common::text(&o));
    }
    let o = common::run(common::refllab().args(["profile", "--fps", "0"]));
    assert_eq!(o.status.code(), Some(2), "profile --fps 0: {}", common::text(&o));
}

#[test]
fn fps_sets_the_time_of_frame_n() {
    // Frame 3 at 10 fps and frame 6 at 20 fps are both t = 0.3 s: the same
    // image. Frame 3 at 20 fps (0.15 s) is not (the control: --fps matters).
    let a = pixels(&render_at(4, 10, "fps10-f3"));
    let b = pixels(&render_at(7, 20, "fps20-f6"));
    let c = pixels(&render_at(4, 20, "fps20-f3"));
    assert_eq!(a.as_raw(), b.as_raw(), "t = 0.3 s two ways");
    let differ = a.pixels().zip(c.pixels()).filter(|(p, q)| p != q).count();
    assert!(differ >= 100, "0.3 s and 0.15 s differ in only {differ} px");
}
