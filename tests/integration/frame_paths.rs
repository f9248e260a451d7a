//! The two shapes of the forward frame on lavapipe: one subpass (tone map in
//! the mesh shader, no HDR attachment) and two (shade HDR, tone-map
//! subpass). They must agree, both must pass the tile audit, and the GPU's
//! tone curve must be the CPU twin's (`refllab::hdr::tone_map`).

use refllab::passes::desc::Format;
use refllab::passes::forward::ReflectionMode;
use refllab::render::RenderSettings;
use refllab::vk::ForwardRenderer;

use crate::common::{lavapipe as ctx, ldr_rgb8 as rgb8, mean_flip_rgb8 as flip};

#[test]
fn one_and_two_subpasses_give_the_same_picture_and_pass_the_audit() {
    let ctx = ctx();
    let scene = refllab::load_scene(None).expect("room");
    let (w, h) = (160, 90);
    for (reflections, msaa) in [(ReflectionMode::Local, 1), (ReflectionMode::Off, 1), (ReflectionMode::Local, 4)] {
        let base = RenderSettings { width: w, height: h, probe_size: 64, reflections, msaa, ..RenderSettings::default() };
        let mut one = ForwardRenderer::new(&ctx, &scene, &base).expect("one subpass");
        // RGBA16F HDR, so the comparison is of the paths, not of B10G11R11's 6-bit mantissas.
        let two_settings = RenderSettings { tonemap_subpass: true, hdr_format: Some(Format::Rgba16Float), ..base.clone() };
        let mut two = ForwardRenderer::new(&ctx, &scene, &two_settings).expect("two");
        assert!(one.config().one_subpass && !two.config().one_subpass);
        assert_eq!((one.desc.subpasses.len(), two.desc.subpasses.len()), (1, 2));
        for r in [&one, &two] {
            assert!(r.desc.audit().is_empty(), "{}: {:?}", r.desc.name, r.desc.audit());
        }
        let (a, b) = (one.render(&scene).expect("render"), two.render(&scene).expect("render"));
        let e = flip(w, h, &rgb8(&a), &rgb8(&b));
        let out = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("target/test-out");
        let _ = std::fs::create_dir_all(&out);
        for (name, o) in [("one", &a), ("two", &b)] {
            let _ = image::RgbImage::from_raw(w, h, rgb8(o)).map(|i| i.save(out.join(format!("paths-{reflections:?}-{msaa}-{name}.png"))));
        }
        // The two differ only by rounding (RGBA16F before the curve, in one; none in the other).
        // With MSAA the one-subpass frame tone-maps each sample before the resolve
        // (the better edge), the other after it: edges differ a little more.
        let noise = if msaa > 1 { 0.02 } else { 0.01 };
        assert!(e < noise, "{reflections:?} msaa {msaa}: FLIP {e}");
        // Negative control: the same picture a stop brighter is far outside that noise.
        let mut bright = ForwardRenderer::new(&ctx, &scene, &RenderSettings { exposure: 2.0, ..base }).expect("bright");
        let c = bright.render(&scene).expect("render");
        let e2 = flip(w, h, &rgb8(&a), &rgb8(&c));
        assert!(e2 > 5.0 * e.max(0.002), "{reflections:?}: exposure ×2 only moved FLIP to {e2}");
    }
}

