//! The headless render job: settings in, pixels and per-frame numbers out.

use crate::Error;
use crate::scene::Scene;
use crate::vk::{Context, DebugMessage, ForwardRenderer};

/// Default `--bake-bounces`: chosen from the doorway scene's measured error
/// (README, "Probes"; tests/integration/doorway.rs).
pub const DEFAULT_BAKE_BOUNCES: u32 = 1;

/// What to render. Plain data, so the CLI, tests and Android share it.
#[derive(Clone, Debug, PartialEq)]
pub struct RenderSettings {
    pub width: u32,
    pub height: u32,
    pub frames: u32,
    /// 1 or 4.
    pub msaa: u32,
    /// Store and read back the HDR attachment (`--hdr-out`, `--validate`).
    pub hdr_readback: bool,
    pub exposure: f32,
    /// Force the HDR attachment's format (default: B10G11R11, else RGBA16F).
    pub hdr_format: Option<crate::passes::desc::Format>,
    pub reflections: crate::passes::forward::ReflectionMode,
    /// Probe face size when the probe does not say (`--probe-size`).
    pub probe_size: u32,
    pub prefilter: crate::passes::bake::Prefilter,
    /// Which roughness the GGX levels hold (`--probe-levels`).
    pub probe_levels: crate::passes::bake::ProbeLevels,
    /// Bake passes after the first, each reflecting the previous result
    /// (`--bake-bounces`; see `vk::probes::bake_bounces`).
    pub bake_bounces: u32,
    /// Use this prefiltered cube (`--cubemap`) instead of baking one.
    pub cubemap: Option<std::sync::Arc<crate::passes::bake::CubeData>>,
    /// Write each pixel's probe lookup direction instead of its colour (RGBA32F HDR), for tests.
    pub debug_directions: bool,
    /// With `debug_directions` in a scene of several probes: write the
    /// draw's second probe's direction and weight instead of the first's.
    pub debug_second_probe: bool,
    /// Keep the separate tone-map subpass even where the one-subpass frame
    /// applies (`--tonemap-subpass`; for comparing the two).
    pub tonemap_subpass: bool,
    /// Draw opaque and masked draws in scene order instead of front to back
    /// (`passes::forward::scene_order`): the control of the test that the
    /// sort changes no pixel.
    pub scene_order: bool,
    /// Runtime reflections of dynamic objects (`--dynamic`): a planar pass
    /// per frame for the planar reflector in view. Pruned when the scene
    /// has no dynamic object or no planar reflector.
    pub dynamic: bool,
    /// The planar pass's resolution as a fraction of the frame's (`--dynamic-scale`).
    pub dynamic_scale: f32,
    /// How the dynamic cube of non-planar reflectors is updated (`--dynamic-cube`).
    pub dynamic_cube: crate::passes::dynamic::CubeUpdate,
    /// Where the mesh fragment shaders read their constants
    /// (`--fragment-constants`): `None` lets the driver decide
    /// (`Context::fragment_uniforms_are_gathers`), `Some(true)` forces the
    /// flat varyings, `Some(false)` the uniform blocks.
    pub flat_constants: Option<bool>,
    /// Make every level of the dynamic chains (the planar image, the
    /// dynamic cube), not only those the reflectors' roughness reads
    /// (`passes::dynamic::levels_read`): for comparing the two, which must
    /// give the same pixels.
    pub dynamic_full_chains: bool,
    /// Render the planar pass over its whole image and sample it over the
    /// whole reflector, not only where the dynamic objects' mirror images
    /// can show (`reflect::planar_reach`): for comparing the two, which must
    /// give the same pixels.
    pub dynamic_full_area: bool,
    /// Who converts to and from sRGB (`--srgb`): `None` lets the driver
    /// decide (`Context::srgb_formats_are_emulated`), `Some(true)` forces the
    /// shader path (albedo and emissive textures held linear in 10 bits, a
    /// UNORM output the one-subpass mesh shader encodes), `Some(false)` the
    /// sRGB formats, whose conversions the texture unit and the render
    /// target's write-out do.
    pub srgb_in_shader: Option<bool>,
    /// Render as for a swapchain whose preTransform turns the picture this
    /// many quarter turns clockwise (`Swapchain::quarter_turns`, which
    /// overrides it when presenting): `width` × `height` is then the
    /// display's native size and the picture lies turned in it. Headless,
    /// so that tests can check what a rotated tablet display runs.
    pub quarter_turns: u32,
}

