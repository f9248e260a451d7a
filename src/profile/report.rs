//! What `refllab profile` prints and writes: the text table, JSON, CSV, the
//! benchmark-suite table and `--compare`.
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

use serde::{Deserialize, Serialize};

use super::stats::{ProfileRun, Summary, pass_names, pass_time, summarize};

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

fn ratio(b: f64, a: f64) -> String {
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

/// What a suite ran on (the per-configuration size and features are in the rows).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SuiteMeta {
    pub device: String,
    pub driver: String,
    pub mesa_version: Option<String>,
    pub lp_num_threads: Option<String>,
    pub scene: String,
    pub warmup: u32,
    pub frames: u32,
    pub timestamp_period_ns: f32,
    pub timestamps: bool,
}

/// One configuration of `refllab profile --suite`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SuiteRow {
    pub config: String,
    pub width: u32,
    pub height: u32,
    /// `off`, `infinite` or `local`.
    pub reflections: String,
    /// The dynamic-reflection pass on or off; `None` until that pass exists.
    pub dynamic: Option<bool>,
    pub median_ms: f64,
    pub p99_ms: f64,
    /// Median frame time of the floor (one full-screen textured pass) at this size.
    pub floor_ms: f64,
    /// `median_ms / floor_ms`.
    pub ratio_to_floor: f64,
    /// Median GPU time of the main (forward) pass, if timestamps exist.
    pub main_pass_ms: Option<f64>,
    /// Median GPU time of the dynamic-reflection pass(es), if it ran and was timed.
    pub dynamic_pass_ms: Option<f64>,
}

/// The whole suite: what `--suite --json` writes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SuiteResult {
    pub meta: SuiteMeta,
    pub rows: Vec<SuiteRow>,
    /// Probe bake time (GPU if timed, else CPU wall time), done once at load.
    pub bake_ms: Option<f64>,
    /// The bake's yardstick: the main pass of a local-reflection frame with
    /// the bake's pixel count (3s × 2s = six s² faces for a probe of size s).
    #[serde(default)]
    pub bake_frame: Option<BakeFrame>,
    /// The paired local-correction estimate per size (see `bench::suite`).
    #[serde(default)]
    pub corrections: Vec<PairedCorrection>,
}

/// Local correction measured in pairs: per round, (local − infinite) / local
/// of the main pass from two turns a fraction of a second apart, in percent.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PairedCorrection {
    pub width: u32,
    pub height: u32,
    pub rounds: u32,
    pub median_pct: f64,
    pub q1_pct: f64,
    pub q3_pct: f64,
}

/// One main-pass frame at the bake's pixel count.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BakeFrame {
    pub probe_size: u32,
    pub width: u32,
    pub height: u32,
    /// Median GPU time of the main pass (else of the frame).
    pub main_pass_ms: f64,
}

fn on_off(d: Option<bool>) -> &'static str {
    match d {
        Some(true) => "on",
        Some(false) => "off",
        None => "-",
    }
}

