//! The forward pass, in one of two shapes.
//!
//! **One subpass** (the default where it applies): the mesh shader applies
//! exposure and the tone curve itself and writes the LDR output directly.
//! There is no HDR attachment at all: no tile memory for it, no second
//! subpass, no full-screen triangle. It applies when nothing needs the HDR
//! colour after shading: no BLEND material (blending must happen in linear
//! HDR before the curve), no `--hdr-out`, no HDR debug output.
//!
//! **Two subpasses**: subpass 0 shades into HDR with depth, subpass 1
//! tone-maps that HDR colour, read as an input attachment, into the LDR
//! output.
//!
//! Tile budget (Arm merges subpasses up to 128 bits of colour per pixel):
//! B10G11R11 HDR (32 bits) + RGBA8 output (32 bits) = 64 bits, so both
//! subpasses fit on tile and the HDR image never reaches memory. RGBA16F is
//! the fallback where B10G11R11 cannot be rendered to (96 bits, still fits).
//! With 4× MSAA, the samples live in a transient attachment that resolves
//! inside the pass (pResolveAttachments) into a transient single-sample HDR
//! attachment, which subpass 1 reads.
//!
//! The HDR attachment is stored only when the caller asks for it
//! (`--hdr-out`, or `--validate`'s NaN/Inf check): reading it back is the
//! one deliberate exception to "transient", and the audit accepts it only
//! because its consumer is declared.

use super::desc::{AttachmentDesc, Consumer, Format, LoadOp, RenderPassDesc, StoreOp, SubpassDesc};
pub use super::draw_list::{AlphaKey, Draw, PipelineKey, cull_to_view, draw_list, scene_order, split_at};
use super::graph::{FrameGraph, GraphError, Step};
pub use super::mesh_key::{MeshVariant, has_vertex_colors, shader_key, texture_bits};
use crate::scene::{AlphaMode, Scene};

/// How reflective surfaces use the probe (`--reflections`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum ReflectionMode {
    /// No probe, no bake, no reflection code in the shaders.
    Off,
    /// The uncorrected lookup with the reflected direction: right only at
    /// the capture position (Arm's "wrong reflections" picture).
    Infinite,
    /// Box-projected (parallax-corrected) lookup.
    #[default]
    Local,
}

/// What the forward pass is built for.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ForwardConfig {
    pub msaa: u32,
    pub hdr_format: Format,
    pub depth_format: Format,
    pub output_format: Format,
    pub output_consumer: Consumer,
    /// Store the (resolved) HDR colour for readback.
    pub hdr_readback: bool,
    /// Tone map in the mesh shader: one subpass, no HDR attachment.
    pub one_subpass: bool,
}

impl ForwardConfig {
    /// Whether the one-subpass shape can draw `scene`: no blended draw, and
    /// nobody reads the HDR colour.
    pub fn one_subpass_applies(scene: &Scene, hdr_readback: bool, debug_directions: bool) -> bool {
        !hdr_readback && !debug_directions && !scene.materials.iter().any(|m| m.alpha_mode == AlphaMode::Blend)
    }

    /// Whether the mesh shader encodes its output to sRGB itself: the
    /// one-subpass frame into a UNORM output, which the renderer picks only
    /// where sRGB formats are emulated (`crate::srgb`).
    pub fn shader_encodes_output(&self) -> bool {
        self.one_subpass && self.output_format == Format::Rgba8Unorm
    }
}

/// Attachment indices of the forward pass, which depend on MSAA.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ForwardAttachments {
    /// Where subpass 0 renders colour (multisampled with MSAA; the output
    /// itself in the one-subpass shape without MSAA).
    pub hdr_render: usize,
    /// The single-sample HDR image subpass 1 reads (== hdr_render without
    /// MSAA); None in the one-subpass shape, which has no HDR.
    pub hdr_resolved: Option<usize>,
    pub depth: usize,
    pub output: usize,
}

