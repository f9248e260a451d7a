//! glTF primitives to triangle-list [`Mesh`]es.
//!
//! Why everything ends as a u32 triangle list: the renderer has one pipeline
//! topology and one index type, so strips and fans are unrolled here and
//! narrower indices widened. Points and lines are skipped with a warning (the
//! renderer draws surfaces only). Missing attributes get glTF's defaults: flat
//! normals (spec §3.7.2.1: "MUST calculate flat normals", which means
//! unwelding the vertices, and then any given tangents MUST be ignored), zero
//! UVs, zero tangents (w = 0 tells the shader to derive a TBN from screen
//! derivatives) and white vertex colours.

use glam::Vec3;
use gltf::json::accessor::{ComponentType as C, Type as T};
use gltf::json::mesh::{Mode, Primitive, Semantic};
use gltf::json::validation::Checked;

use super::accessor;
use super::source::Source;
use crate::scene::{Aabb, Mesh, SceneError, SceneWarning, Vertex, validate};

/// How one vertex attribute may be encoded (glTF §3.7.2.1, without
/// KHR_mesh_quantization): its element types, and which integer component
/// types are allowed when normalised (floats always are).
struct Attr {
    semantic: Semantic,
    name: &'static str,
    types: &'static [T],
    normalized_ok: &'static [C],
}

const POSITION: Attr = Attr { semantic: Semantic::Positions, name: "POSITION", types: &[T::Vec3], normalized_ok: &[] };
const NORMAL: Attr = Attr { semantic: Semantic::Normals, name: "NORMAL", types: &[T::Vec3], normalized_ok: &[C::I8, C::I16] };
const TEXCOORD_0: Attr = Attr { semantic: Semantic::TexCoords(0), name: "TEXCOORD_0", types: &[T::Vec2], normalized_ok: &[C::U8, C::U16] };
const TANGENT: Attr = Attr { semantic: Semantic::Tangents, name: "TANGENT", types: &[T::Vec4], normalized_ok: &[C::I8, C::I16] };
const COLOR_0: Attr = Attr { semantic: Semantic::Colors(0), name: "COLOR_0", types: &[T::Vec3, T::Vec4], normalized_ok: &[C::U8, C::U16] };

/// Read attribute `a` of a primitive, if present: type-checked and finite.
fn attribute<const N: usize>(
    src: &mut Source,
    prim: &Primitive,
    pptr: &str,
    a: &Attr,
    fill: [f32; N],
) -> Result<Option<Vec<[f32; N]>>, SceneError> {
    let Some(index) = prim.attributes.get(&Checked::Valid(a.semantic.clone())).map(|i| i.value()) else {
        return Ok(None);
    };
    let aptr = format!("{pptr}/attributes/{}", a.name);
    let packed = accessor::read(src, index, &aptr)?;
    packed.expect(a.types, a.normalized_ok).map_err(|p| src.err(&aptr, p))?;
    let values = packed.floats(fill);
    validate::all_finite(&values, a.name).map_err(|p| src.err(format!("/accessors/{index}"), format!("{p} (used as {aptr})")))?;
    Ok(Some(values))
}

