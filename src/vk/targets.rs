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
    pub images: Vec<Image>,
    pub framebuffer: vk::Framebuffer,
    pub extent: vk::Extent2D,
}

pub fn create_targets(
    ctx: &Context,
    alloc: &mut Allocator,
    desc: &RenderPassDesc,
    render_pass: vk::RenderPass,
    extent: vk::Extent2D,
) -> Result<Targets, GpuError> {
    let mut images = Vec::new();
    for (i, a) in desc.attachments.iter().enumerate() {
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
    let views: Vec<vk::ImageView> = images.iter().map(|i| i.view).collect();
    let fi = vk::FramebufferCreateInfo::default()
        .render_pass(render_pass)
        .attachments(&views)
        .width(extent.width)
        .height(extent.height)
        .layers(1);
    // SAFETY: the views match the render pass's attachments in count, format and samples.
    let framebuffer = unsafe { ctx.device.create_framebuffer(&fi, None) }.check("vkCreateFramebuffer", || desc.name.into())?;
    ctx.set_name(framebuffer, &format!("{} framebuffer", desc.name));
    Ok(Targets { images, framebuffer, extent })
}

pub fn destroy_targets(ctx: &Context, alloc: &mut Allocator, t: Targets) {
    // SAFETY: the caller guarantees the framebuffer and images are not in use.
    unsafe { ctx.device.destroy_framebuffer(t.framebuffer, None) };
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
