//! `refllab accuracy`: how far each reflection setting is from the truth, and
//! what it costs, measured in one process so the two numbers describe the
//! same build, driver and machine.
//!
//! **Error.** The renderer's reflection term ([`GpuTerm`]) against the CPU
//! reference ([`crate::truth`]) over the truth's mask of reflective pixels,
//! with [`crate::truth::metrics`]: RMSE in linear HDR is the number the
//! Pareto front, the automatic probe size and the truth's noise budget are
//! stated in (it adds up physically, so the truth's own noise enters it as
//! √(error² + noise²)); FLIP mean, p95 and the share over 0.1 say what a
//! viewer would notice.
//!
//! **Why the GPU term is a difference of two frames.** The term the shader
//! adds (`radiance · env_brdf · reflection · ao`, shaders/mesh.wgsl) is the
//! only thing that changes between a frame with reflections and the same
//! frame with `--reflections off`: same draws, same material and lighting
//! code, same depth. So the frame rendered into an RGBA32F attachment minus
//! the reflection-free frame in the same format is that term, exact to f32
//! rounding of the rest of the colour (about 1e-7 of it), including whatever
//! else a later reflection feature adds to the same sum. This needs no shader
//! variant (the mesh shader's feature keys already compile a couple of
//! thousand modules) and so cannot drift from what the user sees. BLEND
//! materials are the exception: their term is scaled by alpha, which the
//! truth (tracing them as opaque) does not do.
//!
//! **Cost.** Bake ms (the probe's faces plus prefilter, GPU timestamps where
//! the device has them, else wall time) and the median frame ms at the cost
//! size, with the settings a user would run (B10G11R11, one subpass), not
//! the readback frame. Configurations that bake the same cube (same size
//! and prefilter; with bounces, the same technique too) share one bake: the
//! first bakes, the others and the error frames import its cube, and all
//! report its bake ms (`sweep`). Frame ms is measured per frame-cost class
//! (technique and probe size), the classes' renderers interleaved in rounds,
//! because the host's speed drifts more between configurations timed one
//! after another than they differ ([`cost`]).

pub mod auto;
pub mod cost;
pub mod placement;
pub mod plot;
pub mod report;
pub mod sweep;
#[cfg(test)]
mod tests;

use glam::{DMat4, DVec3};
use serde::{Deserialize, Serialize};

use crate::Error;
use crate::passes::bake::Prefilter;
use crate::passes::desc::Format;
use crate::passes::forward::ReflectionMode;
use crate::render::RenderSettings;
use crate::scene::animation::Chain;
use crate::scene::{LightKind, Motion, Scene};
use crate::truth::metrics::{MetricOptions, Metrics, compare};
use crate::truth::{Truth, TruthSettings};
use crate::vk::Context;

/// Which reflection technique a configuration uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Technique {
    /// The unprojected cubemap lookup.
    Infinite,
    /// Box-projected, without the dynamic-object pass.
    Local,
    /// Box-projected, with the dynamic-object pass (`--dynamic on`).
    LocalDynamic,
}

impl Technique {
    pub fn mode(self) -> ReflectionMode {
        match self {
            Technique::Infinite => ReflectionMode::Infinite,
            Technique::Local | Technique::LocalDynamic => ReflectionMode::Local,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Technique::Infinite => "infinite",
            Technique::Local => "local",
            Technique::LocalDynamic => "local+dyn",
        }
    }
}

/// One point of the sweep.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Config {
    pub technique: Technique,
    pub probe_size: u32,
    /// `gaussian` or `ggx`.
    pub filter: FilterKind,
    /// GGX samples per texel (`filter` = ggx).
    pub ggx_samples: Option<u32>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FilterKind {
    Gaussian,
    Ggx,
}

impl Config {
    pub fn new(technique: Technique, probe_size: u32, prefilter: Prefilter) -> Self {
        let (filter, ggx_samples) = match prefilter {
            Prefilter::Gaussian => (FilterKind::Gaussian, None),
            Prefilter::Ggx { samples } => (FilterKind::Ggx, Some(samples)),
        };
        Config { technique, probe_size, filter, ggx_samples }
    }

    pub fn prefilter(&self) -> Prefilter {
        match self.filter {
            FilterKind::Gaussian => Prefilter::Gaussian,
            FilterKind::Ggx => Prefilter::Ggx { samples: self.ggx_samples.unwrap_or(crate::passes::bake::DEFAULT_GGX_SAMPLES) },
        }
    }

    /// A short name for tables and plot labels, e.g. `local 256 ggx64`.
    pub fn label(&self) -> String {
        let f = match self.filter {
            FilterKind::Gaussian => "gauss".to_string(),
            FilterKind::Ggx => format!("ggx{}", self.ggx_samples.unwrap_or(0)),
        };
        format!("{} {} {f}", self.technique.name(), self.probe_size)
    }

