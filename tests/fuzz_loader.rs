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

mod common;

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Mutex, OnceLock};
use std::time::{Duration, Instant};

use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed, TestCaseError, TestError, TestRunner};
use serde_json::Value;

/// Longest one load may take before the run is stopped as a hang.
const CASE_LIMIT: Duration = Duration::from_secs(30);

// ---------------------------------------------------------------- seeds

/// The .gltf files of tests/data (all embed their buffers as data URIs).
fn seed_models() -> &'static [(String, Value)] {
    static SEEDS: OnceLock<Vec<(String, Value)>> = OnceLock::new();
    SEEDS.get_or_init(|| {
        let mut files: Vec<PathBuf> = ["tests/data/khronos", "tests/data"]
            .iter()
            .flat_map(|d| std::fs::read_dir(common::repo().join(d)).into_iter().flatten().flatten().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|e| e == "gltf"))
            .collect();
        files.sort();
        let seeds: Vec<(String, Value)> = files
            .iter()
            .map(|p| {
                let v = serde_json::from_slice(&std::fs::read(p).expect("read seed")).expect("seed is JSON");
                (p.file_name().unwrap_or_default().to_string_lossy().into_owned(), v)
            })
            .collect();
        assert!(seeds.len() >= 5, "too few seed models in tests/data");
        seeds
    })
}

/// GLB containers: each seed model rebuilt as a GLB (buffer 0 and every
/// data-URI image moved into the BIN chunk), and the corpus's .glb files.
fn seed_glbs() -> &'static [(String, Vec<u8>)] {
    static GLBS: OnceLock<Vec<(String, Vec<u8>)>> = OnceLock::new();
    GLBS.get_or_init(|| {
        let mut out: Vec<(String, Vec<u8>)> = seed_models().iter().map(|(n, v)| (format!("{n} as GLB"), to_glb(v))).collect();
        let corpus =
            std::env::var("REFLLAB_GLTF_CORPUS").map(PathBuf::from).unwrap_or_else(|_| common::repo().join("tests/data/gltf-validator"));
        let mut glbs = Vec::new();
        find_glbs(&corpus, &mut glbs);
        glbs.sort();
        for p in glbs {
            if let Ok(b) = std::fs::read(&p) {
                out.push((p.strip_prefix(&corpus).unwrap_or(&p).display().to_string(), b));
            }
        }
        out
    })
}

fn find_glbs(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).into_iter().flatten().flatten() {
        let p = e.path();
        if p.is_dir() {
            find_glbs(&p, out);
        } else if p.extension().is_some_and(|e| e == "glb") {
            out.push(p);
        }
    }
}

fn base64_decode(s: &str) -> Vec<u8> {
    let mut out = Vec::new();
    let (mut acc, mut bits) = (0u32, 0);
    for c in s.bytes() {
        let v = match c {
            b'A'..=b'Z' => c - b'A',
            b'a'..=b'z' => c - b'a' + 26,
            b'0'..=b'9' => c - b'0' + 52,
            b'+' => 62,
            b'/' => 63,
            _ => continue,
        };
        acc = (acc << 6) | u32::from(v);
        bits += 6;
        if bits >= 8 {
            bits -= 8;
            out.push((acc >> bits) as u8);
            acc &= (1 << bits) - 1;
        }
    }
    out
}

fn data_uri(v: &Value) -> Option<Vec<u8>> {
    let uri = v.get("uri")?.as_str()?;
    let (_, data) = uri.strip_prefix("data:")?.split_once(";base64,")?;
    Some(base64_decode(data))
}

