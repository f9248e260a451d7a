//! The command line's contract: exit codes and messages for misuse, missing
//! files, bad scenes and a machine without a Vulkan driver.

use crate::common;
use common::*;

fn code_and_stderr(args: &[&str]) -> (Option<i32>, String) {
    let o = run(refllab().args(args));
    (o.status.code(), String::from_utf8_lossy(&o.stderr).into_owned())
}

#[test]
fn usage_errors_exit_2_without_a_panic() {
    for args in [
        &["render", "--size", "0x0"][..],
        &["render", "--size", "640"],
        &["render", "--frames", "0"],
        &["render", "--msaa", "3"],
        &["render", "--pre-rotate", "45"],
        &["render", "--no-such-flag"],
        &["no-such-command"],
    ] {
        let (code, err) = code_and_stderr(args);
        assert_eq!(code, Some(2), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        assert!(err.to_lowercase().contains("usage"), "{args:?} should print usage: {err}");
    }
}

#[test]
fn a_missing_scene_file_is_a_usage_error() {
    let (code, err) = code_and_stderr(&["render", "/no/such/scene.gltf", "--size", "32x32"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("/no/such/scene.gltf"), "{err}");
}

#[test]
fn a_bad_scene_exits_3_naming_a_json_pointer() {
    let dir = out_dir();
    let path = dir.join("bad_index.gltf");
    // One triangle whose index 7 points past its 3 vertices.
    let positions: Vec<u8> = [0f32, 0., 0., 1., 0., 0., 0., 1., 0.].iter().flat_map(|f| f.to_le_bytes()).collect();
    let indices: Vec<u8> = [0u16, 1, 7, 0].iter().flat_map(|i| i.to_le_bytes()).collect();
    let mut bytes = positions.clone();
    bytes.extend(&indices);
    let b64 = base64_encode(&bytes);
    let json = format!(
        r#"{{"asset":{{"version":"2.0"}},"scene":0,"scenes":[{{"nodes":[0]}}],"nodes":[{{"mesh":0}}],
        "meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}},"indices":1}}]}}],
        "buffers":[{{"byteLength":{},"uri":"data:application/octet-stream;base64,{b64}"}}],
        "bufferViews":[{{"buffer":0,"byteOffset":0,"byteLength":36}},{{"buffer":0,"byteOffset":36,"byteLength":6}}],
        "accessors":[{{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[1,1,0]}},
                     {{"bufferView":1,"componentType":5123,"count":3,"type":"SCALAR"}}]}}"#,
        bytes.len()
    );
    std::fs::write(&path, json).expect("write");
    let (code, err) = code_and_stderr(&["render", path.to_str().expect("utf-8"), "--size", "32x32"]);
    assert_eq!(code, Some(3), "{err}");
    assert!(err.contains("/meshes/0/primitives/0/indices"), "{err}");
}

#[test]
fn no_vulkan_driver_exits_1_and_says_how_to_install_lavapipe() {
    let o = run(refllab()
        .args(["render", "--size", "32x32", "--out"])
        .arg(out_dir().join("never.png"))
        .env("VK_DRIVER_FILES", "/nonexistent/icd.json")
        .env("VK_ICD_FILENAMES", "/nonexistent/icd.json"));
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(err.contains("apt-get install mesa-vulkan-drivers"), "{err}");
}

#[test]
fn devices_lists_lavapipe_with_its_timestamp_period() {
    let o = run(refllab().arg("devices"));
    let out = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    assert!(out.contains("llvmpipe") && out.contains("(cpu)"), "{out}");
    assert!(out.contains("timestampPeriod 1 ns"), "{out}");
    assert!(out.contains("memory type 0"), "{out}");
}

fn base64_encode(bytes: &[u8]) -> String {
    const T: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut s = String::new();
    for c in bytes.chunks(3) {
        let n = (u32::from(c[0]) << 16) | (u32::from(*c.get(1).unwrap_or(&0)) << 8) | u32::from(*c.get(2).unwrap_or(&0));
        for i in 0..4 {
            if i <= c.len() {
                s.push(T[(n >> (18 - 6 * i)) as usize & 63] as char);
            } else {
                s.push('=');
            }
        }
    }
    s
}

