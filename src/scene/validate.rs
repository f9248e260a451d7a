//! Checks on loaded data that the GPU would otherwise trust.
//!
//! Why these live apart from the loader: every value here comes from a file
//! someone else wrote, and each check guards something that would otherwise
//! turn into a panic, an out-of-bounds GPU read, a NaN-poisoned frame or an
//! endless traversal. Keeping them as small pure functions (numbers in,
//! `Result<_, String>` out, no glTF types) lets them be unit-tested on the
//! edge cases directly, and lets the loader attach the JSON pointer and file
//! name itself. The `String` is the problem text of a
//! [`SceneError::Invalid`](super::SceneError).

/// Bytes one element of an accessor occupies, glTF §3.6.2.4: vectors are
/// tightly packed, but every matrix *column* starts on a 4-byte boundary, so
/// MAT2 of 1-byte and MAT3 of 1- or 2-byte components carry padding.
pub fn element_size(component_size: usize, rows: usize, columns: usize) -> usize {
    if columns <= 1 { component_size * rows } else { (component_size * rows).next_multiple_of(4) * columns }
}

/// A buffer view must lie inside its buffer.
pub fn view_in_buffer(view_offset: usize, view_length: usize, buffer_length: usize) -> Result<(), String> {
    match view_offset.checked_add(view_length) {
        Some(end) if end <= buffer_length => Ok(()),
        _ => Err(format!("bufferView (offset {view_offset}, length {view_length}) does not fit its buffer of {buffer_length} bytes")),
    }
}

/// Where `count` elements of `element_size` bytes lie in a view of
/// `view_length` bytes, starting `offset` bytes in, `stride` apart (`None`:
/// tightly packed). Returns the effective stride.
///
/// Alignment (offset and stride multiples of the component size) is *not*
/// required: the reader copies components out with `from_le_bytes`, so a
/// misaligned accessor reads correctly and only a range that leaves the view
/// matters here.
pub fn accessor_layout(
    offset: usize,
    count: usize,
    element_size: usize,
    stride: Option<usize>,
    view_length: usize,
) -> Result<usize, String> {
    let stride = stride.unwrap_or(element_size);
    if stride < element_size {
        return Err(format!("byteStride {stride} is smaller than the element size {element_size}"));
    }
    if count == 0 {
        return if offset <= view_length {
            Ok(stride)
        } else {
            Err(format!("byteOffset {offset} is past the end of its bufferView ({view_length} bytes)"))
        };
    }
    let end = (count - 1).checked_mul(stride).and_then(|s| s.checked_add(offset)).and_then(|s| s.checked_add(element_size));
    match end {
        Some(end) if end <= view_length => Ok(stride),
        _ => Err(format!(
            "{count} elements of {element_size} bytes at offset {offset}, stride {stride} do not fit the bufferView of {view_length} bytes"
        )),
    }
}

/// Every index must name an existing vertex. Returns the first bad one as
/// (position in the index list, value).
pub fn indices_in_range(indices: &[u32], vertex_count: usize) -> Result<(), String> {
    match indices.iter().position(|&i| i as usize >= vertex_count) {
        None => Ok(()),
        Some(at) => Err(format!("index {} at position {at} is out of range: the primitive has {vertex_count} vertices", indices[at])),
    }
}

/// Every component must be finite (a NaN position poisons bounds, framing
/// and every pixel it touches).
pub fn all_finite<const N: usize>(values: &[[f32; N]], what: &str) -> Result<(), String> {
    match values.iter().position(|v| v.iter().any(|c| !c.is_finite())) {
        None => Ok(()),
        Some(at) => Err(format!("{what} element {at} is not finite: {:?}", values[at])),
    }
}

/// Animation key times (glTF §3.11): at least one key (two for
/// CUBICSPLINE, whose spline needs an interval), every time finite and
/// non-negative, strictly increasing. The sampler's key search relies on it.
pub fn key_times(times: &[f32], cubic: bool) -> Result<(), String> {
    let least = if cubic { 2 } else { 1 };
    if times.len() < least {
        return Err(format!("{} key time(s); {} needs at least {least}", times.len(), if cubic { "CUBICSPLINE" } else { "a sampler" }));
    }
    if let Some((k, t)) = times.iter().enumerate().find(|(_, t)| !t.is_finite() || **t < 0.0) {
        return Err(format!("key time {k} is {t}; times must be finite and non-negative"));
    }
    match times.windows(2).position(|w| w[1] <= w[0]) {
        Some(k) => Err(format!("key times must strictly increase: time {} ({}) follows time {k} ({})", k + 1, times[k + 1], times[k])),
        None => Ok(()),
    }
}

