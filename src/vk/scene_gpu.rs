//! The scene on the GPU: one vertex and one index buffer for every mesh,
//! textures with mip chains, samplers, and one descriptor set per material.
//!
//! Why one buffer for all meshes: draws then differ only by offsets, so the
//! forward pass binds geometry once. Why every set has all five texture
//! slots, with 1×1 defaults (white, flat normal) where a material lacks a
//! map: one set layout serves every shader variant; a variant without a slot
//! (src/passes/keys.rs) declares no binding for it and never fetches the
//! default, so the default costs a descriptor, not a fetch.

use std::collections::HashMap;

use ash::vk;
use gpu_allocator::vulkan::Allocator;

use super::context::Context;
use super::conv;
use super::error::{Check, GpuError};
use super::pipeline::{binding, set_layout};
use super::resources::{self, Buffer, Image};
use super::upload::{TextureUpload, UploadBatch};
use crate::scene::{ColorSpace, SamplerDesc, Scene, Texture, TextureRef, Vertex};

/// Where one mesh lives in the shared buffers.
#[derive(Clone, Copy, Debug)]
pub struct MeshRange {
    pub first_index: u32,
    pub index_count: u32,
    pub vertex_offset: i32,
}

/// std140 layout of `Material` in mesh.wgsl.
#[repr(C)]
#[derive(Clone, Copy)]
struct MaterialUniform {
    base_color: [f32; 4],
    emissive: [f32; 4],
    params: [f32; 4],
    extra: [f32; 4],
}

pub struct GpuScene {
    pub vertices: Buffer,
    pub indices: Buffer,
    pub meshes: Vec<MeshRange>,
    images: Vec<Image>,
    samplers: Vec<vk::Sampler>,
    material_ubo: Buffer,
    pub material_layout: vk::DescriptorSetLayout,
    pool: vk::DescriptorPool,
    pub material_sets: Vec<vk::DescriptorSet>,
    /// Scene textures held as linear A2B10G10R10 (`crate::srgb`).
    pub linear10_textures: usize,
}

const WHITE: usize = 0;
const FLAT_NORMAL: usize = 1;

impl GpuScene {
    /// `srgb_in_shader`: hold sRGB textures whose alpha no shader reads as
    /// linear A2B10G10R10 (`crate::srgb`, `Context::srgb_formats_are_emulated`).
    pub fn upload(ctx: &Context, alloc: &mut Allocator, scene: &Scene, srgb_in_shader: bool) -> Result<GpuScene, GpuError> {
        let mut batch = UploadBatch::begin(ctx)?;
        let (vertices, indices, meshes) = upload_geometry(ctx, alloc, &mut batch, scene)?;
        let (images, linear10_textures) = upload_textures(ctx, alloc, &mut batch, scene, srgb_in_shader)?;
        let (ubo_bytes, stride) = material_uniforms(ctx, scene);
        let material_ubo = batch.buffer(ctx, alloc, "material uniforms", &ubo_bytes, vk::BufferUsageFlags::UNIFORM_BUFFER)?;
        batch.finish(ctx, alloc)?;

        let materials = if scene.materials.is_empty() { vec![crate::scene::Material::default()] } else { scene.materials.clone() };
        let (material_layout, pool, material_sets) = material_descriptors(ctx, materials.len())?;
        let mut samplers = SamplerCache::default();
        let default_sampler = samplers.get(ctx, SamplerDesc { mipmap: None, ..SamplerDesc::default() })?;
        for (i, m) in materials.iter().enumerate() {
            ctx.set_name(material_sets[i], &format!("material {i}: {}", m.name));
            let slot = |r: Option<TextureRef>, default: usize| -> (usize, Option<&Texture>) {
                match r.and_then(|r| scene.textures.get(r.texture).map(|t| (r.texture, t))) {
                    Some((ti, t)) => (2 + ti, Some(t)),
                    None => (default, None),
                }
            };
            let slots = [
                slot(m.base_color_texture, WHITE),
                slot(m.metallic_roughness_texture, WHITE),
                slot(m.normal_texture, FLAT_NORMAL),
                slot(m.occlusion_texture, WHITE),
                slot(m.emissive_texture, WHITE),
            ];
            let mut bound = [(vk::ImageView::null(), default_sampler); TEXTURE_SLOTS];
            for (b, (img, tex)) in bound.iter_mut().zip(slots) {
                let sampler = match tex {
                    Some(t) => samplers.get(ctx, t.sampler)?,
                    None => default_sampler,
                };
                *b = (images[img].view, sampler);
            }
            let ubo = vk::DescriptorBufferInfo {
                buffer: material_ubo.raw,
                offset: i as u64 * stride,
                range: std::mem::size_of::<MaterialUniform>() as u64,
            };
            write_material_set(ctx, material_sets[i], ubo, &bound);
        }
        let samplers = samplers.samplers;
        Ok(GpuScene { vertices, indices, meshes, images, samplers, material_ubo, material_layout, pool, material_sets, linear10_textures })
    }

