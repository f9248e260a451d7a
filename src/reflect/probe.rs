//! Reflection probes: where they come from (glTF node extras, or a default
//! one around the static geometry), how they are validated, and how a
//! shading point picks and blends them.
//!
//! # Declaring a probe
//!
//! A glTF node declares a probe with exactly these extras (Blender writes an
//! object's custom properties there):
//!
//! ```json
//! "extras": {"refllab": {"probe": {"box_min": [x, y, z], "box_max": [x, y, z], "size": 256}}}
//! ```
//!
//! The box corners are in world space (stored relative to the scene's
//! anchor, subtracted in f64: `Scene::anchor_for`), in glTF's frame (+Y up: Blender's
//! exporter converts node transforms to Y-up but not custom property
//! values, so author them Y-up). `size` (optional) is the cube face size,
//! a power of two in [`MIN_SIZE`]..=[`MAX_SIZE`]; without it the renderer's
//! `--probe-size` applies. The node's world translation is the capture
//! position. A zero-volume or inverted box (compared after rounding to
//! f32), a corner beyond ±[`MAX_BOX_COORDINATE`], a malformed field or a bad
//! size refuses the file with an error naming the node (`/nodes/3: probe box is
//! inverted (box_min.x 2 > box_max.x 1)`). A capture position outside its
//! box is clamped into it, with a warning. Other keys in the probe object
//! are warned about (a typo like `boxmin` should not pass silently).
//!
//! # The default probe
//!
//! With no probe in the file, [`resolve_probes`] places one at the centre of
//! the static geometry's bounds, with those bounds as its box. Degenerate
//! bounds (a single flat quad has zero height) are inflated: every extent is
//! raised to at least `max(FLAT_REL × largest extent, 16 × f32::EPSILON ×
//! the coordinates' magnitude)`, i.e. 1/1000 of the scene size,
//! symmetrically about the centre, so the box has volume and its faces are
//! distinct f32 values (16 to 32 ulps apart) even at 1e5 from the origin
//! (0.19 units there). Point-like bounds get a 1-unit box;
//! a scene without static geometry gets the box [−1, 1]³ at the origin.
//!
//! # Influence and blending
//!
//! A probe's influence at a point is 1 inside and on its box and falls
//! linearly to 0 at its blend distance outside it (Chebyshev distance, so
//! the influence volume is the box grown by the blend distance). The fade
//! is *outside* the box because the box is also the projection proxy: the
//! default probe's box is the static bounds, so floors and walls lie exactly
//! on its faces and must get full weight. Inside the fade band the probe is
//! sampled uncorrected (the box projection's outside rule), fading out.
//!
//! The blend distance is [`BLEND_FRACTION`] (10%) of the box's smallest
//! extent (0.4 m for a 10 × 4 × 10 m room): proportional to the probe so it
//! scales with the scene's units, and to the thinnest side so a flat probe
//! does not leak far above itself.
//!
//! Where influences overlap, the two most *specific* probes (smallest box
//! volume first, then lowest index; an order that does not depend on the
//! point) are composited like layers, the specific one over the broader
//! one: `w1 = f1`, `w2 = (1 − f1)·f2`, and the leftover
//! `(1 − f1)(1 − f2)` goes to the distant environment. The weights sum to 1,
//! and they are continuous in the point wherever at most two probes have
//! influence (a nested probe fades in over the room's, and two boxes that
//! share a face hand over across the smaller one's blend band). Where three
//! or more overlap, dropping the third is a discontinuity; authors should
//! avoid triple overlaps. [`probe_for_bounds`] picks the single probe a
//! primitive uses: the most specific one whose box contains its bounds, a
//! tie going to the box the primitive faces.
//!
//! # Openings between probes (the doorway defect, issue 10)
//!
//! Two rooms of one size share a wall with a doorway; each room's probe box
//! is exactly its room. The floor of room A in front of the door reflected
//! black where the ray tracer shows room B's far wall and ceiling through the
//! door. What each suspect turned out to be:
//!
//! - **Which probe a floor uses.** Room A's floor lies in box A (its bounds
//!   touch box B only at x = 0), so it took A, correctly. The dividing wall's
//!   two faces lie on *both* boxes, a tie in specificity that went to the
//!   lower index, so room B's side reflected room A. Ties now go to the box
//!   the surface faces ([`probe_for_bounds`]).
//! - **The blend.** Inside its own box a primary probe has influence 1, so a
//!   neighbour never takes weight there; outside every box the leftover goes
//!   to the sky, but a closed scene has no point outside every box. The
//!   pair's composite order was wrong, though: the primary went first even
//!   when the other probe was more specific, so a probe nested in a room's box
//!   never showed on a floor that lay in the room's box. Pairs are now
//!   ordered by specificity ([`probe_pairs`]), as [`probe_weights`] says.
//! - **The bake sees through the opening**, as it should: it draws all static
//!   geometry.
//! - **Metal inside a bake.** The first bake pass draws with reflections off,
//!   so room B's mirror floor, lit only by emission it cannot reflect yet, is
//!   black in probe A's cube. The box projection maps every ray that leaves
//!   box A through the doorway onto the doorway plane and looks it up from
//!   A's capture: that direction, through the door, meets room B's floor. So
//!   the strip reflected a black floor instead of the wall the ray meets.
//!
//! Two changes fix it, each for its own half of the error. **Bake bounces**
//! (`--bake-bounces`, Unity's "Reflection Bounces"): each probe is baked
//! again with the previous bounce's cubes as its environment, so metals in
//! the bake reflect; it turns the black into room B's floor reflecting room
//! B. That is still the wrong place: the lookup from A's capture through the
//! door sees B's floor, while the reflected ray goes on to B's far wall. So
//! **lookups continue through openings**: the bake marks what a probe sees
//! beyond its own box (alpha 2 instead of 1: an opening, a doorway or a
//! window), and where a ray leaves its box through a face it shares with the
//! other probe of its pair and the texel saw beyond the box, the shader
//! continues the ray in that probe, box-projected from the exit point
//! (`probe_continues`). For the doorway that is exact up to the texels: the
//! union of the two boxes is the scene. Measured on tests/data/doorway.gltf
//! against an f64 ray tracer (tests/integration/doorway.rs): the strip in front of the
//! door agrees on 99.7% of pixels (before: 0% with neither change, 41% with
//! bounces alone, both from an earlier camera of the same scene), the
//! floors on 99.9% and 100%, with no dark pixel; the chrome sphere, whose
//! lower half reflects the floor, agrees on 66% with no bounce and 88% with
//! one (338 dark pixels against 17), which is why the default is one bounce.
//! A wall on the shared face is seen inside the box (alpha 1), so a solid
//! part of the dividing wall is never continued.

