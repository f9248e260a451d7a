//! What `refllab profile` prints and writes: the text table, JSON, CSV and
//! `--compare` (the suite's table is in `suite`).
//!
//! Files go through [`write_atomic`]: the bytes are written to a temporary
//! file in the target's directory (same file system, so the rename is
//! atomic), fsynced, then renamed over the target, and the directory is
//! fsynced. A run stopped by Ctrl-C or a crash at any point leaves the old
//! file or the complete new one, never a truncated JSON; at worst a hidden
//! `.NAME.PID.N.tmp` file stays behind.
//!
//! The JSON is the serde form of [`ProfileRun`] (every frame plus the
//! summary); floats use serde_json's `float_roundtrip`, so parsing a written
//! file gives back exactly the same numbers.

use std::fmt::Write as _;
use std::fs::{self, File, OpenOptions};
use std::io::{self, Write as _};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use serde::Serialize;

use super::stats::{ProfileRun, Summary, pass_names, pass_time, summarize};
use super::suite::SuiteResult;

#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    #[error("{}: {source}", path.display())]
    Io { path: PathBuf, source: io::Error },
    #[error("profile JSON: {0}")]
    Json(#[from] serde_json::Error),
}

/// Write `bytes` to `path` atomically (see the module docs), creating the
/// parent directory if needed.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> io::Result<()> {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let name = path.file_name().ok_or_else(|| io::Error::new(io::ErrorKind::InvalidInput, "no file name"))?;
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    fs::create_dir_all(dir)?;
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    let tmp = dir.join(format!(".{}.{}.{n}.tmp", name.to_string_lossy(), std::process::id()));
    let written = (|| {
        let mut f = OpenOptions::new().write(true).create_new(true).open(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        drop(f);
        fs::rename(&tmp, path)
    })();
    if written.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    written?;
    // Make the rename itself durable; some file systems refuse to sync a
    // directory, which does not make the file any less complete.
    if let Ok(d) = File::open(dir) {
        let _ = d.sync_all();
    }
    Ok(())
}

/// Pretty JSON of a run or a suite result.
pub fn to_json<T: Serialize>(value: &T) -> Result<String, ReportError> {
    Ok(serde_json::to_string_pretty(value)?)
}

pub fn from_json(text: &str) -> Result<ProfileRun, ReportError> {
    Ok(serde_json::from_str(text)?)
}

pub fn suite_from_json(text: &str) -> Result<SuiteResult, ReportError> {
    Ok(serde_json::from_str(text)?)
}

/// [`to_json`] then [`write_atomic`].
pub fn save_json<T: Serialize>(path: &Path, value: &T) -> Result<(), ReportError> {
    write_atomic(path, to_json(value)?.as_bytes()).map_err(|source| ReportError::Io { path: path.into(), source })
}

/// Read a run written by [`save_json`] (`--compare A.json B.json`).
pub fn load_json(path: &Path) -> Result<ProfileRun, ReportError> {
    let text = fs::read_to_string(path).map_err(|source| ReportError::Io { path: path.into(), source })?;
    from_json(&text)
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) { format!("\"{}\"", s.replace('"', "\"\"")) } else { s.to_string() }
}

/// One row per frame: `index,frame_ms,cpu_record_ms,cpu_submit_ms,
/// cpu_wait_ms,gpu_total_ms`, then `NAME_ms` per pass in first-seen order.
/// A missing value (no timestamps, pass not run that frame) is an empty cell.
pub fn to_csv(run: &ProfileRun) -> String {
    let names = pass_names(&run.frames);
    let mut out = String::from("index,frame_ms,cpu_record_ms,cpu_submit_ms,cpu_wait_ms,gpu_total_ms");
    for n in &names {
        out.push(',');
        out.push_str(&csv_field(&format!("{n}_ms")));
    }
    out.push('\n');
    let opt = |v: Option<f64>| v.map(|v| v.to_string()).unwrap_or_default();
    for f in &run.frames {
        let _ = write!(out, "{},{},{},{},{},{}", f.index, f.frame_ms, f.cpu_record_ms, f.cpu_submit_ms, f.cpu_wait_ms, opt(f.gpu_total_ms));
        for n in &names {
            let _ = write!(out, ",{}", opt(pass_time(f, n)));
        }
        out.push('\n');
    }
    out
}

