//! Equirectangular panoramas to and from cubes. The Khronos glTF-IBL-Sampler
//! only takes a panorama as input, so comparing prefilters "on the same
//! input" means both tools start from the same `.hdr` panorama and resample
//! it to a cube themselves.
//!
//! Convention (the usual one, and the peer's): row 0 is straight up (+Y),
//! the last row straight down; longitude φ = atan2(z, x) runs from −π at
//! the left edge to +π at the right, so the centre column looks along +X.
//! Both directions sample bilinearly; longitude wraps, latitude clamps.

use glam::Vec3;

use crate::passes::bake::{CubeData, dir_to_face_uv, face_dir};

/// A linear RGBA panorama, rows top (+Y) to bottom.
#[derive(Clone, Debug, PartialEq)]
pub struct Panorama {
    pub width: u32,
    pub height: u32,
    pub pixels: Vec<[f32; 4]>,
}

fn lerp4(a: [f32; 4], b: [f32; 4], t: f32) -> [f32; 4] {
    std::array::from_fn(|i| a[i] + (b[i] - a[i]) * t)
}

impl Panorama {
    /// The panorama's bilinear sample in direction `d` (need not be unit).
    pub fn sample(&self, d: Vec3) -> [f32; 4] {
        let d = d.normalize_or(Vec3::Y);
        let (w, h) = (self.width as f32, self.height as f32);
        let u = 0.5 + d.z.atan2(d.x) / std::f32::consts::TAU;
        let v = d.y.clamp(-1.0, 1.0).acos() / std::f32::consts::PI;
        let (x, y) = (u * w - 0.5, (v * h - 0.5).clamp(0.0, h - 1.0));
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let wrap = |x: f32| (x.rem_euclid(w) as u32).min(self.width - 1);
        let (xa, xb) = (wrap(x0), wrap(x0 + 1.0));
        let (ya, yb) = (y0 as u32, (y0 as u32 + 1).min(self.height - 1));
        let px = |x: u32, y: u32| self.pixels[(y * self.width + x) as usize];
        lerp4(lerp4(px(xa, ya), px(xb, ya), fx), lerp4(px(xa, yb), px(xb, yb), fx), fy)
    }

    /// Resample to a one-level `size`² cube.
    pub fn to_cube(&self, size: u32) -> CubeData {
        let faces = (0..6)
            .map(|f| {
                (0..size * size)
                    .map(|i| {
                        let (x, y) = (i % size, i / size);
                        self.sample(face_dir(f, (x as f32 + 0.5) / size as f32, (y as f32 + 0.5) / size as f32))
                    })
                    .collect()
            })
            .collect();
        CubeData { size, mips: 1, faces }
    }

    /// Resample mip `mip` of `cube` to a `2h`×`h` panorama.
    pub fn from_cube(cube: &CubeData, mip: u32, height: u32) -> Panorama {
        let (width, height) = (2 * height.max(1), height.max(1));
        let pixels = (0..width * height)
            .map(|i| {
                let (x, y) = (i % width, i / width);
                let phi = ((x as f32 + 0.5) / width as f32 - 0.5) * std::f32::consts::TAU;
                let theta = (y as f32 + 0.5) / height as f32 * std::f32::consts::PI;
                bilinear(cube, mip, Vec3::new(theta.sin() * phi.cos(), theta.cos(), theta.sin() * phi.sin()))
            })
            .collect();
        Panorama { width, height, pixels }
    }
}

/// Bilinear sample of one face of `mip` in direction `d`, clamped at the
/// face's edge (the half texel past it is the edge texel, which is what a
/// panorama at the cube's density cannot tell apart from seamless filtering).
fn bilinear(cube: &CubeData, mip: u32, d: Vec3) -> [f32; 4] {
    let (face, u, v) = dir_to_face_uv(d);
    let n = cube.size_at(mip);
    let px = cube.face(mip, face);
    let (x, y) = ((u * n as f32 - 0.5).clamp(0.0, n as f32 - 1.0), (v * n as f32 - 0.5).clamp(0.0, n as f32 - 1.0));
    let (x0, y0) = (x.floor() as u32, y.floor() as u32);
    let (x1, y1) = ((x0 + 1).min(n - 1), (y0 + 1).min(n - 1));
    let (fx, fy) = (x - x0 as f32, y - y0 as f32);
    let at = |x: u32, y: u32| px[(y * n + x) as usize];
    lerp4(lerp4(at(x0, y0), at(x1, y0), fx), lerp4(at(x0, y1), at(x1, y1), fx), fy)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A cube whose texels hold their own direction.
    fn direction_cube(size: u32) -> CubeData {
        let faces = (0..6)
            .map(|f| {
                (0..size * size)
                    .map(|i| {
                        let d = face_dir(f, ((i % size) as f32 + 0.5) / size as f32, ((i / size) as f32 + 0.5) / size as f32).normalize();
                        [d.x, d.y, d.z, 1.0]
                    })
                    .collect()
            })
            .collect();
        CubeData { size, mips: 1, faces }
    }

    #[test]
    fn row_zero_looks_up_and_the_centre_column_looks_along_plus_x() {
        let p = Panorama::from_cube(&direction_cube(32), 0, 64);
        let at = |x: u32, y: u32| p.pixels[(y * p.width + x) as usize];
        assert!(at(10, 0)[1] > 0.99, "{:?}", at(10, 0));
        assert!(at(10, 63)[1] < -0.99);
        let c = at(64, 32);
        assert!(c[0] > 0.99, "{c:?}");
        // A quarter turn right of +X is +Z (φ = atan2(z, x) grows rightwards).
        assert!(at(96, 32)[2] > 0.99, "{:?}", at(96, 32));
    }

    #[test]
    fn cube_to_panorama_to_cube_keeps_directions() {
        let cube = direction_cube(32);
        let back = Panorama::from_cube(&cube, 0, 128).to_cube(32);
        let mut worst = 0.0f32;
        for f in 0..6 {
            for (a, b) in cube.face(0, f).iter().zip(back.face(0, f)) {
                let (a, b) = (Vec3::new(a[0], a[1], a[2]), Vec3::new(b[0], b[1], b[2]).normalize());
                worst = worst.max(a.angle_between(b));
            }
        }
        // Bilinear twice at about a texel's spacing: a few texels (90°/32 ≈ 0.05 rad) at worst near the poles.
        assert!(worst < 0.1, "worst {worst} rad");
    }
}
