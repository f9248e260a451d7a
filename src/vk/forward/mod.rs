//! The forward renderer: owns the GPU side of one scene at one size and
//! records the forward pass every frame.
//!
//! Per frame: wait for the slot's fence (the frame two back), free what the
//! deletion queue says is safe, read that slot's timestamps, write the slot's
//! uniform buffer, record, submit. Timestamps sit only at the render-pass
//! boundary (a timestamp inside a pass splits a tiler's binning, and forces
//! a flush on lavapipe). The readback copy is recorded only into the last
//! frame. `frames.rs` holds that loop, `record.rs` the recording.

use std::collections::HashMap;

use ash::vk;
use gpu_allocator::MemoryLocation;
use gpu_allocator::vulkan::Allocator;

use crate::passes::desc::{Consumer, Format, RenderPassDesc};
use crate::passes::forward::{ForwardAttachments, ForwardConfig, MeshVariant, PipelineKey, ReflectionMode, draw_list, forward_pass};
use crate::passes::graph::FrameGraph;
use crate::render::RenderSettings;
use crate::scene::Scene;
use crate::shaders;
use crate::vk::context::Context;
use crate::vk::draw::FRAME_UBO_SIZE;
use crate::vk::error::{Check, GpuError};
use crate::vk::frame::{self, DeletionQueue, FRAMES_IN_FLIGHT, FrameSlot};
use crate::vk::mesh_pipelines::{self, MeshTarget};
use crate::vk::pipeline;
use crate::vk::probes::ProbeResources;
use crate::vk::renderpass::{create_render_pass, create_render_pass_in};
use crate::vk::resources::{self, Buffer};
use crate::vk::scene_gpu::GpuScene;
use crate::vk::swapchain::Swapchain;
use crate::vk::targets::{self, Targets, pick_format};
use crate::vk::wireframe::Wireframe;
use tonemap::write_input_set;

/// What the deletion queue holds until the frames that used it are done.
enum Garbage {
    Targets(Targets),
    DescriptorSet(vk::DescriptorSet),
    Wireframe(Wireframe),
    /// A planar target and its set-3 set, retired by a resize.
    Planar(planar_target::PlanarTarget, vk::DescriptorSet),
}

mod frames;
mod info;
mod lifecycle;
mod overlay;
mod present;
pub use present::PresentedFrame;
mod dyncube;
mod planar;
mod planar_target;
mod record;
mod tonemap;

/// What the renderer holds, counted from its own objects rather than read
/// from the settings: the profile's metadata reports these, so a test of
/// pruning ("reflections off makes no probe") checks what was built.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ResourceCounts {
    /// Probe cubes baked and held.
    pub probe_cubes: usize,
    /// Descriptor sets binding those cubes (one per probe pair in use).
    pub probe_sets: usize,
    /// Descriptor set layouts in the mesh pipelines' layout (2 without the
    /// probe set, 3 with it).
    pub mesh_set_layouts: usize,
    /// Mesh pipelines made at load (one per distinct variant key).
    pub mesh_pipelines: usize,
    /// Descriptor sets allocated: per-frame, tone map, probe and planar sets.
    pub descriptor_sets: usize,
    /// Images made for the dynamic reflection passes (planar colour and
    /// depth, the dynamic cube and its depth).
    pub dynamic_images: usize,
    /// Pipelines of the dynamic passes (their dynamic draws).
    pub dynamic_pipelines: usize,
    /// Of `dynamic_images`, the dynamic cube's (its cube and depth).
    pub cube_images: usize,
}

