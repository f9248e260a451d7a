//! The glTF-Validator conformance corpus: ~370 broken and valid assets, each
//! with the validator's `*.report.json`. The loader must never panic on any
//! of them, and an asset the validator passes (numErrors == 0) that needs no
//! unsupported extension must load, or be refused only for a reason listed
//! in [`DOCUMENTED_REFUSALS`].
//!
//! Path: `$REFLLAB_GLTF_CORPUS`, else the shared copy; set
//! `REFLLAB_GLTF_CORPUS_VERBOSE=1` (with `--nocapture`) to print every refusal. A missing corpus fails
//! the test: a silent pass would hide that nothing was checked.

use std::path::{Path, PathBuf};

use super::{SUPPORTED_EXTENSIONS, load};

/// The vendored copy (tests/data/gltf-validator, Apache-2.0, see its SOURCES.md).
const DEFAULT_CORPUS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/gltf-validator");

/// Valid assets (per the validator) that the loader refuses on purpose:
/// (path suffix, why). Each refusal must also name the pointer given here.
const DOCUMENTED_REFUSALS: &[(&str, &str, &str)] = &[
    (
        "base/data/asset/min_version_valid.gltf",
        "/asset/minVersion",
        "minVersion 2.1: the asset says it needs a glTF 2.1 reader (glTF 2.0 §3.2); this loader implements 2.0",
    ),
    (
        "base/data/root/named_objects.gltf",
        "/buffers/0",
        "a .gltf whose buffer 0 has no uri: the bytes a drawn mesh needs do not exist (the validator does not check data it cannot load)",
    ),
    (
        "base/data/root/unused_objects.gltf",
        "/buffers/0",
        "a .gltf whose buffer 0 has no uri: the bytes a drawn mesh needs do not exist (the validator does not check data it cannot load)",
    ),
];

fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    let mut entries: Vec<PathBuf> = entries.filter_map(|e| e.ok().map(|e| e.path())).collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            walk(&p, out);
        } else if matches!(p.extension().and_then(|e| e.to_str()), Some("gltf" | "glb")) {
            out.push(p);
        }
    }
}

/// (numErrors, extensionsRequired) from the validator's report and the asset.
fn expectations(asset: &Path) -> (Option<u64>, Vec<String>) {
    let report = PathBuf::from(format!("{}.report.json", asset.display()));
    let errors = std::fs::read(&report)
        .ok()
        .and_then(|b| serde_json::from_slice::<serde_json::Value>(&b).ok())
        .and_then(|v| v["issues"]["numErrors"].as_u64());
    let bytes = std::fs::read(asset).unwrap_or_default();
    let json_bytes: &[u8] = if bytes.starts_with(b"glTF") && bytes.len() >= 20 {
        let len = u32::from_le_bytes([bytes[12], bytes[13], bytes[14], bytes[15]]) as usize;
        bytes.get(20..20 + len).unwrap_or(&[])
    } else {
        &bytes
    };
    let required = serde_json::from_slice::<serde_json::Value>(json_bytes)
        .ok()
        .and_then(|v| v["extensionsRequired"].as_array().cloned())
        .unwrap_or_default()
        .into_iter()
        .filter_map(|e| e.as_str().map(String::from))
        .collect();
    (errors, required)
}

#[test]
fn validator_corpus_never_panics_and_valid_assets_load() {
    let root = std::env::var("REFLLAB_GLTF_CORPUS").unwrap_or_else(|_| DEFAULT_CORPUS.into());
    let root = PathBuf::from(root);
    assert!(root.is_dir(), "glTF-Validator corpus not found at {} (set REFLLAB_GLTF_CORPUS)", root.display());
    let mut assets = Vec::new();
    walk(&root, &mut assets);
    assert!(assets.len() > 100, "only {} assets under {}: wrong directory?", assets.len(), root.display());

    let (mut loaded, mut refused, mut panicked) = (0, 0, Vec::new());
    let (mut valid_refused, mut documented, mut no_report) = (Vec::new(), Vec::new(), Vec::new());
    let verbose = std::env::var_os("REFLLAB_GLTF_CORPUS_VERBOSE").is_some();
    let hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {})); // reported below, per file
    for asset in &assets {
        let rel = asset.strip_prefix(&root).unwrap_or(asset).display().to_string();
        let result = std::panic::catch_unwind(|| load(asset));
        let (errors, required) = expectations(asset);
        if errors.is_none() {
            // Without the report the asset cannot be judged valid or not.
            no_report.push(rel.clone());
        }
        let valid = errors == Some(0) && required.iter().all(|e| SUPPORTED_EXTENSIONS.contains(&e.as_str()));
        match result {
            Err(p) => {
                let msg =
                    p.downcast_ref::<String>().cloned().or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string())).unwrap_or_default();
                panicked.push(format!("{rel}: {msg}"));
            }
            Ok(Ok(_)) => loaded += 1,
            Ok(Err(e)) => {
                refused += 1;
                if verbose {
                    println!("refused {rel} (numErrors {errors:?}): {e}");
                }
                if valid {
                    match DOCUMENTED_REFUSALS.iter().find(|(p, _, _)| rel.ends_with(p)) {
                        Some((_, ptr, why)) if e.pointer() == Some(*ptr) => documented.push(format!("{rel}: {e}  [{why}]")),
                        _ => valid_refused.push(format!("{rel}: {e}")),
                    }
                }
            }
        }
    }
    std::panic::set_hook(hook);
    println!(
        "glTF-Validator corpus {}: {} assets, {loaded} loaded, {refused} refused, {} panicked",
        root.display(),
        assets.len(),
        panicked.len()
    );
    println!("valid assets refused for a documented reason ({}):", documented.len());
    documented.iter().for_each(|d| println!("  {d}"));
    println!("valid assets refused without a documented reason ({}):", valid_refused.len());
    valid_refused.iter().for_each(|d| println!("  {d}"));
    assert!(panicked.is_empty(), "load panicked on:\n  {}", panicked.join("\n  "));
    assert!(no_report.is_empty(), "assets without a readable report.json: {no_report:?}");
    assert!(valid_refused.is_empty(), "valid assets refused:\n  {}", valid_refused.join("\n  "));
}
