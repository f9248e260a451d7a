//! `refllab profile`: per-frame numbers from the renderer, turned into
//! [`crate::profile`] runs, and the standard benchmark suite.
//!
//! Warm-up frames are rendered and dropped: lavapipe compiles shaders at the
//! first draw that uses a pipeline (40–60 ms each with a cold cache), and
//! caches and clocks settle on real GPUs. The suite measures every
//! configuration in one process against a floor at the same size (one
//! full-screen textured pass), so its ratios hold on any device.

use crate::Error;
use crate::passes::forward::ReflectionMode;
use crate::profile::{BakeFrame, FrameSample, PassTiming, ProfileMeta, ProfileRun, SuiteMeta, SuiteResult, SuiteRow};
use crate::render::{FrameStats, RenderSettings};
use crate::scene::Scene;
use crate::vk::{BakeTimings, Context, ForwardRenderer};

/// Presets for `--preset`.
pub const PRESETS: &[(&str, u32, u32)] = &[("nexus10", 2560, 1600), ("720p", 1280, 720), ("1080p", 1920, 1080), ("360p", 640, 360)];

pub fn preset(name: &str) -> Option<(u32, u32)> {
    PRESETS.iter().find(|(n, _, _)| n.eq_ignore_ascii_case(name)).map(|&(_, w, h)| (w, h))
}

/// Mesa's version, when the driver reports one ("Mesa 22.3.6" in its driver info).
fn mesa_version(ctx: &Context) -> Option<String> {
    let v = &ctx.info.driver_version;
    v.find("Mesa ").map(|i| v[i..].trim_end_matches(')').split_whitespace().take(2).collect::<Vec<_>>().join(" "))
}

fn samples(stats: &[FrameStats], warmup: u32) -> Vec<FrameSample> {
    stats
        .iter()
        .enumerate()
        .skip(warmup as usize)
        .map(|(i, f)| FrameSample {
            index: i as u64,
            cpu_record_ms: f.cpu_record_ms,
            cpu_submit_ms: f.cpu_submit_ms,
            cpu_wait_ms: f.cpu_wait_ms,
            frame_ms: f.frame_ms,
            passes: f.passes.iter().map(|(name, gpu_ms)| PassTiming { name: name.clone(), gpu_ms: *gpu_ms }).collect(),
            gpu_total_ms: f.gpu_ms,
        })
        .collect()
}

/// What the run kept after pruning, for the metadata and `-v`.
fn features(scene: &Scene, settings: &RenderSettings, r: &ForwardRenderer<'_>) -> Vec<String> {
    let mut f = vec![
        format!("reflections:{:?}", settings.reflections).to_lowercase(),
        format!("msaa:{}", settings.msaa),
        format!("hdr:{:?}", r.config().hdr_format).to_lowercase(),
        format!("passes:{}", r.desc.name),
    ];
    if settings.reflections != ReflectionMode::Off {
        f.push(format!("probes:{}", r.probe_count()));
        f.push(format!("prefilter:{:?}", settings.prefilter).to_lowercase());
    }
    f.push(format!("dynamic_objects:{}", scene.instances.iter().filter(|i| i.is_dynamic()).count()));
    f
}

/// One profiled configuration.
pub struct Profiled {
    pub run: ProfileRun,
    /// The probe bake at load, when reflections are on.
    pub bake: Option<BakeTimings>,
    /// The per-frame render pass, for the bandwidth model.
    pub pass: crate::passes::desc::RenderPassDesc,
}

/// Render `warmup + frames` frames and keep the last `frames`.
pub fn profile(ctx: &Context, scene: &Scene, settings: &RenderSettings, warmup: u32, frames: u32) -> Result<Profiled, Error> {
    let mut s = settings.clone();
    s.frames = warmup + frames;
    let mut r = ForwardRenderer::new(ctx, scene, &s)?;
    let out = r.render(scene)?;
    let meta = ProfileMeta {
        device: ctx.info.name.clone(),
        driver: format!("{} {}", ctx.info.driver_name, ctx.info.driver_version),
        mesa_version: mesa_version(ctx),
        lp_num_threads: std::env::var("LP_NUM_THREADS").ok(),
        width: s.width,
        height: s.height,
        scene: scene.source.clone(),
        features: features(scene, &s, &r),
        warmup,
        frames,
        timestamp_period_ns: ctx.info.timestamp_period_ns,
        timestamps: out.frames.iter().any(|f| f.gpu_ms.is_some()),
    };
    let bake = r.probe().map(|p| p.timings);
    Ok(Profiled { run: ProfileRun::new(meta, samples(&out.frames, warmup)), bake, pass: r.desc.clone() })
}

