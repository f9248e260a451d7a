//! Fuzzing the scene loader with proptest: mutated JSON of the Khronos
//! sample models in `tests/data`, and truncated, bit-flipped or re-sized GLB
//! containers built from them (plus the corpus's own .glb files when the
//! glTF-Validator corpus is present).
//!
//! Every case goes through `refllab::load_scene` (the glTF loader, then
//! static batching), as the CLI does. It must not panic; an error must name
//! a JSON pointer; and a scene that loads must hold nothing the GPU would
//! trust wrongly (indices in range, finite vertices and transforms, every
//! mesh, material, texture and image reference valid, image sizes matching
//! their pixels).
//!
//! Bounds: `REFLLAB_FUZZ_CASES` cases per target (default 256, so plain
//! `cargo test` stays fast); with `REFLLAB_FUZZ_SECONDS` set, each target
//! instead keeps running fresh batches until that many seconds have passed
//! (CI: 60). `REFLLAB_FUZZ_SEED` fixes the first batch's seed (the default
//! is fixed too, so plain runs are reproducible; timed runs vary the seed per
//! batch and print it with any failure). A case running longer than
//! [`CASE_LIMIT`] aborts the run, printing the input, as a hang.
//!
//! The seeds are in `seeds.rs`, the JSON and byte mutations in
//! `mutations.rs`; this file checks and runs them.

#[path = "../common/mod.rs"]
mod common;
mod mutations;
mod seeds;

use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Mutex, OnceLock};
use std::time::{Duration, Instant};

use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed, TestCaseError, TestError, TestRunner};

use mutations::{apply, apply_bytes, byte_op, op};
use seeds::{seed_glbs, seed_models};

/// Longest one load may take before the run is stopped as a hang.
const CASE_LIMIT: Duration = Duration::from_secs(30);

// -------------------------------------------------------------- checking

static CURRENT: Mutex<Option<(Instant, String)>> = Mutex::new(None);

/// Abort the whole run if one case takes longer than [`CASE_LIMIT`]: a
/// loader hang would otherwise stall CI silently.
fn start_watchdog() {
    static STARTED: OnceLock<()> = OnceLock::new();
    STARTED.get_or_init(|| {
        std::thread::spawn(|| {
            loop {
                std::thread::sleep(Duration::from_secs(1));
                let guard = CURRENT.lock().unwrap_or_else(|e| e.into_inner());
                if let Some((since, what)) = guard.as_ref() {
                    if since.elapsed() > CASE_LIMIT {
                        eprintln!("fuzz: a case has run for {} s (hang): {what}", since.elapsed().as_secs());
                        std::process::abort();
                    }
                }
            }
        });
    });
}

