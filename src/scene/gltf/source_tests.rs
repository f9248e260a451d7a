//! Tests of the glTF source layer (containers, URIs, JSON pre-checks).
use super::*;

#[test]
fn gltf_paths_become_json_pointers() {
    assert_eq!(pointer("meshes[0].primitives[1].indices"), "/meshes/0/primitives/1/indices");
    assert_eq!(pointer("meshes[0].primitives[1].attributes[\"POSITION\"]"), "/meshes/0/primitives/1/attributes/POSITION");
    assert_eq!(pointer("extensionsRequired[0] = \"KHR_draco_mesh_compression\""), "/extensionsRequired/0");
    assert_eq!(pointer("extensions.khrLightsPunctual.lights[2].type"), "/extensions/KHR_lights_punctual/lights/2/type");
    assert_eq!(
        pointer("materials[3].extensions.emissiveStrength.emissiveStrength"),
        "/materials/3/extensions/KHR_materials_emissive_strength/emissiveStrength"
    );
    assert_eq!(pointer(""), "/");
    assert_eq!(pointer("a[\"x/y\"]"), "/a/x~1y");
}

#[test]
fn glb_container_edge_cases() {
    assert!(split_glb(b"glTF").is_err());
    let mut h = b"glTF".to_vec();
    h.extend(2u32.to_le_bytes());
    h.extend(4u32.to_le_bytes()); // length smaller than the header
    assert!(split_glb(&h).is_err());
    let mut g = b"glTF".to_vec();
    g.extend(2u32.to_le_bytes());
    g.extend(28u32.to_le_bytes());
    g.extend(8u32.to_le_bytes());
    g.extend(b"JSON{}      ");
    assert_eq!(split_glb(&g), Ok(Glb { json: b"{}      ", bin: None, trailing: 0 }));
    g.extend([0; 5]);
    assert_eq!(split_glb(&g).map(|g| g.trailing), Ok(5), "bytes past the declared length");
    assert!(split_glb(&g[..20]).is_err(), "truncated");
}

#[test]
fn spec_optional_fields_gltf_json_requires() {
    let (root, animations) = parse_json(br#"{"asset":{"version":"2.0"},"scenes":[{}],"animations":[{"channels":[{"sampler":0,"target":{"path":"pointer"}}],"samplers":[]}]}"#).unwrap();
    let count = animations.as_ref().and_then(|a| a.as_array()).map(Vec::len);
    assert_eq!((root.scenes[0].nodes.len(), count), (0, Some(1)));
}

#[test]
fn type_errors_name_the_object_and_drop_the_rewritten_position() {
    let (ptr, problem) =
        parse_json(br#"{"asset":{"version":"2.0"},"accessors":[{"componentType":5126,"count":1,"type":"VEC3"},{"componentType":5126,"count":"x","type":"VEC3"}]}"#).unwrap_err();
    assert_eq!(ptr, "/accessors/1", "{problem}");
    assert!(problem.contains("invalid type") && !problem.contains("line"), "{problem}");
    let (ptr, _) = parse_json(br#"{"asset":{"version":2}}"#).unwrap_err();
    assert_eq!(ptr, "/asset");
    let (ptr, _) = parse_json(br#"{"asset":{"version":"2.0"},"nodes":{}}"#).unwrap_err();
    assert_eq!(ptr, "/nodes");
    let (ptr, problem) = parse_json(br#"{"asset":{"version":"2.0"},"scene":"x"}"#).unwrap_err();
    assert_eq!(ptr, "/", "{problem}");
    assert!(problem.starts_with("not a valid glTF document") && !problem.contains("line"), "{problem}");
}

#[test]
fn integral_floats_become_integers() {
    let (root, _) = parse_json(br#"{"asset":{"version":"2.0"},"accessors":[{"componentType":5126.0,"count":3.0,"type":"VEC3"}]}"#).unwrap();
    assert_eq!(root.accessors[0].count.0, 3);
}
