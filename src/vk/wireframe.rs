//! The probe-box wireframe: a debug overlay drawn in the forward pass's
//! tone-map subpass, after the tone-map triangle, straight onto the LDR
//! output (which is on tile there): no extra render pass, no attachment, no
//! load or store.
//!
//! Pruned when off: the renderer holds an `Option<Wireframe>`, made when the
//! viewer turns the boxes on and retired through the deletion queue when it
//! turns them off, so a frame without boxes has no pipeline, no layout and
//! no shader module for them. The boxes' corners travel in push constants
//! (the vertex shader makes the 12 edges from the vertex index), so there
//! is no buffer or descriptor either.

use ash::vk;

use super::context::Context;
use super::error::{Check, GpuError};
use super::pipeline;
use crate::shaders;

/// Push constants: view-projection, box min, box max (vec4 each).
const PUSH_BYTES: u32 = 64 + 16 + 16;

pub struct Wireframe {
    module: vk::ShaderModule,
    layout: vk::PipelineLayout,
    pipeline: vk::Pipeline,
    /// Boxes relative to the shading origin (min, max).
    boxes: Vec<(glam::Vec3, glam::Vec3)>,
}

impl Wireframe {
    /// A line pipeline for subpass 1 of `render_pass`.
    pub fn new(ctx: &Context, render_pass: vk::RenderPass, boxes: Vec<(glam::Vec3, glam::Vec3)>) -> Result<Self, GpuError> {
        let module = pipeline::shader_module(ctx, &shaders::DEBUG_BOXES)?;
        let layout = match pipeline::pipeline_layout(ctx, "probe boxes layout", &[], PUSH_BYTES, vk::ShaderStageFlags::VERTEX) {
            Ok(l) => l,
            Err(e) => {
                // SAFETY: the module was just made and is used by nothing.
                unsafe { ctx.device.destroy_shader_module(module, None) };
                return Err(e);
            }
        };
        let mut w = Wireframe { module, layout, pipeline: vk::Pipeline::null(), boxes };
        match line_pipeline(ctx, module, layout, render_pass) {
            Ok(p) => w.pipeline = p,
            Err(e) => {
                w.destroy(ctx);
                return Err(e);
            }
        }
        Ok(w)
    }

    /// Record the boxes' lines; the command buffer is inside subpass 1.
    pub fn record(&self, ctx: &Context, cmd: vk::CommandBuffer, view_proj: glam::Mat4) {
        // SAFETY: cmd is recording inside the render pass this pipeline was made for.
        unsafe { ctx.device.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::GRAPHICS, self.pipeline) };
        for (min, max) in &self.boxes {
            let mut bytes = Vec::with_capacity(PUSH_BYTES as usize);
            let floats = view_proj.to_cols_array().into_iter().chain(min.extend(1.0).to_array()).chain(max.extend(1.0).to_array());
            floats.for_each(|f| bytes.extend_from_slice(&f.to_le_bytes()));
            // SAFETY: as above; the range matches the layout's push-constant range.
            unsafe {
                ctx.device.cmd_push_constants(cmd, self.layout, vk::ShaderStageFlags::VERTEX, 0, &bytes);
                ctx.device.cmd_draw(cmd, 24, 1, 0, 0);
            }
        }
    }

    /// The caller guarantees no pending frame uses it (deletion queue or teardown).
    pub fn destroy(self, ctx: &Context) {
        // SAFETY: see above; destroying null handles is a no-op.
        unsafe {
            ctx.device.destroy_pipeline(self.pipeline, None);
            ctx.device.destroy_pipeline_layout(self.layout, None);
            ctx.device.destroy_shader_module(self.module, None);
        }
    }
}

fn line_pipeline(
    ctx: &Context,
    module: vk::ShaderModule,
    layout: vk::PipelineLayout,
    render_pass: vk::RenderPass,
) -> Result<vk::Pipeline, GpuError> {
    let stages = [
        vk::PipelineShaderStageCreateInfo::default().stage(vk::ShaderStageFlags::VERTEX).module(module).name(c"vs_box"),
        vk::PipelineShaderStageCreateInfo::default().stage(vk::ShaderStageFlags::FRAGMENT).module(module).name(c"fs_box"),
    ];
    let vertex_input = vk::PipelineVertexInputStateCreateInfo::default();
    let ia = vk::PipelineInputAssemblyStateCreateInfo::default().topology(vk::PrimitiveTopology::LINE_LIST);
    let vp = vk::PipelineViewportStateCreateInfo::default().viewport_count(1).scissor_count(1);
    let rs = vk::PipelineRasterizationStateCreateInfo::default().polygon_mode(vk::PolygonMode::FILL).line_width(1.0);
    let ms = vk::PipelineMultisampleStateCreateInfo::default().rasterization_samples(vk::SampleCountFlags::TYPE_1);
    let ds = vk::PipelineDepthStencilStateCreateInfo::default();
    let attachments = [vk::PipelineColorBlendAttachmentState::default().color_write_mask(vk::ColorComponentFlags::RGBA)];
    let cb = vk::PipelineColorBlendStateCreateInfo::default().attachments(&attachments);
    let dynamic = [vk::DynamicState::VIEWPORT, vk::DynamicState::SCISSOR];
    let dy = vk::PipelineDynamicStateCreateInfo::default().dynamic_states(&dynamic);
    let info = vk::GraphicsPipelineCreateInfo::default()
        .stages(&stages)
        .vertex_input_state(&vertex_input)
        .input_assembly_state(&ia)
        .viewport_state(&vp)
        .rasterization_state(&rs)
        .multisample_state(&ms)
        .depth_stencil_state(&ds)
        .color_blend_state(&cb)
        .dynamic_state(&dy)
        .layout(layout)
        .render_pass(render_pass)
        .subpass(1);
    // SAFETY: every pointer in `info` refers to locals alive for the call.
    let made = unsafe { ctx.device.create_graphics_pipelines(vk::PipelineCache::null(), &[info], None) };
    let pipelines = made.map_err(|(_, r)| r).check("vkCreateGraphicsPipelines", || "probe boxes".into())?;
    let p = pipelines[0];
    ctx.set_name(p, "probe boxes (wireframe)");
    Ok(p)
}
