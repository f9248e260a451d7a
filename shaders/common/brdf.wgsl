// The direct-light lobes of mesh.wgsl's metallic-roughness model (glTF's
// BRDF): GGX distribution, height-correlated Smith visibility and Schlick
// Fresnel. CPU twin: src/truth/shade.rs.

fn d_ggx(n_h: f32, a: f32) -> f32 {
    let a2 = a * a;
    let d = n_h * n_h * (a2 - 1.0) + 1.0;
    return a2 / (PI * d * d);
}

// Height-correlated Smith visibility (includes the 1 / (4 n·l n·v) term).
fn v_smith(n_v: f32, n_l: f32, a: f32) -> f32 {
    let a2 = a * a;
    let gv = n_l * sqrt(n_v * n_v * (1.0 - a2) + a2);
    let gl = n_v * sqrt(n_l * n_l * (1.0 - a2) + a2);
    return 0.5 / max(gv + gl, 1e-5);
}

// (1 - v·h)^5 as multiplies: `pow` is exp2(5 log2 x), two polynomial
// approximations on a CPU device (lavapipe: 5% of the room's frame).
fn fresnel_schlick(f0: vec3<f32>, v_h: f32) -> vec3<f32> {
    let x = 1.0 - v_h;
    let x2 = x * x;
    return f0 + (vec3<f32>(1.0) - f0) * (x2 * x2 * x);
}
