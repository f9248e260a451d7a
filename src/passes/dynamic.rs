//! The dynamic-object reflection passes as data, and the frame they make.
//!
//! Why a separate frame: a scene without dynamic objects (or without a
//! planar reflector, or with `--dynamic off`) keeps the static frame, the
//! main pass alone, with no resources for these passes. With them the frame
//! is three steps: the planar pass draws the dynamic objects seen by the
//! camera mirrored about the reflector into an RGBA16F image whose alpha is
//! coverage; a blit step makes its mip chain (so the main pass can blur it by
//! roughness as the prefiltered cube is blurred), as deep as the reflector's
//! roughness reads and no deeper ([`levels_read`]: on lavapipe each blit is a
//! pass of its own); the main pass samples it. A polished reflector reads
//! level 0 alone, so its image has one level and its frame no blit step at
//! all ([`needs_chain`]): the room's floor at any size the build sees. The planar pass renders, and
//! the reflector samples, only the frame's planar reach: where the dynamic
//! objects' mirror images can show, grown by what the reads can reach
//! (`reflect::planar_reach`); a frame where none can show has no planar pass.
//! The frame graph derives the layouts and barriers between the three.
//!
//! Non-planar reflectors (the room's chrome sphere) take the dynamic objects
//! from a small runtime cube instead ([`cube_pass`]): the bake's face pass,
//! run at the probe's capture point over the dynamic objects alone into a
//! [`DYNAMIC_CUBE_SIZE`]² RGBA16F cube whose alpha is coverage, then its mip
//! chain. The reflector looks it up along the static cube's box-projected
//! direction (the same WGSL function) and lerps it over the static reflection
//! by alpha. Why 64²: the cube is sampled along a box-projected direction
//! that treats the dynamic object as lying on the box's walls, so it is a
//! soft, approximate reflection by nature; 64² (24 K texels for six faces)
//! costs about a 1/40 of a 720p frame's pixels and still resolves a
//! torus-sized object across the room. [`CubeUpdate`] chooses how many
//! faces a frame redraws.
//!
//! Every combination the frame may need (planar pass or not, cube pass or
//! not) is one [`dynamic_frame`]: the graph derives its barriers.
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

/// The frame with the planar pass: planar, its mip chain where it has one,
/// then the main pass (`main`) sampling it.
pub fn planar_frame(planar: DynamicPass, main: RenderPassDesc, probe: bool) -> Result<FrameGraph, GraphError> {
    dynamic_frame(Some(planar), None, main, probe)
}

/// A dynamic pass as a frame takes it: its description, its bandwidth
/// scale (`--dynamic-scale` for the planar pass, [`cube_scale`] for the
/// cube), and whether its image has a mip chain to make ([`needs_chain`]).
#[derive(Clone, Debug)]
pub struct DynamicPass {
    pub desc: RenderPassDesc,
    pub scale: f32,
    pub mips: bool,
}

/// The dynamic cube pass's step name (and its row in `profile`).
pub const CUBE_PASS: &str = "dynamic cube";
/// The blit step that makes the dynamic cube's mip chain.
pub const CUBE_MIPS: &str = "dynamic cube mips";
/// The dynamic cube's colour, as the frame graph names it.
pub const CUBE_IMAGE: &str = "dynamic cube color";
pub const CUBE_DEPTH: &str = "dynamic cube depth";
/// The dynamic cube's face size (see the module docs for why).
pub const DYNAMIC_CUBE_SIZE: u32 = 64;

/// How the dynamic cube is kept up to date (`--dynamic-cube`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum CubeUpdate {
    /// All six faces every frame.
    EveryFrame,
    /// Face `frame % 6` each frame (time-sliced, as engines ship it): a
    /// sixth of the cost, the cube's faces up to five frames old. The first
    /// frame draws all six, since the cube has no content yet.
    #[default]
    OneFace,
    /// No dynamic cube.
    Off,
}

