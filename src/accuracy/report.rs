//! The accuracy report: rows, the Pareto front, and their Markdown and JSON
//! forms (the JSON schema is in the README, "Accuracy").
//!
//! Why frame time is the cost the front is drawn over: the bake runs once at
//! load, the frame every 16 ms, so a configuration that costs more per frame
//! for no less error is the one to drop; the bake is shown beside it (and in
//! the plot's second panel) because a large probe can make loading slow.
//! A point is on the front when no other point is at most as costly and at
//! most as wrong, and strictly better in one of the two.

use std::fmt::Write as _;
use std::path::Path;

use serde::{Deserialize, Serialize};

use super::cost::FrameSpread;
use super::sweep::SweepOptions;
use super::{Config, Cost};
use crate::Error;
use crate::scene::Scene;
use crate::truth::Truth;
use crate::truth::metrics::Metrics;
use crate::vk::Context;

/// The JSON's `schema` value; bumped when a field changes meaning.
pub const SCHEMA: &str = "refllab-accuracy/2";

/// The error numbers of one configuration (PSNR `None` when identical).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ErrorNumbers {
    pub pixels: usize,
    pub rmse: f64,
    pub psnr_db: Option<f64>,
    pub flip_mean: f64,
    pub flip_p95: f64,
    pub flip_over: f64,
}

