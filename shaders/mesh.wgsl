// Forward shading of scene meshes into the HDR attachment (subpass 0).
//
// Metallic-roughness PBR as glTF defines it: Lambert diffuse plus a GGX
// specular lobe with height-correlated Smith visibility and Schlick Fresnel,
// punctual lights with the KHR_lights_punctual range window, and a flat
// ambient term. Alpha modes are compile-time variants: only the MASK variant
// contains `discard` (which would defeat early-Z on a tiler for every opaque
// draw), and only the BLEND variant writes a meaningful alpha.
//
// Reflections are variants too (REFLECTIONS: 0 off, 1 infinite, 2 local): a
// variant without them has no probe bindings at all. `infinite` samples the
// probe with the reflected direction itself (the talk's "wrong reflections"),
// `local` with the box-projected one. DEBUG_DIRECTION writes the lookup
// direction instead of a colour, for the GPU-versus-CPU test of the box
// projection (with PROBES=2: one probe's direction and weight, see the end
// of fs_main). PROBES=2 blends the draw's two probes by their influence
// (1 inside a box, fading to 0 over its blend distance outside), the rest
// going to the distant environment; a scene with one probe never has the
// second lookup. CONTAINED (local, one lookup) is for draws whose bounds
// lie in their probe's box, out of any other probe's reach, with a capture
// inside the box by a margin
// (reflect::box_projection::contained_applies): box_project_contained, and
// no influence fade, which is 1 throughout the box. MULTIVIEW renders the six faces of a probe bake in one pass
// (Vulkan 1.1 multiview): each view takes its matrix from `views`, so the
// scene is submitted once instead of six times.
//
// Which of these a module contains is its feature key
// (src/passes/keys.rs), shared with the renderer's per-draw choice: every
// texture slot (BASE_COLOR_TEX .. EMISSIVE_TEX) is a constant, and a slot the
// material lacks has no binding and no fetch, its factor coming from the
// uniform alone; without NORMAL_TEX there is no tangent frame and no
// derivative code; VERTEX_COLORS multiplies COLOR_0 only where a mesh has
// colours that are not white; TONEMAP applies exposure and the tone curve
// here, for the one-subpass frame with no HDR attachment. FLAT_CONSTANTS
// moves every uniform the fragment stage reads into flat varyings the vertex
// stage writes (see Consts in common/mesh_varyings.wgsl): for drivers whose
// fragment-stage uniform loads are per-lane gathers
// (vk::Context::fragment_uniforms_are_gathers).
//
// PLANAR (a planar reflector's draw, in a frame whose dynamic-object pass
// ran; src/reflect/planar.rs): the pass's image holds only the dynamic
// objects, seen by the camera mirrored about the reflector, with coverage in
// alpha. For a point on the plane the mirrored camera projects where the real
// one does, so it is sampled in screen space (frame.light_count.yz is the
// framebuffer size), at the cube's roughness-to-LOD over its own mip chain
// (dynamic_lod) so a rough floor blurs it as the cube blurs the static room, and
// lerped over the static reflection by alpha. The renderer draws the
// reflector with PLANAR only inside the frame's planar reach, where the
// image can have coverage (src/reflect/planar_reach.rs), and without it
// around that: the same pixels, with no fetch where alpha is 0.
//
// DYN_CUBE (a non-planar reflector's draw, in a frame whose dynamic cube
// pass ran; src/passes/dynamic.rs): a small cube at the probe's capture
// point holding only the dynamic objects, coverage in alpha. It is looked up
// along the same box-projected direction as the static cube, at the same
// roughness-to-LOD over its own mip chain (dynamic_lod), and lerped over the static
// reflection by alpha.
//
// @variants keys

override ALPHA_MODE: u32 = 0u;

