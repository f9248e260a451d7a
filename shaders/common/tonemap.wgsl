// The tone curve, shared by the tone-map subpass and the forward shader's
// one-subpass output (mesh.wgsl with TONEMAP): one source, so both paths give
// the same picture. CPU twin: refllab::hdr::tone_map.
//
// Narkowicz's ACES fit applied to the largest channel, and the colour scaled
// by the curve's ratio: hue and saturation are kept (a per-channel curve
// turns a saturated orange (1, 0.5, 0) yellow, since it compresses the
// larger channel more), greys get exactly the per-channel curve, and no
// channel can exceed 1 because none exceeds the largest.

// The sRGB curve for an output in [0, 1], within 0.011 of an 8-bit code of
// the exact one: a quartic in q = x^(1/4), where 1.055 x^(1/2.4) - 0.055 is
// q^(5/3) (two square roots and four FMAs a channel; a pow is two
// polynomial approximations on a CPU device). For a UNORM output where the
// renderer does sRGB itself (src/srgb.rs). CPU twin and coefficients:
// refllab::srgb::encode, ENCODE_COEFFS.
fn srgb_encode_fast(x: vec3<f32>) -> vec3<f32> {
    let q = sqrt(sqrt(x));
    let curve = (((0.0788558 * q - 0.32937187) * q + 1.117347) * q + 0.19804078) * q - 0.06484378;
    return select(curve, x * 12.92, x <= vec3<f32>(0.0031308));
}

fn tone_map(hdr: vec3<f32>) -> vec3<f32> {
    let c = max(hdr, vec3<f32>(0.0));
    let m = max(max(c.r, c.g), c.b);
    // The fit x(2.51x + 0.03) / (x(2.43x + 0.59) + 0.14), divided by x
    // without a 0/0; the fit passes 1 near x = 11, where it clamps.
    let scale = (2.51 * m + 0.03) / (m * (2.43 * m + 0.59) + 0.14);
    return c * min(scale, 1.0 / max(m, 1e-30));
}
