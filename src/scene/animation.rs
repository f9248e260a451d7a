//! Keyframe tracks and node chains: glTF animation as plain CPU data.
//!
//! Why the renderer never sees any of this: a dynamic instance is drawn with
//! [`crate::scene::Instance::world_at`], and an animated one carries the
//! chain of nodes from its topmost animated ancestor down to itself (a
//! [`Chain`]). Sampling the chain composes each ancestor's animated local
//! transform, so moving a parent moves its children, and the GPU side needs
//! no animation code and no per-frame node walk.
//!
//! Sampling follows glTF 2.0 §3.11 and Appendix C: STEP holds a key until
//! the next one; LINEAR lerps vectors and slerps rotations along the
//! shorter arc (q and −q are the same rotation, so the far key is negated
//! when the dot product is negative); CUBICSPLINE is a Hermite spline whose
//! tangents are scaled by the key interval (t_{k+1} − t_k), rotations
//! normalised afterwards. Times before the first key give the first value,
//! after the last key the last value: animations do not loop (glTF leaves
//! playback to the application; clamping keeps a headless frame N a pure
//! function of N). All animations in a file play at once from t = 0.
//!
//! Tracks are built only by the loader, which has checked what sampling
//! relies on: times finite and strictly increasing, one value per key (three
//! for CUBICSPLINE), values finite, rotation keys of non-zero length.

use glam::{Mat4, Quat, Vec3, Vec4};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Interpolation {
    Step,
    Linear,
    CubicSpline,
}

/// What a track's values are (rotations interpolate differently).
pub trait Keyed: Copy {
    fn lerp_key(a: Self, b: Self, s: f32) -> Self;
    /// Hermite basis weights applied to (v_k, b_k·td, v_{k+1}, a_{k+1}·td).
    fn hermite(v0: Self, out0: Self, v1: Self, in1: Self, w: [f32; 4]) -> Self;
}

impl Keyed for Vec3 {
    fn lerp_key(a: Self, b: Self, s: f32) -> Self {
        a.lerp(b, s)
    }
    fn hermite(v0: Self, out0: Self, v1: Self, in1: Self, w: [f32; 4]) -> Self {
        v0 * w[0] + out0 * w[1] + v1 * w[2] + in1 * w[3]
    }
}

impl Keyed for Quat {
    fn lerp_key(a: Self, b: Self, s: f32) -> Self {
        slerp_shortest(a, b, s)
    }
    fn hermite(v0: Self, out0: Self, v1: Self, in1: Self, w: [f32; 4]) -> Self {
        let v = Vec4::from(v0) * w[0] + Vec4::from(out0) * w[1] + Vec4::from(v1) * w[2] + Vec4::from(in1) * w[3];
        let len = v.length();
        // A spline through unit keys can pass through zero only with absurd
        // tangents; fall back to the nearer key rather than divide by zero.
        if len.is_finite() && len > 1e-12 {
            Quat::from_vec4(v / len)
        } else if w[0] >= w[2] {
            v0
        } else {
            v1
        }
    }
}

/// Spherical interpolation along the shorter arc, from unit `a` to unit `b`.
pub fn slerp_shortest(a: Quat, b: Quat, s: f32) -> Quat {
    let mut d = a.dot(b);
    let b = if d < 0.0 {
        d = -d;
        -b
    } else {
        b
    };
    if d > 0.9995 {
        // Nearly parallel: sin(θ) ≈ 0; a normalised lerp is exact to f32 here.
        return Quat::from_vec4(Vec4::from(a).lerp(Vec4::from(b), s)).normalize();
    }
    let theta = d.clamp(-1.0, 1.0).acos();
    let (wa, wb) = (((1.0 - s) * theta).sin() / theta.sin(), (s * theta).sin() / theta.sin());
    Quat::from_vec4(Vec4::from(a) * wa + Vec4::from(b) * wb).normalize()
}

