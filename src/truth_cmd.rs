//! `refllab truth`: write the CPU reference of the reflection term, for
//! looking at it (EXR, linear HDR, and a PNG preview through the metrics'
//! fixed tone map) and for timing the tracer on a scene. The reflective-pixel
//! mask goes in a PNG beside it, since it decides which pixels every metric
//! counts.

use std::path::PathBuf;

use refllab::Error;
use refllab::truth::{TruthSettings, render};

#[derive(clap::Args)]
pub struct TruthArgs {
    /// A .gltf or .glb file; the built-in room when absent.
    pub scene: Option<PathBuf>,
    /// The reflection term, linear HDR (0 outside the mask).
    #[arg(long, default_value = "out/truth.exr")]
    pub out: PathBuf,
    /// The mask of reflective pixels (white), written next to --out unless given.
    #[arg(long)]
    pub mask_out: Option<PathBuf>,
    /// Image size, WxH.
    #[arg(long, default_value = "320x180", value_parser = crate::parse_size)]
    pub size: (u32, u32),
    /// The frame's time in seconds (where dynamic objects are); frame N of `render --frames` is (N - 1) / 60.
    #[arg(long, default_value_t = 0.0)]
    pub time: f32,
    /// The smallest error (RMSE, linear HDR) the truth will judge; its own noise is held to a tenth of it.
    #[arg(long, default_value_t = 0.01)]
    pub error_budget: f64,
    /// Most lobe samples per pixel and seed.
    #[arg(long, default_value_t = 4096, value_parser = clap::value_parser!(u32).range(1..=1_000_000))]
    pub max_samples: u32,
    /// Reflections seen in reflections (like --bake-bounces).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(0..=8))]
    pub bounces: u32,
    /// Leave surfaces rougher than this out of the mask.
    #[arg(long, default_value_t = 1.0)]
    pub max_roughness: f64,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
}

pub fn run(args: TruthArgs) -> Result<u8, Error> {
    if let Some(path) = args.scene.as_deref().filter(|p| !p.exists()) {
        return Err(Error::Usage(format!("scene file {} does not exist", path.display())));
    }
    if !(0.0..=1.0).contains(&args.max_roughness) {
        return Err(Error::Usage(format!("--max-roughness must be in [0, 1], got {}", args.max_roughness)));
    }
    let scene = refllab::load_scene(args.scene.as_deref())?;
    let settings = TruthSettings {
        width: args.size.0,
        height: args.size.1,
        time: args.time,
        error_budget: args.error_budget,
        seed: args.seed,
        max_samples: args.max_samples,
        bounces: args.bounces,
        max_roughness: args.max_roughness,
        ..TruthSettings::default()
    };
    let clock = std::time::Instant::now();
    let t = render(&scene, &settings).map_err(|e| match e {
        refllab::truth::TruthError::Budget(_) => Error::Usage(e.to_string()),
        e => e.into(),
    })?;
    let secs = clock.elapsed().as_secs_f64();
    refllab::output::write_exr(&args.out, t.width, t.height, &t.reflection)?;
    let preview: Vec<u8> = t
        .reflection
        .iter()
        .flat_map(|&p| {
            let [r, g, b] = refllab::truth::metrics::tone_map_srgb8(p, 1.0);
            [r, g, b, 255]
        })
        .collect();
    let preview_path = args.out.with_extension("png");
    refllab::output::write_png(&preview_path, t.width, t.height, &preview)?;
    let mask_path = args.mask_out.unwrap_or_else(|| args.out.with_extension("mask.png"));
    let mask: Vec<u8> = t.mask.iter().flat_map(|&m| if m { [255; 4] } else { [0, 0, 0, 255] }).collect();
    refllab::output::write_png(&mask_path, t.width, t.height, &mask)?;
    println!(
        "{}: truth at {}x{}, t = {} s, in {secs:.2} s on {} threads: {} reflective pixels ({} exact, {} sampled), \
         {} samples per sampled pixel, noise {:.2e} RMSE (target {:.2e}{}); wrote {}, {} and {}",
        scene.source,
        t.width,
        t.height,
        args.time,
        rayon::current_num_threads(),
        t.exact_pixels + t.sampled_pixels,
        t.exact_pixels,
        t.sampled_pixels,
        t.samples,
        t.noise_rmse,
        t.noise_target,
        if t.converged { "" } else { ", NOT met: raise --max-samples" },
        args.out.display(),
        preview_path.display(),
        mask_path.display()
    );
    Ok(0)
}
