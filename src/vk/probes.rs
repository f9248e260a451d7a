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

use super::bake::{self, BakeEnv, BakeSettings, BakedProbe};
use super::context::Context;
use super::draw::ProbeBinding;
use super::error::{Check, GpuError};
use super::pipeline;
use super::resources::{self, Buffer};
use super::scene_gpu::GpuScene;
use crate::passes::forward::ReflectionMode;
use crate::reflect::box_projection::contained_applies;
use crate::reflect::probe::probe_pairs;
use crate::reflect::{Probe, resolve_probes};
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
    sets: ProbeSets,
    per_instance: Vec<usize>,
    /// Per instance, in local mode: the box and capture of its probe when
    /// no other probe's influence reaches it (its pair is one probe twice),
    /// i.e. when its draw may take the contained variant (see `contained`).
    contain_in: Vec<Option<(Aabb, Vec3)>>,
    /// Bake passes run: 1 + the bounces (0 when every cube was imported).
    pub bounces_baked: u32,
}

/// Whether instance `i` at `world` is contained (see [`ProbeResources::contained`]).
fn contained_in(contain_in: &[Option<(Aabb, Vec3)>], scene: &Scene, i: usize, world: &glam::Mat4) -> bool {
    let (Some(Some((bounds, capture))), Some(inst)) = (contain_in.get(i), scene.instances.get(i)) else { return false };
    let b = scene.meshes[inst.mesh].bounds.transformed(*world);
    contained_applies(b.min, b.max, bounds.min, bounds.max, *capture)
}

impl ProbeResources {
    /// Whether instance `i`, drawn with object-to-world `world`, takes the
    /// contained variant: its probe is one probe twice and its bounds at
    /// `world` lie in that probe's box (`reflect::box_projection::
    /// contained_applies`, which also asks for the capture to be inside).
    /// Static draws decide the same way every frame; a dynamic one per
    /// frame, as it moves.
    pub fn contained(&self, scene: &Scene, i: usize, world: &glam::Mat4) -> bool {
        contained_in(&self.contain_in, scene, i, world)
    }

    /// Whether instance `i` could take the contained variant at some time.
    pub fn may_contain(&self, i: usize) -> bool {
        matches!(self.contain_in.get(i), Some(Some(_)))
    }

    /// Bake (or import) every probe the mode uses, then `settings.bake_bounces`
    /// more times with the previous result as the environment (see
    /// [`bake_bounces`]), and describe the final cubes to the shader.
    pub fn new(
        ctx: &Context,
        alloc: &mut Allocator,
        gpu: &GpuScene,
        scene: &Scene,
        settings: &RenderSettings,
        mode: ReflectionMode,
    ) -> Result<Self, GpuError> {
        let probes = resolve_probes(&scene.probes, scene.static_bounds());
        // Infinite reflections have no box to blend by: one probe.
        let used = if mode == ReflectionMode::Local { probes.len() } else { 1 };
        let two_probes = used > 1;
        let pairs: Vec<(usize, usize)> = if two_probes { probe_pairs(scene, &probes) } else { vec![(0, 0); scene.instances.len()] };
        let mut distinct: Vec<(usize, usize)> = pairs.clone();
        distinct.sort();
        distinct.dedup();
        if distinct.is_empty() {
            distinct.push((0, 0));
        }
        let index: HashMap<(usize, usize), usize> = distinct.iter().enumerate().map(|(i, p)| (*p, i)).collect();
        let per_instance: Vec<usize> = pairs.iter().map(|p| index[p]).collect();
        // A draw whose pair is one probe twice has no neighbour's influence
        // to blend; where it also lies in that probe's box, it is contained.
        let contain_in: Vec<Option<(Aabb, Vec3)>> = pairs
            .iter()
            .map(|&(primary, secondary)| {
                let p = probes.get(primary).filter(|_| mode == ReflectionMode::Local && primary == secondary);
                p.map(|p| (p.bounds, p.capture))
            })
            .collect();
        let layout = set_layout(ctx, two_probes)?;
        let shape = SetShape { layout, probes: &probes, distinct: &distinct, mode, two_probes, origin: scene.shading_origin() };
        let baked = match bake_bounces(ctx, alloc, gpu, scene, settings, &shape, &per_instance, &contain_in, used) {
            Ok(b) => b,
            Err(e) => {
                // SAFETY: nothing allocated from the layout is in use (every bake waited its fence).
                unsafe { ctx.device.destroy_descriptor_set_layout(layout, None) };
                return Err(e);
            }
        };
        let bounces_baked = if settings.cubemap.is_some() && used == 1 { 0 } else { 1 + settings.bake_bounces };
        let sets = match ProbeSets::new(ctx, alloc, &shape, &baked) {
            Ok(s) => s,
            Err(e) => {
                baked.into_iter().for_each(|b| resources::destroy_image(ctx, alloc, b.cube));
                // SAFETY: as above.
                unsafe { ctx.device.destroy_descriptor_set_layout(layout, None) };
                return Err(e);
            }
        };
        log::info!("{} probe(s) baked ({} bake pass(es) each), {} probe pair set(s)", baked.len(), bounces_baked, distinct.len());
        Ok(Self { baked, two_probes, layout, sets, per_instance, contain_in, bounces_baked })
    }