impl CubeUpdate {
    /// The faces frame `frame` redraws, as (first layer, count); `fresh`: the
    /// cube has never been drawn.
    pub fn faces(self, frame: u64, fresh: bool) -> (u32, u32) {
        match self {
            CubeUpdate::OneFace if !fresh => ((frame % 6) as u32, 1),
            CubeUpdate::Off => (0, 0),
            _ => (0, 6),
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            CubeUpdate::EveryFrame => "every-frame",
            CubeUpdate::OneFace => "one-face",
            CubeUpdate::Off => "off",
        }
    }
}

/// The dynamic cube's face pass: the bake's (`passes::bake::bake_pass`, one
/// view), its attachments named for the frame graph.
pub fn cube_pass() -> RenderPassDesc {
    let mut d = super::bake::bake_pass(1);
    d.name = CUBE_PASS;
    d.attachments[0].name = CUBE_IMAGE;
    d.attachments[1].name = CUBE_DEPTH;
    d.subpasses[0].name = "dynamic objects";
    d
}

/// The bandwidth model's scale of the cube step: `faces` faces of
/// [`DYNAMIC_CUBE_SIZE`]² against a `width`×`height` frame, as a linear factor.
pub fn cube_scale(faces: u32, width: u32, height: u32) -> f32 {
    let texels = faces as f32 * (DYNAMIC_CUBE_SIZE * DYNAMIC_CUBE_SIZE) as f32;
    (texels / (width.max(1) * height.max(1)) as f32).sqrt()
}

/// A frame with the dynamic passes that apply: the planar pass and the cube
/// pass, each followed by its mip chain where its image has one, then the
/// main pass (`main`) sampling what they made. Without a chain the graph
/// hands the pass's image straight to the main pass.
pub fn dynamic_frame(
    planar: Option<DynamicPass>,
    cube: Option<DynamicPass>,
    main: RenderPassDesc,
    probe: bool,
) -> Result<FrameGraph, GraphError> {
    let mut main = main_step(main, probe);
    let mut steps = Vec::new();
    for (pass, mips, image, made) in [(PLANAR_PASS, PLANAR_MIPS, PLANAR_IMAGE, planar), (CUBE_PASS, CUBE_MIPS, CUBE_IMAGE, cube)] {
        let Some(DynamicPass { desc, scale, mips: chain }) = made else { continue };
        debug_assert_eq!(desc.name, pass);
        main.reads.push(image);
        steps.push(Step::from_desc(desc, &[], scale));
        if chain {
            steps.push(Step { name: mips, kind: StepKind::MipChain { image }, reads: vec![], writes: vec![], scale });
        }
    }
    steps.push(main);
    FrameGraph::build(steps, &[PROBE_IMAGE])
}

/// The instances that sample the dynamic cube, or why there are none (what
/// `-v` logs and the profile's features report): static, reflective enough
/// for a dynamic reflection (`reflect::planar::reflective`), not flat (a flat
/// one is a planar reflector's business), in a one-probe scene (the cube
/// sits at that probe's capture point).
pub fn choose_cube(scene: &Scene, settings: &RenderSettings, has_probe: bool, two_probes: bool) -> Result<Vec<usize>, &'static str> {
    if settings.dynamic_cube == CubeUpdate::Off {
        return Err("--dynamic-cube off");
    }
    if !settings.dynamic {
        return Err("--dynamic off");
    }
    if !scene.has_dynamic() {
        return Err("the scene has no dynamic object");
    }
    if settings.reflections != ReflectionMode::Local || !has_probe || settings.debug_directions {
        return Err("reflections are not local (the cube combines with the box-projected probe)");
    }
    if two_probes {
        return Err("the scene has several probes (the dynamic cube serves one)");
    }
    let targets: Vec<usize> = (0..scene.instances.len())
        .filter(|&i| {
            !scene.instances[i].is_dynamic()
                && crate::reflect::planar::reflective(scene, i).is_some()
                && crate::reflect::planar::plane_of(scene, i).is_none()
        })
        .collect();
    if targets.is_empty() {
        return Err("the scene has no non-planar reflector");
    }
    Ok(targets)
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

