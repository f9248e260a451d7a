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
//! - The same recording serves the bake at load and `refllab prefilter`
//!   (`prefilter_cube`), which runs it on a cube from elsewhere: one
//!   implementation to compare with the glTF-IBL-Sampler.

use ash::vk;
use gpu_allocator::vulkan::Allocator;

use super::bake::CUBE_FORMAT;
use super::context::Context;
use super::error::{Check, GpuError};
use super::mesh_pipelines::entry;
use super::pass_util::{begin_pass, cube_sampler, framebuffer};
use super::pipeline::{self, PipelineDesc, binding};
use super::renderpass::create_render_pass;
use super::resources;
use super::scratch::Scratch;
use crate::passes::bake::{FACE_NAMES, Prefilter, filter_pass, gaussian_angles_deg};
use crate::reflect::lod_schedule::LodSchedule;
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

/// Whether the Gaussian's mip 0 is filtered at half resolution: when its σ
/// (4°) spans at least four texels of the half-resolution face, bilinear
/// upsampling of the result is exact to well under 1% (the interpolation
/// error of a Gaussian sampled at spacing h is about (h/σ)²/8 of its
/// curvature), and the filter's taps drop to a quarter.
pub fn gaussian_half_res(size: u32) -> bool {
    let half_texel_deg = 90.0 / (size / 2).max(1) as f32;
    size >= 8 && 4.0 / half_texel_deg >= 4.0
}

/// GGX samples for mip `m`: the base count up to mip 2, then doubling per
/// mip up to 1024. Rough mips are small (mip 5 of 256² is 8²), so their
/// samples are nearly free, and a wider lobe needs more of them for the
/// same noise.
pub(crate) fn ggx_samples(base: u32, m: u32) -> u32 {
    let scaled = u64::from(base) << m.saturating_sub(2).min(16);
    scaled.min(u64::from(base.max(1024))) as u32
}

/// The filters' shared objects: the pass, the source set layout, the
/// pipeline layout, the shader module and the sampler.
pub(super) struct Filters {
    render_pass: vk::RenderPass,
    source_layout: vk::DescriptorSetLayout,
    layout: vk::PipelineLayout,
    module: vk::ShaderModule,
    sampler: vk::Sampler,
}

impl Filters {
    pub fn new(ctx: &Context, sc: &mut Scratch) -> Result<Filters, GpuError> {
        let frag = vk::ShaderStageFlags::FRAGMENT;
        let render_pass = create_render_pass(ctx, &filter_pass())?;
        sc.render_passes.push(render_pass);
        let source_layout = pipeline::set_layout(
            ctx,
            "prefilter source layout",
            &[binding(0, vk::DescriptorType::SAMPLED_IMAGE, frag), binding(1, vk::DescriptorType::SAMPLER, frag)],
        )?;
        sc.set_layouts.push(source_layout);
        let layout = pipeline::pipeline_layout(ctx, "prefilter pipeline layout", &[source_layout], PUSH_BYTES, frag)?;
        sc.pipeline_layouts.push(layout);
        let module = pipeline::shader_module(ctx, &shaders::CUBE_FILTER)?;
        sc.modules.push(module);
        let sampler = cube_sampler(ctx, "prefilter source sampler")?;
        sc.samplers.push(sampler);
        Ok(Filters { render_pass, source_layout, layout, module, sampler })
    }

    fn pipeline(&self, ctx: &Context, sc: &mut Scratch, fs: &str) -> Result<vk::Pipeline, GpuError> {
        let p = pipeline::graphics_pipeline(
            ctx,
            &PipelineDesc {
                name: &format!("prefilter {fs}"),
                layout: self.layout,
                render_pass: self.render_pass,
                subpass: 0,
                vertex: (self.module, entry("vs_fullscreen")?),
                fragment: (self.module, entry(fs)?),
                samples: 1,
                mesh: None,
            },
        )?;
        sc.pipelines.push(p);
        Ok(p)
    }

