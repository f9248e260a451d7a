//! Moving probe cubes between the GPU and the host: `refllab bake`'s export
//! (every face of every mip read back) and `--cubemap`'s import (a cube made
//! elsewhere uploaded in place of a bake).

use std::time::Instant;

use ash::vk;
use gpu_allocator::MemoryLocation;
use gpu_allocator::vulkan::Allocator;

use super::bake::{BakeTimings, BakedProbe, CUBE_FORMAT};
use super::context::Context;
use super::error::GpuError;
use super::resources;
use super::sync;
use super::upload::UploadBatch;
use crate::passes::bake::CubeData;
use crate::reflect::Probe;

/// One copy region per mip of a `size`² six-layer RGBA16F cube, packed
/// level after level in a buffer (each level's six faces in layer order):
/// the layout of the readback, of an imported cube and of a prefilter source.
pub(super) fn cube_regions(size: u32, mips: u32) -> Vec<vk::BufferImageCopy> {
    let mut offset = 0u64;
    (0..mips)
        .map(|m| {
            let n = (size >> m).max(1);
            let r = vk::BufferImageCopy::default()
                .buffer_offset(offset)
                .image_subresource(vk::ImageSubresourceLayers {
                    aspect_mask: vk::ImageAspectFlags::COLOR,
                    mip_level: m,
                    base_array_layer: 0,
                    layer_count: 6,
                })
                .image_extent(vk::Extent3D { width: n, height: n, depth: 1 });
            offset += u64::from(n) * u64::from(n) * 8 * 6;
            r
        })
        .collect()
}

/// Copy every face of every mip of a baked cube to the host.
pub fn read_cube(ctx: &Context, alloc: &mut Allocator, probe: &BakedProbe) -> Result<CubeData, GpuError> {
    read_image(ctx, alloc, probe.cube.raw, probe.size, probe.mips)
}

/// Copy every face of every mip of a `size`² RGBA16F cube in SHADER_READ_ONLY
/// (left in that layout) to the host.
pub(super) fn read_image(ctx: &Context, alloc: &mut Allocator, image: vk::Image, size: u32, mips: u32) -> Result<CubeData, GpuError> {
    let level_bytes = |m: u32| u64::from((size >> m).max(1)).pow(2) * 8 * 6;
    let total: u64 = (0..mips).map(level_bytes).sum();
    let buf = resources::create_buffer(ctx, alloc, "probe readback", total, vk::BufferUsageFlags::TRANSFER_DST, MemoryLocation::GpuToCpu)?;
    let batch = UploadBatch::begin(ctx)?;
    let cmd = batch.cmd;
    let range = sync::color_range(0, mips, 6);
    let barrier = |old, new, src, dst| sync::image_barrier(image, range, old, new, src, dst);
    let d = &ctx.device;
    // SAFETY: cmd is recording; the cube is idle (its bake was waited) and is
    // returned to SHADER_READ_ONLY before the batch ends.
    unsafe {
        d.cmd_pipeline_barrier(
            cmd,
            vk::PipelineStageFlags::FRAGMENT_SHADER,
            vk::PipelineStageFlags::TRANSFER,
            vk::DependencyFlags::empty(),
            &[],
            &[],
            &[barrier(
                vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
                vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
                vk::AccessFlags::SHADER_READ,
                vk::AccessFlags::TRANSFER_READ,
            )],
        );
        let regions = cube_regions(size, mips);
        d.cmd_copy_image_to_buffer(cmd, image, vk::ImageLayout::TRANSFER_SRC_OPTIMAL, buf.raw, &regions);
        d.cmd_pipeline_barrier(
            cmd,
            vk::PipelineStageFlags::TRANSFER,
            vk::PipelineStageFlags::FRAGMENT_SHADER | vk::PipelineStageFlags::HOST,
            vk::DependencyFlags::empty(),
            &[vk::MemoryBarrier::default().src_access_mask(vk::AccessFlags::TRANSFER_WRITE).dst_access_mask(vk::AccessFlags::HOST_READ)],
            &[],
            &[barrier(
                vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
                vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
                vk::AccessFlags::empty(),
                vk::AccessFlags::SHADER_READ,
            )],
        );
    }
    let done = batch.finish(ctx, alloc);
    let bytes = buf.mapped().map(|b| b.to_vec()).unwrap_or_default();
    resources::destroy_buffer(ctx, alloc, buf);
    done?;
    let mut faces = Vec::with_capacity(6 * mips as usize);
    let mut at = 0usize;
    for m in 0..mips {
        let n = (size >> m).max(1) as usize;
        for _ in 0..6 {
            let face: Vec<[f32; 4]> = bytes[at..at + n * n * 8]
                .chunks_exact(8)
                .map(|c| {
                    let h = |i: usize| crate::hdr::half_to_f32(u16::from_le_bytes([c[i], c[i + 1]]));
                    [h(0), h(2), h(4), h(6)]
                })
                .collect();
            at += n * n * 8;
            faces.push(face);
        }
    }
    Ok(CubeData { size, mips, faces })
}

