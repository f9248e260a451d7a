//! Instance, physical-device choice, logical device and queue.
//!
//! Decisions recorded here:
//! - **Vulkan 1.1 is the baseline** (Mali-G52/G76-class Android devices).
//!   Nothing newer is required; the main path uses VkRenderPass objects.
//! - **Device ranking** and the `--device` override live in `device_choice`.
//! - **One graphics queue.** Uploads at load use it too; the frame loop never
//!   waits for the queue or device to go idle (fences only).
//! - **Validation** is opt-in (`--validate`): VkValidationFeaturesEXT turns on
//!   best practices and synchronisation validation. Arm's vendor checks have
//!   no VkValidationFeatureEnableEXT value, so the CLI also sets
//!   `VK_LAYER_ENABLES` before any thread exists (see `main.rs`).

use std::ffi::{CStr, CString, c_char};
use std::sync::Arc;

use ash::vk;

use super::debug::{self, DebugLog};
use super::device_choice::{DeviceInfo, choose_device, describe, kind_rank};
use super::error::{Check, GpuError};

/// Input locations of mesh.wgsl's `VsOut` with FLAT_CONSTANTS (0 to 28 with
/// two probes; shaders/common/mesh_varyings.wgsl declares them, and
/// tests/integration/shader_keys.rs reads them from the modules).
pub const FLAT_CONSTANT_LOCATIONS: u32 = 29;

const VALIDATION_LAYER: &CStr = c"VK_LAYER_KHRONOS_validation";

/// How to create the context.
#[derive(Clone, Debug, Default)]
pub struct ContextOptions {
    pub validation: bool,
    /// `--device NAME|INDEX`.
    pub device: Option<String>,
    /// Refuse device allocations beyond this many bytes in all, as if the
    /// device had run out (the fault-injection hook of the out-of-memory
    /// tests; the CLI reads it from `REFLLAB_MEMORY_LIMIT`).
    pub memory_limit: Option<u64>,
    /// Present to windows of this display (`refllab window`, Android): enables
    /// the surface extensions it needs and VK_KHR_swapchain.
    pub surface: Option<raw_window_handle::RawDisplayHandle>,
}

pub struct Context {
    // Field order is not drop order: Drop below destroys explicitly.
    /// Keeps the loader library loaded for as long as anything made from it.
    pub(crate) entry: ash::Entry,
    pub(crate) instance: ash::Instance,
    debug_utils: Option<(ash::ext::debug_utils::Instance, vk::DebugUtilsMessengerEXT)>,
    pub(crate) debug_device: Option<ash::ext::debug_utils::Device>,
    pub(crate) physical: vk::PhysicalDevice,
    pub(crate) device: ash::Device,
    pub(crate) queue: vk::Queue,
    pub(crate) queue_family: u32,
    pub(crate) props: vk::PhysicalDeviceProperties,
    pub(crate) memory_props: vk::PhysicalDeviceMemoryProperties,
    pub(crate) timestamps: bool,
    pub(crate) timestamp_bits: u32,
    /// The multiview feature is on (required by Vulkan 1.1; used by the probe bake).
    pub(crate) multiview: bool,
    pub info: DeviceInfo,
    log: Arc<DebugLog>,
    pub(crate) memory_limit: Option<u64>,
    /// Bytes currently allocated through `resources` (for `memory_limit`).
    pub(crate) allocated: std::sync::atomic::AtomicU64,
    /// Every pipeline is made through this cache, loaded from and saved to
    /// disk (`pipeline_cache`).
    pub(crate) pipeline_cache: vk::PipelineCache,
    /// pipelineStatisticsQuery is on (the overdraw count of `profile -v`).
    pub(crate) pipeline_statistics: bool,
    /// occlusionQueryPrecise is on (the shaded-fragment count of `profile -v`).
    pub(crate) occlusion_precise: bool,
}

fn load_entry() -> Result<ash::Entry, GpuError> {
    // SAFETY: loading the system Vulkan loader runs its initialisers; we load
    // it once per context and keep the Entry alive as long as anything made
    // from it (the Context owns both).
    unsafe { ash::Entry::load() }.map_err(|e| GpuError::NoLoader {
        looked_for: if cfg!(target_os = "android") { "libvulkan.so" } else { "libvulkan.so.1" },
        reason: e.to_string(),
    })
}

