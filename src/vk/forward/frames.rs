//! The frame loop of the forward renderer: per frame, wait for the slot's
//! fence (the frame two back), free what the deletion queue says is safe,
//! read that slot's timestamps, write the slot's uniforms, record, submit;
//! then wait for the last frames and read back the final one.

use std::time::Instant;

use ash::vk;
use gpu_allocator::MemoryLocation;
use gpu_allocator::vulkan::Allocator;

use super::ForwardRenderer;
use crate::passes::forward::{cull_to_view, draw_list};
use crate::render::{FrameStats, RenderOutput};
use crate::scene::Scene;
use crate::vk::draw;
use crate::vk::error::{Check, GpuError};
use crate::vk::frame::{self, FRAMES_IN_FLIGHT};
use crate::vk::resources::{self, Buffer};

impl ForwardRenderer<'_> {
    pub(super) fn write_frame_uniforms(&mut self, slot: usize, scene: &Scene, t: f32) -> Result<(), GpuError> {
        let (w, h) = (self.settings.width as f32, self.settings.height as f32);
        // A rotated swapchain (preTransform) is sized in the display's native
        // orientation: the picture's aspect is the other way round, and clip
        // space turns back by the transform (negated: naga flips Y after us).
        let aspect = if self.quarter_turns % 2 == 1 { h / w } else { w / h };
        let origin = self.origin;
        let cam = &scene.camera;
        let mut view_proj = cam.view_proj_relative(aspect, origin);
        if self.quarter_turns != 0 {
            view_proj = glam::Mat4::from_rotation_z(-(self.quarter_turns as f32) * std::f32::consts::FRAC_PI_2) * view_proj;
        }
        self.view_proj = view_proj;
        let mut bytes = draw::frame_uniforms(scene, view_proj, cam.position_relative(origin), origin, None);
        draw::set_exposure(&mut bytes, self.settings.exposure);
        draw::set_screen(&mut bytes, self.settings.width, self.settings.height);
        self.plan_planar(slot, scene, aspect, t)?;
        self.plan_cube(slot);
        let dst = self.frame_ubos[slot].mapped_mut().ok_or_else(|| GpuError::Unsupported("frame uniforms not host-visible".into()))?;
        dst[..bytes.len()].copy_from_slice(&bytes);
        Ok(())
    }

    /// Render `frames` more frames (whatever `settings.frames` says) and
    /// return their numbers: how the suite interleaves configurations.
    pub fn render_frames(&mut self, scene: &Scene, frames: u32) -> Result<Vec<FrameStats>, GpuError> {
        let keep = std::mem::replace(&mut self.settings.frames, frames);
        let out = self.render(scene);
        self.settings.frames = keep;
        Ok(out?.frames)
    }

    /// Render `frames` more frames as [`Self::render_frames`] does, but
    /// record no draw in any pass: the frame's fixed cost. Every pass this
    /// renderer runs for `scene` still begins, clears, stores and builds its
    /// mip chain, in the same shape (one subpass or two) as the frame with its
    /// draws; a scene emptied of its instances would run a different frame
    /// (no dynamic passes, and the two-subpass shape, whose tone-map triangle
    /// shades every pixel). `profile --breakdown`'s empty row.
    pub fn render_frames_without_draws(&mut self, scene: &Scene, frames: u32) -> Result<Vec<FrameStats>, GpuError> {
        self.without_draws = true;
        let out = self.render_frames(scene, frames);
        self.without_draws = false;
        out
    }

    /// Render `settings.frames` frames of `scene`; read back the last.
    pub fn render(&mut self, scene: &Scene) -> Result<RenderOutput, GpuError> {
        let frames = self.settings.frames.max(1);
        let (w, h) = (self.settings.width, self.settings.height);
        let mut alloc = self.alloc.take().ok_or_else(|| GpuError::Unsupported("allocator missing".into()))?;
        let result = self.render_inner(scene, frames, &mut alloc);
        self.alloc = Some(alloc);
        let (ldr_buf, hdr_buf, stats) = result?;
        let ldr = ldr_buf.mapped().map(|m| m[..(w * h * 4) as usize].to_vec()).unwrap_or_default();
        let hdr = match hdr_buf.as_ref().and_then(|b| b.mapped()) {
            Some(m) => Some(crate::hdr::decode_hdr(m, self.config.hdr_format, (w * h) as usize)),
            // Asked for, but nothing was drawn: the frame is the clear colour.
            None if self.settings.hdr_readback => Some(vec![[0.0; 3]; (w * h) as usize]),
            None => None,
        };
        let alloc = self.alloc.as_mut().ok_or_else(|| GpuError::Unsupported("allocator missing".into()))?;
        resources::destroy_buffer(self.ctx, alloc, ldr_buf);
        if let Some(b) = hdr_buf {
            resources::destroy_buffer(self.ctx, alloc, b);
        }
        Ok(RenderOutput { width: w, height: h, ldr_rgba8: ldr, hdr_rgb: hdr, frames: stats })
    }

    #[allow(clippy::type_complexity)]
    fn render_inner(
        &mut self,
        scene: &Scene,
        frames: u32,
        alloc: &mut Allocator,
    ) -> Result<(Buffer, Option<Buffer>, Vec<FrameStats>), GpuError> {
        let ctx = self.ctx;
        let (ldr_buf, hdr_buf) = self.readback_buffers(alloc)?;
        let mut stats: Vec<FrameStats> = Vec::with_capacity(frames as usize);
        let base = self.frame;
        let mut last_end = Instant::now();
        for f in 0..frames {
            let s = (self.frame % FRAMES_IN_FLIGHT as u64) as usize;
            let t_wait = Instant::now();
            frame::begin_slot(ctx, &mut self.slots[s])?;
            let waited = t_wait.elapsed();
            // The slot's previous frame (two back) and the one before it are done.
            if let Some(done) = self.slots[s].submitted {
                for g in self.garbage.collect(done) {
                    self.free(g, alloc);
                }
            }
            self.collect_slot(s, base, &mut stats)?;
            let t = scene.clock.at_frame(f);
            let t_rec = Instant::now();
            self.write_frame_uniforms(s, scene, t)?;
            let probe = self.probe.as_ref();
            let mut draws = draw_list(scene, t, &|i, m| probe.is_some_and(|p| p.contained(scene, i, m)));
            cull_to_view(scene, &mut draws, self.view_proj, self.origin);
            if self.settings.scene_order {
                crate::passes::forward::scene_order(&mut draws);
            }
            if self.without_draws {
                draws.clear();
            }
            let last = f + 1 == frames;
            self.record(s, &draws, if last { Some((&ldr_buf, hdr_buf.as_ref())) } else { None }, None)?;
            let recorded = t_rec.elapsed();
            let slot = &mut self.slots[s];
            let cmds = [slot.cmd];
            let submit = vk::SubmitInfo::default().command_buffers(&cmds);
            let t_submit = Instant::now();
            // SAFETY: the command buffer was ended by record(); the fence was reset in begin_slot.
            unsafe { ctx.device.queue_submit(ctx.queue, &[submit], slot.fence) }.check("vkQueueSubmit", || "forward pass".into())?;
            let submitted = t_submit.elapsed();
            slot.submitted = Some(self.frame);
            let now = Instant::now();
            stats.push(FrameStats {
                cpu_record_ms: recorded.as_secs_f64() * 1e3,
                cpu_submit_ms: submitted.as_secs_f64() * 1e3,
                cpu_wait_ms: waited.as_secs_f64() * 1e3,
                frame_ms: (now - last_end).as_secs_f64() * 1e3,
                gpu_ms: None,
                passes: Vec::new(),
                contained_draws: draws.iter().filter(|d| d.key.contained && self.pipelines.contains_key(&d.key)).count(),
                fragments: None,
                shaded: None,
            });
            last_end = now;
            self.frame += 1;
        }
        // Wait for the final frames (not in the loop: the run is over).
        for i in 0..FRAMES_IN_FLIGHT {
            let s = &self.slots[i];
            // SAFETY: waiting on this device's fences.
            unsafe { ctx.device.wait_for_fences(&[s.fence], true, u64::MAX) }.check("vkWaitForFences", || "forward pass".into())?;
            self.collect_slot(i, base, &mut stats)?;
        }
        Ok((ldr_buf, hdr_buf, stats))
    }

    /// The readback buffers of the last frame: the LDR output, and the HDR
    /// colour where the caller asked for it.
    fn readback_buffers(&self, alloc: &mut Allocator) -> Result<(Buffer, Option<Buffer>), GpuError> {
        let (w, h) = (self.settings.width, self.settings.height);
        let buffer = |alloc: &mut Allocator, name: &str, bytes: u64| {
            resources::create_buffer(self.ctx, alloc, name, bytes, vk::BufferUsageFlags::TRANSFER_DST, MemoryLocation::GpuToCpu)
        };
        let ldr = buffer(alloc, "ldr readback", u64::from(w * h * 4))?;
        let hdr = match self.config.hdr_readback {
            true => Some(buffer(alloc, "hdr readback", u64::from(w * h) * u64::from(self.config.hdr_format.bytes_per_pixel()))?),
            false => None,
        };
        Ok((ldr, hdr))
    }

    /// Slot `s`'s finished frame, if any: its pass timestamps and fragment
    /// counts into its entry of `stats` (frames submitted by an earlier
    /// render() call, before `base`, have no entry here).
    fn collect_slot(&mut self, s: usize, base: u64, stats: &mut [FrameStats]) -> Result<(), GpuError> {
        let Some(done) = self.slots[s].submitted else { return Ok(()) };
        let gpu_ms = match self.queries.get(s) {
            Some(&q) => Some(self.read_pass_timestamps(q)?),
            None => None,
        };
        let counts = self.read_fragments(s)?;
        if let Some(st) = done.checked_sub(base).and_then(|i| stats.get_mut(i as usize)) {
            if let Some(passes) = gpu_ms {
                set_gpu(st, passes);
            }
            (st.fragments, st.shaded) = counts;
        }
        Ok(())
    }

    /// Fragment-shader invocations and samples past the depth test of slot
    /// `s`'s last frame (each None where the device cannot count it).
    fn read_fragments(&self, s: usize) -> Result<(Option<u64>, Option<u64>), GpuError> {
        let read = |pool: &[vk::QueryPool], what: &str| -> Result<Option<u64>, GpuError> {
            let Some(&q) = pool.get(s) else { return Ok(None) };
            let mut n = [0u64; 1];
            // SAFETY: the slot's fence has signalled, so the query was written.
            unsafe { self.ctx.device.get_query_pool_results(q, 0, &mut n, vk::QueryResultFlags::TYPE_64) }
                .check("vkGetQueryPoolResults", || what.into())?;
            Ok(Some(n[0]))
        };
        Ok((read(&self.stats_queries, "fragment statistics")?, read(&self.shaded_queries, "shaded fragments")?))
    }

    /// GPU milliseconds from the frame's first timestamp to its last.
    pub(super) fn read_timestamps(&self, q: vk::QueryPool) -> Result<f64, GpuError> {
        let passes = self.read_pass_timestamps(q)?;
        Ok(passes.iter().map(|p| p.1).sum())
    }

    /// Each frame-graph step's GPU milliseconds, between its two boundary
    /// timestamps, named as the step.
    pub(super) fn read_pass_timestamps(&self, q: vk::QueryPool) -> Result<Vec<(String, f64)>, GpuError> {
        let slot = self.queries.iter().position(|p| *p == q).unwrap_or(0);
        let graph = self.slot_graph(slot);
        let mut ts = vec![0u64; 2 * graph.steps.len()];
        // SAFETY: the slot's fence has signalled, so every query is written.
        unsafe { self.ctx.device.get_query_pool_results(q, 0, &mut ts, vk::QueryResultFlags::TYPE_64) }
            .check("vkGetQueryPoolResults", || "frame timestamps".into())?;
        let period = f64::from(self.ctx.limits().timestamp_period);
        let ms = |a: u64, b: u64| (b.wrapping_sub(a) & self.ctx.timestamp_mask()) as f64 * period / 1e6;
        Ok(graph.steps.iter().zip(ts.chunks_exact(2)).map(|(s, t)| (s.name.to_string(), ms(t[0], t[1]))).collect())
    }
}

/// One row per step of the frame graph (the tone map is the main pass's
/// second subpass, on tile, so it has no timestamp of its own); the frame's
/// GPU time is their sum.
fn set_gpu(st: &mut FrameStats, passes: Vec<(String, f64)>) {
    st.gpu_ms = Some(passes.iter().map(|p| p.1).sum());
    st.passes = passes;
}
