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

use crate::passes::desc::RenderPassDesc;
use crate::passes::forward::{ForwardAttachments, ForwardConfig, MeshVariant, PipelineKey, ReflectionMode, draw_list};
use crate::passes::graph::FrameGraph;
use crate::reflect::planar_reach::PlanarReach;
use crate::render::RenderSettings;
use crate::scene::Scene;
use crate::vk::context::Context;
use crate::vk::draw::FRAME_UBO_SIZE;
use crate::vk::error::GpuError;
use crate::vk::frame::{self, DeletionQueue, FRAMES_IN_FLIGHT, FrameSlot};
use crate::vk::mesh_pipelines::MeshTarget;
use crate::vk::probes::ProbeResources;
use crate::vk::resources::{self, Buffer};
use crate::vk::scene_gpu::GpuScene;
use crate::vk::swapchain::Swapchain;
use crate::vk::targets::{self, Targets};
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
mod setup;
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
    /// Per slot: where its last frame's planar reflection could show (None:
    /// it recorded no planar pass; `reflect::planar_reach`).
    planar_reach: Vec<Option<PlanarReach>>,
    /// Planar-image texels rendered and frames planned so far (the bandwidth
    /// model's share of the image, `planar_share`).
    planar_texels: (u64, u64),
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
    /// Per slot: samples passing the depth test (the shaded fragments), where supported.
    shaded_queries: Vec<vk::QueryPool>,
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
    /// Record every pass without its draws (`render_frames_without_draws`).
    without_draws: bool,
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
        let srgb_in_shader = setup::srgb_in_shader(ctx, settings)?;
        let (config, hdr_format, depth_format) = setup::choose_config(ctx, scene, settings, present, srgb_in_shader)?;
        let gpu_scene = GpuScene::upload(ctx, &mut alloc, scene, srgb_in_shader)?;
        let extent = vk::Extent2D { width: settings.width, height: settings.height };
        let nothing_static = draw_list(scene, 0.0, &|_, _| false).iter().all(|d| scene.instances[d.instance].is_dynamic());
        let has_probe = !nothing_static && settings.reflections != ReflectionMode::Off;
        let setup::FrameShape { desc, idx, readback_desc, graph, render_pass, readback_pass, targets } =
            setup::frame_shape(ctx, &mut alloc, &config, has_probe, extent, present)?;

        let (frame_layout, tonemap_layout) = setup::frame_set_layouts(ctx)?;
        // Reflections: bake the probe now, at load, and describe it to the shader.
        let probe = setup::probe(ctx, &mut alloc, &gpu_scene, scene, settings, nothing_static)?;
        let reflector = planar::choose(scene, settings, probe.is_some());
        let cube_targets = dyncube::choose(scene, settings, probe.is_some(), probe.as_ref().is_some_and(|p| p.two_probes));
        let sample_layout = planar::dynamic_set_layout(ctx, reflector.is_some(), cube_targets.is_some())?;
        let mesh_sets = [Some(frame_layout), Some(gpu_scene.material_layout), probe.as_ref().map(|p| p.layout), sample_layout];
        let (mesh_pl, tonemap_pl, mesh_set_layouts) = setup::pipeline_layouts(ctx, &mesh_sets, tonemap_layout)?;
        let (keys, dynamic_keys) = setup::pipeline_keys(scene, probe.as_ref(), reflector.as_ref(), cube_targets.as_ref());
        let variant = setup::mesh_variant(ctx, scene, settings, probe.as_ref(), &config);
        let target = MeshTarget { name: "mesh", layout: mesh_pl, render_pass, samples: settings.msaa, variant };
        let (mut modules, pipelines, tonemap_pipeline) = setup::pipelines(ctx, keys, &target, &config, tonemap_pl, present)?;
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
        let chosen = dyncube::DynamicChoice { reflector, cube_targets, set_layout: sample_layout };
        let (planar, cube, dynamic_graphs) =
            dyncube::build_dynamic(ctx, &mut alloc, scene, settings, chosen, &planar_setup, probe.as_ref(), &mut modules)?;
        setup::log_modules(&modules, &pipelines, tonemap_pipeline.is_some(), &config, variant.flat_constants);
        setup::log_srgb(gpu_scene.linear10_textures, config.shader_encodes_output());

        let (pool, frame_sets, tonemap_set) = setup::frame_descriptors(ctx, frame_layout, tonemap_layout)?;
        let tonemap_set = idx.hdr_resolved.map(|hdr| write_input_set(ctx, tonemap_set, targets.images[hdr].view));
        let frame_ubos = frame_uniform_buffers(ctx, &mut alloc, &frame_sets, "frame")?;

        let slots = frame::create_slots(ctx)?;
        // A pair per step of the fullest frame, at its render-pass boundaries.
        let steps = dynamic_graphs.iter().flatten().map(|g| g.steps.len()).max().unwrap_or(0).max(graph.steps.len());
        let [queries, stats_queries, shaded_queries] = setup::frame_queries(ctx, steps)?;
        setup::log_forward(extent, settings.msaa, (hdr_format, depth_format), pipelines.len());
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
            planar_reach: vec![None; FRAMES_IN_FLIGHT],
            planar_texels: (0, 0),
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
            shaded_queries,
            garbage: DeletionQueue::default(),
            frame: 0,
            settings: settings.clone(),
            probe,
            mesh_variant: variant,
            mesh_set_layouts,
            origin: scene.shading_origin(),
            present_generation: present.map_or(0, |sc| sc.generation()),
            quarter_turns: present.map_or(settings.quarter_turns % 4, |sc| sc.quarter_turns()),
            wireframe: None,
            view_proj: glam::Mat4::IDENTITY,
            without_draws: false,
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