fn create_instance(
    entry: &ash::Entry,
    validation: bool,
    surface: Option<raw_window_handle::RawDisplayHandle>,
) -> Result<(ash::Instance, bool), GpuError> {
    // SAFETY: plain enumeration calls on a loaded entry.
    let (layers, exts) = unsafe {
        (
            entry.enumerate_instance_layer_properties().check("vkEnumerateInstanceLayerProperties", || "instance layers".into())?,
            entry
                .enumerate_instance_extension_properties(None)
                .check("vkEnumerateInstanceExtensionProperties", || "instance extensions".into())?,
        )
    };
    let has_ext = |n: &CStr| exts.iter().any(|e| e.extension_name_as_c_str() == Ok(n));
    let has_debug = has_ext(ash::ext::debug_utils::NAME);
    let mut ext_names: Vec<*const c_char> = Vec::new();
    if has_debug {
        ext_names.push(ash::ext::debug_utils::NAME.as_ptr());
    }
    if let Some(display) = surface {
        let needed =
            ash_window::enumerate_required_extensions(display).check("vkEnumerateInstanceExtensionProperties", || "surface".into())?;
        ext_names.extend_from_slice(needed);
    }
    let mut layer_names: Vec<*const c_char> = Vec::new();
    if validation {
        if !layers.iter().any(|l| l.layer_name_as_c_str() == Ok(VALIDATION_LAYER)) {
            return Err(GpuError::NoValidationLayer);
        }
        layer_names.push(VALIDATION_LAYER.as_ptr());
    }
    let app = vk::ApplicationInfo::default().application_name(c"refllab").engine_name(c"refllab").api_version(vk::API_VERSION_1_1);
    let enables = [vk::ValidationFeatureEnableEXT::BEST_PRACTICES, vk::ValidationFeatureEnableEXT::SYNCHRONIZATION_VALIDATION];
    let mut features = vk::ValidationFeaturesEXT::default().enabled_validation_features(&enables);
    let mut info =
        vk::InstanceCreateInfo::default().application_info(&app).enabled_extension_names(&ext_names).enabled_layer_names(&layer_names);
    if validation {
        info = info.push_next(&mut features);
    }
    // SAFETY: every pointer in `info` refers to locals that outlive the call.
    let instance = unsafe { entry.create_instance(&info, None) }.map_err(|r| match r {
        // The loader's answer when it finds no ICD at all.
        vk::Result::ERROR_INCOMPATIBLE_DRIVER => GpuError::NoDevice,
        r => GpuError::from_vk("vkCreateInstance", "the instance", r),
    })?;
    Ok((instance, has_debug))
}

impl Context {
    /// Every physical device, for `refllab devices`.
    pub fn list_devices() -> Result<Vec<DeviceInfo>, GpuError> {
        let entry = load_entry()?;
        let (instance, _) = create_instance(&entry, false, None)?;
        // SAFETY: the instance is valid; it is destroyed below after use.
        let pds = unsafe { instance.enumerate_physical_devices() }.check("vkEnumeratePhysicalDevices", || "devices".into());
        let infos = pds.map(|pds| pds.iter().enumerate().map(|(i, &pd)| describe(&instance, i, pd)).collect());
        // SAFETY: nothing made from the instance is alive.
        unsafe { instance.destroy_instance(None) };
        infos
    }