const PI: f32 = 3.14159265358979;
const MAX_LIGHTS: u32 = 4u;
// The scene's light count (at most MAX_LIGHTS), a specialization constant:
// build.rs turns this marker value into OpSpecConstant SpecId 0 (default 1)
// and the pipeline sets it at load, so the loop has a constant trip count
// and unrolls (lavapipe: the uniform bound cost 14 to 21% of the room's frame).
const LIGHT_COUNT: u32 = 0x4C430000u;
// Which of those lights are points (bit i) and which points have a range
// (bit 4 + i): SpecId 1 (default 0, all directional), set from the scene
// (vk::draw::light_kinds). Once the loop unrolls, each light's branches fold
// to the one its kind takes; a SIMD device would otherwise run both sides.
// Use it only shifted by the loop index: naga folds an expression of
// constants alone, and would fold the marker's value instead.
const LIGHT_KINDS: u32 = 0x4C4B0000u;
// 1 in a probe bake's pipelines, 0 elsewhere (SpecId 2, default 0): the
// bake's opening test (fs_main's alpha 2) folds away in every other pass.
// Like LIGHT_KINDS, use it only shifted by a parameter.
const BAKE_VIEW: u32 = 0x42560000u;

struct Light {
    // xyz: position (point) or the unit direction the light travels (directional).
    position: vec4<f32>, // w: 1 = point, 0 = directional (the shader branches on LIGHT_KINDS)
    color: vec4<f32>,    // rgb: colour × intensity; w: range, 0 = unbounded
}

struct Frame {
    view_proj: mat4x4<f32>,
    camera_pos: vec4<f32>,
    ambient: vec4<f32>,        // rgb: ambient radiance; w: exposure (TONEMAP)
    light_count: vec4<u32>,    // x: lights in use (= LIGHT_COUNT); yz: framebuffer size (main pass)
    lights: array<Light, MAX_LIGHTS>,
    // A probe bake's view: xyz the probe's box relative to the shading
    // origin, grown by a margin; bake_box_min.w = 1. Zero in the main pass.
    bake_box_min: vec4<f32>,
    bake_box_max: vec4<f32>,
}

struct Material {
    base_color: vec4<f32>,
    emissive: vec4<f32>,  // rgb: emissive factor; w: normal scale
    params: vec4<f32>,    // metallic, roughness, alpha cutoff, occlusion strength
    extra: vec4<f32>,     // x: reflection amount (glTF extras refllab.reflection, default 1)
}

struct Immediates {
    model: mat4x4<f32>,
    // Inverse-transpose of the model's upper 3×3.
    normal_matrix: mat3x3<f32>,
    // x, y: the probe LODs of the draw's material in its first and second
    // probe (vk::probes::instance_lods), from each probe's schedule
    // (src/reflect/lod_schedule.rs): a whole level where the bake gave the
    // material's roughness one, so the lookup is bilinear, one level (the
    // second level of a trilinear fetch costs a Mali texture unit a cycle,
    // and llvmpipe fetches it only where the LOD has a fraction). Read only
    // without METAL_ROUGH_TEX, whose roughness varies per pixel.
    lods: vec4<f32>,
}

@group(0) @binding(0) var<uniform> frame: Frame;
#if MULTIVIEW
struct Views {
    view_proj: array<mat4x4<f32>, 6>,
}
@group(0) @binding(1) var<uniform> views: Views;
#endif
@group(1) @binding(0) var<uniform> material: Material;
#if BASE_COLOR_TEX
@group(1) @binding(1) var base_color_tex: texture_2d<f32>;
@group(1) @binding(2) var base_color_smp: sampler;
#endif
#if METAL_ROUGH_TEX
@group(1) @binding(3) var metal_rough_tex: texture_2d<f32>;
@group(1) @binding(4) var metal_rough_smp: sampler;
#endif
#if NORMAL_TEX
@group(1) @binding(5) var normal_tex: texture_2d<f32>;
@group(1) @binding(6) var normal_smp: sampler;
#endif
#if OCCLUSION_TEX
@group(1) @binding(7) var occlusion_tex: texture_2d<f32>;
@group(1) @binding(8) var occlusion_smp: sampler;
#endif
#if EMISSIVE_TEX
@group(1) @binding(9) var emissive_tex: texture_2d<f32>;
@group(1) @binding(10) var emissive_smp: sampler;
#endif
var<immediate> pc: Immediates;

