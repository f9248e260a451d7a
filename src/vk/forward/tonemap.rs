//! The tone-map subpass of the two-subpass frame: its pipeline and the
//! input-attachment set it reads the HDR colour through. The one-subpass
//! frame makes neither (the mesh shader tone-maps). Also the fragment
//! counters: the overdraw that tells the two frames' costs apart, and the
//! fragments that pass the depth test, which is what an early-depth device
//! shades and so what the draw order changes (lavapipe counts fragment
//! shader invocations before its depth test: they are the depth complexity,
//! the same in any order).

use ash::vk;

use crate::vk::context::Context;
use crate::vk::error::{Check, GpuError};
use crate::vk::frame::FRAMES_IN_FLIGHT;
use crate::vk::mesh_pipelines::entry;
use crate::vk::pipeline::{self, PipelineDesc};

/// The full-screen tone-map pipeline for subpass 1 of `render_pass`;
/// `encode`: the entry that writes sRGB-encoded values, for a UNORM swapchain.
pub(super) fn pipeline(
    ctx: &Context,
    module: vk::ShaderModule,
    layout: vk::PipelineLayout,
    render_pass: vk::RenderPass,
    encode: bool,
) -> Result<vk::Pipeline, GpuError> {
    pipeline::graphics_pipeline(
        ctx,
        &PipelineDesc {
            name: "tonemap",
            layout,
            render_pass,
            subpass: 1,
            vertex: (module, entry("vs_fullscreen")?),
            fragment: (module, if encode { c"fs_tonemap_encode" } else { entry("fs_tonemap")? }),
            samples: 1,
            mesh: None,
        },
    )
}

/// Point the tone-map set at the HDR view it reads as an input attachment; returns the set.
pub(super) fn write_input_set(ctx: &Context, set: vk::DescriptorSet, view: vk::ImageView) -> vk::DescriptorSet {
    let input = [vk::DescriptorImageInfo {
        sampler: vk::Sampler::null(),
        image_view: view,
        image_layout: vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
    }];
    let w = vk::WriteDescriptorSet::default()
        .dst_set(set)
        .dst_binding(0)
        .descriptor_type(vk::DescriptorType::INPUT_ATTACHMENT)
        .image_info(&input);
    // SAFETY: callers pass a set no pending command buffer uses (a new one).
    unsafe { ctx.device.update_descriptor_sets(&[w], &[]) };
    ctx.set_name(set, "tonemap input set");
    set
}

/// One pipeline-statistics query per frame slot counting fragment-shader
/// invocations, or none where the device lacks pipelineStatisticsQuery.
pub(super) fn fragment_queries(ctx: &Context) -> Result<Vec<vk::QueryPool>, GpuError> {
    if !ctx.pipeline_statistics {
        log::info!("no pipeline statistics on this device: no overdraw count");
        return Ok(Vec::new());
    }
    let qi = vk::QueryPoolCreateInfo::default()
        .query_type(vk::QueryType::PIPELINE_STATISTICS)
        .query_count(1)
        .pipeline_statistics(vk::QueryPipelineStatisticFlags::FRAGMENT_SHADER_INVOCATIONS);
    slot_queries(ctx, &qi, "fragment statistics")
}

/// One precise occlusion query per frame slot counting the samples that pass
/// the depth test in the shading subpass, or none where the device lacks
/// occlusionQueryPrecise (an imprecise count may be any non-zero number).
pub(super) fn shaded_queries(ctx: &Context) -> Result<Vec<vk::QueryPool>, GpuError> {
    if !ctx.occlusion_precise {
        log::info!("no precise occlusion queries on this device: no shaded-fragment count");
        return Ok(Vec::new());
    }
    slot_queries(ctx, &vk::QueryPoolCreateInfo::default().query_type(vk::QueryType::OCCLUSION).query_count(1), "shaded fragments")
}

/// A query pool per frame slot from `qi`, named "frame N `what`".
fn slot_queries(ctx: &Context, qi: &vk::QueryPoolCreateInfo<'_>, what: &str) -> Result<Vec<vk::QueryPool>, GpuError> {
    let mut v = Vec::new();
    for i in 0..FRAMES_IN_FLIGHT {
        // SAFETY: valid device; the callers checked the query type's feature (occlusion is core).
        let q = unsafe { ctx.device.create_query_pool(qi, None) }.check("vkCreateQueryPool", || format!("frame {i} {what}"))?;
        ctx.set_name(q, &format!("frame {i} {what}"));
        v.push(q);
    }
    Ok(v)
}

/// The tone-map subpass's pipeline; its shader module goes to `modules`,
/// which the renderer destroys with the rest.
pub(super) fn subpass_pipeline(
    ctx: &Context,
    layout: vk::PipelineLayout,
    render_pass: vk::RenderPass,
    encode: bool,
    modules: &mut Vec<vk::ShaderModule>,
) -> Result<vk::Pipeline, GpuError> {
    let module = pipeline::shader_module(ctx, &crate::shaders::TONEMAP)?;
    modules.push(module);
    self::pipeline(ctx, module, layout, render_pass, encode)
}
