//! Shader modules, descriptor-set layouts and graphics pipelines.
//!
//! Pipelines are made only for the variants the scene uses (a scene with no
//! MASK material has no pipeline containing `discard`), which is how "leave
//! out what the scene does not need" reaches the shader level. The front
//! face is baked into the pipeline rather than taken from dynamic state,
//! because dynamic front face is not Vulkan 1.1.

use std::ffi::CStr;

use ash::vk;

use super::context::Context;
use super::error::{Check, GpuError};
use crate::passes::forward::{AlphaKey, PipelineKey};
use crate::scene::Vertex;
use crate::shaders::ShaderSpv;

pub fn shader_module(ctx: &Context, spv: &ShaderSpv) -> Result<vk::ShaderModule, GpuError> {
    if spv.spirv.len() % 4 != 0 {
        return Err(GpuError::Unsupported(format!("{}: SPIR-V length is not a multiple of 4", spv.name)));
    }
    let words: Vec<u32> = spv.spirv.chunks_exact(4).map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect();
    let info = vk::ShaderModuleCreateInfo::default().code(&words);
    // SAFETY: words is SPIR-V produced and validated by the build script.
    let m = unsafe { ctx.device.create_shader_module(&info, None) }.check("vkCreateShaderModule", || spv.name.into())?;
    ctx.set_name(m, spv.name);
    Ok(m)
}

pub fn set_layout(ctx: &Context, name: &str, bindings: &[vk::DescriptorSetLayoutBinding<'_>]) -> Result<vk::DescriptorSetLayout, GpuError> {
    let info = vk::DescriptorSetLayoutCreateInfo::default().bindings(bindings);
    // SAFETY: bindings outlive the call.
    let l = unsafe { ctx.device.create_descriptor_set_layout(&info, None) }.check("vkCreateDescriptorSetLayout", || name.into())?;
    ctx.set_name(l, name);
    Ok(l)
}

pub fn binding(index: u32, ty: vk::DescriptorType, stages: vk::ShaderStageFlags) -> vk::DescriptorSetLayoutBinding<'static> {
    vk::DescriptorSetLayoutBinding::default().binding(index).descriptor_type(ty).descriptor_count(1).stage_flags(stages)
}

pub fn pipeline_layout(
    ctx: &Context,
    name: &str,
    sets: &[vk::DescriptorSetLayout],
    push_bytes: u32,
    stages: vk::ShaderStageFlags,
) -> Result<vk::PipelineLayout, GpuError> {
    let ranges = [vk::PushConstantRange { stage_flags: stages, offset: 0, size: push_bytes }];
    let mut info = vk::PipelineLayoutCreateInfo::default().set_layouts(sets);
    if push_bytes > 0 {
        info = info.push_constant_ranges(&ranges);
    }
    // SAFETY: arrays outlive the call.
    let l = unsafe { ctx.device.create_pipeline_layout(&info, None) }.check("vkCreatePipelineLayout", || name.into())?;
    ctx.set_name(l, name);
    Ok(l)
}

