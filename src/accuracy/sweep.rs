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
//!
//! Two images, because the two questions need different budgets: the rows'
//! main error judges the smooth surfaces (mirror rays, a truth of seconds)
//! at 256×144, where probe size and parallax show; every reflective surface,
//! the rough walls whose lobes the filter and its GGX sample count decide,
//! is judged at 128×72, where its importance-sampled truth settles in the
//! time the sweep allows (at 256×144 it did not in four minutes).

use std::collections::HashMap;
use std::sync::Arc;
use std::time::{Duration, Instant};

use glam::DVec3;

use super::report::{EverySurface, FarRow, Report, Row, TruthSummary, pareto_front};
use super::{Config, Cost, FilterKind, GpuTerm, Technique, cost, error_of, translated};
use crate::Error;
use crate::passes::bake::{CubeData, DEFAULT_GGX_SAMPLES, Prefilter};
use crate::reflect::resolve_probes;
use crate::render::RenderSettings;
use crate::scene::Scene;
use crate::truth::metrics::Metrics;
use crate::truth::{Tracing, Truth, TruthSettings};
use crate::vk::{Context, ForwardRenderer};

/// Roughness from which a reflective surface's blur depends on the GGX sample count.
/// (The default sweep judges every reflective pixel, and the built-in room's walls are rough: 16, 64
/// and 256 are swept. `--quick` judges the smooth ones only: one count.)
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
    /// Wall seconds the truth may spend settling after the renders; past them,
    /// rows judge the smooth surfaces only, and the report says so.
    pub truth_seconds: f64,
    /// The scene moved this far from the origin (along x, y and z) is
    /// measured with [`SweepOptions::far_config`] too.
    pub offsets: Vec<f64>,
    pub far_config: Config,
    /// Judge every reflective surface (up to `truth.max_roughness`) at this
    /// smaller size too, where the rough lobes' truth settles in time: its
    /// noise is per pixel, so a quarter of the pixels gets four times the
    /// samples per pixel in the same time. The rows' main error then judges
    /// the smooth surfaces ([`super::MASK_ROUGHNESS`]) at `error_size`.
    pub every_surface: Option<(u32, u32)>,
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
            error_size: (256, 144),
            cost_size: (1280, 720),
            sizes: vec![32, 64, 128, 256, 512],
            ggx_samples: ggx_counts(scene, super::SWEEP_ROUGHNESS),
            warmup: 3,
            frames: 30,
            truth: super::sweep_truth_settings(256, 144),
            truth_seconds: 240.0,
            offsets: vec![1e5, 1e6],
            far_config: Config::new(Technique::Local, 256, Prefilter::GGX),
            every_surface: Some((128, 72)),
        }
    }

    /// `--quick`: three sizes, the default GGX count, a smaller image, the
    /// smooth surfaces only ([`super::MASK_ROUGHNESS`]: the rough ones'
    /// lobes need a truth the debug build CI runs it in cannot afford), no
    /// far checks (the same for every scene; the argument keeps `full`'s shape).
    pub fn quick(_scene: &Scene) -> Self {
        SweepOptions {
            error_size: (128, 72),
            cost_size: (320, 180),
            sizes: vec![32, 128, 512],
            ggx_samples: vec![DEFAULT_GGX_SAMPLES],
            warmup: 3,
            frames: 10,
            truth: TruthSettings { max_roughness: super::MASK_ROUGHNESS, ..super::sweep_truth_settings(128, 72) },
            truth_seconds: 60.0,
            offsets: Vec::new(),
            far_config: Config::new(Technique::Local, 128, Prefilter::GGX),
            every_surface: None,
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

    /// Steps the progress callback counts: the truth, each configuration, the frame timing, the truth's
    /// refinement, each offset.
    pub fn steps(&self) -> usize {
        3 + self.configs().len() + self.offsets.len() + usize::from(self.every_surface_size().is_some())
    }

    /// [`SweepOptions::every_surface`] where it applies: only where rougher
    /// surfaces than the smooth mask's are asked for.
    pub fn every_surface_size(&self) -> Option<(u32, u32)> {
        self.every_surface.filter(|_| self.truth.max_roughness > super::MASK_ROUGHNESS)
    }

    /// The options the rows' main error is measured with: the smooth
    /// surfaces where every surface is judged apart.
    pub(crate) fn main_error(&self) -> SweepOptions {
        match self.every_surface_size() {
            Some(_) => SweepOptions { truth: TruthSettings { max_roughness: super::MASK_ROUGHNESS, ..self.truth.clone() }, ..self.clone() },
            None => self.clone(),
        }
    }
}

/// Progress: (steps done, what runs next).
pub type Progress<'a> = &'a mut dyn FnMut(usize, &str);

/// The truth at the options' error size, traced to the options' budget (see [`settle`]).
pub fn start_truth<'s>(scene: &'s Scene, opts: &SweepOptions) -> Result<Tracing<'s>, Error> {
    traced(scene, &tracing_settings(opts))
}

