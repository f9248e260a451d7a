//! Surface and swapchain lifecycle: the present target of a frame.
//!
//! The swapchain is not a second renderer. Its images are the forward pass's
//! LDR output attachment (declared `Consumer::Present`): the tone-map subpass
//! writes them directly, so a presented frame stores the same 32 bits per
//! pixel as a headless one and never an extra copy (on a tiler a blit to the
//! swapchain would cost a full read and write of the frame).
//!
//! Decisions:
//! - **Recreation is lazy and never waits.** OUT_OF_DATE, SUBOPTIMAL (ash
//!   returns it as `Ok((index, true))`, and the flag is kept) and a resize
//!   only mark the swapchain stale; the next frame makes a new one with the
//!   old as `oldSwapchain` and retires the old one, its views and semaphores
//!   to a deletion queue keyed by the last frame that used them. They are
//!   destroyed when that frame's fence has signalled; there is no
//!   vkDeviceWaitIdle or vkQueueWaitIdle anywhere in the present path.
//! - **Zero extent** (a minimised window, a surface mid-rotation) makes no
//!   swapchain at all: [`Swapchain::ready`] is false and the caller pauses.
//! - **FIFO** is the default, since it is the only mode every device has and
//!   the one that does not burn a battery; IMMEDIATE and MAILBOX are for
//!   profiling and fall back to FIFO when not offered.
//! - **sRGB first.** An `*_SRGB` surface format lets the hardware encode, as
//!   in the headless path. Otherwise a UNORM format is taken and
//!   [`Swapchain::shader_encodes`] tells the tone map to encode itself.
//! - **preTransform = currentTransform**, so the compositor never rotates
//!   for us (on Android that costs a full-screen pass). The renderer rotates
//!   clip space by [`Swapchain::quarter_turns`] instead.
//! - Acquire semaphores are per frame slot (the slot's fence proves the last
//!   wait on them finished); render-done semaphores are per image (a present
//!   has no fence, so a semaphore is only safe to reuse with its image).

use ash::vk;
use raw_window_handle::{RawDisplayHandle, RawWindowHandle};

use super::context::Context;
use super::error::{Check, GpuError};
use super::frame::{DeletionQueue, FRAMES_IN_FLIGHT};
use crate::passes::desc::Format;

/// How images are queued for display (`--present`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum PresentMode {
    /// Vsync, never tears; every device has it.
    #[default]
    Fifo,
    /// No vsync, may tear: the frame's cost, for profiling.
    Immediate,
    /// No tearing, newest frame wins.
    Mailbox,
}

/// What a frame's acquire or present told us.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PresentStatus {
    Presented {
        suboptimal: bool,
    },
    /// Out of date or zero-sized: nothing was drawn; recreate and try again.
    Skipped,
}

struct Retired {
    raw: vk::SwapchainKHR,
    views: Vec<vk::ImageView>,
    semaphores: Vec<vk::Semaphore>,
}

pub struct Swapchain {
    surface_fn: ash::khr::surface::Instance,
    swapchain_fn: ash::khr::swapchain::Device,
    surface: vk::SurfaceKHR,
    raw: vk::SwapchainKHR,
    views: Vec<vk::ImageView>,
    format: Format,
    shader_encodes: bool,
    extent: vk::Extent2D,
    quarter_turns: u32,
    mode: PresentMode,
    chosen_mode: vk::PresentModeKHR,
    /// Bumped on every recreation, so renderers know their framebuffers are stale.
    generation: u64,
    stale: bool,
    /// The size the window says it is (used when the surface leaves it to us).
    window_extent: vk::Extent2D,
    acquire: Vec<vk::Semaphore>,
    rendered: Vec<vk::Semaphore>,
    retired: DeletionQueue<Retired>,
}