    pub fn new(opts: &ContextOptions) -> Result<Context, GpuError> {
        let entry = load_entry()?;
        let (instance, has_debug) = create_instance(&entry, opts.validation, opts.surface)?;
        // From here on, failures must destroy the instance: do the rest in a
        // closure and clean up on error.
        let log = Arc::new(DebugLog::default());
        let mut debug_utils = None;
        if has_debug {
            let loader = ash::ext::debug_utils::Instance::new(&entry, &instance);
            let info = vk::DebugUtilsMessengerCreateInfoEXT::default()
                .message_severity(
                    vk::DebugUtilsMessageSeverityFlagsEXT::ERROR
                        | vk::DebugUtilsMessageSeverityFlagsEXT::WARNING
                        | vk::DebugUtilsMessageSeverityFlagsEXT::INFO,
                )
                .message_type(
                    vk::DebugUtilsMessageTypeFlagsEXT::GENERAL
                        | vk::DebugUtilsMessageTypeFlagsEXT::VALIDATION
                        | vk::DebugUtilsMessageTypeFlagsEXT::PERFORMANCE,
                )
                .pfn_user_callback(Some(debug::callback))
                .user_data(Arc::as_ptr(&log) as *mut _);
            // SAFETY: the callback's user data is the Arc'd DebugLog, which the
            // Context keeps until after destroying the messenger.
            match unsafe { loader.create_debug_utils_messenger(&info, None) } {
                Ok(m) => debug_utils = Some((loader, m)),
                Err(e) => log::warn!("debug messenger unavailable: {e}"),
            }
        }
        let result = Self::with_instance(&instance, opts);
        match result {
            Ok((physical, device, queue_family, info, props, memory_props, timestamps, timestamp_bits, (multiview, stats, precise))) => {
                let debug_device = debug_utils.as_ref().map(|_| ash::ext::debug_utils::Device::new(&instance, &device));
                // SAFETY: queue family and index 0 were requested at device creation.
                let queue = unsafe { device.get_device_queue(queue_family, 0) };
                let pipeline_cache = super::pipeline_cache::create(&device, &props);
                let pipeline_statistics = stats;
                let ctx = Context {
                    entry,
                    instance,
                    debug_utils,
                    debug_device,
                    physical,
                    device,
                    queue,
                    queue_family,
                    props,
                    memory_props,
                    timestamps,
                    timestamp_bits,
                    multiview,
                    info,
                    log,
                    memory_limit: opts.memory_limit,
                    allocated: std::sync::atomic::AtomicU64::new(0),
                    pipeline_cache,
                    pipeline_statistics,
                    occlusion_precise: precise,
                };
                ctx.set_name(ctx.queue, "graphics queue");
                Ok(ctx)
            }
            Err(e) => {
                // SAFETY: creation failed; only the messenger and instance exist.
                unsafe {
                    if let Some((loader, m)) = debug_utils {
                        loader.destroy_debug_utils_messenger(m, None);
                    }
                    instance.destroy_instance(None);
                }
                Err(e)
            }
        }
    }

    #[allow(clippy::type_complexity)]
    fn with_instance(
        instance: &ash::Instance,
        opts: &ContextOptions,
    ) -> Result<
        (
            vk::PhysicalDevice,
            ash::Device,
            u32,
            DeviceInfo,
            vk::PhysicalDeviceProperties,
            vk::PhysicalDeviceMemoryProperties,
            bool,
            u32,
            (bool, bool, bool),
        ),
        GpuError,
    > {
        // SAFETY: valid instance.
        let pds = unsafe { instance.enumerate_physical_devices() }.check("vkEnumeratePhysicalDevices", || "devices".into())?;
        let infos: Vec<DeviceInfo> = pds.iter().enumerate().map(|(i, &pd)| describe(instance, i, pd)).collect();
        let ranks: Vec<u32> = pds
            .iter()
            // SAFETY: pd comes from this instance.
            .map(|&pd| kind_rank(unsafe { instance.get_physical_device_properties(pd) }.device_type).0)
            .collect();
        let chosen = choose_device(&infos, &ranks, opts.device.as_deref())?;
        let physical = pds[chosen];
        let info = infos[chosen].clone();
        // SAFETY: physical is a device of this instance.
        let (props, memory_props, families) = unsafe {
            (
                instance.get_physical_device_properties(physical),
                instance.get_physical_device_memory_properties(physical),
                instance.get_physical_device_queue_family_properties(physical),
            )
        };
        let queue_family = families.iter().position(|f| f.queue_flags.contains(vk::QueueFlags::GRAPHICS)).ok_or(GpuError::NoDevice)? as u32;
        let timestamp_bits = families[queue_family as usize].timestamp_valid_bits;
        let timestamps = timestamp_bits > 0 && props.limits.timestamp_period > 0.0;
        let priorities = [1.0f32];
        let queues = [vk::DeviceQueueCreateInfo::default().queue_family_index(queue_family).queue_priorities(&priorities)];
        // No optional features: robustBufferAccess stays off (Arm flags it as a
        // cost; the loader validates every index before upload instead). The
        // query is still made, as best practices expect, and logged.
        // SAFETY: physical is a device of this instance.
        let available = unsafe { instance.get_physical_device_features(physical) };
        log::debug!(
            "device features: robustBufferAccess {}, samplerAnisotropy {}",
            available.robust_buffer_access,
            available.sampler_anisotropy
        );
        // Pipeline statistics count fragment-shader invocations: the overdraw;
        // a precise occlusion query counts the fragments that pass the depth test.
        let precise = available.occlusion_query_precise == vk::TRUE;
        let features = vk::PhysicalDeviceFeatures::default()
            .pipeline_statistics_query(available.pipeline_statistics_query == vk::TRUE)
            .occlusion_query_precise(precise);
        let mut mv_query = vk::PhysicalDeviceMultiviewFeatures::default();
        let mut f2 = vk::PhysicalDeviceFeatures2::default().push_next(&mut mv_query);
        // SAFETY: a 1.1 instance on a 1.1+ device: Features2 is core.
        unsafe { instance.get_physical_device_features2(physical, &mut f2) };
        let multiview = mv_query.multiview == vk::TRUE;
        let mut mv_enable = vk::PhysicalDeviceMultiviewFeatures::default().multiview(multiview);
        let swapchain_ext = [ash::khr::swapchain::NAME.as_ptr()];
        let exts: &[*const c_char] = if opts.surface.is_some() { &swapchain_ext } else { &[] };
        let info_ci = vk::DeviceCreateInfo::default()
            .queue_create_infos(&queues)
            .enabled_features(&features)
            .enabled_extension_names(exts)
            .push_next(&mut mv_enable);
        // SAFETY: the create info points at locals alive for the call.
        let device = unsafe { instance.create_device(physical, &info_ci, None) }.check("vkCreateDevice", || info.name.clone())?;
        log::info!("device: {} ({}, Vulkan {}, driver {})", info.name, info.kind, info.api_version, info.driver_version);
        let stats = available.pipeline_statistics_query == vk::TRUE;
        Ok((physical, device, queue_family, info, props, memory_props, timestamps, timestamp_bits, (multiview, stats, precise)))
    }

