//! The local correction of a cubemap lookup (box projection), the CPU twin of
//! `shaders/common/box_projection.wgsl`.
//!
//! A cubemap captured at `C` is right only at `C`. For a shading point `P`
//! inside the probe's axis-aligned box `[Bmin, Bmax]`, the reflected ray
//! `P + t·R` is intersected with the box and the cubemap is sampled with
//! `H − C`, where `H` is the hit point (Lagarde 2012; Arm's ReflLab):
//!
//! ```text
//! tA = (Bmin − P) / R,  tB = (Bmax − P) / R,  t = min_xyz max(tA, tB),  R' = P + t·R − C
//! ```
//!
//! # Twins
//!
//! Every function here has a WGSL twin of the same name doing the same
//! operations in the same order, so the GPU's result can be compared with
//! this one. They agree bit for bit where the GPU rounds like the CPU; a
//! Vulkan driver may contract `q + t·r` into an FMA and divides to 2.5 ULP,
//! so expect agreement to a few ulp of the box's extent, not exact bits.
//! `reflect` is WGSL's builtin on the GPU; [`reflect`] is its definition.
//! The discrete decisions (guarded component, outside, at the capture) use
//! only comparisons of inputs and of the same values, so they agree except
//! for inputs within rounding of a threshold.
//!
//! # Numerics
//!
//! **Frame.** The world inputs are turned into differences first: the
//! signed distances from the point to the faces, `Bmin − P` and `Bmax − P`,
//! and the capture-relative `P − C`, `Bmin − C`, `Bmax − C`; all later
//! arithmetic works on room-sized numbers and forms the hit relative to `C`.
//! By Sterbenz's lemma, the difference of two floats within a factor of two
//! of each other is *exact*. So the face distances are exact wherever the
//! point is near that face, which is where the intersection is sensitive (at
//! grazing angles an error δ in the distance moves the hit by δ/|r|); and
//! in a scene translated far from the origin (1e5 units) every one of these
//! differences is exact, since a point, the capture and the box of its room
//! agree to within a factor of two per component. The textbook order
//! (`P + t·R` in world space, then `− C`) rounds `H` to ulp(1e5) ≈ 7.8 mm
//! before the subtraction, about 1 mrad on a 5 m ray; this order keeps the
//! error at a few ulp of the box size (the test bounds it at 1e-5 rad against
//! an f64 reference, and measures the textbook order's). Computing the
//! distances from `P − C` instead would round the point to ulp(|C|) first:
//! a point 1e-6 above the floor with the capture 1.5 above it would lose 6%
//! of its height. What no order can undo is the error already in `P`: a
//! world position computed and interpolated in f32 at 1e5 is off by about
//! ulp(1e5). A shader for such scenes should interpolate the capture-relative
//! position (a model matrix made relative to `C` on the CPU, in f64) and call
//! [`box_project_rel`], which takes the face distances from that relative
//! position and the relative box ([`relative_box`]); both forms share
//! [`box_project_core`].
//!
//! **Division guard.** A component of `R` with `|r| < EPS` is replaced by
//! `copysign(EPS, r)` (by the sign bit, so +0 → +EPS and −0 → −EPS; in WGSL
//! through `bitcast`, which no fast-math assumption can fold). The guarded
//! direction `g` is what is divided by (only the exit face's distance, the
//! slab parameter on `g`'s side, is needed once the point is in the box), so
//! no lane of the vector division ever forms Inf or NaN, and nothing depends on the driver preserving them
//! (Vulkan lets it assume there are none). The slab of a guarded axis is then
//! excluded from the `min` (its `t` is set to the finite [`T_NEVER`]), as
//! for an exactly parallel ray, whose slab never ends: so a point on a face
//! with a ray along that face (`r` = +0 or a denormal across the face)
//! travels along the face to the far side, as the exact answer for `r = 0`
//! does, instead of stopping at once because `+EPS` points out of the box.
//! (For a tiny *non-zero* outward component the exact answer would be
//! `t = 0`; the two differ only for points within EPS × the box size of the
//! face, and a GPU that flushes denormals cannot tell such a component from
//! zero anyway.)
//! `q + t·g` then uses `g` too (a guarded lane moves by at most `t × EPS`).
//!
//! Why `EPS = 2⁻⁶⁴ ≈ 5.4e-20`: it is a power of two (the same bits from the
//! Rust and WGSL literals), a normal number far from the denormal range
//! (2⁻¹²⁶), so a GPU that flushes denormals to zero treats a denormal
//! component exactly as the CPU does (both are below EPS; the sign comes
//! from the bits either way); and `extent / EPS` stays finite for box
//! extents up to 1.8e19. Treating `|r| < EPS` as parallel changes the answer
//! only where the true slab `t ≥ distance / EPS` would win the `min`, i.e.
//! for a point within √3·EPS × the box size of that face: far below the ulp
//! of any coordinate, so the guard is exact in f32 terms. A larger EPS (1e-6,
//! common in shaders) would pick the wrong face at grazing angles within
//! 1e-6 × box size of a face. A unit `R` always has a component of at least
//! 1/√3, so `t ≤ √3 × extent`, and every product `t·g` of an unguarded lane
//! is bounded by the box extent: nothing overflows. `R` must be finite; it
//! need not be unit, but its length should be of order 1 (an all-zero `R`
//! still gives a finite, non-zero result: `t = T_NEVER`, `H` clamped to a
//! box corner, or `g` if that corner is the capture).
//!
//! **Grazing angles.** When `R` is nearly parallel to a face, that face's
//! slab `t` is huge but finite and simply loses the `min`; the hit lands on
//! the face the ray really leaves through. Near the edge between the face
//! the point lies on and the far face, the answer is as well conditioned as
//! the geometry: `∂H/∂R` is large for such rays in exact arithmetic too.
//!
//! **Outside.** A point is outside when a face distance says it is beyond
//! that face by more than `tol` (`Bmin − P > tol` or `Bmax − P < −tol` on
//! some axis); it then gets the uncorrected direction `g` (R itself, except
//! that components below EPS are ±EPS): the "infinite" lookup, nothing else.
//! Points within `tol` are moved onto the box first, so a reflector lying on a
//! face (a floor on the box bottom, the default probe's usual case) is
//! corrected on every pixel even when rounding puts it a hair outside: no
//! speckle of uncorrected pixels. [`box_tolerance`] gives, per axis,
//! `tol = 2⁻¹³ × extent + 2⁻¹⁹ × max(|Bmin|, |Bmax|)` (at least 2⁻¹⁰⁰):
//! 1.2e-4 of the box's extent on that axis for authoring and export slack
//! (exporters write 6 to 9 significant digits), plus 16 × f32::EPSILON of
//! the coordinates' magnitude on that axis for the rounding of the vertex
//! transform and interpolation (0.19 units at 1e5, 1.2e-6 for a 10-unit room
//! at the origin). Per axis, so a thin box's tolerance stays thin, and a
//! scene far out along x keeps a tight tolerance in y.
//!
//! **At the capture.** If the capture is on the box boundary, a ray can hit
//! the box exactly at `C`, and `H − C` would be zero. When
//! `|H − C| ≤ tol` on every axis the function returns `g` instead: the direction is
//! undefined there in exact arithmetic too, and `g` is finite and non-zero.
//!
//! **Result.** Not normalised (cubemap sampling does not need it): either
//! `H − C` with `|H − C| > tol` on some axis, or `g` whose every component has
//! magnitude ≥ EPS. Never zero, never Inf or NaN, for finite inputs and
//! a box with `min ≤ max`. `H` lies on the box boundary exactly: the axes
//! whose slab gave `t` are set to the exit face (`Bmax − C` where `g > 0`,
//! else `Bmin − C`) instead of `q + t·g`, which could miss it by an ulp, and
//! the other axes are clamped into the box against the same rounding.
//!
//! # The contained path
//!
//! Both fallbacks guard against cases that most draws can never produce: a
//! static mesh that lies in its probe's box cannot shade a point outside it,
//! and a capture well inside the box can never be hit. For such a draw
//! ([`contained_applies`], decided per draw: once for a static one, every
//! frame for a moving one, which has both pipelines) the shader runs
//! [`box_project_contained`] instead: no outside test, no shift onto the
//! box, no snap onto the exit face or clamp, no capture test, and no
//! influence fade (it is 1 throughout the box). That is about half the
//! arithmetic of [`box_project_core`], which is most of what local
//! correction costs over the infinite lookup (measured: the correction went
//! from about 9% to about 3% of the main pass on lavapipe). Its result
//! differs from the general path's by rounding only (the tests bound it
//! at 1e-6 rad over the stiff cases); the division guard is the same, so
//! zero, tiny and denormal components behave as described above. Draws that
//! cross the box (meshes poking out, a moving object while it does), draws
//! that a second probe's influence reaches (they blend two lookups), and
//! captures on or near the boundary keep the general path.