/// A GLB (glTF §4.4) of `doc`: buffer 0's bytes, then each data-URI image,
/// in the BIN chunk, 4-byte aligned.
fn to_glb(doc: &Value) -> Vec<u8> {
    let mut doc = doc.clone();
    let mut bin = doc["buffers"].get(0).and_then(data_uri).unwrap_or_default();
    if let Some(b) = doc["buffers"].get_mut(0).and_then(Value::as_object_mut) {
        b.remove("uri");
    }
    let images = doc.get("images").and_then(Value::as_array).cloned().unwrap_or_default();
    for (i, img) in images.iter().enumerate() {
        let Some(bytes) = data_uri(img) else { continue };
        bin.resize(bin.len().next_multiple_of(4), 0);
        let view = serde_json::json!({"buffer": 0, "byteOffset": bin.len(), "byteLength": bytes.len()});
        bin.extend_from_slice(&bytes);
        let views = doc["bufferViews"].as_array_mut().expect("bufferViews");
        views.push(view);
        let index = views.len() - 1;
        let mime = if bytes.starts_with(b"\x89PNG") { "image/png" } else { "image/jpeg" };
        doc["images"][i] = serde_json::json!({"bufferView": index, "mimeType": mime});
    }
    bin.resize(bin.len().next_multiple_of(4), 0);
    if let Some(b) = doc["buffers"].get_mut(0) {
        b["byteLength"] = bin.len().into();
    }
    let mut json = serde_json::to_vec(&doc).expect("serialise");
    json.resize(json.len().next_multiple_of(4), b' ');
    let total = 12 + 8 + json.len() + if bin.is_empty() { 0 } else { 8 + bin.len() };
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(json.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&json);
    if !bin.is_empty() {
        out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
        out.extend_from_slice(b"BIN\0");
        out.extend_from_slice(&bin);
    }
    out
}

// ------------------------------------------------------------ mutations

/// Numbers that break things: overflow of u32/usize/f32, negatives,
/// fractions where integers belong, denormals.
const NASTY_NUMBERS: &[f64] = &[
    0.0,
    -0.0,
    -1.0,
    1.0,
    2.0,
    3.0,
    0.5,
    -0.5,
    255.0,
    65535.0,
    65536.0,
    2147483647.0,
    2147483648.0,
    4294967295.0,
    4294967296.0,
    9007199254740993.0,
    1.8446744073709552e19,
    -9.2e18,
    1e39,
    -1e39,
    1e308,
    -1e308,
    1e-45,
    1e-310,
    3.4028235e38,
    5126.0,
    5123.0,
    5121.0,
    5125.0,
    5120.0,
    5122.0,
];

/// Keys worth adding where they do not belong.
const KEYS: &[&str] = &[
    "bufferView",
    "byteOffset",
    "byteStride",
    "byteLength",
    "count",
    "indices",
    "sparse",
    "mode",
    "material",
    "mesh",
    "children",
    "camera",
    "matrix",
    "rotation",
    "scale",
    "translation",
    "source",
    "sampler",
    "index",
    "texCoord",
    "uri",
    "extensionsRequired",
    "extensions",
    "minVersion",
    "normalized",
    "min",
    "max",
    "skin",
    "weights",
    "extras",
];

#[derive(Clone, Debug)]
enum Op {
    /// Replace a number with a nasty one.
    Number(usize, usize),
    /// Replace an integer with a small integer (a plausible but wrong index).
    SmallInt(usize, u8),
    /// Remove one key of an object.
    DeleteKey(usize, usize),
    /// Replace a value with one of another JSON type.
    ChangeType(usize, u8),
    /// Duplicate one element of an array.
    Duplicate(usize, usize),
    /// Rotate or reverse an array.
    Shuffle(usize, usize, bool),
    /// Cut an array to its first n elements.
    TruncateArray(usize, usize),
    /// Cut a string to its first n bytes (data URIs, versions, names).
    TruncateString(usize, usize),
    /// Add a key from [`KEYS`] to an object, with a nasty value.
    AddKey(usize, usize, usize),
    /// Copy one node's value over another's (wrong shapes in right places).
    Transplant(usize, usize),
}

fn op() -> impl Strategy<Value = Op> {
    let n = 0usize..100_000;
    prop_oneof![
        3 => (n.clone(), 0..NASTY_NUMBERS.len()).prop_map(|(a, b)| Op::Number(a, b)),
        3 => (n.clone(), 0u8..8).prop_map(|(a, b)| Op::SmallInt(a, b)),
        2 => (n.clone(), 0usize..32).prop_map(|(a, b)| Op::DeleteKey(a, b)),
        2 => (n.clone(), 0u8..6).prop_map(|(a, b)| Op::ChangeType(a, b)),
        1 => (n.clone(), 0usize..64).prop_map(|(a, b)| Op::Duplicate(a, b)),
        1 => (n.clone(), 0usize..64, any::<bool>()).prop_map(|(a, b, c)| Op::Shuffle(a, b, c)),
        1 => (n.clone(), 0usize..4).prop_map(|(a, b)| Op::TruncateArray(a, b)),
        1 => (n.clone(), 0usize..4096).prop_map(|(a, b)| Op::TruncateString(a, b)),
        2 => (n.clone(), 0..KEYS.len(), 0..NASTY_NUMBERS.len()).prop_map(|(a, b, c)| Op::AddKey(a, b, c)),
        1 => (n.clone(), n).prop_map(|(a, b)| Op::Transplant(a, b)),
    ]
}

