//! The box room the truth and accuracy tests share: six quads exactly on the
//! default probe's box, five flat emissive walls that reflect nothing
//! themselves, and a white mirror floor, so what the floor must show is
//! known from geometry alone and the box projection is exact for it.

use glam::{Mat4, Vec2, Vec3};
use refllab::scene::{Camera, Instance, Material, Projection, Scene, shapes};

pub const MIN: Vec3 = Vec3::new(-5.0, 0.0, -6.0);
pub const MAX: Vec3 = Vec3::new(5.0, 3.0, 6.0);

/// The room with `colours` (emissive, linear) on the faces in the order +X, −X, +Y (ceiling), −Y (the floor,
/// which is a mirror: its colour is unused), +Z, −Z, seen from `eye` towards `target`.
pub fn box_room(colours: [[f32; 3]; 6], eye: Vec3, target: Vec3) -> Scene {
    let mut s = refllab::load_scene(None).expect("room");
    s.textures.clear();
    s.images.clear();
    s.lights.clear();
    let emissive = |c: [f32; 3]| Material {
        base_color_factor: [0.0, 0.0, 0.0, 1.0],
        emissive_factor: c,
        roughness_factor: 1.0,
        metallic_factor: 0.0,
        reflection: Some(0.0),
        double_sided: true,
        ..Material::default()
    };
    s.materials = colours.iter().map(|&c| emissive(c)).collect();
    s.materials[3] = Material { metallic_factor: 1.0, roughness_factor: 0.0, double_sided: true, ..Material::default() };
    let (c, h) = ((MIN + MAX) * 0.5, (MAX - MIN) * 0.5);
    // (centre, u, v) with u × v pointing into the room.
    let faces = [
        (Vec3::new(MAX.x, c.y, c.z), Vec3::Z * h.z, Vec3::Y * h.y),
        (Vec3::new(MIN.x, c.y, c.z), Vec3::NEG_Z * h.z, Vec3::Y * h.y),
        (Vec3::new(c.x, MAX.y, c.z), Vec3::X * h.x, Vec3::Z * h.z),
        (Vec3::new(c.x, MIN.y, c.z), Vec3::X * h.x, Vec3::NEG_Z * h.z),
        (Vec3::new(c.x, c.y, MAX.z), Vec3::NEG_X * h.x, Vec3::Y * h.y),
        (Vec3::new(c.x, c.y, MIN.z), Vec3::X * h.x, Vec3::Y * h.y),
    ];
    s.meshes = faces.iter().enumerate().map(|(i, &(o, u, v))| shapes::quad(&format!("face {i}"), o, u, v, Vec2::ONE, i)).collect();
    s.instances =
        (0..6).map(|i| Instance { mesh: i, world: Mat4::IDENTITY, mirrored: false, motion: None, node: format!("face {i}") }).collect();
    s.camera = Camera {
        name: "test".into(),
        view: Mat4::look_at_rh(eye, target, Vec3::Y),
        projection: Projection::Perspective { yfov: 1.2, aspect: None, znear: 0.05, zfar: None },
    };
    s.probes.clear();
    s
}