/// Largest world-space coordinate magnitude a scene may reach. Finite is not
/// enough: framing, box projection and the view transform sum and square
/// coordinates, and f32 overflows to infinity (then NaN) past about 1.8e19
/// when squared. Up to 1e18, even the squared length of a box spanning
/// ±1e18 on all three axes (1.2e37) stays below f32::MAX (3.4e38).
pub const MAX_COORDINATE: f32 = 1e18;

/// A world-space bounding box (`min`, `max`) the renderer can work with:
/// every corner finite and within ±[`MAX_COORDINATE`].
pub fn world_bounds(min: [f32; 3], max: [f32; 3]) -> Result<(), String> {
    if min.iter().chain(&max).all(|c| c.is_finite() && c.abs() <= MAX_COORDINATE) {
        Ok(())
    } else {
        Err(format!("world-space bounds {min:?}..{max:?} exceed ±{MAX_COORDINATE:e} (f32 would overflow when framing or projecting)"))
    }
}

/// Largest magnitude a projection matrix entry may have: with view-space
/// coordinates within about ±2·[`MAX_COORDINATE`], a clip-space coordinate
/// (four products summed) then stays below f32::MAX.
pub const MAX_PROJECTION_ENTRY: f32 = 1e19;

/// A projection matrix (column-major) the GPU can apply without overflow:
/// every entry finite and within ±[`MAX_PROJECTION_ENTRY`].
pub fn projection(m: &[f32; 16]) -> Result<(), String> {
    match m.iter().find(|e| !(e.is_finite() && e.abs() <= MAX_PROJECTION_ENTRY)) {
        None => Ok(()),
        Some(e) => Err(format!(
            "projection matrix entry {e} exceeds ±{MAX_PROJECTION_ENTRY:e}: yfov, xmag/ymag or the clip planes are too small or too close"
        )),
    }
}

/// glTF camera.perspective: 0 < yfov < π, aspect > 0, 0 < znear < zfar.
pub fn perspective(yfov: f32, aspect: Option<f32>, znear: f32, zfar: Option<f32>) -> Result<(), String> {
    if !(yfov.is_finite() && yfov > 0.0 && yfov < std::f32::consts::PI) {
        return Err(format!("perspective.yfov {yfov} is not in (0, π)"));
    }
    if let Some(a) = aspect {
        if !(a.is_finite() && a > 0.0) {
            return Err(format!("perspective.aspectRatio {a} must be positive and finite"));
        }
    }
    if !(znear.is_finite() && znear > 0.0) {
        return Err(format!("perspective.znear {znear} must be positive and finite"));
    }
    if let Some(f) = zfar {
        if !(f.is_finite() && f > znear) {
            return Err(format!("perspective.zfar {f} must be finite and greater than znear {znear}"));
        }
    }
    Ok(())
}

/// glTF camera.orthographic: xmag, ymag non-zero, 0 ≤ znear < zfar.
pub fn orthographic(xmag: f32, ymag: f32, znear: f32, zfar: f32) -> Result<(), String> {
    if !(xmag.is_finite() && xmag != 0.0 && ymag.is_finite() && ymag != 0.0) {
        return Err(format!("orthographic.xmag {xmag} and ymag {ymag} must be finite and non-zero"));
    }
    if !(znear.is_finite() && znear >= 0.0) {
        return Err(format!("orthographic.znear {znear} must be non-negative and finite"));
    }
    if !(zfar.is_finite() && zfar > znear) {
        return Err(format!("orthographic.zfar {zfar} must be finite and greater than znear {znear}"));
    }
    Ok(())
}

/// A problem in the node graph, with the node it is about.
#[derive(Debug, PartialEq, Eq)]
pub struct NodeGraphError {
    pub node: usize,
    pub problem: String,
}

