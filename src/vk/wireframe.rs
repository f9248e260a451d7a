//! The probe-box wireframe: a debug overlay drawn in the forward pass's
//! last subpass, after everything else, straight onto the output (which is
//! on tile there): no extra render pass, no attachment, no load or store.
//! That subpass is the tone-map subpass (one sample, no depth) of the
//! two-subpass frame, or the only subpass of the one-subpass frame (the
//! pass's sample count and depth attachment), so the pipeline is made for
//! the subpass it will be drawn in; the lines never test depth in either.
//!
//! Pruned when off: the renderer holds an `Option<Wireframe>`, made when the
//! viewer turns the boxes on and retired through the deletion queue when it
//! turns them off, so a frame without boxes has no pipeline, no layout and
//! no shader module for them. The boxes' corners travel in push constants
//! (the vertex shader makes the 12 edges from the vertex index), so there
//! is no buffer or descriptor either.

use ash::vk;

use super::context::Context;
use super::error::GpuError;
use super::pipeline;
use crate::shaders;

/// Push constants: view-projection, box min, box max (vec4 each).
const PUSH_BYTES: u32 = 64 + 16 + 16;

/// Where the overlay's pipeline draws.
#[derive(Clone, Copy, Debug)]
pub struct WireframeTarget {
    pub render_pass: vk::RenderPass,
    pub subpass: u32,
    /// Samples of that subpass's colour attachment.
    pub samples: u32,
    /// The output is UNORM (the shader applies the sRGB curve).
    pub encode: bool,
}

pub struct Wireframe {
    module: vk::ShaderModule,
    layout: vk::PipelineLayout,
    pipeline: vk::Pipeline,
    /// Boxes relative to the shading origin (min, max).
    boxes: Vec<(glam::Vec3, glam::Vec3)>,
}

impl Wireframe {
    /// A line pipeline for `subpass` of `render_pass`, whose colour
    /// attachment has `samples` samples; `encode` for a UNORM output.
    pub fn new(ctx: &Context, target: WireframeTarget, boxes: Vec<(glam::Vec3, glam::Vec3)>) -> Result<Self, GpuError> {
        let WireframeTarget { render_pass, subpass, samples, encode } = target;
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
        let desc = pipeline::PipelineDesc {
            name: "probe boxes (wireframe)",
            layout,
            render_pass,
            subpass,
            vertex: (module, c"vs_box"),
            fragment: (module, if encode { c"fs_box_encode" } else { c"fs_box" }),
            samples,
            mesh: None,
        };
        match pipeline::graphics_pipeline_drawing(ctx, &desc, vk::PrimitiveTopology::LINE_LIST) {
            Ok(p) => w.pipeline = p,
            Err(e) => {
                w.destroy(ctx);
                return Err(e);
            }
        }
        Ok(w)
    }

    /// Record the boxes' lines; the command buffer is inside the subpass given to `new`.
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

#[cfg(test)]
mod tests {
    /// The colour an entry point returns, read from the shader's source.
    fn colour(src: &str, entry: &str) -> [f32; 3] {
        let body = &src[src.find(&format!("fn {entry}()")).expect(entry)..];
        let args = body.split("vec4<f32>(").nth(1).and_then(|r| r.split(')').next()).expect("a vec4 literal");
        let v: Vec<f32> = args.split(',').map(|x| x.trim().parse().expect("a number")).collect();
        [v[0], v[1], v[2]]
    }

    #[test]
    fn the_unorm_entry_writes_the_srgb_encoding_of_the_linear_colour() {
        let src = include_str!("../../shaders/debug_boxes.wgsl");
        let (linear, encoded) = (colour(src, "fs_box"), colour(src, "fs_box_encode"));
        assert_eq!(linear, [1.0, 0.75, 0.1]);
        for (l, e) in linear.into_iter().zip(encoded) {
            assert_eq!(crate::hdr::linear_to_srgb8(l), (e * 255.0).round() as u8, "{l} encodes to {e}");
        }
    }
}