use glam::{Mat4, Vec3};
use serde_json::Value;

use super::box_projection::{box_tolerance, relative_box};
use crate::scene::{Aabb, SceneError, SceneWarning};

/// Smallest cube face size a probe may ask for.
pub const MIN_SIZE: u32 = 16;
/// Largest cube face size a probe may ask for (the device limit is checked
/// when the cube is made).
pub const MAX_SIZE: u32 = 4096;
/// Face size when neither the probe nor the command line gives one.
pub const DEFAULT_SIZE: u32 = 256;
/// Blend distance as a fraction of a box's smallest extent.
pub const BLEND_FRACTION: f32 = 0.1;
/// Largest box corner coordinate magnitude (1e18, as the loader's
/// `MAX_COORDINATE`): keeps every extent below the box projection's 1.8e19
/// limit (`extent / EPS` finite).
pub const MAX_BOX_COORDINATE: f32 = 1e18;
/// Degenerate default bounds are inflated to at least this fraction of the
/// largest extent on every axis.
pub const FLAT_REL: f32 = 1e-3;

/// The smallest extent a default probe box gets on any axis (world units).
pub const MIN_EXTENT: f32 = 1e-6;

/// One reflection probe: a capture position and its box, in the scene's
/// space (world space relative to `Scene::anchor`).
#[derive(Clone, Debug, PartialEq)]
pub struct Probe {
    /// The declaring node (`/nodes/3`), or `None` for the default probe.
    pub node: Option<String>,
    /// Where the cube is rendered from; inside `bounds` (clamped at load).
    pub capture: Vec3,
    /// The projection box and influence core; `min < max` on every axis.
    pub bounds: Aabb,
    /// Cube face size from the file; `None`: use `--probe-size`.
    pub size: Option<u32>,
    /// Width of the influence fade outside the box (> 0).
    pub blend_distance: f32,
}

