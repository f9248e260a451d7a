//! The KTX2 import, tested with a cube the Khronos glTF-IBL-Sampler made
//! (tests/data/ibl-sampler/README.md says how): it loads, its faces are in
//! the order and orientation refllab's own GGX chain of the same panorama
//! has, and a render lit by it looks like one lit by refllab's own bake.

use std::path::Path;
use std::process::Command;

use refllab::cubemap::compare::compare;
use refllab::passes::bake::{CubeData, Prefilter};
use refllab::vk::{Context, ContextOptions, PrefilterOptions, prefilter_cube};

const PANORAMA: &str = "tests/data/ibl-sampler/room64.hdr";
const PEER: &str = "tests/data/ibl-sampler/room64_ggx1024.ktx2";

fn load(path: &str) -> CubeData {
    refllab::cubemap::load(Path::new(path), Default::default()).expect("test data loads")
}

#[test]
fn the_peers_ktx2_matches_our_chain_of_the_same_panorama_face_for_face() {
    let peer = load(PEER);
    assert_eq!((peer.size, peer.mips, peer.faces.len()), (64, 7, 42));
    let source = load(PANORAMA);
    assert_eq!((source.size, source.mips), (64, 1));
    let ctx = Context::new(&ContextOptions::default()).expect("lavapipe: apt-get install mesa-vulkan-drivers");
    let (ours, _) = prefilter_cube(&ctx, &source, &PrefilterOptions::for_size(Prefilter::GGX, 64)).expect("prefilter");
    assert_eq!((ours.size, ours.mips), (64, 7));
    let errors = compare(&ours, &peer).expect("same size");
    for e in &errors {
        eprintln!("mip {} ({}²): rel RMSE {:.4}, rel max {:.3}", e.mip, e.size, e.rel_rmse, e.rel_max);
    }
    // The two filters differ in their LOD bias, which shows most at the
    // roughest mips (the peer over-blurs there: see the README).
    assert!(errors[..5].iter().all(|e| e.rel_rmse < 0.07), "{errors:?}");
    assert!(errors.iter().all(|e| e.rel_rmse < 0.2), "{errors:?}");
    // The control: the same cube with +Y and −Y swapped (a face-order bug)
    // or one face mirrored (an orientation bug) is far off.
    let mut swapped = peer.clone();
    for m in 0..peer.mips as usize {
        swapped.faces.swap(m * 6 + 2, m * 6 + 3);
    }
    let mut mirrored = peer.clone();
    let n = 64;
    mirrored.faces[4] = (0..n * n).map(|i| peer.faces[4][(i / n) * n + (n - 1 - i % n)]).collect();
    let swapped_e = compare(&ours, &swapped).expect("size")[1].rel_rmse;
    let mirrored_e = compare(&ours, &mirrored).expect("size")[0].rel_rmse;
    eprintln!("controls: ±Y swapped {swapped_e:.4} at mip 1, +Z mirrored {mirrored_e:.4} at mip 0");
    assert!(swapped_e > 5.0 * errors[1].rel_rmse && mirrored_e > 5.0 * errors[0].rel_rmse.max(0.01));
}

fn refllab() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_refllab"));
    let xdg = std::env::temp_dir().join(format!("refllab-xdg-{}", std::process::id()));
    let _ = std::fs::create_dir_all(&xdg);
    c.env("XDG_RUNTIME_DIR", xdg).env("RUST_LOG", "warn");
    c
}

/// Below this mean |Δ| a render is our own bake, not one lit by the peer.
const PEER_MIN: f64 = 0.05;

fn mean_abs_diff(a: &Path, b: &Path) -> f64 {
    let (a, b) = (image::open(a).expect("png").to_rgb8(), image::open(b).expect("png").to_rgb8());
    assert_eq!(a.dimensions(), b.dimensions());
    let sum: u64 = a.as_raw().iter().zip(b.as_raw()).map(|(x, y)| u64::from(x.abs_diff(*y))).sum();
    sum as f64 / a.as_raw().len() as f64
}

