//! Colour, not directions: where a probe's influence ends the floor must
//! reflect exactly the sky, and each probe of a two-probe blend must light
//! its own box as it does alone. A mirror floor before a glowing wall makes
//! a reflection taken from the wrong probe (or from none) visible.

use crate::common;
use common::floor::{ctx, floor_scene, pixel_ray};

use glam::{Mat4, Vec2, Vec3};
use refllab::passes::forward::ReflectionMode;
use refllab::reflect::Probe;
use refllab::render::RenderSettings;
use refllab::scene::{Aabb, Instance, Material, Scene, shapes};
use refllab::vk::{Context, ForwardRenderer};

/// The mirror floor (x and z in ±4) before a glowing wall, reflecting
/// through `probes` (the general or the two-probe variant, never the
/// contained one): the scene and its HDR frame at [`FLOOR_W`]×[`FLOOR_H`].
fn floor_before_wall(ctx: &Context, probes: &[(Aabb, Vec3)]) -> (Scene, Vec<[f32; 3]>) {
    let (bounds, capture) = probes[0];
    let mut scene = floor_scene(Vec3::ZERO, bounds, capture);
    for (i, &(b, c)) in probes.iter().enumerate().skip(1) {
        scene.probes.push(Probe::new(Some(format!("/nodes/probe{i}")), c, b, Some(16)));
    }
    scene.materials.push(Material { emissive_factor: [4.0, 2.0, 1.0], base_color_factor: [0.0, 0.0, 0.0, 1.0], ..Material::default() });
    scene.meshes.push(shapes::quad("wall", Vec3::new(0.0, 5.0, -8.0), Vec3::X * 20.0, Vec3::Y * 5.0, Vec2::ONE, 1));
    scene.instances.push(Instance { mesh: 1, world: Mat4::IDENTITY, mirrored: false, motion: None, node: "wall".into() });
    let settings = RenderSettings {
        width: FLOOR_W,
        height: FLOOR_H,
        hdr_readback: true,
        reflections: ReflectionMode::Local,
        probe_size: 16,
        // Without bounces each bake sees only the scene, not the other
        // probe: with one, A's bake of the mirror floor reflects through the
        // blend, so "as A alone" would hold only to about 1% (measured: worst
        // 3.1e-2 on the A side with one bounce, against controls of 3.1).
        bake_bounces: 0,
        ..RenderSettings::default()
    };
    let mut r = ForwardRenderer::new(ctx, &scene, &settings).expect("renderer");
    assert_eq!(r.contained_count(&scene, 0.0), 0, "the floor crosses a box edge: a variant that blends");
    let hdr = r.render(&scene).expect("render").hdr_rgb.expect("hdr");
    drop(r);
    (scene, hdr)
}

const FLOOR_W: u32 = 48;
const FLOOR_H: u32 = 32;

/// For every pixel on the floor (not within 5 cm of its edge): the world x
/// of its floor point and the largest channel difference between `a` and `b`.
fn floor_differences(scene: &Scene, a: &[[f32; 3]], b: &[[f32; 3]]) -> Vec<(f64, f32)> {
    let floor = scene.meshes[0].bounds;
    let inside = |v: f64, lo: f32, hi: f32| v > f64::from(lo) + 0.05 && v < f64::from(hi) - 0.05;
    let mut out = Vec::new();
    for y in 0..FLOOR_H {
        for x in 0..FLOOR_W {
            let (eye, dir) = pixel_ray(scene, FLOOR_W, FLOOR_H, x, y);
            let p = eye + dir * (-eye.y / dir.y);
            if dir.y < 0.0 && inside(p.x, floor.min.x, floor.max.x) && inside(p.z, floor.min.z, floor.max.z) {
                let i = (y * FLOOR_W + x) as usize;
                out.push((p.x, (0..3).map(|c| (a[i][c] - b[i][c]).abs()).fold(0.0f32, f32::max)));
            }
        }
    }
    out
}

/// Worst difference over the floor pixels with `keep(x)`, their mean, and
/// how many there are (at least 50, or the region says nothing).
fn region(d: &[(f64, f32)], keep: impl Fn(f64) -> bool) -> (f32, f32, usize) {
    let v: Vec<f32> = d.iter().filter(|(x, _)| keep(*x)).map(|&(_, e)| e).collect();
    assert!(v.len() > 50, "only {} floor pixels in the region", v.len());
    (v.iter().copied().fold(0.0, f32::max), v.iter().sum::<f32>() / v.len() as f32, v.len())
}

