//! Small helpers shared by passes recorded outside the frame loop (the probe
//! bake, its prefilter, the fill floor): framebuffers, beginning a
//! full-extent pass, the cube sampler and timestamp pools.

use ash::vk;

use super::context::Context;
use super::error::{Check, GpuError};

/// A linear, seamless, never-clamped sampler for cubes.
pub fn cube_sampler(ctx: &Context, name: &str) -> Result<vk::Sampler, GpuError> {
    let info = vk::SamplerCreateInfo::default()
        .mag_filter(vk::Filter::LINEAR)
        .min_filter(vk::Filter::LINEAR)
        .mipmap_mode(vk::SamplerMipmapMode::LINEAR)
        .address_mode_u(vk::SamplerAddressMode::CLAMP_TO_EDGE)
        .address_mode_v(vk::SamplerAddressMode::CLAMP_TO_EDGE)
        .address_mode_w(vk::SamplerAddressMode::CLAMP_TO_EDGE)
        .min_lod(0.0)
        .max_lod(vk::LOD_CLAMP_NONE);
    // SAFETY: valid device and create info.
    let s = unsafe { ctx.device.create_sampler(&info, None) }.check("vkCreateSampler", || name.into())?;
    ctx.set_name(s, name);
    Ok(s)
}

pub fn framebuffer(
    ctx: &Context,
    rp: vk::RenderPass,
    views: &[vk::ImageView],
    extent: vk::Extent2D,
    name: &str,
) -> Result<vk::Framebuffer, GpuError> {
    let fi = vk::FramebufferCreateInfo::default().render_pass(rp).attachments(views).width(extent.width).height(extent.height).layers(1);
    // SAFETY: the views match the render pass's attachments.
    let fb = unsafe { ctx.device.create_framebuffer(&fi, None) }.check("vkCreateFramebuffer", || name.into())?;
    ctx.set_name(fb, name);
    Ok(fb)
}

/// Begin `rp` over the whole `extent` and set a matching viewport and scissor.
pub fn begin_pass(
    ctx: &Context,
    cmd: vk::CommandBuffer,
    rp: vk::RenderPass,
    fb: vk::Framebuffer,
    extent: vk::Extent2D,
    clears: &[vk::ClearValue],
) {
    begin_pass_in(ctx, cmd, rp, fb, extent, vk::Rect2D { offset: vk::Offset2D::default(), extent }, clears);
}

/// Begin `rp` over `area` of an `extent`-sized framebuffer, with the
/// viewport of the whole extent and `area` as the scissor: the clear, the
/// store and every draw stay inside it.
pub fn begin_pass_in(
    ctx: &Context,
    cmd: vk::CommandBuffer,
    rp: vk::RenderPass,
    fb: vk::Framebuffer,
    extent: vk::Extent2D,
    area: vk::Rect2D,
    clears: &[vk::ClearValue],
) {
    let info = vk::RenderPassBeginInfo::default().render_pass(rp).framebuffer(fb).render_area(area).clear_values(clears);
    let viewport =
        vk::Viewport { x: 0.0, y: 0.0, width: extent.width as f32, height: extent.height as f32, min_depth: 0.0, max_depth: 1.0 };
    // SAFETY: cmd is recording outside any render pass; fb belongs to rp.
    unsafe {
        ctx.device.cmd_begin_render_pass(cmd, &info, vk::SubpassContents::INLINE);
        ctx.device.cmd_set_viewport(cmd, 0, &[viewport]);
        ctx.device.cmd_set_scissor(cmd, 0, &[area]);
    }
}

/// A pool of `count` timestamps; the caller owns (and destroys) it.
pub fn timestamp_pool(ctx: &Context, count: u32, what: &str) -> Result<vk::QueryPool, GpuError> {
    let qi = vk::QueryPoolCreateInfo::default().query_type(vk::QueryType::TIMESTAMP).query_count(count);
    // SAFETY: valid device; `qi` outlives the call.
    unsafe { ctx.device.create_query_pool(&qi, None) }.check("vkCreateQueryPool", || format!("{what} timestamps"))
}
