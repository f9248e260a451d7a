//! The dynamic cube on the GPU: the runtime reflection of dynamic objects
//! in non-planar reflectors (see `passes::dynamic` for the frame's shape).
//!
//! Why these resources and no more: one [`DYNAMIC_CUBE_SIZE`]² RGBA16F cube
//! (sampled by the reflectors along the box-projected direction), with a
//! mip chain where they are rough enough to blur it as the static cube is
//! blurred (`passes::dynamic::needs_chain`), one transient
//! depth face, one framebuffer per face, the dynamic draws' pipelines against
//! the bake's face pass (winding flipped, as the bake's: cube face views are
//! left-handed), and six face uniform buffers written once at load (the
//! capture point and the faces never move). The faces are drawn with the
//! bake's own cameras (`vk::bake::face_camera`), so a dynamic object lands
//! in the runtime cube where a static one at its place lands in the baked
//! cube. None of it exists when no instance samples it: [`DynamicCube::new`]
//! is never called.
//!
//! Its size does not follow the frame, so a resize leaves it alone.
//!
//! Every-frame draws the six faces as six instances of the declared pass in
//! one step (not one multiview pass: the main pass's pipelines have no
//! multiview twin, and one face must be drawable alone for one-face). The
//! frame graph's barriers cover the faces the frame drew (`GraphImage::layers`).

use std::cell::Cell;
use std::collections::HashMap;

use ash::vk;
use gpu_allocator::vulkan::Allocator;

use super::planar::{MipChain, dynamic_pipelines, planar_draws, record_mips, write_sampled};
use crate::passes::bake::{FACE_NAMES, mip_count};
use crate::passes::desc::RenderPassDesc;
use crate::passes::dynamic::{ChainReach, CubeUpdate, DYNAMIC_CUBE_SIZE, needs_chain};
use crate::passes::forward::{Draw, MeshVariant, PipelineKey};
use crate::passes::graph::{FrameGraph, Layout};
use crate::reflect::Probe;
use crate::scene::Scene;
use crate::vk::bake::{CUBE_FORMAT, face_camera};
use crate::vk::context::Context;
use crate::vk::error::{Check, GpuError};
use crate::vk::mesh_pipelines::MeshTarget;
use crate::vk::pass_util;
use crate::vk::renderpass::create_render_pass_in;
use crate::vk::resources::{self, Buffer, Image};

pub(super) struct DynamicCube {
    pub update: CubeUpdate,
    /// The instances whose draws sample the cube.
    pub targets: Vec<usize>,
    pub desc: RenderPassDesc,
    render_pass: vk::RenderPass,
    pub cube: Image,
    pub levels: u32,
    /// The levels its targets can read (`passes::dynamic::levels_read`),
    /// the ones each update's blits make.
    pub read: u32,
    /// Whether a recording has cleared the levels past `read` (see
    /// `planar::record_mips`).
    unread_cleared: Cell<bool>,
    face_views: Vec<vk::ImageView>,
    framebuffers: Vec<vk::Framebuffer>,
    depth: Image,
    pub pipelines: HashMap<PipelineKey, vk::Pipeline>,
    face_ubos: Vec<Buffer>,
    face_sets: Vec<vk::DescriptorSet>,
    pool: vk::DescriptorPool,
    /// The set-3 set when there is no planar pass to share one with.
    pub own_set: Option<vk::DescriptorSet>,
    pub sampler: vk::Sampler,
    /// Whether any frame has drawn the faces yet (one-face draws all six first).
    pub drawn: bool,
}

/// What [`DynamicCube::new`] needs from the renderer.
pub(super) struct CubeSetup<'a> {
    pub update: CubeUpdate,
    pub targets: Vec<usize>,
    /// What its targets read of the chain ([`cube_reach`]), and whether the
    /// cube has a chain at all (`passes::dynamic::needs_chain`: the frame
    /// graphs were built with the same answer).
    pub reach: ChainReach,
    pub mips: bool,
    pub probe: &'a Probe,
    pub final_layouts: &'a [Layout],
    pub frame_layout: vk::DescriptorSetLayout,
    /// The set-3 layout, and the planar pass's set to write into (else one is made).
    pub set: (vk::DescriptorSetLayout, Option<vk::DescriptorSet>),
    pub layout: vk::PipelineLayout,
    pub variant: MeshVariant,
    /// The main pass's keys of the dynamic draws.
    pub keys: &'a [PipelineKey],
}