    pub fn binding(&self) -> ProbeBinding<'_> {
        ProbeBinding { sets: &self.sets.sets, per_instance: &self.per_instance }
    }

    pub fn destroy(self, ctx: &Context, alloc: &mut Allocator) {
        self.sets.destroy(ctx, alloc);
        // SAFETY: called from the renderer's Drop after every fence was waited.
        unsafe { ctx.device.destroy_descriptor_set_layout(self.layout, None) };
        for b in self.baked {
            resources::destroy_image(ctx, alloc, b.cube);
        }
    }
}

/// Set 2's layout: probe uniforms, the first cube and the sampler, and the
/// second cube only in scenes with several probes.
fn set_layout(ctx: &Context, two_probes: bool) -> Result<vk::DescriptorSetLayout, GpuError> {
    let frag = vk::ShaderStageFlags::FRAGMENT;
    let mut bindings = vec![
        pipeline::binding(0, vk::DescriptorType::UNIFORM_BUFFER, frag),
        pipeline::binding(1, vk::DescriptorType::SAMPLED_IMAGE, frag),
        pipeline::binding(2, vk::DescriptorType::SAMPLER, frag),
    ];
    if two_probes {
        bindings.push(pipeline::binding(3, vk::DescriptorType::SAMPLED_IMAGE, frag));
    }
    pipeline::set_layout(ctx, "probe set layout", &bindings)
}

/// Everything that shapes the probe sets except the cubes themselves.
struct SetShape<'a> {
    layout: vk::DescriptorSetLayout,
    probes: &'a [Probe],
    /// The distinct (primary, secondary) pairs, one set each.
    distinct: &'a [(usize, usize)],
    mode: ReflectionMode,
    two_probes: bool,
    origin: Vec3,
}

