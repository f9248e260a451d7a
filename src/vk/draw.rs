//! Recording of mesh draws and the per-view uniforms, shared by the forward
//! pass and the probe bake (one code path, so the bake sees the scene
//! exactly as the main pass shades it).

use std::collections::HashMap;

use ash::vk;
use glam::{Mat4, Vec3};

use super::context::Context;
use super::conv;
use super::scene_gpu::GpuScene;
use crate::passes::forward::{Draw, PipelineKey};
use crate::scene::{LightKind, Scene};

/// std140 `Frame` of mesh.wgsl: view_proj, camera, ambient, light count, 4
/// lights, and the probe box of a bake view.
pub const FRAME_UBO_SIZE: u64 = 64 + 16 + 16 + 16 + 4 * 32 + 32;
const MAX_LIGHTS: usize = 4;

/// How many lights [`frame_uniforms`] writes for `scene` (a scene without
/// lights gets one default key light): the mesh pipelines' LIGHT_COUNT
/// specialization, so the shader's light loop has a constant trip count.
pub fn light_count(scene: &Scene) -> u32 {
    scene.lights.len().clamp(1, MAX_LIGHTS) as u32
}

/// The kinds of the lights [`frame_uniforms`] writes, for the mesh
/// pipelines' LIGHT_KINDS specialization: bit `i` set when light `i` is a
/// point light, bit `4 + i` when that point light has a range. The loop's
/// per-light branches (point or directional, windowed or not) then fold
/// when the pipeline is made, instead of running both sides on a SIMD
/// device (lavapipe: 1.6% of the room's frame). The default light of a
/// scene without lights is directional: 0.
pub fn light_kinds(scene: &Scene) -> u32 {
    scene.lights.iter().take(MAX_LIGHTS).enumerate().fold(0, |bits, (i, l)| match l.kind {
        LightKind::Directional { .. } => bits,
        // A range of 0 is written as unbounded (the uniform's w), so it has no bit.
        LightKind::Point { range, .. } => bits | 1 << i | u32::from(range.is_some_and(|r| r > 0.0)) << (4 + i),
    })
}

/// The `Frame` uniform block for a view, as bytes. `bake_box` (relative to
/// the shading origin, already grown by its margin) marks a probe bake's
/// view: fragments outside it write coverage alpha 2 instead of 1 (an
/// opening, see mesh.wgsl `probe_opening`).
pub fn frame_uniforms(scene: &Scene, view_proj: Mat4, eye: Vec3, origin: Vec3, bake_box: Option<(Vec3, Vec3)>) -> Vec<u8> {
    let mut floats: Vec<f32> = view_proj.to_cols_array().to_vec();
    floats.extend_from_slice(&[eye.x, eye.y, eye.z, 1.0]);
    let (lights, ambient) = if scene.lights.is_empty() {
        // A scene without lights gets a key light from above and a fill.
        (vec![(Vec3::new(-0.4, -1.0, -0.6).normalize().extend(0.0), Vec3::splat(3.0).extend(0.0))], [0.3f32, 0.3, 0.32])
    } else {
        let l = scene
            .lights
            .iter()
            .take(MAX_LIGHTS)
            .map(|l| {
                let c = l.color * l.intensity;
                match l.kind {
                    // Normalised here, not per pixel; a zero direction lights nothing.
                    LightKind::Directional { direction } => (direction.normalize_or_zero().extend(0.0), c.extend(0.0)),
                    LightKind::Point { position, range } => ((position - origin).extend(1.0), c.extend(range.unwrap_or(0.0))),
                }
            })
            .collect();
        (l, [0.1, 0.1, 0.11])
    };
    floats.extend_from_slice(&[ambient[0], ambient[1], ambient[2], 0.0]);
    floats.extend_from_slice(&[f32::from_bits(light_count(scene)), 0.0, 0.0, 0.0]);
    for i in 0..MAX_LIGHTS {
        let (p, c) = lights.get(i).copied().unwrap_or_default();
        floats.extend_from_slice(&p.to_array());
        floats.extend_from_slice(&c.to_array());
    }
    let (bmin, bmax, on) = bake_box.map_or((Vec3::ZERO, Vec3::ZERO, 0.0), |(a, b)| (a, b, 1.0));
    floats.extend_from_slice(&bmin.extend(on).to_array());
    floats.extend_from_slice(&bmax.extend(0.0).to_array());
    floats.iter().flat_map(|f| f.to_le_bytes()).collect()
}

