//! The choices [`ForwardRenderer::build`](super::ForwardRenderer) makes before
//! it creates anything, and the frame-wide objects it makes in one piece:
//! split out so that the constructor reads as the order of creation.
//!
//! Why the keys are chosen here, from the draw list: the pipelines are made at
//! load for exactly the variants this scene's draws can use (a dynamic draw
//! both contained and not, since it may leave its probe's box; a reflector's
//! PLANAR or DYN_CUBE twin only where that pass exists), never in the frame.

use std::collections::HashMap;

use ash::vk;
use gpu_allocator::vulkan::Allocator;

use crate::passes::desc::{Consumer, Format, RenderPassDesc};
use crate::passes::forward::{ForwardAttachments, ForwardConfig, MeshVariant, PipelineKey, ReflectionMode, draw_list, forward_pass};
use crate::passes::graph::FrameGraph;
use crate::reflect::planar::Reflector;
use crate::render::RenderSettings;
use crate::scene::Scene;
use crate::vk::context::Context;
use crate::vk::draw;
use crate::vk::error::{Check, GpuError};
use crate::vk::frame::FRAMES_IN_FLIGHT;
use crate::vk::mesh_pipelines::{self, MeshTarget};
use crate::vk::pipeline;
use crate::vk::probes::ProbeResources;
use crate::vk::renderpass::{create_render_pass, create_render_pass_in};
use crate::vk::scene_gpu::GpuScene;
use crate::vk::swapchain::Swapchain;
use crate::vk::targets::{self, Targets, pick_format};

/// The frame's shape (one subpass or two, HDR readback), with the HDR and
/// depth formats the device renders.
pub(super) fn choose_config(
    ctx: &Context,
    scene: &Scene,
    settings: &RenderSettings,
    present: Option<&Swapchain>,
    srgb_in_shader: bool,
) -> Result<(ForwardConfig, Format, Format), GpuError> {
    let hdr_features = vk::FormatFeatureFlags::COLOR_ATTACHMENT | vk::FormatFeatureFlags::COLOR_ATTACHMENT_BLEND;
    let candidates = match settings.hdr_format {
        // Lookup directions are signed and compared with the CPU twin: full floats.
        _ if settings.debug_directions => vec![Format::Rgba32Float],
        Some(f) => vec![f],
        None => vec![Format::B10G11R11Float, Format::Rgba16Float],
    };
    let hdr_format = pick_format(ctx, &candidates, hdr_features)
        .ok_or_else(|| GpuError::Unsupported("no renderable HDR format (B10G11R11 or RGBA16F)".into()))?;
    let depth_format =
        pick_format(ctx, &[Format::Depth32Float, Format::Depth24S8, Format::Depth16], vk::FormatFeatureFlags::DEPTH_STENCIL_ATTACHMENT)
            .ok_or_else(|| GpuError::Unsupported("no depth format".into()))?;
    // With nothing to draw the HDR frame is the clear colour: no stored
    // variant (it would store an attachment no pipeline touched), nor one
    // subpass: its output would be touched by no pipeline at all (Arm's
    // redundant-attachment check), where the tone-map triangle writes every pixel.
    let nothing_drawn = draw_list(scene, 0.0, &|_, _| false).is_empty();
    // A swapchain keeps the tone-map subpass: a UNORM surface needs its
    // encoding pass, and the probe-box overlay draws in that subpass.
    let one_subpass = !settings.tonemap_subpass
        && present.is_none()
        && !nothing_drawn
        && ForwardConfig::one_subpass_applies(scene, settings.hdr_readback, settings.debug_directions);
    // The mesh shader encodes a UNORM output where the renderer does sRGB
    // itself (crate::srgb); not under MSAA, whose resolve would average
    // encoded values.
    let output_format = match present {
        Some(sc) => sc.format(),
        None if srgb_in_shader && one_subpass && settings.msaa == 1 => Format::Rgba8Unorm,
        None => Format::Rgba8Srgb,
    };
    let config = ForwardConfig {
        msaa: settings.msaa,
        hdr_format,
        depth_format,
        output_format,
        output_consumer: if present.is_some() { Consumer::Present } else { Consumer::Readback },
        hdr_readback: settings.hdr_readback && !nothing_drawn,
        one_subpass,
    };
    Ok((config, hdr_format, depth_format))
}

