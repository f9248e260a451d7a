//! `refllab prefilter`: the bake's prefilter run on a cube made elsewhere, so
//! the one GPU chain can be timed and compared with the glTF-IBL-Sampler's.
//! It uploads level 0, records exactly what the bake records after its faces
//! (`prefilter::record_raw_chain` then `prefilter::record`), and reads the
//! chain back.

use std::time::Instant;

use ash::vk;
use gpu_allocator::vulkan::Allocator;

use super::bake::CUBE_FORMAT;
use super::context::Context;
use super::cube_io;
use super::error::{Check, GpuError};
use super::pass_util::timestamp_pool;
use super::prefilter::{Filters, gaussian_half_res, record, record_raw_chain};
use super::resources;
use super::scratch::Scratch;
use super::sync;
use super::upload::UploadBatch;
use crate::passes::bake::{CubeData, Prefilter, mip_count};

/// What a standalone prefilter cost.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PrefilterTimings {
    /// GPU time of the box chain and the filter passes, if timestamps exist.
    pub gpu_ms: Option<f64>,
    /// CPU wall time from recording to the fence (upload included, readback not).
    pub wall_ms: f64,
}

/// What a standalone prefilter runs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PrefilterOptions {
    pub filter: Prefilter,
    /// Filter the Gaussian's mip 0 at half resolution (what the bake does
    /// where [`gaussian_half_res`] allows); false filters it at full size.
    pub gaussian_half_res: bool,
}

impl PrefilterOptions {
    /// The bake's choices for a cube of face size `size`.
    pub fn for_size(filter: Prefilter, size: u32) -> Self {
        PrefilterOptions { filter, gaussian_half_res: gaussian_half_res(size) }
    }
}

/// Prefilter level 0 of `source` into a full chain (`refllab prefilter`):
/// the same passes as the bake's, on a cube made elsewhere.
pub fn prefilter_cube(ctx: &Context, source: &CubeData, opts: &PrefilterOptions) -> Result<(CubeData, PrefilterTimings), GpuError> {
    let max = ctx.limits().max_image_dimension_cube;
    if source.size > max {
        return Err(GpuError::Unsupported(format!("cubemap of {}² exceeds this device's maxImageDimensionCube {max}", source.size)));
    }
    let mut alloc = resources::new_allocator(ctx)?;
    let mut sc = Scratch::default();
    let result = run(ctx, &mut alloc, source, opts, &mut sc);
    sc.destroy(ctx, &mut alloc);
    result
}

fn run(
    ctx: &Context,
    alloc: &mut Allocator,
    source: &CubeData,
    opts: &PrefilterOptions,
    sc: &mut Scratch,
) -> Result<(CubeData, PrefilterTimings), GpuError> {
    let started = Instant::now();
    let (size, mips) = (source.size, mip_count(source.size));
    let t = vk::ImageUsageFlags::COLOR_ATTACHMENT | vk::ImageUsageFlags::SAMPLED;
    let raw = resources::create_cube(ctx, alloc, "prefilter source (raw)", CUBE_FORMAT, size, mips, t | vk::ImageUsageFlags::TRANSFER_DST)?;
    sc.images.push(raw);
    let out = resources::create_cube(ctx, alloc, "prefilter output", CUBE_FORMAT, size, mips, t | vk::ImageUsageFlags::TRANSFER_SRC)?;
    sc.images.push(out);
    let (raw_img, raw_view, out_img) = (sc.images[0].raw, sc.images[0].view, sc.images[1].raw);
    let bytes: Vec<u8> = (0..6)
        .flat_map(|f| source.face(0, f).iter())
        .flat_map(|p| p.iter().flat_map(|&c| crate::hdr::f32_to_half(c).to_le_bytes()))
        .collect();
    let queries = timestamp_pool(ctx, 2, "prefilter")?;
    sc.queries.push(queries);
    let mut batch = UploadBatch::begin(ctx)?;
    let cmd = batch.cmd;
    let staged = batch.stage_bytes(ctx, alloc, "prefilter source", &bytes)?;
    let level0 = sync::color_range(0, 1, 6);
    let to_dst = sync::image_barrier(
        raw_img,
        level0,
        vk::ImageLayout::UNDEFINED,
        vk::ImageLayout::TRANSFER_DST_OPTIMAL,
        vk::AccessFlags::empty(),
        vk::AccessFlags::TRANSFER_WRITE,
    );
    let to_sampled = sync::image_barrier(
        raw_img,
        level0,
        vk::ImageLayout::TRANSFER_DST_OPTIMAL,
        vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
        vk::AccessFlags::TRANSFER_WRITE,
        vk::AccessFlags::SHADER_READ,
    );
    let d = &ctx.device;
    let ts = ctx.timestamps;
    // SAFETY: cmd is recording; the staging buffer and both cubes live until
    // the batch's fence is waited (the batch and `sc` own them).
    unsafe {
        let (top, transfer) = (vk::PipelineStageFlags::TOP_OF_PIPE, vk::PipelineStageFlags::TRANSFER);
        d.cmd_pipeline_barrier(cmd, top, transfer, vk::DependencyFlags::empty(), &[], &[], &[to_dst]);
        d.cmd_copy_buffer_to_image(cmd, staged, raw_img, vk::ImageLayout::TRANSFER_DST_OPTIMAL, &cube_io::cube_regions(size, 1));
        let fragment = vk::PipelineStageFlags::FRAGMENT_SHADER;
        d.cmd_pipeline_barrier(cmd, transfer, fragment, vk::DependencyFlags::empty(), &[], &[], &[to_sampled]);
        if ts {
            d.cmd_reset_query_pool(cmd, queries, 0, 2);
            d.cmd_write_timestamp(cmd, vk::PipelineStageFlags::TOP_OF_PIPE, queries, 0);
        }
    }
    let filters = Filters::new(ctx, sc)?;
    record_raw_chain(ctx, cmd, sc, &filters, raw_img, size, mips)?;
    // A cube made elsewhere has no materials to claim levels: the linear schedule.
    let schedule = crate::reflect::lod_schedule::LodSchedule::linear(mips);
    record(ctx, alloc, cmd, sc, &filters, raw_view, out_img, size, mips, opts.filter, &schedule, opts.gaussian_half_res)?;
    if ts {
        // SAFETY: recording, outside a render pass.
        unsafe { d.cmd_write_timestamp(cmd, vk::PipelineStageFlags::BOTTOM_OF_PIPE, queries, 1) };
    }
    batch.finish(ctx, alloc)?;
    let mut timings = PrefilterTimings { gpu_ms: None, wall_ms: started.elapsed().as_secs_f64() * 1e3 };
    if ts {
        let mut t = [0u64; 2];
        // SAFETY: the batch's fence was waited, so both queries are written.
        unsafe { d.get_query_pool_results(queries, 0, &mut t, vk::QueryResultFlags::TYPE_64) }
            .check("vkGetQueryPoolResults", || "prefilter".into())?;
        let period = f64::from(ctx.limits().timestamp_period) / 1e6;
        timings.gpu_ms = Some((t[1].wrapping_sub(t[0]) & ctx.timestamp_mask()) as f64 * period);
    }
    let data = cube_io::read_image(ctx, alloc, out_img, size, mips)?;
    Ok((data, timings))
}
