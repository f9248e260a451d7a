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

#[test]
fn the_static_room_frame_is_the_main_pass_alone_and_each_frame_times_it() {
    let ctx = ctx(true);
    let scene = refllab::load_scene(None).expect("room");
    let settings = RenderSettings { width: 64, height: 36, frames: 3, ..RenderSettings::default() };
    let mut r = ForwardRenderer::new(&ctx, &scene, &settings).expect("renderer");
    let g = r.graph().clone();
    assert_eq!(g.names(), vec!["forward"]);
    assert!(g.before.iter().all(Vec::is_empty), "{g}");
    let out = r.render(&scene).expect("render");
    for f in &out.frames {
        let names: Vec<&str> = f.passes.iter().map(|p| p.0.as_str()).collect();
        assert_eq!(names, vec!["forward"]);
        assert!(f.passes[0].1 > 0.0 && f.gpu_ms == Some(f.passes[0].1), "{f:?}");
    }
    drop(r);
    assert_eq!(ctx.debug_log().error_count(), 0, "{:#?}", ctx.debug_log().messages());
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
