// Probe boxes as lines: the viewer's debug overlay (`B`), drawn in the
// pass's last subpass over the LDR output, one draw of 24 vertices per box.
// No vertex buffer: vertex i is an end of edge i / 2. Edges 0-3 run along
// x, 4-7 along y, 8-11 along z; the two bits of (edge % 4) pick the other
// two coordinates, and (i % 2) picks the end.

struct Immediates {
    view_proj: mat4x4<f32>,
    box_min: vec4<f32>,
    box_max: vec4<f32>,
}

var<immediate> pc: Immediates;

@vertex
fn vs_box(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {
    let edge = i / 2u;
    let axis = edge / 4u;
    let b0 = f32(edge & 1u);
    let b1 = f32((edge >> 1u) & 1u);
    let end = f32(i & 1u);
    var corner = vec3<f32>(end, b0, b1);
    if axis == 1u {
        corner = vec3<f32>(b0, end, b1);
    } else if axis == 2u {
        corner = vec3<f32>(b0, b1, end);
    }
    let p = mix(pc.box_min.xyz, pc.box_max.xyz, corner);
    return pc.view_proj * vec4<f32>(p, 1.0);
}

@fragment
fn fs_box() -> @location(0) vec4<f32> {
    return vec4<f32>(1.0, 0.75, 0.1, 1.0);
}

// The same colour for a UNORM output (a swapchain without an sRGB format,
// where the shaders encode): (1, 0.75, 0.1) through the sRGB curve.
@fragment
fn fs_box_encode() -> @location(0) vec4<f32> {
    return vec4<f32>(1.0, 0.88083, 0.34919, 1.0);
}
