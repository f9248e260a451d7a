//! Every embedded SPIR-V module passes `spirv-val --target-env vulkan1.1`,
//! the baseline we promise (including the build script's input-attachment
//! rewrite of the tone-map shader).

use std::path::Path;
use std::process::Command;

/// `spirv-val --target-env vulkan1.1` on `spirv`, written to `path`.
fn validate(path: &Path, spirv: &[u8]) -> Result<(), String> {
    std::fs::write(path, spirv).expect("write spv");
    let out = Command::new("spirv-val")
        .args(["--target-env", "vulkan1.1"])
        .arg(path)
        .output()
        .expect("spirv-val not found: install spirv-tools (apt-get install spirv-tools)");
    if out.status.success() {
        Ok(())
    } else {
        Err(format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr)))
    }
}

fn words(spirv: &[u8]) -> Vec<u32> {
    spirv.chunks_exact(4).map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect()
}

/// OpCapability InputAttachment: opcode 17, 2 words, capability 40.
const CAP_INPUT_ATTACHMENT: [u32; 2] = [2 << 16 | 17, 40];

#[test]
fn every_module_validates_for_vulkan_1_1() {
    let dir = std::env::temp_dir().join(format!("refllab-spv-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    assert!(!refllab::shaders::ALL.is_empty());
    for m in refllab::shaders::ALL {
        validate(&dir.join(format!("{}.spv", m.name)), m.spirv).unwrap_or_else(|e| panic!("{}: {e}", m.name));
    }
    // The control: the tone-map module without its InputAttachment
    // capability (a rewrite that forgot it) must be rejected.
    let w = words(refllab::shaders::TONEMAP.spirv);
    let at = w.windows(2).position(|p| p == CAP_INPUT_ATTACHMENT).expect("the capability");
    let broken: Vec<u8> = w[..at].iter().chain(&w[at + 2..]).flat_map(|v| v.to_le_bytes()).collect();
    let err = validate(&dir.join("tonemap-broken.spv"), &broken).expect_err("a module missing a capability it uses must fail");
    assert!(err.contains("InputAttachment"), "{err}");
    let _ = std::fs::remove_dir_all(dir);
}

/// Whether a module declares the InputAttachment capability and an
/// OpTypeImage with Dim SubpassData (6).
fn reads_a_subpass_input(spirv: &[u8]) -> bool {
    let words = words(spirv);
    let has_cap = words.windows(2).any(|w| w == CAP_INPUT_ATTACHMENT);
    let has_subpass_image = words.windows(4).any(|w| w[0] & 0xffff == 25 && w[0] >> 16 == 9 && w[3] == 6);
    has_cap && has_subpass_image
}

#[test]
fn tonemap_reads_its_input_as_a_subpass_input() {
    assert!(reads_a_subpass_input(refllab::shaders::TONEMAP.spirv), "tonemap.wgsl was not rewritten to a subpass input");
    // The control: any other module (none is rewritten) fails the same check.
    let other = refllab::shaders::ALL.iter().find(|m| m.name != refllab::shaders::TONEMAP.name).expect("another module");
    assert!(!reads_a_subpass_input(other.spirv), "{} does not read a subpass input", other.name);
}
