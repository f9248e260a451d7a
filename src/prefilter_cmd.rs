//! `refllab prefilter`: run the probe prefilter on a cube made elsewhere,
//! time it, write the chain as KTX2, and report its error against a
//! reference chain. This is how the GGX chain is compared with the Khronos
//! glTF-IBL-Sampler on the same input (see the README).

use std::path::PathBuf;

use refllab::Error;
use refllab::cubemap::compare::compare;
use refllab::cubemap::ktx2::{self, Ktx2Format};
use refllab::passes::bake::Prefilter;
use refllab::render::median;
use refllab::vk::Context;

#[derive(clap::Args)]
pub struct PrefilterArgs {
    /// The source cube: a .ktx2 file or a directory of faces; only level 0 is read.
    pub input: PathBuf,
    /// Face naming and orientation of a directory input.
    #[arg(long, value_enum, default_value_t = crate::LayoutArg::Vulkan)]
    pub cubemap_layout: crate::LayoutArg,
    /// gaussian (AMD CubeMapGen's settings from Arm's talk) or ggx.
    #[arg(long, value_enum, default_value_t = crate::PrefilterArg::Ggx)]
    pub prefilter: crate::PrefilterArg,
    /// GGX samples per texel.
    #[arg(long, default_value_t = refllab::passes::bake::DEFAULT_GGX_SAMPLES, value_parser = clap::value_parser!(u32).range(1..=65536))]
    pub ggx_samples: u32,
    /// Where the prefiltered chain goes (KTX2, RGBA16F, every mip).
    #[arg(long, default_value = "out/prefiltered.ktx2")]
    pub out: PathBuf,
    /// A chain to measure the error against (KTX2 or a directory), e.g. the glTF-IBL-Sampler's.
    #[arg(long)]
    pub reference: Option<PathBuf>,
    /// Also measure both chains against the exact GGX integral of the source
    /// (brute force on the CPU) at this many directions per mip; 0 skips it.
    #[arg(long, default_value_t = 0)]
    pub exact: u32,
    /// Times to run the prefilter; the first includes pipeline compilation.
    #[arg(long, default_value_t = 5, value_parser = clap::value_parser!(u32).range(1..=1000))]
    pub runs: u32,
    #[command(flatten)]
    pub gpu: crate::GpuArgs,
}

pub fn run(args: PrefilterArgs) -> Result<u8, Error> {
    for path in std::iter::once(&args.input).chain(&args.reference) {
        if !path.exists() {
            return Err(Error::Usage(format!("{} does not exist", path.display())));
        }
    }
    let layout = args.cubemap_layout.into();
    let source = refllab::cubemap::load(&args.input, layout)?;
    let reference = args.reference.as_deref().map(|p| refllab::cubemap::load(p, layout)).transpose()?;
    let filter = match args.prefilter {
        crate::PrefilterArg::Gaussian => Prefilter::Gaussian,
        crate::PrefilterArg::Ggx => Prefilter::Ggx { samples: args.ggx_samples },
    };
    let ctx = Context::new(&args.gpu.context_options())?;
    let (mut gpu_ms, mut wall_ms, mut chain) = (Vec::new(), Vec::new(), None);
    for _ in 0..args.runs {
        let (out, t) = refllab::vk::prefilter_cube(&ctx, &source, &refllab::vk::PrefilterOptions::for_size(filter, source.size))?;
        gpu_ms.extend(t.gpu_ms);
        wall_ms.push(t.wall_ms);
        chain = Some(out);
    }
    let chain = chain.ok_or_else(|| Error::Usage("--runs must be at least 1".into()))?;
    refllab::output::write_bytes(&args.out, &ktx2::write(&chain, Ktx2Format::Rgba16f))?;
    let fmt = |v: Option<f64>| v.map(|v| format!("{v:.2} ms")).unwrap_or_else(|| "n/a".into());
    let later = |v: &[f64]| if v.len() > 1 { median(&v[1..]) } else { median(v) };
    println!(
        "prefilter {filter:?} of {}² × 6 → {} mips on {}: GPU median {} (first {}), wall median {} (first {}) over {} run(s); wrote {}",
        source.size,
        chain.mips,
        ctx.info.name,
        fmt(later(&gpu_ms)),
        fmt(gpu_ms.first().copied()),
        fmt(later(&wall_ms)),
        fmt(wall_ms.first().copied()),
        args.runs,
        args.out.display()
    );
    if let Some(reference) = &reference {
        let errors = compare(&chain, reference).map_err(Error::Image)?;
        println!("mip  size  roughness  rel RMSE  rel max");
        for e in &errors {
            let r = refllab::reflect::lod_to_roughness(e.mip as f32, chain.mips);
            println!("{:>3} {:>5} {:>10.3} {:>9.4} {:>8.3}", e.mip, e.size, r, e.rel_rmse, e.rel_max);
        }
        let mean = errors.iter().map(|e| e.rel_rmse).sum::<f64>() / errors.len().max(1) as f64;
        println!("mean rel RMSE over {} mips: {mean:.4}", errors.len());
    }
    if args.exact > 0 && matches!(filter, Prefilter::Ggx { .. }) {
        use refllab::cubemap::ggx_exact::{Texels, rel_rmse, texel_centres, texel_dir};
        let texels = Texels::new(&source);
        println!("against the exact GGX integral at up to {} texel centres per mip (rel RMSE):", args.exact);
        println!("mip roughness      this  reference");
        for m in 0..chain.mips {
            let r = refllab::reflect::lod_to_roughness(m as f32, chain.mips);
            let at = texel_centres(chain.size, m, args.exact);
            let dirs: Vec<_> = at.iter().map(|&t| texel_dir(chain.size_at(m), t)).collect();
            let exact = texels.prefiltered_all(&dirs, r);
            let theirs =
                reference.as_ref().filter(|c| c.mips > m && c.size == chain.size).map(|c| format!("{:>10.4}", rel_rmse(c, m, &at, &exact)));
            println!("{m:>3} {r:>9.3} {:>9.4} {}", rel_rmse(&chain, m, &at, &exact), theirs.unwrap_or_else(|| "         -".into()));
        }
    }
    Ok(if args.gpu.validate { crate::layer_verdict(&ctx) } else { 0 })
}
