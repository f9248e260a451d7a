//! Static batching: small static instances that share a material become one
//! world-space mesh, so they cost one draw.
//!
//! Why: a room is built from many small pieces (window panes, light panels,
//! pillars) whose draws each carry fixed overhead, and Arm's best practices
//! flag command buffers with many tiny indexed draws (pipeline bubbles on
//! Mali). Dynamic instances are never batched: they move every frame. A
//! material used by a single instance is left alone, and instances are only
//! merged with others in the same probe box, so every batch still has one
//! probe (and the pair of probes it blends) to reflect. Only meshes under
//! [`BATCH_MAX_INDICES`] are merged: large meshes already amortise their draw,
//! and copying a big mesh per instance would multiply its memory.

use std::collections::BTreeMap;

use glam::Mat4;

use super::shapes;
use super::{Instance, Scene};

/// Meshes with fewer indices than this are candidates for batching.
pub const BATCH_MAX_INDICES: usize = 1536;

/// Merge small static instances by material (in place). Mirroring transforms are
/// baked with their winding flipped, so the result never needs a CW pipeline.
pub fn batch_static(scene: &mut Scene) {
    let probes = crate::reflect::resolve_probes(&scene.probes, scene.static_bounds());
    let mut by_material: BTreeMap<(usize, Option<usize>), Vec<usize>> = BTreeMap::new();
    for (i, inst) in scene.instances.iter().enumerate() {
        // A planar reflector merged with other draws would no longer be flat.
        if !inst.is_dynamic()
            && scene.meshes[inst.mesh].indices.len() < BATCH_MAX_INDICES
            && !crate::reflect::planar::is_reflector(scene, i)
        {
            let probe = if probes.len() > 1 {
                let mesh = &scene.meshes[inst.mesh];
                crate::reflect::probe_for_bounds(mesh.bounds.transformed(inst.world), mesh.facing(inst.world), &probes)
            } else {
                None
            };
            by_material.entry((scene.meshes[inst.mesh].material, probe)).or_default().push(i);
        }
    }
    let mut drop = vec![false; scene.instances.len()];
    let mut added = Vec::new();
    for ((material, _probe), members) in by_material {
        if members.len() < 2 {
            continue;
        }
        let parts: Vec<_> = members
            .iter()
            .map(|&i| {
                let inst = &scene.instances[i];
                let mut m = scene.meshes[inst.mesh].clone();
                shapes::transform(&mut m, inst.world);
                drop[i] = true;
                m
            })
            .collect();
        let name = format!("batch: {}", scene.materials[material].name);
        scene.meshes.push(shapes::merge(&name, &parts, material));
        added.push(Instance {
            mesh: scene.meshes.len() - 1,
            world: Mat4::IDENTITY,
            mirrored: false,
            motion: None,
            node: format!("batch:{}", scene.materials[material].name),
        });
    }
    let mut keep: Vec<Instance> = scene.instances.drain(..).zip(drop).filter(|(_, d)| !d).map(|(i, _)| i).collect();
    keep.extend(added);
    scene.instances = keep;
    // Meshes no instance uses any more are dropped, with indices remapped.
    let mut used = vec![false; scene.meshes.len()];
    for i in &scene.instances {
        used[i.mesh] = true;
    }
    let mut remap = vec![usize::MAX; scene.meshes.len()];
    let mut meshes = Vec::new();
    for (i, m) in std::mem::take(&mut scene.meshes).into_iter().enumerate() {
        if used[i] {
            remap[i] = meshes.len();
            meshes.push(m);
        }
    }
    scene.meshes = meshes;
    for i in &mut scene.instances {
        i.mesh = remap[i.mesh];
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::builtin;

    #[test]
    fn batching_keeps_geometry_and_cuts_draws() {
        let mut s = builtin::room();
        let tris = |s: &Scene| -> BTreeMap<usize, usize> {
            let mut t = BTreeMap::new();
            for i in &s.instances {
                *t.entry(s.meshes[i.mesh].material).or_insert(0) += s.meshes[i.mesh].indices.len() / 3;
            }
            t
        };
        let before = tris(&s);
        let bounds = s.bounds();
        batch_static(&mut s);
        assert_eq!(tris(&s), before, "triangles per material must not change");
        assert!((s.bounds().min - bounds.min).length() < 1e-4 && (s.bounds().max - bounds.max).length() < 1e-4);
        // At most one small static instance per material, and fewer draws.
        let mut seen = std::collections::HashSet::new();
        let small = |k: usize| {
            let i = &s.instances[k];
            !i.is_dynamic() && s.meshes[i.mesh].indices.len() < BATCH_MAX_INDICES && !crate::reflect::planar::is_reflector(&s, k)
        };
        for i in (0..s.instances.len()).filter(|&k| small(k)).map(|k| &s.instances[k]) {
            assert!(seen.insert(s.meshes[i.mesh].material), "material {} drawn twice", s.meshes[i.mesh].material);
        }
        let draws_before = builtin::room().instances.len();
        assert!(s.instances.len() < draws_before, "{} !< {draws_before}", s.instances.len());
        assert_eq!(s.instances.iter().filter(|i| i.is_dynamic()).count(), 1);
    }

    #[test]
    fn mirrored_instances_are_baked_with_flipped_winding() {
        let mut s = builtin::room();
        let torus = s.instances.iter().position(|i| i.is_dynamic()).expect("dynamic");
        let mesh = s.instances[torus].mesh;
        // Two static copies of one mesh with a new material, one mirrored.
        s.materials.push(crate::scene::Material::default());
        let mat = s.materials.len() - 1;
        let mut m = s.meshes[mesh].clone();
        m.material = mat;
        s.meshes.push(m);
        let mi = s.meshes.len() - 1;
        for world in [Mat4::from_translation(glam::Vec3::X), Mat4::from_scale(glam::Vec3::new(-1.0, 1.0, 1.0))] {
            s.instances.push(Instance { mesh: mi, world, mirrored: world.determinant() < 0.0, motion: None, node: "t".into() });
        }
        batch_static(&mut s);
        let b = s.instances.iter().find(|i| s.meshes[i.mesh].material == mat).expect("batched");
        assert!(!b.mirrored);
        crate::scene::shapes::tests::check_mesh(&s.meshes[b.mesh]);
    }

    #[test]
    fn planar_reflectors_are_not_merged_with_other_draws() {
        let mut s = builtin::room();
        // Two small mirror quads of one material: each stays a flat draw of its own.
        s.materials.push(crate::scene::Material { metallic_factor: 1.0, roughness_factor: 0.0, ..Default::default() });
        let mat = s.materials.len() - 1;
        s.meshes.push(crate::scene::shapes::quad("mirror", glam::Vec3::ZERO, glam::Vec3::X, glam::Vec3::Z, glam::Vec2::ONE, mat));
        let mi = s.meshes.len() - 1;
        for x in [-1.0, 1.0] {
            let world = Mat4::from_translation(glam::Vec3::new(x, 0.5, 0.0));
            s.instances.push(Instance { mesh: mi, world, mirrored: false, motion: None, node: format!("mirror {x}") });
        }
        batch_static(&mut s);
        let mirrors: Vec<usize> = (0..s.instances.len()).filter(|&k| s.meshes[s.instances[k].mesh].material == mat).collect();
        assert_eq!(mirrors.len(), 2, "the two mirrors were merged");
        assert!(mirrors.iter().all(|&k| crate::reflect::planar::is_reflector(&s, k)));
    }
}
