//! Cameras: glTF perspective and orthographic projections, and framing.
//!
//! Depth convention: **reverse-Z** (near plane → depth 1, far plane or
//! infinity → depth 0) with a GREATER depth test and clear value 0. Float
//! depth keeps most of its precision near 0, so reversing spends it on far
//! geometry; this matters for scenes far from the origin and for huge probe
//! boxes. Clip space is Vulkan's depth range [0, 1] with +Y up in NDC: the
//! shaders are WGSL and naga's SPIR-V writer flips Y (ADJUST_COORDINATE_SPACE),
//! so one convention holds for the whole project.

use glam::{Mat4, Vec3};

use super::Aabb;

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Projection {
    /// `aspect: None` means "use the render target's aspect" (glTF: undefined
    /// aspectRatio). `zfar: None` is an infinite far plane.
    Perspective { yfov: f32, aspect: Option<f32>, znear: f32, zfar: Option<f32> },
    /// Half-widths of the view volume, glTF `xmag`/`ymag`.
    Orthographic { xmag: f32, ymag: f32, znear: f32, zfar: f32 },
}

#[derive(Clone, Debug, PartialEq)]
pub struct Camera {
    pub name: String,
    /// World-to-view (the inverse of the camera node's world matrix).
    pub view: Mat4,
    pub projection: Projection,
}

impl Camera {
    /// Camera position in world space.
    pub fn position(&self) -> Vec3 {
        self.view.inverse().w_axis.truncate()
    }

    /// View-to-clip for a target of aspect `target_aspect` (width / height),
    /// reverse-Z. The render target's aspect always wins for perspective
    /// cameras so pixels stay square; glTF's aspectRatio only matters when it
    /// is the target's.
    pub fn proj_matrix(&self, target_aspect: f32) -> Mat4 {
        match self.projection {
            Projection::Perspective { yfov, znear, zfar, .. } => match zfar {
                None => Mat4::perspective_infinite_reverse_rh(yfov, target_aspect, znear),
                // perspective_rh with near/far swapped maps near→1, far→0.
                Some(zfar) => Mat4::perspective_rh(yfov, target_aspect, zfar, znear),
            },
            Projection::Orthographic { xmag, ymag, znear, zfar } => {
                // Keep ymag and widen x to the target so pixels stay square.
                let x = ymag * target_aspect;
                let _ = xmag;
                Mat4::orthographic_rh(-x, x, -ymag, ymag, zfar, znear)
            }
        }
    }

    pub fn view_proj(&self, target_aspect: f32) -> Mat4 {
        self.proj_matrix(target_aspect) * self.view
    }

    /// View-to-clip times world-to-view for positions given relative to
    /// `origin` (see `Scene::shading_origin`): view · T(origin), multiplied
    /// in f64 so the large translations cancel exactly.
    pub fn view_proj_relative(&self, target_aspect: f32, origin: Vec3) -> Mat4 {
        let view = (self.view.as_dmat4() * glam::DMat4::from_translation(origin.as_dvec3())).as_mat4();
        self.proj_matrix(target_aspect) * view
    }

    /// The camera's position relative to `origin`, in f64.
    pub fn position_relative(&self, origin: Vec3) -> Vec3 {
        (self.view.as_dmat4().inverse().w_axis.truncate() - origin.as_dvec3()).as_vec3()
    }

    /// A perspective camera that frames `bounds` from the front-top-right,
    /// looking at its centre, with the whole box inside a 45° vertical field
    /// of view at `aspect`. Used when a scene has no camera.
    pub fn framing(bounds: Aabb, aspect: f32) -> Camera {
        let yfov = 45f32.to_radians();
        let (center, radius) =
            if bounds.is_empty() { (Vec3::ZERO, 1.0) } else { (bounds.center(), (bounds.extent().length() * 0.5).max(1e-4)) };
        // Distance so the bounding sphere fits the narrower field of view.
        let half = (yfov * 0.5).min((aspect.max(1e-3) * (yfov * 0.5).tan()).atan());
        let dist = radius / half.sin();
        let dir = Vec3::new(0.5, 0.4, 1.0).normalize();
        let eye = center + dir * dist;
        let znear = (dist - radius).max(dist * 1e-3) * 0.5;
        Camera {
            name: "framing".into(),
            view: Mat4::look_at_rh(eye, center, Vec3::Y),
            projection: Projection::Perspective { yfov, aspect: None, znear, zfar: None },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec4;

    fn ndc(m: Mat4, p: Vec3) -> Vec3 {
        let c = m * p.extend(1.0);
        c.truncate() / c.w
    }

    #[test]
    fn reverse_z_maps_near_to_one_and_far_to_zero() {
        let cam = Camera {
            name: "t".into(),
            view: Mat4::IDENTITY,
            projection: Projection::Perspective { yfov: 1.0, aspect: None, znear: 0.5, zfar: Some(100.0) },
        };
        let p = cam.proj_matrix(1.5);
        assert!((ndc(p, Vec3::new(0.0, 0.0, -0.5)).z - 1.0).abs() < 1e-5);
        assert!(ndc(p, Vec3::new(0.0, 0.0, -100.0)).z.abs() < 1e-5);
        let inf = Camera { projection: Projection::Perspective { yfov: 1.0, aspect: None, znear: 0.5, zfar: None }, ..cam };
        let q = inf.proj_matrix(1.5);
        assert!((ndc(q, Vec3::new(0.0, 0.0, -0.5)).z - 1.0).abs() < 1e-5);
        assert!(ndc(q, Vec3::new(0.0, 0.0, -1e6)).z < 1e-5);
    }

    #[test]
    fn orthographic_keeps_ymag_and_square_pixels() {
        let cam = Camera {
            name: "o".into(),
            view: Mat4::IDENTITY,
            projection: Projection::Orthographic { xmag: 1.0, ymag: 2.0, znear: 0.1, zfar: 10.0 },
        };
        let p = cam.proj_matrix(2.0);
        let top = ndc(p, Vec3::new(4.0, 2.0, -1.0));
        assert!((top.y - 1.0).abs() < 1e-5 && (top.x - 1.0).abs() < 1e-5);
        let near = ndc(p, Vec3::new(0.0, 0.0, -0.1)).z;
        let far = ndc(p, Vec3::new(0.0, 0.0, -10.0)).z;
        assert!((near - 1.0).abs() < 1e-5 && far.abs() < 1e-5);
    }

    #[test]
    fn framing_puts_every_corner_in_view() {
        let b = Aabb { min: Vec3::new(-3.0, 1.0, 20.0), max: Vec3::new(5.0, 2.0, 22.0) };
        for aspect in [0.5f32, 1.0, 16.0 / 9.0] {
            let cam = Camera::framing(b, aspect);
            let vp = cam.view_proj(aspect);
            for i in 0..8 {
                let c = Vec3::new(
                    if i & 1 == 0 { b.min.x } else { b.max.x },
                    if i & 2 == 0 { b.min.y } else { b.max.y },
                    if i & 4 == 0 { b.min.z } else { b.max.z },
                );
                let clip: Vec4 = vp * c.extend(1.0);
                assert!(clip.w > 0.0, "corner behind camera");
                let n = clip.truncate() / clip.w;
                assert!(n.x.abs() <= 1.0 && n.y.abs() <= 1.0, "corner {c} off screen at aspect {aspect}: {n}");
                assert!(n.z > 0.0 && n.z <= 1.0, "corner {c} clipped in depth: {}", n.z);
            }
        }
    }
}