/// Upload a cubemap made elsewhere (`--cubemap`) as the probe's cube.
pub fn upload_cube(ctx: &Context, alloc: &mut Allocator, data: &CubeData, probe: &Probe) -> Result<BakedProbe, GpuError> {
    let max = ctx.limits().max_image_dimension_cube;
    if data.size > max {
        return Err(GpuError::Unsupported(format!("cubemap of {}² exceeds this device's maxImageDimensionCube {max}", data.size)));
    }
    let started = Instant::now();
    let usage = vk::ImageUsageFlags::SAMPLED | vk::ImageUsageFlags::TRANSFER_DST | vk::ImageUsageFlags::TRANSFER_SRC;
    let cube = resources::create_cube(ctx, alloc, "probe cube (imported)", CUBE_FORMAT, data.size, data.mips, usage)?;
    let bytes: Vec<u8> =
        data.faces.iter().flatten().flat_map(|p| p.iter().flat_map(|&c| crate::hdr::f32_to_half(c).to_le_bytes())).collect();
    let mut batch = UploadBatch::begin(ctx)?;
    let staged = batch.stage_bytes(ctx, alloc, "imported cube", &bytes);
    let src = match staged {
        Ok(b) => b,
        Err(e) => {
            resources::destroy_image(ctx, alloc, cube);
            return Err(e);
        }
    };
    let range = sync::color_range(0, data.mips, 6);
    let barrier = |old, new, src, dst| sync::image_barrier(cube.raw, range, old, new, src, dst);
    let regions = cube_regions(data.size, data.mips);
    let d = &ctx.device;
    // SAFETY: recording; the cube and staging buffer live until finish() waits.
    unsafe {
        d.cmd_pipeline_barrier(
            batch.cmd,
            vk::PipelineStageFlags::TOP_OF_PIPE,
            vk::PipelineStageFlags::TRANSFER,
            vk::DependencyFlags::empty(),
            &[],
            &[],
            &[barrier(
                vk::ImageLayout::UNDEFINED,
                vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                vk::AccessFlags::empty(),
                vk::AccessFlags::TRANSFER_WRITE,
            )],
        );
        d.cmd_copy_buffer_to_image(batch.cmd, src, cube.raw, vk::ImageLayout::TRANSFER_DST_OPTIMAL, &regions);
        d.cmd_pipeline_barrier(
            batch.cmd,
            vk::PipelineStageFlags::TRANSFER,
            vk::PipelineStageFlags::FRAGMENT_SHADER,
            vk::DependencyFlags::empty(),
            &[],
            &[],
            &[barrier(
                vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
                vk::AccessFlags::TRANSFER_WRITE,
                vk::AccessFlags::SHADER_READ,
            )],
        );
    }
    if let Err(e) = batch.finish(ctx, alloc) {
        resources::destroy_image(ctx, alloc, cube);
        return Err(e);
    }
    let timings = BakeTimings { wall_ms: started.elapsed().as_secs_f64() * 1e3, ..Default::default() };
    log::info!("probe cube imported: {}² × 6, {} mips, {:.1} ms", data.size, data.mips, timings.wall_ms);
    // Made elsewhere (CubeMapGen, an IBL sampler): the linear mapping.
    let schedule = crate::reflect::lod_schedule::LodSchedule::linear(data.mips);
    Ok(BakedProbe { cube, size: data.size, mips: data.mips, probe: probe.clone(), timings, schedule })
}
