//! The scene as the truth sees it: world-space f64 triangles at one instant,
//! their vertex attributes, the BVH over them, and camera rays.
//!
//! Why f64 world space (not the GPU's anchor- and shading-origin-relative
//! f32): the truth must not share the renderer's precision limits, or a
//! scene far from the origin would be wrong in both and the error would
//! read as zero. So the scene's anchor (`Scene::anchor_for`) is added back
//! here, in f64, to vertices, the camera and (in `shade`) point lights. Dynamic
//! instances are placed with [`Instance::world_at`] at the frame's time,
//! like the forward pass draws them.

use glam::{DMat3, DMat4, DVec2, DVec3, DVec4};

use super::bvh::{Bvh, Hit, Tri};
use crate::scene::{AlphaMode, Scene};

/// One triangle's vertex attributes after its instance's transform.
#[derive(Clone, Debug)]
pub struct TriAttr {
    pub normal: [DVec3; 3],
    pub uv: [DVec2; 3],
    /// xyz world tangent, w the bitangent sign (0: no tangents).
    pub tangent: [DVec4; 3],
    pub color: [DVec4; 3],
    pub material: usize,
    /// The side the rasterizer calls front (winding, flipped for a mirroring transform).
    pub front: DVec3,
}

pub struct Geometry {
    pub tris: Vec<Tri>,
    pub attrs: Vec<TriAttr>,
    bvh: Bvh,
}

/// A surface point seen by a ray, before textures.
pub struct SurfaceHit {
    pub position: DVec3,
    /// Interpolated vertex normal, on the side the ray came from for a double-sided back face.
    pub normal: DVec3,
    pub uv: DVec2,
    pub tangent: DVec4,
    pub color: DVec4,
    pub material: usize,
    /// The ray met the face the rasterizer calls front.
    pub front: bool,
    /// Triangle edges and their UV deltas (the per-triangle equivalent of the shader's screen derivatives).
    pub edges: (DVec3, DVec3),
    pub duv: (DVec2, DVec2),
}

impl Geometry {
    /// Every instance of `scene` at time `t` seconds.
    pub fn new(scene: &Scene, t: f32) -> Geometry {
        let (mut tris, mut attrs) = (Vec::new(), Vec::new());
        for inst in &scene.instances {
            let mesh = &scene.meshes[inst.mesh];
            let m: DMat4 = DMat4::from_translation(scene.anchor) * inst.world_at(t).as_dmat4();
            let m3 = DMat3::from_mat4(m);
            let nm = m3.inverse().transpose();
            let mirrored = m3.determinant() < 0.0;
            for c in mesh.indices.chunks_exact(3) {
                let v = [c[0], c[1], c[2]].map(|i| mesh.vertices[i as usize]);
                let p = v.map(|v| m.transform_point3(DVec3::from(v.position.map(f64::from))));
                let winding = (p[1] - p[0]).cross(p[2] - p[0]);
                tris.push(p);
                attrs.push(TriAttr {
                    normal: v.map(|v| nm * DVec3::from(v.normal.map(f64::from))),
                    uv: v.map(|v| DVec2::from(v.uv.map(f64::from))),
                    tangent: v.map(|v| {
                        let t = v.tangent.map(f64::from);
                        (m3 * DVec3::new(t[0], t[1], t[2])).extend(t[3])
                    }),
                    color: v.map(|v| DVec4::from(v.color.map(f64::from))),
                    material: mesh.material,
                    front: if mirrored { -winding } else { winding },
                });
            }
        }
        let bvh = Bvh::build(&tris);
        Geometry { tris, attrs, bvh }
    }

    /// The nearest surface the rasterizer would draw along the ray: back
    /// faces of single-sided materials are culled and alpha-masked texels
    /// discarded, so the ray passes them (`alpha` gives a hit's base alpha).
    pub fn trace(&self, scene: &Scene, origin: DVec3, dir: DVec3, t_min: f64, alpha: impl Fn(&SurfaceHit) -> f64) -> Option<SurfaceHit> {
        let accept = |h: &Hit| {
            let a = &self.attrs[h.tri];
            let mat = scene.materials.get(a.material);
            let front = a.front.dot(dir) < 0.0;
            if !front && !mat.is_some_and(|m| m.double_sided) {
                return false;
            }
            match mat {
                Some(m) if m.alpha_mode == AlphaMode::Mask => alpha(&self.surface(h, dir)) >= f64::from(m.alpha_cutoff),
                _ => true,
            }
        };
        self.bvh.closest(&self.tris, origin, dir, t_min, f64::INFINITY, accept).map(|h| self.surface(&h, dir))
    }

    fn surface(&self, h: &Hit, dir: DVec3) -> SurfaceHit {
        let (a, p) = (&self.attrs[h.tri], &self.tris[h.tri]);
        let w = [1.0 - h.u - h.v, h.u, h.v];
        let lerp3 = |x: &[DVec3; 3]| x[0] * w[0] + x[1] * w[1] + x[2] * w[2];
        let lerp4 = |x: &[DVec4; 3]| x[0] * w[0] + x[1] * w[1] + x[2] * w[2];
        let front = a.front.dot(dir) < 0.0;
        let mut normal = lerp3(&a.normal).normalize_or(a.front.normalize_or_zero());
        if !front {
            normal = -normal;
        }
        SurfaceHit {
            position: lerp3(p),
            normal,
            uv: a.uv[0] * w[0] + a.uv[1] * w[1] + a.uv[2] * w[2],
            tangent: lerp4(&a.tangent),
            color: lerp4(&a.color),
            material: a.material,
            front,
            edges: (p[1] - p[0], p[2] - p[0]),
            duv: (a.uv[1] - a.uv[0], a.uv[2] - a.uv[0]),
        }
    }
}

/// Primary rays of a `width` × `height` image through pixel centres, as the
/// rasterizer samples them (no MSAA): row 0 is the top (NDC +Y up, naga's
/// convention), and each ray starts on the near plane, where the rasterizer
/// clips.
pub struct CameraRays {
    inv: DMat4,
    width: f64,
    height: f64,
}

impl CameraRays {
    pub fn new(scene: &Scene, width: u32, height: u32) -> CameraRays {
        let aspect = width as f32 / height as f32;
        let view = scene.camera.view.as_dmat4() * DMat4::from_translation(-scene.anchor);
        let vp = scene.camera.proj_matrix(aspect).as_dmat4() * view;
        CameraRays { inv: vp.inverse(), width: f64::from(width), height: f64::from(height) }
    }

    /// (origin on the near plane, unit direction) of pixel (x, y).
    pub fn ray(&self, x: u32, y: u32) -> (DVec3, DVec3) {
        let nx = (f64::from(x) + 0.5) / self.width * 2.0 - 1.0;
        let ny = 1.0 - (f64::from(y) + 0.5) / self.height * 2.0;
        // Reverse-Z: depth 1 is the near plane; 0.5 is beyond it for every projection.
        let near = self.inv.project_point3(DVec3::new(nx, ny, 1.0));
        let mid = self.inv.project_point3(DVec3::new(nx, ny, 0.5));
        (near, (mid - near).normalize())
    }
}
