//! The on-disk pipeline cache across runs of the CLI: the first run writes
//! it, the second starts from it, and a corrupt file is ignored with a
//! warning while the render still succeeds.

use crate::common;

use common::{refllab, run, text};

fn render(cache: &std::path::Path, out: &std::path::Path) -> (bool, String) {
    let o = run(refllab()
        .env("XDG_CACHE_HOME", cache)
        .env("RUST_LOG", "info")
        .args(["render", "--size", "32x32", "--reflections", "off", "--out"])
        .arg(out));
    (o.status.success(), text(&o))
}

#[test]
fn a_second_run_starts_from_the_first_runs_cache_and_a_corrupt_file_is_ignored() {
    let dir = common::out_dir().join(format!("pipeline-cache-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let out = dir.join("frame.png");
    let (ok, log) = render(&dir, &out);
    assert!(ok && log.contains("this run starts cold") && log.contains("pipeline cache: saved"), "{log}");
    let files: Vec<_> = std::fs::read_dir(dir.join("refllab")).expect("cache dir").filter_map(|e| e.ok().map(|e| e.path())).collect();
    assert_eq!(files.len(), 1, "{files:?}");
    let name = files[0].file_name().and_then(|n| n.to_str()).unwrap_or_default().to_string();
    assert!(name.starts_with("pipelines-") && name.ends_with(".bin"), "{name}");
    let (ok, log) = render(&dir, &out);
    assert!(ok && log.contains("bytes from") && !log.contains("starts cold"), "{log}");
    // Corrupt the file: ignored with a warning, and the run still renders.
    std::fs::write(&files[0], b"not a pipeline cache at all, just some bytes").expect("corrupt");
    let (ok, log) = render(&dir, &out);
    assert!(ok && log.contains("ignored") && log.contains("not a Vulkan pipeline cache"), "{log}");
    let _ = std::fs::remove_dir_all(&dir);
}
