//! Probe bake and box projection on lavapipe: face conventions, seams,
//! and the shader's lookup directions against the CPU twin.

use glam::{DVec3, Mat4, Vec3};
use refllab::passes::bake::{Prefilter, seam_ratio};
use refllab::passes::forward::ReflectionMode;
use refllab::reflect::{Probe, box_project};
use refllab::render::RenderSettings;
use refllab::scene::{Aabb, Instance, Scene};
use refllab::vk::ForwardRenderer;

use crate::common;
use common::floor::{ctx, floor_scene, pixel_ray};

fn settings(prefilter: Prefilter) -> RenderSettings {
    RenderSettings { width: 16, height: 16, probe_size: 64, prefilter, ..RenderSettings::default() }
}

#[test]
fn faces_follow_vulkan_conventions_and_have_no_seams() {
    let ctx = ctx();
    let scene = refllab::load_scene(None).expect("room");
    for prefilter in [Prefilter::Gaussian, Prefilter::GGX] {
        let mut r = ForwardRenderer::new(&ctx, &scene, &settings(prefilter)).expect("renderer");
        let cube = r.read_probe().expect("read").expect("a probe");
        assert_eq!((cube.size, cube.mips), (64, 7));
        face_conventions(&cube).unwrap_or_else(|e| panic!("{prefilter:?}: {e}"));
        for mip in 0..cube.mips {
            if let Some(ratio) = seam_ratio(&cube, mip) {
                eprintln!("{prefilter:?} mip {mip}: seam ratio {ratio:.2}");
                assert!(ratio < 2.5, "{prefilter:?} mip {mip}: edges step {ratio:.2}× more than the inside of faces");
            }
        }
        // The controls: ±X swapped (a face-order bug) or every face upside
        // down (an orientation bug) fails the same checks.
        let mut swapped = cube.clone();
        let mut flipped = cube.clone();
        for m in 0..cube.mips as usize {
            swapped.faces.swap(m * 6, m * 6 + 1);
            let n = cube.size_at(m as u32) as usize;
            for f in 0..6 {
                let face = &mut flipped.faces[m * 6 + f];
                *face = (0..n * n).map(|i| face[(n - 1 - i / n) * n + i % n]).collect();
            }
        }
        assert!(face_conventions(&swapped).is_err(), "{prefilter:?}: ±X swapped must fail");
        assert!(face_conventions(&flipped).is_err(), "{prefilter:?}: faces upside down must fail");
    }
}

/// The bake of the closed room saw geometry everywhere, its face centres
/// look at the walls whose colours differ (see scene::builtin), and up is up.
fn face_conventions(cube: &refllab::passes::bake::CubeData) -> Result<(), String> {
    if !cube.face(0, 0).iter().chain(cube.face(0, 3)).all(|p| p[3] > 0.99) {
        return Err("sky seen in a closed room".into());
    }
    let n = cube.size_at(0) as usize;
    let centre = |f: usize| cube.face(0, f)[n / 2 * n + n / 2];
    let (px, nx, nz) = (centre(0), centre(1), centre(5));
    if !(px[1] > px[0] && px[1] > px[2]) {
        return Err(format!("+X should see the green wall: {px:?}"));
    }
    if nx[2] <= nx[0] {
        return Err(format!("-X should see the blue wall: {nx:?}"));
    }
    if !(nz[0] > nz[1] && nz[0] > nz[2]) {
        return Err(format!("-Z should see the red brick wall: {nz:?}"));
    }
    // The +X face's top row is nearer the lit ceiling than its bottom row (the floor).
    let lum = |p: [f32; 4]| p[0] + p[1] + p[2];
    let top: f32 = cube.face(0, 0)[..n].iter().map(|&p| lum(p)).sum();
    let bottom: f32 = cube.face(0, 0)[n * (n - 1)..].iter().map(|&p| lum(p)).sum();
    if top <= bottom {
        return Err(format!("+X top {top} vs bottom {bottom}"));
    }
    Ok(())
}

/// Largest and median angle (radians) between the GPU's and the CPU twin's
/// lookup directions, the pixels compared, and how many instances took the
/// contained variant (the general twin is the reference for both variants).
fn worst_angle(scene: &Scene, w: u32, h: u32) -> (f32, f32, usize, usize) {
    let ctx = ctx();
    let mut r = ForwardRenderer::new(&ctx, scene, &direction_settings(w, h, 1)).expect("renderer");
    let contained = r.contained_count(scene, 0.0);
    let out = r.render(scene).expect("render");
    let (worst, median, covered) = angles_against_twin(scene, &out);
    (worst, median, covered, contained)
}