/// A truth traced to its settings' first budget (noise a tenth of `error_budget`),
/// ready for [`settle`] to refine further.
fn traced<'s>(scene: &'s Scene, settings: &TruthSettings) -> Result<Tracing<'s>, Error> {
    let mut t = Tracing::start(scene, settings)?;
    t.refine(settings.error_budget / 10.0);
    Ok(t)
}

fn tracing_settings(opts: &SweepOptions) -> TruthSettings {
    TruthSettings { width: opts.error_size.0, height: opts.error_size.1, ..opts.truth.clone() }
}

/// Refinements [`settle`] tries at most.
const SETTLE_ROUNDS: usize = 3;

/// The truth and every term's error against it, the truth's noise taken to
/// at most a tenth of the smallest error it judges: the errors are measured
/// against the truth so far, and where its noise is over a tenth of the
/// smallest, it is refined to that (net of its own noise, which adds in
/// quadrature) and the errors measured again. Why not trace to a fixed
/// budget: the smallest error is known only once measured, and a budget
/// set low enough for any scene made the built-in room's truth take longer
/// than the whole sweep may.
pub fn settle(tracing: &mut Tracing<'_>, terms: &[Vec<[f32; 3]>], deadline: Option<Instant>) -> Result<(Truth, Vec<Metrics>), Error> {
    for round in 0.. {
        let truth = tracing.truth();
        let metrics = terms.iter().map(|t| error_of(&truth, t)).collect::<Result<Vec<_>, _>>()?;
        let smallest = metrics.iter().map(|m| m.rmse).fold(f64::INFINITY, f64::min);
        let noise = truth.noise_rmse;
        // A floor on the target: identical images would ask for no noise at all.
        let need = ((smallest * smallest - noise * noise).max(0.0).sqrt() / 10.0).max(1e-5);
        let late = deadline.is_some_and(|d| Instant::now() > d);
        if noise <= need || round == SETTLE_ROUNDS || truth.noise_target <= need || late {
            return Ok((truth, metrics));
        }
        tracing.refine_until(0.9 * need, deadline);
    }
    unreachable!("the loop returns")
}

/// What configurations share a bake: the same probe size and prefilter (and
/// technique, when bounces re-bake with the technique's reflections). Only a
/// scene with one probe shares (`--cubemap` replaces the first probe only).
#[derive(Clone, Copy, PartialEq, Eq, Hash)]
struct BakeKey(u32, FilterKind, Option<u32>, Option<bool>);

fn bake_key(c: &Config, bounces: u32) -> BakeKey {
    BakeKey(c.probe_size, c.filter, c.ggx_samples, (bounces > 0).then_some(c.technique == Technique::Infinite))
}

/// A configuration's bake ms, its probe cube and the renderer kept to time its class ([`bake_for`]).
type Baked<'c> = (f64, Option<Arc<CubeData>>, Option<ForwardRenderer<'c>>);

