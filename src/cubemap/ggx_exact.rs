//! The exact GGX prefilter integral, by brute force on the CPU: the truth
//! both the GPU chain and the glTF-IBL-Sampler's are measured against.
//!
//! With N = V = R (the split-sum assumption every prefilter makes), the
//! importance-sampled estimator Σ L(l)(n·l) / Σ (n·l) with l drawn from
//! D(h)/4 converges to
//!
//! ```text
//! L̄(n) = ∫ L(l) D(h) (n·l) dω / ∫ D(h) (n·l) dω,   h = normalize(n + l), n·l > 0
//! ```
//!
//! which is summed here over every texel of the source's level 0, each
//! weighted by its solid angle. No importance sampling, no LOD choice:
//! nothing that the filters approximate. It costs one pass over the source
//! per direction, so it is evaluated at a fixed set of directions.

use glam::Vec3;

use crate::passes::bake::{CubeData, face_dir};

/// GGX D(h) with α = roughness² (the glTF convention), up to the constant 1/π.
fn ggx_d(n_h: f32, a2: f32) -> f32 {
    let d = n_h * n_h * (a2 - 1.0) + 1.0;
    a2 / (d * d)
}

/// Level 0 of `source` as (direction, solid angle, RGB) per texel.
pub struct Texels(Vec<(Vec3, f32, [f32; 3])>);

impl Texels {
    pub fn new(source: &CubeData) -> Texels {
        let n = source.size;
        let mut v = Vec::with_capacity((n * n * 6) as usize);
        for f in 0..6 {
            for (i, px) in source.face(0, f).iter().enumerate() {
                let (x, y) = (i as u32 % n, i as u32 / n);
                let d = face_dir(f, (x as f32 + 0.5) / n as f32, (y as f32 + 0.5) / n as f32);
                // dA / r³ on the face plane at distance 1, dA = (2/n)².
                let len = d.length();
                let omega = (2.0 / n as f32).powi(2) / (len * len * len);
                v.push((d / len, omega, [px[0], px[1], px[2]]));
            }
        }
        Texels(v)
    }

    /// L̄(n) for `roughness` (0 is the mirror: the texel in direction n).
    pub fn prefiltered(&self, n: Vec3, roughness: f32) -> [f32; 3] {
        let n = n.normalize();
        if roughness <= 0.0 {
            return self.nearest(n);
        }
        let a2 = (roughness * roughness).powi(2).max(1e-12);
        let (mut sum, mut weight) = ([0.0f64; 3], 0.0f64);
        for &(l, omega, c) in &self.0 {
            let n_l = n.dot(l);
            if n_l <= 0.0 {
                continue;
            }
            let h = (n + l).normalize();
            let w = f64::from(ggx_d(n.dot(h), a2) * n_l * omega);
            for k in 0..3 {
                sum[k] += w * f64::from(c[k]);
            }
            weight += w;
        }
        if weight <= 0.0 {
            return [0.0; 3];
        }
        sum.map(|s| (s / weight) as f32)
    }

    fn nearest(&self, n: Vec3) -> [f32; 3] {
        self.0.iter().max_by(|a, b| n.dot(a.0).total_cmp(&n.dot(b.0))).map(|t| t.2).unwrap_or_default()
    }

    /// [`Self::prefiltered`] at every direction, spread over the machine's cores.
    pub fn prefiltered_all(&self, dirs: &[Vec3], roughness: f32) -> Vec<[f32; 3]> {
        let threads = std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1);
        let chunk = dirs.len().div_ceil(threads).max(1);
        std::thread::scope(|s| {
            let parts: Vec<_> = dirs
                .chunks(chunk)
                .map(|c| s.spawn(move || c.iter().map(|&d| self.prefiltered(d, roughness)).collect::<Vec<_>>()))
                .collect();
            parts.into_iter().flat_map(|h| h.join().unwrap_or_default()).collect()
        })
    }
}

/// Up to `count` texel centres of `mip` of a `size`² cube, as (face, x, y),
/// spread evenly over the faces (every k-th texel in scan order). The
/// exact integral is compared at texel centres, where a chain's value is
/// defined, so what is measured is the filter, not the interpolation
/// between a small mip's few texels.
pub fn texel_centres(size: u32, mip: u32, count: u32) -> Vec<(usize, u32, u32)> {
    let n = (size >> mip).max(1);
    let total = n * n * 6;
    let step = total.div_ceil(count.max(1)).max(1);
    (0..total).step_by(step as usize).map(|i| ((i / (n * n)) as usize, i % n, (i % (n * n)) / n)).collect()
}

