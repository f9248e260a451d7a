//! VkRenderPass objects built from [`RenderPassDesc`] data.
//!
//! Layouts and dependencies are derived, not written by hand per pass:
//! - every attachment starts UNDEFINED (nothing is loaded, see the audit) and
//!   ends in the layout its consumer (or, in a frame graph, its next step) needs;
//! - every pass is audited here, where it is made: a violation panics in
//!   debug builds and is logged as an error in release ones;
//! - consecutive subpasses that hand an attachment over as an input get a
//!   BY_REGION dependency, which is what lets a tiler keep the data on chip
//!   and merge the subpasses;
//! - an external dependency in orders this frame's attachment writes after
//!   the previous frame's use of the same (shared, transient) images, and
//!   one out orders the stores before the readback copy.

use ash::vk;

use super::context::Context;
use super::conv;
use super::error::{Check, GpuError};
use crate::passes::desc::{Consumer, RenderPassDesc};
use crate::passes::graph::Layout;

pub fn create_render_pass(ctx: &Context, desc: &RenderPassDesc) -> Result<vk::RenderPass, GpuError> {
    create_render_pass_in(ctx, desc, None)
}

/// As [`create_render_pass`], for a pass of a frame graph: each attachment
/// ends in `final_layouts[i]` (the next step's layout) instead of its
/// consumer's.
pub fn create_render_pass_in(ctx: &Context, desc: &RenderPassDesc, final_layouts: Option<&[Layout]>) -> Result<vk::RenderPass, GpuError> {
    // Every pass the binary builds comes through here: audit it where it is made.
    let violations = desc.audit_at_creation();
    debug_assert!(violations.is_empty(), "{}: tile audit: {violations:?}", desc.name);
    for v in &violations {
        log::error!("tile audit: {v}");
    }
    let attachments = attachment_descriptions(desc, final_layouts);
    let refs = SubpassRefs::new(desc);
    let subpasses = refs.descriptions(desc);
    let deps = dependencies(desc, final_layouts);
    let masks = vec![(1u32 << desc.views) - 1; desc.subpasses.len()];
    let correlation = [(1u32 << desc.views) - 1];
    let mut multiview = vk::RenderPassMultiviewCreateInfo::default().view_masks(&masks).correlation_masks(&correlation);
    let mut info = vk::RenderPassCreateInfo::default().attachments(&attachments).subpasses(&subpasses).dependencies(&deps);
    if desc.views > 1 {
        if !ctx.multiview {
            return Err(GpuError::Unsupported(format!("{}: needs the multiview feature (required by Vulkan 1.1)", desc.name)));
        }
        info = info.push_next(&mut multiview);
    }
    // SAFETY: all arrays referenced by `info` are locals alive for the call.
    let rp = unsafe { ctx.device.create_render_pass(&info, None) }.check("vkCreateRenderPass", || desc.name.into())?;
    ctx.set_name(rp, desc.name);
    Ok(rp)
}

/// Each attachment's formats, ops and layouts; `final_layouts` (from a frame
/// graph) overrides the layout its consumer implies.
fn attachment_descriptions(desc: &RenderPassDesc, final_layouts: Option<&[Layout]>) -> Vec<vk::AttachmentDescription> {
    desc.attachments
        .iter()
        .enumerate()
        .map(|(i, a)| {
            let depth = a.format.is_depth();
            vk::AttachmentDescription::default()
                .format(conv::format(a.format))
                .samples(super::resources::samples(a.samples))
                .load_op(conv::load_op(a.load))
                .store_op(conv::store_op(a.store))
                .stencil_load_op(vk::AttachmentLoadOp::DONT_CARE)
                .stencil_store_op(vk::AttachmentStoreOp::DONT_CARE)
                .initial_layout(vk::ImageLayout::UNDEFINED)
                .final_layout(match final_layouts.and_then(|f| f.get(i)) {
                    Some(&l) => super::graph::layout(l),
                    None => conv::final_layout(a.consumer, depth),
                })
        })
        .collect()
}

/// The attachment references of every subpass, kept alive while a
/// `vk::SubpassDescription` points into them.
struct SubpassRefs {
    colors: Vec<Vec<vk::AttachmentReference>>,
    inputs: Vec<Vec<vk::AttachmentReference>>,
    resolves: Vec<Vec<vk::AttachmentReference>>,
    depths: Vec<Option<vk::AttachmentReference>>,
}

impl SubpassRefs {
    fn new(desc: &RenderPassDesc) -> Self {
        let refs =
            |idx: &[usize], layout| idx.iter().map(|&i| vk::AttachmentReference { attachment: i as u32, layout }).collect::<Vec<_>>();
        let colors: Vec<Vec<vk::AttachmentReference>> =
            desc.subpasses.iter().map(|s| refs(&s.colors, vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL)).collect();
        let inputs: Vec<Vec<vk::AttachmentReference>> =
            desc.subpasses.iter().map(|s| refs(&s.inputs, vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL)).collect();
        let resolves: Vec<Vec<vk::AttachmentReference>> = desc
            .subpasses
            .iter()
            .map(|s| {
                s.resolves
                    .iter()
                    .map(|r| match r {
                        Some(i) => vk::AttachmentReference { attachment: *i as u32, layout: vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL },
                        None => vk::AttachmentReference { attachment: vk::ATTACHMENT_UNUSED, layout: vk::ImageLayout::UNDEFINED },
                    })
                    .collect()
            })
            .collect();
        let depths: Vec<Option<vk::AttachmentReference>> = desc
            .subpasses
            .iter()
            .map(|s| {
                s.depth.map(|d| vk::AttachmentReference { attachment: d as u32, layout: vk::ImageLayout::DEPTH_STENCIL_ATTACHMENT_OPTIMAL })
            })
            .collect();
        SubpassRefs { colors, inputs, resolves, depths }
    }

