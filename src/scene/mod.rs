//! Plain CPU scene data: what the renderer draws, with no Vulkan in sight.
//!
//! Why this seam exists: loading, validation, transform flattening, camera
//! framing and animation sampling are all testable without a device, and the
//! GPU side (`crate::gpu`, `crate::passes`) consumes only these types. This
//! module must never import `ash`.
//!
//! Conventions (shared with the shaders):
//! - World space is glTF's: right-handed, +Y up, metres.
//! - Every mesh is triangle-list with `u32` indices after loading; the loader
//!   widens u8/u16 and synthesises indices for non-indexed primitives.
//! - Transforms are flattened to world matrices at load. A negative
//!   determinant is recorded in [`Instance::mirrored`] so the pipeline can flip
//!   its front face instead of rewriting shared index buffers. An animated
//!   instance also keeps its chain of node tracks ([`Motion::Animated`]), so
//!   [`Instance::world_at`] is the only per-frame transform the GPU side asks for.

mod aabb;
pub mod animation;
pub mod batch;
pub mod builtin;
pub mod camera;
pub mod clock;
pub mod error;
pub mod gltf_load;
pub mod shapes;
pub mod textures;
pub mod validate;

pub use aabb::Aabb;
pub use camera::{Camera, Projection};
pub use clock::Clock;
pub use error::{SceneError, SceneWarning};

use glam::{Mat4, Vec3};

/// One interleaved vertex, exactly as uploaded (64 bytes, std430-compatible).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Vertex {
    pub position: [f32; 3],
    pub normal: [f32; 3],
    pub uv: [f32; 2],
    /// xyz tangent, w = bitangent sign (glTF convention). Zero when the mesh
    /// has no tangents and no normal map needs them.
    pub tangent: [f32; 4],
    /// Linear vertex colour (COLOR_0), white when absent.
    pub color: [f32; 4],
}

impl Vertex {
    pub const SIZE: usize = std::mem::size_of::<Vertex>();

    /// The raw bytes of a vertex slice, for upload.
    pub fn as_bytes(vertices: &[Vertex]) -> &[u8] {
        // SAFETY: Vertex is repr(C), made only of f32 fields with no padding
        // (16 × 4 bytes), so every byte is initialised and any alignment of u8
        // is satisfied; the length is exactly the slice's size in bytes.
        unsafe { std::slice::from_raw_parts(vertices.as_ptr().cast::<u8>(), std::mem::size_of_val(vertices)) }
    }
}

/// A triangle list with one material: a glTF primitive.
#[derive(Clone, Debug, Default)]
pub struct Mesh {
    pub name: String,
    pub vertices: Vec<Vertex>,
    /// Triangle list, always u32, every index < vertices.len() (checked at load).
    pub indices: Vec<u32>,
    /// Index into [`Scene::materials`].
    pub material: usize,
    /// Object-space bounds of the vertices.
    pub bounds: Aabb,
    /// Declared a planar reflector (`extras.refllab.planar: true` on its glTF
    /// primitive): a mirror whose vertices stray from one plane, such as a
    /// rippled water surface, still gets the planar pass
    /// (`reflect::planar::find_reflectors`).
    pub planar: bool,
}