/// Median of the floor's frame time at a size.
pub fn floor_ms(ctx: &Context, width: u32, height: u32, warmup: u32, frames: u32) -> Result<f64, Error> {
    let stats = crate::vk::run_floor(ctx, width, height, warmup + frames)?;
    let kept: Vec<f64> = stats.iter().skip(warmup as usize).map(|f| f.gpu_ms.unwrap_or(f.frame_ms)).collect();
    Ok(crate::render::median(&kept).unwrap_or(f64::NAN))
}

/// Interleaved rounds per size in the suite (see `suite`).
pub const SUITE_ROUNDS: u32 = 3;

/// The standard matrix: the built-in room at three sizes × three reflection
/// modes, each against the floor at its size.
pub fn suite(ctx: &Context, scene: &Scene, warmup: u32, frames: u32, sizes: &[(u32, u32)]) -> Result<SuiteResult, Error> {
    let mut rows = Vec::new();
    let mut bake_ms = None;
    for &(w, h) in sizes {
        let floor = floor_ms(ctx, w, h, warmup, frames)?;
        // Interleaved rounds (off, infinite, local, off, ...) pooled per mode:
        // a machine whose speed drifts (a shared host, thermals) then slows
        // every mode alike, which is what the small local-versus-infinite
        // difference needs.
        let modes = [ReflectionMode::Off, ReflectionMode::Infinite, ReflectionMode::Local];
        let per_round = frames.div_ceil(SUITE_ROUNDS).max(1);
        let mut pooled: Vec<Option<ProfileRun>> = vec![None, None, None];
        for _ in 0..SUITE_ROUNDS {
            for (k, &mode) in modes.iter().enumerate() {
                let settings = RenderSettings { width: w, height: h, reflections: mode, ..RenderSettings::default() };
                let Profiled { run, bake, .. } = profile(ctx, scene, &settings, warmup, per_round)?;
                if mode == ReflectionMode::Local && bake_ms.is_none() {
                    bake_ms = bake
                        .map(|b| b.faces_ms.unwrap_or(0.0) + b.prefilter_ms.unwrap_or(0.0))
                        .filter(|v| *v > 0.0)
                        .or(bake.map(|b| b.wall_ms));
                }
                pooled[k] = Some(match pooled[k].take() {
                    None => run,
                    Some(mut all) => {
                        all.frames.extend(run.frames);
                        ProfileRun::new(all.meta, all.frames)
                    }
                });
            }
        }
        for (&mode, run) in modes.iter().zip(pooled) {
            let Some(run) = run else { continue };
            // Frame cost: the GPU time between pass boundaries where there are
            // timestamps (what the device spent), else submit-to-submit time.
            let cost = run.summary.gpu_total.as_ref().unwrap_or(&run.summary.frame);
            let name = format!("{w}x{h} reflections {}", format!("{mode:?}").to_lowercase());
            log::info!("suite: {name}: median {:.2} ms, floor {floor:.2} ms", cost.median);
            rows.push(SuiteRow {
                config: name,
                width: w,
                height: h,
                reflections: format!("{mode:?}").to_lowercase(),
                dynamic: None,
                median_ms: cost.median,
                p99_ms: cost.p99,
                floor_ms: floor,
                ratio_to_floor: cost.median / floor,
                main_pass_ms: run.summary.pass("forward").map(|s| s.median),
                dynamic_pass_ms: None,
            });
        }
    }
    // The bake's yardstick: a local-reflection frame with the bake's pixel count.
    let probe_size = RenderSettings::default().probe_size;
    let (w, h) = (3 * probe_size, 2 * probe_size);
    let settings = RenderSettings { width: w, height: h, reflections: ReflectionMode::Local, ..RenderSettings::default() };
    let Profiled { run, .. } = profile(ctx, scene, &settings, warmup, frames)?;
    let main = run
        .summary
        .pass("forward")
        .map(|p| p.median)
        .or(run.summary.gpu_total.as_ref().map(|g| g.median))
        .unwrap_or(run.summary.frame.median);
    let bake_frame = Some(BakeFrame { probe_size, width: w, height: h, main_pass_ms: main });
    let meta = SuiteMeta {
        device: ctx.info.name.clone(),
        driver: format!("{} {}", ctx.info.driver_name, ctx.info.driver_version),
        mesa_version: mesa_version(ctx),
        lp_num_threads: std::env::var("LP_NUM_THREADS").ok(),
        scene: scene.source.clone(),
        warmup,
        frames,
        timestamp_period_ns: ctx.info.timestamp_period_ns,
        timestamps: ctx.info.timestamp_period_ns > 0.0,
    };
    Ok(SuiteResult { meta, rows, bake_ms, bake_frame })
}