/// Debug directions read back as HDR, in local mode, `frames` frames.
fn direction_settings(width: u32, height: u32, frames: u32) -> RenderSettings {
    RenderSettings {
        width,
        height,
        frames,
        hdr_readback: true,
        debug_directions: true,
        reflections: ReflectionMode::Local,
        probe_size: 16,
        ..RenderSettings::default()
    }
}

/// Largest and median angle between the last frame's lookup directions and
/// the twin's, for the floor (`scene.meshes[0]`) under the camera, and the
/// pixels compared (those not background).
fn angles_against_twin(scene: &Scene, out: &refllab::render::RenderOutput) -> (f32, f32, usize) {
    let (w, h) = (out.width, out.height);
    assert_eq!(out.non_finite_count(), Some(0), "non-finite lookup directions");
    let hdr = out.hdr_rgb.as_ref().expect("directions");
    let p0 = scene.instances[0].world.transform_point3(scene.meshes[0].bounds.center());
    let probe = &scene.probes[0];
    // The twin runs on positions relative to the shading origin, as the
    // shader does: f32 world positions at 1e5 could not even hold the
    // reference point to better than 8 mm.
    let origin = scene.shading_origin().as_dvec3();
    let rel = |v: Vec3| (v.as_dvec3() - origin).as_vec3();
    let (mut worst, mut covered, mut all) = (0f32, 0, Vec::new());
    for y in 0..h {
        for x in 0..w {
            let gpu = Vec3::from(hdr[(y * w + x) as usize]);
            if gpu == Vec3::ZERO {
                continue; // background
            }
            covered += 1;
            let (eye, dir) = pixel_ray(scene, w, h, x, y);
            let t = (f64::from(p0.y) - eye.y) / dir.y;
            let p = (eye + dir * t - origin).as_vec3();
            let r = (dir - 2.0 * dir.dot(DVec3::Y) * DVec3::Y).as_vec3();
            let cpu = box_project(p, r, rel(probe.bounds.min), rel(probe.bounds.max), rel(probe.capture));
            let angle = gpu.normalize().dot(cpu.normalize()).clamp(-1.0, 1.0).acos();
            worst = worst.max(angle);
            all.push(angle);
        }
    }
    all.sort_by(f32::total_cmp);
    (worst, all.get(all.len() / 2).copied().unwrap_or(0.0), covered)
}

/// The floor must cover more than a third of the view (measured: 948 or
/// 949 of 48×32 = 62% in every 48×32 case, 1931 of 64×48 = 63%; the camera
/// turned away, the control: 0). Directions of zero are background, so a
/// shader writing zeros over most of the floor fails this.
fn covers_the_view(covered: usize, w: u32, h: u32) -> Result<(), String> {
    let share = covered as f32 / (w * h) as f32;
    if share > 1.0 / 3.0 { Ok(()) } else { Err(format!("the floor covers {covered} of {} pixels ({:.0}%)", w * h, share * 100.0)) }
}

#[test]
fn shader_lookup_directions_match_the_cpu_twin() {
    // The floor (x and z in ±2, y = 0) inside the room's box takes the
    // contained variant; a box that cuts it at x = 0.5 leaves part of it
    // outside, so it takes the general one, fallback included.
    let room = Aabb { min: Vec3::new(-5.0, 0.0, -6.0), max: Vec3::new(5.0, 3.5, 6.0) };
    let cut = Aabb { min: Vec3::new(-5.0, 0.0, -6.0), max: Vec3::new(0.5, 3.5, 6.0) };
    for (name, bounds, capture, want_contained) in
        [("contained", room, Vec3::new(0.0, 1.75, 0.0), 1), ("general", cut, Vec3::new(-1.0, 1.75, 0.0), 0)]
    {
        assert_floor_matches_twin(name, &floor_scene(Vec3::ZERO, bounds, capture), 64, 48, want_contained);
    }
}

