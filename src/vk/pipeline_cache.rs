//! The VkPipelineCache on disk, so the second run of a scene creates its
//! pipelines warm.
//!
//! Why a file per device: a cache is only valid for the driver build that
//! wrote it, so the file is named by the device's pipelineCacheUUID and its
//! header is checked against the device (vendor, device, UUID) before the
//! driver sees it. Drivers are meant to reject foreign data themselves, but
//! a truncated or foreign file is cheaper to ignore here, with a warning,
//! than to trust every driver with. The file lives under
//! `$XDG_CACHE_HOME/refllab` (else `~/.cache/refllab`); with neither set
//! (Android, a bare CI user) the cache stays in memory. Written at context
//! teardown through a temporary file and a rename, so a crash mid-write
//! leaves the old file or none, never half of one.

use std::path::PathBuf;

use ash::vk;

/// The directory for cache files, if the environment names one.
pub fn cache_dir() -> Option<PathBuf> {
    let base = std::env::var_os("XDG_CACHE_HOME")
        .filter(|v| !v.is_empty())
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").filter(|v| !v.is_empty()).map(|h| PathBuf::from(h).join(".cache")))?;
    Some(base.join("refllab"))
}

/// The cache file for a device.
pub fn cache_file(props: &vk::PhysicalDeviceProperties) -> Option<PathBuf> {
    let uuid: String = props.pipeline_cache_uuid.iter().map(|b| format!("{b:02x}")).collect();
    cache_dir().map(|d| d.join(format!("pipelines-{:04x}-{:04x}-{uuid}.bin", props.vendor_id, props.device_id)))
}

/// Why cache data does not belong to this device (None: it does).
pub fn header_mismatch(data: &[u8], props: &vk::PhysicalDeviceProperties) -> Option<String> {
    // VkPipelineCacheHeaderVersionOne: length, version, vendor, device, UUID.
    if data.len() < 32 {
        return Some(format!("{} bytes, shorter than a cache header", data.len()));
    }
    let word = |i: usize| u32::from_le_bytes([data[i], data[i + 1], data[i + 2], data[i + 3]]);
    let (len, version, vendor, device) = (word(0), word(4), word(8), word(12));
    if len < 32 || len as usize > data.len() || version != vk::PipelineCacheHeaderVersion::ONE.as_raw() as u32 {
        return Some(format!("header length {len}, version {version}: not a Vulkan pipeline cache"));
    }
    if vendor != props.vendor_id || device != props.device_id || data[16..32] != props.pipeline_cache_uuid {
        return Some(format!("written by device {vendor:04x}:{device:04x} with another driver build"));
    }
    None
}

/// The initial data for this device's cache: the file's, when it is sound.
pub fn load(props: &vk::PhysicalDeviceProperties) -> Vec<u8> {
    let Some(path) = cache_file(props) else { return Vec::new() };
    let Ok(data) = std::fs::read(&path) else {
        log::info!("pipeline cache: none yet at {} (this run starts cold)", path.display());
        return Vec::new();
    };
    match header_mismatch(&data, props) {
        Some(why) => {
            log::warn!("pipeline cache {} ignored: {why}", path.display());
            Vec::new()
        }
        None => {
            log::info!("pipeline cache: {} bytes from {}", data.len(), path.display());
            data
        }
    }
}

/// Write the cache's data for the next run; failures only warn.
pub fn save(props: &vk::PhysicalDeviceProperties, data: &[u8]) {
    let Some(path) = cache_file(props) else { return };
    let write = || -> std::io::Result<()> {
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir)?;
        }
        let tmp = path.with_extension(format!("tmp{}", std::process::id()));
        std::fs::write(&tmp, data)?;
        std::fs::rename(&tmp, &path)
    };
    match write() {
        Ok(()) => log::info!("pipeline cache: saved {} bytes to {}", data.len(), path.display()),
        Err(e) => log::warn!("pipeline cache not saved to {}: {e}", path.display()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn props() -> vk::PhysicalDeviceProperties {
        let mut p = vk::PhysicalDeviceProperties { vendor_id: 0x10005, device_id: 0x42, ..Default::default() };
        p.pipeline_cache_uuid = [7; 16];
        p
    }

    fn header(p: &vk::PhysicalDeviceProperties) -> Vec<u8> {
        let mut h = Vec::new();
        for w in [32u32, 1, p.vendor_id, p.device_id] {
            h.extend_from_slice(&w.to_le_bytes());
        }
        h.extend_from_slice(&p.pipeline_cache_uuid);
        h.extend_from_slice(b"driver data");
        h
    }

    #[test]
    fn own_header_is_accepted_and_foreign_or_corrupt_ones_are_not() {
        let p = props();
        assert_eq!(header_mismatch(&header(&p), &p), None);
        let mut other = p;
        other.pipeline_cache_uuid[3] = 9;
        assert!(header_mismatch(&header(&other), &p).is_some_and(|w| w.contains("another driver")));
        assert!(header_mismatch(&header(&p)[..20], &p).is_some_and(|w| w.contains("shorter")));
        let mut bad = header(&p);
        bad[4] = 2;
        assert!(header_mismatch(&bad, &p).is_some_and(|w| w.contains("not a Vulkan pipeline cache")));
        assert!(header_mismatch(b"garbage garbage garbage garbage garbage", &p).is_some());
    }

    #[test]
    fn the_file_name_carries_the_device_and_driver_build() {
        let p = props();
        let f = cache_file(&p);
        if let Some(f) = f {
            let name = f.file_name().and_then(|n| n.to_str()).unwrap_or_default().to_string();
            assert!(name.starts_with("pipelines-10005-0042-0707"), "{name}");
            assert!(f.parent().is_some_and(|d| d.ends_with("refllab")));
        }
    }
}
