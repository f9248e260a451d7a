// mesh.wgsl's stage interface and the constants its fragment stage reads,
// included where they stood (WGSL declarations are order-free, but keeping
// the expanded text in place keeps every module's SPIR-V unchanged).
//
// VsOut carries the interpolated surface and, with FLAT_CONSTANTS, every
// uniform fs_main reads as a flat varying; fs_consts, light_at, probe_box,
// sky and probe_lods hide which of the two the key chose, so fs_main reads
// its constants one way whichever it is.

struct VsOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world_pos: vec3<f32>,
    @location(1) normal: vec3<f32>,
#if UVS
    @location(2) uv: vec2<f32>,
#endif
#if NORMAL_TEX
    @location(3) tangent: vec4<f32>,
#endif
#if VERTEX_COLORS
    @location(4) color: vec4<f32>,
#endif
#if FLAT_CONSTANTS
    // What fs_consts, light_at and probe_box return, as written by vs_main.
    @location(5) @interpolate(flat) k_base_color: vec4<f32>,
    @location(6) @interpolate(flat) k_emissive: vec4<f32>,
    @location(7) @interpolate(flat) k_params: vec4<f32>,
    // x: reflection amount; yz: framebuffer size.
    @location(8) @interpolate(flat) k_extra: vec4<f32>,
    @location(9) @interpolate(flat) k_camera: vec4<f32>,
    @location(10) @interpolate(flat) k_ambient: vec4<f32>,
    @location(11) @interpolate(flat) k_light0_position: vec4<f32>,
    @location(12) @interpolate(flat) k_light0_color: vec4<f32>,
    @location(13) @interpolate(flat) k_light1_position: vec4<f32>,
    @location(14) @interpolate(flat) k_light1_color: vec4<f32>,
    @location(15) @interpolate(flat) k_light2_position: vec4<f32>,
    @location(16) @interpolate(flat) k_light2_color: vec4<f32>,
    @location(17) @interpolate(flat) k_light3_position: vec4<f32>,
    @location(18) @interpolate(flat) k_light3_color: vec4<f32>,
#if REFLECTIONS
    @location(19) @interpolate(flat) k_a_box_min: vec4<f32>,
    @location(20) @interpolate(flat) k_a_box_max: vec4<f32>,
    @location(21) @interpolate(flat) k_a_capture: vec4<f32>,
    @location(22) @interpolate(flat) k_a_params: vec4<f32>,
    @location(23) @interpolate(flat) k_sky: vec4<f32>,
    @location(24) @interpolate(flat) k_lods: vec4<f32>,
#if PROBES == 2
    @location(25) @interpolate(flat) k_b_box_min: vec4<f32>,
    @location(26) @interpolate(flat) k_b_box_max: vec4<f32>,
    @location(27) @interpolate(flat) k_b_capture: vec4<f32>,
    @location(28) @interpolate(flat) k_b_params: vec4<f32>,
#endif
#endif
#endif
}

// The uniforms fs_main reads, from the uniform blocks or, with
// FLAT_CONSTANTS, from the flat varyings vs_main copied them into. Why the
// copy: Mesa 22.3's llvmpipe turns every fragment-stage uniform load into a
// per-lane gather with a bounds check (it cannot assume lane 0 is live), about
// twenty instructions per scalar per eight pixels, where a flat input is one
// broadcast per triangle. On a tiler the copy would be the wrong trade (the
// varyings go through memory per vertex; uniforms sit in registers), so the
// key is chosen per driver.
struct Consts {
    base_color: vec4<f32>,
    emissive: vec4<f32>,  // rgb: emissive factor; w: normal scale
    params: vec4<f32>,    // metallic, roughness, alpha cutoff, occlusion strength
    reflection: f32,      // material.extra.x
    framebuffer: vec2<f32>,
    camera: vec3<f32>,
    ambient: vec4<f32>,   // rgb: ambient radiance; w: exposure
}

fn fs_consts(in: VsOut) -> Consts {
#if FLAT_CONSTANTS
    return Consts(in.k_base_color, in.k_emissive, in.k_params, in.k_extra.x, in.k_extra.yz, in.k_camera.xyz, in.k_ambient);
#else
    return Consts(material.base_color, material.emissive, material.params, material.extra.x, vec2<f32>(frame.light_count.yz), frame.camera_pos.xyz, frame.ambient);
#endif
}

fn light_at(in: VsOut, i: u32) -> Light {
#if FLAT_CONSTANTS
    switch i {
        case 0u: { return Light(in.k_light0_position, in.k_light0_color); }
        case 1u: { return Light(in.k_light1_position, in.k_light1_color); }
        case 2u: { return Light(in.k_light2_position, in.k_light2_color); }
        default: { return Light(in.k_light3_position, in.k_light3_color); }
    }
#else
    return frame.lights[i];
#endif
}

#if REFLECTIONS
// Probe `i` (0: the draw's first, 1: its second) and the sky.
fn probe_box(in: VsOut, i: u32) -> ProbeBox {
#if FLAT_CONSTANTS
#if PROBES == 2
    if i == 1u {
        return ProbeBox(in.k_b_box_min, in.k_b_box_max, in.k_b_capture, in.k_b_params);
    }
#endif
    return ProbeBox(in.k_a_box_min, in.k_a_box_max, in.k_a_capture, in.k_a_params);
#else
    if i == 1u {
        return probes.b;
    }
    return probes.a;
#endif
}

fn sky(in: VsOut) -> vec3<f32> {
#if FLAT_CONSTANTS
    return in.k_sky.rgb;
#else
    return probes.sky.rgb;
#endif
}

fn probe_lods(in: VsOut) -> vec4<f32> {
#if FLAT_CONSTANTS
    return in.k_lods;
#else
    return pc.lods;
#endif
}
#endif