impl From<&Metrics> for ErrorNumbers {
    fn from(m: &Metrics) -> Self {
        ErrorNumbers {
            pixels: m.pixels,
            rmse: m.rmse,
            psnr_db: m.psnr_db.is_finite().then_some(m.psnr_db),
            flip_mean: m.flip_mean,
            flip_p95: m.flip_p95,
            flip_over: m.flip_over,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Row {
    pub label: String,
    pub config: Config,
    pub error: ErrorNumbers,
    pub cost: Cost,
    /// On the Pareto front of error (RMSE) against median frame ms.
    pub pareto: bool,
    /// RMSE over the mask's pixels whose reflection lies on the probe box
    /// ([`super::on_probe_box`]): where only texels and filter err.
    #[serde(default)]
    pub on_box_rmse: Option<f64>,
    /// The frame-cost class `cost.frame_ms` was timed for, and how it spread
    /// over the interleaved rounds ([`super::cost`]).
    #[serde(default)]
    pub frame_spread: Option<FrameSpread>,
    /// RMSE and FLIP mean over every reflective surface at the report's
    /// [`EverySurface`] size, the rough ones included.
    #[serde(default)]
    pub every_surface_rmse: Option<f64>,
    #[serde(default)]
    pub every_surface_flip_mean: Option<f64>,
}

impl Row {
    pub fn new(config: Config, m: &Metrics, cost: Cost) -> Self {
        Row {
            label: config.label(),
            config,
            error: m.into(),
            cost,
            pareto: false,
            on_box_rmse: None,
            frame_spread: None,
            every_surface_rmse: None,
            every_surface_flip_mean: None,
        }
    }
}

/// Every reflective surface judged at a smaller size than the rows' main
/// error (`SweepOptions::every_surface`): where, and how good its truth is.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EverySurface {
    pub size: [u32; 2],
    pub max_roughness: f64,
    pub pixels: usize,
    pub truth: TruthSummary,
    pub smallest_rmse: f64,
    /// The truth's noise over the smallest error: within the budget at 0.1 or less.
    pub noise_ratio: f64,
}

impl EverySurface {
    pub fn new((w, h): (u32, u32), max_roughness: f64, truth: &crate::truth::Truth, smallest_rmse: f64) -> Self {
        let pixels = truth.mask.iter().filter(|m| **m).count();
        let noise_ratio = truth.noise_rmse / smallest_rmse.max(1e-30);
        EverySurface { size: [w, h], max_roughness, pixels, truth: TruthSummary::from(truth), smallest_rmse, noise_ratio }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TruthSummary {
    /// The most lobe samples any sampled pixel got, both seeds together, and their mean.
    pub samples: u32,
    pub mean_samples: f64,
    pub noise_rmse: f64,
    pub noise_target: f64,
    pub converged: bool,
    pub exact_pixels: usize,
    pub sampled_pixels: usize,
    /// The two seeds the noise was measured with.
    pub seeds: [u64; 2],
    pub seconds: f64,
}

impl From<&Truth> for TruthSummary {
    fn from(t: &Truth) -> Self {
        TruthSummary {
            samples: t.samples,
            mean_samples: t.mean_samples,
            noise_rmse: t.noise_rmse,
            noise_target: t.noise_target,
            converged: t.converged,
            exact_pixels: t.exact_pixels,
            sampled_pixels: t.sampled_pixels,
            seeds: t.seeds,
            seconds: t.seconds,
        }
    }
}

/// The scene moved from the origin, one configuration.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FarRow {
    /// Added to x, y and z.
    pub offset: f64,
    pub label: String,
    /// Reflective pixels judged (the moved truth's mask).
    pub pixels: usize,
    pub rmse: f64,
    pub flip_mean: f64,
    /// The moved scene's truth's own noise.
    pub truth_noise_rmse: f64,
    /// The same configuration's error at the origin, measured the same way (its own truth, the same noise).
    pub origin_rmse: Option<f64>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Report {
    pub schema: String,
    pub scene: String,
    pub device: String,
    pub error_size: [u32; 2],
    pub cost_size: [u32; 2],
    pub warmup: u32,
    pub frames: u32,
    pub truth: TruthSummary,
    /// In sweep order.
    pub rows: Vec<Row>,
    /// The smallest RMSE of any row, and the truth's noise over it (at most 0.1 is the budget).
    pub smallest_rmse: f64,
    pub noise_ratio: f64,
    /// The roughest surface the rows judge (the truth's mask).
    pub max_roughness: f64,
    /// The error of no reflection at all (an all-zero term): the scale the rows' errors sit on.
    pub no_reflection_rmse: f64,
    /// Mask pixels whose reflection lies on the probe box (the rows' `on_box_rmse`).
    #[serde(default)]
    pub on_box_pixels: usize,
    pub far: Vec<FarRow>,
    pub notes: Vec<String>,
    #[serde(default)]
    pub every_surface: Option<EverySurface>,
}

impl Report {
    pub fn new(scene: &Scene, ctx: &Context, o: &SweepOptions, truth: TruthSummary, rows: Vec<Row>, far: Vec<FarRow>) -> Self {
        let smallest_rmse = rows.iter().map(|r| r.error.rmse).fold(f64::INFINITY, f64::min);
        let noise_ratio = truth.noise_rmse / smallest_rmse.max(1e-30);
        let notes = vec![
            "local+dyn: local with the dynamic-object passes (--dynamic on: the planar pass at --dynamic-scale 0.5 and the \
             dynamic cube, --dynamic-cube one-face); the local and infinite rows have them off"
                .into(),
        ];
        Report {
            schema: SCHEMA.into(),
            scene: scene.source.clone(),
            device: ctx.info.name.clone(),
            error_size: [o.error_size.0, o.error_size.1],
            cost_size: [o.cost_size.0, o.cost_size.1],
            warmup: o.warmup,
            frames: o.frames,
            truth,
            rows,
            smallest_rmse,
            noise_ratio,
            no_reflection_rmse: f64::NAN,
            on_box_pixels: 0,
            max_roughness: o.truth.max_roughness,
            far,
            notes,
            every_surface: None,
        }
    }

    /// Rows by cost: median frame ms, then bake ms.
    pub fn by_cost(&self) -> Vec<&Row> {
        let mut v: Vec<&Row> = self.rows.iter().collect();
        v.sort_by(|a, b| a.cost.frame_ms.total_cmp(&b.cost.frame_ms).then(a.cost.bake_ms.total_cmp(&b.cost.bake_ms)));
        v
    }

    pub fn to_markdown(&self) -> String {
        let mut s = String::new();
        self.intro(&mut s);
        self.table(&mut s);
        self.footer(&mut s);
        s
    }

    /// What was measured, how, and the every-surface truth.
    fn intro(&self, s: &mut String) {
        let _ = writeln!(*s, "# Reflection accuracy: {}\n", self.scene);
        let _ = writeln!(
            *s,
            "Error at {}x{} against the ray-traced truth (reflection term, linear HDR, over {} reflective pixels of roughness up to \
             {}); cost at {}x{} \
             on {} (median of {} frames after {} per frame-cost class, the classes interleaved in rounds). Sorted by frame time; \
             **bold**: the Pareto front of RMSE against frame time.\n",
            self.error_size[0],
            self.error_size[1],
            self.rows.first().map_or(0, |r| r.error.pixels),
            self.max_roughness,
            self.cost_size[0],
            self.cost_size[1],
            self.device,
            self.frames,
            self.warmup
        );
        let _ = writeln!(
            *s,
            "RMSE on box: over the {} of those pixels whose reflection lies on the probe box (within 1 mm), where only \
             texels and filter err; off it the capture point sees geometry from another side than the pixel does.\n",
            self.on_box_pixels
        );
        if let Some(f) = self.rows.iter().find_map(|r| r.frame_spread.as_ref()) {
            let _ = writeln!(
                s,
                "Frame ms is the GPU time (timestamps; submit-to-submit without them) per frame-cost class (technique and \
                 probe size: the filter changes only the bake), one renderer each, timed in {} interleaved rounds of {} \
                 frames; frame q1–q3 are the quartiles of the class's per-round \
                 medians, and × {} the quartiles of its round-by-round ratio to that class: a ratio range that holds 1 is \
                 no measured difference.\n",
                f.rounds,
                super::cost::BURST,
                f.reference
            );
        }
        if let Some(e) = &self.every_surface {
            let t = &e.truth;
            let _ = writeln!(
                s,
                "Every surface: RMSE and FLIP mean over all {} reflective pixels of roughness up to {} at {}x{}, the rough \
                 walls included (their truth at the main size does not settle in the time the sweep allows; its noise is \
                 per pixel, so a quarter of the pixels gets four times the samples). Its truth: {:.0} samples per sampled \
                 pixel on average, at most {}, {:.1} s; noise (two seeds) {:.2e} RMSE, {:.3} of the smallest every-surface \
                 error {:.4} ({}).\n",
                e.pixels,
                e.max_roughness,
                e.size[0],
                e.size[1],
                t.mean_samples,
                t.samples,
                t.seconds,
                t.noise_rmse,
                e.noise_ratio,
                e.smallest_rmse,
                if e.noise_ratio <= 0.1 { "within the 1/10 budget" } else { "OVER the 1/10 budget" }
            );
        }
    }

    /// The rows, by cost, the front in bold.
    fn table(&self, s: &mut String) {
        let every = self.every_surface.as_ref().map(|e| format!("{}x{}", e.size[0], e.size[1]));
        let (every_head, every_rule) = match &every {
            Some(size) => (format!(" every surface RMSE ({size}) | every surface FLIP |"), "---:|---:|"),
            None => (String::new(), ""),
        };
        let _ = writeln!(
            *s,
            "| configuration | RMSE | RMSE on box | PSNR dB | FLIP mean | FLIP p95 | FLIP > 0.1 |{every_head} bake ms | frame ms | \
             frame q1–q3 | × ref q1–q3 |"
        );
        let _ = writeln!(*s, "|---|---:|---:|---:|---:|---:|---:|{every_rule}---:|---:|---:|---:|");
        for r in self.by_cost() {
            let e = &r.error;
            let psnr = e.psnr_db.map_or("inf".into(), |p| format!("{p:.1}"));
            let cells = [
                r.label.clone(),
                format!("{:.4}", e.rmse),
                r.on_box_rmse.map_or("n/a".into(), |v| format!("{v:.4}")),
                psnr,
                format!("{:.4}", e.flip_mean),
                format!("{:.3}", e.flip_p95),
                format!("{:.1}%", e.flip_over * 100.0),
            ];
            let every_cells = [
                r.every_surface_rmse.map_or("n/a".into(), |v| format!("{v:.4}")),
                r.every_surface_flip_mean.map_or("n/a".into(), |v| format!("{v:.4}")),
            ];
            let cost_cells = [
                format!("{:.1}", r.cost.bake_ms),
                format!("{:.2}", r.cost.frame_ms),
                r.frame_spread.as_ref().map_or("n/a".into(), |f| format!("{:.1}–{:.1}", f.q1_ms, f.q3_ms)),
                r.frame_spread.as_ref().map_or("n/a".into(), |f| format!("{:.2}–{:.2}", f.ratio_q1, f.ratio_q3)),
            ];
            let every_cells = if every.is_some() { &every_cells[..] } else { &[] };
            let cells: Vec<&String> = cells.iter().chain(every_cells).chain(&cost_cells).collect();
            let cells: Vec<String> =
                if r.pareto { cells.iter().map(|c| format!("**{c}**")).collect() } else { cells.iter().map(|c| c.to_string()).collect() };
            let _ = writeln!(*s, "| {} |", cells.join(" | "));
        }
    }

    /// The truth's noise, the all-zero term, the far rows and the notes.
    fn footer(&self, s: &mut String) {
        let t = &self.truth;
        let _ = writeln!(
            *s,
            "\nTruth: {:.0} samples per sampled pixel on average, at most {} (seeds {} and {}), {:.1} s; its noise (two seeds) {:.2e} RMSE, {:.3} of the \
             smallest error {:.4} ({}).",
            t.mean_samples,
            t.samples,
            t.seeds[0],
            t.seeds[1],
            t.seconds,
            t.noise_rmse,
            self.noise_ratio,
            self.smallest_rmse,
            if self.noise_ratio <= 0.1 { "within the 1/10 budget" } else { "OVER the 1/10 budget" }
        );
        let _ = writeln!(*s, "No reflection at all (an all-zero term) scores RMSE {:.4}.", self.no_reflection_rmse);
        if !self.far.is_empty() {
            s.push_str(
                "\n| scene moved by | configuration | pixels | RMSE | at the origin | truth noise | FLIP mean |\n|---:|---|---:|---:|---:|---:|---:|\n",
            );
            for f in &self.far {
                let origin = f.origin_rmse.map_or("n/a".into(), |v| format!("{v:.4}"));
                let _ = writeln!(
                    s,
                    "| {:e} | {} | {} | {:.4} | {origin} | {:.1e} | {:.4} |",
                    f.offset, f.label, f.pixels, f.rmse, f.truth_noise_rmse, f.flip_mean
                );
            }
        }
        for n in &self.notes {
            let _ = writeln!(*s, "\nNote: {n}.");
        }
    }

    /// Write `report.md`, `report.json` and `pareto.png` to `dir`, each atomically.
    pub fn write(&self, dir: &Path) -> Result<Vec<std::path::PathBuf>, Error> {
        let io = |p: &Path| {
            let path = p.display().to_string();
            move |source| Error::Io { path, source }
        };
        let (md, json, png) = (dir.join("report.md"), dir.join("report.json"), dir.join("pareto.png"));
        crate::profile::report::write_atomic(&md, self.to_markdown().as_bytes()).map_err(io(&md))?;
        let text = serde_json::to_string_pretty(self).map_err(|e| Error::Image(format!("{}: {e}", json.display())))?;
        crate::profile::report::write_atomic(&json, text.as_bytes()).map_err(io(&json))?;
        super::plot::plot(self, &png, 1400, 600).map_err(Error::Image)?;
        Ok(vec![md, json, png])
    }

    pub fn load(path: &Path) -> Result<Report, Error> {
        let text = std::fs::read_to_string(path).map_err(|source| Error::Io { path: path.display().to_string(), source })?;
        serde_json::from_str(&text).map_err(|e| Error::Image(format!("{}: {e}", path.display())))
    }
}

/// For each (cost, error) point: whether it is on the Pareto front (both minimised).
pub fn pareto_front(points: &[(f64, f64)]) -> Vec<bool> {
    points.iter().map(|&(c, e)| !points.iter().any(|&(c2, e2)| c2 <= c && e2 <= e && (c2 < c || e2 < e))).collect()
}