/// The floor covers a third of the view, its directions match the twin
/// (worst 3e-3 rad, median 1e-3), and `want_contained` draws took the
/// contained variant.
fn assert_floor_matches_twin(name: &str, scene: &Scene, w: u32, h: u32, want_contained: usize) {
    let (worst, median, covered, contained) = worst_angle(scene, w, h);
    eprintln!("{name}: worst angle {worst:.2e} rad, median {median:.2e}, over {covered} pixels");
    assert_eq!(contained, want_contained, "{name}: which variant ran");
    covers_the_view(covered, w, h).unwrap_or_else(|e| panic!("{name}: {e}"));
    assert!(worst < 3e-3 && median < 1e-3, "{name}: worst angle {worst} rad, median {median}");
}

#[test]
fn with_two_probes_a_draw_deep_in_one_box_is_contained() {
    // The floor lies in the room's box; a second probe either far away (no
    // influence reaches the floor: its pair is the room twice, so it is
    // contained) or overlapping it (the pair blends two probes: general).
    let room = Aabb { min: Vec3::new(-5.0, 0.0, -6.0), max: Vec3::new(5.0, 3.5, 6.0) };
    let apart = Aabb { min: Vec3::new(20.0, 0.0, -6.0), max: Vec3::new(30.0, 3.5, 6.0) };
    let overlapping = Aabb { min: Vec3::new(1.5, 0.0, -6.0), max: Vec3::new(30.0, 3.5, 6.0) };
    for (name, second, want_contained) in [("apart", apart, 1), ("overlapping", overlapping, 0)] {
        let mut s = floor_scene(Vec3::ZERO, room, Vec3::new(0.0, 1.75, 0.0));
        s.probes.push(Probe::new(Some("/nodes/second".into()), second.center(), second, Some(16)));
        assert_floor_matches_twin(name, &s, 48, 32, want_contained);
    }
}

#[test]
fn a_dynamic_draw_is_contained_only_while_it_is_in_the_box() {
    // A copy of the floor quad at y = 2.0, bobbing 0.2 up and down at 0.5 Hz
    // under a ceiling at 2.1: inside at t = 0 (y = 2.0) and t = 1.5 (y =
    // 1.8), out at t = 0.5 (y = 2.2). Low enough to stay in the camera's view
    // at every height (its top edge is 8° up), since a draw out of view is
    // culled and binds no variant; it faces up, away from the camera, so
    // it covers no pixel of the floor.
    let room = Aabb { min: Vec3::new(-5.0, 0.0, -6.0), max: Vec3::new(5.0, 2.1, 6.0) };
    let mut s = floor_scene(Vec3::ZERO, room, Vec3::new(0.0, 1.75, 0.0));
    let motion = Some(refllab::scene::Motion::SpinBob { speed: 0.0, amplitude: 0.2, bob_hz: 0.5 });
    let world = Mat4::from_translation(Vec3::new(0.0, 2.0, 0.0));
    s.instances.push(Instance { mesh: 0, world, mirrored: false, motion, node: "bobbing".into() });
    let ctx = ctx();
    let mut r = ForwardRenderer::new(&ctx, &s, &direction_settings(48, 32, 100)).expect("renderer");
    assert_eq!([0.0, 0.5, 1.5].map(|t| r.contained_count(&s, t)), [2, 1, 2], "the static floor always, the bobbing quad in the box only");
    // Both states need a pipeline, made at load: the floor's and the quad's
    // contained one are the same, the quad's general one is the second.
    assert_eq!(r.pipeline_count(), 2);
    let out = r.render(&s).expect("render");
    assert_eq!(out.frames.len(), 100);
    // What each frame bound (frames are 1/60 s apart): frame 30 is t = 0.5.
    let bound = |out: &refllab::render::RenderOutput| [0, 30, 90].map(|f| out.frames[f].contained_draws);
    assert_eq!(bound(&out), [2, 1, 2], "contained draws bound at frames 0, 30 and 90");
    // The image: the last frame's floor still matches the twin pixel by
    // pixel while the quad's variant switches (measured: worst 6.9e-4 rad).
    let (worst, median, covered) = angles_against_twin(&s, &out);
    eprintln!("bobbing, last frame: worst angle {worst:.2e} rad, median {median:.2e}, over {covered} pixels");
    covers_the_view(covered, 48, 32).unwrap_or_else(|e| panic!("{e}"));
    assert!(worst < 3e-3 && median < 1e-3, "worst {worst} rad, median {median}");
    // The control: the same quad frozen at rest (no bob) stays in the box,
    // and the per-frame assertion rejects it.
    let mut frozen = s.clone();
    frozen.instances[1].motion = Some(refllab::scene::Motion::SpinBob { speed: 0.0, amplitude: 0.0, bob_hz: 0.5 });
    let mut r = ForwardRenderer::new(&ctx, &frozen, &direction_settings(48, 32, 91)).expect("renderer");
    let frozen_out = r.render(&frozen).expect("render");
    assert_ne!(bound(&frozen_out), [2, 1, 2], "a frozen quad must not pass the per-frame check");
    assert_eq!(bound(&frozen_out), [2, 2, 2]);
}

