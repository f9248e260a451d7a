//! Barrier helpers: one way to write an image layout transition.
//!
//! Every barrier names its access masks explicitly (the callers pick the
//! stages, as early and as late as the dependency allows, per Arm's advice);
//! queue-family ownership never changes, since there is one queue.

use ash::vk;

/// A colour subresource range: `mips` levels from `base_mip`, `layers` layers from 0.
pub fn color_range(base_mip: u32, mips: u32, layers: u32) -> vk::ImageSubresourceRange {
    vk::ImageSubresourceRange {
        aspect_mask: vk::ImageAspectFlags::COLOR,
        base_mip_level: base_mip,
        level_count: mips,
        base_array_layer: 0,
        layer_count: layers,
    }
}

/// A layout transition of `range` of `image`, from (`old`, `src` accesses) to (`new`, `dst` accesses).
pub fn image_barrier(
    image: vk::Image,
    range: vk::ImageSubresourceRange,
    old: vk::ImageLayout,
    new: vk::ImageLayout,
    src: vk::AccessFlags,
    dst: vk::AccessFlags,
) -> vk::ImageMemoryBarrier<'static> {
    vk::ImageMemoryBarrier::default()
        .image(image)
        .subresource_range(range)
        .old_layout(old)
        .new_layout(new)
        .src_access_mask(src)
        .dst_access_mask(dst)
        .src_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
        .dst_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
}