/// The suite table, then the local-correction overhead (local against
/// infinite at the same size and dynamic setting: GPU main-pass difference as
/// a share of the local main pass where timed, else the frame-time
/// difference), the dynamic pass's share of the frame, and the bake against
/// one frame. `ms/MPix` (median per million pixels) shows whether frame time
/// is linear in pixel count: it is then the same at every size.
pub fn print_suite(s: &SuiteResult) -> String {
    let m = &s.meta;
    let mut out = format!("suite: {} on {} ({})", m.scene, m.device, m.driver);
    if let Some(t) = &m.lp_num_threads {
        let _ = write!(out, ", LP_NUM_THREADS={t}");
    }
    let _ = writeln!(out, "; {} frames after {} warm-up per configuration", m.frames, m.warmup);
    let w = s.rows.iter().map(|r| r.config.chars().count()).chain([6]).max().unwrap_or(6);
    let _ = writeln!(
        out,
        "{:<w$} {:>9} {:>8} {:>3} {:>9} {:>9} {:>7} {:>9} {:>7} {:>8}",
        "config", "size", "refl", "dyn", "median", "p99", "p99/med", "floor", "x floor", "ms/MPix"
    );
    for r in &s.rows {
        let mpix = f64::from(r.width) * f64::from(r.height) / 1e6;
        let _ = writeln!(
            out,
            "{:<w$} {:>9} {:>8} {:>3} {:>9.3} {:>9.3} {:>7} {:>9.3} {:>7.2} {:>8.3}",
            r.config,
            format!("{}x{}", r.width, r.height),
            r.reflections,
            on_off(r.dynamic),
            r.median_ms,
            r.p99_ms,
            ratio(r.p99_ms, r.median_ms),
            r.floor_ms,
            r.ratio_to_floor,
            if mpix > 0.0 { r.median_ms / mpix } else { 0.0 },
        );
    }
    let find = |r: &SuiteRow, refl: &str| {
        s.rows.iter().find(|o| o.reflections == refl && (o.width, o.height, o.dynamic) == (r.width, r.height, r.dynamic))
    };
    for local in s.rows.iter().filter(|r| r.reflections == "local") {
        let Some(inf) = find(local, "infinite") else { continue };
        let _ = write!(
            out,
            "local correction {}x{} dyn {}: {:+.3} ms frame",
            local.width,
            local.height,
            on_off(local.dynamic),
            local.median_ms - inf.median_ms
        );
        if let (Some(l), Some(i)) = (local.main_pass_ms, inf.main_pass_ms) {
            let pct = if l > 0.0 { format!("{:.1}", 100.0 * (l - i) / l) } else { "-".into() };
            let _ = write!(out, ", {:+.3} ms main pass = {pct}% of main pass", l - i);
        }
        out.push('\n');
    }
    for c in &s.corrections {
        let _ = writeln!(
            out,
            "local correction {}x{}, paired: median {:.1}% of main pass (quartiles {:.1} to {:.1}%, {} rounds)",
            c.width, c.height, c.median_pct, c.q1_pct, c.q3_pct, c.rounds
        );
    }
    for r in s.rows.iter().filter(|r| r.dynamic == Some(true)) {
        if let Some(d) = r.dynamic_pass_ms {
            let pct = if r.median_ms > 0.0 { format!("{:.1}", 100.0 * d / r.median_ms) } else { "-".into() };
            let _ = writeln!(out, "dynamic pass {} {}x{}: {d:.3} ms = {pct}% of frame", r.config, r.width, r.height);
        }
    }
    if let Some(bake) = s.bake_ms {
        let _ = write!(out, "bake: {bake:.3} ms");
        if let Some(f) = s.bake_frame.as_ref().filter(|f| f.main_pass_ms > 0.0) {
            let _ = write!(
                out,
                " = {:.2} main-pass frames at the same pixel count ({}x{} = 6 x {}², main pass {:.3} ms)",
                bake / f.main_pass_ms,
                f.width,
                f.height,
                f.probe_size,
                f.main_pass_ms
            );
        }
        let mut sizes: Vec<(u32, u32)> = Vec::new();
        for r in s.rows.iter().filter(|r| r.reflections == "local" && r.dynamic != Some(true)) {
            if !sizes.contains(&(r.width, r.height)) && r.median_ms > 0.0 {
                sizes.push((r.width, r.height));
                let _ = write!(out, "; {:.1} frames of {} at {}x{}", bake / r.median_ms, r.config, r.width, r.height);
            }
        }
        out.push('\n');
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

    #[test]
    fn suite_table_and_derived_lines() {
        let row = |refl: &str, w, h, median, main| SuiteRow {
            config: format!("room {refl}"),
            width: w,
            height: h,
            reflections: refl.into(),
            dynamic: None,
            median_ms: median,
            p99_ms: median * 1.25,
            floor_ms: 2.0,
            ratio_to_floor: median / 2.0,
            main_pass_ms: Some(main),
            dynamic_pass_ms: None,
        };
        let s = SuiteResult {
            meta: SuiteMeta {
                device: "llvmpipe".into(),
                driver: "Mesa".into(),
                mesa_version: None,
                lp_num_threads: None,
                scene: "builtin room".into(),
                warmup: 30,
                frames: 300,
                timestamp_period_ns: 1.0,
                timestamps: true,
            },
            rows: vec![row("infinite", 1000, 1000, 4.0, 3.0), row("local", 1000, 1000, 4.5, 3.2)],
            bake_ms: Some(9.0),
            bake_frame: Some(BakeFrame { probe_size: 4, width: 12, height: 8, main_pass_ms: 3.0 }),
            corrections: vec![PairedCorrection { width: 1000, height: 1000, rounds: 7, median_pct: 4.375, q1_pct: 3.0, q3_pct: 5.5 }],
        };
        let t = print_suite(&s);
        let local: Vec<&str> = t.lines().find(|l| l.starts_with("room local")).unwrap().split_whitespace().collect();
        assert_eq!(local, ["room", "local", "1000x1000", "local", "-", "4.500", "5.625", "1.250", "2.000", "2.25", "4.500"], "{t}");
        assert!(t.contains("local correction 1000x1000 dyn -: +0.500 ms frame, +0.200 ms main pass = 6.3% of main pass"), "{t}");
        assert!(t.contains("local correction 1000x1000, paired: median 4.4% of main pass (quartiles 3.0 to 5.5%, 7 rounds)"), "{t}");
        assert!(
            t.contains("bake: 9.000 ms = 3.00 main-pass frames at the same pixel count (12x8 = 6 x 4², main pass 3.000 ms); 2.0 frames of room local at 1000x1000"),
            "{t}"
        );
        assert_eq!(suite_from_json(&to_json(&s).unwrap()).unwrap(), s);
    }
}
