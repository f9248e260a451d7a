//! The platform layer: each platform supplies a surface and input events,
//! turned into the renderer's own types; everything else (the frame loop
//! included) is the renderer's, shared with the headless path.
//!
//! - `input` and `controller`: keys, toggles, touch gestures and the camera,
//!   as plain CPU code (unit-tested without a GPU), the same on every platform.
//! - `ring`: the last 300 frames, which `P` summarises.
//! - `viewer`: the one winit application, used by the desktop window and by
//!   the Android activity alike (winit runs both event loops).
//! - `window`: `refllab window`, the desktop entry point.
//! - `android` (Android only): the NativeActivity entry point, logging,
//!   the scene from the APK's assets and the profile intent.
//! - `intent`: the command an Android intent carries, parsed without clap.
//!
//! Nothing under `vk/` or `scene/` knows which platform it runs on: the
//! swapchain takes raw-window-handle handles, whatever made them.

pub mod controller;
pub mod input;
pub mod intent;
pub mod ring;
pub mod viewer;
/// Also compiled for Android, where nothing calls it (the APK is the viewer).
pub mod window;

#[cfg(target_os = "android")]
pub mod android;

pub use viewer::{Viewer, ViewerOptions, ViewerReport};

/// The OS version where the driver's name does not say it (Android), for
/// the profile's metadata; None on the desktop.
pub fn os_version() -> Option<String> {
    #[cfg(target_os = "android")]
    return android::os_version();
    #[cfg(not(target_os = "android"))]
    None
}