    /// Free everything; the caller guarantees the GPU no longer uses it.
    pub fn destroy(self, ctx: &Context, alloc: &mut Allocator) {
        // SAFETY: teardown after the device finished all work using these.
        unsafe {
            ctx.device.destroy_descriptor_pool(self.pool, None);
            ctx.device.destroy_descriptor_set_layout(self.material_layout, None);
            for s in &self.samplers {
                ctx.device.destroy_sampler(*s, None);
            }
        }
        for i in self.images {
            resources::destroy_image(ctx, alloc, i);
        }
        resources::destroy_buffer(ctx, alloc, self.vertices);
        resources::destroy_buffer(ctx, alloc, self.indices);
        resources::destroy_buffer(ctx, alloc, self.material_ubo);
    }
}

fn one_texel<'a>(name: &'a str, rgba8: &'a [u8; 4]) -> TextureUpload<'a> {
    TextureUpload { name, format: vk::Format::R8G8B8A8_UNORM, width: 1, height: 1, rgba8, mipmapped: false }
}

/// Trilinear, repeating: what the benchmark floor samples with.
pub fn linear_repeat_sampler(ctx: &Context) -> Result<vk::Sampler, GpuError> {
    create_sampler(ctx, &SamplerDesc::default())
}

/// A sampler for `desc`. LOD is never clamped (minLod 0, maxLod unbounded):
/// textures sampled without mipmaps simply have one level, which is what
/// Arm's best practices ask for instead of LOD clamping. W wraps like U.
fn create_sampler(ctx: &Context, desc: &SamplerDesc) -> Result<vk::Sampler, GpuError> {
    let info = vk::SamplerCreateInfo::default()
        .mag_filter(conv::filter(desc.mag))
        .min_filter(conv::filter(desc.min))
        .mipmap_mode(conv::mipmap_mode(desc.mipmap.unwrap_or(crate::scene::Filter::Nearest)))
        .address_mode_u(conv::wrap(desc.wrap_u))
        .address_mode_v(conv::wrap(desc.wrap_v))
        .address_mode_w(conv::wrap(desc.wrap_u))
        .min_lod(0.0)
        .max_lod(vk::LOD_CLAMP_NONE);
    // SAFETY: valid device and create info.
    let s = unsafe { ctx.device.create_sampler(&info, None) }.check("vkCreateSampler", || format!("{desc:?}"))?;
    ctx.set_name(s, &format!("sampler {:?}/{:?} {:?}", desc.min, desc.mipmap, desc.wrap_u));
    Ok(s)
}

/// The texture slots of a material set: base colour, metallic-roughness,
/// normal, occlusion, emissive (bindings 1.. in pairs of image and sampler).
const TEXTURE_SLOTS: usize = 5;

/// Every mesh in one vertex and one index buffer, and where each one lies.
fn upload_geometry(
    ctx: &Context,
    alloc: &mut Allocator,
    batch: &mut UploadBatch,
    scene: &Scene,
) -> Result<(Buffer, Buffer, Vec<MeshRange>), GpuError> {
    let mut all_v: Vec<Vertex> = Vec::new();
    let mut all_i: Vec<u32> = Vec::new();
    let mut meshes = Vec::with_capacity(scene.meshes.len());
    for m in &scene.meshes {
        meshes.push(MeshRange { first_index: all_i.len() as u32, index_count: m.indices.len() as u32, vertex_offset: all_v.len() as i32 });
        all_v.extend_from_slice(&m.vertices);
        all_i.extend_from_slice(&m.indices);
    }
    if all_v.is_empty() {
        all_v.push(Vertex::default());
    }
    if all_i.is_empty() {
        all_i.push(0);
    }
    let index_bytes: Vec<u8> = all_i.iter().flat_map(|i| i.to_le_bytes()).collect();
    let vertices = batch.buffer(ctx, alloc, "scene vertices", Vertex::as_bytes(&all_v), vk::BufferUsageFlags::VERTEX_BUFFER)?;
    let indices = batch.buffer(ctx, alloc, "scene indices", &index_bytes, vk::BufferUsageFlags::INDEX_BUFFER)?;
    Ok((vertices, indices, meshes))
}

