//! The benchmark floor: a render pass that draws one full-screen textured
//! triangle into an RGBA8 target, with the same frames-in-flight loop and
//! pass-boundary timestamps as the forward renderer. Its median frame time
//! is the denominator of every suite ratio: it is what filling the screen
//! once costs on this device, so "2× the floor" means the same thing on
//! lavapipe and on a phone.

use std::time::Instant;

use ash::vk;
use gpu_allocator::vulkan::Allocator;

use super::context::Context;
use super::error::{Check, GpuError};
use super::frame::{self, FRAMES_IN_FLIGHT, FrameSlot};
use super::mesh_pipelines::entry;
use super::pass_util::begin_pass;
use super::pipeline::{self, PipelineDesc, binding};
use super::renderpass::create_render_pass;
use super::resources::Image;
use super::targets::{self, Targets};
use super::upload::{TextureUpload, UploadBatch};
use crate::passes::desc::{AttachmentDesc, Consumer, Format, LoadOp, RenderPassDesc, StoreOp, SubpassDesc};
use crate::render::FrameStats;
use crate::shaders;

/// The floor's pass: one stored RGBA8 colour attachment, nothing loaded.
pub fn floor_pass() -> RenderPassDesc {
    RenderPassDesc {
        name: "floor",
        views: 1,
        attachments: vec![AttachmentDesc {
            name: "floor output",
            format: Format::Rgba8Srgb,
            samples: 1,
            load: LoadOp::DontCare,
            store: StoreOp::Store,
            transient: false,
            consumer: Consumer::Readback,
        }],
        subpasses: vec![SubpassDesc { name: "fill", colors: vec![0], resolves: vec![None], inputs: vec![], depth: None }],
    }
}

/// The floor, built once and kept, so that a benchmark can give it turns
/// between the configurations it divides (`bench::suite`, `breakdown`): a
/// shared host's speed swings 2× over seconds, and a floor measured in
/// another second than the frames makes their ratio swing with it.
pub struct Floor<'c> {
    ctx: &'c Context,
    alloc: Option<Allocator>,
    images: Vec<Image>,
    targets: Option<Targets>,
    slots: Vec<FrameSlot>,
    handles: Handles,
    frame: Option<FloorFrame>,
    /// Frames submitted so far (the slots' frame numbers).
    submitted: u64,
}

impl<'c> Floor<'c> {
    pub fn new(ctx: &'c Context, width: u32, height: u32) -> Result<Self, GpuError> {
        let mut f = Floor {
            ctx,
            alloc: Some(super::resources::new_allocator(ctx)?),
            images: Vec::new(),
            targets: None,
            slots: Vec::new(),
            handles: Handles::default(),
            frame: None,
            submitted: 0,
        };
        // On failure `f` drops here and frees whatever was made (see Drop).
        f.build(width, height)?;
        Ok(f)
    }

    fn build(&mut self, width: u32, height: u32) -> Result<(), GpuError> {
        let (ctx, h) = (self.ctx, &mut self.handles);
        let alloc = self.alloc.as_mut().ok_or_else(|| GpuError::Unsupported("floor allocator missing".into()))?;
        upload_texture(ctx, alloc, &mut self.images)?;
        let desc = floor_pass();
        let rp = create_render_pass(ctx, &desc)?;
        h.render_pass = Some(rp);
        let extent = vk::Extent2D { width, height };
        let fb = self.targets.insert(targets::create_targets(ctx, alloc, &desc, rp, extent)?).framebuffer;
        build_pipeline(ctx, rp, h)?;
        let (set_layout, layout, pipe) = (h.set_layout.unwrap_or_default(), h.layout.unwrap_or_default(), h.pipeline.unwrap_or_default());
        let set = bind_texture(ctx, set_layout, self.images[0].view, h)?;
        self.slots = frame::create_slots(ctx)?;
        create_queries(ctx, h)?;
        self.frame = Some(FloorFrame { rp, fb, extent, pipe, layout, set });
        Ok(())
    }

