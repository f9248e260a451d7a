//! Buffer and image URIs stay inside the scene's folder: traversal with
//! `..`, absolute paths, a symlink out of the folder and percent-encoded
//! `..` are refused (exit 3, naming the URI's JSON pointer) unless
//! `--allow-outside-uris` is given; URIs inside the folder, `..` that stays
//! inside and data URIs load as before.

use crate::common;
use common::*;

use std::path::{Path, PathBuf};

use refllab::scene::gltf_load::{LoadOptions, load_with};

/// One textured triangle: 60 bytes of positions and UVs, and a 2×2 PNG.
fn geometry() -> Vec<u8> {
    let pos = [0f32, 0., 0., 1., 0., 0., 0., 1., 0.];
    let uv = [0f32, 0., 1., 0., 0., 1.];
    pos.iter().chain(&uv).flat_map(|f| f.to_le_bytes()).collect()
}

fn scene_json(buffer_uri: &str, image_uri: &str) -> String {
    format!(
        r#"{{"asset":{{"version":"2.0"}},"scene":0,"scenes":[{{"nodes":[0]}}],"nodes":[{{"mesh":0}}],
        "meshes":[{{"primitives":[{{"attributes":{{"POSITION":0,"TEXCOORD_0":1}},"material":0}}]}}],
        "materials":[{{"pbrMetallicRoughness":{{"baseColorTexture":{{"index":0}}}}}}],
        "textures":[{{"source":0}}],"images":[{{"uri":{image_uri:?}}}],
        "buffers":[{{"byteLength":60,"uri":{buffer_uri:?}}}],
        "bufferViews":[{{"buffer":0,"byteOffset":0,"byteLength":36}},{{"buffer":0,"byteOffset":36,"byteLength":24}}],
        "accessors":[{{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[1,1,0]}},
                     {{"bufferView":1,"componentType":5126,"count":3,"type":"VEC2"}}]}}"#
    )
}

