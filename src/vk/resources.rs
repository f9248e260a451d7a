//! Buffers and images, with memory from gpu-allocator, and the transient
//! attachment path.
//!
//! Why transient attachments bypass gpu-allocator: on a tiler, an attachment
//! that never leaves the render pass (HDR colour, depth, MSAA samples) should
//! have no backing store at all. Vulkan expresses that as
//! TRANSIENT_ATTACHMENT usage bound to LAZILY_ALLOCATED memory, which the
//! driver commits only if the tile has to spill. gpu-allocator has no notion
//! of lazy memory, so such images get a dedicated allocation from the lazy
//! type directly. Devices without that type (lavapipe, desktop GPUs) fall
//! back to ordinary device-local memory through the allocator, and the
//! fallback is logged once per image so a profile on such a device says so.

use ash::vk;
use gpu_allocator::MemoryLocation;
use gpu_allocator::vulkan::{Allocation, AllocationCreateDesc, AllocationScheme, Allocator};

use super::context::Context;
use super::error::{Check, GpuError};

pub struct Buffer {
    pub raw: vk::Buffer,
    pub(crate) allocation: Option<Allocation>,
}

impl Buffer {
    /// Host-visible bytes (None for device-only memory).
    pub fn mapped(&self) -> Option<&[u8]> {
        self.allocation.as_ref().and_then(|a| a.mapped_slice())
    }
    pub fn mapped_mut(&mut self) -> Option<&mut [u8]> {
        self.allocation.as_mut().and_then(|a| a.mapped_slice_mut())
    }
}

/// Where an image's memory came from.
pub enum ImageMemory {
    Allocator(Allocation),
    /// A dedicated LAZILY_ALLOCATED allocation.
    Lazy(vk::DeviceMemory),
}

pub struct Image {
    pub raw: vk::Image,
    pub view: vk::ImageView,
    pub(crate) memory: Option<ImageMemory>,
}

/// Plain description of an image to create.
#[derive(Clone, Debug)]
pub struct ImageDesc<'a> {
    pub name: &'a str,
    pub format: vk::Format,
    pub extent: vk::Extent2D,
    pub mip_levels: u32,
    pub samples: u32,
    pub usage: vk::ImageUsageFlags,
    pub aspect: vk::ImageAspectFlags,
    /// Prefer LAZILY_ALLOCATED memory (transient attachments only).
    pub lazy: bool,
    /// Array layers (> 1: the view is a 2D array, e.g. for multiview).
    pub layers: u32,
}

/// The memory type for a transient attachment: the lazy type if there is
/// one among `type_bits`, else `None` (the caller falls back and logs).
pub fn lazy_memory_type(props: &vk::PhysicalDeviceMemoryProperties, type_bits: u32) -> Option<u32> {
    (0..props.memory_type_count).find(|&i| {
        type_bits & (1 << i) != 0 && props.memory_types[i as usize].property_flags.contains(vk::MemoryPropertyFlags::LAZILY_ALLOCATED)
    })
}

pub fn create_buffer(
    ctx: &Context,
    alloc: &mut Allocator,
    name: &str,
    size: u64,
    usage: vk::BufferUsageFlags,
    location: MemoryLocation,
) -> Result<Buffer, GpuError> {
    let info = vk::BufferCreateInfo::default().size(size.max(4)).usage(usage).sharing_mode(vk::SharingMode::EXCLUSIVE);
    // SAFETY: valid device and create info.
    let raw = unsafe { ctx.device.create_buffer(&info, None) }.check("vkCreateBuffer", || name.into())?;
    // SAFETY: raw was just created on this device.
    let requirements = unsafe { ctx.device.get_buffer_memory_requirements(raw) };
    let allocation = allocate(
        ctx,
        alloc,
        &AllocationCreateDesc { name, requirements, location, linear: true, allocation_scheme: buffer_scheme(raw, usage) },
    )
    .map_err(|e| {
        // SAFETY: the buffer has no memory bound and is not in use.
        unsafe { ctx.device.destroy_buffer(raw, None) };
        alloc_error(e, name, size)
    })?;
    // SAFETY: the allocation satisfies the buffer's requirements and is unbound.
    unsafe { ctx.device.bind_buffer_memory(raw, allocation.memory(), allocation.offset()) }.check("vkBindBufferMemory", || name.into())?;
    ctx.set_name(raw, name);
    Ok(Buffer { raw, allocation: Some(allocation) })
}

