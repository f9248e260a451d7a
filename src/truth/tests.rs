//! The tracer against cases with closed-form answers, each with a control
//! that must fail the same check.

use glam::{DVec3, Mat4, Vec2, Vec3};

use super::shade::{self, SKY};
use super::{Truth, TruthSettings, render};
use crate::scene::shapes::{quad, uv_sphere};
use crate::scene::{Camera, Instance, Material, Motion, Projection, Scene};

fn scene(meshes: Vec<crate::scene::Mesh>, materials: Vec<Material>, worlds: Vec<(Mat4, Option<Motion>)>, camera: Camera) -> Scene {
    let instances = worlds
        .into_iter()
        .enumerate()
        .map(|(i, (world, motion))| Instance { mesh: i, world, mirrored: false, motion, node: format!("/nodes/{i}") })
        .collect();
    Scene {
        source: "test".into(),
        meshes,
        materials,
        images: Vec::new(),
        textures: Vec::new(),
        instances,
        lights: Vec::new(),
        camera,
        probes: Vec::new(),
        warnings: Vec::new(),
        clock: Default::default(),
        anchor: glam::DVec3::ZERO,
    }
}

fn camera(eye: Vec3, target: Vec3, yfov: f32) -> Camera {
    Camera {
        name: "test".into(),
        view: Mat4::look_at_rh(eye, target, Vec3::Y),
        projection: Projection::Perspective { yfov, aspect: None, znear: 0.05, zfar: None },
    }
}

fn mirror() -> Material {
    Material { metallic_factor: 1.0, roughness_factor: 0.0, ..Material::default() }
}

/// Emits `c`, black and rough, reflecting nothing (so it is never in the mask).
fn glow(c: [f32; 3]) -> Material {
    Material {
        base_color_factor: [0.0, 0.0, 0.0, 1.0],
        emissive_factor: c,
        metallic_factor: 0.0,
        roughness_factor: 1.0,
        reflection: Some(0.0),
        double_sided: true,
        ..Material::default()
    }
}

fn exact(w: u32, h: u32) -> TruthSettings {
    TruthSettings { width: w, height: h, bounces: 0, ..TruthSettings::default() }
}

fn rays(s: &Scene, w: u32, h: u32) -> super::geometry::CameraRays {
    super::geometry::CameraRays::new(s, w, h)
}

/// Distance along the ray to a sphere, if it hits.
fn hit_sphere(o: DVec3, d: DVec3, c: DVec3, r: f64) -> Option<f64> {
    let oc = o - c;
    let b = oc.dot(d);
    let disc = b * b - (oc.length_squared() - r * r);
    (disc >= 0.0).then(|| -b - disc.sqrt()).filter(|&t| t > 0.0)
}

/// How far a ray misses a sphere's centre, in radii (< 1: hits).
fn miss_in_radii(o: DVec3, d: DVec3, c: DVec3, r: f64) -> f64 {
    let t = (c - o).dot(d).max(0.0);
    (o + d * t - c).length() / r
}

const FLOOR_R: f64 = 0.5;

/// A white mirror floor at y = 0 under an emissive sphere (radius 0.5,
/// centre at 1 m when at rest), optionally bobbing, seen from above.
fn floor_and_sphere(motion: Option<Motion>) -> Scene {
    let floor = quad("floor", Vec3::ZERO, Vec3::X * 30.0, Vec3::NEG_Z * 30.0, Vec2::ONE, 0);
    let ball = uv_sphere("ball", FLOOR_R as f32, 64, 32, 1);
    let worlds = vec![(Mat4::IDENTITY, None), (Mat4::from_translation(Vec3::Y), motion)];
    // Looking straight at the mirror image's centre, so it projects to a circle at the image centre.
    scene(vec![floor, ball], vec![mirror(), glow([2.0; 3])], worlds, camera(Vec3::new(0.0, 1.2, 4.0), Vec3::new(0.0, -1.0, 0.0), 0.6))
}

