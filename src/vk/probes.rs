//! The probes as the forward pass sees them: baked (or imported) cubes, and
//! one descriptor set (set 2) per pair of probes that some draw uses.
//!
//! Why pairs: a reflective primitive uses the most specific probe whose box
//! contains it, and blends with a second probe where their influence
//! volumes overlap (see `reflect::probe`). Which two probes a draw needs is
//! known at load from its bounds, so each distinct pair gets a set holding
//! both cubes and both boxes, and a draw binds one set. A scene with a single
//! probe has a single set and shaders without the second lookup.

use std::collections::HashMap;

use ash::vk;
use glam::Vec3;
use gpu_allocator::MemoryLocation;
use gpu_allocator::vulkan::Allocator;

use super::bake::{self, BakeSettings, BakedProbe};
use super::context::Context;
use super::draw::ProbeBinding;
use super::error::{Check, GpuError};
use super::pipeline;
use super::resources::{self, Buffer};
use super::scene_gpu::GpuScene;
use crate::passes::forward::ReflectionMode;
use crate::reflect::box_projection::contained_applies;
use crate::reflect::{Probe, probe_for_bounds, resolve_probes};
use crate::render::RenderSettings;
use crate::scene::{Aabb, Scene};

/// std140 `Probes` of mesh.wgsl: two `ProbeBox` (4 × vec4) and the sky.
const PROBES_UBO_SIZE: u64 = 2 * 64 + 16;

/// The distant environment where no probe saw geometry.
const SKY: [f32; 3] = [0.1, 0.1, 0.11];

pub struct ProbeResources {
    pub baked: Vec<BakedProbe>,
    /// The set layout has the second cube only when the scene has two or more probes.
    pub two_probes: bool,
    pub layout: vk::DescriptorSetLayout,
    pool: vk::DescriptorPool,
    sets: Vec<vk::DescriptorSet>,
    per_instance: Vec<usize>,
    /// Per instance, in local mode: the box and capture of its probe when
    /// no other probe's influence reaches it (its pair is one probe twice),
    /// i.e. when its draw may take the contained variant (see `contained`).
    contain_in: Vec<Option<(Aabb, Vec3)>>,
    ubo: Buffer,
    sampler: vk::Sampler,
}

/// For each instance, the pair of probes (primary, secondary) it uses; the
/// secondary is the primary itself when no other probe's influence reaches it.
pub fn probe_pairs(scene: &Scene, probes: &[Probe]) -> Vec<(usize, usize)> {
    scene
        .instances
        .iter()
        .map(|inst| {
            let b = scene.meshes[inst.mesh].bounds.transformed(inst.world);
            let primary = probe_for_bounds(b, probes).unwrap_or(0);
            let reach =
                |p: &Probe| Aabb { min: p.bounds.min - Vec3::splat(p.blend_distance), max: p.bounds.max + Vec3::splat(p.blend_distance) };
            let overlaps = |a: Aabb| b.min.cmple(a.max).all() && b.max.cmpge(a.min).all();
            let secondary = crate::reflect::probe::specificity_order(probes)
                .into_iter()
                .find(|&i| i != primary && overlaps(reach(&probes[i])))
                .unwrap_or(primary);
            (primary, secondary)
        })
        .collect()
}

impl ProbeResources {
    /// Whether instance `i`, drawn with object-to-world `world`, takes the
    /// contained variant: its probe is one probe twice and its bounds at
    /// `world` lie in that probe's box (`reflect::box_projection::
    /// contained_applies`, which also asks for the capture to be inside).
    /// Static draws decide the same way every frame; a dynamic one per
    /// frame, as it moves.
    pub fn contained(&self, scene: &Scene, i: usize, world: &glam::Mat4) -> bool {
        let (Some(Some((bounds, capture))), Some(inst)) = (self.contain_in.get(i), scene.instances.get(i)) else { return false };
        let b = scene.meshes[inst.mesh].bounds.transformed(*world);
        contained_applies(b.min, b.max, bounds.min, bounds.max, *capture)
    }

    /// Whether instance `i` could take the contained variant at some time.
    pub fn may_contain(&self, i: usize) -> bool {
        matches!(self.contain_in.get(i), Some(Some(_)))
    }