    /// The messages the validation layer and driver reported.
    pub fn debug_log(&self) -> &DebugLog {
        &self.log
    }

    /// The same log, kept past the Context: what the layer reports while the
    /// device is destroyed (objects still alive, i.e. leaks) lands here too.
    pub fn debug_log_handle(&self) -> Arc<DebugLog> {
        Arc::clone(&self.log)
    }

    pub fn limits(&self) -> &vk::PhysicalDeviceLimits {
        &self.props.limits
    }

    /// Give an object a debug name (shows in RenderDoc and validation messages).
    pub(crate) fn set_name<H: vk::Handle>(&self, handle: H, name: &str) {
        let Some(du) = &self.debug_device else { return };
        let Ok(name) = CString::new(name) else { return };
        let info = vk::DebugUtilsObjectNameInfoEXT::default().object_handle(handle).object_name(&name);
        // SAFETY: the handle belongs to this device and the name outlives the call.
        let _ = unsafe { du.set_debug_utils_object_name(&info) };
    }

    /// Open a labelled region in a command buffer (a pass, in a capture).
    pub(crate) fn begin_label(&self, cmd: vk::CommandBuffer, name: &str) {
        let Some(du) = &self.debug_device else { return };
        let Ok(name) = CString::new(name) else { return };
        let label = vk::DebugUtilsLabelEXT::default().label_name(&name);
        // SAFETY: cmd is in the recording state (callers only label while recording).
        unsafe { du.cmd_begin_debug_utils_label(cmd, &label) };
    }

    pub(crate) fn end_label(&self, cmd: vk::CommandBuffer) {
        let Some(du) = &self.debug_device else { return };
        // SAFETY: paired with begin_label on the same recording command buffer.
        unsafe { du.cmd_end_debug_utils_label(cmd) };
    }

    /// Create and destroy a sampler with minLod = maxLod = 0, which Arm's
    /// best-practices check `vkCreateSampler-lod-clamping` flags. Exists only
    /// as the positive control of the validation tests.
    #[doc(hidden)]
    pub fn provoke_lod_clamping_warning(&self) -> Result<(), GpuError> {
        let info = vk::SamplerCreateInfo::default()
            .mag_filter(vk::Filter::LINEAR)
            .min_filter(vk::Filter::LINEAR)
            .mipmap_mode(vk::SamplerMipmapMode::LINEAR)
            .min_lod(0.0)
            .max_lod(0.0);
        // SAFETY: valid device; the sampler is destroyed at once and never used.
        unsafe {
            let s = self.device.create_sampler(&info, None).check("vkCreateSampler", || "positive control".into())?;
            self.device.destroy_sampler(s, None);
        }
        Ok(())
    }