/// Mismatches between the truth and a sphere at `c`'s mirror image, over
/// floor pixels whose reflected ray clearly hits or clearly misses it;
/// (mismatches, clear pixels, bright pixels' centroid and count).
fn against_mirror_image(s: &Scene, t: &Truth, c: DVec3) -> (usize, usize, (f64, f64), usize) {
    let (w, h) = (t.width, t.height);
    let image = DVec3::new(c.x, -c.y, c.z);
    let (mut bad, mut clear, mut sum, mut bright) = (0, 0, (0.0, 0.0), 0);
    let rays = rays(s, w, h);
    for y in 0..h {
        for x in 0..w {
            let i = (y * w + x) as usize;
            let (o, d) = rays.ray(x, y);
            let on_floor = d.y < 0.0 && hit_sphere(o, d, c, FLOOR_R).is_none_or(|ts| ts > -o.y / d.y);
            let v = t.reflection[i];
            if v[1] > 1.0 {
                bright += 1;
                sum = (sum.0 + x as f64 + 0.5, sum.1 + y as f64 + 0.5);
            }
            if !on_floor || (miss_in_radii(o, d, image, FLOOR_R) - 1.0).abs() < 0.03 {
                continue;
            }
            clear += 1;
            let expect_bright = miss_in_radii(o, d, image, FLOOR_R) < 1.0;
            let ok = if expect_bright { v[1] > 1.0 } else { v.iter().zip(SKY).all(|(&a, b)| (f64::from(a) - b).abs() < 1e-6) };
            bad += usize::from(!t.mask[i] || !ok);
        }
    }
    (bad, clear, (sum.0 / bright.max(1) as f64, sum.1 / bright.max(1) as f64), bright)
}

#[test]
fn a_mirror_floor_shows_the_sphere_where_geometry_puts_it() {
    let s = floor_and_sphere(None);
    let (w, h) = (120, 90);
    let t = render(&s, &exact(w, h)).expect("truth");
    assert_eq!((t.exact_pixels, t.sampled_pixels, t.noise_rmse), (t.mask.iter().filter(|&&m| m).count(), 0, 0.0));
    let c = DVec3::new(0.0, 1.0, 0.0);
    let (bad, clear, centroid, bright) = against_mirror_image(&s, &t, c);
    // The mirror image's projection: centred in the image (the camera looks at
    // it), radius f·tan(asin(R / distance)).
    let dist = (DVec3::new(0.0, -1.0, 0.0) - DVec3::new(0.0, 1.2, 4.0)).length();
    let f = f64::from(h) / 2.0 / (0.3f64).tan();
    let radius = f * (FLOOR_R / dist).asin().tan();
    let measured = (bright as f64 / std::f64::consts::PI).sqrt();
    eprintln!(
        "mirror floor: {bad} of {clear} clear pixels wrong; image centre {centroid:?}, radius {measured:.2} px (geometry: {radius:.2})"
    );
    assert!(clear > 8000 && bad == 0, "{bad} of {clear}");
    assert!((centroid.0 - 60.0).abs() < 0.3 && (centroid.1 - 45.0).abs() < 0.3, "{centroid:?}");
    assert!((measured - radius).abs() < 0.02 * radius, "{measured} against {radius}");
    // Negative control: the sphere 15 cm higher is not what the floor shows.
    let (wrong, _, _, _) = against_mirror_image(&s, &t, c + DVec3::Y * 0.15);
    assert!(wrong > 150, "a misplaced sphere matched: {wrong}");
}

#[test]
fn a_moving_sphere_is_reflected_where_it_is_at_the_frames_time() {
    let motion = Motion::SpinBob { speed: 1.0, amplitude: 0.3, bob_hz: 0.25 };
    let s = floor_and_sphere(Some(motion));
    let (w, h) = (80, 60);
    let settings = TruthSettings { time: 1.0, ..exact(w, h) };
    let t = render(&s, &settings).expect("truth");
    let at = s.instances[1].world_at(1.0).transform_point3(Vec3::ZERO).as_dvec3();
    assert!((at.y - 1.3).abs() < 1e-6, "{at}");
    let (bad, clear, _, _) = against_mirror_image(&s, &t, at);
    assert!(clear > 3000 && bad == 0, "{bad} of {clear}");
    // Negative control: where it rests (time 0) is not where it is reflected.
    let (wrong, _, _, _) = against_mirror_image(&s, &t, DVec3::Y);
    assert!(wrong > 100, "{wrong}");
}

const BOX_MIN: DVec3 = DVec3::new(-2.0, 0.0, -3.0);
const BOX_MAX: DVec3 = DVec3::new(2.0, 3.0, 3.0);
/// +X, −X, +Y, −Y, +Z, −Z.
const WALLS: [[f32; 3]; 6] = [[3.0, 0.0, 0.0], [0.0, 3.0, 0.0], [0.0, 0.0, 3.0], [3.0, 3.0, 0.0], [0.0, 3.0, 3.0], [3.0, 0.0, 3.0]];