    /// One source set per view (a sampled cube view and the sampler).
    fn source_sets(
        &self,
        ctx: &Context,
        sc: &mut Scratch,
        views: &[vk::ImageView],
        name: &str,
    ) -> Result<Vec<vk::DescriptorSet>, GpuError> {
        let d = &ctx.device;
        let n = views.len() as u32;
        let sizes = [
            vk::DescriptorPoolSize { ty: vk::DescriptorType::SAMPLED_IMAGE, descriptor_count: n },
            vk::DescriptorPoolSize { ty: vk::DescriptorType::SAMPLER, descriptor_count: n },
        ];
        let pi = vk::DescriptorPoolCreateInfo::default().max_sets(n).pool_sizes(&sizes);
        // SAFETY: valid device.
        let pool = unsafe { d.create_descriptor_pool(&pi, None) }.check("vkCreateDescriptorPool", || name.into())?;
        sc.pools.push(pool);
        ctx.set_name(pool, name);
        let layouts = vec![self.source_layout; views.len()];
        let ai = vk::DescriptorSetAllocateInfo::default().descriptor_pool(pool).set_layouts(&layouts);
        // SAFETY: the pool was sized for exactly these sets.
        let sets = unsafe { d.allocate_descriptor_sets(&ai) }.check("vkAllocateDescriptorSets", || name.into())?;
        for (&set, &v) in sets.iter().zip(views) {
            let img = [vk::DescriptorImageInfo {
                sampler: vk::Sampler::null(),
                image_view: v,
                image_layout: vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
            }];
            let smp = [vk::DescriptorImageInfo {
                sampler: self.sampler,
                image_view: vk::ImageView::null(),
                image_layout: vk::ImageLayout::UNDEFINED,
            }];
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
        Ok(sets)
    }

    /// One face of one level: a pass over `image`'s (mip, face) drawing a
    /// full-screen triangle with `pc` pushed.
    #[allow(clippy::too_many_arguments)]
    fn face_pass(
        &self,
        ctx: &Context,
        cmd: vk::CommandBuffer,
        sc: &mut Scratch,
        image: vk::Image,
        size: u32,
        m: u32,
        face: u32,
        pc: &[u8],
        what: &str,
    ) -> Result<(), GpuError> {
        let name = FACE_NAMES[face as usize];
        let extent = vk::Extent2D { width: (size >> m).max(1), height: (size >> m).max(1) };
        let v = resources::create_view(
            ctx,
            image,
            CUBE_FORMAT,
            vk::ImageViewType::TYPE_2D,
            (m, 1),
            (face, 1),
            &format!("{what} mip {m} face {name}"),
        )?;
        sc.views.push(v);
        let fb = framebuffer(ctx, self.render_pass, &[v], extent, &format!("{what} mip {m} face {name}"))?;
        sc.framebuffers.push(fb);
        begin_pass(ctx, cmd, self.render_pass, fb, extent, &[]);
        // SAFETY: inside the pass begun above; the push range matches the layout.
        unsafe {
            ctx.device.cmd_push_constants(cmd, self.layout, vk::ShaderStageFlags::FRAGMENT, 0, pc);
            ctx.device.cmd_draw(cmd, 3, 1, 0, 0);
            ctx.device.cmd_end_render_pass(cmd);
        }
        Ok(())
    }
}

fn push_constants(face: u32, param: f32, source_lod: f32, size: u32, samples: u32) -> [u8; PUSH_BYTES as usize] {
    let mut pc = [0u8; PUSH_BYTES as usize];
    pc[0..4].copy_from_slice(&face.to_le_bytes());
    pc[4..8].copy_from_slice(&param.to_le_bytes());
    pc[8..12].copy_from_slice(&source_lod.to_le_bytes());
    pc[12..16].copy_from_slice(&(size as f32).to_le_bytes());
    pc[16..20].copy_from_slice(&samples.to_le_bytes());
    pc[20..24].copy_from_slice(&GGX_LOD_BIAS.to_le_bytes());
    pc
}

/// Record the box-filtered chain of `raw`, each level from the one above by
/// render passes (fs_resample). Before: level 0 is SHADER_READ_ONLY and
/// visible to fragment shaders; levels 1.. may be undefined. After: every
/// level is SHADER_READ_ONLY.
pub(super) fn record_raw_chain(
    ctx: &Context,
    cmd: vk::CommandBuffer,
    sc: &mut Scratch,
    f: &Filters,
    raw: vk::Image,
    size: u32,
    mips: u32,
) -> Result<(), GpuError> {
    if mips < 2 {
        return Ok(());
    }
    let mut views = Vec::new();
    for m in 0..mips - 1 {
        let v = resources::create_view(ctx, raw, CUBE_FORMAT, vk::ImageViewType::CUBE, (m, 1), (0, 6), &format!("raw mip {m} (source)"))?;
        sc.views.push(v);
        views.push(v);
    }
    let sets = f.source_sets(ctx, sc, &views, "raw chain descriptor pool")?;
    let p = f.pipeline(ctx, sc, "fs_resample")?;
    ctx.begin_label(cmd, "raw mip chain");
    // SAFETY: recording outside a render pass; the pipeline lives in `sc`.
    unsafe { ctx.device.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::GRAPHICS, p) };
    for m in 1..mips {
        // SAFETY: as above; the set's pool lives in `sc`.
        unsafe { ctx.device.cmd_bind_descriptor_sets(cmd, vk::PipelineBindPoint::GRAPHICS, f.layout, 0, &[sets[m as usize - 1]], &[]) };
        for face in 0..6 {
            f.face_pass(ctx, cmd, sc, raw, size, m, face, &push_constants(face, 0.0, 0.0, size, 0), "raw")?;
        }
    }
    ctx.end_label(cmd);
    Ok(())
}