#[test]
fn a_render_lit_by_the_peers_cube_looks_like_one_lit_by_our_bake() {
    let out = std::env::temp_dir().join(format!("refllab-ibl-{}", std::process::id()));
    std::fs::create_dir_all(&out).expect("dir");
    let render = |extra: &[&str], name: &str| {
        let path = out.join(name);
        let o = refllab()
            .args(["render", "--size", "160x90", "--probe-size", "64", "--prefilter", "ggx", "--validate", "--out"])
            .arg(&path)
            .args(extra)
            .output()
            .expect("run refllab");
        assert_eq!(o.status.code(), Some(0), "{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
        path
    };
    let baked = render(&[], "baked.png");
    let peer = render(&["--cubemap", PEER], "peer.png");
    let off = render(&["--reflections", "off"], "off.png");
    // A second bake: what the peer's render would be if --cubemap were ignored.
    let ignored = render(&[], "ignored.png");
    let (e, control) = (mean_abs_diff(&baked, &peer), mean_abs_diff(&baked, &off));
    let ignored_e = mean_abs_diff(&baked, &ignored);
    eprintln!("mean |Δ| (8-bit) baked/peer {e:.3}, baked/no reflections {control:.3}, baked/baked again {ignored_e:.3}");
    // Close to our bake, but not it: the peer's cube is a different filter of
    // a panorama of the room, so it cannot match exactly (measured: 0.247; 1.83
    // since the room's floor became polished dark stone, which the vendored
    // cube, made from the old checkerboard room, does not show; reflections off
    // still read 16.5).
    let lit_by_the_peer = |e: f64| e > PEER_MIN && e < 2.5 && control > 4.0 * e;
    assert!(lit_by_the_peer(e), "baked/peer {e}, baked/off {control}");
    // The control: a render that ignored --cubemap (our own bake again) is
    // rejected by the same check (measured: 0.000: the render is deterministic).
    assert!(!lit_by_the_peer(ignored_e), "a render ignoring --cubemap must fail: {ignored_e}");
    let _ = std::fs::remove_dir_all(out);
}

/// `refllab prefilter PANORAMA --reference PEER` with `extra`: its output,
/// and the mean relative RMSE it reports against the peer.
fn prefilter_against_peer(out: &Path, extra: &[&str]) -> (String, f64) {
    let o = refllab()
        .args(["prefilter", PANORAMA, "--reference", PEER, "--runs", "1", "--validate", "--out"])
        .arg(out)
        .args(extra)
        .output()
        .expect("run refllab");
    let text = format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    assert_eq!(o.status.code(), Some(0), "{text}");
    assert!(text.contains("validation: 0 error(s), 0 disallowed warning(s)"), "{text}");
    let value = text
        .lines()
        .find_map(|l| l.strip_prefix("mean rel RMSE over 7 mips: "))
        .and_then(|v| v.trim().parse::<f64>().ok())
        .unwrap_or_else(|| panic!("no mean rel RMSE over 7 mips in:\n{text}"));
    (text, value)
}

/// The mean over the 7 mips of our GGX chain against the peer's (measured:
/// 0.0558; the per-mip bounds are in the face-for-face test above).
const PEER_RMSE_MAX: f64 = 0.08;

#[test]
fn the_prefilter_command_writes_a_chain_and_reports_its_error_against_the_peer() {
    let out = std::env::temp_dir().join(format!("refllab-prefilter-{}.ktx2", std::process::id()));
    let (_, rmse) = prefilter_against_peer(&out, &[]);
    eprintln!("prefilter ggx against the peer: mean rel RMSE {rmse:.4}");
    assert!(rmse > 0.0 && rmse < PEER_RMSE_MAX, "mean rel RMSE {rmse}");
    // The control: the Gaussian chain, a different filter, reports an error
    // the same bound rejects (measured: 0.4244).
    let control = std::env::temp_dir().join(format!("refllab-prefilter-{}-gaussian.ktx2", std::process::id()));
    let (_, gaussian) = prefilter_against_peer(&control, &["--prefilter", "gaussian"]);
    eprintln!("control, gaussian against the peer: mean rel RMSE {gaussian:.4}");
    assert!(gaussian >= PEER_RMSE_MAX, "the Gaussian chain must fail the bound: {gaussian}");
    let _ = std::fs::remove_file(control);
    let chain = refllab::cubemap::load(&out, Default::default()).expect("written chain loads");
    assert_eq!((chain.size, chain.mips), (64, 7));
    let _ = std::fs::remove_file(out);
    // A missing input is a usage error.
    let o = refllab().args(["prefilter", "no/such/cube.ktx2"]).output().expect("run refllab");
    assert_eq!(o.status.code(), Some(2));
}
