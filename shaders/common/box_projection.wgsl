// Local correction of cubemap lookups (box projection), probe influence and
// roughness → LOD: the GPU twin of src/reflect/box_projection.rs and of
// probe_influence / probe_blend_weights in src/reflect/probe.rs.
//
// Each function does the same operations in the same order as its Rust twin
// (the module docs there give the numerics: why EPS = 2^-64, the outside
// tolerance, the at-capture fallback), except that box_project_core takes
// both fallbacks by a final select where the twin returns early: the same
// result, without divergent control flow. Include it with
//     #include "common/box_projection.wgsl"
// The result of box_project is NOT normalised, and is never zero, Inf or NaN
// for finite inputs. Nothing here relies on Inf or NaN (Vulkan may assume
// there are none): the guard is a compare-and-select, and the sign is taken
// from the bits.

// 2^-64: components of R smaller than this in magnitude become ±BP_EPS.
const BP_EPS: f32 = 0x1p-64f;
// 2^126: the slab parameter of a guarded axis; finite, and BP_T_NEVER * BP_EPS too.
const BP_T_NEVER: f32 = 0x1p126f;
// Outside tolerance, per axis: 2^-13 of the box's extent on that axis ...
const BP_TOL_BOX: f32 = 0x1p-13f;
// ... plus 2^-19 (16 f32::EPSILON) of the corners' magnitude on that axis,
const BP_TOL_ULPS: f32 = 0x1p-19f;
// and never below 2^-100.
const BP_TOL_MIN: f32 = 0x1p-100f;

// copysign(BP_EPS, r) where |r| < BP_EPS, else r; per component.
fn guard_direction(r: vec3<f32>) -> vec3<f32> {
    let signed_eps = bitcast<vec3<f32>>((bitcast<vec3<u32>>(r) & vec3<u32>(0x80000000u)) | vec3<u32>(bitcast<u32>(BP_EPS)));
    return select(r, signed_eps, abs(r) < vec3<f32>(BP_EPS));
}

// The outside tolerance of a box given by its world-space corners, per axis.
fn box_tolerance(box_min: vec3<f32>, box_max: vec3<f32>) -> vec3<f32> {
    let ext = box_max - box_min;
    let mag = max(abs(box_min), abs(box_max));
    return max(ext * BP_TOL_BOX + mag * BP_TOL_ULPS, vec3<f32>(BP_TOL_MIN));
}

// The shared body: p relative to the capture, dmin = Bmin - P and
// dmax = Bmax - P the signed distances to the faces, the box relative to the
// capture, tol from box_tolerance.
fn box_project_core(p: vec3<f32>, dmin: vec3<f32>, dmax: vec3<f32>, r: vec3<f32>, bmin: vec3<f32>, bmax: vec3<f32>, tol: vec3<f32>) -> vec3<f32> {
    // Branch-free (both fallbacks are selects at the end): the same result
    // as the Rust twin's early returns, since every intermediate below is
    // finite for finite inputs, and a select costs a SIMD driver (lavapipe,
    // and any GPU on a diverging quad) less than masked control flow.
    let g = guard_direction(r);
    let outside = any(dmin > tol) || any(dmax < -tol);
    // Within the tolerance outside a face: move onto it (zero for inside points).
    let shift = max(dmin, vec3<f32>(0.0)) + min(dmax, vec3<f32>(0.0));
    let q = p + shift;
    // Each axis's slab ends at the face the ray moves towards (the larger
    // slab parameter, the one on g's side): only that one is computed.
    let toward = g > vec3<f32>(0.0);
    let d_exit = select(dmin, dmax, toward) - shift;
    // A guarded axis's slab never ends (as for an exactly parallel ray).
    let tf = select(d_exit / g, vec3<f32>(BP_T_NEVER), abs(r) < vec3<f32>(BP_EPS));
    let t = max(min(tf.x, min(tf.y, tf.z)), 0.0);
    // The axes whose slab gave t are exactly on their exit face; the others
    // are clamped into the box against rounding.
    let exit = select(bmin, bmax, toward);
    let h = select(clamp(q + g * t, bmin, bmax), exit, tf == vec3<f32>(t));
    // Outside: the uncorrected lookup; a hit at the capture position (H - C ~ 0): the same.
    let at_capture = all(abs(h) <= max(tol, vec3<f32>(BP_TOL_MIN)));
    return select(h, g, outside || at_capture);
}

// Box projection with everything relative to the capture position C
// (p = P - C, bmin = Bmin - C, bmax = Bmax - C, tol = box_tolerance(Bmin, Bmax)),
// for a shader that interpolates capture-relative positions.
fn box_project_rel(p: vec3<f32>, r: vec3<f32>, bmin: vec3<f32>, bmax: vec3<f32>, tol: vec3<f32>) -> vec3<f32> {
    return box_project_core(p, bmin - p, bmax - p, r, bmin, bmax, tol);
}

