//! Frames in flight and the deletion queue.
//!
//! Two frames in flight: while the GPU works on frame N, the CPU records
//! N+1. Each slot owns a command pool, a command buffer, a fence and its own
//! per-frame uniform buffer, so recording never touches memory the GPU may
//! still read. The frame loop waits only on the slot's fence; there is no
//! vkQueueWaitIdle or vkDeviceWaitIdle in it.
//!
//! Deletion: an object released while recording frame N may still be read
//! by frames N and N-1. When slot N mod 2 is reused at frame N+2, its fence
//! has proved frame N complete, and frame N-1 was proved complete one frame
//! earlier, so garbage released during frame N is freed then (Granite's
//! per-frame deletion queue).

use ash::vk;

use super::context::Context;
use super::error::{Check, GpuError};

pub const FRAMES_IN_FLIGHT: usize = 2;

/// Things released at frame `N`, freed once frame `N` is known complete.
#[derive(Debug)]
pub struct DeletionQueue<T> {
    pending: Vec<(u64, T)>,
}

impl<T> Default for DeletionQueue<T> {
    fn default() -> Self {
        Self { pending: Vec::new() }
    }
}

impl<T> DeletionQueue<T> {
    /// Release `item`, last used by frame `frame`.
    pub fn defer(&mut self, frame: u64, item: T) {
        self.pending.push((frame, item));
    }

    /// Everything released at or before `completed`, which must be a frame
    /// whose fence (and every earlier frame's) has signalled.
    pub fn collect(&mut self, completed: u64) -> Vec<T> {
        let (done, keep): (Vec<_>, Vec<_>) = std::mem::take(&mut self.pending).into_iter().partition(|(f, _)| *f <= completed);
        self.pending = keep;
        done.into_iter().map(|(_, t)| t).collect()
    }

    /// Everything, after the device is idle (teardown).
    pub fn drain(&mut self) -> Vec<T> {
        std::mem::take(&mut self.pending).into_iter().map(|(_, t)| t).collect()
    }

    pub fn len(&self) -> usize {
        self.pending.len()
    }

    pub fn is_empty(&self) -> bool {
        self.pending.is_empty()
    }
}

/// One frame-in-flight slot.
pub struct FrameSlot {
    pub pool: vk::CommandPool,
    pub cmd: vk::CommandBuffer,
    pub fence: vk::Fence,
    /// The frame number last submitted from this slot (None: never).
    pub submitted: Option<u64>,
}

pub fn create_slots(ctx: &Context) -> Result<Vec<FrameSlot>, GpuError> {
    let mut slots = Vec::with_capacity(FRAMES_IN_FLIGHT);
    for i in 0..FRAMES_IN_FLIGHT {
        let pool_info =
            vk::CommandPoolCreateInfo::default().queue_family_index(ctx.queue_family).flags(vk::CommandPoolCreateFlags::TRANSIENT);
        // SAFETY: valid device; the pool is destroyed in destroy_slots.
        let pool =
            unsafe { ctx.device.create_command_pool(&pool_info, None) }.check("vkCreateCommandPool", || format!("frame {i} pool"))?;
        ctx.set_name(pool, &format!("frame {i} command pool"));
        let ai = vk::CommandBufferAllocateInfo::default().command_pool(pool).level(vk::CommandBufferLevel::PRIMARY).command_buffer_count(1);
        // SAFETY: pool was just created on this device.
        let cmd = unsafe { ctx.device.allocate_command_buffers(&ai) }.check("vkAllocateCommandBuffers", || format!("frame {i}"))?[0];
        ctx.set_name(cmd, &format!("frame {i} commands"));
        // Signalled, so the first wait on a fresh slot returns at once.
        let fi = vk::FenceCreateInfo::default().flags(vk::FenceCreateFlags::SIGNALED);
        // SAFETY: valid device.
        let fence = unsafe { ctx.device.create_fence(&fi, None) }.check("vkCreateFence", || format!("frame {i} fence"))?;
        ctx.set_name(fence, &format!("frame {i} fence"));
        slots.push(FrameSlot { pool, cmd, fence, submitted: None });
    }
    Ok(slots)
}

/// Wait for the slot's last submission, then reset it for recording.
pub fn begin_slot(ctx: &Context, slot: &mut FrameSlot) -> Result<(), GpuError> {
    let what = || format!("frame {:?}", slot.submitted);
    // SAFETY: the fence belongs to this device; waiting has no other precondition.
    unsafe { ctx.device.wait_for_fences(&[slot.fence], true, u64::MAX) }.check("vkWaitForFences", what)?;
    // SAFETY: the fence is signalled, so the pool's command buffer is no
    // longer pending and both may be reset.
    unsafe {
        ctx.device.reset_fences(&[slot.fence]).check("vkResetFences", what)?;
        ctx.device.reset_command_pool(slot.pool, vk::CommandPoolResetFlags::empty()).check("vkResetCommandPool", what)?;
        let bi = vk::CommandBufferBeginInfo::default().flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT);
        ctx.device.begin_command_buffer(slot.cmd, &bi).check("vkBeginCommandBuffer", what)?;
    }
    Ok(())
}

pub fn destroy_slots(ctx: &Context, slots: Vec<FrameSlot>) {
    for s in slots {
        // SAFETY: called after every fence is waited (teardown); the command
        // buffer is freed with its pool.
        unsafe {
            ctx.device.destroy_fence(s.fence, None);
            ctx.device.destroy_command_pool(s.pool, None);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn garbage_is_held_until_its_frame_completes() {
        let mut q = DeletionQueue::default();
        q.defer(5, "a");
        q.defer(6, "b");
        assert!(q.collect(4).is_empty());
        assert_eq!(q.collect(5), vec!["a"]);
        assert_eq!(q.len(), 1);
        assert_eq!(q.collect(7), vec!["b"]);
        assert!(q.is_empty());
    }

    #[test]
    fn drain_frees_everything_at_teardown() {
        let mut q = DeletionQueue::default();
        q.defer(100, 1);
        q.defer(101, 2);
        assert_eq!(q.drain(), vec![1, 2]);
        assert!(q.is_empty());
    }
}