use glam::Vec3;

/// The division guard: components of R smaller than this in magnitude are
/// replaced by ±EPS (2⁻⁶⁴; see the module docs for why).
pub const EPS: f32 = f32::from_bits((127 - 64) << 23);

/// The slab parameter of a guarded axis (2¹²⁶): its slab never ends, as for
/// an exactly parallel ray. Finite, and `T_NEVER × EPS` = 2⁶² is too.
pub const T_NEVER: f32 = f32::from_bits((127 + 126) << 23);

/// Outside tolerance, relative part: 2⁻¹³ ≈ 1.22e-4 of the box's extent on each axis.
pub const TOL_BOX: f32 = f32::from_bits((127 - 13) << 23);

/// Outside tolerance, absolute part: 2⁻¹⁹ = 16 × f32::EPSILON of the box
/// corners' coordinate magnitude on each axis.
pub const TOL_ULPS: f32 = f32::from_bits((127 - 19) << 23);

/// The smallest tolerance ever used (2⁻¹⁰⁰ ≈ 7.9e-31, a normal number).
pub const TOL_MIN: f32 = f32::from_bits((127 - 100) << 23);

/// Which path [`box_project_rel`] took.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Outcome {
    /// The ray from the (clamped) point hit the box: `dir = H − C`.
    Corrected,
    /// The point is outside the box by more than the tolerance: `dir = g`.
    Outside,
    /// The hit is within the tolerance of the capture position: `dir = g`.
    AtCapture,
}

