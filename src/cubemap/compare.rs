//! How far one prefiltered cube is from another, mip by mip: the error half
//! of "error against run time" for the prefilter, used to compare the GGX
//! chain with the glTF-IBL-Sampler's output.
//!
//! The metric is relative RMSE over RGB: sqrt(mean((a − b)²)) / mean(|b|),
//! each texel weighted by the solid angle it covers (a cube texel near a
//! face corner subtends about a fifth of one at the face centre, so plain
//! texel averages would overweight the corners). Relative, so that one
//! number means the same on a dim room and a bright sky; alpha (the bake's
//! coverage mask, which the peer does not write) is ignored.

use crate::passes::bake::CubeData;

/// Error of one mip against the reference.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MipError {
    pub mip: u32,
    pub size: u32,
    /// Solid-angle-weighted RMSE over RGB divided by the reference's mean.
    pub rel_rmse: f64,
    /// The largest per-texel |a − b| over RGB divided by the reference's mean.
    pub rel_max: f64,
}

/// Solid angle of texel (x, y) of an n² face, up to a constant factor
/// (the area element dA / r³ of the face plane at distance 1).
fn texel_weight(n: u32, x: u32, y: u32) -> f64 {
    let u = 2.0 * (f64::from(x) + 0.5) / f64::from(n) - 1.0;
    let v = 2.0 * (f64::from(y) + 0.5) / f64::from(n) - 1.0;
    (1.0 + u * u + v * v).powf(-1.5)
}

/// Compare the mips both cubes have; `Err` when their sizes differ.
pub fn compare(a: &CubeData, reference: &CubeData) -> Result<Vec<MipError>, String> {
    if a.size != reference.size {
        return Err(format!("cubes differ in size: {}² against a {}² reference", a.size, reference.size));
    }
    let mut out = Vec::new();
    for m in 0..a.mips.min(reference.mips) {
        let n = a.size_at(m);
        let (mut sq, mut mean, mut w_sum, mut max) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
        for f in 0..6 {
            let (pa, pb) = (a.face(m, f), reference.face(m, f));
            for y in 0..n {
                for x in 0..n {
                    let i = (y * n + x) as usize;
                    let w = texel_weight(n, x, y);
                    for c in 0..3 {
                        let d = f64::from(pa[i][c]) - f64::from(pb[i][c]);
                        sq += w * d * d;
                        mean += w * f64::from(pb[i][c]).abs();
                        max = max.max(d.abs());
                    }
                    w_sum += 3.0 * w;
                }
            }
        }
        let mean = (mean / w_sum).max(1e-12);
        out.push(MipError { mip: m, size: n, rel_rmse: (sq / w_sum).sqrt() / mean, rel_max: max / mean });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn flat(size: u32, mips: u32, v: f32) -> CubeData {
        let faces = (0..mips).flat_map(|m| (0..6).map(move |_| vec![[v, v, v, 1.0]; ((size >> m).max(1) as usize).pow(2)])).collect();
        CubeData { size, mips, faces }
    }

    #[test]
    fn identical_cubes_have_no_error_and_a_uniform_offset_is_relative() {
        let a = flat(8, 4, 2.0);
        assert!(compare(&a, &a).expect("same size").iter().all(|e| e.rel_rmse == 0.0 && e.rel_max == 0.0));
        let e = compare(&flat(8, 4, 2.2), &a).expect("same size");
        assert_eq!(e.len(), 4);
        assert!(e.iter().all(|e| (e.rel_rmse - 0.1).abs() < 1e-6 && (e.rel_max - 0.1).abs() < 1e-6), "{e:?}");
    }

    #[test]
    fn only_common_mips_are_compared_and_sizes_must_match() {
        assert_eq!(compare(&flat(8, 2, 1.0), &flat(8, 4, 1.0)).expect("same size").len(), 2);
        assert!(compare(&flat(8, 1, 1.0), &flat(4, 1, 1.0)).expect_err("size").contains("8² against a 4²"));
    }

    #[test]
    fn corner_texels_weigh_less_than_centre_texels() {
        // One wrong texel: at a face corner it costs less than at the centre.
        let reference = flat(8, 1, 1.0);
        let mut corner = reference.clone();
        corner.faces[0][0] = [2.0, 2.0, 2.0, 1.0];
        let mut centre = reference.clone();
        centre.faces[0][3 * 8 + 3] = [2.0, 2.0, 2.0, 1.0];
        let (ec, em) = (compare(&corner, &reference).expect("size")[0], compare(&centre, &reference).expect("size")[0]);
        assert!(ec.rel_rmse < em.rel_rmse, "{ec:?} {em:?}");
        assert_eq!(ec.rel_max, em.rel_max);
    }
}
