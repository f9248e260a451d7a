//! `refllab profile`: per-frame numbers from the renderer, turned into
//! [`crate::profile`] runs, and the standard benchmark suite.
//!
//! Warm-up frames are rendered and dropped: lavapipe compiles shaders at the
//! first draw that uses a pipeline (40–60 ms each with a cold cache), and
//! caches and clocks settle on real GPUs. The suite measures every
//! configuration in one process against a floor at the same size (one
//! full-screen textured pass), so its ratios hold on any device.

use crate::Error;
use crate::passes::forward::{ReflectionMode, draw_list};
use crate::profile::{BakeFrame, FrameSample, PairedCorrection, PassTiming, ProfileMeta, ProfileRun, SuiteMeta, SuiteResult, SuiteRow};
use crate::render::{FrameStats, RenderSettings, frame_cost};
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

/// What the run kept after pruning, for the metadata and `-v`. The counts
/// (`probes`, `probe_sets`, `set_layouts`, `pipelines`, `descriptor_sets`)
/// come from the renderer's objects, not from the settings.
fn features(scene: &Scene, settings: &RenderSettings, r: &ForwardRenderer<'_>) -> Vec<String> {
    let c = r.resource_counts();
    let mut f = vec![
        format!("reflections:{:?}", settings.reflections).to_lowercase(),
        format!("msaa:{}", settings.msaa),
        format!("hdr:{:?}", r.config().hdr_format).to_lowercase(),
        format!("passes:{}", r.desc.name),
        format!("frame:{}", r.graph().names().join("+")),
        format!("probes:{}", c.probe_cubes),
        format!("probe_sets:{}", c.probe_sets),
        format!("set_layouts:{}", c.mesh_set_layouts),
        format!("pipelines:{}", c.mesh_pipelines),
        format!("descriptor_sets:{}", c.descriptor_sets),
        format!("fragment_constants:{}", if r.flat_constants() { "flat" } else { "uniform" }),
        match r.srgb_in_shader() {
            (0, false) => "srgb:formats".to_string(),
            (n, encodes) => format!("srgb:shader(linear10_textures:{n},output:{})", if encodes { "encoded" } else { "srgb" }),
        },
    ];
    if c.probe_cubes > 0 {
        f.push(format!("prefilter:{:?}", settings.prefilter).to_lowercase());
    }
    if settings.reflections == ReflectionMode::Local {
        f.push(format!("contained_draws:{}/{}", r.contained_count(scene, 0.0), draw_list(scene, 0.0, &|_, _| false).len()));
    }
    f.push(format!("dynamic_objects:{}", scene.instances.iter().filter(|i| i.is_dynamic()).count()));
    let reason = crate::passes::dynamic::choose_reflector(scene, settings, c.probe_cubes > 0).err();
    f.push(match r.dynamic_graph() {
        Some(g) => format!("dynamic:{}", g.names().join("+")),
        None => format!("dynamic:none ({})", reason.unwrap_or("pruned")),
    });
    let two = r.probe_count() > 1;
    f.push(match crate::passes::dynamic::choose_cube(scene, settings, c.probe_cubes > 0, two) {
        Ok(_) if c.cube_images > 0 => format!("dynamic_cube:{}", settings.dynamic_cube.name()),
        Ok(_) => "dynamic_cube:none (pruned)".into(),
        Err(why) => format!("dynamic_cube:none ({why})"),
    });
    f.push(format!("dynamic_images:{}", c.dynamic_images));
    f.push(format!("dynamic_pipelines:{}", c.dynamic_pipelines));
    f
}

/// One profiled configuration.
pub struct Profiled {
    pub run: ProfileRun,
    /// The probe bake at load, when reflections are on.
    pub bake: Option<BakeTimings>,
    /// The fullest frame's passes (the dynamic ones included), for the
    /// bandwidth model.
    pub graph: crate::passes::graph::FrameGraph,
    /// The share of the planar image the frames rendered (`planar_reach`;
    /// None without a planar pass): the bandwidth model's planar row.
    pub planar_share: Option<f64>,
}

/// The metadata of a run of `frames` frames after `warmup`.
fn meta(ctx: &Context, scene: &Scene, s: &RenderSettings, r: &ForwardRenderer<'_>, warmup: u32, frames: u32, timed: bool) -> ProfileMeta {
    ProfileMeta {
        device: ctx.info.name.clone(),
        driver: format!("{} {}", ctx.info.driver_name, ctx.info.driver_version),
        mesa_version: mesa_version(ctx),
        lp_num_threads: std::env::var("LP_NUM_THREADS").ok(),
        width: s.width,
        height: s.height,
        scene: scene.source.clone(),
        features: features(scene, s, r),
        warmup,
        frames,
        timestamp_period_ns: ctx.info.timestamp_period_ns,
        timestamps: timed,
        os: crate::platform::os_version(),
    }
}