/// The parent of each of `children.len()` nodes, checking that the graph is
/// a forest (glTF §3.5.1): every child exists, no node has two parents (or is
/// listed twice by one), and no node is its own ancestor. Done before any
/// traversal so that traversal can never loop.
pub fn node_parents(children: &[Vec<usize>]) -> Result<Vec<Option<usize>>, NodeGraphError> {
    let n = children.len();
    let mut parent: Vec<Option<usize>> = vec![None; n];
    for (p, kids) in children.iter().enumerate() {
        for &c in kids {
            if c >= n {
                return Err(NodeGraphError { node: p, problem: format!("child {c} does not exist ({n} nodes)") });
            }
            if c == p {
                return Err(NodeGraphError { node: p, problem: "node is its own child".into() });
            }
            if let Some(other) = parent[c] {
                return Err(NodeGraphError { node: c, problem: format!("node has two parents ({other} and {p})") });
            }
            parent[c] = Some(p);
        }
    }
    // With one parent each, a cycle is a parent chain that never ends. Walk
    // each chain, marking nodes known to reach a root; a chain longer than
    // `n` must loop.
    let mut reaches_root = vec![false; n];
    for start in 0..n {
        let mut chain = Vec::new();
        let mut at = start;
        loop {
            if reaches_root[at] {
                break;
            }
            chain.push(at);
            if chain.len() > n {
                return Err(NodeGraphError { node: start, problem: "node hierarchy has a cycle".into() });
            }
            match parent[at] {
                Some(p) => at = p,
                None => break,
            }
        }
        for c in chain {
            reaches_root[c] = true;
        }
    }
    Ok(parent)
}

/// A unit quaternion from a glTF rotation: finite and not (near) zero.
/// Non-unit rotations are normalised rather than refused (exporters often
/// write them with a few ulps of error).
pub fn unit_quaternion(q: [f32; 4]) -> Result<[f32; 4], String> {
    if q.iter().any(|c| !c.is_finite()) {
        return Err(format!("rotation {q:?} is not finite"));
    }
    let len = q.iter().map(|c| c * c).sum::<f32>().sqrt();
    if len < 1e-6 {
        return Err(format!("rotation {q:?} has zero length"));
    }
    Ok(q.map(|c| c / len))
}