/// The surface format to use and whether the shader must encode sRGB itself.
pub fn choose_format(offered: &[vk::SurfaceFormatKHR]) -> Option<(Format, bool)> {
    let nonlinear = |f: &&vk::SurfaceFormatKHR| f.color_space == vk::ColorSpaceKHR::SRGB_NONLINEAR;
    let ours = |f: vk::Format| match f {
        vk::Format::B8G8R8A8_SRGB => Some((Format::Bgra8Srgb, false)),
        vk::Format::R8G8B8A8_SRGB => Some((Format::Rgba8Srgb, false)),
        vk::Format::B8G8R8A8_UNORM => Some((Format::Bgra8Unorm, true)),
        vk::Format::R8G8B8A8_UNORM => Some((Format::Rgba8Unorm, true)),
        _ => None,
    };
    let found = offered.iter().filter(nonlinear).filter_map(|f| ours(f.format));
    let (srgb, unorm): (Vec<_>, Vec<_>) = found.partition(|(_, encode)| !encode);
    srgb.first().or(unorm.first()).copied()
}

/// The wanted mode when offered, else FIFO (which the spec guarantees).
pub fn choose_present_mode(wanted: PresentMode, offered: &[vk::PresentModeKHR]) -> vk::PresentModeKHR {
    let w = match wanted {
        PresentMode::Fifo => vk::PresentModeKHR::FIFO,
        PresentMode::Immediate => vk::PresentModeKHR::IMMEDIATE,
        PresentMode::Mailbox => vk::PresentModeKHR::MAILBOX,
    };
    if offered.contains(&w) { w } else { vk::PresentModeKHR::FIFO }
}

/// The image extent for these capabilities: the surface's own, or the
/// window's clamped to the limits when the surface leaves it to us.
///
/// With `preTransform = currentTransform` the images are in the display's
/// native orientation, while a rotated surface (Android at 90° or 270°)
/// reports its extent in the orientation the user sees: swapped back here,
/// as Android's pre-rotation guide does. Not yet checked on a device.
pub fn choose_extent(caps: &vk::SurfaceCapabilitiesKHR, window: vk::Extent2D) -> vk::Extent2D {
    if caps.current_extent.width != u32::MAX {
        let e = caps.current_extent;
        let sideways = quarter_turns(caps.current_transform) % 2 == 1;
        return if sideways { vk::Extent2D { width: e.height, height: e.width } } else { e };
    }
    vk::Extent2D {
        width: window.width.clamp(caps.min_image_extent.width, caps.max_image_extent.width),
        height: window.height.clamp(caps.min_image_extent.height, caps.max_image_extent.height),
    }
}

/// Quarter turns (clockwise) the content must be rotated for this transform.
pub fn quarter_turns(t: vk::SurfaceTransformFlagsKHR) -> u32 {
    match t {
        vk::SurfaceTransformFlagsKHR::ROTATE_90 => 1,
        vk::SurfaceTransformFlagsKHR::ROTATE_180 => 2,
        vk::SurfaceTransformFlagsKHR::ROTATE_270 => 3,
        _ => 0,
    }
}

fn semaphores(ctx: &Context, n: usize, what: &str) -> Result<Vec<vk::Semaphore>, GpuError> {
    (0..n)
        .map(|i| {
            // SAFETY: valid device; destroyed in retire/destroy.
            let s = unsafe { ctx.device.create_semaphore(&vk::SemaphoreCreateInfo::default(), None) }
                .check("vkCreateSemaphore", || format!("{what} {i}"))?;
            ctx.set_name(s, &format!("{what} {i}"));
            Ok(s)
        })
        .collect()
}