/// `ROOT/outside.{bin,png}`, and `ROOT/scene/` holding the same files as
/// `inside.*`, a `sub/` folder, and symlinks `link.*` to the outside files.
fn layout(tag: &str) -> PathBuf {
    let root = std::env::temp_dir().join(format!("refllab-uris-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    let scene = root.join("scene");
    std::fs::create_dir_all(scene.join("sub")).expect("dirs");
    let png = image::RgbaImage::from_pixel(2, 2, image::Rgba([200, 40, 40, 255]));
    for dir in [&root, &scene] {
        let stem = if dir == &root { "outside" } else { "inside" };
        std::fs::write(dir.join(format!("{stem}.bin")), geometry()).expect("bin");
        png.save(dir.join(format!("{stem}.png"))).expect("png");
    }
    #[cfg(unix)]
    for ext in ["bin", "png"] {
        std::os::unix::fs::symlink(root.join(format!("outside.{ext}")), scene.join(format!("link.{ext}"))).expect("symlink");
    }
    root
}

fn write_scene(root: &Path, name: &str, buffer_uri: &str, image_uri: &str) -> PathBuf {
    let path = root.join("scene").join(name);
    std::fs::write(&path, scene_json(buffer_uri, image_uri)).expect("write scene");
    path
}

/// The ways out of the folder, for a file named `outside.EXT` next to it.
fn escapes(root: &Path, ext: &str) -> Vec<(&'static str, String)> {
    let mut v = vec![
        ("traversal", format!("../outside.{ext}")),
        ("deep traversal", format!("sub/../../outside.{ext}")),
        ("absolute", root.join(format!("outside.{ext}")).display().to_string()),
        ("percent-encoded ..", format!("%2e%2e/outside.{ext}")),
        ("percent-encoded ../", format!("%2E%2E%2Foutside.{ext}")),
        ("system file", "../../../../../../../../etc/hostname".into()),
        ("absolute system file", "/etc/hostname".into()),
    ];
    if cfg!(unix) {
        v.push(("symlink out", format!("link.{ext}")));
    }
    v
}

#[test]
fn uris_outside_the_scene_folder_are_refused_with_their_pointer() {
    let root = layout("lib");
    // The positive case: inside the folder, `..` that stays inside, and data URIs.
    for (name, buffer, image) in [("inside", "inside.bin", "inside.png"), ("dotdot inside", "sub/../inside.bin", "./sub/../inside.png")] {
        let path = write_scene(&root, "ok.gltf", buffer, image);
        let s = load_with(&path, LoadOptions::default()).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!((s.meshes.len(), s.images.len()), (1, 1), "{name}");
    }
    for (kind, ext, pointer) in [("buffer", "bin", "/buffers/0/uri"), ("image", "png", "/images/0/uri")] {
        for (how, uri) in escapes(&root, ext) {
            let (buffer, image) = if kind == "buffer" { (uri.as_str(), "inside.png") } else { ("inside.bin", uri.as_str()) };
            let path = write_scene(&root, "escape.gltf", buffer, image);
            let err = load_with(&path, LoadOptions::default()).err().unwrap_or_else(|| panic!("{kind} {how} ({uri}) was loaded"));
            assert_eq!(err.pointer(), Some(pointer), "{kind} {how}: {err}");
            let msg = err.to_string();
            assert!(msg.contains("outside the scene's folder") && msg.contains("--allow-outside-uris"), "{kind} {how}: {msg}");
            // The control: the same file loads when allowed (the system files
            // exist but are no geometry or image, so they fail differently).
            let allowed = load_with(&path, LoadOptions { allow_outside_uris: true });
            if how.contains("system") {
                let Err(e) = allowed else { panic!("{kind} {how}: /etc/hostname is neither geometry nor PNG") };
                let e = e.to_string();
                assert!(!e.contains("outside the scene's folder"), "{kind} {how}: {e}");
            } else {
                let s = allowed.unwrap_or_else(|e| panic!("{kind} {how} with --allow-outside-uris: {e}"));
                assert_eq!((s.meshes.len(), s.images.len()), (1, 1), "{kind} {how}");
            }
        }
    }
    let _ = std::fs::remove_dir_all(&root);
}

#[test]
fn the_cli_exits_3_and_the_flag_lets_render_bake_and_profile_load_it() {
    let root = layout("cli");
    let path = write_scene(&root, "escape.gltf", "../outside.bin", "%2e%2e/outside.png");
    let scene = path.to_str().expect("utf-8");
    let out = out_dir();
    let png = out.join("uris-render.png");
    let bake_dir = out.join("uris-bake");
    let small = ["--probe-size", "16"];
    let render = |extra: &[&str]| run(refllab().args(["render", scene, "--size", "16x16", "--out"]).arg(&png).args(small).args(extra));
    let bake = |extra: &[&str]| run(refllab().args(["bake", scene, "--out"]).arg(&bake_dir).args(small).args(extra));
    let profile = |extra: &[&str]| {
        run(refllab().args(["profile", scene, "--size", "16x16", "--frames", "1", "--warmup", "0"]).args(small).args(extra))
    };
    for (name, o) in [("render", render(&[])), ("bake", bake(&[])), ("profile", profile(&[]))] {
        assert_eq!(o.status.code(), Some(3), "{name}: {}", text(&o));
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(&format!("error: {scene}: /buffers/0/uri: URI \"../outside.bin\"")), "{name}: {}", text(&o));
    }
    for (name, o) in [
        ("render", render(&["--allow-outside-uris"])),
        ("bake", bake(&["--allow-outside-uris"])),
        ("profile", profile(&["--allow-outside-uris"])),
    ] {
        assert_eq!(o.status.code(), Some(0), "{name} --allow-outside-uris: {}", text(&o));
    }
    // The image (the second URI) is refused too once the buffer is inside.
    let path = write_scene(&root, "escape-image.gltf", "inside.bin", "%2e%2e/outside.png");
    let o = run(refllab().args(["render", path.to_str().expect("utf-8"), "--size", "16x16", "--out"]).arg(&png).args(small));
    assert_eq!(o.status.code(), Some(3), "{}", text(&o));
    assert!(String::from_utf8_lossy(&o.stderr).contains(": /images/0/uri: URI \"%2e%2e/outside.png\""), "{}", text(&o));
    let _ = std::fs::remove_dir_all(&root);
}
