//! The `refllab` command line. Only this file uses `anyhow`-style reporting;
//! the library's errors are typed and mapped to exit codes here:
//! 0 ok, 1 runtime or Vulkan failure, 2 usage, 3 bad scene input,
//! 4 validation failure.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod accuracy_cmd;
mod prefilter_cmd;
mod profile_cmd;
mod truth_cmd;
mod window_cmd;

use refllab::Error;
use refllab::passes::bake::Prefilter;
use refllab::passes::desc::Format;
use refllab::passes::forward::ReflectionMode;
use refllab::render::{RenderSettings, ValidationReport, median};
use refllab::vk::{Context, ContextOptions};

#[derive(Parser)]
#[command(name = "refllab", version, about = "Local-cubemap reflections on a tile-friendly Vulkan renderer")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(clap::Args, Clone)]
pub struct GpuArgs {
    /// Use this device: an index from `refllab devices`, or part of its name.
    #[arg(long)]
    pub device: Option<String>,
    /// Enable the Khronos validation layer with synchronisation validation and
    /// best practices (with Arm's checks); exit 4 on any error, any warning not
    /// on the allow-list, or a NaN/Inf in the HDR frame.
    #[arg(long)]
    pub validate: bool,
}

impl GpuArgs {
    pub fn context_options(&self) -> ContextOptions {
        // REFLLAB_MEMORY_LIMIT (bytes) is the out-of-memory tests' fault injection.
        let memory_limit = std::env::var("REFLLAB_MEMORY_LIMIT").ok().and_then(|v| v.parse().ok());
        ContextOptions { validation: self.validate, device: self.device.clone(), memory_limit, surface: None }
    }
}

#[derive(clap::Args, Clone)]
pub struct SceneArgs {
    /// Let the scene's buffer and image URIs name files outside its folder
    /// (absolute paths, '..' above it, symlinks out of it). Refused by
    /// default with exit 3, naming the URI's JSON pointer.
    #[arg(long)]
    pub allow_outside_uris: bool,
}

