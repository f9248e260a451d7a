//! A CPU reference for the reflection term: what a perfect reflection
//! technique would add to each pixel, traced in f64 against the scene's
//! triangles, so the error of a local cubemap (its box, texels, prefilter and
//! split sum) can be measured instead of judged by eye.
//!
//! **What the truth computes.** The rasterizer adds
//! `radiance · env_brdf_approx(f0, roughness, n·v) · reflection · ao` to every
//! pixel it shades with reflections on (shaders/mesh.wgsl), with `radiance`
//! from the probe. The truth adds what that term stands for:
//! `reflection · ao · ∫ L(l) f_s(v, l) (n·l) dl`, the specular BRDF of the
//! direct-lighting model (GGX, height-correlated Smith, Schlick) integrated
//! over the light arriving from the scene, with `L` the radiance the hit
//! surface sends back (its emissive, ambient and unshadowed direct light,
//! see [`shade`], and its own reflections for [`TruthSettings::bounces`] more
//! levels) or the sky colour where a ray leaves the scene. Nothing here calls
//! the box projection: rays meet the actual geometry.
//!
//! **Reflective pixels** are those whose visible surface has a non-zero
//! reflection weight (`reflection · ao > 0`; the rasterizer adds the term to
//! all of them) and a roughness at most [`TruthSettings::max_roughness`].
//! The mask says which; elsewhere the output is 0.
//!
//! **Mirrors.** The shader clamps roughness to at least 0.03 (α = 9e-4). That
//! lobe's half-width is about 0.1° in the reflected direction, under a texel
//! of a 512² probe (0.18°), so the truth treats a clamped roughness of 0.03
//! as a mirror: one exact reflected ray, weighted by the lobe's limit,
//! Schlick's F at n·v. Rougher surfaces sample the GGX lobe by its visible
//! normals (each sample weighted F·G2/G1), with the sample count chosen
//! for the caller's error budget: the image is rendered with two independent
//! seeds, their difference estimates the average's own noise (RMSE over the
//! mask, linear HDR), and the count grows until that noise is at most a tenth
//! of [`TruthSettings::error_budget`] (or the cap is reached: then
//! [`Truth::converged`] is false). The noise is reported.
//!
//! **Differences from the rasterizer, on purpose:** textures are sampled at
//! level 0 (a ray has no footprint); one primary ray per pixel centre (no
//! MSAA); BLEND materials are traced as opaque.
//!
//! **Cost and memory.** The image is processed in bands of [`BAND_ROWS`] rows
//! on rayon's threads. Memory is the geometry (about 450 bytes per triangle:
//! f64 corners, attributes, BVH) plus 61 bytes per pixel (two f64 RGB sums
//! for the noise estimate, the f32 output and the mask), independent of the
//! sample count: 1280×720 needs 56 MB besides the scene.

pub mod bvh;
pub mod geometry;
pub mod metrics;
pub mod rng;
pub mod shade;
#[cfg(test)]
mod tests;

use glam::DVec3;
use rayon::prelude::*;

use crate::scene::Scene;
use geometry::{CameraRays, Geometry};
use rng::Rng;

/// Rows per unit of parallel work.
pub const BAND_ROWS: usize = 8;

