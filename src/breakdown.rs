//! `refllab profile --breakdown`: where a frame's milliseconds go, per
//! shader variant, measured rather than guessed.
//!
//! Why leave-one-out: timestamps sit only at render-pass boundaries (one
//! inside a pass splits a tiler's binning, and flushes lavapipe), so a pass's
//! draws cannot be timed one by one. Instead the frame is rendered again
//! with each variant's draws removed, and the variant's cost is what the
//! frame loses: its marginal cost in this frame, early depth rejection and
//! overdraw included. The deltas need not add up to the frame; the
//! remainder (`the rest`) is what no single variant owns: the clear, the
//! store, binning, and fragments that another variant's removal uncovers.
//! The empty frame gives the fixed cost: the whole frame's renderer with no
//! draw recorded, so every pass still runs in the frame's own shape
//! (`ForwardRenderer::render_frames_without_draws`). A scene emptied of its
//! instances is not that frame: it has no dynamic passes, and it takes the
//! two-subpass shape, whose tone-map triangle shades every pixel (an
//! earlier version measured that, and its "empty pass" read 0.8 floors at
//! 720p for what is a clear and a store). For the same reason a group that
//! holds every draw (the peer room has one variant) is measured against the
//! empty frame, not against a scene without it: that scene is empty.
//!
//! Every configuration lives in one process and they take turns of a few
//! frames, rotating the order each round, as the suite does: a shared
//! host's speed drifts 2× over seconds, and turns a fraction of a second
//! apart see the same machine. The probes are resolved once from the whole
//! scene and kept for every filtered copy, so removing the walls does not
//! move the probe's box.

use std::collections::BTreeMap;

use crate::Error;
use crate::passes::forward::{AlphaKey, PipelineKey, draw_list};
use crate::passes::keys::Slot;
use crate::render::{FrameStats, RenderSettings, frame_cost, median};
use crate::scene::Scene;
use crate::vk::{Context, ForwardRenderer};

/// Frames each configuration renders per turn.
const BURST: u32 = 2;

/// One variant group: draws that share a shader variant's material part.
#[derive(Clone, Debug, PartialEq)]
pub struct VariantCost {
    /// The variant, e.g. `base opaque` or `base+normal opaque 2-sided`.
    pub variant: String,
    /// Instances drawn with it.
    pub draws: usize,
    /// A few of their node names.
    pub nodes: Vec<String>,
    /// Median frame cost with these draws minus without them (ms).
    pub ms: f64,
    /// Fragments shaded per frame pixel that leave with them (None without
    /// pipeline statistics).
    pub fragments_per_pixel: Option<f64>,
}

/// The whole breakdown at one size and setting.
#[derive(Clone, Debug, PartialEq)]
pub struct Breakdown {
    pub width: u32,
    pub height: u32,
    /// Median frame cost of the floor (one full-screen textured pass).
    pub floor_ms: f64,
    /// Median frame cost of the whole frame.
    pub frame_ms: f64,
    /// Median frame cost with nothing drawn: the pass's fixed cost.
    pub empty_ms: f64,
    /// Per pass of the whole frame: (name, median GPU ms).
    pub passes: Vec<(String, f64)>,
    /// Fragment-shader invocations per pixel in the whole frame (on
    /// lavapipe, counted before the depth test: the depth complexity).
    pub overdraw: Option<f64>,
    /// Fragments per pixel that passed the depth test (precise occlusion
    /// query): what an early-depth device shades.
    pub shaded: Option<f64>,
    pub variants: Vec<VariantCost>,
}

impl Breakdown {
    /// What no variant owns: the frame minus the empty frame minus the deltas.
    pub fn rest_ms(&self) -> f64 {
        self.frame_ms - self.empty_ms - self.variants.iter().map(|v| v.ms).sum::<f64>()
    }

