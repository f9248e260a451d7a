//! Loader tests on the Khronos samples in tests/data/khronos, and the
//! helpers `built_tests` uses to write small files of its own.

use std::path::{Path, PathBuf};

use glam::{Mat4, Vec3};
use serde_json::{Value, json};

use super::load;
use crate::scene::{ColorSpace, Filter, Projection, Scene, SceneError, Wrap};

/// The repository root: this file is `<root>/src/scene/gltf/tests.rs`, and
/// `file!()` is either absolute or relative to the crate being built (and
/// may be reached through a symlink).
fn repo_root() -> PathBuf {
    let f = PathBuf::from(file!());
    let f = if f.is_absolute() { f } else { Path::new(env!("CARGO_MANIFEST_DIR")).join(f) };
    let f = std::fs::canonicalize(&f).unwrap_or(f);
    f.ancestors().nth(4).unwrap_or(Path::new("")).to_path_buf()
}

fn khronos(name: &str) -> Scene {
    let p = repo_root().join("tests/data/khronos").join(name);
    load(&p).unwrap_or_else(|e| panic!("{name}: {e}"))
}

fn khronos_json(name: &str) -> Value {
    let p = repo_root().join("tests/data/khronos").join(name);
    serde_json::from_slice(&std::fs::read(p).unwrap()).unwrap()
}

