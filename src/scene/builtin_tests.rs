//! The built-in room's layout claims: what the README and the goldens rely on.

use super::*;
use crate::scene::shapes::tests::check_mesh;
use glam::Vec4;
use std::sync::OnceLock;

fn scene() -> &'static Scene {
    static SCENE: OnceLock<Scene> = OnceLock::new();
    SCENE.get_or_init(room)
}

fn instance<'a>(s: &'a Scene, node: &str) -> &'a Instance {
    let node = format!("builtin:{node}");
    s.instances.iter().find(|i| i.node == node).unwrap_or_else(|| panic!("no instance {node}"))
}

fn material_of<'a>(s: &'a Scene, i: &Instance) -> &'a Material {
    &s.materials[s.meshes[i.mesh].material]
}

fn ndc(s: &Scene, p: Vec3) -> Vec3 {
    let clip: Vec4 = s.camera.view_proj(16.0 / 9.0) * p.extend(1.0);
    assert!(clip.w > 0.0, "{p} is behind the camera");
    clip.truncate() / clip.w
}

fn inside(b: Aabb, p: Vec3, margin: f32) -> bool {
    p.cmpge(b.min + margin).all() && p.cmple(b.max - margin).all()
}

fn overlap(a: Aabb, b: Aabb) -> bool {
    let e = 1e-3; // touching (sphere on pedestal) is not overlapping
    (a.min + e).cmplt(b.max).all() && (b.min + e).cmplt(a.max).all()
}

/// Node prefixes of the room's surfaces and what hangs on them.
const SHELL: &[&str] = &["floor", "ceiling", "wall_", "dado_rail", "door", "window_"];

fn is_shell(i: &Instance) -> bool {
    SHELL.iter().any(|p| i.node.starts_with(&format!("builtin:{p}")))
}

#[test]
fn exactly_one_dynamic_instance() {
    let s = scene();
    let dynamic: Vec<_> = s.instances.iter().filter(|i| i.is_dynamic()).collect();
    assert_eq!(dynamic.len(), 1);
    assert_eq!(dynamic[0].node, "builtin:torus_dynamic");
    assert!(s.has_dynamic());
}

#[test]
fn every_index_is_valid_and_meshes_follow_conventions() {
    let s = scene();
    for i in &s.instances {
        assert!(i.mesh < s.meshes.len(), "{}", i.node);
    }
    for m in &s.meshes {
        assert!(m.material < s.materials.len(), "{}", m.name);
        check_mesh(m);
    }
    for m in &s.materials {
        for r in [m.base_color_texture, m.metallic_roughness_texture, m.normal_texture, m.occlusion_texture, m.emissive_texture]
            .into_iter()
            .flatten()
        {
            assert!(r.texture < s.textures.len() && r.tex_coord == 0, "{}", m.name);
        }
        // Colour data is sRGB, normal maps are linear.
        for r in [m.base_color_texture, m.emissive_texture].into_iter().flatten() {
            assert_eq!(s.textures[r.texture].color_space, ColorSpace::Srgb, "{}", m.name);
        }
        if let Some(r) = m.normal_texture {
            assert_eq!(s.textures[r.texture].color_space, ColorSpace::Linear, "{}", m.name);
        }
    }
    for t in &s.textures {
        assert!(t.image < s.images.len());
        assert_eq!(t.sampler.mipmap, Some(crate::scene::Filter::Linear));
    }
}

#[test]
fn names_and_handedness() {
    let s = scene();
    assert_eq!(s.source, "builtin:room");
    assert!(s.warnings.is_empty());
    for i in &s.instances {
        assert!(i.node.starts_with("builtin:") && i.node.len() > 8);
        assert!(!i.mirrored && i.world.determinant() > 0.0, "{}", i.node);
    }
    let mut names: Vec<_> = s.materials.iter().map(|m| m.name.as_str()).collect();
    assert!(names.iter().all(|n| !n.is_empty() && *n != "default"));
    names.sort_unstable();
    names.dedup();
    assert_eq!(names.len(), s.materials.len(), "material names are unique");
}

#[test]
fn camera_is_inside_and_sees_the_floor_and_the_props() {
    let s = scene();
    let eye = s.camera.position();
    assert!(inside(room_bounds(), eye, 0.5), "camera at {eye}");
    assert!((eye.y - 1.6).abs() < 0.05);
    assert!(matches!(s.camera.projection, Projection::Perspective { zfar: None, .. }));
    let floor_centre = Vec3::new(room_bounds().center().x, ROOM_MIN.y, room_bounds().center().z);
    let torus = instance(s, "torus_dynamic").world.w_axis.truncate();
    let sphere = instance(s, "chrome_sphere").world.w_axis.truncate();
    for p in [floor_centre, torus, sphere, Vec3::new(0.0, 1.75, ROOM_MIN.z)] {
        let n = ndc(s, p);
        assert!(n.x.abs() < 1.0 && n.y.abs() < 1.0 && n.z > 0.0 && n.z <= 1.0, "{p} projects to {n}");
    }
    // Looking slightly down, towards the far wall (-Z).
    let forward = -s.camera.view.inverse().z_axis.truncate();
    assert!(forward.z < -0.9 && forward.y < 0.0 && forward.y > -0.3, "forward {forward}");
    // Both side walls are in view at 16:9, down near the far wall.
    for x in [ROOM_MIN.x, ROOM_MAX.x] {
        let n = ndc(s, Vec3::new(x, 1.0, ROOM_MIN.z + 0.5));
        assert!(n.x.abs() < 1.0 && n.y.abs() < 1.0, "side wall at x={x}: {n}");
    }
}