/// The pipeline keys the scene's draws need, sorted and unique, and those of
/// the dynamic draws alone (the planar and cube passes draw only those).
pub(super) fn pipeline_keys(
    scene: &Scene,
    probe: Option<&ProbeResources>,
    reflector: Option<&Reflector>,
    cube_targets: Option<&Vec<usize>>,
) -> (Vec<PipelineKey>, Vec<PipelineKey>) {
    let contained = |i: usize, m: &glam::Mat4| probe.is_some_and(|p| p.contained(scene, i, m));
    let mut keys: Vec<PipelineKey> = Vec::new();
    let mut dynamic_keys: Vec<PipelineKey> = Vec::new();
    for d in draw_list(scene, 0.0, &contained) {
        let n = keys.len();
        keys.push(d.key);
        let dynamic = scene.instances[d.instance].is_dynamic();
        // A dynamic draw may move in and out of its probe's box: both variants.
        if dynamic && probe.is_some_and(|p| p.may_contain(d.instance)) {
            keys.push(PipelineKey { contained: !d.key.contained, ..d.key });
        }
        if dynamic {
            dynamic_keys.extend_from_slice(&keys[n..]);
        }
        // The reflector samples the planar image only in frames whose pass ran.
        if reflector.is_some_and(|r| r.instance == d.instance) {
            keys.push(PipelineKey { planar: true, ..d.key });
        }
        // A non-planar reflector samples the dynamic cube only in frames whose cube pass ran.
        if cube_targets.is_some_and(|t| t.contains(&d.instance)) {
            keys.push(PipelineKey { dyn_cube: true, ..d.key });
        }
    }
    keys.sort();
    keys.dedup();
    (keys, dynamic_keys)
}

/// The frame descriptor pool, one frame set per slot in flight, and one
/// tone-map set (the pool has room for a second while a resize retires the
/// first).
pub(super) fn frame_descriptors(
    ctx: &Context,
    frame_layout: vk::DescriptorSetLayout,
    tonemap_layout: vk::DescriptorSetLayout,
) -> Result<(vk::DescriptorPool, Vec<vk::DescriptorSet>, vk::DescriptorSet), GpuError> {
    let sizes = [
        vk::DescriptorPoolSize { ty: vk::DescriptorType::UNIFORM_BUFFER, descriptor_count: FRAMES_IN_FLIGHT as u32 },
        vk::DescriptorPoolSize { ty: vk::DescriptorType::INPUT_ATTACHMENT, descriptor_count: 2 },
    ];
    let pi = vk::DescriptorPoolCreateInfo::default()
        .flags(vk::DescriptorPoolCreateFlags::FREE_DESCRIPTOR_SET)
        .max_sets(FRAMES_IN_FLIGHT as u32 + 2)
        .pool_sizes(&sizes);
    // SAFETY: valid device.
    let pool = unsafe { ctx.device.create_descriptor_pool(&pi, None) }.check("vkCreateDescriptorPool", || "frame".into())?;
    ctx.set_name(pool, "frame descriptor pool");
    let mut layouts = vec![frame_layout; FRAMES_IN_FLIGHT];
    layouts.push(tonemap_layout);
    let ai = vk::DescriptorSetAllocateInfo::default().descriptor_pool(pool).set_layouts(&layouts);
    // SAFETY: the pool has room for exactly these sets.
    let mut sets = unsafe { ctx.device.allocate_descriptor_sets(&ai) }.check("vkAllocateDescriptorSets", || "frame".into())?;
    let tonemap_set = sets.pop().ok_or_else(|| GpuError::Unsupported("descriptor allocation returned too few sets".into()))?;
    Ok((pool, sets, tonemap_set))
}

/// One timestamp pool per slot in flight, a pair per step of the fullest
/// frame (at its render-pass boundaries); none where the queue has no
/// timestamps.
pub(super) fn timestamp_queries(ctx: &Context, steps: usize) -> Result<Vec<vk::QueryPool>, GpuError> {
    if !ctx.timestamps {
        log::warn!("the graphics queue has no timestamps: reporting CPU times only");
        return Ok(Vec::new());
    }
    let mut queries = Vec::new();
    for i in 0..FRAMES_IN_FLIGHT {
        let qi = vk::QueryPoolCreateInfo::default().query_type(vk::QueryType::TIMESTAMP).query_count(2 * steps as u32);
        // SAFETY: valid device.
        let q = unsafe { ctx.device.create_query_pool(&qi, None) }.check("vkCreateQueryPool", || format!("frame {i} timestamps"))?;
        ctx.set_name(q, &format!("frame {i} timestamps"));
        queries.push(q);
    }
    Ok(queries)
}

