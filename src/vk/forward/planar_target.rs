//! The planar pass's frame-sized half: its colour (with its mip chain, where
//! it has one),
//! level-0 view, transient depth and framebuffer, and the set-3 descriptor
//! set that points the reflector's draws at that colour.
//!
//! Why apart from the pass: a resize makes these again at the new size
//! (`--dynamic-scale` of the new frame) while the pipelines, uniforms and
//! render pass stay. The old ones may still be read by the frames in flight,
//! so they go to the renderer's deletion queue, and so does the old
//! descriptor set: a set a pending command buffer uses must not be updated,
//! so the new colour gets a new set (written with the dynamic cube's
//! bindings too where the cube shares it).

use std::cell::Cell;

use ash::vk;
use gpu_allocator::vulkan::Allocator;

use super::planar::{PlanarPass, write_sampled};
use crate::passes::dynamic::{ChainReach, PLANAR_FORMAT, levels_read, mip_levels};
use crate::vk::context::Context;
use crate::vk::conv;
use crate::vk::error::{Check, GpuError};
use crate::vk::pass_util;
use crate::vk::resources::{self, Image, ImageDesc};

pub(super) struct PlanarTarget {
    pub color: Image,
    /// Level 0 alone: the framebuffer's view (the sampled view has every level).
    level0: vk::ImageView,
    depth: Image,
    pub framebuffer: vk::Framebuffer,
    pub extent: vk::Extent2D,
    /// 1 where the reflector reads level 0 alone (`PlanarPass::mips`).
    pub levels: u32,
    /// The levels the reflector can read (`passes::dynamic::levels_read`),
    /// the ones the blit step makes.
    pub read: u32,
    /// Whether a recording has cleared the levels past `read` (see
    /// `planar::record_mips`); a new target's are not.
    pub unread_cleared: Cell<bool>,
}

/// `frame` scaled by `--dynamic-scale`, at least one texel a side.
pub(super) fn scaled_extent(frame: vk::Extent2D, scale: f32) -> vk::Extent2D {
    let scaled = |v: u32| ((v as f32 * scale).round() as u32).max(1);
    vk::Extent2D { width: scaled(frame.width), height: scaled(frame.height) }
}

/// A dynamic pass's depth: one layer, transient (lazily allocated where the
/// device can, so a tiler keeps it on chip).
pub(super) fn transient_depth(
    ctx: &Context,
    alloc: &mut Allocator,
    name: &str,
    format: crate::passes::desc::Format,
    extent: vk::Extent2D,
) -> Result<Image, GpuError> {
    resources::create_image(
        ctx,
        alloc,
        &ImageDesc {
            name,
            format: conv::format(format),
            extent,
            mip_levels: 1,
            samples: 1,
            usage: vk::ImageUsageFlags::DEPTH_STENCIL_ATTACHMENT | vk::ImageUsageFlags::TRANSIENT_ATTACHMENT,
            aspect: vk::ImageAspectFlags::DEPTH,
            lazy: true,
            layers: 1,
        },
    )
}

impl PlanarTarget {
    pub fn new(
        ctx: &Context,
        alloc: &mut Allocator,
        render_pass: vk::RenderPass,
        depth_format: crate::passes::desc::Format,
        extent: vk::Extent2D,
        (reach, mips): (ChainReach, bool),
    ) -> Result<PlanarTarget, GpuError> {
        let levels = if mips { mip_levels(extent.width, extent.height) } else { 1 };
        let read = levels_read(levels, reach);
        let color = resources::create_image(
            ctx,
            alloc,
            &ImageDesc {
                name: "planar color",
                format: conv::format(PLANAR_FORMAT),
                extent,
                mip_levels: levels,
                samples: 1,
                usage: vk::ImageUsageFlags::COLOR_ATTACHMENT
                    | vk::ImageUsageFlags::SAMPLED
                    | vk::ImageUsageFlags::TRANSFER_SRC
                    | vk::ImageUsageFlags::TRANSFER_DST,
                aspect: vk::ImageAspectFlags::COLOR,
                lazy: false,
                layers: 1,
            },
        )?;
        let depth = transient_depth(ctx, alloc, "planar depth", depth_format, extent)?;
        let level0 = resources::create_view(
            ctx,
            color.raw,
            conv::format(PLANAR_FORMAT),
            vk::ImageViewType::TYPE_2D,
            (0, 1),
            (0, 1),
            "planar color level 0",
        )?;
        let framebuffer = pass_util::framebuffer(ctx, render_pass, &[level0, depth.view], extent, "planar framebuffer")?;
        Ok(PlanarTarget { color, level0, depth, framebuffer, extent, levels, read, unread_cleared: Cell::new(false) })
    }

    pub fn destroy(self, ctx: &Context, alloc: &mut Allocator) {
        // SAFETY: the frames that used these objects have completed (the
        // deletion queue's contract, or all fences waited at drop).
        unsafe {
            ctx.device.destroy_framebuffer(self.framebuffer, None);
            ctx.device.destroy_image_view(self.level0, None);
        }
        resources::destroy_image(ctx, alloc, self.color);
        resources::destroy_image(ctx, alloc, self.depth);
    }
}

impl PlanarPass {
    /// Remake the target for a `frame`-sized frame, with a new set-3 set
    /// (the cube's view and sampler written into it too, where it shares the
    /// set); returns the old target and set for the deletion queue.
    pub fn retarget(
        &mut self,
        ctx: &Context,
        alloc: &mut Allocator,
        frame: vk::Extent2D,
        cube: Option<(vk::ImageView, vk::Sampler)>,
    ) -> Result<(PlanarTarget, vk::DescriptorSet), GpuError> {
        let extent = scaled_extent(frame, self.scale);
        let target = PlanarTarget::new(ctx, alloc, self.render_pass, self.desc.attachments[1].format, extent, (self.chain, self.mips))?;
        let layouts = [self.sample_layout];
        let ai = vk::DescriptorSetAllocateInfo::default().descriptor_pool(self.pool).set_layouts(&layouts);
        // SAFETY: the pool keeps room for a second set while a resize retires the first.
        let set = match unsafe { ctx.device.allocate_descriptor_sets(&ai) }.check("vkAllocateDescriptorSets", || "planar (resize)".into()) {
            Ok(s) => s[0],
            Err(e) => {
                target.destroy(ctx, alloc);
                return Err(e);
            }
        };
        write_sampled(ctx, set, 0, target.color.view, self.sampler);
        if let Some((view, sampler)) = cube {
            write_sampled(ctx, set, 2, view, sampler);
        }
        log::info!(
            "planar pass: {}×{} with {} level(s) after the resize, {} made (what {} reads)",
            extent.width,
            extent.height,
            target.levels,
            target.read,
            self.chain
        );
        Ok((std::mem::replace(&mut self.target, target), std::mem::replace(&mut self.sample_set, set)))
    }

    /// Free a retired set-3 set (its frames have completed).
    pub fn free_set(&self, ctx: &Context, set: vk::DescriptorSet) {
        // SAFETY: the set's last use has completed (deletion-queue contract);
        // the pool was made with FREE_DESCRIPTOR_SET.
        let _ = unsafe { ctx.device.free_descriptor_sets(self.pool, &[set]) };
    }
}
