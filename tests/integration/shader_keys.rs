//! Per-draw shader keys against the materials they are chosen for: for every
//! draw of the test scenes and the Khronos models, in every pass setup, the
//! key names exactly the material's textures, and the compiled SPIR-V binds
//! a texture in the material set only where the material has one. The
//! bindings are read from the SPIR-V itself (its decorations), not from the
//! key, so a key that lied about its module would fail here.

use std::collections::BTreeSet;
use std::path::Path;

use refllab::passes::forward::{MeshVariant, ReflectionMode, draw_list, has_vertex_colors, shader_key};
use refllab::passes::keys::{self, Reflect, ShaderKey, Slot};
use refllab::shaders::mesh_module;

const OP_DECORATE: u32 = 71;
const DEC_BINDING: u32 = 33;
const DEC_DESCRIPTOR_SET: u32 = 34;

/// A module's words, little-endian.
fn words(spirv: &[u8]) -> Vec<u32> {
    spirv.chunks_exact(4).map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect()
}

/// (opcode, operands) of every instruction after the header.
fn instructions(w: &[u32]) -> Vec<(u32, &[u32])> {
    let mut insts = Vec::new();
    let mut at = 5;
    while at < w.len() {
        let (n, op) = ((w[at] >> 16) as usize, w[at] & 0xffff);
        assert!(n > 0, "malformed SPIR-V");
        insts.push((op, &w[at + 1..at + n]));
        at += n;
    }
    insts
}

/// (set, binding) of every decorated resource variable in a module.
fn bindings(spirv: &[u8]) -> BTreeSet<(u32, u32)> {
    let w = words(spirv);
    let (mut sets, mut binds) = (Vec::new(), Vec::new());
    let mut at = 5;
    while at < w.len() {
        let (n, op) = ((w[at] >> 16) as usize, w[at] & 0xffff);
        assert!(n > 0, "malformed SPIR-V");
        if op == OP_DECORATE && n == 4 {
            match w[at + 2] {
                DEC_DESCRIPTOR_SET => sets.push((w[at + 1], w[at + 3])),
                DEC_BINDING => binds.push((w[at + 1], w[at + 3])),
                _ => {}
            }
        }
        at += n;
    }
    sets.iter().filter_map(|&(id, set)| binds.iter().find(|b| b.0 == id).map(|b| (set, b.1))).collect()
}

fn pass_setups() -> Vec<MeshVariant> {
    let debug = |two_probes, debug_second_probe| MeshVariant {
        reflections: ReflectionMode::Local,
        two_probes,
        debug_directions: true,
        debug_second_probe,
        multiview: false,
        bake: false,
        flat_constants: false,
        tonemapped: false,
        encodes_srgb: false,
        lights: 1,
        light_kinds: 0,
    };
    let mut v = vec![debug(false, false), debug(true, false), debug(true, true)];
    for reflections in [ReflectionMode::Off, ReflectionMode::Infinite, ReflectionMode::Local] {
        for two_probes in [false, true] {
            for tonemapped in [false, true] {
                for (bake, flat_constants) in [(false, false), (false, true), (true, true)] {
                    v.push(MeshVariant {
                        reflections,
                        two_probes,
                        debug_directions: false,
                        debug_second_probe: false,
                        multiview: false,
                        bake,
                        flat_constants,
                        tonemapped,
                        encodes_srgb: false,
                        lights: 1,
                        light_kinds: 0,
                    });
                }
            }
            // The bake reflects only locally (keys::ShaderKey::allowed).
            if reflections != ReflectionMode::Infinite {
                v.push(MeshVariant {
                    reflections,
                    two_probes,
                    debug_directions: false,
                    debug_second_probe: false,
                    multiview: true,
                    bake: true,
                    flat_constants: false,
                    tonemapped: false,
                    encodes_srgb: false,
                    lights: 1,
                    light_kinds: 0,
                });
            }
        }
    }
    v
}

fn scenes() -> Vec<(String, refllab::scene::Scene)> {
    let repo = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut out = vec![("built-in room".to_string(), refllab::load_scene(None).expect("room"))];
    for dir in ["tests/data/khronos", "tests/data"] {
        let mut files: Vec<_> = std::fs::read_dir(repo.join(dir))
            .expect("test data")
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "gltf"))
            .collect();
        files.sort();
        for f in files {
            let s = refllab::load_scene(Some(&f)).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
            out.push((f.display().to_string(), s));
        }
    }
    out
}