/// What a shader needs per probe, computed as [`super::box_project`] computes
/// it, so `box_project_rel` on the GPU with these equals `box_project` here.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ProbeShaderParams {
    pub capture: Vec3,
    /// `bounds.min − capture`.
    pub box_min_rel: Vec3,
    /// `bounds.max − capture`.
    pub box_max_rel: Vec3,
    /// `box_tolerance(bounds.min, bounds.max)`, per axis.
    pub tolerance: Vec3,
    pub blend_distance: f32,
}

impl Probe {
    /// A probe with the default blend distance for its box.
    pub fn new(node: Option<String>, capture: Vec3, bounds: Aabb, size: Option<u32>) -> Self {
        Self { node, capture, bounds, size, blend_distance: default_blend_distance(bounds) }
    }

    /// Box volume in f64 (a 1e15-unit box overflows f32), for specificity.
    pub fn volume(&self) -> f64 {
        let e = self.bounds.extent();
        f64::from(e.x) * f64::from(e.y) * f64::from(e.z)
    }

    /// The face size to bake: the probe's own, else `cli_size`.
    pub fn size_or(&self, cli_size: u32) -> u32 {
        self.size.unwrap_or(cli_size)
    }

    pub fn shader_params(&self) -> ProbeShaderParams {
        let (box_min_rel, box_max_rel) = relative_box(self.bounds.min, self.bounds.max, self.capture);
        ProbeShaderParams {
            capture: self.capture,
            box_min_rel,
            box_max_rel,
            tolerance: box_tolerance(self.bounds.min, self.bounds.max),
            blend_distance: self.blend_distance,
        }
    }

    /// This probe's influence at `p` (see the module docs).
    pub fn influence(&self, p: Vec3) -> f32 {
        probe_influence(p, self.bounds.min, self.bounds.max, self.blend_distance)
    }
}

/// [`BLEND_FRACTION`] of the smallest extent, never zero for a box with volume.
pub fn default_blend_distance(bounds: Aabb) -> f32 {
    let e = bounds.extent();
    let d = BLEND_FRACTION * e.x.min(e.y.min(e.z));
    if d.is_finite() && d > 0.0 { d } else { f32::MIN_POSITIVE }
}

/// Whether `size` is an acceptable cube face size (for `--probe-size` too).
pub fn check_size(size: u32) -> Result<(), String> {
    if !size.is_power_of_two() || !(MIN_SIZE..=MAX_SIZE).contains(&size) {
        return Err(format!("probe size {size} must be a power of two from {MIN_SIZE} to {MAX_SIZE}"));
    }
    Ok(())
}

