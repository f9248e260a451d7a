//! Shared helpers for the integration tests: running the CLI, comparing
//! images against references with FLIP, and the built-in room's floor.
#![allow(dead_code)]

pub mod box_room;
pub mod floor;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The lavapipe context the in-process render tests share.
pub fn lavapipe() -> refllab::vk::Context {
    refllab::vk::Context::new(&refllab::vk::ContextOptions::default()).expect("lavapipe: apt-get install mesa-vulkan-drivers")
}

/// A render's LDR output without its alpha, as FLIP takes it.
pub fn ldr_rgb8(out: &refllab::render::RenderOutput) -> Vec<u8> {
    out.ldr_rgba8.chunks_exact(4).flat_map(|p| [p[0], p[1], p[2]]).collect()
}

/// Mean FLIP between two RGB8 images of `w` × `h`.
pub fn mean_flip_rgb8(w: u32, h: u32, a: &[u8], b: &[u8]) -> f32 {
    let err = nv_flip::flip(
        nv_flip::FlipImageRgb8::with_data(w, h, a),
        nv_flip::FlipImageRgb8::with_data(w, h, b),
        nv_flip::DEFAULT_PIXELS_PER_DEGREE,
    );
    nv_flip::FlipPool::from_image(&err).mean()
}

pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Where tests write what they produce (actual and difference images).
pub fn out_dir() -> PathBuf {
    let d = repo().join("target").join("test-out");
    std::fs::create_dir_all(&d).expect("create target/test-out");
    d
}

/// The `refllab` binary with a private XDG_RUNTIME_DIR (silences a loader warning).
pub fn refllab() -> Command {
    let xdg = std::env::temp_dir().join(format!("refllab-xdg-{}", std::process::id()));
    let _ = std::fs::create_dir_all(&xdg);
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let _ = std::fs::set_permissions(&xdg, std::fs::Permissions::from_mode(0o700));
    }
    let mut c = Command::new(env!("CARGO_BIN_EXE_refllab"));
    c.env("XDG_RUNTIME_DIR", xdg).env("RUST_LOG", "warn");
    c
}

pub fn run(cmd: &mut Command) -> Output {
    cmd.output().expect("run refllab")
}