impl Swapchain {
    /// Make a surface for the window and, unless it is zero-sized, its swapchain.
    pub fn new(
        ctx: &Context,
        display: RawDisplayHandle,
        window: RawWindowHandle,
        size: (u32, u32),
        mode: PresentMode,
    ) -> Result<Swapchain, GpuError> {
        let surface_fn = ash::khr::surface::Instance::new(&ctx.entry, &ctx.instance);
        let swapchain_fn = ash::khr::swapchain::Device::new(&ctx.instance, &ctx.device);
        // SAFETY: the handles come from a live window that the caller keeps
        // alive until this Swapchain is destroyed (platform layer contract).
        let surface = unsafe { ash_window::create_surface(&ctx.entry, &ctx.instance, display, window, None) }
            .check("vkCreate*SurfaceKHR", || "window surface".into())?;
        let mut sc = Swapchain {
            surface_fn,
            swapchain_fn,
            surface,
            raw: vk::SwapchainKHR::null(),
            views: Vec::new(),
            format: Format::Bgra8Srgb,
            shader_encodes: false,
            extent: vk::Extent2D::default(),
            quarter_turns: 0,
            mode,
            chosen_mode: vk::PresentModeKHR::FIFO,
            generation: 0,
            stale: true,
            window_extent: vk::Extent2D { width: size.0, height: size.1 },
            acquire: Vec::new(),
            rendered: Vec::new(),
            retired: DeletionQueue::default(),
        };
        match sc.init(ctx) {
            Ok(()) => Ok(sc),
            Err(e) => {
                sc.destroy(ctx);
                Err(e)
            }
        }
    }

    fn init(&mut self, ctx: &Context) -> Result<(), GpuError> {
        // SAFETY: surface and physical device belong to this instance.
        let supported = unsafe { self.surface_fn.get_physical_device_surface_support(ctx.physical, ctx.queue_family, self.surface) }
            .check("vkGetPhysicalDeviceSurfaceSupportKHR", || "window surface".into())?;
        if !supported {
            return Err(GpuError::Unsupported("the graphics queue cannot present to this surface".into()));
        }
        // SAFETY: as above.
        let formats = unsafe { self.surface_fn.get_physical_device_surface_formats(ctx.physical, self.surface) }
            .check("vkGetPhysicalDeviceSurfaceFormatsKHR", || "window surface".into())?;
        let (format, encodes) = choose_format(&formats)
            .ok_or_else(|| GpuError::Unsupported(format!("no 8-bit RGBA/BGRA sRGB-nonlinear surface format among {formats:?}")))?;
        (self.format, self.shader_encodes) = (format, encodes);
        // SAFETY: as above.
        let modes = unsafe { self.surface_fn.get_physical_device_surface_present_modes(ctx.physical, self.surface) }
            .check("vkGetPhysicalDeviceSurfacePresentModesKHR", || "window surface".into())?;
        self.chosen_mode = choose_present_mode(self.mode, &modes);
        self.acquire = semaphores(ctx, FRAMES_IN_FLIGHT, "acquire")?;
        log::info!(
            "surface: {:?} ({}), {:?}",
            format,
            if encodes { "the tone map encodes sRGB" } else { "hardware sRGB" },
            self.chosen_mode
        );
        self.recreate(ctx, 0)
    }

    /// The window changed size (or was minimised, at 0×0): recreate next frame.
    pub fn resized(&mut self, width: u32, height: u32) {
        self.window_extent = vk::Extent2D { width, height };
        self.stale = true;
    }

    /// Whether there is a swapchain to draw into (false while zero-sized).
    pub fn ready(&self) -> bool {
        self.raw != vk::SwapchainKHR::null() && !self.stale
    }

    pub fn format(&self) -> Format {
        self.format
    }
    /// The surface is UNORM: the tone map must apply the sRGB curve itself.
    pub fn shader_encodes(&self) -> bool {
        self.shader_encodes
    }
    pub fn extent(&self) -> (u32, u32) {
        (self.extent.width, self.extent.height)
    }
    pub fn quarter_turns(&self) -> u32 {
        self.quarter_turns
    }
    pub fn generation(&self) -> u64 {
        self.generation
    }
    pub(crate) fn views(&self) -> &[vk::ImageView] {
        &self.views
    }
    /// Retired swapchains not yet destroyed.
    pub fn retired_count(&self) -> usize {
        self.retired.len()
    }

