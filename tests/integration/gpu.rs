//! Renderer tests on lavapipe through the library (no validation layer: the
//! validated runs are the golden tests).

use refllab::passes::desc::{LoadOp, StoreOp};
use refllab::render::RenderSettings;
use refllab::vk::{Context, ContextOptions, ForwardRenderer};

fn ctx() -> Context {
    let xdg = std::env::temp_dir().join("refllab-xdg-gpu");
    let _ = std::fs::create_dir_all(&xdg);
    Context::new(&ContextOptions::default()).expect("lavapipe: apt-get install mesa-vulkan-drivers")
}

fn settings(w: u32, h: u32, frames: u32) -> RenderSettings {
    RenderSettings { width: w, height: h, frames, ..RenderSettings::default() }
}

#[test]
fn every_pass_the_renderer_builds_passes_the_tile_audit() {
    let ctx = ctx();
    let scene = refllab::load_scene(None).expect("room");
    for msaa in [1, 4] {
        for hdr in [false, true] {
            let r =
                ForwardRenderer::new(&ctx, &scene, &RenderSettings { msaa, hdr_readback: hdr, ..settings(32, 32, 1) }).expect("renderer");
            let mut passes = vec![r.desc.clone()];
            passes.extend(r.readback_desc.clone());
            assert_eq!(passes.len(), if hdr { 2 } else { 1 });
            for p in &passes {
                assert!(p.audit().is_empty(), "{}: {:?}", p.name, p.audit());
                assert!(p.attachments.iter().all(|a| a.load != LoadOp::Load), "{}", p.name);
            }
            // The per-frame pass stores only the output, whatever is read back.
            let stored: Vec<_> = r.desc.attachments.iter().filter(|a| a.store == StoreOp::Store).map(|a| a.name).collect();
            assert_eq!(stored, vec!["ldr output"], "msaa {msaa} hdr {hdr}");
            // The controls: the same pass with depth stored, or the output
            // loaded, fails the same audit.
            let mut stored_depth = r.desc.clone();
            let depth = stored_depth.attachments.iter_mut().find(|a| a.format.is_depth()).expect("a depth attachment");
            depth.store = StoreOp::Store;
            assert!(!stored_depth.audit().is_empty(), "a stored depth attachment must fail the audit");
            let mut loaded = r.desc.clone();
            loaded.attachments.iter_mut().for_each(|a| a.load = LoadOp::Load);
            assert!(!loaded.audit().is_empty(), "loaded attachments must fail the audit");
        }
    }
}

#[test]
fn resize_retires_old_targets_through_the_deletion_queue() {
    let ctx = ctx();
    let scene = refllab::load_scene(None).expect("room");
    let mut r = ForwardRenderer::new(&ctx, &scene, &settings(48, 32, 2)).expect("renderer");
    let a = r.render(&scene).expect("render");
    assert_eq!((a.width, a.height, a.ldr_rgba8.len()), (48, 32, 48 * 32 * 4));
    r.resize(64, 40).expect("resize");
    // Attachments, the tone-map set (the two-subpass frame's) and the planar
    // pass's frame-sized half (where the room has one) wait for the frames that used them.
    let planar = usize::from(r.planar_extent().is_some());
    assert_eq!(r.pending_deletions(), (if r.config().one_subpass { 1 } else { 2 }) + planar);
    let b = r.render(&scene).expect("render after resize");
    assert_eq!((b.width, b.height, b.ldr_rgba8.len()), (64, 40, 64 * 40 * 4));
    assert_eq!(r.pending_deletions(), 0, "freed once the frames that used them completed");
    let lit = |ldr: &[u8]| ldr.chunks_exact(4).filter(|p| p[0] as u32 + p[1] as u32 + p[2] as u32 > 60).count();
    assert!(lit(&b.ldr_rgba8) > 64 * 40 / 2, "most of the room should be lit, got {} pixels", lit(&b.ldr_rgba8));
    // The control: a frame with exposure 0 (nothing drawn into the output)
    // fails the same count.
    let mut dark = ForwardRenderer::new(&ctx, &scene, &RenderSettings { exposure: 0.0, ..settings(64, 40, 1) }).expect("renderer");
    let d = dark.render(&scene).expect("render");
    assert!(lit(&d.ldr_rgba8) <= 64 * 40 / 2, "a black frame must fail: {} pixels lit", lit(&d.ldr_rgba8));
}

