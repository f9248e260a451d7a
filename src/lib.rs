//! refllab: a raw Vulkan renderer for tile-based (Mali-class) mobile GPUs,
//! built to make cheap, correct reflections from local cubemaps and to
//! measure what they cost.
//!
//! Data flows one way: scene file → [`scene`] (plain CPU data) → [`vk`] (GPU
//! resources, the only module that touches Vulkan) → render passes described
//! as data in [`passes`] → pixels and numbers ([`render`], [`output`]).

// The accuracy report needs FLIP (truth::metrics), which the no-NDK Android build lacks.
#[cfg(not(target_os = "android"))]
pub mod accuracy;
pub mod bench;
pub mod breakdown;
pub mod cubemap;
pub mod error;
pub mod hdr;
pub mod output;
pub mod passes;
pub mod platform;
pub mod profile;
pub mod reflect;
pub mod render;
pub mod scene;
pub mod shaders;
pub mod srgb;
pub mod truth;
pub mod vk;

pub use error::Error;

// The no-NDK APK build takes `_Unwind_*` from this crate (android/build-apk.sh).
#[cfg(all(target_os = "android", feature = "android-unwinding"))]
use unwinding as _;

use std::path::Path;

/// The built-in room, or the glTF file at `path`, ready to render (small
/// static pieces batched, see [`scene::batch`]).
pub fn load_scene(path: Option<&Path>) -> Result<scene::Scene, scene::SceneError> {
    load_scene_with(path, scene::gltf_load::LoadOptions::default())
}

/// [`load_scene`] with loader options (`--allow-outside-uris`).
pub fn load_scene_with(path: Option<&Path>, options: scene::gltf_load::LoadOptions) -> Result<scene::Scene, scene::SceneError> {
    let mut s = match path {
        None => scene::builtin::room(),
        Some(p) => scene::gltf_load::load_with(p, options)?,
    };
    scene::batch::batch_static(&mut s);
    Ok(s)
}
