//! The Khronos glTF-Validator test corpus through the command line: every
//! asset is rendered with `refllab render ASSET --frames 1 --size 64x64
//! --validate --probe-size 16`, and the exit code is judged against the
//! validator's own report (`ASSET.report.json` beside it):
//!
//! - no asset may panic, die of a signal or hang (killed after
//!   [`TIMEOUT`]);
//! - an asset the validator passes (`numErrors == 0`) renders (exit 0), or is
//!   refused (exit 3) only as [`REFUSED_VALID`] documents;
//! - an asset with errors renders (the error does not matter for rendering)
//!   or is refused (exit 3) with a message naming a JSON pointer;
//! - exit 4 (`--validate` failed: a layer error, a disallowed warning or a
//!   NaN in the frame) and exit 1 (a runtime or Vulkan failure) are renderer
//!   bugs on any asset, unless listed in [`KNOWN_RENDERER_BUGS`].
//!
//! Both tables must stay true: an entry whose asset no longer behaves as the
//! entry says fails the test, so it gets removed.
//!
//! The loader-only pass over the same corpus (no GPU, in-process) is
//! `src/scene/gltf/corpus_tests.rs`; this one proves the whole path, GPU
//! upload and validation included.
//!
//! Environment: `REFLLAB_GLTF_CORPUS` (the corpus folder; default the vendored
//! copy in tests/data/gltf-validator), `REFLLAB_CORPUS_JOBS` (parallel renders,
//! default the core count, 2 to 4), `REFLLAB_CORPUS_FILTER` (only assets whose path contains it),
//! `REFLLAB_CORPUS_VERBOSE=1` (print every asset's outcome; use with
//! `--nocapture`). A missing corpus fails the test: a silent pass would hide
//! that nothing was checked.

use crate::common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{ExitStatus, Stdio};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

const DEFAULT_CORPUS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/gltf-validator");

/// Longest one render may take before it counts as a hang and is killed.
const TIMEOUT: Duration = Duration::from_secs(60);

/// The reflection probe's cube face size. The bake still runs (so every
/// asset's odd bounds reach the default probe and the bake's validation), but
/// at the smallest size: the default 256 costs about 0.8 s per asset on
/// lavapipe, four times the rest of the render, and the corpus is about
/// errors, not reflections (measured: 1.0 s vs 0.26 s per asset).
const PROBE_SIZE: &str = "16";

/// Assets the validator passes (numErrors == 0) that refllab refuses on
/// purpose: (path suffix, reason). The reason must appear word for word in
/// the refusal's message, so the table cannot drift from what the CLI says.
const REFUSED_VALID: &[(&str, &str)] = &[
    // glTF 2.0 §3.2: a minVersion above the reader's version means "do not load".
    ("base/data/asset/min_version_valid.gltf", "requires glTF \"2.1\""),
    // The validator does not check bytes it cannot load; a .gltf buffer
    // without a uri has none, and a drawn mesh reads from it.
    ("base/data/root/named_objects.gltf", "buffer has no uri"),
    ("base/data/root/unused_objects.gltf", "buffer has no uri"),
    // Quantized (integer) positions need KHR_mesh_quantization, which the
    // loader does not implement; the file requires it.
    ("ext/KHR_mesh_quantization/data/primitive/valid.gltf", "unsupported required extension KHR_mesh_quantization"),
];

/// Assets on which the renderer itself fails (exit 1 or 4) and that are not
/// fixed yet: (path suffix, what goes wrong). Keep this empty: a renderer bug
/// belongs fixed, not listed.
const KNOWN_RENDERER_BUGS: &[(&str, &str)] = &[];

#[derive(Debug)]
enum Outcome {
    Exited { status: ExitStatus, stdout: String, stderr: String, wrote_png: bool },
    Hang { stderr: String },
    SpawnFailed(String),
}

struct Asset {
    path: PathBuf,
    rel: String,
    num_errors: Option<u64>,
}

