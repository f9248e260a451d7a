//! The bridge from a draw to its mesh module: the material's and mesh's
//! part of the feature key (`texture_bits`, `has_vertex_colors`, carried in
//! `PipelineKey`), and the pass's part (`MeshVariant`), combined by
//! `shader_key` under the rules of `keys`. Kept apart from `keys` because
//! that file is also compiled into the build script, which cannot see the
//! scene types.

use super::forward::{AlphaKey, PipelineKey, ReflectionMode};
use super::keys;

/// A material's texture slots as `keys::ShaderKey::textures` bits.
pub fn texture_bits(m: &crate::scene::Material) -> u8 {
    use keys::Slot;
    [
        (Slot::BaseColor, &m.base_color_texture),
        (Slot::MetalRough, &m.metallic_roughness_texture),
        (Slot::Normal, &m.normal_texture),
        (Slot::Occlusion, &m.occlusion_texture),
        (Slot::Emissive, &m.emissive_texture),
    ]
    .iter()
    .filter(|(_, t)| t.is_some())
    .fold(0, |bits, (s, _)| bits | 1 << *s as u8)
}

/// Whether any vertex colour differs from white (a multiply by white is
/// left out of the module). Stops at the first coloured vertex.
pub fn has_vertex_colors(mesh: &crate::scene::Mesh) -> bool {
    mesh.vertices.iter().any(|v| v.color != [1.0; 4])
}

/// Which shader family a pass draws with (besides the per-draw features).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MeshVariant {
    pub reflections: ReflectionMode,
    pub two_probes: bool,
    pub debug_directions: bool,
    /// With `debug_directions` and `two_probes`: the second probe's lookup.
    pub debug_second_probe: bool,
    /// The probe bake's six-view pass.
    pub multiview: bool,
    /// A probe bake's pass, one view or six: the module's BAKE_VIEW
    /// specialization (its opening test), not part of the key.
    pub bake: bool,
    /// The fragment stage's uniforms as flat varyings (`keys::ShaderKey::flat_constants`).
    pub flat_constants: bool,
    /// Exposure and tone map in the mesh shader (the one-subpass frame).
    pub tonemapped: bool,
    /// With `tonemapped`: the output is UNORM and the shader applies the
    /// sRGB curve (`crate::srgb`). Not part of the key but the module's
    /// SRGB_ENCODE specialization, set per pipeline.
    pub encodes_srgb: bool,
    /// The scene's light count (`vk::draw::light_count`): not part of the
    /// key but the module's LIGHT_COUNT specialization, set per pipeline.
    pub lights: u32,
    /// Which of those lights are points and which have a range
    /// (`vk::draw::light_kinds`): the module's LIGHT_KINDS specialization.
    pub light_kinds: u32,
}

/// The feature key of a draw in a pass. `contained` (see `PipelineKey`)
/// matters only for local reflections. A contained draw in a scene with
/// several probes binds a set whose pair is one probe twice; the one-probe
/// module leaves the set's second cube unused, which a pipeline may.
pub fn shader_key(key: &PipelineKey, v: &MeshVariant) -> keys::ShaderKey {
    let reflect = match v.reflections {
        ReflectionMode::Off => keys::Reflect::Off,
        ReflectionMode::Infinite => keys::Reflect::Infinite,
        ReflectionMode::Local if key.contained && !v.multiview => keys::Reflect::Contained,
        ReflectionMode::Local if v.two_probes => keys::Reflect::Local2,
        ReflectionMode::Local => keys::Reflect::Local,
    };
    let alpha = match key.alpha {
        AlphaKey::Opaque => 0,
        AlphaKey::Mask => 1,
        AlphaKey::Blend => 2,
    };
    keys::ShaderKey {
        textures: key.textures,
        vertex_colors: key.vertex_colors,
        alpha,
        reflect,
        multiview: v.multiview,
        debug_direction: v.debug_directions,
        debug_second: v.debug_second_probe,
        tonemapped: v.tonemapped,
        planar: key.planar,
        dyn_cube: key.dyn_cube,
        flat_constants: v.flat_constants,
    }
    .canonical()
}
