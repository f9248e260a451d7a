//! The benchmark suite's result (`refllab profile --suite`) and its table:
//! floor multiples, the paired local correction and the bake's yardstick.
//! Apart from `report` because the suite's rows are a schema of their own
//! (JSON that `--compare` and the README's numbers read back).

use std::fmt::Write as _;

use serde::{Deserialize, Serialize};

use super::report::ratio;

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
    /// `median_ms / floor_ms`. The floor takes turns with the configurations
    /// (`bench::suite`), so both medians are of the same seconds.
    pub ratio_to_floor: f64,
    /// Per round, the configuration's turn against the floor's turn beside
    /// it: quartiles (q1, median, q3) of those ratios. `None` in a suite
    /// written before the floor took turns.
    #[serde(default)]
    pub ratio_paired: Option<[f64; 3]>,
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
        "{:<w$} {:>9} {:>8} {:>3} {:>9} {:>9} {:>7} {:>9} {:>7} {:>8}  x floor per round (q1 median q3)",
        "config", "size", "refl", "dyn", "median", "p99", "p99/med", "floor", "x floor", "ms/MPix"
    );
    for r in &s.rows {
        let mpix = f64::from(r.width) * f64::from(r.height) / 1e6;
        let _ = writeln!(
            out,
            "{:<w$} {:>9} {:>8} {:>3} {:>9.3} {:>9.3} {:>7} {:>9.3} {:>7.2} {:>8.3}  {}",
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
            r.ratio_paired.map_or("-".into(), |[q1, m, q3]| format!("{q1:.2} {m:.2} {q3:.2}")),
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
    use super::super::report::{suite_from_json, to_json};
    use super::*;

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
            ratio_paired: (refl == "local").then_some([2.1, 2.25, 2.4]),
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
        assert_eq!(
            local,
            ["room", "local", "1000x1000", "local", "-", "4.500", "5.625", "1.250", "2.000", "2.25", "4.500", "2.10", "2.25", "2.40"],
            "{t}"
        );
        let infinite = t.lines().find(|l| l.starts_with("room infinite")).unwrap();
        assert!(infinite.ends_with("  -"), "a row without paired ratios: {infinite}");
        assert!(t.contains("local correction 1000x1000 dyn -: +0.500 ms frame, +0.200 ms main pass = 6.3% of main pass"), "{t}");
        assert!(t.contains("local correction 1000x1000, paired: median 4.4% of main pass (quartiles 3.0 to 5.5%, 7 rounds)"), "{t}");
        assert!(
            t.contains("bake: 9.000 ms = 3.00 main-pass frames at the same pixel count (12x8 = 6 x 4², main pass 3.000 ms); 2.0 frames of room local at 1000x1000"),
            "{t}"
        );
        assert_eq!(suite_from_json(&to_json(&s).unwrap()).unwrap(), s);
    }
}
