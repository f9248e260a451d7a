//! The frame graph's derived barriers as Vulkan commands, in one place.
//!
//! Why one function: the graph (`passes::graph`) decides which handovers a
//! frame has; this file only maps its plain-data uses and layouts to stages,
//! access masks and `VkImageLayout`s. Every barrier between passes of a frame
//! goes through [`record_barriers`], so a new pass never adds a hand-written
//! barrier to the recorder. Stages follow Arm's advice: the source is the
//! stage that wrote (colour output, fragment tests, transfer), the
//! destination the stage that reads (fragment shader, transfer), never
//! ALL_COMMANDS or BOTTOM→TOP.

use ash::vk;

use super::context::Context;
use crate::passes::graph::{Barrier, Layout, Use};

pub fn layout(l: Layout) -> vk::ImageLayout {
    match l {
        Layout::Undefined => vk::ImageLayout::UNDEFINED,
        Layout::ColorAttachment => vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL,
        Layout::DepthAttachment => vk::ImageLayout::DEPTH_STENCIL_ATTACHMENT_OPTIMAL,
        Layout::ShaderRead => vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
        Layout::TransferSrc => vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
        Layout::TransferDst => vk::ImageLayout::TRANSFER_DST_OPTIMAL,
        Layout::Present => vk::ImageLayout::PRESENT_SRC_KHR,
    }
}

/// The stages and accesses of a use.
pub fn scope(u: Use) -> (vk::PipelineStageFlags, vk::AccessFlags) {
    match u {
        Use::ColorWrite => (vk::PipelineStageFlags::COLOR_ATTACHMENT_OUTPUT, vk::AccessFlags::COLOR_ATTACHMENT_WRITE),
        Use::DepthWrite => (
            vk::PipelineStageFlags::EARLY_FRAGMENT_TESTS | vk::PipelineStageFlags::LATE_FRAGMENT_TESTS,
            vk::AccessFlags::DEPTH_STENCIL_ATTACHMENT_WRITE,
        ),
        Use::Sampled => (vk::PipelineStageFlags::FRAGMENT_SHADER, vk::AccessFlags::SHADER_READ),
        Use::MipChain => (vk::PipelineStageFlags::TRANSFER, vk::AccessFlags::TRANSFER_READ | vk::AccessFlags::TRANSFER_WRITE),
    }
}

#[cfg(debug_assertions)]
thread_local! {
    static DROPPED: std::cell::Cell<Option<&'static str>> = const { std::cell::Cell::new(None) };
}

/// Debug builds only, the negative control of synchronisation validation:
/// renderers built and frames recorded on this thread leave out the derived
/// handover of `image` (the frame graph's barriers on it, and the outgoing
/// dependency its writer's render pass declares for the next use), so a test
/// can show that the layer reports the hazard the graph's derivation prevents.
#[cfg(debug_assertions)]
pub fn drop_handover_for_test(image: Option<&'static str>) {
    DROPPED.with(|d| d.set(image));
}

/// The image whose handover [`drop_handover_for_test`] removes (always None
/// in release builds).
pub(crate) fn dropped_handover() -> Option<&'static str> {
    #[cfg(debug_assertions)]
    return DROPPED.with(|d| d.get());
    #[cfg(not(debug_assertions))]
    None
}

/// An image the graph names, as the recorder holds it.
#[derive(Clone, Copy, Debug)]
pub struct GraphImage {
    pub raw: vk::Image,
    pub aspect: vk::ImageAspectFlags,
    pub levels: u32,
    /// The array layers this frame touches: (first, count); the dynamic
    /// cube's one-face update barriers one face.
    pub layers: (u32, u32),
}

/// Record `barriers` (one step's) as a single vkCmdPipelineBarrier. A
/// barrier whose layout does not change (the render pass already left the
/// image in the next use's layout) is a memory barrier, the execution and
/// memory dependency alone; one that changes it is an image barrier.
/// `image` resolves a name; a barrier whose image the recorder does not
/// hold is a bug in the caller and is skipped with an error log.
pub fn record_barriers(ctx: &Context, cmd: vk::CommandBuffer, barriers: &[Barrier], image: &dyn Fn(&str) -> Option<GraphImage>) {
    let mut src = vk::PipelineStageFlags::empty();
    let mut dst = vk::PipelineStageFlags::empty();
    let mut memory = Vec::new();
    let mut images = Vec::new();
    let dropped = dropped_handover();
    for b in barriers.iter().filter(|b| Some(b.image) != dropped) {
        let (s, sa) = scope(b.from);
        let (d, da) = scope(b.to);
        if b.old_layout == b.new_layout {
            memory.push(vk::MemoryBarrier::default().src_access_mask(sa).dst_access_mask(da));
        } else {
            let Some(img) = image(b.image) else {
                log::error!("frame graph: no image {:?} to place a barrier on", b.image);
                continue;
            };
            images.push(
                vk::ImageMemoryBarrier::default()
                    .src_access_mask(sa)
                    .dst_access_mask(da)
                    .old_layout(layout(b.old_layout))
                    .new_layout(layout(b.new_layout))
                    .src_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
                    .dst_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
                    .image(img.raw)
                    .subresource_range(vk::ImageSubresourceRange {
                        aspect_mask: img.aspect,
                        base_mip_level: 0,
                        // A mip-chain step takes level 0 from its writer; its own
                        // recording moves the other levels.
                        level_count: if b.to == Use::MipChain { 1 } else { img.levels },
                        base_array_layer: img.layers.0,
                        layer_count: img.layers.1,
                    }),
            );
        }
        src |= s;
        dst |= d;
    }
    if memory.is_empty() && images.is_empty() {
        return;
    }
    // SAFETY: cmd is recording outside a render pass (caller's contract) and
    // every image is owned by the caller and alive until the submission completes.
    unsafe { ctx.device.cmd_pipeline_barrier(cmd, src, dst, vk::DependencyFlags::empty(), &memory, &[], &images) };
}
