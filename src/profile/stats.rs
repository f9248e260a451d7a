//! The profiler's data model and its summaries.
//!
//! **Percentiles are nearest-rank.** For `n` values sorted ascending as
//! `x[1] ≤ … ≤ x[n]`, the p-th percentile (0 < p ≤ 100) is `x[⌈p·n/100⌉]`
//! (rank clamped to at least 1). The median is the nearest-rank p50, so for
//! an even count it is the *lower* of the two middle values, not their
//! average. Every reported number is then a frame time that actually
//! happened, the ranks are computed in integer arithmetic (no `0.95 × 100 =
//! 94.999…` surprises), and with fewer than 100 frames p99 is simply the
//! maximum, which is the honest answer for so few samples.
//!
//! NaN values are ignored (a pass whose timestamps could not be read has no
//! time, not a time of NaN); `count` says how many values were used.
//!
//! **Stutter.** A stutter frame is one whose `frame_ms` is over twice the
//! median `frame_ms` of the run (issue 4's definition).

use serde::{Deserialize, Serialize};

/// One pass in one frame: GPU time between the timestamps at its
/// boundaries.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PassTiming {
    pub name: String,
    pub gpu_ms: f64,
}

/// Everything measured for one frame (warm-up frames already dropped).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FrameSample {
    pub index: u64,
    pub cpu_record_ms: f64,
    pub cpu_submit_ms: f64,
    pub cpu_wait_ms: f64,
    pub frame_ms: f64,
    /// The passes that ran, in submission order; a pruned pass is absent.
    pub passes: Vec<PassTiming>,
    /// First to last timestamp of the frame; `None` without timestamps.
    pub gpu_total_ms: Option<f64>,
}

/// Nearest-rank summary of one series (see the module docs), in ms.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    pub median: f64,
    pub p95: f64,
    pub p99: f64,
    pub max: f64,
    pub mean: f64,
    /// Values used (NaN excluded). 0 only in [`Summary::default`], which
    /// [`run_summary`] uses for the frame time of a run with no frames.
    pub count: usize,
}

/// What was measured, on what, and how.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ProfileMeta {
    pub device: String,
    pub driver: String,
    pub mesa_version: Option<String>,
    pub lp_num_threads: Option<String>,
    pub width: u32,
    pub height: u32,
    pub scene: String,
    /// Features active after pruning, e.g. `"reflections:local"`, `"msaa:1"`.
    pub features: Vec<String>,
    pub warmup: u32,
    pub frames: u32,
    pub timestamp_period_ns: f32,
    /// Whether the queue supports timestamps; without them only CPU times exist.
    pub timestamps: bool,
    /// The operating system where it says more than the driver does (Android's version).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub os: Option<String>,
}

/// Summaries of a whole run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunSummary {
    pub frame: Summary,
    pub gpu_total: Option<Summary>,
    /// Per pass name, in first-seen order.
    pub passes: Vec<(String, Summary)>,
    /// Frames with `frame_ms` over 2 × the median `frame_ms`.
    pub stutter_frames: usize,
}

/// A complete profile: metadata, every frame and the summary (what the JSON
/// file holds).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ProfileRun {
    pub meta: ProfileMeta,
    pub frames: Vec<FrameSample>,
    pub summary: RunSummary,
}

impl ProfileRun {
    /// Bundle `frames` with their [`run_summary`].
    pub fn new(meta: ProfileMeta, frames: Vec<FrameSample>) -> Self {
        let summary = run_summary(&frames);
        ProfileRun { meta, frames, summary }
    }
}

impl RunSummary {
    /// The summary of pass `name`, if it ran.
    pub fn pass(&self, name: &str) -> Option<&Summary> {
        self.passes.iter().find(|(n, _)| n == name).map(|(_, s)| s)
    }
}

/// The nearest-rank percentile `p` (1..=100) of `sorted` (ascending, not
/// empty): `sorted[⌈p·n/100⌉ − 1]`.
fn nearest_rank(sorted: &[f64], p: usize) -> f64 {
    let n = sorted.len();
    let rank = (p * n).div_ceil(100).clamp(1, n);
    sorted[rank - 1]
}

/// Median, p95, p99, max and mean of `values` (NaN ignored); `None` when no
/// value is left.
pub fn summarize(values: &[f64]) -> Option<Summary> {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| !x.is_nan()).collect();
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let count = v.len();
    Some(Summary {
        median: nearest_rank(&v, 50),
        p95: nearest_rank(&v, 95),
        p99: nearest_rank(&v, 99),
        max: v[count - 1],
        mean: v.iter().sum::<f64>() / count as f64,
        count,
    })
}

/// Pass names in first-seen order over `frames`.
pub fn pass_names(frames: &[FrameSample]) -> Vec<String> {
    let mut names: Vec<String> = Vec::new();
    for p in frames.iter().flat_map(|f| &f.passes) {
        if !names.contains(&p.name) {
            names.push(p.name.clone());
        }
    }
    names
}

/// GPU time of pass `name` in `frame`: the sum of its entries if the name
/// occurs more than once, `None` if it did not run.
pub fn pass_time(frame: &FrameSample, name: &str) -> Option<f64> {
    let mut it = frame.passes.iter().filter(|p| p.name == name).map(|p| p.gpu_ms).peekable();
    it.peek()?;
    Some(it.sum())
}

