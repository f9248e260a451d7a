//! `refllab profile`: the command-line half (the library's `bench` and
//! `profile` modules do the work). Part of the binary, so it may use clap.

use std::path::PathBuf;

use refllab::Error;
use refllab::profile::report;
use refllab::render::RenderSettings;
use refllab::vk::Context;

#[derive(clap::Args)]
pub struct ProfileArgs {
    /// A .gltf or .glb file; the built-in room when absent.
    pub scene: Option<PathBuf>,
    /// Frames to measure, after the warm-up.
    #[arg(long, default_value_t = 120, value_parser = clap::value_parser!(u32).range(1..=1_000_000))]
    pub frames: u32,
    /// Animation time step: frame N is drawn at N / fps seconds (1 to 1000).
    #[arg(long, default_value = "60", value_parser = crate::parse_fps)]
    pub fps: refllab::scene::Clock,
    /// Frames rendered first and dropped (shader compilation, caches).
    #[arg(long, default_value_t = 30)]
    pub warmup: u32,
    /// Output size, WxH (or use --preset).
    #[arg(long, value_parser = crate::parse_size, conflicts_with = "preset")]
    pub size: Option<(u32, u32)>,
    /// nexus10 (2560x1600, the tablet in Arm's talk), 1080p, 720p or 360p.
    #[arg(long, value_parser = parse_preset)]
    pub preset: Option<(u32, u32)>,
    /// Every frame's numbers and the summary, as JSON (written atomically).
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// One row per frame, as CSV (written atomically).
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// Frame time per frame with per-pass stacks, next to the distribution (PNG).
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Size of the --plot image, WxH.
    #[arg(long, default_value = "1200x500", value_parser = crate::parse_size)]
    pub plot_size: (u32, u32),
    /// Run the standard benchmark matrix instead of one configuration (at
    /// 640x360, 1280x720 and 2560x1600, or only at --size / --preset).
    #[arg(long)]
    pub suite: bool,
    /// Print per-pass median ratios between two runs' JSON files, B against A.
    #[arg(long, num_args = 2, value_names = ["A", "B"])]
    pub compare: Option<Vec<PathBuf>>,
    /// Where the frame's milliseconds go: the frame again without each
    /// shader variant's draws, and with none, interleaved (see `breakdown`).
    #[arg(long, conflicts_with_all = ["suite", "compare"])]
    pub breakdown: bool,
    #[command(flatten)]
    pub refl: crate::ReflArgs,
    #[command(flatten)]
    pub load: crate::SceneArgs,
    /// MSAA sample count, resolved inside the render pass.
    #[arg(long, default_value_t = 1, value_parser = crate::parse_msaa)]
    pub msaa: u32,
    #[command(flatten)]
    pub gpu: crate::GpuArgs,
}

fn parse_preset(s: &str) -> Result<(u32, u32), String> {
    refllab::bench::preset(s).ok_or_else(|| {
        let names: Vec<&str> = refllab::bench::PRESETS.iter().map(|p| p.0).collect();
        format!("unknown preset {s:?}; presets: {}", names.join(", "))
    })
}

fn report_err(e: report::ReportError) -> Error {
    Error::Image(e.to_string())
}

pub fn run(a: ProfileArgs) -> Result<u8, Error> {
    if let Some(paths) = &a.compare {
        let load = |p: &PathBuf| report::load_json(p).map_err(|e| Error::Usage(format!("{}: {e}", p.display())));
        let (x, y) = (load(&paths[0])?, load(&paths[1])?);
        print!("{}", report::compare(&x, &y));
        return Ok(0);
    }
    let mut scene = a.load.load(a.scene.as_deref())?;
    scene.clock = a.fps;
    let ctx = Context::new(&a.gpu.context_options())?;
    if a.suite {
        let sizes = match a.size.or(a.preset) {
            Some(one) => vec![one],
            None => vec![(640, 360), (1280, 720), (2560, 1600)],
        };
        let result = refllab::bench::suite(&ctx, &scene, a.warmup, a.frames, &sizes)?;
        print!("{}", refllab::profile::print_suite(&result));
        if let Some(p) = &a.json {
            report::save_json(p, &result).map_err(report_err)?;
        }
        return Ok(0);
    }
    if a.plot.is_some() && (a.plot_size.0 < 320 || a.plot_size.1 < 200 || a.plot_size.0 > 8192 || a.plot_size.1 > 8192) {
        return Err(Error::Usage(format!("--plot-size {}x{} out of range (320x200 to 8192x8192)", a.plot_size.0, a.plot_size.1)));
    }
    let (w, h) = a.size.or(a.preset).unwrap_or((1280, 720));
    let mut settings = RenderSettings { width: w, height: h, msaa: a.msaa, ..RenderSettings::default() };
    a.refl.apply(&mut settings)?;
    a.refl.resolve_auto(&ctx, &mut scene, &settings)?;
    if a.breakdown {
        let b = refllab::breakdown::breakdown(&ctx, &scene, &settings, a.warmup, a.frames)?;
        print!("{}", b.table());
        return Ok(0);
    }
    let refllab::bench::Profiled { run, bake, graph, planar_share } = refllab::bench::profile(&ctx, &scene, &settings, a.warmup, a.frames)?;
    print!("{}", report::print_table(&run));
    if let Some(b) = bake {
        let ms = |v: Option<f64>| v.map(|v| format!("{v:.2} ms")).unwrap_or_else(|| "n/a".into());
        println!("probe bake (once, at load): faces {}, prefilter {}, {:.1} ms wall", ms(b.faces_ms), ms(b.prefilter_ms), b.wall_ms);
    }
    let (mut rows, _) = refllab::profile::bandwidth::frame_breakdown(&graph, w, h);
    if let Some(share) = planar_share {
        println!("planar pass: {:.1}% of its image rendered per frame on average", 100.0 * share);
    }
    let total = refllab::profile::bandwidth::scale_pass(&mut rows, refllab::passes::dynamic::PLANAR_PASS, planar_share.unwrap_or(1.0));
    print!("{}", refllab::profile::bandwidth::print_bandwidth(&rows, &total));
    refllab::bench::ProfileOutputs { json: a.json, csv: a.csv, plot: a.plot, plot_size: a.plot_size }.write(&run)?;
    Ok(0)
}
