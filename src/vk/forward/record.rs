//! Recording one frame of the forward pass: timestamps at the pass
//! boundary, the render pass (shade, then tone-map via the input
//! attachment, or both in one subpass), and on the last frame the readback
//! copies.

use ash::vk;

use super::ForwardRenderer;
use crate::passes::forward::Draw;
use crate::vk::draw::{self, DrawTarget};
use crate::vk::error::{Check, GpuError};
use crate::vk::resources::Buffer;

impl ForwardRenderer<'_> {
    /// Record frame slot `s`. With `readback`, also copy the output (and HDR)
    /// to the host buffers; with `image`, render into that swapchain image.
    pub(super) fn record(
        &self,
        s: usize,
        draws: &[Draw],
        readback: Option<(&Buffer, Option<&Buffer>)>,
        image: Option<u32>,
    ) -> Result<(), GpuError> {
        let ctx = self.ctx;
        let d = &ctx.device;
        let cmd = self.slots[s].cmd;
        let targets = self.targets.as_ref().ok_or_else(|| GpuError::Unsupported("no render targets".into()))?;
        let scene = self.scene.as_ref().ok_or_else(|| GpuError::Unsupported("no scene".into()))?;
        let extent = targets.extent;
        let framebuffer = match image {
            Some(i) => *targets
                .present_framebuffers
                .get(i as usize)
                .ok_or_else(|| GpuError::Unsupported(format!("no framebuffer for image {i}")))?,
            None => targets.framebuffer,
        };
        let clears: Vec<vk::ClearValue> = self
            .desc
            .attachments
            .iter()
            .map(|a| {
                if a.format.is_depth() {
                    // Reverse-Z: the far plane is 0.
                    vk::ClearValue { depth_stencil: vk::ClearDepthStencilValue { depth: 0.0, stencil: 0 } }
                } else {
                    vk::ClearValue { color: vk::ClearColorValue { float32: [0.0, 0.0, 0.0, 1.0] } }
                }
            })
            .collect();
        let area = vk::Rect2D { offset: vk::Offset2D::default(), extent };
        let viewport =
            vk::Viewport { x: 0.0, y: 0.0, width: extent.width as f32, height: extent.height as f32, min_depth: 0.0, max_depth: 1.0 };
        // SAFETY: cmd is in the recording state (begin_slot); every handle used
        // below is owned by this renderer and outlives the submission (it is
        // destroyed only after all fences are waited, or via the deletion queue).
        unsafe {
            if let Some(&q) = self.queries.get(s) {
                d.cmd_reset_query_pool(cmd, q, 0, 2);
                d.cmd_write_timestamp(cmd, vk::PipelineStageFlags::TOP_OF_PIPE, q, 0);
            }
            let stats = self.stats_queries.get(s).copied();
            if let Some(q) = stats {
                d.cmd_reset_query_pool(cmd, q, 0, 1);
                d.cmd_begin_query(cmd, q, 0, vk::QueryControlFlags::empty());
            }
            ctx.begin_label(cmd, "forward");
            let pass = match (readback, self.readback_pass) {
                (Some(_), Some(rp)) => rp,
                _ => self.render_pass,
            };
            let rp = vk::RenderPassBeginInfo::default().render_pass(pass).framebuffer(framebuffer).render_area(area).clear_values(&clears);
            d.cmd_begin_render_pass(cmd, &rp, vk::SubpassContents::INLINE);
            ctx.begin_label(cmd, if self.tonemap_pipeline.is_some() { "shade hdr" } else { "shade ldr" });
            d.cmd_set_viewport(cmd, 0, &[viewport]);
            d.cmd_set_scissor(cmd, 0, &[area]);
            let target = DrawTarget {
                layout: self.mesh_pl,
                pipelines: &self.pipelines,
                frame_set: self.frame_sets[s],
                origin: self.origin,
                probes: self.probe.as_ref().map(|p| p.binding()),
            };
            draw::record_draws(ctx, cmd, scene, draws, &target);
            ctx.end_label(cmd);
            if let (Some(p), Some(set)) = (self.tonemap_pipeline, self.tonemap_set) {
                d.cmd_next_subpass(cmd, vk::SubpassContents::INLINE);
                ctx.begin_label(cmd, "tonemap");
                d.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::GRAPHICS, p);
                d.cmd_bind_descriptor_sets(cmd, vk::PipelineBindPoint::GRAPHICS, self.tonemap_pl, 0, &[set], &[]);
                d.cmd_push_constants(cmd, self.tonemap_pl, vk::ShaderStageFlags::FRAGMENT, 0, &self.settings.exposure.to_le_bytes());
                d.cmd_draw(cmd, 3, 1, 0, 0);
                ctx.end_label(cmd);
            }
            // The probe-box overlay, in the last subpass (its pipeline is made for it).
            if let Some(w) = &self.wireframe {
                ctx.begin_label(cmd, "probe boxes");
                w.record(ctx, cmd, self.view_proj);
                ctx.end_label(cmd);
            }
            d.cmd_end_render_pass(cmd);
            if let Some(q) = stats {
                d.cmd_end_query(cmd, q, 0);
            }
            ctx.end_label(cmd);
            if let Some(&q) = self.queries.get(s) {
                d.cmd_write_timestamp(cmd, vk::PipelineStageFlags::BOTTOM_OF_PIPE, q, 1);
            }
            if let Some((ldr, hdr)) = readback {
                ctx.begin_label(cmd, "readback");
                let copy = |img: vk::Image, buf: &Buffer| {
                    let region = vk::BufferImageCopy::default()
                        .image_subresource(vk::ImageSubresourceLayers {
                            aspect_mask: vk::ImageAspectFlags::COLOR,
                            mip_level: 0,
                            base_array_layer: 0,
                            layer_count: 1,
                        })
                        .image_extent(vk::Extent3D { width: extent.width, height: extent.height, depth: 1 });
                    d.cmd_copy_image_to_buffer(cmd, img, vk::ImageLayout::TRANSFER_SRC_OPTIMAL, buf.raw, &[region]);
                };
                copy(targets.images[self.idx.output].raw, ldr);
                if let (Some(hdr), Some(i)) = (hdr, self.idx.hdr_resolved) {
                    copy(targets.images[i].raw, hdr);
                }
                let mb = vk::MemoryBarrier::default()
                    .src_access_mask(vk::AccessFlags::TRANSFER_WRITE)
                    .dst_access_mask(vk::AccessFlags::HOST_READ);
                d.cmd_pipeline_barrier(
                    cmd,
                    vk::PipelineStageFlags::TRANSFER,
                    vk::PipelineStageFlags::HOST,
                    vk::DependencyFlags::empty(),
                    &[mb],
                    &[],
                    &[],
                );
                ctx.end_label(cmd);
            }
            d.end_command_buffer(cmd).check("vkEndCommandBuffer", || "forward pass".into())?;
        }
        Ok(())
    }
}