#[test]
fn stiff_boxes_stay_finite_and_close_to_the_twin() {
    // (name, scene offset, box, capture, worst-angle bound, median-angle
    // bound, instances on the contained variant: all but the case whose
    // capture is on the boundary)
    let cases: [(&str, Vec3, Aabb, Vec3, f32, f32, usize); 4] = [
        // A box a thousand times the scene.
        ("huge box", Vec3::ZERO, Aabb { min: Vec3::splat(-4000.0), max: Vec3::splat(4000.0) }, Vec3::new(0.0, 1.0, 0.0), 3e-3, 1e-3, 1),
        // Barely larger than the reflector, floor on its bottom face, capture on its boundary.
        (
            "tight box",
            Vec3::ZERO,
            Aabb { min: Vec3::new(-4.01, 0.0, -4.01), max: Vec3::new(4.01, 0.01, 4.01) },
            Vec3::new(0.0, 0.01, 0.0),
            2e-2,
            1e-3,
            0,
        ),
        // Aspect ratio 1e4.
        (
            "thin box",
            Vec3::ZERO,
            Aabb { min: Vec3::new(-5000.0, 0.0, -5.0), max: Vec3::new(5000.0, 0.5, 5.0) },
            Vec3::new(0.0, 0.25, 0.0),
            3e-3,
            1e-3,
            1,
        ),
        // Translated 1e5 from the origin. Positions reach the GPU relative to
        // the scene's shading origin, so this is as precise as at the origin
        // (measured: worst 6.9e-4 rad, median 0; with world-space f32
        // positions it was worst 2.2e-2 rad, median 4.4e-3).
        (
            "far from the origin",
            Vec3::new(1e5, 0.0, -1e5),
            Aabb { min: Vec3::new(1e5 - 5.0, 0.0, -1e5 - 6.0), max: Vec3::new(1e5 + 5.0, 3.5, -1e5 + 6.0) },
            Vec3::new(1e5, 1.75, -1e5),
            3e-3,
            1e-3,
            1,
        ),
    ];
    for (name, offset, bounds, capture, tol, median_tol, want_contained) in cases {
        let (worst, median, covered, contained) = worst_angle(&floor_scene(offset, bounds, capture), 48, 32);
        eprintln!("{name}: worst angle {worst:.2e} rad, median {median:.2e}, over {covered} pixels");
        covers_the_view(covered, 48, 32).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(contained, want_contained, "{name}: which variant ran");
        assert!(worst < tol && median < median_tol, "{name}: worst {worst} rad, median {median} rad");
    }
    // The room-sized box 1e6 from the origin, placed the way the loader places a far file (relative to an f64
    // anchor, `accuracy::translated`, off the anchor's grid): as close to the twin as at the origin.
    let room_box = Aabb { min: Vec3::new(-5.0, 0.0, -6.0), max: Vec3::new(5.0, 3.5, 6.0) };
    let far = refllab::accuracy::translated(
        &floor_scene(Vec3::ZERO, room_box, Vec3::new(0.0, 1.75, 0.0)),
        DVec3::new(1e6 + 37.3, 1e6 + 0.7, 1e6 - 11.1),
    );
    let (worst, median, covered, _) = worst_angle(&far, 48, 32);
    eprintln!("anchored 1e6 from the origin: worst angle {worst:.2e} rad, median {median:.2e}, over {covered} pixels");
    covers_the_view(covered, 48, 32).expect("anchored 1e6 from the origin");
    assert!(worst < 3e-3 && median < 1e-3, "anchored 1e6 from the origin: worst {worst} rad, median {median} rad");
    // The control: the same floor seen from a camera turned away, which draws
    // almost nothing (what `covered > 0` let pass), fails the coverage share.
    let mut away = floor_scene(Vec3::ZERO, cases[0].2, cases[0].3);
    let eye = Vec3::new(0.3, 1.5, 3.0);
    away.camera.view = Mat4::look_at_rh(eye, eye + Vec3::new(0.0, 0.3, 1.0), Vec3::Y);
    let (_, _, covered, _) = worst_angle(&away, 48, 32);
    eprintln!("control, camera turned away: {covered} pixels");
    assert!(covers_the_view(covered, 48, 32).is_err(), "a view of almost nothing must fail: {covered}");
}

