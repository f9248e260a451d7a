//! The `refllab` command line. Only this file uses `anyhow`-style reporting;
//! the library's errors are typed and mapped to exit codes here:
//! 0 ok, 1 runtime or Vulkan failure, 2 usage, 3 bad scene input,
//! 4 validation failure.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod accuracy_cmd;
mod cli_args;
mod prefilter_cmd;
mod profile_cmd;
mod render_cmd;
mod truth_cmd;
mod window_cmd;

pub use cli_args::*;
use refllab::Error;
use refllab::vk::Context;

#[derive(Parser)]
#[command(name = "refllab", version, about = "Local-cubemap reflections on a tile-friendly Vulkan renderer")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

/// The validation layer's verdict for a run with no HDR frame to check:
/// printed, and 4 (validation failed) on any error or disallowed warning.
pub fn layer_verdict(ctx: &Context) -> u8 {
    let log = ctx.debug_log();
    let (errors, warnings) = (log.error_count(), log.disallowed_warnings());
    println!("validation: {errors} error(s), {} disallowed warning(s)", warnings.len());
    if errors > 0 || !warnings.is_empty() { 4 } else { 0 }
}

#[derive(Subcommand)]
enum Command {
    /// Render a scene headless and write the last frame.
    Render(render_cmd::RenderArgs),
    /// Bake the scene's probe at load and write the six faces of every mip
    /// (px nx py ny pz nz) as EXR (HDR) and PNG (LDR, coverage in alpha).
    Bake(render_cmd::BakeArgs),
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
        Command::Render(r) => r.gpu.validate,
        Command::Bake(b) => b.gpu.validate,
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
        Command::Render(args) => render_cmd::render(args),
        Command::Bake(args) => render_cmd::bake(args),
        Command::Profile(args) => profile_cmd::run(args),
        Command::Prefilter(args) => prefilter_cmd::run(args),
        Command::Truth(args) => truth_cmd::run(args),
        Command::Accuracy(args) => accuracy_cmd::run(args),
        Command::Window(args) => window_cmd::run(args),
        Command::Devices => render_cmd::devices(),
    }
}