/// Where `Frame.ambient.w` (the exposure a TONEMAP module applies) sits.
const EXPOSURE_OFFSET: usize = 64 + 16 + 12;

/// Where `Frame.light_count.yz` (the framebuffer size a PLANAR module
/// divides its fragment position by) sits.
const SCREEN_OFFSET: usize = 64 + 16 + 16 + 4;

/// Set the framebuffer size in `Frame` bytes made by [`frame_uniforms`].
pub fn set_screen(frame: &mut [u8], width: u32, height: u32) {
    frame[SCREEN_OFFSET..SCREEN_OFFSET + 4].copy_from_slice(&width.to_le_bytes());
    frame[SCREEN_OFFSET + 4..SCREEN_OFFSET + 8].copy_from_slice(&height.to_le_bytes());
}

/// Set the exposure in `Frame` bytes made by [`frame_uniforms`] (which
/// leaves it 0: only the forward pass tone-maps).
pub fn set_exposure(frame: &mut [u8], exposure: f32) {
    frame[EXPOSURE_OFFSET..EXPOSURE_OFFSET + 4].copy_from_slice(&exposure.to_le_bytes());
}

/// Bound state for [`record_draws`].
pub struct DrawTarget<'a> {
    pub layout: vk::PipelineLayout,
    pub pipelines: &'a HashMap<PipelineKey, vk::Pipeline>,
    /// Set 0 (the view's uniforms).
    pub frame_set: vk::DescriptorSet,
    /// Model matrices are pushed relative to this (`Scene::shading_origin`).
    pub origin: Vec3,
    /// Set 2 (the probes), for pipelines that reflect: the sets, and which
    /// set each scene instance uses.
    pub probes: Option<ProbeBinding<'a>>,
    /// Set 3 (the planar reflection image and the dynamic cube), bound for
    /// draws whose key is `planar` or `dyn_cube`.
    pub planar: Option<vk::DescriptorSet>,
    /// The pass's area: the scissor of draws without one of their own
    /// (`Draw::scissor`), which the caller has set before the first draw.
    pub area: vk::Rect2D,
}

#[derive(Clone, Copy)]
pub struct ProbeBinding<'a> {
    pub sets: &'a [vk::DescriptorSet],
    /// Indexed by `Draw::instance`.
    pub per_instance: &'a [usize],
    /// Indexed by `Draw::instance`: the probe LODs pushed with its draw.
    pub lods: &'a [[f32; 2]],
}

/// The stages that read the mesh pipelines' push constants: the vertex
/// stage the matrices, the fragment stage the probe LODs.
pub const MESH_PUSH_STAGES: vk::ShaderStageFlags =
    vk::ShaderStageFlags::from_raw(vk::ShaderStageFlags::VERTEX.as_raw() | vk::ShaderStageFlags::FRAGMENT.as_raw());

/// Bytes of the mesh pipelines' push constants.
pub const MESH_PUSH_BYTES: u32 = 128;

