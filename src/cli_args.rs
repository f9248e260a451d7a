//! The command line's shared arguments and their parsers: what every
//! subcommand that renders accepts (the device and validation, scene
//! loading, the reflection settings), kept apart from `main` so that each
//! `*_cmd.rs` names them as `crate::…` without reaching into the dispatcher.

use std::path::PathBuf;

use refllab::Error;
use refllab::passes::bake::{Prefilter, ProbeLevels};
use refllab::passes::desc::Format;
use refllab::passes::forward::ReflectionMode;
use refllab::render::RenderSettings;
use refllab::vk::{Context, ContextOptions};

#[derive(clap::Args, Clone)]
pub struct GpuArgs {
    /// Use this device: an index from `refllab devices`, or part of its name.
    #[arg(long)]
    pub device: Option<String>,
    /// Enable the Khronos validation layer with synchronisation validation and
    /// best practices (with Arm's checks); exit 4 on any error, any warning not
    /// on the allow-list, or a NaN/Inf in the HDR frame.
    #[arg(long)]
    pub validate: bool,
}

impl GpuArgs {
    pub fn context_options(&self) -> ContextOptions {
        // REFLLAB_MEMORY_LIMIT (bytes) is the out-of-memory tests' fault injection.
        let memory_limit = std::env::var("REFLLAB_MEMORY_LIMIT").ok().and_then(|v| v.parse().ok());
        ContextOptions { validation: self.validate, device: self.device.clone(), memory_limit, surface: None }
    }
}

#[derive(clap::Args, Clone)]
pub struct SceneArgs {
    /// Let the scene's buffer and image URIs name files outside its folder
    /// (absolute paths, '..' above it, symlinks out of it). Refused by
    /// default with exit 3, naming the URI's JSON pointer.
    #[arg(long)]
    pub allow_outside_uris: bool,
}

