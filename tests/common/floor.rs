//! The floor scene the probe tests share: a mirror quad under a camera
//! with one probe, and the f64 ray through a pixel to find what it shows.

use glam::{DVec3, Mat4, Vec2, Vec3, Vec4Swizzles};
use refllab::reflect::Probe;
use refllab::scene::{Aabb, Camera, Instance, Material, Projection, Scene, shapes};
use refllab::vk::{Context, ContextOptions};

pub fn ctx() -> Context {
    Context::new(&ContextOptions::default()).expect("lavapipe: apt-get install mesa-vulkan-drivers")
}

/// A floor quad under a camera, with one probe: every covered pixel's
/// lookup direction is known on the CPU from the ray through its centre.
pub fn floor_scene(offset: Vec3, bounds: Aabb, capture: Vec3) -> Scene {
    let mut s = refllab::load_scene(None).expect("room");
    s.materials = vec![Material { metallic_factor: 1.0, roughness_factor: 0.0, ..Material::default() }];
    s.textures.clear();
    s.images.clear();
    let floor = shapes::quad("floor", offset, Vec3::X * 4.0, Vec3::NEG_Z * 4.0, Vec2::ONE, 0);
    s.meshes = vec![floor];
    s.instances = vec![Instance { mesh: 0, world: Mat4::IDENTITY, mirrored: false, motion: None, node: "floor".into() }];
    let eye = offset + Vec3::new(0.3, 1.5, 3.0);
    s.camera = Camera {
        name: "test".into(),
        view: Mat4::look_at_rh(eye, offset + Vec3::new(0.0, 0.0, -1.0), Vec3::Y),
        projection: Projection::Perspective { yfov: 1.0, aspect: None, znear: 0.05, zfar: None },
    };
    s.probes = vec![Probe::new(Some("/nodes/test".into()), capture, bounds, Some(16))];
    s
}

/// The eye and the unit direction of the ray through pixel (x, y)'s centre,
/// in f64: an f32 inverse of a matrix holding 1e5 translations is itself
/// off by more than what is measured.
pub fn pixel_ray(scene: &Scene, w: u32, h: u32, x: u32, y: u32) -> (DVec3, DVec3) {
    let inv = (scene.camera.proj_matrix(w as f32 / h as f32).as_dmat4() * scene.camera.view.as_dmat4()).inverse();
    let eye = scene.camera.view.as_dmat4().inverse().w_axis.xyz();
    let ndc = DVec3::new((x as f64 + 0.5) / w as f64 * 2.0 - 1.0, 1.0 - (y as f64 + 0.5) / h as f64 * 2.0, 0.5);
    let far = inv * ndc.extend(1.0);
    (eye, (far.xyz() / far.w - eye).normalize())
}
