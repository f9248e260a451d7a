//! What the six faces of a probe bake draw and how they are recorded: the
//! per-face view uniforms and sets, the bake's pipelines and draw list, and
//! the two recordings (one multiview pass where it works, else one pass per
//! face). Split from `bake` so that file keeps the bake's shape (images,
//! timestamps, the chain after the faces) and this one the faces' content,
//! which the dynamic cube shares through `face_camera`.

use std::collections::HashMap;
use std::time::Instant;

use ash::vk;
use glam::Vec3;
use gpu_allocator::MemoryLocation;
use gpu_allocator::vulkan::Allocator;

use super::bake::{BakeEnv, CUBE_FORMAT};
use super::context::Context;
use super::draw::{self, DrawTarget, FRAME_UBO_SIZE, ProbeBinding};
use super::error::{Check, GpuError};
use super::mesh_pipelines::{self, MeshTarget};
use super::pass_util::{begin_pass, framebuffer};
use super::pipeline::{self, binding};
use super::resources;
use super::scene_gpu::GpuScene;
use super::scratch::Scratch;
use super::upload::UploadBatch;
use crate::passes::bake::{FACE_NAMES, face_proj, face_view};
use crate::passes::forward::{Draw, MeshVariant, PipelineKey, ReflectionMode, draw_list};
use crate::reflect::Probe;
use crate::scene::Scene;

/// View uniforms of the six faces (eye = capture, lights, that face's
/// matrix), then the six face matrices the multiview shader indexes by view,
/// and one view set per face over them.
pub(super) fn face_sets(
    ctx: &Context,
    alloc: &mut Allocator,
    scene: &Scene,
    probe: &Probe,
    sc: &mut Scratch,
) -> Result<FaceSets, GpuError> {
    let d = &ctx.device;
    let align = ctx.limits().min_uniform_buffer_offset_alignment.max(16);
    let frame_stride = FRAME_UBO_SIZE.div_ceil(align) * align;
    let views_offset = frame_stride * 6;
    let views_size = 6 * 64;
    let mut ubo = resources::create_buffer(
        ctx,
        alloc,
        "probe view uniforms",
        views_offset + views_size,
        vk::BufferUsageFlags::UNIFORM_BUFFER,
        MemoryLocation::CpuToGpu,
    )?;
    {
        let dst = ubo.mapped_mut().ok_or_else(|| GpuError::Unsupported("uniforms not host-visible".into()))?;
        let origin = scene.shading_origin();
        // Geometry on the box's faces is inside: a margin of 1/1000 of the box.
        let margin = Vec3::splat(probe.bounds.extent().max_element() * 1e-3);
        let rel = |v: Vec3| (v.as_dvec3() - origin.as_dvec3()).as_vec3();
        let bake_box = Some((rel(probe.bounds.min) - margin, rel(probe.bounds.max) + margin));
        for face in 0..6 {
            let (m, capture) = face_camera(probe, origin, face);
            let frame = draw::frame_uniforms(scene, m, capture, origin, bake_box);
            let at = face * frame_stride as usize;
            dst[at..at + frame.len()].copy_from_slice(&frame);
            for (i, f) in m.to_cols_array().iter().enumerate() {
                let at = views_offset as usize + face * 64 + i * 4;
                dst[at..at + 4].copy_from_slice(&f.to_le_bytes());
            }
        }
    }
    let ubo_raw = ubo.raw;
    sc.buffers.push(ubo);
    let vf = vk::ShaderStageFlags::VERTEX | vk::ShaderStageFlags::FRAGMENT;
    let layout = pipeline::set_layout(
        ctx,
        "probe view set layout",
        &[binding(0, vk::DescriptorType::UNIFORM_BUFFER, vf), binding(1, vk::DescriptorType::UNIFORM_BUFFER, vk::ShaderStageFlags::VERTEX)],
    )?;
    sc.set_layouts.push(layout);
    let sizes = [vk::DescriptorPoolSize { ty: vk::DescriptorType::UNIFORM_BUFFER, descriptor_count: 12 }];
    let pi = vk::DescriptorPoolCreateInfo::default().max_sets(6).pool_sizes(&sizes);
    // SAFETY: valid device.
    let pool = unsafe { d.create_descriptor_pool(&pi, None) }.check("vkCreateDescriptorPool", || "probe bake".into())?;
    sc.pools.push(pool);
    ctx.set_name(pool, "probe bake descriptor pool");
    let layouts = vec![layout; 6];
    let ai = vk::DescriptorSetAllocateInfo::default().descriptor_pool(pool).set_layouts(&layouts);
    // SAFETY: the pool was sized for exactly these sets.
    let sets = unsafe { d.allocate_descriptor_sets(&ai) }.check("vkAllocateDescriptorSets", || "probe bake".into())?;
    for (face, &set) in sets.iter().enumerate() {
        let frame = [vk::DescriptorBufferInfo { buffer: ubo_raw, offset: face as u64 * frame_stride, range: FRAME_UBO_SIZE }];
        let views = [vk::DescriptorBufferInfo { buffer: ubo_raw, offset: views_offset, range: views_size }];
        let w = [
            vk::WriteDescriptorSet::default()
                .dst_set(set)
                .dst_binding(0)
                .descriptor_type(vk::DescriptorType::UNIFORM_BUFFER)
                .buffer_info(&frame),
            vk::WriteDescriptorSet::default()
                .dst_set(set)
                .dst_binding(1)
                .descriptor_type(vk::DescriptorType::UNIFORM_BUFFER)
                .buffer_info(&views),
        ];
        // SAFETY: fresh set, not in use.
        unsafe { d.update_descriptor_sets(&w, &[]) };
        ctx.set_name(set, &format!("probe view set {}", FACE_NAMES[face]));
    }
    Ok(FaceSets { layout, sets })
}

