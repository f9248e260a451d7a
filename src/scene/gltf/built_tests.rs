//! Loader tests on small files built here, for what the Khronos samples
//! don't cover: mirroring, strides, sparse accessors, modes, bad ranges,
//! cycles, truncated GLBs, textures, lights.

use glam::Vec3;
use serde_json::{Value, json};

use super::load;
use super::tests::{TRI, b64, doc, f32s, load_json, pointer, pos_accessor, temp_dir, write};
use crate::scene::{AlphaMode, ColorSpace, Filter, LightKind, Wrap};

/// Mirrored node, non-indexed primitive, interleaved vertex data, u32 indices.
#[test]
fn synthetic_mirror_strides_and_index_types() {
    // View 0: interleaved POSITION + NORMAL (stride 24) for 3 vertices.
    let mut buf = Vec::new();
    for v in TRI.chunks(3) {
        buf.extend(f32s(v));
        buf.extend(f32s(&[0.0, 0.0, 1.0]));
    }
    let idx_at = buf.len();
    buf.extend([2u32, 1, 0].iter().flat_map(|i| i.to_le_bytes()));
    let d = doc(
        &buf,
        json!({
            "bufferViews": [
                {"buffer": 0, "byteOffset": 0, "byteLength": 72, "byteStride": 24},
                {"buffer": 0, "byteOffset": idx_at, "byteLength": 12}
            ],
            "accessors": [
                pos_accessor(0, 0, 3),
                {"bufferView": 0, "byteOffset": 12, "componentType": 5126, "count": 3, "type": "VEC3"},
                {"bufferView": 1, "componentType": 5125, "count": 3, "type": "SCALAR"}
            ],
            "meshes": [
                {"primitives": [{"attributes": {"POSITION": 0, "NORMAL": 1}}]},
                {"primitives": [{"attributes": {"POSITION": 0}, "indices": 2}]}
            ],
            "nodes": [{"mesh": 0, "scale": [-1, 1, 1]}, {"mesh": 1, "translation": [5, 0, 0]}],
            "scenes": [{"nodes": [0, 1]}],
            "extensionsUsed": ["EXT_unknown_thing"]
        }),
    );
    let s = load_json("mirror", &d).unwrap();
    assert_eq!(s.instances.len(), 2);
    assert!(s.instances[0].mirrored);
    assert!(!s.instances[1].mirrored);
    let m0 = &s.meshes[s.instances[0].mesh];
    assert_eq!(m0.indices, vec![0, 1, 2], "non-indexed: 0..n");
    let got: Vec<f32> = m0.vertices.iter().flat_map(|v| v.position).collect();
    assert_eq!(got, TRI.to_vec(), "strided positions");
    assert!(m0.vertices.iter().all(|v| v.normal == [0.0, 0.0, 1.0]), "strided normals");
    let m1 = &s.meshes[s.instances[1].mesh];
    // No NORMAL: flat normals, unwelded; u32 indices [2,1,0] give a clockwise
    // triangle seen from +Z, so its normal is -Z.
    assert_eq!(m1.vertices.len(), 3);
    assert_eq!(m1.vertices[0].position, [0.0, 1.0, 0.0]);
    assert!(m1.vertices.iter().all(|v| v.normal == [0.0, 0.0, -1.0]));
    // Default material appended once for both primitives.
    assert_eq!(s.materials.len(), 1);
    assert_eq!(m0.material, m1.material);
    assert!(s.warnings.iter().any(|w| w.pointer == "/extensionsUsed/0" && w.message.contains("EXT_unknown_thing")), "{:?}", s.warnings);
    let b = s.bounds();
    assert!(b.min.abs_diff_eq(Vec3::new(-1.0, 0.0, 0.0), 1e-6) && b.max.abs_diff_eq(Vec3::new(6.0, 1.0, 0.0), 1e-6), "{b:?}");
}

