//! The sweep: which configurations `refllab accuracy` measures, and the loop
//! that measures them.
//!
//! Why this grid: the probe size decides texel error and bake cost, the
//! filter decides how the rough lobes are blurred, and the technique decides
//! parallax. GGX sample counts are swept only where the scene has rough
//! reflective surfaces, since a mirror reads mip 0 and never sees the
//! prefilter's samples. The infinite lookup is swept over sizes with the
//! default filter only: its error is the parallax, which no texel or filter
//! setting repairs. local+dynamic (the planar pass for dynamic objects) is
//! swept with the default filter at every size: it adds the moving objects'
//! reflections, which no probe holds. The truth is traced once per scene (it does not depend on
//! the configuration); the far-from-origin checks trace their own.

use glam::DVec3;

use super::report::{FarRow, Report, Row, TruthSummary, pareto_front};
use super::{Config, GpuTerm, Technique, cost, error_of, translated};
use crate::Error;
use crate::passes::bake::{DEFAULT_GGX_SAMPLES, Prefilter};
use crate::scene::Scene;
use crate::truth::{Truth, TruthSettings};
use crate::vk::Context;

/// Roughness from which a reflective surface's blur depends on the GGX sample count.
/// (With the default mask, [`super::MASK_ROUGHNESS`], no surface is: one count is swept.)
pub const ROUGH_ENOUGH: f32 = 0.25;

#[derive(Clone, Debug)]
pub struct SweepOptions {
    /// Where the error is measured (the truth's and the term's image).
    pub error_size: (u32, u32),
    /// Where the frame is timed.
    pub cost_size: (u32, u32),
    pub sizes: Vec<u32>,
    /// GGX sample counts for the local technique.
    pub ggx_samples: Vec<u32>,
    pub warmup: u32,
    pub frames: u32,
    pub truth: TruthSettings,
    /// The scene moved this far from the origin (along x, y and z) is
    /// measured with [`SweepOptions::far_config`] too.
    pub offsets: Vec<f64>,
    pub far_config: Config,
}

/// Whether some drawn, reflective material the truth judges (roughness up
/// to `max_roughness`) is rough enough for the GGX sample count to matter.
pub fn roughness_matters(scene: &Scene, max_roughness: f64) -> bool {
    scene.instances.iter().filter_map(|i| scene.meshes.get(i.mesh)).filter_map(|m| scene.materials.get(m.material)).any(|m| {
        let r = f64::from(m.roughness_factor);
        m.reflection.unwrap_or(1.0) > 0.0 && r >= f64::from(ROUGH_ENOUGH) && r <= max_roughness
    })
}

/// The GGX sample counts worth sweeping when surfaces up to `max_roughness` are judged.
pub fn ggx_counts(scene: &Scene, max_roughness: f64) -> Vec<u32> {
    if roughness_matters(scene, max_roughness) { vec![16, DEFAULT_GGX_SAMPLES, 256] } else { vec![DEFAULT_GGX_SAMPLES] }
}

impl SweepOptions {
    /// The default sweep: every size from 32 to 512.
    pub fn full(scene: &Scene) -> Self {
        SweepOptions {
            error_size: (320, 180),
            cost_size: (1280, 720),
            sizes: vec![32, 64, 128, 256, 512],
            ggx_samples: ggx_counts(scene, super::MASK_ROUGHNESS),
            warmup: 5,
            frames: 30,
            truth: super::truth_settings(320, 180, 0.01),
            offsets: vec![1e5, 1e6],
            far_config: Config::new(Technique::Local, 256, Prefilter::GGX),
        }
    }

    /// `--quick`: three sizes, the default GGX count, a smaller image, no far
    /// checks (the same for every scene; the argument keeps `full`'s shape).
    pub fn quick(_scene: &Scene) -> Self {
        SweepOptions {
            error_size: (128, 72),
            cost_size: (320, 180),
            sizes: vec![32, 128, 512],
            ggx_samples: vec![DEFAULT_GGX_SAMPLES],
            warmup: 3,
            frames: 10,
            truth: super::truth_settings(128, 72, 0.01),
            offsets: Vec::new(),
            far_config: Config::new(Technique::Local, 128, Prefilter::GGX),
        }
    }

