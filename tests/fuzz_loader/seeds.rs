//! The fuzzer's seeds: the sample models of tests/data as JSON, the same
//! models packed as GLB containers, and the corpus's own .glb files.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use serde_json::Value;

use crate::common;

/// The .gltf files of tests/data (all embed their buffers as data URIs).
pub(crate) fn seed_models() -> &'static [(String, Value)] {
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
pub(crate) fn seed_glbs() -> &'static [(String, Vec<u8>)] {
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

pub(crate) fn find_glbs(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).into_iter().flatten().flatten() {
        let p = e.path();
        if p.is_dir() {
            find_glbs(&p, out);
        } else if p.extension().is_some_and(|e| e == "glb") {
            out.push(p);
        }
    }
}

pub(crate) fn base64_decode(s: &str) -> Vec<u8> {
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

pub(crate) fn data_uri(v: &Value) -> Option<Vec<u8>> {
    let uri = v.get("uri")?.as_str()?;
    let (_, data) = uri.strip_prefix("data:")?.split_once(";base64,")?;
    Some(base64_decode(data))
}

/// A GLB (glTF §4.4) of `doc`: buffer 0's bytes, then each data-URI image,
/// in the BIN chunk, 4-byte aligned.
pub(crate) fn to_glb(doc: &Value) -> Vec<u8> {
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