impl Mesh {
    /// The area-weighted geometric normal of the triangles after `world`, on
    /// the side glTF's counter-clockwise winding calls front (a mirroring
    /// `world` flips the winding, so the sum is negated back). Its length
    /// is twice the area; zero for a closed or degenerate mesh. Used to tell
    /// which of two equal probe boxes a surface faces.
    pub fn facing(&self, world: Mat4) -> Vec3 {
        let p = |i: u32| world.transform_point3(Vec3::from(self.vertices[i as usize].position));
        let sum: Vec3 = self.indices.chunks_exact(3).map(|t| (p(t[1]) - p(t[0])).cross(p(t[2]) - p(t[0]))).sum();
        if world.determinant() < 0.0 { -sum } else { sum }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum AlphaMode {
    #[default]
    Opaque,
    Mask,
    Blend,
}

/// A reference from a material slot to a texture, with the UV set it reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TextureRef {
    /// Index into [`Scene::textures`].
    pub texture: usize,
    /// TEXCOORD_n; only 0 is rendered, others are reported as a warning.
    pub tex_coord: u32,
}

/// glTF metallic-roughness material, factors in linear space.
#[derive(Clone, Debug, PartialEq)]
pub struct Material {
    pub name: String,
    pub base_color_factor: [f32; 4],
    pub base_color_texture: Option<TextureRef>,
    pub metallic_factor: f32,
    pub roughness_factor: f32,
    /// B = metallic, G = roughness (glTF).
    pub metallic_roughness_texture: Option<TextureRef>,
    pub normal_texture: Option<TextureRef>,
    pub normal_scale: f32,
    pub occlusion_texture: Option<TextureRef>,
    pub occlusion_strength: f32,
    pub emissive_factor: [f32; 3],
    pub emissive_texture: Option<TextureRef>,
    pub alpha_mode: AlphaMode,
    pub alpha_cutoff: f32,
    pub double_sided: bool,
    /// `extras.refllab.reflection` (0..1): scales reflectivity, like ReflLab's
    /// `_ReflAmount`. `None` when absent.
    pub reflection: Option<f32>,
}

impl Default for Material {
    /// The glTF default material (spec §3.9.6).
    fn default() -> Self {
        Self {
            name: "default".into(),
            base_color_factor: [1.0; 4],
            base_color_texture: None,
            metallic_factor: 1.0,
            roughness_factor: 1.0,
            metallic_roughness_texture: None,
            normal_texture: None,
            normal_scale: 1.0,
            occlusion_texture: None,
            occlusion_strength: 1.0,
            emissive_factor: [0.0; 3],
            emissive_texture: None,
            alpha_mode: AlphaMode::Opaque,
            alpha_cutoff: 0.5,
            double_sided: false,
            reflection: None,
        }
    }
}

/// How texels are interpreted: base colour and emissive are sRGB-encoded,
/// everything else (normals, metallic-roughness, occlusion) is linear data.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ColorSpace {
    Srgb,
    Linear,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub enum Filter {
    Nearest,
    #[default]
    Linear,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub enum Wrap {
    #[default]
    Repeat,
    MirroredRepeat,
    ClampToEdge,
}

/// Sampler state in renderer terms (glTF sampler, defaults filled in).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct SamplerDesc {
    pub mag: Filter,
    pub min: Filter,
    /// Filter between mips; `None` means no mipmapping (glTF NEAREST/LINEAR min filter).
    pub mipmap: Option<Filter>,
    pub wrap_u: Wrap,
    pub wrap_v: Wrap,
}

impl Default for SamplerDesc {
    fn default() -> Self {
        Self { mag: Filter::Linear, min: Filter::Linear, mipmap: Some(Filter::Linear), wrap_u: Wrap::Repeat, wrap_v: Wrap::Repeat }
    }
}

/// A decoded image, always RGBA8 after loading.
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    pub name: String,
    pub width: u32,
    pub height: u32,
    /// width × height × 4 bytes, rows top to bottom.
    pub rgba8: Vec<u8>,
}

/// An image as one material slot uses it: colour space and sampler fixed.
/// One glTF image used as both sRGB and linear data becomes two textures
/// sharing [`Texture::image`].
#[derive(Clone, Debug, PartialEq)]
pub struct Texture {
    /// Index into [`Scene::images`].
    pub image: usize,
    pub color_space: ColorSpace,
    pub sampler: SamplerDesc,
}

/// How a dynamic object moves, evaluated at a time in seconds.
/// Deterministic, so golden images of frame N are reproducible.
#[derive(Clone, Debug, PartialEq)]
pub enum Motion {
    /// Spin about +Y at `speed` rad/s while bobbing `amplitude` metres at `bob_hz`,
    /// applied before the instance's rest transform.
    SpinBob { speed: f32, amplitude: f32, bob_hz: f32 },
    /// glTF animation of the node or its ancestors: the chain replaces the
    /// rest transform (see [`animation`]).
    Animated(std::sync::Arc<animation::Chain>),
    /// Marked dynamic by `extras.refllab.dynamic` (or under such a node)
    /// without animation: drawn at rest, but left out of the bake because
    /// it is declared to move.
    Declared,
}