    fn descriptions<'a>(&'a self, desc: &RenderPassDesc) -> Vec<vk::SubpassDescription<'a>> {
        (0..desc.subpasses.len())
            .map(|i| {
                let mut s = vk::SubpassDescription::default()
                    .pipeline_bind_point(vk::PipelineBindPoint::GRAPHICS)
                    .color_attachments(&self.colors[i])
                    .input_attachments(&self.inputs[i]);
                if desc.subpasses[i].resolves.iter().any(Option::is_some) {
                    s = s.resolve_attachments(&self.resolves[i]);
                }
                if let Some(d) = &self.depths[i] {
                    s = s.depth_stencil_attachment(d);
                }
                s
            })
            .collect()
    }
}

/// The dependencies: the previous frame's use of the attachments before
/// subpass 0, input reads between subpasses, and the hand-off after the last
/// subpass to a readback copy or to sampling (or to a mip-chain transfer).
fn dependencies(desc: &RenderPassDesc, final_layouts: Option<&[Layout]>) -> Vec<vk::SubpassDependency> {
    let mut deps = Vec::new();
    let attachment_stages = vk::PipelineStageFlags::COLOR_ATTACHMENT_OUTPUT
        | vk::PipelineStageFlags::EARLY_FRAGMENT_TESTS
        | vk::PipelineStageFlags::LATE_FRAGMENT_TESTS;
    let attachment_writes = vk::AccessFlags::COLOR_ATTACHMENT_WRITE | vk::AccessFlags::DEPTH_STENCIL_ATTACHMENT_WRITE;
    deps.push(
        vk::SubpassDependency::default()
            .src_subpass(vk::SUBPASS_EXTERNAL)
            .dst_subpass(0)
            // The previous frame's attachment writes, input reads and readback copy.
            .src_stage_mask(attachment_stages | vk::PipelineStageFlags::FRAGMENT_SHADER | vk::PipelineStageFlags::TRANSFER)
            .src_access_mask(attachment_writes)
            .dst_stage_mask(attachment_stages)
            .dst_access_mask(attachment_writes | vk::AccessFlags::COLOR_ATTACHMENT_READ | vk::AccessFlags::DEPTH_STENCIL_ATTACHMENT_READ),
    );
    for (i, s) in desc.subpasses.iter().enumerate().skip(1) {
        if !s.inputs.is_empty() {
            deps.push(
                vk::SubpassDependency::default()
                    .src_subpass((i - 1) as u32)
                    .dst_subpass(i as u32)
                    .src_stage_mask(vk::PipelineStageFlags::COLOR_ATTACHMENT_OUTPUT)
                    .src_access_mask(vk::AccessFlags::COLOR_ATTACHMENT_WRITE)
                    .dst_stage_mask(vk::PipelineStageFlags::FRAGMENT_SHADER)
                    .dst_access_mask(vk::AccessFlags::INPUT_ATTACHMENT_READ)
                    .dependency_flags(vk::DependencyFlags::BY_REGION),
            );
        }
    }
    let last = (desc.subpasses.len() - 1) as u32;
    let consumers: Vec<Consumer> = desc.attachments.iter().map(|a| a.consumer).collect();
    if consumers.contains(&Consumer::Readback) {
        deps.push(
            vk::SubpassDependency::default()
                .src_subpass(last)
                .dst_subpass(vk::SUBPASS_EXTERNAL)
                .src_stage_mask(vk::PipelineStageFlags::COLOR_ATTACHMENT_OUTPUT)
                .src_access_mask(vk::AccessFlags::COLOR_ATTACHMENT_WRITE)
                .dst_stage_mask(vk::PipelineStageFlags::TRANSFER)
                .dst_access_mask(vk::AccessFlags::TRANSFER_READ),
        );
    }
    // The sync-validation control (`graph::drop_handover_for_test`) removes this dependency for one image.
    let dropped = desc.attachments.iter().any(|a| Some(a.name) == super::graph::dropped_handover() && a.consumer == Consumer::Sampled);
    if consumers.contains(&Consumer::Sampled) && !dropped {
        // A frame graph may hand a sampled image to a transfer first (a mip chain).
        let to_transfer = final_layouts.is_some_and(|f| f.contains(&Layout::TransferSrc));
        let (stage, access) = if to_transfer {
            (vk::PipelineStageFlags::TRANSFER, vk::AccessFlags::TRANSFER_READ)
        } else {
            (vk::PipelineStageFlags::FRAGMENT_SHADER, vk::AccessFlags::SHADER_READ)
        };
        deps.push(
            vk::SubpassDependency::default()
                .src_subpass(last)
                .dst_subpass(vk::SUBPASS_EXTERNAL)
                .src_stage_mask(vk::PipelineStageFlags::COLOR_ATTACHMENT_OUTPUT)
                .src_access_mask(vk::AccessFlags::COLOR_ATTACHMENT_WRITE)
                .dst_stage_mask(stage)
                .dst_access_mask(access),
        );
    }
    if desc.views > 1 {
        // Dependencies between views of one subpass stay within each view.
        for d in &mut deps {
            if d.src_subpass != vk::SUBPASS_EXTERNAL && d.dst_subpass != vk::SUBPASS_EXTERNAL {
                d.dependency_flags |= vk::DependencyFlags::VIEW_LOCAL;
            }
        }
    }
    deps
}
