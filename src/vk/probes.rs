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
use gpu_allocator::vulkan::Allocator;

use super::bake::{self, BakeEnv, BakeSettings, BakedProbe};
use super::context::Context;
use super::draw::ProbeBinding;
use super::error::GpuError;
use super::probe_sets::{ProbeSets, SetShape, set_layout};
use super::resources;
use super::scene_gpu::GpuScene;
use crate::passes::bake::{Prefilter, ProbeLevels, mip_count};
use crate::passes::forward::ReflectionMode;
use crate::reflect::box_projection::contained_applies;
use crate::reflect::lod_schedule::LodSchedule;
use crate::reflect::probe::probe_pairs;
use crate::reflect::{Probe, resolve_probes};
use crate::render::RenderSettings;
use crate::scene::{Aabb, Scene};

pub struct ProbeResources {
    pub baked: Vec<BakedProbe>,
    /// The set layout has the second cube only when the scene has two or more probes.
    pub two_probes: bool,
    pub layout: vk::DescriptorSetLayout,
    sets: ProbeSets,
    per_instance: Vec<usize>,
    /// Per instance: the LOD of its material's roughness in its two probes.
    lods: Vec<[f32; 2]>,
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
        let shape =
            SetShape { layout, probes: &probes, distinct: &distinct, pairs: &pairs, mode, two_probes, origin: scene.shading_origin() };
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
        for (i, b) in baked.iter().enumerate() {
            log::info!("probe {i}: levels hold roughness {:?}; up to {:.3} reads level 0 alone", b.schedule.levels(), b.schedule.sharp());
        }
        let lods = instance_lods(scene, &pairs, &baked);
        Ok(Self { baked, two_probes, layout, sets, per_instance, lods, contain_in, bounces_baked })
    }

    pub fn binding(&self) -> ProbeBinding<'_> {
        ProbeBinding { sets: &self.sets.sets, per_instance: &self.per_instance, lods: &self.lods }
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
    let schedules = probe_schedules(scene, settings, shape, &sizes);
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
        let lods = instance_lods(scene, shape.pairs, &baked);
        let env = sets.as_ref().map(|s| BakeEnv {
            layout: shape.layout,
            binding: ProbeBinding { sets: &s.sets, per_instance, lods: &lods },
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
                    &BakeSettings {
                        size: sizes[i],
                        prefilter: settings.prefilter,
                        raw_only: bounce < settings.bake_bounces,
                        schedule: schedules[i].clone(),
                    },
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
        baked = replace_rebaked(ctx, alloc, baked, next);
    }
    if settings.cubemap.is_some() && used > 1 {
        log::warn!("--cubemap replaces only the first of {used} probes; the others are baked");
    }
    Ok(baked)
}

/// Each probe's LOD schedule: the levels its materials claim (GGX), else
/// the linear one (CubeMapGen's angles are not roughness: nothing to claim).
fn probe_schedules(scene: &Scene, settings: &RenderSettings, shape: &SetShape<'_>, sizes: &[u32]) -> Vec<LodSchedule> {
    sizes
        .iter()
        .enumerate()
        .map(|(i, &s)| match (settings.prefilter, settings.probe_levels) {
            (Prefilter::Ggx { .. }, ProbeLevels::Claimed) => LodSchedule::for_probe(scene, shape.pairs, i, s, mip_count(s)),
            _ => LodSchedule::linear(mip_count(s)),
        })
        .collect()
}

/// A bounce's cubes in place of their predecessors (`None`: an imported
/// cube, kept). Each re-baked cube adds its predecessor's bake time to its
/// own, so the profile reports the whole bake.
fn replace_rebaked(ctx: &Context, alloc: &mut Allocator, baked: Vec<BakedProbe>, next: Vec<Option<BakedProbe>>) -> Vec<BakedProbe> {
    baked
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
        .collect()
}

/// Per instance, the LOD of its material's roughness in each probe of its
/// pair, from that probe's schedule: a whole level where the bake gave the
/// roughness one (`reflect::lod_schedule`). Pushed per draw; a draw whose
/// material has a metallic-roughness texture computes its own per pixel.
fn instance_lods(scene: &Scene, pairs: &[(usize, usize)], baked: &[BakedProbe]) -> Vec<[f32; 2]> {
    let lod = |probe: usize, r: f32| baked.get(probe).map_or(0.0, |b| b.schedule.lod(r));
    scene
        .instances
        .iter()
        .zip(pairs)
        .map(|(inst, &(a, b))| {
            let r = scene.meshes.get(inst.mesh).and_then(|m| scene.materials.get(m.material)).map_or(1.0, |m| m.roughness_factor);
            [lod(a, r), lod(b, r)]
        })
        .collect()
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
