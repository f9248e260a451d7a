//! Bytes to a checked glTF document, and buffer/image resolution.
//!
//! Why this is hand-written rather than `gltf::import`: that path panics on
//! input we must survive. `Glb::from_slice` subtracts 12 from the header's
//! length without checking (a truncated GLB underflows), relative URIs are
//! percent-decoded with `unwrap()`, an image's bufferView is sliced without a
//! range check, and the primitive validation hook indexes `accessors` with the
//! POSITION index before anything has checked it. So: the GLB container is
//! parsed here, JSON goes through `serde_json` into `gltf::json::Root`, the
//! one index the hook trusts is checked first, and only then does the gltf
//! crate's own validation run, its errors turned into JSON pointers. Buffers
//! and images are resolved lazily, so an unused placeholder buffer or an
//! unused image in an odd format does not stop a scene from loading.

use std::path::{Path, PathBuf};

use gltf::json;
use json::validation::{Checked, Validate};

use super::uri::read_uri;
use crate::scene::{Image, SceneError, SceneWarning, validate};

/// A parsed, validated document and what is needed to resolve its resources.
pub struct Source {
    pub root: json::Root,
    /// The document's `animations`, as JSON: read by `gltf/animation.rs`
    /// rather than gltf-json (see [`parse_json`]).
    pub animations: Option<serde_json::Value>,
    pub file: String,
    base: PathBuf,
    /// Whether URIs may name files outside `base` (`--allow-outside-uris`).
    allow_outside: bool,
    blob: Option<Vec<u8>>,
    buffers: Vec<Option<Vec<u8>>>,
}

/// A range of a loaded buffer, checked to lie inside it.
pub struct ViewRange {
    buffer: usize,
    start: usize,
    end: usize,
    /// The view's byteStride, if it has one.
    pub stride: Option<usize>,
}

/// Largest image side we decode (Vulkan's maxImageDimension2D on lavapipe).
const MAX_IMAGE_SIDE: u32 = 16384;

/// Largest image file read from a URI: far more than any PNG or JPEG of
/// [`MAX_IMAGE_SIDE`]² needs, and a bound on what a URI can make us read.
const MAX_IMAGE_FILE: u64 = 1 << 30;

impl Source {
    /// Read and parse `path`; `file` is how errors name it. Unless
    /// `allow_outside`, URIs are confined to the file's folder.
    pub fn open(path: &Path, file: &str, allow_outside: bool, warnings: &mut Vec<SceneWarning>) -> Result<Source, SceneError> {
        let bytes = std::fs::read(path).map_err(|source| SceneError::Io { file: file.into(), source })?;
        let is_glb_name = path.extension().is_some_and(|e| e.eq_ignore_ascii_case("glb"));
        if is_glb_name && !bytes.starts_with(b"glTF") {
            let magic: Vec<u8> = bytes.iter().take(4).copied().collect();
            return Err(SceneError::invalid(file, "/", format!("not a GLB file: magic is {magic:?}, expected \"glTF\"")));
        }
        let (json_bytes, blob) = if bytes.starts_with(b"glTF") {
            let glb = split_glb(&bytes).map_err(|p| SceneError::invalid(file, "/", p))?;
            if glb.trailing > 0 {
                super::warn(warnings, file, "/", format!("{} bytes after the GLB's declared length are ignored", glb.trailing));
            }
            (glb.json.to_vec(), glb.bin.map(<[u8]>::to_vec))
        } else {
            (bytes, None)
        };
        let (root, animations) = parse_json(&json_bytes).map_err(|(ptr, p)| SceneError::invalid(file, ptr, p))?;
        let base = path.parent().map(Path::to_path_buf).unwrap_or_default();
        let buffers = vec![None; root.buffers.len()];
        Ok(Source { root, animations, file: file.into(), base, allow_outside, blob, buffers })
    }

    pub fn err(&self, pointer: impl Into<String>, problem: impl Into<String>) -> SceneError {
        SceneError::invalid(self.file.clone(), pointer, problem)
    }