impl Motion {
    /// Object-to-world at time `t` seconds for an instance at rest at `rest`.
    pub fn world_at(&self, rest: Mat4, t: f32) -> Mat4 {
        match self {
            Motion::SpinBob { speed, amplitude, bob_hz } => {
                let y = amplitude * (t * bob_hz * std::f32::consts::TAU).sin();
                rest * Mat4::from_translation(Vec3::new(0.0, y, 0.0)) * Mat4::from_rotation_y(speed * t)
            }
            Motion::Animated(chain) => chain.world_at(t),
            Motion::Declared => rest,
        }
    }
}

/// One drawn mesh: a glTF node × primitive, transform flattened.
#[derive(Clone, Debug, PartialEq)]
pub struct Instance {
    /// Index into [`Scene::meshes`].
    pub mesh: usize,
    /// Object-to-world at rest.
    pub world: Mat4,
    /// det(world) < 0: the winding is flipped, so the pipeline's front face is too.
    pub mirrored: bool,
    /// Dynamic objects move at run time and are left out of any static bake.
    pub motion: Option<Motion>,
    /// The glTF node it came from (for messages), e.g. `/nodes/3`.
    pub node: String,
}

impl Instance {
    /// Object-to-world at time `t`.
    pub fn world_at(&self, t: f32) -> Mat4 {
        match &self.motion {
            Some(m) => m.world_at(self.world, t),
            None => self.world,
        }
    }

    pub fn is_dynamic(&self) -> bool {
        self.motion.is_some()
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LightKind {
    /// Light travels along `direction`.
    Directional {
        direction: Vec3,
    },
    Point {
        position: Vec3,
        range: Option<f32>,
    },
}

/// A punctual light (KHR_lights_punctual semantics: intensity in lux for
/// directional, candela for point).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Light {
    pub kind: LightKind,
    pub color: Vec3,
    pub intensity: f32,
}

/// What [`Scene::anchor_for`] rounds to, in scene units.
pub const ANCHOR_GRID: f64 = 64.0;

/// A whole scene, ready for upload.
#[derive(Clone, Debug)]
pub struct Scene {
    /// Where it came from: a path, or `builtin:room`.
    pub source: String,
    pub meshes: Vec<Mesh>,
    pub materials: Vec<Material>,
    pub images: Vec<Image>,
    pub textures: Vec<Texture>,
    pub instances: Vec<Instance>,
    pub lights: Vec<Light>,
    pub camera: Camera,
    /// Reflection probes declared in the file (node extras `refllab.probe`);
    /// empty means "use the default probe" (see `reflect::resolve_probes`).
    pub probes: Vec<crate::reflect::Probe>,
    /// Non-fatal problems found while loading (unknown extensions, unused objects...).
    pub warnings: Vec<SceneWarning>,
    /// Where the frame loop's animation time comes from (`--fps`).
    pub clock: Clock,
    /// Where this scene's own origin lies in the world, in f64: every
    /// position above (instances, lights, probes, the camera) is relative
    /// to it (see [`Scene::anchor_for`]).
    pub anchor: glam::DVec3,
}

impl Scene {
    /// World-space bounds of every instance at rest.
    pub fn bounds(&self) -> Aabb {
        self.bounds_where(|_| true)
    }

    /// World-space bounds of static (non-moving) instances: what a probe bake sees.
    pub fn static_bounds(&self) -> Aabb {
        self.bounds_where(|i| !i.is_dynamic())
    }

