//! Planar reflectors and the mirrored camera that renders dynamic objects
//! into them (the runtime half of Arm's "combine dynamic reflections with
//! the static local cubemap").
//!
//! Why a planar pass for flat mirrors and not the cube: a floor's reflection
//! of an object standing on it is exact with a camera mirrored about the
//! floor's plane, at the cost of one extra pass of only the dynamic objects;
//! the cube (captured at one point) would misplace it. The pass's image is
//! sampled in screen space by the reflector, because for points on the plane
//! the mirrored camera's projection equals the real camera's.
//!
//! Three pieces, all plain CPU math tested here:
//! - **Detection** ([`find_reflectors`]): a static primitive is a planar
//!   reflector when every vertex lies within [`PLANE_TOLERANCE`] (relative
//!   to its size) of one plane and its material reflects (roughness at most
//!   [`MAX_ROUGHNESS`] and a non-zero reflection amount), or when its glTF
//!   primitive declares it (`extras.refllab.planar: true`, `Mesh::planar`):
//!   then the plane is fitted through its centre along its area-weighted
//!   normal, and any roughness goes. Static batching (`scene::batch`) leaves
//!   reflectors alone, since a merged mesh is no longer flat.
//! - **The mirrored camera** ([`mirror`]): view × reflection about the plane;
//!   the reflection has determinant −1, so the pass flips the winding.
//! - **The oblique near plane** ([`oblique_reverse_z`], Lengyel, "Oblique
//!   View Frustum Depth Projection and Clipping", 2005): the projection's
//!   near plane is replaced by the reflector's plane, so nothing below the
//!   floor leaks into its reflection, with no clip distance or discard in the
//!   shader. refllab is reverse-Z with Vulkan's 0..w clip range, so the near
//!   plane is `w − z ≥ 0` (depth 1) and the far plane `z ≥ 0`: the third row
//!   becomes `row4 − a·C`, with `a` chosen so that the new far plane passes
//!   through the frustum's far corner on the plane's side (the infinite
//!   projection's corner is a direction), which keeps every point of the
//!   original frustum that lies on the kept side.

use glam::{Mat4, Vec3, Vec4};

use crate::scene::{Aabb, Scene};

/// Vertices may stray this far from the plane, as a fraction of the
/// primitive's largest extent.
pub const PLANE_TOLERANCE: f32 = 1e-4;

/// Rougher than this and a surface's reflection is a blur the cube already
/// gives: no planar pass.
pub const MAX_ROUGHNESS: f32 = 0.6;

/// A plane `n·p + d = 0`, `n` unit length, pointing to the side that is
/// reflected (the reflector's front).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plane {
    pub normal: Vec3,
    pub d: f32,
}

impl Plane {
    pub fn through(point: Vec3, normal: Vec3) -> Plane {
        let n = normal.normalize();
        Plane { normal: n, d: -n.dot(point) }
    }
    pub fn distance(&self, p: Vec3) -> f32 {
        self.normal.dot(p) + self.d
    }
    pub fn as_vec4(&self) -> Vec4 {
        self.normal.extend(self.d)
    }
    /// The same plane for points relative to `origin` (p − origin).
    pub fn relative(&self, origin: Vec3) -> Plane {
        Plane { normal: self.normal, d: self.d + self.normal.dot(origin) }
    }
}

/// One planar reflector of a scene.
#[derive(Clone, Debug, PartialEq)]
pub struct Reflector {
    pub instance: usize,
    pub plane: Plane,
    /// World bounds, for the in-view test.
    pub bounds: Aabb,
    pub roughness: f32,
    /// Its material scales the roughness per pixel ([`per_pixel_roughness`]).
    pub per_pixel_roughness: bool,
}

/// Whether `instance`'s material reflects enough for a dynamic reflection
/// (the planar pass, or the dynamic cube): its roughness if so.
pub fn reflective(scene: &Scene, instance: usize) -> Option<f32> {
    let mesh = &scene.meshes[scene.instances[instance].mesh];
    let m = &scene.materials[mesh.material];
    // Declared planar (`Mesh::planar`): the author asked for the pass at any roughness.
    let rough_ok = mesh.planar || m.roughness_factor <= MAX_ROUGHNESS;
    (rough_ok && m.reflection.unwrap_or(1.0) > 0.0).then_some(m.roughness_factor)
}

/// Whether `instance`'s material varies its roughness per pixel (a
/// metallic-roughness texture): its dynamic lookups then take the
/// fractional LOD (mesh.wgsl's `dynamic_lod`).
pub fn per_pixel_roughness(scene: &Scene, instance: usize) -> bool {
    let mesh = &scene.meshes[scene.instances[instance].mesh];
    scene.materials[mesh.material].metallic_roughness_texture.is_some()
}

