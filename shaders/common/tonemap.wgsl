// The tone curve, shared by the tone-map subpass and the forward shader's
// one-subpass output (mesh.wgsl with TONEMAP): one source, so both paths give
// the same picture. CPU twin: refllab::hdr::tone_map.
//
// Narkowicz's ACES fit applied to the largest channel, and the colour scaled
// by the curve's ratio: hue and saturation are kept (a per-channel curve
// turns a saturated orange (1, 0.5, 0) yellow, since it compresses the
// larger channel more), greys get exactly the per-channel curve, and no
// channel can exceed 1 because none exceeds the largest.

fn tone_map(hdr: vec3<f32>) -> vec3<f32> {
    let c = max(hdr, vec3<f32>(0.0));
    let m = max(max(c.r, c.g), c.b);
    // The fit x(2.51x + 0.03) / (x(2.43x + 0.59) + 0.14), divided by x
    // without a 0/0; the fit passes 1 near x = 11, where it clamps.
    let scale = (2.51 * m + 0.03) / (m * (2.43 * m + 0.59) + 0.14);
    return c * min(scale, 1.0 / max(m, 1e-30));
}