#[derive(Debug, thiserror::Error)]
pub enum TruthError {
    #[error("truth: image size {0}×{1} has no pixels")]
    EmptyImage(u32, u32),
    #[error("truth: error budget {0} must be finite and positive")]
    Budget(f64),
    #[error("metrics: {what} has {got} pixels, expected {expected}")]
    SizeMismatch { what: &'static str, got: usize, expected: usize },
    #[error("metrics: FLIP failed: {0}")]
    Flip(String),
}

#[derive(Clone, Debug)]
pub struct TruthSettings {
    pub width: u32,
    pub height: u32,
    /// The frame's time in seconds: where dynamic instances are.
    pub time: f32,
    /// The smallest error (RMSE over the mask, linear HDR) the truth will be
    /// used to judge; its own noise is held to a tenth of it.
    pub error_budget: f64,
    pub seed: u64,
    /// Lobe samples per pixel and seed in the first round, and the cap.
    pub min_samples: u32,
    pub max_samples: u32,
    /// Reflections seen in reflections: 0 shades every hit without its own
    /// reflection term, like `--bake-bounces 0`; each level adds one.
    pub bounces: u32,
    /// Surfaces rougher than this are left out of the mask.
    pub max_roughness: f64,
}

impl Default for TruthSettings {
    fn default() -> Self {
        Self {
            width: 320,
            height: 180,
            time: 0.0,
            error_budget: 0.01,
            seed: 1,
            min_samples: 16,
            max_samples: 4096,
            bounces: 1,
            max_roughness: 1.0,
        }
    }
}

/// The traced reflection term.
#[derive(Clone, Debug)]
pub struct Truth {
    pub width: u32,
    pub height: u32,
    /// Linear HDR RGB per pixel, rows top to bottom; 0 outside the mask.
    pub reflection: Vec<[f32; 3]>,
    pub mask: Vec<bool>,
    /// Samples per sampled pixel (rough, or a mirror when bounces > 0), over both seeds.
    pub samples: u32,
    /// The output's own noise: RMSE over the mask, linear HDR, estimated
    /// from two independent seeds (half the RMS of their difference).
    pub noise_rmse: f64,
    /// `error_budget / 10`.
    pub noise_target: f64,
    /// `noise_rmse <= noise_target`.
    pub converged: bool,
    /// Mask pixels traced with one exact ray, and with sampled lobes.
    pub exact_pixels: usize,
    pub sampled_pixels: usize,
}

/// What a primary ray found: the reflection integral's inputs.
struct Reflector {
    p: DVec3,
    n: DVec3,
    v: DVec3,
    f0: DVec3,
    /// α = roughness²; `None` for a mirror.
    alpha: Option<f64>,
    weight: f64,
}

struct Tracer<'a> {
    scene: &'a Scene,
    geom: Geometry,
    bounces: u32,
}

fn t_min(p: DVec3) -> f64 {
    1e-7 * (1.0 + p.abs().max_element())
}

/// The reflection inputs of a surface seen along `dir` (its shading normal
/// turned to face the viewer), or `None` when it does not reflect.
fn reflector(scene: &Scene, s: &geometry::SurfaceHit, dir: DVec3, max_roughness: f64) -> Option<(Reflector, shade::Shading)> {
    let sh = shade::shading(scene, s);
    let weight = sh.reflection * sh.ao;
    if weight <= 0.0 || sh.roughness > max_roughness {
        return None;
    }
    let v = -dir;
    let mut n = sh.normal;
    // The shader uses |n·v|; keep the lobe on the viewer's side.
    if n.dot(v) < 1e-4 {
        n = (n - v * (n.dot(v) - 1e-4)).normalize();
    }
    let alpha = (sh.roughness > shade::MIN_ROUGHNESS).then_some(sh.roughness * sh.roughness);
    Some((Reflector { p: s.position, n, v, f0: sh.f0, alpha, weight }, sh))
}

impl Tracer<'_> {
    /// Radiance arriving at `origin` from `dir`, `depth` reflection levels deep.
    fn radiance(&self, origin: DVec3, dir: DVec3, depth: u32, rng: &mut Rng) -> DVec3 {
        let Some(s) = self.geom.trace(self.scene, origin, dir, t_min(origin), |h| shade::base_alpha(self.scene, h)) else {
            return DVec3::from(shade::SKY);
        };
        if depth == 0 {
            let sh = shade::shading(self.scene, &s);
            return shade::direct(self.scene, &sh, s.position, -dir);
        }
        match reflector(self.scene, &s, dir, 1.0) {
            Some((r, sh)) => shade::direct(self.scene, &sh, s.position, -dir) + self.reflect(&r, depth - 1, rng),
            None => {
                let sh = shade::shading(self.scene, &s);
                shade::direct(self.scene, &sh, s.position, -dir)
            }
        }
    }

    /// One estimate of a reflector's term (exact for a mirror).
    fn reflect(&self, r: &Reflector, depth: u32, rng: &mut Rng) -> DVec3 {
        match r.alpha {
            None => {
                let l = 2.0 * r.v.dot(r.n) * r.n - r.v;
                shade::fresnel_schlick(r.f0, r.n.dot(r.v)) * self.radiance(r.p, l, depth, rng) * r.weight
            }
            Some(a) => {
                let (l, w) = shade::sample_lobe(r.n, r.v, r.f0, a, rng.next_f64(), rng.next_f64());
                if w == DVec3::ZERO { DVec3::ZERO } else { w * self.radiance(r.p, l, depth, rng) * r.weight }
            }
        }
    }
}

