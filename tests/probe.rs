//! Probe bake and box projection on lavapipe: face conventions, seams,
//! and the shader's lookup directions against the CPU twin.

use glam::{DVec3, Mat4, Vec2, Vec3, Vec4Swizzles};
use refllab::passes::bake::{Prefilter, seam_ratio};
use refllab::passes::forward::ReflectionMode;
use refllab::reflect::{Probe, box_project};
use refllab::render::RenderSettings;
use refllab::scene::{Aabb, Camera, Instance, Material, Projection, Scene, shapes};
use refllab::vk::{Context, ContextOptions, ForwardRenderer};

fn ctx() -> Context {
    Context::new(&ContextOptions::default()).expect("lavapipe: apt-get install mesa-vulkan-drivers")
}

fn settings(prefilter: Prefilter) -> RenderSettings {
    RenderSettings { width: 16, height: 16, probe_size: 64, prefilter, ..RenderSettings::default() }
}

#[test]
fn faces_follow_vulkan_conventions_and_have_no_seams() {
    let ctx = ctx();
    let scene = refllab::load_scene(None).expect("room");
    for prefilter in [Prefilter::Gaussian, Prefilter::GGX] {
        let mut r = ForwardRenderer::new(&ctx, &scene, &settings(prefilter)).expect("renderer");
        let cube = r.read_probe().expect("read").expect("a probe");
        assert_eq!((cube.size, cube.mips), (64, 7));
        // The room is closed: the raw-ish top mip saw geometry everywhere.
        assert!(cube.face(0, 0).iter().chain(cube.face(0, 3)).all(|p| p[3] > 0.99), "{prefilter:?}: sky seen in a closed room");
        // Face centres look at the walls, whose colours differ (see scene::builtin).
        let centre = |f: usize| {
            let n = cube.size_at(0) as usize;
            cube.face(0, f)[n / 2 * n + n / 2]
        };
        let (px, nx, nz) = (centre(0), centre(1), centre(5));
        assert!(px[1] > px[0] && px[1] > px[2], "+X should see the green wall: {px:?}");
        assert!(nx[2] > nx[0], "-X should see the blue wall: {nx:?}");
        assert!(nz[0] > nz[1] && nz[0] > nz[2], "-Z should see the red brick wall: {nz:?}");
        // Up is up: the +X face's top row is nearer the lit ceiling than its bottom row (the floor).
        let n = cube.size_at(0) as usize;
        let lum = |p: [f32; 4]| p[0] + p[1] + p[2];
        let top: f32 = cube.face(0, 0)[..n].iter().map(|&p| lum(p)).sum();
        let bottom: f32 = cube.face(0, 0)[n * (n - 1)..].iter().map(|&p| lum(p)).sum();
        assert!(top > bottom, "{prefilter:?}: +X top {top} vs bottom {bottom}");
        for mip in 0..cube.mips {
            if let Some(ratio) = seam_ratio(&cube, mip) {
                eprintln!("{prefilter:?} mip {mip}: seam ratio {ratio:.2}");
                assert!(ratio < 2.5, "{prefilter:?} mip {mip}: edges step {ratio:.2}× more than the inside of faces");
            }
        }
    }
}

/// A floor quad under a camera, with one probe: every covered pixel's
/// lookup direction is known on the CPU from the ray through its centre.
fn floor_scene(offset: Vec3, bounds: Aabb, capture: Vec3) -> Scene {
    let mut s = refllab::load_scene(None).expect("room");
    s.materials = vec![Material { metallic_factor: 1.0, roughness_factor: 0.0, ..Material::default() }];
    s.textures.clear();
    s.images.clear();
    let floor = shapes::quad("floor", offset, Vec3::X * 4.0, Vec3::NEG_Z * 4.0, Vec2::ONE, 0);
    s.meshes = vec![floor];
    s.instances = vec![Instance { mesh: 0, world: Mat4::IDENTITY, mirrored: false, motion: None, node: "floor".into() }];
    let eye = offset + Vec3::new(0.3, 1.5, 3.0);
    s.camera = Camera {
        name: "test".into(),
        view: Mat4::look_at_rh(eye, offset + Vec3::new(0.0, 0.0, -1.0), Vec3::Y),
        projection: Projection::Perspective { yfov: 1.0, aspect: None, znear: 0.05, zfar: None },
    };
    s.probes = vec![Probe::new(Some("/nodes/test".into()), capture, bounds, Some(16))];
    s
}

