//! The dynamic-object reflection passes as data, and the frame they make.
//!
//! Why a separate frame: a scene without dynamic objects (or without a
//! planar reflector, or with `--dynamic off`) keeps the static frame, the
//! main pass alone, with no resources for these passes. With them the frame
//! is three steps: the planar pass draws the dynamic objects seen by the
//! camera mirrored about the reflector into an RGBA16F image whose alpha is
//! coverage; a blit step makes its mip chain (so the main pass can blur it by
//! roughness as the prefiltered cube is blurred); the main pass samples it.
//! The frame graph derives the layouts and barriers between the three.
//!
//! Tile rules (the audit checks them): the colour is CLEAR then STORE (it is
//! sampled later), the depth CLEAR, DONT_CARE and transient; nothing loads.

use super::desc::{AttachmentDesc, Consumer, Format, LoadOp, RenderPassDesc, StoreOp, SubpassDesc};
use super::forward::ReflectionMode;
use super::forward::{PROBE_IMAGE, main_step};
use super::graph::{FrameGraph, GraphError, Step, StepKind};
use crate::reflect::planar::{Reflector, find_reflectors};
use crate::render::RenderSettings;
use crate::scene::{Projection, Scene};

/// The planar pass's step name (and its row in `profile`).
pub const PLANAR_PASS: &str = "planar";
/// The blit step that makes the planar image's mip chain.
pub const PLANAR_MIPS: &str = "planar mips";
/// The planar pass's colour, as the frame graph names it.
pub const PLANAR_IMAGE: &str = "planar color";
pub const PLANAR_DEPTH: &str = "planar depth";
/// Its format: HDR radiance with a real alpha (coverage), renderable and
/// blittable everywhere Vulkan 1.1 is.
pub const PLANAR_FORMAT: Format = Format::Rgba16Float;

pub fn planar_pass(depth_format: Format) -> RenderPassDesc {
    RenderPassDesc {
        name: PLANAR_PASS,
        views: 1,
        attachments: vec![
            AttachmentDesc {
                name: PLANAR_IMAGE,
                format: PLANAR_FORMAT,
                samples: 1,
                // Cleared to alpha 0: no coverage where no dynamic object is.
                load: LoadOp::Clear,
                store: StoreOp::Store,
                transient: false,
                consumer: Consumer::Sampled,
            },
            AttachmentDesc {
                name: PLANAR_DEPTH,
                format: depth_format,
                samples: 1,
                load: LoadOp::Clear,
                store: StoreOp::DontCare,
                transient: true,
                consumer: Consumer::None,
            },
        ],
        subpasses: vec![SubpassDesc { name: "dynamic objects", colors: vec![0], resolves: vec![None], inputs: vec![], depth: Some(1) }],
    }
}

/// The frame with the planar pass: planar, its mip chain, then the main
/// pass (`main`) sampling it. `scale` is `--dynamic-scale`.
pub fn planar_frame(planar: RenderPassDesc, main: RenderPassDesc, probe: bool, scale: f32) -> Result<FrameGraph, GraphError> {
    let mut main = main_step(main, probe);
    main.reads.push(PLANAR_IMAGE);
    let steps = vec![
        Step::from_desc(planar, &[], scale),
        Step { name: PLANAR_MIPS, kind: StepKind::MipChain { image: PLANAR_IMAGE }, reads: vec![], writes: vec![], scale },
        main,
    ];
    FrameGraph::build(steps, &[PROBE_IMAGE])
}