/// Per-pixel running sums of the two seeds' estimates.
#[derive(Clone, Copy, Default)]
struct Acc {
    a: DVec3,
    b: DVec3,
    /// 0: not reflective, 1: exact (a mirror with no bounces), 2: sampled.
    kind: u8,
}

/// Trace the reflection term of `scene` from its camera.
pub fn render(scene: &Scene, settings: &TruthSettings) -> Result<Truth, TruthError> {
    let (w, h) = (settings.width, settings.height);
    if w == 0 || h == 0 {
        return Err(TruthError::EmptyImage(w, h));
    }
    if !(settings.error_budget.is_finite() && settings.error_budget > 0.0) {
        return Err(TruthError::Budget(settings.error_budget));
    }
    let tracer = Tracer { scene, geom: Geometry::new(scene, settings.time), bounces: settings.bounces };
    let rays = CameraRays::new(scene, w, h);
    let mut acc = vec![Acc::default(); (w * h) as usize];
    let target = settings.error_budget / 10.0;
    let (mut done, mut next) = (0u32, settings.min_samples.max(1).min(settings.max_samples.max(1)));
    let noise = loop {
        run_round(&tracer, &rays, settings, &mut acc, done, next);
        done = next;
        let noise = noise_of(&acc, done);
        if noise <= target || done >= settings.max_samples {
            break noise;
        }
        // Noise falls as 1/√N: aim 20% past the count that would meet the target.
        let wanted = f64::from(done) * (noise / target).powi(2) * 1.2;
        next = (wanted.ceil() as u32).clamp(2 * done, settings.max_samples.max(2 * done)).min(settings.max_samples);
    };
    let per_seed = |k: u8| if k == 2 { f64::from(done) } else { 1.0 };
    let reflection =
        acc.iter().map(|p| if p.kind == 0 { [0.0; 3] } else { ((p.a + p.b) / (2.0 * per_seed(p.kind))).as_vec3().to_array() }).collect();
    Ok(Truth {
        width: w,
        height: h,
        reflection,
        mask: acc.iter().map(|p| p.kind != 0).collect(),
        samples: 2 * done,
        noise_rmse: noise,
        noise_target: target,
        converged: noise <= target,
        exact_pixels: acc.iter().filter(|p| p.kind == 1).count(),
        sampled_pixels: acc.iter().filter(|p| p.kind == 2).count(),
    })
}

/// Adds samples [from, to) of both seeds to every sampled pixel (and, in
/// the first round, the one ray of every exact pixel).
fn run_round(tracer: &Tracer<'_>, rays: &CameraRays, settings: &TruthSettings, acc: &mut [Acc], from: u32, to: u32) {
    let w = settings.width as usize;
    acc.par_chunks_mut(w * BAND_ROWS).enumerate().for_each(|(band, rows)| {
        for (i, px) in rows.iter_mut().enumerate() {
            let idx = band * w * BAND_ROWS + i;
            if from > 0 && px.kind != 2 {
                continue;
            }
            let (o, d) = rays.ray((idx % w) as u32, (idx / w) as u32);
            let hit = tracer.geom.trace(tracer.scene, o, d, 0.0, |s| shade::base_alpha(tracer.scene, s));
            let Some((r, _)) = hit.and_then(|s| reflector(tracer.scene, &s, d, settings.max_roughness)) else { continue };
            // A mirror's one ray is exact unless it goes on to sample a lobe.
            let exact = r.alpha.is_none() && tracer.bounces == 0;
            let count = if exact { 1 } else { to - from };
            px.kind = if exact { 1 } else { 2 };
            for (seed, sum) in [(settings.seed, &mut px.a), (settings.seed ^ 0x5eed_5eed_5eed_5eed, &mut px.b)] {
                for j in from..from + count {
                    let mut rng = Rng::new(seed, (idx as u64) << 24 | u64::from(j));
                    *sum += tracer.reflect(&r, tracer.bounces, &mut rng);
                }
            }
        }
    });
}

/// Half the RMS over the mask of the difference of the two seeds' means
/// (each of `n` samples for rough pixels): the noise of their average.
fn noise_of(acc: &[Acc], n: u32) -> f64 {
    let (mut sum, mut count) = (0.0, 0usize);
    for p in acc.iter().filter(|p| p.kind != 0) {
        count += 1;
        if p.kind == 2 {
            sum += ((p.a - p.b) / f64::from(n)).length_squared() / 3.0;
        }
    }
    if count == 0 { 0.0 } else { (sum / count as f64).sqrt() / 2.0 }
}