    /// Recreate if stale; `last_frame` is the last frame number submitted,
    /// which may still use the old swapchain. Returns whether it is ready.
    pub(crate) fn refresh(&mut self, ctx: &Context, last_frame: u64) -> Result<bool, GpuError> {
        if self.stale {
            self.recreate(ctx, last_frame)?;
        }
        Ok(self.ready())
    }

    fn recreate(&mut self, ctx: &Context, last_frame: u64) -> Result<(), GpuError> {
        // SAFETY: surface and physical device belong to this instance.
        let caps = unsafe { self.surface_fn.get_physical_device_surface_capabilities(ctx.physical, self.surface) }
            .check("vkGetPhysicalDeviceSurfaceCapabilitiesKHR", || "window surface".into())?;
        let extent = choose_extent(&caps, self.window_extent);
        let old = std::mem::replace(&mut self.raw, vk::SwapchainKHR::null());
        if extent.width == 0 || extent.height == 0 {
            // Minimised: keep nothing but the surface; try again on the next resize.
            self.retire(old, last_frame);
            self.stale = false;
            self.extent = extent;
            return Ok(());
        }
        let mut count = caps.min_image_count + 1;
        if caps.max_image_count > 0 {
            count = count.min(caps.max_image_count);
        }
        let alpha = if caps.supported_composite_alpha.contains(vk::CompositeAlphaFlagsKHR::OPAQUE) {
            vk::CompositeAlphaFlagsKHR::OPAQUE
        } else {
            vk::CompositeAlphaFlagsKHR::INHERIT
        };
        let info = vk::SwapchainCreateInfoKHR::default()
            .surface(self.surface)
            .min_image_count(count)
            .image_format(super::conv::format(self.format))
            .image_color_space(vk::ColorSpaceKHR::SRGB_NONLINEAR)
            .image_extent(extent)
            .image_array_layers(1)
            .image_usage(vk::ImageUsageFlags::COLOR_ATTACHMENT)
            .image_sharing_mode(vk::SharingMode::EXCLUSIVE)
            .pre_transform(caps.current_transform)
            .composite_alpha(alpha)
            .present_mode(self.chosen_mode)
            .clipped(true)
            .old_swapchain(old);
        // SAFETY: the create info refers to a live surface and the old swapchain (or null).
        let made = unsafe { self.swapchain_fn.create_swapchain(&info, None) }.check("vkCreateSwapchainKHR", || "window".into());
        // The old swapchain is retired either way (it is unusable once passed as oldSwapchain).
        self.retire(old, last_frame);
        self.raw = made?;
        ctx.set_name(self.raw, "swapchain");
        // SAFETY: the swapchain was just created.
        let images = unsafe { self.swapchain_fn.get_swapchain_images(self.raw) }.check("vkGetSwapchainImagesKHR", || "window".into())?;
        for (i, &img) in images.iter().enumerate() {
            let vi = vk::ImageViewCreateInfo::default()
                .image(img)
                .view_type(vk::ImageViewType::TYPE_2D)
                .format(super::conv::format(self.format))
                .subresource_range(vk::ImageSubresourceRange {
                    aspect_mask: vk::ImageAspectFlags::COLOR,
                    base_mip_level: 0,
                    level_count: 1,
                    base_array_layer: 0,
                    layer_count: 1,
                });
            // SAFETY: img belongs to the live swapchain.
            let view = unsafe { ctx.device.create_image_view(&vi, None) }.check("vkCreateImageView", || format!("swapchain image {i}"))?;
            ctx.set_name(view, &format!("swapchain image {i}"));
            self.views.push(view);
        }
        self.rendered = semaphores(ctx, images.len(), "render done")?;
        self.extent = extent;
        self.quarter_turns = quarter_turns(caps.current_transform);
        self.generation += 1;
        self.stale = false;
        log::info!("swapchain: {}×{}, {} images, transform {:?}", extent.width, extent.height, images.len(), caps.current_transform);
        Ok(())
    }

