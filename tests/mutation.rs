//! The mutation check: does the suite fail when a feature breaks? Each
//! mutation below is one deliberate breakage, applied alone to a copy of the
//! repository; the tests that should catch it run on the copy, and the table
//! printed at the end says which failed. Ignored (it rebuilds the crate once
//! per mutation, about 2 to 3 minutes each on lavapipe); run it with
//!
//! ```text
//! cargo test --test mutation -- --ignored --nocapture
//! ```
//!
//! (`--release` works too; the copies are built with the dev profile, whose
//! dependencies `cargo build` has already compiled). The copy lives in
//! `target/mutation-src` and builds into `target/mutation`, so rebuilds are
//! incremental and a second run only recompiles the crate. A baseline (no
//! mutation) runs first: a test failing there would make the table say
//! nothing.
//!
//! Each breakage is a plain text replacement that must match exactly once:
//! when the code moves, the harness fails loudly here instead of silently
//! testing unbroken code. The test fails if any breakage goes uncaught.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

/// One breakage: a name, (file, pattern, replacement) edits, and the
/// modules of the integration binary (`tests/integration/NAME.rs`) whose
/// tests should catch it.
struct Mutation {
    name: &'static str,
    edits: &'static [(&'static str, &'static str, &'static str)],
    tests: &'static [&'static str],
}

const MUTATIONS: &[Mutation] = &[
    Mutation {
        name: "box projection replaced by the plain reflected ray",
        edits: &[
            ("shaders/common/box_projection.wgsl", "    return select(h, g, outside || at_capture);", "    return g;"),
            ("shaders/common/box_projection.wgsl", "    return (p - capture) + r * t;", "    return r;"),
        ],
        tests: &["probe", "golden", "reflection_truth"],
    },
    Mutation {
        name: "second probe's weight set to 0 (PROBES == 2 blend)",
        edits: &[("shaders/mesh.wgsl", "w.x * radiance + w.y * env_b + w.z", "w.x * radiance + 0.0 * env_b + w.z")],
        tests: &["probe_blend", "two_probes"],
    },
    Mutation {
        name: "animation time frozen",
        edits: &[("src/vk/forward/frames.rs", "let t = scene.clock.at_frame(f);", "let t = 0.0 * scene.clock.at_frame(f);")],
        tests: &["golden", "probe", "animation"],
    },
    Mutation {
        name: "HDR stored but never tone-mapped",
        edits: &[(
            "shaders/tonemap.wgsl",
            "return vec4<f32>(tone_map(hdr * pc.exposure), 1.0);",
            "return vec4<f32>(clamp(hdr, vec3<f32>(0.0), vec3<f32>(1.0)), 1.0);",
        )],
        tests: &["gpu", "golden"],
    },
    Mutation {
        name: "probe influence fade removed (1 everywhere)",
        edits: &[("shaders/common/box_projection.wgsl", "    return clamp(1.0 - out_dist / blend, 0.0, 1.0);", "    return 1.0;")],
        tests: &["probe_blend"],
    },
    Mutation {
        name: "prefilter's roughness-to-LOD ignored (always mip 0)",
        edits: &[(
            "shaders/common/box_projection.wgsl",
            "    return clamp(roughness, 0.0, 1.0) * f32(max(mip_count, 1u) - 1u);",
            "    return 0.0;",
        )],
        // The room's draws push their probe LODs from the schedule, and its
        // polished floor reads level 0 of the planar image whatever the
        // mapping says: the rough floors of the dynamic blur test catch it.
        tests: &["golden", "ibl_sampler", "dynamic"],
    },
    Mutation {
        name: "mirrored draws keep counter-clockwise front faces",
        edits: &[(
            "src/vk/pipeline.rs",
            "if k.mirrored { vk::FrontFace::CLOCKWISE }",
            "if k.mirrored && false { vk::FrontFace::CLOCKWISE }",
        )],
        tests: &["golden"],
    },
    Mutation {
        name: "planar reach without its read margin",
        edits: &[("src/reflect/planar_reach.rs", "    (2u32 << made.clamp(1, 24)) + 2", "    made * 0")],
        tests: &["planar_reach"],
    },
    Mutation {
        name: "the shader's UNORM output left unencoded",
        edits: &[("shaders/mesh.wgsl", "    return srgb_encode_fast(c);", "    return c;")],
        tests: &["srgb_paths", "golden"],
    },
    Mutation {
        name: "linear 10-bit albedo left sRGB-encoded",
        edits: &[("src/srgb.rs", "(srgb8_to_linear(c) * 1023.0).round()", "(f32::from(c) / 255.0 * 1023.0).round()")],
        tests: &["srgb_paths"],
    },
    Mutation {
        name: "URIs no longer confined to the scene's folder",
        edits: &[("src/scene/gltf/uri.rs", "    if !allow_outside {", "    if !allow_outside && false {")],
        tests: &["uris"],
    },
];

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Copy `from` to `to`, leaving out the top level's `target` and `.git`.
/// Only files whose bytes differ are written, so unchanged sources keep
/// their modification times and the copy's rebuilds stay incremental.
fn copy_tree(from: &Path, to: &Path, top: bool) {
    std::fs::create_dir_all(to).expect("create the copy's folder");
    for entry in std::fs::read_dir(from).expect("read the repository") {
        let entry = entry.expect("dir entry");
        let name = entry.file_name();
        if top && (name == "target" || name == ".git") {
            continue;
        }
        let (src, dst) = (entry.path(), to.join(&name));
        let kind = entry.file_type().expect("file type");
        if kind.is_dir() {
            copy_tree(&src, &dst, false);
        } else if kind.is_file() {
            restore(&src, &dst);
        }
    }
}