impl DynamicCube {
    pub fn new(
        ctx: &Context,
        alloc: &mut Allocator,
        scene: &Scene,
        s: CubeSetup<'_>,
        modules: &mut Vec<vk::ShaderModule>,
    ) -> Result<DynamicCube, GpuError> {
        let size = DYNAMIC_CUBE_SIZE;
        let levels = if s.mips { mip_count(size) } else { 1 };
        let read = crate::passes::dynamic::levels_read(levels, s.reach);
        let desc = crate::passes::dynamic::cube_pass();
        let render_pass = create_render_pass_in(ctx, &desc, Some(s.final_layouts))?;
        let usage = vk::ImageUsageFlags::COLOR_ATTACHMENT
            | vk::ImageUsageFlags::SAMPLED
            | vk::ImageUsageFlags::TRANSFER_SRC
            | vk::ImageUsageFlags::TRANSFER_DST;
        let cube = resources::create_cube(ctx, alloc, "dynamic cube", CUBE_FORMAT, size, levels, usage)?;
        let extent = vk::Extent2D { width: size, height: size };
        let depth = super::planar_target::transient_depth(ctx, alloc, "dynamic cube depth", desc.attachments[1].format, extent)?;
        let mut face_views = Vec::new();
        let mut framebuffers = Vec::new();
        for (face, name) in FACE_NAMES.iter().enumerate() {
            let v = resources::create_view(
                ctx,
                cube.raw,
                CUBE_FORMAT,
                vk::ImageViewType::TYPE_2D,
                (0, 1),
                (face as u32, 1),
                &format!("dynamic cube face {name}"),
            )?;
            face_views.push(v);
            framebuffers.push(pass_util::framebuffer(ctx, render_pass, &[v, depth.view], extent, &format!("dynamic cube {name}"))?);
        }
        let sampler = pass_util::cube_sampler(ctx, "dynamic cube sampler")?;
        let (pool, face_sets, own_set) = Self::sets(ctx, s.frame_layout, s.set)?;
        let mut face_ubos = super::frame_uniform_buffers(ctx, alloc, &face_sets, "dynamic cube face")?;
        let origin = scene.shading_origin();
        for (face, ubo) in face_ubos.iter_mut().enumerate() {
            let (vp, eye) = face_camera(s.probe, origin, face);
            let bytes = crate::vk::draw::frame_uniforms(scene, vp, eye, origin, None);
            let dst = ubo.mapped_mut().ok_or_else(|| GpuError::Unsupported("dynamic cube uniforms not host-visible".into()))?;
            dst[..bytes.len()].copy_from_slice(&bytes);
        }
        let set = s.set.1.or(own_set).ok_or_else(|| GpuError::Unsupported("no set for the dynamic cube".into()))?;
        write_sampled(ctx, set, 2, cube.view, sampler);
        let mut c = DynamicCube {
            update: s.update,
            targets: s.targets,
            desc,
            render_pass,
            cube,
            levels,
            read,
            unread_cleared: Cell::new(false),
            face_views,
            framebuffers,
            depth,
            pipelines: HashMap::new(),
            face_ubos,
            face_sets,
            pool,
            own_set,
            sampler,
            drawn: false,
        };
        let target = MeshTarget { name: "dynamic cube mesh", layout: s.layout, render_pass: c.render_pass, samples: 1, variant: s.variant };
        dynamic_pipelines(ctx, s.keys, &target, modules, &mut c.pipelines)?;
        Ok(c)
    }