/// Largest HDR difference allowed where two renders must agree (measured:
/// exactly 0 in both tests below; the controls differ by a mean of 3).
const SAME_TOLERANCE: f32 = 1e-3;

#[test]
fn reflections_fade_to_the_sky_outside_the_probe_box() {
    // A box that ends at x = 0.5: past the blend distance beyond it the
    // probe's influence is 0, so the floor there must reflect only the sky,
    // exactly as with the probe far away (no influence anywhere). Inside the
    // box it reflects the wall through the probe, which the far-away probe
    // does not: the control that the comparison can fail.
    let cut = Aabb { min: Vec3::new(-5.0, 0.0, -6.0), max: Vec3::new(0.5, 3.5, 6.0) };
    let apart = Aabb { min: Vec3::new(20.0, 0.0, -6.0), max: Vec3::new(30.0, 3.5, 6.0) };
    let ctx = ctx();
    let (scene, near) = floor_before_wall(&ctx, &[(cut, Vec3::new(-1.0, 1.75, 0.0))]);
    let (_, far) = floor_before_wall(&ctx, &[(apart, apart.center())]);
    let d = floor_differences(&scene, &near, &far);
    let fade_end = f64::from(cut.max.x + scene.probes[0].blend_distance);
    let (worst, _, n) = region(&d, |x| x > fade_end + 0.05);
    let (_, control, m) = region(&d, |x| x < f64::from(cut.max.x) - 0.05);
    // Measured: worst 0 over 307 pixels past the fade; mean 3.08 over 542 inside.
    eprintln!("fade: past x = {fade_end:.2}: worst |Δ| {worst:.2e} over {n} pixels; inside the box: mean |Δ| {control:.3} over {m}");
    assert!(worst < SAME_TOLERANCE, "past the fade the floor must reflect only the sky: worst |Δ| {worst}");
    assert!(control > 10.0 * SAME_TOLERANCE, "inside the box the probe must show: mean |Δ| {control}");
}

#[test]
fn each_probe_of_a_two_probe_blend_lights_its_own_box() {
    // Two boxes meeting at x = 0.5. Out of the other's reach, the two-probe
    // blend must give exactly what that box's probe gives alone, on both
    // sides, whichever probe the floor takes first (so a weight of 0 for
    // the second probe fails one side). The controls: each side differs from
    // the other probe alone.
    let a = (Aabb { min: Vec3::new(-5.0, 0.0, -6.0), max: Vec3::new(0.5, 3.5, 6.0) }, Vec3::new(-1.0, 1.75, 0.0));
    let b = (Aabb { min: Vec3::new(0.5, 0.0, -6.0), max: Vec3::new(5.0, 3.5, 6.0) }, Vec3::new(2.5, 1.75, 0.0));
    let ctx = ctx();
    let (scene, both) = floor_before_wall(&ctx, &[a, b]);
    assert_eq!(scene.probes.len(), 2);
    let (_, only_a) = floor_before_wall(&ctx, &[a]);
    let (_, only_b) = floor_before_wall(&ctx, &[b]);
    let blend = |i: usize| f64::from(scene.probes[i].blend_distance);
    let a_side = |x: f64| x < 0.5 - blend(1) - 0.05;
    let b_side = |x: f64| x > 0.5 + blend(0) + 0.05;
    let (worst_a, _, na) = region(&floor_differences(&scene, &both, &only_a), a_side);
    let (worst_b, _, nb) = region(&floor_differences(&scene, &both, &only_b), b_side);
    let (_, control_a, _) = region(&floor_differences(&scene, &both, &only_b), a_side);
    let (_, control_b, _) = region(&floor_differences(&scene, &both, &only_a), b_side);
    // Measured: worst 0 on both sides (467 and 307 pixels); controls 3.11, 3.51.
    eprintln!(
        "two probes: A side worst |Δ| {worst_a:.2e} over {na}, B side {worst_b:.2e} over {nb}; controls {control_a:.3}, {control_b:.3}"
    );
    assert!(worst_a < SAME_TOLERANCE && worst_b < SAME_TOLERANCE, "A side {worst_a}, B side {worst_b}");
    assert!(control_a > 10.0 * SAME_TOLERANCE && control_b > 10.0 * SAME_TOLERANCE, "controls {control_a}, {control_b}");
}
