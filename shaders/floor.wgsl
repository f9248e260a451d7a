// The benchmark floor: one full-screen triangle sampling a 512² RGBA8
// texture, writing every pixel once. The least any frame of that size can
// cost on a device; suite results are reported as ratios to it.

@group(0) @binding(0) var tex: texture_2d<f32>;
@group(0) @binding(1) var smp: sampler;

#include "common/fullscreen.wgsl"

@fragment
fn fs_floor(in: VsOut) -> @location(0) vec4<f32> {
    return textureSample(tex, smp, in.uv);
}