struct Judged {
    rel: String,
    valid: bool,
    /// rendered / refused-valid / refused-invalid / failure
    kind: &'static str,
    /// The refusal's pointer and problem (digits replaced), for the tally.
    reason: Option<String>,
    failure: Option<String>,
    extensions: Vec<String>,
    secs: f64,
}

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

fn num_errors(asset: &Path) -> Option<u64> {
    let report = PathBuf::from(format!("{}.report.json", asset.display()));
    let bytes = std::fs::read(report).ok()?;
    serde_json::from_slice::<serde_json::Value>(&bytes).ok()?["issues"]["numErrors"].as_u64()
}

/// Run one render with output to files (no pipe can fill up), polling for
/// the timeout.
fn render(asset: &Path, out_png: &Path, scratch: &Path) -> Outcome {
    let (out_path, err_path) = (scratch.with_extension("stdout"), scratch.with_extension("stderr"));
    let files = std::fs::File::create(&out_path).and_then(|o| Ok((o, std::fs::File::create(&err_path)?)));
    let (out_file, err_file) = match files {
        Ok(f) => f,
        Err(e) => return Outcome::SpawnFailed(format!("create {}: {e}", out_path.display())),
    };
    let mut cmd = common::refllab();
    cmd.arg("render").arg(asset).args(["--frames", "1", "--size", "64x64", "--validate", "--probe-size", PROBE_SIZE, "--out"]).arg(out_png);
    cmd.stdin(Stdio::null()).stdout(out_file).stderr(err_file);
    let mut child = match cmd.spawn() {
        Ok(c) => c,
        Err(e) => return Outcome::SpawnFailed(e.to_string()),
    };
    let start = Instant::now();
    let status = loop {
        match child.try_wait() {
            Ok(Some(status)) => break Some(status),
            Ok(None) if start.elapsed() > TIMEOUT => {
                let _ = child.kill();
                let _ = child.wait();
                break None;
            }
            Ok(None) => std::thread::sleep(Duration::from_millis(20)),
            Err(e) => return Outcome::SpawnFailed(format!("wait: {e}")),
        }
    };
    let read = |p: &Path| String::from_utf8_lossy(&std::fs::read(p).unwrap_or_default()).into_owned();
    let (stdout, stderr) = (read(&out_path), read(&err_path));
    let wrote_png = std::fs::metadata(out_png).is_ok_and(|m| m.len() > 0);
    let _ = std::fs::remove_file(&out_path);
    let _ = std::fs::remove_file(&err_path);
    let _ = std::fs::remove_file(out_png);
    match status {
        Some(status) => Outcome::Exited { status, stdout, stderr, wrote_png },
        None => Outcome::Hang { stderr },
    }
}

/// The JSON pointer and problem of a scene refusal: the CLI prints
/// `error: FILE: POINTER: PROBLEM`.
fn refusal(stderr: &str, asset: &Path) -> Option<(String, String)> {
    let prefix = format!("error: {}: ", asset.display());
    let line = stderr.lines().find_map(|l| l.strip_prefix(&prefix))?;
    let (pointer, problem) = line.split_once(": ").unwrap_or((line, ""));
    pointer.starts_with('/').then(|| (pointer.to_string(), problem.to_string()))
}

/// A refusal as a tally key: the pointer's shape and the problem, with
/// numbers and the "(used as ...)" context dropped so like refusals group.
fn reason_key(pointer: &str, problem: &str) -> String {
    let digits = |s: &str| {
        let mut out = String::with_capacity(s.len());
        let mut last_digit = false;
        for c in s.chars() {
            if c.is_ascii_digit() {
                if !last_digit {
                    out.push('N');
                }
                last_digit = true;
            } else {
                out.push(c);
                last_digit = false;
            }
        }
        out
    };
    let problem = problem.split(" (used as ").next().unwrap_or(problem);
    let problem = problem.split(" (and ").next().unwrap_or(problem);
    let problem = problem.split(": ").next().unwrap_or(problem);
    format!("{}: {}", digits(pointer), digits(problem))
}

