//! The prefiltered mip chain of a probe cube, made on the GPU from a raw cube
//! (the bake's six faces, or an imported cube's level 0).
//!
//! Why it is shaped this way:
//! - Every filtered face of every mip is a render pass with one colour
//!   attachment and a full-screen triangle: no STORAGE usage and no
//!   compute, so Mali keeps the cube AFBC-compressed, and each face is a
//!   single tile-resident write with DONT_CARE load (every texel is
//!   written, nothing is read back from memory).
//! - The filters read a box-filtered chain of the raw cube (linear blits),
//!   never the raw level 0 alone: the Gaussian reads the level whose texel
//!   matches its ring spacing, GGX reads the level whose texel solid angle
//!   matches each sample's. Area samples instead of point taps is what keeps
//!   64 GGX samples free of fireflies.
//! - The Gaussian of mips 1.. reads the filtered mip above (CubeMapGen's
//!   cascade), so each source is a single-level view of the output cube.
//! - The same recording serves the bake at load and `refllab prefilter`,
//!   which runs it on a cube from elsewhere: one implementation to compare
//!   with the glTF-IBL-Sampler.

use std::time::Instant;

use ash::vk;
use gpu_allocator::vulkan::Allocator;

use super::bake::CUBE_FORMAT;
use super::context::Context;
use super::cube_io;
use super::error::{Check, GpuError};
use super::mesh_pipelines::entry;
use super::pass_util::{begin_pass, cube_sampler, framebuffer};
use super::pipeline::{self, PipelineDesc, binding};
use super::renderpass::create_render_pass;
use super::resources;
use super::scratch::Scratch;
use super::sync;
use super::upload::UploadBatch;
use crate::passes::bake::{CubeData, FACE_NAMES, Prefilter, filter_pass, gaussian_angles_deg, mip_count};
use crate::shaders;

/// Bytes of the filter's push constants (see `Immediates` in cube_filter.wgsl).
const PUSH_BYTES: u32 = 24;

/// Added to each GGX sample's source LOD (Křivánek and Colbert's choice is
/// +1). Measured against the exact integral on the built-in room (see the
/// README): +1 over-blurs badly at 64 samples (each sample averages a patch
/// of the source wider than its share of the lobe, spilling energy past
/// the lobe: up to 40% error at roughness 1); 0 halves that; −0.5 matches
/// the glTF-IBL-Sampler's 1024-sample error at 64 samples without the
/// noise that −1 starts to show at low roughness.
const GGX_LOD_BIAS: f32 = -0.5;

/// GGX samples for mip `m`: the base count up to mip 2, then doubling per
/// mip up to 1024. Rough mips are small (mip 5 of 256² is 8²), so their
/// samples are nearly free, and a wider lobe needs more of them for the
/// same noise.
pub(crate) fn ggx_samples(base: u32, m: u32) -> u32 {
    let scaled = u64::from(base) << m.saturating_sub(2).min(16);
    scaled.min(u64::from(base.max(1024))) as u32
}

/// Record the box-filtered chain of `raw`: level 0 must be TRANSFER_SRC with
/// its writes made available to transfers; levels 1.. may be undefined. After:
/// every level is SHADER_READ_ONLY.
pub(super) fn record_raw_chain(ctx: &Context, cmd: vk::CommandBuffer, raw: vk::Image, size: u32, mips: u32) {
    ctx.begin_label(cmd, "raw mip chain");
    if mips > 1 {
        let b = sync::image_barrier(
            raw,
            sync::color_range(1, mips - 1, 6),
            vk::ImageLayout::UNDEFINED,
            vk::ImageLayout::TRANSFER_DST_OPTIMAL,
            vk::AccessFlags::empty(),
            vk::AccessFlags::TRANSFER_WRITE,
        );
        // SAFETY: cmd is recording outside a render pass; levels 1.. hold nothing yet.
        unsafe {
            ctx.device.cmd_pipeline_barrier(
                cmd,
                vk::PipelineStageFlags::TOP_OF_PIPE,
                vk::PipelineStageFlags::TRANSFER,
                vk::DependencyFlags::empty(),
                &[],
                &[],
                &[b],
            )
        };
    }
    sync::record_mip_chain(&ctx.device, cmd, raw, (size, size), mips, 6);
    ctx.end_label(cmd);
}

