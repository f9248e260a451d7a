//! Decoding of packed HDR texels read back from the GPU, and the CPU twin of
//! the tone curve (shaders/common/tonemap.wgsl), so tests and the truth's
//! metrics see what the display sees.

/// The tone curve of shaders/common/tonemap.wgsl, operation for operation:
/// Narkowicz's ACES fit on the largest channel, the colour scaled by the
/// curve's ratio, so hue and saturation survive. Exposure is applied by the
/// caller, as the shader multiplies before the curve. Change it with the shader.
pub fn tone_map(hdr: [f32; 3]) -> [f32; 3] {
    let c = hdr.map(|v| v.max(0.0));
    let m = c[0].max(c[1]).max(c[2]);
    let scale = (2.51 * m + 0.03) / (m * (2.43 * m + 0.59) + 0.14);
    let s = scale.min(1.0 / m.max(1e-30));
    c.map(|v| v * s)
}

/// Linear [0, 1] to an 8-bit sRGB code (what an SRGB attachment stores), NaN as 0.
pub fn linear_to_srgb8(v: f32) -> u8 {
    let v = if v.is_nan() { 0.0 } else { v.clamp(0.0, 1.0) };
    let s = if v <= 0.003_130_8 { 12.92 * v } else { 1.055 * v.powf(1.0 / 2.4) - 0.055 };
    (s * 255.0).round() as u8
}

/// One channel of an unsigned small float: `bits` holds a 5-bit exponent
/// above `mantissa_bits` of mantissa (no sign), bias 15, like half floats.
fn unsigned_small_float(bits: u32, mantissa_bits: u32) -> f32 {
    let mantissa = bits & ((1 << mantissa_bits) - 1);
    let exponent = (bits >> mantissa_bits) & 0x1f;
    let m = mantissa as f32 / (1u32 << mantissa_bits) as f32;
    match exponent {
        0 => m * 2f32.powi(-14),
        31 if mantissa == 0 => f32::INFINITY,
        31 => f32::NAN,
        e => (1.0 + m) * 2f32.powi(e as i32 - 15),
    }
}

/// VK_FORMAT_B10G11R11_UFLOAT_PACK32: R in bits 0..11, G in 11..22, B in 22..32.
pub fn unpack_b10g11r11(v: u32) -> [f32; 3] {
    [unsigned_small_float(v & 0x7ff, 6), unsigned_small_float((v >> 11) & 0x7ff, 6), unsigned_small_float(v >> 22, 5)]
}

/// IEEE half float to f32.
pub fn half_to_f32(h: u16) -> f32 {
    let sign = if h & 0x8000 != 0 { -1.0 } else { 1.0 };
    sign * unsigned_small_float(u32::from(h & 0x7fff), 10)
}

/// f32 to IEEE half, rounding to nearest even; out-of-range values become
/// ±infinity, NaN stays NaN.
pub fn f32_to_half(v: f32) -> u16 {
    let bits = v.to_bits();
    let sign = ((bits >> 16) & 0x8000) as u16;
    let exp = ((bits >> 23) & 0xff) as i32;
    let man = bits & 0x7f_ffff;
    if exp == 0xff {
        return sign | 0x7c00 | if man != 0 { 0x200 } else { 0 };
    }
    let e = exp - 127 + 15;
    if e >= 0x1f {
        return sign | 0x7c00;
    }
    if e <= 0 {
        if e < -10 {
            return sign;
        }
        // Subnormal half: shift the implicit bit in, round to nearest even.
        let m = man | 0x80_0000;
        let shift = (14 - e) as u32;
        let half = m >> shift;
        let rem = m & ((1 << shift) - 1);
        let mid = 1 << (shift - 1);
        let round = rem > mid || (rem == mid && half & 1 == 1);
        return sign | (half + u32::from(round)) as u16;
    }
    let half = ((e as u32) << 10) | (man >> 13);
    let rem = man & 0x1fff;
    let round = rem > 0x1000 || (rem == 0x1000 && half & 1 == 1);
    sign | (half + u32::from(round)) as u16
}

/// RGB of `pixels` texels of an HDR attachment read back in `format`.
pub fn decode_hdr(bytes: &[u8], format: crate::passes::desc::Format, pixels: usize) -> Vec<[f32; 3]> {
    match format {
        crate::passes::desc::Format::Rgba16Float => bytes
            .chunks_exact(8)
            .take(pixels)
            .map(|c| {
                let h = |i: usize| half_to_f32(u16::from_le_bytes([c[i], c[i + 1]]));
                [h(0), h(2), h(4)]
            })
            .collect(),
        crate::passes::desc::Format::Rgba32Float => bytes
            .chunks_exact(16)
            .take(pixels)
            .map(|c| {
                let f = |i: usize| f32::from_le_bytes([c[i], c[i + 1], c[i + 2], c[i + 3]]);
                [f(0), f(4), f(8)]
            })
            .collect(),
        _ => bytes.chunks_exact(4).take(pixels).map(|c| unpack_b10g11r11(u32::from_le_bytes([c[0], c[1], c[2], c[3]]))).collect(),
    }
}

