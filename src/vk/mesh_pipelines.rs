//! The mesh pipelines a pass needs: one per distinct [`PipelineKey`] among
//! its draws, each from the shader variant for its alpha mode and the pass's
//! reflection setup. Shared by the forward pass and the probe bake, so both
//! choose variants the same way.

use std::collections::HashMap;
use std::ffi::CStr;

use ash::vk;

use super::context::Context;
use super::error::GpuError;
use super::pipeline::{self, PipelineDesc};
use crate::passes::forward::{AlphaKey, PipelineKey, ReflectionMode};
use crate::shaders::{self, ShaderSpv};

/// Which shader family a pass draws with (besides the alpha mode).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MeshVariant {
    pub reflections: ReflectionMode,
    pub two_probes: bool,
    pub debug_directions: bool,
    /// With `debug_directions` and `two_probes`: the second probe's lookup.
    pub debug_second_probe: bool,
    /// The probe bake's six-view pass.
    pub multiview: bool,
}

/// The module for a draw: `contained` (see `PipelineKey`) matters only for
/// local reflections. A contained draw in a scene with several probes binds a
/// set whose pair is one probe twice; the one-probe module leaves the set's
/// second cube unused, which a pipeline may.
pub fn mesh_variant(alpha: AlphaKey, contained: bool, v: &MeshVariant) -> ShaderSpv {
    use AlphaKey::*;
    use ReflectionMode::*;
    let contained = contained && v.reflections == Local && !v.multiview;
    match (alpha, v.reflections) {
        _ if v.debug_directions && contained => shaders::MESH_OPAQUE_CONTAINED_DIRECTIONS,
        _ if v.debug_directions && v.two_probes && v.debug_second_probe => shaders::MESH_OPAQUE_LOCAL2_DIRECTIONS_B,
        _ if v.debug_directions && v.two_probes => shaders::MESH_OPAQUE_LOCAL2_DIRECTIONS,
        _ if v.debug_directions => shaders::MESH_OPAQUE_LOCAL_DIRECTIONS,
        (Opaque, Local) if contained => shaders::MESH_OPAQUE_CONTAINED,
        (Mask, Local) if contained => shaders::MESH_MASK_CONTAINED,
        (Blend, Local) if contained => shaders::MESH_BLEND_CONTAINED,
        (Opaque, _) if v.multiview => shaders::MESH_OPAQUE_MULTIVIEW,
        (Mask, _) if v.multiview => shaders::MESH_MASK_MULTIVIEW,
        (Blend, _) if v.multiview => shaders::MESH_BLEND_MULTIVIEW,
        (Opaque, Local) if v.two_probes => shaders::MESH_OPAQUE_LOCAL2,
        (Mask, Local) if v.two_probes => shaders::MESH_MASK_LOCAL2,
        (Blend, Local) if v.two_probes => shaders::MESH_BLEND_LOCAL2,
        (Opaque, Off) => shaders::MESH_OPAQUE,
        (Mask, Off) => shaders::MESH_MASK,
        (Blend, Off) => shaders::MESH_BLEND,
        (Opaque, Infinite) => shaders::MESH_OPAQUE_INFINITE,
        (Mask, Infinite) => shaders::MESH_MASK_INFINITE,
        (Blend, Infinite) => shaders::MESH_BLEND_INFINITE,
        (Opaque, Local) => shaders::MESH_OPAQUE_LOCAL,
        (Mask, Local) => shaders::MESH_MASK_LOCAL,
        (Blend, Local) => shaders::MESH_BLEND_LOCAL,
    }
}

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
        let spv = mesh_variant(key.alpha, key.contained, &t.variant);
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
        let p = pipeline::graphics_pipeline(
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
        )?;
        pipelines.insert(key, p);
    }
    Ok(())
}