/// Extensions the CLI said it does not support (warned or refused).
fn unsupported_extensions(stderr: &str) -> Vec<String> {
    let mut out = Vec::new();
    for marker in ["extension ", "unsupported required extension "] {
        for (i, _) in stderr.match_indices(marker) {
            let rest = &stderr[i + marker.len()..];
            let name: String = rest.chars().take_while(|c| c.is_ascii_alphanumeric() || *c == '_').collect();
            let tail = &rest[name.len()..];
            let is_unsupported = marker.starts_with("unsupported") || tail.starts_with(" is not supported");
            if is_unsupported && name.contains('_') {
                out.push(name);
            }
        }
    }
    out.sort();
    out.dedup();
    out
}

fn judge(asset: &Asset, outcome: Outcome, secs: f64) -> Judged {
    let valid = asset.num_errors == Some(0);
    let mut j = Judged { rel: asset.rel.clone(), valid, kind: "failure", reason: None, failure: None, extensions: vec![], secs };
    let (status, stdout, stderr, wrote_png) = match outcome {
        Outcome::SpawnFailed(e) => {
            j.failure = Some(format!("could not run refllab: {e}"));
            return j;
        }
        Outcome::Hang { stderr } => {
            j.failure = Some(format!("hang: still running after {} s, killed\nstderr:\n{stderr}", TIMEOUT.as_secs()));
            return j;
        }
        Outcome::Exited { status, stdout, stderr, wrote_png } => (status, stdout, stderr, wrote_png),
    };
    j.extensions = unsupported_extensions(&stderr);
    let show = || format!("exit {:?}\nstdout:\n{stdout}\nstderr:\n{stderr}", status.code());
    if stderr.contains("panicked") {
        j.failure = Some(format!("panic\n{}", show()));
        return j;
    }
    let bug = KNOWN_RENDERER_BUGS.iter().find(|(s, _)| asset.rel.ends_with(s));
    let documented = REFUSED_VALID.iter().find(|(s, _)| asset.rel.ends_with(s));
    match status.code() {
        None => j.failure = Some(format!("killed by a signal ({status})\n{}", show())),
        Some(0) => {
            if let Some((_, why)) = bug {
                j.failure = Some(format!("listed in KNOWN_RENDERER_BUGS ({why}) but rendered cleanly: remove the entry"));
            } else if let Some((_, why)) = documented.filter(|_| valid) {
                j.failure = Some(format!("listed in REFUSED_VALID ({why}) but rendered: remove the entry"));
            } else if !stdout.contains("validation: 0 error(s), 0 disallowed warning(s), 0 non-finite") {
                j.failure = Some(format!("exit 0 without a clean validation summary\n{}", show()));
            } else if !wrote_png {
                j.failure = Some(format!("exit 0 but no PNG was written\n{}", show()));
            } else {
                j.kind = "rendered";
            }
        }
        Some(3) => match refusal(&stderr, &asset.path) {
            None => j.failure = Some(format!("exit 3 without a JSON pointer in the message\n{}", show())),
            Some((pointer, problem)) => {
                j.reason = Some(reason_key(&pointer, &problem));
                if !valid {
                    j.kind = "refused-invalid";
                } else {
                    match documented {
                        Some((_, why)) if stderr.contains(why) => j.kind = "refused-valid",
                        Some((_, why)) => {
                            j.failure = Some(format!("valid asset refused, but not for the documented reason {why:?}\n{}", show()))
                        }
                        None => j.failure = Some(format!("valid asset refused (add it to REFUSED_VALID only if on purpose)\n{}", show())),
                    }
                }
            }
        },
        Some(code @ (1 | 4)) => match bug {
            Some(_) => j.kind = "known-renderer-bug",
            None => {
                let what = if code == 4 { "--validate failed" } else { "runtime or Vulkan failure" };
                j.failure = Some(format!("renderer bug (exit {code}: {what})\n{}", show()));
            }
        },
        Some(code) => j.failure = Some(format!("unexpected exit code {code}\n{}", show())),
    }
    j
}