/// One animated property of one node.
#[derive(Clone, Debug, PartialEq)]
pub struct Track<T> {
    pub interpolation: Interpolation,
    /// Key times in seconds: finite, strictly increasing, at least one.
    pub times: Vec<f32>,
    /// One value per key; for CUBICSPLINE three per key (in-tangent, value,
    /// out-tangent), as glTF stores them.
    pub values: Vec<T>,
}

impl<T: Keyed> Track<T> {
    /// The value of key `k` (the middle element for CUBICSPLINE).
    fn key(&self, k: usize) -> T {
        match self.interpolation {
            Interpolation::CubicSpline => self.values[3 * k + 1],
            _ => self.values[k],
        }
    }

    /// The track at time `t` seconds (non-finite `t` gives the first key).
    pub fn sample(&self, t: f32) -> T {
        let n = self.times.len();
        if t.is_nan() || t <= self.times[0] {
            return self.key(0);
        }
        if t >= self.times[n - 1] {
            return self.key(n - 1);
        }
        // times[k] <= t < times[k + 1], with k + 1 < n by the checks above.
        let k = self.times.partition_point(|&x| x <= t) - 1;
        let td = self.times[k + 1] - self.times[k];
        let s = (t - self.times[k]) / td;
        match self.interpolation {
            Interpolation::Step => self.key(k),
            Interpolation::Linear => T::lerp_key(self.key(k), self.key(k + 1), s),
            Interpolation::CubicSpline => {
                let (s2, s3) = (s * s, s * s * s);
                let w = [2.0 * s3 - 3.0 * s2 + 1.0, td * (s3 - 2.0 * s2 + s), -2.0 * s3 + 3.0 * s2, td * (s3 - s2)];
                T::hermite(self.values[3 * k + 1], self.values[3 * k + 2], self.values[3 * (k + 1) + 1], self.values[3 * (k + 1)], w)
            }
        }
    }
}

/// A node's rest TRS and whichever of its properties are animated.
#[derive(Clone, Debug, PartialEq)]
pub struct NodeTracks {
    /// The glTF node, e.g. `/nodes/2` (for messages).
    pub node: String,
    pub rest_translation: Vec3,
    pub rest_rotation: Quat,
    pub rest_scale: Vec3,
    pub translation: Option<Track<Vec3>>,
    pub rotation: Option<Track<Quat>>,
    pub scale: Option<Track<Vec3>>,
}

impl NodeTracks {
    /// The node's local transform at `t` (T · R · S, glTF §3.5.2).
    pub fn local_at(&self, t: f32) -> Mat4 {
        let tr = self.translation.as_ref().map_or(self.rest_translation, |k| k.sample(t));
        let r = self.rotation.as_ref().map_or(self.rest_rotation, |k| k.sample(t));
        let s = self.scale.as_ref().map_or(self.rest_scale, |k| k.sample(t));
        Mat4::from_scale_rotation_translation(s, r, tr)
    }
}

/// One step down a [`Chain`].
#[derive(Clone, Debug, PartialEq)]
pub enum Link {
    /// An unanimated node's local transform (consecutive ones merged).
    Fixed(Mat4),
    Animated(std::sync::Arc<NodeTracks>),
}

/// The nodes from an instance's topmost animated ancestor (or itself) down
/// to the instance's node: `base` is the world transform above them, which
/// does not move.
#[derive(Clone, Debug, PartialEq)]
pub struct Chain {
    pub base: Mat4,
    pub links: Vec<Link>,
}

impl Chain {
    /// The chain one node deeper.
    pub fn then(&self, link: Link) -> Chain {
        let mut links = self.links.clone();
        match (links.last_mut(), link) {
            (Some(Link::Fixed(m)), Link::Fixed(l)) => *m *= l,
            (_, link) => links.push(link),
        }
        Chain { base: self.base, links }
    }

    /// Object-to-world at time `t`.
    pub fn world_at(&self, t: f32) -> Mat4 {
        self.links.iter().fold(self.base, |w, l| match l {
            Link::Fixed(m) => w * *m,
            Link::Animated(n) => w * n.local_at(t),
        })
    }
}

#[cfg(test)]
#[path = "animation_tests.rs"]
mod tests;