/// Whether a dynamic image (the planar image, the dynamic cube) needs levels
/// past 0: not where its readers fetch level 0 alone ([`levels_read`] of 1).
/// Such an image is made with one level and its frame has no mip step, so
/// the shader's roughness-to-LOD mapping (over `textureNumLevels`) reads
/// level 0 at any later size too; the decision is the build's, at its size,
/// and a resize keeps it (a reflector under half a level stays sharp).
/// Asked of two levels at least, so that a one-texel image at build (a
/// collapsed window) does not take the chain from a rough reflector.
pub fn needs_chain(levels: u32, reach: ChainReach) -> bool {
    levels_read(levels.max(2), reach) > 1
}

/// Mip levels of a `width`×`height` image down to 1×1.
pub fn mip_levels(width: u32, height: u32) -> u32 {
    32 - width.max(height).max(1).leading_zeros()
}

/// The dynamic images' mip chains as (levels made each frame, levels): the
/// planar image's and the dynamic cube's, None where there is no such pass.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct DynamicChains {
    pub planar: Option<(u32, u32)>,
    pub cube: Option<(u32, u32)>,
}

/// The shader's floor on roughness (mesh.wgsl: `clamp(roughness, 0.03, 1.0)`).
const SHADER_MIN_ROUGHNESS: f32 = 0.03;

/// What a dynamic chain's readers ask of it: the largest roughness factor
/// among them (a metallic-roughness texture only scales it down), and
/// whether any has such a texture, so reads the fractional LOD per pixel
/// instead of snapping a polished one to level 0 (mesh.wgsl's `dynamic_lod`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ChainReach {
    pub roughness: f32,
    pub per_pixel: bool,
}

impl ChainReach {
    /// Every level (`--dynamic-chains full`).
    pub const FULL: ChainReach = ChainReach { roughness: 1.0, per_pixel: true };

    /// The reach of draws with these (roughness factor, per-pixel) pairs;
    /// none reach only level 0.
    pub fn of(readers: impl IntoIterator<Item = (f32, bool)>) -> ChainReach {
        readers.into_iter().fold(ChainReach { roughness: 0.0, per_pixel: false }, |a, (r, p)| ChainReach {
            roughness: a.roughness.max(r),
            per_pixel: a.per_pixel || p,
        })
    }
}

impl std::fmt::Display for ChainReach {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let how = if self.per_pixel { ", per pixel" } else { "" };
        write!(f, "roughness {:.2}{how}", self.roughness)
    }
}

/// How many levels of a `levels`-level dynamic chain (the planar image, the
/// dynamic cube) its readers can reach, so that the blit step makes those
/// and no more. mesh.wgsl maps roughness to LOD over the whole chain's count
/// (`textureNumLevels`), so the mapping is the full chain's and only the
/// work is cut: a trilinear fetch at LOD `l` reads levels ⌊l⌋ and ⌊l⌋ + 1,
/// and a draw with a factor roughness under half a level reads level 0
/// alone (`polished_lod`). The 1/64 margin covers the GPU's rounding of the
/// product; the levels past the count are never written, and the draws never
/// reach them. At 720p the room's floor (roughness 0.04, LOD 0.36) reads
/// level 0 of the planar image's ten, so there is no planar blit, and the
/// dynamic cube's targets (at most 0.45, LOD 2.7) four of its seven.
pub fn levels_read(levels: u32, reach: ChainReach) -> u32 {
    use crate::reflect::box_projection::{polished_lod, roughness_to_lod};
    let lod = roughness_to_lod(reach.roughness.clamp(SHADER_MIN_ROUGHNESS, 1.0), levels) + 1.0 / 64.0;
    if !lod.is_finite() {
        return levels.max(1);
    }
    let top = if !reach.per_pixel && polished_lod(lod) == 0.0 { 0.0 } else { lod.floor() + 1.0 };
    (top as u32 + 1).clamp(1, levels.max(1))
}