/// The probe declared by a node's extras, if any.
///
/// `extras` is the node's raw `extras` JSON text, `node` its pointer
/// (`/nodes/3`), `file` the scene file (for errors), `world` its world
/// matrix (the capture position is its translation). Extras without
/// `refllab.probe` give `Ok(None)`; a probe that is there but wrong is an
/// error naming the node.
pub fn probe_from_extras(
    extras: &str,
    node: &str,
    file: &str,
    world: Mat4,
    anchor: glam::DVec3,
    warnings: &mut Vec<SceneWarning>,
) -> Result<Option<Probe>, SceneError> {
    let Ok(value) = serde_json::from_str::<Value>(extras) else {
        return Ok(None);
    };
    let Some(probe) = value.get("refllab").and_then(|r| r.get("probe")) else {
        return Ok(None);
    };
    let ptr = format!("{node}/extras/refllab/probe");
    let err = |at: &str, problem: String| SceneError::invalid(file, at, problem);
    let Some(obj) = probe.as_object() else {
        return Err(err(&ptr, format!("probe must be an object with box_min and box_max, found {probe}")));
    };
    for key in obj.keys().filter(|k| !matches!(k.as_str(), "box_min" | "box_max" | "size")) {
        warn(warnings, file, &format!("{ptr}/{key}"), format!("unknown probe property {key:?} is ignored (known: box_min, box_max, size)"));
    }
    let corner = |name: &str| -> Result<Vec3, SceneError> {
        let at = format!("{ptr}/{name}");
        let v = obj.get(name).ok_or_else(|| err(&ptr, format!("probe has no {name} (expected [x, y, z] in world space)")))?;
        let arr = v.as_array().filter(|a| a.len() == 3).ok_or_else(|| err(&at, format!("{name} must be [x, y, z], found {v}")))?;
        let mut out = [0.0f32; 3];
        for (i, c) in arr.iter().enumerate() {
            let x = c.as_f64().ok_or_else(|| err(&at, format!("{name}[{i}] must be a number, found {c}")))?;
            if !((x as f32).is_finite() && (x as f32).abs() <= MAX_BOX_COORDINATE) {
                return Err(err(&at, format!("{name}[{i}] = {c} is beyond ±{MAX_BOX_COORDINATE:e}")));
            }
            // Relative to the scene's anchor (`Scene::anchor_for`), in f64.
            out[i] = (x - anchor[i]) as f32;
        }
        Ok(Vec3::from(out))
    };
    let (min, max) = (corner("box_min")?, corner("box_max")?);
    check_box(min, max).map_err(|problem| err(node, problem))?;
    let size = match obj.get("size") {
        None => None,
        Some(v) => {
            let at = format!("{ptr}/size");
            let n = v
                .as_u64()
                .or_else(|| v.as_f64().filter(|f| f.fract() == 0.0 && *f >= 0.0 && *f <= f64::from(u32::MAX)).map(|f| f as u64))
                .and_then(|n| u32::try_from(n).ok())
                .ok_or_else(|| err(&at, format!("size must be a whole number, found {v}")))?;
            check_size(n).map_err(|problem| err(&at, problem))?;
            Some(n)
        }
    };
    let bounds = Aabb { min, max };
    let translation = world.w_axis.truncate();
    let capture = translation.clamp(min, max);
    if capture != translation {
        warn(warnings, file, node, format!("probe capture position {translation} is outside its box {min}..{max}; clamped to {capture}"));
    }
    Ok(Some(Probe::new(Some(node.to_string()), capture, bounds, size)))
}

/// `Ok` when `min < max` on every axis; else what is wrong, naming the axis.
pub fn check_box(min: Vec3, max: Vec3) -> Result<(), String> {
    for (axis, (a, b)) in ["x", "y", "z"].iter().zip(min.to_array().into_iter().zip(max.to_array())) {
        if a > b {
            return Err(format!("probe box is inverted (box_min.{axis} {a} > box_max.{axis} {b})"));
        }
        if a == b {
            return Err(format!("probe box has zero volume (box_min.{axis} {a} = box_max.{axis} {b})"));
        }
    }
    Ok(())
}