/// Make `dst` hold the bytes of `src`, writing only if they differ.
fn restore(src: &Path, dst: &Path) {
    let bytes = std::fs::read(src).unwrap_or_else(|e| panic!("read {}: {e}", src.display()));
    if std::fs::read(dst).ok().as_deref() != Some(&bytes[..]) {
        std::fs::write(dst, &bytes).unwrap_or_else(|e| panic!("write {}: {e}", dst.display()));
    }
}

/// Apply one edit to the copy: the pattern must occur exactly once.
fn apply(copy: &Path, mutation: &str, (file, pattern, replacement): (&str, &str, &str)) {
    let path = copy.join(file);
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{mutation}: read {}: {e}", path.display()));
    let n = text.matches(pattern).count();
    assert_eq!(n, 1, "{mutation}: {pattern:?} occurs {n} times in {file}, not once: the code moved, update tests/mutation.rs");
    std::fs::write(&path, text.replacen(pattern, replacement, 1)).expect("write the mutated file");
}

/// What a run of some modules' tests on the copy gave.
struct Outcome {
    built: bool,
    /// `module::test` for every failed test.
    failed: Vec<String>,
    passed: usize,
    secs: f64,
}

/// `cargo test --no-fail-fast --test integration -- M::...` on the copy (the
/// filters select those modules' tests), its output parsed.
fn run_tests(copy: &Path, target_dir: &Path, tests: &[&str], log: &Path) -> Outcome {
    let start = Instant::now();
    let file = std::fs::File::create(log).expect("create the log");
    let mut cmd = Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()));
    cmd.current_dir(copy).args(["test", "--no-fail-fast", "--test", "integration", "--"]);
    for t in tests {
        cmd.arg(format!("{t}::"));
    }
    let status = cmd
        .env("CARGO_TARGET_DIR", target_dir)
        .env_remove("REFLLAB_BLESS")
        // A breakage is deliberately bad code (`&& false`): under CI's
        // clippy wrapper (.ci/run) its lints would fail the build, and the
        // breakage would go untested.
        .env_remove("RUSTC_WORKSPACE_WRAPPER")
        .env_remove("CLIPPY_ARGS")
        .stdout(file.try_clone().expect("log handle"))
        .stderr(file)
        .status()
        .expect("run cargo");
    let text = std::fs::read_to_string(log).unwrap_or_default();
    let (mut failed, mut passed) = (Vec::new(), 0);
    for line in text.lines() {
        if let Some(rest) = line.trim().strip_prefix("test ") {
            match rest.rsplit_once(" ... ") {
                Some((name, "FAILED")) => failed.push(name.to_string()),
                Some((_, "ok")) => passed += 1,
                _ => {}
            }
        }
    }
    // A compile error (not a test failure) means the mutation was not tested.
    let built = status.success() || passed + failed.len() > 0;
    Outcome { built, failed, passed, secs: start.elapsed().as_secs_f64() }
}

#[test]
#[ignore = "rebuilds the crate once per mutation (about 20 minutes); run with --ignored"]
fn every_breakage_fails_some_test() {
    let repo = repo();
    let copy = repo.join("target/mutation-src");
    let target_dir = repo.join("target/mutation");
    let logs = repo.join("target/mutation-logs");
    std::fs::create_dir_all(&logs).expect("logs folder");
    copy_tree(&repo, &copy, true);
    // The first run starts from the dependencies `cargo build` compiled
    // (hard links: nothing is copied, and cargo replaces files rather than
    // writing into them).
    let debug = repo.join("target/debug");
    if !target_dir.exists() && debug.is_dir() {
        std::fs::create_dir_all(&target_dir).expect("target folder");
        let ok = Command::new("cp").arg("-al").arg(&debug).arg(target_dir.join("debug")).status().is_ok_and(|s| s.success());
        println!("seeded {} from {}: {ok}", target_dir.display(), debug.display());
    }
    let mut all: Vec<&str> = MUTATIONS.iter().flat_map(|m| m.tests.iter().copied()).collect();
    all.sort();
    all.dedup();
    let base = run_tests(&copy, &target_dir, &all, &logs.join("baseline.log"));
    println!("baseline ({}): {} passed, {} failed in {:.0} s", all.join(", "), base.passed, base.failed.len(), base.secs);
    assert!(base.built && base.failed.is_empty(), "the unmutated copy fails {:?}: see {}", base.failed, logs.display());

    let mut rows = Vec::new();
    for (i, m) in MUTATIONS.iter().enumerate() {
        for (file, _, _) in m.edits {
            restore(&repo.join(file), &copy.join(file));
        }
        for &e in m.edits {
            apply(&copy, m.name, e);
        }
        let log = logs.join(format!("mutation-{i}.log"));
        let o = run_tests(&copy, &target_dir, m.tests, &log);
        println!("{}: {} failed, {} passed in {:.0} s ({})", m.name, o.failed.len(), o.passed, o.secs, log.display());
        for (file, _, _) in m.edits {
            restore(&repo.join(file), &copy.join(file));
        }
        rows.push((m, o));
    }
    println!("\n| breakage | tests run | tests that failed |\n|---|---|---|");
    for (m, o) in &rows {
        let failed = if !o.built {
            "BUILD FAILED (not tested)".to_string()
        } else if o.failed.is_empty() {
            "NONE: not caught".to_string()
        } else {
            o.failed.join(", ")
        };
        println!("| {} | {} | {} |", m.name, m.tests.join(", "), failed);
    }
    let uncaught: Vec<&str> = rows.iter().filter(|(_, o)| !o.built || o.failed.is_empty()).map(|(m, _)| m.name).collect();
    assert!(uncaught.is_empty(), "breakages no test caught (or that did not build): {uncaught:?}");
}
