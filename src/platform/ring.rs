//! The viewer's record of its last frames, which `P` summarises.
//!
//! Why a ring of numbered frames: a frame's GPU time is known only when its
//! slot comes round again (two frames later), so it is filled in by number
//! into a frame already recorded; and `P` must describe the recent past,
//! not the whole session, so the ring keeps exactly [`SUMMARY_FRAMES`].

use std::collections::VecDeque;

use crate::profile::stats::summarize;
use crate::render::FrameStats;

/// Frames the `P` summary covers.
pub const SUMMARY_FRAMES: usize = 300;

#[derive(Debug, Default)]
pub struct FrameRing {
    frames: VecDeque<(u64, FrameStats)>,
}

impl FrameRing {
    /// Record frame `n`, dropping the oldest beyond [`SUMMARY_FRAMES`].
    pub fn push(&mut self, n: u64, st: FrameStats) {
        if self.frames.len() == SUMMARY_FRAMES {
            self.frames.pop_front();
        }
        self.frames.push_back((n, st));
    }

    /// Frame `n`'s GPU time arrived (its slot was reused); ignored once it left the ring.
    pub fn set_gpu(&mut self, n: u64, gpu_ms: f64) {
        if let Some((_, st)) = self.frames.iter_mut().find(|(m, _)| *m == n) {
            st.gpu_ms = Some(gpu_ms);
            st.passes = vec![("forward".into(), gpu_ms)];
        }
    }

    pub fn len(&self) -> usize {
        self.frames.len()
    }

    pub fn is_empty(&self) -> bool {
        self.frames.is_empty()
    }

    /// Median frame time of the last `n` frames (the title bar's number).
    pub fn recent_median_ms(&self, n: usize) -> f64 {
        let recent: Vec<f64> = self.frames.iter().rev().take(n).map(|(_, s)| s.frame_ms).collect();
        summarize(&recent).map_or(0.0, |s| s.median)
    }

    /// The profiler's summary of the frames held (what `P` prints).
    pub fn summary(&self) -> String {
        summary_text(self.frames.iter().map(|(_, s)| s))
    }
}

/// Median, p95, p99 and max of frame and GPU times, and stutters (> 2× median).
pub fn summary_text<'a>(frames: impl Iterator<Item = &'a FrameStats>) -> String {
    let frames: Vec<&FrameStats> = frames.collect();
    let frame_ms: Vec<f64> = frames.iter().map(|f| f.frame_ms).filter(|&v| v > 0.0).collect();
    let gpu: Vec<f64> = frames.iter().filter_map(|f| f.gpu_ms).collect();
    let line = |name: &str, v: &[f64]| match summarize(v) {
        Some(s) => {
            format!("{name:>6}: median {:.2} ms, p95 {:.2}, p99 {:.2}, max {:.2} ({} frames)", s.median, s.p95, s.p99, s.max, s.count)
        }
        None => format!("{name:>6}: n/a"),
    };
    let stutters = summarize(&frame_ms).map_or(0, |s| frame_ms.iter().filter(|&&v| v > 2.0 * s.median).count());
    format!(
        "last {} frames\n{}\n{}\nstutter frames (over 2× the median): {stutters}",
        frames.len(),
        line("frame", &frame_ms),
        line("gpu", &gpu)
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(ms: f64) -> FrameStats {
        FrameStats { frame_ms: ms, ..FrameStats::default() }
    }

    #[test]
    fn the_summary_covers_exactly_the_last_300_frames() {
        let mut ring = FrameRing::default();
        // 100 slow frames (50 ms) that must fall out, then 300 of 10 ms with 4 stutters of 40 ms
        // (frames 150, 225, 300, 375): p99 is rank 297 of 300, the first of them.
        for n in 0..100 {
            ring.push(n, frame(50.0));
        }
        for n in 100..400 {
            ring.push(n, frame(if n % 75 == 0 { 40.0 } else { 10.0 }));
        }
        assert_eq!(ring.len(), SUMMARY_FRAMES);
        let s = ring.summary();
        assert!(s.starts_with("last 300 frames\n"), "{s}");
        assert!(s.contains(" frame: median 10.00 ms, p95 10.00, p99 40.00, max 40.00 (300 frames)"), "{s}");
        assert!(s.contains("   gpu: n/a"), "no GPU time arrived yet: {s}");
        assert!(s.ends_with("stutter frames (over 2× the median): 4"), "{s}");
        assert_eq!(ring.recent_median_ms(30), 10.0);
    }

    #[test]
    fn gpu_times_arrive_by_frame_number_and_late_ones_are_dropped() {
        let mut ring = FrameRing::default();
        for n in 0..SUMMARY_FRAMES as u64 + 2 {
            ring.push(n, frame(16.0));
        }
        ring.set_gpu(1, 99.0); // frames 0 and 1 already left the ring: nothing to fill
        ring.set_gpu(301, 4.0);
        ring.set_gpu(300, 6.0);
        let s = ring.summary();
        assert!(s.contains("   gpu: median 4.00 ms, p95 6.00, p99 6.00, max 6.00 (2 frames)"), "{s}");
        assert!(FrameRing::default().is_empty());
        assert!(FrameRing::default().summary().contains(" frame: n/a"));
    }
}
