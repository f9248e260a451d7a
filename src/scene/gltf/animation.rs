//! glTF animations to [`NodeTracks`], read from the document's JSON.
//!
//! Why from `serde_json::Value` and not gltf-json: gltf-json refuses valid
//! files (a KHR_animation_pointer target has no `node`), so `source.rs`
//! takes `animations` out before deserialising and hands the JSON here.
//! Every index is checked before use and every problem names its pointer.
//!
//! Why the checks are what they are: the sampler (`scene::animation`)
//! trusts that times are finite and strictly increasing and that there is
//! one value per key (three for CUBICSPLINE), finite, with rotation keys of
//! non-zero length. A file that breaks any of these is refused (exit 3),
//! as are the encodings glTF §3.11 forbids (input SCALAR FLOAT; translation
//! and scale VEC3 FLOAT; rotation VEC4 FLOAT or normalised integers), since
//! the spec's rules say what the numbers mean only for those.
//!
//! What is skipped with one warning per kind, naming the first channel:
//! `weights` (morph targets are not drawn), `pointer`
//! (KHR_animation_pointer), a channel with no target node, and a sampler
//! whose input accessor has no data (no bufferView or sparse: glTF reads
//! that as zeros, which are not increasing times, and glTF-Validator
//! accepts such files because it does not check data that is not there).
//! A second channel animating a property that an earlier one already
//! animates is skipped with a warning too (the first wins).

use std::collections::HashMap;
use std::sync::Arc;

use glam::{Quat, Vec3};
use gltf::json::accessor::{ComponentType, Type};
use serde_json::{Map, Value};

use super::accessor;
use super::source::Source;
use crate::scene::animation::{Interpolation, NodeTracks, Track};
use crate::scene::{SceneError, SceneWarning, validate};

/// Node index → its animated properties.
pub type Animated = HashMap<usize, Arc<NodeTracks>>;

#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Path {
    Translation,
    Rotation,
    Scale,
}

impl Path {
    fn name(self) -> &'static str {
        match self {
            Path::Translation => "translation",
            Path::Rotation => "rotation",
            Path::Scale => "scale",
        }
    }
}

/// Channels skipped for one reason: the first one's pointer and a count.
#[derive(Default)]
struct Skipped {
    first: Option<String>,
    count: usize,
}

impl Skipped {
    fn add(&mut self, ptr: &str) {
        self.first.get_or_insert_with(|| ptr.to_string());
        self.count += 1;
    }
    fn warn(&self, src: &Source, warnings: &mut Vec<SceneWarning>, why: &str) {
        if let Some(first) = &self.first {
            super::warn(warnings, &src.file, first, format!("{} channel(s) ignored: {why}", self.count));
        }
    }
}

/// A sampler read once and shared by the channels that use it.
struct Sampler {
    interpolation: Interpolation,
    times: Vec<f32>,
    output: usize,
}