/// A factor that must lie in 0..=1 (colour, metallic, roughness...), with
/// non-finite values replaced by `default`.
pub fn unit_factor(x: f32, default: f32) -> f32 {
    if x.is_finite() { x.clamp(0.0, 1.0) } else { default }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn element_sizes_follow_matrix_column_padding() {
        assert_eq!(element_size(4, 3, 1), 12); // VEC3 float
        assert_eq!(element_size(1, 3, 1), 3); // VEC3 u8, no padding for vectors
        assert_eq!(element_size(1, 2, 2), 8); // MAT2 u8: 2 columns of 2 → 4
        assert_eq!(element_size(2, 3, 3), 24); // MAT3 u16: 3 columns of 6 → 8
        assert_eq!(element_size(4, 4, 4), 64);
    }

    #[test]
    fn view_must_fit_buffer() {
        assert!(view_in_buffer(0, 16, 16).is_ok());
        assert!(view_in_buffer(4, 13, 16).is_err());
        assert!(view_in_buffer(usize::MAX, 2, 16).is_err());
    }

    #[test]
    fn accessor_layout_checks_last_element_not_count_times_stride() {
        // 3 VEC3 floats interleaved with stride 24 in a 60-byte view: the
        // last one ends at 48 + 12 = 60.
        assert_eq!(accessor_layout(0, 3, 12, Some(24), 60), Ok(24));
        assert_eq!(accessor_layout(12, 3, 12, Some(24), 72), Ok(24));
        assert!(accessor_layout(12, 3, 12, Some(24), 71).is_err());
        assert_eq!(accessor_layout(0, 4, 2, None, 8), Ok(2));
        assert!(accessor_layout(0, 5, 2, None, 8).is_err());
        assert!(accessor_layout(0, 2, 12, Some(8), 100).unwrap_err().contains("smaller"));
        assert!(accessor_layout(0, usize::MAX, 12, None, 100).is_err(), "overflow must not wrap");
        assert!(accessor_layout(8, 0, 12, None, 8).is_ok());
        assert!(accessor_layout(9, 0, 12, None, 8).is_err());
        // Misaligned offsets are readable, so not refused.
        assert!(accessor_layout(1, 1, 4, None, 5).is_ok());
    }

    #[test]
    fn index_range() {
        assert!(indices_in_range(&[0, 1, 2], 3).is_ok());
        let e = indices_in_range(&[0, 1, 3], 3).unwrap_err();
        assert!(e.contains("index 3") && e.contains("position 2"), "{e}");
        assert!(indices_in_range(&[], 0).is_ok());
    }

    #[test]
    fn finiteness() {
        assert!(all_finite(&[[0.0f32, 1.0, 2.0]], "position").is_ok());
        assert!(all_finite(&[[0.0f32, f32::NAN, 2.0]], "position").unwrap_err().contains("element 0"));
        assert!(all_finite(&[[0.0f32; 2], [f32::INFINITY, 0.0]], "uv").unwrap_err().contains("element 1"));
    }

    #[test]
    fn world_bounds_limit() {
        assert!(world_bounds([-1.0; 3], [1.0; 3]).is_ok());
        assert!(world_bounds([-MAX_COORDINATE; 3], [MAX_COORDINATE; 3]).is_ok());
        assert!(world_bounds([0.0; 3], [1e19, 0.0, 0.0]).unwrap_err().contains("exceed"));
        assert!(world_bounds([f32::NEG_INFINITY, 0.0, 0.0], [0.0; 3]).is_err());
        assert!(world_bounds([f32::NAN, 0.0, 0.0], [0.0; 3]).is_err());
    }

    #[test]
    fn projection_entries() {
        let mut m = [0.0f32; 16];
        m[0] = 2.4;
        assert!(projection(&m).is_ok());
        m[5] = 1e20;
        assert!(projection(&m).unwrap_err().contains("exceeds"));
        m[5] = f32::INFINITY;
        assert!(projection(&m).is_err());
        m[5] = f32::NAN;
        assert!(projection(&m).is_err());
    }

    #[test]
    fn perspective_parameters() {
        assert!(perspective(0.8, Some(1.5), 0.1, Some(100.0)).is_ok());
        assert!(perspective(0.8, None, 0.1, None).is_ok());
        assert!(perspective(0.0, None, 0.1, None).is_err());
        assert!(perspective(std::f32::consts::PI, None, 0.1, None).is_err());
        assert!(perspective(f32::NAN, None, 0.1, None).is_err());
        assert!(perspective(0.8, Some(0.0), 0.1, None).is_err());
        assert!(perspective(0.8, Some(f32::INFINITY), 0.1, None).is_err());
        assert!(perspective(0.8, None, 0.0, None).is_err());
        assert!(perspective(0.8, None, -1.0, None).is_err());
        assert!(perspective(0.8, None, 1.0, Some(1.0)).is_err());
        assert!(perspective(0.8, None, 1.0, Some(f32::INFINITY)).is_err());
    }

    #[test]
    fn orthographic_parameters() {
        assert!(orthographic(1.0, 1.0, 0.0, 10.0).is_ok());
        assert!(orthographic(-1.0, 1.0, 0.0, 10.0).is_ok(), "negative mag is a flip, not an error");
        assert!(orthographic(0.0, 1.0, 0.0, 10.0).is_err());
        assert!(orthographic(1.0, f32::NAN, 0.0, 10.0).is_err());
        assert!(orthographic(1.0, 1.0, -0.5, 10.0).is_err());
        assert!(orthographic(1.0, 1.0, 10.0, 10.0).is_err());
    }

    #[test]
    fn node_graph_forest() {
        let p = node_parents(&[vec![1, 2], vec![3], vec![], vec![]]).unwrap();
        assert_eq!(p, vec![None, Some(0), Some(0), Some(1)]);
    }

    #[test]
    fn node_graph_rejects_cycles_two_parents_and_bad_children() {
        let e = node_parents(&[vec![1], vec![0]]).unwrap_err();
        assert!(e.problem.contains("cycle"), "{e:?}");
        let e = node_parents(&[vec![0]]).unwrap_err();
        assert_eq!(e.node, 0);
        let e = node_parents(&[vec![2], vec![2], vec![]]).unwrap_err();
        assert_eq!(e.node, 2);
        assert!(e.problem.contains("two parents"));
        let e = node_parents(&[vec![1, 1], vec![]]).unwrap_err();
        assert!(e.problem.contains("two parents"));
        assert!(node_parents(&[vec![5]]).unwrap_err().problem.contains("does not exist"));
        // A long cycle not reachable from any root.
        let mut long: Vec<Vec<usize>> = (0..100).map(|i| vec![(i + 1) % 100]).collect();
        long.push(vec![]);
        assert!(node_parents(&long).is_err());
    }

    #[test]
    fn quaternions() {
        assert_eq!(unit_quaternion([0.0, 0.0, 0.0, 2.0]), Ok([0.0, 0.0, 0.0, 1.0]));
        assert!(unit_quaternion([0.0; 4]).is_err());
        assert!(unit_quaternion([f32::NAN, 0.0, 0.0, 1.0]).is_err());
    }

    #[test]
    fn unit_factors() {
        assert_eq!(unit_factor(1.5, 1.0), 1.0);
        assert_eq!(unit_factor(-0.5, 1.0), 0.0);
        assert_eq!(unit_factor(f32::INFINITY, 0.25), 0.25);
        assert_eq!(unit_factor(0.3, 1.0), 0.3);
    }
}