/// Record the prefilter of every mip of `out` (a `size`² cube of `mips`
/// levels, any layout before) from `raw_view`, a cube view of the raw chain
/// in SHADER_READ_ONLY. After: every level of `out` is SHADER_READ_ONLY.
/// Objects it makes are parked in `sc`.
#[allow(clippy::too_many_arguments)]
pub(super) fn record(
    ctx: &Context,
    cmd: vk::CommandBuffer,
    sc: &mut Scratch,
    raw_view: vk::ImageView,
    out: vk::Image,
    size: u32,
    mips: u32,
    filter: Prefilter,
) -> Result<(), GpuError> {
    let d = &ctx.device;
    let frag = vk::ShaderStageFlags::FRAGMENT;
    let filter_rp = create_render_pass(ctx, &filter_pass())?;
    sc.render_passes.push(filter_rp);
    let source_layout = pipeline::set_layout(
        ctx,
        "prefilter source layout",
        &[binding(0, vk::DescriptorType::SAMPLED_IMAGE, frag), binding(1, vk::DescriptorType::SAMPLER, frag)],
    )?;
    sc.set_layouts.push(source_layout);
    // Source 0: the raw chain, every level; source 1 + m: the filtered mip m alone.
    let n_sources = mips + 1;
    let sizes = [
        vk::DescriptorPoolSize { ty: vk::DescriptorType::SAMPLED_IMAGE, descriptor_count: n_sources },
        vk::DescriptorPoolSize { ty: vk::DescriptorType::SAMPLER, descriptor_count: n_sources },
    ];
    let pi = vk::DescriptorPoolCreateInfo::default().max_sets(n_sources).pool_sizes(&sizes);
    // SAFETY: valid device.
    let pool = unsafe { d.create_descriptor_pool(&pi, None) }.check("vkCreateDescriptorPool", || "prefilter".into())?;
    sc.pools.push(pool);
    ctx.set_name(pool, "prefilter descriptor pool");
    let layouts = vec![source_layout; n_sources as usize];
    let ai = vk::DescriptorSetAllocateInfo::default().descriptor_pool(pool).set_layouts(&layouts);
    // SAFETY: the pool was sized for exactly these sets.
    let sets = unsafe { d.allocate_descriptor_sets(&ai) }.check("vkAllocateDescriptorSets", || "prefilter".into())?;
    let sampler = cube_sampler(ctx, "prefilter source sampler")?;
    sc.samplers.push(sampler);
    let mut source_views = vec![raw_view];
    for m in 0..mips {
        let v = resources::create_view(
            ctx,
            out,
            CUBE_FORMAT,
            vk::ImageViewType::CUBE,
            (m, 1),
            (0, 6),
            &format!("prefiltered mip {m} (source)"),
        )?;
        sc.views.push(v);
        source_views.push(v);
    }
    for (&set, &v) in sets.iter().zip(&source_views) {
        let img = [vk::DescriptorImageInfo {
            sampler: vk::Sampler::null(),
            image_view: v,
            image_layout: vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
        }];
        let smp = [vk::DescriptorImageInfo { sampler, image_view: vk::ImageView::null(), image_layout: vk::ImageLayout::UNDEFINED }];
        let w = [
            vk::WriteDescriptorSet::default()
                .dst_set(set)
                .dst_binding(0)
                .descriptor_type(vk::DescriptorType::SAMPLED_IMAGE)
                .image_info(&img),
            vk::WriteDescriptorSet::default().dst_set(set).dst_binding(1).descriptor_type(vk::DescriptorType::SAMPLER).image_info(&smp),
        ];
        // SAFETY: fresh set, not in use.
        unsafe { d.update_descriptor_sets(&w, &[]) };
    }
    let filter_pl = pipeline::pipeline_layout(ctx, "prefilter pipeline layout", &[source_layout], PUSH_BYTES, frag)?;
    sc.pipeline_layouts.push(filter_pl);
    let fm = pipeline::shader_module(ctx, &shaders::CUBE_FILTER)?;
    sc.modules.push(fm);
    let fs = match filter {
        Prefilter::Gaussian => "fs_gaussian",
        Prefilter::Ggx { .. } => "fs_ggx",
    };
    let filter_pipeline = pipeline::graphics_pipeline(
        ctx,
        &PipelineDesc {
            name: &format!("prefilter {fs}"),
            layout: filter_pl,
            render_pass: filter_rp,
            subpass: 0,
            vertex: (fm, entry("vs_fullscreen")?),
            fragment: (fm, entry(fs)?),
            samples: 1,
            mesh: None,
        },
    )?;
    sc.pipelines.push(filter_pipeline);

    ctx.begin_label(cmd, "probe prefilter");
    // SAFETY: cmd is recording outside a render pass; the pipeline and layout live in `sc`.
    unsafe { d.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::GRAPHICS, filter_pipeline) };
    let angles = gaussian_angles_deg(mips);
    let texel0 = std::f32::consts::FRAC_PI_2 / size as f32;
    for m in 0..mips {
        let extent_m = vk::Extent2D { width: (size >> m).max(1), height: (size >> m).max(1) };
        let (set, param, source_lod, samples) = match filter {
            Prefilter::Gaussian => {
                let angle = angles[m as usize].to_radians();
                if m == 0 {
                    // Area-sample the raw chain at the ring spacing (4 rings).
                    let lod = ((angle / 4.0) / texel0).log2().clamp(0.0, (mips - 1) as f32);
                    (sets[0], angle, lod, 0)
                } else {
                    (sets[m as usize], angle, 0.0, 0)
                }
            }
            Prefilter::Ggx { samples } => (sets[0], crate::reflect::lod_to_roughness(m as f32, mips), mips as f32, ggx_samples(samples, m)),
        };
        // SAFETY: as above; the set lives in the pool parked in `sc`.
        unsafe { d.cmd_bind_descriptor_sets(cmd, vk::PipelineBindPoint::GRAPHICS, filter_pl, 0, &[set], &[]) };
        for face in 0..6u32 {
            let name = FACE_NAMES[face as usize];
            let v = resources::create_view(
                ctx,
                out,
                CUBE_FORMAT,
                vk::ImageViewType::TYPE_2D,
                (m, 1),
                (face, 1),
                &format!("prefiltered mip {m} face {name}"),
            )?;
            sc.views.push(v);
            let fb = framebuffer(ctx, filter_rp, &[v], extent_m, &format!("prefilter mip {m} face {name}"))?;
            sc.framebuffers.push(fb);
            begin_pass(ctx, cmd, filter_rp, fb, extent_m, &[]);
            let mut pc = [0u8; PUSH_BYTES as usize];
            pc[0..4].copy_from_slice(&face.to_le_bytes());
            pc[4..8].copy_from_slice(&param.to_le_bytes());
            pc[8..12].copy_from_slice(&source_lod.to_le_bytes());
            pc[12..16].copy_from_slice(&(size as f32).to_le_bytes());
            pc[16..20].copy_from_slice(&samples.to_le_bytes());
            pc[20..24].copy_from_slice(&GGX_LOD_BIAS.to_le_bytes());
            // SAFETY: inside the pass begun above; the push range matches the layout.
            unsafe {
                d.cmd_push_constants(cmd, filter_pl, frag, 0, &pc);
                d.cmd_draw(cmd, 3, 1, 0, 0);
                d.cmd_end_render_pass(cmd);
            }
        }
    }
    ctx.end_label(cmd);
    Ok(())
}