#[test]
fn hdr_out_writes_a_finite_exr_of_the_requested_size() {
    let dir = out_dir();
    let exr = dir.join("cli-hdr.exr");
    let png = dir.join("cli-hdr.png");
    let _ = std::fs::remove_file(&exr);
    let o = run(refllab().args(["render", "--size", "40x24", "--out"]).arg(&png).arg("--hdr-out").arg(&exr));
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let img = exr::prelude::read_first_rgba_layer_from_file(
        &exr,
        |res, _| (res.width(), res.height(), Vec::new()),
        |(_, _, v): &mut (usize, usize, Vec<f32>), _pos, (r, g, b, _a): (f32, f32, f32, f32)| v.extend([r, g, b]),
    )
    .expect("read exr");
    let (w, h, v) = &img.layer_data.channel_data.pixels;
    assert_eq!((*w, *h, v.len()), (40, 24, 40 * 24 * 3));
    assert!(v.iter().all(|x| x.is_finite() && *x >= 0.0));
    assert!(v.iter().any(|x| *x > 1.0), "an HDR frame of the lit room has values above 1");
}

#[test]
fn device_can_be_chosen_by_index_or_name_and_a_wrong_one_lists_the_choices() {
    for d in ["0", "llvmpipe"] {
        let o = run(refllab().args(["render", "--size", "16x16", "--device", d, "--out"]).arg(out_dir().join(format!("dev-{d}.png"))));
        assert_eq!(o.status.code(), Some(0), "--device {d}: {}", text(&o));
    }
    let o = run(refllab().args(["render", "--size", "16x16", "--device", "mali-g76", "--out"]).arg(out_dir().join("dev-x.png")));
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(String::from_utf8_lossy(&o.stderr).contains("[0] llvmpipe"), "{}", text(&o));
}

#[test]
fn out_of_device_memory_exits_1_naming_what_was_being_allocated() {
    let o = run(refllab().args(["render", "--size", "32x32", "--out"]).arg(out_dir().join("oom.png")).env("REFLLAB_MEMORY_LIMIT", "65536"));
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("out of device memory while allocating"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn truth_writes_the_reflection_term_and_its_mask_and_refuses_a_bad_budget() {
    let dir = out_dir();
    let exr = dir.join("truth.exr");
    let o = run(refllab().args(["truth", "--size", "16x9", "--max-samples", "16", "--out"]).arg(&exr));
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let img = exr::prelude::read_first_rgba_layer_from_file(
        &exr,
        |res, _| (res.width(), res.height(), Vec::new()),
        |(_, _, px): &mut (usize, usize, Vec<f32>), _, (r, g, b, _a): (f32, f32, f32, f32)| px.extend([r, g, b]),
    )
    .expect("read the EXR");
    let (w, h, px) = img.layer_data.channel_data.pixels;
    assert_eq!((w, h), (16, 9));
    // The built-in room reflects everywhere: finite, non-negative, and not all black.
    assert!(px.iter().all(|v| v.is_finite() && *v >= 0.0) && px.iter().any(|&v| v > 0.01));
    let mask = image::open(dir.join("truth.mask.png")).expect("mask").to_luma8();
    assert_eq!(mask.dimensions(), (16, 9));
    assert!(image::open(dir.join("truth.png")).is_ok());
    // Control: a zero budget is a usage error, not a run that never ends.
    let (code, err) = code_and_stderr(&["truth", "--size", "16x9", "--error-budget", "0"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("error budget"), "{err}");
}

#[test]
fn pre_rotate_turns_the_frame_in_the_native_size_and_refuses_the_reflection_output() {
    let dir = out_dir();
    let (upright, turned) = (dir.join("cli-upright.png"), dir.join("cli-turned.png"));
    let o = run(refllab().args(["render", "--size", "64x36", "--out"]).arg(&upright));
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let o = run(refllab().args(["render", "--size", "36x64", "--pre-rotate", "90", "--out"]).arg(&turned));
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let (up, tu) = (image::open(&upright).expect("png").to_rgba8(), image::open(&turned).expect("png").to_rgba8());
    assert_eq!(tu.dimensions(), (36, 64));
    // Turned back a quarter anticlockwise, it is the upright frame, within
    // the mip choice of coarse derivatives (the planar_reach test measures it).
    let back = image::imageops::rotate270(&tu);
    let mean = back.as_raw().iter().zip(up.as_raw()).map(|(a, b)| f64::from(a.abs_diff(*b))).sum::<f64>() / up.as_raw().len() as f64;
    assert!(mean < 0.5, "turned back, the frame is {mean:.3} codes off on average");
    let (code, err) = code_and_stderr(&["render", "--size", "36x64", "--pre-rotate", "90", "--output", "reflection"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("--pre-rotate"), "{err}");
}