/// Convert primitive `p` of mesh `m`; `material` is the scene material
/// index. `None` when it is not drawable (no POSITION, points or lines, no
/// whole triangle): a warning says why.
pub fn convert(
    src: &mut Source,
    m: usize,
    p: usize,
    material: usize,
    warnings: &mut Vec<SceneWarning>,
) -> Result<Option<Mesh>, SceneError> {
    let pptr = format!("/meshes/{m}/primitives/{p}");
    let Some(mesh) = src.root.meshes.get(m) else {
        return Err(src.err(format!("/meshes/{m}"), "mesh does not exist"));
    };
    let Some(prim) = mesh.primitives.get(p).cloned() else {
        return Err(src.err(&pptr, "primitive does not exist"));
    };
    let base_name = mesh.name.clone().unwrap_or_else(|| format!("mesh {m}"));
    let name = if mesh.primitives.len() > 1 { format!("{base_name} #{p}") } else { base_name };

    let mode = match prim.mode {
        Checked::Valid(Mode::Triangles) => Mode::Triangles,
        Checked::Valid(Mode::TriangleStrip) => Mode::TriangleStrip,
        Checked::Valid(Mode::TriangleFan) => Mode::TriangleFan,
        Checked::Valid(other) => {
            super::warn(warnings, &src.file, &pptr, format!("mode {other:?} is not drawn (only triangles)"));
            return Ok(None);
        }
        Checked::Invalid => return Err(src.err(format!("{pptr}/mode"), "unknown primitive mode")),
    };

    let Some(positions) = attribute(src, &prim, &pptr, &POSITION, [0.0; 3])? else {
        super::warn(warnings, &src.file, &pptr, "primitive has no POSITION; not drawn");
        return Ok(None);
    };
    let n = positions.len();
    let normals = attribute(src, &prim, &pptr, &NORMAL, [0.0; 3])?;
    let uvs = attribute(src, &prim, &pptr, &TEXCOORD_0, [0.0; 2])?;
    let tangents = attribute(src, &prim, &pptr, &TANGENT, [0.0; 4])?;
    let colors = attribute(src, &prim, &pptr, &COLOR_0, [1.0; 4])?;
    for (what, len) in [
        ("NORMAL", normals.as_ref().map(Vec::len)),
        ("TEXCOORD_0", uvs.as_ref().map(Vec::len)),
        ("TANGENT", tangents.as_ref().map(Vec::len)),
        ("COLOR_0", colors.as_ref().map(Vec::len)),
    ] {
        if let Some(len) = len.filter(|&l| l != n) {
            return Err(src.err(format!("{pptr}/attributes/{what}"), format!("{what} has {len} elements but POSITION has {n}")));
        }
    }

    let raw = match prim.indices {
        Some(i) => {
            let iptr = format!("{pptr}/indices");
            let packed = accessor::read(src, i.value(), &iptr)?;
            let idx = packed.indices().map_err(|p| src.err(&iptr, p))?;
            validate::indices_in_range(&idx, n).map_err(|p| src.err(&iptr, p))?;
            idx
        }
        None => (0..u32::try_from(n).map_err(|_| src.err(&pptr, "too many vertices"))?).collect(),
    };
    let (mut indices, dropped) = triangle_list(&raw, mode);
    if indices.is_empty() {
        super::warn(warnings, &src.file, &pptr, "primitive has no triangles; not drawn");
        return Ok(None);
    }
    if dropped > 0 {
        super::warn(warnings, &src.file, &pptr, format!("{dropped} trailing indices do not form a triangle and are ignored"));
    }

    let mut vertices: Vec<Vertex> = (0..n)
        .map(|i| Vertex {
            position: positions[i],
            normal: normals.as_ref().map_or([0.0; 3], |v| v[i]),
            uv: uvs.as_ref().map_or([0.0; 2], |v| v[i]),
            tangent: tangents.as_ref().map_or([0.0; 4], |v| v[i]),
            color: colors.as_ref().map_or([1.0; 4], |v| v[i]),
        })
        .collect();
    if normals.is_none() {
        (vertices, indices) = flat_normals(&vertices, &indices);
    }
    let bounds = Aabb::from_points(vertices.iter().map(|v| Vec3::from(v.position)));
    let planar = declared_planar(prim.extras.as_deref().map(|r| r.get()), &pptr, &src.file, warnings);
    Ok(Some(Mesh { name, vertices, indices, material, bounds, planar }))
}

/// Unroll strips and fans (glTF §3.7.2.1 "Topology types") into a list.
/// Returns the list and how many trailing indices were left over.
pub fn triangle_list(indices: &[u32], mode: Mode) -> (Vec<u32>, usize) {
    match mode {
        Mode::TriangleStrip if indices.len() >= 3 => {
            let tris = (0..indices.len() - 2).flat_map(|i| {
                let (a, b, c) = (indices[i], indices[i + 1], indices[i + 2]);
                if i % 2 == 0 { [a, b, c] } else { [b, a, c] }
            });
            (tris.collect(), 0)
        }
        Mode::TriangleFan if indices.len() >= 3 => {
            let tris = (1..indices.len() - 1).flat_map(|i| [indices[0], indices[i], indices[i + 1]]);
            (tris.collect(), 0)
        }
        Mode::Triangles => {
            let whole = indices.len() / 3 * 3;
            (indices[..whole].to_vec(), indices.len() - whole)
        }
        _ => (Vec::new(), indices.len()),
    }
}