/// The direction through texel (x, y) of `face` of an n² face.
pub fn texel_dir(n: u32, (face, x, y): (usize, u32, u32)) -> Vec3 {
    face_dir(face, (x as f32 + 0.5) / n as f32, (y as f32 + 0.5) / n as f32).normalize()
}

/// Relative RMSE over RGB of `chain`'s mip `mip` at `texels` against the
/// exact values there (computed once per mip and shared by the chains
/// being compared).
pub fn rel_rmse(chain: &CubeData, mip: u32, texels: &[(usize, u32, u32)], exact: &[[f32; 3]]) -> f64 {
    let n = chain.size_at(mip);
    let (mut sq, mut mean) = (0.0f64, 0.0f64);
    for (&(f, x, y), e) in texels.iter().zip(exact) {
        let s = chain.face(mip, f)[(y * n + x) as usize];
        for k in 0..3 {
            sq += f64::from(s[k] - e[k]).powi(2);
            mean += f64::from(e[k]).abs();
        }
    }
    let count = (texels.len() * 3).max(1) as f64;
    (sq / count).sqrt() / (mean / count).max(1e-12)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cube(size: u32, f: impl Fn(Vec3) -> [f32; 4]) -> CubeData {
        let faces = (0..6)
            .map(|face| {
                (0..size * size)
                    .map(
                        |i| f(face_dir(face, ((i % size) as f32 + 0.5) / size as f32, ((i / size) as f32 + 0.5) / size as f32).normalize()),
                    )
                    .collect()
            })
            .collect();
        CubeData { size, mips: 1, faces }
    }

    #[test]
    fn texel_solid_angles_sum_to_the_sphere() {
        let t = Texels::new(&cube(16, |_| [1.0; 4]));
        let total: f32 = t.0.iter().map(|x| x.1).sum();
        // The midpoint rule per texel: 0.1% over at 16², shrinking with size.
        assert!((total / (4.0 * std::f32::consts::PI) - 1.0).abs() < 2e-3, "{total}");
    }

    #[test]
    fn a_constant_environment_stays_constant_and_a_mirror_returns_the_texel() {
        let t = Texels::new(&cube(16, |_| [0.5, 1.0, 2.0, 1.0]));
        for r in [0.1, 0.5, 1.0] {
            let v = t.prefiltered(Vec3::new(0.3, -0.4, 0.8), r);
            assert!((v[0] - 0.5).abs() < 1e-5 && (v[2] - 2.0).abs() < 1e-5, "{r}: {v:?}");
        }
        let up = Texels::new(&cube(32, |d| [d.y.max(0.0), 0.0, 0.0, 1.0]));
        // A near-mirror lobe looking straight up sees y ≈ 1.
        assert!(up.prefiltered(Vec3::Y, 0.02)[0] > 0.99);
    }

    #[test]
    fn rougher_lobes_average_over_more_of_the_sphere() {
        // Bright upper hemisphere, black lower: a horizontal normal sees half
        // of each; a normal pointing up sees less black as roughness drops.
        let t = Texels::new(&cube(32, |d| if d.y > 0.0 { [1.0; 4] } else { [0.0, 0.0, 0.0, 1.0] }));
        let tilted = Vec3::new(1.0, 0.5, 0.0);
        let (sharp, rough) = (t.prefiltered(tilted, 0.2)[0], t.prefiltered(tilted, 1.0)[0]);
        assert!(sharp > 0.99 && rough < sharp && rough > 0.5, "{sharp} {rough}");
        let side = t.prefiltered(Vec3::X, 0.7)[0];
        assert!((side - 0.5).abs() < 0.02, "{side}");
    }

    #[test]
    fn texel_centres_are_spread_over_all_faces_and_capped() {
        let t = texel_centres(64, 1, 600);
        assert!(t.len() <= 600 && t.len() > 500, "{}", t.len());
        assert!((0..6).all(|f| t.iter().filter(|c| c.0 == f).count() > 80));
        assert!(t.iter().all(|&(_, x, y)| x < 32 && y < 32));
        // A small mip is taken whole.
        assert_eq!(texel_centres(64, 5, 600).len(), 24);
        // The mirror at a texel centre is that texel.
        let c = cube(8, |d| [d.x, d.y, d.z, 1.0]);
        let exact = Texels::new(&c).prefiltered(texel_dir(8, (3, 2, 5)), 0.0);
        assert_eq!(exact, {
            let p = c.face(0, 3)[5 * 8 + 2];
            [p[0], p[1], p[2]]
        });
    }
}