/// The full result, for tests and CPU references.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Projected {
    /// The lookup direction (what the shader samples the cubemap with).
    pub dir: Vec3,
    pub outcome: Outcome,
    /// The guarded direction `g` (equal to R unless a component was tiny).
    pub guarded: Vec3,
    /// The ray parameter from the clamped point; 0 when `Outside`.
    pub t: f32,
    /// The hit point relative to the capture (on the box boundary); the
    /// relative point `p` itself when `Outside`.
    pub hit_rel: Vec3,
}

/// `copysign(EPS, r)` where `|r| < EPS`, else `r`, per component.
pub fn guard_direction(r: Vec3) -> Vec3 {
    let g = |c: f32| if c.abs() < EPS { EPS.copysign(c) } else { c };
    Vec3::new(g(r.x), g(r.y), g(r.z))
}

/// The outside tolerance of a box given by its world-space corners, per axis
/// (see the module docs). Depends only on the box, so it can be precomputed
/// per probe.
pub fn box_tolerance(box_min: Vec3, box_max: Vec3) -> Vec3 {
    let ext = box_max - box_min;
    let mag = box_min.abs().max(box_max.abs());
    (ext * TOL_BOX + mag * TOL_ULPS).max(Vec3::splat(TOL_MIN))
}

/// The box corners relative to the capture, as [`box_project`] computes them
/// (`(box_min − C, box_max − C)`), for a shader that calls [`box_project_rel`].
pub fn relative_box(box_min: Vec3, box_max: Vec3, capture: Vec3) -> (Vec3, Vec3) {
    (box_min - capture, box_max - capture)
}