/// Where a profile's files go (`--json`, `--csv`, `--plot`).
pub struct ProfileOutputs {
    pub json: Option<std::path::PathBuf>,
    pub csv: Option<std::path::PathBuf>,
    pub plot: Option<std::path::PathBuf>,
    pub plot_size: (u32, u32),
}

impl ProfileOutputs {
    /// Write each requested file (atomically).
    pub fn write(&self, run: &ProfileRun) -> Result<(), Error> {
        let report_err = |e: crate::profile::report::ReportError| Error::Image(e.to_string());
        if let Some(p) = &self.json {
            crate::profile::report::save_json(p, run).map_err(report_err)?;
        }
        if let Some(p) = &self.csv {
            crate::profile::report::write_atomic(p, crate::profile::report::to_csv(run).as_bytes())
                .map_err(|source| Error::Io { path: p.display().to_string(), source })?;
        }
        if let Some(p) = &self.plot {
            crate::profile::plot::plot(run, p, self.plot_size.0, self.plot_size.1).map_err(Error::Image)?;
        }
        Ok(())
    }

    pub fn paths(&self) -> Vec<std::path::PathBuf> {
        [&self.json, &self.csv, &self.plot].into_iter().flatten().cloned().collect()
    }
}

/// Render `warmup + frames` frames and keep the last `frames`.
pub fn profile(ctx: &Context, scene: &Scene, settings: &RenderSettings, warmup: u32, frames: u32) -> Result<Profiled, Error> {
    let mut s = settings.clone();
    s.frames = warmup + frames;
    let mut r = ForwardRenderer::new(ctx, scene, &s)?;
    let out = r.render(scene)?;
    let timed = out.frames.iter().any(|f| f.gpu_ms.is_some());
    let mut meta = meta(ctx, scene, &s, &r, warmup, frames, timed);
    meta.features.extend(
        overdraw(&out.frames[warmup.min(out.frames.len() as u32) as usize..], s.width, s.height).map(|o| format!("overdraw:{o:.2}")),
    );
    meta.features.extend(
        shaded(&out.frames[warmup.min(out.frames.len() as u32) as usize..], s.width, s.height, s.msaa).map(|o| format!("shaded:{o:.2}")),
    );
    let bake = r.probe().map(|p| p.timings);
    // The bandwidth model reads the fullest frame the renderer records (with
    // its dynamic passes, when the scene has them), not only the static one.
    let graph = r.dynamic_graph().unwrap_or(r.graph()).clone();
    let planar_share = r.planar_share();
    Ok(Profiled { run: ProfileRun::new(meta, samples(&out.frames, warmup)), bake, graph, planar_share })
}

/// Fragments shaded per pixel, the median over `frames` (None without
/// pipeline statistics). 1.0 is every pixel shaded once; the two-subpass
/// frame adds its tone-map triangle's one per pixel.
pub fn overdraw(frames: &[FrameStats], width: u32, height: u32) -> Option<f64> {
    let per_pixel: Vec<f64> = frames.iter().filter_map(|f| f.fragments).map(|n| n as f64 / f64::from(width * height)).collect();
    crate::render::median(&per_pixel)
}

/// Fragments per pixel that passed the depth test, the median over
/// `frames` (None without precise occlusion queries): what an early-depth
/// device shades, so what the draw order can lower. Pixels that show only
/// the clear colour count 0, so a frame drawn perfectly front to back with
/// no uncovered pixel reads 1.0.
pub fn shaded(frames: &[FrameStats], width: u32, height: u32, msaa: u32) -> Option<f64> {
    let samples = f64::from(width * height) * f64::from(msaa.max(1));
    let per_pixel: Vec<f64> = frames.iter().filter_map(|f| f.shaded).map(|n| n as f64 / samples).collect();
    crate::render::median(&per_pixel)
}

/// The floor at a size, warmed up, to take turns with the configurations
/// it divides (see [`crate::vk::Floor`]).
pub fn warm_floor<'c>(ctx: &'c Context, width: u32, height: u32, warmup: u32) -> Result<crate::vk::Floor<'c>, Error> {
    let mut floor = crate::vk::Floor::new(ctx, width, height)?;
    floor.render_frames(warmup.max(1))?;
    Ok(floor)
}

/// Frames each configuration renders per turn when the suite interleaves
/// them (see `suite`).
pub const SUITE_BURST: u32 = 2;

/// A frame's main-pass cost: the forward pass's GPU time where timed, else
/// the frame's GPU time, else its wall time.
fn main_pass(f: &FrameStats) -> f64 {
    f.passes.iter().find(|(n, _)| n == "forward").map(|(_, ms)| *ms).or(f.gpu_ms).unwrap_or(f.frame_ms)
}