#[test]
fn shell_faces_into_the_room() {
    let s = scene();
    let c = room_bounds().center();
    let shell: Vec<_> = s.instances.iter().filter(|i| is_shell(i)).collect();
    assert_eq!(shell.iter().filter(|i| i.node.starts_with("builtin:wall_")).count(), 4);
    for i in shell {
        let normal_m = i.world.inverse().transpose();
        for v in &s.meshes[i.mesh].vertices {
            let p = i.world.transform_point3(Vec3::from(v.position));
            let n = normal_m.transform_vector3(Vec3::from(v.normal));
            assert!(n.dot(c - p) > 0.0, "{} faces out at {p}", i.node);
        }
    }
}

#[test]
fn shell_faces_are_above_arms_small_draw_size_and_no_finer() {
    // Arm's best-practices check counts draws of at most 10 indices; each
    // subdivision level past that adds internal edges that are shaded twice
    // (see room_shell). One level: 8 triangles, 24 indices.
    let s = scene();
    for node in ["floor", "ceiling", "wall_far", "wall_back", "wall_left", "wall_right"] {
        let indices = s.meshes[instance(s, node).mesh].indices.len();
        assert_eq!(indices, 24, "{node}: {indices} indices");
    }
}

#[test]
fn floor_is_glossy_and_reflective() {
    let s = scene();
    let m = material_of(s, instance(s, "floor"));
    assert!(m.roughness_factor < 0.3 && m.metallic_factor == 0.0);
    assert!(matches!(m.reflection, Some(r) if r > 0.0 && r <= 1.0));
    assert!(m.base_color_texture.is_some());
}

#[test]
fn a_static_mirror_prop_exists() {
    let s = scene();
    let mirror = s.instances.iter().find(|i| {
        let m = material_of(s, i);
        !i.is_dynamic() && !is_shell(i) && m.metallic_factor == 1.0 && m.roughness_factor <= 0.1 && m.reflection == Some(1.0)
    });
    assert!(mirror.is_some());
}

#[test]
fn static_bounds_are_the_room() {
    let s = scene();
    let b = s.static_bounds();
    assert!(b.min.abs_diff_eq(ROOM_MIN, 1e-5) && b.max.abs_diff_eq(ROOM_MAX, 1e-5), "{b:?}");
    assert!(s.bounds().min.abs_diff_eq(ROOM_MIN, 1e-5) && s.bounds().max.abs_diff_eq(ROOM_MAX, 1e-5));
}

#[test]
fn props_rest_inside_without_overlapping() {
    let s = scene();
    let props: Vec<_> = s.instances.iter().filter(|i| !is_shell(i)).collect();
    assert!(props.len() >= 10);
    let bound = |i: &Instance, t: f32| s.meshes[i.mesh].bounds.transformed(i.world_at(t));
    for (k, a) in props.iter().enumerate() {
        for b in &props[k + 1..] {
            // The dynamic one is checked along its whole motion.
            for t in (0..40).map(|n| n as f32 * 0.1) {
                let (ba, bb) = (bound(a, t), bound(b, t));
                assert!(!overlap(ba, bb), "{} overlaps {} at t={t}", a.node, b.node);
                assert!(inside(room_bounds(), ba.min, -1e-5) && inside(room_bounds(), ba.max, -1e-5), "{}", a.node);
                if !a.is_dynamic() && !b.is_dynamic() {
                    break;
                }
            }
        }
    }
    // Static props stand on something: the floor or the pedestal.
    for p in props.iter().filter(|p| !p.is_dynamic()) {
        let y = bound(p, 0.0).min.y;
        assert!(y.abs() < 1e-4 || (y - 0.9).abs() < 1e-4, "{} floats at {y}", p.node);
    }
    let ring = instance(s, "torus_dynamic");
    assert!((0..40).all(|n| bound(ring, n as f32 * 0.1).min.y > 0.2));
}

#[test]
fn one_point_light_under_the_ceiling() {
    let s = scene();
    assert_eq!(s.lights.len(), 1);
    let LightKind::Point { position, range: None } = s.lights[0].kind else { panic!("not a point light") };
    assert!(inside(room_bounds(), position, 0.2) && position.y > 2.5);
    assert!((30.0..=60.0).contains(&s.lights[0].intensity));
    assert!(s.materials.iter().any(|m| m.emissive_factor.iter().any(|&e| e > 1.0)));
}

#[test]
fn images_are_power_of_two_rgba8_and_modest() {
    let s = scene();
    let mut total = 0;
    for img in &s.images {
        assert!(img.width.is_power_of_two() && img.height.is_power_of_two(), "{}", img.name);
        assert!(img.width >= 256 && img.width <= 512, "{}", img.name);
        assert_eq!(img.rgba8.len(), (img.width * img.height * 4) as usize, "{}", img.name);
        total += img.rgba8.len();
    }
    assert!(total < 8 << 20, "{total} bytes of images");
}

#[test]
fn deterministic() {
    let (a, b) = (room(), room());
    assert_eq!(a.images, b.images);
    assert_eq!(a.materials, b.materials);
    assert_eq!(a.instances, b.instances);
    assert_eq!(a.meshes.len(), b.meshes.len());
    for (x, y) in a.meshes.iter().zip(&b.meshes) {
        assert_eq!((&x.vertices, &x.indices, x.bounds), (&y.vertices, &y.indices, y.bounds));
    }
}