pub struct ForwardRenderer<'c> {
    ctx: &'c Context,
    alloc: Option<Allocator>,
    scene: Option<GpuScene>,
    /// The pass every frame uses.
    pub desc: RenderPassDesc,
    /// The same pass with the HDR colour stored, used only for the frame that
    /// is read back (`--hdr-out`, `--validate`), so earlier frames never pay
    /// for a store that nothing reads. Render passes that differ only in store
    /// ops are compatible, so pipelines and the framebuffer are shared.
    pub readback_desc: Option<RenderPassDesc>,
    /// The frame as declared passes: what is recorded, timed and modelled.
    graph: FrameGraph,
    /// The frames with dynamic passes, at index (planar | cube << 1) − 1:
    /// the planar pass, the cube, both (None: pruned, see `planar::choose`,
    /// `dyncube::choose`; `slot_graph` picks a slot's).
    dynamic_graphs: [Option<FrameGraph>; 3],
    planar: Option<planar::PlanarPass>,
    cube: Option<dyncube::DynamicCube>,
    /// Per slot: the faces (first, count) its last frame drew into the cube.
    cube_faces: Vec<(u32, u32)>,
    /// Set 3 of the mesh layout, when a dynamic pass exists.
    dynamic_layout: Option<vk::DescriptorSetLayout>,
    /// Per scene instance: drawn by the dynamic passes (planar and cube).
    dynamic_instances: Vec<bool>,
    /// Per slot: whether its last frame recorded the planar pass.
    planar_active: Vec<bool>,
    /// The window's toggle (`set_dynamic`): record the planar pass when it applies.
    dynamic_on: bool,
    idx: ForwardAttachments,
    config: ForwardConfig,
    render_pass: vk::RenderPass,
    readback_pass: Option<vk::RenderPass>,
    targets: Option<Targets>,
    modules: Vec<vk::ShaderModule>,
    frame_layout: vk::DescriptorSetLayout,
    tonemap_layout: vk::DescriptorSetLayout,
    mesh_pl: vk::PipelineLayout,
    tonemap_pl: vk::PipelineLayout,
    pipelines: HashMap<PipelineKey, vk::Pipeline>,
    /// The tone-map subpass's pipeline and input set (None in one subpass).
    tonemap_pipeline: Option<vk::Pipeline>,
    pool: vk::DescriptorPool,
    frame_sets: Vec<vk::DescriptorSet>,
    tonemap_set: Option<vk::DescriptorSet>,
    frame_ubos: Vec<Buffer>,
    slots: Vec<FrameSlot>,
    queries: Vec<vk::QueryPool>,
    /// Per slot: fragment-shader invocations (the overdraw), where supported.
    stats_queries: Vec<vk::QueryPool>,
    garbage: DeletionQueue<Garbage>,
    frame: u64,
    settings: RenderSettings,
    probe: Option<ProbeResources>,
    /// The shader family the mesh pipelines were made from.
    mesh_variant: MeshVariant,
    /// Set layouts in `mesh_pl`, for [`ResourceCounts`].
    mesh_set_layouts: usize,
    /// `Scene::shading_origin` of the scene this renderer was made for.
    origin: glam::Vec3,
    /// The swapchain generation the targets were made for (0: offscreen).
    present_generation: u64,
    /// Clip-space rotation for the swapchain's preTransform (0 offscreen).
    quarter_turns: u32,
    /// The probe-box overlay; None (no pipeline at all) while it is off.
    wireframe: Option<Wireframe>,
    /// The last frame's view-projection (relative to `origin`), for the overlay.
    view_proj: glam::Mat4,
}

impl<'c> ForwardRenderer<'c> {
    pub fn new(ctx: &'c Context, scene: &Scene, settings: &RenderSettings) -> Result<Self, GpuError> {
        Self::build(ctx, scene, settings, None)
    }

    /// A renderer whose output attachment is the swapchain's images.
    pub fn presenting(ctx: &'c Context, scene: &Scene, settings: &RenderSettings, sc: &Swapchain) -> Result<Self, GpuError> {
        let (width, height) = sc.extent();
        let settings = RenderSettings { width: width.max(1), height: height.max(1), hdr_readback: false, ..settings.clone() };
        Self::build(ctx, scene, &settings, Some(sc))
    }

