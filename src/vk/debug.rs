//! Debug-utils messenger, message counters and object names.
//!
//! Why count instead of only logging: `--validate` is a gate. The command
//! exits non-zero if the layer reported any error, or any warning that is not
//! on the allow-list below, so the counts must survive until the end of the
//! run. The callback runs on whatever thread the driver or layer calls from,
//! hence the mutex.
//!
//! Why an allow-list at all: a few best-practices warnings are about choices
//! made on purpose; each entry says why. Matching is on the ID suffix,
//! because layer 1.3.239 prefixes `UNASSIGNED-BestPractices-` and newer
//! layers drop `UNASSIGNED-` or add `Arm-`.

use std::ffi::{CStr, c_void};
use std::sync::Mutex;

use ash::vk;

/// Warnings that `--validate` tolerates, with the reason.
pub const ALLOWED_WARNINGS: &[(&str, &str)] = &[
    (
        "vkCreateInstance-specialuse-extension",
        "VK_EXT_debug_utils is a debugging extension by definition; we enable it for names, labels and this messenger",
    ),
    (
        "vkCreateSampler-different-wrapping-modes",
        "glTF samplers may wrap U and V differently; we keep the file's choice (W always equals U)",
    ),
    ("CreateDevice-API-version-mismatch", "we ask for Vulkan 1.1 (the Mali-G52/G76 baseline) on devices that offer more"),
    (
        "RenderPass-redundant-store",
        "the one-subpass frame clears its output (draws need not cover every pixel) and stores it, as a presented frame \
         must; headless, the same image is the next frame's target, which the check reads as a store nobody used",
    ),
];

/// One message the layer or driver sent.
#[derive(Clone, Debug)]
pub struct DebugMessage {
    pub severity: Severity,
    pub id: String,
    pub text: String,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Severity {
    Info,
    Warning,
    Error,
}

/// What the messenger saw during a run.
#[derive(Debug, Default)]
pub struct DebugLog {
    messages: Mutex<Vec<DebugMessage>>,
}

impl DebugLog {
    fn push(&self, m: DebugMessage) {
        if let Ok(mut v) = self.messages.lock() {
            v.push(m);
        }
    }

    /// Every error and warning so far.
    pub fn messages(&self) -> Vec<DebugMessage> {
        self.messages.lock().map(|v| v.clone()).unwrap_or_default()
    }

    pub fn error_count(&self) -> usize {
        self.messages().iter().filter(|m| m.severity == Severity::Error).count()
    }

    /// Warnings not on [`ALLOWED_WARNINGS`].
    pub fn disallowed_warnings(&self) -> Vec<DebugMessage> {
        self.messages().into_iter().filter(|m| m.severity == Severity::Warning && !is_allowed(&m.id)).collect()
    }
}

/// Whether a warning ID matches an allow-list entry (by suffix).
pub fn is_allowed(id: &str) -> bool {
    ALLOWED_WARNINGS.iter().any(|(suffix, _)| id.ends_with(suffix))
}

/// The messenger's callback. `user_data` is a `*const DebugLog` that outlives
/// the messenger (the context owns both and destroys the messenger first).
pub(super) unsafe extern "system" fn callback(
    severity: vk::DebugUtilsMessageSeverityFlagsEXT,
    _types: vk::DebugUtilsMessageTypeFlagsEXT,
    data: *const vk::DebugUtilsMessengerCallbackDataEXT<'_>,
    user_data: *mut c_void,
) -> vk::Bool32 {
    // SAFETY: the loader passes a valid callback-data pointer for the duration
    // of the call; its strings are NUL-terminated or null, which we check.
    let (id, text) = unsafe {
        let d = &*data;
        let id =
            if d.p_message_id_name.is_null() { String::new() } else { CStr::from_ptr(d.p_message_id_name).to_string_lossy().into_owned() };
        let text = if d.p_message.is_null() { String::new() } else { CStr::from_ptr(d.p_message).to_string_lossy().into_owned() };
        (id, text)
    };
    let sev = if severity.contains(vk::DebugUtilsMessageSeverityFlagsEXT::ERROR) {
        Severity::Error
    } else if severity.contains(vk::DebugUtilsMessageSeverityFlagsEXT::WARNING) {
        Severity::Warning
    } else {
        Severity::Info
    };
    match sev {
        Severity::Error => log::error!("[vulkan] {id}: {text}"),
        Severity::Warning if is_allowed(&id) => log::debug!("[vulkan, allowed] {id}: {text}"),
        Severity::Warning => log::warn!("[vulkan] {id}: {text}"),
        Severity::Info => log::trace!("[vulkan] {id}: {text}"),
    }
    if sev >= Severity::Warning && !user_data.is_null() {
        // SAFETY: user_data is the DebugLog the context registered, alive
        // until after the messenger is destroyed (see the function docs).
        let log = unsafe { &*(user_data as *const DebugLog) };
        log.push(DebugMessage { severity: sev, id, text });
    }
    vk::FALSE
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn allow_list_matches_on_suffix_across_layer_versions() {
        assert!(is_allowed("UNASSIGNED-BestPractices-vkCreateInstance-specialuse-extension"));
        assert!(is_allowed("BestPractices-vkCreateInstance-specialuse-extension"));
        assert!(!is_allowed("UNASSIGNED-BestPractices-vkCmdBeginRenderPass-attachment-needs-readback"));
        assert!(!is_allowed("VUID-vkCmdDraw-None-02699"));
    }

    #[test]
    fn counts_errors_and_disallowed_warnings() {
        let log = DebugLog::default();
        log.push(DebugMessage { severity: Severity::Error, id: "VUID-x".into(), text: "bad".into() });
        log.push(DebugMessage {
            severity: Severity::Warning,
            id: "UNASSIGNED-BestPractices-vkCreateInstance-specialuse-extension".into(),
            text: String::new(),
        });
        log.push(DebugMessage {
            severity: Severity::Warning,
            id: "UNASSIGNED-BestPractices-RenderPass-redundant-store".into(),
            text: String::new(),
        });
        assert_eq!(log.error_count(), 1);
        let w = log.disallowed_warnings();
        assert_eq!(w.len(), 1);
        assert!(w[0].id.ends_with("RenderPass-redundant-store"));
    }
}