    /// The point every GPU position is relative to: the centre of the static
    /// geometry (else of everything, else the world origin).
    ///
    /// Why: f32 has 24 bits. A scene 1e5 units from the world origin keeps
    /// only about 8 mm of resolution in world-space positions, and the box
    /// projection subtracts such positions (P − C, Bmin − P), which cancels
    /// the leading bits and leaves the error: a 1.5° median error in the
    /// lookup direction, measured. Model, view, light and probe data are
    /// made relative to this origin on the CPU (in f64 where it matters), so
    /// the shaders only ever see scene-sized numbers.
    pub fn shading_origin(&self) -> glam::Vec3 {
        [self.static_bounds(), self.bounds()].into_iter().find(|b| !b.is_empty()).map(|b| b.center()).unwrap_or(glam::Vec3::ZERO)
    }

    fn bounds_where(&self, keep: impl Fn(&Instance) -> bool) -> Aabb {
        self.instances.iter().filter(|i| keep(i)).fold(Aabb::EMPTY, |b, i| b.union(self.meshes[i.mesh].bounds.transformed(i.world)))
    }

    /// The anchor for a scene whose positions (in f64 world space) are
    /// `points`: the centre of their bounds rounded to a multiple of
    /// [`ANCHOR_GRID`], else the world origin. Rounded, so that a scene
    /// near the origin keeps its world coordinates (anchor zero: logs,
    /// probe boxes and the window's camera read as authored), while f32
    /// relative to it keeps about 4 µm at the grid's half-width.
    ///
    /// Why an anchor (a floating origin): f32 has 24 bits, so a glTF file
    /// whose nodes lie 1e6 units out would keep its instances, lights,
    /// probe boxes and camera to 1/16 unit in world-space f32, and the GPU,
    /// the bake and the truth would all draw that snapped scene. The loader
    /// composes node transforms in f64 and stores them relative to this
    /// point, where f32 is exact to micrometres over a room; everything
    /// downstream works anchor-relative, and only the truth
    /// (`truth::geometry`) adds the anchor back, in f64.
    pub fn anchor_for(points: impl IntoIterator<Item = glam::DVec3>) -> glam::DVec3 {
        let (lo, hi) = points.into_iter().fold((glam::DVec3::INFINITY, glam::DVec3::NEG_INFINITY), |(lo, hi), p| (lo.min(p), hi.max(p)));
        if lo.cmple(hi).all() { ((lo + hi) * 0.5 / ANCHOR_GRID).round() * ANCHOR_GRID } else { glam::DVec3::ZERO }
    }

    pub fn has_dynamic(&self) -> bool {
        self.instances.iter().any(Instance::is_dynamic)
    }

    /// Per texture, whether some shader reads its alpha: the base colour of
    /// a MASK or BLEND material. No other slot reads alpha (emissive is RGB,
    /// and the linear slots read their own channels), so every other
    /// texture may be stored without one (`srgb::linear10_texels`).
    pub fn texture_alpha_read(&self) -> Vec<bool> {
        let mut read = vec![false; self.textures.len()];
        for m in self.materials.iter().filter(|m| m.alpha_mode != AlphaMode::Opaque) {
            if let Some(t) = m.base_color_texture.and_then(|r| read.get_mut(r.texture)) {
                *t = true;
            }
        }
        read
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_a_masked_or_blended_base_colour_reads_its_alpha() {
        let texture = Texture { image: 0, color_space: ColorSpace::Srgb, sampler: SamplerDesc::default() };
        let at = |texture| Some(TextureRef { texture, tex_coord: 0 });
        let mut s = builtin::room();
        s.textures = vec![texture; 4];
        s.materials = vec![
            // 0: opaque base colour; 1: masked; 2: blended; 3: emissive of a blended material.
            Material { base_color_texture: at(0), ..Material::default() },
            Material { base_color_texture: at(1), alpha_mode: AlphaMode::Mask, ..Material::default() },
            Material { base_color_texture: at(2), emissive_texture: at(3), alpha_mode: AlphaMode::Blend, ..Material::default() },
        ];
        assert_eq!(s.texture_alpha_read(), vec![false, true, true, false]);
        // A texture shared by an opaque and a masked material keeps its alpha.
        s.materials.push(Material { base_color_texture: at(0), alpha_mode: AlphaMode::Mask, ..Material::default() });
        assert_eq!(s.texture_alpha_read(), vec![true, true, true, false]);
    }
}