impl SceneArgs {
    /// The scene at `path` (the built-in room when `None`), checked to exist.
    pub fn load(&self, path: Option<&std::path::Path>) -> Result<refllab::scene::Scene, Error> {
        if let Some(path) = path.filter(|p| !p.exists()) {
            return Err(Error::Usage(format!("scene file {} does not exist", path.display())));
        }
        let options = refllab::scene::gltf_load::LoadOptions { allow_outside_uris: self.allow_outside_uris };
        Ok(refllab::load_scene_with(path, options)?)
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum OnOff {
    On,
    Off,
}

fn parse_scale(s: &str) -> Result<f32, String> {
    match s.parse::<f32>() {
        Ok(v) if (0.125..=1.0).contains(&v) => Ok(v),
        _ => Err(format!("{s:?} is not a scale from 0.125 to 1")),
    }
}

#[derive(clap::Args, Clone)]
pub struct ReflArgs {
    /// off: no probe, no bake, no reflection code; infinite: the uncorrected
    /// cubemap lookup (Arm's "wrong reflections"); local: box-projected.
    #[arg(long, value_enum, default_value_t = Reflections::Local)]
    reflections: Reflections,
    /// Probe cube face size, when the probe does not give one; `auto` (with
    /// --max-error, render/bake/profile): per probe, the smallest size whose
    /// reflection error on the scene's camera stays under the budget.
    #[arg(long, default_value = "256", value_parser = parse_probe_size)]
    probe_size: ProbeSize,
    /// The error budget of --probe-size auto: RMSE of the reflection term, linear HDR (see `refllab accuracy`).
    #[arg(long)]
    max_error: Option<f64>,
    /// Mip-chain prefilter: ggx (glTF materials are GGX: a roughness-0 mirror stays sharp) or
    /// gaussian (AMD CubeMapGen's 8° base filter from Arm's talk: the talk's softer look).
    #[arg(long, value_enum, default_value_t = PrefilterArg::Ggx)]
    prefilter: PrefilterArg,
    /// GGX samples per texel (--prefilter ggx).
    #[arg(long, default_value_t = refllab::passes::bake::DEFAULT_GGX_SAMPLES, value_parser = clap::value_parser!(u32).range(1..=65536))]
    ggx_samples: u32,
    /// Bake passes after the first, each with the previous result as the
    /// environment, so mirrors and metals inside a probe reflect (Unity's
    /// "Reflection Bounces"). 0: metals in the bake are black.
    #[arg(long, default_value_t = refllab::render::DEFAULT_BAKE_BOUNCES, value_parser = clap::value_parser!(u32).range(0..=8))]
    bake_bounces: u32,
    /// Use a prefiltered cubemap made elsewhere instead of baking: a directory
    /// of face images (px nx py ny pz nz, or CubeMapGen's c00..c05) or a .ktx2 file.
    #[arg(long)]
    cubemap: Option<PathBuf>,
    /// Face naming and orientation of --cubemap DIR.
    #[arg(long, value_enum, default_value_t = LayoutArg::Vulkan)]
    cubemap_layout: LayoutArg,
    /// Keep the separate tone-map subpass where the one-subpass frame (tone
    /// map in the mesh shader, no HDR attachment) would apply.
    #[arg(long)]
    tonemap_subpass: bool,
    /// Runtime reflections of dynamic objects (the planar pass): on or off, for comparison.
    #[arg(long, value_enum, default_value_t = OnOff::On)]
    dynamic: OnOff,
    /// The planar reflection pass's resolution, a fraction of the frame's (0.125 to 1).
    #[arg(long, default_value_t = 0.5, value_parser = parse_scale)]
    dynamic_scale: f32,
    /// The dynamic cube of non-planar reflectors (the chrome sphere): all six
    /// faces each frame, one face per frame (time-sliced; the default, as
    /// engines ship it), or none.
    #[arg(long, value_enum, default_value_t = CubeArg::OneFace)]
    dynamic_cube: CubeArg,
}

#[derive(clap::ValueEnum, Clone, Copy, PartialEq, Eq)]
enum CubeArg {
    EveryFrame,
    OneFace,
    Off,
}

#[derive(clap::ValueEnum, Clone, Copy, PartialEq, Eq)]
pub enum LayoutArg {
    Vulkan,
    Cubemapgen,
}

impl From<LayoutArg> for refllab::cubemap::FaceLayout {
    fn from(l: LayoutArg) -> Self {
        match l {
            LayoutArg::Vulkan => refllab::cubemap::FaceLayout::Vulkan,
            LayoutArg::Cubemapgen => refllab::cubemap::FaceLayout::CubeMapGen,
        }
    }
}

#[derive(clap::ValueEnum, Clone, Copy, PartialEq, Eq)]
enum OutputArg {
    Color,
    Reflection,
}

#[derive(clap::ValueEnum, Clone, Copy, PartialEq, Eq)]
enum Reflections {
    Off,
    Infinite,
    Local,
}

#[derive(clap::ValueEnum, Clone, Copy, PartialEq, Eq)]
pub enum PrefilterArg {
    Gaussian,
    Ggx,
}

impl ReflArgs {
    pub fn apply(&self, s: &mut RenderSettings) -> Result<(), Error> {
        if let Some(path) = &self.cubemap {
            if !path.exists() {
                return Err(Error::Usage(format!("cubemap {} does not exist", path.display())));
            }
            let layout = self.cubemap_layout.into();
            s.cubemap = Some(std::sync::Arc::new(refllab::cubemap::load(path, layout)?));
        }
        s.reflections = match self.reflections {
            Reflections::Off => ReflectionMode::Off,
            Reflections::Infinite => ReflectionMode::Infinite,
            Reflections::Local => ReflectionMode::Local,
        };
        if let ProbeSize::Fixed(n) = self.probe_size {
            s.probe_size = n;
        }
        s.bake_bounces = self.bake_bounces;
        s.tonemap_subpass = self.tonemap_subpass;
        s.dynamic = self.dynamic == OnOff::On;
        s.dynamic_scale = self.dynamic_scale;
        s.dynamic_cube = match self.dynamic_cube {
            CubeArg::EveryFrame => refllab::passes::dynamic::CubeUpdate::EveryFrame,
            CubeArg::OneFace => refllab::passes::dynamic::CubeUpdate::OneFace,
            CubeArg::Off => refllab::passes::dynamic::CubeUpdate::Off,
        };
        s.prefilter = match self.prefilter {
            PrefilterArg::Gaussian => Prefilter::Gaussian,
            PrefilterArg::Ggx => Prefilter::Ggx { samples: self.ggx_samples },
        };
        Ok(())
    }
}

impl ReflArgs {
    /// Resolve `--probe-size auto`: give `scene`'s probes their sizes for `settings`.
    pub fn resolve_auto(&self, ctx: &Context, scene: &mut refllab::scene::Scene, settings: &RenderSettings) -> Result<(), Error> {
        match (self.probe_size, self.max_error) {
            (ProbeSize::Auto, Some(e)) => refllab::accuracy::auto::apply(ctx, scene, settings, e).map(|_| ()),
            (ProbeSize::Auto, None) => Err(Error::Usage("--probe-size auto needs --max-error E".into())),
            (ProbeSize::Fixed(_), Some(_)) => Err(Error::Usage("--max-error applies to --probe-size auto only".into())),
            (ProbeSize::Fixed(_), None) => Ok(()),
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ProbeSize {
    Fixed(u32),
    Auto,
}

/// The validation layer's verdict for a run with no HDR frame to check:
/// printed, and 4 (validation failed) on any error or disallowed warning.
pub fn layer_verdict(ctx: &Context) -> u8 {
    let log = ctx.debug_log();
    let (errors, warnings) = (log.error_count(), log.disallowed_warnings());
    println!("validation: {errors} error(s), {} disallowed warning(s)", warnings.len());
    if errors > 0 || !warnings.is_empty() { 4 } else { 0 }
}

/// `--fps`: frames per second of animation time (frame N is at N / fps
/// seconds), 1 to 1000.
pub fn parse_fps(s: &str) -> Result<refllab::scene::Clock, String> {
    let fps: f64 = s.parse().map_err(|_| format!("{s:?} is not a number"))?;
    refllab::scene::Clock::fixed(fps)
}

fn parse_probe_size(s: &str) -> Result<ProbeSize, String> {
    if s == "auto" {
        return Ok(ProbeSize::Auto);
    }
    let n: u32 = s.parse().map_err(|_| format!("--probe-size must be a number, got {s:?}"))?;
    refllab::reflect::probe::check_size(n)?;
    Ok(ProbeSize::Fixed(n))
}

#[derive(Subcommand)]
enum Command {
    /// Render a scene headless and write the last frame.
    Render {
        /// A .gltf or .glb file; the built-in room when absent.
        scene: Option<PathBuf>,
        /// Output size, WxH.
        #[arg(long, default_value = "1280x720", value_parser = parse_size)]
        size: (u32, u32),
        /// Frames to render (the last one is written).
        #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=1_000_000))]
        frames: u32,
        /// Animation time step: frame N is drawn at N / fps seconds (1 to 1000).
        #[arg(long, default_value = "60", value_parser = parse_fps)]
        fps: refllab::scene::Clock,
        /// Tone-mapped output image.
        #[arg(long, default_value = "out/frame.png")]
        out: PathBuf,
        /// Also write the linear HDR frame as OpenEXR.
        #[arg(long)]
        hdr_out: Option<PathBuf>,
        /// color: the frame; reflection: only the reflection term, linear HDR, as OpenEXR at --out (what
        /// `refllab truth` traces; the frame minus the reflection-free frame, see `accuracy::GpuTerm`).
        #[arg(long, value_enum, default_value_t = OutputArg::Color)]
        output: OutputArg,
        /// MSAA sample count, resolved inside the render pass.
        #[arg(long, default_value_t = 1, value_parser = parse_msaa)]
        msaa: u32,
        /// Exposure multiplier applied before tone mapping.
        #[arg(long, default_value_t = 1.0)]
        exposure: f32,
        /// HDR attachment format: b10g11r11 (32 bits, the default) or rgba16f.
        #[arg(long, value_parser = parse_hdr_format)]
        hdr_format: Option<Format>,
        #[command(flatten)]
        refl: ReflArgs,
        #[command(flatten)]
        load: SceneArgs,
        #[command(flatten)]
        gpu: GpuArgs,
    },
    /// Bake the scene's probe at load and write the six faces of every mip
    /// (px nx py ny pz nz) as EXR (HDR) and PNG (LDR, coverage in alpha).
    Bake {
        /// A .gltf or .glb file; the built-in room when absent.
        scene: Option<PathBuf>,
        /// Output directory.
        #[arg(long, default_value = "out/probe")]
        out: PathBuf,
        #[command(flatten)]
        refl: ReflArgs,
        #[command(flatten)]
        load: SceneArgs,
        #[command(flatten)]
        gpu: GpuArgs,
    },
    /// Measure per-frame and per-pass cost (median, p95, p99, max, stutters), or run the benchmark suite.
    Profile(profile_cmd::ProfileArgs),
    /// Prefilter level 0 of a cube made elsewhere with the bake's GPU chain; time it, write KTX2, and compare with a reference chain.
    Prefilter(prefilter_cmd::PrefilterArgs),
    /// Trace the CPU reference of the reflection term (f64, no GPU) and write it as EXR, with the reflective-pixel mask as PNG.
    Truth(truth_cmd::TruthArgs),
    /// Sweep reflection settings: error against the ray-traced truth and cost (bake, frame), as report.md/json and pareto.png.
    Accuracy(accuracy_cmd::AccuracyArgs),
    /// List Vulkan devices with their type, versions, memory types and timestampPeriod.
    Devices,
    /// Open a window (WASD/QE + right-drag fly, left-drag orbit; R reflections,
    /// T dynamic pass, B probe boxes, P profile summary, Esc quits).
    Window(window_cmd::WindowArgs),
}

/// The usage line of the subcommand named on the command line, else the top level's.
fn usage() -> String {
    let mut cmd = <Cli as clap::CommandFactory>::command();
    cmd.build();
    let name = std::env::args().nth(1).unwrap_or_default();
    match cmd.find_subcommand_mut(&name) {
        Some(sub) => sub.render_usage().to_string(),
        None => cmd.render_usage().to_string(),
    }
}

pub fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s.split_once(['x', 'X']).ok_or_else(|| format!("expected WxH, got {s:?}"))?;
    let w: u32 = w.trim().parse().map_err(|_| format!("bad width in {s:?}"))?;
    let h: u32 = h.trim().parse().map_err(|_| format!("bad height in {s:?}"))?;
    if w == 0 || h == 0 || w > 16384 || h > 16384 {
        return Err(format!("size {w}x{h} out of range (1..=16384 per side)"));
    }
    Ok((w, h))
}

fn parse_hdr_format(s: &str) -> Result<Format, String> {
    match s {
        "b10g11r11" => Ok(Format::B10G11R11Float),
        "rgba16f" => Ok(Format::Rgba16Float),
        _ => Err(format!("--hdr-format must be b10g11r11 or rgba16f, got {s:?}")),
    }
}

pub fn parse_msaa(s: &str) -> Result<u32, String> {
    match s {
        "1" => Ok(1),
        "4" => Ok(4),
        _ => Err(format!("--msaa must be 1 or 4, got {s:?}")),
    }
}

fn exit_code(e: &Error) -> u8 {
    match e {
        Error::Usage(_) => 2,
        Error::Scene(_) => 3,
        _ => 1,
    }
}

const VALIDATION_ENABLES: &str = "VK_VALIDATION_FEATURE_ENABLE_BEST_PRACTICES_EXT:VALIDATION_CHECK_ENABLE_VENDOR_SPECIFIC_ARM:VK_VALIDATION_FEATURE_ENABLE_SYNCHRONIZATION_VALIDATION_EXT";

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) if !e.use_stderr() => {
            // --help and --version.
            let _ = e.print();
            return ExitCode::SUCCESS;
        }
        Err(e) => {
            // One line of error, then the usage, exit 2 (clap omits the usage
            // for value errors such as a bad --size).
            let msg = e.render().to_string();
            let first = msg.lines().next().unwrap_or("error: bad arguments");
            eprintln!("{first}\n");
            eprintln!("{}", usage());
            eprintln!("For more information, try '--help'.");
            return ExitCode::from(2);
        }
    };
    let validate = match &cli.command {
        Command::Render { gpu, .. } | Command::Bake { gpu, .. } => gpu.validate,
        Command::Profile(p) => p.gpu.validate,
        Command::Prefilter(p) => p.gpu.validate,
        Command::Accuracy(a) => a.gpu.validate,
        Command::Window(w) => w.gpu.validate,
        Command::Devices | Command::Truth(_) => false,
    };
    if validate && std::env::var_os("VK_LAYER_ENABLES").is_none() {
        // Arm's vendor checks can only be enabled through the environment in
        // layer 1.3.239 (no VK_EXT_layer_settings). The separator must be ':'.
        // SAFETY: no other thread exists yet (nothing has been spawned and the
        // Vulkan loader is not loaded), so nothing reads the environment concurrently.
        unsafe { std::env::set_var("VK_LAYER_ENABLES", VALIDATION_ENABLES) };
    }
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or("info")).format_target(false).init();
    match run(cli) {
        Ok(code) => ExitCode::from(code),
        Err(e) => {
            eprintln!("error: {e}");
            if matches!(e, Error::Usage(_)) {
                eprintln!("\n{}", usage());
                eprintln!("For more information, try '--help'.");
            }
            let mut src = std::error::Error::source(&e);
            while let Some(s) = src {
                eprintln!("  caused by: {s}");
                src = s.source();
            }
            ExitCode::from(exit_code(&e))
        }
    }
}

