//! The renderer's lifetime events: freeing what the deletion queue
//! releases, a resize (new targets at the new size, the old ones deferred),
//! and teardown once every fence has signalled.

use ash::vk;
use gpu_allocator::vulkan::Allocator;

use super::tonemap::write_input_set;
use super::{ForwardRenderer, Garbage, frame, targets};
use crate::vk::error::{Check, GpuError};
use crate::vk::resources;

impl ForwardRenderer<'_> {
    pub(super) fn free(&self, g: Garbage, alloc: &mut Allocator) {
        match g {
            Garbage::Targets(t) => targets::destroy_targets(self.ctx, alloc, t),
            Garbage::Wireframe(w) => w.destroy(self.ctx),
            // SAFETY: the set's last use has completed (deletion-queue contract).
            Garbage::DescriptorSet(set) => unsafe {
                let _ = self.ctx.device.free_descriptor_sets(self.pool, &[set]);
            },
            Garbage::Planar(t, set) => {
                t.destroy(self.ctx, alloc);
                if let Some(p) = &self.planar {
                    p.free_set(self.ctx, set);
                }
            }
        }
    }

    /// Change the render size. The old attachments and tone-map set may still
    /// be in use by the frames in flight, so they go to the deletion queue
    /// instead of being destroyed; no wait happens here.
    pub fn resize(&mut self, width: u32, height: u32) -> Result<(), GpuError> {
        self.retarget(width, height, &[])
    }

    /// [`Self::resize`], with the swapchain's views as the presented output.
    pub(super) fn retarget(&mut self, width: u32, height: u32, present_views: &[vk::ImageView]) -> Result<(), GpuError> {
        let ctx = self.ctx;
        let alloc = self.alloc.as_mut().ok_or_else(|| GpuError::Unsupported("allocator missing".into()))?;
        let extent = vk::Extent2D { width, height };
        let target_desc = self.readback_desc.as_ref().unwrap_or(&self.desc);
        let rp = self.readback_pass.unwrap_or(self.render_pass);
        let new = targets::create_targets_presenting(ctx, alloc, target_desc, rp, extent, present_views)?;
        let set = match self.idx.hdr_resolved {
            Some(hdr) => {
                let layouts = [self.tonemap_layout];
                let ai = vk::DescriptorSetAllocateInfo::default().descriptor_pool(self.pool).set_layouts(&layouts);
                // SAFETY: the pool keeps a spare set for exactly this.
                let set =
                    unsafe { ctx.device.allocate_descriptor_sets(&ai) }.check("vkAllocateDescriptorSets", || "tonemap (resize)".into())?[0];
                Some(write_input_set(ctx, set, new.images[hdr].view))
            }
            None => None,
        };
        // The last frame recorded used the old objects.
        let last = self.frame.saturating_sub(1);
        if let Some(old) = self.targets.replace(new) {
            self.garbage.defer(last, Garbage::Targets(old));
        }
        if let Some(old) = std::mem::replace(&mut self.tonemap_set, set) {
            self.garbage.defer(last, Garbage::DescriptorSet(old));
        }
        // The planar pass is sized by the frame (the dynamic cube is not).
        if let Some(p) = self.planar.as_mut() {
            let cube = self.cube.as_ref().map(|c| (c.cube.view, c.sampler));
            let (t, old) = p.retarget(ctx, alloc, extent, cube)?;
            self.garbage.defer(last, Garbage::Planar(t, old));
        }
        self.settings.width = width;
        self.settings.height = height;
        Ok(())
    }
}

impl Drop for ForwardRenderer<'_> {
    fn drop(&mut self) {
        let ctx = self.ctx;
        for s in &self.slots {
            // SAFETY: waiting on our own fences before destroying what they guard.
            let _ = unsafe { ctx.device.wait_for_fences(&[s.fence], true, u64::MAX) };
        }
        let Some(mut alloc) = self.alloc.take() else { return };
        for g in self.garbage.drain() {
            self.free(g, &mut alloc);
        }
        if let Some(w) = self.wireframe.take() {
            w.destroy(ctx);
        }
        frame::destroy_slots(ctx, std::mem::take(&mut self.slots));
        // SAFETY: every submission has completed (fences above), so nothing below is in use.
        unsafe {
            for q in self.queries.drain(..).chain(self.stats_queries.drain(..)).chain(self.shaded_queries.drain(..)) {
                ctx.device.destroy_query_pool(q, None);
            }
            for p in self.pipelines.values() {
                ctx.device.destroy_pipeline(*p, None);
            }
            if let Some(p) = self.tonemap_pipeline {
                ctx.device.destroy_pipeline(p, None);
            }
            ctx.device.destroy_pipeline_layout(self.mesh_pl, None);
            ctx.device.destroy_pipeline_layout(self.tonemap_pl, None);
            ctx.device.destroy_descriptor_pool(self.pool, None);
            ctx.device.destroy_descriptor_set_layout(self.frame_layout, None);
            ctx.device.destroy_descriptor_set_layout(self.tonemap_layout, None);
            for m in self.modules.drain(..) {
                ctx.device.destroy_shader_module(m, None);
            }
        }
        for b in self.frame_ubos.drain(..) {
            resources::destroy_buffer(ctx, &mut alloc, b);
        }
        if let Some(t) = self.targets.take() {
            targets::destroy_targets(ctx, &mut alloc, t);
        }
        // SAFETY: no framebuffer uses the render pass any more.
        unsafe {
            ctx.device.destroy_render_pass(self.render_pass, None);
            if let Some(rp) = self.readback_pass {
                ctx.device.destroy_render_pass(rp, None);
            }
        }
        if let Some(scene) = self.scene.take() {
            scene.destroy(ctx, &mut alloc);
        }
        if let Some(p) = self.probe.take() {
            p.destroy(ctx, &mut alloc);
        }
        if let Some(p) = self.planar.take() {
            p.destroy(ctx, &mut alloc);
        }
        if let Some(c) = self.cube.take() {
            c.destroy(ctx, &mut alloc);
        }
        if let Some(l) = self.dynamic_layout.take() {
            // SAFETY: the pipeline layouts and sets using it are gone with the passes above.
            unsafe { ctx.device.destroy_descriptor_set_layout(l, None) };
        }
        drop(alloc);
    }
}