/// `reflect(d, n) = d − 2·dot(n, d)·n`, the definition of WGSL's builtin
/// (`n` unit). The shader uses the builtin; this is its twin.
pub fn reflect(d: Vec3, n: Vec3) -> Vec3 {
    d - n * (2.0 * n.dot(d))
}

/// Box projection with everything relative to the capture position:
/// `p = P − C`, `bmin = Bmin − C`, `bmax = Bmax − C`, `tol` from
/// [`box_tolerance`] (for a shader that interpolates capture-relative
/// positions). Returns the lookup direction (see the module docs).
pub fn box_project_rel(p: Vec3, r: Vec3, bmin: Vec3, bmax: Vec3, tol: Vec3) -> Vec3 {
    box_project_rel_traced(p, r, bmin, bmax, tol).dir
}

/// [`box_project_rel`] with the path it took and its intermediate values.
pub fn box_project_rel_traced(p: Vec3, r: Vec3, bmin: Vec3, bmax: Vec3, tol: Vec3) -> Projected {
    box_project_core(p, bmin - p, bmax - p, r, bmin, bmax, tol)
}

/// Box projection in world space: the lookup direction for shading point
/// `p` reflecting along `r`, for a probe with box `[box_min, box_max]`
/// captured at `capture` (which need not be the box centre). See the module
/// docs for the frame it computes in and the guarantees.
pub fn box_project(p: Vec3, r: Vec3, box_min: Vec3, box_max: Vec3, capture: Vec3) -> Vec3 {
    box_project_traced(p, r, box_min, box_max, capture).dir
}

/// [`box_project`] with the path it took and its intermediate values.
pub fn box_project_traced(p: Vec3, r: Vec3, box_min: Vec3, box_max: Vec3, capture: Vec3) -> Projected {
    box_project_tol_traced(p, r, box_min, box_max, capture, box_tolerance(box_min, box_max))
}

/// [`box_project`] with the box's tolerance given (computed once per probe
/// on the CPU by [`box_tolerance`], as the shader receives it): the same
/// result for the same `tol`.
pub fn box_project_tol(p: Vec3, r: Vec3, box_min: Vec3, box_max: Vec3, capture: Vec3, tol: Vec3) -> Vec3 {
    box_project_tol_traced(p, r, box_min, box_max, capture, tol).dir
}

fn box_project_tol_traced(p: Vec3, r: Vec3, box_min: Vec3, box_max: Vec3, capture: Vec3, tol: Vec3) -> Projected {
    let (bmin, bmax) = relative_box(box_min, box_max, capture);
    box_project_core(p - capture, box_min - p, box_max - p, r, bmin, bmax, tol)
}