/// The default probe for a scene without one: centred on the static bounds,
/// with them (inflated where degenerate, see the module docs) as its box.
pub fn default_probe(static_bounds: Aabb) -> Probe {
    let b = static_bounds;
    if b.is_empty() || !b.min.is_finite() || !b.max.is_finite() {
        return Probe::new(None, Vec3::ZERO, Aabb { min: Vec3::splat(-1.0), max: Vec3::splat(1.0) }, None);
    }
    let centre = b.center();
    let ext = b.extent();
    let largest = ext.max_element();
    let mag = b.min.abs().max(b.max.abs()).max_element();
    let ulps = 16.0 * f32::EPSILON * mag;
    // An absolute floor too: for denormal-sized geometry both relative terms
    // underflow to 0 and the box would have no volume.
    let floor = if largest > 0.0 { (FLAT_REL * largest).max(ulps).max(MIN_EXTENT) } else { ulps.max(1.0) };
    let half = ext.max(Vec3::splat(floor)) * 0.5;
    let (mut min, mut max) = (b.min, b.max);
    for i in 0..3 {
        if ext[i] < floor {
            min[i] = centre[i] - half[i];
            max[i] = centre[i] + half[i];
        }
    }
    Probe::new(None, centre, Aabb { min, max }, None)
}

/// The probes to bake: the declared ones, or else the default probe.
pub fn resolve_probes(declared: &[Probe], static_bounds: Aabb) -> Vec<Probe> {
    if declared.is_empty() { vec![default_probe(static_bounds)] } else { declared.to_vec() }
}

/// Influence at `p` of the box `[box_min, box_max]` with blend distance
/// `blend` (> 0): 1 inside and on the box, linear to 0 at `blend` outside
/// (Chebyshev distance). The twin of the WGSL `probe_influence`.
pub fn probe_influence(p: Vec3, box_min: Vec3, box_max: Vec3, blend: f32) -> f32 {
    let d = (box_min - p).max(p - box_max).max(Vec3::ZERO);
    let out_dist = d.x.max(d.y.max(d.z));
    (1.0 - out_dist / blend).clamp(0.0, 1.0)
}

/// `(f1, (1 − f1)·f2, (1 − f1)(1 − f2))`: weights of the more specific
/// probe, the other probe and the environment. The twin of the WGSL
/// `probe_blend_weights`.
pub fn probe_blend_weights(f_first: f32, f_second: f32) -> [f32; 3] {
    let rest = 1.0 - f_first;
    [f_first, rest * f_second, rest * (1.0 - f_second)]
}

/// Weights of up to two probes and of the distant environment at a point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ProbeWeights {
    /// `(index into the probe list, weight)`, most specific first. An unused
    /// slot has weight 0 and repeats slot 0's index (0 when no probe has
    /// influence), so it is always a valid index into a non-empty list.
    pub probes: [(usize, f32); 2],
    /// The distant environment's share.
    pub env: f32,
}

/// Probe indices from most to least specific (smallest volume first, then
/// lowest index).
pub fn specificity_order(probes: &[Probe]) -> Vec<usize> {
    let mut order: Vec<usize> = (0..probes.len()).collect();
    order.sort_by(|&a, &b| probes[a].volume().total_cmp(&probes[b].volume()).then(a.cmp(&b)));
    order
}

/// How much each probe, and the distant environment, contributes at `point`
/// (see the module docs). The weights sum to 1.
pub fn probe_weights(point: Vec3, probes: &[Probe]) -> ProbeWeights {
    let mut best = specificity_order(probes).into_iter().map(|i| (i, probes[i].influence(point))).filter(|&(_, f)| f > 0.0);
    match (best.next(), best.next()) {
        (None, _) => ProbeWeights { probes: [(0, 0.0); 2], env: 1.0 },
        (Some((i, f1)), None) => {
            let [w1, _, env] = probe_blend_weights(f1, 0.0);
            ProbeWeights { probes: [(i, w1), (i, 0.0)], env }
        }
        (Some((i, f1)), Some((j, f2))) => {
            let [w1, w2, env] = probe_blend_weights(f1, f2);
            ProbeWeights { probes: [(i, w1), (j, w2)], env }
        }
    }
}