#[test]
fn the_gpu_tone_curve_is_the_cpu_twin() {
    let ctx = ctx();
    let scene = refllab::load_scene(None).expect("room");
    let settings = RenderSettings { width: 64, height: 36, hdr_readback: true, exposure: 1.5, probe_size: 64, ..RenderSettings::default() };
    let mut r = ForwardRenderer::new(&ctx, &scene, &settings).expect("renderer");
    assert!(!r.config().one_subpass, "HDR readback needs the HDR attachment");
    let out = r.render(&scene).expect("render");
    let hdr = out.hdr_rgb.as_ref().expect("hdr");
    let mut worst = 0;
    let mut saturated = 0;
    for (i, c) in hdr.iter().enumerate() {
        let t = refllab::hdr::tone_map(c.map(|v| v * 1.5));
        for (ch, v) in t.iter().enumerate() {
            let want = refllab::hdr::linear_to_srgb8(*v) as i32;
            worst = worst.max((want - out.ldr_rgba8[i * 4 + ch] as i32).abs());
        }
        let max = c[0].max(c[1]).max(c[2]);
        saturated += usize::from(max > 0.05 && c[0].min(c[1]).min(c[2]) < 0.5 * max);
    }
    // One code of rounding in the sRGB encode.
    assert!(worst <= 1, "LDR differs from the CPU twin by {worst} codes");
    assert!(saturated > 10, "the room must have saturated pixels for this to test hue: {saturated}");
}

/// Front-to-back sorting (`draw_list`) changes only the order of opaque
/// draws, never the picture: the depth test decides visibility either way.
/// Sorted twice gives the same bytes (the order is deterministic); sorted
/// against scene order gives the same picture within FLIP noise.
#[test]
fn sorting_front_to_back_changes_no_pixel_and_is_deterministic() {
    let ctx = ctx();
    let scene = refllab::load_scene(None).expect("room");
    let (w, h) = (160, 90);
    let base = RenderSettings { width: w, height: h, probe_size: 64, ..RenderSettings::default() };
    // The sort must actually reorder this scene, or the comparison is empty.
    let sorted = refllab::passes::forward::draw_list(&scene, 0.0, &|_, _| false);
    let mut unsorted = sorted.clone();
    refllab::passes::forward::scene_order(&mut unsorted);
    let order = |d: &[refllab::passes::forward::Draw]| d.iter().map(|d| d.instance).collect::<Vec<_>>();
    assert_ne!(order(&sorted), order(&unsorted), "the room's scene order is already front to back");
    let render = |s: &RenderSettings| ForwardRenderer::new(&ctx, &scene, s).and_then(|mut r| r.render(&scene)).expect("render");
    let (a, b) = (render(&base), render(&base));
    assert!(a.ldr_rgba8 == b.ldr_rgba8, "two sorted renders differ");
    let c = render(&RenderSettings { scene_order: true, ..base.clone() });
    let e = flip(w, h, &rgb8(&a), &rgb8(&c));
    assert!(e < 0.002, "scene order against front to back: FLIP {e}");
    // Control: the same frame with the camera turned 2° is far outside that noise.
    let mut turned = scene.clone();
    turned.camera.view = glam::Mat4::from_rotation_y(2f32.to_radians()) * turned.camera.view;
    let d = ForwardRenderer::new(&ctx, &turned, &base).and_then(|mut r| r.render(&turned)).expect("render");
    let e2 = flip(w, h, &rgb8(&a), &rgb8(&d));
    eprintln!("sort: FLIP {e:.5} against scene order, {e2:.4} for the 2° control");
    assert!(e2 > 10.0 * e.max(0.001), "a 2° turn only moved FLIP to {e2}");
}

/// The sort's point, measured: the precise occlusion query counts the
/// fragments that pass the depth test (what an early-depth device shades).
/// In the room, front to back with the shell last shades close to one
/// fragment per pixel; scene order (the control) shades many more. The
/// pipeline-statistics count (lavapipe counts invocations before its depth
/// test) is the depth complexity and the same in both orders.
#[test]
fn the_sort_lowers_the_fragments_that_pass_the_depth_test() {
    let ctx = ctx();
    let scene = refllab::load_scene(None).expect("room");
    let (w, h) = (320, 180);
    let base = RenderSettings { width: w, height: h, probe_size: 64, frames: 3, ..RenderSettings::default() };
    let shaded = |s: &RenderSettings| {
        let out = ForwardRenderer::new(&ctx, &scene, s).and_then(|mut r| r.render(&scene)).expect("render");
        let last = out.frames.last().expect("frames").clone();
        (last.shaded.expect("lavapipe has precise occlusion queries") as f64 / f64::from(w * h), last.fragments)
    };
    let (sorted, inv_sorted) = shaded(&base);
    let (unsorted, inv_unsorted) = shaded(&RenderSettings { scene_order: true, ..base.clone() });
    eprintln!("shaded fragments per pixel: sorted {sorted:.3}, scene order {unsorted:.3}");
    assert!(sorted > 0.9 && sorted < 1.05, "sorted: {sorted}");
    assert!(unsorted > sorted + 0.1, "scene order {unsorted} against sorted {sorted}");
    assert_eq!(inv_sorted, inv_unsorted, "the invocation count is the depth complexity");
}

