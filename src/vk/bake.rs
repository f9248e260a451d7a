//! The probe bake at load: six faces of static geometry into an HDR cube,
//! a box-filtered chain of that raw bake, then the prefiltered chain.
//!
//! Everything is render passes into colour attachments (no STORAGE usage,
//! no compute), so on Mali the cubes stay AFBC-compressible, and the whole
//! bake is one command buffer submitted once at load (the only fence wait is
//! at load, not in the frame loop). GPU timestamps at pass-group boundaries
//! split the time into faces and prefilter.
//!
//! The raw cube exists only during the bake: the Gaussian filter of mip 0
//! and every GGX sample read its box-filtered levels (area samples instead
//! of point taps that alias), and it is destroyed once the fence says the
//! bake is done.

use std::time::Instant;

use ash::vk;
use gpu_allocator::vulkan::Allocator;

use super::context::Context;
use super::draw::ProbeBinding;
use super::error::{Check, GpuError};
use super::pass_util::timestamp_pool;
use super::renderpass::create_render_pass;
use super::resources::{self, Image, ImageDesc};
use super::scene_gpu::GpuScene;
use super::scratch::Scratch;
use super::upload::UploadBatch;
use crate::passes::bake::{FACE_NAMES, Prefilter, bake_pass, mip_count};
use crate::passes::forward::ReflectionMode;
use crate::reflect::Probe;
use crate::reflect::lod_schedule::LodSchedule;
use crate::scene::Scene;

pub use super::bake_faces::face_camera;
use super::bake_faces::{BakeDraws, BoundDraws, FaceSets, bake_pipelines, face_sets, record_faces, record_pass};

pub const CUBE_FORMAT: vk::Format = vk::Format::R16G16B16A16_SFLOAT;

#[derive(Clone, Debug, PartialEq)]
pub struct BakeSettings {
    pub size: u32,
    pub prefilter: Prefilter,
    /// An intermediate bounce: return the raw bake with its box-filtered
    /// chain and skip the prefilter. The cube is only the environment of the
    /// next bake pass, where second-order light through a box filter instead
    /// of the lobe costs little accuracy, and the prefilter is most of a
    /// bake's time (bounces then cost about a third of a bake each, not a
    /// whole one).
    pub raw_only: bool,
    /// The roughness each GGX level holds (`reflect::lod_schedule`).
    pub schedule: LodSchedule,
}

/// Where the bake's time went (GPU timestamps; CPU wall time of the submit).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BakeTimings {
    pub faces_ms: Option<f64>,
    pub prefilter_ms: Option<f64>,
    pub wall_ms: f64,
}

impl BakeTimings {
    /// Add another bake's times (a bounce of the same probe).
    pub fn add(&mut self, o: &BakeTimings) {
        let sum = |a: Option<f64>, b: Option<f64>| match (a, b) {
            (Some(a), Some(b)) => Some(a + b),
            (a, b) => a.or(b),
        };
        self.faces_ms = sum(self.faces_ms, o.faces_ms);
        self.prefilter_ms = sum(self.prefilter_ms, o.prefilter_ms);
        self.wall_ms += o.wall_ms;
    }
}

/// A baked, prefiltered probe cube.
pub struct BakedProbe {
    pub cube: Image,
    pub size: u32,
    pub mips: u32,
    pub probe: Probe,
    pub timings: BakeTimings,
    /// The roughness each level holds: what a draw's LOD is computed from.
    pub schedule: LodSchedule,
}

/// What a later bounce of the bake reflects: the previous bounce's cubes,
/// bound as the forward pass binds them (set 2, one set per probe pair).
/// Without it (the first bounce) the bake draws with reflections off, so a
/// metal or mirror surface shows only its direct light: black, where the
/// scene has only emissive light.
pub struct BakeEnv<'a> {
    pub layout: vk::DescriptorSetLayout,
    pub binding: ProbeBinding<'a>,
    pub mode: ReflectionMode,
    pub two_probes: bool,
    /// Which instances take the contained variant (as in the frame).
    pub contained: &'a dyn Fn(usize, &glam::Mat4) -> bool,
}