/// Read and check every animation; the result maps each animated node to its tracks.
pub fn read(src: &mut Source, warnings: &mut Vec<SceneWarning>) -> Result<Animated, SceneError> {
    let Some(anims) = src.animations.take() else {
        return Ok(Animated::new());
    };
    let Value::Array(anims) = anims else {
        return Err(src.err("/animations", "animations must be an array"));
    };
    let mut nodes: HashMap<usize, NodeTracks> = HashMap::new();
    let [mut weights, mut pointers, mut no_node, mut no_data] = [(); 4].map(|_| Skipped::default());
    for (a, anim) in anims.iter().enumerate() {
        let ptr = format!("/animations/{a}");
        let anim = object(src, anim, &ptr)?;
        let samplers = array(src, anim, "samplers", &ptr)?;
        for (c, channel) in array(src, anim, "channels", &ptr)?.iter().enumerate() {
            let cptr = format!("{ptr}/channels/{c}");
            let channel = object(src, channel, &cptr)?;
            let tptr = format!("{cptr}/target");
            let target = object(src, channel.get("target").unwrap_or(&Value::Null), &tptr)?;
            let s = index(src, channel.get("sampler"), &format!("{cptr}/sampler"), samplers.len(), "sampler")?;
            let path = match target.get("path").and_then(Value::as_str) {
                Some("translation") => Path::Translation,
                Some("rotation") => Path::Rotation,
                Some("scale") => Path::Scale,
                Some("weights") => {
                    weights.add(&cptr);
                    continue;
                }
                Some("pointer") => {
                    pointers.add(&cptr);
                    continue;
                }
                Some(other) => return Err(src.err(format!("{tptr}/path"), format!("unknown animation path {other:?}"))),
                None => return Err(src.err(format!("{tptr}/path"), "required string missing")),
            };
            let Some(node) = target.get("node") else {
                no_node.add(&cptr);
                continue;
            };
            let node = index(src, Some(node), &format!("{tptr}/node"), src.root.nodes.len(), "node")?;
            if src.root.nodes[node].matrix.is_some() {
                let why = format!("node {node} has a matrix; an animated node must use translation/rotation/scale (glTF §3.11)");
                return Err(src.err(format!("{tptr}/node"), why));
            }
            let sptr = format!("{ptr}/samplers/{s}");
            let Some(sampler) = sampler(src, &samplers[s], &sptr)? else {
                no_data.add(&format!("{sptr}/input"));
                continue;
            };
            let tracks = match nodes.entry(node) {
                std::collections::hash_map::Entry::Occupied(e) => e.into_mut(),
                std::collections::hash_map::Entry::Vacant(e) => e.insert(rest(src, node)?),
            };
            let taken = match path {
                Path::Translation => tracks.translation.is_some(),
                Path::Rotation => tracks.rotation.is_some(),
                Path::Scale => tracks.scale.is_some(),
            };
            if taken {
                let why = format!("node {node}'s {} is already animated by an earlier channel; this channel is ignored", path.name());
                super::warn(warnings, &src.file, &cptr, why);
                continue;
            }
            let Sampler { interpolation, times, output } = sampler;
            match path {
                Path::Rotation => {
                    let values = rotations(src, output, &format!("{sptr}/output"), &times, interpolation)?;
                    tracks.rotation = Some(Track { interpolation, times, values });
                }
                Path::Translation | Path::Scale => {
                    let values = vectors(src, output, &format!("{sptr}/output"), &times, interpolation)?;
                    let track = Some(Track { interpolation, times, values });
                    if path == Path::Translation { tracks.translation = track } else { tracks.scale = track }
                }
            }
        }
    }
    weights.warn(src, warnings, "morph target weights are not animated (morph targets are not supported)");
    pointers.warn(src, warnings, "KHR_animation_pointer is not supported");
    no_node.warn(src, warnings, "the channel's target has no node");
    no_data.warn(src, warnings, "the sampler's input accessor has no data (no bufferView), so there are no key times");
    Ok(nodes.into_iter().map(|(n, t)| (n, Arc::new(t))).collect())
}

fn object<'a>(src: &Source, v: &'a Value, ptr: &str) -> Result<&'a Map<String, Value>, SceneError> {
    v.as_object().ok_or_else(|| src.err(ptr, format!("must be an object, found {v}")))
}

fn array<'a>(src: &Source, obj: &'a Map<String, Value>, key: &str, ptr: &str) -> Result<&'a [Value], SceneError> {
    match obj.get(key) {
        Some(Value::Array(a)) => Ok(a),
        Some(other) => Err(src.err(format!("{ptr}/{key}"), format!("must be an array, found {other}"))),
        None => Err(src.err(format!("{ptr}/{key}"), "required array missing")),
    }
}

fn index(src: &Source, v: Option<&Value>, ptr: &str, len: usize, what: &str) -> Result<usize, SceneError> {
    let Some(i) = v.and_then(Value::as_u64) else {
        return Err(src.err(ptr, format!("required {what} index missing or not a non-negative integer")));
    };
    usize::try_from(i).ok().filter(|&i| i < len).ok_or_else(|| src.err(ptr, format!("{what} {i} does not exist")))
}

