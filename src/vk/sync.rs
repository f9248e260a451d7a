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

/// Record one image barrier from `stages.0` to `stages.1`.
pub fn record_barrier(
    device: &ash::Device,
    cmd: vk::CommandBuffer,
    stages: (vk::PipelineStageFlags, vk::PipelineStageFlags),
    barrier: vk::ImageMemoryBarrier<'_>,
) {
    // SAFETY: the caller records into `cmd` outside a render pass, and the
    // barrier's image outlives the submission.
    unsafe { device.cmd_pipeline_barrier(cmd, stages.0, stages.1, vk::DependencyFlags::empty(), &[], &[], &[barrier]) };
}

/// Record a box-filtered mip chain by linear blits, each level from the one
/// above, across `layers` array layers at once.
///
/// Before: level 0 is TRANSFER_SRC_OPTIMAL with its writes available to
/// transfers; levels 1.. are TRANSFER_DST_OPTIMAL. After: every level is
/// SHADER_READ_ONLY_OPTIMAL and visible to fragment shaders. Used by texture
/// uploads and by the probe bake's raw chain.
pub fn record_mip_chain(device: &ash::Device, cmd: vk::CommandBuffer, image: vk::Image, extent: (u32, u32), levels: u32, layers: u32) {
    record_mip_chain_of(device, cmd, image, extent, levels, (0, layers));
}

/// [`record_mip_chain`] over the array layers `layers` (first, count) only:
/// the dynamic cube's one-face update rebuilds one face's chain.
pub fn record_mip_chain_of(
    device: &ash::Device,
    cmd: vk::CommandBuffer,
    image: vk::Image,
    extent: (u32, u32),
    levels: u32,
    (first, layers): (u32, u32),
) {
    let range = |base_mip, mips| vk::ImageSubresourceRange { base_array_layer: first, ..color_range(base_mip, mips, layers) };
    let sub = |mip_level| vk::ImageSubresourceLayers {
        aspect_mask: vk::ImageAspectFlags::COLOR,
        mip_level,
        base_array_layer: first,
        layer_count: layers,
    };
    let (mut w, mut h) = (extent.0.max(1) as i32, extent.1.max(1) as i32);
    // SAFETY: the caller records into `cmd` outside a render pass, with the
    // layouts documented above; `image` outlives the submission.
    unsafe {
        for level in 1..levels {
            let (nw, nh) = ((w / 2).max(1), (h / 2).max(1));
            let region = vk::ImageBlit::default()
                .src_subresource(sub(level - 1))
                .src_offsets([vk::Offset3D::default(), vk::Offset3D { x: w, y: h, z: 1 }])
                .dst_subresource(sub(level))
                .dst_offsets([vk::Offset3D::default(), vk::Offset3D { x: nw, y: nh, z: 1 }]);
            device.cmd_blit_image(
                cmd,
                image,
                vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
                image,
                vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                &[region],
                vk::Filter::LINEAR,
            );
            let next = image_barrier(
                image,
                range(level, 1),
                vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
                vk::AccessFlags::TRANSFER_WRITE,
                vk::AccessFlags::TRANSFER_READ,
            );
            device.cmd_pipeline_barrier(
                cmd,
                vk::PipelineStageFlags::TRANSFER,
                vk::PipelineStageFlags::TRANSFER,
                vk::DependencyFlags::empty(),
                &[],
                &[],
                &[next],
            );
            (w, h) = (nw, nh);
        }
        let to_read = image_barrier(
            image,
            range(0, levels),
            vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
            vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
            // Each level's writes were made available by its own barrier above.
            vk::AccessFlags::TRANSFER_READ,
            vk::AccessFlags::SHADER_READ,
        );
        device.cmd_pipeline_barrier(
            cmd,
            vk::PipelineStageFlags::TRANSFER,
            vk::PipelineStageFlags::FRAGMENT_SHADER,
            vk::DependencyFlags::empty(),
            &[],
            &[],
            &[to_read],
        );
    }
}