/// The assets under `root` whose path contains `filter`, each with its
/// validator report read. Refused when nothing would be checked: a filter
/// that matches no asset (a typo would otherwise pass on zero assets), an
/// unfiltered corpus too small to be the real one, or an asset without a
/// readable `report.json` (it could not be judged).
fn select(root: &Path, filter: Option<&str>) -> Result<Vec<Asset>, String> {
    let mut paths = Vec::new();
    walk(root, &mut paths);
    if filter.is_none() && paths.len() <= 300 {
        return Err(format!("only {} assets under {}: wrong directory?", paths.len(), root.display()));
    }
    let assets: Vec<Asset> = paths
        .into_iter()
        .map(|path| {
            let rel = path.strip_prefix(root).unwrap_or(&path).display().to_string();
            Asset { num_errors: num_errors(&path), path, rel }
        })
        .filter(|a| filter.is_none_or(|f| a.rel.contains(f)))
        .collect();
    if assets.is_empty() {
        return Err(format!("REFLLAB_CORPUS_FILTER {filter:?} matches no asset under {}", root.display()));
    }
    let missing_reports: Vec<&str> = assets.iter().filter(|a| a.num_errors.is_none()).map(|a| a.rel.as_str()).collect();
    if !missing_reports.is_empty() {
        return Err(format!("assets without a readable report.json: {missing_reports:?}"));
    }
    Ok(assets)
}