    /// A table for the terminal (and the README).
    pub fn table(&self) -> String {
        let pct = |ms: f64| 100.0 * ms / self.frame_ms;
        let mut s = format!(
            "breakdown at {}x{}: frame {:.2} ms = {:.1}x the floor ({:.2} ms); overdraw {}; past the depth test {}\n",
            self.width,
            self.height,
            self.frame_ms,
            self.frame_ms / self.floor_ms,
            self.floor_ms,
            self.overdraw.map(|o| format!("{o:.2} fragments/pixel")).unwrap_or_else(|| "n/a".into()),
            self.shaded.map(|o| format!("{o:.2} fragments/pixel")).unwrap_or_else(|| "n/a".into())
        );
        for (name, ms) in &self.passes {
            s += &format!("pass {name}: {ms:.2} ms\n");
        }
        s += "| part | draws | ms | share | x floor | fragments/pixel | nodes |\n|---|---|---|---|---|---|---|\n";
        let row = |name: &str, draws: String, ms: f64, frags: Option<f64>, nodes: &str| {
            format!(
                "| {name} | {draws} | {ms:.2} | {:.1}% | {:.2} | {} | {nodes} |\n",
                pct(ms),
                ms / self.floor_ms,
                frags.map(|f| format!("{f:.2}")).unwrap_or_else(|| "n/a".into())
            )
        };
        s += &row("empty pass (clear, store, submit)", "0".into(), self.empty_ms, None, "");
        for v in &self.variants {
            s += &row(&v.variant, v.draws.to_string(), v.ms, v.fragments_per_pixel, &v.nodes.join(", "));
        }
        s += &row("the rest (shared, uncovered)", "".into(), self.rest_ms(), None, "");
        s
    }
}

/// The material part of a draw's key, as a readable name.
pub fn variant_name(key: &PipelineKey) -> String {
    let slots = [
        (Slot::BaseColor, "base"),
        (Slot::MetalRough, "mr"),
        (Slot::Normal, "normal"),
        (Slot::Occlusion, "ao"),
        (Slot::Emissive, "emissive"),
    ];
    let tex: Vec<&str> = slots.iter().filter(|(s, _)| key.textures & (1 << *s as u8) != 0).map(|(_, n)| *n).collect();
    let mut name = if tex.is_empty() { "untextured".to_string() } else { tex.join("+") };
    name += match key.alpha {
        AlphaKey::Opaque => " opaque",
        AlphaKey::Mask => " mask",
        AlphaKey::Blend => " blend",
    };
    if key.vertex_colors {
        name += " vcol";
    }
    if key.double_sided {
        name += " 2-sided";
    }
    name
}

/// Instance indices per variant name, in name order.
pub fn variant_groups(scene: &Scene) -> BTreeMap<String, Vec<usize>> {
    let mut groups: BTreeMap<String, Vec<usize>> = BTreeMap::new();
    for d in draw_list(scene, 0.0, &|_, _| false) {
        groups.entry(variant_name(&d.key)).or_default().push(d.instance);
    }
    groups
}

/// `scene` without the instances in `drop`, its probes fixed to the whole
/// scene's (so the probe box does not move with the removed geometry).
fn without(scene: &Scene, drop: &[usize]) -> Scene {
    let mut s = scene.clone();
    s.probes = crate::reflect::resolve_probes(&scene.probes, scene.static_bounds());
    s.instances = scene.instances.iter().enumerate().filter(|(i, _)| !drop.contains(i)).map(|(_, inst)| inst.clone()).collect();
    s
}