/// Bake `probe` from the static geometry of `scene`, reflecting `env` when given.
pub fn bake_probe(
    ctx: &Context,
    alloc: &mut Allocator,
    gpu: &GpuScene,
    scene: &Scene,
    probe: &Probe,
    settings: &BakeSettings,
    env: Option<&BakeEnv<'_>>,
) -> Result<BakedProbe, GpuError> {
    let max = ctx.limits().max_image_dimension_cube;
    if settings.size > max {
        return Err(GpuError::Unsupported(format!("probe size {} exceeds this device's maxImageDimensionCube {max}", settings.size)));
    }
    let mut scratch = Scratch::default();
    let result = record_and_run(ctx, alloc, gpu, scene, probe, settings, env, &mut scratch);
    scratch.destroy(ctx, alloc);
    result
}

/// The cubes and depth of one bake, parked in `sc` (prefiltered output at
/// index 0, raw bake at 1, depth at 2) so a failure frees them too.
fn bake_images(ctx: &Context, alloc: &mut Allocator, size: u32, mips: u32, layers: u32, sc: &mut Scratch) -> Result<(), GpuError> {
    let cube_usage = vk::ImageUsageFlags::COLOR_ATTACHMENT | vk::ImageUsageFlags::SAMPLED | vk::ImageUsageFlags::TRANSFER_SRC;
    let out = resources::create_cube(ctx, alloc, "probe cube (prefiltered)", CUBE_FORMAT, size, mips, cube_usage)?;
    sc.images.push(out);
    // Only rendered and sampled (no transfers): Mali keeps it compressed.
    let raw_usage = vk::ImageUsageFlags::COLOR_ATTACHMENT | vk::ImageUsageFlags::SAMPLED;
    let raw = resources::create_cube(ctx, alloc, "probe cube (raw bake)", CUBE_FORMAT, size, mips, raw_usage)?;
    sc.images.push(raw);
    let depth = resources::create_image(
        ctx,
        alloc,
        &ImageDesc {
            name: "probe bake depth",
            format: vk::Format::D32_SFLOAT,
            extent: vk::Extent2D { width: size, height: size },
            mip_levels: 1,
            samples: 1,
            usage: vk::ImageUsageFlags::DEPTH_STENCIL_ATTACHMENT | vk::ImageUsageFlags::TRANSIENT_ATTACHMENT,
            aspect: vk::ImageAspectFlags::DEPTH,
            lazy: true,
            layers,
        },
    )?;
    sc.images.push(depth);
    Ok(())
}

/// The bake's three timestamps as faces and prefilter time. Without
/// multiview the faces ran in their own submissions, so their time is the
/// CPU wall time of those (GPU-bound) submits plus the GPU time up to the raw chain's end.
fn read_timings(ctx: &Context, queries: vk::QueryPool, faces_wall_ms: Option<f64>, timings: &mut BakeTimings) -> Result<(), GpuError> {
    let mut t = [0u64; 3];
    // SAFETY: the batch's fence was waited, so all three queries are written.
    unsafe { ctx.device.get_query_pool_results(queries, 0, &mut t, vk::QueryResultFlags::TYPE_64) }
        .check("vkGetQueryPoolResults", || "probe bake".into())?;
    let period = f64::from(ctx.limits().timestamp_period) / 1e6;
    let mask = ctx.timestamp_mask();
    let gpu_faces = (t[1].wrapping_sub(t[0]) & mask) as f64 * period;
    timings.faces_ms = Some(faces_wall_ms.unwrap_or(0.0) + gpu_faces);
    log::debug!("probe bake: faces wall {faces_wall_ms:?} ms, then GPU {gpu_faces:.2} ms (multiview faces and the raw chain)");
    timings.prefilter_ms = Some((t[2].wrapping_sub(t[1]) & mask) as f64 * period);
    Ok(())
}