    /// Six face sets (set 0: that face's camera), and a set-3 set unless the
    /// planar pass's is shared.
    #[allow(clippy::type_complexity)]
    fn sets(
        ctx: &Context,
        frame_layout: vk::DescriptorSetLayout,
        (sample_layout, shared): (vk::DescriptorSetLayout, Option<vk::DescriptorSet>),
    ) -> Result<(vk::DescriptorPool, Vec<vk::DescriptorSet>, Option<vk::DescriptorSet>), GpuError> {
        let own = u32::from(shared.is_none());
        let sizes = [
            vk::DescriptorPoolSize { ty: vk::DescriptorType::UNIFORM_BUFFER, descriptor_count: 6 },
            vk::DescriptorPoolSize { ty: vk::DescriptorType::SAMPLED_IMAGE, descriptor_count: 1 },
            vk::DescriptorPoolSize { ty: vk::DescriptorType::SAMPLER, descriptor_count: 1 },
        ];
        let pi = vk::DescriptorPoolCreateInfo::default().max_sets(6 + own).pool_sizes(&sizes);
        // SAFETY: valid device.
        let pool = unsafe { ctx.device.create_descriptor_pool(&pi, None) }.check("vkCreateDescriptorPool", || "dynamic cube".into())?;
        ctx.set_name(pool, "dynamic cube descriptor pool");
        let mut layouts = vec![frame_layout; 6];
        if shared.is_none() {
            layouts.push(sample_layout);
        }
        let ai = vk::DescriptorSetAllocateInfo::default().descriptor_pool(pool).set_layouts(&layouts);
        // SAFETY: the pool has room for exactly these sets.
        let mut sets = unsafe { ctx.device.allocate_descriptor_sets(&ai) }.check("vkAllocateDescriptorSets", || "dynamic cube".into())?;
        let own_set = if shared.is_none() { sets.pop() } else { None };
        Ok((pool, sets, own_set))
    }

    /// Descriptor sets this pass allocated (for `ResourceCounts`).
    pub fn set_count(&self) -> usize {
        self.face_sets.len() + usize::from(self.own_set.is_some())
    }

    pub fn destroy(self, ctx: &Context, alloc: &mut Allocator) {
        // SAFETY: every submission using these objects has completed (the
        // renderer waits on all fences before dropping).
        unsafe {
            for p in self.pipelines.values() {
                ctx.device.destroy_pipeline(*p, None);
            }
            for (fb, v) in self.framebuffers.iter().zip(&self.face_views) {
                ctx.device.destroy_framebuffer(*fb, None);
                ctx.device.destroy_image_view(*v, None);
            }
            ctx.device.destroy_sampler(self.sampler, None);
            ctx.device.destroy_descriptor_pool(self.pool, None);
            ctx.device.destroy_render_pass(self.render_pass, None);
        }
        resources::destroy_image(ctx, alloc, self.cube);
        resources::destroy_image(ctx, alloc, self.depth);
        for b in self.face_ubos {
            resources::destroy_buffer(ctx, alloc, b);
        }
    }
}

/// `passes::dynamic::choose_cube`, logged with its reason either way (what
/// `refllab render -v` shows).
pub(super) fn choose(scene: &Scene, settings: &crate::render::RenderSettings, has_probe: bool, two_probes: bool) -> Option<Vec<usize>> {
    match crate::passes::dynamic::choose_cube(scene, settings, has_probe, two_probes) {
        Ok(t) => {
            let names: Vec<&str> = t.iter().map(|&i| scene.instances[i].node.as_str()).collect();
            log::info!(
                "dynamic reflections: a dynamic cube ({}, {DYNAMIC_CUBE_SIZE}² RGBA16F, depth transient) at the probe's capture point for {names:?}",
                settings.dynamic_cube.name()
            );
            Some(t)
        }
        Err(why) => {
            log::info!("dynamic reflections: no dynamic cube, so no cube pass and no resources for one ({why})");
            None
        }
    }
}