/// The face a ray from inside the box leaves through, and the margin to
/// the next face (relative): small near an edge, where tessellation decides.
fn exit_face(o: DVec3, d: DVec3) -> (usize, f64) {
    let mut t: Vec<(f64, usize)> = (0..3)
        .filter(|&a| d[a].abs() > 1e-12)
        .map(|a| if d[a] > 0.0 { ((BOX_MAX[a] - o[a]) / d[a], 2 * a) } else { ((BOX_MIN[a] - o[a]) / d[a], 2 * a + 1) })
        .collect();
    t.sort_by(|a, b| a.0.total_cmp(&b.0));
    (t[0].1, t.get(1).map_or(f64::INFINITY, |n| n.0 / t[0].0 - 1.0))
}

fn nearest_wall(v: [f32; 3]) -> usize {
    let d = |k: usize| (0..3).map(|i| (v[i] - WALLS[k][i]).powi(2)).sum::<f32>();
    (0..6).min_by(|&a, &b| d(a).total_cmp(&d(b))).unwrap_or(0)
}

#[test]
fn a_box_room_in_a_mirror_sphere_shows_the_wall_every_direction_hits() {
    // Six emissive walls; a mirror sphere seen from the capture position.
    let (c, h) = ((BOX_MIN + BOX_MAX) * 0.5, (BOX_MAX - BOX_MIN) * 0.5);
    let cf = c.as_vec3();
    let (hx, hy, hz) = (Vec3::X * h.x as f32, Vec3::Y * h.y as f32, Vec3::Z * h.z as f32);
    let faces = [(cf + hx, hz, hy), (cf - hx, -hz, hy), (cf + hy, hx, hz), (cf - hy, hx, -hz), (cf + hz, -hx, hy), (cf - hz, hx, hy)];
    let mut meshes: Vec<_> = faces.iter().enumerate().map(|(i, &(p, u, v))| quad("wall", p, u, v, Vec2::ONE, i)).collect();
    let mut materials: Vec<Material> = WALLS.iter().map(|&w| glow(w)).collect();
    let ball_at = DVec3::new(0.0, 1.5, -0.5);
    meshes.push(uv_sphere("ball", 0.8, 128, 64, 6));
    materials.push(mirror());
    let mut worlds = vec![(Mat4::IDENTITY, None); 6];
    worlds.push((Mat4::from_translation(ball_at.as_vec3()), None));
    let capture = Vec3::new(0.6, 1.3, 2.0);
    let s = scene(meshes, materials, worlds, camera(capture, ball_at.as_vec3(), 0.9));
    let (w, hgt) = (128, 96);
    let t = render(&s, &exact(w, hgt)).expect("truth");
    let (mut clear, mut local_ok, mut infinite_ok) = (0, 0, 0);
    let rays = rays(&s, w, hgt);
    for y in 0..hgt {
        for x in 0..w {
            let (o, d) = rays.ray(x, y);
            let Some(ts) = hit_sphere(o, d, ball_at, 0.8) else { continue };
            let p = o + d * ts;
            let n = (p - ball_at).normalize();
            let r = d - 2.0 * d.dot(n) * n;
            let (face, margin) = exit_face(p, r);
            if -d.dot(n) < 0.2 || margin < 0.03 {
                continue;
            }
            clear += 1;
            let i = (y * w + x) as usize;
            let seen = nearest_wall(t.reflection[i]);
            local_ok += usize::from(t.mask[i] && seen == face);
            // Negative control: the infinite cubemap's answer, the wall hit from the capture point.
            infinite_ok += usize::from(seen == exit_face(capture.as_dvec3(), r).0);
        }
    }
    eprintln!("box room: {local_ok} of {clear} sphere pixels show the closed-form wall; infinite lookup {infinite_ok}");
    assert!(clear > 3000, "{clear}");
    assert_eq!(local_ok, clear);
    assert!((infinite_ok as f64) < 0.9 * clear as f64, "{infinite_ok} of {clear}");
}

/// ∫ f_s(v, l) (n·l) dl of the shader's specular BRDF by the midpoint rule
/// over the hemisphere (θ, φ), a code path independent of the sampler.
fn albedo_by_quadrature(f0: DVec3, roughness: f64, n_v: f64) -> DVec3 {
    let a = roughness * roughness;
    let v = DVec3::new((1.0 - n_v * n_v).sqrt(), 0.0, n_v);
    let (nt, np) = (600, 120);
    let mut sum = DVec3::ZERO;
    for i in 0..nt {
        let th = (i as f64 + 0.5) / nt as f64 * std::f64::consts::FRAC_PI_2;
        for j in 0..np {
            // Symmetric in φ: integrate half and double.
            let ph = (j as f64 + 0.5) / np as f64 * std::f64::consts::PI;
            let l = DVec3::new(th.sin() * ph.cos(), th.sin() * ph.sin(), th.cos());
            let hv = (l + v).normalize();
            let f = shade::fresnel_schlick(f0, v.dot(hv));
            let spec = f * shade::d_ggx(hv.z, a) * shade::v_smith(n_v, l.z, a);
            sum += spec * l.z * th.sin();
        }
    }
    sum * 2.0 * (std::f64::consts::FRAC_PI_2 / nt as f64) * (std::f64::consts::PI / np as f64)
}

