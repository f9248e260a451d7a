//! The built-in room: the scene rendered when no glTF file is given.
//!
//! Why this scene: it is built to show what local (box-projected) cubemap
//! reflections fix, as in Arm's ReflLab demo. The room is a plain box, so a
//! probe whose box is [`room_bounds`] describes its walls exactly and the local
//! correction is exact there, while an infinite cubemap is visibly wrong.
//! - Every wall has its own colour and feature (a door on the far wall,
//!   windows on the left and back walls, panels vs bricks), so a reflection
//!   shows *which* wall it reflects; an infinite cubemap shows the right
//!   colours in the wrong places and the door slides as the camera moves.
//! - The polished floor and a chrome sphere are reflective at different
//!   distances from the probe centre, where the infinite cubemap's parallax
//!   error differs; pillars, boxes and a dado stripe give straight edges whose
//!   reflections must meet the objects they mirror.
//! - Windows and ceiling panels are emissive: bright, high-contrast shapes in
//!   any reflection.
//! - Exactly one object moves (a spinning, bobbing torus). It is left out of
//!   the static probe bake, so it exercises the dynamic-object path.
//!
//! Deterministic: no clock, no RNG, so golden images are reproducible.

use glam::{Mat4, Vec2, Vec3};

use super::shapes::{self, Facing};
use super::textures;
use super::{
    Aabb, Camera, ColorSpace, Image, Instance, Light, LightKind, Material, Mesh, Motion, Projection, SamplerDesc, Scene, Texture,
    TextureRef, Wrap,
};

/// The room's inner corners, in metres (Y up): the natural probe box.
pub const ROOM_MIN: Vec3 = Vec3::new(-5.0, 0.0, -6.0);
pub const ROOM_MAX: Vec3 = Vec3::new(5.0, 3.5, 6.0);

/// The room's bounds: what a local cubemap probe's box should be.
pub fn room_bounds() -> Aabb {
    Aabb { min: ROOM_MIN, max: ROOM_MAX }
}

/// Where the camera stands and looks (eye height 1.6 m near the back wall).
pub const CAMERA_EYE: Vec3 = Vec3::new(0.6, 1.6, 4.8);
pub const CAMERA_TARGET: Vec3 = Vec3::new(-0.2, 0.55, -2.0);

/// Large tiling images (walls, floor) and small ones (props, door, window):
/// about 5.3 MiB of RGBA8 in all.
const BIG: u32 = 512;
const SMALL: u32 = 256;

#[derive(Default)]
struct Builder {
    meshes: Vec<Mesh>,
    materials: Vec<Material>,
    images: Vec<Image>,
    textures: Vec<Texture>,
    instances: Vec<Instance>,
}

impl Builder {
    fn texture(&mut self, image: Image, color_space: ColorSpace, wrap: Wrap) -> usize {
        self.images.push(image);
        let sampler = SamplerDesc { wrap_u: wrap, wrap_v: wrap, ..SamplerDesc::default() };
        self.textures.push(Texture { image: self.images.len() - 1, color_space, sampler });
        self.textures.len() - 1
    }

    fn material(&mut self, m: Material) -> usize {
        self.materials.push(m);
        self.materials.len() - 1
    }

    fn mesh(&mut self, m: Mesh) -> usize {
        self.meshes.push(m);
        self.meshes.len() - 1
    }

    fn place(&mut self, mesh: usize, world: Mat4, node: &str, motion: Option<Motion>) {
        let mirrored = world.determinant() < 0.0;
        self.instances.push(Instance { mesh, world, mirrored, motion, node: format!("builtin:{node}") });
    }

    /// A mesh already in world space, drawn once.
    fn fixed(&mut self, m: Mesh, node: &str) {
        let i = self.mesh(m);
        self.place(i, Mat4::IDENTITY, node, None);
    }
}

fn tex(texture: usize) -> Option<TextureRef> {
    Some(TextureRef { texture, tex_coord: 0 })
}

/// A non-metal: the glTF default material is metallic, so say so explicitly.
fn dielectric(name: &str, color: [f32; 3], texture: Option<usize>, roughness: f32) -> Material {
    Material {
        name: name.to_string(),
        base_color_factor: [color[0], color[1], color[2], 1.0],
        base_color_texture: texture.and_then(tex),
        metallic_factor: 0.0,
        roughness_factor: roughness,
        ..Material::default()
    }
}