/// JSON pointers of every value in `v`, depth first. Long numeric arrays
/// (matrices, min/max, data) contribute their first few elements only, so
/// mutations spread over the structure rather than over one big array.
fn pointers(v: &Value, at: String, out: &mut Vec<String>) {
    match v {
        Value::Array(a) => {
            for (i, x) in a.iter().enumerate().take(if a.iter().all(Value::is_number) { 4 } else { 64 }) {
                pointers(x, format!("{at}/{i}"), out);
            }
        }
        Value::Object(o) => {
            for (k, x) in o {
                pointers(x, format!("{at}/{}", k.replace('~', "~0").replace('/', "~1")), out);
            }
        }
        _ => {}
    }
    out.push(at);
}

fn number(x: f64) -> Value {
    if x.fract() == 0.0 && x.abs() < 9.0e15 {
        if x < 0.0 { Value::from(x as i64) } else { Value::from(x as u64) }
    } else if x >= 1.8e19 {
        Value::from(u64::MAX)
    } else {
        serde_json::Number::from_f64(x).map_or(Value::Null, Value::Number)
    }
}

/// The `i`-th (modulo) pointer whose value satisfies `keep`.
fn select(doc: &Value, ptrs: &[String], i: usize, keep: impl Fn(&Value) -> bool) -> Option<String> {
    let matching: Vec<&String> = ptrs.iter().filter(|p| doc.pointer(p).is_some_and(&keep)).collect();
    if matching.is_empty() { None } else { Some(matching[i % matching.len()].clone()) }
}

fn apply(doc: &mut Value, op: &Op) {
    let mut ptrs = Vec::new();
    pointers(doc, String::new(), &mut ptrs);
    let any = |_: &Value| true;
    let (sel, keep): (usize, &dyn Fn(&Value) -> bool) = match *op {
        Op::Number(i, _) => (i, &Value::is_number),
        Op::ChangeType(i, _) | Op::Transplant(_, i) => (i, &any),
        Op::SmallInt(i, _) => (i, &Value::is_u64),
        Op::DeleteKey(i, _) | Op::AddKey(i, _, _) => (i, &Value::is_object),
        Op::Duplicate(i, _) | Op::Shuffle(i, _, _) | Op::TruncateArray(i, _) => {
            (i, &|v: &Value| v.as_array().is_some_and(|a| !a.is_empty()))
        }
        Op::TruncateString(i, _) => (i, &Value::is_string),
    };
    let Some(ptr) = select(doc, &ptrs, sel, keep) else { return };
    let from = match *op {
        Op::Transplant(a, _) => doc.pointer(&ptrs[a % ptrs.len()]).cloned(),
        _ => None,
    };
    let Some(v) = doc.pointer_mut(&ptr) else { return };
    match (op, v) {
        (&Op::Number(_, k), v) => *v = number(NASTY_NUMBERS[k]),
        (&Op::SmallInt(_, k), v) => *v = Value::from(k),
        (&Op::DeleteKey(_, k), Value::Object(o)) => {
            if let Some(key) = o.keys().nth(k % o.len().max(1)).cloned() {
                o.remove(&key);
            }
        }
        (&Op::ChangeType(_, t), v) => {
            *v = match t {
                0 => Value::Null,
                1 => Value::Bool(true),
                2 => Value::String("x".into()),
                3 => Value::Array(vec![]),
                4 => Value::Object(Default::default()),
                _ => Value::Array(vec![v.clone(), v.clone()]),
            }
        }
        (&Op::Duplicate(_, k), Value::Array(a)) => {
            let x = a[k % a.len()].clone();
            a.insert(k % (a.len() + 1), x);
        }
        (&Op::Shuffle(_, _, true), Value::Array(a)) => a.reverse(),
        (&Op::Shuffle(_, k, false), Value::Array(a)) => {
            let n = a.len();
            a.rotate_left(k % n);
        }
        (&Op::TruncateArray(_, k), Value::Array(a)) => a.truncate(k),
        (&Op::TruncateString(_, n), Value::String(s)) => {
            // Data URIs are long: cut them near the end too, where a short
            // buffer or a broken PNG results rather than an empty string.
            let mut keep = if s.len() > 64 && n % 2 == 0 { s.len().saturating_sub(n) } else { n.min(s.len()) };
            while !s.is_char_boundary(keep) {
                keep -= 1;
            }
            s.truncate(keep);
        }
        (&Op::AddKey(_, k, x), Value::Object(o)) => {
            let value = match KEYS[k] {
                "extensionsRequired" => serde_json::json!(["KHR_materials_emissive_strength"]),
                "children" | "min" | "max" => serde_json::json!([number(NASTY_NUMBERS[x])]),
                "sparse" => serde_json::json!({"count": number(NASTY_NUMBERS[x]),
                    "indices": {"bufferView": 0, "componentType": 5123},
                    "values": {"bufferView": 0}}),
                "uri" => Value::String(["data:,", "data:application/octet-stream;base64,AAAA", ".", "%zz", "/dev/null"][x % 5].into()),
                // A reflection probe (node extras), with one nasty corner.
                "extras" => serde_json::json!({"refllab": {"probe": {
                    "box_min": [-1.0, number(NASTY_NUMBERS[x]), -1.0],
                    "box_max": [1.0, 1.0, number(NASTY_NUMBERS[(x * 7) % NASTY_NUMBERS.len()])],
                    "size": number(NASTY_NUMBERS[(x * 3) % NASTY_NUMBERS.len()])}}}),
                _ => number(NASTY_NUMBERS[x]),
            };
            o.insert(KEYS[k].into(), value);
        }
        (Op::Transplant(..), v) => {
            if let Some(from) = from {
                *v = from;
            }
        }
        _ => {}
    }
}