fn scratch_file(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("refllab-fuzz-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("scratch dir");
    let thread = format!("{:?}", std::thread::current().id()).replace(|c: char| !c.is_ascii_alphanumeric(), "");
    dir.join(format!("{thread}-{name}"))
}

/// Load `bytes` as a file named `name` and judge the result.
fn check(bytes: &[u8], name: &str, describe: &dyn Fn() -> String) -> Result<(), TestCaseError> {
    let path = scratch_file(name);
    std::fs::write(&path, bytes).map_err(|e| TestCaseError::fail(format!("write {}: {e}", path.display())))?;
    *CURRENT.lock().unwrap_or_else(|e| e.into_inner()) = Some((Instant::now(), describe()));
    let result = refllab::load_scene(Some(&path));
    *CURRENT.lock().unwrap_or_else(|e| e.into_inner()) = None;
    tally(&result);
    let verdict = match result {
        Err(e) => {
            let msg = e.to_string();
            match e.pointer() {
                None => Err(format!("error names no JSON pointer: {msg}")),
                Some(ptr) if !ptr.starts_with('/') => Err(format!("pointer {ptr:?} is not a JSON pointer: {msg}")),
                Some(ptr) if !(msg.contains(ptr) && msg.contains(&path.display().to_string())) => {
                    Err(format!("message lacks the file or the pointer: {msg}"))
                }
                Some(_) => Ok(()),
            }
        }
        Ok(scene) => scene_is_safe(&scene),
    };
    verdict.map_err(|why| {
        // Keep the failing file (the last one kept is the shrunk case).
        let keep = common::out_dir().join(format!("fuzz-failure-{name}"));
        let _ = std::fs::copy(&path, &keep);
        TestCaseError::fail(format!("{why}\n(the case is kept in {})", keep.display()))
    })
}

/// What the GPU side trusts about a loaded scene.
fn scene_is_safe(s: &refllab::scene::Scene) -> Result<(), String> {
    for (m, mesh) in s.meshes.iter().enumerate() {
        if let Some(i) = mesh.indices.iter().find(|&&i| i as usize >= mesh.vertices.len()) {
            return Err(format!("mesh {m}: index {i} >= {} vertices", mesh.vertices.len()));
        }
        if mesh.indices.len() % 3 != 0 {
            return Err(format!("mesh {m}: {} indices is not a triangle list", mesh.indices.len()));
        }
        if mesh.material >= s.materials.len() {
            return Err(format!("mesh {m}: material {} of {}", mesh.material, s.materials.len()));
        }
        let bad = mesh
            .vertices
            .iter()
            .position(|v| v.position.iter().chain(&v.normal).chain(&v.uv).chain(&v.tangent).chain(&v.color).any(|c| !c.is_finite()));
        if let Some(v) = bad {
            return Err(format!("mesh {m}: vertex {v} is not finite: {:?}", mesh.vertices[v]));
        }
    }
    for (i, inst) in s.instances.iter().enumerate() {
        if inst.mesh >= s.meshes.len() {
            return Err(format!("instance {i}: mesh {} of {}", inst.mesh, s.meshes.len()));
        }
        if !inst.world.is_finite() {
            return Err(format!("instance {i} ({}): world matrix not finite", inst.node));
        }
    }
    for (m, mat) in s.materials.iter().enumerate() {
        let refs =
            [mat.base_color_texture, mat.metallic_roughness_texture, mat.normal_texture, mat.occlusion_texture, mat.emissive_texture];
        if let Some(t) = refs.iter().flatten().find(|t| t.texture >= s.textures.len()) {
            return Err(format!("material {m}: texture {} of {}", t.texture, s.textures.len()));
        }
        let factors = mat.base_color_factor.iter().chain(&mat.emissive_factor).chain([
            &mat.metallic_factor,
            &mat.roughness_factor,
            &mat.normal_scale,
            &mat.occlusion_strength,
            &mat.alpha_cutoff,
        ]);
        if factors.clone().any(|f| !f.is_finite()) {
            return Err(format!("material {m}: a factor is not finite: {mat:?}"));
        }
    }
    for (t, tex) in s.textures.iter().enumerate() {
        if tex.image >= s.images.len() {
            return Err(format!("texture {t}: image {} of {}", tex.image, s.images.len()));
        }
    }
    for (i, img) in s.images.iter().enumerate() {
        if img.width == 0 || img.height == 0 || img.rgba8.len() != img.width as usize * img.height as usize * 4 {
            return Err(format!("image {i}: {}x{} with {} bytes", img.width, img.height, img.rgba8.len()));
        }
    }
    for (i, l) in s.lights.iter().enumerate() {
        if !(l.color.is_finite() && l.intensity.is_finite()) {
            return Err(format!("light {i} is not finite: {l:?}"));
        }
    }
    if !s.camera.view.is_finite() {
        return Err(format!("camera view is not finite: {:?}", s.camera.view));
    }
    // The CLI allows any aspect from 1:16384 to 16384:1.
    for aspect in [1.0 / 16384.0, 16.0 / 9.0, 16384.0] {
        let vp = s.camera.view_proj(aspect);
        if !vp.is_finite() {
            return Err(format!("camera view-projection at aspect {aspect} is not finite: {vp:?}"));
        }
    }
    // The probes the renderer bakes: the declared ones, or the default one
    // fitted to the static bounds.
    for p in refllab::reflect::resolve_probes(&s.probes, s.static_bounds()) {
        let (b, params) = (p.bounds, p.shader_params());
        let finite = p.capture.is_finite() && b.min.is_finite() && b.max.is_finite() && p.blend_distance.is_finite();
        let params_finite = params.box_min_rel.is_finite() && params.box_max_rel.is_finite() && params.tolerance.is_finite();
        if !(finite && params_finite && b.min.cmplt(b.max).all() && p.blend_distance > 0.0) {
            return Err(format!("probe {:?} is not usable: {p:?} {params:?}", p.node));
        }
        if p.size.is_some_and(|n| !n.is_power_of_two()) {
            return Err(format!("probe {:?} size {:?} is not a power of two", p.node, p.size));
        }
    }
    Ok(())
}

thread_local! {
    /// Outcomes by kind, printed with REFLLAB_FUZZ_STATS=1 to see where the
    /// mutations land (a fuzzer whose cases all fail at byte 0 tests nothing).
    static TALLY: std::cell::RefCell<std::collections::BTreeMap<String, u64>> = Default::default();
}

fn tally(result: &Result<refllab::scene::Scene, refllab::scene::SceneError>) {
    if std::env::var_os("REFLLAB_FUZZ_STATS").is_none() {
        return;
    }
    let key = match result {
        Ok(s) => format!("loaded ({} meshes)", if s.meshes.is_empty() { "no" } else { "some" }),
        Err(e) => {
            let msg = e.to_string();
            let ptr = e.pointer().unwrap_or("");
            let shape: String = ptr.split('/').map(|p| if p.parse::<u64>().is_ok() { "N" } else { p }).collect::<Vec<_>>().join("/");
            let problem = msg.rsplit_once(&format!("{ptr}: ")).map_or(msg.as_str(), |(_, p)| p);
            let words: String =
                problem.split_whitespace().filter(|w| !w.chars().any(|c| c.is_ascii_digit())).take(6).collect::<Vec<_>>().join(" ");
            format!("{shape}: {words}")
        }
    };
    TALLY.with(|t| *t.borrow_mut().entry(key).or_default() += 1);
}

fn print_tally(target: &str) {
    let mut t: Vec<(String, u64)> = TALLY.with(|t| std::mem::take(&mut *t.borrow_mut())).into_iter().collect();
    t.sort_by_key(|(_, n)| std::cmp::Reverse(*n));
    for (k, n) in t.iter().take(25) {
        println!("  {target} {n:>7}  {k}");
    }
}

// --------------------------------------------------------------- running

fn env_u64(name: &str) -> Option<u64> {
    std::env::var(name).ok().and_then(|v| v.parse().ok())
}

/// Run `test` over `strategy`: REFLLAB_FUZZ_CASES cases, or batches until
/// REFLLAB_FUZZ_SECONDS have passed. Returns how many cases ran.
fn fuzz<S: Strategy>(target: &str, strategy: S, test: impl Fn(S::Value) -> Result<(), TestCaseError>) -> u64
where
    S::Value: std::fmt::Debug,
{
    start_watchdog();
    let seconds = env_u64("REFLLAB_FUZZ_SECONDS");
    let cases = env_u64("REFLLAB_FUZZ_CASES").unwrap_or(256).clamp(1, u64::from(u32::MAX)) as u32;
    let mut seed = env_u64("REFLLAB_FUZZ_SEED").unwrap_or(0x5eed_f4e1_1ab0);
    let start = Instant::now();
    let mine = AtomicU64::new(0);
    loop {
        let batch = if seconds.is_some() { cases.min(64) } else { cases };
        let config = Config { cases: batch, failure_persistence: None, rng_seed: RngSeed::Fixed(seed), ..Config::default() };
        let mut runner = TestRunner::new(config);
        let result = runner.run(&strategy, |v| {
            mine.fetch_add(1, Ordering::Relaxed);
            test(v)
        });
        match result {
            Ok(()) => {}
            Err(TestError::Fail(why, input)) => {
                let n = mine.load(Ordering::Relaxed);
                panic!(
                    "{target}: seed {seed}, after {n} executions in {:.0} s: {why}\nminimal input: {input:#?}",
                    start.elapsed().as_secs_f64()
                );
            }
            Err(TestError::Abort(why)) => panic!("{target}: seed {seed}: aborted: {why}"),
        }
        match seconds {
            Some(s) if start.elapsed() < Duration::from_secs(s) => {
                seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407)
            }
            _ => break,
        }
    }
    let mine = mine.into_inner();
    let secs = start.elapsed().as_secs_f64();
    print_tally(target);
    println!("fuzz {target}: {mine} executions in {secs:.1} s ({:.0}/s), no failure", mine as f64 / secs.max(1e-9));
    mine
}