/// Everything a graphics pipeline needs besides the shaders.
pub struct PipelineDesc<'a> {
    pub name: &'a str,
    pub layout: vk::PipelineLayout,
    pub render_pass: vk::RenderPass,
    pub subpass: u32,
    pub vertex: (vk::ShaderModule, &'a CStr),
    pub fragment: (vk::ShaderModule, &'a CStr),
    pub samples: u32,
    /// `None`: no vertex input (full-screen triangle) and no depth.
    pub mesh: Option<PipelineKey>,
}

pub fn graphics_pipeline(ctx: &Context, d: &PipelineDesc<'_>) -> Result<vk::Pipeline, GpuError> {
    graphics_pipeline_drawing(ctx, d, vk::PrimitiveTopology::TRIANGLE_LIST)
}

/// [`graphics_pipeline`] for another primitive topology (the wireframe's lines).
pub fn graphics_pipeline_drawing(ctx: &Context, d: &PipelineDesc<'_>, topology: vk::PrimitiveTopology) -> Result<vk::Pipeline, GpuError> {
    graphics_pipeline_specialized(ctx, d, topology, &[])
}

/// [`graphics_pipeline_drawing`] with the fragment stage's u32
/// specialization constants: `spec[i]` is SpecId i (build.rs
/// `SPEC_CONSTANTS`; the mesh shader's LIGHT_COUNT is 0, LIGHT_KINDS 1,
/// BAKE_VIEW 2, SRGB_ENCODE 3).
pub fn graphics_pipeline_specialized(
    ctx: &Context,
    d: &PipelineDesc<'_>,
    topology: vk::PrimitiveTopology,
    spec: &[u32],
) -> Result<vk::Pipeline, GpuError> {
    let entries: Vec<vk::SpecializationMapEntry> =
        (0..spec.len() as u32).map(|i| vk::SpecializationMapEntry { constant_id: i, offset: 4 * i, size: 4 }).collect();
    let data: Vec<u8> = spec.iter().flat_map(|v| v.to_ne_bytes()).collect();
    let spec_info = vk::SpecializationInfo::default().map_entries(&entries).data(&data);
    let mut fragment =
        vk::PipelineShaderStageCreateInfo::default().stage(vk::ShaderStageFlags::FRAGMENT).module(d.fragment.0).name(d.fragment.1);
    if !spec.is_empty() {
        fragment = fragment.specialization_info(&spec_info);
    }
    let stages =
        [vk::PipelineShaderStageCreateInfo::default().stage(vk::ShaderStageFlags::VERTEX).module(d.vertex.0).name(d.vertex.1), fragment];
    let vb = [vk::VertexInputBindingDescription { binding: 0, stride: Vertex::SIZE as u32, input_rate: vk::VertexInputRate::VERTEX }];
    let attr = |location, format, offset| vk::VertexInputAttributeDescription { location, binding: 0, format, offset };
    let va = [
        attr(0, vk::Format::R32G32B32_SFLOAT, 0),
        attr(1, vk::Format::R32G32B32_SFLOAT, 12),
        attr(2, vk::Format::R32G32_SFLOAT, 24),
        attr(3, vk::Format::R32G32B32A32_SFLOAT, 32),
        attr(4, vk::Format::R32G32B32A32_SFLOAT, 48),
    ];
    let vertex_input = match d.mesh {
        Some(_) => vk::PipelineVertexInputStateCreateInfo::default().vertex_binding_descriptions(&vb).vertex_attribute_descriptions(&va),
        None => vk::PipelineVertexInputStateCreateInfo::default(),
    };
    let ia = vk::PipelineInputAssemblyStateCreateInfo::default().topology(topology);
    let vp = vk::PipelineViewportStateCreateInfo::default().viewport_count(1).scissor_count(1);
    let (cull, front) = match d.mesh {
        Some(k) => (
            if k.double_sided { vk::CullModeFlags::NONE } else { vk::CullModeFlags::BACK },
            // glTF fronts are counter-clockwise; a mirroring transform flips that.
            if k.mirrored { vk::FrontFace::CLOCKWISE } else { vk::FrontFace::COUNTER_CLOCKWISE },
        ),
        None => (vk::CullModeFlags::NONE, vk::FrontFace::COUNTER_CLOCKWISE),
    };
    let rs = vk::PipelineRasterizationStateCreateInfo::default()
        .polygon_mode(vk::PolygonMode::FILL)
        .cull_mode(cull)
        .front_face(front)
        .line_width(1.0);
    let ms = vk::PipelineMultisampleStateCreateInfo::default().rasterization_samples(super::resources::samples(d.samples));
    let blend = d.mesh.is_some_and(|k| k.alpha == AlphaKey::Blend);
    let ds = match d.mesh {
        Some(_) => vk::PipelineDepthStencilStateCreateInfo::default()
            .depth_test_enable(true)
            // Blended surfaces test against opaque depth but do not occlude each other.
            .depth_write_enable(!blend)
            // Reverse-Z: nearer is greater (see scene::camera).
            .depth_compare_op(vk::CompareOp::GREATER),
        None => vk::PipelineDepthStencilStateCreateInfo::default(),
    };
    let attachment = if blend {
        vk::PipelineColorBlendAttachmentState::default()
            .blend_enable(true)
            .src_color_blend_factor(vk::BlendFactor::SRC_ALPHA)
            .dst_color_blend_factor(vk::BlendFactor::ONE_MINUS_SRC_ALPHA)
            .color_blend_op(vk::BlendOp::ADD)
            .src_alpha_blend_factor(vk::BlendFactor::ONE)
            .dst_alpha_blend_factor(vk::BlendFactor::ONE_MINUS_SRC_ALPHA)
            .alpha_blend_op(vk::BlendOp::ADD)
            .color_write_mask(vk::ColorComponentFlags::RGBA)
    } else {
        vk::PipelineColorBlendAttachmentState::default().color_write_mask(vk::ColorComponentFlags::RGBA)
    };
    let attachments = [attachment];
    let cb = vk::PipelineColorBlendStateCreateInfo::default().attachments(&attachments);
    let dyn_states = [vk::DynamicState::VIEWPORT, vk::DynamicState::SCISSOR];
    let dy = vk::PipelineDynamicStateCreateInfo::default().dynamic_states(&dyn_states);
    let info = vk::GraphicsPipelineCreateInfo::default()
        .stages(&stages)
        .vertex_input_state(&vertex_input)
        .input_assembly_state(&ia)
        .viewport_state(&vp)
        .rasterization_state(&rs)
        .multisample_state(&ms)
        .color_blend_state(&cb)
        // Always given: ignored in a subpass without depth, and required in one
        // with it (the wireframe in the one-subpass frame has no mesh but a depth attachment).
        .depth_stencil_state(&ds)
        .dynamic_state(&dy)
        .layout(d.layout)
        .render_pass(d.render_pass)
        .subpass(d.subpass);
    // SAFETY: every state struct referenced by `info` is a local alive for the call.
    let p = unsafe { ctx.device.create_graphics_pipelines(ctx.pipeline_cache, &[info], None) }
        .map_err(|(_, r)| GpuError::from_vk("vkCreateGraphicsPipelines", d.name, r))?[0];
    ctx.set_name(p, d.name);
    Ok(p)
}
