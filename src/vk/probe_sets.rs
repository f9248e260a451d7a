//! Set 2 of the mesh pipelines: one descriptor set per distinct pair of
//! probes, holding both cubes and both boxes (see `probes` for why pairs),
//! over whichever cubes are current: the frame's, or a bake bounce's
//! previous ones.

use ash::vk;
use glam::Vec3;
use gpu_allocator::MemoryLocation;
use gpu_allocator::vulkan::Allocator;

use super::bake::BakedProbe;
use super::context::Context;
use super::error::{Check, GpuError};
use super::pipeline;
use super::resources::{self, Buffer};
use crate::passes::forward::ReflectionMode;
use crate::reflect::Probe;

/// std140 `Probes` of mesh.wgsl: two `ProbeBox` (4 × vec4) and the sky.
const PROBES_UBO_SIZE: u64 = 2 * 64 + 16;

/// The distant environment where no probe saw geometry.
const SKY: [f32; 3] = [0.1, 0.1, 0.11];

/// Set 2's layout: probe uniforms, the first cube and the sampler, and the
/// second cube only in scenes with several probes.
pub(super) fn set_layout(ctx: &Context, two_probes: bool) -> Result<vk::DescriptorSetLayout, GpuError> {
    let frag = vk::ShaderStageFlags::FRAGMENT;
    let mut bindings = vec![
        // Vertex too: see scene_gpu's material set.
        pipeline::binding(0, vk::DescriptorType::UNIFORM_BUFFER, vk::ShaderStageFlags::VERTEX | frag),
        pipeline::binding(1, vk::DescriptorType::SAMPLED_IMAGE, frag),
        pipeline::binding(2, vk::DescriptorType::SAMPLER, frag),
    ];
    if two_probes {
        bindings.push(pipeline::binding(3, vk::DescriptorType::SAMPLED_IMAGE, frag));
    }
    pipeline::set_layout(ctx, "probe set layout", &bindings)
}

/// Everything that shapes the probe sets except the cubes themselves.
pub(super) struct SetShape<'a> {
    pub(super) layout: vk::DescriptorSetLayout,
    pub(super) probes: &'a [Probe],
    /// The distinct (primary, secondary) pairs, one set each.
    pub(super) distinct: &'a [(usize, usize)],
    /// Each instance's pair.
    pub(super) pairs: &'a [(usize, usize)],
    pub(super) mode: ReflectionMode,
    pub(super) two_probes: bool,
    pub(super) origin: Vec3,
}

/// One descriptor set per distinct probe pair over a list of cubes, with
/// the probes' boxes in a uniform buffer: what set 2 holds in the frame,
/// and in a bounce of the bake.
pub(super) struct ProbeSets {
    pool: vk::DescriptorPool,
    pub(super) sets: Vec<vk::DescriptorSet>,
    ubo: Buffer,
    sampler: vk::Sampler,
}

impl ProbeSets {
    pub(super) fn new(ctx: &Context, alloc: &mut Allocator, shape: &SetShape<'_>, baked: &[BakedProbe]) -> Result<Self, GpuError> {
        let n = shape.distinct.len() as u32;
        let sizes = [
            vk::DescriptorPoolSize { ty: vk::DescriptorType::UNIFORM_BUFFER, descriptor_count: n },
            vk::DescriptorPoolSize { ty: vk::DescriptorType::SAMPLED_IMAGE, descriptor_count: 2 * n },
            vk::DescriptorPoolSize { ty: vk::DescriptorType::SAMPLER, descriptor_count: n },
        ];
        let pi = vk::DescriptorPoolCreateInfo::default().max_sets(n).pool_sizes(&sizes);
        // SAFETY: valid device.
        let pool = unsafe { ctx.device.create_descriptor_pool(&pi, None) }.check("vkCreateDescriptorPool", || "probes".into())?;
        ctx.set_name(pool, "probe descriptor pool");
        let layouts = vec![shape.layout; n as usize];
        let ai = vk::DescriptorSetAllocateInfo::default().descriptor_pool(pool).set_layouts(&layouts);
        let align = ctx.limits().min_uniform_buffer_offset_alignment.max(16);
        let stride = PROBES_UBO_SIZE.div_ceil(align) * align;
        let made = (|| {
            // SAFETY: the pool holds exactly these sets.
            let sets = unsafe { ctx.device.allocate_descriptor_sets(&ai) }.check("vkAllocateDescriptorSets", || "probes".into())?;
            let ubo = resources::create_buffer(
                ctx,
                alloc,
                "probe uniforms",
                stride * u64::from(n),
                vk::BufferUsageFlags::UNIFORM_BUFFER,
                MemoryLocation::CpuToGpu,
            )?;
            Ok((sets, ubo))
        })();
        let (sets, mut ubo) = match made {
            Ok(v) => v,
            Err(e) => {
                // SAFETY: nothing from the pool was used.
                unsafe { ctx.device.destroy_descriptor_pool(pool, None) };
                return Err(e);
            }
        };
        let sampler = match super::pass_util::cube_sampler(ctx, "probe sampler") {
            Ok(s) => s,
            Err(e) => {
                // SAFETY: as above.
                unsafe { ctx.device.destroy_descriptor_pool(pool, None) };
                resources::destroy_buffer(ctx, alloc, ubo);
                return Err(e);
            }
        };
        let ubo_raw = ubo.raw;
        if let Some(dst) = ubo.mapped_mut() {
            for (k, &(a, b)) in shape.distinct.iter().enumerate() {
                let floats = pair_uniforms(shape, baked, a, b);
                for (j, f) in floats.iter().enumerate() {
                    let at = k * stride as usize + j * 4;
                    dst[at..at + 4].copy_from_slice(&f.to_le_bytes());
                }
            }
        } else {
            // SAFETY: as above.
            unsafe {
                ctx.device.destroy_descriptor_pool(pool, None);
                ctx.device.destroy_sampler(sampler, None);
            }
            resources::destroy_buffer(ctx, alloc, ubo);
            return Err(GpuError::Unsupported("probe uniforms not host-visible".into()));
        }
        for (k, &(a, b)) in shape.distinct.iter().enumerate() {
            write_pair_set(ctx, shape, baked, sets[k], (a, b), (ubo_raw, k as u64 * stride), sampler);
        }
        Ok(Self { pool, sets, ubo, sampler })
    }

