//! Shared helpers for the integration tests: running the CLI, and comparing
//! images against references with FLIP.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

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

/// Compare `actual` (a PNG just rendered) with `tests/golden/NAME.png` by
/// mean FLIP error. With REFLLAB_BLESS=1 the reference is (re)written
/// instead. On a mismatch, NAME-actual.png and NAME-diff.png (FLIP error
/// map, magma) are written to target/test-out. Returns the mean error.
pub fn compare_golden(name: &str, actual: &Path, threshold: f32) -> f32 {
    let golden = repo().join("tests/golden").join(format!("{name}.png"));
    let act = image::open(actual).unwrap_or_else(|e| panic!("{}: {e}", actual.display())).to_rgb8();
    if std::env::var_os("REFLLAB_BLESS").is_some() {
        act.save(&golden).expect("write golden");
        return 0.0;
    }
    let refr = image::open(&golden)
        .unwrap_or_else(|e| {
            panic!("missing reference {} ({e}); run with REFLLAB_BLESS=1 and look at it before committing", golden.display())
        })
        .to_rgb8();
    assert_eq!(act.dimensions(), refr.dimensions(), "{name}: size differs from the reference");
    let (w, h) = act.dimensions();
    let r = nv_flip::FlipImageRgb8::with_data(w, h, refr.as_raw());
    let t = nv_flip::FlipImageRgb8::with_data(w, h, act.as_raw());
    let err = nv_flip::flip(r, t, nv_flip::DEFAULT_PIXELS_PER_DEGREE);
    let mean = nv_flip::FlipPool::from_image(&err).mean();
    if mean > threshold {
        let out = out_dir();
        act.save(out.join(format!("{name}-actual.png"))).expect("write actual");
        let diff = err.apply_color_lut(&nv_flip::magma_lut());
        image::RgbImage::from_raw(w, h, diff.to_vec()).expect("diff size").save(out.join(format!("{name}-diff.png"))).expect("write diff");
        panic!("{name}: mean FLIP {mean:.4} > {threshold}; see {}", out.display());
    }
    mean
}