/// The tone map of `shaders/tonemap.wgsl` on the CPU: its `fs_tonemap`
/// (exposure, then the curve, [`tone_map`]), then the sRGB encode the
/// output attachment's format does, to 8 bits. The one CPU twin of that
/// shader: a test compares every read-back HDR pixel through it with the
/// LDR output, so a change of the curve must be made in both places.
pub fn tone_map_to_srgb8(hdr: [f32; 3], exposure: f32) -> [u8; 3] {
    tone_map(hdr.map(|v| v * exposure)).map(linear_to_srgb8)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Hue angle in degrees of a linear RGB colour (HSV hue).
    fn hue(c: [f32; 3]) -> f32 {
        let (max, min) = (c[0].max(c[1]).max(c[2]), c[0].min(c[1]).min(c[2]));
        let d = max - min;
        let h = if max == c[0] {
            (c[1] - c[2]) / d
        } else if max == c[1] {
            2.0 + (c[2] - c[0]) / d
        } else {
            4.0 + (c[0] - c[1]) / d
        };
        (h * 60.0).rem_euclid(360.0)
    }

    #[test]
    fn a_saturated_orange_stays_orange() {
        for exposure in [0.25, 1.0, 4.0, 16.0] {
            let orange = [exposure, 0.5 * exposure, 0.0];
            let t = tone_map(orange);
            assert!((hue(t) - 30.0).abs() < 0.01, "exposure {exposure}: {t:?} has hue {}", hue(t));
            assert!((t[1] / t[0] - 0.5).abs() < 1e-5 && t[2] == 0.0, "{t:?}");
            assert!(t[0] <= 1.0);
        }
        // Negative control: the old per-channel curve turns the same orange yellow.
        let aces = |x: f32| ((x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14)).clamp(0.0, 1.0);
        let per_channel = [aces(4.0), aces(2.0), aces(0.0)];
        assert!(hue(per_channel) > 40.0, "{}", hue(per_channel));
    }

    #[test]
    fn greys_follow_the_aces_fit_and_the_curve_is_bounded_and_monotonic() {
        let aces = |x: f32| ((x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14)).clamp(0.0, 1.0);
        let mut last = 0.0;
        for i in 0..2000 {
            let x = i as f32 * 0.01;
            let g = tone_map([x; 3]);
            assert!((g[0] - aces(x)).abs() < 1e-5 && g[0] == g[1] && g[1] == g[2], "{x}: {g:?}");
            assert!(g[0] >= last - 1e-6 && g[0] <= 1.0 + 1e-6, "{x}: {g:?} after {last}");
            last = g[0];
        }
        assert_eq!(tone_map([0.0; 3]), [0.0; 3]);
        assert_eq!(tone_map([-1.0, 0.0, 0.0]), [0.0; 3]);
    }

    #[test]
    fn b10g11r11_known_values() {
        // 1.0 in an 11-bit float: exponent 15, mantissa 0 → 15 << 6.
        let one11 = 15u32 << 6;
        let one10 = 15u32 << 5;
        assert_eq!(unpack_b10g11r11(one11 | (one11 << 11) | (one10 << 22)), [1.0, 1.0, 1.0]);
        // Largest finite 11-bit value: 65024.
        let max11 = (30u32 << 6) | 0x3f;
        assert_eq!(unpack_b10g11r11(max11)[0], 65024.0);
        assert!(unpack_b10g11r11(31 << 6)[0].is_infinite());
        assert!(unpack_b10g11r11((31 << 6) | 1)[0].is_nan());
        assert!(unpack_b10g11r11((31 << 5 | 1) << 22)[2].is_nan());
        assert_eq!(unpack_b10g11r11(0), [0.0; 3]);
    }

    #[test]
    fn half_encoding_round_trips() {
        for v in [0.0f32, 1.0, -2.0, 0.5, 65504.0, 6.1e-5, 3.0e-6, 1234.5, -0.1] {
            let back = half_to_f32(f32_to_half(v));
            assert!((back - v).abs() <= v.abs() * 1e-3 + 1e-7, "{v} -> {back}");
        }
        assert!(half_to_f32(f32_to_half(1e6)).is_infinite());
        assert!(half_to_f32(f32_to_half(f32::NAN)).is_nan());
    }

    #[test]
    fn half_known_values() {
        assert_eq!(half_to_f32(0x3c00), 1.0);
        assert_eq!(half_to_f32(0xc000), -2.0);
        assert_eq!(half_to_f32(0x7bff), 65504.0);
        assert!(half_to_f32(0x7c00).is_infinite());
        assert!(half_to_f32(0x7e00).is_nan());
    }

    #[test]
    fn tone_map_is_aces_then_srgb() {
        assert_eq!(tone_map_to_srgb8([0.0; 3], 1.0), [0; 3]);
        assert_eq!(tone_map_to_srgb8([100.0; 3], 1.0), [255; 3]);
        // aces(0.18) = 0.2669..., sRGB 0.5527 -> 141.
        assert_eq!(tone_map_to_srgb8([0.18, 0.09, 0.36], 1.0)[0], 141);
        assert_eq!(tone_map_to_srgb8([0.09, 0.0, 0.0], 2.0)[0], 141, "exposure scales before the curve");
        assert_eq!(linear_to_srgb8(0.5), 188);
    }
}