    /// Create a semaphore and never destroy it: the negative control of the
    /// leak check (the layer reports it when the device is destroyed).
    #[doc(hidden)]
    pub fn leak_a_semaphore(&self) -> Result<(), GpuError> {
        // SAFETY: valid device; leaking a semaphore is defined behaviour (only a validation error at teardown).
        unsafe { self.device.create_semaphore(&vk::SemaphoreCreateInfo::default(), None) }
            .check("vkCreateSemaphore", || "leak control".into())?;
        Ok(())
    }

    /// Whether the probe bake may render its six faces as one multiview pass.
    ///
    /// Quirk: lavapipe (Mesa 22.3) drops, in views 1..5, triangles that lie
    /// outside view 0's frustum (seen as holes in five of the six faces), so
    /// on llvmpipe the bake renders one pass per face instead.
    pub(crate) fn multiview_bake(&self) -> bool {
        self.multiview && !self.info.driver_name.eq_ignore_ascii_case("llvmpipe")
    }

    /// Whether the mesh fragment shaders should take their constants from
    /// flat varyings (`passes::keys::ShaderKey::flat_constants`).
    ///
    /// Quirk: lavapipe (Mesa 22.3) compiles every fragment-stage uniform or
    /// push-constant load as a per-lane gather with a bounds check, since lane
    /// 0 of a fragment batch may be dead; a flat input is one value per
    /// triangle. Only where the flat path's 29 input locations fit, and
    /// never on Android, whose build leaves the flat modules out.
    pub(crate) fn fragment_uniforms_are_gathers(&self) -> bool {
        cfg!(not(target_os = "android"))
            && self.info.driver_name.eq_ignore_ascii_case("llvmpipe")
            && self.props.limits.max_fragment_input_components >= 4 * FLAT_CONSTANT_LOCATIONS
    }

    /// Whether sRGB conversions should be done by the renderer rather than by
    /// sRGB formats (`RenderSettings::srgb_in_shader`): base-colour and
    /// emissive textures held linear in A2B10G10R10 (decoded at load), and
    /// a UNORM output the one-subpass mesh shader encodes.
    ///
    /// Quirk: lavapipe (Mesa 22.3) has no sRGB hardware to lean on. Its
    /// sampler decodes every sRGB texel with a polynomial before filtering
    /// (24 per trilinear fetch), and its write-out to an sRGB attachment
    /// decodes each fragment's destination and encodes the result again. A
    /// GPU does both in fixed function, where the 8-bit sRGB texel is also
    /// the finer one in the darkest tones, so only llvmpipe takes this path,
    /// and only where the 10-bit format can be blitted into a mip chain.
    pub(crate) fn srgb_formats_are_emulated(&self) -> bool {
        self.info.driver_name.eq_ignore_ascii_case("llvmpipe")
            && self.format_supports(vk::Format::A2B10G10R10_UNORM_PACK32, LINEAR10_FEATURES)
    }

    /// Mask of the valid bits of a timestamp (timestampValidBits).
    pub(crate) fn timestamp_mask(&self) -> u64 {
        if self.timestamp_bits >= 64 { u64::MAX } else { (1u64 << self.timestamp_bits) - 1 }
    }

    pub(crate) fn format_supports(&self, format: vk::Format, features: vk::FormatFeatureFlags) -> bool {
        // SAFETY: physical device of this instance.
        let p = unsafe { self.instance.get_physical_device_format_properties(self.physical, format) };
        p.optimal_tiling_features.contains(features)
    }
}

/// What the linear 10-bit textures need: sampling with filtering, and blits for their mip chains.
pub(crate) const LINEAR10_FEATURES: vk::FormatFeatureFlags = vk::FormatFeatureFlags::from_raw(
    vk::FormatFeatureFlags::SAMPLED_IMAGE.as_raw()
        | vk::FormatFeatureFlags::SAMPLED_IMAGE_FILTER_LINEAR.as_raw()
        | vk::FormatFeatureFlags::BLIT_SRC.as_raw()
        | vk::FormatFeatureFlags::BLIT_DST.as_raw(),
);

impl Drop for Context {
    fn drop(&mut self) {
        // SAFETY: owners of device objects (renderers) are dropped before the
        // Context (they borrow it); wait so no queue work is in flight, then
        // destroy in reverse creation order. Not in the frame loop.
        unsafe {
            let _ = self.device.device_wait_idle();
            super::pipeline_cache::save_and_destroy(&self.device, &self.props, self.pipeline_cache);
            self.device.destroy_device(None);
            if let Some((loader, m)) = self.debug_utils.take() {
                loader.destroy_debug_utils_messenger(m, None);
            }
            self.instance.destroy_instance(None);
        }
    }
}
