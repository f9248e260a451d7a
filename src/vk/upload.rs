//! One-shot uploads at load time: staging buffer, copies, GPU mip chains.
//!
//! Uploads happen before the frame loop, so waiting on a fence here is fine
//! (it is not a queue- or device-idle wait in the loop). Everything goes
//! through one staging buffer and one command buffer per upload batch.
//!
//! Mip chains are made on the GPU with linear blits, each level from the one
//! above. sRGB images are filtered in linear space because blits of sRGB
//! formats decode, filter and re-encode.

use ash::vk;
use gpu_allocator::MemoryLocation;
use gpu_allocator::vulkan::Allocator;

use super::context::Context;
use super::error::{Check, GpuError};
use super::resources::{self, Buffer, Image, ImageDesc};
use super::sync;

/// One texture to upload: RGBA8 texels, top row first.
#[derive(Clone, Copy)]
pub struct TextureUpload<'a> {
    pub name: &'a str,
    pub format: vk::Format,
    pub width: u32,
    pub height: u32,
    pub rgba8: &'a [u8],
    pub mipmapped: bool,
}

/// A recorded batch of uploads.
pub struct UploadBatch {
    pool: vk::CommandPool,
    pub(crate) cmd: vk::CommandBuffer,
    staging: Vec<Buffer>,
}

