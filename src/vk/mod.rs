//! The Vulkan backend: the only module that imports `ash`.
//!
//! Everything outside `vk/` speaks in the renderer's own types (scene data,
//! pass descriptions, settings); this module turns them into Vulkan objects
//! and command buffers. Design decisions are recorded in each file's docs:
//! - `context`: Vulkan 1.1 baseline, validation; `device_choice`: device ranking and `--device`.
//! - `renderpass`, `targets`: passes from data, derived layouts and
//!   dependencies, transient attachments; every pass is audited here.
//! - `graph`: the frame graph's derived barriers as commands.
//! - `resources`: lazily allocated memory and its fallback.
//! - `frame`: two frames in flight, fences only, the deletion queue.
//! - `forward`: the per-frame recording, timestamps at pass boundaries; its
//!   present path renders into swapchain images through the same loop.
//! - `swapchain`: surface and swapchain lifecycle, recreated through a
//!   deletion queue; it takes raw-window-handle handles and so never knows
//!   which platform made the window.
//! - `wireframe`: the probe-box debug overlay, which exists only while on.
//! - `conv`: conversions and nothing else.

mod bake;
mod bake_faces;
mod context;
mod conv;
mod cube_io;
mod debug;
mod device_choice;
mod draw;
mod error;
mod floor;
mod forward;
mod frame;
mod graph;
mod mesh_pipelines;
mod pass_util;
mod pipeline;
mod pipeline_cache;
mod prefilter;
mod prefilter_cube;
mod probe_sets;
mod probes;
mod renderpass;
mod resources;
mod scene_gpu;
mod scratch;
mod swapchain;
mod sync;
mod targets;
mod upload;
mod wireframe;

pub use bake::{BakeSettings, BakeTimings, BakedProbe};
pub use context::{Context, ContextOptions, FLAT_CONSTANT_LOCATIONS};
pub use debug::{ALLOWED_WARNINGS, DebugLog, DebugMessage, Severity, is_allowed};
pub use device_choice::DeviceInfo;
pub use error::GpuError;
pub use floor::{Floor, floor_pass, run_floor};
pub use forward::{ForwardRenderer, PresentedFrame, ResourceCounts};
pub use frame::{DeletionQueue, FRAMES_IN_FLIGHT};
#[cfg(debug_assertions)]
pub use graph::drop_handover_for_test;
pub use prefilter::gaussian_half_res;
pub use prefilter_cube::{PrefilterOptions, PrefilterTimings, prefilter_cube};
pub use swapchain::{PresentMode, PresentStatus, Swapchain};