/// What a standalone prefilter cost.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PrefilterTimings {
    /// GPU time of the box chain and the filter passes, if timestamps exist.
    pub gpu_ms: Option<f64>,
    /// CPU wall time from recording to the fence (upload included, readback not).
    pub wall_ms: f64,
}

/// Prefilter level 0 of `source` into a full chain (`refllab prefilter`):
/// the same passes as the bake's, on a cube made elsewhere.
pub fn prefilter_cube(ctx: &Context, source: &CubeData, filter: Prefilter) -> Result<(CubeData, PrefilterTimings), GpuError> {
    let max = ctx.limits().max_image_dimension_cube;
    if source.size > max {
        return Err(GpuError::Unsupported(format!("cubemap of {}² exceeds this device's maxImageDimensionCube {max}", source.size)));
    }
    let mut alloc = resources::new_allocator(ctx)?;
    let mut sc = Scratch::default();
    let result = run(ctx, &mut alloc, source, filter, &mut sc);
    sc.destroy(ctx, &mut alloc);
    result
}

fn run(
    ctx: &Context,
    alloc: &mut Allocator,
    source: &CubeData,
    filter: Prefilter,
    sc: &mut Scratch,
) -> Result<(CubeData, PrefilterTimings), GpuError> {
    let started = Instant::now();
    let (size, mips) = (source.size, mip_count(source.size));
    let t = vk::ImageUsageFlags::TRANSFER_SRC | vk::ImageUsageFlags::SAMPLED;
    let raw = resources::create_cube(ctx, alloc, "prefilter source (raw)", CUBE_FORMAT, size, mips, t | vk::ImageUsageFlags::TRANSFER_DST)?;
    sc.images.push(raw);
    let out = resources::create_cube(ctx, alloc, "prefilter output", CUBE_FORMAT, size, mips, t | vk::ImageUsageFlags::COLOR_ATTACHMENT)?;
    sc.images.push(out);
    let (raw_img, raw_view, out_img) = (sc.images[0].raw, sc.images[0].view, sc.images[1].raw);
    let bytes: Vec<u8> = (0..6)
        .flat_map(|f| source.face(0, f).iter())
        .flat_map(|p| p.iter().flat_map(|&c| crate::hdr::f32_to_half(c).to_le_bytes()))
        .collect();
    let qi = vk::QueryPoolCreateInfo::default().query_type(vk::QueryType::TIMESTAMP).query_count(2);
    // SAFETY: valid device.
    let queries = unsafe { ctx.device.create_query_pool(&qi, None) }.check("vkCreateQueryPool", || "prefilter timestamps".into())?;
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
    let to_src = sync::image_barrier(
        raw_img,
        level0,
        vk::ImageLayout::TRANSFER_DST_OPTIMAL,
        vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
        vk::AccessFlags::TRANSFER_WRITE,
        vk::AccessFlags::TRANSFER_READ,
    );
    let region = vk::BufferImageCopy::default()
        .image_subresource(vk::ImageSubresourceLayers {
            aspect_mask: vk::ImageAspectFlags::COLOR,
            mip_level: 0,
            base_array_layer: 0,
            layer_count: 6,
        })
        .image_extent(vk::Extent3D { width: size, height: size, depth: 1 });
    let d = &ctx.device;
    let ts = ctx.timestamps;
    // SAFETY: cmd is recording; the staging buffer and both cubes live until
    // the batch's fence is waited (the batch and `sc` own them).
    unsafe {
        let (top, transfer) = (vk::PipelineStageFlags::TOP_OF_PIPE, vk::PipelineStageFlags::TRANSFER);
        d.cmd_pipeline_barrier(cmd, top, transfer, vk::DependencyFlags::empty(), &[], &[], &[to_dst]);
        d.cmd_copy_buffer_to_image(cmd, staged, raw_img, vk::ImageLayout::TRANSFER_DST_OPTIMAL, &[region]);
        d.cmd_pipeline_barrier(cmd, transfer, transfer, vk::DependencyFlags::empty(), &[], &[], &[to_src]);
        if ts {
            d.cmd_reset_query_pool(cmd, queries, 0, 2);
            d.cmd_write_timestamp(cmd, vk::PipelineStageFlags::TOP_OF_PIPE, queries, 0);
        }
    }
    record_raw_chain(ctx, cmd, raw_img, size, mips);
    record(ctx, cmd, sc, raw_view, out_img, size, mips, filter)?;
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
