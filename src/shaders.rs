//! SPIR-V embedded at build time by `shaders/build.rs` (WGSL sources in
//! `shaders/`). Variants are separate modules named `<file>_<variant>`.

/// One compiled SPIR-V module.
#[derive(Clone, Copy, Debug)]
pub struct ShaderSpv {
    pub name: &'static str,
    /// Little-endian SPIR-V words as bytes (use `ash::util::read_spv`-style
    /// decoding; the slice is not guaranteed to be 4-byte aligned).
    pub spirv: &'static [u8],
    pub entry_points: &'static [&'static str],
}

include!(concat!(env!("OUT_DIR"), "/shaders.rs"));

/// The compiled mesh module for a feature key (`build.rs` builds every key
/// `passes::keys::all` yields, so None means a key outside the rules).
pub fn mesh_module(key: &crate::passes::keys::ShaderKey) -> Option<ShaderSpv> {
    let code = key.code();
    MESH_KEYS.binary_search_by_key(&code, |(c, _)| *c).ok().map(|i| MESH_KEYS[i].1)
}