/// The shared body: `p` relative to the capture, `dmin = Bmin − P` and
/// `dmax = Bmax − P` the signed distances to the faces (computed by the
/// caller in whichever frame is exact), the box relative to the capture.
pub fn box_project_core(p: Vec3, dmin: Vec3, dmax: Vec3, r: Vec3, bmin: Vec3, bmax: Vec3, tol: Vec3) -> Projected {
    let g = guard_direction(r);
    if dmin.cmpgt(tol).any() || dmax.cmplt(-tol).any() {
        return Projected { dir: g, outcome: Outcome::Outside, guarded: g, t: 0.0, hit_rel: p };
    }
    // Within the tolerance outside a face: move onto it (zero for inside points).
    let shift = dmin.max(Vec3::ZERO) + dmax.min(Vec3::ZERO);
    let q = p + shift;
    // From the (shifted) point inside the box, each axis's slab ends at the
    // face the ray moves towards: the larger of the two slab parameters,
    // which is the one on g's side, so only that one is computed.
    let toward = g.cmpgt(Vec3::ZERO);
    let d_exit = Vec3::select(toward, dmax, dmin) - shift;
    // A guarded axis's slab never ends (as for an exactly parallel ray).
    let tf = Vec3::select(r.abs().cmplt(Vec3::splat(EPS)), Vec3::splat(T_NEVER), d_exit / g);
    let t = tf.x.min(tf.y.min(tf.z)).max(0.0);
    // The axes whose slab gave t are exactly on their exit face; the others
    // are clamped into the box against rounding.
    let exit = Vec3::select(toward, bmax, bmin);
    let h = Vec3::select(tf.cmpeq(Vec3::splat(t)), exit, (q + g * t).clamp(bmin, bmax));
    if h.abs().cmple(tol.max(Vec3::splat(TOL_MIN))).all() {
        return Projected { dir: g, outcome: Outcome::AtCapture, guarded: g, t, hit_rel: h };
    }
    Projected { dir: h, outcome: Outcome::Corrected, guarded: g, t, hit_rel: h }
}

/// How far inside its box a capture must be, per axis, as a share of the
/// box's extent on that axis, for [`box_project_contained`] (2⁻¹⁰).
pub const CAPTURE_MARGIN: f32 = f32::from_bits((127 - 10) << 23);

/// Whether a draw with world bounds `[lo, hi]` may use
/// [`box_project_contained`] with this probe: its bounds lie within the box
/// up to [`box_tolerance`], and the capture is inside the box by at least
/// [`CAPTURE_MARGIN`] of the extent on every axis.
///
/// Why those two conditions remove both fallbacks of [`box_project_core`]:
/// every shading point of the draw is a convex combination of its vertices,
/// so it is in the box up to the tolerance (interpolation rounds within it),
/// and the outside test could never fire; a point a hair outside a face gets
/// `t` clamped to 0 on that face's axis instead of being shifted onto it,
/// which moves the hit by at most the tolerance. The hit lies on the box
/// boundary, so with the capture that far inside, `|H − C|` is at least
/// the margin on the exit axis, far above the few ulp of rounding in
/// `H − C`: the at-capture test could never fire either, and the result
/// is never zero. A draw that crosses the box (a mesh poking out, a dynamic
/// object while it moves through a face) or a capture on the boundary keeps
/// the general path.
pub fn contained_applies(lo: Vec3, hi: Vec3, box_min: Vec3, box_max: Vec3, capture: Vec3) -> bool {
    let tol = box_tolerance(box_min, box_max);
    let margin = (box_max - box_min) * CAPTURE_MARGIN;
    lo.cmpge(box_min - tol).all()
        && hi.cmple(box_max + tol).all()
        && (capture - box_min).cmpge(margin).all()
        && (box_max - capture).cmpge(margin).all()
        && margin.cmpgt(Vec3::ZERO).all()
}

/// Box projection for a point of a draw that [`contained_applies`] to: the
/// same direction as [`box_project`] up to rounding (the tests bound the
/// difference), with neither fallback. Positions in any common frame (the
/// shader's is relative to the shading origin). The exit slab's distance is
/// `P − Bmin` or `Bmax − P` by the sign of `r` and is divided by `|r|`; a
/// guarded axis (`|r| < EPS`) never ends, as in the general path, so the
/// side chosen for a zero or flushed denormal does not matter.
pub fn box_project_contained(p: Vec3, r: Vec3, box_min: Vec3, box_max: Vec3, capture: Vec3) -> Vec3 {
    let ar = r.abs();
    let d_exit = Vec3::select(r.cmpge(Vec3::ZERO), box_max - p, p - box_min);
    let tf = Vec3::select(ar.cmplt(Vec3::splat(EPS)), Vec3::splat(T_NEVER), d_exit / ar.max(Vec3::splat(EPS)));
    let t = tf.x.min(tf.y.min(tf.z)).max(0.0);
    (p - capture) + r * t
}