#[test]
fn flat_and_uniform_constants_give_the_same_pixels() {
    // The flat-constants modules (what lavapipe runs by default) read the
    // same numbers as the uniform modules (what every GPU runs), only from
    // flat varyings: every frame must match to the bit, through every
    // feature that reads a constant: reflections off, infinite and local
    // with the dynamic passes; two probes (the doorway); four lights of
    // mixed kinds and ranges; a masked and an emissive material (the room's).
    use refllab::scene::{Light, LightKind};
    let ctx = ctx();
    let room = refllab::load_scene(None).expect("room");
    let mut lit = room.clone();
    let p = glam::Vec3::new(1.0, 2.5, -1.0);
    lit.lights.extend([
        Light { kind: LightKind::Point { position: p, range: Some(4.0) }, color: glam::Vec3::new(1.0, 0.3, 0.2), intensity: 6.0 },
        Light {
            kind: LightKind::Directional { direction: glam::Vec3::new(0.3, -1.0, -0.2).normalize() },
            color: glam::Vec3::ONE,
            intensity: 0.5,
        },
        Light { kind: LightKind::Point { position: -p, range: None }, color: glam::Vec3::new(0.2, 0.4, 1.0), intensity: 3.0 },
    ]);
    assert_eq!(lit.lights.len(), 4, "four light slots");
    let doorway =
        refllab::load_scene(Some(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/doorway.gltf"))).expect("doorway");
    let (w, h) = (160, 90);
    let cases = [
        ("room local", &room, ReflectionMode::Local),
        ("room off", &room, ReflectionMode::Off),
        ("room infinite", &room, ReflectionMode::Infinite),
        ("room, four lights", &lit, ReflectionMode::Local),
        ("doorway", &doorway, ReflectionMode::Local),
    ];
    for (name, scene, reflections) in cases {
        let base = RenderSettings { width: w, height: h, probe_size: 64, reflections, frames: 3, ..RenderSettings::default() };
        let mut frames = Vec::new();
        for flat in [true, false] {
            let mut r =
                ForwardRenderer::new(&ctx, scene, &RenderSettings { flat_constants: Some(flat), ..base.clone() }).expect("renderer");
            assert_eq!(r.flat_constants(), flat, "{name}");
            assert!(r.mesh_modules().iter().all(|m| (m.ends_with("_fc") || m.contains("_fc_")) == flat), "{name}: {:?}", r.mesh_modules());
            frames.push(r.render(scene).expect("render").ldr_rgba8);
        }
        let differing = frames[0].iter().zip(&frames[1]).filter(|(a, b)| a != b).count();
        assert_eq!(differing, 0, "{name}: {differing} channels differ between the flat and the uniform constants");
        // The picture is not trivially equal: it has light and colour.
        assert!(
            frames[0].chunks_exact(4).filter(|p| p[0] > 40 || p[1] > 40 || p[2] > 40).count() > (w * h / 4) as usize,
            "{name}: dark frame"
        );
    }
    // The driver's choice: lavapipe gathers fragment-stage uniforms per lane, so it takes the flat path by default.
    let auto = ForwardRenderer::new(&ctx, &room, &RenderSettings { width: w, height: h, probe_size: 64, ..RenderSettings::default() })
        .expect("renderer");
    assert!(auto.flat_constants(), "lavapipe's default is the flat path");
}