impl Default for RenderSettings {
    fn default() -> Self {
        Self {
            width: 1280,
            height: 720,
            frames: 1,
            msaa: 1,
            hdr_readback: false,
            exposure: 1.0,
            hdr_format: None,
            reflections: crate::passes::forward::ReflectionMode::Local,
            probe_size: crate::reflect::probe::DEFAULT_SIZE,
            prefilter: crate::passes::bake::Prefilter::GGX,
            probe_levels: crate::passes::bake::ProbeLevels::Claimed,
            bake_bounces: DEFAULT_BAKE_BOUNCES,
            debug_directions: false,
            debug_second_probe: false,
            tonemap_subpass: false,
            scene_order: false,
            dynamic: true,
            dynamic_scale: 0.5,
            dynamic_cube: crate::passes::dynamic::CubeUpdate::OneFace,
            cubemap: None,
            flat_constants: None,
            dynamic_full_chains: false,
            dynamic_full_area: false,
            srgb_in_shader: None,
            quarter_turns: 0,
        }
    }
}

/// Timings of one frame, in milliseconds.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FrameStats {
    /// CPU time spent recording the command buffer.
    pub cpu_record_ms: f64,
    /// CPU time in vkQueueSubmit.
    pub cpu_submit_ms: f64,
    /// CPU time waiting on the slot's fence (the GPU two frames back).
    pub cpu_wait_ms: f64,
    /// Submit-to-submit wall time: in steady state, the frame's cost.
    pub frame_ms: f64,
    /// GPU time of the whole frame (first to last pass-boundary timestamp), if available.
    pub gpu_ms: Option<f64>,
    /// GPU time of each pass, in submission order (empty without timestamps).
    pub passes: Vec<(String, f64)>,
    /// Draws recorded with the contained (single-box, no fallback) variant
    /// this frame: what was bound, for tests of per-frame variant choice.
    pub contained_draws: usize,
    /// Fragment-shader invocations of the forward pass (pipeline statistics,
    /// where the device has them): divided by the pixel count, the overdraw.
    pub fragments: Option<u64>,
    /// Samples of the forward pass's shading subpass that passed the depth
    /// test (a precise occlusion query, where the device has it): what an
    /// early-depth device shades. Divided by pixels × samples, the shaded
    /// fragments per pixel.
    pub shaded: Option<u64>,
}

/// A frame's cost: its GPU time where the device has timestamps, else its
/// submit-to-submit wall time. What the suite, the breakdown and the accuracy
/// report compare (against the floor, against each other).
pub fn frame_cost(f: &FrameStats) -> f64 {
    f.gpu_ms.unwrap_or(f.frame_ms)
}

#[derive(Clone, Debug)]
pub struct RenderOutput {
    pub width: u32,
    pub height: u32,
    /// Tone-mapped sRGB output, rows top to bottom.
    pub ldr_rgba8: Vec<u8>,
    /// Linear HDR colour, when read back.
    pub hdr_rgb: Option<Vec<[f32; 3]>>,
    pub frames: Vec<FrameStats>,
}

impl RenderOutput {
    /// Number of HDR values that are NaN or infinite (None without HDR readback).
    pub fn non_finite_count(&self) -> Option<usize> {
        self.hdr_rgb.as_ref().map(|h| h.iter().flatten().filter(|v| !v.is_finite()).count())
    }
}

/// Median of `values` (None if empty).
pub fn median(values: &[f64]) -> Option<f64> {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    Some(if n % 2 == 1 { v[n / 2] } else { (v[n / 2 - 1] + v[n / 2]) * 0.5 })
}

/// What `--validate` judges.
#[derive(Clone, Debug, Default)]
pub struct ValidationReport {
    pub errors: Vec<DebugMessage>,
    pub disallowed_warnings: Vec<DebugMessage>,
    pub non_finite_hdr: usize,
}

impl ValidationReport {
    pub fn from_run(ctx: &Context, out: &RenderOutput) -> Self {
        let log = ctx.debug_log();
        Self {
            errors: log.messages().into_iter().filter(|m| m.severity == crate::vk::Severity::Error).collect(),
            disallowed_warnings: log.disallowed_warnings(),
            non_finite_hdr: out.non_finite_count().unwrap_or(0),
        }
    }

    pub fn is_clean(&self) -> bool {
        self.errors.is_empty() && self.disallowed_warnings.is_empty() && self.non_finite_hdr == 0
    }
}

/// Render `scene` with `settings` on `ctx`.
pub fn render(ctx: &Context, scene: &Scene, settings: &RenderSettings) -> Result<RenderOutput, Error> {
    let mut r = ForwardRenderer::new(ctx, scene, settings)?;
    Ok(r.render(scene)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_of_odd_even_and_empty() {
        assert_eq!(median(&[3.0, 1.0, 2.0]), Some(2.0));
        assert_eq!(median(&[4.0, 1.0, 2.0, 3.0]), Some(2.5));
        assert_eq!(median(&[]), None);
        assert_eq!(median(&[f64::NAN, 1.0]), Some(1.0));
    }

    #[test]
    fn non_finite_counts_nan_and_inf() {
        let out = RenderOutput {
            width: 2,
            height: 1,
            ldr_rgba8: vec![0; 8],
            hdr_rgb: Some(vec![[0.0, f32::NAN, 1.0], [f32::INFINITY, 0.0, 0.0]]),
            frames: vec![],
        };
        assert_eq!(out.non_finite_count(), Some(2));
    }
}