/// Unweld so every triangle has its own vertices, each with the face normal.
/// Tangents are zeroed: the spec says given tangents are ignored then.
/// Indices must be in range (checked before).
pub fn flat_normals(vertices: &[Vertex], indices: &[u32]) -> (Vec<Vertex>, Vec<u32>) {
    let mut out = Vec::with_capacity(indices.len());
    for tri in indices.chunks_exact(3) {
        let vs: Vec<Vertex> = tri.iter().filter_map(|&i| vertices.get(i as usize).copied()).collect();
        let [a, b, c] = vs.as_slice() else { continue };
        let (pa, pb, pc) = (Vec3::from(a.position), Vec3::from(b.position), Vec3::from(c.position));
        let normal = (pb - pa).cross(pc - pa).normalize_or(Vec3::Y).to_array();
        for v in [a, b, c] {
            out.push(Vertex { normal, tangent: [0.0; 4], ..*v });
        }
    }
    let count = out.len() as u32;
    (out, (0..count).collect())
}

/// `extras.refllab.planar` of a primitive: true declares it a planar
/// reflector; anything but a boolean is ignored with a warning.
fn declared_planar(extras: Option<&str>, pptr: &str, file: &str, warnings: &mut Vec<SceneWarning>) -> bool {
    let value: Option<serde_json::Value> = extras.and_then(|e| serde_json::from_str(e).ok());
    match value.as_ref().and_then(|v| v.get("refllab")).and_then(|r| r.get("planar")) {
        None => false,
        Some(serde_json::Value::Bool(b)) => *b,
        Some(other) => {
            let why = format!("extras.refllab.planar must be true or false, found {other}; ignored");
            super::warn(warnings, file, &format!("{pptr}/extras/refllab/planar"), why);
            false
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn planar_extras_are_a_boolean_or_a_warning() {
        let mut w = Vec::new();
        assert!(declared_planar(Some(r#"{"refllab":{"planar":true}}"#), "/meshes/0/primitives/0", "f", &mut w));
        assert!(!declared_planar(Some(r#"{"refllab":{"planar":false}}"#), "/meshes/0/primitives/0", "f", &mut w));
        assert!(!declared_planar(Some(r#"{"other":1}"#), "/meshes/0/primitives/0", "f", &mut w));
        assert!(!declared_planar(None, "/meshes/0/primitives/0", "f", &mut w));
        assert!(w.is_empty());
        assert!(!declared_planar(Some(r#"{"refllab":{"planar":"yes"}}"#), "/meshes/0/primitives/0", "f", &mut w));
        assert_eq!(w.len(), 1);
        assert!(w[0].pointer.ends_with("/extras/refllab/planar"), "{:?}", w[0]);
    }

    #[test]
    fn strips_alternate_winding_and_fans_pivot() {
        let (s, d) = triangle_list(&[0, 1, 2, 3, 4], Mode::TriangleStrip);
        assert_eq!((s, d), (vec![0, 1, 2, 2, 1, 3, 2, 3, 4], 0));
        let (f, _) = triangle_list(&[0, 1, 2, 3], Mode::TriangleFan);
        assert_eq!(f, vec![0, 1, 2, 0, 2, 3]);
        assert_eq!(triangle_list(&[0, 1], Mode::TriangleStrip), (vec![], 2));
        assert_eq!(triangle_list(&[0, 1, 2, 3], Mode::Triangles), (vec![0, 1, 2], 1));
    }

    #[test]
    fn flat_normals_face_counter_clockwise_front() {
        let v = |x: f32, y: f32| Vertex { position: [x, y, 0.0], tangent: [1.0, 0.0, 0.0, 1.0], ..Default::default() };
        let (vs, is) = flat_normals(&[v(0.0, 0.0), v(1.0, 0.0), v(0.0, 1.0)], &[0, 1, 2, 0, 2, 1]);
        assert_eq!(is, vec![0, 1, 2, 3, 4, 5]);
        assert_eq!(vs[0].normal, [0.0, 0.0, 1.0]);
        assert_eq!(vs[3].normal, [0.0, 0.0, -1.0]);
        assert_eq!(vs[0].tangent, [0.0; 4]);
    }
}