/// The median over `frames` of the dynamic passes' GPU time (the planar
/// pass and its mip chain), among frames that ran them.
fn dynamic_ms(frames: &[FrameStats]) -> Option<f64> {
    let per: Vec<f64> = frames
        .iter()
        .map(|f| f.passes.iter().filter(|(n, _)| n != crate::passes::forward::MAIN_PASS).map(|p| p.1).sum::<f64>())
        .filter(|&ms| ms > 0.0)
        .collect();
    crate::render::median(&per)
}

/// The first, second and third quartiles of `v` (linear interpolation).
pub(crate) fn quartiles(v: &[f64]) -> Option<[f64; 3]> {
    let mut v: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let at = |q: f64| {
        let x = q * (v.len() - 1) as f64;
        let (i, f) = (x.floor() as usize, x.fract());
        v[i] + (v[(i + 1).min(v.len() - 1)] - v[i]) * f
    };
    Some([at(0.25), at(0.5), at(0.75)])
}

/// The standard matrix: the built-in room at three sizes × three reflection
/// modes, each against the floor at its size.
///
/// The modes of a size and the floor live side by side in one process and
/// take turns of `SUITE_BURST` frames (the order rotating each round), after
/// each has rendered its warm-up (`take_turns`); the floor was once measured
/// alone before the modes, and the ratios to it then moved by a third from
/// run to run with the host. A shared host's speed drifts over seconds (here it
/// halves for a second at a time), so turns a fraction of a second apart
/// see the same machine. That is what the small local-versus-infinite
/// difference needs: besides the pooled medians, each round gives a paired
/// correction (local − infinite) / local from the two turns' medians, and the
/// suite reports the median and quartiles of those; likewise each mode's turn
/// against the floor's turn (`SuiteRow::ratio_paired`).
pub fn suite(ctx: &Context, scene: &Scene, warmup: u32, frames: u32, sizes: &[(u32, u32)]) -> Result<SuiteResult, Error> {
    let mut rows = Vec::new();
    let mut corrections = Vec::new();
    let mut bake_ms = None;
    // Local twice: without the dynamic pass (paired with infinite for the
    // local correction: the same main pass) and with it (the dynamic share).
    let modes =
        [(ReflectionMode::Off, false), (ReflectionMode::Infinite, false), (ReflectionMode::Local, false), (ReflectionMode::Local, true)];
    for &(w, h) in sizes {
        let mut renderers = Vec::with_capacity(modes.len());
        for &(mode, dynamic) in &modes {
            let settings =
                RenderSettings { width: w, height: h, reflections: mode, dynamic, frames: warmup.max(1), ..RenderSettings::default() };
            let mut r = ForwardRenderer::new(ctx, scene, &settings)?;
            r.render(scene)?;
            if mode == ReflectionMode::Local && bake_ms.is_none() {
                bake_ms = r
                    .probe()
                    .map(|p| p.timings)
                    .map(|b| b.faces_ms.unwrap_or(0.0) + b.prefilter_ms.unwrap_or(0.0))
                    .filter(|v| *v > 0.0)
                    .or(r.probe().map(|p| p.timings.wall_ms));
            }
            renderers.push((settings, r));
        }
        let Rounds { kept, floor, paired, floor_ratios } = take_turns(scene, &mut renderers, warm_floor(ctx, w, h, warmup)?, frames)?;
        if let Some([q1, median, q3]) = quartiles(&paired) {
            corrections.push(PairedCorrection {
                width: w,
                height: h,
                rounds: paired.len() as u32,
                median_pct: median,
                q1_pct: q1,
                q3_pct: q3,
            });
        }
        for (((&(mode, _), (settings, r)), stats), ratios) in modes.iter().zip(&renderers).zip(kept).zip(&floor_ratios) {
            let timed = stats.iter().any(|f| f.gpu_ms.is_some());
            let n = stats.len() as u32;
            let run = ProfileRun::new(meta(ctx, scene, settings, r, warmup, n, timed), samples(&stats, 0));
            // Frame cost: the GPU time between pass boundaries where there are
            // timestamps (what the device spent), else submit-to-submit time.
            let cost = run.summary.gpu_total.as_ref().unwrap_or(&run.summary.frame);
            // Whether the frames ran the dynamic pass (pruned where the scene or the mode has none).
            let dynamic = r.dynamic_graph().is_some();
            let name = format!("{w}x{h} reflections {}{}", format!("{mode:?}").to_lowercase(), if dynamic { " dynamic" } else { "" });
            log::info!("suite: {name}: median {:.2} ms, floor {floor:.2} ms", cost.median);
            rows.push(SuiteRow {
                config: name,
                width: w,
                height: h,
                reflections: format!("{mode:?}").to_lowercase(),
                dynamic: Some(dynamic),
                median_ms: cost.median,
                p99_ms: cost.p99,
                floor_ms: floor,
                ratio_to_floor: cost.median / floor,
                ratio_paired: quartiles(ratios),
                main_pass_ms: run.summary.pass("forward").map(|s| s.median),
                dynamic_pass_ms: dynamic.then(|| dynamic_ms(&stats)).flatten(),
            });
        }
    }
    let bake_frame = Some(bake_yardstick(ctx, scene, warmup, frames)?);
    let meta = suite_meta(ctx, scene, warmup, frames);
    Ok(SuiteResult { meta, rows, bake_ms, bake_frame, corrections })
}