#[derive(Clone, Debug)]
enum ByteOp {
    /// Cut the file at this many bytes (modulo its length + 1).
    Truncate(usize),
    /// Flip bit `b` of byte `at`.
    Flip(usize, u8),
    /// Overwrite the aligned u32 at `at` (header and chunk lengths live on
    /// 4-byte boundaries) with a nasty value.
    Word(usize, u32),
    /// Remove `n` bytes at `at`.
    Delete(usize, usize),
    /// Insert `n` zero bytes at `at`.
    Insert(usize, usize),
}

fn byte_op() -> impl Strategy<Value = ByteOp> {
    let at = any::<usize>();
    let word =
        prop_oneof![Just(0u32), Just(1), Just(7), Just(12), Just(20), Just(0x7fff_ffff), Just(u32::MAX), Just(0x4E4F_534A), any::<u32>()];
    prop_oneof![
        1 => at.prop_map(ByteOp::Truncate),
        5 => (at, 0u8..8).prop_map(|(a, b)| ByteOp::Flip(a, b)),
        3 => (at, word).prop_map(|(a, w)| ByteOp::Word(a, w)),
        1 => (at, 1usize..64).prop_map(|(a, n)| ByteOp::Delete(a, n)),
        1 => (at, 1usize..64).prop_map(|(a, n)| ByteOp::Insert(a, n)),
    ]
}

/// Apply a byte op. A quarter of the positions land in the first 64 bytes
/// (header, chunk headers, start of the JSON), where a flip matters most.
fn apply_bytes(b: &mut Vec<u8>, op: &ByteOp) {
    let pos = |at: usize, len: usize| {
        if len == 0 {
            0
        } else if at % 4 == 0 {
            (at / 4) % len.min(64)
        } else {
            (at / 4) % len
        }
    };
    match *op {
        ByteOp::Truncate(at) => {
            let n = at % (b.len() + 1);
            b.truncate(n);
        }
        ByteOp::Flip(at, bit) => {
            if !b.is_empty() {
                let p = pos(at, b.len());
                b[p] ^= 1 << bit;
            }
        }
        ByteOp::Word(at, w) => {
            if b.len() >= 4 {
                let p = pos(at, b.len() - 3) & !3;
                b[p..p + 4].copy_from_slice(&w.to_le_bytes());
            }
        }
        ByteOp::Delete(at, n) => {
            if !b.is_empty() {
                let p = pos(at, b.len());
                let end = (p + n).min(b.len());
                b.drain(p..end);
            }
        }
        ByteOp::Insert(at, n) => {
            let p = pos(at, b.len() + 1);
            b.splice(p..p, std::iter::repeat_n(0u8, n));
        }
    }
}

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
