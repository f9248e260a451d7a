//! Conversions from the renderer's types to Vulkan's. Nothing else lives here.

use ash::vk;

use crate::passes::desc::{Consumer, Format, LoadOp, StoreOp};
use crate::reflect::planar_reach::PixelRect;
use crate::scene::{Filter, Wrap};

/// A pixel rectangle as a scissor or render area.
pub fn rect(r: PixelRect) -> vk::Rect2D {
    vk::Rect2D { offset: vk::Offset2D { x: r.x0 as i32, y: r.y0 as i32 }, extent: vk::Extent2D { width: r.width(), height: r.height() } }
}

pub fn format(f: Format) -> vk::Format {
    match f {
        Format::Rgba8Srgb => vk::Format::R8G8B8A8_SRGB,
        Format::Bgra8Srgb => vk::Format::B8G8R8A8_SRGB,
        Format::Bgra8Unorm => vk::Format::B8G8R8A8_UNORM,
        Format::Rgba8Unorm => vk::Format::R8G8B8A8_UNORM,
        Format::Rgba16Float => vk::Format::R16G16B16A16_SFLOAT,
        Format::Rgba32Float => vk::Format::R32G32B32A32_SFLOAT,
        Format::B10G11R11Float => vk::Format::B10G11R11_UFLOAT_PACK32,
        Format::Depth32Float => vk::Format::D32_SFLOAT,
        Format::Depth24S8 => vk::Format::D24_UNORM_S8_UINT,
        Format::Depth16 => vk::Format::D16_UNORM,
    }
}

pub fn load_op(l: LoadOp) -> vk::AttachmentLoadOp {
    match l {
        LoadOp::Clear => vk::AttachmentLoadOp::CLEAR,
        LoadOp::DontCare => vk::AttachmentLoadOp::DONT_CARE,
        LoadOp::Load => vk::AttachmentLoadOp::LOAD,
    }
}

pub fn store_op(s: StoreOp) -> vk::AttachmentStoreOp {
    match s {
        StoreOp::Store => vk::AttachmentStoreOp::STORE,
        StoreOp::DontCare => vk::AttachmentStoreOp::DONT_CARE,
    }
}

/// The layout an attachment is left in for its consumer.
pub fn final_layout(c: Consumer, depth: bool) -> vk::ImageLayout {
    match c {
        Consumer::Readback => vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
        Consumer::Present => vk::ImageLayout::PRESENT_SRC_KHR,
        Consumer::Sampled => vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
        Consumer::None if depth => vk::ImageLayout::DEPTH_STENCIL_ATTACHMENT_OPTIMAL,
        Consumer::None => vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL,
    }
}

pub fn filter(f: Filter) -> vk::Filter {
    match f {
        Filter::Nearest => vk::Filter::NEAREST,
        Filter::Linear => vk::Filter::LINEAR,
    }
}

pub fn mipmap_mode(f: Filter) -> vk::SamplerMipmapMode {
    match f {
        Filter::Nearest => vk::SamplerMipmapMode::NEAREST,
        Filter::Linear => vk::SamplerMipmapMode::LINEAR,
    }
}

pub fn wrap(w: Wrap) -> vk::SamplerAddressMode {
    match w {
        Wrap::Repeat => vk::SamplerAddressMode::REPEAT,
        Wrap::MirroredRepeat => vk::SamplerAddressMode::MIRRORED_REPEAT,
        Wrap::ClampToEdge => vk::SamplerAddressMode::CLAMP_TO_EDGE,
    }
}