/// The first bake of every used probe (reflections off), then each bounce:
/// every baked probe again, drawing the static scene with the previous
/// cubes as its reflections, as Unity's "Reflection Bounces" does.
///
/// Why bounces: a mirror or metal surface inside a bake reflects nothing
/// on the first pass (the environment does not exist yet), so it is black
/// where the scene's light is emissive or ambient. A probe that sees another
/// room's mirror floor through a doorway then hands that black to every
/// surface whose reflection leaves its box through the doorway (issue 10:
/// a black strip in front of the door). One bounce gives the floor in the
/// bake the other room's walls; each further bounce adds one more
/// reflection of a reflection. Every pass but the last keeps its raw bake
/// (box-filtered chain, no prefilter: see `BakeSettings::raw_only`) as the
/// next pass's environment. The previous cubes are freed once the
/// bounce's fence has been waited (`bake_probe` waits its own fence).
/// An imported cube (`--cubemap`) is kept as it is.
#[allow(clippy::too_many_arguments)]
fn bake_bounces(
    ctx: &Context,
    alloc: &mut Allocator,
    gpu: &GpuScene,
    scene: &Scene,
    settings: &RenderSettings,
    shape: &SetShape<'_>,
    per_instance: &[usize],
    contain_in: &[Option<(Aabb, Vec3)>],
    used: usize,
) -> Result<Vec<BakedProbe>, GpuError> {
    let contained = |i: usize, m: &glam::Mat4| contained_in(contain_in, scene, i, m);
    let sizes: Vec<u32> = shape.probes.iter().take(used).enumerate().map(|(i, p)| bake_size(scene, settings, i, p)).collect();
    let mut baked: Vec<BakedProbe> = Vec::with_capacity(used);
    let free = |alloc: &mut Allocator, list: Vec<BakedProbe>| list.into_iter().for_each(|b| resources::destroy_image(ctx, alloc, b.cube));
    for bounce in 0..=settings.bake_bounces {
        let sets = if bounce == 0 {
            None
        } else {
            match ProbeSets::new(ctx, alloc, shape, &baked) {
                Ok(s) => Some(s),
                Err(e) => {
                    free(alloc, baked);
                    return Err(e);
                }
            }
        };
        let env = sets.as_ref().map(|s| BakeEnv {
            layout: shape.layout,
            binding: ProbeBinding { sets: &s.sets, per_instance },
            mode: shape.mode,
            two_probes: shape.two_probes,
            contained: &contained,
        });
        // The imported cube is the environment; it is not re-baked (None).
        let mut next: Vec<Option<BakedProbe>> = Vec::with_capacity(used);
        let mut failed = None;
        for (i, probe) in shape.probes.iter().take(used).enumerate() {
            let b = match (&settings.cubemap, i, bounce) {
                (Some(data), 0, 0) => super::cube_io::upload_cube(ctx, alloc, data, probe),
                (Some(_), 0, _) => {
                    next.push(None);
                    continue;
                }
                _ => bake::bake_probe(
                    ctx,
                    alloc,
                    gpu,
                    scene,
                    probe,
                    &BakeSettings { size: sizes[i], prefilter: settings.prefilter, raw_only: bounce < settings.bake_bounces },
                    env.as_ref(),
                ),
            };
            match b {
                Ok(b) => next.push(Some(b)),
                Err(e) => {
                    failed = Some(e);
                    break;
                }
            }
        }
        if let Some(s) = sets {
            s.destroy(ctx, alloc);
        }
        if let Some(e) = failed {
            free(alloc, next.into_iter().flatten().collect());
            free(alloc, baked);
            return Err(e);
        }
        if bounce == 0 {
            baked = next.into_iter().flatten().collect();
            continue;
        }
        // Each re-baked cube replaces its predecessor, whose bake time it
        // adds to its own, so the profile reports the whole bake.
        baked = std::mem::take(&mut baked)
            .into_iter()
            .zip(next)
            .map(|(old, new)| match new {
                None => old,
                Some(mut n) => {
                    n.timings.add(&old.timings);
                    resources::destroy_image(ctx, alloc, old.cube);
                    n
                }
            })
            .collect();
    }
    if settings.cubemap.is_some() && used > 1 {
        log::warn!("--cubemap replaces only the first of {used} probes; the others are baked");
    }
    Ok(baked)
}

/// The face size to bake probe `i` at. A probe that can see no geometry
/// gets the smallest cube: the bake draws nothing into it, so its coverage
/// is 0 and its draws shade with the sky.
fn bake_size(scene: &Scene, settings: &RenderSettings, i: usize, probe: &Probe) -> u32 {
    if crate::reflect::visibility::probe_sees_geometry(scene, probe.capture) {
        return probe.size_or(settings.probe_size);
    }
    log::info!(
        "probe {i} ({}) sees no geometry from its capture point (every static triangle faces away): \
         a {}² sky-only cube instead of a {}² bake, its draws use the sky term",
        probe.node.as_deref().unwrap_or("default"),
        crate::reflect::probe::MIN_SIZE,
        probe.size_or(settings.probe_size)
    );
    crate::reflect::probe::MIN_SIZE
}

/// One descriptor set per distinct probe pair over a list of cubes, with
/// the probes' boxes in a uniform buffer: what set 2 holds in the frame,
/// and in a bounce of the bake.
struct ProbeSets {
    pool: vk::DescriptorPool,
    sets: Vec<vk::DescriptorSet>,
    ubo: Buffer,
    sampler: vk::Sampler,
}

impl ProbeSets {
    fn new(ctx: &Context, alloc: &mut Allocator, shape: &SetShape<'_>, baked: &[BakedProbe]) -> Result<Self, GpuError> {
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

    fn destroy(self, ctx: &Context, alloc: &mut Allocator) {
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