    pub(super) fn destroy(self, ctx: &Context, alloc: &mut Allocator) {
        // SAFETY: called after every submission that used the sets completed.
        unsafe {
            ctx.device.destroy_descriptor_pool(self.pool, None);
            ctx.device.destroy_sampler(self.sampler, None);
        }
        resources::destroy_buffer(ctx, alloc, self.ubo);
    }
}

/// The std140 `Probes` block of one pair: both boxes relative to the shading
/// origin, their tolerances, captures, blend distances and mip counts, and the sky.
fn pair_uniforms(shape: &SetShape<'_>, baked: &[BakedProbe], a: usize, b: usize) -> Vec<f32> {
    let mut floats = Vec::with_capacity(36);
    for i in [a, b] {
        let (p, mips) = (&shape.probes[i], baked[i.min(baked.len() - 1)].mips);
        // Relative to the shading origin, like every position the shader sees.
        let rel = |v: glam::Vec3| (v.as_dvec3() - shape.origin.as_dvec3()).as_vec3();
        let (bmin, bmax) = (rel(p.bounds.min), rel(p.bounds.max));
        // The shader's box_project_tol takes the tolerance from here.
        let tol = crate::reflect::box_projection::box_tolerance(bmin, bmax);
        floats.extend_from_slice(&bmin.extend(tol.x).to_array());
        floats.extend_from_slice(&bmax.extend(tol.y).to_array());
        floats.extend_from_slice(&rel(p.capture).extend(p.blend_distance).to_array());
        floats.extend_from_slice(&[mips as f32, tol.z, 0.0, 0.0]);
    }
    floats.extend_from_slice(&[SKY[0], SKY[1], SKY[2], 0.0]);
    floats
}

fn write_pair_set(
    ctx: &Context,
    shape: &SetShape<'_>,
    baked: &[BakedProbe],
    set: vk::DescriptorSet,
    (a, b): (usize, usize),
    (ubo, offset): (vk::Buffer, u64),
    sampler: vk::Sampler,
) {
    ctx.set_name(set, &format!("probes {a}+{b} ({:?})", shape.mode));
    let buf = [vk::DescriptorBufferInfo { buffer: ubo, offset, range: PROBES_UBO_SIZE }];
    let view = |i: usize| {
        [vk::DescriptorImageInfo {
            sampler: vk::Sampler::null(),
            image_view: baked[i.min(baked.len() - 1)].cube.view,
            image_layout: vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
        }]
    };
    let (img_a, img_b) = (view(a), view(b));
    let smp = [vk::DescriptorImageInfo { sampler, image_view: vk::ImageView::null(), image_layout: vk::ImageLayout::UNDEFINED }];
    let mut w = vec![
        vk::WriteDescriptorSet::default().dst_set(set).dst_binding(0).descriptor_type(vk::DescriptorType::UNIFORM_BUFFER).buffer_info(&buf),
        vk::WriteDescriptorSet::default().dst_set(set).dst_binding(1).descriptor_type(vk::DescriptorType::SAMPLED_IMAGE).image_info(&img_a),
        vk::WriteDescriptorSet::default().dst_set(set).dst_binding(2).descriptor_type(vk::DescriptorType::SAMPLER).image_info(&smp),
    ];
    if shape.two_probes {
        w.push(
            vk::WriteDescriptorSet::default()
                .dst_set(set)
                .dst_binding(3)
                .descriptor_type(vk::DescriptorType::SAMPLED_IMAGE)
                .image_info(&img_b),
        );
    }
    // SAFETY: the sets are new and not in use.
    unsafe { ctx.device.update_descriptor_sets(&w, &[]) };
}