    /// Every configuration, in sweep order.
    pub fn configs(&self) -> Vec<Config> {
        let mut c = Vec::new();
        for &size in &self.sizes {
            c.push(Config::new(Technique::Infinite, size, Prefilter::GGX));
            c.push(Config::new(Technique::Local, size, Prefilter::Gaussian));
            c.extend(self.ggx_samples.iter().map(|&samples| Config::new(Technique::Local, size, Prefilter::Ggx { samples })));
            c.push(Config::new(Technique::LocalDynamic, size, Prefilter::GGX));
        }
        c
    }

    /// Steps the progress callback counts: the truth, each configuration, each offset.
    pub fn steps(&self) -> usize {
        1 + self.configs().len() + self.offsets.len()
    }
}

/// Progress: (steps done, what runs next).
pub type Progress<'a> = &'a mut dyn FnMut(usize, &str);

/// The truth at the options' error size, its noise measured with two seeds.
pub fn trace_truth(scene: &Scene, opts: &SweepOptions) -> Result<(Truth, f64), Error> {
    let clock = std::time::Instant::now();
    let settings = TruthSettings { width: opts.error_size.0, height: opts.error_size.1, ..opts.truth.clone() };
    let t = crate::truth::render(scene, &settings)?;
    Ok((t, clock.elapsed().as_secs_f64()))
}

/// Measure every configuration of `opts` on `scene`.
pub fn run(ctx: &Context, scene: &Scene, opts: &SweepOptions, progress: Progress<'_>) -> Result<Report, Error> {
    let configs = opts.configs();
    progress(0, "tracing the truth");
    let (truth, truth_s) = trace_truth(scene, opts)?;
    let bounces = opts.truth.bounces;
    let gpu = GpuTerm::with_bounces(ctx, scene, opts.error_size.0, opts.error_size.1, bounces)?;
    let cost_base =
        crate::render::RenderSettings { width: opts.cost_size.0, height: opts.cost_size.1, bake_bounces: bounces, ..Default::default() };
    let mut rows = Vec::new();
    for (i, c) in configs.iter().enumerate() {
        progress(1 + i, &c.label());
        let metrics = error_of(&truth, &gpu.term(scene, &c.apply(gpu.base()))?)?;
        let cost = cost(ctx, scene, &c.apply(&cost_base), opts.warmup, opts.frames)?;
        rows.push(Row::new(*c, &metrics, cost));
    }
    let front = pareto_front(&rows.iter().map(|r| (r.cost.frame_ms, r.error.rmse)).collect::<Vec<_>>());
    for (r, f) in rows.iter_mut().zip(front) {
        r.pareto = f;
    }
    let origin_rmse = rows.iter().find(|r| r.config == opts.far_config).map(|r| r.error.rmse);
    let mut far = Vec::new();
    for (k, &d) in opts.offsets.iter().enumerate() {
        progress(1 + configs.len() + k, &format!("the scene moved {d:e} from the origin"));
        let moved = translated(scene, DVec3::splat(d));
        let (t, _) = trace_truth(&moved, opts)?;
        let g = GpuTerm::with_bounces(ctx, &moved, opts.error_size.0, opts.error_size.1, bounces)?;
        let m = error_of(&t, &g.term(&moved, &opts.far_config.apply(g.base()))?)?;
        far.push(FarRow {
            offset: d,
            label: opts.far_config.label(),
            rmse: m.rmse,
            flip_mean: m.flip_mean,
            truth_noise_rmse: t.noise_rmse,
            origin_rmse,
        });
    }
    progress(opts.steps(), "done");
    Ok(Report::new(scene, ctx, opts, TruthSummary::of(&truth, truth_s, opts.truth.seed), rows, far))
}