#[allow(clippy::too_many_arguments)]
fn record_and_run(
    ctx: &Context,
    alloc: &mut Allocator,
    gpu: &GpuScene,
    scene: &Scene,
    probe: &Probe,
    settings: &BakeSettings,
    env: Option<&BakeEnv<'_>>,
    sc: &mut Scratch,
) -> Result<BakedProbe, GpuError> {
    let started = Instant::now();
    let size = settings.size;
    let mips = mip_count(size);
    let d = &ctx.device;
    // Multiview where it works (see Context::multiview_bake); otherwise one
    // pass per face, each in its own command buffer. Bounces after the first
    // reflect, and the reflection variants have no multiview twin: per face.
    let multiview = ctx.multiview_bake() && env.is_none();
    bake_images(ctx, alloc, size, mips, if multiview { 6 } else { 1 }, sc)?;
    let (out_raw, raw_img, depth_view) = (sc.images[0].raw, sc.images[1].raw, sc.images[2].view);
    let raw_cube_view = sc.images[1].view;
    let bake_rp = create_render_pass(ctx, &bake_pass(if multiview { 6 } else { 1 }))?;
    sc.render_passes.push(bake_rp);
    let FaceSets { layout: frame_layout, sets } = face_sets(ctx, alloc, scene, probe, sc)?;
    let BakeDraws { layout: mesh_pl, draws, pipelines } = bake_pipelines(ctx, gpu, scene, (frame_layout, bake_rp, multiview), env, sc)?;
    let probes = env.map(|e| e.binding);
    // Start, after the faces and raw chain, after the prefilter.
    let queries = timestamp_pool(ctx, 3, "probe bake")?;
    sc.queries.push(queries);
    let bound = BoundDraws { layout: mesh_pl, pipelines: &pipelines, draws: &draws, sets: &sets, probes };
    let faces_wall_ms = if multiview { None } else { Some(record_faces(ctx, alloc, gpu, scene, (bake_rp, depth_view), &bound, size, sc)?) };
    let batch = UploadBatch::begin(ctx)?;
    let cmd = batch.cmd;
    let ts = ctx.timestamps;
    // SAFETY: cmd is recording (UploadBatch::begin); every object used is kept
    // alive in `sc` or the returned cube until the batch's fence is waited.
    unsafe {
        if ts {
            d.cmd_reset_query_pool(cmd, queries, 0, 3);
            d.cmd_write_timestamp(cmd, vk::PipelineStageFlags::TOP_OF_PIPE, queries, 0);
        }
        ctx.begin_label(cmd, "probe bake");
    }
    if multiview {
        // One multiview pass: view i renders layer i (face FACE_NAMES[i]).
        let name = format!("faces {}", FACE_NAMES.join(" "));
        record_pass(ctx, cmd, gpu, scene, (bake_rp, depth_view), &bound, size, (0, 6), &name, sc)?;
    }
    ctx.end_label(cmd);
    // Box-filtered chain of the raw bake (read by the filters' LOD choice).
    // Mip 0 is already SHADER_READ_ONLY: the bake pass's final layout, with
    // its dependency to fragment-shader reads.
    let filters = super::prefilter::Filters::new(ctx, sc)?;
    super::prefilter::record_raw_chain(ctx, cmd, sc, &filters, raw_img, size, mips)?;
    if ts {
        // SAFETY: recording, outside a render pass.
        unsafe { d.cmd_write_timestamp(cmd, vk::PipelineStageFlags::BOTTOM_OF_PIPE, queries, 1) };
    }
    if !settings.raw_only {
        super::prefilter::record(
            ctx,
            alloc,
            cmd,
            sc,
            &filters,
            raw_cube_view,
            out_raw,
            size,
            mips,
            settings.prefilter,
            &settings.schedule,
            super::prefilter::gaussian_half_res(size),
        )?;
    }
    if ts {
        // SAFETY: as above.
        unsafe { d.cmd_write_timestamp(cmd, vk::PipelineStageFlags::BOTTOM_OF_PIPE, queries, 2) };
    }
    batch.finish(ctx, alloc)?;
    let mut timings = BakeTimings { wall_ms: started.elapsed().as_secs_f64() * 1e3, ..Default::default() };
    if ts {
        read_timings(ctx, queries, faces_wall_ms, &mut timings)?;
    }
    log_bake(probe, settings, mips, &timings);
    // The prefiltered cube, or for an intermediate bounce the raw one (its
    // whole chain is SHADER_READ_ONLY after record_raw_chain).
    let cube = sc.images.remove(if settings.raw_only { 1 } else { 0 });
    Ok(BakedProbe { cube, size, mips, probe: probe.clone(), timings, schedule: settings.schedule.clone() })
}

fn log_bake(probe: &Probe, settings: &BakeSettings, mips: u32, timings: &BakeTimings) {
    let ms = |v: Option<f64>| v.map(|v| format!("{v:.2}")).unwrap_or("n/a".into());
    log::info!(
        "probe bake{}: {}² × 6 faces, {mips} mips, {:?} prefilter: faces {} ms, prefilter {} ms, {:.1} ms wall",
        probe.node.as_deref().map(|n| format!(" {n}")).unwrap_or_default(),
        settings.size,
        settings.prefilter,
        ms(timings.faces_ms),
        ms(timings.prefilter_ms),
        timings.wall_ms
    );
}