fn summary_row(out: &mut String, w: usize, name: &str, s: &Summary) {
    let _ = writeln!(out, "{name:<w$} {:>9.3} {:>9.3} {:>9.3} {:>9.3}", s.median, s.p95, s.p99, s.max);
}

fn meta_line(m: &super::stats::ProfileMeta) -> String {
    let mut s = format!("{} at {}x{} on {} ({})", m.scene, m.width, m.height, m.device, m.driver);
    if let Some(t) = &m.lp_num_threads {
        let _ = write!(s, ", LP_NUM_THREADS={t}");
    }
    if let Some(os) = &m.os {
        let _ = write!(s, ", {os}");
    }
    s
}

/// The table `refllab profile` prints: per pass, GPU total, frame and the
/// CPU phases, median/p95/p99/max in ms, then the stutter count.
pub fn print_table(run: &ProfileRun) -> String {
    let m = &run.meta;
    let s = &run.summary;
    let mut out = format!("{}\n", meta_line(m));
    let _ = writeln!(out, "features: {}; {} frames after {} warm-up", m.features.join(", "), s.frame.count, m.warmup);
    if !m.timestamps {
        out.push_str("no GPU timestamps on this queue: CPU times only\n");
    }
    let cpu = |f: fn(&super::stats::FrameSample) -> f64| summarize(&run.frames.iter().map(f).collect::<Vec<_>>());
    let cpu_rows =
        [("cpu record", cpu(|f| f.cpu_record_ms)), ("cpu submit", cpu(|f| f.cpu_submit_ms)), ("cpu wait", cpu(|f| f.cpu_wait_ms))];
    let w = s.passes.iter().map(|(n, _)| n.chars().count()).chain([10]).max().unwrap_or(10);
    let _ = writeln!(out, "{:<w$} {:>9} {:>9} {:>9} {:>9}", "ms", "median", "p95", "p99", "max");
    for (name, p) in &s.passes {
        summary_row(&mut out, w, name, p);
    }
    if let Some(g) = &s.gpu_total {
        summary_row(&mut out, w, "gpu total", g);
    }
    summary_row(&mut out, w, "frame", &s.frame);
    for (name, c) in &cpu_rows {
        if let Some(c) = c {
            summary_row(&mut out, w, name, c);
        }
    }
    let _ =
        writeln!(out, "stutter frames (frame > 2 x median = {:.3} ms): {} of {}", 2.0 * s.frame.median, s.stutter_frames, s.frame.count);
    out
}

pub(super) fn ratio(b: f64, a: f64) -> String {
    if a > 0.0 && b.is_finite() { format!("{:.3}", b / a) } else { "-".into() }
}

fn ms(v: Option<f64>) -> String {
    v.map(|v| format!("{v:.3}")).unwrap_or_else(|| "-".into())
}