#[test]
fn a_ggx_lobe_under_a_uniform_sky_gives_the_white_furnace_result() {
    // A rough gold floor and nothing else: every ray leaves to the sky, so each
    // pixel's reflection is SKY × ∫ f_s cos, the lobe's directional albedo.
    let (roughness, base) = (0.5f32, [0.9f32, 0.6, 0.3]);
    let floor = quad("floor", Vec3::ZERO, Vec3::X * 50.0, Vec3::NEG_Z * 50.0, Vec2::ONE, 0);
    let gold = Material {
        base_color_factor: [base[0], base[1], base[2], 1.0],
        metallic_factor: 1.0,
        roughness_factor: roughness,
        ..Material::default()
    };
    let s = scene(vec![floor], vec![gold], vec![(Mat4::IDENTITY, None)], camera(Vec3::new(0.0, 1.0, 0.0), Vec3::new(0.0, 0.0, -1.5), 1.2));
    let (w, h) = (20, 14);
    let settings = TruthSettings { error_budget: 0.006, min_samples: 64, ..exact(w, h) };
    let t = render(&s, &settings).expect("truth");
    eprintln!("furnace: {} samples per pixel, noise {:.2e} (target {:.2e})", t.samples, t.noise_rmse, t.noise_target);
    let floor = t.mask.iter().filter(|&&m| m).count();
    assert!(t.converged && t.noise_rmse <= 6e-4 && t.sampled_pixels == floor && floor > 200, "{} {} {floor}", t.converged, t.noise_rmse);
    let f0 = DVec3::new(0.9, 0.6, 0.3);
    let (mut worst, mut worst_wrong, mut worst_fit) = (0.0f64, f64::INFINITY, 0.0f64);
    let (mut bias, mut n) = (DVec3::ZERO, 0);
    let rays = rays(&s, w, h);
    for y in (0..h).step_by(3) {
        for x in (0..w).step_by(5) {
            let (_, d) = rays.ray(x, y);
            if !t.mask[(y * w + x) as usize] {
                continue;
            }
            let n_v = -d.y;
            let got = DVec3::from(t.reflection[(y * w + x) as usize].map(f64::from)) / DVec3::from(SKY);
            let want = albedo_by_quadrature(f0, f64::from(roughness), n_v);
            worst = worst.max((got - want).abs().max_element());
            bias += got - want;
            n += 1;
            // Negative control: a lobe of another roughness is told apart.
            worst_wrong = worst_wrong.min((got - albedo_by_quadrature(f0, 0.35, n_v)).abs().max_element());
            worst_fit = worst_fit.max((shade::env_brdf_approx(f0, f64::from(roughness), n_v) - want).abs().max_element());
        }
    }
    let bias = (bias / n as f64).abs().max_element();
    eprintln!(
        "furnace: {n} pixels, worst |truth − quadrature| {worst:.4}, mean {bias:.5}; control (roughness 0.35) {worst_wrong:.4}; \
         env_brdf_approx off by up to {worst_fit:.4}"
    );
    // One pixel's noise is the image's (≤ 6e-4 over SKY = 0.1, so 6e-3 in
    // albedo); the worst of n pixels stays within 4σ, their mean within 3σ/√n.
    assert!(worst < 0.024 && bias < 0.018 / (n as f64).sqrt(), "{worst} {bias}");
    assert!(worst_wrong > 0.03, "{worst_wrong}");
    // Karis' fit is an approximation of this integral: measured here, it
    // reads up to 0.23 low at roughness 0.5 (0.725 against 0.916 for f0 = 1
    // at normal incidence, more towards grazing), the split sum's own share
    // of the renderer's error.
    assert!(worst_fit < 0.3, "{worst_fit}");
}