    /// Render `frames` more floor frames; their timings, each with its GPU
    /// time where the queue has timestamps. Waits for the last before it returns.
    pub fn render_frames(&mut self, frames: u32) -> Result<Vec<FrameStats>, GpuError> {
        let (ctx, d) = (self.ctx, &self.ctx.device);
        let floor = self.frame.as_ref().ok_or_else(|| GpuError::Unsupported("floor not built".into()))?;
        let queries = &self.handles.queries;
        let base = self.submitted;
        let mut stats: Vec<FrameStats> = Vec::with_capacity(frames as usize);
        let mut last = Instant::now();
        for _ in 0..frames {
            let s = (self.submitted % FRAMES_IN_FLIGHT as u64) as usize;
            let tw = Instant::now();
            frame::begin_slot(ctx, &mut self.slots[s])?;
            let waited = tw.elapsed().as_secs_f64() * 1e3;
            store_gpu_ms(ctx, &mut stats, base, self.slots[s].submitted, queries.get(s))?;
            let tr = Instant::now();
            let cmd = self.slots[s].cmd;
            floor.record(ctx, cmd, queries.get(s).copied())?;
            let recorded = tr.elapsed().as_secs_f64() * 1e3;
            let ts = Instant::now();
            let cmds = [cmd];
            // SAFETY: the command buffer is complete; the fence was reset by begin_slot.
            unsafe { d.queue_submit(ctx.queue, &[vk::SubmitInfo::default().command_buffers(&cmds)], self.slots[s].fence) }
                .check("vkQueueSubmit", || "floor".into())?;
            self.slots[s].submitted = Some(self.submitted);
            self.submitted += 1;
            let submitted = ts.elapsed().as_secs_f64() * 1e3;
            let now = Instant::now();
            stats.push(FrameStats {
                fragments: None,
                shaded: None,
                cpu_record_ms: recorded,
                cpu_submit_ms: submitted,
                cpu_wait_ms: waited,
                frame_ms: (now - last).as_secs_f64() * 1e3,
                gpu_ms: None,
                passes: Vec::new(),
                contained_draws: 0,
            });
            last = now;
        }
        for (s, slot) in self.slots.iter().enumerate() {
            // SAFETY: waiting on our own fences.
            unsafe { d.wait_for_fences(&[slot.fence], true, u64::MAX) }.check("vkWaitForFences", || "floor".into())?;
            store_gpu_ms(ctx, &mut stats, base, slot.submitted, queries.get(s))?;
        }
        Ok(stats)
    }
}

impl Drop for Floor<'_> {
    fn drop(&mut self) {
        let ctx = self.ctx;
        // SAFETY: waiting on our own fences before destroying what they guard.
        unsafe {
            for s in &self.slots {
                let _ = ctx.device.wait_for_fences(&[s.fence], true, u64::MAX);
            }
        }
        frame::destroy_slots(ctx, std::mem::take(&mut self.slots));
        std::mem::take(&mut self.handles).destroy(ctx);
        if let Some(mut alloc) = self.alloc.take() {
            if let Some(t) = self.targets.take() {
                targets::destroy_targets(ctx, &mut alloc, t);
            }
            for i in self.images.drain(..) {
                super::resources::destroy_image(ctx, &mut alloc, i);
            }
        }
    }
}

/// Render `frames` floor frames at `width`×`height`; per-frame timings.
pub fn run_floor(ctx: &Context, width: u32, height: u32, frames: u32) -> Result<Vec<FrameStats>, GpuError> {
    Floor::new(ctx, width, height)?.render_frames(frames)
}

#[derive(Default)]
struct Handles {
    render_pass: Option<vk::RenderPass>,
    set_layout: Option<vk::DescriptorSetLayout>,
    layout: Option<vk::PipelineLayout>,
    module: Option<vk::ShaderModule>,
    pipeline: Option<vk::Pipeline>,
    pool: Option<vk::DescriptorPool>,
    sampler: Option<vk::Sampler>,
    queries: Vec<vk::QueryPool>,
}

impl Handles {
    fn destroy(self, ctx: &Context) {
        let d = &ctx.device;
        // SAFETY: nothing is pending (the caller waited every fence).
        unsafe {
            if let Some(p) = self.pipeline {
                d.destroy_pipeline(p, None);
            }
            if let Some(l) = self.layout {
                d.destroy_pipeline_layout(l, None);
            }
            if let Some(l) = self.set_layout {
                d.destroy_descriptor_set_layout(l, None);
            }
            if let Some(m) = self.module {
                d.destroy_shader_module(m, None);
            }
            if let Some(p) = self.pool {
                d.destroy_descriptor_pool(p, None);
            }
            if let Some(s) = self.sampler {
                d.destroy_sampler(s, None);
            }
            if let Some(r) = self.render_pass {
                d.destroy_render_pass(r, None);
            }
            self.queries.into_iter().for_each(|q| d.destroy_query_pool(q, None));
        }
    }
}