#[cfg(test)]
mod tests {
    #[test]
    fn a_chain_is_cut_after_the_last_level_its_readers_fetch() {
        use super::{ChainReach, levels_read};
        use crate::reflect::box_projection::{polished_lod, roughness_to_lod};
        let factor = |roughness| ChainReach { roughness, per_pixel: false };
        let per_pixel = |roughness| ChainReach { roughness, per_pixel: true };
        // The room: the floor (0.04, LOD 0.36 of 10 levels) reads level 0
        // alone; with a texture's per-pixel roughness, levels 0 and 1. The
        // dynamic cube's targets (0.45 of 7 levels: LOD 2.7) read levels 2 and 3.
        assert_eq!(levels_read(10, factor(0.04)), 1);
        assert_eq!(levels_read(10, per_pixel(0.04)), 2);
        assert_eq!(levels_read(7, factor(0.45)), 4);
        assert_eq!(levels_read(7, per_pixel(0.45)), 4);
        // Half a level and more is trilinear: 0.06 of 10 levels is LOD 0.54.
        assert_eq!(levels_read(10, factor(0.06)), 2);
        // Below the shader's floor, 0.03 is what the shader uses.
        assert_eq!(levels_read(10, factor(0.0)), 1);
        assert_eq!(levels_read(10, per_pixel(0.0)), 2);
        // Rough enough for every level, or a one-level chain: all of it.
        assert_eq!(levels_read(10, ChainReach::FULL), 10);
        assert_eq!(levels_read(10, factor(1.0)), 10);
        assert_eq!(levels_read(10, per_pixel(7.0)), 10);
        assert_eq!(levels_read(1, factor(0.5)), 1);
        assert_eq!(levels_read(10, factor(f32::NAN)), 10);
        // The reach of several readers: the largest roughness, per pixel if any is.
        assert_eq!(ChainReach::of([(0.2, false), (0.45, false), (0.1, true)]), ChainReach { roughness: 0.45, per_pixel: true });
        // For every roughness, the levels the shader reads at its LOD (and
        // one rounding of it either way) lie in the levels kept.
        let top = |l: f32| if l.fract() > 0.0 { l.floor() as u32 + 1 } else { l as u32 };
        for levels in 1..=12u32 {
            for i in 0..=1000 {
                let r = i as f32 / 1000.0;
                let lod = roughness_to_lod(r.max(super::SHADER_MIN_ROUGHNESS), levels);
                for l in [lod, lod.next_up(), lod.next_down()] {
                    let (kept, read) = (levels_read(levels, factor(r)), top(polished_lod(l)));
                    assert!(read.min(levels - 1) < kept, "{levels} levels, roughness {r}: LOD {l} reads level {read}, kept {kept}");
                    let (kept, read) = (levels_read(levels, per_pixel(r)), top(l));
                    assert!(
                        read.min(levels - 1) < kept,
                        "{levels} levels, roughness {r} per pixel: LOD {l} reads level {read}, kept {kept}"
                    );
                }
            }
        }
    }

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
        let g = planar_frame(pass(planar_pass(Format::Depth32Float), 0.5, true), main(), true).unwrap();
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
    fn the_cube_pass_passes_the_tile_audit_and_the_full_frame_orders_both_passes() {
        let c = cube_pass();
        assert_eq!(c.audit(), vec![]);
        let (col, dep) = (&c.attachments[0], &c.attachments[1]);
        assert_eq!((col.load, col.store, col.consumer), (LoadOp::Clear, StoreOp::Store, Consumer::Sampled));
        assert_eq!((dep.load, dep.store, dep.transient), (LoadOp::Clear, StoreOp::DontCare, true));
        let mut loaded = c.clone();
        loaded.attachments[1].load = LoadOp::Load;
        assert!(!loaded.audit().is_empty());
        let g = dynamic_frame(Some(pass(planar_pass(Format::Depth32Float), 0.5, true)), Some(pass(c.clone(), 0.1, true)), main(), true)
            .unwrap();
        assert_eq!(g.names(), vec![PLANAR_PASS, PLANAR_MIPS, CUBE_PASS, CUBE_MIPS, "forward"]);
        assert_eq!(g.final_layouts[2], vec![Layout::TransferSrc, Layout::DepthAttachment]);
        let into_main: Vec<&str> = g.before[4].iter().map(|b| b.image).collect();
        assert_eq!(into_main, vec![PROBE_IMAGE, PLANAR_IMAGE, CUBE_IMAGE].into_iter().filter(|i| *i != PROBE_IMAGE).collect::<Vec<_>>());
        let cube_only = dynamic_frame(None, Some(pass(c.clone(), 0.1, true)), main(), true).unwrap();
        assert_eq!(cube_only.names(), vec![CUBE_PASS, CUBE_MIPS, "forward"]);
        // Without its chain, the cube too goes straight to the main pass.
        let one_level = dynamic_frame(None, Some(pass(c, 0.1, false)), main(), true).unwrap();
        assert_eq!(one_level.names(), vec![CUBE_PASS, "forward"]);
        assert_eq!(one_level.final_layouts[0], vec![Layout::ShaderRead, Layout::DepthAttachment]);
    }

