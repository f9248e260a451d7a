// The full-screen triangle: (-1,-1), (3,-1), (-1,3) in NDC, with uv = 0..1
// across the screen, v running down like image rows (NDC +Y is up). Shared
// by the passes that draw one triangle per target: the prefilter and the
// benchmark floor. Include it with
//     #include "common/fullscreen.wgsl"

struct VsOut {
    @builtin(position) pos: vec4<f32>,
    @location(0) uv: vec2<f32>,
}

@vertex
fn vs_fullscreen(@builtin(vertex_index) i: u32) -> VsOut {
    let p = vec2<f32>(f32((i << 1u) & 2u), f32(i & 2u));
    var o: VsOut;
    o.pos = vec4<f32>(p * 2.0 - 1.0, 0.0, 1.0);
    o.uv = vec2<f32>(p.x, 1.0 - p.y);
    return o;
}