/// What the suite's rounds at one size measured.
struct Rounds {
    /// Per configuration, its frames.
    kept: Vec<Vec<FrameStats>>,
    /// The floor's median over its turns.
    floor: f64,
    /// Per round, the local correction (local − infinite) / local in percent.
    paired: Vec<f64>,
    /// Per configuration, per round: its turn's median frame / the floor's turn's.
    floor_ratios: Vec<Vec<f64>>,
}

/// The suite's rounds at one size: each round every configuration and the
/// floor take a turn of `SUITE_BURST` frames, the order rotating, so each
/// ratio (to the floor, local to infinite) is of frames a fraction of a
/// second apart. `renderers` are off, infinite, local, local with the dynamic pass.
fn take_turns(
    scene: &Scene,
    renderers: &mut [(RenderSettings, ForwardRenderer<'_>)],
    mut floor: crate::vk::Floor<'_>,
    frames: u32,
) -> Result<Rounds, Error> {
    let n = renderers.len();
    let rounds = frames.div_ceil(SUITE_BURST).max(1) as usize;
    let mut kept: Vec<Vec<FrameStats>> = vec![Vec::new(); n];
    let mut floor_frames: Vec<FrameStats> = Vec::new();
    let mut paired = Vec::with_capacity(rounds);
    let mut floor_ratios: Vec<Vec<f64>> = vec![Vec::with_capacity(rounds); n];
    let turn_median = |stats: &[FrameStats], f: fn(&FrameStats) -> f64| crate::render::median(&stats.iter().map(f).collect::<Vec<_>>());
    for round in 0..rounds {
        let mut main = vec![f64::NAN; n];
        let mut whole = vec![f64::NAN; n];
        let mut floor_turn = f64::NAN;
        // Turn `n` is the floor's.
        for j in 0..=n {
            let k = (round + j) % (n + 1);
            if k == n {
                let stats = floor.render_frames(SUITE_BURST)?;
                floor_turn = turn_median(&stats, frame_cost).unwrap_or(f64::NAN);
                floor_frames.extend(stats);
                continue;
            }
            let stats = renderers[k].1.render_frames(scene, SUITE_BURST)?;
            main[k] = turn_median(&stats, main_pass).unwrap_or(f64::NAN);
            whole[k] = turn_median(&stats, frame_cost).unwrap_or(f64::NAN);
            kept[k].extend(stats);
        }
        let (inf, local) = (main[1], main[2]);
        if local > 0.0 && inf.is_finite() {
            paired.push(100.0 * (local - inf) / local);
        }
        for (ratios, t) in floor_ratios.iter_mut().zip(whole) {
            if floor_turn > 0.0 && t.is_finite() {
                ratios.push(t / floor_turn);
            }
        }
    }
    let floor = crate::render::median(&floor_frames.iter().map(frame_cost).collect::<Vec<_>>()).unwrap_or(f64::NAN);
    Ok(Rounds { kept, floor, paired, floor_ratios })
}

/// The bake's yardstick: a local-reflection frame with the bake's pixel count.
fn bake_yardstick(ctx: &Context, scene: &Scene, warmup: u32, frames: u32) -> Result<BakeFrame, Error> {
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
    Ok(BakeFrame { probe_size, width: w, height: h, main_pass_ms: main })
}

fn suite_meta(ctx: &Context, scene: &Scene, warmup: u32, frames: u32) -> SuiteMeta {
    SuiteMeta {
        device: ctx.info.name.clone(),
        driver: format!("{} {}", ctx.info.driver_name, ctx.info.driver_version),
        mesa_version: mesa_version(ctx),
        lp_num_threads: std::env::var("LP_NUM_THREADS").ok(),
        scene: scene.source.clone(),
        warmup,
        frames,
        timestamp_period_ns: ctx.info.timestamp_period_ns,
        timestamps: ctx.info.timestamp_period_ns > 0.0,
    }
}