#[test]
fn timestamps_are_read_back_for_every_frame_without_stalls() {
    let ctx = ctx();
    let scene = refllab::load_scene(None).expect("room");
    let mut r = ForwardRenderer::new(&ctx, &scene, &settings(64, 36, 6)).expect("renderer");
    let out = r.render(&scene).expect("render");
    assert_eq!(out.frames.len(), 6);
    for (i, f) in out.frames.iter().enumerate() {
        let g = f.gpu_ms.unwrap_or_else(|| panic!("frame {i} has no GPU time"));
        assert!(g > 0.0 && g < 10_000.0, "frame {i}: {g} ms");
    }
}

/// Largest per-channel difference between the LDR output and `tone` applied
/// to the read-back HDR pixel, over every pixel, and how many differ by more
/// than one 8-bit step.
fn worst_against(out: &refllab::render::RenderOutput, tone: impl Fn([f32; 3]) -> [u8; 3]) -> (u8, usize) {
    let hdr = out.hdr_rgb.as_ref().expect("hdr");
    let (mut worst, mut off) = (0u8, 0);
    for (c, ldr) in hdr.iter().zip(out.ldr_rgba8.chunks_exact(4)) {
        let d = tone(*c).iter().zip(ldr).map(|(a, b)| a.abs_diff(*b)).max().unwrap_or(0);
        worst = worst.max(d);
        off += usize::from(d > 1);
    }
    (worst, off)
}

#[test]
fn hdr_readback_matches_the_tone_mapped_output() {
    let ctx = ctx();
    let scene = refllab::load_scene(None).expect("room");
    let exposure = 1.3;
    let s = RenderSettings { hdr_readback: true, exposure, ..settings(64, 36, 1) };
    let mut r = ForwardRenderer::new(&ctx, &scene, &s).expect("renderer");
    let out = r.render(&scene).expect("render");
    assert_eq!(out.hdr_rgb.as_ref().map(Vec::len), Some(64 * 36));
    assert_eq!(out.non_finite_count(), Some(0));
    // Every pixel: the LDR output is the CPU twin of tonemap.wgsl applied to
    // the HDR attachment's value (one step for the sRGB encode's rounding).
    // Measured: worst 1, 0 pixels off by more.
    let (worst, off) = worst_against(&out, |c| refllab::hdr::tone_map_to_srgb8(c, exposure));
    eprintln!("tone map: worst |Δ| {worst} (8-bit), {off} pixels off by more than 1");
    assert!(worst <= 1, "worst |Δ| {worst}, {off} pixels off by more than 1");
    // The controls, rejected by the same bound: HDR stored but never tone
    // mapped (only clamped and encoded; measured worst 69), and the curve
    // without the exposure (measured worst 21).
    let (clamped, _) = worst_against(&out, |c| c.map(refllab::hdr::linear_to_srgb8));
    let (unexposed, _) = worst_against(&out, |c| refllab::hdr::tone_map_to_srgb8(c, 1.0));
    eprintln!("controls: no tone map worst {clamped}, no exposure worst {unexposed}");
    assert!(clamped > 1 && unexposed > 1, "the controls must fail the bound: {clamped}, {unexposed}");
}

/// The HDR image of the room with `lights` and no reflections.
fn hdr_with_lights(ctx: &Context, lights: &[refllab::scene::Light]) -> Vec<[f32; 3]> {
    let mut scene = refllab::load_scene(None).expect("room");
    scene.lights = lights.to_vec();
    let s = RenderSettings { hdr_readback: true, reflections: refllab::passes::forward::ReflectionMode::Off, ..settings(64, 36, 1) };
    let mut r = ForwardRenderer::new(ctx, &scene, &s).expect("renderer");
    r.render(&scene).expect("render").hdr_rgb.expect("hdr readback")
}

#[test]
fn the_light_count_specialization_is_the_scenes() {
    // The light loop's trip count is a specialization constant set from the
    // scene at load. Light a's share is measured twice, as [a, b] - [b] and
    // as [a, a] - [a]: equal (shading is additive over lights) only if the
    // pipelines loop over both lights. Stuck at 1, the first reads [a] - [b]
    // and the second 0.
    let ctx = ctx();
    let room = refllab::load_scene(None).expect("room");
    let a = room.lights[0];
    let mut b = a;
    b.kind = refllab::scene::LightKind::Point { position: glam::Vec3::new(2.0, 1.5, 1.5), range: None };
    b.color = glam::Vec3::new(0.2, 0.4, 1.0);
    let (ab, only_b) = (hdr_with_lights(&ctx, &[a, b]), hdr_with_lights(&ctx, &[b]));
    let (aa, only_a) = (hdr_with_lights(&ctx, &[a, a]), hdr_with_lights(&ctx, &[a]));
    let (mut worst, mut share) = (0.0f32, 0.0f32);
    for i in 0..ab.len() {
        for c in 0..3 {
            let (x, y) = (ab[i][c] - only_b[i][c], aa[i][c] - only_a[i][c]);
            // Relative to the pixel: the HDR target is B10G11R11 (5 to 6
            // mantissa bits), so each image is quantised to about 3%.
            worst = worst.max((x - y).abs() / (0.01 + ab[i][c]));
            share += y / (ab.len() * 3) as f32;
        }
    }
    // Measured: share 0.17, worst 0.037.
    eprintln!("light a's share: mean {share}, worst relative difference {worst}");
    assert!(share > 0.01, "light a adds nothing: {share}");
    assert!(worst < 0.1, "the two measures of light a differ by {worst}");
}

