//! Axis-aligned bounds, and the one frustum test that every culling step
//! asks (the main pass's draw list, the planar pass's plan). Why one place:
//! a box dropped by one caller and kept by another would show as a draw that
//! reflects what the frame does not draw; the test is allocation-free since
//! it runs per draw per frame.

use glam::{Mat4, Vec3};

/// Axis-aligned bounding box. `Aabb::EMPTY` has min > max and grows by union.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aabb {
    pub min: Vec3,
    pub max: Vec3,
}

impl Default for Aabb {
    fn default() -> Self {
        Self::EMPTY
    }
}

impl Aabb {
    pub const EMPTY: Aabb = Aabb { min: Vec3::splat(f32::INFINITY), max: Vec3::splat(f32::NEG_INFINITY) };

    pub fn from_points(points: impl IntoIterator<Item = Vec3>) -> Self {
        points.into_iter().fold(Self::EMPTY, |b, p| b.grow(p))
    }
    pub fn grow(self, p: Vec3) -> Self {
        Self { min: self.min.min(p), max: self.max.max(p) }
    }
    pub fn union(self, o: Aabb) -> Self {
        Self { min: self.min.min(o.min), max: self.max.max(o.max) }
    }
    pub fn is_empty(&self) -> bool {
        self.min.x > self.max.x || self.min.y > self.max.y || self.min.z > self.max.z
    }
    pub fn center(&self) -> Vec3 {
        (self.min + self.max) * 0.5
    }
    pub fn extent(&self) -> Vec3 {
        self.max - self.min
    }
    /// The 8 corners (bit 0 picks x, bit 1 y, bit 2 z: min when clear, max when set).
    pub fn corners(&self) -> impl Iterator<Item = Vec3> + '_ {
        let (a, b) = (self.min, self.max);
        (0..8).map(move |i| {
            Vec3::new(if i & 1 == 0 { a.x } else { b.x }, if i & 2 == 0 { a.y } else { b.y }, if i & 4 == 0 { a.z } else { b.z })
        })
    }

    /// Whether any part of this box may be inside `view_proj`'s frustum
    /// (reverse Z, 0..w depth): false only when all eight corners are outside
    /// one plane, so a box that straddles a plane is kept. The frame's view
    /// culling (`passes::draw_list::cull_to_view`) and the planar pass's
    /// reflector test use it; both only skip work whose pixels the clipper
    /// would discard, so the test must never drop a visible box.
    pub fn may_be_in_view(&self, view_proj: Mat4) -> bool {
        let mut clip = [glam::Vec4::ZERO; 8];
        for (c, p) in clip.iter_mut().zip(self.corners()) {
            *c = view_proj * p.extend(1.0);
        }
        let outside = |f: fn(&glam::Vec4) -> bool| clip.iter().all(f);
        !(outside(|c| c.x < -c.w)
            || outside(|c| c.x > c.w)
            || outside(|c| c.y < -c.w)
            || outside(|c| c.y > c.w)
            || outside(|c| c.z > c.w)
            || outside(|c| c.w <= 0.0))
    }

    /// The bounds of this box after an affine transform (all 8 corners).
    pub fn transformed(&self, m: Mat4) -> Aabb {
        if self.is_empty() {
            return *self;
        }
        Aabb::from_points(self.corners().map(|c| m.transform_point3(c)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_box_is_dropped_only_when_it_lies_wholly_outside_one_frustum_plane() {
        // Camera at the origin looking down -z, 90° vertical, square.
        let vp = Mat4::perspective_infinite_reverse_rh(std::f32::consts::FRAC_PI_2, 1.0, 0.1);
        let cube = |c: Vec3, r: f32| Aabb { min: c - Vec3::splat(r), max: c + Vec3::splat(r) };
        assert!(cube(Vec3::new(0.0, 0.0, -5.0), 0.5).may_be_in_view(vp), "ahead");
        assert!(!cube(Vec3::new(0.0, 0.0, 5.0), 0.5).may_be_in_view(vp), "behind the eye");
        assert!(!cube(Vec3::new(-20.0, 0.0, -5.0), 0.5).may_be_in_view(vp), "left of the left plane");
        assert!(!cube(Vec3::new(0.0, 20.0, -5.0), 0.5).may_be_in_view(vp), "above the top plane");
        // Straddling: across the left plane (x = z at z = -5), and around the
        // eye itself (every corner is outside some plane, none outside all).
        assert!(cube(Vec3::new(-5.0, 0.0, -5.0), 0.5).may_be_in_view(vp), "across the left plane");
        assert!(cube(Vec3::ZERO, 1.0).may_be_in_view(vp), "around the eye");
        // Between the eye and the near plane only: all corners nearer than it.
        assert!(!cube(Vec3::new(0.0, 0.0, -0.05), 0.01).may_be_in_view(vp), "nearer than the near plane");
        // A flat box (a floor) seen from above is kept.
        let floor = Aabb { min: Vec3::new(-5.0, -1.0, -10.0), max: Vec3::new(5.0, -1.0, -1.0) };
        assert!(floor.may_be_in_view(vp));
    }
}