/// The controls of [`select`]: a filter that matches nothing, and an asset
/// whose report is missing, are errors, while a filter that matches is not.
#[test]
fn a_filter_matching_nothing_or_a_missing_report_is_an_error() {
    let root = Path::new(DEFAULT_CORPUS);
    let err = select(root, Some("no/such/asset")).err().expect("a filter matching nothing must fail");
    assert!(err.contains("matches no asset"), "{err}");
    let some = select(root, Some("min_version_valid")).expect("this filter matches");
    assert_eq!(some.len(), 1);
    let dir = std::env::temp_dir().join(format!("refllab-corpus-select-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    std::fs::write(dir.join("lonely.gltf"), r#"{"asset":{"version":"2.0"}}"#).expect("write");
    let err = select(&dir, Some("lonely")).err().expect("an asset without a report must fail");
    assert!(err.contains("without a readable report.json") && err.contains("lonely.gltf"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn every_validator_corpus_asset_renders_or_is_refused_with_a_pointer() {
    let root = PathBuf::from(std::env::var("REFLLAB_GLTF_CORPUS").unwrap_or_else(|_| DEFAULT_CORPUS.into()));
    assert!(root.is_dir(), "glTF-Validator corpus not found at {} (set REFLLAB_GLTF_CORPUS)", root.display());
    let filter = std::env::var("REFLLAB_CORPUS_FILTER").ok();
    let verbose = std::env::var_os("REFLLAB_CORPUS_VERBOSE").is_some();
    let cores = std::thread::available_parallelism().map_or(2, |n| n.get()).clamp(2, 4);
    let jobs: usize = std::env::var("REFLLAB_CORPUS_JOBS").ok().and_then(|j| j.parse().ok()).unwrap_or(cores).clamp(1, 16);
    let assets = select(&root, filter.as_deref()).unwrap_or_else(|e| panic!("{e}"));

    let scratch = std::env::temp_dir().join(format!("refllab-corpus-{}", std::process::id()));
    std::fs::create_dir_all(&scratch).expect("scratch dir");
    let next = AtomicUsize::new(0);
    let results: Mutex<Vec<Judged>> = Mutex::new(Vec::with_capacity(assets.len()));
    let start = Instant::now();
    std::thread::scope(|s| {
        for _ in 0..jobs {
            s.spawn(|| {
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    let Some(asset) = assets.get(i) else { break };
                    let t = Instant::now();
                    let outcome = render(&asset.path, &scratch.join(format!("{i}.png")), &scratch.join(format!("{i}")));
                    let j = judge(asset, outcome, t.elapsed().as_secs_f64());
                    if verbose {
                        println!(
                            "{:>6.2} s {:<16} {}{}",
                            j.secs,
                            j.kind,
                            j.rel,
                            j.reason.as_ref().map(|r| format!("  [{r}]")).unwrap_or_default()
                        );
                    }
                    results.lock().unwrap_or_else(|e| e.into_inner()).push(j);
                }
            });
        }
    });
    let elapsed = start.elapsed();
    let _ = std::fs::remove_dir_all(&scratch);
    let mut results = results.into_inner().unwrap_or_else(|e| e.into_inner());
    results.sort_by(|a, b| a.rel.cmp(&b.rel));

    // Table entries that matched no asset are stale too.
    let mut failures: Vec<String> = Vec::new();
    if filter.is_none() {
        for (suffix, _) in REFUSED_VALID.iter().chain(KNOWN_RENDERER_BUGS) {
            if !assets.iter().any(|a| a.rel.ends_with(suffix)) {
                failures.push(format!("{suffix}: table entry matches no asset in the corpus"));
            }
        }
    }
    failures.extend(results.iter().filter_map(|j| j.failure.as_ref().map(|f| format!("{}: {f}", j.rel))));

    let count = |k: &str| results.iter().filter(|j| j.kind == k).count();
    let valid = results.iter().filter(|j| j.valid).count();
    let rendered_valid = results.iter().filter(|j| j.valid && j.kind == "rendered").count();
    println!(
        "\nglTF-Validator corpus: {} assets ({valid} valid, {} with errors) in {:.1} s with {jobs} jobs",
        results.len(),
        results.len() - valid,
        elapsed.as_secs_f64()
    );
    println!("| outcome | assets |\n|---|---|");
    println!("| rendered | {} ({rendered_valid} valid, {} with errors) |", count("rendered"), count("rendered") - rendered_valid);
    println!("| refused, valid (documented) | {} |", count("refused-valid"));
    println!("| refused, with errors (exit 3, pointer named) | {} |", count("refused-invalid"));
    println!("| known renderer bugs | {} |", count("known-renderer-bug"));
    println!("| failures | {} |", failures.len());

    let mut reasons: BTreeMap<&str, usize> = BTreeMap::new();
    for r in results.iter().filter_map(|j| j.reason.as_deref()) {
        *reasons.entry(r).or_default() += 1;
    }
    let mut reasons: Vec<(&str, usize)> = reasons.into_iter().collect();
    reasons.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(b.0)));
    println!("\nrefusals by reason ({} distinct):", reasons.len());
    for (r, n) in &reasons {
        println!("  {n:>4}  {r}");
    }
    let mut exts: BTreeMap<&str, usize> = BTreeMap::new();
    for e in results.iter().flat_map(|j| &j.extensions) {
        *exts.entry(e).or_default() += 1;
    }
    println!("\nunsupported extensions seen (assets): {}", exts.iter().map(|(e, n)| format!("{e} ({n})")).collect::<Vec<_>>().join(", "));
    let mut slow: Vec<&Judged> = results.iter().collect();
    slow.sort_by(|a, b| b.secs.total_cmp(&a.secs));
    println!("slowest: {}", slow.iter().take(5).map(|j| format!("{} {:.1} s", j.rel, j.secs)).collect::<Vec<_>>().join(", "));

    assert!(failures.is_empty(), "{} failure(s):\n\n{}", failures.len(), failures.join("\n\n"));
}
