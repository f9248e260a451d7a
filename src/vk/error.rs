//! Typed errors of the Vulkan backend.
//!
//! Each Vulkan call site maps its `vk::Result` through [`check`] with the
//! name of the call and what it was for, so a failure says which object
//! could not be made. Device loss and memory exhaustion get their own
//! variants because the CLI reports them differently (the last pass, the
//! allocation that failed).

use ash::vk;

#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    #[error(
        "no Vulkan loader: could not open {looked_for} ({reason}). Install the loader and a driver, e.g. on Debian/Ubuntu: `apt-get install libvulkan1 mesa-vulkan-drivers` (lavapipe, a CPU Vulkan driver)"
    )]
    NoLoader { looked_for: &'static str, reason: String },
    #[error(
        "no Vulkan device: the loader found no physical device with a graphics queue. Install a driver, e.g. `apt-get install mesa-vulkan-drivers` for lavapipe, or check VK_DRIVER_FILES / VK_ICD_FILENAMES"
    )]
    NoDevice,
    #[error("no Vulkan device matches --device {wanted:?}; available: {available}")]
    DeviceNotFound { wanted: String, available: String },
    #[error("VK_LAYER_KHRONOS_validation is not installed (needed by --validate): `apt-get install vulkan-validationlayers`")]
    NoValidationLayer,
    #[error("the device was lost (VK_ERROR_DEVICE_LOST) after submitting {last_pass}")]
    DeviceLost { last_pass: String },
    #[error("out of {which} memory while allocating {what}")]
    OutOfMemory { which: &'static str, what: String },
    #[error("{call} failed for {what}: {result}")]
    Vk { call: &'static str, what: String, result: vk::Result },
    #[error("frame graph: {0}")]
    Graph(#[from] crate::passes::graph::GraphError),
    #[error("{0}")]
    Unsupported(String),
}

impl GpuError {
    /// Map a failed call. OOM results become [`GpuError::OutOfMemory`] naming `what`.
    pub fn from_vk(call: &'static str, what: impl Into<String>, result: vk::Result) -> Self {
        let what = what.into();
        match result {
            vk::Result::ERROR_OUT_OF_DEVICE_MEMORY => GpuError::OutOfMemory { which: "device", what },
            vk::Result::ERROR_OUT_OF_HOST_MEMORY => GpuError::OutOfMemory { which: "host", what },
            vk::Result::ERROR_DEVICE_LOST => GpuError::DeviceLost { last_pass: what },
            result => GpuError::Vk { call, what, result },
        }
    }
}

/// `result.map_err(...)` with the call's name and purpose.
pub(crate) trait Check<T> {
    fn check(self, call: &'static str, what: impl FnOnce() -> String) -> Result<T, GpuError>;
}

impl<T> Check<T> for Result<T, vk::Result> {
    fn check(self, call: &'static str, what: impl FnOnce() -> String) -> Result<T, GpuError> {
        self.map_err(|r| GpuError::from_vk(call, what(), r))
    }
}

impl From<gpu_allocator::AllocationError> for GpuError {
    fn from(e: gpu_allocator::AllocationError) -> Self {
        match e {
            gpu_allocator::AllocationError::OutOfMemory => GpuError::OutOfMemory { which: "device", what: "an allocator block".into() },
            other => GpuError::Unsupported(format!("memory allocator: {other}")),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn oom_and_device_lost_name_what_failed() {
        let e = GpuError::from_vk("vkAllocateMemory", "vertex buffer (3 MiB)", vk::Result::ERROR_OUT_OF_DEVICE_MEMORY);
        assert_eq!(e.to_string(), "out of device memory while allocating vertex buffer (3 MiB)");
        let e = GpuError::from_vk("vkQueueSubmit", "forward pass", vk::Result::ERROR_DEVICE_LOST);
        assert!(matches!(e, GpuError::DeviceLost { ref last_pass } if last_pass == "forward pass"));
        let e = GpuError::from_vk("vkCreateImage", "hdr", vk::Result::ERROR_FORMAT_NOT_SUPPORTED);
        assert!(e.to_string().contains("vkCreateImage failed for hdr"));
    }
}
