//! The integration tests, as one test binary. Each module was its own
//! `tests/*.rs` binary until 2026-12-25; the 16 that render each linked their
//! own copy of the crate and its 138 MB of SPIR-V, and with the CLI those
//! binaries filled CI's disk (13 GB of `target/`; see shaders/build.rs for
//! the copies within each), while linking them was a good part of CI's
//! compile. One binary links the crate once. Run one file's tests with a filter on its
//! module, `cargo test --test integration -- doorway::`.
//!
//! Left as binaries of their own: `validation_control` (it sets environment
//! variables, sound only with no other test thread), `fuzz_loader` (CI runs
//! it alone, for a set time) and `mutation` (it runs this binary on mutated
//! copies of the repository).

#[path = "../common/mod.rs"]
mod common;

mod accuracy;
mod animation;
mod cli;
mod corpus;
mod doorway;
mod dynamic;
mod far_origin;
mod frame_graph;
mod frame_paths;
mod golden;
mod gpu;
mod ibl_sampler;
mod pipeline_cache;
mod planar_reach;
mod probe;
mod probe_blend;
mod profile;
mod reflection_truth;
mod shader_keys;
mod soak;
mod spirv_val;
mod srgb_paths;
mod two_probes;
mod uris;
mod window;
