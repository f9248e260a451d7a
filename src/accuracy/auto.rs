//! `--probe-size auto --max-error E`: for each probe, the smallest face size
//! whose reflection error on the scene's camera stays under `E` (RMSE of the
//! reflection term over the reflective pixels, linear HDR, the unit of
//! `refllab accuracy`'s table).
//!
//! Why per probe and from the camera: a probe's resolution is only worth its
//! bake time and memory where someone sees its reflections sharply, and the
//! scene's camera is the one view the file promises. Each probe is sized with
//! the others at the largest size, so its own texels are the error that
//! changes; the final combination is measured once more and logged. Sizes are
//! tried from the smallest up: error falls with size (the accuracy tests hold
//! it to that within the truth's noise), so the first that meets `E` is the
//! smallest that does. Where none does, the largest is kept and the log says
//! the budget was not met.
//!
//! The truth is traced once at [`ANALYSIS_WIDTH`] (the render's aspect),
//! with its noise held to a tenth of `E`; the GPU term is rendered at the
//! same size.

use super::{GpuTerm, error_of};
use crate::Error;
use crate::reflect::probe::{Probe, resolve_probes};
use crate::render::RenderSettings;
use crate::scene::Scene;
use crate::truth::TruthSettings;
use crate::vk::Context;

/// Sizes tried, smallest first.
pub const CANDIDATES: [u32; 5] = [32, 64, 128, 256, 512];
/// Width of the image the error is judged at.
pub const ANALYSIS_WIDTH: u32 = 240;

/// What was chosen for one probe.
#[derive(Clone, Debug, PartialEq)]
pub struct Choice {
    pub probe: usize,
    /// The declaring node, `None` for the default probe.
    pub node: Option<String>,
    pub size: u32,
    /// The error with this probe at `size` and the others at the largest size.
    pub rmse: f64,
    pub met: bool,
}

/// The outcome: every probe's choice and the error of all of them together.
#[derive(Clone, Debug, PartialEq)]
pub struct AutoSizes {
    pub choices: Vec<Choice>,
    pub combined_rmse: f64,
    pub truth_noise_rmse: f64,
}

fn with_sizes(scene: &Scene, probes: &[Probe], sizes: &[u32]) -> Scene {
    let mut s = scene.clone();
    s.probes = probes.iter().zip(sizes).map(|(p, &n)| Probe { size: Some(n), ..p.clone() }).collect();
    s
}

/// Choose a size per probe of `scene` for `settings`' reflections.
pub fn choose(ctx: &Context, scene: &Scene, settings: &RenderSettings, max_error: f64) -> Result<AutoSizes, Error> {
    if !(max_error.is_finite() && max_error > 0.0) {
        return Err(Error::Usage(format!("--max-error must be a positive number, got {max_error}")));
    }
    if settings.reflections == crate::passes::forward::ReflectionMode::Off {
        return Err(Error::Usage("--probe-size auto needs reflections on".into()));
    }
    let w = ANALYSIS_WIDTH;
    let h = ((f64::from(w) * f64::from(settings.height) / f64::from(settings.width.max(1))).round() as u32).max(1);
    let ts = TruthSettings { bounces: settings.bake_bounces, ..super::truth_settings(w, h, max_error) };
    let truth = crate::truth::render(scene, &ts)?;
    let gpu = GpuTerm::with_bounces(ctx, scene, w, h, settings.bake_bounces)?;
    let probes = resolve_probes(&scene.probes, scene.static_bounds());
    let largest = CANDIDATES[CANDIDATES.len() - 1];
    let rmse = |sizes: &[u32]| -> Result<f64, Error> {
        let s = with_sizes(scene, &probes, sizes);
        let base = RenderSettings { width: w, height: h, ..settings.clone() };
        Ok(error_of(&truth, &gpu.term(&s, &base)?)?.rmse)
    };
    let mut choices = Vec::new();
    for (i, p) in probes.iter().enumerate() {
        let mut sizes = vec![largest; probes.len()];
        let mut chosen = None;
        for &n in &CANDIDATES {
            sizes[i] = n;
            let e = rmse(&sizes)?;
            if e <= max_error || n == largest {
                chosen = Some((n, e));
                break;
            }
        }
        let (size, e) = chosen.unwrap_or((largest, f64::INFINITY));
        choices.push(Choice { probe: i, node: p.node.clone(), size, rmse: e, met: e <= max_error });
    }
    let sizes: Vec<u32> = choices.iter().map(|c| c.size).collect();
    let combined_rmse = rmse(&sizes)?;
    Ok(AutoSizes { choices, combined_rmse, truth_noise_rmse: truth.noise_rmse })
}

/// [`choose`], then give `scene`'s probes the chosen sizes, logging each choice.
pub fn apply(ctx: &Context, scene: &mut Scene, settings: &RenderSettings, max_error: f64) -> Result<AutoSizes, Error> {
    let a = choose(ctx, scene, settings, max_error)?;
    let probes = resolve_probes(&scene.probes, scene.static_bounds());
    let sizes: Vec<u32> = a.choices.iter().map(|c| c.size).collect();
    scene.probes = with_sizes(scene, &probes, &sizes).probes;
    for c in &a.choices {
        let name = c.node.as_deref().unwrap_or("default probe");
        if c.met {
            log::info!("probe size auto: {name}: {}² (RMSE {:.4} <= {max_error})", c.size, c.rmse);
        } else {
            log::warn!("probe size auto: {name}: {}², the largest, still has RMSE {:.4} > {max_error}", c.size, c.rmse);
        }
    }
    log::info!("probe size auto: all probes together: RMSE {:.4} (truth noise {:.1e})", a.combined_rmse, a.truth_noise_rmse);
    Ok(a)
}