    /// The bytes of buffer `index`, exactly `byteLength` long.
    pub fn buffer(&mut self, index: usize) -> Result<&[u8], SceneError> {
        let ptr = format!("/buffers/{index}");
        let Some(json) = self.root.buffers.get(index) else {
            return Err(self.err(ptr, "buffer does not exist"));
        };
        if self.buffers.get(index).is_some_and(Option::is_none) {
            let declared = usize::try_from(json.byte_length.0).map_err(|_| self.err(&ptr, "byteLength too large"))?;
            let mut data = match json.uri.as_deref() {
                // Only byteLength bytes are used, so no more are read.
                Some(uri) => {
                    read_uri(&self.base, uri, json.byte_length.0, self.allow_outside).map_err(|p| self.err(format!("{ptr}/uri"), p))?
                }
                None if index == 0 => match self.blob.take() {
                    Some(blob) => blob,
                    None => return Err(self.err(ptr, "buffer has no uri and the file has no GLB BIN chunk")),
                },
                None => return Err(self.err(ptr, "buffer has no uri (only buffer 0 of a GLB may use the BIN chunk)")),
            };
            if data.len() < declared {
                return Err(self.err(ptr, format!("buffer holds {} bytes but byteLength is {declared}", data.len())));
            }
            data.truncate(declared);
            if let Some(slot) = self.buffers.get_mut(index) {
                *slot = Some(data);
            }
        }
        match self.buffers.get(index) {
            Some(Some(data)) => Ok(data),
            _ => Err(SceneError::invalid(self.file.clone(), ptr, "buffer could not be loaded")),
        }
    }

    /// Load the buffer behind view `index` and check the view lies inside it.
    pub fn view(&mut self, index: usize) -> Result<ViewRange, SceneError> {
        let ptr = format!("/bufferViews/{index}");
        let Some(v) = self.root.buffer_views.get(index) else {
            return Err(self.err(ptr, "bufferView does not exist"));
        };
        let (buffer, stride) = (v.buffer.value(), v.byte_stride.map(|s| s.0));
        let start = usize::try_from(v.byte_offset.map_or(0, |o| o.0)).unwrap_or(usize::MAX);
        let length = usize::try_from(v.byte_length.0).unwrap_or(usize::MAX);
        let have = self.buffer(buffer)?.len();
        validate::view_in_buffer(start, length, have).map_err(|p| self.err(ptr, p))?;
        Ok(ViewRange { buffer, start, end: start + length, stride })
    }

    /// The bytes of a view checked by [`Source::view`].
    pub fn bytes(&self, r: &ViewRange) -> &[u8] {
        match self.buffers.get(r.buffer) {
            Some(Some(data)) => data.get(r.start..r.end).unwrap_or(&[]),
            _ => &[],
        }
    }

    /// Decode image `index` to RGBA8. Only PNG and JPEG are supported.
    pub fn image(&mut self, index: usize) -> Result<Image, SceneError> {
        let ptr = format!("/images/{index}");
        let Some(img) = self.root.images.get(index) else {
            return Err(self.err(ptr, "image does not exist"));
        };
        let name = img.name.clone().or_else(|| img.uri.clone().filter(|u| !u.starts_with("data:"))).unwrap_or_else(|| ptr.clone());
        let bytes = match (img.uri.clone(), img.buffer_view) {
            (Some(uri), _) => {
                let bytes =
                    read_uri(&self.base, &uri, MAX_IMAGE_FILE + 1, self.allow_outside).map_err(|p| self.err(format!("{ptr}/uri"), p))?;
                if bytes.len() as u64 > MAX_IMAGE_FILE {
                    return Err(self.err(format!("{ptr}/uri"), format!("image file is larger than {} MiB", MAX_IMAGE_FILE >> 20)));
                }
                bytes
            }
            (None, Some(view)) => {
                let r = self.view(view.value())?;
                self.bytes(&r).to_vec()
            }
            (None, None) => return Err(self.err(ptr, "image has neither uri nor bufferView")),
        };
        let format = if bytes.starts_with(b"\x89PNG\r\n\x1a\n") {
            image::ImageFormat::Png
        } else if bytes.starts_with(&[0xFF, 0xD8, 0xFF]) {
            image::ImageFormat::Jpeg
        } else {
            let what =
                if bytes.len() >= 12 && &bytes[0..4] == b"RIFF" && &bytes[8..12] == b"WEBP" { "WebP" } else { "an unrecognised format" };
            return Err(self.err(ptr, format!("image is {what}; only PNG and JPEG are supported")));
        };
        let mut reader = image::ImageReader::with_format(std::io::Cursor::new(&bytes), format);
        let mut limits = image::Limits::default();
        limits.max_image_width = Some(MAX_IMAGE_SIDE);
        limits.max_image_height = Some(MAX_IMAGE_SIDE);
        reader.limits(limits);
        let decoded = reader.decode().map_err(|e| self.err(&ptr, format!("cannot decode {format:?} image: {e}")))?;
        let rgba = decoded.to_rgba8();
        let (width, height) = rgba.dimensions();
        if width == 0 || height == 0 {
            return Err(self.err(ptr, "image is empty"));
        }
        Ok(Image { name, width, height, rgba8: rgba.into_raw() })
    }
}