/// Largest angle (radians) between the GPU's and the CPU twin's lookup directions.
fn worst_angle(scene: &Scene, w: u32, h: u32) -> (f32, f32, usize) {
    let ctx = ctx();
    let settings = RenderSettings {
        width: w,
        height: h,
        hdr_readback: true,
        debug_directions: true,
        reflections: ReflectionMode::Local,
        probe_size: 16,
        ..RenderSettings::default()
    };
    let mut r = ForwardRenderer::new(&ctx, scene, &settings).expect("renderer");
    let out = r.render(scene).expect("render");
    assert_eq!(out.non_finite_count(), Some(0), "non-finite lookup directions");
    let hdr = out.hdr_rgb.expect("directions");
    // The reference ray is reconstructed in f64: an f32 inverse of a matrix
    // holding 1e5 translations is itself off by more than what is measured.
    let inv = scene.camera.view_proj(w as f32 / h as f32).as_dmat4().inverse();
    let eye = scene.camera.view.as_dmat4().inverse().w_axis.xyz();
    let p0 = scene.meshes[0].bounds.center();
    let probe = &scene.probes[0];
    let (mut worst, mut covered, mut all) = (0f32, 0, Vec::new());
    for y in 0..h {
        for x in 0..w {
            let gpu = Vec3::from(hdr[(y * w + x) as usize]);
            if gpu == Vec3::ZERO {
                continue; // background
            }
            covered += 1;
            let ndc = DVec3::new((x as f64 + 0.5) / w as f64 * 2.0 - 1.0, 1.0 - (y as f64 + 0.5) / h as f64 * 2.0, 0.5);
            let far = inv * ndc.extend(1.0);
            let dir = (far.xyz() / far.w - eye).normalize();
            let t = (f64::from(p0.y) - eye.y) / dir.y;
            let p = (eye + dir * t).as_vec3();
            let r = (dir - 2.0 * dir.dot(DVec3::Y) * DVec3::Y).as_vec3();
            let cpu = box_project(p, r, probe.bounds.min, probe.bounds.max, probe.capture);
            let angle = gpu.normalize().dot(cpu.normalize()).clamp(-1.0, 1.0).acos();
            worst = worst.max(angle);
            all.push(angle);
        }
    }
    all.sort_by(f32::total_cmp);
    (worst, all.get(all.len() / 2).copied().unwrap_or(0.0), covered)
}

#[test]
fn shader_lookup_directions_match_the_cpu_twin() {
    let bounds = Aabb { min: Vec3::new(-5.0, 0.0, -6.0), max: Vec3::new(5.0, 3.5, 6.0) };
    let (worst, _, covered) = worst_angle(&floor_scene(Vec3::ZERO, bounds, Vec3::new(0.0, 1.75, 0.0)), 64, 48);
    assert!(covered > 64 * 48 / 3, "the floor should cover the view: {covered}");
    assert!(worst < 3e-3, "worst angle {worst} rad");
}

#[test]
fn stiff_boxes_stay_finite_and_close_to_the_twin() {
    // (name, scene offset, box, capture, worst-angle bound, median-angle bound)
    let cases: [(&str, Vec3, Aabb, Vec3, f32, f32); 4] = [
        // A box a thousand times the scene.
        ("huge box", Vec3::ZERO, Aabb { min: Vec3::splat(-4000.0), max: Vec3::splat(4000.0) }, Vec3::new(0.0, 1.0, 0.0), 3e-3, 1e-3),
        // Barely larger than the reflector, floor on its bottom face, capture on its boundary.
        (
            "tight box",
            Vec3::ZERO,
            Aabb { min: Vec3::new(-4.01, 0.0, -4.01), max: Vec3::new(4.01, 0.01, 4.01) },
            Vec3::new(0.0, 0.01, 0.0),
            2e-2,
            1e-3,
        ),
        // Aspect ratio 1e4.
        (
            "thin box",
            Vec3::ZERO,
            Aabb { min: Vec3::new(-5000.0, 0.0, -5.0), max: Vec3::new(5000.0, 0.5, 5.0) },
            Vec3::new(0.0, 0.25, 0.0),
            3e-3,
            1e-3,
        ),
        // Translated 1e5 from the origin. The shader's f32 world positions and
        // view vector carry ~8e-3 of rounding there (measured: worst 0.061 rad,
        // median 0.026 rad): finite, but not precise. Camera-relative shading
        // would remove it; it is not done yet, and these bounds record today's error.
        (
            "far from the origin",
            Vec3::new(1e5, 0.0, -1e5),
            Aabb { min: Vec3::new(1e5 - 5.0, 0.0, -1e5 - 6.0), max: Vec3::new(1e5 + 5.0, 3.5, -1e5 + 6.0) },
            Vec3::new(1e5, 1.75, -1e5),
            0.1,
            4e-2,
        ),
    ];
    for (name, offset, bounds, capture, tol, median_tol) in cases {
        let (worst, median, covered) = worst_angle(&floor_scene(offset, bounds, capture), 48, 32);
        eprintln!("{name}: worst angle {worst:.2e} rad, median {median:.2e}, over {covered} pixels");
        assert!(covered > 0, "{name}: nothing drawn");
        assert!(worst < tol && median < median_tol, "{name}: worst {worst} rad, median {median} rad");
    }
}