/// Index buffers get memory of their own. The best-practices layer checks
/// index ranges by reading the buffer through its memory mapping and, in
/// layer 1.3.239, ignores the binding offset of a sub-allocated buffer, so a
/// shared block made it report garbage ranges. One dedicated allocation per
/// scene costs nothing measurable and keeps that Arm check meaningful.
fn buffer_scheme(raw: vk::Buffer, usage: vk::BufferUsageFlags) -> AllocationScheme {
    if usage.contains(vk::BufferUsageFlags::INDEX_BUFFER) {
        AllocationScheme::DedicatedBuffer(raw)
    } else {
        AllocationScheme::GpuAllocatorManaged
    }
}

/// Every allocation goes through here, so the optional memory limit (fault
/// injection) sees them all.
fn allocate(ctx: &Context, alloc: &mut Allocator, desc: &AllocationCreateDesc<'_>) -> Result<Allocation, gpu_allocator::AllocationError> {
    use std::sync::atomic::Ordering;
    if let Some(limit) = ctx.memory_limit {
        if ctx.allocated.load(Ordering::Relaxed) + desc.requirements.size > limit {
            return Err(gpu_allocator::AllocationError::OutOfMemory);
        }
    }
    let a = alloc.allocate(desc)?;
    ctx.allocated.fetch_add(a.size(), Ordering::Relaxed);
    Ok(a)
}

fn free(ctx: &Context, alloc: &mut Allocator, a: Allocation) {
    ctx.allocated.fetch_sub(a.size().min(ctx.allocated.load(std::sync::atomic::Ordering::Relaxed)), std::sync::atomic::Ordering::Relaxed);
    let _ = alloc.free(a);
}

fn alloc_error(e: gpu_allocator::AllocationError, name: &str, size: u64) -> GpuError {
    match e {
        gpu_allocator::AllocationError::OutOfMemory => {
            GpuError::OutOfMemory { which: "device", what: format!("{name} ({} KiB)", size.div_ceil(1024)) }
        }
        other => GpuError::Unsupported(format!("allocating {name}: {other}")),
    }
}

pub fn create_image(ctx: &Context, alloc: &mut Allocator, desc: &ImageDesc<'_>) -> Result<Image, GpuError> {
    let info = vk::ImageCreateInfo::default()
        .image_type(vk::ImageType::TYPE_2D)
        .format(desc.format)
        .extent(vk::Extent3D { width: desc.extent.width, height: desc.extent.height, depth: 1 })
        .mip_levels(desc.mip_levels)
        .array_layers(desc.layers.max(1))
        .samples(samples(desc.samples))
        .tiling(vk::ImageTiling::OPTIMAL)
        .usage(desc.usage)
        .sharing_mode(vk::SharingMode::EXCLUSIVE)
        .initial_layout(vk::ImageLayout::UNDEFINED);
    // SAFETY: valid device and create info.
    let raw = unsafe { ctx.device.create_image(&info, None) }.check("vkCreateImage", || desc.name.into())?;
    ctx.set_name(raw, desc.name);
    // SAFETY: raw was just created on this device.
    let requirements = unsafe { ctx.device.get_image_memory_requirements(raw) };
    let lazy_type = if desc.lazy { lazy_memory_type(&ctx.memory_props, requirements.memory_type_bits) } else { None };
    let memory = match lazy_type {
        Some(type_index) => {
            let ai = vk::MemoryAllocateInfo::default().allocation_size(requirements.size).memory_type_index(type_index);
            // SAFETY: type_index is one of the image's allowed types.
            let mem = unsafe { ctx.device.allocate_memory(&ai, None) }
                .check("vkAllocateMemory", || format!("{} (lazily allocated)", desc.name))?;
            // SAFETY: dedicated allocation of the required size, offset 0.
            unsafe { ctx.device.bind_image_memory(raw, mem, 0) }.check("vkBindImageMemory", || desc.name.into())?;
            ImageMemory::Lazy(mem)
        }
        None => {
            if desc.lazy {
                log::info!(
                    "{}: the device has no LAZILY_ALLOCATED memory; the transient attachment uses ordinary device memory (a tiler would keep it on chip)",
                    desc.name
                );
            }
            let size = requirements.size;
            let a = allocate(
                ctx,
                alloc,
                &AllocationCreateDesc {
                    name: desc.name,
                    requirements,
                    location: MemoryLocation::GpuOnly,
                    linear: false,
                    allocation_scheme: AllocationScheme::GpuAllocatorManaged,
                },
            )
            .map_err(|e| {
                // SAFETY: the image has no memory bound and is not in use.
                unsafe { ctx.device.destroy_image(raw, None) };
                alloc_error(e, desc.name, size)
            })?;
            // SAFETY: the allocation satisfies the image's requirements.
            unsafe { ctx.device.bind_image_memory(raw, a.memory(), a.offset()) }.check("vkBindImageMemory", || desc.name.into())?;
            ImageMemory::Allocator(a)
        }
    };
    let view_info = vk::ImageViewCreateInfo::default()
        .image(raw)
        .view_type(if desc.layers > 1 { vk::ImageViewType::TYPE_2D_ARRAY } else { vk::ImageViewType::TYPE_2D })
        .format(desc.format)
        .subresource_range(vk::ImageSubresourceRange {
            aspect_mask: desc.aspect,
            base_mip_level: 0,
            level_count: desc.mip_levels,
            base_array_layer: 0,
            layer_count: desc.layers.max(1),
        });
    // SAFETY: the image is bound to memory; the view matches its format and range.
    let view = unsafe { ctx.device.create_image_view(&view_info, None) }.check("vkCreateImageView", || desc.name.into())?;
    ctx.set_name(view, &format!("{} view", desc.name));
    Ok(Image { raw, view, memory: Some(memory) })
}