pub fn text(o: &Output) -> String {
    format!(
        "status {:?}\nstdout:\n{}\nstderr:\n{}",
        o.status.code(),
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// Mean FLIP error between two PNG files of the same size.
pub fn flip_between(a: &Path, b: &Path) -> f32 {
    let a = image::open(a).expect("image a").to_rgb8();
    let b = image::open(b).expect("image b").to_rgb8();
    assert_eq!(a.dimensions(), b.dimensions());
    let (w, h) = a.dimensions();
    let err = nv_flip::flip(
        nv_flip::FlipImageRgb8::with_data(w, h, a.as_raw()),
        nv_flip::FlipImageRgb8::with_data(w, h, b.as_raw()),
        nv_flip::DEFAULT_PIXELS_PER_DEGREE,
    );
    nv_flip::FlipPool::from_image(&err).mean()
}

/// Whether this run (re)writes references: only `REFLLAB_BLESS=1` does. Any
/// other value (`0`, empty, `yes`) compares, so a stray variable cannot turn
/// every golden test into one that passes by overwriting its reference.
pub fn blessing() -> bool {
    bless_requested(std::env::var_os("REFLLAB_BLESS").as_deref())
}

/// [`blessing`] on a given value (tested with `0`, which used to bless).
pub fn bless_requested(value: Option<&std::ffi::OsStr>) -> bool {
    value.is_some_and(|v| v == "1")
}

/// Compare `actual` (a PNG just rendered) with `tests/golden/NAME.png` by
/// mean FLIP error. With REFLLAB_BLESS=1 the reference is (re)written
/// instead. On a mismatch, NAME-actual.png and NAME-diff.png (FLIP error
/// map, magma) are written to target/test-out. Returns the mean error.
pub fn compare_golden(name: &str, actual: &Path, threshold: f32) -> f32 {
    compare_golden_in(name, actual, Region::All, threshold)
}

/// Which pixels a golden comparison pools its FLIP error over.
#[derive(Clone, Copy, Debug)]
pub enum Region<'a> {
    /// The whole image.
    All,
    /// Only where this other reference (tests/golden/NAME.png, same size)
    /// differs visibly (any channel by more than [`REGION_STEP`]) from the
    /// test's own: where the feature under test changes the picture (the
    /// ring's path between frame 1 and frame 30, the edges MSAA smooths). A
    /// whole-image mean dilutes those few pixels in a frame that is the same
    /// either way, so a broken feature could pass under the threshold.
    WhereDiffers(&'a str),
}

/// The 8-bit step above which two references count as different in
/// [`Region::WhereDiffers`].
pub const REGION_STEP: u8 = 8;

fn golden_path(name: &str) -> PathBuf {
    repo().join("tests/golden").join(format!("{name}.png"))
}

fn read_golden(name: &str) -> image::RgbImage {
    let golden = golden_path(name);
    image::open(&golden)
        .unwrap_or_else(|e| {
            panic!("missing reference {} ({e}); run with REFLLAB_BLESS=1 and look at it before committing", golden.display())
        })
        .to_rgb8()
}

/// The pixels `region` selects, as a mask over an image the size of `refr`.
fn region_mask(region: Region, refr: &image::RgbImage) -> Vec<bool> {
    match region {
        Region::All => vec![true; refr.as_raw().len() / 3],
        Region::WhereDiffers(other) => {
            let other = read_golden(other);
            assert_eq!(other.dimensions(), refr.dimensions(), "{other:?}: the region's reference has another size");
            refr.as_raw()
                .chunks_exact(3)
                .zip(other.as_raw().chunks_exact(3))
                .map(|(a, b)| a.iter().zip(b).any(|(x, y)| x.abs_diff(*y) > REGION_STEP))
                .collect()
        }
    }
}

/// Mean FLIP error of the PNG `actual` against `tests/golden/NAME.png`,
/// pooled over `region`, with the number of pixels pooled and the error map.
/// Never blesses: the negative controls call this directly.
pub fn golden_flip(name: &str, actual: &Path, region: Region) -> (f32, usize, nv_flip::FlipImageFloat) {
    let act = image::open(actual).unwrap_or_else(|e| panic!("{}: {e}", actual.display())).to_rgb8();
    let refr = read_golden(name);
    assert_eq!(act.dimensions(), refr.dimensions(), "{name}: size differs from the reference");
    let (w, h) = act.dimensions();
    let r = nv_flip::FlipImageRgb8::with_data(w, h, refr.as_raw());
    let t = nv_flip::FlipImageRgb8::with_data(w, h, act.as_raw());
    let err = nv_flip::flip(r, t, nv_flip::DEFAULT_PIXELS_PER_DEGREE);
    let mask = region_mask(region, &refr);
    let selected = mask.iter().filter(|&&m| m).count();
    // A region of a few pixels would make any mean meaningless.
    assert!(selected >= 64, "{name}: the region {region:?} holds only {selected} pixels");
    let sum: f64 = err.to_vec().iter().zip(&mask).filter(|(_, m)| **m).map(|(v, _)| f64::from(*v)).sum();
    ((sum / selected as f64) as f32, selected, err)
}

/// [`compare_golden`], the FLIP error pooled over `region` only.
pub fn compare_golden_in(name: &str, actual: &Path, region: Region, threshold: f32) -> f32 {
    if blessing() {
        let act = image::open(actual).unwrap_or_else(|e| panic!("{}: {e}", actual.display())).to_rgb8();
        act.save(golden_path(name)).expect("write golden");
        return 0.0;
    }
    let (mean, selected, err) = golden_flip(name, actual, region);
    if mean > threshold {
        let out = out_dir();
        std::fs::copy(actual, out.join(format!("{name}-actual.png"))).expect("write actual");
        let diff = err.apply_color_lut(&nv_flip::magma_lut());
        let (w, h) = (err.width(), err.height());
        image::RgbImage::from_raw(w, h, diff.to_vec()).expect("diff size").save(out.join(format!("{name}-diff.png"))).expect("write diff");
        panic!("{name}: mean FLIP {mean:.4} over {selected} pixels ({region:?}) > {threshold}; see {}", out.display());
    }
    mean
}

/// The built-in room's floor: its planar reflector.
pub fn room_floor(room: &refllab::scene::Scene) -> refllab::reflect::planar::Reflector {
    refllab::reflect::planar::find_reflectors(room).into_iter().find(|f| room.instances[f.instance].node == "builtin:floor").expect("floor")
}

/// The built-in room at `fps` frames a second, its floor at `roughness` where
/// one is given (else its own polished 0.04).
pub fn room_with_floor(fps: f64, roughness: Option<f32>) -> refllab::scene::Scene {
    let mut room = refllab::load_scene(None).expect("room");
    room.clock = refllab::scene::Clock::fixed(fps).expect("clock");
    if let Some(r) = roughness {
        let mat = room.meshes[room.instances[room_floor(&room).instance].mesh].material;
        room.materials[mat].roughness_factor = r;
    }
    room
}
