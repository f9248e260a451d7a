//! The planar reflection pass of dynamic objects, on the GPU: what it holds
//! and how a frame records it (see `passes::dynamic` for the frame's shape
//! and `reflect::planar` for the mirrored camera).
//!
//! Why these resources and no more: one RGBA16F colour image (sampled by
//! the reflector in screen space), with a mip chain only where the reflector
//! is rough enough to blur it as the cube is blurred, one transient depth, the pipelines of the dynamic draws only
//! (against this pass, winding flipped), a uniform buffer per frame in flight
//! for the mirrored camera, and one descriptor set (set 3) that the
//! reflector's draws bind. None of it exists when the scene has no dynamic
//! object or no planar reflector: [`PlanarPass::new`] is never called.
//!
//! A resize remakes the frame-sized half (`planar_target`) at the new size,
//! through the deletion queue: the main pass samples the image by normalised
//! screen position (the framebuffer size in `Frame.light_count.yz`), at
//! `--dynamic-scale` of the new frame's resolution.

use std::collections::HashMap;

use ash::vk;
use gpu_allocator::vulkan::Allocator;

use super::planar_target::{PlanarTarget, scaled_extent};
use crate::passes::desc::RenderPassDesc;
use crate::passes::dynamic::ChainReach;
use crate::passes::forward::{Draw, PipelineKey};
use crate::passes::graph::Layout;
use crate::reflect::planar::Reflector;
use crate::reflect::planar_reach::PlanarReach;
use crate::vk::context::Context;
use crate::vk::error::{Check, GpuError};
use crate::vk::frame::FRAMES_IN_FLIGHT;
use crate::vk::mesh_pipelines::{self, MeshTarget};
use crate::vk::pass_util;
use crate::vk::pipeline;
use crate::vk::renderpass::create_render_pass_in;
use crate::vk::resources::{self, Buffer};

pub(super) struct PlanarPass {
    pub reflector: Reflector,
    /// [`PlanarSetup::chain`] and [`PlanarSetup::mips`], kept for a
    /// resize's new target.
    pub chain: ChainReach,
    pub mips: bool,
    pub desc: RenderPassDesc,
    pub render_pass: vk::RenderPass,
    /// The frame-sized images and framebuffer (remade by a resize).
    pub target: PlanarTarget,
    /// `--dynamic-scale`: the target's size as a fraction of the frame's.
    pub scale: f32,
    pub pipelines: HashMap<PipelineKey, vk::Pipeline>,
    pub ubos: Vec<Buffer>,
    pub frame_sets: Vec<vk::DescriptorSet>,
    pub(super) pool: vk::DescriptorPool,
    /// Set 3 of the mesh layout (`dynamic_set_layout`, owned by the
    /// renderer): the planar image for the reflector's draws.
    pub sample_set: vk::DescriptorSet,
    pub(super) sample_layout: vk::DescriptorSetLayout,
    pub(super) sampler: vk::Sampler,
}

/// What [`PlanarPass::new`] needs from the renderer.
pub(super) struct PlanarSetup<'a> {
    pub reflector: Reflector,
    /// What the planar chain is made for: the reflector's reach, or every
    /// level with `--dynamic-chains full`.
    pub chain: ChainReach,
    /// Whether the image has a mip chain (`passes::dynamic::needs_chain`).
    pub mips: bool,
    pub desc: RenderPassDesc,
    pub final_layouts: &'a [Layout],
    pub frame_extent: vk::Extent2D,
    pub scale: f32,
    pub frame_layout: vk::DescriptorSetLayout,
    pub sample_layout: vk::DescriptorSetLayout,
}

/// The set-3 layout the reflectors' draws bind: the planar image and its
/// sampler (bindings 0, 1) where there is a planar pass, the dynamic cube and
/// its sampler (2, 3) where there is a cube; one set serves both, so a
/// module with either feature binds the same set. None where neither pass exists.
pub(super) fn dynamic_set_layout(ctx: &Context, planar: bool, cube: bool) -> Result<Option<vk::DescriptorSetLayout>, GpuError> {
    if !planar && !cube {
        return Ok(None);
    }
    let f = vk::ShaderStageFlags::FRAGMENT;
    let mut b = Vec::new();
    for (on, first) in [(planar, 0), (cube, 2)] {
        if on {
            b.push(pipeline::binding(first, vk::DescriptorType::SAMPLED_IMAGE, f));
            b.push(pipeline::binding(first + 1, vk::DescriptorType::SAMPLER, f));
        }
    }
    pipeline::set_layout(ctx, "dynamic reflection set layout", &b).map(Some)
}