#if TONEMAP
#include "common/tonemap.wgsl"
#endif

#if REFLECTIONS
#include "common/box_projection.wgsl"

// Positions relative to the shading origin O (Scene::shading_origin). The
// box tolerance rides in spare components; the capture-relative box is
// derived per pixel (three more vec4 loads cost more than that on lavapipe).
struct ProbeBox {
    box_min: vec4<f32>,   // xyz: Bmin - O, w: box tolerance x
    box_max: vec4<f32>,   // xyz: Bmax - O, w: box tolerance y
    capture: vec4<f32>,   // xyz: C - O, w: blend distance
    params: vec4<f32>,    // x: mip count, y: box tolerance z
}

struct Probes {
    a: ProbeBox,
    b: ProbeBox,
    sky: vec4<f32>,       // rgb: distant environment, where no probe saw geometry
}

@group(2) @binding(0) var<uniform> probes: Probes;
@group(2) @binding(1) var probe_cube: texture_cube<f32>;
@group(2) @binding(2) var probe_smp: sampler;
#if PROBES == 2
@group(2) @binding(3) var probe_cube_b: texture_cube<f32>;
#endif

#include "common/probe_terms.wgsl"
#endif

#if PLANAR
@group(3) @binding(0) var planar_tex: texture_2d<f32>;
@group(3) @binding(1) var planar_smp: sampler;
#endif
#if DYN_CUBE
@group(3) @binding(2) var dyn_cube: texture_cube<f32>;
@group(3) @binding(3) var dyn_cube_smp: sampler;
#endif

struct VsIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) uv: vec2<f32>,
    @location(3) tangent: vec4<f32>,
    @location(4) color: vec4<f32>,
}

#include "common/mesh_varyings.wgsl"

#if TONEMAP
// 1 where the one-subpass output is UNORM and this shader applies the sRGB
// curve (SpecId 3, default 0; src/srgb.rs says why): set per pipeline, so the
// encode folds away wherever the output attachment is sRGB. Only tone-mapped
// modules declare it. Used only shifted by a parameter, like BAKE_VIEW.
const SRGB_ENCODE: u32 = 0x53450000u;

// The sRGB curve where the output attachment is UNORM (SRGB_ENCODE). `bit`
// is 0: it keeps naga from folding SRGB_ENCODE.
fn output_encoding(c: vec3<f32>, bit: u32) -> vec3<f32> {
    if ((SRGB_ENCODE >> bit) & 1u) == 0u {
        return c;
    }
    return srgb_encode_fast(c);
}
#endif

// The probe bake's opening test: a point outside the bake's box (alpha 2,
// see probe_opening). `bit` is 0: it keeps naga from folding BAKE_VIEW.
fn seen_through_opening(world_pos: vec3<f32>, bit: u32) -> bool {
    if ((BAKE_VIEW >> bit) & 1u) == 0u {
        return false;
    }
    return any(world_pos < frame.bake_box_min.xyz) || any(world_pos > frame.bake_box_max.xyz);
}