/// The chunks of a GLB container.
#[derive(Debug, PartialEq)]
struct Glb<'a> {
    json: &'a [u8],
    bin: Option<&'a [u8]>,
    /// Bytes after the header's declared length (ignored).
    trailing: usize,
}

/// Split a GLB container (glTF §4.4) into its JSON and optional BIN chunks.
fn split_glb(bytes: &[u8]) -> Result<Glb<'_>, String> {
    let u32_at = |at: usize| bytes.get(at..at + 4).and_then(|b| b.try_into().ok()).map(u32::from_le_bytes);
    let (Some(version), Some(length)) = (u32_at(4), u32_at(8)) else {
        return Err(format!("GLB header is truncated ({} bytes)", bytes.len()));
    };
    if version != 2 {
        return Err(format!("GLB version {version} is not supported (only 2)"));
    }
    let length = length as usize;
    if length < 12 {
        return Err(format!("GLB header length {length} is smaller than the header"));
    }
    if length > bytes.len() {
        return Err(format!("GLB is truncated: header says {length} bytes, file has {}", bytes.len()));
    }
    let (mut json, mut bin, mut at) = (None, None, 12usize);
    while at < length {
        let header = if at + 8 <= length { (u32_at(at), u32_at(at + 4)) } else { (None, None) };
        let (Some(chunk_len), Some(kind)) = header else {
            return Err(format!("GLB chunk header at byte {at} is truncated"));
        };
        let start = at + 8;
        let end = start.saturating_add(chunk_len as usize);
        let Some(data) = bytes.get(start..end).filter(|_| end <= length) else {
            return Err(format!("GLB chunk at byte {at} ({chunk_len} bytes) runs past the end of the GLB"));
        };
        match &kind.to_le_bytes() {
            b"JSON" if json.is_none() && at == 12 => json = Some(data),
            b"JSON" => return Err(format!("unexpected JSON chunk at byte {at}")),
            _ if json.is_none() => return Err(format!("the first GLB chunk (byte {at}) is not JSON")),
            b"BIN\0" if bin.is_none() => bin = Some(data),
            b"BIN\0" => return Err(format!("second BIN chunk at byte {at}")),
            _ => {} // Unknown chunk types must be ignored (glTF §4.4.3.1).
        }
        at = end;
    }
    match json {
        Some(json) => Ok(Glb { json, bin, trailing: bytes.len() - length }),
        None => Err("GLB has no JSON chunk".into()),
    }
}

/// JSON to `Root`, bridging where gltf-json is stricter than the spec:
/// integral numbers written as floats (`"count": 3.0`, valid JSON and
/// accepted by glTF-Validator) become integers, since serde refuses them for
/// integer fields (it accepts integers for floats, so nothing else changes);
/// a scene without `nodes` gets an empty list; and `animations` are taken
/// out before deserialising (gltf-json refuses valid ones, e.g. a
/// KHR_animation_pointer channel target with no `node`) and returned as
/// JSON for `gltf/animation.rs`. Returns the root and the animations, or
/// the pointer and problem.
fn parse_json(bytes: &[u8]) -> Result<(json::Root, Option<serde_json::Value>), (String, String)> {
    use serde_json::Value;
    let mut value: Value = serde_json::from_slice(bytes).map_err(|e| ("/".to_string(), format!("invalid JSON: {e}")))?;
    integralise(&mut value, 0);
    let mut animations = None;
    if let Value::Object(root) = &mut value {
        animations = root.remove("animations");
        if let Some(Value::Array(scenes)) = root.get_mut("scenes") {
            for scene in scenes.iter_mut().filter_map(Value::as_object_mut) {
                scene.entry("nodes").or_insert_with(|| Value::Array(Vec::new()));
            }
        }
    }
    let text = serde_json::to_vec(&value).map_err(|e| ("/".to_string(), format!("invalid JSON: {e}")))?;
    match json::deserialize::from_slice(&text) {
        Ok(root) => Ok((root, animations)),
        Err(e) => {
            Err(locate_type_error(&value).unwrap_or_else(|| ("/".into(), format!("not a valid glTF document: {}", without_position(&e)))))
        }
    }
}

