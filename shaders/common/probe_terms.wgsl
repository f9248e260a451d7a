// The terms a reflecting draw combines its lookups with (mesh.wgsl, under
// REFLECTIONS, which includes this file after the probe bindings): a probe's
// radiance and opening from its coverage alpha, the split-sum environment
// BRDF, and the LOD of the dynamic images. Uses box_projection.wgsl.

// A probe's radiance: its coverage alpha lerps to the distant environment
// (Arm's sky mask). The bake writes alpha 1 for geometry in the probe's box
// and 2 for geometry beyond it, seen through an opening (a doorway into the
// next probe's box), so coverage is min(a, 1) and the opening's share is
// a - 1 (both filtered with the mip chain).
fn probe_radiance(env: vec4<f32>, sky: vec3<f32>) -> vec3<f32> {
    return env.rgb + (1.0 - min(env.a, 1.0)) * sky;
}

fn probe_opening(env: vec4<f32>) -> f32 {
    return clamp(env.a - 1.0, 0.0, 1.0);
}

// Split-sum environment BRDF, Karis' analytic fit for mobile
// ("Physically Based Shading on Mobile", 2014).
fn env_brdf_approx(f0: vec3<f32>, roughness: f32, n_v: f32) -> vec3<f32> {
    let c0 = vec4<f32>(-1.0, -0.0275, -0.572, 0.022);
    let c1 = vec4<f32>(1.0, 0.0425, 1.04, -0.04);
    let r = roughness * c0 + c1;
    let a004 = min(r.x * r.x, exp2(-9.28 * n_v)) * r.x + r.y;
    let ab = vec2<f32>(-1.04, 1.04) * a004 + r.zw;
    return f0 * ab.x + ab.y;
}

// The dynamic images' LOD (PLANAR, DYN_CUBE): a draw whose roughness is its
// material's factor and maps under half a level (a polished reflector) reads
// level 0 alone, one bilinear fetch where the fraction would blend in level 1
// (llvmpipe fetches it only where the LOD has a fraction), and its chain has
// no other level to make (passes::dynamic::levels_read). Per-pixel roughness
// keeps the LOD as it is, so a texture's roughness shows no step.
#if METAL_ROUGH_TEX
fn dynamic_lod(roughness: f32, levels: u32) -> f32 { return roughness_to_lod(roughness, levels); }
#else
fn dynamic_lod(roughness: f32, levels: u32) -> f32 { return polished_lod(roughness_to_lod(roughness, levels)); }
#endif