/// A cube image (6 layers, `mips` levels) with a cube view of every level.
/// No STORAGE, MUTABLE_FORMAT or ALIAS: Mali may compress it (AFBC).
pub fn create_cube(
    ctx: &Context,
    alloc: &mut Allocator,
    name: &str,
    format: vk::Format,
    size: u32,
    mips: u32,
    usage: vk::ImageUsageFlags,
) -> Result<Image, GpuError> {
    let info = vk::ImageCreateInfo::default()
        .flags(vk::ImageCreateFlags::CUBE_COMPATIBLE)
        .image_type(vk::ImageType::TYPE_2D)
        .format(format)
        .extent(vk::Extent3D { width: size, height: size, depth: 1 })
        .mip_levels(mips)
        .array_layers(6)
        .samples(vk::SampleCountFlags::TYPE_1)
        .tiling(vk::ImageTiling::OPTIMAL)
        .usage(usage)
        .sharing_mode(vk::SharingMode::EXCLUSIVE)
        .initial_layout(vk::ImageLayout::UNDEFINED);
    // SAFETY: valid device and create info.
    let raw = unsafe { ctx.device.create_image(&info, None) }.check("vkCreateImage", || name.into())?;
    ctx.set_name(raw, name);
    // SAFETY: raw was just created on this device.
    let requirements = unsafe { ctx.device.get_image_memory_requirements(raw) };
    let size_bytes = requirements.size;
    let a = allocate(
        ctx,
        alloc,
        &AllocationCreateDesc {
            name,
            requirements,
            location: MemoryLocation::GpuOnly,
            linear: false,
            allocation_scheme: AllocationScheme::GpuAllocatorManaged,
        },
    )
    .map_err(|e| {
        // SAFETY: the image has no memory bound and is not in use.
        unsafe { ctx.device.destroy_image(raw, None) };
        alloc_error(e, name, size_bytes)
    })?;
    // SAFETY: the allocation satisfies the image's requirements.
    unsafe { ctx.device.bind_image_memory(raw, a.memory(), a.offset()) }.check("vkBindImageMemory", || name.into())?;
    let mut img = Image { raw, view: vk::ImageView::null(), memory: Some(ImageMemory::Allocator(a)) };
    img.view = create_view(ctx, img.raw, format, vk::ImageViewType::CUBE, (0, mips), (0, 6), &format!("{name} cube view"))?;
    Ok(img)
}