/// The pointer (relative to `v`) of the first number in `v` beyond f32's
/// range.
fn beyond_f32(v: &serde_json::Value, at: String) -> Option<String> {
    use serde_json::Value;
    match v {
        Value::Number(n) => n.as_f64().filter(|x| x.abs() > f64::from(f32::MAX)).map(|_| at),
        Value::Array(a) => a.iter().enumerate().find_map(|(i, x)| beyond_f32(x, format!("{at}/{i}"))),
        Value::Object(o) => o.iter().find_map(|(k, x)| beyond_f32(x, format!("{at}/{}", k.replace('~', "~0").replace('/', "~1")))),
        _ => None,
    }
}

/// serde's message without " at line L column C": the position is in the
/// re-serialised text, not in the user's file, and would mislead.
fn without_position(e: &serde_json::Error) -> String {
    let msg = e.to_string();
    match msg.rfind(" at line ") {
        Some(i) => msg[..i].to_string(),
        None => msg,
    }
}

/// Which top-level object a deserialisation error is in: each element of
/// the root arrays (and `asset`) is deserialised alone until one fails, so
/// the error names `/accessors/3` rather than the whole file.
fn locate_type_error(value: &serde_json::Value) -> Option<(String, String)> {
    use serde::de::DeserializeOwned;
    use serde_json::Value;
    fn fails<T: DeserializeOwned>(v: &Value) -> Option<String> {
        let text = serde_json::to_vec(v).ok()?;
        serde_json::from_slice::<T>(&text).err().map(|e| without_position(&e))
    }
    let root = value.as_object()?;
    if let Some(problem) = root.get("asset").and_then(fails::<json::Asset>) {
        return Some(("/asset".into(), problem));
    }
    type Check = fn(&Value) -> Option<String>;
    let arrays: [(&str, &str, Check); 12] = [
        ("accessors", "accessor", fails::<json::Accessor>),
        ("buffers", "buffer", fails::<json::Buffer>),
        ("bufferViews", "bufferView", fails::<json::buffer::View>),
        ("cameras", "camera", fails::<json::Camera>),
        ("images", "image", fails::<json::Image>),
        ("materials", "material", fails::<json::Material>),
        ("meshes", "mesh", fails::<json::Mesh>),
        ("nodes", "node", fails::<json::Node>),
        ("samplers", "sampler", fails::<json::texture::Sampler>),
        ("scenes", "scene", fails::<json::Scene>),
        ("skins", "skin", fails::<json::Skin>),
        ("textures", "texture", fails::<json::Texture>),
    ];
    for (key, one, check) in arrays {
        match root.get(key) {
            None => {}
            Some(Value::Array(items)) => {
                if let Some((i, problem)) = items.iter().enumerate().find_map(|(i, v)| check(v).map(|p| (i, p))) {
                    let mut at = format!("/{key}/{i}");
                    if problem.starts_with("number out of range") {
                        // serde (float_roundtrip) refuses 1e39 for an f32:
                        // point at the number itself.
                        if let Some(inner) = items.get(i).and_then(|v| beyond_f32(v, String::new())) {
                            at.push_str(&inner);
                        }
                    }
                    return Some((at, format!("not a valid glTF {one}: {problem}")));
                }
            }
            Some(other) => return Some((format!("/{key}"), format!("must be an array, found {other}"))),
        }
    }
    None
}

fn integralise(v: &mut serde_json::Value, depth: usize) {
    use serde_json::Value;
    if depth > 256 {
        return; // serde_json's own recursion limit (128) makes this unreachable.
    }
    match v {
        Value::Number(n) if n.is_f64() => {
            if let Some(f) = n.as_f64().filter(|f| f.fract() == 0.0 && f.abs() < 9.0e15) {
                *v = if f < 0.0 { Value::from(f as i64) } else { Value::from(f as u64) };
            }
        }
        Value::Array(a) => a.iter_mut().for_each(|x| integralise(x, depth + 1)),
        Value::Object(o) => o.values_mut().for_each(|x| integralise(x, depth + 1)),
        _ => {}
    }
}