    fn retire(&mut self, old: vk::SwapchainKHR, last_frame: u64) {
        let views = std::mem::take(&mut self.views);
        let semaphores = std::mem::take(&mut self.rendered);
        if old != vk::SwapchainKHR::null() || !views.is_empty() {
            self.retired.defer(last_frame, Retired { raw: old, views, semaphores });
        }
    }

    /// Every frame that used this swapchain is known complete (the renderer
    /// that drew them was dropped, which waits its fences): free the retired.
    pub fn frames_done(&mut self, ctx: &Context) {
        for r in self.retired.drain() {
            self.destroy_retired(ctx, r);
        }
    }

    /// Destroy what frames up to `completed` (fence-proven) no longer need.
    pub(crate) fn collect(&mut self, ctx: &Context, completed: u64) {
        for r in self.retired.collect(completed) {
            self.destroy_retired(ctx, r);
        }
    }

    fn destroy_retired(&self, ctx: &Context, r: Retired) {
        // SAFETY: the frames that used these objects have completed (deletion-queue contract).
        unsafe {
            for v in r.views {
                ctx.device.destroy_image_view(v, None);
            }
            for s in r.semaphores {
                ctx.device.destroy_semaphore(s, None);
            }
            self.swapchain_fn.destroy_swapchain(r.raw, None);
        }
    }

    /// Acquire the next image for frame slot `slot`: (image index, acquire
    /// semaphore), or None when out of date (the swapchain is then stale).
    pub(crate) fn acquire(&mut self, slot: usize) -> Result<Option<(u32, vk::Semaphore)>, GpuError> {
        let sem = self.acquire[slot];
        // SAFETY: live swapchain; the semaphore is unsignalled (the slot's
        // fence proved the submit that waited on it complete).
        match unsafe { self.swapchain_fn.acquire_next_image(self.raw, u64::MAX, sem, vk::Fence::null()) } {
            Ok((index, suboptimal)) => {
                // Keep the flag: present this image (the semaphore is signalled), recreate after.
                if suboptimal {
                    self.stale = true;
                }
                Ok(Some((index, sem)))
            }
            Err(vk::Result::ERROR_OUT_OF_DATE_KHR) => {
                self.stale = true;
                Ok(None)
            }
            Err(r) => Err(GpuError::from_vk("vkAcquireNextImageKHR", "swapchain", r)),
        }
    }

    /// The semaphore the frame rendering into `image` signals and present waits on.
    pub(crate) fn render_done(&self, image: u32) -> vk::Semaphore {
        self.rendered[image as usize]
    }

    pub(crate) fn present(&mut self, ctx: &Context, image: u32) -> Result<PresentStatus, GpuError> {
        let waits = [self.rendered[image as usize]];
        let chains = [self.raw];
        let indices = [image];
        let info = vk::PresentInfoKHR::default().wait_semaphores(&waits).swapchains(&chains).image_indices(&indices);
        // SAFETY: the image was acquired and the submit that signals `waits` was queued.
        match unsafe { self.swapchain_fn.queue_present(ctx.queue, &info) } {
            Ok(suboptimal) => {
                if suboptimal {
                    self.stale = true;
                }
                Ok(PresentStatus::Presented { suboptimal })
            }
            Err(vk::Result::ERROR_OUT_OF_DATE_KHR) => {
                self.stale = true;
                Ok(PresentStatus::Presented { suboptimal: true })
            }
            Err(r) => Err(GpuError::from_vk("vkQueuePresentKHR", "swapchain", r)),
        }
    }