/// Mean over pixels and channels of |a - b|.
fn mean_abs_diff(a: &[[f32; 3]], b: &[[f32; 3]]) -> f32 {
    a.iter().zip(b).flat_map(|(x, y)| (0..3).map(move |c| (x[c] - y[c]).abs())).sum::<f32>() / (a.len() * 3) as f32
}

#[test]
fn the_light_kinds_specialization_shades_each_light_as_its_kind() {
    // The loop's branches (point or directional, ranged or not) fold from
    // the LIGHT_KINDS specialization, bit i for light i. Mixed kinds in both
    // orders must give one image, and a point light's share must be the same
    // at index 1 as at index 0; a kind read at the wrong index breaks both.
    // A point light with a 0.5 m range must light almost nothing that the
    // same light without a range lights: the window's bit. That each kind
    // shades as itself is the goldens' part: the room has one point light,
    // the Khronos models none (the default directional key light).
    use refllab::scene::{Light, LightKind};
    let ctx = ctx();
    let room = refllab::load_scene(None).expect("room");
    let point = room.lights[0];
    let LightKind::Point { position, .. } = point.kind else { panic!("the room's light is a point light") };
    let dir = Light {
        kind: LightKind::Directional { direction: glam::Vec3::new(0.3, -1.0, -0.2).normalize() },
        color: glam::Vec3::new(1.0, 0.8, 0.6),
        intensity: 2.0,
    };
    let short = Light { kind: LightKind::Point { position, range: Some(0.5) }, ..point };
    let (dp, pd) = (hdr_with_lights(&ctx, &[dir, point]), hdr_with_lights(&ctx, &[point, dir]));
    let (only_d, only_p, pp) = (hdr_with_lights(&ctx, &[dir]), hdr_with_lights(&ctx, &[point]), hdr_with_lights(&ctx, &[point, point]));
    let mut worst = 0.0f32;
    for i in 0..dp.len() {
        for c in 0..3 {
            // Relative to the pixel, as above (B10G11R11 quantises to about 3%).
            worst = worst.max((dp[i][c] - pd[i][c]).abs() / (0.01 + dp[i][c]));
            let (at1, at0) = (dp[i][c] - only_d[i][c], pp[i][c] - only_p[i][c]);
            worst = worst.max((at1 - at0).abs() / (0.01 + dp[i][c]));
        }
    }
    let point_share = mean_abs_diff(&dp, &only_d);
    let short_share = mean_abs_diff(&hdr_with_lights(&ctx, &[dir, short]), &only_d);
    eprintln!("mixed kinds: worst relative difference {worst}; point share {point_share}, with a 0.5 m range {short_share}");
    assert!(point_share > 0.01 && mean_abs_diff(&only_d, &only_p) > 0.01, "the lights must light the room: {point_share}");
    assert!(worst < 0.1, "a light's kind is read at the wrong index: {worst}");
    assert!(short_share < 0.05 * point_share, "the range window is not applied: {short_share} against {point_share}");
}

#[test]
fn running_out_of_device_memory_names_the_allocation() {
    // Fault injection: a device with 256 KiB to give.
    let ctx = Context::new(&ContextOptions { memory_limit: Some(256 << 10), ..ContextOptions::default() }).expect("lavapipe");
    let scene = refllab::load_scene(None).expect("room");
    let err = ForwardRenderer::new(&ctx, &scene, &settings(64, 36, 1)).err().expect("the room needs more than 256 KiB");
    let msg = err.to_string();
    assert!(matches!(err, refllab::vk::GpuError::OutOfMemory { .. }), "{msg}");
    assert!(msg.starts_with("out of device memory while allocating "), "{msg}");
    assert!(msg.len() > "out of device memory while allocating ".len() + 3, "the allocation must be named: {msg}");
}
