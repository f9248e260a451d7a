//! Whether a probe can see anything: decided before its bake.
//!
//! Why: a default probe placed at the centre of one closed object (Khronos
//! Box.gltf, one red box) sits inside it, where every face is a back face the
//! bake culls. Its cube would hold nothing but the sky, yet it would cost a
//! full bake (256² × 6 and the mip chain, about 158 ms on lavapipe). The test
//! is exact for what the bake rasterises: a probe sees geometry if and only
//! if some static triangle is drawn from its capture point, that is, one of
//! a double-sided material, or one whose front side faces the capture
//! (world-space winding, flipped for mirroring transforms as the pipelines
//! flip it). Frustum and depth do not matter: the six faces cover every
//! direction, and a triangle behind another still proves there is geometry.
//! One pass over the static triangles at load, stopping at the first hit.

use glam::Vec3;

use crate::scene::Scene;

/// True when some static triangle of `scene` would be rasterised in a bake
/// from `capture` (see the module docs).
pub fn probe_sees_geometry(scene: &Scene, capture: Vec3) -> bool {
    scene.instances.iter().filter(|i| !i.is_dynamic()).any(|inst| {
        let mesh = &scene.meshes[inst.mesh];
        if scene.materials.get(mesh.material).is_some_and(|m| m.double_sided) {
            return !mesh.indices.is_empty();
        }
        let world = inst.world_at(0.0);
        let flip = if world.determinant() < 0.0 { -1.0 } else { 1.0 };
        mesh.indices.chunks_exact(3).any(|t| {
            let p = |k: usize| world.transform_point3(Vec3::from(mesh.vertices[t[k] as usize].position));
            let (a, b, c) = (p(0), p(1), p(2));
            // Counter-clockwise front faces (scene::shapes); the camera-side test of the rasteriser.
            flip * (b - a).cross(c - a).dot(capture - a) > 0.0
        })
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::shapes::{Facing, cuboid};
    use crate::scene::{Instance, Material, Scene};
    use glam::Mat4;

    fn one_box(facing: Facing, double_sided: bool) -> Scene {
        let mut s = crate::scene::builtin::room();
        s.materials = vec![Material { double_sided, ..Default::default() }];
        s.meshes = vec![cuboid("box", Vec3::splat(0.5), 1.0, facing, 0)];
        s.instances = vec![Instance { mesh: 0, world: Mat4::IDENTITY, mirrored: false, motion: None, node: "box".into() }];
        s
    }

    #[test]
    fn a_probe_inside_a_closed_box_sees_nothing_but_one_outside_does() {
        let s = one_box(Facing::Outward, false);
        assert!(!probe_sees_geometry(&s, Vec3::ZERO), "inside: only back faces");
        assert!(probe_sees_geometry(&s, Vec3::new(0.0, 0.0, 3.0)), "outside: the near face");
    }

    #[test]
    fn inward_faces_double_sided_materials_and_mirroring_are_seen_as_drawn() {
        assert!(probe_sees_geometry(&one_box(Facing::Inward, false), Vec3::ZERO), "a room seen from inside");
        assert!(probe_sees_geometry(&one_box(Facing::Outward, true), Vec3::ZERO), "double-sided faces are not culled");
        // Mirroring flips the winding and the pipeline's front face: still nothing from inside.
        let mut s = one_box(Facing::Outward, false);
        s.instances[0].world = Mat4::from_scale(Vec3::new(-1.0, 1.0, 1.0));
        s.instances[0].mirrored = true;
        assert!(!probe_sees_geometry(&s, Vec3::ZERO));
        assert!(probe_sees_geometry(&s, Vec3::new(2.0, 0.0, 0.0)));
    }

    #[test]
    fn the_built_in_room_and_khronos_box_get_the_right_answer() {
        let room = crate::scene::builtin::room();
        let probes = crate::reflect::resolve_probes(&room.probes, room.static_bounds());
        assert!(probes.iter().all(|p| probe_sees_geometry(&room, p.capture)));
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/khronos/Box.gltf");
        let bx = crate::load_scene(Some(&path)).expect("Box.gltf");
        let p = crate::reflect::resolve_probes(&bx.probes, bx.static_bounds());
        assert!(!probe_sees_geometry(&bx, p[0].capture), "Box.gltf's default probe is inside the box");
    }
}