@vertex
fn vs_main(
    v: VsIn,
#if MULTIVIEW
    @builtin(view_index) view: u32,
#endif
) -> VsOut {
    var o: VsOut;
    let world = pc.model * vec4<f32>(v.position, 1.0);
    o.world_pos = world.xyz;
#if MULTIVIEW
    o.clip = views.view_proj[view] * world;
#else
    o.clip = frame.view_proj * world;
#endif
    o.normal = pc.normal_matrix * v.normal;
#if NORMAL_TEX
    let m3 = mat3x3<f32>(pc.model[0].xyz, pc.model[1].xyz, pc.model[2].xyz);
    o.tangent = vec4<f32>(m3 * v.tangent.xyz, v.tangent.w);
#endif
#if UVS
    o.uv = v.uv;
#endif
#if VERTEX_COLORS
    o.color = v.color;
#endif
#if FLAT_CONSTANTS
    o.k_base_color = material.base_color;
    o.k_emissive = material.emissive;
    o.k_params = material.params;
    o.k_extra = vec4<f32>(material.extra.x, vec2<f32>(frame.light_count.yz), 0.0);
    o.k_camera = frame.camera_pos;
    o.k_ambient = frame.ambient;
    o.k_light0_position = frame.lights[0].position;
    o.k_light0_color = frame.lights[0].color;
    o.k_light1_position = frame.lights[1].position;
    o.k_light1_color = frame.lights[1].color;
    o.k_light2_position = frame.lights[2].position;
    o.k_light2_color = frame.lights[2].color;
    o.k_light3_position = frame.lights[3].position;
    o.k_light3_color = frame.lights[3].color;
#if REFLECTIONS
    o.k_a_box_min = probes.a.box_min;
    o.k_a_box_max = probes.a.box_max;
    o.k_a_capture = probes.a.capture;
    o.k_a_params = probes.a.params;
    o.k_sky = probes.sky;
    o.k_lods = pc.lods;
#if PROBES == 2
    o.k_b_box_min = probes.b.box_min;
    o.k_b_box_max = probes.b.box_max;
    o.k_b_capture = probes.b.capture;
    o.k_b_params = probes.b.params;
#endif
#endif
#endif
    return o;
}

#include "common/brdf.wgsl"

// Shading normal: the vertex tangent frame when the mesh has tangents
// (tangent.w = ±1), otherwise one derived from screen-space derivatives of
// position and UV, so normal maps work on meshes exported without tangents.
fn shading_normal(in: VsOut, front: bool, normal_scale: f32) -> vec3<f32> {
    var n = normalize(in.normal);
    if !front {
        n = -n;
    }
#if !NORMAL_TEX
    return n;
#else
    let sample = textureSample(normal_tex, normal_smp, in.uv).xyz * 2.0 - 1.0;
    let scaled = normalize(vec3<f32>(sample.xy * normal_scale, sample.z));
    let dp1 = dpdx(in.world_pos);
    let dp2 = dpdy(in.world_pos);
    let duv1 = dpdx(in.uv);
    let duv2 = dpdy(in.uv);
    var t: vec3<f32>;
    var b: vec3<f32>;
    if in.tangent.w != 0.0 {
        t = normalize(in.tangent.xyz - n * dot(n, in.tangent.xyz));
        b = cross(n, t) * in.tangent.w;
    } else {
        let dp2perp = cross(dp2, n);
        let dp1perp = cross(n, dp1);
        let tt = dp2perp * duv1.x + dp1perp * duv2.x;
        let bb = dp2perp * duv1.y + dp1perp * duv2.y;
        let inv = inverseSqrt(max(max(dot(tt, tt), dot(bb, bb)), 1e-20));
        t = tt * inv;
        // glTF's V runs down the image while normal maps put +Y (green) up
        // the image, so the bitangent is -dP/dv.
        b = -bb * inv;
    }
    let mapped = t * scaled.x + b * scaled.y + n * scaled.z;
    // A degenerate frame (zero-area UVs) falls back to the geometric normal.
    if dot(mapped, mapped) < 1e-12 {
        return n;
    }
    return normalize(mapped);
#endif
}

