//! `refllab accuracy`: the command-line half of [`refllab::accuracy`]: the
//! progress bar (indicatif, on stderr, so a redirected stdout keeps only the
//! summary) and the files. Every file is written atomically at the end, so
//! Ctrl-C during the sweep leaves the previous report untouched.

use std::path::PathBuf;

use refllab::Error;
use refllab::accuracy::sweep::{self, SweepOptions};
use refllab::vk::Context;

#[derive(clap::Args)]
pub struct AccuracyArgs {
    /// A .gltf or .glb file; the built-in room when absent.
    pub scene: Option<PathBuf>,
    /// Where report.md, report.json and pareto.png go.
    #[arg(long, default_value = "out/accuracy")]
    pub out: PathBuf,
    /// Three probe sizes, one GGX sample count, a smaller image, the smooth surfaces only, no far-from-origin rows (CI's run).
    #[arg(long)]
    pub quick: bool,
    /// With --quick: measure the scene moved 1e5 and 1e6 from the origin too (the default sweep does).
    #[arg(long)]
    pub far: bool,
    /// Judge surfaces up to this roughness (default 1, with --quick 0.1): above 0.1 the default sweep
    /// judges them in its every-surface columns at 128x72, and from 0.25 it sweeps GGX sample counts
    /// 16/64/256 (not with --quick).
    #[arg(long)]
    pub max_roughness: Option<f64>,
    /// Reflections seen in reflections, in the truth and the bake (--bake-bounces) alike.
    #[arg(long, default_value_t = refllab::accuracy::BOUNCES, value_parser = clap::value_parser!(u32).range(0..=8))]
    pub bounces: u32,
    #[command(flatten)]
    pub load: crate::SceneArgs,
    #[command(flatten)]
    pub gpu: crate::GpuArgs,
}

pub fn run(a: AccuracyArgs) -> Result<u8, Error> {
    let scene = a.load.load(a.scene.as_deref())?;
    let ctx = Context::new(&a.gpu.context_options())?;
    let mut opts = if a.quick { SweepOptions::quick(&scene) } else { SweepOptions::full(&scene) };
    if let Some(r) = a.max_roughness {
        if !(0.0..=1.0).contains(&r) {
            return Err(Error::Usage(format!("--max-roughness must be in [0, 1], got {r}")));
        }
        opts.truth.max_roughness = r;
    }
    opts.truth.bounces = a.bounces;
    if a.far {
        opts.offsets = vec![1e5, 1e6];
    }
    if !a.quick {
        opts.ggx_samples = sweep::ggx_counts(&scene, opts.truth.max_roughness);
    }
    let bar = indicatif::ProgressBar::new(opts.steps() as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{elapsed_precise} [{bar:30}] {pos}/{len} {msg}")
            .map_err(|e| Error::Image(e.to_string()))?
            .progress_chars("=> "),
    );
    let clock = std::time::Instant::now();
    let report = sweep::run(&ctx, &scene, &opts, &mut |done, what| {
        bar.set_position(done as u64);
        bar.set_message(what.to_string());
    })?;
    bar.finish_and_clear();
    let files = report.write(&a.out)?;
    print!("{}", report.to_markdown());
    println!(
        "\n{} configurations in {:.1} s; wrote {}",
        report.rows.len(),
        clock.elapsed().as_secs_f64(),
        files.iter().map(|f| f.display().to_string()).collect::<Vec<_>>().join(", ")
    );
    Ok(if a.gpu.validate { crate::layer_verdict(&ctx) } else { 0 })
}
