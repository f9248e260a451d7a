//! `refllab window`: the command-line half of the desktop viewer (the
//! library's `platform` module does the work). `--frames`, `--script` and
//! `--hold-ms` exist so CI can drive a window without a person.

use std::path::PathBuf;
use std::time::Duration;

use refllab::Error;
use refllab::platform::ViewerOptions;
use refllab::render::RenderSettings;
use refllab::vk::PresentMode;

#[derive(clap::Args)]
pub struct WindowArgs {
    /// A .gltf or .glb file; the built-in room when absent.
    pub scene: Option<PathBuf>,
    /// Initial window size, WxH.
    #[arg(long, default_value = "1280x720", value_parser = crate::parse_size)]
    pub size: (u32, u32),
    /// Present mode: fifo (vsync, the default), immediate or mailbox (for profiling).
    #[arg(long, value_enum, default_value_t = PresentArg::Fifo)]
    pub present: PresentArg,
    /// Quit after this many presented frames (animation then runs at frame/60 s,
    /// so frame N matches `refllab render --frames N`).
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=100_000_000))]
    pub frames: Option<u64>,
    /// Scripted events: resize@FRAME[:WxH], minimise@FRAME[:MS], comma-separated.
    #[arg(long, default_value = "")]
    pub script: String,
    /// With --frames: keep the last frame on screen this long before quitting.
    #[arg(long, default_value_t = 0)]
    pub hold_ms: u64,
    /// MSAA sample count, resolved inside the render pass.
    #[arg(long, default_value_t = 1, value_parser = crate::parse_msaa)]
    pub msaa: u32,
    /// Exposure multiplier applied before tone mapping.
    #[arg(long, default_value_t = 1.0)]
    pub exposure: f32,
    #[command(flatten)]
    pub refl: crate::ReflArgs,
    #[command(flatten)]
    pub gpu: crate::GpuArgs,
}

#[derive(clap::ValueEnum, Clone, Copy, PartialEq, Eq)]
pub enum PresentArg {
    Fifo,
    Immediate,
    Mailbox,
}

pub fn run(a: WindowArgs) -> Result<u8, Error> {
    if let Some(path) = a.scene.as_deref().filter(|p| !p.exists()) {
        return Err(Error::Usage(format!("scene file {} does not exist", path.display())));
    }
    let script = refllab::platform::input::parse_script(&a.script, a.size).map_err(Error::Usage)?;
    if !script.is_empty() && a.frames.is_none() {
        return Err(Error::Usage("--script needs --frames (scripted steps are counted in frames)".into()));
    }
    let mut scene = refllab::load_scene(a.scene.as_deref())?;
    let mut settings =
        RenderSettings { width: a.size.0, height: a.size.1, msaa: a.msaa, exposure: a.exposure, ..RenderSettings::default() };
    a.refl.apply(&mut settings)?;
    // `--probe-size auto` is measured headless before the window opens (the
    // viewer makes its own context for the surface), on the window's size.
    if let Some(budget) = a.refl.auto_budget()? {
        let ctx = refllab::vk::Context::new(&a.gpu.context_options())?;
        refllab::accuracy::auto::apply(&ctx, &mut scene, &settings, budget)?;
    }
    let present = match a.present {
        PresentArg::Fifo => PresentMode::Fifo,
        PresentArg::Immediate => PresentMode::Immediate,
        PresentArg::Mailbox => PresentMode::Mailbox,
    };
    let opts = ViewerOptions {
        settings,
        present,
        frames: a.frames,
        script,
        hold: Duration::from_millis(a.hold_ms),
        fixed_step: a.frames.is_some(),
    };
    let mut run = refllab::platform::window::run(scene, opts, a.gpu.context_options())?;
    if present != PresentMode::Fifo {
        // Arm's check against non-FIFO modes fires on exactly what --present asked for.
        run.disallowed_warnings.retain(|m| !m.id.ends_with("swapchain-presentmode-not-fifo"));
    }
    let r = &run.report;
    println!(
        "window: {} frame(s) presented on {}, {} skipped, {} swapchain(s), {} suboptimal, final size {}x{}, paused {} ms with {} wakeup(s)",
        r.presented,
        run.device,
        r.skipped,
        r.swapchains,
        r.suboptimal,
        r.final_size.0,
        r.final_size.1,
        r.paused.as_millis(),
        r.paused_wakeups
    );
    if a.gpu.validate {
        for m in run.errors.iter().chain(&run.disallowed_warnings) {
            eprintln!("validation: {}: {}", m.id, m.text);
        }
        println!("validation: {} error(s), {} disallowed warning(s)", run.errors.len(), run.disallowed_warnings.len());
        if !run.errors.is_empty() || !run.disallowed_warnings.is_empty() {
            return Ok(4);
        }
    }
    Ok(0)
}