#[test]
fn every_draw_gets_the_module_its_material_needs() {
    let mut checked = 0;
    let mut seen_slots = BTreeSet::new();
    let mut seen_colours = false;
    for (name, scene) in scenes() {
        for d in draw_list(&scene, 0.0, &|_, _| false) {
            let m = &scene.materials[d.material];
            let has = [
                (Slot::BaseColor, m.base_color_texture.is_some()),
                (Slot::MetalRough, m.metallic_roughness_texture.is_some()),
                (Slot::Normal, m.normal_texture.is_some()),
                (Slot::Occlusion, m.occlusion_texture.is_some()),
                (Slot::Emissive, m.emissive_texture.is_some()),
            ];
            let coloured = has_vertex_colors(&scene.meshes[d.mesh]);
            seen_colours |= coloured;
            assert_eq!(d.key.vertex_colors, coloured, "{name}: {}", m.name);
            for contained in [false, true] {
                let key = refllab::passes::forward::PipelineKey { contained, ..d.key };
                for setup in pass_setups() {
                    let sk = shader_key(&key, &setup);
                    let spv = mesh_module(&sk).unwrap_or_else(|| panic!("{name}: no module {}", sk.name()));
                    assert_eq!(spv.name, sk.name());
                    let b = bindings(spv.spirv);
                    for (slot, present) in has {
                        seen_slots.extend(present.then_some(slot as u8));
                        // A direction debug module shades only the normal.
                        let present = present && (!setup.debug_directions || slot == Slot::Normal);
                        assert_eq!(sk.has(slot), present, "{name}: {} key {}", m.name, sk.name());
                        assert_eq!(b.contains(&(1, slot.binding())), present, "{name}: {} in {}: {b:?}", m.name, spv.name);
                        assert_eq!(b.contains(&(1, slot.binding() + 1)), present, "{name}: sampler in {}", spv.name);
                    }
                    // Probe bindings exactly when the pass reflects.
                    assert_eq!(b.contains(&(2, 1)), setup.reflections != ReflectionMode::Off, "{}", spv.name);
                    checked += 1;
                }
            }
        }
    }
    // The scenes must exercise textured and untextured materials and colours,
    // or the assertions above prove little.
    assert!(seen_slots.len() >= 3, "texture slots seen: {seen_slots:?}");
    assert!(seen_colours, "no scene with vertex colours");
    assert!(checked > 500, "{checked}");
}

#[test]
fn the_binding_scan_sees_every_texture_of_a_fully_textured_module() {
    // Positive control for `bindings`: all five slots present and found.
    let k = ShaderKey {
        textures: 31,
        vertex_colors: true,
        alpha: 0,
        reflect: Reflect::Local,
        multiview: false,
        debug_direction: false,
        debug_second: false,
        tonemapped: false,
        planar: false,
        dyn_cube: false,
        flat_constants: false,
    };
    let b = bindings(mesh_module(&k).expect("module").spirv);
    for s in Slot::ALL {
        assert!(b.contains(&(1, s.binding())), "{s:?}: {b:?}");
    }
    let bare = bindings(mesh_module(&ShaderKey { textures: 0, ..k }).expect("module").spirv);
    assert_eq!(bare.iter().filter(|(set, _)| *set == 1).count(), 1, "only the material uniform: {bare:?}");
}

#[test]
fn every_canonical_allowed_key_was_compiled_and_the_count_is_bounded() {
    let all = keys::all();
    assert_eq!(all.len(), refllab::shaders::MESH_KEYS.len());
    for (k, (code, spv)) in all.iter().zip(refllab::shaders::MESH_KEYS) {
        assert_eq!((k.code(), k.name().as_str()), (*code, spv.name));
        assert_eq!(k.canonical(), *k);
    }
    // A debug-direction key canonicalises away what it cannot show.
    let dbg = ShaderKey {
        textures: 31,
        vertex_colors: true,
        alpha: 1,
        reflect: Reflect::Local,
        multiview: false,
        debug_direction: true,
        debug_second: false,
        tonemapped: true,
        planar: true,
        dyn_cube: false,
        flat_constants: false,
    };
    assert!(!dbg.canonical().planar, "a direction debug module has no reflection colour to combine");
    assert_eq!(dbg.canonical().textures, 1 << Slot::Normal as u8);
    assert!(all.contains(&dbg.canonical()));
    // The planar bit adds 512 keys (opaque and masked, local and contained,
    // main pass only) to the 2182 without either, and the dynamic-cube bit
    // (never with planar) 512 more; the flat-constants bit doubles every key
    // but the multiview bake's and the direction debug's.
    assert!(all.len() < 6000, "{} modules", all.len());
    let uniform: Vec<_> = all.iter().filter(|k| !k.flat_constants).collect();
    assert_eq!(uniform.len(), 3208);
    assert_eq!(uniform.iter().filter(|k| k.planar).count(), 512);
    assert_eq!(uniform.iter().filter(|k| k.dyn_cube).count(), 512);
    assert_eq!(all.iter().filter(|k| k.flat_constants).count(), uniform.iter().filter(|k| !k.multiview && !k.debug_direction).count());
    assert!(!all.iter().any(|k| k.planar && k.dyn_cube));
}

