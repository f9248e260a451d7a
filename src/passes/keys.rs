//! The mesh shader's feature key: which code a draw's module contains.
//!
//! Why one file for both sides: `shaders/build.rs` includes this file with
//! `#[path]` and compiles one module per key that [`all`] yields, and the
//! renderer picks a draw's key with the same [`ShaderKey::canonical`]. The
//! rules are written once, so the build can never miss a key the loader asks
//! for, and a module never carries code for a feature its draw lacks: no
//! texture fetch for a texture the material does not have, no tangent frame
//! without a normal map, no vertex-colour multiply on all-white colours.
//!
//! The file uses std alone (the build script cannot see the crate), and the
//! key is a plain bit-packed number so generated code can list modules in a
//! sorted table and the loader finds one with a binary search.

/// A texture slot of the glTF metallic-roughness material.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Slot {
    BaseColor = 0,
    MetalRough = 1,
    Normal = 2,
    Occlusion = 3,
    Emissive = 4,
}

impl Slot {
    pub const ALL: [Slot; 5] = [Slot::BaseColor, Slot::MetalRough, Slot::Normal, Slot::Occlusion, Slot::Emissive];

    /// The `#if` constant that puts the slot's binding and fetch in the module.
    pub fn constant(self) -> &'static str {
        ["BASE_COLOR_TEX", "METAL_ROUGH_TEX", "NORMAL_TEX", "OCCLUSION_TEX", "EMISSIVE_TEX"][self as usize]
    }

    /// The slot's texture binding in the material set (mesh.wgsl, group 1).
    pub fn binding(self) -> u32 {
        1 + 2 * self as u32
    }
}

/// How a draw's module reflects (pass setup plus the draw's containment).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Reflect {
    Off = 0,
    /// The unprojected lookup.
    Infinite = 1,
    /// Box-projected, one probe with its influence fade.
    Local = 2,
    /// Box-projected, two probes blended by influence.
    Local2 = 3,
    /// Box-projected inside the probe's box: no fallbacks, no fade.
    Contained = 4,
}

impl Reflect {
    const ALL: [Reflect; 5] = [Reflect::Off, Reflect::Infinite, Reflect::Local, Reflect::Local2, Reflect::Contained];
}

/// Everything that selects a mesh module.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct ShaderKey {
    /// Bit `Slot as u8` set: the material has that texture.
    pub textures: u8,
    /// The mesh has COLOR_0 that is not all white.
    pub vertex_colors: bool,
    /// 0 opaque, 1 mask, 2 blend.
    pub alpha: u8,
    pub reflect: Reflect,
    /// The probe bake's six-view pass.
    pub multiview: bool,
    /// Write the reflection lookup direction instead of a colour.
    pub debug_direction: bool,
    /// With `debug_direction` and two probes: the second probe's direction
    /// and weight instead of the first's (DEBUG_DIRECTION = 2).
    pub debug_second: bool,
    /// Exposure and tone map folded into the output: the one-subpass frame.
    pub tonemapped: bool,
    /// A planar reflector's draw while its dynamic-object pass ran: the
    /// reflection pass's image (set 3) is sampled in screen space and lerped
    /// over the probe's reflection by its coverage alpha.
    pub planar: bool,
    /// A non-planar reflector's draw while the dynamic cube pass ran: the
    /// runtime cube of dynamic objects (set 3, bindings 2 and 3) is sampled
    /// along the box-projected direction and lerped over the probe's
    /// reflection by its coverage alpha.
    pub dyn_cube: bool,
    /// Every uniform the fragment stage reads arrives as a flat varying the
    /// vertex stage copied it into (`Consts`, shaders/common/mesh_varyings.wgsl):
    /// for drivers whose fragment-stage uniform loads are per-lane gathers
    /// (llvmpipe), never for a tiler, where it would move constants from
    /// registers to memory.
    pub flat_constants: bool,
}

impl ShaderKey {
    pub fn has(&self, s: Slot) -> bool {
        self.textures & (1 << s as u8) != 0
    }

    /// The key whose module this draw uses: features that cannot change the
    /// output are dropped. A direction debug module shades nothing but the
    /// normal, so only the normal map (and no alpha test) stays; multiview
    /// bakes and blending write HDR for a later pass, never tone-mapped.
    pub fn canonical(self) -> ShaderKey {
        let mut k = self;
        if !k.debug_direction || k.reflect != Reflect::Local2 {
            k.debug_second = false;
        }
        if k.debug_direction {
            k.textures &= 1 << Slot::Normal as u8;
            k.vertex_colors = false;
            k.alpha = 0;
            k.tonemapped = false;
            k.flat_constants = false;
        }
        if k.multiview {
            k.tonemapped = false;
            k.flat_constants = false;
            k.debug_direction = false;
            if k.reflect == Reflect::Contained {
                k.reflect = Reflect::Local;
            }
        }
        if k.alpha == 2 {
            k.tonemapped = false;
        }
        // Only a local reflection (one probe) of an opaque or masked main-pass
        // draw combines a planar image: elsewhere it would not change the output.
        if !matches!(k.reflect, Reflect::Local | Reflect::Contained) || k.multiview || k.debug_direction || k.alpha == 2 {
            k.planar = false;
        }
        // The same for the dynamic cube; a planar reflector takes the planar image instead.
        if !matches!(k.reflect, Reflect::Local | Reflect::Contained) || k.multiview || k.debug_direction || k.alpha == 2 || k.planar {
            k.dyn_cube = false;
        }
        k
    }