impl super::ForwardRenderer<'_> {
    /// Decide which faces slot `s`'s frame redraws (none: no cube pass).
    pub(super) fn plan_cube(&mut self, s: usize) {
        let frame = self.frame;
        let on = self.dynamic_on;
        self.cube_faces[s] = match self.cube.as_mut() {
            Some(c) if on => {
                let faces = c.update.faces(frame, !c.drawn);
                c.drawn = true;
                faces
            }
            _ => (0, 0),
        };
    }

    /// The cube pass: the dynamic draws, flipped, into this frame's faces
    /// (cleared to alpha 0: coverage).
    pub(super) fn record_cube(&self, s: usize, draws: &[Draw]) -> Result<(), GpuError> {
        let ctx = self.ctx;
        let cmd = self.slots[s].cmd;
        let c = self.cube.as_ref().ok_or_else(|| GpuError::Unsupported("cube pass recorded without its resources".into()))?;
        let scene = self.scene.as_ref().ok_or_else(|| GpuError::Unsupported("no scene".into()))?;
        let clears = super::record::clear_values(&c.desc, [0.0; 4]);
        let draws = planar_draws(draws, &self.dynamic_instances);
        let (first, count) = self.cube_faces[s];
        let extent = vk::Extent2D { width: DYNAMIC_CUBE_SIZE, height: DYNAMIC_CUBE_SIZE };
        for face in first..first + count {
            let f = face as usize;
            ctx.begin_label(cmd, &format!("dynamic cube {}", FACE_NAMES[f]));
            pass_util::begin_pass(ctx, cmd, c.render_pass, c.framebuffers[f], extent, &clears);
            let target = crate::vk::draw::DrawTarget {
                layout: self.mesh_pl,
                pipelines: &c.pipelines,
                frame_set: c.face_sets[f],
                origin: self.origin,
                probes: self.probe.as_ref().map(|p| p.binding()),
                planar: None,
                area: vk::Rect2D { offset: vk::Offset2D::default(), extent },
            };
            crate::vk::draw::record_draws(ctx, cmd, scene, &draws, &target);
            // SAFETY: cmd is recording inside the pass begun above.
            unsafe { ctx.device.cmd_end_render_pass(cmd) };
            ctx.end_label(cmd);
        }
        Ok(())
    }

    /// The mip chain of the faces this frame drew.
    pub(super) fn record_cube_mips(&self, s: usize) -> Result<(), GpuError> {
        let c = self.cube.as_ref().ok_or_else(|| GpuError::Unsupported("cube mips recorded without the cube pass".into()))?;
        let size = (DYNAMIC_CUBE_SIZE, DYNAMIC_CUBE_SIZE);
        let chain = MipChain { image: c.cube.raw, extent: size, made: c.read, levels: c.levels };
        // The first update draws all six faces (`plan_cube`), so its faces are every face.
        let first = !c.unread_cleared.replace(true);
        record_mips(self.ctx, self.slots[s].cmd, &chain, self.cube_faces[s], first, "dynamic cube mips");
        Ok(())
    }
}

/// What the cube's targets read of its chain: the largest roughness among
/// them, per pixel where any has a metallic-roughness texture; every level
/// with `--dynamic-chains full`. Targets are reflective (`choose_cube`);
/// were one not, it would read all of it.
fn cube_reach(scene: &Scene, targets: &[usize], full_chain: bool) -> ChainReach {
    use crate::reflect::planar::{per_pixel_roughness, reflective};
    if full_chain {
        return ChainReach::FULL;
    }
    ChainReach::of(targets.iter().map(|&i| (reflective(scene, i).unwrap_or(1.0), per_pixel_roughness(scene, i))))
}

/// What [`build_cube`] takes from the renderer's build besides the planar pass's inputs.
pub(super) struct CubeInputs<'a> {
    pub planar: Option<&'a super::planar::PlanarPass>,
    pub planar_setup: &'a super::planar::PlanarInputs<'a>,
    pub probe: Option<&'a crate::vk::probes::ProbeResources>,
    pub set_layout: Option<vk::DescriptorSetLayout>,
}