#[test]
fn only_planar_modules_bind_the_planar_image() {
    let k = ShaderKey {
        textures: 1,
        vertex_colors: false,
        alpha: 0,
        reflect: Reflect::Contained,
        multiview: false,
        debug_direction: false,
        debug_second: false,
        tonemapped: true,
        planar: true,
        dyn_cube: false,
        flat_constants: false,
    };
    let with = bindings(mesh_module(&k).expect("planar module").spirv);
    assert!(with.contains(&(3, 0)) && with.contains(&(3, 1)), "{with:?}");
    // The control: the same key without the bit has no set 3 at all.
    let without = bindings(mesh_module(&ShaderKey { planar: false, ..k }).expect("module").spirv);
    assert!(without.iter().all(|(set, _)| *set != 3), "{without:?}");
    // Where it cannot change the output the bit is dropped, so no such module exists.
    for other in [ShaderKey { reflect: Reflect::Infinite, ..k }, ShaderKey { multiview: true, ..k }, ShaderKey { alpha: 2, ..k }] {
        assert!(!other.canonical().planar, "{other:?}");
    }
}

#[test]
fn only_dynamic_cube_modules_bind_the_dynamic_cube() {
    let k = ShaderKey {
        textures: 0,
        vertex_colors: false,
        alpha: 0,
        reflect: Reflect::Local,
        multiview: false,
        debug_direction: false,
        debug_second: false,
        tonemapped: true,
        planar: false,
        dyn_cube: true,
        flat_constants: false,
    };
    let with = bindings(mesh_module(&k).expect("dynamic cube module").spirv);
    assert!(with.contains(&(3, 2)) && with.contains(&(3, 3)), "{with:?}");
    assert!(!with.contains(&(3, 0)), "no planar image in a cube module: {with:?}");
    // The control: the same key without the bit has no set 3 at all.
    let without = bindings(mesh_module(&ShaderKey { dyn_cube: false, ..k }).expect("module").spirv);
    assert!(without.iter().all(|(set, _)| *set != 3), "{without:?}");
    for other in [ShaderKey { reflect: Reflect::Local2, ..k }, ShaderKey { multiview: true, ..k }, ShaderKey { planar: true, ..k }] {
        assert!(!other.canonical().dyn_cube, "{other:?}");
    }
}

/// The result id of the one OpSpecConstant decorated SpecId `spec_id` in a
/// module's instructions (opcode, operands), after checking its default and
/// that build.rs left no OpConstant holding its marker.
fn spec_constant(insts: &[(u32, &[u32])], module: &str, spec_id: u32, default: u32, marker: u32) -> u32 {
    const OP_SPEC_CONSTANT: u32 = 50;
    const OP_CONSTANT: u32 = 43;
    const DEC_SPEC_ID: u32 = 1;
    let ids: Vec<u32> = insts
        .iter()
        .filter(|(op, a)| *op == OP_DECORATE && a.len() == 3 && a[1] == DEC_SPEC_ID && a[2] == spec_id)
        .map(|(_, a)| a[0])
        .collect();
    assert_eq!(ids.len(), 1, "{module}: SpecId {spec_id} decorations");
    let id = ids[0];
    assert!(
        insts.iter().any(|(op, a)| *op == OP_SPEC_CONSTANT && a.len() == 3 && a[1] == id && a[2] == default),
        "{module}: no OpSpecConstant {id} = {default}"
    );
    assert!(!insts.iter().any(|(op, a)| *op == OP_CONSTANT && a.len() == 3 && a[2] == marker), "{module}: the marker {marker:#x} survived");
    id
}