/// The probe a primitive with world-space `bounds` uses: the most specific
/// probe whose box contains the bounds (within the box tolerance), else the
/// most specific one whose box contains their centre, else `None` (the
/// distant environment only).
///
/// `facing` is the primitive's area-weighted world normal ([`crate::scene::
/// Mesh::facing`]; zero when unknown). It breaks ties in specificity: two
/// rooms of the same size that share a wall both contain that wall's faces,
/// and each face must take the probe of the room it faces (the one whose box
/// centre lies in front of it), or a wall seen from room B reflects room A.
/// Equal volumes within a relative 1e-6 count as a tie.
pub fn probe_for_bounds(bounds: Aabb, facing: Vec3, probes: &[Probe]) -> Option<usize> {
    if bounds.is_empty() {
        return None;
    }
    let contains = |p: &Probe, b: Aabb| {
        let tol = box_tolerance(p.bounds.min, p.bounds.max);
        b.min.cmpge(p.bounds.min - tol).all() && b.max.cmple(p.bounds.max + tol).all()
    };
    let centre = bounds.center();
    let in_front = |i: usize| f64::from((probes[i].bounds.center() - centre).dot(facing));
    let best = |candidates: Vec<usize>| {
        let smallest = candidates.iter().map(|&i| probes[i].volume()).fold(f64::INFINITY, f64::min);
        candidates
            .into_iter()
            .filter(|&i| probes[i].volume() <= smallest * (1.0 + 1e-6))
            .min_by(|&a, &b| in_front(b).total_cmp(&in_front(a)).then(a.cmp(&b)))
    };
    let holding = |b: Aabb| (0..probes.len()).filter(|&i| contains(&probes[i], b)).collect::<Vec<_>>();
    best(holding(bounds)).or_else(|| best(holding(Aabb { min: centre, max: centre })))
}

/// For each instance of `scene`, the pair of probes its draw blends, in the
/// order the shader composites them (`probe_blend_weights(f_first,
/// f_second)`): the primary ([`probe_for_bounds`]) and the most specific
/// other probe whose influence reaches the instance's bounds, the more
/// specific of the two first (a tie keeps the primary first), so a probe
/// nested in a room's box fades in over the room's as [`probe_weights`]
/// says. The pair is one probe twice when no other probe's influence
/// reaches the instance.
pub fn probe_pairs(scene: &crate::scene::Scene, probes: &[Probe]) -> Vec<(usize, usize)> {
    let order = specificity_order(probes);
    let rank = |i: usize| order.iter().position(|&j| j == i).unwrap_or(usize::MAX);
    scene
        .instances
        .iter()
        .map(|inst| {
            let mesh = &scene.meshes[inst.mesh];
            let b = mesh.bounds.transformed(inst.world);
            let primary = probe_for_bounds(b, mesh.facing(inst.world), probes).unwrap_or(0);
            let reach =
                |p: &Probe| Aabb { min: p.bounds.min - Vec3::splat(p.blend_distance), max: p.bounds.max + Vec3::splat(p.blend_distance) };
            let overlaps = |a: Aabb| b.min.cmple(a.max).all() && b.max.cmpge(a.min).all();
            let secondary = order.iter().copied().find(|&i| i != primary && overlaps(reach(&probes[i]))).unwrap_or(primary);
            let tie = probes[primary].volume() <= probes[secondary].volume() * (1.0 + 1e-6)
                && probes[secondary].volume() <= probes[primary].volume() * (1.0 + 1e-6);
            if tie || rank(primary) < rank(secondary) { (primary, secondary) } else { (secondary, primary) }
        })
        .collect()
}

fn warn(warnings: &mut Vec<SceneWarning>, file: &str, pointer: &str, message: String) {
    log::warn!("{file}: {pointer}: {message}");
    warnings.push(SceneWarning { pointer: pointer.into(), message });
}
