//! The WGSL twin (`shaders/common/box_projection.wgsl`) parses and validates
//! with naga when included in a shader, defines every twin function, and
//! has the same constants, bit for bit, as the Rust twin. (Files in
//! shaders/common/ are not compiled on their own; the GPU-versus-CPU pixel
//! test compares the results.)

use naga::valid::{Capabilities, ValidationFlags, Validator};

use super::box_projection::{EPS, T_NEVER, TOL_BOX, TOL_MIN, TOL_ULPS};

const COMMON: &str = include_str!("../../shaders/common/box_projection.wgsl");

/// A compute shader that includes the file (as shaders/build.rs would) and
/// calls every function, so unused-function pruning cannot hide an error.
fn wrapped() -> String {
    format!(
        r#"{COMMON}
@group(0) @binding(0) var<storage, read_write> out_buf: array<vec4<f32>, 8>;

@compute @workgroup_size(1)
fn main() {{
    let p = vec3<f32>(0.25, 0.5, -0.125);
    let r = reflect(vec3<f32>(0.6, -0.8, 0.0), vec3<f32>(0.0, 1.0, 0.0));
    let bmin = vec3<f32>(-1.0, 0.0, -2.0);
    let bmax = vec3<f32>(3.0, 2.5, 2.0);
    let c = vec3<f32>(0.5, 1.0, 0.0);
    out_buf[0] = vec4<f32>(box_project(p, r, bmin, bmax, c), 1.0);
    out_buf[1] = vec4<f32>(box_project_rel(p - c, r, bmin - c, bmax - c, box_tolerance(bmin, bmax)), 1.0);
    out_buf[2] = vec4<f32>(guard_direction(vec3<f32>(0.0, -0.0, 1e-30)), polished_lod(roughness_to_lod(0.5, 9u)));
    out_buf[3] = vec4<f32>(probe_blend_weights(probe_influence(p, bmin, bmax, 0.4), 0.5), 0.0);
    out_buf[4] = vec4<f32>(box_project_contained(p, r, bmin, bmax, c), 1.0);
    out_buf[5] = vec4<f32>(probe_continues(p, r, bmin, bmax, c, box_tolerance(bmin, bmax), bmax, bmax + 1.0, box_tolerance(bmax, bmax + 1.0)));
}}
"#
    )
}

fn module() -> naga::Module {
    let src = wrapped();
    let module =
        naga::front::wgsl::parse_str(&src).unwrap_or_else(|e| panic!("{}", e.emit_to_string_with_path(&src, "box_projection.wgsl")));
    Validator::new(ValidationFlags::all(), Capabilities::empty())
        .validate(&module)
        .unwrap_or_else(|e| panic!("{}", e.emit_to_string_with_path(&src, "box_projection.wgsl")));
    module
}

#[test]
fn wgsl_twin_parses_and_validates() {
    let m = module();
    let names: Vec<&str> = m.functions.iter().filter_map(|(_, f)| f.name.as_deref()).collect();
    for f in [
        "guard_direction",
        "box_tolerance",
        "box_project_rel",
        "box_project",
        "box_project_contained",
        "roughness_to_lod",
        "polished_lod",
        "probe_influence",
        "probe_blend_weights",
        "probe_continues",
    ] {
        assert!(names.contains(&f), "{f} missing from box_projection.wgsl (has {names:?})");
    }
}

#[test]
fn wgsl_twin_has_the_same_constants() {
    let m = module();
    let value = |name: &str| -> f32 {
        let (_, k) = m.constants.iter().find(|(_, k)| k.name.as_deref() == Some(name)).unwrap_or_else(|| panic!("no const {name}"));
        match m.global_expressions[k.init] {
            naga::Expression::Literal(naga::Literal::F32(v)) => v,
            ref e => panic!("{name}: not an f32 literal: {e:?}"),
        }
    };
    for (name, want) in
        [("BP_EPS", EPS), ("BP_TOL_BOX", TOL_BOX), ("BP_TOL_ULPS", TOL_ULPS), ("BP_TOL_MIN", TOL_MIN), ("BP_T_NEVER", T_NEVER)]
    {
        assert_eq!(value(name).to_bits(), want.to_bits(), "{name}");
    }
}

#[test]
fn a_wgsl_error_fails_the_test() {
    // The harness itself must catch errors: a broken copy is refused.
    let broken = wrapped().replace("let g = guard_direction(r);", "let g = guard_direction(r, 1.0);");
    assert_ne!(broken, wrapped(), "the replacement should hit");
    let refused = match naga::front::wgsl::parse_str(&broken) {
        Err(_) => true,
        Ok(m) => Validator::new(ValidationFlags::all(), Capabilities::empty()).validate(&m).is_err(),
    };
    assert!(refused);
}
