//! Local-cubemap reflections, the CPU side: probes (declared in glTF node
//! extras or placed around the static geometry), their influence and
//! blending, the box projection that corrects a cubemap lookup for the
//! shading point, and the roughness → LOD mapping of the prefiltered chain.
//!
//! Plain CPU math with no Vulkan: [`box_projection`] is the twin of
//! `shaders/common/box_projection.wgsl` (same functions, same operations in
//! the same order), used by the tests and by any CPU reference. Its module
//! docs give the numerics (the division guard, the outside tolerance,
//! precision far from the origin); [`probe`]'s give the probe rules (extras
//! format, validation, the default probe, the blend distance).

pub mod box_projection;
pub mod lod_schedule;
pub mod planar;
pub mod planar_reach;
pub mod probe;
pub mod visibility;

#[cfg(test)]
mod box_projection_tests;
#[cfg(test)]
mod contained_tests;
#[cfg(test)]
mod lookup_tests;
#[cfg(test)]
mod probe_tests;
#[cfg(test)]
mod wgsl_tests;

pub use box_projection::{box_project, box_project_rel, lod_to_roughness, reflect, roughness_to_lod};
pub use probe::{Probe, ProbeWeights, probe_for_bounds, probe_from_extras, probe_weights, resolve_probes};