pub(super) fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("refllab-gltf-test-{}-{tag}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

pub(super) fn write(tag: &str, name: &str, bytes: &[u8]) -> PathBuf {
    let p = temp_dir(tag).join(name);
    std::fs::write(&p, bytes).unwrap();
    p
}

pub(super) fn b64(data: &[u8]) -> String {
    const A: &[u8] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut s = String::new();
    for c in data.chunks(3) {
        let n = u32::from(c[0]) << 16 | u32::from(*c.get(1).unwrap_or(&0)) << 8 | u32::from(*c.get(2).unwrap_or(&0));
        for k in 0..4 {
            if k <= c.len() {
                s.push(A[(n >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                s.push('=');
            }
        }
    }
    s
}

pub(super) fn f32s(v: &[f32]) -> Vec<u8> {
    v.iter().flat_map(|f| f.to_le_bytes()).collect()
}

/// One triangle's positions (36 bytes) then `extra` bytes, as buffer 0.
pub(super) fn doc(buffer: &[u8], body: Value) -> Value {
    let mut d = json!({
        "asset": {"version": "2.0"},
        "buffers": [{"byteLength": buffer.len(), "uri": format!("data:application/octet-stream;base64,{}", b64(buffer))}],
    });
    if let (Value::Object(d), Value::Object(b)) = (&mut d, body) {
        d.extend(b);
    }
    d
}

pub(super) fn load_json(tag: &str, d: &Value) -> Result<Scene, SceneError> {
    load(&write(tag, "t.gltf", &serde_json::to_vec(d).unwrap()))
}

pub(super) const TRI: [f32; 9] = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0];

pub(super) fn pos_accessor(view: usize, offset: usize, count: usize) -> Value {
    json!({"bufferView": view, "byteOffset": offset, "componentType": 5126, "count": count, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]})
}

pub(super) fn pointer(e: &SceneError) -> String {
    e.pointer().unwrap_or("<none>").to_string()
}

#[test]
fn box_mesh_transform_and_material() {
    let s = khronos("Box.gltf");
    assert_eq!(s.meshes.len(), 1);
    assert_eq!(s.meshes[0].vertices.len(), 24);
    assert_eq!(s.meshes[0].indices.len(), 36);
    assert_eq!(s.instances.len(), 1);
    let zup = Mat4::from_cols_array(&[1.0, 0.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]);
    assert!(s.instances[0].world.abs_diff_eq(zup, 1e-6), "{}", s.instances[0].world);
    assert!(!s.instances[0].mirrored);
    assert_eq!(s.instances[0].node, "/nodes/1");
    let want = khronos_json("Box.gltf")["materials"][0]["pbrMetallicRoughness"]["baseColorFactor"].clone();
    let want: Vec<f32> = want.as_array().unwrap().iter().map(|v| v.as_f64().unwrap() as f32).collect();
    let mat = &s.materials[s.meshes[0].material];
    assert_eq!(mat.base_color_factor.to_vec(), want);
    // NORMAL given: unit normals are read, not generated; tangents absent → zero, colours white.
    let v = &s.meshes[0].vertices[0];
    assert!((Vec3::from(v.normal).length() - 1.0).abs() < 1e-5);
    assert_eq!((v.tangent, v.color), ([0.0; 4], [1.0; 4]));
    let b = s.meshes[0].bounds;
    assert!(b.min.abs_diff_eq(Vec3::splat(-0.5), 1e-6) && b.max.abs_diff_eq(Vec3::splat(0.5), 1e-6));
    assert!(s.lights.is_empty());
    assert_eq!(s.camera.name, "framing", "no camera in the file: framed");
}

#[test]
fn box_textured_image_and_sampler() {
    let s = khronos("BoxTextured.gltf");
    assert_eq!(s.images.len(), 1);
    let img = &s.images[0];
    // The embedded CesiumLogoFlat.png is 211×211: compare with its IHDR.
    let uri = khronos_json("BoxTextured.gltf")["images"][0]["uri"].as_str().unwrap().to_string();
    let png = super::uri::base64_decode(uri.split_once(',').unwrap().1).unwrap();
    let ihdr = |at: usize| u32::from_be_bytes(png[at..at + 4].try_into().unwrap());
    assert_eq!((img.width, img.height), (ihdr(16), ihdr(20)));
    assert_eq!((img.width, img.height), (211, 211));
    assert_eq!(img.rgba8.len(), 211 * 211 * 4);
    assert_eq!(s.textures.len(), 1);
    let t = &s.textures[0];
    assert_eq!(t.color_space, ColorSpace::Srgb);
    assert_eq!((t.sampler.wrap_u, t.sampler.wrap_v), (Wrap::Repeat, Wrap::Repeat));
    assert_eq!(t.sampler.mipmap, Some(Filter::Linear)); // NEAREST_MIPMAP_LINEAR
    assert_eq!(t.sampler.min, Filter::Nearest);
    let m = &s.materials[s.meshes[0].material];
    assert_eq!(m.base_color_texture.map(|r| (r.texture, r.tex_coord)), Some((0, 0)));
    // TEXCOORD_0 through a view with byteStride 8: the file's first UVs.
    let uvs: Vec<[f32; 2]> = s.meshes[0].vertices.iter().map(|v| v.uv).collect();
    assert_eq!((uvs[0], uvs[1]), ([6.0, 0.0], [5.0, 0.0]));
}

#[test]
fn texture_coordinate_test_u8_indices_and_double_sided() {
    let s = khronos("TextureCoordinateTest.gltf");
    let j = khronos_json("TextureCoordinateTest.gltf");
    // Decode accessor 0 (u8 SCALAR indices of mesh 0) by hand and compare.
    let uri = j["buffers"][0]["uri"].as_str().unwrap();
    let bytes = super::uri::base64_decode(uri.split_once(',').unwrap().1).unwrap();
    let view = &j["bufferViews"][0];
    let off = view["byteOffset"].as_u64().unwrap() as usize;
    let want: Vec<u32> = bytes[off..off + 6].iter().map(|&b| u32::from(b)).collect();
    let inst = s.instances.iter().find(|i| i.node == "/nodes/4").expect("TopRightObj uses mesh 0");
    assert_eq!(s.meshes[inst.mesh].indices, want);
    assert!(want.iter().any(|&i| i > 0));
    assert_eq!(s.meshes.len(), 5);
    assert!(s.materials.iter().all(|m| m.double_sided));
    // One image used as base colour by several materials: one texture.
    assert_eq!((s.images.len(), s.textures.len()), (1, 1));
}

#[test]
fn cameras_first_is_perspective() {
    let s = khronos("Cameras.gltf");
    match s.camera.projection {
        Projection::Perspective { yfov, aspect, znear, zfar } => {
            assert_eq!((yfov, aspect, znear, zfar), (0.7, Some(1.0), 0.01, Some(100.0)));
        }
        p => panic!("expected perspective, got {p:?}"),
    }
    assert!(s.camera.position().abs_diff_eq(Vec3::new(0.5, 0.5, 3.0), 1e-6));
}

#[test]
fn duck_counts_and_camera() {
    let s = khronos("Duck.gltf");
    let verts: usize = s.meshes.iter().map(|m| m.vertices.len()).sum();
    let tris: usize = s.meshes.iter().map(|m| m.indices.len() / 3).sum();
    assert_eq!((verts, tris), (2399, 4212));
    assert_ne!(s.camera.name, "framing");
    assert!(matches!(s.camera.projection, Projection::Perspective { znear: 1.0, .. }));
    // The camera node sits under a 0.01 scale: the view must still be rigid.
    let r = glam::Mat3::from_mat4(s.camera.view);
    assert!((r.determinant() - 1.0).abs() < 1e-4, "view rotation not orthonormal: {r}");
    assert!(s.camera.position().abs_diff_eq(Vec3::new(4.00113, 4.63264, -4.31078), 1e-3), "{}", s.camera.position());
    assert_eq!(s.materials[s.meshes[0].material].metallic_factor, 0.0);
}

#[test]
fn missing_file_is_an_io_error() {
    let e = load(&temp_dir("missing").join("nope.gltf")).unwrap_err();
    assert!(matches!(e, SceneError::Io { .. }), "{e}");
}

#[test]
fn other_khronos_samples_load() {
    let s = khronos("BoxVertexColors.gltf");
    assert!(s.meshes[0].vertices.iter().any(|v| v.color != [1.0; 4]), "COLOR_0 read");
    let s = khronos("OrientationTest.gltf");
    assert_eq!(s.instances.len(), 13);
}