/// `c`'s bake ms and probe cube (to render the error frame with), and, when
/// `keep`, the renderer at the cost size to time `c`'s cost class with. A
/// bake already made for the same key is imported instead of baked again
/// (its bake ms is the shared bake's); with it known and no renderer to
/// keep, nothing is built.
fn bake_for<'c>(
    ctx: &'c Context,
    scene: &Scene,
    opts: &SweepOptions,
    c: &Config,
    keep: bool,
    bakes: &mut HashMap<BakeKey, (Arc<CubeData>, f64)>,
) -> Result<Baked<'c>, Error> {
    let bounces = opts.truth.bounces;
    let base = RenderSettings { width: opts.cost_size.0, height: opts.cost_size.1, bake_bounces: bounces, ..Default::default() };
    let mut s = c.apply(&base);
    let shares = resolve_probes(&scene.probes, scene.static_bounds()).len() == 1;
    let key = bake_key(c, bounces);
    let known = bakes.get(&key).cloned().filter(|_| shares);
    if let (Some((cube, ms)), false) = (&known, keep) {
        return Ok((*ms, Some(cube.clone()), None));
    }
    s.cubemap = known.as_ref().map(|k| k.0.clone());
    let mut r = ForwardRenderer::new(ctx, scene, &s)?;
    let (cube, bake_ms) = match known {
        Some((cube, ms)) => (Some(cube), ms),
        None => {
            let ms = r.probe().map_or(0.0, |p| match (p.timings.faces_ms, p.timings.prefilter_ms) {
                (Some(f), Some(pf)) => f + pf,
                _ => p.timings.wall_ms,
            });
            let cube = if shares { r.read_probe()?.map(Arc::new) } else { None };
            if let Some(cube) = &cube {
                bakes.insert(key, (cube.clone(), ms));
            }
            (cube, ms)
        }
    };
    Ok((bake_ms, cube, keep.then_some(r)))
}