/// The Gaussian's mip 0 is filtered at half resolution and upsampled where
/// its σ spans enough texels (256²): the chain must match the one filtered
/// at full size, while a real filter change (GGX) would not.
#[test]
fn gaussian_mip0_at_half_resolution_matches_full_resolution() {
    use refllab::cubemap::compare::compare;
    use refllab::vk::{PrefilterOptions, gaussian_half_res, prefilter_cube};
    assert!(gaussian_half_res(256) && !gaussian_half_res(128));
    let pano = refllab::cubemap::read_panorama(std::path::Path::new("tests/data/ibl-sampler/room64.hdr")).expect("panorama");
    let source = pano.to_cube(256);
    let ctx = ctx();
    let run = |half| {
        prefilter_cube(&ctx, &source, &PrefilterOptions { filter: Prefilter::Gaussian, gaussian_half_res: half }).expect("prefilter").0
    };
    let (half, full) = (run(true), run(false));
    let errors = compare(&half, &full).expect("same size");
    for e in &errors {
        eprintln!("mip {}: rel RMSE {:.5}, rel max {:.4}", e.mip, e.rel_rmse, e.rel_max);
    }
    assert!(errors.iter().all(|e| e.rel_rmse < 0.005), "{errors:?}");
    // The largest differences sit on sharp features of the source (the
    // light's reflection), and bright ones are many times the mean, so bound
    // them against the local value (floored at 0.2, where this room's values
    // are about 0.3 on average).
    let worst_local = (0..6)
        .flat_map(|f| half.face(0, f).iter().zip(full.face(0, f)))
        .flat_map(|(a, b)| (0..3).map(move |c| (a[c] - b[c]).abs() / b[c].abs().max(0.2)))
        .fold(0.0f32, f32::max);
    eprintln!("mip 0: worst difference relative to the texel {worst_local:.4}");
    assert!(worst_local < 0.1, "{worst_local}");
    let ggx = prefilter_cube(&ctx, &source, &PrefilterOptions::for_size(Prefilter::GGX, 256)).expect("ggx").0;
    let control = compare(&ggx, &full).expect("same size");
    assert!(control[1].rel_rmse > 10.0 * errors[1].rel_rmse.max(1e-3), "{control:?}");
}

/// The whole room moved 1e5 units from the world origin renders like the
/// room at the origin: the stiff case end to end (geometry, lights, camera,
/// the default probe's bake and its box projection).
#[test]
fn the_room_far_from_the_origin_renders_like_the_room_at_it() {
    use refllab::scene::LightKind;
    let ctx = ctx();
    let near = refllab::load_scene(None).expect("room");
    let offset = Vec3::new(1e5, -3e4, 1e5);
    let mut far = near.clone();
    for i in &mut far.instances {
        i.world = Mat4::from_translation(offset) * i.world;
    }
    for l in &mut far.lights {
        if let LightKind::Point { position, .. } = &mut l.kind {
            *position += offset;
        }
    }
    far.camera.view = (near.camera.view.as_dmat4() * glam::DMat4::from_translation(-offset.as_dvec3())).as_mat4();
    assert!(far.probes.is_empty(), "the room's probe is the default one, placed from the bounds");
    let settings = RenderSettings { width: 160, height: 90, probe_size: 64, hdr_readback: true, ..RenderSettings::default() };
    let render = |scene: &Scene| {
        let mut r = ForwardRenderer::new(&ctx, scene, &settings).expect("renderer");
        r.render(scene).expect("render")
    };
    let (a, b) = (render(&near), render(&far));
    assert_eq!(b.non_finite_count(), Some(0));
    let (mean, worst, pixels) = ldr_difference(&a, &b);
    let share = pixels as f64 / (160.0 * 90.0);
    eprintln!("room at 1e5: mean |Δ| {mean:.4} (8-bit), worst {worst}, {pixels} pixels ({:.2}%) off by more than 8", share * 100.0);
    assert!(mean < 0.5 && share < 0.01, "mean |Δ| {mean}, {pixels} pixels off");
    // The control: the room at the origin seen from 5 cm to the side differs
    // by more than the same bound allows.
    let mut nudged = near.clone();
    nudged.camera.view = Mat4::from_translation(Vec3::new(0.05, 0.0, 0.0)) * near.camera.view;
    let (c_mean, _, c_pixels) = ldr_difference(&a, &render(&nudged));
    eprintln!("control, camera 5 cm to the side: mean |Δ| {c_mean:.4}, {c_pixels} pixels off by more than 8");
    assert!(!(c_mean < 0.5 && (c_pixels as f64 / (160.0 * 90.0)) < 0.01), "a moved camera must fail: {c_mean}, {c_pixels}");
}

