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
//! mask, linear HDR), and counts grow until that noise is at most a tenth
//! of [`TruthSettings::error_budget`] (or the cap is reached: then
//! [`Truth::converged`] is false). The noise is reported.
//!
//! **Samples where the noise is.** The counts are per pixel: after each
//! round every sampled pixel's per-sample deviation σ is estimated from its
//! samples (both seeds), and the next round gives it a count proportional to
//! σ (the split of a total that minimises the mask's mean squared noise),
//! σ taken as the largest in its 5 × 5 neighbourhood so the neighbours of a
//! firefly, which had the same odds of one, are not starved. On the built-in
//! room the noise is in a few places (rough lobes that find the ceiling
//! above the unshadowed point light, tens of times brighter than the walls,
//! and reflections of those lobes): the mirrors and smooth pixels keep the
//! first round's count, and the budget goes where the fireflies are. The
//! stopping test stays the two-seed difference, which does not trust σ.
//!
//! **Stratified lobes.** The first lobe a pixel's sample draws (the
//! surface's own, or for a mirror the lobe of what it sees) takes point `j`
//! of a Halton (2, 3) sequence, rotated per pixel and seed
//! (Cranley–Patterson), instead of two independent uniforms. Every prefix of
//! the sequence covers the square evenly, so the adaptive rounds keep the
//! stratification, and the error at a bright edge in the lobe (a lamp seen
//! in a rough wall) falls faster than 1/√N; the two seeds' rotations are
//! independent, so the two-seed noise estimate stays unbiased. Deeper lobes
//! use the plain stream.
//!
//! **Differences from the rasterizer, on purpose:** textures are sampled at
//! level 0 (a ray has no footprint); one primary ray per pixel centre (no
//! MSAA); BLEND materials are traced as opaque.
//!
//! **Cost and memory.** The image is processed in bands of [`BAND_ROWS`] rows
//! on rayon's threads. Memory is the geometry (about 450 bytes per triangle:
//! f64 corners, attributes, BVH) plus 69 bytes per pixel (two f64 RGB sums
//! for the noise estimate, padded to 56 bytes, the f32 output and the mask),
//! independent of the sample count: 1280×720 needs 64 MB besides the scene.

pub mod bvh;
pub mod geometry;
// FLIP (nv-flip) is C++, which the no-NDK Android build cannot compile.
#[cfg(not(target_os = "android"))]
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

/// The second of the two seeds the noise is measured with.
pub fn second_seed(seed: u64) -> u64 {
    seed ^ 0x5eed_5eed_5eed_5eed
}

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
    /// Lobe samples per pixel and seed in the first round, and the cap per pixel (at most 2²⁴).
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
    /// The most samples any sampled pixel (rough, or a mirror when bounces > 0) got, over both seeds.
    pub samples: u32,
    /// Their mean over the sampled pixels.
    pub mean_samples: f64,
    /// The output's own noise: RMSE over the mask, linear HDR, estimated
    /// from two independent seeds (half the RMS of their difference).
    pub noise_rmse: f64,
    /// The noise it was traced to: `error_budget / 10`, or what [`Tracing::refine`] last asked.
    pub noise_target: f64,
    /// `noise_rmse <= noise_target`.
    pub converged: bool,
    /// Mask pixels traced with one exact ray, and with sampled lobes.
    pub exact_pixels: usize,
    pub sampled_pixels: usize,
    /// The two seeds the noise was measured with.
    pub seeds: [u64; 2],
    /// Wall time of the trace.
    pub seconds: f64,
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
    /// The scene's centre in world space (`Scene::shading_origin` + anchor), for [`t_min`].
    centre: DVec3,
}

