//! The sweep's frame-time axis: one renderer per frame-cost class, timed
//! interleaved.
//!
//! Why classes: the prefilter and its GGX sample count change only the
//! bake, not the frame's shader or resources, so configurations that differ
//! only in filter render the same frame; timing each on its own gave them
//! different numbers that were only the host's noise, and the Pareto front
//! was drawn on that noise. A class is what does change the frame: the
//! technique (its shader; local+dyn its extra passes) and the probe size (the
//! cube the frame samples).
//!
//! Why interleaved: this 2-core host's speed swings 2× over minutes, so
//! classes timed one after another (as the sweep did) compared the host at
//! different moments ("local 32" 46 ms, "local 128" 98 ms). As in
//! `refllab profile --suite` (`bench::suite`), every class's renderer stays
//! alive and the classes take turns of [`BURST`] frames, the order rotating
//! each round, so turns a fraction of a second apart see the same machine.
//! A frame's cost is its GPU time (timestamps around its passes, the dynamic
//! ones included) where the device has them, else its submit-to-submit
//! time: a turn of two frames with two in flight never waits on a fence,
//! so its submit-to-submit time is the CPU's recording only (4.3 ms against
//! 7.8 ms of GPU time at 320×180 on lavapipe).
//! Each class reports the median over all its turns' frames, the quartiles
//! of its per-turn medians (the spread a reader judges a difference by), and
//! the quartiles of its paired ratio to the reference class (the first
//! class in sweep order) turn by turn: a difference whose ratio quartiles
//! straddle 1 is noise.

use serde::{Deserialize, Serialize};

use super::{Config, Technique};
use crate::Error;
use crate::render::{FrameStats, frame_cost, median};
use crate::scene::Scene;
use crate::vk::ForwardRenderer;

/// Frames each class renders per turn.
pub const BURST: u32 = 2;

/// What decides a configuration's frame cost: technique and probe size.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct CostClass {
    pub technique: Technique,
    pub probe_size: u32,
}

impl CostClass {
    pub fn of(c: &Config) -> Self {
        CostClass { technique: c.technique, probe_size: c.probe_size }
    }

    /// e.g. `local 128`.
    pub fn label(&self) -> String {
        format!("{} {}", self.technique.name(), self.probe_size)
    }
}

/// For each configuration, the index of its class in the returned list of
/// distinct classes (in order of first appearance).
pub fn group(configs: &[Config]) -> (Vec<CostClass>, Vec<usize>) {
    let mut classes: Vec<CostClass> = Vec::new();
    let index = configs
        .iter()
        .map(|c| {
            let k = CostClass::of(c);
            classes.iter().position(|x| *x == k).unwrap_or_else(|| {
                classes.push(k);
                classes.len() - 1
            })
        })
        .collect();
    (classes, index)
}

/// How a class's frame time spread over the interleaved rounds (ms; the
/// ratio is to the reference class's turn of the same round).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FrameSpread {
    /// The class, e.g. `local 128`: rows with the same class share one renderer's frames.
    pub class: String,
    pub rounds: u32,
    /// Quartiles of the per-round medians.
    pub q1_ms: f64,
    pub q3_ms: f64,
    /// The class the ratio is against.
    pub reference: String,
    /// Quartiles of (this class's round median / the reference's), round by round.
    pub ratio_q1: f64,
    pub ratio_median: f64,
    pub ratio_q3: f64,
}

/// A class's timing: the pooled median frame ms, the median GPU ms where timed, and its spread.
#[derive(Clone, Debug, PartialEq)]
pub struct ClassTiming {
    pub frame_ms: f64,
    pub gpu_ms: Option<f64>,
    pub spread: FrameSpread,
}

/// The spread of each class from its per-round medians (`turns[class][round]`), against class 0.
pub fn spreads(classes: &[CostClass], turns: &[Vec<f64>]) -> Vec<FrameSpread> {
    let reference = classes.first().map(CostClass::label).unwrap_or_default();
    let base = turns.first().cloned().unwrap_or_default();
    classes
        .iter()
        .zip(turns)
        .map(|(c, t)| {
            let [q1, _, q3] = crate::bench::quartiles(t).unwrap_or([f64::NAN; 3]);
            let ratios: Vec<f64> = t.iter().zip(&base).filter(|(_, b)| **b > 0.0).map(|(a, b)| a / b).collect();
            let [r1, rm, r3] = crate::bench::quartiles(&ratios).unwrap_or([f64::NAN; 3]);
            FrameSpread {
                class: c.label(),
                rounds: t.len() as u32,
                q1_ms: q1,
                q3_ms: q3,
                reference: reference.clone(),
                ratio_q1: r1,
                ratio_median: rm,
                ratio_q3: r3,
            }
        })
        .collect()
}

/// Time `renderers` (one per class, in `classes`' order) interleaved: each
/// renders `warmup` frames (dropped), then `frames.div_ceil(BURST)` rounds
/// of a [`BURST`]-frame turn each, the order rotating by one each round.
pub fn time_interleaved(
    scene: &Scene,
    classes: &[CostClass],
    renderers: &mut [ForwardRenderer<'_>],
    warmup: u32,
    frames: u32,
) -> Result<Vec<ClassTiming>, Error> {
    let n = renderers.len();
    for r in renderers.iter_mut() {
        r.render_frames(scene, warmup)?;
    }
    let rounds = frames.div_ceil(BURST).max(1) as usize;
    let mut kept: Vec<Vec<FrameStats>> = vec![Vec::new(); n];
    let mut turns: Vec<Vec<f64>> = vec![Vec::with_capacity(rounds); n];
    for round in 0..rounds {
        for j in 0..n {
            let k = (round + j) % n;
            let stats = renderers[k].render_frames(scene, BURST)?;
            turns[k].push(median(&stats.iter().map(frame_cost).collect::<Vec<_>>()).unwrap_or(f64::NAN));
            kept[k].extend(stats);
        }
    }
    Ok(kept
        .iter()
        .zip(spreads(classes, &turns))
        .map(|(stats, spread)| ClassTiming {
            frame_ms: median(&stats.iter().map(frame_cost).collect::<Vec<_>>()).unwrap_or(0.0),
            gpu_ms: median(&stats.iter().filter_map(|f| f.gpu_ms).collect::<Vec<_>>()),
            spread,
        })
        .collect())
}
