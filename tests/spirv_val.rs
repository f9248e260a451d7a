//! Every embedded SPIR-V module passes `spirv-val --target-env vulkan1.1`,
//! the baseline we promise (including the build script's input-attachment
//! rewrite of the tone-map shader).

use std::process::Command;

#[test]
fn every_module_validates_for_vulkan_1_1() {
    let dir = std::env::temp_dir().join(format!("refllab-spv-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    assert!(!refllab::shaders::ALL.is_empty());
    for m in refllab::shaders::ALL {
        let path = dir.join(format!("{}.spv", m.name));
        std::fs::write(&path, m.spirv).expect("write spv");
        let out = Command::new("spirv-val")
            .args(["--target-env", "vulkan1.1"])
            .arg(&path)
            .output()
            .expect("spirv-val not found: install spirv-tools (apt-get install spirv-tools)");
        assert!(out.status.success(), "{}: {}{}", m.name, String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    }
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn tonemap_reads_its_input_as_a_subpass_input() {
    let m = refllab::shaders::TONEMAP;
    let words: Vec<u32> = m.spirv.chunks_exact(4).map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect();
    // OpCapability InputAttachment (17, 40) and OpTypeImage with Dim SubpassData (6).
    let has_cap = words.windows(2).any(|w| w[0] == (2 << 16 | 17) && w[1] == 40);
    let has_subpass_image = words.windows(4).any(|w| w[0] & 0xffff == 25 && w[0] >> 16 == 9 && w[3] == 6);
    assert!(has_cap && has_subpass_image, "tonemap.wgsl was not rewritten to a subpass input");
}