/// The 512² checker texture with a full mip chain, as in the reference fill,
/// pushed to `images` (which the teardown destroys) even if the upload's
/// submit then fails.
fn upload_texture(ctx: &Context, alloc: &mut Allocator, images: &mut Vec<Image>) -> Result<(), GpuError> {
    let texels: Vec<u8> = (0..512u32 * 512)
        .flat_map(|i| if ((i % 512) / 32 + (i / 512) / 32) % 2 == 0 { [230, 220, 200, 255] } else { [40, 60, 90, 255] })
        .collect();
    let mut batch = UploadBatch::begin(ctx)?;
    let made = batch.texture(
        ctx,
        alloc,
        &TextureUpload {
            name: "floor texture",
            format: vk::Format::R8G8B8A8_SRGB,
            width: 512,
            height: 512,
            rgba8: &texels,
            mipmapped: true,
        },
    );
    let finished = batch.finish(ctx, alloc);
    images.push(made?);
    finished
}

/// The floor's set layout, pipeline layout, shader module and pipeline, for
/// subpass 0 of `rp`. Each handle goes into `h` as soon as it exists, so a
/// failure part-way leaves nothing unowned.
fn build_pipeline(ctx: &Context, rp: vk::RenderPass, h: &mut Handles) -> Result<(), GpuError> {
    let frag = vk::ShaderStageFlags::FRAGMENT;
    let set_layout = pipeline::set_layout(
        ctx,
        "floor set layout",
        &[binding(0, vk::DescriptorType::SAMPLED_IMAGE, frag), binding(1, vk::DescriptorType::SAMPLER, frag)],
    )?;
    h.set_layout = Some(set_layout);
    let layout = pipeline::pipeline_layout(ctx, "floor pipeline layout", &[set_layout], 0, frag)?;
    h.layout = Some(layout);
    let module = pipeline::shader_module(ctx, &shaders::FLOOR)?;
    h.module = Some(module);
    let pipe = pipeline::graphics_pipeline(
        ctx,
        &PipelineDesc {
            name: "floor",
            layout,
            render_pass: rp,
            subpass: 0,
            vertex: (module, entry("vs_fullscreen")?),
            fragment: (module, entry("fs_floor")?),
            samples: 1,
            mesh: None,
        },
    )?;
    h.pipeline = Some(pipe);
    Ok(())
}

/// The descriptor set binding `view` and a linear sampler (both owned by `h`).
fn bind_texture(
    ctx: &Context,
    set_layout: vk::DescriptorSetLayout,
    view: vk::ImageView,
    h: &mut Handles,
) -> Result<vk::DescriptorSet, GpuError> {
    let d = &ctx.device;
    let sizes = [
        vk::DescriptorPoolSize { ty: vk::DescriptorType::SAMPLED_IMAGE, descriptor_count: 1 },
        vk::DescriptorPoolSize { ty: vk::DescriptorType::SAMPLER, descriptor_count: 1 },
    ];
    // SAFETY: valid device.
    let pool = unsafe { d.create_descriptor_pool(&vk::DescriptorPoolCreateInfo::default().max_sets(1).pool_sizes(&sizes), None) }
        .check("vkCreateDescriptorPool", || "floor".into())?;
    h.pool = Some(pool);
    let layouts = [set_layout];
    // SAFETY: the pool holds exactly this set.
    let set = unsafe { d.allocate_descriptor_sets(&vk::DescriptorSetAllocateInfo::default().descriptor_pool(pool).set_layouts(&layouts)) }
        .check("vkAllocateDescriptorSets", || "floor".into())?[0];
    let sampler = super::scene_gpu::linear_repeat_sampler(ctx)?;
    h.sampler = Some(sampler);
    let img = [vk::DescriptorImageInfo {
        sampler: vk::Sampler::null(),
        image_view: view,
        image_layout: vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
    }];
    let smp = [vk::DescriptorImageInfo { sampler, image_view: vk::ImageView::null(), image_layout: vk::ImageLayout::UNDEFINED }];
    let w = [
        vk::WriteDescriptorSet::default().dst_set(set).dst_binding(0).descriptor_type(vk::DescriptorType::SAMPLED_IMAGE).image_info(&img),
        vk::WriteDescriptorSet::default().dst_set(set).dst_binding(1).descriptor_type(vk::DescriptorType::SAMPLER).image_info(&smp),
    ];
    // SAFETY: the set is new and not in use.
    unsafe { d.update_descriptor_sets(&w, &[]) };
    Ok(set)
}