/// `Immediates` of mesh.wgsl: the model matrix relative to `origin`, the
/// normal matrix (inverse-transpose of its upper 3×3) as three padded
/// columns, and the probe LODs of the draw's material (x: its first probe,
/// y: its second).
fn push_constants(model: Mat4, origin: Vec3, lods: [f32; 2]) -> [u8; MESH_PUSH_BYTES as usize] {
    let n = glam::Mat3::from_mat4(model).inverse().transpose();
    let model = (glam::DMat4::from_translation(-origin.as_dvec3()) * model.as_dmat4()).as_mat4();
    // Per draw, every frame: no allocation. Three padded normal columns and the LODs fill what the model leaves.
    let rest = [n.x_axis.extend(0.0), n.y_axis.extend(0.0), n.z_axis.extend(0.0), glam::Vec4::new(lods[0], lods[1], 0.0, 0.0)];
    let mut pc = [0u8; MESH_PUSH_BYTES as usize];
    let floats = model.to_cols_array().into_iter().chain(rest.iter().flat_map(|c| c.to_array()));
    for (dst, f) in pc.chunks_exact_mut(4).zip(floats) {
        dst.copy_from_slice(&f.to_le_bytes());
    }
    pc
}

/// Record `draws` into `cmd`, inside a render pass whose viewport is set.
/// Pipelines, materials and probe sets are bound only when they change.
pub fn record_draws(ctx: &Context, cmd: vk::CommandBuffer, scene: &GpuScene, draws: &[Draw], t: &DrawTarget<'_>) {
    let d = &ctx.device;
    // SAFETY: cmd is recording inside a render pass compatible with every
    // pipeline in `t.pipelines`; all handles outlive the submission (their
    // owners destroy them only after the frame's fence, or via the deletion queue).
    unsafe {
        let mut bound_pipeline = None;
        let mut bound_material = None;
        let mut bound_probe = None;
        let mut bound_planar = false;
        let mut scissor = None;
        for draw in draws {
            let Some(&p) = t.pipelines.get(&draw.key) else { continue };
            if draw.scissor != scissor {
                d.cmd_set_scissor(cmd, 0, &[draw.scissor.map_or(t.area, conv::rect)]);
                scissor = draw.scissor;
            }
            if bound_pipeline != Some(p) {
                d.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::GRAPHICS, p);
                if bound_pipeline.is_none() {
                    // Geometry is bound with the first draw, so a pass that draws
                    // nothing binds nothing (the tone-map pipeline has no vertex input).
                    d.cmd_bind_vertex_buffers(cmd, 0, &[scene.vertices.raw], &[0]);
                    d.cmd_bind_index_buffer(cmd, scene.indices.raw, 0, vk::IndexType::UINT32);
                    d.cmd_bind_descriptor_sets(cmd, vk::PipelineBindPoint::GRAPHICS, t.layout, 0, &[t.frame_set], &[]);
                }
                bound_pipeline = Some(p);
            }
            if let Some(pb) = &t.probes {
                let set = pb.per_instance.get(draw.instance).and_then(|&i| pb.sets.get(i)).copied();
                if let Some(set) = set.filter(|s| bound_probe != Some(*s)) {
                    d.cmd_bind_descriptor_sets(cmd, vk::PipelineBindPoint::GRAPHICS, t.layout, 2, &[set], &[]);
                    bound_probe = Some(set);
                }
            }
            if let Some(set) = t.planar.filter(|_| (draw.key.planar || draw.key.dyn_cube) && !bound_planar) {
                d.cmd_bind_descriptor_sets(cmd, vk::PipelineBindPoint::GRAPHICS, t.layout, 3, &[set], &[]);
                bound_planar = true;
            }
            if bound_material != Some(draw.material) {
                d.cmd_bind_descriptor_sets(cmd, vk::PipelineBindPoint::GRAPHICS, t.layout, 1, &[scene.material_sets[draw.material]], &[]);
                bound_material = Some(draw.material);
            }
            let lods = t.probes.and_then(|pb| pb.lods.get(draw.instance)).copied().unwrap_or_default();
            let pc = push_constants(draw.model, t.origin, lods);
            d.cmd_push_constants(cmd, t.layout, MESH_PUSH_STAGES, 0, &pc);
            let m = scene.meshes[draw.mesh];
            d.cmd_draw_indexed(cmd, m.index_count, 1, m.first_index, m.vertex_offset, 0);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_light_count_specialization_matches_the_lights_the_frame_writes() {
        let mut scene = crate::scene::builtin::room();
        let one = scene.lights[0];
        for (n, expected) in [(0, 1), (1, 1), (3, 3), (6, 4)] {
            scene.lights = vec![one; n];
            assert_eq!(light_count(&scene), expected, "{n} lights");
            // Frame.light_count.x, after view_proj (16), camera_pos and ambient (4 each).
            let bytes = frame_uniforms(&scene, Mat4::IDENTITY, Vec3::ZERO, Vec3::ZERO, None);
            let x = u32::from_le_bytes(bytes[96..100].try_into().expect("4 bytes"));
            assert_eq!(x, expected, "{n} lights: the uniform's count");
        }
    }

    #[test]
    fn directional_lights_reach_the_shader_at_unit_length() {
        // mesh.wgsl uses position.xyz of a directional light as l without
        // normalising it per pixel; a zero direction stays zero (lights
        // nothing) instead of becoming NaN.
        let mut scene = crate::scene::builtin::room();
        let one = scene.lights[0];
        for (d, expected) in [(Vec3::new(0.0, -3.0, 4.0), Vec3::new(0.0, -0.6, 0.8)), (Vec3::ZERO, Vec3::ZERO)] {
            scene.lights = vec![crate::scene::Light { kind: LightKind::Directional { direction: d }, ..one }];
            let bytes = frame_uniforms(&scene, Mat4::IDENTITY, Vec3::ZERO, Vec3::ONE, None);
            let f = |k: usize| f32::from_le_bytes(bytes[112 + 4 * k..116 + 4 * k].try_into().expect("4 bytes"));
            let got = Vec3::new(f(0), f(1), f(2));
            assert!(got.abs_diff_eq(expected, 1e-6), "{d} -> {got}");
            assert_eq!(f(3), 0.0, "w marks a directional light");
        }
    }

    #[test]
    fn the_light_kinds_specialization_marks_points_and_ranges_by_index() {
        use crate::scene::LightKind::{Directional, Point};
        let mut scene = crate::scene::builtin::room();
        let one = scene.lights[0];
        let with = |kind| crate::scene::Light { kind, ..one };
        let (dir, point, ranged) = (
            with(Directional { direction: Vec3::NEG_Y }),
            with(Point { position: Vec3::ONE, range: None }),
            with(Point { position: Vec3::ONE, range: Some(3.0) }),
        );
        for (lights, expected) in [
            (vec![], 0),
            (vec![dir], 0),
            (vec![point], 0b1),
            (vec![dir, ranged], 0b10_0010),
            (vec![ranged, dir, point, ranged], 0b1001_1101),
            // A fifth light is not written, so it has no bit.
            (vec![dir, dir, dir, dir, ranged], 0),
            // A zero range is unbounded, as the uniform's w = 0 says.
            (vec![with(Point { position: Vec3::ONE, range: Some(0.0) })], 0b1),
        ] {
            scene.lights = lights;
            assert_eq!(light_kinds(&scene), expected, "{:?}", scene.lights.iter().map(|l| l.kind).collect::<Vec<_>>());
            // The uniform agrees: position.w is 1 exactly for the point bits.
            let bytes = frame_uniforms(&scene, Mat4::IDENTITY, Vec3::ZERO, Vec3::ZERO, None);
            for i in 0..scene.lights.len().min(MAX_LIGHTS) {
                let at = 112 + 32 * i + 12;
                let w = f32::from_le_bytes(bytes[at..at + 4].try_into().expect("4 bytes"));
                assert_eq!(w == 1.0, expected >> i & 1 == 1, "light {i}");
                // And the range bit is set exactly where w of the colour (the range) is positive.
                let range = f32::from_le_bytes(bytes[at + 16..at + 20].try_into().expect("4 bytes"));
                assert_eq!(range > 0.0, expected >> (4 + i) & 1 == 1, "light {i}'s range");
            }
        }
    }
}
