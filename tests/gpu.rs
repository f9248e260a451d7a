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
    // Attachments and the tone-map set (the two-subpass frame's) wait for the frames that used them.
    assert_eq!(r.pending_deletions(), if r.config().one_subpass { 1 } else { 2 });
    let b = r.render(&scene).expect("render after resize");
    assert_eq!((b.width, b.height, b.ldr_rgba8.len()), (64, 40, 64 * 40 * 4));
    assert_eq!(r.pending_deletions(), 0, "freed once the frames that used them completed");
    let lit = b.ldr_rgba8.chunks_exact(4).filter(|p| p[0] as u32 + p[1] as u32 + p[2] as u32 > 60).count();
    assert!(lit > 64 * 40 / 2, "most of the room should be lit, got {lit} pixels");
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

#[test]
fn hdr_readback_matches_the_tone_mapped_output() {
    let ctx = ctx();
    let scene = refllab::load_scene(None).expect("room");
    let mut r = ForwardRenderer::new(&ctx, &scene, &RenderSettings { hdr_readback: true, ..settings(64, 36, 1) }).expect("renderer");
    let out = r.render(&scene).expect("render");
    let hdr = out.hdr_rgb.as_ref().expect("hdr");
    assert_eq!(hdr.len(), 64 * 36);
    assert_eq!(out.non_finite_count(), Some(0));
    // ACES is monotonic: the brightest HDR pixel is at least as bright in LDR as the darkest.
    let lum = |c: &[f32; 3]| 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2];
    let (mut lo, mut hi) = (0, 0);
    for (i, c) in hdr.iter().enumerate() {
        if lum(c) < lum(&hdr[lo]) {
            lo = i;
        }
        if lum(c) > lum(&hdr[hi]) {
            hi = i;
        }
    }
    let ldr = |i: usize| out.ldr_rgba8[i * 4..i * 4 + 3].iter().map(|&v| v as u32).sum::<u32>();
    assert!(lum(&hdr[hi]) > lum(&hdr[lo]));
    assert!(ldr(hi) > ldr(lo), "tone mapping must preserve order: {} vs {}", ldr(hi), ldr(lo));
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