/// Record the prefilter of every mip of `out` (a `size`² cube of `mips`
/// levels, any layout before) from `raw_view`, a cube view of the raw chain
/// in SHADER_READ_ONLY; a GGX level at the roughness `schedule` gives it.
/// After: every level of `out` is SHADER_READ_ONLY. Objects it makes are
/// parked in `sc`.
#[allow(clippy::too_many_arguments)]
pub(super) fn record(
    ctx: &Context,
    alloc: &mut Allocator,
    cmd: vk::CommandBuffer,
    sc: &mut Scratch,
    f: &Filters,
    raw_view: vk::ImageView,
    out: vk::Image,
    size: u32,
    mips: u32,
    filter: Prefilter,
    schedule: &LodSchedule,
    gaussian_half: bool,
) -> Result<(), GpuError> {
    let d = &ctx.device;
    let (views, half) = source_views(ctx, alloc, sc, raw_view, out, size, mips, filter == Prefilter::Gaussian && gaussian_half)?;
    let sets = f.source_sets(ctx, sc, &views, "prefilter descriptor pool")?;
    let p = f.pipeline(
        ctx,
        sc,
        match filter {
            Prefilter::Gaussian => "fs_gaussian",
            Prefilter::Ggx { .. } => "fs_ggx",
        },
    )?;
    ctx.begin_label(cmd, "probe prefilter");
    // SAFETY: cmd is recording outside a render pass; the pipeline lives in `sc`.
    unsafe { d.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::GRAPHICS, p) };
    let angles = gaussian_angles_deg(mips);
    let texel0 = std::f32::consts::FRAC_PI_2 / size as f32;
    for m in 0..mips {
        let (set, param, source_lod, samples) = match filter {
            Prefilter::Gaussian => {
                let angle = angles[m as usize].to_radians();
                if m == 0 {
                    // Area-sample the raw chain near the ring spacing (4 rings),
                    // at a whole level: one bilinear fetch per tap, not two.
                    let lod = ((angle / 4.0) / texel0).log2().floor().clamp(0.0, (mips - 1) as f32);
                    (sets[0], angle, lod, 0)
                } else {
                    (sets[m as usize], angle, 0.0, 0)
                }
            }
            Prefilter::Ggx { samples } => (sets[0], schedule.roughness(m), mips as f32, ggx_samples(samples, m)),
        };
        // SAFETY: as above; the set's pool lives in `sc`.
        unsafe { d.cmd_bind_descriptor_sets(cmd, vk::PipelineBindPoint::GRAPHICS, f.layout, 0, &[set], &[]) };
        if let (0, Some((h, half_img))) = (m, half) {
            let filter_params = (param, source_lod, samples);
            record_half_res_mip0(ctx, cmd, sc, f, (half_img, h), (out, size), sets[views.len() - 1], filter_params)?;
            // SAFETY: as above.
            unsafe { d.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::GRAPHICS, p) };
            continue;
        }
        for face in 0..6u32 {
            f.face_pass(ctx, cmd, sc, out, size, m, face, &push_constants(face, param, source_lod, size, samples), "prefiltered")?;
        }
    }
    ctx.end_label(cmd);
    Ok(())
}