/// Emits `emissive` (linear, may exceed 1 as with KHR_materials_emissive_strength).
fn glowing(name: &str, texture: Option<usize>, emissive: [f32; 3]) -> Material {
    Material { emissive_factor: emissive, emissive_texture: texture.and_then(tex), ..dielectric(name, [1.0; 3], texture, 0.9) }
}

fn at(x: f32, y: f32, z: f32) -> Mat4 {
    Mat4::from_translation(Vec3::new(x, y, z))
}

fn at_turned(x: f32, y: f32, z: f32, degrees: f32) -> Mat4 {
    at(x, y, z) * Mat4::from_rotation_y(degrees.to_radians())
}

/// The built-in ReflLab-style room; see the module docs for why it looks so.
pub fn room() -> Scene {
    let mut b = Builder::default();
    let m = room_materials(&mut b);
    room_shell(&mut b, &m);
    room_props(&mut b, &m);

    let light = Light {
        kind: LightKind::Point { position: Vec3::new(0.0, 2.9, -0.5), range: None },
        color: Vec3::new(1.0, 0.9, 0.78),
        intensity: 30.0,
    };
    let camera = Camera {
        name: "builtin:camera".into(),
        view: Mat4::look_at_rh(CAMERA_EYE, CAMERA_TARGET, Vec3::Y),
        projection: Projection::Perspective { yfov: 60f32.to_radians(), aspect: None, znear: 0.05, zfar: None },
    };
    Scene {
        source: "builtin:room".into(),
        meshes: b.meshes,
        materials: b.materials,
        images: b.images,
        textures: b.textures,
        instances: b.instances,
        lights: vec![light],
        camera,
        probes: Vec::new(),
        warnings: Vec::new(),
        clock: super::Clock::default(),
        anchor: glam::DVec3::ZERO,
    }
}

/// The room's materials (factors linear), over its procedural textures.
struct RoomMaterials {
    far: usize,
    back: usize,
    left: usize,
    right: usize,
    ceiling: usize,
    floor: usize,
    rail: usize,
    door: usize,
    window: usize,
    panel: usize,
    pillar: usize,
    crate_wood: usize,
    cabinet: usize,
    bench: usize,
    pedestal: usize,
    chrome: usize,
    torus: usize,
}

fn room_materials(b: &mut Builder) -> RoomMaterials {
    use ColorSpace::{Linear, Srgb};
    // Images: neutral wall albedos tinted per wall by the material factor.
    let (brick_albedo, brick_normal) = textures::bricks(BIG);
    let bricks = b.texture(brick_albedo, Srgb, Wrap::Repeat);
    let bricks_n = b.texture(brick_normal, Linear, Wrap::Repeat);
    let panels = b.texture(textures::panels(BIG), Srgb, Wrap::Repeat);
    let floor_tex = b.texture(textures::floor_tiles(BIG), Srgb, Wrap::Repeat);
    let ceiling_tex = b.texture(textures::ceiling_tiles(SMALL), Srgb, Wrap::Repeat);
    let wood = b.texture(textures::wood(SMALL), Srgb, Wrap::Repeat);
    let concrete = b.texture(textures::concrete(SMALL), Srgb, Wrap::Repeat);
    let window_tex = b.texture(textures::window(SMALL), Srgb, Wrap::ClampToEdge);
    let door_tex = b.texture(textures::door(SMALL), Srgb, Wrap::ClampToEdge);

    // Materials (factors linear).
    let brick = |name: &str, tint: [f32; 3]| Material {
        normal_texture: tex(bricks_n),
        normal_scale: 1.0,
        ..dielectric(name, tint, Some(bricks), 0.85)
    };
    let m_far = b.material(brick("wall_far_red_brick", [0.8, 0.32, 0.24]));
    let m_back = b.material(brick("wall_back_ochre_brick", [0.9, 0.7, 0.3]));
    let m_left = b.material(dielectric("wall_left_blue_panels", [0.32, 0.48, 0.85], Some(panels), 0.6));
    let m_right = b.material(dielectric("wall_right_green_panels", [0.38, 0.72, 0.42], Some(panels), 0.6));
    let m_ceiling = b.material(dielectric("ceiling_tiles", [1.0; 3], Some(ceiling_tex), 0.9));
    let m_floor = b.material(Material { reflection: Some(1.0), ..dielectric("floor_polished_tiles", [1.0; 3], Some(floor_tex), 0.04) });
    let m_rail = b.material(dielectric("dado_rail_cream", [0.85, 0.8, 0.65], None, 0.4));
    let m_door = b.material(dielectric("door_stained_wood", [1.0; 3], Some(door_tex), 0.5));
    let m_window = b.material(glowing("window_daylight", Some(window_tex), [2.5; 3]));
    let m_panel = b.material(glowing("ceiling_light_panel", None, [4.0, 3.8, 3.4]));
    let m_pillar = b.material(dielectric("pillar_concrete", [1.0; 3], Some(concrete), 0.8));
    let m_crate = b.material(dielectric("crate_wood", [0.55, 0.33, 0.16], Some(wood), 0.7));
    let m_cabinet = b.material(dielectric("cabinet_painted_blue", [0.2, 0.35, 0.9], Some(wood), 0.45));
    let m_bench = b.material(dielectric("bench_painted_purple", [0.55, 0.22, 0.7], Some(wood), 0.45));
    let m_pedestal = b.material(dielectric("pedestal_polished_stone", [0.95; 3], Some(concrete), 0.3));
    let m_chrome = b.material(Material {
        metallic_factor: 1.0,
        roughness_factor: 0.05,
        reflection: Some(1.0),
        ..dielectric("chrome_mirror", [0.95, 0.95, 0.95], None, 0.05)
    });
    let m_torus = b.material(dielectric("torus_dynamic_orange", [1.0, 0.35, 0.05], None, 0.3));

    RoomMaterials {
        far: m_far,
        back: m_back,
        left: m_left,
        right: m_right,
        ceiling: m_ceiling,
        floor: m_floor,
        rail: m_rail,
        door: m_door,
        window: m_window,
        panel: m_panel,
        pillar: m_pillar,
        crate_wood: m_crate,
        cabinet: m_cabinet,
        bench: m_bench,
        pedestal: m_pedestal,
        chrome: m_chrome,
        torus: m_torus,
    }
}

