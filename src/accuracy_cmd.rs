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
    /// Three probe sizes, one GGX sample count, a smaller image, no far-from-origin rows (CI's run).
    #[arg(long)]
    pub quick: bool,
    #[command(flatten)]
    pub load: crate::SceneArgs,
    #[command(flatten)]
    pub gpu: crate::GpuArgs,
}

pub fn run(a: AccuracyArgs) -> Result<u8, Error> {
    let scene = a.load.load(a.scene.as_deref())?;
    let ctx = Context::new(&a.gpu.context_options())?;
    let opts = if a.quick { SweepOptions::quick(&scene) } else { SweepOptions::full(&scene) };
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