    fn pass(desc: RenderPassDesc, scale: f32, mips: bool) -> DynamicPass {
        DynamicPass { desc, scale, mips }
    }

    #[test]
    fn a_polished_reflector_s_image_has_one_level_and_its_frame_no_blit_step() {
        let factor = |roughness| ChainReach { roughness, per_pixel: false };
        // The room's floor (0.04) at 640×360 and up to 4K: level 0 alone.
        for levels in [10, 11, 12] {
            assert!(!needs_chain(levels, factor(0.04)), "{levels}");
        }
        // Half a level or more, a per-pixel roughness, or every level: a chain.
        assert!(needs_chain(10, factor(0.06)));
        assert!(needs_chain(10, ChainReach { roughness: 0.04, per_pixel: true }));
        assert!(needs_chain(10, ChainReach::FULL));
        // A one-texel image at build keeps a rough reflector's chain.
        assert!(needs_chain(1, factor(0.5)));
        assert!(!needs_chain(1, factor(0.04)));
        // The frame: no blit step, and the planar pass leaves its image
        // ready for the main pass's fetch, with the barrier between them.
        let g = planar_frame(pass(planar_pass(Format::Depth32Float), 0.5, false), main(), true).unwrap();
        assert_eq!(g.names(), vec![PLANAR_PASS, "forward"]);
        assert_eq!(g.final_layouts[0], vec![Layout::ShaderRead, Layout::DepthAttachment]);
        let into_main = g.before[1].iter().find(|b| b.image == PLANAR_IMAGE).expect("the planar handover");
        assert_eq!((into_main.from, into_main.to, into_main.new_layout), (Use::ColorWrite, Use::Sampled, Layout::ShaderRead));
    }

    #[test]
    fn one_face_walks_the_faces_after_a_full_first_frame() {
        assert_eq!(CubeUpdate::OneFace.faces(7, true), (0, 6));
        let faces: Vec<u32> = (0..12).map(|f| CubeUpdate::OneFace.faces(f, false).0).collect();
        assert_eq!(faces, vec![0, 1, 2, 3, 4, 5, 0, 1, 2, 3, 4, 5]);
        assert_eq!(CubeUpdate::EveryFrame.faces(3, false), (0, 6));
        assert_eq!(CubeUpdate::Off.faces(3, true), (0, 0));
    }

    #[test]
    fn the_chrome_sphere_takes_the_cube_and_the_floor_does_not() {
        let room = crate::scene::builtin::room();
        let on = RenderSettings::default();
        let targets = choose_cube(&room, &on, true, false).expect("the room's sphere");
        let names: Vec<&str> = targets.iter().map(|&i| room.instances[i].node.as_str()).collect();
        assert!(names.contains(&"builtin:chrome_sphere"), "{names:?}");
        assert!(!names.contains(&"builtin:floor") && !names.contains(&"builtin:torus_dynamic"), "{names:?}");
        let off = RenderSettings { dynamic_cube: CubeUpdate::Off, ..on.clone() };
        assert_eq!(choose_cube(&room, &off, true, false), Err("--dynamic-cube off"));
        assert!(choose_cube(&room, &on, true, true).is_err());
        let mut still = room.clone();
        still.instances.iter_mut().for_each(|i| i.motion = None);
        if !still.has_dynamic() {
            assert_eq!(choose_cube(&still, &on, true, false), Err("the scene has no dynamic object"));
        }
    }

    #[test]
    fn mip_levels_reach_one_texel() {
        assert_eq!(mip_levels(640, 360), 10);
        assert_eq!(mip_levels(1, 1), 1);
        assert_eq!(mip_levels(2, 1), 2);
    }
}