// Box projection in world space: the lookup direction for shading point p
// reflecting along r, probe box [box_min, box_max] captured at capture.
fn box_project(p: vec3<f32>, r: vec3<f32>, box_min: vec3<f32>, box_max: vec3<f32>, capture: vec3<f32>) -> vec3<f32> {
    return box_project_tol(p, r, box_min, box_max, capture, box_tolerance(box_min, box_max));
}

// box_project with the tolerance given, computed once per probe on the CPU
// (box_tolerance in Rust): what the mesh shader calls.
fn box_project_tol(p: vec3<f32>, r: vec3<f32>, box_min: vec3<f32>, box_max: vec3<f32>, capture: vec3<f32>, tol: vec3<f32>) -> vec3<f32> {
    let bmin = box_min - capture;
    let bmax = box_max - capture;
    return box_project_core(p - capture, box_min - p, box_max - p, r, bmin, bmax, tol);
}

// The contained path (box_project_contained in Rust; its docs give the
// conditions): for a draw whose bounds lie in the box and a capture inside it
// by a margin, neither fallback can fire, so the point needs no outside test
// or shift onto the box, and the hit no capture test or snap onto the face.
// Only the exit slab's parameter is formed; a guarded axis never ends.
fn box_project_contained(p: vec3<f32>, r: vec3<f32>, box_min: vec3<f32>, box_max: vec3<f32>, capture: vec3<f32>) -> vec3<f32> {
    let ar = abs(r);
    let d_exit = select(p - box_min, box_max - p, r >= vec3<f32>(0.0));
    let tf = select(d_exit / max(ar, vec3<f32>(BP_EPS)), vec3<f32>(BP_T_NEVER), ar < vec3<f32>(BP_EPS));
    let t = max(min(tf.x, min(tf.y, tf.z)), 0.0);
    return (p - capture) + r * t;
}

// lod = clamp(roughness, 0, 1) * (mip_count - 1): linear in glTF's perceptual
// roughness (Frostbite's sqrt(alpha) mapping).
fn roughness_to_lod(roughness: f32, mip_count: u32) -> f32 {
    return clamp(roughness, 0.0, 1.0) * f32(max(mip_count, 1u) - 1u);
}

// A lookup under half a level reads level 0 alone: one bilinear fetch, where
// a fraction blends in level 1 (a polished reflector's dynamic image).
fn polished_lod(lod: f32) -> f32 {
    return select(lod, 0.0, lod < 0.5);
}

// A probe's influence at p: 1 inside and on its box, falling linearly to 0
// at `blend` outside it (Chebyshev distance). Any common frame for p and the
// box works (world or capture-relative). blend > 0.
fn probe_influence(p: vec3<f32>, box_min: vec3<f32>, box_max: vec3<f32>, blend: f32) -> f32 {
    let d = max(max(box_min - p, p - box_max), vec3<f32>(0.0));
    let out_dist = max(d.x, max(d.y, d.z));
    return clamp(1.0 - out_dist / blend, 0.0, 1.0);
}

// Weights of the two most specific probes and of the distant environment,
// from their influences (f_first: the more specific, i.e. smaller, probe):
// (f1, (1 - f1) f2, (1 - f1)(1 - f2)), which sum to 1.
fn probe_blend_weights(f_first: f32, f_second: f32) -> vec3<f32> {
    let rest = 1.0 - f_first;
    return vec3<f32>(f_first, rest * f_second, rest * (1.0 - f_second));
}

// 1 when a lookup continues into a second box: the shading point `p` is in
// the first box (so `dir` is its exit point minus the capture, not a
// fallback) and that exit point, `capture + dir`, lies in the second box
// within its tolerance, i.e. the ray leaves through a face the two boxes
// share (a doorway, when the cube saw geometry beyond its box there);
// else 0. The twin of Rust's `reflect::box_projection::probe_continues`.
fn probe_continues(p: vec3<f32>, dir: vec3<f32>, a_min: vec3<f32>, a_max: vec3<f32>, a_capture: vec3<f32>, a_tol: vec3<f32>, b_min: vec3<f32>, b_max: vec3<f32>, b_tol: vec3<f32>) -> f32 {
    let in_a = all(p >= a_min - a_tol) && all(p <= a_max + a_tol);
    let h = a_capture + dir;
    let in_b = all(h >= b_min - b_tol) && all(h <= b_max + b_tol);
    return select(0.0, 1.0, in_a && in_b);
}