pub fn forward_pass(cfg: &ForwardConfig) -> (RenderPassDesc, ForwardAttachments) {
    if cfg.one_subpass {
        return one_subpass(cfg);
    }
    let (hdr_store, hdr_transient, hdr_consumer) =
        if cfg.hdr_readback { (StoreOp::Store, false, Consumer::Readback) } else { (StoreOp::DontCare, true, Consumer::None) };
    let transient = |name, format, samples, load| AttachmentDesc {
        name,
        format,
        samples,
        load,
        store: StoreOp::DontCare,
        transient: true,
        consumer: Consumer::None,
    };
    let output = AttachmentDesc {
        name: "ldr output",
        format: cfg.output_format,
        samples: 1,
        // The tone-map triangle writes every pixel: nothing to clear or load.
        load: LoadOp::DontCare,
        store: StoreOp::Store,
        transient: false,
        consumer: cfg.output_consumer,
    };
    let (attachments, idx) = if cfg.msaa > 1 {
        (
            vec![
                transient("hdr msaa", cfg.hdr_format, cfg.msaa, LoadOp::Clear),
                transient("depth", cfg.depth_format, cfg.msaa, LoadOp::Clear),
                AttachmentDesc {
                    name: "hdr resolved",
                    format: cfg.hdr_format,
                    samples: 1,
                    // Fully overwritten by the resolve.
                    load: LoadOp::DontCare,
                    store: hdr_store,
                    transient: hdr_transient,
                    consumer: hdr_consumer,
                },
                output,
            ],
            ForwardAttachments { hdr_render: 0, hdr_resolved: Some(2), depth: 1, output: 3 },
        )
    } else {
        (
            vec![
                AttachmentDesc {
                    name: "hdr",
                    format: cfg.hdr_format,
                    samples: 1,
                    load: LoadOp::Clear,
                    store: hdr_store,
                    transient: hdr_transient,
                    consumer: hdr_consumer,
                },
                transient("depth", cfg.depth_format, 1, LoadOp::Clear),
                output,
            ],
            ForwardAttachments { hdr_render: 0, hdr_resolved: Some(0), depth: 1, output: 2 },
        )
    };
    let hdr = idx.hdr_resolved.unwrap_or(idx.hdr_render);
    let resolve = if cfg.msaa > 1 { Some(hdr) } else { None };
    let desc = RenderPassDesc {
        views: 1,
        name: if cfg.hdr_readback { "forward (hdr readback)" } else { "forward" },
        attachments,
        subpasses: vec![
            SubpassDesc {
                name: "shade hdr",
                colors: vec![idx.hdr_render],
                resolves: vec![resolve],
                inputs: vec![],
                depth: Some(idx.depth),
            },
            SubpassDesc { name: "tonemap", colors: vec![idx.output], resolves: vec![None], inputs: vec![hdr], depth: None },
        ],
    };
    (desc, idx)
}

/// Shade and tone map in one subpass, straight into the output (through a
/// transient multisampled colour that resolves into it, with MSAA).
fn one_subpass(cfg: &ForwardConfig) -> (RenderPassDesc, ForwardAttachments) {
    let depth = AttachmentDesc {
        name: "depth",
        format: cfg.depth_format,
        samples: cfg.msaa,
        load: LoadOp::Clear,
        store: StoreOp::DontCare,
        transient: true,
        consumer: Consumer::None,
    };
    let output = |load| AttachmentDesc {
        name: "ldr output",
        format: cfg.output_format,
        samples: 1,
        load,
        store: StoreOp::Store,
        transient: false,
        consumer: cfg.output_consumer,
    };
    let (attachments, idx, resolve) = if cfg.msaa > 1 {
        let msaa = AttachmentDesc {
            name: "ldr msaa",
            format: cfg.output_format,
            samples: cfg.msaa,
            load: LoadOp::Clear,
            store: StoreOp::DontCare,
            transient: true,
            consumer: Consumer::None,
        };
        // The resolve overwrites every output pixel: nothing to clear.
        (
            vec![msaa, depth, output(LoadOp::DontCare)],
            ForwardAttachments { hdr_render: 0, hdr_resolved: None, depth: 1, output: 2 },
            Some(2),
        )
    } else {
        (vec![output(LoadOp::Clear), depth], ForwardAttachments { hdr_render: 0, hdr_resolved: None, depth: 1, output: 0 }, None)
    };
    let desc = RenderPassDesc {
        views: 1,
        name: "forward (one subpass)",
        attachments,
        subpasses: vec![SubpassDesc {
            name: "shade ldr",
            colors: vec![idx.hdr_render],
            resolves: vec![resolve],
            inputs: vec![],
            depth: Some(idx.depth),
        }],
    };
    (desc, idx)
}

/// The main pass's step name in the frame graph: its row in `profile`.
pub const MAIN_PASS: &str = "forward";

/// The image the probe cubes are known by in the frame graph: baked at
/// load, so imported into every frame rather than written by one.
pub const PROBE_IMAGE: &str = "probe cube";