/// The shell: inward-facing quads exactly on the room's bounds, and the
/// wall features just inside them.
fn room_shell(b: &mut Builder, m: &RoomMaterials) {
    // The shell: inward-facing quads exactly on the room's bounds. For each,
    // `hu` is "right" and `hv` "up" seen from inside, so hu × hv points in.
    let (lo, hi) = (ROOM_MIN, ROOM_MAX);
    let (c, half) = (room_bounds().center(), room_bounds().extent() * 0.5);
    let (hx, hy, hz) = (Vec3::X * half.x, Vec3::Y * half.y, Vec3::Z * half.z);
    let brick_tile = Vec2::splat(1.2);
    let panel_tile = Vec2::new(1.2, (hi.y - lo.y) / 3.0); // three panels floor to ceiling
    let shell = [
        ("floor", Vec3::new(c.x, lo.y, c.z), hx, -hz, Vec2::ONE, m.floor), // 0.5 m tiles
        ("ceiling", Vec3::new(c.x, hi.y, c.z), hx, hz, Vec2::splat(1.2), m.ceiling),
        ("wall_far", Vec3::new(c.x, c.y, lo.z), hx, hy, brick_tile, m.far),
        ("wall_back", Vec3::new(c.x, c.y, hi.z), -hx, hy, brick_tile, m.back),
        ("wall_left", Vec3::new(lo.x, c.y, c.z), -hz, hy, panel_tile, m.left),
        ("wall_right", Vec3::new(hi.x, c.y, c.z), hz, hy, panel_tile, m.right),
    ];
    for (node, center, hu, hv, tile, m) in shell {
        // Subdivided once: eight triangles (24 indices) keep each wall above
        // Arm's small-draw threshold (10 indices), and no more, because every
        // internal edge is shaded twice where it crosses a block (4×4 on
        // llvmpipe, 2×2 quads on a GPU): two levels cost 2.9% more
        // instructions per frame and about 3% of the `off` frame on lavapipe
        // (README, 2026-12-25), for the same picture.
        b.fixed(shapes::subdivide(shapes::quad(node, center, hu, hv, tile, m), 1), node);
    }

    // Wall features, a few millimetres inside the walls (reverse-Z keeps them apart).
    let in_from = |center: Vec3, hu: Vec3, hv: Vec3, by: f32| center + hu.cross(hv).normalize() * by;
    let rail_y = 1.025;
    let rails: Vec<Mesh> = shell[2..]
        .iter()
        .map(|&(node, center, hu, hv, _, _)| {
            let c = in_from(Vec3::new(center.x, rail_y, center.z), hu, hv, 0.005);
            shapes::quad(node, c, hu, hv.normalize() * 0.075, Vec2::ONE, m.rail)
        })
        .collect();
    b.fixed(shapes::merge("dado_rail", &rails, m.rail), "dado_rail");
    let door = Vec3::new(2.6, 1.05, lo.z + 0.015);
    b.fixed(shapes::subdivide(shapes::quad("door", door, Vec3::X * 0.5, Vec3::Y * 1.05, Vec2::new(1.0, 2.1), m.door), 1), "door");
    let side_window = b.mesh(shapes::quad("window_side", Vec3::ZERO, -Vec3::Z * 0.7, Vec3::Y * 0.6, Vec2::new(1.4, 1.2), m.window));
    for (i, z) in [-1.5f32, 2.8].into_iter().enumerate() {
        b.place(side_window, at(lo.x + 0.01, 1.8, z), &format!("window_left_{i}"), None);
    }
    let back_window = Vec3::new(-1.5, 1.8, hi.z - 0.01);
    let back = shapes::quad("window_back", back_window, -Vec3::X * 0.8, Vec3::Y * 0.7, Vec2::new(1.6, 1.4), m.window);
    b.fixed(back, "window_back");
    let panel = b.mesh(shapes::quad("light_panel", Vec3::ZERO, Vec3::X * 0.6, Vec3::Z * 0.3, Vec2::ONE, m.panel));
    for (i, z) in [-3.0f32, 2.0].into_iter().enumerate() {
        b.place(panel, at(0.0, hi.y - 0.01, z), &format!("ceiling_light_{i}"), None);
    }
}

