//! The two-probe shader variant on the GPU against the CPU twins: each
//! probe's box-projected lookup direction and its blend weight, pixel by
//! pixel, with the debug output that writes one probe's direction scaled to
//! length 1 + its weight (`mesh_opaque_local2_dir`, `_dir_b` for the second).

use glam::{DVec3, Mat4, Vec2, Vec3, Vec4Swizzles};
use refllab::passes::forward::ReflectionMode;
use refllab::reflect::probe::{probe_blend_weights, probe_pairs, probe_weights};
use refllab::reflect::{Probe, box_project};
use refllab::render::RenderSettings;
use refllab::scene::{Aabb, Camera, Instance, Material, Projection, Scene, shapes};
use refllab::vk::{Context, ContextOptions, ForwardRenderer};

const W: u32 = 64;
const H: u32 = 48;

/// A 4 × 4 mirror floor at y = 0 under a camera, and two probes.
fn floor_scene(a: Aabb, b: Aabb) -> Scene {
    let mut s = refllab::load_scene(None).expect("room");
    s.materials = vec![Material { metallic_factor: 1.0, roughness_factor: 0.0, ..Material::default() }];
    s.textures.clear();
    s.images.clear();
    s.meshes = vec![shapes::quad("floor", Vec3::ZERO, Vec3::X * 4.0, Vec3::NEG_Z * 4.0, Vec2::ONE, 0)];
    s.instances = vec![Instance { mesh: 0, world: Mat4::IDENTITY, mirrored: false, motion: None, node: "floor".into() }];
    let eye = Vec3::new(0.3, 1.5, 3.0);
    s.camera = Camera {
        name: "test".into(),
        view: Mat4::look_at_rh(eye, Vec3::new(0.0, 0.0, -1.0), Vec3::Y),
        projection: Projection::Perspective { yfov: 1.0, aspect: None, znear: 0.05, zfar: None },
    };
    let probe = |n: &str, b: Aabb| Probe::new(Some(format!("/nodes/{n}")), b.center(), b, Some(16));
    s.probes = vec![probe("a", a), probe("b", b)];
    s
}

/// Per covered pixel: (GPU direction, GPU weight, floor point relative to
/// the shading origin, reflected ray), for one probe of the pair.
type Lookup = (Vec3, f32, Vec3, Vec3);

/// The lookups of one probe of the pair, and the mesh modules that ran.
fn gpu_lookups(scene: &Scene, second: bool) -> (Vec<Lookup>, Vec<&'static str>) {
    let ctx = Context::new(&ContextOptions::default()).expect("lavapipe: apt-get install mesa-vulkan-drivers");
    let settings = RenderSettings {
        width: W,
        height: H,
        hdr_readback: true,
        debug_directions: true,
        debug_second_probe: second,
        reflections: ReflectionMode::Local,
        probe_size: 16,
        bake_bounces: 0,
        ..RenderSettings::default()
    };
    let mut r = ForwardRenderer::new(&ctx, scene, &settings).expect("renderer");
    let modules = r.mesh_modules().into_iter().collect();
    let out = r.render(scene).expect("render");
    assert_eq!(out.non_finite_count(), Some(0), "non-finite lookups");
    let hdr = out.hdr_rgb.expect("directions");
    let inv = (scene.camera.proj_matrix(W as f32 / H as f32).as_dmat4() * scene.camera.view.as_dmat4()).inverse();
    let eye = scene.camera.view.as_dmat4().inverse().w_axis.xyz();
    let origin = scene.shading_origin().as_dvec3();
    let mut px = Vec::new();
    for y in 0..H {
        for x in 0..W {
            let v = Vec3::from(hdr[(y * W + x) as usize]);
            if v == Vec3::ZERO {
                continue;
            }
            let ndc = DVec3::new((x as f64 + 0.5) / W as f64 * 2.0 - 1.0, 1.0 - (y as f64 + 0.5) / H as f64 * 2.0, 0.5);
            let far = inv * ndc.extend(1.0);
            let dir = (far.xyz() / far.w - eye).normalize();
            let p = eye + dir * (-eye.y / dir.y);
            let r = (dir - 2.0 * dir.dot(DVec3::Y) * DVec3::Y).as_vec3();
            px.push((v.normalize(), v.length() - 1.0, (p - origin).as_vec3(), r));
        }
    }
    (px, modules)
}

struct Fit {
    covered: usize,
    worst_angle: f32,
    median_angle: f32,
    worst_weight: f32,
}

