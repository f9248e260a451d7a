//! The mesh pipelines a pass needs: one per distinct [`PipelineKey`] among
//! its draws, each from the module for the draw's feature key
//! (`passes::keys`): the material's textures and vertex colours, its alpha
//! mode, and the pass's reflection and output setup. Shared by the forward
//! pass and the probe bake, so both choose modules the same way.

use std::collections::HashMap;
use std::ffi::CStr;

use ash::vk;

use super::context::Context;
use super::error::GpuError;
use super::pipeline::{self, PipelineDesc};
use crate::passes::forward::{MeshVariant, PipelineKey, shader_key};
use crate::shaders;

/// Entry-point names as C strings.
pub fn entry(name: &str) -> Result<&'static CStr, GpuError> {
    Ok(match name {
        "vs_main" => c"vs_main",
        "fs_main" => c"fs_main",
        "vs_fullscreen" => c"vs_fullscreen",
        "fs_tonemap" => c"fs_tonemap",
        "fs_gaussian" => c"fs_gaussian",
        "fs_ggx" => c"fs_ggx",
        "fs_resample" => c"fs_resample",
        "fs_floor" => c"fs_floor",
        other => return Err(GpuError::Unsupported(format!("unknown entry point {other}"))),
    })
}

/// Where a pass's pipelines go.
pub struct MeshTarget<'a> {
    pub name: &'a str,
    pub layout: vk::PipelineLayout,
    pub render_pass: vk::RenderPass,
    pub samples: u32,
    pub variant: MeshVariant,
}

/// Create a pipeline for each distinct key. Modules and pipelines are pushed
/// into the caller's collections as they are made, so a failure half-way
/// leaves nothing the caller cannot destroy.
pub fn create(
    ctx: &Context,
    keys: impl IntoIterator<Item = PipelineKey>,
    t: &MeshTarget<'_>,
    modules: &mut Vec<vk::ShaderModule>,
    pipelines: &mut HashMap<PipelineKey, vk::Pipeline>,
) -> Result<(), GpuError> {
    let mut by_module: HashMap<&'static str, vk::ShaderModule> = HashMap::new();
    for key in keys {
        if pipelines.contains_key(&key) {
            continue;
        }
        let sk = shader_key(&key, &t.variant);
        let spv = shaders::mesh_module(&sk).ok_or_else(|| GpuError::Unsupported(format!("no mesh module was built for {}", sk.name())))?;
        let module = match by_module.get(spv.name) {
            Some(m) => *m,
            None => {
                let m = pipeline::shader_module(ctx, &spv)?;
                modules.push(m);
                by_module.insert(spv.name, m);
                m
            }
        };
        let name = format!(
            "{} {}{}{}",
            t.name,
            spv.name,
            if key.double_sided { " double-sided" } else { "" },
            if key.mirrored { " mirrored" } else { "" }
        );
        let p = pipeline::graphics_pipeline_specialized(
            ctx,
            &PipelineDesc {
                name: &name,
                layout: t.layout,
                render_pass: t.render_pass,
                subpass: 0,
                vertex: (module, entry("vs_main")?),
                fragment: (module, entry("fs_main")?),
                samples: t.samples,
                mesh: Some(key),
            },
            vk::PrimitiveTopology::TRIANGLE_LIST,
            &[t.variant.lights, t.variant.light_kinds, t.variant.bake as u32, t.variant.encodes_srgb as u32],
        )?;
        pipelines.insert(key, p);
    }
    Ok(())
}
