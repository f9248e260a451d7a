//! The frame as declared passes, on lavapipe: the renderer records the list
//! its graph holds, times each step, and every render pass the binary builds
//! is audited where it is made.

use refllab::passes::desc::audited_passes;
use refllab::passes::forward::ReflectionMode;
use refllab::render::RenderSettings;
use refllab::vk::{Context, ContextOptions, ForwardRenderer};

fn ctx(validation: bool) -> Context {
    Context::new(&ContextOptions { validation, ..ContextOptions::default() }).expect("lavapipe: apt-get install mesa-vulkan-drivers")
}

/// Render `frames` frames of the room under validation (synchronisation
/// validation included) and return each frame's pass names.
fn passes_of(scene: &refllab::scene::Scene, settings: &RenderSettings) -> (Vec<Vec<String>>, refllab::vk::ResourceCounts) {
    let ctx = ctx(true);
    let mut r = ForwardRenderer::new(&ctx, scene, settings).expect("renderer");
    let out = r.render(scene).expect("render");
    let counts = r.resource_counts();
    drop(r);
    assert_eq!(ctx.debug_log().error_count(), 0, "{:#?}", ctx.debug_log().messages());
    assert!(ctx.debug_log().disallowed_warnings().is_empty(), "{:#?}", ctx.debug_log().disallowed_warnings());
    for f in &out.frames {
        let sum: f64 = f.passes.iter().map(|p| p.1).sum();
        assert!(f.passes.iter().all(|p| p.1 >= 0.0) && f.gpu_ms == Some(sum), "{f:?}");
    }
    (out.frames.iter().map(|f| f.passes.iter().map(|p| p.0.clone()).collect()).collect(), counts)
}

#[test]
fn the_room_records_its_dynamic_passes_and_dynamic_off_is_the_old_frame() {
    let scene = refllab::load_scene(None).expect("room");
    let settings = RenderSettings { width: 64, height: 36, frames: 3, ..RenderSettings::default() };
    let (on, counts) = passes_of(&scene, &settings);
    for f in &on {
        assert_eq!(f, &["planar", "dynamic cube", "dynamic cube mips", "forward"], "{on:?}");
    }
    // Planar colour and depth, the dynamic cube and its depth.
    assert_eq!((counts.dynamic_images, counts.cube_images, counts.dynamic_pipelines > 0), (4, 2, true), "{counts:?}");
    let planar_only = RenderSettings { dynamic_cube: refllab::passes::dynamic::CubeUpdate::Off, ..settings.clone() };
    let (on, counts) = passes_of(&scene, &planar_only);
    for f in &on {
        assert_eq!(f, &["planar", "forward"], "{on:?}");
    }
    assert_eq!((counts.dynamic_images, counts.cube_images), (2, 0), "{counts:?}");
    let (off, counts) = passes_of(&scene, &RenderSettings { dynamic: false, ..settings });
    for f in &off {
        assert_eq!(f, &["forward"], "{off:?}");
    }
    assert_eq!((counts.dynamic_images, counts.dynamic_pipelines), (0, 0), "{counts:?}");
}

#[test]
fn every_render_pass_the_binary_builds_is_audited_where_it_is_made() {
    let ctx = ctx(false);
    // The control: nothing made the floor yet in this process, so it is not listed.
    assert!(!audited_passes().contains("floor"), "{:?}", audited_passes());
    refllab::vk::run_floor(&ctx, 32, 32, 2).expect("floor");
    let scene = refllab::load_scene(None).expect("room");
    for reflections in [ReflectionMode::Off, ReflectionMode::Local] {
        let s = RenderSettings { width: 32, height: 32, reflections, hdr_readback: true, ..RenderSettings::default() };
        ForwardRenderer::new(&ctx, &scene, &s).expect("renderer").render(&scene).expect("render");
    }
    let seen = audited_passes();
    for name in ["floor", "forward", "forward (hdr readback)"] {
        assert!(seen.contains(name), "{name} not audited: {seen:?}");
    }
    // The probe bake's passes (faces, filter) come through the same place.
    assert!(seen.len() >= 5, "{seen:?}");
}

/// The negative control of the derived barriers: with one derived handover
/// left out (the planar image's; a debug-only hook), synchronisation
/// validation reports the hazard; the same frame with it has no error (the
/// test above). Both shapes of the planar chain: every level made (the
/// handover to the blits) and the cut chain, where the polished floor's
/// one-level image goes straight to the main pass.
#[cfg(debug_assertions)]
#[test]
fn dropping_a_derived_handover_is_a_sync_hazard() {
    let scene = refllab::load_scene(None).expect("room");
    // With every level made, the dropped handover is the planar pass's to
    // its blits; with the chain cut, the polished floor's image has one
    // level and no blit, so it is the pass's straight to the main pass.
    for dynamic_full_chains in [true, false] {
        let settings = RenderSettings {
            width: 64,
            height: 36,
            frames: 2,
            dynamic_cube: refllab::passes::dynamic::CubeUpdate::Off,
            dynamic_full_chains,
            ..RenderSettings::default()
        };
        let ctx = ctx(true);
        refllab::vk::drop_handover_for_test(Some(refllab::passes::dynamic::PLANAR_IMAGE));
        let made = ForwardRenderer::new(&ctx, &scene, &settings).and_then(|mut r| r.render(&scene).map(|_| r.last_frame_passes()));
        refllab::vk::drop_handover_for_test(None);
        let passes = made.expect("render");
        let want = if dynamic_full_chains { vec!["planar", "planar mips", "forward"] } else { vec!["planar", "forward"] };
        assert_eq!(passes, want);
        let hazards: Vec<String> =
            ctx.debug_log().messages().into_iter().map(|m| format!("{} {}", m.id, m.text)).filter(|m| m.contains("SYNC-HAZARD")).collect();
        eprintln!("full chains {dynamic_full_chains}: {} hazard(s); first: {:?}", hazards.len(), hazards.first());
        assert!(!hazards.is_empty(), "no SYNC-HAZARD without the planar handover: {:#?}", ctx.debug_log().messages());
        assert!(hazards.iter().any(|m| m.contains("planar")), "the hazard names the planar image: {hazards:#?}");
    }
}