/// One timestamp pair per frame in flight, where the queue has timestamps.
fn create_queries(ctx: &Context, h: &mut Handles) -> Result<(), GpuError> {
    if !ctx.timestamps {
        return Ok(());
    }
    for i in 0..FRAMES_IN_FLIGHT {
        h.queries.push(super::pass_util::timestamp_pool(ctx, 2, &format!("floor frame {i}"))?);
    }
    Ok(())
}

/// The pass's GPU time in ms from a signalled slot's timestamp pair.
fn read_pass_ms(ctx: &Context, q: vk::QueryPool) -> Result<f64, GpuError> {
    let period = f64::from(ctx.limits().timestamp_period) / 1e6;
    let mut t = [0u64; 2];
    // SAFETY: the slot's fence signalled, so both queries are written.
    unsafe { ctx.device.get_query_pool_results(q, 0, &mut t, vk::QueryResultFlags::TYPE_64) }
        .check("vkGetQueryPoolResults", || "floor".into())?;
    Ok((t[1].wrapping_sub(t[0]) & ctx.timestamp_mask()) as f64 * period)
}

/// Frame `done`'s GPU time, once its slot's fence has signalled, into
/// `stats` (which begin at frame `base`; earlier frames are another call's).
fn store_gpu_ms(ctx: &Context, stats: &mut [FrameStats], base: u64, done: Option<u64>, q: Option<&vk::QueryPool>) -> Result<(), GpuError> {
    if let (Some(done), Some(&q)) = (done.and_then(|d| d.checked_sub(base)), q) {
        let g = read_pass_ms(ctx, q)?;
        if let Some(st) = stats.get_mut(done as usize) {
            st.gpu_ms = Some(g);
            st.passes = vec![("floor".into(), g)];
        }
    }
    Ok(())
}

/// What one frame's command buffer draws: the timestamps around one pass of
/// one full-screen triangle.
struct FloorFrame {
    rp: vk::RenderPass,
    fb: vk::Framebuffer,
    extent: vk::Extent2D,
    pipe: vk::Pipeline,
    layout: vk::PipelineLayout,
    set: vk::DescriptorSet,
}

impl FloorFrame {
    fn record(&self, ctx: &Context, cmd: vk::CommandBuffer, q: Option<vk::QueryPool>) -> Result<(), GpuError> {
        let d = &ctx.device;
        ctx.begin_label(cmd, "floor");
        // SAFETY: cmd is recording; every handle lives until teardown after the last fence.
        unsafe {
            if let Some(q) = q {
                d.cmd_reset_query_pool(cmd, q, 0, 2);
                d.cmd_write_timestamp(cmd, vk::PipelineStageFlags::TOP_OF_PIPE, q, 0);
            }
            begin_pass(ctx, cmd, self.rp, self.fb, self.extent, &[]);
            d.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::GRAPHICS, self.pipe);
            d.cmd_bind_descriptor_sets(cmd, vk::PipelineBindPoint::GRAPHICS, self.layout, 0, &[self.set], &[]);
            d.cmd_draw(cmd, 3, 1, 0, 0);
            d.cmd_end_render_pass(cmd);
            if let Some(q) = q {
                d.cmd_write_timestamp(cmd, vk::PipelineStageFlags::BOTTOM_OF_PIPE, q, 1);
            }
        }
        ctx.end_label(cmd);
        // SAFETY: recording ends here.
        unsafe { d.end_command_buffer(cmd) }.check("vkEndCommandBuffer", || "floor".into())
    }
}