/// How a texture is held: sRGB colour in an sRGB format, or, where the
/// renderer does sRGB itself and no shader reads the alpha, decoded at load
/// into linear 10-bit channels (`crate::srgb`); linear data as it comes.
fn texture_format(color_space: ColorSpace, linear10: bool) -> vk::Format {
    match color_space {
        ColorSpace::Srgb if linear10 => vk::Format::A2B10G10R10_UNORM_PACK32,
        ColorSpace::Srgb => vk::Format::R8G8B8A8_SRGB,
        ColorSpace::Linear => vk::Format::R8G8B8A8_UNORM,
    }
}

/// The two defaults (WHITE, FLAT_NORMAL), then one image per scene texture;
/// and how many of those are linear A2B10G10R10.
fn upload_textures(
    ctx: &Context,
    alloc: &mut Allocator,
    batch: &mut UploadBatch,
    scene: &Scene,
    srgb_in_shader: bool,
) -> Result<(Vec<Image>, usize), GpuError> {
    let alpha_read = scene.texture_alpha_read();
    let mut linear10_count = 0;
    let mut images = vec![
        batch.texture(ctx, alloc, &one_texel("default white", &[255; 4]))?,
        batch.texture(ctx, alloc, &one_texel("default flat normal", &[128, 128, 255, 255]))?,
    ];
    for (i, t) in scene.textures.iter().enumerate() {
        let img = scene.images.get(t.image).ok_or_else(|| GpuError::Unsupported(format!("texture {i} names a missing image")))?;
        let format = texture_format(t.color_space, srgb_in_shader && !alpha_read.get(i).copied().unwrap_or(true));
        let linear10;
        let texels = if format == vk::Format::A2B10G10R10_UNORM_PACK32 {
            linear10_count += 1;
            linear10 = crate::srgb::linear10_texels(&img.rgba8);
            &linear10
        } else {
            &img.rgba8
        };
        let name = format!("texture {i}: {} ({:?}, {format:?})", img.name, t.color_space);
        images.push(batch.texture(
            ctx,
            alloc,
            &TextureUpload {
                name: &name,
                format,
                width: img.width,
                height: img.height,
                rgba8: texels,
                mipmapped: t.sampler.mipmap.is_some(),
            },
        )?);
    }
    Ok((images, linear10_count))
}

/// Every material's uniform, each at a multiple of the device's uniform
/// offset alignment (the stride, returned with the bytes); one default
/// material when the scene has none.
fn material_uniforms(ctx: &Context, scene: &Scene) -> (Vec<u8>, u64) {
    let align = ctx.limits().min_uniform_buffer_offset_alignment.max(16);
    let stride = (std::mem::size_of::<MaterialUniform>() as u64).div_ceil(align) * align;
    let count = scene.materials.len().max(1);
    let mut ubo_bytes = vec![0u8; stride as usize * count];
    for (i, m) in scene.materials.iter().enumerate() {
        let u = MaterialUniform {
            base_color: m.base_color_factor,
            // Without a normal map the normal scale is 0, so the flat default texel (128/255 is not exactly 0.5) cannot tilt the normal.
            emissive: [
                m.emissive_factor[0],
                m.emissive_factor[1],
                m.emissive_factor[2],
                if m.normal_texture.is_some() { m.normal_scale } else { 0.0 },
            ],
            params: [m.metallic_factor, m.roughness_factor, m.alpha_cutoff, m.occlusion_strength],
            extra: [m.reflection.unwrap_or(1.0), 0.0, 0.0, 0.0],
        };
        let fields: Vec<f32> = u.base_color.iter().chain(&u.emissive).chain(&u.params).chain(&u.extra).copied().collect();
        for (j, f) in fields.iter().enumerate() {
            let at = i * stride as usize + j * 4;
            ubo_bytes[at..at + 4].copy_from_slice(&f.to_le_bytes());
        }
    }
    (ubo_bytes, stride)
}

