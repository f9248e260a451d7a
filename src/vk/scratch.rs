//! Objects that live only while a one-off job (the probe bake, a standalone
//! prefilter) records and runs. They are collected as they are made, so one
//! `destroy` frees them on success and on every early return alike, after
//! the job's fence (or a failure that left nothing pending).

use ash::vk;
use gpu_allocator::vulkan::Allocator;

use super::context::Context;
use super::resources::{self, Image};

#[derive(Default)]
pub(super) struct Scratch {
    pub views: Vec<vk::ImageView>,
    pub framebuffers: Vec<vk::Framebuffer>,
    pub pipelines: Vec<vk::Pipeline>,
    pub modules: Vec<vk::ShaderModule>,
    pub set_layouts: Vec<vk::DescriptorSetLayout>,
    pub pipeline_layouts: Vec<vk::PipelineLayout>,
    pub render_passes: Vec<vk::RenderPass>,
    pub pools: Vec<vk::DescriptorPool>,
    pub samplers: Vec<vk::Sampler>,
    pub images: Vec<Image>,
    pub buffers: Vec<resources::Buffer>,
    pub queries: Vec<vk::QueryPool>,
}

impl Scratch {
    pub fn destroy(self, ctx: &Context, alloc: &mut Allocator) {
        // SAFETY: called after the job's fence signalled (or after a failure
        // left nothing pending), so none of these is in use.
        unsafe {
            let d = &ctx.device;
            self.framebuffers.iter().for_each(|&f| d.destroy_framebuffer(f, None));
            self.views.iter().for_each(|&v| d.destroy_image_view(v, None));
            self.pipelines.iter().for_each(|&p| d.destroy_pipeline(p, None));
            self.modules.iter().for_each(|&m| d.destroy_shader_module(m, None));
            self.pipeline_layouts.iter().for_each(|&l| d.destroy_pipeline_layout(l, None));
            self.set_layouts.iter().for_each(|&l| d.destroy_descriptor_set_layout(l, None));
            self.render_passes.iter().for_each(|&r| d.destroy_render_pass(r, None));
            self.pools.iter().for_each(|&p| d.destroy_descriptor_pool(p, None));
            self.samplers.iter().for_each(|&s| d.destroy_sampler(s, None));
            self.queries.iter().for_each(|&q| d.destroy_query_pool(q, None));
        }
        self.images.into_iter().for_each(|i| resources::destroy_image(ctx, alloc, i));
        self.buffers.into_iter().for_each(|b| resources::destroy_buffer(ctx, alloc, b));
    }
}