#[test]
fn out_of_range_index_names_the_primitive_indices() {
    let mut buf = f32s(&TRI);
    buf.extend([0u16, 1, 3, 0].iter().flat_map(|i| i.to_le_bytes()));
    let d = doc(
        &buf,
        json!({
            "bufferViews": [{"buffer": 0, "byteLength": 36}, {"buffer": 0, "byteOffset": 36, "byteLength": 6}],
            "accessors": [pos_accessor(0, 0, 3), {"bufferView": 1, "componentType": 5123, "count": 3, "type": "SCALAR"}],
            "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}],
            "nodes": [{"mesh": 0}]
        }),
    );
    let e = load_json("badindex", &d).unwrap_err();
    assert_eq!(pointer(&e), "/meshes/0/primitives/0/indices", "{e}");
    assert!(e.to_string().contains("index 3"), "{e}");
}

#[test]
fn accessor_past_view_or_buffer_end_is_refused() {
    let buf = f32s(&TRI);
    // count 4 needs 48 bytes; the view has 36.
    let d = doc(
        &buf,
        json!({
            "bufferViews": [{"buffer": 0, "byteLength": 36}],
            "accessors": [pos_accessor(0, 0, 4)],
            "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
            "nodes": [{"mesh": 0}]
        }),
    );
    let e = load_json("pastview", &d).unwrap_err();
    assert_eq!(pointer(&e), "/accessors/0", "{e}");
    assert!(e.to_string().contains("/meshes/0/primitives/0/attributes/POSITION"), "{e}");
    // A view past the buffer's end.
    let mut d2 = d.clone();
    d2["bufferViews"][0]["byteLength"] = json!(48);
    d2["buffers"][0]["byteLength"] = json!(36);
    assert_eq!(pointer(&load_json("pastbuf", &d2).unwrap_err()), "/bufferViews/0");
    // A buffer shorter than its byteLength.
    let mut d3 = d;
    d3["buffers"][0]["byteLength"] = json!(64);
    assert_eq!(pointer(&load_json("shortbuf", &d3).unwrap_err()), "/buffers/0");
}

/// GLB of `d` with `bin` as its BIN chunk.
fn glb(d: &Value, bin: &[u8]) -> Vec<u8> {
    let mut j = serde_json::to_vec(d).unwrap();
    while j.len() % 4 != 0 {
        j.push(b' ');
    }
    let mut b = bin.to_vec();
    while b.len() % 4 != 0 {
        b.push(0);
    }
    let total = 12 + 8 + j.len() + 8 + b.len();
    let mut out = b"glTF".to_vec();
    out.extend(2u32.to_le_bytes());
    out.extend((total as u32).to_le_bytes());
    out.extend((j.len() as u32).to_le_bytes());
    out.extend(b"JSON");
    out.extend(j);
    out.extend((b.len() as u32).to_le_bytes());
    out.extend(b"BIN\0");
    out.extend(b);
    out
}

#[test]
fn glb_loads_and_every_truncation_is_an_error() {
    let bin = f32s(&TRI);
    let d = json!({
        "asset": {"version": "2.0"},
        "buffers": [{"byteLength": 36}],
        "bufferViews": [{"buffer": 0, "byteLength": 36}],
        "accessors": [pos_accessor(0, 0, 3)],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
        "nodes": [{"mesh": 0}]
    });
    let bytes = glb(&d, &bin);
    let s = load(&write("glb", "ok.glb", &bytes)).unwrap();
    assert_eq!(s.meshes[0].vertices.len(), 3);
    for cut in 0..bytes.len() {
        let p = write("glb", "cut.glb", &bytes[..cut]);
        assert!(load(&p).is_err(), "GLB truncated to {cut} bytes loaded");
    }
}

#[test]
fn node_cycles_and_two_parents_are_refused() {
    let d = doc(&f32s(&TRI), json!({"nodes": [{"children": [1]}, {"children": [0]}]}));
    let e = load_json("cycle", &d).unwrap_err();
    assert!(pointer(&e).starts_with("/nodes/"), "{e}");
    let d = doc(&f32s(&TRI), json!({"nodes": [{"children": [2]}, {"children": [2]}, {}], "scenes": [{"nodes": [0, 1]}]}));
    let e = load_json("twoparents", &d).unwrap_err();
    assert_eq!(pointer(&e), "/nodes/2", "{e}");
    let d = doc(&f32s(&TRI), json!({"nodes": [{"children": [1]}, {}], "scenes": [{"nodes": [0, 1]}]}));
    assert_eq!(pointer(&load_json("nonroot", &d).unwrap_err()), "/scenes/0/nodes/1");
}

