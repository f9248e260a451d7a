// Prefiltering of a probe's mip chain, one face of one mip per draw, as a
// full-screen triangle in a render pass (colour attachment, no STORAGE).
//
// fs_resample: one bilinear tap of a single-level source per texel.
// - Downsampling by 2 (the raw bake's box chain, each level from the one
//   above): the tap at the centre of an output texel lands on the shared
//   corner of the four input texels it covers, so it returns their
//   average. A render pass per face and level instead of vkCmdBlitImage:
//   tile-resident on Mali, and on lavapipe several times faster than its
//   blits of a float cube.
// - Upsampling by 2 (the Gaussian's mip 0, filtered at half resolution).
//
// fs_gaussian: AMD CubeMapGen's Gaussian filter. `angle` is the filter's
// cone half-angle; weights fall as exp(-θ²/2σ²) with σ = angle / 2, over
// rings of taps out to the cone's edge. The source is sampled at
// `source_lod`: for mip 0 a level of the raw bake's box-filtered chain whose
// texels match the ring spacing (so every tap is an area sample, not a
// point that aliases); for later mips the filtered mip above.
//
// fs_ggx: GGX importance sampling at one roughness (Karis, "Real Shading in
// Unreal Engine 4"), `samples` Hammersley samples with N = V = R.
// Each sample reads the raw bake at the LOD whose texel solid angle matches
// the sample's (Křivánek & Colbert's filtered importance sampling), which
// is what removes fireflies from bright small sources at low sample counts.

#include "common/cube.wgsl"

const PI: f32 = 3.14159265358979;
const RINGS: u32 = 4u;
const TAPS_PER_RING: u32 = 8u;

struct Immediates {
    face: u32,
    // gaussian: cone half-angle (radians); ggx: roughness.
    param: f32,
    // gaussian: LOD of the source to read; ggx: source mip count.
    source_lod: f32,
    // Face size in texels of the source's level 0.
    source_size: f32,
    // ggx: samples per texel.
    samples: u32,
    // ggx: added to each sample's source LOD.
    lod_bias: f32,
}

@group(0) @binding(0) var source: texture_cube<f32>;
@group(0) @binding(1) var source_smp: sampler;
var<immediate> pc: Immediates;

#include "common/fullscreen.wgsl"

fn tangent_frame(n: vec3<f32>) -> mat3x3<f32> {
    let up = select(vec3<f32>(1.0, 0.0, 0.0), vec3<f32>(0.0, 0.0, 1.0), abs(n.z) < 0.999);
    let t = normalize(cross(up, n));
    let b = cross(n, t);
    return mat3x3<f32>(t, b, n);
}

@fragment
fn fs_resample(in: VsOut) -> @location(0) vec4<f32> {
    return textureSampleLevel(source, source_smp, cube_face_dir(pc.face, in.uv), 0.0);
}

@fragment
fn fs_gaussian(in: VsOut) -> @location(0) vec4<f32> {
    let n = normalize(cube_face_dir(pc.face, in.uv));
    let frame = tangent_frame(n);
    let angle = max(pc.param, 1e-4);
    let sigma = angle * 0.5;
    // A polar quadrature of the cone: each tap weighs its Gaussian value
    // times the solid angle it stands for, sin θ·Δθ·Δφ on a ring, the cap
    // π(Δθ/2)² at the centre, and half a band on the last ring, where the
    // cone cuts the Gaussian off.
    let dtheta = angle / f32(RINGS);
    let dphi = 2.0 * PI / f32(TAPS_PER_RING);
    let cap = PI * 0.25 * dtheta * dtheta;
    var sum = cap * textureSampleLevel(source, source_smp, n, pc.source_lod);
    var weight = cap;
    for (var ring = 1u; ring <= RINGS; ring += 1u) {
        let theta = dtheta * f32(ring);
        let band = select(1.0, 0.5, ring == RINGS);
        let wk = exp(-(theta * theta) / (2.0 * sigma * sigma)) * sin(theta) * dtheta * dphi * band;
        // Rotate alternate rings by half a tap so taps do not line up.
        let offset = f32(ring & 1u) * 0.5;
        for (var k = 0u; k < TAPS_PER_RING; k += 1u) {
            let phi = dphi * (f32(k) + offset);
            let local = vec3<f32>(sin(theta) * cos(phi), sin(theta) * sin(phi), cos(theta));
            sum += wk * textureSampleLevel(source, source_smp, frame * local, pc.source_lod);
            weight += wk;
        }
    }
    return sum / weight;
}

fn radical_inverse(bits_in: u32) -> f32 {
    var b = bits_in;
    b = (b << 16u) | (b >> 16u);
    b = ((b & 0x55555555u) << 1u) | ((b & 0xAAAAAAAAu) >> 1u);
    b = ((b & 0x33333333u) << 2u) | ((b & 0xCCCCCCCCu) >> 2u);
    b = ((b & 0x0F0F0F0Fu) << 4u) | ((b & 0xF0F0F0F0u) >> 4u);
    b = ((b & 0x00FF00FFu) << 8u) | ((b & 0xFF00FF00u) >> 8u);
    return f32(b) * 2.3283064365386963e-10;
}

@fragment
fn fs_ggx(in: VsOut) -> @location(0) vec4<f32> {
    let n = normalize(cube_face_dir(pc.face, in.uv));
    let roughness = pc.param;
    if roughness <= 0.0 {
        return textureSampleLevel(source, source_smp, n, 0.0);
    }
    let a = roughness * roughness;
    let a2 = a * a;
    let frame = tangent_frame(n);
    // Solid angle of one source texel at level 0.
    let omega_texel = 4.0 * PI / (6.0 * pc.source_size * pc.source_size);
    let max_lod = pc.source_lod - 1.0;
    var sum = vec4<f32>(0.0);
    var weight = 0.0;
    let count = max(pc.samples, 1u);
    for (var i = 0u; i < count; i += 1u) {
        let xi = vec2<f32>(f32(i) / f32(count), radical_inverse(i));
        let phi = 2.0 * PI * xi.x;
        let cos_t = sqrt((1.0 - xi.y) / (1.0 + (a2 - 1.0) * xi.y));
        let sin_t = sqrt(max(1.0 - cos_t * cos_t, 0.0));
        let h = frame * vec3<f32>(sin_t * cos(phi), sin_t * sin(phi), cos_t);
        let l = 2.0 * dot(n, h) * h - n;
        let n_l = dot(n, l);
        if n_l > 0.0 {
            // pdf of l with N = V: D(h) / 4.
            let d_den = cos_t * cos_t * (a2 - 1.0) + 1.0;
            let d = a2 / (PI * d_den * d_den);
            let pdf = d * 0.25;
            let omega_sample = 1.0 / (f32(count) * pdf + 1e-6);
            let lod = clamp(0.5 * log2(omega_sample / omega_texel) + pc.lod_bias, 0.0, max_lod);
            sum += n_l * textureSampleLevel(source, source_smp, l, lod);
            weight += n_l;
        }
    }
    return sum / max(weight, 1e-6);
}