#[test]
fn mutated_gltf_json_never_panics_and_errors_name_a_pointer() {
    let seeds = seed_models();
    let strategy = (0..seeds.len(), proptest::collection::vec(op(), 1..6), 0u8..8);
    fuzz("json", strategy, |(seed, ops, cut)| {
        let (name, doc) = &seeds[seed];
        let mut doc = doc.clone();
        for op in &ops {
            apply(&mut doc, op);
        }
        let mut bytes = serde_json::to_vec(&doc).map_err(|e| TestCaseError::fail(e.to_string()))?;
        // One case in eight is also cut short (JSON syntax errors).
        if cut == 0 {
            let n = bytes.len() * usize::from(ops.len() as u8 % 4 + 1) / 5;
            bytes.truncate(n);
        }
        check(&bytes, "case.gltf", &|| format!("{name} with {ops:?} cut {cut}"))
    });
}

#[test]
fn damaged_glb_never_panics_and_errors_name_a_pointer() {
    let glbs = seed_glbs();
    // Three cases in four start from the (valid) GLBs built from tests/data,
    // the rest from the corpus's (mostly broken) ones.
    let built = seed_models().len();
    let seed = if glbs.len() > built { prop_oneof![3 => 0..built, 1 => built..glbs.len()].boxed() } else { (0..built).boxed() };
    let strategy = (seed, proptest::collection::vec(byte_op(), 1..5));
    fuzz("glb", strategy, |(seed, ops)| {
        let (name, bytes) = &glbs[seed];
        let mut bytes = bytes.clone();
        for op in &ops {
            apply_bytes(&mut bytes, op);
        }
        check(&bytes, "case.glb", &|| format!("{name} with {ops:?}"))
    });
}