/// Point bindings `first` and `first + 1` of `set` at `view` (in
/// SHADER_READ_ONLY) and `sampler`.
pub(super) fn write_sampled(ctx: &Context, set: vk::DescriptorSet, first: u32, view: vk::ImageView, sampler: vk::Sampler) {
    let image_info = [vk::DescriptorImageInfo {
        sampler: vk::Sampler::null(),
        image_view: view,
        image_layout: vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
    }];
    let sampler_info = [vk::DescriptorImageInfo { sampler, image_view: vk::ImageView::null(), image_layout: vk::ImageLayout::UNDEFINED }];
    let writes = [
        vk::WriteDescriptorSet::default()
            .dst_set(set)
            .dst_binding(first)
            .descriptor_type(vk::DescriptorType::SAMPLED_IMAGE)
            .image_info(&image_info),
        vk::WriteDescriptorSet::default()
            .dst_set(set)
            .dst_binding(first + 1)
            .descriptor_type(vk::DescriptorType::SAMPLER)
            .image_info(&sampler_info),
    ];
    // SAFETY: the set is not yet used by any command buffer.
    unsafe { ctx.device.update_descriptor_sets(&writes, &[]) };
}

impl PlanarPass {
    pub fn new(ctx: &Context, alloc: &mut Allocator, setup: PlanarSetup<'_>) -> Result<PlanarPass, GpuError> {
        let render_pass = create_render_pass_in(ctx, &setup.desc, Some(setup.final_layouts))?;
        let extent = scaled_extent(setup.frame_extent, setup.scale);
        let target = PlanarTarget::new(ctx, alloc, render_pass, setup.desc.attachments[1].format, extent, (setup.chain, setup.mips))?;
        let sampler = pass_util::cube_sampler(ctx, "planar sampler")?;
        let (pool, frame_sets, sample_set) = Self::sets(ctx, setup.frame_layout, setup.sample_layout)?;
        let ubos = super::frame_uniform_buffers(ctx, alloc, &frame_sets, "planar frame")?;
        write_sampled(ctx, sample_set, 0, target.color.view, sampler);
        Ok(PlanarPass {
            reflector: setup.reflector,
            chain: setup.chain,
            mips: setup.mips,
            desc: setup.desc,
            render_pass,
            target,
            scale: setup.scale,
            pipelines: HashMap::new(),
            ubos,
            frame_sets,
            pool,
            sample_set,
            sample_layout: setup.sample_layout,
            sampler,
        })
    }

    #[allow(clippy::type_complexity)]
    fn sets(
        ctx: &Context,
        frame_layout: vk::DescriptorSetLayout,
        sample_layout: vk::DescriptorSetLayout,
    ) -> Result<(vk::DescriptorPool, Vec<vk::DescriptorSet>, vk::DescriptorSet), GpuError> {
        let n = FRAMES_IN_FLIGHT as u32;
        // Two set-3 sets (one retired by a resize while its frames finish),
        // each with the planar image and sampler, and the cube's where it shares the set.
        let sizes = [
            vk::DescriptorPoolSize { ty: vk::DescriptorType::UNIFORM_BUFFER, descriptor_count: n },
            vk::DescriptorPoolSize { ty: vk::DescriptorType::SAMPLED_IMAGE, descriptor_count: 4 },
            vk::DescriptorPoolSize { ty: vk::DescriptorType::SAMPLER, descriptor_count: 4 },
        ];
        let pi = vk::DescriptorPoolCreateInfo::default()
            .flags(vk::DescriptorPoolCreateFlags::FREE_DESCRIPTOR_SET)
            .max_sets(n + 2)
            .pool_sizes(&sizes);
        // SAFETY: valid device.
        let pool = unsafe { ctx.device.create_descriptor_pool(&pi, None) }.check("vkCreateDescriptorPool", || "planar".into())?;
        ctx.set_name(pool, "planar descriptor pool");
        let mut layouts = vec![frame_layout; FRAMES_IN_FLIGHT];
        layouts.push(sample_layout);
        let ai = vk::DescriptorSetAllocateInfo::default().descriptor_pool(pool).set_layouts(&layouts);
        // SAFETY: the pool has room for exactly these sets.
        let mut sets = unsafe { ctx.device.allocate_descriptor_sets(&ai) }.check("vkAllocateDescriptorSets", || "planar".into())?;
        let sample = sets.pop().ok_or_else(|| GpuError::Unsupported("descriptor allocation returned too few sets".into()))?;
        Ok((pool, sets, sample))
    }