/// The Gaussian's half-resolution mip 0: its size and image.
type HalfRes = (u32, vk::Image);

/// The prefilter's sources: 0 the raw chain, every level; 1 + m the filtered
/// mip m alone; and with `half_res`, last, the Gaussian's mip 0 at half
/// resolution (8°, σ = 4°: eleven texels at 256², filtered at half size and
/// upsampled, a quarter of the taps for an error far below the filter's own:
/// see `gaussian_half_res`), returned with its size. Everything made is
/// parked in `sc`.
#[allow(clippy::too_many_arguments)]
fn source_views(
    ctx: &Context,
    alloc: &mut Allocator,
    sc: &mut Scratch,
    raw_view: vk::ImageView,
    out: vk::Image,
    size: u32,
    mips: u32,
    half_res: bool,
) -> Result<(Vec<vk::ImageView>, Option<HalfRes>), GpuError> {
    let mut views = vec![raw_view];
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
        views.push(v);
    }
    let mut half = None;
    if half_res {
        let h = size / 2;
        let usage = vk::ImageUsageFlags::COLOR_ATTACHMENT | vk::ImageUsageFlags::SAMPLED;
        let img = resources::create_cube(ctx, alloc, "gaussian mip 0 at half resolution", CUBE_FORMAT, h, 1, usage)?;
        views.push(img.view);
        half = Some((h, img.raw));
        sc.images.push(img);
    }
    Ok((views, half))
}

/// The Gaussian's mip 0 through its half-resolution cube: filter into
/// `half` with the bound pipeline and set (and `(param, source_lod,
/// samples)` as push constants, with the full size), then resample into mip 0
/// of `out` from `half_set`. Leaves the resample pipeline bound.
#[allow(clippy::too_many_arguments)]
fn record_half_res_mip0(
    ctx: &Context,
    cmd: vk::CommandBuffer,
    sc: &mut Scratch,
    f: &Filters,
    (half_img, h): (vk::Image, u32),
    (out, size): (vk::Image, u32),
    half_set: vk::DescriptorSet,
    (param, source_lod, samples): (f32, f32, u32),
) -> Result<(), GpuError> {
    for face in 0..6u32 {
        f.face_pass(ctx, cmd, sc, half_img, h, 0, face, &push_constants(face, param, source_lod, size, samples), "gaussian half-res")?;
    }
    let up = f.pipeline(ctx, sc, "fs_resample")?;
    // SAFETY: cmd is recording outside a render pass; the pipeline and the set's pool live in `sc`.
    unsafe {
        ctx.device.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::GRAPHICS, up);
        ctx.device.cmd_bind_descriptor_sets(cmd, vk::PipelineBindPoint::GRAPHICS, f.layout, 0, &[half_set], &[]);
    }
    for face in 0..6u32 {
        f.face_pass(ctx, cmd, sc, out, size, 0, face, &push_constants(face, 0.0, 0.0, size, 0), "prefiltered")?;
    }
    Ok(())
}