    /// `base` with this configuration's reflection settings.
    pub fn apply(&self, base: &RenderSettings) -> RenderSettings {
        RenderSettings {
            reflections: self.technique.mode(),
            probe_size: self.probe_size,
            prefilter: self.prefilter(),
            // Only local+dyn runs the dynamic-object pass; the other rows are the static technique.
            dynamic: self.technique == Technique::LocalDynamic,
            ..base.clone()
        }
    }
}

/// The renderer's reflection term (see the module docs): frames are
/// rendered with `base`'s size, MSAA off and an RGBA32F HDR attachment, and
/// the reflection-free frame is rendered once and kept.
pub struct GpuTerm<'c> {
    ctx: &'c Context,
    base: RenderSettings,
    off: Vec<[f32; 3]>,
}

impl<'c> GpuTerm<'c> {
    pub fn new(ctx: &'c Context, scene: &Scene, width: u32, height: u32) -> Result<Self, Error> {
        Self::with_bounces(ctx, scene, width, height, crate::render::DEFAULT_BAKE_BOUNCES)
    }

    /// With `bake_bounces` in [`GpuTerm::base`] (match the truth's `bounces`).
    pub fn with_bounces(ctx: &'c Context, scene: &Scene, width: u32, height: u32, bake_bounces: u32) -> Result<Self, Error> {
        let base = RenderSettings {
            width,
            height,
            frames: 1,
            msaa: 1,
            hdr_readback: true,
            hdr_format: Some(Format::Rgba32Float),
            bake_bounces,
            dynamic: false,
            ..RenderSettings::default()
        };
        let off = hdr(ctx, scene, &RenderSettings { reflections: ReflectionMode::Off, dynamic: false, ..base.clone() })?;
        Ok(GpuTerm { ctx, base, off })
    }

    /// The settings every term frame uses, before a configuration's reflection settings.
    pub fn base(&self) -> &RenderSettings {
        &self.base
    }

    /// The reflection term of `scene` rendered with `settings`' reflection
    /// choices (technique, probe size, prefilter, bounces); its size, MSAA
    /// and attachment format are this term's.
    pub fn term(&self, scene: &Scene, settings: &RenderSettings) -> Result<Vec<[f32; 3]>, Error> {
        let s = RenderSettings {
            width: self.base.width,
            height: self.base.height,
            frames: 1,
            msaa: 1,
            hdr_readback: true,
            hdr_format: self.base.hdr_format,
            ..settings.clone()
        };
        let on = hdr(self.ctx, scene, &s)?;
        Ok(on.iter().zip(&self.off).map(|(a, b)| std::array::from_fn(|k| a[k] - b[k])).collect())
    }
}

fn hdr(ctx: &Context, scene: &Scene, s: &RenderSettings) -> Result<Vec<[f32; 3]>, Error> {
    crate::render::render(ctx, scene, s)?.hdr_rgb.ok_or_else(|| Error::Image("the HDR frame was not read back".into()))
}

/// `term` against `truth` over the truth's mask.
pub fn error_of(truth: &Truth, term: &[[f32; 3]]) -> Result<Metrics, Error> {
    Ok(compare(&truth.reflection, term, &truth.mask, truth.width, truth.height, &MetricOptions::default())?)
}

/// What a configuration costs, from the profiler.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Cost {
    /// The probe bake at load (faces + prefilter, every bounce, every probe's first).
    pub bake_ms: f64,
    /// Median frame time of the configuration's frame-cost class
    /// ([`cost::CostClass`]) over its interleaved turns: GPU time where the
    /// device has timestamps, else submit-to-submit ([`crate::render::frame_cost`]).
    pub frame_ms: f64,
    /// Median GPU time of the frame, where the device has timestamps.
    pub gpu_ms: Option<f64>,
}