/// Measure the breakdown: `warmup` frames each, then `frames` frames each
/// in interleaved turns.
pub fn breakdown(ctx: &Context, scene: &Scene, settings: &RenderSettings, warmup: u32, frames: u32) -> Result<Breakdown, Error> {
    let (w, h) = (settings.width, settings.height);
    let groups: Vec<(String, Vec<usize>)> = variant_groups(scene).into_iter().collect();
    let draws = groups.iter().map(|(_, g)| g.len()).sum::<usize>();
    // Scene 0 is the whole frame, 1.. one per group without that group,
    // except a group of every draw, whose frame without it is the empty one
    // (configuration 1 below). `without_config[i]`: group i's configuration.
    let mut scenes = vec![without(scene, &[])];
    let mut without_config = Vec::with_capacity(groups.len());
    for (_, g) in &groups {
        if g.len() < draws {
            scenes.push(without(scene, g));
            without_config.push(scenes.len());
        } else {
            without_config.push(1);
        }
    }
    let warm = RenderSettings { frames: warmup.max(1), ..settings.clone() };
    let mut renderers = Vec::with_capacity(scenes.len());
    for s in &scenes {
        let mut r = ForwardRenderer::new(ctx, s, &warm)?;
        r.render(s)?;
        renderers.push(r);
    }
    let mut floor = crate::bench::warm_floor(ctx, w, h, warmup)?;
    // Configuration 0 is the whole frame, 1 its renderer without draws (the
    // empty frame), 2.. scene 1.. (one per group that leaves a draw), and
    // the last the floor, which takes its turns with the rest.
    let configs = scenes.len() + 2;
    let mut kept: Vec<Vec<FrameStats>> = vec![Vec::new(); configs];
    for round in 0..frames.div_ceil(BURST).max(1) as usize {
        for j in 0..configs {
            let k = (round + j) % configs;
            let stats = match k {
                0 => renderers[0].render_frames(&scenes[0], BURST)?,
                1 => renderers[0].render_frames_without_draws(&scenes[0], BURST)?,
                _ if k == configs - 1 => floor.render_frames(BURST)?,
                _ => renderers[k - 1].render_frames(&scenes[k - 1], BURST)?,
            };
            kept[k].extend(stats);
        }
    }
    drop(floor);
    let med = |stats: &[FrameStats]| median(&stats.iter().map(frame_cost).collect::<Vec<_>>()).unwrap_or(f64::NAN);
    let floor_ms = med(&kept[configs - 1]);
    let frags =
        |stats: &[FrameStats]| median(&stats.iter().filter_map(|f| f.fragments).map(|n| n as f64 / f64::from(w * h)).collect::<Vec<_>>());
    let frame_ms = med(&kept[0]);
    let overdraw = frags(&kept[0]);
    let shaded = crate::bench::shaded(&kept[0], w, h, settings.msaa);
    let mut names: Vec<String> = kept[0].iter().flat_map(|f| f.passes.iter().map(|(n, _)| n.clone())).collect();
    names.dedup();
    names.sort();
    names.dedup();
    let passes = names
        .into_iter()
        .map(|n| {
            let v: Vec<f64> = kept[0].iter().flat_map(|f| f.passes.iter().filter(|(p, _)| *p == n).map(|(_, ms)| *ms)).collect();
            let m = median(&v).unwrap_or(f64::NAN);
            (n, m)
        })
        .collect();
    let variants = groups
        .iter()
        .zip(without_config.iter().map(|&k| &kept[k]))
        .map(|((variant, g), stats)| VariantCost {
            variant: variant.clone(),
            draws: g.len(),
            nodes: g.iter().take(4).map(|&i| scene.instances[i].node.clone()).collect(),
            ms: frame_ms - med(stats),
            fragments_per_pixel: overdraw.zip(frags(stats)).map(|(a, b)| a - b),
        })
        .collect();
    Ok(Breakdown { width: w, height: h, floor_ms, frame_ms, empty_ms: med(&kept[1]), passes, overdraw, shaded, variants })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_builtin_room_splits_into_named_variants_covering_every_draw() {
        let s = crate::scene::builtin::room();
        let groups = variant_groups(&s);
        let n: usize = groups.values().map(Vec::len).sum();
        assert_eq!(n, draw_list(&s, 0.0, &|_, _| false).len());
        assert!(groups.len() >= 2, "{groups:?}");
        // The brick walls carry a normal map, the window an emissive texture.
        assert!(groups.keys().any(|k| k.contains("normal")), "{:?}", groups.keys());
        assert!(groups.keys().any(|k| k.contains("emissive")), "{:?}", groups.keys());
    }

    #[test]
    fn removing_a_group_keeps_the_probes_of_the_whole_scene() {
        let s = crate::scene::builtin::room();
        let all: Vec<usize> = (0..s.instances.len()).collect();
        let empty = without(&s, &all);
        assert!(empty.instances.is_empty());
        assert_eq!(empty.probes, crate::reflect::resolve_probes(&s.probes, s.static_bounds()));
    }

    #[test]
    fn the_rest_is_what_no_variant_owns() {
        let v = |ms| VariantCost { variant: "x".into(), draws: 1, nodes: vec![], ms, fragments_per_pixel: None };
        let b = Breakdown {
            width: 4,
            height: 4,
            floor_ms: 1.0,
            frame_ms: 10.0,
            empty_ms: 2.0,
            passes: vec![],
            overdraw: None,
            shaded: None,
            variants: vec![v(3.0), v(4.0)],
        };
        assert!((b.rest_ms() - 1.0).abs() < 1e-12);
        assert!(b.table().contains("| the rest (shared, uncovered) |  | 1.00 | 10.0% | 1.00 |"), "{}", b.table());
    }
}