/// The frame set layout (the frame uniform, both stages) and the tone-map
/// subpass's (its HDR input attachment).
pub(super) fn frame_set_layouts(ctx: &Context) -> Result<(vk::DescriptorSetLayout, vk::DescriptorSetLayout), GpuError> {
    let vf = vk::ShaderStageFlags::VERTEX | vk::ShaderStageFlags::FRAGMENT;
    let frame = pipeline::set_layout(ctx, "frame set layout", &[pipeline::binding(0, vk::DescriptorType::UNIFORM_BUFFER, vf)])?;
    let input = pipeline::binding(0, vk::DescriptorType::INPUT_ATTACHMENT, vk::ShaderStageFlags::FRAGMENT);
    let tonemap = pipeline::set_layout(ctx, "tonemap set layout", &[input])?;
    Ok((frame, tonemap))
}

/// The scene's probes, baked now (at load), where reflections are on. A
/// scene with no static geometry has nothing to bake, so no probe (pruned,
/// and logged).
pub(super) fn probe(
    ctx: &Context,
    alloc: &mut Allocator,
    gpu_scene: &GpuScene,
    scene: &Scene,
    settings: &RenderSettings,
    nothing_static: bool,
) -> Result<Option<ProbeResources>, GpuError> {
    match settings.reflections {
        ReflectionMode::Off => Ok(None),
        _ if nothing_static => {
            log::info!("no static geometry to bake: reflections off");
            Ok(None)
        }
        mode => ProbeResources::new(ctx, alloc, gpu_scene, scene, settings, mode).map(Some),
    }
}

/// Whether the renderer does its own sRGB conversions (`crate::srgb`): as
/// the settings force, else where the driver emulates sRGB formats.
pub(super) fn srgb_in_shader(ctx: &Context, settings: &RenderSettings) -> Result<bool, GpuError> {
    match settings.srgb_in_shader {
        None => Ok(ctx.srgb_formats_are_emulated()),
        Some(true) if !ctx.format_supports(vk::Format::A2B10G10R10_UNORM_PACK32, crate::vk::context::LINEAR10_FEATURES) => {
            Err(GpuError::Unsupported("--srgb shader: A2B10G10R10 cannot be sampled and blitted with linear filtering here".into()))
        }
        Some(forced) => Ok(forced),
    }
}

/// The main pass's shader variant: what every draw of this frame shares.
/// The fragment constants' path is the settings' where they force one,
/// else the driver's (`Context::fragment_uniforms_are_gathers`).
pub(super) fn mesh_variant(
    ctx: &Context,
    scene: &Scene,
    settings: &RenderSettings,
    probe: Option<&ProbeResources>,
    config: &ForwardConfig,
) -> MeshVariant {
    MeshVariant {
        reflections: settings.reflections,
        two_probes: probe.is_some_and(|p| p.two_probes),
        debug_directions: settings.debug_directions,
        debug_second_probe: settings.debug_second_probe,
        multiview: false,
        bake: false,
        flat_constants: settings.flat_constants.unwrap_or_else(|| ctx.fragment_uniforms_are_gathers()),
        tonemapped: config.one_subpass,
        encodes_srgb: config.shader_encodes_output(),
        lights: crate::vk::draw::light_count(scene),
        light_kinds: crate::vk::draw::light_kinds(scene),
    }
}

/// The frame's render passes and attachment images for `config`.
pub(super) struct FrameShape {
    pub desc: RenderPassDesc,
    pub idx: ForwardAttachments,
    /// The variant that stores the HDR attachment, for `--hdr-out`'s last frame.
    pub readback_desc: Option<RenderPassDesc>,
    pub graph: FrameGraph,
    pub render_pass: vk::RenderPass,
    pub readback_pass: Option<vk::RenderPass>,
    pub targets: Targets,
}

pub(super) fn frame_shape(
    ctx: &Context,
    alloc: &mut Allocator,
    config: &ForwardConfig,
    has_probe: bool,
    extent: vk::Extent2D,
    present: Option<&Swapchain>,
) -> Result<FrameShape, GpuError> {
    let (desc, idx) = forward_pass(&ForwardConfig { hdr_readback: false, ..*config });
    let readback_desc = config.hdr_readback.then(|| forward_pass(config).0);
    let graph = crate::passes::forward::static_frame(desc.clone(), has_probe)?;
    log::info!("frame: {graph}");
    let render_pass = create_render_pass_in(ctx, &desc, graph.final_layouts.first().map(Vec::as_slice))?;
    let readback_pass = readback_desc.as_ref().map(|d| create_render_pass(ctx, d)).transpose()?;
    // Images are made for the readback variant when there is one: its HDR
    // attachment needs TRANSFER_SRC, which excludes TRANSIENT usage.
    let target_desc = readback_desc.as_ref().unwrap_or(&desc);
    let views = present.map_or(&[][..], |sc| sc.views());
    let targets = targets::create_targets_presenting(ctx, alloc, target_desc, readback_pass.unwrap_or(render_pass), extent, views)?;
    Ok(FrameShape { desc, idx, readback_desc, graph, render_pass, readback_pass, targets })
}