#[test]
fn the_noise_estimate_matches_two_independent_renders() {
    let floor = quad("floor", Vec3::ZERO, Vec3::X * 50.0, Vec3::NEG_Z * 50.0, Vec2::ONE, 0);
    let wall = quad("wall", Vec3::new(0.0, 1.0, -3.0), Vec3::X * 3.0, Vec3::Y * 1.0, Vec2::ONE, 1);
    let rough = Material { metallic_factor: 1.0, roughness_factor: 0.4, ..Material::default() };
    let s = scene(
        vec![floor, wall],
        vec![rough, glow([4.0, 1.0, 0.5])],
        vec![(Mat4::IDENTITY, None); 2],
        camera(Vec3::new(0.0, 1.0, 1.0), Vec3::new(0.0, 0.0, -2.0), 1.0),
    );
    let (w, h) = (40, 30);
    let base = TruthSettings { min_samples: 32, max_samples: 32, ..exact(w, h) };
    let a = render(&s, &base).expect("truth");
    let b = render(&s, &TruthSettings { seed: 99, ..base.clone() }).expect("truth");
    let m = super::metrics::compare(&a.reflection, &b.reflection, &a.mask, w, h, &Default::default()).expect("metrics");
    // Each render's noise is a.noise_rmse; their difference has √2 times it.
    let ratio = m.rmse / (a.noise_rmse * 2f64.sqrt());
    eprintln!("noise {:.4}, two renders differ by {:.4} (ratio to √2·noise {ratio:.2})", a.noise_rmse, m.rmse);
    assert!(a.noise_rmse > 0.0 && (0.7..1.4).contains(&ratio), "{ratio}");
    // Control: one seed twice is the same image.
    let again = render(&s, &base).expect("truth");
    assert_eq!(again.reflection, a.reflection);
}

#[test]
fn the_truth_never_uses_the_box_projection_and_keeps_the_renderers_constants() {
    let sources = [include_str!("mod.rs"), include_str!("shade.rs"), include_str!("geometry.rs"), include_str!("bvh.rs")];
    let forbidden = ["box_", "project"].concat();
    assert!(sources.iter().all(|s| !s.contains(&forbidden)));
    // The GPU's sky and default lighting, which the truth copies (they are private to vk/).
    assert!(include_str!("../vk/probe_sets.rs").contains("const SKY: [f32; 3] = [0.1, 0.1, 0.11];"));
    let draw = include_str!("../vk/draw.rs");
    assert!(draw.contains("Vec3::new(-0.4, -1.0, -0.6).normalize().extend(0.0), Vec3::splat(3.0).extend(0.0))], [0.3f32, 0.3, 0.32])"));
    assert!(draw.contains("(l, [0.1, 0.1, 0.11])"));
    // The roughness floor (the metallic-roughness texture multiplies in first, where a material has one).
    assert!(include_str!("../../shaders/mesh.wgsl").contains("roughness = clamp(roughness, 0.03, 1.0);"));
}

#[test]
fn textures_are_decoded_then_filtered_with_the_samplers_wrap() {
    use crate::scene::{ColorSpace, Image, SamplerDesc, Texture, TextureRef, Wrap};
    let img = Image { name: "2x1".into(), width: 2, height: 1, rgba8: vec![0, 0, 0, 255, 255, 255, 255, 255] };
    let mut s = floor_and_sphere(None);
    s.images = vec![img];
    let tex = |cs, wrap| Texture { image: 0, color_space: cs, sampler: SamplerDesc { wrap_u: wrap, ..SamplerDesc::default() } };
    s.textures = vec![tex(ColorSpace::Srgb, Wrap::Repeat), tex(ColorSpace::Linear, Wrap::ClampToEdge)];
    let at = |s: &Scene, t: usize, u: f64| shade::sample(s, Some(TextureRef { texture: t, tex_coord: 0 }), glam::DVec2::new(u, 0.5))[0];
    // Texel centres are exact; halfway is the average of the decoded texels.
    assert_eq!((at(&s, 0, 0.25), at(&s, 0, 0.75)), (0.0, 1.0));
    assert!((at(&s, 0, 0.5) - 0.5).abs() < 1e-12);
    // Repeat wraps the left edge onto the right texel; clamp does not.
    assert!((at(&s, 0, 0.0) - 0.5).abs() < 1e-12 && at(&s, 1, 0.0) == 0.0);
    // sRGB decode: an sRGB 128 is linear 0.216, not 0.5.
    s.images[0].rgba8[0] = 128;
    assert!((at(&s, 0, 0.25) - 0.2158605).abs() < 1e-6 && (at(&s, 1, 0.25) - 128.0 / 255.0).abs() < 1e-12);
}