    pub fn new(
        ctx: &Context,
        alloc: &mut Allocator,
        gpu: &GpuScene,
        scene: &Scene,
        settings: &RenderSettings,
        mode: ReflectionMode,
    ) -> Result<Self, GpuError> {
        let probes = resolve_probes(&scene.probes, scene.static_bounds());
        let origin = scene.shading_origin();
        // Infinite reflections have no box to blend by: one probe.
        let used = if mode == ReflectionMode::Local { probes.len() } else { 1 };
        let mut baked = Vec::with_capacity(used);
        for (i, probe) in probes.iter().take(used).enumerate() {
            // A probe that can see no geometry gets the smallest cube: the bake draws
            // nothing into it, so its coverage is 0 and its draws shade with the sky.
            let blind = !crate::reflect::visibility::probe_sees_geometry(scene, probe.capture);
            let size = if blind {
                log::info!(
                    "probe {i} ({}) sees no geometry from its capture point (every static triangle faces away): \
                     a {}² sky-only cube instead of a {}² bake, its draws use the sky term",
                    probe.node.as_deref().unwrap_or("default"),
                    crate::reflect::probe::MIN_SIZE,
                    probe.size_or(settings.probe_size)
                );
                crate::reflect::probe::MIN_SIZE
            } else {
                probe.size_or(settings.probe_size)
            };
            let b = match (&settings.cubemap, i) {
                (Some(data), 0) => super::cube_io::upload_cube(ctx, alloc, data, probe),
                _ => bake::bake_probe(ctx, alloc, gpu, scene, probe, &BakeSettings { size, prefilter: settings.prefilter }),
            };
            match b {
                Ok(b) => baked.push(b),
                Err(e) => {
                    baked.into_iter().for_each(|b: BakedProbe| resources::destroy_image(ctx, alloc, b.cube));
                    return Err(e);
                }
            }
        }
        if settings.cubemap.is_some() && used > 1 {
            log::warn!("--cubemap replaces only the first of {used} probes; the others are baked");
        }
        let two_probes = used > 1;
        let pairs: Vec<(usize, usize)> = if two_probes { probe_pairs(scene, &probes) } else { vec![(0, 0); scene.instances.len()] };
        let mut distinct: Vec<(usize, usize)> = pairs.clone();
        distinct.sort();
        distinct.dedup();
        if distinct.is_empty() {
            distinct.push((0, 0));
        }
        let index: HashMap<(usize, usize), usize> = distinct.iter().enumerate().map(|(i, p)| (*p, i)).collect();
        let per_instance = pairs.iter().map(|p| index[p]).collect();
        // A draw whose pair is one probe twice has no neighbour's influence
        // to blend; where it also lies in that probe's box, it is contained.
        let contain_in = pairs
            .iter()
            .map(|&(primary, secondary)| {
                let p = probes.get(primary).filter(|_| mode == ReflectionMode::Local && primary == secondary);
                p.map(|p| (p.bounds, p.capture))
            })
            .collect();

        let frag = vk::ShaderStageFlags::FRAGMENT;
        let mut bindings = vec![
            pipeline::binding(0, vk::DescriptorType::UNIFORM_BUFFER, frag),
            pipeline::binding(1, vk::DescriptorType::SAMPLED_IMAGE, frag),
            pipeline::binding(2, vk::DescriptorType::SAMPLER, frag),
        ];
        if two_probes {
            bindings.push(pipeline::binding(3, vk::DescriptorType::SAMPLED_IMAGE, frag));
        }
        let layout = pipeline::set_layout(ctx, "probe set layout", &bindings)?;
        let n = distinct.len() as u32;
        let sizes = [
            vk::DescriptorPoolSize { ty: vk::DescriptorType::UNIFORM_BUFFER, descriptor_count: n },
            vk::DescriptorPoolSize { ty: vk::DescriptorType::SAMPLED_IMAGE, descriptor_count: 2 * n },
            vk::DescriptorPoolSize { ty: vk::DescriptorType::SAMPLER, descriptor_count: n },
        ];
        let pi = vk::DescriptorPoolCreateInfo::default().max_sets(n).pool_sizes(&sizes);
        // SAFETY: valid device.
        let pool = unsafe { ctx.device.create_descriptor_pool(&pi, None) }.check("vkCreateDescriptorPool", || "probes".into())?;
        ctx.set_name(pool, "probe descriptor pool");
        let layouts = vec![layout; n as usize];
        let ai = vk::DescriptorSetAllocateInfo::default().descriptor_pool(pool).set_layouts(&layouts);
        // SAFETY: the pool holds exactly these sets.
        let sets = unsafe { ctx.device.allocate_descriptor_sets(&ai) }.check("vkAllocateDescriptorSets", || "probes".into())?;
        let align = ctx.limits().min_uniform_buffer_offset_alignment.max(16);
        let stride = PROBES_UBO_SIZE.div_ceil(align) * align;
        let mut ubo = resources::create_buffer(
            ctx,
            alloc,
            "probe uniforms",
            stride * u64::from(n),
            vk::BufferUsageFlags::UNIFORM_BUFFER,
            MemoryLocation::CpuToGpu,
        )?;
        let sampler = super::pass_util::cube_sampler(ctx, "probe sampler")?;
        let ubo_raw = ubo.raw;
        let dst = ubo.mapped_mut().ok_or_else(|| GpuError::Unsupported("probe uniforms not host-visible".into()))?;
        for (k, &(a, b)) in distinct.iter().enumerate() {
            let mut floats = Vec::with_capacity(36);
            for i in [a, b] {
                let (p, mips) = (&probes[i], baked[i.min(baked.len() - 1)].mips);
                // Relative to the shading origin, like every position the shader sees.
                let rel = |v: glam::Vec3| (v.as_dvec3() - origin.as_dvec3()).as_vec3();
                let (bmin, bmax) = (rel(p.bounds.min), rel(p.bounds.max));
                // The shader's box_project_tol takes the tolerance from here.
                let tol = crate::reflect::box_projection::box_tolerance(bmin, bmax);
                floats.extend_from_slice(&bmin.extend(tol.x).to_array());
                floats.extend_from_slice(&bmax.extend(tol.y).to_array());
                floats.extend_from_slice(&rel(p.capture).extend(p.blend_distance).to_array());
                floats.extend_from_slice(&[mips as f32, tol.z, 0.0, 0.0]);
            }
            floats.extend_from_slice(&[SKY[0], SKY[1], SKY[2], 0.0]);
            for (j, f) in floats.iter().enumerate() {
                let at = k * stride as usize + j * 4;
                dst[at..at + 4].copy_from_slice(&f.to_le_bytes());
            }
            let set = sets[k];
            ctx.set_name(set, &format!("probes {a}+{b} ({mode:?})"));
            let buf = [vk::DescriptorBufferInfo { buffer: ubo_raw, offset: k as u64 * stride, range: PROBES_UBO_SIZE }];
            let view = |i: usize| {
                [vk::DescriptorImageInfo {
                    sampler: vk::Sampler::null(),
                    image_view: baked[i].cube.view,
                    image_layout: vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
                }]
            };
            let (img_a, img_b) = (view(a), view(b.min(baked.len() - 1)));
            let smp = [vk::DescriptorImageInfo { sampler, image_view: vk::ImageView::null(), image_layout: vk::ImageLayout::UNDEFINED }];
            let mut w = vec![
                vk::WriteDescriptorSet::default()
                    .dst_set(set)
                    .dst_binding(0)
                    .descriptor_type(vk::DescriptorType::UNIFORM_BUFFER)
                    .buffer_info(&buf),
                vk::WriteDescriptorSet::default()
                    .dst_set(set)
                    .dst_binding(1)
                    .descriptor_type(vk::DescriptorType::SAMPLED_IMAGE)
                    .image_info(&img_a),
                vk::WriteDescriptorSet::default().dst_set(set).dst_binding(2).descriptor_type(vk::DescriptorType::SAMPLER).image_info(&smp),
            ];
            if two_probes {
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
        log::info!("{} probe(s) baked, {} probe pair set(s)", baked.len(), n);
        Ok(Self { baked, two_probes, layout, pool, sets, per_instance, contain_in, ubo, sampler })
    }

    pub fn binding(&self) -> ProbeBinding<'_> {
        ProbeBinding { sets: &self.sets, per_instance: &self.per_instance }
    }

    pub fn destroy(self, ctx: &Context, alloc: &mut Allocator) {
        // SAFETY: called from the renderer's Drop after every fence was waited.
        unsafe {
            ctx.device.destroy_descriptor_pool(self.pool, None);
            ctx.device.destroy_descriptor_set_layout(self.layout, None);
            ctx.device.destroy_sampler(self.sampler, None);
        }
        resources::destroy_buffer(ctx, alloc, self.ubo);
        for b in self.baked {
            resources::destroy_image(ctx, alloc, b.cube);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::Instance;

    #[test]
    fn instances_pick_their_box_and_a_neighbour_within_reach() {
        let mut s = crate::scene::builtin::room();
        let mesh = s.instances[0].mesh;
        let at = |x: f32| Instance {
            mesh,
            world: glam::Mat4::from_translation(Vec3::new(x, 0.0, 0.0)) * glam::Mat4::from_scale(Vec3::splat(1e-3)),
            mirrored: false,
            motion: None,
            node: String::new(),
        };
        s.instances = vec![at(-5.0), at(-0.1), at(5.0)];
        let probe = |lo: f32, hi: f32| {
            Probe::new(
                None,
                Vec3::new((lo + hi) * 0.5, 1.0, 0.0),
                Aabb { min: Vec3::new(lo, -1.0, -10.0), max: Vec3::new(hi, 4.0, 10.0) },
                None,
            )
        };
        let probes = [probe(-10.0, 0.0), probe(0.0, 10.0)];
        let pairs = probe_pairs(&s, &probes);
        assert_eq!(pairs[0], (0, 0), "deep inside the left box: no neighbour");
        assert_eq!(pairs[1], (0, 1), "next to the shared face: blends with the right box");
        assert_eq!(pairs[2], (1, 1));
    }
}
