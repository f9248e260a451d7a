//! sRGB conversions the renderer does itself where sRGB formats would be
//! emulated (`vk::Context::srgb_formats_are_emulated`, `--srgb`).
//!
//! Why: on llvmpipe an sRGB format is not free. Its sampler decodes every
//! texel with a polynomial before filtering (24 decodes per trilinear RGB
//! fetch), and writing to an sRGB attachment decodes each fragment's
//! destination and encodes the blend again. So on that driver the albedo and
//! emissive textures are decoded once at load into linear A2B10G10R10
//! ([`linear10_texels`]: one 32-bit texel still, one gather per tap), and
//! the one-subpass mesh shader encodes its output itself into a UNORM
//! attachment with [`encode`]'s polynomial (shaders/common/tonemap.wgsl's
//! `srgb_encode_fast`).
//!
//! What it costs in precision: 10 linear bits step 1/1023, finer than 8-bit
//! sRGB above a linear 0.025 and coarser below it. Every sRGB code from 34
//! (linear 0.016, darker than any real albedo) survives the round trip
//! exactly, and the darker ones come back at most two codes off (the test
//! below). The polynomial is within 0.011 of a code of the exact curve.
//! A GPU decodes and encodes in fixed function, so it keeps the sRGB formats.

/// An 8-bit sRGB code to linear [0, 1], exactly (IEC 61966-2-1).
pub fn srgb8_to_linear(code: u8) -> f32 {
    let c = f32::from(code) / 255.0;
    if c <= 0.040_45 { c / 12.92 } else { ((c + 0.055) / 1.055).powf(2.4) }
}

/// RGBA8 sRGB texels as A2B10G10R10_UNORM_PACK32 linear ones (R in bits
/// 0 to 9, little-endian words). Alpha becomes 3 (opaque): only textures
/// whose alpha no shader reads take this format (`Scene::texture_alpha_read`).
pub fn linear10_texels(rgba8: &[u8]) -> Vec<u8> {
    let lut: Vec<u32> = (0..=255u8).map(|c| (srgb8_to_linear(c) * 1023.0).round() as u32).collect();
    rgba8
        .chunks_exact(4)
        .flat_map(|p| (lut[p[0] as usize] | lut[p[1] as usize] << 10 | lut[p[2] as usize] << 20 | 3 << 30).to_le_bytes())
        .collect()
}

/// The coefficients of `srgb_encode_fast` (shaders/common/tonemap.wgsl),
/// lowest power first: a least-squares quartic in q = x^(1/4) over
/// [0.0031308, 1], where the curve 1.055 x^(1/2.4) - 0.055 is q^(5/3),
/// smooth enough for a quartic (two square roots and four FMAs a channel,
/// against a pow's two polynomial approximations). Change both together.
pub const ENCODE_COEFFS: [f32; 5] = [-0.064_843_78, 0.198_040_78, 1.117_347, -0.329_371_87, 0.078_855_8];

/// The CPU twin of `srgb_encode_fast`: linear [0, 1] to sRGB-encoded [0, 1].
pub fn encode(x: f32) -> f32 {
    if x <= 0.003_130_8 {
        return x * 12.92;
    }
    let q = x.sqrt().sqrt();
    let [c0, c1, c2, c3, c4] = ENCODE_COEFFS;
    (((c4 * q + c3) * q + c2) * q + c1) * q + c0
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hdr::linear_to_srgb8;

    fn exact(x: f32) -> f64 {
        let x = f64::from(x);
        if x <= 0.003_130_8 { 12.92 * x } else { 1.055 * x.powf(1.0 / 2.4) - 0.055 }
    }

    #[test]
    fn the_encode_polynomial_is_within_a_hundredth_of_a_code() {
        let mut worst = 0.0f64;
        let mut differ = 0;
        let n = 100_000;
        for i in 0..=n {
            let x = i as f32 / n as f32;
            worst = worst.max((f64::from(encode(x)) - exact(x)).abs() * 255.0);
            differ += usize::from((encode(x) * 255.0).round() as u8 != linear_to_srgb8(x));
        }
        assert!(worst < 0.012, "worst error {worst} codes");
        // Only values within a hundredth of a code of a rounding edge can land on the other side.
        assert!(differ * 100 < n, "{differ} of {n} codes differ");
        // Both ends: black stays 0 and white 255.
        assert_eq!((encode(0.0) * 255.0).round(), 0.0);
        assert_eq!((encode(1.0) * 255.0).round(), 255.0);
    }

    #[test]
    fn ten_linear_bits_hold_every_srgb_code_from_34_up() {
        // Decode a code into the 10-bit texel, then display it again: exact
        // from code 34 (linear 0.016, below any real albedo: charcoal is
        // about 0.04), at most two codes off below it.
        let texels = linear10_texels(&(0..=255u8).flat_map(|c| [c, c, c, 255]).collect::<Vec<_>>());
        for (code, t) in texels.chunks_exact(4).enumerate() {
            let w = u32::from_le_bytes(t.try_into().expect("4 bytes"));
            let (r, g, b, a) = (w & 1023, w >> 10 & 1023, w >> 20 & 1023, w >> 30);
            assert_eq!((r, g, a), (b, b, 3), "code {code}: channels and alpha");
            let back = linear_to_srgb8(r as f32 / 1023.0);
            let off = (i32::from(back) - code as i32).abs();
            assert!(off <= 2, "code {code} comes back as {back}");
            if code >= 34 {
                assert_eq!(off, 0, "code {code} comes back as {back}");
            }
        }
    }

    #[test]
    fn linear10_texels_put_red_in_the_low_bits() {
        let w = u32::from_le_bytes(linear10_texels(&[255, 0, 128, 7])[..].try_into().expect("one texel"));
        assert_eq!(w & 1023, 1023);
        assert_eq!(w >> 10 & 1023, 0);
        assert_eq!(w >> 20 & 1023, (srgb8_to_linear(128) * 1023.0).round() as u32);
        assert_eq!(w >> 30, 3);
    }
}