#[test]
fn required_extensions_and_bad_values() {
    let base = doc(&f32s(&TRI), json!({"nodes": [{}]}));
    let mut d = base.clone();
    d["extensionsUsed"] = json!(["KHR_lights_punctual", "KHR_draco_mesh_compression"]);
    d["extensionsRequired"] = json!(["KHR_lights_punctual", "KHR_draco_mesh_compression"]);
    let e = load_json("req", &d).unwrap_err();
    assert_eq!(pointer(&e), "/extensionsRequired/1");
    assert!(e.to_string().contains("unsupported required extension KHR_draco_mesh_compression"), "{e}");
    // 1e39 is beyond f32 (serde_json's float_roundtrip refuses it at parse
    // time; without it, it would be infinity and refused as not finite).
    let text = serde_json::to_string(&base).unwrap().replace("\"nodes\":[{}]", "\"nodes\":[{\"translation\":[1e39,0,0]}]");
    let e = load(&write("inf", "t.gltf", text.as_bytes())).unwrap_err();
    assert!(pointer(&e).starts_with("/nodes/0/translation"), "{e}");
    // gltf validation errors become pointers.
    let mut d = base.clone();
    d["nodes"] = json!([{"mesh": 7}]);
    assert_eq!(pointer(&load_json("badmesh", &d).unwrap_err()), "/nodes/0/mesh");
    let mut d = base;
    d["asset"]["version"] = json!("3.0");
    assert_eq!(pointer(&load_json("version", &d).unwrap_err()), "/asset/version");
}

#[test]
fn camera_parameters_are_checked() {
    for (cam, ok) in [
        (json!({"type": "perspective", "perspective": {"yfov": 0.5, "znear": 0.1}}), true),
        (json!({"type": "perspective", "perspective": {"yfov": 0.5, "znear": 0.0}}), false),
        (json!({"type": "perspective", "perspective": {"yfov": 4.0, "znear": 0.1}}), false),
        (json!({"type": "perspective", "perspective": {"yfov": 0.5, "znear": 1.0, "zfar": 0.5}}), false),
        (json!({"type": "orthographic", "orthographic": {"xmag": 0, "ymag": 1, "znear": 0, "zfar": 1}}), false),
        (json!({"type": "orthographic", "perspective": {"yfov": 0.5, "znear": 0.1}}), false),
    ] {
        let d = doc(&f32s(&TRI), json!({"cameras": [cam], "nodes": [{"camera": 0, "scale": [2, 2, 2]}]}));
        match load_json("cam", &d) {
            Ok(s) => {
                assert!(ok, "{cam} accepted");
                assert!((glam::Mat3::from_mat4(s.camera.view).determinant() - 1.0).abs() < 1e-5, "scale removed");
            }
            Err(e) => {
                assert!(!ok, "{cam}: {e}");
                assert_eq!(pointer(&e), "/cameras/0", "{e}");
            }
        }
    }
}

