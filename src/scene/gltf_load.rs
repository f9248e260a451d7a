//! glTF 2.0 loading: a `.gltf` (external or data-URI resources) or `.glb`
//! file to a plain-CPU [`Scene`].
//!
//! Why it is built this way: scenes come from files nobody here wrote, so the
//! loader must refuse bad input with a pointer the user can look up, never
//! panic, and never hand the GPU an index or range it would trust. The gltf
//! crate is used for what it does safely (JSON schema, enum and index
//! validation, typed structs), but not for container parsing, resource
//! resolution or accessor reading, which panic on malformed input (see
//! `gltf/source.rs` and `gltf/accessor.rs` for the specific cases). The
//! loader works on `gltf::json` structs directly, where every lookup is a
//! checked `.get()`, rather than on the crate's wrapper types, whose
//! accessors `unwrap()` things validation does not cover (an orthographic
//! camera without `orthographic`, an image view without `mimeType`).
//!
//! Stages: [`source`] (bytes → validated `json::Root`; buffers and images on
//! demand, their URIs through [`uri`]), [`animation`] (channels and samplers
//! to node tracks, checked), [`nodes`] (the hierarchy: instances, camera, lights, converting
//! meshes through [`mesh`] and [`accessor`] as nodes use them), [`material`]
//! (materials, textures, samplers, images on first use). Pure checks on
//! decoded numbers live in [`super::validate`].
//!
//! Supported extensions: `KHR_lights_punctual` and
//! `KHR_materials_emissive_strength`. Others in `extensionsUsed` are warned
//! about and ignored; others in `extensionsRequired` refuse the file.

#[path = "gltf/accessor.rs"]
mod accessor;
#[path = "gltf/animation.rs"]
mod animation;
#[cfg(test)]
#[path = "gltf/animation_tests.rs"]
mod animation_tests;
#[cfg(test)]
#[path = "gltf/built_tests.rs"]
mod built_tests;
#[cfg(test)]
#[path = "gltf/corpus_tests.rs"]
mod corpus_tests;
#[path = "gltf/material.rs"]
mod material;
#[path = "gltf/mesh.rs"]
mod mesh;
#[path = "gltf/nodes.rs"]
mod nodes;
#[path = "gltf/source.rs"]
mod source;
#[cfg(test)]
#[path = "gltf/tests.rs"]
mod tests;
#[path = "gltf/uri.rs"]
mod uri;

use std::path::Path;

use super::{Camera, Scene, SceneError, SceneWarning};

/// Extensions the loader understands.
pub const SUPPORTED_EXTENSIONS: &[&str] = &["KHR_lights_punctual", "KHR_materials_emissive_strength"];

/// How a file may be loaded.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LoadOptions {
    /// Let buffer and image URIs name files outside the scene's folder
    /// (absolute paths, `..` above it, symlinks out of it); refused by
    /// default (see `gltf/uri.rs`).
    pub allow_outside_uris: bool,
}

/// Load a `.gltf` or `.glb` file into a [`Scene`], URIs confined to its folder.
pub fn load(path: &Path) -> Result<Scene, SceneError> {
    load_with(path, LoadOptions::default())
}

/// [`load`] with options.
pub fn load_with(path: &Path, options: LoadOptions) -> Result<Scene, SceneError> {
    let file = path.display().to_string();
    let mut warnings = Vec::new();
    let mut src = source::Source::open(path, &file, options.allow_outside_uris, &mut warnings)?;
    check_asset(&src)?;
    check_extensions(&src, &mut warnings)?;
    source::validate(&src.root, &file)?;

    let mut mats = material::Materials::default();
    let anims = animation::read(&mut src, &mut warnings)?;
    let walk = nodes::walk(&mut src, &mut mats, &anims, &mut warnings)?;
    let mut scene = Scene {
        source: file,
        meshes: walk.meshes,
        materials: mats.materials,
        images: mats.images,
        textures: mats.textures,
        instances: walk.instances,
        lights: walk.lights,
        camera: Camera::framing(super::Aabb::EMPTY, 16.0 / 9.0),
        probes: walk.probes,
        warnings,
        clock: super::Clock::default(),
        anchor: walk.anchor,
    };
    // Without a camera, frame the scene (the renderer recomputes the aspect).
    scene.camera = match walk.camera {
        Some(c) => c,
        None => Camera::framing(framable(scene.bounds()), 16.0 / 9.0),
    };
    if !scene.camera.view.is_finite() {
        // Unreachable with the bounds checked and padded; kept so that a
        // NaN camera can never reach the GPU.
        return Err(SceneError::invalid(scene.source, "/", "the scene cannot be framed: the camera's view is not finite"));
    }
    Ok(scene)
}

/// `bounds` widened, if need be, to at least 1e-5 of their distance from
/// the origin: a small object far away (a 1 cm box at 1e9 m) would otherwise
/// put the framing camera's eye within an f32 ulp of its target, and the
/// look-at matrix would be NaN. (Bounds are already within
/// ±`validate::MAX_COORDINATE`, so this cannot overflow.)
fn framable(bounds: super::Aabb) -> super::Aabb {
    if bounds.is_empty() {
        return bounds;
    }
    let min_half = bounds.center().abs().max_element() * 1e-5;
    let pad = (glam::Vec3::splat(min_half) - bounds.extent() * 0.5).max(glam::Vec3::ZERO);
    super::Aabb { min: bounds.min - pad, max: bounds.max + pad }
}

/// Record a warning and log it.
fn warn(warnings: &mut Vec<SceneWarning>, file: &str, pointer: &str, message: impl Into<String>) {
    let message = message.into();
    log::warn!("{file}: {pointer}: {message}");
    warnings.push(SceneWarning { pointer: pointer.into(), message });
}

/// glTF §3.2: `asset.version` major must be 2; a `minVersion` above 2.0
/// means the file needs features this loader predates.
fn check_asset(src: &source::Source) -> Result<(), SceneError> {
    let parse = |v: &str| -> Option<(u32, u32)> {
        let (a, b) = v.split_once('.')?;
        Some((a.parse().ok()?, b.parse().ok()?))
    };
    let asset = &src.root.asset;
    match parse(&asset.version) {
        Some((2, _)) => {}
        _ => return Err(src.err("/asset/version", format!("glTF version {:?} is not supported (only 2.x)", asset.version))),
    }
    if let Some(min) = &asset.min_version {
        match parse(min) {
            Some((2, 0)) => {}
            _ => return Err(src.err("/asset/minVersion", format!("file requires glTF {min:?}; this loader reads 2.0"))),
        }
    }
    Ok(())
}

fn check_extensions(src: &source::Source, warnings: &mut Vec<SceneWarning>) -> Result<(), SceneError> {
    for (i, e) in src.root.extensions_required.iter().enumerate() {
        if !SUPPORTED_EXTENSIONS.contains(&e.as_str()) {
            return Err(src.err(format!("/extensionsRequired/{i}"), format!("unsupported required extension {e}")));
        }
    }
    for (i, e) in src.root.extensions_used.iter().enumerate() {
        if !SUPPORTED_EXTENSIONS.contains(&e.as_str()) {
            let msg = format!("extension {e} is not supported and is ignored (supported: {})", SUPPORTED_EXTENSIONS.join(", "));
            warn(warnings, &src.file, &format!("/extensionsUsed/{i}"), msg);
        }
    }
    Ok(())
}
