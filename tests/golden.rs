//! Golden-image tests: render with `--validate` on lavapipe and compare with
//! references in tests/golden/ by mean FLIP. Every render must also pass
//! validation (exit 0 means no error, no disallowed warning, no NaN/Inf).

mod common;
use common::*;

fn golden(name: &str, scene: Option<&str>, size: &str, extra: &[&str], threshold: f32) {
    let out = out_dir().join(format!("{name}.png"));
    let mut cmd = refllab();
    cmd.arg("render");
    if let Some(s) = scene {
        cmd.arg(repo().join(s));
    }
    cmd.args(["--size", size, "--validate", "--out"]).arg(&out).args(extra);
    let o = run(&mut cmd);
    assert_eq!(o.status.code(), Some(0), "{name}: {}", text(&o));
    assert!(String::from_utf8_lossy(&o.stdout).contains("validation: 0 error(s), 0 disallowed warning(s), 0 non-finite"), "{}", text(&o));
    let mean = compare_golden(name, &out, threshold);
    eprintln!("{name}: mean FLIP {mean:.5}");
}

#[test]
fn builtin_room() {
    golden("room", None, "256x144", &[], 0.02);
}

#[test]
fn builtin_room_without_reflections() {
    golden("room-reflections-off", None, "256x144", &["--reflections", "off"], 0.02);
}

#[test]
fn builtin_room_with_infinite_reflections() {
    golden("room-reflections-infinite", None, "256x144", &["--reflections", "infinite"], 0.02);
}

#[test]
fn builtin_room_with_ggx_prefilter() {
    golden("room-ggx", None, "256x144", &["--prefilter", "ggx"], 0.02);
}

#[test]
fn builtin_room_with_the_talks_gaussian_prefilter() {
    golden("room-gaussian", None, "256x144", &["--prefilter", "gaussian"], 0.02);
}

/// Also the README's picture.
#[test]
fn builtin_room_640x360() {
    golden("room-640x360", None, "640x360", &[], 0.02);
}

#[test]
fn builtin_room_msaa4() {
    golden("room-msaa4", None, "256x144", &["--msaa", "4"], 0.02);
}

#[test]
fn builtin_room_animated_frame() {
    // Frame 30 of the animation: the dynamic ring has moved since frame 0.
    golden("room-frame30", None, "256x144", &["--frames", "30"], 0.02);
}

#[test]
fn khronos_box() {
    golden("box", Some("tests/data/khronos/Box.gltf"), "160x160", &[], 0.02);
}

#[test]
fn khronos_box_textured() {
    golden("box-textured", Some("tests/data/khronos/BoxTextured.gltf"), "160x160", &[], 0.02);
}

#[test]
fn khronos_duck() {
    golden("duck", Some("tests/data/khronos/Duck.gltf"), "192x192", &[], 0.02);
}

#[test]
fn khronos_texture_coordinate_test() {
    golden("texture-coordinate-test", Some("tests/data/khronos/TextureCoordinateTest.gltf"), "192x192", &[], 0.02);
}

#[test]
fn mirrored_boxes_keep_their_outside_faces() {
    golden("mirrored-boxes", Some("tests/data/mirrored_boxes.gltf"), "192x128", &[], 0.02);
}

/// The talk's workflow: export the bake, then render with the exported faces
/// instead of baking; the picture must not change.
#[test]
fn an_exported_then_imported_cubemap_renders_like_the_bake() {
    let out = out_dir();
    let dir = out.join("exported-probe");
    let _ = std::fs::remove_dir_all(&dir);
    let o = run(refllab().args(["bake", "--probe-size", "64", "--out"]).arg(&dir));
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    assert!(dir.join("px_mip0.exr").exists() && dir.join("nz_mip6.png").exists());
    let baked = out.join("cubemap-baked.png");
    let imported = out.join("cubemap-imported.png");
    let o = run(refllab().args(["render", "--size", "160x90", "--probe-size", "64", "--out"]).arg(&baked));
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let o = run(refllab().args(["render", "--size", "160x90", "--validate", "--cubemap"]).arg(&dir).arg("--out").arg(&imported));
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let e = flip_between(&baked, &imported);
    // The control: without reflections the picture differs by far more.
    let off = out.join("cubemap-off.png");
    let o = run(refllab().args(["render", "--size", "160x90", "--reflections", "off", "--out"]).arg(&off));
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let control = flip_between(&baked, &off);
    eprintln!("mean FLIP baked/imported {e:.5}, baked/off {control:.5}");
    assert!(e < 0.005 && control > 10.0 * e.max(1e-4), "mean FLIP {e} between baked and imported, {control} against no reflections");
}

/// Two probes declared in node extras; each box reflects through its own.
#[test]
fn two_probes_from_node_extras() {
    golden("two-probes", Some("tests/data/two_probes.gltf"), "192x128", &[], 0.02);
}
