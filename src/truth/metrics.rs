//! How far a reflection term is from the truth, over the reflective pixels.
//!
//! Two kinds of number, because they answer different questions:
//! - **RMSE and PSNR in linear HDR** measure the physical error of the
//!   quantity itself (what the sample-count and noise budgets of the truth
//!   are stated in). RMSE is over the mask's pixels and the three channels;
//!   PSNR takes the reference's largest channel value over the mask as its
//!   peak (an HDR image has no fixed white), and is +∞ for identical images.
//! - **FLIP** (NVIDIA's perceptual difference, the `nv-flip` crate) measures
//!   what a viewer would notice. It needs display values, so both images go
//!   through one fixed tone map: the renderer's exposure (default 1, the CLI's
//!   `--exposure`) and its tone curve, [`crate::hdr::tone_map`], then the sRGB
//!   encode of the output attachment ([`tone_map_srgb8`], the one function
//!   the tests call too, so a change of the curve is picked up here).
//!   Pixels outside the mask are black in both images, so they add no
//!   difference, and only the mask's pixels are pooled: mean, p95 (nearest
//!   rank) and the share of pixels over a threshold (default 0.1: FLIP's
//!   authors put a just-visible difference at about that level).

use super::TruthError;

#[derive(Clone, Copy, Debug)]
pub struct MetricOptions {
    /// Multiplies linear HDR before the tone curve (the renderer's `--exposure`).
    pub exposure: f32,
    /// FLIP value above which a pixel counts as visibly wrong.
    pub flip_threshold: f32,
}

