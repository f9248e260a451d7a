//! Local-mode reflections against ray-traced truth: a box room whose walls
//! are the probe's box, each wall a flat emissive colour, over a mirror
//! floor. The library's ray-traced truth (`refllab::truth`, f64) says
//! which wall every floor pixel must reflect. Box projection is exact for
//! this room (the walls are the box), so local mode must agree almost
//! everywhere, and its reflections of the walls line up with the walls;
//! the infinite lookup (the talk's "wrong reflections") must not.

use crate::common;

use glam::Vec3;
use refllab::passes::bake::Prefilter;
use refllab::passes::forward::ReflectionMode;
use refllab::render::RenderSettings;
use refllab::scene::Scene;
use refllab::truth::TruthSettings;
use refllab::vk::{Context, ContextOptions, ForwardRenderer};

/// Emissive colour of the faces in the order +X, −X, +Y (ceiling), −Y (floor, unused), +Z, −Z.
const COLOURS: [[f32; 3]; 6] = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 0.0, 1.0], [0.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 0.0, 1.0]];

fn room() -> Scene {
    common::box_room::box_room(COLOURS, Vec3::new(1.5, 1.6, 3.5), Vec3::new(-2.0, 0.3, -6.0))
}

/// The wall every floor pixel must reflect, from the library's ray-traced
/// truth at twice the resolution (its 2 × 2 sub-pixels are the pixel's
/// quarter points): None when the pixel is not all floor or its four
/// sub-pixels disagree (an edge in the reflection).
fn truth(scene: &Scene, w: u32, h: u32) -> Vec<Option<usize>> {
    // Walls (no reflection, roughness 1) are left out of the mask; the mirror floor is traced exactly.
    let settings = TruthSettings { width: 2 * w, height: 2 * h, bounces: 0, max_roughness: 0.5, ..TruthSettings::default() };
    let t = refllab::truth::render(scene, &settings).expect("truth");
    assert_eq!(t.sampled_pixels, 0, "only the mirror floor should be in the mask");
    let sub = |x: u32, y: u32| {
        let i = (y * 2 * w + x) as usize;
        t.mask[i].then(|| classify(t.reflection[i]))
    };
    (0..h)
        .flat_map(|y| (0..w).map(move |x| (x, y)))
        .map(|(x, y)| {
            let walls = [sub(2 * x, 2 * y), sub(2 * x + 1, 2 * y), sub(2 * x, 2 * y + 1), sub(2 * x + 1, 2 * y + 1)];
            walls.iter().all(|&s| s.is_some() && s == walls[0]).then_some(walls[0]).flatten()
        })
        .collect()
}

/// The wall whose colour is nearest the pixel's chromaticity.
fn classify(rgb: [f32; 3]) -> usize {
    let sum = (rgb[0] + rgb[1] + rgb[2]).max(1e-6);
    let c = rgb.map(|v| v / sum);
    let dist = |k: usize| {
        let s: f32 = COLOURS[k].iter().sum();
        (0..3).map(|i| (c[i] - COLOURS[k][i] / s).powi(2)).sum::<f32>()
    };
    [0, 1, 2, 4, 5].into_iter().min_by(|&a, &b| dist(a).total_cmp(&dist(b))).unwrap_or(0)
}

/// (floor pixels compared, share that reflect the wall the ray tracer says).
fn agreement(mode: ReflectionMode) -> (usize, f64) {
    let scene = room();
    let (w, h) = (192, 108);
    let ctx = Context::new(&ContextOptions::default()).expect("lavapipe: apt-get install mesa-vulkan-drivers");
    let settings = RenderSettings {
        width: w,
        height: h,
        hdr_readback: true,
        reflections: mode,
        prefilter: Prefilter::GGX,
        ..RenderSettings::default()
    };
    let mut r = ForwardRenderer::new(&ctx, &scene, &settings).expect("renderer");
    let out = r.render(&scene).expect("render");
    let hdr = out.hdr_rgb.expect("hdr");
    let (mut n, mut agree) = (0usize, 0usize);
    for (i, wall) in truth(&scene, w, h).into_iter().enumerate() {
        if let Some(wall) = wall {
            n += 1;
            agree += usize::from(classify(hdr[i]) == wall);
        }
    }
    (n, agree as f64 / n.max(1) as f64)
}

#[test]
fn local_reflections_of_the_walls_line_up_with_the_walls() {
    let (n, local) = agreement(ReflectionMode::Local);
    let (_, infinite) = agreement(ReflectionMode::Infinite);
    eprintln!(
        "floor pixels {n}: the reflected wall matches the ray tracer at {:.2}% (local), {:.2}% (infinite)",
        local * 100.0,
        infinite * 100.0
    );
    assert!(n > 3000, "the floor should fill much of the view: {n}");
    assert!(local > 0.99, "local: {local}");
    assert!(infinite < 0.9, "infinite reflections should be visibly wrong here: {infinite}");
}