/// Run the gltf crate's validation and map its first real error to a
/// pointer. Some reports are left to the loader, which checks those objects
/// itself when (and only when) it uses them: glTF allows a primitive with no
/// POSITION (not drawn) and an accessor with no bufferView (zeros), an
/// unknown enum value in an object nobody uses is harmless, and
/// textures whose only source is an extension (EXT_texture_webp) are refused
/// when a material actually uses them.
pub fn validate(root: &json::Root, file: &str) -> Result<(), SceneError> {
    // The crate's primitive hook indexes `accessors` with POSITION unchecked.
    for (m, mesh) in root.meshes.iter().enumerate() {
        for (p, prim) in mesh.primitives.iter().enumerate() {
            if let Some(a) = prim.attributes.get(&Checked::Valid(json::mesh::Semantic::Positions)) {
                if a.value() >= root.accessors.len() {
                    return Err(SceneError::invalid(
                        file,
                        format!("/meshes/{m}/primitives/{p}/attributes/POSITION"),
                        format!("accessor {} does not exist", a.value()),
                    ));
                }
            }
        }
    }
    let mut errors = Vec::new();
    root.validate(root, json::Path::new, &mut |path, e| errors.push((pointer(&path().0), e)));
    let mut fatal = errors.into_iter().filter(|(ptr, e)| !tolerated(ptr, *e));
    if let Some((ptr, e)) = fatal.next() {
        use json::validation::Error as E;
        let what = match e {
            E::IndexOutOfBounds => "index out of bounds",
            E::Invalid => "invalid value",
            E::Missing => "required property missing",
            E::Oversize => "value too large for this platform",
            E::Unsupported => "unsupported",
        };
        let more = fatal.count();
        let problem = if more > 0 { format!("{what} (and {more} more problems)") } else { what.to_string() };
        return Err(SceneError::invalid(file, ptr, problem));
    }
    Ok(())
}

fn tolerated(ptr: &str, e: json::validation::Error) -> bool {
    use json::validation::Error as E;
    let s: Vec<&str> = ptr.split('/').skip(1).collect();
    matches!(
        (s.as_slice(), e),
        (["meshes", _, "primitives", _, "attributes", "POSITION"], E::Missing)
            | (["meshes", _, "primitives", _, "attributes", "POSITION", "min" | "max"], _)
            | (["accessors", _, "bufferView"], E::Missing)
            | (["accessors", _, "type" | "componentType"], E::Invalid)
            | (["textures", _, "source"], E::Missing)
            | (["extensions", "KHR_lights_punctual", "lights", _, "type"], E::Invalid)
    )
}

/// A gltf_json path (`meshes[0].primitives[1].attributes["POSITION"]`) as a
/// JSON pointer (`/meshes/0/primitives/1/attributes/POSITION`). Extension
/// fields are named after the Rust field, so they are mapped back.
pub fn pointer(path: &str) -> String {
    let path = path.split(" = \"").next().unwrap_or(path);
    let mut out = String::new();
    let mut prev = String::new();
    let push = |seg: &str, prev: &mut String, out: &mut String| {
        let seg = if prev == "extensions" {
            match seg {
                "khrLightsPunctual" => "KHR_lights_punctual",
                "emissiveStrength" => "KHR_materials_emissive_strength",
                "khrMaterialsVariants" => "KHR_materials_variants",
                s => s,
            }
        } else {
            seg
        };
        out.push('/');
        out.push_str(&seg.replace('~', "~0").replace('/', "~1"));
        *prev = seg.to_string();
    };
    let mut rest = path;
    while !rest.is_empty() {
        if let Some(r) = rest.strip_prefix("[\"") {
            let end = r.find("\"]").unwrap_or(r.len());
            push(&r[..end], &mut prev, &mut out);
            rest = r.get(end + 2..).unwrap_or("");
        } else if let Some(r) = rest.strip_prefix('[') {
            let end = r.find(']').unwrap_or(r.len());
            push(&r[..end], &mut prev, &mut out);
            rest = r.get(end + 1..).unwrap_or("");
        } else {
            let r = rest.strip_prefix('.').unwrap_or(rest);
            let end = r.find(['.', '[']).unwrap_or(r.len());
            if end > 0 {
                push(&r[..end], &mut prev, &mut out);
            }
            rest = &r[end..];
        }
    }
    if out.is_empty() { "/".into() } else { out }
}

#[cfg(test)]
#[path = "source_tests.rs"]
mod tests;