/// The self-intersection offset of a ray leaving `p`: a relative 1e-7 of
/// its distance from the scene's centre, plus what f64 rounding of `p`
/// itself needs. Scaled by the absolute position alone, as it was, it grew
/// to 1 cm at 1e5 from the origin and 10 cm at 1e6, and reflection rays
/// skipped what lay that close (README, "Accuracy": far from the origin).
fn t_min(p: DVec3, centre: DVec3) -> f64 {
    1e-7 * (1.0 + (p - centre).abs().max_element()) + 1e-12 * p.abs().max_element()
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
        let Some(s) = self.geom.trace(self.scene, origin, dir, t_min(origin, self.centre), |h| shade::base_alpha(self.scene, h)) else {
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
    /// Σ |x|² over both seeds' samples (the per-sample variance).
    sq: f64,
    /// Samples per seed so far, and after the next round.
    n: u32,
    want: u32,
    /// 0: not reflective, 1: exact (a mirror with no bounces), 2: sampled.
    kind: u8,
}

impl Acc {
    /// The variance of one sample (mean over the channels), from both seeds.
    fn sample_variance(&self) -> f64 {
        if self.kind != 2 || self.n < 1 {
            return 0.0;
        }
        let m = 2.0 * f64::from(self.n);
        let mean = (self.a + self.b) / m;
        ((self.sq / m - mean.length_squared()) * m / (m - 1.0).max(1.0) / 3.0).max(0.0)
    }
}

/// Trace the reflection term of `scene` from its camera, its noise held to
/// a tenth of `settings.error_budget`.
pub fn render(scene: &Scene, settings: &TruthSettings) -> Result<Truth, TruthError> {
    let mut t = Tracing::start(scene, settings)?;
    t.refine(settings.error_budget / 10.0);
    Ok(t.truth())
}

/// A truth being traced, which can be taken further: [`Tracing::refine`]
/// adds samples until the noise meets a lower target, keeping every sample
/// already drawn. Why: the noise a truth needs is a tenth of the smallest
/// error it judges, which is known only after the errors are measured
/// against a first, looser truth (`accuracy::sweep`).
pub struct Tracing<'s> {
    tracer: Tracer<'s>,
    rays: CameraRays,
    settings: TruthSettings,
    acc: Vec<Acc>,
    boost: f64,
    cap: u32,
    target: f64,
    seconds: f64,
}

impl<'s> Tracing<'s> {
    /// The first round: finds the reflective pixels and gives each its first samples.
    pub fn start(scene: &'s Scene, settings: &TruthSettings) -> Result<Self, TruthError> {
        let (w, h) = (settings.width, settings.height);
        if w == 0 || h == 0 {
            return Err(TruthError::EmptyImage(w, h));
        }
        if !(settings.error_budget.is_finite() && settings.error_budget > 0.0) {
            return Err(TruthError::Budget(settings.error_budget));
        }
        let clock = std::time::Instant::now();
        let centre = scene.shading_origin().as_dvec3() + scene.anchor;
        let tracer = Tracer { scene, geom: Geometry::new(scene, settings.time), bounces: settings.bounces, centre };
        let rays = CameraRays::new(scene, w, h);
        // Each (pixel, sample) has its own random stream up to 2²⁴ samples.
        let cap = settings.max_samples.clamp(1, 1 << 24);
        let first = settings.min_samples.clamp(1, cap);
        let mut acc = vec![Acc { want: first, ..Acc::default() }; w as usize * h as usize];
        run_round(&tracer, &rays, settings, &mut acc, true);
        let target = settings.error_budget / 10.0;
        let seconds = clock.elapsed().as_secs_f64();
        Ok(Tracing { tracer, rays, settings: settings.clone(), acc, boost: 1.2, cap, target, seconds })
    }

    /// The noise (RMSE over the mask) of what has been traced so far.
    pub fn noise(&self) -> f64 {
        noise_of(&self.acc)
    }

    /// Add samples until the noise is at most `target` (or every pixel is at the cap).
    pub fn refine(&mut self, target: f64) {
        self.refine_until(target, None);
    }

    /// [`Tracing::refine`], stopping after the first round that ends past `deadline`.
    pub fn refine_until(&mut self, target: f64, deadline: Option<std::time::Instant>) {
        let clock = std::time::Instant::now();
        self.target = target;
        let w = self.settings.width as usize;
        loop {
            let noise = noise_of(&self.acc);
            // No pixel more than doubles past what 1/N says the whole image needs.
            let growth = (2.0 * (noise / target).powi(2)).max(2.0);
            if noise <= target || !allocate(&mut self.acc, w, target, self.boost, self.cap, growth) {
                break;
            }
            run_round(&self.tracer, &self.rays, &self.settings, &mut self.acc, false);
            // The allocation assumed 1/N; where the next estimate misses, aim further.
            let after = noise_of(&self.acc);
            if after > target {
                self.boost *= (after / target).powi(2).min(16.0);
            }
            if deadline.is_some_and(|d| std::time::Instant::now() > d) {
                break;
            }
        }
        self.seconds += clock.elapsed().as_secs_f64();
    }

    /// The traced term so far, with its noise against the last target.
    pub fn truth(&self) -> Truth {
        let acc = &self.acc;
        let noise = noise_of(acc);
        let reflection = acc
            .iter()
            .map(|p| if p.kind == 0 { [0.0; 3] } else { ((p.a + p.b) / (2.0 * f64::from(p.n.max(1)))).as_vec3().to_array() })
            .collect();
        let sampled: Vec<&Acc> = acc.iter().filter(|p| p.kind == 2).collect();
        Truth {
            width: self.settings.width,
            height: self.settings.height,
            reflection,
            mask: acc.iter().map(|p| p.kind != 0).collect(),
            samples: 2 * sampled.iter().map(|p| p.n).max().unwrap_or(0),
            mean_samples: 2.0 * sampled.iter().map(|p| f64::from(p.n)).sum::<f64>() / sampled.len().max(1) as f64,
            noise_rmse: noise,
            noise_target: self.target,
            converged: noise <= self.target,
            exact_pixels: acc.iter().filter(|p| p.kind == 1).count(),
            sampled_pixels: sampled.len(),
            seeds: [self.settings.seed, second_seed(self.settings.seed)],
            seconds: self.seconds,
        }
    }
}