/// Face `face`'s view-projection and eye (the capture point), relative to
/// `origin`: shared by the bake and the dynamic cube, which sees the
/// dynamic objects from the same point through the same faces.
pub fn face_camera(probe: &Probe, origin: Vec3, face: usize) -> (glam::Mat4, Vec3) {
    let extent = probe.bounds.extent().min_element().max(1e-6);
    let znear = (extent * 1e-3).max(1e-5);
    let capture = (probe.capture.as_dvec3() - origin.as_dvec3()).as_vec3();
    (face_proj(znear) * face_view(face, capture), capture)
}

pub(super) struct FaceSets {
    pub(super) layout: vk::DescriptorSetLayout,
    pub(super) sets: Vec<vk::DescriptorSet>,
}

/// The bake's draws and pipelines: the scene's static geometry with its own
/// shading, mirrored (cube face views are left-handed, see passes::bake);
/// without reflections on the first bounce, with `env`'s on later ones.
/// Draws keep their scene instance index, which the probe sets are keyed by.
pub(super) fn bake_pipelines(
    ctx: &Context,
    gpu: &GpuScene,
    scene: &Scene,
    (frame_layout, bake_rp, multiview): (vk::DescriptorSetLayout, vk::RenderPass, bool),
    env: Option<&BakeEnv<'_>>,
    sc: &mut Scratch,
) -> Result<BakeDraws, GpuError> {
    let mut sets = vec![frame_layout, gpu.material_layout];
    sets.extend(env.map(|e| e.layout));
    let mesh_pl = pipeline::pipeline_layout(ctx, "probe bake pipeline layout", &sets, draw::MESH_PUSH_BYTES, draw::MESH_PUSH_STAGES)?;
    sc.pipeline_layouts.push(mesh_pl);
    let no_contained = |_: usize, _: &glam::Mat4| false;
    let contained: &dyn Fn(usize, &glam::Mat4) -> bool = match env {
        Some(e) => e.contained,
        None => &no_contained,
    };
    let mut draws = draw_list(scene, 0.0, contained);
    draws.retain(|d| !scene.instances[d.instance].is_dynamic());
    for dr in &mut draws {
        dr.key.mirrored = !dr.key.mirrored;
    }
    let mut pipelines: HashMap<PipelineKey, vk::Pipeline> = HashMap::new();
    let variant = MeshVariant {
        reflections: env.map_or(ReflectionMode::Off, |e| e.mode),
        two_probes: env.is_some_and(|e| e.two_probes),
        debug_directions: false,
        debug_second_probe: false,
        multiview,
        bake: true,
        flat_constants: ctx.fragment_uniforms_are_gathers(),
        tonemapped: false,
        encodes_srgb: false,
        lights: draw::light_count(scene),
        light_kinds: draw::light_kinds(scene),
    };
    let target = MeshTarget { name: "probe bake", layout: mesh_pl, render_pass: bake_rp, samples: 1, variant };
    let made = mesh_pipelines::create(ctx, draws.iter().map(|d| d.key), &target, &mut sc.modules, &mut pipelines);
    sc.pipelines.extend(pipelines.values().copied());
    made?;
    Ok(BakeDraws { layout: mesh_pl, draws, pipelines })
}