#[test]
fn sparse_strip_colors_and_normalized_uvs() {
    // Base positions are zeros (no bufferView); sparse sets vertices 1 and 2.
    let mut buf = Vec::new();
    buf.extend([1u16, 2].iter().flat_map(|i| i.to_le_bytes())); // 0..4 sparse indices
    buf.extend(f32s(&TRI[3..])); // 4..28 sparse values
    buf.extend([255u8, 0, 0, 255, 0, 255, 0, 255, 0, 0, 255, 128]); // 28..40 COLOR_0 u8 norm
    buf.extend([0u16, 0, 65535, 0, 0, 65535].iter().flat_map(|i| i.to_le_bytes())); // 40..52 UV u16 norm
    let d = doc(
        &buf,
        json!({
            "bufferViews": [
                {"buffer": 0, "byteLength": 4}, {"buffer": 0, "byteOffset": 4, "byteLength": 24},
                {"buffer": 0, "byteOffset": 28, "byteLength": 12}, {"buffer": 0, "byteOffset": 40, "byteLength": 12}
            ],
            "accessors": [
                {"componentType": 5126, "count": 3, "type": "VEC3", "min": [0,0,0], "max": [1,1,0],
                 "sparse": {"count": 2, "indices": {"bufferView": 0, "componentType": 5123}, "values": {"bufferView": 1}}},
                {"bufferView": 2, "componentType": 5121, "normalized": true, "count": 3, "type": "VEC4"},
                {"bufferView": 3, "componentType": 5123, "normalized": true, "count": 3, "type": "VEC2"}
            ],
            "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "COLOR_0": 1, "TEXCOORD_0": 2}, "mode": 5}]}],
            "nodes": [{"mesh": 0}]
        }),
    );
    let s = load_json("sparse", &d).unwrap();
    let m = &s.meshes[0];
    let pos: Vec<f32> = m.vertices.iter().flat_map(|v| v.position).collect();
    assert_eq!(pos, TRI.to_vec());
    assert_eq!(m.indices.len(), 3, "a 3-index strip is one triangle");
    assert_eq!(m.vertices[0].color, [1.0, 0.0, 0.0, 1.0]);
    assert!((m.vertices[2].color[3] - 128.0 / 255.0).abs() < 1e-6);
    assert_eq!(m.vertices[1].uv, [1.0, 0.0]);
    // Bad sparse index → error at the sparse indices.
    let mut bad = d.clone();
    bad["accessors"][0]["count"] = json!(2);
    assert!(pointer(&load_json("sparsebad", &bad).unwrap_err()).starts_with("/accessors/0/sparse"));
}

#[test]
fn points_and_lines_are_skipped_with_a_warning() {
    let d = doc(
        &f32s(&TRI),
        json!({
            "bufferViews": [{"buffer": 0, "byteLength": 36}],
            "accessors": [pos_accessor(0, 0, 3)],
            "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "mode": 0}, {"attributes": {"POSITION": 0}, "mode": 1}, {"attributes": {"POSITION": 0}}]}],
            "nodes": [{"mesh": 0}]
        }),
    );
    let s = load_json("modes", &d).unwrap();
    assert_eq!((s.meshes.len(), s.instances.len()), (1, 1));
    assert!(s.warnings.iter().any(|w| w.pointer == "/meshes/0/primitives/0"));
    assert!(s.warnings.iter().any(|w| w.pointer == "/meshes/0/primitives/1"));
}

/// A 1×1 PNG, encoded with the image crate.
fn png() -> Vec<u8> {
    let mut out = std::io::Cursor::new(Vec::new());
    image::RgbaImage::from_pixel(1, 1, image::Rgba([10, 20, 30, 255])).write_to(&mut out, image::ImageFormat::Png).unwrap();
    out.into_inner()
}

fn textured(image_uri: &str) -> Value {
    doc(
        &f32s(&TRI),
        json!({
            "bufferViews": [{"buffer": 0, "byteLength": 36}],
            "accessors": [pos_accessor(0, 0, 3)],
            "images": [{"uri": image_uri}],
            "samplers": [{"magFilter": 9728, "minFilter": 9728, "wrapS": 33071}],
            "textures": [{"source": 0}, {"source": 0, "sampler": 0}],
            "materials": [{
                "pbrMetallicRoughness": {"baseColorTexture": {"index": 0}, "metallicRoughnessTexture": {"index": 0}, "metallicFactor": 0.25},
                "occlusionTexture": {"index": 0, "strength": 0.5}, "normalTexture": {"index": 1, "scale": 2, "texCoord": 1},
                "emissiveTexture": {"index": 0}, "emissiveFactor": [1, 0.5, 0],
                "extensions": {"KHR_materials_emissive_strength": {"emissiveStrength": 4}},
                "alphaMode": "MASK", "alphaCutoff": 0.3, "extras": {"refllab": {"reflection": 1.7}}
            }],
            "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "material": 0}]}],
            "nodes": [{"mesh": 0}],
            "extensionsUsed": ["KHR_materials_emissive_strength"]
        }),
    )
}