/// Measure every configuration of `opts` on `scene`.
pub fn run(ctx: &Context, scene: &Scene, all: &SweepOptions, progress: Progress<'_>) -> Result<Report, Error> {
    let configs = all.configs();
    let main = all.main_error();
    let opts = &main;
    progress(0, "tracing the truth");
    let mut tracing = start_truth(scene, opts)?;
    let bounces = opts.truth.bounces;
    let gpu = GpuTerm::with_bounces(ctx, scene, opts.error_size.0, opts.error_size.1, bounces)?;
    let (mut terms, mut bake_ms, mut cubes) = (Vec::new(), Vec::new(), Vec::new());
    let mut bakes = HashMap::new();
    // One renderer per frame-cost class, kept for the interleaved timing (`cost`).
    let (classes, class_of) = cost::group(&configs);
    let mut renderers = Vec::with_capacity(classes.len());
    for (i, c) in configs.iter().enumerate() {
        progress(1 + i, &c.label());
        let keep = renderers.len() == class_of[i];
        let (ms, cube, r) = bake_for(ctx, scene, opts, c, keep, &mut bakes)?;
        renderers.extend(r);
        terms.push(gpu.term(scene, &RenderSettings { cubemap: cube.clone(), ..c.apply(gpu.base()) })?);
        cubes.push(cube);
        bake_ms.push(ms);
    }
    progress(1 + configs.len(), "timing the frames, interleaved");
    let timings = cost::time_interleaved(scene, &classes, &mut renderers, opts.warmup, opts.frames)?;
    drop(renderers);
    let costs: Vec<(Cost, cost::FrameSpread)> = class_of
        .iter()
        .zip(&bake_ms)
        .map(|(&k, &bake_ms)| {
            let t = &timings[k];
            (Cost { bake_ms, frame_ms: t.frame_ms, gpu_ms: t.gpu_ms }, t.spread.clone())
        })
        .collect();
    progress(2 + configs.len(), "refining the truth");
    let deadline = Instant::now() + Duration::from_secs_f64(opts.truth_seconds);
    let (mut truth, mut metrics) = settle(&mut tracing, &terms, Some(deadline))?;
    let (mut notes, mut judged) = (Vec::new(), opts.truth.max_roughness);
    let smallest = metrics.iter().map(|m| m.rmse).fold(f64::INFINITY, f64::min);
    let smooth = opts.truth.max_roughness.min(super::MASK_ROUGHNESS);
    if truth.noise_rmse > smallest / 10.0 && opts.truth.max_roughness > smooth {
        // The rough lobes' truth did not settle in time: judge the smooth surfaces, whose truth costs seconds.
        notes.push(format!(
            "the truth over every surface up to roughness {} reached noise {:.1e} in {:.0} s, over a tenth of the smallest error \
             {smallest:.4}: the rows judge surfaces up to roughness {smooth} instead",
            opts.truth.max_roughness, truth.noise_rmse, truth.seconds
        ));
        drop(tracing);
        let settings = TruthSettings { max_roughness: smooth, ..tracing_settings(opts) };
        (truth, metrics) = settle(&mut traced(scene, &settings)?, &terms, None)?;
        judged = smooth;
    }
    let on_box: Vec<bool> = super::on_probe_box(scene, truth.width, truth.height, ON_BOX_TOLERANCE)
        .into_iter()
        .zip(&truth.mask)
        .map(|(b, m)| b && *m)
        .collect();
    let on_box_rmse: Vec<f64> = terms.iter().map(|t| masked_rmse(&truth.reflection, t, &on_box)).collect();
    drop(terms);
    let no_reflection = error_of(&truth, &vec![[0.0; 3]; truth.reflection.len()])?.rmse;
    let mut rows: Vec<Row> = configs
        .iter()
        .zip(&metrics)
        .zip(costs)
        .zip(on_box_rmse)
        .map(|(((c, m), (cost, spread)), b)| Row { on_box_rmse: Some(b), frame_spread: Some(spread), ..Row::new(*c, m, cost) })
        .collect();
    let front = pareto_front(&rows.iter().map(|r| (r.cost.frame_ms, r.error.rmse)).collect::<Vec<_>>());
    for (r, f) in rows.iter_mut().zip(front) {
        r.pareto = f;
    }
    let far = far_rows(ctx, scene, opts, configs.len(), progress)?;
    let every = match all.every_surface_size() {
        Some(size) => {
            progress(3 + configs.len() + opts.offsets.len(), &format!("every surface at {}x{}", size.0, size.1));
            let (truth, metrics) = every_surface(ctx, scene, all, size, &configs, &cubes)?;
            for (r, m) in rows.iter_mut().zip(&metrics) {
                (r.every_surface_rmse, r.every_surface_flip_mean) = (Some(m.rmse), Some(m.flip_mean));
            }
            let smallest = metrics.iter().map(|m| m.rmse).fold(f64::INFINITY, f64::min);
            Some(EverySurface::new(size, all.truth.max_roughness, &truth, smallest))
        }
        None => None,
    };
    progress(all.steps(), "done");
    let mut report = Report::new(scene, ctx, opts, TruthSummary::from(&truth), rows, far);
    report.every_surface = every;
    report.notes.extend(notes);
    let on_box_pixels = on_box.iter().filter(|b| **b).count();
    Ok(Report { no_reflection_rmse: no_reflection, max_roughness: judged, on_box_pixels, ..report })
}