    fn build(ctx: &'c Context, scene: &Scene, settings: &RenderSettings, present: Option<&Swapchain>) -> Result<Self, GpuError> {
        let mut alloc = resources::new_allocator(ctx)?;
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
        let config = ForwardConfig {
            msaa: settings.msaa,
            hdr_format,
            depth_format,
            output_format: present.map_or(Format::Rgba8Srgb, |sc| sc.format()),
            output_consumer: if present.is_some() { Consumer::Present } else { Consumer::Readback },
            hdr_readback: settings.hdr_readback,
            // A swapchain keeps the tone-map subpass: a UNORM surface needs its
            // encoding pass, and the probe-box overlay draws in that subpass.
            one_subpass: !settings.tonemap_subpass
                && present.is_none()
                && ForwardConfig::one_subpass_applies(scene, settings.hdr_readback, settings.debug_directions),
        };
        // With nothing to draw the HDR frame is the clear colour: no stored
        // variant (it would store an attachment no pipeline touched).
        let nothing_drawn = draw_list(scene, 0.0, &|_, _| false).is_empty();
        // Nor one subpass: its output would be touched by no pipeline at all (Arm's
        // redundant-attachment check), where the tone-map triangle writes every pixel.
        let config = ForwardConfig {
            hdr_readback: config.hdr_readback && !nothing_drawn,
            one_subpass: config.one_subpass && !nothing_drawn,
            ..config
        };
        let (desc, idx) = forward_pass(&ForwardConfig { hdr_readback: false, ..config });
        let readback_desc = config.hdr_readback.then(|| forward_pass(&config).0);
        let gpu_scene = GpuScene::upload(ctx, &mut alloc, scene)?;
        let extent = vk::Extent2D { width: settings.width, height: settings.height };
        let nothing_static = draw_list(scene, 0.0, &|_, _| false).iter().all(|d| scene.instances[d.instance].is_dynamic());
        let has_probe = !nothing_static && settings.reflections != ReflectionMode::Off;
        let graph = crate::passes::forward::static_frame(desc.clone(), has_probe)?;
        log::info!("frame: {graph}");
        let render_pass = create_render_pass_in(ctx, &desc, graph.final_layouts.first().map(Vec::as_slice))?;
        let readback_pass = readback_desc.as_ref().map(|d| create_render_pass(ctx, d)).transpose()?;
        // Images are made for the readback variant when there is one: its HDR
        // attachment needs TRANSFER_SRC, which excludes TRANSIENT usage.
        let target_desc = readback_desc.as_ref().unwrap_or(&desc);
        let views = present.map_or(&[][..], |sc| sc.views());
        let targets =
            targets::create_targets_presenting(ctx, &mut alloc, target_desc, readback_pass.unwrap_or(render_pass), extent, views)?;

        let vf = vk::ShaderStageFlags::VERTEX | vk::ShaderStageFlags::FRAGMENT;
        let frame_layout = pipeline::set_layout(ctx, "frame set layout", &[pipeline::binding(0, vk::DescriptorType::UNIFORM_BUFFER, vf)])?;
        let tonemap_layout = pipeline::set_layout(
            ctx,
            "tonemap set layout",
            &[pipeline::binding(0, vk::DescriptorType::INPUT_ATTACHMENT, vk::ShaderStageFlags::FRAGMENT)],
        )?;
        // Reflections: bake the probe now, at load, and describe it to the shader.
        // Pruning: a scene with no static geometry has nothing to bake, so no probe.
        if nothing_static && settings.reflections != ReflectionMode::Off {
            log::info!("no static geometry to bake: reflections off");
        }
        let probe = match settings.reflections {
            _ if nothing_static => None,
            ReflectionMode::Off => None,
            mode => Some(ProbeResources::new(ctx, &mut alloc, &gpu_scene, scene, settings, mode)?),
        };
        let reflector = planar::choose(scene, settings, probe.is_some());
        let cube_targets = dyncube::choose(scene, settings, probe.is_some(), probe.as_ref().is_some_and(|p| p.two_probes));
        let sample_layout = (reflector.is_some() || cube_targets.is_some())
            .then(|| planar::dynamic_set_layout(ctx, reflector.is_some(), cube_targets.is_some()))
            .transpose()?;
        let mut mesh_sets = vec![frame_layout, gpu_scene.material_layout];
        mesh_sets.extend(probe.as_ref().map(|p| p.layout));
        mesh_sets.extend(sample_layout);
        let mesh_set_layouts = mesh_sets.len();
        let mesh_pl = pipeline::pipeline_layout(ctx, "mesh pipeline layout", &mesh_sets, 128, vk::ShaderStageFlags::VERTEX)?;
        let tonemap_pl = pipeline::pipeline_layout(ctx, "tonemap pipeline layout", &[tonemap_layout], 4, vk::ShaderStageFlags::FRAGMENT)?;

        // Only the variants this scene's draws need.
        // A dynamic draw may move in and out of its probe's box: both variants.
        let contained = |i: usize, m: &glam::Mat4| probe.as_ref().is_some_and(|p| p.contained(scene, i, m));
        let mut keys: Vec<PipelineKey> = Vec::new();
        let mut dynamic_keys: Vec<PipelineKey> = Vec::new();
        for d in draw_list(scene, 0.0, &contained) {
            let n = keys.len();
            keys.push(d.key);
            if scene.instances[d.instance].is_dynamic() && probe.as_ref().is_some_and(|p| p.may_contain(d.instance)) {
                keys.push(PipelineKey { contained: !d.key.contained, ..d.key });
            }
            if scene.instances[d.instance].is_dynamic() {
                dynamic_keys.extend_from_slice(&keys[n..]);
            }
            // The reflector samples the planar image only in frames whose pass ran.
            if reflector.as_ref().is_some_and(|r| r.instance == d.instance) {
                keys.push(PipelineKey { planar: true, ..d.key });
            }
            // A non-planar reflector samples the dynamic cube only in frames whose cube pass ran.
            if cube_targets.as_ref().is_some_and(|t| t.contains(&d.instance)) {
                keys.push(PipelineKey { dyn_cube: true, ..d.key });
            }
        }
        keys.sort();
        keys.dedup();
        let mut modules = Vec::new();
        let mut pipelines = HashMap::new();
        let variant = MeshVariant {
            reflections: settings.reflections,
            two_probes: probe.as_ref().is_some_and(|p| p.two_probes),
            debug_directions: settings.debug_directions,
            debug_second_probe: settings.debug_second_probe,
            multiview: false,
            tonemapped: config.one_subpass,
            lights: crate::vk::draw::light_count(scene),
        };
        let target = MeshTarget { name: "mesh", layout: mesh_pl, render_pass, samples: settings.msaa, variant };
        mesh_pipelines::create(ctx, keys, &target, &mut modules, &mut pipelines)?;
        let tonemap_pipeline = if config.one_subpass {
            None
        } else {
            let tm = pipeline::shader_module(ctx, &shaders::TONEMAP)?;
            modules.push(tm);
            let encode = present.is_some_and(|sc| sc.shader_encodes());
            Some(tonemap::pipeline(ctx, tm, tonemap_pl, render_pass, encode)?)
        };
        let planar_setup = planar::PlanarInputs {
            depth_format,
            main: &desc,
            has_probe,
            frame_extent: extent,
            frame_layout,
            layout: mesh_pl,
            variant,
            keys: &dynamic_keys,
        };
        let (planar, planar_graph) = match (reflector, sample_layout) {
            (Some(r), Some(l)) => {
                let (p, g) = planar::setup(ctx, &mut alloc, r, l, settings, &planar_setup, &mut modules)?;
                (Some(p), Some(g))
            }
            _ => (None, None),
        };
        let cube_inputs =
            dyncube::CubeInputs { planar: planar.as_ref(), planar_setup: &planar_setup, probe: probe.as_ref(), set_layout: sample_layout };
        let (cube, cube_graphs) = dyncube::build_cube(ctx, &mut alloc, scene, settings, cube_targets, &cube_inputs, &mut modules)?;
        let dynamic_graphs = [planar_graph, cube_graphs.0, cube_graphs.1];
        log::info!(
            "mesh modules: {} for {} pipeline(s) (of {} built); {}",
            modules.len() - usize::from(tonemap_pipeline.is_some()),
            pipelines.len(),
            shaders::MESH_KEYS.len(),
            if config.one_subpass { "tone map in the mesh shader, one subpass" } else { "tone map subpass" }
        );

        // Descriptors: one frame set per slot, one tonemap set.
        let sizes = [
            vk::DescriptorPoolSize { ty: vk::DescriptorType::UNIFORM_BUFFER, descriptor_count: FRAMES_IN_FLIGHT as u32 },
            vk::DescriptorPoolSize { ty: vk::DescriptorType::INPUT_ATTACHMENT, descriptor_count: 2 },
        ];
        // Room for a second tone-map set while a resize retires the first.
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
        let tonemap_set = match idx.hdr_resolved {
            Some(hdr) => {
                write_input_set(ctx, tonemap_set, targets.images[hdr].view);
                Some(tonemap_set)
            }
            None => None,
        };
        let frame_sets = sets;
        let frame_ubos = frame_uniform_buffers(ctx, &mut alloc, &frame_sets, "frame")?;

        let slots = frame::create_slots(ctx)?;
        let mut queries = Vec::new();
        if ctx.timestamps {
            for i in 0..FRAMES_IN_FLIGHT {
                // A pair per step of the frame, at its render-pass boundaries.
                let steps = dynamic_graphs.iter().flatten().map(|g| g.steps.len()).max().unwrap_or(0).max(graph.steps.len());
                let qi = vk::QueryPoolCreateInfo::default().query_type(vk::QueryType::TIMESTAMP).query_count(2 * steps as u32);
                // SAFETY: valid device.
                let q =
                    unsafe { ctx.device.create_query_pool(&qi, None) }.check("vkCreateQueryPool", || format!("frame {i} timestamps"))?;
                ctx.set_name(q, &format!("frame {i} timestamps"));
                queries.push(q);
            }
        } else {
            log::warn!("the graphics queue has no timestamps: reporting CPU times only");
        }
        let stats_queries = tonemap::fragment_queries(ctx)?;
        log::info!(
            "forward pass: {}×{} msaa {} hdr {:?} depth {:?}, {} pipeline variant(s)",
            extent.width,
            extent.height,
            settings.msaa,
            hdr_format,
            depth_format,
            pipelines.len()
        );
        Ok(Self {
            ctx,
            alloc: Some(alloc),
            scene: Some(gpu_scene),
            desc,
            readback_desc,
            graph,
            dynamic_graphs,
            planar,
            cube,
            cube_faces: vec![(0, 0); FRAMES_IN_FLIGHT],
            dynamic_layout: sample_layout,
            dynamic_instances: scene.instances.iter().map(|i| i.is_dynamic()).collect(),
            planar_active: vec![false; FRAMES_IN_FLIGHT],
            dynamic_on: true,
            idx,
            config,
            render_pass,
            readback_pass,
            targets: Some(targets),
            modules,
            frame_layout,
            tonemap_layout,
            mesh_pl,
            tonemap_pl,
            pipelines,
            tonemap_pipeline,
            pool,
            frame_sets,
            tonemap_set,
            frame_ubos,
            slots,
            queries,
            stats_queries,
            garbage: DeletionQueue::default(),
            frame: 0,
            settings: settings.clone(),
            probe,
            mesh_variant: variant,
            mesh_set_layouts,
            origin: scene.shading_origin(),
            present_generation: present.map_or(0, |sc| sc.generation()),
            quarter_turns: present.map_or(0, |sc| sc.quarter_turns()),
            wireframe: None,
            view_proj: glam::Mat4::IDENTITY,
        })
    }
}

