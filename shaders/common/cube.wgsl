// Cube-face conventions: the GPU twin of face_basis / face_dir in
// src/passes/bake.rs (see its docs for the table). Include with
//     #include "common/cube.wgsl"

// (forward, right, up) of face 0..5 in Vulkan layer order.
fn cube_face_forward(face: u32) -> vec3<f32> {
    switch face {
        case 0u: { return vec3<f32>(1.0, 0.0, 0.0); }
        case 1u: { return vec3<f32>(-1.0, 0.0, 0.0); }
        case 2u: { return vec3<f32>(0.0, 1.0, 0.0); }
        case 3u: { return vec3<f32>(0.0, -1.0, 0.0); }
        case 4u: { return vec3<f32>(0.0, 0.0, 1.0); }
        default: { return vec3<f32>(0.0, 0.0, -1.0); }
    }
}

fn cube_face_right(face: u32) -> vec3<f32> {
    switch face {
        case 0u: { return vec3<f32>(0.0, 0.0, -1.0); }
        case 1u: { return vec3<f32>(0.0, 0.0, 1.0); }
        case 5u: { return vec3<f32>(-1.0, 0.0, 0.0); }
        default: { return vec3<f32>(1.0, 0.0, 0.0); }
    }
}

fn cube_face_up(face: u32) -> vec3<f32> {
    switch face {
        case 2u: { return vec3<f32>(0.0, 0.0, -1.0); }
        case 3u: { return vec3<f32>(0.0, 0.0, 1.0); }
        default: { return vec3<f32>(0.0, 1.0, 0.0); }
    }
}

// The direction through image position uv ∈ [0,1]² of `face` (v = 0 at the
// top row), not normalised.
fn cube_face_dir(face: u32, uv: vec2<f32>) -> vec3<f32> {
    return cube_face_forward(face) + cube_face_right(face) * (2.0 * uv.x - 1.0) + cube_face_up(face) * (1.0 - 2.0 * uv.y);
}