    /// Pipelines for `keys` (the dynamic draws' main-pass keys): the same
    /// shading without the tone map, winding flipped for the mirror.
    pub fn make_pipelines(
        &mut self,
        ctx: &Context,
        keys: &[PipelineKey],
        layout: vk::PipelineLayout,
        variant: crate::passes::forward::MeshVariant,
        modules: &mut Vec<vk::ShaderModule>,
    ) -> Result<(), GpuError> {
        let target = MeshTarget { name: "planar mesh", layout, render_pass: self.render_pass, samples: 1, variant };
        dynamic_pipelines(ctx, keys, &target, modules, &mut self.pipelines)
    }

    /// Write slot `s`'s uniforms (the mirrored camera's frame).
    pub fn write_uniforms(&mut self, s: usize, bytes: &[u8]) -> Result<(), GpuError> {
        let dst = self.ubos[s].mapped_mut().ok_or_else(|| GpuError::Unsupported("planar uniforms not host-visible".into()))?;
        dst[..bytes.len()].copy_from_slice(bytes);
        Ok(())
    }

    pub fn destroy(self, ctx: &Context, alloc: &mut Allocator) {
        // SAFETY: every submission using these objects has completed (the
        // renderer waits on all fences before dropping).
        unsafe {
            for p in self.pipelines.values() {
                ctx.device.destroy_pipeline(*p, None);
            }
            ctx.device.destroy_sampler(self.sampler, None);
            ctx.device.destroy_descriptor_pool(self.pool, None);
            ctx.device.destroy_render_pass(self.render_pass, None);
        }
        self.target.destroy(ctx, alloc);
        for b in self.ubos {
            resources::destroy_buffer(ctx, alloc, b);
        }
    }
}

/// A key with its winding flipped: the mirror (and a cube face's
/// left-handed view) reverses every triangle.
pub(super) fn mirrored(k: PipelineKey) -> PipelineKey {
    PipelineKey { mirrored: !k.mirrored, planar: false, dyn_cube: false, ..k }
}

/// The pipelines of a dynamic pass (`t`, planar or cube) for `keys`, the
/// dynamic draws' main-pass keys: the same shading without the tone map
/// (both write HDR for a later pass), winding flipped.
pub(super) fn dynamic_pipelines(
    ctx: &Context,
    keys: &[PipelineKey],
    t: &MeshTarget<'_>,
    modules: &mut Vec<vk::ShaderModule>,
    out: &mut HashMap<PipelineKey, vk::Pipeline>,
) -> Result<(), GpuError> {
    let target = MeshTarget { variant: crate::passes::forward::MeshVariant { tonemapped: false, encodes_srgb: false, ..t.variant }, ..*t };
    mesh_pipelines::create(ctx, keys.iter().map(|k| mirrored(*k)), &target, modules, out)
}

/// The dynamic passes' draws (planar and cube): the dynamic ones of the main pass, flipped.
pub(super) fn planar_draws(draws: &[Draw], dynamic: &[bool]) -> Vec<Draw> {
    draws.iter().filter(|d| dynamic.get(d.instance).copied().unwrap_or(false)).map(|d| Draw { key: mirrored(d.key), ..*d }).collect()
}