#[test]
fn every_mesh_module_specializes_the_light_count_kinds_bake_view_and_output_encoding() {
    // build.rs rewrites LIGHT_COUNT's marker constant into OpSpecConstant
    // SpecId 0 (default 1); the loop's bound compares against it. LIGHT_KINDS
    // is SpecId 1 (default 0, all directional), shifted by the loop index
    // where the loop branches on a light's kind. The control is each marker
    // itself: no module may still hold it.
    const OP_ULESS_THAN: u32 = 176;
    const OP_SHIFT_RIGHT_LOGICAL: u32 = 194;
    for (_, m) in refllab::shaders::MESH_KEYS {
        let w = words(m.spirv);
        let insts = instructions(&w);
        let count = spec_constant(&insts, m.name, 0, 1, 0x4C43_0000);
        assert!(
            insts.iter().any(|(op, a)| *op == OP_ULESS_THAN && a.len() == 4 && a[3] == count),
            "{}: no loop bound reads the light count",
            m.name
        );
        let kinds = spec_constant(&insts, m.name, 1, 0, 0x4C4B_0000);
        assert!(
            insts.iter().any(|(op, a)| *op == OP_SHIFT_RIGHT_LOGICAL && a.len() == 4 && a[2] == kinds),
            "{}: no branch reads the light kinds",
            m.name
        );
        // BAKE_VIEW (SpecId 2, default 0) gates the bake's opening test.
        let bake = spec_constant(&insts, m.name, 2, 0, 0x4256_0000);
        assert!(
            insts.iter().any(|(op, a)| *op == OP_SHIFT_RIGHT_LOGICAL && a.len() == 4 && a[2] == bake),
            "{}: no branch reads BAKE_VIEW",
            m.name
        );
        // SRGB_ENCODE (SpecId 3, default 0) gates the output's sRGB curve,
        // which only a tone-mapped module has; the rest hold neither the
        // decoration nor the marker.
        let tonemapped = m.name.split('_').any(|t| t == "tm");
        if tonemapped {
            let encode = spec_constant(&insts, m.name, 3, 0, 0x5345_0000);
            assert!(
                insts.iter().any(|(op, a)| *op == OP_SHIFT_RIGHT_LOGICAL && a.len() == 4 && a[2] == encode),
                "{}: no branch reads SRGB_ENCODE",
                m.name
            );
        } else {
            assert!(!insts.iter().any(|(op, a)| *op == OP_DECORATE && a.len() == 3 && a[1] == 1 && a[2] == 3), "{}: SpecId 3", m.name);
        }
    }
}

/// What a module's `fs_main` reaches of the uniform blocks and push
/// constants, through its whole call graph: (set, binding) of each uniform
/// block it accesses with the distinct constant index paths it uses, and
/// whether it touches the push constants; also the highest input location.
struct FragmentReads {
    blocks: std::collections::BTreeMap<(u32, u32), BTreeSet<Vec<u32>>>,
    push_constants: bool,
    max_input_location: u32,
}