    /// Destroy everything. The caller has waited for every frame that used
    /// it (the renderer's teardown waits its fences), and the window is alive.
    pub fn destroy(mut self, ctx: &Context) {
        for r in self.retired.drain() {
            self.destroy_retired(ctx, r);
        }
        let current = Retired { raw: self.raw, views: std::mem::take(&mut self.views), semaphores: std::mem::take(&mut self.rendered) };
        self.destroy_retired(ctx, current);
        // SAFETY: nothing uses the semaphores or the surface any more (see above).
        unsafe {
            for s in self.acquire.drain(..) {
                ctx.device.destroy_semaphore(s, None);
            }
            self.surface_fn.destroy_surface(self.surface, None);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sf(format: vk::Format) -> vk::SurfaceFormatKHR {
        vk::SurfaceFormatKHR { format, color_space: vk::ColorSpaceKHR::SRGB_NONLINEAR }
    }

    #[test]
    fn srgb_is_preferred_and_unorm_makes_the_shader_encode() {
        let both = [sf(vk::Format::B8G8R8A8_UNORM), sf(vk::Format::B8G8R8A8_SRGB)];
        assert_eq!(choose_format(&both), Some((Format::Bgra8Srgb, false)));
        // Android's usual pair, UNORM only.
        assert_eq!(choose_format(&[sf(vk::Format::R8G8B8A8_UNORM)]), Some((Format::Rgba8Unorm, true)));
        assert_eq!(choose_format(&[sf(vk::Format::R5G6B5_UNORM_PACK16)]), None);
        let hdr = vk::SurfaceFormatKHR { format: vk::Format::B8G8R8A8_SRGB, color_space: vk::ColorSpaceKHR::EXTENDED_SRGB_LINEAR_EXT };
        assert_eq!(choose_format(&[hdr]), None);
    }

    #[test]
    fn present_mode_falls_back_to_fifo() {
        let offered = [vk::PresentModeKHR::FIFO, vk::PresentModeKHR::MAILBOX];
        assert_eq!(choose_present_mode(PresentMode::Mailbox, &offered), vk::PresentModeKHR::MAILBOX);
        assert_eq!(choose_present_mode(PresentMode::Immediate, &offered), vk::PresentModeKHR::FIFO);
        assert_eq!(choose_present_mode(PresentMode::Fifo, &offered), vk::PresentModeKHR::FIFO);
    }

    #[test]
    fn extent_follows_the_surface_or_the_clamped_window() {
        let mut caps = vk::SurfaceCapabilitiesKHR {
            current_extent: vk::Extent2D { width: 0, height: 0 },
            min_image_extent: vk::Extent2D { width: 1, height: 1 },
            max_image_extent: vk::Extent2D { width: 4096, height: 4096 },
            ..Default::default()
        };
        let win = vk::Extent2D { width: 8000, height: 600 };
        assert_eq!(choose_extent(&caps, win), vk::Extent2D { width: 0, height: 0 }, "minimised stays zero");
        caps.current_extent = vk::Extent2D { width: u32::MAX, height: u32::MAX };
        assert_eq!(choose_extent(&caps, win), vk::Extent2D { width: 4096, height: 600 });
        // A tablet held the other way: the images keep the panel's native orientation.
        caps.current_extent = vk::Extent2D { width: 2560, height: 1600 };
        caps.current_transform = vk::SurfaceTransformFlagsKHR::ROTATE_90;
        assert_eq!(choose_extent(&caps, win), vk::Extent2D { width: 1600, height: 2560 });
        caps.current_transform = vk::SurfaceTransformFlagsKHR::ROTATE_180;
        assert_eq!(choose_extent(&caps, win), vk::Extent2D { width: 2560, height: 1600 });
        assert_eq!(quarter_turns(vk::SurfaceTransformFlagsKHR::ROTATE_270), 3);
        assert_eq!(quarter_turns(vk::SurfaceTransformFlagsKHR::IDENTITY), 0);
    }
}