fn run(cli: Cli) -> Result<u8, Error> {
    match cli.command {
        Command::Profile(args) => profile_cmd::run(args),
        Command::Prefilter(args) => prefilter_cmd::run(args),
        Command::Truth(args) => truth_cmd::run(args),
        Command::Accuracy(args) => accuracy_cmd::run(args),
        Command::Window(args) => window_cmd::run(args),
        Command::Devices => {
            let devices = Context::list_devices()?;
            if devices.is_empty() {
                return Err(refllab::vk::GpuError::NoDevice.into());
            }
            for d in devices {
                println!("[{}] {} ({}), Vulkan {}, driver {} {}", d.index, d.name, d.kind, d.api_version, d.driver_name, d.driver_version);
                println!(
                    "    timestampPeriod {} ns, lazily allocated memory: {}",
                    d.timestamp_period_ns,
                    if d.has_lazily_allocated { "yes" } else { "no" }
                );
                for (i, t) in d.memory_types.iter().enumerate() {
                    println!("    memory type {i}: {t}");
                }
            }
            Ok(0)
        }
        Command::Bake { scene, out, refl, load, gpu } => {
            if refl.reflections == Reflections::Off {
                return Err(Error::Usage("bake needs --reflections infinite or local".into()));
            }
            let mut loaded = load.load(scene.as_deref())?;
            let ctx = Context::new(&gpu.context_options())?;
            let mut settings = RenderSettings { width: 16, height: 16, ..RenderSettings::default() };
            refl.apply(&mut settings)?;
            refl.resolve_auto(&ctx, &mut loaded, &RenderSettings { width: 1280, height: 720, ..settings.clone() })?;
            let mut renderer = refllab::vk::ForwardRenderer::new(&ctx, &loaded, &settings)?;
            let cube = renderer.read_probe()?.ok_or_else(|| Error::Usage("no probe was baked".into()))?;
            let t = renderer.probe().map(|p| p.timings).unwrap_or_default();
            let files = refllab::output::write_cube(&out, &cube)?;
            println!(
                "{}: probe {}² × 6, {} mips, {:?}: faces {} ms + prefilter {} ms on {}; wrote {} files to {}",
                loaded.source,
                cube.size,
                cube.mips,
                settings.prefilter,
                t.faces_ms.map(|v| format!("{v:.1}")).unwrap_or("n/a".into()),
                t.prefilter_ms.map(|v| format!("{v:.1}")).unwrap_or("n/a".into()),
                ctx.info.name,
                files.len(),
                out.display()
            );
            Ok(if gpu.validate { layer_verdict(&ctx) } else { 0 })
        }
        Command::Render { scene, size, out, output: OutputArg::Reflection, refl, load, gpu, .. } => {
            let mut loaded = load.load(scene.as_deref())?;
            let ctx = Context::new(&gpu.context_options())?;
            let mut settings = RenderSettings { width: size.0, height: size.1, ..RenderSettings::default() };
            refl.apply(&mut settings)?;
            refl.resolve_auto(&ctx, &mut loaded, &settings)?;
            let term = refllab::accuracy::GpuTerm::with_bounces(&ctx, &loaded, size.0, size.1, settings.bake_bounces)?;
            let path = if out.extension().is_some_and(|e| e == "exr") { out } else { out.with_extension("exr") };
            refllab::output::write_exr(&path, size.0, size.1, &term.term(&loaded, &settings)?)?;
            println!("{}: reflection term at {}x{} on {} -> {}", loaded.source, size.0, size.1, ctx.info.name, path.display());
            Ok(0)
        }
        Command::Render { scene, size, frames, fps, out, hdr_out, msaa, exposure, hdr_format, refl, load, gpu, .. } => {
            let mut loaded = load.load(scene.as_deref())?;
            loaded.clock = fps;
            let ctx = Context::new(&gpu.context_options())?;
            let mut settings = RenderSettings {
                width: size.0,
                height: size.1,
                frames,
                msaa,
                hdr_readback: hdr_out.is_some(),
                exposure,
                hdr_format,
                ..RenderSettings::default()
            };
            refl.apply(&mut settings)?;
            refl.resolve_auto(&ctx, &mut loaded, &settings)?;
            let result = refllab::render::render(&ctx, &loaded, &settings)?;
            refllab::output::write_png(&out, result.width, result.height, &result.ldr_rgba8)?;
            if let (Some(path), Some(hdr)) = (&hdr_out, &result.hdr_rgb) {
                refllab::output::write_exr(path, result.width, result.height, hdr)?;
            }
            let frame_ms: Vec<f64> = result.frames.iter().skip(1).map(|f| f.frame_ms).collect();
            let gpu_ms: Vec<f64> = result.frames.iter().skip(1).filter_map(|f| f.gpu_ms).collect();
            let fmt = |m: Option<f64>| m.map(|v| format!("{v:.2} ms")).unwrap_or_else(|| "n/a".into());
            println!(
                "{}: {} frame(s) at {}x{} on {} -> {} (median frame {}, median GPU {})",
                loaded.source,
                frames,
                size.0,
                size.1,
                ctx.info.name,
                out.display(),
                fmt(median(&frame_ms)),
                fmt(median(&gpu_ms))
            );
            if gpu.validate {
                // The layers judged the frames the user gets (above). Where those
                // had no HDR (the one-subpass frame), one more frame with the
                // tone-map subpass and the HDR stored gives the NaN/Inf check.
                let checked = match result.hdr_rgb {
                    Some(_) => result,
                    None => refllab::render::render(&ctx, &loaded, &RenderSettings { hdr_readback: true, frames: 1, ..settings })?,
                };
                let report = ValidationReport::from_run(&ctx, &checked);
                for m in report.errors.iter().chain(&report.disallowed_warnings) {
                    eprintln!("validation: {}: {}", m.id, m.text);
                }
                if report.non_finite_hdr > 0 {
                    eprintln!("validation: the HDR frame holds {} NaN/Inf values", report.non_finite_hdr);
                }
                println!(
                    "validation: {} error(s), {} disallowed warning(s), {} non-finite HDR value(s)",
                    report.errors.len(),
                    report.disallowed_warnings.len(),
                    report.non_finite_hdr
                );
                if !report.is_clean() {
                    return Ok(4);
                }
            }
            Ok(0)
        }
    }
}