    /// The rules a key must meet to be compiled at all.
    pub fn allowed(&self) -> bool {
        let reflects_locally = matches!(self.reflect, Reflect::Local | Reflect::Local2 | Reflect::Contained);
        self.alpha <= 2 && self.textures < 32 && (!self.debug_direction || reflects_locally)
            // The bake reflects only what it needs for bounces: local lookups.
            && (!self.multiview || self.reflect != Reflect::Infinite)
    }

    /// Bit-packed, for the generated table (sorted by this number).
    pub fn code(&self) -> u32 {
        self.textures as u32
            | (self.vertex_colors as u32) << 5
            | (self.alpha as u32) << 6
            | (self.reflect as u32) << 8
            | (self.multiview as u32) << 11
            | (self.debug_direction as u32) << 12
            | (self.tonemapped as u32) << 13
            | (self.debug_second as u32) << 14
            | (self.planar as u32) << 15
            | (self.dyn_cube as u32) << 16
            | (self.flat_constants as u32) << 17
    }

    /// The preprocessor constants mesh.wgsl is compiled with.
    pub fn constants(&self) -> Vec<(&'static str, f64)> {
        let mut c = vec![
            ("ALPHA_MODE", self.alpha as f64),
            ("REFLECTIONS", [0.0, 1.0, 2.0, 2.0, 2.0][self.reflect as usize]),
            ("PROBES", if self.reflect == Reflect::Local2 { 2.0 } else { 1.0 }),
            ("CONTAINED", (self.reflect == Reflect::Contained) as u8 as f64),
            ("MULTIVIEW", self.multiview as u8 as f64),
            ("DEBUG_DIRECTION", if self.debug_second { 2.0 } else { self.debug_direction as u8 as f64 }),
            ("VERTEX_COLORS", self.vertex_colors as u8 as f64),
            ("TONEMAP", self.tonemapped as u8 as f64),
            ("PLANAR", self.planar as u8 as f64),
            ("DYN_CUBE", self.dyn_cube as u8 as f64),
            ("UVS", (self.textures != 0) as u8 as f64),
            ("FLAT_CONSTANTS", self.flat_constants as u8 as f64),
        ];
        c.extend(Slot::ALL.iter().map(|&s| (s.constant(), self.has(s) as u8 as f64)));
        c
    }

    /// A readable module name, e.g. `mesh_opaque_contained_tm_bc_n`.
    pub fn name(&self) -> String {
        let mut n = format!(
            "mesh_{}_{}",
            ["opaque", "mask", "blend"][self.alpha.min(2) as usize],
            ["off", "infinite", "local", "local2", "contained"][self.reflect as usize]
        );
        for (on, tag) in [
            (self.multiview, "mv"),
            (self.debug_direction, "dir"),
            (self.debug_second, "b"),
            (self.tonemapped, "tm"),
            (self.planar, "pl"),
            (self.dyn_cube, "dc"),
            (self.vertex_colors, "vc"),
            (self.flat_constants, "fc"),
        ] {
            if on {
                n.push('_');
                n.push_str(tag);
            }
        }
        for (s, tag) in Slot::ALL.iter().zip(["bc", "mr", "n", "o", "e"]) {
            if self.has(*s) {
                n.push('_');
                n.push_str(tag);
            }
        }
        n
    }
}

/// Every key the build compiles: the product of the features, filtered by
/// [`ShaderKey::allowed`] and kept only in canonical form. Sorted by code.
pub fn all() -> Vec<ShaderKey> {
    let mut keys = Vec::new();
    for textures in 0..32u8 {
        for vertex_colors in [false, true] {
            for alpha in 0..3u8 {
                for reflect in Reflect::ALL {
                    for multiview in [false, true] {
                        for (debug_direction, debug_second) in [(false, false), (true, false), (true, true)] {
                            for tonemapped in [false, true] {
                                for (planar, dyn_cube) in [(false, false), (true, false), (false, true)] {
                                    for flat_constants in [false, true] {
                                        let k = ShaderKey {
                                            textures,
                                            vertex_colors,
                                            alpha,
                                            reflect,
                                            multiview,
                                            debug_direction,
                                            debug_second,
                                            tonemapped,
                                            planar,
                                            dyn_cube,
                                            flat_constants,
                                        };
                                        if k.allowed() && k.canonical() == k {
                                            keys.push(k);
                                        }
                                    }
                                }
                            }
                        }
                    }
                }
            }
        }
    }
    keys.sort_by_key(ShaderKey::code);
    keys
}