/// The plane through every vertex of `instance` at rest, if there is one:
/// fitted from the area-weighted normal, facing the glTF front side.
pub fn plane_of(scene: &Scene, instance: usize) -> Option<(Plane, Aabb)> {
    let inst = &scene.instances[instance];
    let mesh = &scene.meshes[inst.mesh];
    if mesh.indices.is_empty() {
        return None;
    }
    let world = inst.world;
    let points: Vec<Vec3> = mesh.vertices.iter().map(|v| world.transform_point3(Vec3::from(v.position))).collect();
    let bounds = Aabb::from_points(points.iter().copied());
    let size = bounds.extent().max_element();
    let facing = mesh.facing(world);
    if size <= 0.0 || facing.length() <= 1e-12 * size * size {
        return None;
    }
    let plane = Plane::through(bounds.center(), facing);
    let tol = PLANE_TOLERANCE * size;
    // A declared reflector takes the fitted plane however far its vertices stray.
    (mesh.planar || points.iter().all(|p| plane.distance(*p).abs() <= tol)).then_some((plane, bounds))
}

/// Whether static instance `i` is a planar reflector (see [`find_reflectors`]).
pub fn is_reflector(scene: &Scene, i: usize) -> bool {
    !scene.instances[i].is_dynamic() && reflective(scene, i).is_some() && plane_of(scene, i).is_some()
}

/// Every static, reflective, flat primitive of `scene` (dynamic objects are
/// what the pass draws, never a mirror).
pub fn find_reflectors(scene: &Scene) -> Vec<Reflector> {
    (0..scene.instances.len())
        .filter(|&i| !scene.instances[i].is_dynamic())
        .filter_map(|i| {
            let roughness = reflective(scene, i)?;
            let (plane, bounds) = plane_of(scene, i)?;
            Some(Reflector { instance: i, plane, bounds, roughness, per_pixel_roughness: per_pixel_roughness(scene, i) })
        })
        .collect()
}

/// The reflection about `plane`: a point goes to its mirror image.
pub fn reflection(plane: &Plane) -> Mat4 {
    let n = plane.normal;
    let d = plane.d;
    Mat4::from_cols(
        Vec4::new(1.0 - 2.0 * n.x * n.x, -2.0 * n.y * n.x, -2.0 * n.z * n.x, 0.0),
        Vec4::new(-2.0 * n.x * n.y, 1.0 - 2.0 * n.y * n.y, -2.0 * n.z * n.y, 0.0),
        Vec4::new(-2.0 * n.x * n.z, -2.0 * n.y * n.z, 1.0 - 2.0 * n.z * n.z, 0.0),
        Vec4::new(-2.0 * d * n.x, -2.0 * d * n.y, -2.0 * d * n.z, 1.0),
    )
}

/// Whether a camera at `eye` sees the reflector's front: a reflector seen
/// edge-on (within `min_distance` of its plane) or from behind gets no pass.
pub fn faces(plane: &Plane, eye: Vec3, min_distance: f32) -> bool {
    plane.distance(eye) > min_distance
}

/// A reverse-Z perspective `proj` whose near plane is `clip` (a plane in
/// view space as (n, d), the kept side positive). See the module docs.
pub fn oblique_reverse_z(proj: Mat4, clip: Vec4) -> Mat4 {
    let mut rows = proj.transpose();
    let (tx, ty) = (1.0 / proj.x_axis.x.abs(), 1.0 / proj.y_axis.y.abs());
    // The far corner direction (view space, z = -1) furthest onto the kept side.
    let reach = clip.x.abs() * tx + clip.y.abs() * ty - clip.z;
    // A plane facing away from the whole frustum keeps nothing anyway.
    let a = if reach > 1e-6 { 1.0 / reach } else { 1.0 };
    rows.z_axis = rows.w_axis - a * clip;
    rows.transpose()
}

/// The mirrored camera of one reflector: view-projection relative to
/// `origin` (clipped at the plane), and the eye position relative to it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MirroredCamera {
    pub view_proj: Mat4,
    pub eye: Vec3,
}

/// Mirror `view` (relative to `origin`, world → view) and `proj` about
/// `plane` (world space).
pub fn mirror(view: Mat4, proj: Mat4, plane: &Plane, origin: Vec3) -> MirroredCamera {
    let rel = plane.relative(origin);
    let r = reflection(&rel);
    let view_m = view * r;
    // The plane in the mirrored view's space: planes transform by the inverse transpose.
    let clip = view_m.inverse().transpose() * rel.as_vec4();
    let eye_rel = view.inverse().w_axis.truncate();
    MirroredCamera { view_proj: oblique_reverse_z(proj, clip) * view_m, eye: r.transform_point3(eye_rel) }
}

#[cfg(test)]
#[path = "planar_tests.rs"]
mod tests;