/// The world bounds of the dynamic instances at time `t`, relative to `origin`.
fn dynamic_bounds(scene: &crate::scene::Scene, dynamic: &[bool], t: f32, origin: glam::Vec3) -> Vec<crate::scene::Aabb> {
    scene
        .instances
        .iter()
        .zip(dynamic)
        .filter(|(_, d)| **d)
        .map(|(inst, _)| {
            let b = scene.meshes[inst.mesh].bounds.transformed(inst.world_at(t));
            crate::scene::Aabb { min: b.min - origin, max: b.max - origin }
        })
        .filter(|b| !b.is_empty())
        .collect()
}

/// `passes::dynamic::choose_reflector`, logged with its reason either way
/// (what `refllab render -v` shows).
pub(super) fn choose(scene: &crate::scene::Scene, settings: &crate::render::RenderSettings, has_probe: bool) -> Option<Reflector> {
    match crate::passes::dynamic::choose_reflector(scene, settings, has_probe) {
        Ok(r) => {
            log::info!(
                "dynamic reflections: a planar pass for {:?} (flat, roughness {:.2}) at {}× the frame: planar colour (RGBA16F) and depth (transient)",
                scene.instances[r.instance].node,
                r.roughness,
                settings.dynamic_scale
            );
            Some(r)
        }
        Err(why) => {
            log::info!("dynamic reflections: none, so no dynamic pass and no resources for one ({why})");
            None
        }
    }
}

/// What [`setup`] takes from the renderer's build.
pub(super) struct PlanarInputs<'a> {
    pub depth_format: crate::passes::desc::Format,
    pub main: &'a RenderPassDesc,
    pub has_probe: bool,
    pub frame_extent: vk::Extent2D,
    pub frame_layout: vk::DescriptorSetLayout,
    pub layout: vk::PipelineLayout,
    pub variant: crate::passes::forward::MeshVariant,
    /// The main pass's keys of the dynamic draws.
    pub keys: &'a [PipelineKey],
}

/// The planar pass's resources and the frame graph that records it.
pub(super) fn setup(
    ctx: &Context,
    alloc: &mut Allocator,
    reflector: Reflector,
    sample_layout: vk::DescriptorSetLayout,
    settings: &crate::render::RenderSettings,
    i: &PlanarInputs<'_>,
    modules: &mut Vec<vk::ShaderModule>,
) -> Result<(PlanarPass, crate::passes::graph::FrameGraph), GpuError> {
    use crate::passes::dynamic::{DynamicPass, mip_levels, needs_chain, planar_frame, planar_pass};
    let desc = planar_pass(i.depth_format);
    let chain = if settings.dynamic_full_chains {
        ChainReach::FULL
    } else {
        ChainReach::of([(reflector.roughness, reflector.per_pixel_roughness)])
    };
    let extent = scaled_extent(i.frame_extent, settings.dynamic_scale);
    let mips = needs_chain(mip_levels(extent.width, extent.height), chain);
    let graph = planar_frame(DynamicPass { desc: desc.clone(), scale: settings.dynamic_scale, mips }, i.main.clone(), i.has_probe)?;
    let setup = PlanarSetup {
        chain,
        mips,
        reflector,
        desc,
        final_layouts: &graph.final_layouts[0],
        frame_extent: i.frame_extent,
        scale: settings.dynamic_scale,
        frame_layout: i.frame_layout,
        sample_layout,
    };
    let mut p = PlanarPass::new(ctx, alloc, setup)?;
    p.make_pipelines(ctx, i.keys, i.layout, i.variant, modules)?;
    log::info!(
        "dynamic frame: {graph}; {} planar pipeline(s), {}×{} with {} level(s), {} made (what {} reads)",
        p.pipelines.len(),
        p.target.extent.width,
        p.target.extent.height,
        p.target.levels,
        p.target.read,
        p.chain
    );
    Ok((p, graph))
}