/// What stands in the room: pillars, boxes, the chrome sphere on its
/// pedestal and the one dynamic object.
fn room_props(b: &mut Builder, m: &RoomMaterials) {
    // Floor-to-ceiling pillars: two round at the far end, two square nearer.
    let pillar_h = (ROOM_MAX.y - ROOM_MIN.y) * 0.5;
    let round = b.mesh(shapes::cylinder("pillar_round", 0.3, pillar_h, 32, 1.2, m.pillar));
    let square = b.mesh(shapes::cuboid("pillar_square", Vec3::new(0.25, pillar_h, 0.25), 1.2, Facing::Outward, m.pillar));
    for (i, (mesh, x, z)) in [(round, -2.8, -3.5), (round, 2.8, -3.5), (square, -2.8, 0.5), (square, 2.8, 0.5)].into_iter().enumerate() {
        b.place(mesh, at(x, pillar_h, z), &format!("pillar_{i}"), None);
    }

    // Boxes of different sizes and colours, each resting on the floor.
    let boxes = [
        ("crate", Vec3::splat(0.4), (-1.9, -0.6, 20.0), m.crate_wood),
        ("cabinet", Vec3::new(0.35, 0.7, 0.3), (3.9, -5.0, -10.0), m.cabinet),
        ("bench", Vec3::new(0.8, 0.22, 0.35), (1.7, 1.9, 30.0), m.bench),
    ];
    for (node, half, (x, z, deg), m) in boxes {
        let i = b.mesh(shapes::cuboid(node, half, 0.6, Facing::Outward, m));
        b.place(i, at_turned(x, half.y, z, deg), node, None);
    }

    // The mirror-like prop: a chrome sphere on a stone pedestal.
    let pedestal = b.mesh(shapes::cylinder("pedestal", 0.3, 0.45, 32, 0.6, m.pedestal));
    b.place(pedestal, at(-1.0, 0.45, -2.6), "pedestal", None);
    let sphere = b.mesh(shapes::uv_sphere("chrome_sphere", 0.4, 48, 24, m.chrome));
    b.place(sphere, at(-1.0, 1.3, -2.6), "chrome_sphere", None);

    // The one dynamic object: a ring standing upright (axis along Z), so
    // spinning about +Y tumbles it like a coin instead of turning it in place.
    let mut ring = shapes::torus("torus", 0.45, 0.12, 48, 16, m.torus);
    shapes::transform(&mut ring, Mat4::from_rotation_x(90f32.to_radians()));
    let ring = b.mesh(ring);
    let spin = Motion::SpinBob { speed: 0.8, amplitude: 0.15, bob_hz: 0.5 };
    b.place(ring, at(0.7, 1.25, -1.0), "torus_dynamic", Some(spin));
}

#[cfg(test)]
#[path = "builtin_tests.rs"]
mod tests;