/// Mean and largest 8-bit difference of two LDR frames, and the pixels off by
/// more than 8 in some channel. Silhouette pixels may flip between two
/// surfaces (a 1e5 translation rounds vertex positions by up to ulp(1e5)
/// before they become relative), so visible differences are counted apart.
fn ldr_difference(a: &refllab::render::RenderOutput, b: &refllab::render::RenderOutput) -> (f64, u8, usize) {
    let diff: u64 = a.ldr_rgba8.iter().zip(&b.ldr_rgba8).map(|(x, y)| u64::from(x.abs_diff(*y))).sum();
    let mean = diff as f64 / a.ldr_rgba8.len() as f64;
    let worst = a.ldr_rgba8.iter().zip(&b.ldr_rgba8).map(|(x, y)| x.abs_diff(*y)).max().unwrap_or(0);
    let pixels =
        a.ldr_rgba8.chunks(4).zip(b.ldr_rgba8.chunks(4)).filter(|(x, y)| x.iter().zip(y.iter()).any(|(p, q)| p.abs_diff(*q) > 8)).count();
    (mean, worst, pixels)
}

/// Luminance variance of one level over its six faces: blur lowers it.
fn level_variance(cube: &refllab::passes::bake::CubeData, mip: u32) -> f64 {
    let lum: Vec<f64> =
        (0..6).flat_map(|f| cube.face(mip, f).iter().map(|t| f64::from(0.2126 * t[0] + 0.7152 * t[1] + 0.0722 * t[2]))).collect();
    let mean = lum.iter().sum::<f64>() / lum.len() as f64;
    lum.iter().map(|l| (l - mean).powi(2)).sum::<f64>() / lum.len() as f64
}

/// The levels the room's materials claim (`reflect::lod_schedule`) are
/// prefiltered at the claimed roughness: blurrier than the linear chain's
/// level where the claim is rougher, sharper where it is smoother, and the
/// same where nothing claimed the level. A bake that ignored the schedule
/// (the draws pushing claimed LODs into a linear chain) fails the first two.
#[test]
fn claimed_levels_are_prefiltered_at_the_roughness_they_claim() {
    use refllab::passes::bake::ProbeLevels;
    use refllab::reflect::lod_schedule::LodSchedule;
    let ctx = ctx();
    let scene = refllab::load_scene(None).expect("room");
    let bake = |levels: ProbeLevels| {
        let s = RenderSettings { probe_levels: levels, ..settings(Prefilter::GGX) };
        ForwardRenderer::new(&ctx, &scene, &s).expect("renderer").read_probe().expect("read").expect("a probe")
    };
    let (claimed, linear) = (bake(ProbeLevels::Claimed), bake(ProbeLevels::Linear));
    let schedule = LodSchedule::for_probe(&scene, &vec![(0, 0); scene.instances.len()], 0, claimed.size, claimed.mips);
    let mut moved = 0;
    for mip in 0..claimed.mips {
        let (r, nominal) = (schedule.roughness(mip), refllab::reflect::lod_to_roughness(mip as f32, claimed.mips));
        let (c, l) = (level_variance(&claimed, mip), level_variance(&linear, mip));
        eprintln!("mip {mip}: roughness {r:.3} (linear {nominal:.3}), variance claimed {c:.3e}, linear {l:.3e}");
        if r == nominal {
            assert!((c - l).abs() <= 1e-3 * l.max(1e-9), "mip {mip}: unclaimed, yet {c} against {l}");
        } else if claimed.size_at(mip) >= 8 && (r - nominal).abs() >= 0.04 {
            moved += 1;
            assert_eq!(c < l, r > nominal, "mip {mip}: roughness {r} against {nominal}, variance {c} against {l}");
        }
    }
    assert!(moved >= 2, "the room should move at least two levels of 8² or more: {:?}", schedule.levels());
}
