// Tone mapping (subpass 1): reads the HDR colour of the same pixel as an
// input attachment, so on a tiler the HDR image never leaves tile memory.
//
// `input_attachment_0` is rewritten by shaders/build.rs into a SubpassData
// image; the coordinate passed to textureLoad must stay (0, 0), the
// fragment's own pixel.

struct Immediates {
    exposure: f32,
}

@group(0) @binding(0) var input_attachment_0: texture_2d<f32>;
var<immediate> pc: Immediates;

@vertex
fn vs_fullscreen(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {
    // One triangle that covers the screen: (-1,-1), (3,-1), (-1,3).
    let uv = vec2<f32>(f32((i << 1u) & 2u), f32(i & 2u));
    return vec4<f32>(uv * 2.0 - 1.0, 0.0, 1.0);
}

#include "common/tonemap.wgsl"

@fragment
fn fs_tonemap() -> @location(0) vec4<f32> {
    let hdr = textureLoad(input_attachment_0, vec2<i32>(0, 0), 0).rgb;
    // The output attachment is sRGB: the hardware encodes, we stay linear.
    return vec4<f32>(tone_map(hdr * pc.exposure), 1.0);
}