/// The allocator every job creates for itself: no buffer device address
/// (nothing uses it), default block sizes.
pub fn new_allocator(ctx: &Context) -> Result<Allocator, GpuError> {
    Ok(Allocator::new(&gpu_allocator::vulkan::AllocatorCreateDesc {
        instance: ctx.instance.clone(),
        device: ctx.device.clone(),
        physical_device: ctx.physical,
        debug_settings: Default::default(),
        buffer_device_address: false,
        allocation_sizes: Default::default(),
    })?)
}

/// A view of `levels` (base, count) and `layers` (base, count) of a colour image.
pub fn create_view(
    ctx: &Context,
    image: vk::Image,
    format: vk::Format,
    ty: vk::ImageViewType,
    levels: (u32, u32),
    layers: (u32, u32),
    name: &str,
) -> Result<vk::ImageView, GpuError> {
    let info = vk::ImageViewCreateInfo::default().image(image).view_type(ty).format(format).subresource_range(vk::ImageSubresourceRange {
        aspect_mask: vk::ImageAspectFlags::COLOR,
        base_mip_level: levels.0,
        level_count: levels.1,
        base_array_layer: layers.0,
        layer_count: layers.1,
    });
    // SAFETY: the range lies inside the image, which is bound to memory.
    let v = unsafe { ctx.device.create_image_view(&info, None) }.check("vkCreateImageView", || name.into())?;
    ctx.set_name(v, name);
    Ok(v)
}

pub fn samples(n: u32) -> vk::SampleCountFlags {
    match n {
        2 => vk::SampleCountFlags::TYPE_2,
        4 => vk::SampleCountFlags::TYPE_4,
        8 => vk::SampleCountFlags::TYPE_8,
        _ => vk::SampleCountFlags::TYPE_1,
    }
}

/// Destroy a buffer now. Only for buffers the GPU can no longer use: the
/// frame loop goes through the deletion queue instead.
pub fn destroy_buffer(ctx: &Context, alloc: &mut Allocator, mut b: Buffer) {
    // SAFETY: the caller guarantees no pending GPU use (see above).
    unsafe { ctx.device.destroy_buffer(b.raw, None) };
    if let Some(a) = b.allocation.take() {
        free(ctx, alloc, a);
    }
}

/// Destroy an image now (same contract as [`destroy_buffer`]).
pub fn destroy_image(ctx: &Context, alloc: &mut Allocator, mut i: Image) {
    // SAFETY: the caller guarantees no pending GPU use.
    unsafe {
        ctx.device.destroy_image_view(i.view, None);
        ctx.device.destroy_image(i.raw, None);
    }
    match i.memory.take() {
        Some(ImageMemory::Allocator(a)) => free(ctx, alloc, a),
        // SAFETY: the image bound to this memory was destroyed above.
        Some(ImageMemory::Lazy(m)) => unsafe { ctx.device.free_memory(m, None) },
        None => {}
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn props(flags: &[vk::MemoryPropertyFlags]) -> vk::PhysicalDeviceMemoryProperties {
        let mut p = vk::PhysicalDeviceMemoryProperties { memory_type_count: flags.len() as u32, ..Default::default() };
        for (i, f) in flags.iter().enumerate() {
            p.memory_types[i].property_flags = *f;
        }
        p
    }

    #[test]
    fn lazy_type_is_chosen_on_a_tiler_and_absent_on_lavapipe() {
        let mali = props(&[
            vk::MemoryPropertyFlags::DEVICE_LOCAL,
            vk::MemoryPropertyFlags::DEVICE_LOCAL | vk::MemoryPropertyFlags::LAZILY_ALLOCATED,
            vk::MemoryPropertyFlags::HOST_VISIBLE | vk::MemoryPropertyFlags::HOST_COHERENT,
        ]);
        assert_eq!(lazy_memory_type(&mali, 0b111), Some(1));
        // The image may not allow the lazy type: then there is none.
        assert_eq!(lazy_memory_type(&mali, 0b101), None);
        let lavapipe = props(&[vk::MemoryPropertyFlags::DEVICE_LOCAL
            | vk::MemoryPropertyFlags::HOST_VISIBLE
            | vk::MemoryPropertyFlags::HOST_COHERENT
            | vk::MemoryPropertyFlags::HOST_CACHED]);
        assert_eq!(lazy_memory_type(&lavapipe, 0b1), None);
    }
}