/// `--compare A.json B.json`: per-pass, GPU-total and frame medians of both
/// runs and the ratio B/A (over 1 means B is slower).
pub fn compare(a: &ProfileRun, b: &ProfileRun) -> String {
    let mut out = format!("A: {}\nB: {}\n", meta_line(&a.meta), meta_line(&b.meta));
    let (ma, mb) = (&a.meta, &b.meta);
    if (ma.width, ma.height) != (mb.width, mb.height) {
        let _ = writeln!(out, "note: sizes differ ({}x{} vs {}x{})", ma.width, ma.height, mb.width, mb.height);
    }
    if ma.device != mb.device || ma.driver != mb.driver {
        out.push_str("note: devices or drivers differ\n");
    }
    if ma.features != mb.features {
        let _ = writeln!(out, "note: features differ ([{}] vs [{}])", ma.features.join(", "), mb.features.join(", "));
    }
    let mut names: Vec<&str> = a.summary.passes.iter().map(|(n, _)| n.as_str()).collect();
    for (n, _) in &b.summary.passes {
        if !names.contains(&n.as_str()) {
            names.push(n);
        }
    }
    let mut rows: Vec<(&str, Option<f64>, Option<f64>)> =
        names.iter().map(|&n| (n, a.summary.pass(n).map(|s| s.median), b.summary.pass(n).map(|s| s.median))).collect();
    if a.summary.gpu_total.is_some() || b.summary.gpu_total.is_some() {
        rows.push(("gpu total", a.summary.gpu_total.map(|s| s.median), b.summary.gpu_total.map(|s| s.median)));
    }
    rows.push(("frame", Some(a.summary.frame.median), Some(b.summary.frame.median)));
    let w = rows.iter().map(|r| r.0.chars().count()).chain([10]).max().unwrap_or(10);
    let _ = writeln!(out, "{:<w$} {:>10} {:>10} {:>7}", "median ms", "A", "B", "B/A");
    for (n, x, y) in rows {
        let r = match (x, y) {
            (Some(x), Some(y)) => ratio(y, x),
            _ => "-".into(),
        };
        let _ = writeln!(out, "{n:<w$} {:>10} {:>10} {r:>7}", ms(x), ms(y));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::super::stats::tests::{frame, meta};
    use super::*;

    fn run() -> ProfileRun {
        let frames = vec![
            frame(30, 10.0, &[("forward", 4.0), ("post, tonemap", 0.5)]),
            frame(31, 1.0 / 3.0, &[("forward", 0.1 + 0.2)]),
            frame(32, 25.5, &[("dynamic", 3.0), ("forward", 6.0)]),
        ];
        ProfileRun::new(meta(), frames)
    }

    #[test]
    fn json_round_trips_exactly() {
        let mut r = run();
        r.meta.timestamp_period_ns = 41.666_668;
        r.meta.lp_num_threads = Some("4".into());
        r.frames[0].gpu_total_ms = None;
        let text = to_json(&r).unwrap();
        assert_eq!(from_json(&text).unwrap(), r);
        assert!(from_json("{\"meta\": 1}").is_err());
    }

    #[test]
    fn csv_header_and_rows() {
        let csv = to_csv(&run());
        let lines: Vec<&str> = csv.lines().collect();
        assert_eq!(
            lines[0],
            "index,frame_ms,cpu_record_ms,cpu_submit_ms,cpu_wait_ms,gpu_total_ms,forward_ms,\"post, tonemap_ms\",dynamic_ms"
        );
        assert_eq!(lines.len(), 4);
        assert_eq!(lines[1], "30,10,0.25,0.125,5,4.5,4,0.5,");
        assert_eq!(lines[3], "32,25.5,0.25,0.125,12.75,9,6,,3");
    }

    #[test]
    fn atomic_write_leaves_complete_file_and_no_temp() {
        let dir = std::env::temp_dir().join(format!("refllab-atomic-{}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        let path = dir.join("sub").join("run.json");
        let big = vec![b'x'; 3 << 20];
        write_atomic(&path, &big).unwrap();
        write_atomic(&path, b"second").unwrap();
        assert_eq!(fs::read(&path).unwrap(), b"second");
        let names: Vec<_> = fs::read_dir(path.parent().unwrap()).unwrap().map(|e| e.unwrap().file_name()).collect();
        assert_eq!(names, ["run.json"]);
        assert!(write_atomic(&dir, b"").is_err(), "a directory cannot be replaced by a file");
        save_json(&path, &run()).unwrap();
        assert_eq!(load_json(&path).unwrap(), run());
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn table_lists_passes_totals_and_stutter() {
        let t = print_table(&run());
        for row in ["forward", "post, tonemap", "dynamic", "gpu total", "frame", "cpu wait"] {
            assert!(t.lines().any(|l| l.starts_with(row)), "{row} missing:\n{t}");
        }
        // frame_ms 1/3, 10, 25.5: median 10, and 25.5 > 20 stutters.
        assert!(t.contains("frame            10.000    25.500    25.500    25.500"), "{t}");
        assert!(t.contains("stutter frames (frame > 2 x median = 20.000 ms): 1 of 3"), "{t}");
    }

    #[test]
    fn compare_prints_ratios_b_over_a() {
        let a = run();
        let mut b = run();
        b.frames.iter_mut().for_each(|f| f.passes.iter_mut().for_each(|p| p.gpu_ms *= 2.0));
        b.meta.width = 640;
        let b = ProfileRun::new(b.meta, b.frames);
        let c = compare(&a, &b);
        assert!(c.lines().any(|l| l.starts_with("forward") && l.ends_with("2.000")), "{c}");
        assert!(c.lines().any(|l| l.starts_with("frame") && l.ends_with("1.000")), "{c}");
        assert!(c.contains("note: sizes differ (1280x720 vs 640x720)"), "{c}");
    }
}
