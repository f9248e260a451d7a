//! Attachment images and the framebuffer for a render-pass description.
//!
//! Usage flags follow the description, never guesswork: TRANSIENT only for
//! attachments the audit calls transient, INPUT_ATTACHMENT only for images a
//! subpass reads, TRANSFER_SRC only for declared readbacks. No image gets
//! STORAGE, MUTABLE_FORMAT or ALIAS, so Mali can keep AFBC on all of them.

use ash::vk;
use gpu_allocator::vulkan::Allocator;

use super::context::Context;
use super::conv;
use super::error::{Check, GpuError};
use super::resources::{self, Image, ImageDesc};
use crate::passes::desc::{Consumer, RenderPassDesc};

pub struct Targets {
    /// One per attachment, except `Consumer::Present` ones (the swapchain's).
    pub images: Vec<Image>,
    /// Null when the pass presents: then `present_framebuffers` has one per swapchain image.
    pub framebuffer: vk::Framebuffer,
    pub present_framebuffers: Vec<vk::Framebuffer>,
    pub extent: vk::Extent2D,
}

pub fn create_targets(
    ctx: &Context,
    alloc: &mut Allocator,
    desc: &RenderPassDesc,
    render_pass: vk::RenderPass,
    extent: vk::Extent2D,
) -> Result<Targets, GpuError> {
    create_targets_presenting(ctx, alloc, desc, render_pass, extent, &[])
}

/// As [`create_targets`], for a pass whose last attachment is presented:
/// that attachment is each of `present_views` in turn (one framebuffer each).
pub fn create_targets_presenting(
    ctx: &Context,
    alloc: &mut Allocator,
    desc: &RenderPassDesc,
    render_pass: vk::RenderPass,
    extent: vk::Extent2D,
    present_views: &[vk::ImageView],
) -> Result<Targets, GpuError> {
    let presents = desc.attachments.iter().filter(|a| a.consumer == Consumer::Present).count();
    if presents > 1 || (presents == 1 && desc.attachments.last().map(|a| a.consumer) != Some(Consumer::Present)) {
        return Err(GpuError::Unsupported(format!("{}: only the last attachment may be presented", desc.name)));
    }
    let mut images = Vec::new();
    for (i, a) in desc.attachments.iter().enumerate().filter(|(_, a)| a.consumer != Consumer::Present) {
        let depth = a.format.is_depth();
        let mut usage = if depth { vk::ImageUsageFlags::DEPTH_STENCIL_ATTACHMENT } else { vk::ImageUsageFlags::COLOR_ATTACHMENT };
        if a.transient {
            usage |= vk::ImageUsageFlags::TRANSIENT_ATTACHMENT;
        }
        if desc.subpasses.iter().any(|s| s.inputs.contains(&i)) {
            usage |= vk::ImageUsageFlags::INPUT_ATTACHMENT;
        }
        match a.consumer {
            Consumer::Readback => usage |= vk::ImageUsageFlags::TRANSFER_SRC,
            Consumer::Sampled => usage |= vk::ImageUsageFlags::SAMPLED,
            Consumer::Present | Consumer::None => {}
        }
        let name = format!("{}: {}", desc.name, a.name);
        let made = resources::create_image(
            ctx,
            alloc,
            &ImageDesc {
                name: &name,
                format: conv::format(a.format),
                extent,
                mip_levels: 1,
                samples: a.samples,
                usage,
                aspect: if depth { vk::ImageAspectFlags::DEPTH } else { vk::ImageAspectFlags::COLOR },
                lazy: a.transient,
                layers: desc.views,
            },
        );
        match made {
            Ok(img) => images.push(img),
            Err(e) => {
                for img in images {
                    resources::destroy_image(ctx, alloc, img);
                }
                return Err(e);
            }
        }
    }
    let mut t = Targets { images, framebuffer: vk::Framebuffer::null(), present_framebuffers: Vec::new(), extent };
    let owned: Vec<vk::ImageView> = t.images.iter().map(|i| i.view).collect();
    let made = if presents == 0 {
        framebuffer(ctx, desc, render_pass, extent, &owned).map(|fb| t.framebuffer = fb)
    } else {
        present_views.iter().try_for_each(|&v| {
            let views: Vec<vk::ImageView> = owned.iter().copied().chain([v]).collect();
            framebuffer(ctx, desc, render_pass, extent, &views).map(|fb| t.present_framebuffers.push(fb))
        })
    };
    match made {
        Ok(()) => Ok(t),
        Err(e) => {
            destroy_targets(ctx, alloc, t);
            Err(e)
        }
    }
}

fn framebuffer(
    ctx: &Context,
    desc: &RenderPassDesc,
    render_pass: vk::RenderPass,
    extent: vk::Extent2D,
    views: &[vk::ImageView],
) -> Result<vk::Framebuffer, GpuError> {
    let fi = vk::FramebufferCreateInfo::default()
        .render_pass(render_pass)
        .attachments(views)
        .width(extent.width)
        .height(extent.height)
        .layers(1);
    // SAFETY: the views match the render pass's attachments in count, format and samples.
    let fb = unsafe { ctx.device.create_framebuffer(&fi, None) }.check("vkCreateFramebuffer", || desc.name.into())?;
    ctx.set_name(fb, &format!("{} framebuffer", desc.name));
    Ok(fb)
}

pub fn destroy_targets(ctx: &Context, alloc: &mut Allocator, t: Targets) {
    // SAFETY: the caller guarantees the framebuffers and images are not in
    // use; destroying a null framebuffer is a no-op.
    unsafe {
        ctx.device.destroy_framebuffer(t.framebuffer, None);
        for fb in t.present_framebuffers {
            ctx.device.destroy_framebuffer(fb, None);
        }
    }
    for i in t.images {
        resources::destroy_image(ctx, alloc, i);
    }
}

/// Pick the first format in `candidates` that supports `features`.
pub fn pick_format(
    ctx: &Context,
    candidates: &[crate::passes::desc::Format],
    features: vk::FormatFeatureFlags,
) -> Option<crate::passes::desc::Format> {
    candidates.iter().copied().find(|f| ctx.format_supports(conv::format(*f), features))
}