@fragment
fn fs_main(in: VsOut, @builtin(front_facing) front: bool) -> @location(0) vec4<f32> {
    let k = fs_consts(in);
    var base = k.base_color;
#if BASE_COLOR_TEX
    base = textureSample(base_color_tex, base_color_smp, in.uv) * base;
#endif
#if VERTEX_COLORS
    base = base * in.color;
#endif
    if ALPHA_MODE == 1u && base.a < k.params.z {
        discard;
    }
    var metallic = k.params.x;
    var roughness = k.params.y;
#if METAL_ROUGH_TEX
    let mr = textureSample(metal_rough_tex, metal_rough_smp, in.uv);
    metallic = metallic * mr.b;
    roughness = roughness * mr.g;
#endif
    metallic = clamp(metallic, 0.0, 1.0);
    roughness = clamp(roughness, 0.03, 1.0);
    var ao = 1.0;
#if OCCLUSION_TEX
    ao = 1.0 + k.params.w * (textureSample(occlusion_tex, occlusion_smp, in.uv).r - 1.0);
#endif
    var emissive = k.emissive.rgb;
#if EMISSIVE_TEX
    emissive = textureSample(emissive_tex, emissive_smp, in.uv).rgb * emissive;
#endif

    let n = shading_normal(in, front, k.emissive.w);
    let v = normalize(k.camera - in.world_pos);
    let n_v = max(abs(dot(n, v)), 1e-4);
    let a = roughness * roughness;
    let f0 = mix(vec3<f32>(0.04), base.rgb, metallic);
    let diffuse_color = base.rgb * (1.0 - metallic);

    var color = k.ambient.rgb * diffuse_color * ao + emissive;
    for (var i = 0u; i < LIGHT_COUNT; i += 1u) {
        let light = light_at(in, i);
        var l: vec3<f32>;
        var radiance = light.color.rgb;
        if ((LIGHT_KINDS >> i) & 1u) != 0u {
            let to_light = light.position.xyz - in.world_pos;
            let d2 = max(dot(to_light, to_light), 1e-8);
            l = to_light * inverseSqrt(d2);
            var window = 1.0;
            if ((LIGHT_KINDS >> (i + 4u)) & 1u) != 0u {
                let r = d2 / (light.color.w * light.color.w);
                window = clamp(1.0 - r * r, 0.0, 1.0);
            }
            radiance = radiance * window / d2;
        } else {
            // Unit length already (vk::draw::frame_uniforms): a normalize
            // per pixel cost 2.8% of the peer room's frame on lavapipe.
            l = -light.position.xyz;
        }
        let n_l = dot(n, l);
        if n_l <= 0.0 {
            continue;
        }
        let h = normalize(l + v);
        let n_h = max(dot(n, h), 0.0);
        let f = fresnel_schlick(f0, max(dot(v, h), 0.0));
        let spec = f * d_ggx(n_h, a) * v_smith(n_v, n_l, a);
        let diff = (vec3<f32>(1.0) - f) * diffuse_color / PI;
        color += (diff + spec) * radiance * n_l;
    }
#if REFLECTIONS
    let r = reflect(-v, n);
    let pa = probe_box(in, 0u);
    let sky_rgb = sky(in);
    let lods = probe_lods(in);
#if CONTAINED
    let dir = box_project_contained(in.world_pos, r, pa.box_min.xyz, pa.box_max.xyz, pa.capture.xyz);
#else
#if REFLECTIONS == 2
    let dir = box_project_tol(in.world_pos, r, pa.box_min.xyz, pa.box_max.xyz, pa.capture.xyz, vec3<f32>(pa.box_min.w, pa.box_max.w, pa.params.y));
#else
    let dir = r;
#endif
#endif
#if METAL_ROUGH_TEX
    let lod_a = roughness_to_lod(roughness, u32(pa.params.x));
#else
    let lod_a = lods.x;
#endif
    let env_a_raw = textureSampleLevel(probe_cube, probe_smp, dir, lod_a);
    var radiance = probe_radiance(env_a_raw, sky_rgb);
#if REFLECTIONS == 2
#if !CONTAINED
    let f_a = probe_influence(in.world_pos, pa.box_min.xyz, pa.box_max.xyz, pa.capture.w);
#if PROBES == 2
    let pb = probe_box(in, 1u);
    let tol_a = vec3<f32>(pa.box_min.w, pa.box_max.w, pa.params.y);
    let tol_b = vec3<f32>(pb.box_min.w, pb.box_max.w, pb.params.y);
#if METAL_ROUGH_TEX
    let lod_b = roughness_to_lod(roughness, u32(pb.params.x));
#else
    let lod_b = lods.y;
#endif
    let dir_b = box_project_tol(in.world_pos, r, pb.box_min.xyz, pb.box_max.xyz, pb.capture.xyz, tol_b);
    let env_b_raw = textureSampleLevel(probe_cube_b, probe_smp, dir_b, lod_b);
    var env_b = probe_radiance(env_b_raw, sky_rgb);
    // Through an opening: where one probe's ray leaves its box into the
    // other's box and the cube saw geometry beyond its box there, the ray
    // goes on in the other probe, box-projected from the exit point.
    let on_a = probe_continues(in.world_pos, dir, pa.box_min.xyz, pa.box_max.xyz, pa.capture.xyz, tol_a, pb.box_min.xyz, pb.box_max.xyz, tol_b);
    let dir_ab = box_project_tol(pa.capture.xyz + dir, r, pb.box_min.xyz, pb.box_max.xyz, pb.capture.xyz, tol_b);
    let via_b = probe_radiance(textureSampleLevel(probe_cube_b, probe_smp, dir_ab, lod_b), sky_rgb);
    radiance = mix(radiance, via_b, on_a * probe_opening(env_a_raw));
    let on_b = probe_continues(in.world_pos, dir_b, pb.box_min.xyz, pb.box_max.xyz, pb.capture.xyz, tol_b, pa.box_min.xyz, pa.box_max.xyz, tol_a);
    let dir_ba = box_project_tol(pb.capture.xyz + dir_b, r, pa.box_min.xyz, pa.box_max.xyz, pa.capture.xyz, tol_a);
    let via_a = probe_radiance(textureSampleLevel(probe_cube, probe_smp, dir_ba, lod_a), sky_rgb);
    env_b = mix(env_b, via_a, on_b * probe_opening(env_b_raw));
    let w = probe_blend_weights(f_a, probe_influence(in.world_pos, pb.box_min.xyz, pb.box_max.xyz, pb.capture.w));
    radiance = w.x * radiance + w.y * env_b + w.z * sky_rgb;
#else
    radiance = f_a * radiance + (1.0 - f_a) * sky_rgb;
#endif
#endif
#endif
#if PLANAR
    let screen = in.clip.xy / k.framebuffer;
    let planar_dyn = textureSampleLevel(planar_tex, planar_smp, screen, dynamic_lod(roughness, textureNumLevels(planar_tex)));
    radiance = mix(radiance, planar_dyn.rgb, clamp(planar_dyn.a, 0.0, 1.0));
#endif
#if DYN_CUBE
    let cube_dyn = textureSampleLevel(dyn_cube, dyn_cube_smp, dir, dynamic_lod(roughness, textureNumLevels(dyn_cube)));
    radiance = mix(radiance, cube_dyn.rgb, clamp(cube_dyn.a, 0.0, 1.0));
#endif
    color += radiance * env_brdf_approx(f0, roughness, n_v) * k.reflection * ao;
#endif
    var alpha = 1.0;
    if ALPHA_MODE == 2u {
        alpha = base.a;
    } else if seen_through_opening(in.world_pos, 0u) {
        // Seen by a probe beyond its box: an opening (probe_opening).
        alpha = 2.0;
    }
#if DEBUG_DIRECTION
#if PROBES == 2
    // Each probe's lookup direction, its length 1 + that probe's weight
    // (DEBUG_DIRECTION 1: the draw's first probe, 2: its second), so the
    // test reads both the box projection and the blend from RGB alone.
#if DEBUG_DIRECTION == 2
    return vec4<f32>(normalize(dir_b) * (1.0 + w.y), alpha);
#else
    return vec4<f32>(normalize(dir) * (1.0 + w.x), alpha);
#endif
#else
    return vec4<f32>(dir, alpha);
#endif
#else
#if TONEMAP
    // An sRGB output encodes in the hardware, and we stay linear; a UNORM
    // one (SRGB_ENCODE) takes the curve here.
    return vec4<f32>(output_encoding(tone_map(color * k.ambient.w), 0u), alpha);
#else
    return vec4<f32>(color, alpha);
#endif
#endif
}