/// Summaries of `frames`: the frame time, the GPU total where frames have
/// one, each pass over the frames it ran in, and the stutter count.
pub fn run_summary(frames: &[FrameSample]) -> RunSummary {
    let frame_ms: Vec<f64> = frames.iter().map(|f| f.frame_ms).collect();
    let frame = summarize(&frame_ms).unwrap_or_default();
    let gpu: Vec<f64> = frames.iter().filter_map(|f| f.gpu_total_ms).collect();
    let passes = pass_names(frames)
        .into_iter()
        .filter_map(|name| {
            let t: Vec<f64> = frames.iter().filter_map(|f| pass_time(f, &name)).collect();
            summarize(&t).map(|s| (name, s))
        })
        .collect();
    let stutter_frames = if frame.count == 0 { 0 } else { frame_ms.iter().filter(|&&t| t > 2.0 * frame.median).count() };
    RunSummary { frame, gpu_total: summarize(&gpu), passes, stutter_frames }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    pub(crate) fn meta() -> ProfileMeta {
        ProfileMeta {
            device: "llvmpipe (LLVM 19.1.7, 256 bits)".into(),
            driver: "Mesa 25.0.7".into(),
            mesa_version: Some("25.0.7".into()),
            lp_num_threads: None,
            width: 1280,
            height: 720,
            scene: "builtin room".into(),
            features: vec!["reflections:local".into(), "msaa:1".into()],
            warmup: 30,
            frames: 4,
            timestamp_period_ns: 1.0,
            timestamps: true,
            os: None,
        }
    }

    pub(crate) fn frame(index: u64, frame_ms: f64, passes: &[(&str, f64)]) -> FrameSample {
        FrameSample {
            index,
            cpu_record_ms: 0.25,
            cpu_submit_ms: 0.125,
            cpu_wait_ms: frame_ms / 2.0,
            frame_ms,
            passes: passes.iter().map(|&(n, t)| PassTiming { name: n.into(), gpu_ms: t }).collect(),
            gpu_total_ms: Some(passes.iter().map(|p| p.1).sum()),
        }
    }

    #[test]
    fn nearest_rank_by_hand() {
        // 1..=10: p50 rank ⌈5⌉ = 5, p95 rank ⌈9.5⌉ = 10, p99 rank ⌈9.9⌉ = 10.
        let v: Vec<f64> = (1..=10).map(f64::from).collect();
        let s = summarize(&v).unwrap();
        assert_eq!((s.median, s.p95, s.p99, s.max, s.mean, s.count), (5.0, 10.0, 10.0, 10.0, 5.5, 10));
        // 1..=100 (shuffled): ranks 50, 95, 99 exactly.
        let mut w: Vec<f64> = (1..=100).map(f64::from).collect();
        w.reverse();
        w.swap(3, 70);
        let s = summarize(&w).unwrap();
        assert_eq!((s.median, s.p95, s.p99, s.max, s.mean), (50.0, 95.0, 99.0, 100.0, 50.5));
        // 1..=200: p99 rank ⌈198⌉ = 198, p95 rank 190.
        let s = summarize(&(1..=200).map(f64::from).collect::<Vec<_>>()).unwrap();
        assert_eq!((s.median, s.p95, s.p99), (100.0, 190.0, 198.0));
        // Even count: the lower middle value, not the average.
        let s = summarize(&[4.0, 1.0, 3.0, 2.0]).unwrap();
        assert_eq!((s.median, s.p95, s.max), (2.0, 4.0, 4.0));
        // One value is every percentile.
        let s = summarize(&[7.5]).unwrap();
        assert_eq!((s.median, s.p95, s.p99, s.max, s.mean, s.count), (7.5, 7.5, 7.5, 7.5, 7.5, 1));
    }

    #[test]
    fn nan_is_ignored_and_empty_is_none() {
        let s = summarize(&[f64::NAN, 3.0, 1.0, f64::NAN, 2.0]).unwrap();
        assert_eq!((s.median, s.max, s.mean, s.count), (2.0, 3.0, 2.0, 3));
        assert_eq!(summarize(&[]), None);
        assert_eq!(summarize(&[f64::NAN]), None);
    }

    #[test]
    fn run_summary_per_pass_in_first_seen_order_with_stutter() {
        let frames = vec![
            frame(0, 10.0, &[("forward", 4.0)]),
            frame(1, 11.0, &[("dynamic", 1.0), ("forward", 5.0)]),
            frame(2, 25.0, &[("forward", 6.0), ("dynamic", 3.0)]),
            frame(3, 9.0, &[("forward", 3.0), ("post", 0.5), ("post", 0.25)]),
        ];
        let s = run_summary(&frames);
        let names: Vec<&str> = s.passes.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(names, ["forward", "dynamic", "post"]);
        // frame_ms sorted 9, 10, 11, 25: median (rank 2) = 10; 25 > 20 is the one stutter.
        assert_eq!((s.frame.median, s.frame.p99, s.frame.max, s.frame.count), (10.0, 25.0, 25.0, 4));
        assert_eq!(s.stutter_frames, 1);
        let fwd = s.pass("forward").unwrap();
        assert_eq!((fwd.median, fwd.max, fwd.mean, fwd.count), (4.0, 6.0, 4.5, 4));
        // "dynamic" ran in two frames only.
        assert_eq!(s.pass("dynamic").unwrap().count, 2);
        // A name twice in one frame is summed.
        assert_eq!(s.pass("post").unwrap().median, 0.75);
        assert_eq!(s.gpu_total.unwrap().max, 9.0);
        assert!(s.pass("bake").is_none());
    }

    #[test]
    fn no_frames_and_no_timestamps() {
        let s = run_summary(&[]);
        assert_eq!((s.frame.count, s.stutter_frames, s.gpu_total, s.passes.len()), (0, 0, None, 0));
        let mut f = frame(0, 5.0, &[]);
        f.gpu_total_ms = None;
        let run = ProfileRun::new(meta(), vec![f]);
        assert_eq!(run.summary.gpu_total, None);
        assert_eq!(run.summary.frame.median, 5.0);
    }
}