impl super::ForwardRenderer<'_> {
    /// Turn the dynamic passes (planar and cube) on or off from the next frame
    /// (the window's T key), keeping their resources; false when the scene has
    /// neither to turn.
    pub fn set_dynamic(&mut self, on: bool) -> bool {
        self.dynamic_on = on;
        self.planar.is_some() || self.cube.is_some()
    }

    /// Decide whether slot `s`'s frame (at time `t`) records the planar
    /// pass (the reflector faces the camera and may be in view, and some
    /// dynamic object's mirror image may be on screen) and, if so, where its
    /// reflection can show (`reflect::planar_reach`), and write the mirrored
    /// camera's uniforms.
    pub(super) fn plan_planar(&mut self, s: usize, scene: &crate::scene::Scene, aspect: f32, t: f32) -> Result<(), GpuError> {
        let origin = self.origin;
        let turns = self.quarter_turns;
        let frame = (self.settings.width, self.settings.height);
        let full_area = self.settings.dynamic_full_area;
        let Some(p) = self.planar.as_mut() else { return Ok(()) };
        let cam = &scene.camera;
        let plane = p.reflector.plane;
        let active = self.dynamic_on
            && crate::reflect::planar::faces(&plane, cam.position(), 1e-3)
            && p.reflector.bounds.may_be_in_view(cam.view_proj(aspect));
        let mut reach = None;
        if active {
            let view_rel = (cam.view.as_dmat4() * glam::DMat4::from_translation(origin.as_dvec3())).as_mat4();
            let m = crate::reflect::planar::mirror(view_rel, cam.proj_matrix(aspect), &plane, origin);
            let mut vp = m.view_proj;
            if turns != 0 {
                vp = glam::Mat4::from_rotation_z(-(turns as f32) * std::f32::consts::FRAC_PI_2) * vp;
            }
            let image = (p.target.extent.width, p.target.extent.height);
            reach = if full_area {
                Some(PlanarReach::full(frame, image))
            } else {
                let boxes = dynamic_bounds(scene, &self.dynamic_instances, t, origin);
                crate::reflect::planar_reach::reach(vp, &boxes, frame, image, p.target.read)
            };
            if reach.is_some() {
                let bytes = crate::vk::draw::frame_uniforms(scene, vp, m.eye, origin, None);
                p.write_uniforms(s, &bytes)?;
            }
        }
        self.planar_reach[s] = reach;
        self.planar_texels.0 += reach.map_or(0, |r| r.image.area());
        self.planar_texels.1 += 1;
        Ok(())
    }

    /// The planar pass: the dynamic draws, mirrored, into the planar image
    /// (cleared to alpha 0: coverage).
    pub(super) fn record_planar(&self, s: usize, draws: &[Draw]) -> Result<(), GpuError> {
        let ctx = self.ctx;
        let cmd = self.slots[s].cmd;
        let p = self.planar.as_ref().ok_or_else(|| GpuError::Unsupported("planar pass recorded without its resources".into()))?;
        let scene = self.scene.as_ref().ok_or_else(|| GpuError::Unsupported("no scene".into()))?;
        let clears = super::record::clear_values(&p.desc, [0.0; 4]);
        let reach = self.planar_reach[s].ok_or_else(|| GpuError::Unsupported("planar pass recorded without its reach".into()))?;
        // Only the reach is cleared, drawn and stored: the rest of the image
        // is never read this frame (see reflect::planar_reach).
        let area = crate::vk::conv::rect(reach.image);
        ctx.begin_label(cmd, "planar");
        pass_util::begin_pass_in(ctx, cmd, p.render_pass, p.target.framebuffer, p.target.extent, area, &clears);
        let target = crate::vk::draw::DrawTarget {
            layout: self.mesh_pl,
            pipelines: &p.pipelines,
            frame_set: p.frame_sets[s],
            origin: self.origin,
            probes: self.probe.as_ref().map(|p| p.binding()),
            planar: None,
            area,
        };
        crate::vk::draw::record_draws(ctx, cmd, scene, &planar_draws(draws, &self.dynamic_instances), &target);
        // SAFETY: cmd is recording inside the pass begun above.
        unsafe { ctx.device.cmd_end_render_pass(cmd) };
        ctx.end_label(cmd);
        Ok(())
    }

    /// The planar image's mip chain (see [`record_mips`]): the levels the
    /// reflector reads.
    pub(super) fn record_planar_mips(&self, cmd: vk::CommandBuffer) -> Result<(), GpuError> {
        let p = self.planar.as_ref().ok_or_else(|| GpuError::Unsupported("planar mips recorded without the planar pass".into()))?;
        let t = &p.target;
        let chain = MipChain { image: t.color.raw, extent: (t.extent.width, t.extent.height), made: t.read, levels: t.levels };
        record_mips(self.ctx, cmd, &chain, (0, 1), !t.unread_cleared.replace(true), "planar mips");
        Ok(())
    }
}