/// Whether a lookup continues into a second box (1.0) or not (0.0): the
/// shading point `p` is in box `a` within `a_tol` (so `dir`, its
/// [`box_project`] result, is the exit point minus `a_capture` rather than
/// a fallback) and that exit point lies in box `b` within `b_tol`, i.e. the
/// ray leaves `a` through a face the boxes share. The shader then weighs the
/// second probe's lookup from the exit point, `box_project(a_capture + dir,
/// r, b…)`, by the share of the first cube's texel that saw geometry beyond
/// its box (an opening, the bake's alpha above 1): a doorway shows the next
/// room along the reflected ray instead of whatever the first probe saw
/// through the door from its capture. The twin of WGSL `probe_continues`.
#[allow(clippy::too_many_arguments)]
pub fn probe_continues(
    p: Vec3,
    dir: Vec3,
    a_min: Vec3,
    a_max: Vec3,
    a_capture: Vec3,
    a_tol: Vec3,
    b_min: Vec3,
    b_max: Vec3,
    b_tol: Vec3,
) -> f32 {
    let in_a = p.cmpge(a_min - a_tol).all() && p.cmple(a_max + a_tol).all();
    let h = a_capture + dir;
    let in_b = h.cmpge(b_min - b_tol).all() && h.cmple(b_max + b_tol).all();
    if in_a && in_b { 1.0 } else { 0.0 }
}

/// The prefiltered-cubemap LOD for a glTF (perceptual) roughness:
/// `lod = clamp(roughness, 0, 1) × (mip_count − 1)`.
///
/// `mip_count` is the number of levels of the prefiltered chain (0 is
/// treated as 1). Linear in perceptual roughness, which is Frostbite's
/// mapping (Lagarde & de Rousiers 2014: `mip = sqrt(α) × mipCount` with GGX
/// `α = roughness²`): mirror-like surfaces get the base level, roughness 1
/// the last level, and perceived blur grows evenly in between. It is the
/// linear schedule of [`super::lod_schedule`]: a GGX bake whose draws all
/// take roughness from the material factor moves some levels to exactly
/// those roughness values, and those draws push their LOD from that
/// schedule instead; a draw with a metallic-roughness texture computes this
/// per pixel, on a probe that keeps the linear schedule, whose levels the
/// GGX prefilter bakes with the inverse, [`lod_to_roughness`], so the two
/// agree by construction. The gaussian (CubeMapGen) chain's angles grow
/// geometrically per mip, which this mapping follows only approximately.
/// Monotonic non-decreasing in `roughness`. A NaN roughness gives NaN in
/// Rust (and whatever `clamp` gives on the GPU): roughness must be finite.
pub fn roughness_to_lod(roughness: f32, mip_count: u32) -> f32 {
    roughness.clamp(0.0, 1.0) * (mip_count.max(1) - 1) as f32
}

/// Level 0 for a LOD under half a level, else the LOD (box_projection.wgsl's
/// `polished_lod`): how a draw whose roughness is its material's factor
/// looks up the dynamic images (mesh.wgsl's `dynamic_lod`; see
/// `passes::dynamic::levels_read`). NaN stays NaN.
pub fn polished_lod(lod: f32) -> f32 {
    if lod < 0.5 { 0.0 } else { lod }
}

/// The inverse of [`roughness_to_lod`]: the roughness the GGX prefilter
/// should bake into mip `lod` of a `mip_count`-level chain (0 for a
/// one-level chain).
pub fn lod_to_roughness(lod: f32, mip_count: u32) -> f32 {
    let last = (mip_count.max(1) - 1) as f32;
    if last == 0.0 { 0.0 } else { (lod / last).clamp(0.0, 1.0) }
}
