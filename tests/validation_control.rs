//! Positive control for `--validate`: prove the best-practices and Arm checks
//! are really on by provoking one of Arm's warnings on purpose. Without this,
//! "0 warnings" could only mean the checks were off (the layer silently
//! ignores a VK_LAYER_ENABLES list with the wrong separator).
//!
//! This file holds a single test because it sets an environment variable
//! before creating the instance, which is only sound while no other thread
//! of this process reads the environment.

use refllab::vk::{Context, ContextOptions};

#[test]
fn arm_lod_clamping_warning_fires_for_a_clamped_sampler() {
    let xdg = std::env::temp_dir().join(format!("refllab-xdg-{}", std::process::id()));
    let _ = std::fs::create_dir_all(&xdg);
    // SAFETY: this is the only test in this binary, so no other thread reads
    // the environment while it is changed (the harness's main thread waits).
    unsafe {
        std::env::set_var("XDG_RUNTIME_DIR", &xdg);
        std::env::set_var(
            "VK_LAYER_ENABLES",
            "VK_VALIDATION_FEATURE_ENABLE_BEST_PRACTICES_EXT:VALIDATION_CHECK_ENABLE_VENDOR_SPECIFIC_ARM",
        );
    }
    let ctx = Context::new(&ContextOptions { validation: true, ..ContextOptions::default() }).expect("context with validation");
    assert!(ctx.debug_log().disallowed_warnings().is_empty(), "clean before the provocation: {:?}", ctx.debug_log().messages());
    ctx.provoke_lod_clamping_warning().expect("create the bad sampler");
    let warnings = ctx.debug_log().disallowed_warnings();
    assert!(
        warnings.iter().any(|m| m.id.ends_with("vkCreateSampler-lod-clamping") && m.text.contains("[Arm]")),
        "Arm's lod-clamping check did not fire; got {warnings:?}"
    );
}