/// The material set layout (the uniform, then an image and a sampler per
/// texture slot), a pool sized for `count` sets, and the sets.
fn material_descriptors(
    ctx: &Context,
    count: usize,
) -> Result<(vk::DescriptorSetLayout, vk::DescriptorPool, Vec<vk::DescriptorSet>), GpuError> {
    let frag = vk::ShaderStageFlags::FRAGMENT;
    // The vertex stage reads the uniform too where it copies it into flat
    // varyings (passes::keys::ShaderKey::flat_constants).
    let mut bindings = vec![binding(0, vk::DescriptorType::UNIFORM_BUFFER, vk::ShaderStageFlags::VERTEX | frag)];
    for slot in 0..TEXTURE_SLOTS as u32 {
        bindings.push(binding(1 + slot * 2, vk::DescriptorType::SAMPLED_IMAGE, frag));
        bindings.push(binding(2 + slot * 2, vk::DescriptorType::SAMPLER, frag));
    }
    let material_layout = set_layout(ctx, "material set layout", &bindings)?;
    let n = count as u32;
    let sizes = [
        vk::DescriptorPoolSize { ty: vk::DescriptorType::UNIFORM_BUFFER, descriptor_count: n },
        vk::DescriptorPoolSize { ty: vk::DescriptorType::SAMPLED_IMAGE, descriptor_count: TEXTURE_SLOTS as u32 * n },
        vk::DescriptorPoolSize { ty: vk::DescriptorType::SAMPLER, descriptor_count: TEXTURE_SLOTS as u32 * n },
    ];
    let pi = vk::DescriptorPoolCreateInfo::default().max_sets(n).pool_sizes(&sizes);
    // SAFETY: valid device; arrays outlive the call.
    let pool = match unsafe { ctx.device.create_descriptor_pool(&pi, None) }.check("vkCreateDescriptorPool", || "materials".into()) {
        Ok(p) => p,
        Err(e) => {
            // SAFETY: the layout was just made and nothing uses it.
            unsafe { ctx.device.destroy_descriptor_set_layout(material_layout, None) };
            return Err(e);
        }
    };
    ctx.set_name(pool, "material descriptor pool");
    let layouts = vec![material_layout; count];
    let ai = vk::DescriptorSetAllocateInfo::default().descriptor_pool(pool).set_layouts(&layouts);
    // SAFETY: the pool was sized for exactly these sets.
    match unsafe { ctx.device.allocate_descriptor_sets(&ai) }.check("vkAllocateDescriptorSets", || "materials".into()) {
        Ok(sets) => Ok((material_layout, pool, sets)),
        Err(e) => {
            // SAFETY: both were just made and nothing uses them.
            unsafe {
                ctx.device.destroy_descriptor_pool(pool, None);
                ctx.device.destroy_descriptor_set_layout(material_layout, None);
            }
            Err(e)
        }
    }
}

/// Point one material set at its uniform range and its slots' views and samplers.
fn write_material_set(
    ctx: &Context,
    set: vk::DescriptorSet,
    ubo: vk::DescriptorBufferInfo,
    slots: &[(vk::ImageView, vk::Sampler); TEXTURE_SLOTS],
) {
    let buf = [ubo];
    let image_infos = slots.map(|(view, _)| {
        [vk::DescriptorImageInfo {
            sampler: vk::Sampler::null(),
            image_view: view,
            image_layout: vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
        }]
    });
    let sampler_infos = slots.map(|(_, sampler)| {
        [vk::DescriptorImageInfo { sampler, image_view: vk::ImageView::null(), image_layout: vk::ImageLayout::UNDEFINED }]
    });
    let mut writes = vec![
        vk::WriteDescriptorSet::default().dst_set(set).dst_binding(0).descriptor_type(vk::DescriptorType::UNIFORM_BUFFER).buffer_info(&buf),
    ];
    for s in 0..TEXTURE_SLOTS {
        let at = 1 + 2 * s as u32;
        writes.push(
            vk::WriteDescriptorSet::default()
                .dst_set(set)
                .dst_binding(at)
                .descriptor_type(vk::DescriptorType::SAMPLED_IMAGE)
                .image_info(&image_infos[s]),
        );
        writes.push(
            vk::WriteDescriptorSet::default()
                .dst_set(set)
                .dst_binding(at + 1)
                .descriptor_type(vk::DescriptorType::SAMPLER)
                .image_info(&sampler_infos[s]),
        );
    }
    // SAFETY: the set is not in use by any command buffer yet; the infos outlive the call.
    unsafe { ctx.device.update_descriptor_sets(&writes, &[]) };
}

/// Samplers deduplicated by state: a scene's textures share a handful.
#[derive(Default)]
struct SamplerCache {
    index: HashMap<SamplerDesc, usize>,
    samplers: Vec<vk::Sampler>,
}

impl SamplerCache {
    fn get(&mut self, ctx: &Context, desc: SamplerDesc) -> Result<vk::Sampler, GpuError> {
        if let Some(&i) = self.index.get(&desc) {
            return Ok(self.samplers[i]);
        }
        let s = create_sampler(ctx, &desc)?;
        self.index.insert(desc, self.samplers.len());
        self.samplers.push(s);
        Ok(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn srgb_colour_is_held_linear_in_ten_bits_only_where_asked_and_linear_data_never() {
        assert_eq!(texture_format(ColorSpace::Srgb, false), vk::Format::R8G8B8A8_SRGB);
        assert_eq!(texture_format(ColorSpace::Srgb, true), vk::Format::A2B10G10R10_UNORM_PACK32);
        for linear10 in [false, true] {
            assert_eq!(texture_format(ColorSpace::Linear, linear10), vk::Format::R8G8B8A8_UNORM);
        }
    }
}