pub(super) struct BakeDraws {
    pub(super) layout: vk::PipelineLayout,
    pub(super) draws: Vec<Draw>,
    pub(super) pipelines: HashMap<PipelineKey, vk::Pipeline>,
}

/// What every face's draws bind: the pipelines and draws, one view set per
/// face, and the probes of a bounce.
pub(super) struct BoundDraws<'a> {
    pub(super) layout: vk::PipelineLayout,
    pub(super) pipelines: &'a HashMap<PipelineKey, vk::Pipeline>,
    pub(super) draws: &'a [Draw],
    pub(super) sets: &'a [vk::DescriptorSet],
    pub(super) probes: Option<ProbeBinding<'a>>,
}

impl BoundDraws<'_> {
    fn target(&self, face: usize, scene: &Scene, extent: vk::Extent2D) -> DrawTarget<'_> {
        DrawTarget {
            layout: self.layout,
            pipelines: self.pipelines,
            frame_set: self.sets[face],
            origin: scene.shading_origin(),
            probes: self.probes,
            planar: None,
            area: vk::Rect2D { offset: vk::Offset2D::default(), extent },
        }
    }
}

/// One pass per face, each in its own command buffer (where multiview
/// does not work, see `Context::multiview_bake`), into the raw cube (scratch
/// image 1). Returns the CPU wall time of those GPU-bound submits, in ms.
#[allow(clippy::too_many_arguments)]
pub(super) fn record_faces(
    ctx: &Context,
    alloc: &mut Allocator,
    gpu: &GpuScene,
    scene: &Scene,
    (bake_rp, depth_view): (vk::RenderPass, vk::ImageView),
    bound: &BoundDraws<'_>,
    size: u32,
    sc: &mut Scratch,
) -> Result<f64, GpuError> {
    let t0 = Instant::now();
    for (face, name) in FACE_NAMES.iter().enumerate() {
        let fbatch = UploadBatch::begin(ctx)?;
        record_pass(ctx, fbatch.cmd, gpu, scene, (bake_rp, depth_view), bound, size, (face, 1), &format!("face {name}"), sc)?;
        fbatch.finish(ctx, alloc)?;
    }
    Ok(t0.elapsed().as_secs_f64() * 1e3)
}

/// Colour cleared to 0 (alpha 0: nothing seen, the sky), reverse-Z depth to 0.
const BAKE_CLEARS: [vk::ClearValue; 2] = [
    vk::ClearValue { color: vk::ClearColorValue { float32: [0.0; 4] } },
    vk::ClearValue { depth_stencil: vk::ClearDepthStencilValue { depth: 0.0, stencil: 0 } },
];

/// One bake pass into `count` layers of the raw cube from `first` (one
/// face, or all six through multiview, whose view i renders layer i), drawing
/// `bound` with face `first`'s view set.
#[allow(clippy::too_many_arguments)]
pub(super) fn record_pass(
    ctx: &Context,
    cmd: vk::CommandBuffer,
    gpu: &GpuScene,
    scene: &Scene,
    (bake_rp, depth_view): (vk::RenderPass, vk::ImageView),
    bound: &BoundDraws<'_>,
    size: u32,
    (first, count): (usize, u32),
    name: &str,
    sc: &mut Scratch,
) -> Result<(), GpuError> {
    let extent = vk::Extent2D { width: size, height: size };
    let kind = if count == 1 { vk::ImageViewType::TYPE_2D } else { vk::ImageViewType::TYPE_2D_ARRAY };
    let v = resources::create_view(ctx, sc.images[1].raw, CUBE_FORMAT, kind, (0, 1), (first as u32, count), &format!("raw {name}"))?;
    sc.views.push(v);
    let fb = framebuffer(ctx, bake_rp, &[v, depth_view], extent, &format!("probe {name}"))?;
    sc.framebuffers.push(fb);
    ctx.begin_label(cmd, &format!("bake {name}"));
    begin_pass(ctx, cmd, bake_rp, fb, extent, &BAKE_CLEARS);
    draw::record_draws(ctx, cmd, gpu, bound.draws, &bound.target(first, scene, extent));
    // SAFETY: cmd is recording inside the pass begun above.
    unsafe { ctx.device.cmd_end_render_pass(cmd) };
    ctx.end_label(cmd);
    Ok(())
}
