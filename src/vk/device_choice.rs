//! Which physical device runs refllab, and how `refllab devices` describes
//! each one. Kept apart from the context so the ranking rule (discrete >
//! integrated > virtual > CPU > other, so a machine with a GPU never silently
//! benchmarks lavapipe) and the `--device` override are plain functions over
//! plain data, unit-tested without a Vulkan instance.

use ash::vk;

use super::error::GpuError;

/// A physical device as `refllab devices` shows it.
#[derive(Clone, Debug)]
pub struct DeviceInfo {
    pub index: usize,
    pub name: String,
    pub kind: &'static str,
    pub api_version: String,
    pub driver_version: String,
    pub driver_name: String,
    pub timestamp_period_ns: f32,
    pub memory_types: Vec<String>,
    pub has_lazily_allocated: bool,
    pub has_graphics: bool,
}

fn version_string(v: u32) -> String {
    format!("{}.{}.{}", vk::api_version_major(v), vk::api_version_minor(v), vk::api_version_patch(v))
}

pub(crate) fn kind_rank(t: vk::PhysicalDeviceType) -> (u32, &'static str) {
    match t {
        vk::PhysicalDeviceType::DISCRETE_GPU => (0, "discrete"),
        vk::PhysicalDeviceType::INTEGRATED_GPU => (1, "integrated"),
        vk::PhysicalDeviceType::VIRTUAL_GPU => (2, "virtual"),
        vk::PhysicalDeviceType::CPU => (3, "cpu"),
        _ => (4, "other"),
    }
}

pub(crate) fn describe(instance: &ash::Instance, index: usize, pd: vk::PhysicalDevice) -> DeviceInfo {
    // SAFETY: pd was returned by enumerate_physical_devices on this instance.
    let (props, mem, families) = unsafe {
        (
            instance.get_physical_device_properties(pd),
            instance.get_physical_device_memory_properties(pd),
            instance.get_physical_device_queue_family_properties(pd),
        )
    };
    let mut driver = vk::PhysicalDeviceDriverProperties::default();
    if props.api_version >= vk::API_VERSION_1_2 {
        let mut p2 = vk::PhysicalDeviceProperties2::default().push_next(&mut driver);
        // SAFETY: 1.2 devices support VkPhysicalDeviceDriverProperties in the chain.
        unsafe { instance.get_physical_device_properties2(pd, &mut p2) };
    }
    let driver_name = driver.driver_name_as_c_str().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    let driver_info = driver.driver_info_as_c_str().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    let memory_types: Vec<String> = mem.memory_types[..mem.memory_type_count as usize]
        .iter()
        .map(|t| format!("heap {} {:?}", t.heap_index, t.property_flags))
        .collect();
    let has_lazy = mem.memory_types[..mem.memory_type_count as usize]
        .iter()
        .any(|t| t.property_flags.contains(vk::MemoryPropertyFlags::LAZILY_ALLOCATED));
    DeviceInfo {
        index,
        name: props.device_name_as_c_str().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default(),
        kind: kind_rank(props.device_type).1,
        api_version: version_string(props.api_version),
        driver_version: if driver_info.is_empty() {
            format!("{:#x}", props.driver_version)
        } else {
            format!("{:#x} ({driver_info})", props.driver_version)
        },
        driver_name,
        timestamp_period_ns: props.limits.timestamp_period,
        memory_types,
        has_lazily_allocated: has_lazy,
        has_graphics: families.iter().any(|f| f.queue_flags.contains(vk::QueueFlags::GRAPHICS)),
    }
}

/// Choose among `infos` (parallel to the physical devices): `--device` first,
/// else the best-ranked device with a graphics queue.
pub fn choose_device(infos: &[DeviceInfo], ranks: &[u32], wanted: Option<&str>) -> Result<usize, GpuError> {
    let usable: Vec<usize> = (0..infos.len()).filter(|&i| infos[i].has_graphics).collect();
    if usable.is_empty() {
        return Err(GpuError::NoDevice);
    }
    if let Some(w) = wanted {
        let found = match w.parse::<usize>() {
            Ok(i) => usable.iter().copied().find(|&u| infos[u].index == i),
            Err(_) => usable.iter().copied().find(|&u| infos[u].name.to_lowercase().contains(&w.to_lowercase())),
        };
        return found.ok_or_else(|| GpuError::DeviceNotFound {
            wanted: w.into(),
            available: infos.iter().map(|d| format!("[{}] {}", d.index, d.name)).collect::<Vec<_>>().join(", "),
        });
    }
    usable.iter().copied().min_by_key(|&i| (ranks[i], i)).ok_or(GpuError::NoDevice)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn info(index: usize, name: &str, kind: &'static str) -> DeviceInfo {
        DeviceInfo {
            index,
            name: name.into(),
            kind,
            api_version: "1.3.0".into(),
            driver_version: String::new(),
            driver_name: String::new(),
            timestamp_period_ns: 1.0,
            memory_types: vec![],
            has_lazily_allocated: false,
            has_graphics: true,
        }
    }

    #[test]
    fn ranking_prefers_discrete_then_integrated_then_cpu() {
        let infos = [info(0, "llvmpipe", "cpu"), info(1, "Mali-G76", "integrated"), info(2, "H100", "discrete")];
        assert_eq!(choose_device(&infos, &[3, 1, 0], None).ok(), Some(2));
        assert_eq!(choose_device(&infos[..2], &[3, 1], None).ok(), Some(1));
    }

    #[test]
    fn device_override_by_index_or_name() {
        let infos = [info(0, "llvmpipe (LLVM 15)", "cpu"), info(1, "NVIDIA H100", "discrete")];
        assert_eq!(choose_device(&infos, &[3, 0], Some("0")).ok(), Some(0));
        assert_eq!(choose_device(&infos, &[3, 0], Some("LLVMpipe")).ok(), Some(0));
        let err = choose_device(&infos, &[3, 0], Some("mali")).unwrap_err();
        assert!(err.to_string().contains("[1] NVIDIA H100"), "{err}");
    }

    #[test]
    fn no_graphics_queue_is_no_device() {
        let mut d = info(0, "compute-only", "discrete");
        d.has_graphics = false;
        assert!(matches!(choose_device(&[d], &[0], None), Err(GpuError::NoDevice)));
    }
}