/// The far-from-origin rows: the origin first, measured the same way (its
/// own truth, the same mask), then the scene moved by each offset.
fn far_rows(ctx: &Context, scene: &Scene, opts: &SweepOptions, configs: usize, progress: Progress<'_>) -> Result<Vec<FarRow>, Error> {
    let mut far: Vec<FarRow> = Vec::new();
    for (k, &d) in opts.offsets.iter().enumerate() {
        progress(3 + configs + k, &format!("the scene moved {d:e} from the origin"));
        if k == 0 {
            far.push(far_row(ctx, scene, opts, 0.0)?);
        }
        let row = far_row(ctx, &translated(scene, DVec3::splat(d)), opts, d)?;
        far.push(FarRow { origin_rmse: far.first().map(|o| o.rmse), ..row });
    }
    if let Some(o) = far.first_mut() {
        o.origin_rmse = Some(o.rmse);
    }
    Ok(far)
}

/// Every reflective surface up to `all.truth.max_roughness` judged at
/// `size`: its own truth, settled against these terms within the sweep's
/// truth budget, and each configuration's term at that size, from the cube
/// its row baked (or its own bake where the scene does not share one).
fn every_surface(
    ctx: &Context,
    scene: &Scene,
    all: &SweepOptions,
    (w, h): (u32, u32),
    configs: &[Config],
    cubes: &[Option<Arc<CubeData>>],
) -> Result<(Truth, Vec<Metrics>), Error> {
    let settings = TruthSettings { width: w, height: h, ..all.truth.clone() };
    let mut tracing = traced(scene, &settings)?;
    let gpu = GpuTerm::with_bounces(ctx, scene, w, h, all.truth.bounces)?;
    let terms = configs
        .iter()
        .zip(cubes)
        .map(|(c, cube)| gpu.term(scene, &RenderSettings { cubemap: cube.clone(), ..c.apply(gpu.base()) }))
        .collect::<Result<Vec<_>, _>>()?;
    let deadline = Instant::now() + Duration::from_secs_f64(all.truth_seconds);
    settle(&mut tracing, &terms, Some(deadline))
}

/// How close to a face of the probe box a reflected surface must lie for
/// the report's on-box RMSE: the room's walls lie on it, its dado rail
/// stands 5 mm proud.
pub const ON_BOX_TOLERANCE: f64 = 1e-3;

/// RMSE (linear HDR, over the channels) of `test` against `reference` where `mask` is set; 0 for an empty mask.
fn masked_rmse(reference: &[[f32; 3]], test: &[[f32; 3]], mask: &[bool]) -> f64 {
    let (mut se, mut n) = (0.0, 0usize);
    for ((r, t), _) in reference.iter().zip(test).zip(mask).filter(|(_, m)| **m) {
        se += (0..3).map(|k| (f64::from(r[k]) - f64::from(t[k])).powi(2)).sum::<f64>();
        n += 3;
    }
    if n == 0 { 0.0 } else { (se / n as f64).sqrt() }
}

/// The far-from-origin configuration on `scene` moved by `offset` (already
/// applied to `scene`), over the smooth surfaces ([`super::MASK_ROUGHNESS`]:
/// where a position's precision shows, and a truth that costs seconds, not
/// minutes), its truth settled against its own error like the sweep's.
fn far_row(ctx: &Context, scene: &Scene, opts: &SweepOptions, offset: f64) -> Result<FarRow, Error> {
    let max_roughness = opts.truth.max_roughness.min(super::MASK_ROUGHNESS);
    let settings = TruthSettings { width: opts.error_size.0, height: opts.error_size.1, max_roughness, ..opts.truth.clone() };
    let mut t = traced(scene, &settings)?;
    let g = GpuTerm::with_bounces(ctx, scene, opts.error_size.0, opts.error_size.1, opts.truth.bounces)?;
    let term = g.term(scene, &opts.far_config.apply(g.base()))?;
    let (t, m) = settle(&mut t, std::slice::from_ref(&term), None)?;
    Ok(FarRow {
        offset,
        label: opts.far_config.label(),
        pixels: m[0].pixels,
        rmse: m[0].rmse,
        flip_mean: m[0].flip_mean,
        truth_noise_rmse: t.noise_rmse,
        origin_rmse: None,
    })
}
