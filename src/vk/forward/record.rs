//! Recording one frame: the frame graph's steps in order, each between a
//! pair of timestamps at its render-pass boundaries, with the graph's
//! derived barriers before it; the main pass (shade, then tone-map via the
//! input attachment, or both in one subpass); on the last frame the
//! readback copies.

use ash::vk;

use super::ForwardRenderer;
use crate::passes::dynamic::{CUBE_IMAGE, CUBE_MIPS, CUBE_PASS, PLANAR_IMAGE, PLANAR_MIPS, PLANAR_PASS};
use crate::passes::forward::{Draw, MAIN_PASS, PipelineKey, split_at};
use crate::reflect::planar_reach::PixelRect;
use crate::vk::draw::{self, DrawTarget};
use crate::vk::error::{Check, GpuError};
use crate::vk::graph::{GraphImage, record_barriers};
use crate::vk::resources::Buffer;

/// Reverse-Z clears depth to 0 (the far plane); colour to opaque black.
pub(super) fn clear_values(desc: &crate::passes::desc::RenderPassDesc, color: [f32; 4]) -> Vec<vk::ClearValue> {
    desc.attachments
        .iter()
        .map(|a| {
            if a.format.is_depth() {
                vk::ClearValue { depth_stencil: vk::ClearDepthStencilValue { depth: 0.0, stencil: 0 } }
            } else {
                vk::ClearValue { color: vk::ClearColorValue { float32: color } }
            }
        })
        .collect()
}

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
        let framebuffer = match image {
            Some(i) => *targets
                .present_framebuffers
                .get(i as usize)
                .ok_or_else(|| GpuError::Unsupported(format!("no framebuffer for image {i}")))?,
            None => targets.framebuffer,
        };
        let graph = self.slot_graph(s);
        let steps = graph.steps.len() as u32;
        let planar_on = graph.step(PLANAR_PASS).is_some();
        // The reflector samples the planar image only in frames that made
        // it, and only where the reflection can show (its reach).
        let reflector = self.planar.as_ref().filter(|_| planar_on).map(|p| p.reflector.instance).zip(self.planar_reach[s]);
        let full = PixelRect::full(targets.extent.width, targets.extent.height);
        // The cube's reflectors sample it only in frames that drew into it.
        let cube_targets = self.cube.as_ref().filter(|_| graph.step(CUBE_PASS).is_some()).map_or(&[][..], |c| &c.targets[..]);
        let main_draws: Vec<Draw> = draws
            .iter()
            .flat_map(|d| {
                let own = Draw { key: PipelineKey { planar: false, dyn_cube: cube_targets.contains(&d.instance), ..d.key }, ..*d };
                match reflector.filter(|(i, _)| *i == d.instance) {
                    Some((_, reach)) => split_at(own, PipelineKey { planar: true, ..own.key }, reach.frame, full),
                    None => vec![own],
                }
            })
            .collect();
        let query = self.queries.get(s).copied();
        // SAFETY: cmd is recording (begin_slot); the pool is this slot's, sized 2 per step.
        unsafe {
            if let Some(q) = query {
                d.cmd_reset_query_pool(cmd, q, 0, 2 * steps);
            }
        }
        let images = |name: &str| self.graph_image(s, name);
        for (i, step) in graph.steps.iter().enumerate() {
            record_barriers(ctx, cmd, &graph.before[i], &images);
            // SAFETY: as above; timestamps only at render-pass boundaries.
            unsafe {
                if let Some(q) = query {
                    d.cmd_write_timestamp(cmd, vk::PipelineStageFlags::TOP_OF_PIPE, q, 2 * i as u32);
                }
            }
            match step.name {
                MAIN_PASS => self.record_main(s, &main_draws, readback.is_some(), framebuffer)?,
                PLANAR_PASS => self.record_planar(s, draws)?,
                PLANAR_MIPS => self.record_planar_mips(cmd)?,
                CUBE_PASS => self.record_cube(s, draws)?,
                CUBE_MIPS => self.record_cube_mips(s)?,
                other => return Err(GpuError::Unsupported(format!("no recorder for pass {other:?}"))),
            }
            // SAFETY: as above.
            unsafe {
                if let Some(q) = query {
                    d.cmd_write_timestamp(cmd, vk::PipelineStageFlags::BOTTOM_OF_PIPE, q, 2 * i as u32 + 1);
                }
            }
        }
        if let Some((ldr, hdr)) = readback {
            self.record_readback(cmd, ldr, hdr)?;
        }
        // SAFETY: cmd is recording.
        unsafe { d.end_command_buffer(cmd) }.check("vkEndCommandBuffer", || "forward pass".into())?;
        Ok(())
    }

    /// The image a frame-graph step of slot `s` names: a dynamic pass's, or
    /// one of the main pass's targets (by attachment name).
    fn graph_image(&self, s: usize, name: &str) -> Option<GraphImage> {
        if let Some(p) = self.planar.as_ref().filter(|_| name == PLANAR_IMAGE) {
            return Some(GraphImage {
                raw: p.target.color.raw,
                aspect: vk::ImageAspectFlags::COLOR,
                levels: p.target.levels,
                layers: (0, 1),
            });
        }
        if let Some(c) = self.cube.as_ref().filter(|_| name == CUBE_IMAGE) {
            let layers = self.cube_faces[s];
            return Some(GraphImage { raw: c.cube.raw, aspect: vk::ImageAspectFlags::COLOR, levels: c.levels, layers });
        }
        let targets = self.targets.as_ref()?;
        let i = self.desc.attachments.iter().position(|a| a.name == name)?;
        let img = targets.images.get(i)?;
        let depth = self.desc.attachments[i].format.is_depth();
        Some(GraphImage {
            raw: img.raw,
            aspect: if depth { vk::ImageAspectFlags::DEPTH } else { vk::ImageAspectFlags::COLOR },
            levels: 1,
            layers: (0, 1),
        })
    }

    /// The main pass: shade (and tone-map) into the output.
    fn record_main(&self, s: usize, draws: &[Draw], readback: bool, framebuffer: vk::Framebuffer) -> Result<(), GpuError> {
        let ctx = self.ctx;
        let d = &ctx.device;
        let cmd = self.slots[s].cmd;
        let targets = self.targets.as_ref().ok_or_else(|| GpuError::Unsupported("no render targets".into()))?;
        let scene = self.scene.as_ref().ok_or_else(|| GpuError::Unsupported("no scene".into()))?;
        let extent = targets.extent;
        let clears = clear_values(&self.desc, [0.0, 0.0, 0.0, 1.0]);
        let area = vk::Rect2D { offset: vk::Offset2D::default(), extent };
        let viewport =
            vk::Viewport { x: 0.0, y: 0.0, width: extent.width as f32, height: extent.height as f32, min_depth: 0.0, max_depth: 1.0 };
        // SAFETY: cmd is in the recording state (begin_slot); every handle used
        // below is owned by this renderer and outlives the submission (it is
        // destroyed only after all fences are waited, or via the deletion queue).
        unsafe {
            let stats = self.stats_queries.get(s).copied();
            if let Some(q) = stats {
                d.cmd_reset_query_pool(cmd, q, 0, 1);
                d.cmd_begin_query(cmd, q, 0, vk::QueryControlFlags::empty());
            }
            let shaded = self.shaded_queries.get(s).copied();
            if let Some(q) = shaded {
                d.cmd_reset_query_pool(cmd, q, 0, 1);
            }
            ctx.begin_label(cmd, "forward");
            let pass = match (readback, self.readback_pass) {
                (true, Some(rp)) => rp,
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
                planar: self.planar.as_ref().map(|p| p.sample_set).or(self.cube.as_ref().and_then(|c| c.own_set)),
                area,
            };
            // Only the scene's draws: the query begins and ends in this subpass.
            if let Some(q) = shaded {
                d.cmd_begin_query(cmd, q, 0, vk::QueryControlFlags::PRECISE);
            }
            draw::record_draws(ctx, cmd, scene, draws, &target);
            if let Some(q) = shaded {
                d.cmd_end_query(cmd, q, 0);
            }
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
        }
        Ok(())
    }

    /// Copy the output (and the stored HDR) to the host buffers.
    fn record_readback(&self, cmd: vk::CommandBuffer, ldr: &Buffer, hdr: Option<&Buffer>) -> Result<(), GpuError> {
        let ctx = self.ctx;
        let d = &ctx.device;
        let targets = self.targets.as_ref().ok_or_else(|| GpuError::Unsupported("no render targets".into()))?;
        let extent = targets.extent;
        // SAFETY: cmd is recording; the images are in TRANSFER_SRC (the pass's
        // final layout for a readback consumer) and the buffers outlive the frame.
        unsafe {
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
            let mb =
                vk::MemoryBarrier::default().src_access_mask(vk::AccessFlags::TRANSFER_WRITE).dst_access_mask(vk::AccessFlags::HOST_READ);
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
        Ok(())
    }
}