/// Sampler `sptr`'s interpolation and checked key times, or `None` when
/// its input accessor holds no data.
fn sampler(src: &mut Source, v: &Value, sptr: &str) -> Result<Option<Sampler>, SceneError> {
    let s = object(src, v, sptr)?;
    let interpolation = match s.get("interpolation") {
        None => Interpolation::Linear,
        Some(Value::String(i)) if i == "LINEAR" => Interpolation::Linear,
        Some(Value::String(i)) if i == "STEP" => Interpolation::Step,
        Some(Value::String(i)) if i == "CUBICSPLINE" => Interpolation::CubicSpline,
        Some(other) => return Err(src.err(format!("{sptr}/interpolation"), format!("unknown interpolation {other}"))),
    };
    let accessors = src.root.accessors.len();
    let input = index(src, s.get("input"), &format!("{sptr}/input"), accessors, "accessor")?;
    let output = index(src, s.get("output"), &format!("{sptr}/output"), accessors, "accessor")?;
    let iptr = format!("{sptr}/input");
    // The declared type is checked even when there is no data to read.
    let acc = &src.root.accessors[input];
    use gltf::json::validation::Checked::Valid;
    if let (Valid(ct), Valid(ty)) = (acc.component_type, acc.type_) {
        if ty != Type::Scalar || ct.0 != ComponentType::F32 {
            let got = format!("{} {}", accessor::type_name(ty), accessor::component_name(ct.0));
            return Err(src.err(iptr, format!("input accessor {input} is {got}, expected SCALAR FLOAT")));
        }
    }
    if acc.buffer_view.is_none() && acc.sparse.is_none() {
        return Ok(None);
    }
    let packed = accessor::read(src, input, &iptr)?;
    let times: Vec<f32> = packed.floats([0.0]).into_iter().map(|[t]| t).collect();
    validate::key_times(&times, interpolation == Interpolation::CubicSpline)
        .map_err(|p| src.err(iptr, format!("input accessor {input}: {p}")))?;
    Ok(Some(Sampler { interpolation, times, output }))
}

/// Output accessor `output` read as floats after its type and count are checked.
fn outputs<const N: usize>(
    src: &mut Source,
    output: usize,
    optr: &str,
    keys: usize,
    interpolation: Interpolation,
    normalized_ok: &[ComponentType],
) -> Result<Vec<[f32; N]>, SceneError> {
    let packed = accessor::read(src, output, optr)?;
    let ty = if N == 4 { Type::Vec4 } else { Type::Vec3 };
    packed.expect(&[ty], normalized_ok).map_err(|p| src.err(optr, format!("output accessor {output}: {p}")))?;
    let per_key = if interpolation == Interpolation::CubicSpline { 3 } else { 1 };
    if packed.count != keys * per_key {
        let why = format!(
            "output accessor {output} has {} elements; {keys} keys{} need {}",
            packed.count,
            if per_key == 3 { " of CUBICSPLINE (in-tangent, value, out-tangent)" } else { "" },
            keys * per_key
        );
        return Err(src.err(optr, why));
    }
    let values = packed.floats([0.0; N]);
    validate::all_finite(&values, "output").map_err(|p| src.err(optr, format!("accessor {output}: {p}")))?;
    Ok(values)
}

fn vectors(src: &mut Source, output: usize, optr: &str, times: &[f32], i: Interpolation) -> Result<Vec<Vec3>, SceneError> {
    Ok(outputs::<3>(src, output, optr, times.len(), i, &[])?.into_iter().map(Vec3::from).collect())
}

/// Rotation keys normalised (CUBICSPLINE tangents are left as they are).
fn rotations(src: &mut Source, output: usize, optr: &str, times: &[f32], i: Interpolation) -> Result<Vec<Quat>, SceneError> {
    use ComponentType::{I8, I16, U8, U16};
    let raw = outputs::<4>(src, output, optr, times.len(), i, &[I8, U8, I16, U16])?;
    let is_value = |k: usize| i != Interpolation::CubicSpline || k % 3 == 1;
    raw.into_iter()
        .enumerate()
        .map(|(k, q)| {
            if !is_value(k) {
                return Ok(Quat::from_array(q));
            }
            let q = validate::unit_quaternion(q).map_err(|p| src.err(optr, format!("accessor {output} element {k}: {p}")))?;
            Ok(Quat::from_array(q))
        })
        .collect()
}

/// The rest TRS of node `n` (the values an unanimated property keeps).
fn rest(src: &Source, n: usize) -> Result<NodeTracks, SceneError> {
    let node = &src.root.nodes[n];
    let ptr = format!("/nodes/{n}");
    let t = node.translation.unwrap_or([0.0; 3]);
    let s = node.scale.unwrap_or([1.0; 3]);
    if t.iter().chain(&s).any(|c| !c.is_finite()) {
        return Err(src.err(ptr, "translation or scale is not finite"));
    }
    let r = validate::unit_quaternion(node.rotation.as_ref().map_or([0.0, 0.0, 0.0, 1.0], |q| q.0))
        .map_err(|p| src.err(format!("{ptr}/rotation"), p))?;
    Ok(NodeTracks {
        node: ptr,
        rest_translation: Vec3::from(t),
        rest_rotation: Quat::from_array(r),
        rest_scale: Vec3::from(s),
        translation: None,
        rotation: None,
        scale: None,
    })
}