/// The main pass as a frame-graph step: it writes its attachments (named as
/// in `desc`) and samples the probe when there is one.
pub fn main_step(desc: RenderPassDesc, probe: bool) -> Step {
    let reads: &[&'static str] = if probe { &[PROBE_IMAGE] } else { &[] };
    Step { name: MAIN_PASS, ..Step::from_desc(desc, reads, 1.0) }
}

/// The frame without dynamic reflections: the main pass alone, which is the
/// frame refllab always drew (no barriers, the same two timestamps).
pub fn static_frame(desc: RenderPassDesc, probe: bool) -> Result<FrameGraph, GraphError> {
    FrameGraph::build(vec![main_step(desc, probe)], &[PROBE_IMAGE])
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cfg(msaa: u32, hdr_readback: bool) -> ForwardConfig {
        ForwardConfig {
            msaa,
            hdr_format: Format::B10G11R11Float,
            depth_format: Format::Depth32Float,
            output_format: Format::Rgba8Srgb,
            output_consumer: Consumer::Readback,
            hdr_readback,
            one_subpass: false,
        }
    }

    #[test]
    fn every_forward_variant_passes_the_tile_audit() {
        for msaa in [1, 4] {
            for hdr in [false, true] {
                let (desc, _) = forward_pass(&cfg(msaa, hdr));
                assert_eq!(desc.audit(), vec![], "msaa {msaa} hdr {hdr}");
            }
            let (desc, _) = forward_pass(&ForwardConfig { one_subpass: true, ..cfg(msaa, false) });
            assert_eq!(desc.audit(), vec![], "one subpass, msaa {msaa}");
        }
    }

    #[test]
    fn only_the_output_is_stored_by_default() {
        for msaa in [1, 4] {
            let (desc, idx) = forward_pass(&cfg(msaa, false));
            for (i, a) in desc.attachments.iter().enumerate() {
                assert_eq!(a.store == StoreOp::Store, i == idx.output, "{}", a.name);
                assert_ne!(a.load, LoadOp::Load);
                assert_eq!(a.transient, i != idx.output, "{}", a.name);
            }
        }
    }

    #[test]
    fn msaa_resolves_inside_the_pass_into_the_tonemap_input() {
        let (desc, idx) = forward_pass(&cfg(4, false));
        assert_eq!(desc.attachments[idx.hdr_render].samples, 4);
        assert_eq!(desc.attachments[idx.depth].samples, 4);
        assert_eq!(desc.subpasses[0].resolves, vec![idx.hdr_resolved]);
        let hdr = idx.hdr_resolved.expect("two subpasses have an HDR image");
        assert_eq!(desc.subpasses[1].inputs, vec![hdr]);
        assert_eq!(desc.attachments[hdr].samples, 1);
    }

    #[test]
    fn one_subpass_has_no_hdr_and_stores_only_the_output() {
        for msaa in [1, 4] {
            let (desc, idx) = forward_pass(&ForwardConfig { one_subpass: true, ..cfg(msaa, false) });
            assert_eq!(desc.subpasses.len(), 1);
            assert_eq!(idx.hdr_resolved, None);
            assert!(desc.attachments.iter().all(|a| a.format != Format::B10G11R11Float), "{desc:?}");
            for (i, a) in desc.attachments.iter().enumerate() {
                assert_eq!(a.store == StoreOp::Store, i == idx.output, "{}", a.name);
            }
            assert_eq!(desc.subpasses[0].resolves, vec![(msaa > 1).then_some(idx.output)]);
        }
    }

    #[test]
    fn one_subpass_applies_only_without_blending_or_hdr_readers() {
        let room = crate::scene::builtin::room();
        let opaque = !room.materials.iter().any(|m| m.alpha_mode == AlphaMode::Blend);
        assert_eq!(ForwardConfig::one_subpass_applies(&room, false, false), opaque);
        assert!(!ForwardConfig::one_subpass_applies(&room, true, false));
        assert!(!ForwardConfig::one_subpass_applies(&room, false, true));
        let blend = crate::passes::draw_list::tests::two_box_scene(glam::Mat4::IDENTITY, AlphaMode::Blend);
        assert!(!ForwardConfig::one_subpass_applies(&blend, false, false));
    }

    #[test]
    fn tonemap_subpass_fits_the_tile_budget() {
        let (desc, _) = forward_pass(&cfg(1, false));
        assert!(desc.color_bits_per_pixel(0) + desc.color_bits_per_pixel(1) <= 128);
    }

    #[test]
    fn audit_catches_a_stored_transient_and_a_load() {
        let (mut desc, idx) = forward_pass(&cfg(1, false));
        desc.attachments[idx.depth].store = StoreOp::Store;
        desc.attachments[idx.hdr_render].load = LoadOp::Load;
        let v = desc.audit();
        assert!(v.iter().any(|v| v.attachment == "depth" && v.rule.contains("nothing consumes")), "{v:?}");
        assert!(v.iter().any(|v| v.attachment == "hdr" && v.rule.contains("LOAD_OP_LOAD")), "{v:?}");
        let (mut desc, idx) = forward_pass(&cfg(1, false));
        desc.attachments[idx.output].store = StoreOp::DontCare;
        assert!(desc.audit().iter().any(|v| v.rule.contains("not stored")));
    }
}
