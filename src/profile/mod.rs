//! Frame-time profiling: the pure, GPU-free half of `refllab profile`.
//!
//! The Vulkan side (timestamp queries at pass boundaries, CPU timers around
//! recording, submit and the fence wait) produces one [`FrameSample`] per
//! frame; everything here turns those numbers into something a person can
//! act on, and never touches the GPU, so all of it is unit-tested on plain
//! data:
//!
//! - [`stats`]: the data model and its summaries. Percentiles are
//!   **nearest-rank** (always a value that was measured, never an
//!   interpolation between two frames), which is what "p99 under 1.5× the
//!   median" should be judged on: a p99 that no frame had would be a number
//!   of our making, not the device's.
//! - [`report`]: the text table, JSON (every frame plus the summary, so a run
//!   can be re-summarised or compared later), CSV, the benchmark-suite table,
//!   `--compare`, and [`report::write_atomic`]: files are written to a
//!   temporary file in the same directory, fsynced and renamed, so a run
//!   interrupted by Ctrl-C (or a crash, or a full disk) leaves either the
//!   previous file or the complete new one, never half a JSON that a later
//!   `--compare` would choke on.
//! - [`plot`]: a PNG with frame time per frame (per-pass GPU stacks under the
//!   frame-time line) next to the frame-time distribution. Text is drawn from
//!   an embedded 8×8 bitmap font, so it needs no system fonts.
//! - [`bandwidth`]: the tiler bandwidth model computed from the render-pass
//!   descriptions in [`crate::passes::desc`]. It is an *estimate* for
//!   Mali-class tilers, which we cannot measure here, and is labelled as one.

pub mod bandwidth;
pub mod plot;
pub mod report;
pub mod stats;
pub mod suite;

pub use bandwidth::BandwidthEstimate;
pub use report::ReportError;
pub use stats::{FrameSample, PassTiming, ProfileMeta, ProfileRun, RunSummary, Summary};
pub use suite::{BakeFrame, PairedCorrection, SuiteMeta, SuiteResult, SuiteRow, print_suite};