/// The GPU's lookups for the pair's `slot` (0 first, 1 second) against
/// the CPU twin of probe `twin`.
fn fit(scene: &Scene, lookups: &[Lookup], pair: (usize, usize), slot: usize, twin: usize) -> Fit {
    let origin = scene.shading_origin().as_dvec3();
    let rel = |v: Vec3| (v.as_dvec3() - origin).as_vec3();
    let probes = &scene.probes;
    let (mut angles, mut worst_weight) = (Vec::new(), 0f32);
    for &(dir, weight, p, r) in lookups {
        let probe = &probes[twin];
        let cpu = box_project(p, r, rel(probe.bounds.min), rel(probe.bounds.max), rel(probe.capture));
        angles.push(dir.dot(cpu.normalize()).clamp(-1.0, 1.0).acos());
        let world = (p.as_dvec3() + origin).as_vec3();
        let f = |i: usize| probes[i].influence(world);
        let w = probe_blend_weights(f(pair.0), f(pair.1));
        let want = if twin == [pair.0, pair.1][slot] { w[slot] } else { w[1 - slot] };
        worst_weight = worst_weight.max((weight - want).abs());
        // The layered composite is what the CPU's per-point rule says too.
        let pw = probe_weights(world, probes);
        let by_index = |i: usize| pw.probes.iter().filter(|(j, _)| *j == i).map(|(_, w)| *w).sum::<f32>();
        assert!((by_index(pair.0) - w[0]).abs() < 1e-5 && (by_index(pair.1) - w[1]).abs() < 1e-5, "pair order against probe_weights");
    }
    angles.sort_by(f32::total_cmp);
    Fit {
        covered: lookups.len(),
        worst_angle: angles.last().copied().unwrap_or(0.0),
        median_angle: angles.get(angles.len() / 2).copied().unwrap_or(0.0),
        worst_weight,
    }
}

fn check(name: &str, scene: &Scene, want_pair: (usize, usize)) {
    let pair = probe_pairs(scene, &scene.probes)[0];
    assert_eq!(pair, want_pair, "{name}: the floor's probe pair, most specific first");
    for (slot, module) in [(0, "mesh_opaque_local2_dir"), (1, "mesh_opaque_local2_dir_b")] {
        let (lookups, modules) = gpu_lookups(scene, slot == 1);
        assert_eq!(modules, vec![module], "{name}: which variant ran");
        let own = [pair.0, pair.1][slot];
        let f = fit(scene, &lookups, pair, slot, own);
        eprintln!(
            "{name} slot {slot}: {} px, worst angle {:.2e} rad, median {:.2e}, worst weight error {:.2e}",
            f.covered, f.worst_angle, f.median_angle, f.worst_weight
        );
        assert!(f.covered > (W * H / 3) as usize, "{name}: the floor should cover the view: {}", f.covered);
        assert!(f.worst_angle < 3e-3 && f.median_angle < 1e-3, "{name} slot {slot}: angle {} / {}", f.worst_angle, f.median_angle);
        // Measured: worst 4.9e-4 / 6.0e-4 rad, median 0, weights within 3.6e-6.
        assert!(f.worst_weight < 1e-3, "{name} slot {slot}: weight off by {}", f.worst_weight);
        // Both extremes of the blend occur, and the fade between them.
        let (full, none, between) = lookups.iter().fold((0, 0, 0), |(a, b, c), l| {
            (a + usize::from(l.1 > 0.999), b + usize::from(l.1 < 0.001), c + usize::from(l.1 > 0.01 && l.1 < 0.99))
        });
        assert!(full > 20 && none > 20 && between > 5, "{name} slot {slot}: weights {full} full, {none} zero, {between} between");
        // Negative control: the other probe's twin must not fit this output.
        let other = fit(scene, &lookups, pair, slot, [pair.1, pair.0][slot]);
        eprintln!("{name} slot {slot} against the other probe: worst angle {:.2e}, weight {:.2e}", other.worst_angle, other.worst_weight);
        assert!(other.worst_angle > 0.1 && other.worst_weight > 0.1, "{name} slot {slot}: the two probes are indistinguishable");
    }
}

#[test]
fn adjacent_boxes_hand_over_across_the_shared_face() {
    // The floor (x in ±2) straddles the face x = 0.5 between a room and a
    // smaller one: neither contains it, its centre is in the first, and the
    // smaller (more specific) second box comes first in the pair. Both
    // weights are non-trivial over the floor: the second box's influence
    // fades out 0.35 beyond x = 0.5 on the first box's side.
    let a = Aabb { min: Vec3::new(-5.0, 0.0, -6.0), max: Vec3::new(0.5, 3.5, 6.0) };
    let b = Aabb { min: Vec3::new(0.5, 0.0, -4.0), max: Vec3::new(5.0, 3.5, 4.0) };
    check("adjacent", &floor_scene(a, b), (1, 0));
}

#[test]
fn a_nested_probe_fades_in_over_the_room() {
    // A small box inside the room, over the middle of the floor: the floor
    // lies in the room's box, the small box is more specific, so it comes
    // first and takes all the weight inside itself.
    let room = Aabb { min: Vec3::new(-5.0, 0.0, -6.0), max: Vec3::new(5.0, 3.5, 6.0) };
    let alcove = Aabb { min: Vec3::new(-1.0, 0.0, -1.5), max: Vec3::new(1.0, 2.0, 0.5) };
    check("nested", &floor_scene(room, alcove), (1, 0));
}
