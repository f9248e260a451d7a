//! Passes as data: what each pass reads, writes, loads and stores, decided
//! before any Vulkan object exists (see `desc`).

pub mod bake;
pub mod desc;
pub mod draw_list;
pub mod dynamic;
pub mod forward;
pub mod graph;
pub mod keys;
pub mod mesh_key;
