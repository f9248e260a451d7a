//! `refllab render`, `bake` and `devices`: the headless commands that need
//! nothing but a scene and a device. Render is split by what it writes (the
//! frame, or the reflection term the accuracy tools compare), and its
//! validation verdict is its own step because a one-subpass frame has no HDR
//! image for the NaN check and must render one more frame to get it.

use std::path::PathBuf;

use refllab::Error;
use refllab::passes::desc::Format;
use refllab::render::{RenderOutput, RenderSettings, ValidationReport, median};
use refllab::vk::{Context, GpuError};

use crate::{GpuArgs, OutputArg, ReflArgs, Reflections, SceneArgs, layer_verdict, parse_fps, parse_hdr_format, parse_msaa, parse_size};

#[derive(clap::Args)]
pub struct RenderArgs {
    /// A .gltf or .glb file; the built-in room when absent.
    pub scene: Option<PathBuf>,
    /// Output size, WxH.
    #[arg(long, default_value = "1280x720", value_parser = parse_size)]
    pub size: (u32, u32),
    /// Frames to render (the last one is written).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=1_000_000))]
    pub frames: u32,
    /// Animation time step: frame N is drawn at N / fps seconds (1 to 1000).
    #[arg(long, default_value = "60", value_parser = parse_fps)]
    pub fps: refllab::scene::Clock,
    /// Tone-mapped output image.
    #[arg(long, default_value = "out/frame.png")]
    pub out: PathBuf,
    /// Also write the linear HDR frame as OpenEXR.
    #[arg(long)]
    pub hdr_out: Option<PathBuf>,
    /// color: the frame; reflection: only the reflection term, linear HDR, as OpenEXR at --out (what
    /// `refllab truth` traces; the frame minus the reflection-free frame, see `accuracy::GpuTerm`).
    #[arg(long, value_enum, default_value_t = OutputArg::Color)]
    pub output: OutputArg,
    /// MSAA sample count, resolved inside the render pass.
    #[arg(long, default_value_t = 1, value_parser = parse_msaa)]
    pub msaa: u32,
    /// Exposure multiplier applied before tone mapping.
    #[arg(long, default_value_t = 1.0)]
    pub exposure: f32,
    /// HDR attachment format: b10g11r11 (32 bits, the default) or rgba16f.
    #[arg(long, value_parser = parse_hdr_format)]
    pub hdr_format: Option<Format>,
    /// Render as a swapchain with this preTransform would (0, 90, 180 or
    /// 270 degrees clockwise): --size is then the display's native size and
    /// the picture lies turned in it, as on a rotated tablet.
    #[arg(long, default_value_t = 0, value_parser = parse_pre_rotate)]
    pub pre_rotate: u32,
    #[command(flatten)]
    pub refl: ReflArgs,
    #[command(flatten)]
    pub load: SceneArgs,
    #[command(flatten)]
    pub gpu: GpuArgs,
}

/// Degrees clockwise, a multiple of 90, as quarter turns.
fn parse_pre_rotate(s: &str) -> Result<u32, String> {
    match s {
        "0" => Ok(0),
        "90" => Ok(1),
        "180" => Ok(2),
        "270" => Ok(3),
        _ => Err(format!("{s:?}: the pre-rotation is 0, 90, 180 or 270 (degrees clockwise)")),
    }
}

#[derive(clap::Args)]
pub struct BakeArgs {
    /// A .gltf or .glb file; the built-in room when absent.
    pub scene: Option<PathBuf>,
    /// Output directory.
    #[arg(long, default_value = "out/probe")]
    pub out: PathBuf,
    #[command(flatten)]
    pub refl: ReflArgs,
    #[command(flatten)]
    pub load: SceneArgs,
    #[command(flatten)]
    pub gpu: GpuArgs,
}

/// `refllab devices`.
pub fn devices() -> Result<u8, Error> {
    let devices = Context::list_devices()?;
    if devices.is_empty() {
        return Err(GpuError::NoDevice.into());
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

/// `refllab bake`.
pub fn bake(a: BakeArgs) -> Result<u8, Error> {
    let BakeArgs { scene, out, refl, load, gpu } = a;
    if refl.reflections == Reflections::Off {
        return Err(Error::Usage("bake needs --reflections infinite or local".into()));
    }
    let mut loaded = load.load(scene.as_deref())?;
    let ctx = Context::new(&gpu.context_options())?;
    let mut settings = RenderSettings { width: 16, height: 16, ..RenderSettings::default() };
    refl.apply(&mut settings)?;
    // An exported chain follows the common convention (level i holds
    // roughness i / (mips - 1)), which is what `--cubemap` and other
    // engines read it as; the levels a scene's materials claim are this
    // renderer's own business.
    settings.probe_levels = refllab::passes::bake::ProbeLevels::Linear;
    refl.resolve_auto(&ctx, &mut loaded, &RenderSettings { width: 1280, height: 720, ..settings.clone() })?;
    let mut renderer = refllab::vk::ForwardRenderer::new(&ctx, &loaded, &settings)?;
    let cube = renderer.read_probe()?.ok_or_else(|| Error::Usage("no probe was baked".into()))?;
    let t = renderer.probe().map(|p| p.timings).unwrap_or_default();
    let files = refllab::output::write_cube(&out, &cube)?;
    let ms = |v: Option<f64>| v.map(|v| format!("{v:.1}")).unwrap_or("n/a".into());
    println!(
        "{}: probe {}² × 6, {} mips, {:?}: faces {} ms + prefilter {} ms on {}; wrote {} files to {}",
        loaded.source,
        cube.size,
        cube.mips,
        settings.prefilter,
        ms(t.faces_ms),
        ms(t.prefilter_ms),
        ctx.info.name,
        files.len(),
        out.display()
    );
    Ok(if gpu.validate { layer_verdict(&ctx) } else { 0 })
}

/// `refllab render`.
pub fn render(a: RenderArgs) -> Result<u8, Error> {
    match a.output {
        OutputArg::Reflection => reflection_term(a),
        OutputArg::Color => frame(a),
    }
}

/// `--output reflection`: the reflection term alone, as EXR.
fn reflection_term(a: RenderArgs) -> Result<u8, Error> {
    let RenderArgs { scene, size, out, pre_rotate, refl, load, gpu, .. } = a;
    if pre_rotate != 0 {
        return Err(Error::Usage("--pre-rotate applies to the frame, not to --output reflection".into()));
    }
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

/// The frame: PNG, the HDR frame as EXR with --hdr-out, and the validation verdict.
fn frame(a: RenderArgs) -> Result<u8, Error> {
    let RenderArgs { scene, size, frames, fps, out, hdr_out, msaa, exposure, hdr_format, pre_rotate, refl, load, gpu, .. } = a;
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
        quarter_turns: pre_rotate,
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
    if !gpu.validate {
        return Ok(0);
    }
    validation_verdict(&ctx, &loaded, &settings, result)
}

/// The layers judged the frames the user gets. Where those had no HDR (the
/// one-subpass frame), one more frame with the tone-map subpass and the HDR
/// stored gives the NaN/Inf check.
fn validation_verdict(ctx: &Context, scene: &refllab::scene::Scene, settings: &RenderSettings, result: RenderOutput) -> Result<u8, Error> {
    let checked = match result.hdr_rgb {
        Some(_) => result,
        None => refllab::render::render(ctx, scene, &RenderSettings { hdr_readback: true, frames: 1, ..settings.clone() })?,
    };
    let report = ValidationReport::from_run(ctx, &checked);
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
    Ok(if report.is_clean() { 0 } else { 4 })
}