/// A dynamic image's chain: `made` of its `levels` levels are made each
/// frame (`passes::dynamic::levels_read`), the rest never.
pub(super) struct MipChain {
    pub image: vk::Image,
    pub extent: (u32, u32),
    pub made: u32,
    pub levels: u32,
}

/// A dynamic image's mip chain over `layers` (first, count): level 0
/// arrives in TRANSFER_SRC (its pass's final layout; the graph's barrier made
/// its writes visible); the other levels it makes are moved to TRANSFER_DST
/// here, after the previous frame's main pass read them. The levels past
/// `made` are in the sampled view (the shader's LOD mapping counts the whole
/// chain) but out of every draw's reach: the first recording (`first`)
/// clears them to zero (alpha 0: no dynamic object, should a draw ever
/// reach one) and leaves them in SHADER_READ_ONLY for good.
pub(super) fn record_mips(ctx: &Context, cmd: vk::CommandBuffer, chain: &MipChain, layers: (u32, u32), first: bool, label: &str) {
    let MipChain { image, extent, made: levels, levels: total } = *chain;
    ctx.begin_label(cmd, label);
    if first && levels < total {
        clear_unread_levels(ctx, cmd, image, (levels, total - levels), layers);
    }
    if levels > 1 {
        let range = vk::ImageSubresourceRange { base_array_layer: layers.0, ..crate::vk::sync::color_range(1, levels - 1, layers.1) };
        let b = crate::vk::sync::image_barrier(
            image,
            range,
            vk::ImageLayout::UNDEFINED,
            vk::ImageLayout::TRANSFER_DST_OPTIMAL,
            vk::AccessFlags::empty(),
            vk::AccessFlags::TRANSFER_WRITE,
        );
        crate::vk::sync::record_barrier(&ctx.device, cmd, (vk::PipelineStageFlags::FRAGMENT_SHADER, vk::PipelineStageFlags::TRANSFER), b);
    }
    crate::vk::sync::record_mip_chain_of(&ctx.device, cmd, image, extent, levels, layers);
    ctx.end_label(cmd);
}

/// Levels `(first, count)` of `layers` to zero, then SHADER_READ_ONLY.
fn clear_unread_levels(ctx: &Context, cmd: vk::CommandBuffer, image: vk::Image, (first, count): (u32, u32), layers: (u32, u32)) {
    use crate::vk::sync::{color_range, image_barrier, record_barrier};
    use vk::{AccessFlags as A, ImageLayout as L, PipelineStageFlags as S};
    let range = vk::ImageSubresourceRange { base_array_layer: layers.0, ..color_range(first, count, layers.1) };
    let d = &ctx.device;
    let to_clear = image_barrier(image, range, L::UNDEFINED, L::TRANSFER_DST_OPTIMAL, A::empty(), A::TRANSFER_WRITE);
    record_barrier(d, cmd, (S::TOP_OF_PIPE, S::TRANSFER), to_clear);
    // SAFETY: cmd is recording outside a render pass; the image was made
    // with TRANSFER_DST usage, and the barrier above put these levels in
    // TRANSFER_DST_OPTIMAL.
    unsafe { d.cmd_clear_color_image(cmd, image, L::TRANSFER_DST_OPTIMAL, &vk::ClearColorValue::default(), &[range]) };
    let to_read = image_barrier(image, range, L::TRANSFER_DST_OPTIMAL, L::SHADER_READ_ONLY_OPTIMAL, A::TRANSFER_WRITE, A::SHADER_READ);
    record_barrier(d, cmd, (S::TRANSFER, S::FRAGMENT_SHADER), to_read);
}