/// A pipeline per key.
pub(super) type PipelineMap = HashMap<PipelineKey, vk::Pipeline>;

/// The mesh pipelines of `keys`, and the tone-map subpass's pipeline where
/// the frame has that subpass; with the shader modules they hold.
pub(super) fn pipelines(
    ctx: &Context,
    keys: Vec<PipelineKey>,
    target: &MeshTarget<'_>,
    config: &ForwardConfig,
    tonemap_pl: vk::PipelineLayout,
    present: Option<&Swapchain>,
) -> Result<(Vec<vk::ShaderModule>, PipelineMap, Option<vk::Pipeline>), GpuError> {
    let mut modules = Vec::new();
    let mut pipelines = HashMap::new();
    mesh_pipelines::create(ctx, keys, target, &mut modules, &mut pipelines)?;
    let tonemap = match config.one_subpass {
        true => None,
        false => Some(super::tonemap::subpass_pipeline(
            ctx,
            tonemap_pl,
            target.render_pass,
            present.is_some_and(|sc| sc.shader_encodes()),
            &mut modules,
        )?),
    };
    Ok((modules, pipelines, tonemap))
}

pub(super) fn log_modules(
    modules: &[vk::ShaderModule],
    pipelines: &HashMap<PipelineKey, vk::Pipeline>,
    tonemap: bool,
    config: &ForwardConfig,
    flat_constants: bool,
) {
    log::info!(
        "mesh modules: {} for {} pipeline(s) (of {} built); {}; fragment constants {}",
        modules.len() - usize::from(tonemap),
        pipelines.len(),
        crate::shaders::MESH_KEYS.len(),
        if config.one_subpass { "tone map in the mesh shader, one subpass" } else { "tone map subpass" },
        if flat_constants { "in flat varyings (the driver gathers fragment-stage uniforms per lane)" } else { "in uniform blocks" }
    );
}

/// The main pass as built: its size, samples, formats and pipeline count.
pub(super) fn log_forward(extent: vk::Extent2D, msaa: u32, (hdr, depth): (Format, Format), pipelines: usize) {
    log::info!("forward pass: {}×{} msaa {msaa} hdr {hdr:?} depth {depth:?}, {pipelines} pipelines", extent.width, extent.height);
}

/// Who does the sRGB conversions: the formats, or the renderer where the
/// driver emulates them (`srgb_in_shader`: `linear10` textures decoded at
/// load, and the output encoded in the mesh shader where `encodes`).
pub(super) fn log_srgb(linear10: usize, encodes: bool) {
    log::info!(
        "sRGB: {}",
        match (linear10, encodes) {
            (0, false) => "sRGB formats decode and encode".to_string(),
            (n, encodes) => format!(
                "the renderer's (the driver emulates sRGB formats): {n} texture(s) linear A2B10G10R10, output {}",
                if encodes { "UNORM, encoded in the mesh shader" } else { "sRGB" }
            ),
        }
    );
}

/// The mesh pipeline layout over the sets that exist (frame, material, then
/// the probe's and the dynamic passes' where the scene has them), the
/// tone-map subpass's layout, and how many sets the mesh layout has.
pub(super) fn pipeline_layouts(
    ctx: &Context,
    mesh_sets: &[Option<vk::DescriptorSetLayout>],
    tonemap_set: vk::DescriptorSetLayout,
) -> Result<(vk::PipelineLayout, vk::PipelineLayout, usize), GpuError> {
    let sets: Vec<vk::DescriptorSetLayout> = mesh_sets.iter().flatten().copied().collect();
    let mesh = pipeline::pipeline_layout(ctx, "mesh pipeline layout", &sets, draw::MESH_PUSH_BYTES, draw::MESH_PUSH_STAGES)?;
    let tonemap = pipeline::pipeline_layout(ctx, "tonemap pipeline layout", &[tonemap_set], 4, vk::ShaderStageFlags::FRAGMENT)?;
    Ok((mesh, tonemap, sets.len()))
}

/// Per frame slot: timestamps (a pair per step of the fullest frame), the
/// pipeline-statistics pool and the precise occlusion pool.
pub(super) fn frame_queries(ctx: &Context, steps: usize) -> Result<[Vec<vk::QueryPool>; 3], GpuError> {
    Ok([timestamp_queries(ctx, steps)?, super::tonemap::fragment_queries(ctx)?, super::tonemap::shaded_queries(ctx)?])
}