/// `scene` moved by `offset` the way a glTF file placed there arrives from
/// the loader: every position (instances, dynamic chains, point lights,
/// declared probes, the camera) taken to world space in f64, moved, and
/// stored relative to the anchor the loader would choose
/// ([`Scene::anchor_for`] of the instances' positions), so what is rounded
/// to f32 is scene-sized. (Moving the f32 positions themselves, as this did,
/// snapped them to ulp(1e6) = 1/16 unit.)
pub fn translated(scene: &Scene, offset: DVec3) -> Scene {
    let mut s = scene.clone();
    s.anchor = Scene::anchor_for(scene.instances.iter().map(|i| i.world.w_axis.truncate().as_dvec3() + scene.anchor + offset));
    // Old scene coordinates to new ones, both relative: a small shift.
    let shift = DMat4::from_translation(scene.anchor + offset - s.anchor);
    let moved = |m: glam::Mat4| (shift * m.as_dmat4()).as_mat4();
    for i in &mut s.instances {
        i.world = moved(i.world);
        if let Some(Motion::Animated(chain)) = &mut i.motion {
            *chain = std::sync::Arc::new(Chain { base: moved(chain.base), links: chain.links.clone() });
        }
    }
    let point = |p: glam::Vec3| shift.transform_point3(p.as_dvec3()).as_vec3();
    for l in &mut s.lights {
        if let LightKind::Point { position, .. } = &mut l.kind {
            *position = point(*position);
        }
    }
    for p in &mut s.probes {
        p.capture = point(p.capture);
        p.bounds = crate::scene::Aabb { min: point(p.bounds.min), max: point(p.bounds.max) };
    }
    s.camera.view = (scene.camera.view.as_dmat4() * shift.inverse()).as_mat4();
    s
}

/// The pixels whose mirror reflection (about the interpolated normal) meets
/// a surface within `tolerance` of a face of the scene's first probe box:
/// where a local cubemap is exact but for its texels and filter. Why split
/// the mask so: geometry off the box (the room's dado rail, 5 mm proud of
/// the wall, its pillar and furniture) is seen by the capture point from
/// another side than by the reflecting pixel, so a sharper cube shows a
/// sharper wrong reflection there and can score a higher RMSE than a blurred
/// one; on the box, error must not grow with the size.
pub fn on_probe_box(scene: &Scene, width: u32, height: u32, tolerance: f64) -> Vec<bool> {
    use crate::truth::geometry::{CameraRays, Geometry};
    let Some(probe) = crate::reflect::resolve_probes(&scene.probes, scene.static_bounds()).into_iter().next() else {
        return vec![false; width as usize * height as usize];
    };
    let (lo, hi) = (probe.bounds.min.as_dvec3() + scene.anchor, probe.bounds.max.as_dvec3() + scene.anchor);
    let (geom, rays) = (Geometry::new(scene, 0.0), CameraRays::new(scene, width, height));
    (0..width * height)
        .map(|i| {
            let (o, d) = rays.ray(i % width, i / width);
            let Some(s) = geom.trace(scene, o, d, 0.0, |_| 1.0) else { return false };
            let r = d - 2.0 * d.dot(s.normal) * s.normal;
            let t_min = 1e-7 * (1.0 + (s.position - (lo + hi) * 0.5).abs().max_element());
            geom.trace(scene, s.position, r, t_min, |_| 1.0)
                .is_some_and(|h| (h.position - lo).abs().min((h.position - hi).abs()).min_element() < tolerance)
        })
        .collect()
}

/// The roughest surface `--probe-size auto` judges: the polished floor and
/// the chrome of the built-in room. A probe's size shows only in smooth
/// reflections (rough lobes read mips blurred past its texels), so rougher
/// pixels would only dilute the error the size changes.
pub const MASK_ROUGHNESS: f64 = 0.1;

/// The roughest surface the accuracy sweep judges by default: every
/// reflective pixel (in its every-surface columns, `sweep::SweepOptions::every_surface`),
/// since the filter and its GGX sample count are judged on the rough ones. (An earlier truth, traced to a fixed budget of a
/// tenth of 0.01, could not afford them; [`sweep::settle`] traces only as
/// far as the smallest measured error needs.)
pub const SWEEP_ROUGHNESS: f64 = 1.0;

/// The truth's first budget in the sweep (its noise a tenth of this), before
/// [`sweep::settle`] takes it to a tenth of the smallest error measured.
pub const SWEEP_FIRST_BUDGET: f64 = 0.04;

/// The sweep's truth settings at `width` × `height`.
pub fn sweep_truth_settings(width: u32, height: u32) -> TruthSettings {
    TruthSettings { max_roughness: SWEEP_ROUGHNESS, ..truth_settings(width, height, SWEEP_FIRST_BUDGET) }
}

/// Reflections seen in reflections, in the truth and the bake alike (the
/// truth's `bounces`, the renderer's `--bake-bounces`): 0 judges the probe
/// itself, not the bake's bounce (whose rough lobes are where the truth's
/// fireflies are).
pub const BOUNCES: u32 = 0;

/// The truth settings the accuracy command uses at `width` × `height`.
pub fn truth_settings(width: u32, height: u32, error_budget: f64) -> TruthSettings {
    TruthSettings { width, height, error_budget, bounces: BOUNCES, max_roughness: MASK_ROUGHNESS, ..TruthSettings::default() }
}