/// One host-visible frame uniform buffer per set, bound at binding 0 of
/// each (`name` prefixes the debug names: the main pass's, the planar pass's).
fn frame_uniform_buffers(ctx: &Context, alloc: &mut Allocator, sets: &[vk::DescriptorSet], name: &str) -> Result<Vec<Buffer>, GpuError> {
    let mut ubos = Vec::new();
    for (i, set) in sets.iter().enumerate() {
        let b = resources::create_buffer(
            ctx,
            alloc,
            &format!("{name} {i} uniforms"),
            FRAME_UBO_SIZE,
            vk::BufferUsageFlags::UNIFORM_BUFFER,
            MemoryLocation::CpuToGpu,
        )?;
        let info = [vk::DescriptorBufferInfo { buffer: b.raw, offset: 0, range: FRAME_UBO_SIZE }];
        let w = vk::WriteDescriptorSet::default()
            .dst_set(*set)
            .dst_binding(0)
            .descriptor_type(vk::DescriptorType::UNIFORM_BUFFER)
            .buffer_info(&info);
        // SAFETY: the set is not yet used by any command buffer.
        unsafe { ctx.device.update_descriptor_sets(&[w], &[]) };
        ctx.set_name(*set, &format!("{name} {i} set"));
        ubos.push(b);
    }
    Ok(ubos)
}