/// The dynamic cube's resources and its two frames (cube alone, planar and
/// cube), or nothing when no instance samples it.
#[allow(clippy::type_complexity)]
pub(super) fn build_cube(
    ctx: &Context,
    alloc: &mut Allocator,
    scene: &Scene,
    settings: &crate::render::RenderSettings,
    targets: Option<Vec<usize>>,
    i: &CubeInputs<'_>,
    modules: &mut Vec<vk::ShaderModule>,
) -> Result<(Option<DynamicCube>, (Option<FrameGraph>, Option<FrameGraph>)), GpuError> {
    let (Some(targets), Some(probe), Some(layout)) = (targets, i.probe.and_then(|p| p.baked.first()), i.set_layout) else {
        return Ok((None, (None, None)));
    };
    use crate::passes::dynamic::{DynamicPass, cube_pass, cube_scale, dynamic_frame, planar_pass};
    let p = i.planar_setup;
    let faces = if settings.dynamic_cube == crate::passes::dynamic::CubeUpdate::EveryFrame { 6 } else { 1 };
    let reach = cube_reach(scene, &targets, settings.dynamic_full_chains);
    let cube = DynamicPass {
        desc: cube_pass(),
        scale: cube_scale(faces, settings.width, settings.height),
        mips: needs_chain(mip_count(DYNAMIC_CUBE_SIZE), reach),
    };
    let alone = dynamic_frame(None, Some(cube.clone()), p.main.clone(), p.has_probe)?;
    let both = i
        .planar
        .map(|pl| {
            let planar = DynamicPass { desc: planar_pass(p.depth_format), scale: settings.dynamic_scale, mips: pl.mips };
            dynamic_frame(Some(planar), Some(cube.clone()), p.main.clone(), p.has_probe)
        })
        .transpose()?;
    let setup = CubeSetup {
        update: settings.dynamic_cube,
        targets,
        reach,
        mips: cube.mips,
        probe: &probe.probe,
        final_layouts: &alone.final_layouts[0],
        frame_layout: p.frame_layout,
        set: (layout, i.planar.map(|p| p.sample_set)),
        layout: p.layout,
        variant: p.variant,
        keys: p.keys,
    };
    let c = DynamicCube::new(ctx, alloc, scene, setup, modules)?;
    log::info!(
        "dynamic cube frame: {}; {} cube pipeline(s), {} level(s), {} made (what its reflectors' roughness reads)",
        both.as_ref().unwrap_or(&alone),
        c.pipelines.len(),
        c.levels,
        c.read
    );
    Ok((Some(c), (Some(alone), both)))
}

/// What the renderer chose for the dynamic passes before making them: the
/// planar reflector, the instances that sample the cube, and the set layout
/// both passes' images are sampled through.
pub(super) struct DynamicChoice {
    pub reflector: Option<crate::reflect::planar::Reflector>,
    pub cube_targets: Option<Vec<usize>>,
    pub set_layout: Option<vk::DescriptorSetLayout>,
}

/// The planar pass and the dynamic cube (each where chosen), and the frames
/// with them: planar alone, cube alone, planar and cube.
#[allow(clippy::too_many_arguments, clippy::type_complexity)]
pub(super) fn build_dynamic(
    ctx: &Context,
    alloc: &mut Allocator,
    scene: &Scene,
    settings: &crate::render::RenderSettings,
    chosen: DynamicChoice,
    planar_setup: &super::planar::PlanarInputs<'_>,
    probe: Option<&crate::vk::probes::ProbeResources>,
    modules: &mut Vec<vk::ShaderModule>,
) -> Result<(Option<super::planar::PlanarPass>, Option<DynamicCube>, [Option<FrameGraph>; 3]), GpuError> {
    let (planar, planar_graph) = match (chosen.reflector, chosen.set_layout) {
        (Some(r), Some(l)) => {
            let (p, g) = super::planar::setup(ctx, alloc, r, l, settings, planar_setup, modules)?;
            (Some(p), Some(g))
        }
        _ => (None, None),
    };
    let inputs = CubeInputs { planar: planar.as_ref(), planar_setup, probe, set_layout: chosen.set_layout };
    let (cube, (cube_graph, both_graph)) = build_cube(ctx, alloc, scene, settings, chosen.cube_targets, &inputs, modules)?;
    Ok((planar, cube, [planar_graph, cube_graph, both_graph]))
}