fn fragment_reads(spirv: &[u8]) -> FragmentReads {
    const OP_ENTRY_POINT: u32 = 15;
    const OP_CONSTANT: u32 = 43;
    const OP_FUNCTION: u32 = 54;
    const OP_FUNCTION_END: u32 = 56;
    const OP_FUNCTION_CALL: u32 = 57;
    const OP_VARIABLE: u32 = 59;
    const OP_ACCESS_CHAIN: u32 = 65;
    const OP_LOAD: u32 = 61;
    const DEC_LOCATION: u32 = 30;
    const EXEC_FRAGMENT: u32 = 4;
    const SC_INPUT: u32 = 1;
    const SC_UNIFORM: u32 = 2;
    const SC_PUSH_CONSTANT: u32 = 9;
    let w = words(spirv);
    let insts = instructions(&w);
    let mut storage = std::collections::HashMap::new();
    let mut constants = std::collections::HashMap::new();
    let mut locations = std::collections::HashMap::new();
    let mut functions: std::collections::HashMap<u32, Vec<(u32, &[u32])>> = std::collections::HashMap::new();
    let (mut entry, mut current) = (None, None);
    for &(op, a) in &insts {
        match op {
            OP_ENTRY_POINT if a[0] == EXEC_FRAGMENT => entry = Some(a[1]),
            OP_CONSTANT if a.len() == 3 => {
                constants.insert(a[1], a[2]);
            }
            OP_VARIABLE if current.is_none() => {
                storage.insert(a[1], a[2]);
            }
            OP_DECORATE if a.len() == 3 && a[1] == DEC_LOCATION => {
                locations.insert(a[0], a[2]);
            }
            OP_FUNCTION => current = Some(a[1]),
            OP_FUNCTION_END => current = None,
            _ => {
                if let Some(f) = current {
                    functions.entry(f).or_default().push((op, a));
                }
            }
        }
    }
    let binding_of = |id: u32| {
        let find =
            |dec: u32| insts.iter().find(|(op, a)| *op == OP_DECORATE && a.len() == 3 && a[0] == id && a[1] == dec).map(|(_, a)| a[2]);
        (find(DEC_DESCRIPTOR_SET).unwrap_or(u32::MAX), find(DEC_BINDING).unwrap_or(u32::MAX))
    };
    let mut reads = FragmentReads { blocks: Default::default(), push_constants: false, max_input_location: 0 };
    let (mut todo, mut seen) = (vec![entry.expect("a fragment entry point")], BTreeSet::new());
    while let Some(f) = todo.pop() {
        if !seen.insert(f) {
            continue;
        }
        // Pointers derived from a variable by access chains (naga chains a
        // block's wrapper member first), so a load is traced to its root.
        let mut derived: std::collections::HashMap<u32, (u32, Vec<u32>)> = std::collections::HashMap::new();
        for &(op, a) in functions.get(&f).map(Vec::as_slice).unwrap_or(&[]) {
            match op {
                OP_FUNCTION_CALL => todo.push(a[2]),
                OP_ACCESS_CHAIN => {
                    let (root, mut path) = derived.get(&a[2]).cloned().unwrap_or((a[2], Vec::new()));
                    path.extend(a[3..].iter().map(|i| *constants.get(i).unwrap_or(&u32::MAX)));
                    derived.insert(a[1], (root, path));
                }
                OP_LOAD => {
                    let (root, path) = derived.get(&a[2]).cloned().unwrap_or((a[2], Vec::new()));
                    match storage.get(&root) {
                        Some(&SC_UNIFORM) => {
                            reads.blocks.entry(binding_of(root)).or_default().insert(path);
                        }
                        Some(&SC_PUSH_CONSTANT) => reads.push_constants = true,
                        Some(&SC_INPUT) => reads.max_input_location = reads.max_input_location.max(*locations.get(&root).unwrap_or(&0)),
                        _ => {}
                    }
                }
                _ => {}
            }
        }
    }
    reads
}

#[test]
fn flat_constant_modules_read_no_uniform_in_the_fragment_stage() {
    // The flat path's claim, read from the SPIR-V: with every feature that
    // reads constants (two probes, a normal map, occlusion, emissive), the
    // fragment stage reaches no material or probe block and no push
    // constant, and of the frame block only the bake box (behind BAKE_VIEW,
    // folded away outside the bake). The control is the same key on the
    // uniform path, which reads all of them.
    let k = ShaderKey {
        textures: 1 << Slot::BaseColor as u8 | 1 << Slot::Normal as u8 | 1 << Slot::Occlusion as u8 | 1 << Slot::Emissive as u8,
        vertex_colors: false,
        alpha: 1,
        reflect: Reflect::Local2,
        multiview: false,
        debug_direction: false,
        debug_second: false,
        tonemapped: true,
        planar: false,
        dyn_cube: false,
        flat_constants: true,
    };
    let flat = fragment_reads(mesh_module(&k).expect("flat module").spirv);
    assert!(!flat.push_constants, "the flat module reads push constants");
    let frame_paths: Vec<_> = flat.blocks.get(&(0, 0)).into_iter().flatten().collect();
    assert_eq!(flat.blocks.keys().copied().collect::<Vec<_>>(), vec![(0, 0)], "{:?}", flat.blocks);
    assert_eq!(frame_paths.len(), 2, "the bake box's two members only: {frame_paths:?}");
    assert_eq!(flat.max_input_location + 1, refllab::vk::FLAT_CONSTANT_LOCATIONS, "the device check's location count");
    let uniform = fragment_reads(mesh_module(&ShaderKey { flat_constants: false, ..k }).expect("uniform module").spirv);
    assert!(uniform.push_constants, "control: the uniform module reads the pushed LODs");
    for block in [(0, 0), (1, 0), (2, 0)] {
        assert!(uniform.blocks.contains_key(&block), "control: {block:?} not read: {:?}", uniform.blocks);
    }
    assert!(uniform.blocks[&(0, 0)].len() > 4, "control: {:?}", uniform.blocks[&(0, 0)]);
    assert!(uniform.max_input_location < 5, "{}", uniform.max_input_location);
}