impl UploadBatch {
    pub fn begin(ctx: &Context) -> Result<Self, GpuError> {
        let pool_info =
            vk::CommandPoolCreateInfo::default().queue_family_index(ctx.queue_family).flags(vk::CommandPoolCreateFlags::TRANSIENT);
        // SAFETY: valid device.
        let pool = unsafe { ctx.device.create_command_pool(&pool_info, None) }.check("vkCreateCommandPool", || "upload pool".into())?;
        ctx.set_name(pool, "upload command pool");
        let ai = vk::CommandBufferAllocateInfo::default().command_pool(pool).level(vk::CommandBufferLevel::PRIMARY).command_buffer_count(1);
        // SAFETY: pool is valid.
        let cmd = match unsafe { ctx.device.allocate_command_buffers(&ai) } {
            Ok(c) => c[0],
            Err(r) => {
                // SAFETY: nothing was allocated from the pool.
                unsafe { ctx.device.destroy_command_pool(pool, None) };
                return Err(GpuError::from_vk("vkAllocateCommandBuffers", "upload", r));
            }
        };
        ctx.set_name(cmd, "upload commands");
        let bi = vk::CommandBufferBeginInfo::default().flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT);
        // SAFETY: fresh command buffer.
        unsafe { ctx.device.begin_command_buffer(cmd, &bi) }.check("vkBeginCommandBuffer", || "upload".into())?;
        ctx.begin_label(cmd, "upload");
        Ok(Self { pool, cmd, staging: Vec::new() })
    }

    fn stage(&mut self, ctx: &Context, alloc: &mut Allocator, name: &str, bytes: &[u8]) -> Result<vk::Buffer, GpuError> {
        let mut b = resources::create_buffer(
            ctx,
            alloc,
            &format!("staging: {name}"),
            bytes.len() as u64,
            vk::BufferUsageFlags::TRANSFER_SRC,
            MemoryLocation::CpuToGpu,
        )?;
        let Some(dst) = b.mapped_mut() else {
            resources::destroy_buffer(ctx, alloc, b);
            return Err(GpuError::Unsupported("staging memory is not host-visible".into()));
        };
        dst[..bytes.len()].copy_from_slice(bytes);
        let raw = b.raw;
        self.staging.push(b);
        Ok(raw)
    }

    /// Stage `bytes` for a copy recorded by the caller; freed by finish().
    pub fn stage_bytes(&mut self, ctx: &Context, alloc: &mut Allocator, name: &str, bytes: &[u8]) -> Result<vk::Buffer, GpuError> {
        self.stage(ctx, alloc, name, bytes)
    }

    /// A device-local buffer filled with `bytes`.
    pub fn buffer(
        &mut self,
        ctx: &Context,
        alloc: &mut Allocator,
        name: &str,
        bytes: &[u8],
        usage: vk::BufferUsageFlags,
    ) -> Result<Buffer, GpuError> {
        let src = self.stage(ctx, alloc, name, bytes)?;
        // Index buffers have memory of their own (see resources::buffer_scheme);
        // at least 1 MiB of it, so the allocation is not "small" by the
        // best-practices thresholds either: a few hundred KiB of slack per scene.
        let size = if usage.contains(vk::BufferUsageFlags::INDEX_BUFFER) { (bytes.len() as u64).max(1 << 20) } else { bytes.len() as u64 };
        let dst = resources::create_buffer(ctx, alloc, name, size, usage | vk::BufferUsageFlags::TRANSFER_DST, MemoryLocation::GpuOnly)?;
        let region = [vk::BufferCopy { src_offset: 0, dst_offset: 0, size: bytes.len() as u64 }];
        // SAFETY: both buffers are at least bytes.len() long; cmd is recording.
        unsafe { ctx.device.cmd_copy_buffer(self.cmd, src, dst.raw, &region) };
        Ok(dst)
    }

    /// A sampled 2D texture from RGBA8 texels, with a full mip chain made on
    /// the GPU when `mipmapped` (and the format supports linear blits).
    pub fn texture(&mut self, ctx: &Context, alloc: &mut Allocator, t: &TextureUpload<'_>) -> Result<Image, GpuError> {
        let TextureUpload { name, format, width, height, rgba8, mipmapped } = *t;
        let max = ctx.limits().max_image_dimension2_d;
        if width > max || height > max {
            return Err(GpuError::Unsupported(format!("texture {name} is {width}×{height}; this device allows at most {max}")));
        }
        let blit =
            vk::FormatFeatureFlags::BLIT_SRC | vk::FormatFeatureFlags::BLIT_DST | vk::FormatFeatureFlags::SAMPLED_IMAGE_FILTER_LINEAR;
        let can_blit = ctx.format_supports(format, blit);
        if mipmapped && !can_blit {
            log::warn!("{name}: {format:?} cannot be blitted with linear filtering here; no mip chain");
        }
        let levels = if mipmapped && can_blit { 32 - width.max(height).leading_zeros() } else { 1 };
        let img = resources::create_image(
            ctx,
            alloc,
            &ImageDesc {
                name,
                format,
                extent: vk::Extent2D { width, height },
                mip_levels: levels,
                samples: 1,
                usage: vk::ImageUsageFlags::SAMPLED | vk::ImageUsageFlags::TRANSFER_DST | vk::ImageUsageFlags::TRANSFER_SRC,
                aspect: vk::ImageAspectFlags::COLOR,
                lazy: false,
                layers: 1,
            },
        )?;
        let src = self.stage(ctx, alloc, name, rgba8)?;
        let range = |base, count| sync::color_range(base, count, 1);
        let barrier = |r, old, new, src, dst| sync::image_barrier(img.raw, r, old, new, src, dst);
        let d = &ctx.device;
        let cmd = self.cmd;
        // SAFETY: cmd is recording; the image and staging buffer are alive until
        // the batch is finished and waited; barriers cover every level touched.
        unsafe {
            d.cmd_pipeline_barrier(
                cmd,
                vk::PipelineStageFlags::TOP_OF_PIPE,
                vk::PipelineStageFlags::TRANSFER,
                vk::DependencyFlags::empty(),
                &[],
                &[],
                &[barrier(
                    range(0, levels),
                    vk::ImageLayout::UNDEFINED,
                    vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                    vk::AccessFlags::empty(),
                    vk::AccessFlags::TRANSFER_WRITE,
                )],
            );
            let copy = vk::BufferImageCopy::default()
                .image_subresource(vk::ImageSubresourceLayers {
                    aspect_mask: vk::ImageAspectFlags::COLOR,
                    mip_level: 0,
                    base_array_layer: 0,
                    layer_count: 1,
                })
                .image_extent(vk::Extent3D { width, height, depth: 1 });
            d.cmd_copy_buffer_to_image(cmd, src, img.raw, vk::ImageLayout::TRANSFER_DST_OPTIMAL, &[copy]);
            // Level 0 becomes the chain's source; the helper leaves every level readable.
            d.cmd_pipeline_barrier(
                cmd,
                vk::PipelineStageFlags::TRANSFER,
                vk::PipelineStageFlags::TRANSFER,
                vk::DependencyFlags::empty(),
                &[],
                &[],
                &[barrier(
                    range(0, 1),
                    vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                    vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
                    vk::AccessFlags::TRANSFER_WRITE,
                    vk::AccessFlags::TRANSFER_READ,
                )],
            );
            sync::record_mip_chain(d, cmd, img.raw, (width, height), levels, 1);
        }
        Ok(img)
    }

    /// Submit, wait, and free the staging memory.
    pub fn finish(mut self, ctx: &Context, alloc: &mut Allocator) -> Result<(), GpuError> {
        ctx.end_label(self.cmd);
        let d = &ctx.device;
        // Make the buffer copies visible to vertex input and uniform reads.
        let mb = vk::MemoryBarrier::default()
            .src_access_mask(vk::AccessFlags::TRANSFER_WRITE)
            .dst_access_mask(vk::AccessFlags::VERTEX_ATTRIBUTE_READ | vk::AccessFlags::INDEX_READ | vk::AccessFlags::UNIFORM_READ);
        // SAFETY: cmd is recording.
        unsafe {
            d.cmd_pipeline_barrier(
                self.cmd,
                vk::PipelineStageFlags::TRANSFER,
                vk::PipelineStageFlags::VERTEX_INPUT | vk::PipelineStageFlags::VERTEX_SHADER | vk::PipelineStageFlags::FRAGMENT_SHADER,
                vk::DependencyFlags::empty(),
                &[mb],
                &[],
                &[],
            )
        };
        let result = (|| {
            // SAFETY: cmd is recording and ends here; the fence is new and waited
            // below; everything the commands reference is alive.
            unsafe {
                d.end_command_buffer(self.cmd).check("vkEndCommandBuffer", || "upload".into())?;
                let fence = d.create_fence(&vk::FenceCreateInfo::default(), None).check("vkCreateFence", || "upload".into())?;
                let cmds = [self.cmd];
                let submit = vk::SubmitInfo::default().command_buffers(&cmds);
                let r = d.queue_submit(ctx.queue, &[submit], fence).check("vkQueueSubmit", || "upload".into());
                let w = r.and_then(|_| d.wait_for_fences(&[fence], true, u64::MAX).check("vkWaitForFences", || "upload".into()));
                d.destroy_fence(fence, None);
                w
            }
        })();
        // On success the work is complete; on failure nothing may be pending
        // on a lost device, and the pool must still go.
        if result.is_err() {
            // SAFETY: best-effort teardown after a failed submit (not in the frame loop).
            let _ = unsafe { d.device_wait_idle() };
        }
        for b in self.staging.drain(..) {
            resources::destroy_buffer(ctx, alloc, b);
        }
        // SAFETY: the command buffer is no longer pending.
        unsafe { d.destroy_command_pool(self.pool, None) };
        result
    }
}
