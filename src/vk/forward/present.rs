//! The present half of the frame loop: the headless frame (slot fence,
//! deletion queue, timestamps, uniforms, draw list, record, submit) with a
//! swapchain image as its output and two semaphores around it.
//!
//! Order matters for a frame that cannot be drawn: the slot's fence is
//! waited, then the image acquired, and only then is the fence reset. An
//! OUT_OF_DATE acquire therefore leaves the slot untouched (its fence still
//! signalled) and the frame is skipped, to be retried after recreation;
//! resetting first would leave a fence that nothing will ever signal.

use std::time::Instant;

use ash::vk;

use super::ForwardRenderer;
use crate::passes::forward::{cull_to_view, draw_list};
use crate::render::FrameStats;
use crate::scene::Scene;
use crate::vk::error::{Check, GpuError};
use crate::vk::frame::{self, FRAMES_IN_FLIGHT};
use crate::vk::swapchain::{PresentStatus, Swapchain};

/// What one call to [`ForwardRenderer::present_frame`] did.
#[derive(Clone, Debug, PartialEq)]
pub struct PresentedFrame {
    pub status: PresentStatus,
    /// This frame's number and CPU timings (GPU time comes later, see `completed`).
    pub frame: Option<(u64, FrameStats)>,
    /// An earlier frame whose slot was reused: its number and GPU time.
    pub completed: Option<(u64, f64)>,
}

impl PresentedFrame {
    fn skipped() -> Self {
        PresentedFrame { status: PresentStatus::Skipped, frame: None, completed: None }
    }
}

impl ForwardRenderer<'_> {
    /// Render `scene` at animation time `t` into the next swapchain image and
    /// present it. A stale swapchain is recreated first (through the deletion
    /// queues, without waiting for the device); a zero-sized or out-of-date one
    /// skips the frame.
    pub fn present_frame(&mut self, scene: &Scene, t: f32, sc: &mut Swapchain) -> Result<PresentedFrame, GpuError> {
        let ctx = self.ctx;
        if !sc.refresh(ctx, self.frame.saturating_sub(1))? {
            return Ok(PresentedFrame::skipped());
        }
        if sc.generation() != self.present_generation {
            let (w, h) = sc.extent();
            self.retarget(w, h, sc.views())?;
            self.present_generation = sc.generation();
            self.quarter_turns = sc.quarter_turns();
        }
        let s = (self.frame % FRAMES_IN_FLIGHT as u64) as usize;
        let t_wait = Instant::now();
        let fence = self.slots[s].fence;
        // SAFETY: waiting on this renderer's own fence.
        unsafe { ctx.device.wait_for_fences(&[fence], true, u64::MAX) }.check("vkWaitForFences", || "present".into())?;
        let Some((image, acquired)) = sc.acquire(s)? else { return Ok(PresentedFrame::skipped()) };
        frame::begin_slot(ctx, &mut self.slots[s])?;
        let waited = t_wait.elapsed();
        let mut completed = None;
        if let Some(done) = self.slots[s].submitted {
            let mut alloc = self.alloc.take().ok_or_else(|| GpuError::Unsupported("allocator missing".into()))?;
            for g in self.garbage.collect(done) {
                self.free(g, &mut alloc);
            }
            self.alloc = Some(alloc);
            sc.collect(ctx, done);
            if let Some(&q) = self.queries.get(s) {
                completed = Some((done, self.read_timestamps(q)?));
            }
        }
        let t_rec = Instant::now();
        self.write_frame_uniforms(s, scene, t)?;
        let probe = self.probe.as_ref();
        let mut draws = draw_list(scene, t, &|i, m| probe.is_some_and(|p| p.contained(scene, i, m)));
        cull_to_view(scene, &mut draws, self.view_proj, self.origin);
        self.record(s, &draws, None, Some(image))?;
        let recorded = t_rec.elapsed();
        let slot = &mut self.slots[s];
        let (cmds, waits, signals) = ([slot.cmd], [acquired], [sc.render_done(image)]);
        // The acquire is waited where the output attachment is first written.
        let stages = [vk::PipelineStageFlags::COLOR_ATTACHMENT_OUTPUT];
        let submit = vk::SubmitInfo::default()
            .wait_semaphores(&waits)
            .wait_dst_stage_mask(&stages)
            .command_buffers(&cmds)
            .signal_semaphores(&signals);
        let t_submit = Instant::now();
        // SAFETY: the command buffer was ended by record(); the fence was reset
        // in begin_slot; the semaphores belong to the live swapchain.
        unsafe { ctx.device.queue_submit(ctx.queue, &[submit], slot.fence) }.check("vkQueueSubmit", || "present frame".into())?;
        slot.submitted = Some(self.frame);
        let status = sc.present(ctx, image)?;
        let submitted = t_submit.elapsed();
        let stats = FrameStats {
            cpu_record_ms: recorded.as_secs_f64() * 1e3,
            cpu_submit_ms: submitted.as_secs_f64() * 1e3,
            cpu_wait_ms: waited.as_secs_f64() * 1e3,
            ..FrameStats::default()
        };
        let number = self.frame;
        self.frame += 1;
        Ok(PresentedFrame { status, frame: Some((number, stats)), completed })
    }

    /// The frame number the next frame will get.
    pub fn next_frame(&self) -> u64 {
        self.frame
    }
}