#[test]
fn materials_textures_dedupe_and_extras() {
    let d = textured(&format!("data:image/png;base64,{}", b64(&png())));
    let s = load_json("mat", &d).unwrap();
    assert_eq!(s.images.len(), 1);
    assert_eq!(s.images[0].rgba8, vec![10, 20, 30, 255]);
    // (image 0, sRGB, default), (image 0, linear, default), (image 0, linear, nearest/clamp).
    assert_eq!(s.textures.len(), 3, "{:?}", s.textures);
    let m = &s.materials[0];
    let tex = |r: Option<crate::scene::TextureRef>| &s.textures[r.unwrap().texture];
    assert_eq!(m.base_color_texture, m.emissive_texture);
    assert_eq!(m.metallic_roughness_texture, m.occlusion_texture);
    assert_eq!(tex(m.base_color_texture).color_space, ColorSpace::Srgb);
    assert_eq!(tex(m.occlusion_texture).color_space, ColorSpace::Linear);
    let n = tex(m.normal_texture);
    assert_eq!(
        (n.color_space, n.sampler.mag, n.sampler.mipmap, n.sampler.wrap_u),
        (ColorSpace::Linear, Filter::Nearest, None, Wrap::ClampToEdge)
    );
    assert_eq!(m.normal_texture.unwrap().tex_coord, 1);
    assert!(s.warnings.iter().any(|w| w.pointer == "/materials/0/normalTexture/texCoord"), "{:?}", s.warnings);
    assert_eq!((m.normal_scale, m.occlusion_strength, m.metallic_factor), (2.0, 0.5, 0.25));
    assert_eq!(m.emissive_factor, [4.0, 2.0, 0.0]);
    assert_eq!((m.alpha_mode, m.alpha_cutoff), (AlphaMode::Mask, 0.3));
    assert_eq!(m.reflection, Some(1.0));
    assert!(s.warnings.iter().all(|w| !w.pointer.starts_with("/extensionsUsed")), "emissive_strength is supported");
}

#[test]
fn undecodable_or_unsupported_images_name_the_image() {
    let mut junk = png();
    junk.truncate(20);
    let e = load_json("badpng", &textured(&format!("data:image/png;base64,{}", b64(&junk)))).unwrap_err();
    assert_eq!(pointer(&e), "/images/0", "{e}");
    let webp = b"RIFF\x10\0\0\0WEBPVP8 \x04\0\0\0abcd";
    let e = load_json("webp", &textured(&format!("data:image/webp;base64,{}", b64(webp)))).unwrap_err();
    assert_eq!(pointer(&e), "/images/0", "{e}");
    assert!(e.to_string().contains("WebP"), "{e}");
    // External image file next to the .gltf, with a %-escaped name.
    let dir = temp_dir("extimg");
    std::fs::write(dir.join("a b.png"), png()).unwrap();
    std::fs::write(dir.join("t.gltf"), serde_json::to_vec(&textured("a%20b.png")).unwrap()).unwrap();
    assert_eq!(load(&dir.join("t.gltf")).unwrap().images[0].width, 1);
    let e = load_json("missingimg", &textured("nope.png")).unwrap_err();
    assert_eq!(pointer(&e), "/images/0/uri", "{e}");
}

#[test]
fn lights_on_nodes() {
    let d = doc(
        &f32s(&TRI),
        json!({
            "extensionsUsed": ["KHR_lights_punctual"],
            "extensions": {"KHR_lights_punctual": {"lights": [
                {"type": "directional", "intensity": 3, "color": [1, 0.5, 0.25]},
                {"type": "point", "range": 10},
                {"type": "spot", "spot": {}}
            ]}},
            "nodes": [
                {"rotation": [-0.70710677, 0, 0, 0.70710677], "extensions": {"KHR_lights_punctual": {"light": 0}}},
                {"translation": [1, 2, 3], "extensions": {"KHR_lights_punctual": {"light": 1}}},
                {"extensions": {"KHR_lights_punctual": {"light": 2}}}
            ]
        }),
    );
    let s = load_json("lights", &d).unwrap();
    assert_eq!(s.lights.len(), 3);
    match s.lights[0].kind {
        LightKind::Directional { direction } => assert!(direction.abs_diff_eq(Vec3::NEG_Y, 1e-5), "{direction}"),
        k => panic!("{k:?}"),
    }
    assert_eq!((s.lights[0].intensity, s.lights[0].color), (3.0, Vec3::new(1.0, 0.5, 0.25)));
    assert_eq!(s.lights[1].kind, LightKind::Point { position: Vec3::new(1.0, 2.0, 3.0), range: Some(10.0) });
    assert!(matches!(s.lights[2].kind, LightKind::Point { .. }));
    assert!(s.warnings.iter().any(|w| w.pointer == "/extensions/KHR_lights_punctual/lights/2"));
}