/// The GLBs built from the seed models load as their .gltf twins do, so the
/// GLB fuzzing starts from valid files, not from ones refused at byte 0.
#[test]
fn glb_seeds_are_valid() {
    for ((name, doc), (_, glb)) in seed_models().iter().zip(seed_glbs()) {
        let gltf = serde_json::to_vec(doc).expect("serialise");
        let (a, b) = (scratch_file("seed.gltf"), scratch_file("seed.glb"));
        std::fs::write(&a, gltf).expect("write");
        std::fs::write(&b, glb).expect("write");
        let from_gltf = refllab::load_scene(Some(&a)).unwrap_or_else(|e| panic!("{name}: {e}"));
        let from_glb = refllab::load_scene(Some(&b)).unwrap_or_else(|e| panic!("{name} as GLB: {e}"));
        assert_eq!(from_gltf.meshes.len(), from_glb.meshes.len(), "{name}");
        assert_eq!(from_gltf.images.len(), from_glb.images.len(), "{name}");
        for (x, y) in from_gltf.meshes.iter().zip(&from_glb.meshes) {
            assert_eq!(x.vertices, y.vertices, "{name}");
            assert_eq!(x.indices, y.indices, "{name}");
        }
    }
}

fn base64_encode(data: &[u8]) -> String {
    const T: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::new();
    for c in data.chunks(3) {
        let n = (u32::from(c[0]) << 16) | (u32::from(*c.get(1).unwrap_or(&0)) << 8) | u32::from(*c.get(2).unwrap_or(&0));
        for k in 0..4 {
            out.push(if k <= c.len() { T[(n >> (18 - 6 * k)) as usize & 63] as char } else { '=' });
        }
    }
    out
}

/// Found by fuzzing the GLB (one inserted byte shifted the float data):
/// geometry of denormal size, flat in x. It loads, so the default probe
/// fitted to its bounds must still have volume (the box projection divides
/// by the box's extent).
#[test]
fn denormal_sized_geometry_gets_a_default_probe_with_volume() {
    let positions: Vec<u8> = [0.0f32, 0.0, 0.0, 0.0, 1e-43, 0.0, 0.0, 0.0, 1e-43].iter().flat_map(|f| f.to_le_bytes()).collect();
    let doc = serde_json::json!({
        "asset": {"version": "2.0"},
        "buffers": [{"byteLength": 36, "uri": format!("data:application/octet-stream;base64,{}", base64_encode(&positions))}],
        "bufferViews": [{"buffer": 0, "byteLength": 36}],
        "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0, 0, 0], "max": [0, 1e-43, 1e-43]}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
        "nodes": [{"mesh": 0}]
    });
    let path = scratch_file("denormal.gltf");
    std::fs::write(&path, serde_json::to_vec(&doc).expect("serialise")).expect("write");
    let scene = refllab::load_scene(Some(&path)).expect("loads");
    scene_is_safe(&scene).expect("default probe");
}