/// The reflector the planar pass serves, or why there is none (what `-v`
/// logs and the profile's features report). One pass per frame: with
/// several planar reflectors the largest gets it, the others keep the
/// static reflection alone.
pub fn choose_reflector(scene: &Scene, settings: &RenderSettings, has_probe: bool) -> Result<Reflector, &'static str> {
    if !settings.dynamic {
        return Err("--dynamic off");
    }
    if !scene.has_dynamic() {
        return Err("the scene has no dynamic object");
    }
    if settings.reflections != ReflectionMode::Local || !has_probe {
        return Err("reflections are not local (the planar image combines with the box-projected probe)");
    }
    if settings.debug_directions {
        return Err("the direction debug output has no reflection colour");
    }
    if !matches!(scene.camera.projection, Projection::Perspective { .. }) {
        return Err("the camera is orthographic (the oblique near plane is written for a perspective one)");
    }
    let area = |r: &Reflector| {
        let e = r.bounds.extent();
        e.x * e.y + e.y * e.z + e.z * e.x
    };
    find_reflectors(scene).into_iter().max_by(|a, b| area(a).total_cmp(&area(b))).ok_or("the scene has no planar reflector")
}

/// Mip levels of a `width`×`height` image down to 1×1.
pub fn mip_levels(width: u32, height: u32) -> u32 {
    32 - width.max(height).max(1).leading_zeros()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::passes::forward::{ForwardConfig, forward_pass};
    use crate::passes::graph::{Layout, Use};

    fn main() -> RenderPassDesc {
        forward_pass(&ForwardConfig {
            msaa: 1,
            hdr_format: Format::B10G11R11Float,
            depth_format: Format::Depth32Float,
            output_format: Format::Rgba8Srgb,
            output_consumer: Consumer::Readback,
            hdr_readback: false,
            one_subpass: true,
        })
        .0
    }

    #[test]
    fn the_planar_pass_passes_the_tile_audit_and_a_loaded_copy_does_not() {
        let p = planar_pass(Format::Depth32Float);
        assert_eq!(p.audit(), vec![]);
        let c = &p.attachments[0];
        assert_eq!((c.load, c.store, c.consumer), (LoadOp::Clear, StoreOp::Store, Consumer::Sampled));
        let d = &p.attachments[1];
        assert_eq!((d.load, d.store, d.transient), (LoadOp::Clear, StoreOp::DontCare, true));
        let mut loaded = p.clone();
        loaded.attachments[0].load = LoadOp::Load;
        assert!(!loaded.audit().is_empty());
    }

    #[test]
    fn the_planar_frame_hands_the_image_to_the_blits_then_to_the_main_pass() {
        let g = planar_frame(planar_pass(Format::Depth32Float), main(), true, 0.5).unwrap();
        assert_eq!(g.names(), vec![PLANAR_PASS, PLANAR_MIPS, "forward"]);
        assert_eq!(g.final_layouts[0], vec![Layout::TransferSrc, Layout::DepthAttachment]);
        assert_eq!((g.before[1][0].from, g.before[1][0].to), (Use::ColorWrite, Use::MipChain));
        assert_eq!((g.before[2][0].from, g.before[2][0].to, g.before[2][0].new_layout), (Use::MipChain, Use::Sampled, Layout::ShaderRead));
        // The main pass's own final layouts are the static frame's.
        let s = crate::passes::forward::static_frame(main(), true).unwrap();
        assert_eq!(g.final_layouts[2], s.final_layouts[0]);
    }

    #[test]
    fn the_reflector_is_chosen_only_when_everything_it_needs_is_there() {
        let room = crate::scene::builtin::room();
        let on = RenderSettings::default();
        let floor = choose_reflector(&room, &on, true).expect("the room's floor");
        assert_eq!(room.instances[floor.instance].node, "builtin:floor");
        let off = RenderSettings { dynamic: false, ..on.clone() };
        assert_eq!(choose_reflector(&room, &off, true), Err("--dynamic off"));
        let inf = RenderSettings { reflections: ReflectionMode::Infinite, ..on.clone() };
        assert!(choose_reflector(&room, &inf, true).is_err());
        let mut still = room.clone();
        still.instances.iter_mut().for_each(|i| i.motion = None);
        if !still.has_dynamic() {
            assert_eq!(choose_reflector(&still, &on, true), Err("the scene has no dynamic object"));
        }
    }

    #[test]
    fn mip_levels_reach_one_texel() {
        assert_eq!(mip_levels(640, 360), 10);
        assert_eq!(mip_levels(1, 1), 1);
        assert_eq!(mip_levels(2, 1), 2);
    }
}