/// Found by fuzzing: finite but huge coordinates (a misaligned view read as
/// floats, or a huge scale) used to load, and the framing camera came out
/// NaN. They are refused at the node that places them.
#[test]
fn huge_world_coordinates_are_refused_at_the_node() {
    let huge = doc(
        &f32s(&[0.0, 0.0, 0.0, 3e30, 0.0, 0.0, 0.0, 1.0, 0.0]),
        json!({
            "bufferViews": [{"buffer": 0, "byteLength": 36}],
            "accessors": [pos_accessor(0, 0, 3)],
            "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
            "nodes": [{"mesh": 0}]
        }),
    );
    let e = load_json("huge-pos", &huge).unwrap_err();
    assert_eq!(pointer(&e), "/nodes/0", "{e}");
    assert!(e.to_string().contains("exceed"), "{e}");

    let scaled = doc(
        &f32s(&TRI),
        json!({
            "bufferViews": [{"buffer": 0, "byteLength": 36}],
            "accessors": [pos_accessor(0, 0, 3)],
            "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
            "nodes": [{"children": [1], "scale": [1e20, 1, 1]}, {"mesh": 0, "scale": [1e5, 1, 1]}]
        }),
    );
    let e = load_json("huge-scale", &scaled).unwrap_err();
    assert_eq!(pointer(&e), "/nodes/1", "{e}");

    let camera = doc(
        &f32s(&TRI),
        json!({
            "cameras": [{"type": "perspective", "perspective": {"yfov": 0.8, "znear": 0.1}}],
            "nodes": [{"camera": 0, "translation": [0, 0, 1e25]}]
        }),
    );
    let e = load_json("huge-camera", &camera).unwrap_err();
    assert_eq!(pointer(&e), "/nodes/0", "{e}");
}

/// A tiny object far from the origin still gets a finite framing camera
/// (the eye would otherwise round to the target).
#[test]
fn a_tiny_object_far_away_frames_finitely() {
    let d = doc(
        &f32s(&TRI.map(|c| c * 1e-6)),
        json!({
            "bufferViews": [{"buffer": 0, "byteLength": 36}],
            "accessors": [pos_accessor(0, 0, 3)],
            "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
            "nodes": [{"mesh": 0, "translation": [1e15, -1e15, 1e15]}]
        }),
    );
    let s = load_json("tiny-far", &d).unwrap();
    assert!(s.camera.view.is_finite(), "{:?}", s.camera.view);
    assert!(s.camera.view_proj(1.0).is_finite());
}

/// Found by fuzzing: a positive but denormal yfov passed the parameter
/// checks and made the projection infinite.
#[test]
fn a_camera_whose_projection_overflows_is_refused() {
    for (what, cam) in [
        ("yfov", json!({"type": "perspective", "perspective": {"yfov": 1e-45, "znear": 1.0, "zfar": 100.0}})),
        ("ymag", json!({"type": "orthographic", "orthographic": {"xmag": 1.0, "ymag": 1e-40, "znear": 0.0, "zfar": 10.0}})),
    ] {
        let d = doc(&f32s(&TRI), json!({"cameras": [cam], "nodes": [{"camera": 0}]}));
        match load_json(&format!("cam-{what}"), &d) {
            Err(e) => assert_eq!(pointer(&e), "/cameras/0", "{what}: {e}"),
            Ok(s) => panic!("{what}: loaded with projection {:?}", s.camera.proj_matrix(1.0)),
        }
    }
}