impl Default for MetricOptions {
    fn default() -> Self {
        Self { exposure: 1.0, flip_threshold: 0.1 }
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Metrics {
    /// Pixels in the mask.
    pub pixels: usize,
    pub rmse: f64,
    /// dB; +∞ when the images are identical over the mask.
    pub psnr_db: f64,
    pub flip_mean: f64,
    pub flip_p95: f64,
    /// Share of the mask's pixels whose FLIP exceeds the threshold.
    pub flip_over: f64,
}

/// The fixed tone map FLIP sees: exposure, the renderer's curve, sRGB to 8 bits.
pub fn tone_map_srgb8(rgb: [f32; 3], exposure: f32) -> [u8; 3] {
    crate::hdr::tone_map(rgb.map(|c| c * exposure)).map(crate::hdr::linear_to_srgb8)
}

fn check(what: &'static str, got: usize, expected: usize) -> Result<(), TruthError> {
    if got == expected { Ok(()) } else { Err(TruthError::SizeMismatch { what, got, expected }) }
}

/// `test` against `reference` (both linear HDR RGB, `width` × `height`,
/// rows top to bottom) over the pixels where `mask` is set.
pub fn compare(
    reference: &[[f32; 3]],
    test: &[[f32; 3]],
    mask: &[bool],
    width: u32,
    height: u32,
    opts: &MetricOptions,
) -> Result<Metrics, TruthError> {
    let n = width as usize * height as usize;
    check("reference", reference.len(), n)?;
    check("test image", test.len(), n)?;
    check("mask", mask.len(), n)?;
    let pixels = mask.iter().filter(|&&m| m).count();
    if pixels == 0 {
        return Ok(Metrics { pixels, rmse: 0.0, psnr_db: f64::INFINITY, flip_mean: 0.0, flip_p95: 0.0, flip_over: 0.0 });
    }
    let (mut se, mut peak) = (0.0f64, 0.0f64);
    for ((r, t), _) in reference.iter().zip(test).zip(mask).filter(|(_, m)| **m) {
        for k in 0..3 {
            se += (f64::from(r[k]) - f64::from(t[k])).powi(2);
            peak = peak.max(f64::from(r[k]));
        }
    }
    let mse = se / (3 * pixels) as f64;
    let psnr_db = if mse == 0.0 { f64::INFINITY } else { 10.0 * (peak.max(1e-30).powi(2) / mse).log10() };
    let ldr = |img: &[[f32; 3]]| -> Vec<u8> {
        img.iter().zip(mask).flat_map(|(p, &m)| if m { tone_map_srgb8(*p, opts.exposure) } else { [0; 3] }).collect()
    };
    let (a, b) = (ldr(reference), ldr(test));
    let err = nv_flip::flip(
        nv_flip::FlipImageRgb8::with_data(width, height, &a),
        nv_flip::FlipImageRgb8::with_data(width, height, &b),
        nv_flip::DEFAULT_PIXELS_PER_DEGREE,
    );
    let mut values: Vec<f32> = err.to_vec().into_iter().zip(mask).filter(|(_, m)| **m).map(|(v, _)| v).collect();
    check("FLIP error map", values.len(), pixels)?;
    values.sort_by(f32::total_cmp);
    let flip_mean = values.iter().map(|&v| f64::from(v)).sum::<f64>() / pixels as f64;
    // Nearest rank: the smallest value with at least 95% of the pixels at or below it.
    let rank = ((0.95 * pixels as f64).ceil() as usize).clamp(1, pixels);
    let flip_p95 = f64::from(values[rank - 1]);
    let flip_over = values.iter().filter(|&&v| v > opts.flip_threshold).count() as f64 / pixels as f64;
    Ok(Metrics { pixels, rmse: mse.sqrt(), psnr_db, flip_mean, flip_p95, flip_over })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn image(w: u32, h: u32, f: impl Fn(u32, u32) -> [f32; 3]) -> Vec<[f32; 3]> {
        (0..h).flat_map(|y| (0..w).map(move |x| (x, y))).map(|(x, y)| f(x, y)).collect()
    }

    #[test]
    fn identical_images_have_no_error_and_infinite_psnr() {
        let (w, h) = (32, 24);
        let a = image(w, h, |x, y| [x as f32 / 8.0, y as f32 / 8.0, 0.3]);
        let mask: Vec<bool> = (0..w * h).map(|i| i % 3 != 0).collect();
        let m = compare(&a, &a, &mask, w, h, &MetricOptions::default()).expect("metrics");
        assert_eq!(m.pixels, mask.iter().filter(|&&b| b).count());
        assert_eq!((m.rmse, m.flip_mean, m.flip_p95, m.flip_over), (0.0, 0.0, 0.0, 0.0));
        assert!(m.psnr_db.is_infinite() && m.psnr_db > 0.0);
    }

    #[test]
    fn a_known_offset_gives_its_rmse_and_psnr() {
        let (w, h) = (32, 24);
        let a = image(w, h, |x, _| [0.5, 2.0 * (x % 2) as f32, 0.25]);
        let b: Vec<[f32; 3]> = a.iter().map(|p| p.map(|c| c + 0.1)).collect();
        let mask = vec![true; (w * h) as usize];
        let m = compare(&a, &b, &mask, w, h, &MetricOptions::default()).expect("metrics");
        assert!((m.rmse - 0.1).abs() < 1e-6, "{}", m.rmse);
        // Peak 2 (the reference's brightest channel): 20·log10(2 / 0.1).
        assert!((m.psnr_db - 20.0 * 20f64.log10()).abs() < 1e-4, "{}", m.psnr_db);
        assert!(m.flip_mean > 0.0 && m.flip_p95 >= m.flip_mean * 0.5);
    }

    #[test]
    fn only_masked_pixels_count() {
        // The difference lies wholly outside the mask: no error. The control
        // with the mask over it sees the difference.
        let (w, h) = (40, 20);
        let a = image(w, h, |_, _| [0.4; 3]);
        let b = image(w, h, |x, _| if x < 20 { [0.4; 3] } else { [3.0, 0.0, 0.0] });
        let left: Vec<bool> = (0..w * h).map(|i| i % w < 20).collect();
        let inside = compare(&a, &b, &left, w, h, &MetricOptions::default()).expect("metrics");
        assert_eq!((inside.rmse, inside.flip_over), (0.0, 0.0));
        let right: Vec<bool> = left.iter().map(|m| !m).collect();
        let outside = compare(&a, &b, &right, w, h, &MetricOptions::default()).expect("metrics");
        assert!(outside.rmse > 1.0 && outside.flip_over > 0.9 && outside.flip_p95 > 0.3, "{outside:?}");
    }

    #[test]
    fn share_over_threshold_and_p95_follow_a_partly_wrong_image() {
        // A tenth of the pixels (whole columns, so the spatial filter keeps them
        // apart from the rest) are very wrong.
        let (w, h) = (100, 10);
        let a = image(w, h, |_, _| [0.3, 0.3, 0.3]);
        let b = image(w, h, |x, _| if x >= 90 { [0.0, 3.0, 0.0] } else { [0.3, 0.3, 0.3] });
        let mask = vec![true; (w * h) as usize];
        let m = compare(&a, &b, &mask, w, h, &MetricOptions::default()).expect("metrics");
        assert!((0.08..0.2).contains(&m.flip_over), "{m:?}");
        assert!(m.flip_p95 > 0.3, "{m:?}");
    }

    #[test]
    fn sizes_must_agree() {
        let a = vec![[0.0; 3]; 4];
        let e = compare(&a, &a[..3], &[true; 4], 2, 2, &MetricOptions::default()).expect_err("short test image");
        assert!(matches!(e, TruthError::SizeMismatch { what: "test image", got: 3, expected: 4 }), "{e}");
    }

    #[test]
    fn the_tone_map_is_the_renderers_curve() {
        assert_eq!(tone_map_srgb8([0.0; 3], 1.0), [0; 3]);
        assert_eq!(tone_map_srgb8([1e6; 3], 1.0), [255; 3]);
        // Exposure scales before the curve.
        assert_eq!(tone_map_srgb8([0.25; 3], 2.0), tone_map_srgb8([0.5; 3], 1.0));
        assert_ne!(tone_map_srgb8([0.25; 3], 1.0), tone_map_srgb8([0.5; 3], 1.0));
    }
}