/// Per-pixel sample counts for the next round: proportional to each
/// pixel's sample standard deviation (the allocation that minimises the
/// mask's mean squared noise for a total count), taken as the largest over
/// a 5 × 5 neighbourhood so a firefly's neighbours, which had the same
/// chance of one, are not starved. `boost` > 1 aims past the estimate;
/// no pixel's count grows more than `growth` times in one round.
/// False when no pixel can get more (all at the cap).
fn allocate(acc: &mut [Acc], w: usize, target: f64, boost: f64, cap: u32, growth: f64) -> bool {
    let h = acc.len() / w;
    let sd: Vec<f64> = acc.iter().map(|p| p.sample_variance().sqrt()).collect();
    let dilated: Vec<f64> = (0..acc.len())
        .map(|i| {
            let (x, y) = (i % w, i / w);
            let mut m = 0.0f64;
            for yy in y.saturating_sub(2)..(y + 3).min(h) {
                for xx in x.saturating_sub(2)..(x + 3).min(w) {
                    m = m.max(sd[yy * w + xx]);
                }
            }
            m
        })
        .collect();
    let mask = acc.iter().filter(|p| p.kind != 0).count().max(1) as f64;
    // With n_i = K·σ_i, the average's noise² over the mask is Σ σ_i / (2 K M).
    let k =
        boost * dilated.iter().zip(acc.iter()).filter(|(_, p)| p.kind == 2).map(|(d, _)| d).sum::<f64>() / (2.0 * mask * target * target);
    let mut more = false;
    for (p, d) in acc.iter_mut().zip(dilated) {
        if p.kind == 2 {
            let most = (f64::from(p.n) * growth).min(f64::from(cap));
            p.want = ((k * d).ceil().min(most) as u32).max(p.n);
            more |= p.want > p.n;
        }
    }
    more
}

/// Adds samples [n, want) of both seeds to every sampled pixel; the first
/// round also finds which pixels reflect and traces every exact pixel's one ray.
fn run_round(tracer: &Tracer<'_>, rays: &CameraRays, settings: &TruthSettings, acc: &mut [Acc], first: bool) {
    let w = settings.width as usize;
    acc.par_chunks_mut(w * BAND_ROWS).enumerate().for_each(|(band, rows)| {
        for (i, px) in rows.iter_mut().enumerate() {
            let idx = band * w * BAND_ROWS + i;
            if !first && (px.kind != 2 || px.want <= px.n) {
                continue;
            }
            let (o, d) = rays.ray((idx % w) as u32, (idx / w) as u32);
            let hit = tracer.geom.trace(tracer.scene, o, d, 0.0, |s| shade::base_alpha(tracer.scene, s));
            let Some((r, _)) = hit.and_then(|s| reflector(tracer.scene, &s, d, settings.max_roughness)) else { continue };
            // A mirror's one ray is exact unless it goes on to sample a lobe.
            let exact = r.alpha.is_none() && tracer.bounces == 0;
            let (from, to) = if exact { (0, 1) } else { (px.n, px.want) };
            px.kind = if exact { 1 } else { 2 };
            for (seed, sum) in [(settings.seed, &mut px.a), (second_seed(settings.seed), &mut px.b)] {
                // The first lobe drawn takes a rotated Halton point (see the module docs).
                let mut rot = Rng::new(seed ^ 0x0005_7a7e_0000_0000, idx as u64);
                let shift = [rot.next_f64(), rot.next_f64()];
                for j in from..to {
                    let key = (idx as u64) << 24 | u64::from(j);
                    let mut rng = Rng::with_point(seed, key, rng::halton_point(u64::from(j), shift));
                    let x = tracer.reflect(&r, tracer.bounces, &mut rng);
                    *sum += x;
                    px.sq += x.length_squared();
                }
            }
            px.n = to;
        }
    });
}

/// Half the RMS over the mask of the difference of the two seeds' means
/// (each of its pixel's count of samples): the noise of their average.
fn noise_of(acc: &[Acc]) -> f64 {
    let (mut sum, mut count) = (0.0, 0usize);
    for p in acc.iter().filter(|p| p.kind != 0) {
        count += 1;
        if p.kind == 2 {
            sum += ((p.a - p.b) / f64::from(p.n.max(1))).length_squared() / 3.0;
        }
    }
    if count == 0 { 0.0 } else { (sum / count as f64).sqrt() / 2.0 }
}