impl SceneArgs {
    /// The scene at `path` (the built-in room when `None`), checked to exist.
    pub fn load(&self, path: Option<&std::path::Path>) -> Result<refllab::scene::Scene, Error> {
        if let Some(path) = path.filter(|p| !p.exists()) {
            return Err(Error::Usage(format!("scene file {} does not exist", path.display())));
        }
        let options = refllab::scene::gltf_load::LoadOptions { allow_outside_uris: self.allow_outside_uris };
        Ok(refllab::load_scene_with(path, options)?)
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum OnOff {
    On,
    Off,
}

pub fn parse_scale(s: &str) -> Result<f32, String> {
    match s.parse::<f32>() {
        Ok(v) if (0.125..=1.0).contains(&v) => Ok(v),
        _ => Err(format!("{s:?} is not a scale from 0.125 to 1")),
    }
}

#[derive(clap::Args, Clone)]
pub struct ReflArgs {
    /// off: no probe, no bake, no reflection code; infinite: the uncorrected
    /// cubemap lookup (Arm's "wrong reflections"); local: box-projected.
    #[arg(long, value_enum, default_value_t = Reflections::Local)]
    pub reflections: Reflections,
    /// Probe cube face size, when the probe does not give one; `auto` (with
    /// --max-error): per probe, the smallest size whose reflection error on
    /// the scene's camera stays under the budget.
    #[arg(long, default_value = "256", value_parser = parse_probe_size)]
    probe_size: ProbeSize,
    /// The error budget of --probe-size auto: RMSE of the reflection term, linear HDR (see `refllab accuracy`).
    #[arg(long)]
    max_error: Option<f64>,
    /// Mip-chain prefilter: ggx (glTF materials are GGX: a roughness-0 mirror stays sharp) or
    /// gaussian (AMD CubeMapGen's 8° base filter from Arm's talk: the talk's softer look).
    #[arg(long, value_enum, default_value_t = PrefilterArg::Ggx)]
    prefilter: PrefilterArg,
    /// Which roughness the GGX levels hold: claimed (each level nearest a material's roughness holds exactly that
    /// roughness, so the material reads one level, not a blend of two) or linear (level i holds i / (mips - 1))
    #[arg(long, value_enum, default_value_t = LevelsArg::Claimed)]
    probe_levels: LevelsArg,
    /// GGX samples per texel (--prefilter ggx).
    #[arg(long, default_value_t = refllab::passes::bake::DEFAULT_GGX_SAMPLES, value_parser = clap::value_parser!(u32).range(1..=65536))]
    ggx_samples: u32,
    /// Bake passes after the first, each with the previous result as the
    /// environment, so mirrors and metals inside a probe reflect (Unity's
    /// "Reflection Bounces"). 0: metals in the bake are black.
    #[arg(long, default_value_t = refllab::render::DEFAULT_BAKE_BOUNCES, value_parser = clap::value_parser!(u32).range(0..=8))]
    bake_bounces: u32,
    /// Use a prefiltered cubemap made elsewhere instead of baking: a directory
    /// of face images (px nx py ny pz nz, or CubeMapGen's c00..c05) or a .ktx2 file.
    #[arg(long)]
    cubemap: Option<PathBuf>,
    /// Face naming and orientation of --cubemap DIR.
    #[arg(long, value_enum, default_value_t = LayoutArg::Vulkan)]
    cubemap_layout: LayoutArg,
    /// Keep the separate tone-map subpass where the one-subpass frame (tone
    /// map in the mesh shader, no HDR attachment) would apply.
    #[arg(long)]
    tonemap_subpass: bool,
    /// Where the mesh fragment shaders read their constants: auto (flat
    /// varyings on llvmpipe, whose fragment-stage uniform loads are per-lane
    /// gathers; uniform blocks elsewhere), uniform or flat, for comparing the two.
    #[arg(long, value_enum, default_value_t = ConstantsArg::Auto)]
    fragment_constants: ConstantsArg,
    /// Who converts sRGB: auto (the shader on llvmpipe, whose sRGB sampling
    /// and render-target writes are emulated per texel and per fragment; the
    /// sRGB formats elsewhere), formats or shader, for comparing the two.
    #[arg(long, value_enum, default_value_t = SrgbArg::Auto)]
    srgb: SrgbArg,
    /// Runtime reflections of dynamic objects (the planar pass): on or off, for comparison.
    #[arg(long, value_enum, default_value_t = OnOff::On)]
    dynamic: OnOff,
    /// The planar reflection pass's resolution, a fraction of the frame's (0.125 to 1).
    #[arg(long, default_value_t = 0.5, value_parser = parse_scale)]
    dynamic_scale: f32,
    /// The dynamic cube of non-planar reflectors (the chrome sphere): all six
    /// faces each frame, one face per frame (time-sliced; the default, as
    /// engines ship it), or none.
    #[arg(long, value_enum, default_value_t = CubeArg::OneFace)]
    dynamic_cube: CubeArg,
    /// Which levels of the dynamic images' mip chains (the planar image, the
    /// dynamic cube) each frame makes: read (those the reflectors' roughness
    /// can reach; one level and no blit for a polished reflector) or full
    /// (every level), for comparing the two.
    #[arg(long, value_enum, default_value_t = ChainsArg::Read)]
    dynamic_chains: ChainsArg,
    /// Where the planar pass renders and the floor samples its image: reach
    /// (the dynamic objects' mirror images on screen, grown by what the
    /// reads can reach) or full (the whole image and reflector), for
    /// comparing the two.
    #[arg(long, value_enum, default_value_t = AreaArg::Reach)]
    dynamic_area: AreaArg,
}

#[derive(clap::ValueEnum, Clone, Copy, PartialEq, Eq)]
pub enum AreaArg {
    Reach,
    Full,
}

#[derive(clap::ValueEnum, Clone, Copy, PartialEq, Eq)]
pub enum ChainsArg {
    Read,
    Full,
}

#[derive(clap::ValueEnum, Clone, Copy, PartialEq, Eq)]
pub enum CubeArg {
    EveryFrame,
    OneFace,
    Off,
}

#[derive(clap::ValueEnum, Clone, Copy, PartialEq, Eq)]
pub enum LayoutArg {
    Vulkan,
    Cubemapgen,
}

impl From<LayoutArg> for refllab::cubemap::FaceLayout {
    fn from(l: LayoutArg) -> Self {
        match l {
            LayoutArg::Vulkan => refllab::cubemap::FaceLayout::Vulkan,
            LayoutArg::Cubemapgen => refllab::cubemap::FaceLayout::CubeMapGen,
        }
    }
}

#[derive(clap::ValueEnum, Clone, Copy, PartialEq, Eq)]
pub enum OutputArg {
    Color,
    Reflection,
}

#[derive(clap::ValueEnum, Clone, Copy, PartialEq, Eq)]
pub enum Reflections {
    Off,
    Infinite,
    Local,
}

#[derive(clap::ValueEnum, Clone, Copy, PartialEq, Eq)]
pub enum ConstantsArg {
    Auto,
    Uniform,
    Flat,
}

#[derive(clap::ValueEnum, Clone, Copy, PartialEq, Eq)]
pub enum SrgbArg {
    Auto,
    Formats,
    Shader,
}

#[derive(clap::ValueEnum, Clone, Copy, PartialEq, Eq)]
pub enum LevelsArg {
    Claimed,
    Linear,
}

#[derive(clap::ValueEnum, Clone, Copy, PartialEq, Eq)]
pub enum PrefilterArg {
    Gaussian,
    Ggx,
}

impl ReflArgs {
    pub fn apply(&self, s: &mut RenderSettings) -> Result<(), Error> {
        if let Some(path) = &self.cubemap {
            if !path.exists() {
                return Err(Error::Usage(format!("cubemap {} does not exist", path.display())));
            }
            let layout = self.cubemap_layout.into();
            s.cubemap = Some(std::sync::Arc::new(refllab::cubemap::load(path, layout)?));
        }
        s.reflections = match self.reflections {
            Reflections::Off => ReflectionMode::Off,
            Reflections::Infinite => ReflectionMode::Infinite,
            Reflections::Local => ReflectionMode::Local,
        };
        if let ProbeSize::Fixed(n) = self.probe_size {
            s.probe_size = n;
        }
        s.bake_bounces = self.bake_bounces;
        s.tonemap_subpass = self.tonemap_subpass;
        s.flat_constants = match self.fragment_constants {
            ConstantsArg::Auto => None,
            ConstantsArg::Uniform => Some(false),
            ConstantsArg::Flat => Some(true),
        };
        s.srgb_in_shader = match self.srgb {
            SrgbArg::Auto => None,
            SrgbArg::Formats => Some(false),
            SrgbArg::Shader => Some(true),
        };
        s.dynamic = self.dynamic == OnOff::On;
        s.dynamic_scale = self.dynamic_scale;
        s.dynamic_full_chains = self.dynamic_chains == ChainsArg::Full;
        s.dynamic_full_area = self.dynamic_area == AreaArg::Full;
        s.dynamic_cube = match self.dynamic_cube {
            CubeArg::EveryFrame => refllab::passes::dynamic::CubeUpdate::EveryFrame,
            CubeArg::OneFace => refllab::passes::dynamic::CubeUpdate::OneFace,
            CubeArg::Off => refllab::passes::dynamic::CubeUpdate::Off,
        };
        s.probe_levels = match self.probe_levels {
            LevelsArg::Claimed => ProbeLevels::Claimed,
            LevelsArg::Linear => ProbeLevels::Linear,
        };
        s.prefilter = match self.prefilter {
            PrefilterArg::Gaussian => Prefilter::Gaussian,
            PrefilterArg::Ggx => Prefilter::Ggx { samples: self.ggx_samples },
        };
        Ok(())
    }

    /// `--probe-size auto`'s budget, `None` for a fixed size; a usage error for a mismatched pair.
    pub fn auto_budget(&self) -> Result<Option<f64>, Error> {
        match (self.probe_size, self.max_error) {
            (ProbeSize::Auto, Some(e)) => Ok(Some(e)),
            (ProbeSize::Auto, None) => Err(Error::Usage("--probe-size auto needs --max-error E".into())),
            (ProbeSize::Fixed(_), Some(_)) => Err(Error::Usage("--max-error applies to --probe-size auto only".into())),
            (ProbeSize::Fixed(_), None) => Ok(None),
        }
    }

    /// Resolve `--probe-size auto`: give `scene`'s probes their sizes for `settings`.
    pub fn resolve_auto(&self, ctx: &Context, scene: &mut refllab::scene::Scene, settings: &RenderSettings) -> Result<(), Error> {
        match self.auto_budget()? {
            Some(e) => refllab::accuracy::auto::apply(ctx, scene, settings, e).map(|_| ()),
            None => Ok(()),
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ProbeSize {
    Fixed(u32),
    Auto,
}

/// `--fps`: frames per second of animation time (frame N is at N / fps
/// seconds), 1 to 1000.
pub fn parse_fps(s: &str) -> Result<refllab::scene::Clock, String> {
    let fps: f64 = s.parse().map_err(|_| format!("{s:?} is not a number"))?;
    refllab::scene::Clock::fixed(fps)
}

pub fn parse_probe_size(s: &str) -> Result<ProbeSize, String> {
    if s == "auto" {
        return Ok(ProbeSize::Auto);
    }
    let n: u32 = s.parse().map_err(|_| format!("--probe-size must be a number, got {s:?}"))?;
    refllab::reflect::probe::check_size(n)?;
    Ok(ProbeSize::Fixed(n))
}

pub fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s.split_once(['x', 'X']).ok_or_else(|| format!("expected WxH, got {s:?}"))?;
    let w: u32 = w.trim().parse().map_err(|_| format!("bad width in {s:?}"))?;
    let h: u32 = h.trim().parse().map_err(|_| format!("bad height in {s:?}"))?;
    if w == 0 || h == 0 || w > 16384 || h > 16384 {
        return Err(format!("size {w}x{h} out of range (1..=16384 per side)"));
    }
    Ok((w, h))
}

pub fn parse_hdr_format(s: &str) -> Result<Format, String> {
    match s {
        "b10g11r11" => Ok(Format::B10G11R11Float),
        "rgba16f" => Ok(Format::Rgba16Float),
        _ => Err(format!("--hdr-format must be b10g11r11 or rgba16f, got {s:?}")),
    }
}

pub fn parse_msaa(s: &str) -> Result<u32, String> {
    match s {
        "1" => Ok(1),
        "4" => Ok(4),
        _ => Err(format!("--msaa must be 1 or 4, got {s:?}")),
    }
}
