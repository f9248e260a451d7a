//! Dynamic-object reflections on lavapipe, under validation (synchronisation
//! validation included): where the planar pass puts a reflection, that the
//! oblique near plane keeps what is below the floor out of it, which passes
//! and resources the renderer chooses, and the rough floor's blur; the
//! dynamic cube's reflection in the chrome sphere, that one-face
//! time-slicing converges to every-frame for a still pose, and that making
//! only the mip levels the reflectors read changes no pixel.

use glam::{Mat4, Vec3};
use refllab::passes::dynamic::CubeUpdate;
use refllab::render::RenderSettings;
use refllab::scene::{Instance, Material, Motion, Scene, shapes};
use refllab::vk::{Context, ContextOptions, ForwardRenderer};

const W: u32 = 480;
const H: u32 = 270;

fn ctx() -> Context {
    Context::new(&ContextOptions { validation: true, ..ContextOptions::default() }).expect("lavapipe with validation layers")
}

/// The built-in room's shell (floor, walls, ceiling) with a mirror floor of
/// `roughness`, and no props; the floor's height.
fn mirror_room(roughness: f32) -> (Scene, f32) {
    let mut s = refllab::scene::builtin::room();
    let floor = common::room_floor(&s);
    let mat = s.meshes[s.instances[floor.instance].mesh].material;
    s.materials[mat] = Material { metallic_factor: 1.0, roughness_factor: roughness, reflection: Some(1.0), ..Material::default() };
    let shell = ["floor", "ceiling", "wall_", "dado_rail", "door", "window_"];
    s.instances.retain(|i| shell.iter().any(|p| i.node.starts_with(&format!("builtin:{p}"))));
    (s, -floor.plane.d)
}

/// Add an emissive sphere of `color` (dynamic) at `centre`.
fn sphere(s: &mut Scene, centre: Vec3, radius: f32, color: [f32; 3]) {
    s.materials.push(Material {
        base_color_factor: [0.0, 0.0, 0.0, 1.0],
        emissive_factor: color,
        roughness_factor: 1.0,
        metallic_factor: 0.0,
        ..Material::default()
    });
    let m = s.materials.len() - 1;
    s.meshes.push(shapes::uv_sphere("test_sphere", radius, 48, 24, m));
    let mesh = s.meshes.len() - 1;
    s.instances.push(Instance {
        mesh,
        world: Mat4::from_translation(centre),
        mirrored: false,
        motion: Some(Motion::Declared),
        node: format!("sphere{mesh}"),
    });
}

fn render(s: &Scene, settings: &RenderSettings) -> (Vec<u8>, Vec<&'static str>) {
    let ctx = ctx();
    let mut r = ForwardRenderer::new(&ctx, s, settings).expect("renderer");
    let out = r.render(s).expect("render");
    let passes = r.last_frame_passes();
    drop(r);
    assert_eq!(ctx.debug_log().error_count(), 0, "{:#?}", ctx.debug_log().messages());
    (out.ldr_rgba8, passes)
}

/// The planar pass's tests: the dynamic cube off (the shell's dado rail
/// would take it), so the frame is the planar pass's alone.
fn settings() -> RenderSettings {
    RenderSettings { width: W, height: H, dynamic_cube: CubeUpdate::Off, ..RenderSettings::default() }
}

/// Where a world point lands in the image (naga flips Y: NDC +Y is up).
fn pixel(s: &Scene, p: Vec3) -> (f32, f32) {
    let c = s.camera.view_proj(W as f32 / H as f32) * p.extend(1.0);
    let n = c.truncate() / c.w;
    ((n.x * 0.5 + 0.5) * W as f32, (0.5 - n.y * 0.5) * H as f32)
}

fn is_magenta(px: &[u8]) -> bool {
    px[0] > 120 && px[2] > 120 && px[1] < 70
}

/// Centroids of the matching pixels nearest to each of `near` (pixel coords).
fn centroids(img: &[u8], near: &[(f32, f32)], matches: &dyn Fn(&[u8]) -> bool) -> Vec<Option<(f32, f32)>> {
    let mut acc = vec![(0.0f64, 0.0f64, 0u32); near.len()];
    for y in 0..H {
        for x in 0..W {
            let i = ((y * W + x) * 4) as usize;
            if !matches(&img[i..i + 4]) {
                continue;
            }
            let (fx, fy) = (x as f32 + 0.5, y as f32 + 0.5);
            let k = (0..near.len()).min_by(|&a, &b| {
                let d = |p: (f32, f32)| (p.0 - fx).powi(2) + (p.1 - fy).powi(2);
                d(near[a]).total_cmp(&d(near[b]))
            });
            if let Some(k) = k {
                acc[k] = (acc[k].0 + f64::from(fx), acc[k].1 + f64::from(fy), acc[k].2 + 1);
            }
        }
    }
    acc.iter().map(|&(x, y, n)| (n > 10).then(|| ((x / f64::from(n)) as f32, (y / f64::from(n)) as f32))).collect()
}

#[test]
fn the_reflected_sphere_lies_where_its_mirror_image_projects() {
    let cameras = [(Vec3::new(0.0, 1.7, 3.0), Vec3::new(0.0, 0.2, -1.0)), (Vec3::new(1.8, 2.3, 2.2), Vec3::new(-0.3, 0.0, -1.2))];
    for (eye, target) in cameras {
        for h in [0.45, 0.9] {
            let (mut s, floor) = mirror_room(0.03);
            s.camera.view = Mat4::look_at_rh(eye + Vec3::Y * floor, target + Vec3::Y * floor, Vec3::Y);
            let c = Vec3::new(0.0, floor + h, -1.0);
            sphere(&mut s, c, 0.15, [4.0, 0.0, 4.0]);
            let (img, passes) = render(&s, &settings());
            assert_eq!(passes, ["planar", "forward"]);
            let (direct, mirrored) = (pixel(&s, c), pixel(&s, Vec3::new(c.x, 2.0 * floor - c.y, c.z)));
            let found = centroids(&img, &[direct, mirrored], &is_magenta);
            // The direct sphere is the control: it checks the projection the test uses.
            let d = found[0].unwrap_or_else(|| panic!("no direct sphere near {direct:?}"));
            assert!((d.0 - direct.0).hypot(d.1 - direct.1) < 2.0, "direct {d:?} vs {direct:?}");
            let m = found[1].unwrap_or_else(|| panic!("no reflection near {mirrored:?} (eye {eye}, h {h})"));
            let err = (m.0 - mirrored.0).hypot(m.1 - mirrored.1);
            println!("eye {eye} h {h}: reflection centroid {m:?}, analytic {mirrored:?}, {err:.2} px");
            assert!(err < 2.0, "reflection {m:?} vs analytic {mirrored:?}: {err:.2} px (eye {eye}, h {h})");
        }
    }
    // The negative control: with --dynamic off nothing is reflected there.
    let (mut s, floor) = mirror_room(0.03);
    let (eye, target) = cameras[0];
    s.camera.view = Mat4::look_at_rh(eye + Vec3::Y * floor, target + Vec3::Y * floor, Vec3::Y);
    let c = Vec3::new(0.0, floor + 0.45, -1.0);
    sphere(&mut s, c, 0.15, [4.0, 0.0, 4.0]);
    let (img, passes) = render(&s, &RenderSettings { dynamic: false, ..settings() });
    assert_eq!(passes, ["forward"]);
    let found = centroids(&img, &[pixel(&s, c), pixel(&s, Vec3::new(c.x, 2.0 * floor - c.y, c.z))], &is_magenta);
    assert!(found[0].is_some() && found[1].is_none(), "{found:?}");
}

/// A resize remakes the planar image at `--dynamic-scale` of the new frame
/// (through the deletion queue, under validation), and the reflection still
/// lies where the mirror image projects at the new size.
#[test]
fn after_a_resize_the_planar_image_has_the_new_size_and_the_reflection_lines_up() {
    let (mut s, floor) = mirror_room(0.03);
    let (eye, target) = (Vec3::new(0.0, 1.7, 3.0), Vec3::new(0.0, 0.2, -1.0));
    s.camera.view = Mat4::look_at_rh(eye + Vec3::Y * floor, target + Vec3::Y * floor, Vec3::Y);
    let c = Vec3::new(0.0, floor + 0.45, -1.0);
    sphere(&mut s, c, 0.15, [4.0, 0.0, 4.0]);
    let ctx = ctx();
    let mut r = ForwardRenderer::new(&ctx, &s, &RenderSettings { width: 320, height: 180, frames: 2, ..settings() }).expect("renderer");
    r.render(&s).expect("render before the resize");
    assert_eq!(r.planar_extent(), Some((160, 90)));
    r.resize(W, H).expect("resize");
    assert_eq!(r.planar_extent(), Some((W / 2, H / 2)), "the planar image follows the frame");
    assert!(r.pending_deletions() >= 2, "the old targets wait in the deletion queue: {}", r.pending_deletions());
    let out = r.render(&s).expect("render after the resize");
    assert_eq!(r.last_frame_passes(), ["planar", "forward"]);
    assert_eq!(r.pending_deletions(), 0, "the old planar target was freed once its frames were done");
    drop(r);
    assert_eq!(ctx.debug_log().error_count(), 0, "{:#?}", ctx.debug_log().messages());
    let (direct, mirrored) = (pixel(&s, c), pixel(&s, Vec3::new(c.x, 2.0 * floor - c.y, c.z)));
    let found = centroids(&out.ldr_rgba8, &[direct, mirrored], &is_magenta);
    let d = found[0].unwrap_or_else(|| panic!("no direct sphere near {direct:?}"));
    assert!((d.0 - direct.0).hypot(d.1 - direct.1) < 2.0, "direct {d:?} vs {direct:?}");
    let m = found[1].unwrap_or_else(|| panic!("no reflection near {mirrored:?}"));
    let err = (m.0 - mirrored.0).hypot(m.1 - mirrored.1);
    println!("after the resize: reflection centroid {m:?}, analytic {mirrored:?}, {err:.2} px");
    assert!(err < 2.0, "reflection {m:?} vs analytic {mirrored:?}: {err:.2} px");
    // The room, whose dynamic cube shares the planar pass's set: the new set
    // carries the cube too (an unwritten binding would be a validation error).
    let room = refllab::load_scene(None).expect("room");
    let ctx = self::ctx();
    let mut r =
        ForwardRenderer::new(&ctx, &room, &RenderSettings { width: 96, height: 54, frames: 2, ..RenderSettings::default() }).expect("room");
    r.render(&room).expect("room before");
    r.resize(128, 72).expect("resize");
    r.render(&room).expect("room after");
    assert_eq!(r.last_frame_passes(), ["planar", "dynamic cube", "dynamic cube mips", "forward"]);
    drop(r);
    assert_eq!(ctx.debug_log().error_count(), 0, "{:#?}", ctx.debug_log().messages());
}

#[test]
fn nothing_below_the_floor_leaks_into_its_reflection() {
    let (mut s, floor) = mirror_room(0.03);
    s.camera.view = Mat4::look_at_rh(Vec3::new(0.0, floor + 1.2, 2.5), Vec3::new(0.0, floor, -1.0), Vec3::Y);
    // A sphere sunk into the floor: a cap of 0.12 m above it, 0.48 m below.
    let (c, r) = (Vec3::new(0.0, floor - 0.18, -1.0), 0.3);
    sphere(&mut s, c, r, [4.0, 0.0, 4.0]);
    let (img, _) = render(&s, &settings());
    // The highest any point of the cap reaches on screen, and the highest the
    // mirror image of the sunk part would reach if it leaked.
    let points = |above: bool| {
        let mut v = Vec::new();
        for i in 0..=40 {
            for j in 0..80 {
                let (th, ph) = (std::f32::consts::PI * i as f32 / 40.0, std::f32::consts::TAU * j as f32 / 80.0);
                let p = c + r * Vec3::new(th.sin() * ph.cos(), th.cos(), th.sin() * ph.sin());
                if (p.y >= floor) == above {
                    v.push(if above { p } else { Vec3::new(p.x, 2.0 * floor - p.y, p.z) });
                }
            }
        }
        v.iter().map(|&p| pixel(&s, p).1).fold(f32::INFINITY, f32::min)
    };
    let (cap_top, leak_top) = (points(true), points(false));
    assert!(leak_top < cap_top - 8.0, "the control: a leak would show {} px above the cap", cap_top - leak_top);
    let mut top = f32::INFINITY;
    let mut count = 0;
    for y in 0..H {
        for x in 0..W {
            let i = ((y * W + x) * 4) as usize;
            if is_magenta(&img[i..i + 4]) {
                top = top.min(y as f32);
                count += 1;
            }
        }
    }
    assert!(count > 50, "the cap and its reflection are visible ({count} px)");
    assert!(top >= cap_top - 1.5, "magenta at row {top}, above the cap's top {cap_top} (a leak reaches {leak_top})");
}

#[test]
fn pruning_follows_the_scene_and_the_view() {
    // Box.gltf has no animation: no dynamic pass, no resources for one.
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/khronos/Box.gltf");
    let bx = refllab::load_scene(Some(&path)).expect("Box.gltf");
    let ctx = ctx();
    let mut r = ForwardRenderer::new(&ctx, &bx, &settings()).expect("renderer");
    r.render(&bx).expect("render");
    let c = r.resource_counts();
    assert_eq!((c.dynamic_images, c.dynamic_pipelines, r.dynamic_graph().is_some()), (0, 0, false), "{c:?}");
    // Nor a dynamic cube (the default one-face is on): no cube, no set 3 in the mesh layout, no cube module.
    assert_eq!((c.cube_images, c.mesh_set_layouts), (0, 3), "{c:?}");
    assert!(r.mesh_modules().iter().all(|m| !m.contains("_dc")), "{:?}", r.mesh_modules());
    assert_eq!(r.last_frame_passes(), ["forward"]);
    drop(r);
    // The room has them (the control) ...
    let room = refllab::load_scene(None).expect("room");
    let (_, passes) = render(&room, &settings());
    assert_eq!(passes, ["planar", "forward"]);
    // ... and a camera turned away from the floor (looking up at the ceiling)
    // drops the planar pass from that frame; the cube, which does not depend
    // on the view, stays.
    let mut up = room.clone();
    let eye = up.camera.position();
    up.camera.view = Mat4::look_at_rh(eye, eye + Vec3::new(0.0, 1.0, -0.05), Vec3::Z);
    let (_, passes) = render(&up, &settings());
    assert_eq!(passes, ["forward"]);
    let (_, passes) = render(&up, &RenderSettings { dynamic_cube: CubeUpdate::OneFace, ..settings() });
    assert_eq!(passes, ["dynamic cube", "dynamic cube mips", "forward"]);
    // So does a camera below the floor (the reflector seen from behind).
    let mut below = room.clone();
    let floor = common::room_floor(&room);
    let e = Vec3::new(eye.x, -floor.plane.d - 0.5, eye.z);
    below.camera.view = Mat4::look_at_rh(e, e + Vec3::new(0.0, 0.0, -1.0), Vec3::Y);
    let (_, passes) = render(&below, &settings());
    assert_eq!(passes, ["forward"]);
}

use crate::common;

/// Render the room with `--validate` (synchronisation validation included) through the CLI.
fn cli_render(file: &str, extra: &[&str]) -> std::path::PathBuf {
    let out = common::out_dir().join(format!("{file}.png"));
    let o = common::run(common::refllab().args(["render", "--size", "640x360", "--validate", "--out"]).arg(&out).args(extra));
    assert_eq!(o.status.code(), Some(0), "{file}: {}", common::text(&o));
    assert!(
        String::from_utf8_lossy(&o.stdout).contains("validation: 0 error(s), 0 disallowed warning(s), 0 non-finite"),
        "{}",
        common::text(&o)
    );
    out
}

/// Pixels where two 640×360 renders differ (any channel by more than 8),
/// counted above row 180 (the floor's horizon), below it, and inside `bbox`
/// (x0, y0, x1, y1).
fn differing(a: &std::path::Path, b: &std::path::Path, bbox: (u32, u32, u32, u32)) -> (u32, u32, u32) {
    let (a, b) = (image::open(a).expect("a").to_rgb8(), image::open(b).expect("b").to_rgb8());
    let (mut above, mut below, mut inside) = (0, 0, 0);
    for (x, y, p) in a.enumerate_pixels() {
        if p.0.iter().zip(b.get_pixel(x, y).0).any(|(u, v)| u.abs_diff(v) > 8) {
            if y < 180 {
                above += 1
            } else {
                below += 1
            }
            if (bbox.0..bbox.2).contains(&x) && (bbox.1..bbox.3).contains(&y) {
                inside += 1;
            }
        }
    }
    (above, below, inside)
}

/// The chrome sphere's screen box in the room's 640×360 frame (from its
/// centre and radius through the room's camera).
fn sphere_box(room: &Scene) -> (u32, u32, u32, u32) {
    let i = room.instances.iter().find(|i| i.node == "builtin:chrome_sphere").expect("sphere");
    let (c, r) = (i.world.w_axis.truncate(), 0.4);
    let vp = room.camera.view_proj(640.0 / 360.0);
    let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    for k in 0..8 {
        let p = c + r * Vec3::new([-1.0, 1.0][k & 1], [-1.0, 1.0][(k >> 1) & 1], [-1.0, 1.0][(k >> 2) & 1]);
        let q = vp * p.extend(1.0);
        let n = q.truncate() / q.w;
        let px = Vec3::new((n.x * 0.5 + 0.5) * 640.0, (0.5 - n.y * 0.5) * 360.0, 0.0);
        (lo, hi) = (lo.min(px), hi.max(px));
    }
    (lo.x.max(0.0) as u32, lo.y.max(0.0) as u32, hi.x.min(640.0) as u32, hi.y.min(360.0) as u32)
}

/// The room at frame 1, where the torus is reflected in the floor (the
/// planar pass) and in the chrome sphere (the dynamic cube), against its
/// golden reference, and against the same frame without each: the planar
/// pass changes only the floor (measured: 0 differing pixels above the
/// floor's horizon, about 1400 below it), the cube changes the sphere and
/// leaves it alone without it (the control).
#[test]
fn golden_room_with_the_torus_reflected_in_the_floor_and_the_sphere() {
    let on = cli_render("room-dynamic", &[]);
    let no_cube = cli_render("room-dynamic-nocube", &["--dynamic-cube", "off"]);
    let off = cli_render("room-dynamic-off", &["--dynamic", "off"]);
    let on_mean = common::compare_golden("room-dynamic", &on, 0.02);
    common::compare_golden("room-dynamic-off", &off, 0.02);
    common::compare_golden("room-dynamic-nocube", &no_cube, 0.02);
    eprintln!("room-dynamic: mean FLIP {on_mean:.5}");
    let sphere = sphere_box(&refllab::load_scene(None).expect("room"));
    let (above, below, in_sphere) = differing(&no_cube, &off, sphere);
    eprintln!("planar pass vs off: {above} differing pixels above row 180, {below} below, {in_sphere} in the sphere {sphere:?}");
    assert_eq!(above, 0, "the planar pass changed pixels outside the floor");
    assert!(below > 300, "the torus's reflection is missing from the floor ({below} px differ)");
    let (_, _, cube_sphere) = differing(&on, &no_cube, sphere);
    eprintln!("dynamic cube vs --dynamic-cube off: {cube_sphere} differing pixels in the sphere");
    assert!(cube_sphere > 20, "the torus's reflection is missing from the sphere ({cube_sphere} px differ)");
    let (_, on_below, _) = differing(&on, &off, sphere);
    assert!(on_below > 300, "the floor's reflection is missing with the cube on ({on_below} px)");
    // The control: the frame without the passes fails the dynamic reference where the two differ.
    if !common::blessing() {
        let (mean, selected, _) = common::golden_flip("room-dynamic", &off, common::Region::WhereDiffers("room-dynamic-off"));
        eprintln!("room-dynamic: control (--dynamic off) mean FLIP {mean:.5} over {selected} px");
        assert!(mean > 0.02, "--dynamic off passes the dynamic golden where they differ: {mean}");
        let (mean, selected, _) = common::golden_flip("room-dynamic", &no_cube, common::Region::WhereDiffers("room-dynamic-nocube"));
        eprintln!("room-dynamic: control (--dynamic-cube off) mean FLIP {mean:.5} over {selected} px");
        assert!(mean > 0.02, "--dynamic-cube off passes the dynamic golden where they differ: {mean}");
    }
}

/// Render the room (`still`: the torus held at its rest pose, still dynamic)
/// for 8 frames with `update`, a quarter second a frame; the image, the
/// faces the last frame drew, and its passes.
fn room_cube(still: bool, update: CubeUpdate) -> (Vec<u8>, (u32, u32), Vec<&'static str>) {
    let mut room = refllab::load_scene(None).expect("room");
    room.clock = refllab::scene::Clock::fixed(4.0).expect("clock");
    if still {
        room.instances.iter_mut().filter(|i| i.is_dynamic()).for_each(|i| i.motion = Some(Motion::Declared));
    }
    let ctx = ctx();
    let settings = RenderSettings { width: W, height: H, frames: 8, dynamic_cube: update, ..RenderSettings::default() };
    let mut r = ForwardRenderer::new(&ctx, &room, &settings).expect("renderer");
    let out = r.render(&room).expect("render");
    let (faces, passes) = (r.last_cube_faces(), r.last_frame_passes());
    drop(r);
    assert_eq!(ctx.debug_log().error_count(), 0, "{:#?}", ctx.debug_log().messages());
    (out.ldr_rgba8, faces, passes)
}

/// One-face redraws face `frame % 6` (all six on the first frame): after
/// six frames of a still pose every face is current, so frame 8 equals
/// every-frame's exactly. The control: with the torus moving (a quarter
/// second a frame) the stale faces show it where it was, and the two differ.
#[test]
fn one_face_matches_every_frame_for_a_still_pose_and_lags_a_moving_one() {
    let (every, faces, passes) = room_cube(true, CubeUpdate::EveryFrame);
    assert_eq!(faces, (0, 6));
    assert_eq!(passes, ["planar", "dynamic cube", "dynamic cube mips", "forward"]);
    let (one, faces, _) = room_cube(true, CubeUpdate::OneFace);
    assert_eq!(faces, (7 % 6, 1), "frame 7 redraws face 1");
    let max = every.iter().zip(&one).map(|(a, b)| a.abs_diff(*b)).max();
    assert_eq!(max, Some(0), "one-face after 8 frames of a still pose differs from every-frame");
    let (every, _, _) = room_cube(false, CubeUpdate::EveryFrame);
    let (one, _, _) = room_cube(false, CubeUpdate::OneFace);
    let differ = every.chunks(4).zip(one.chunks(4)).filter(|(a, b)| a.iter().zip(b.iter()).any(|(u, v)| u.abs_diff(*v) > 8)).count();
    eprintln!("moving torus: one-face vs every-frame differ in {differ} px");
    assert!(differ > 10, "one-face kept no stale face ({differ} px differ)");
    // And without the cube nothing of this changes: the sphere's reflection is the static one.
    let (off, faces, passes) = room_cube(false, CubeUpdate::Off);
    assert_eq!((faces, passes), ((0, 0), vec!["planar", "forward"]));
    let differ_off = every.chunks(4).zip(off.chunks(4)).filter(|(a, b)| a.iter().zip(b.iter()).any(|(u, v)| u.abs_diff(*v) > 8)).count();
    assert!(differ_off > 10, "every-frame drew nothing into the sphere ({differ_off} px differ from off)");
}

/// The blit steps make only the mip levels the reflectors' roughness can
/// reach (`passes::dynamic::levels_read`), and the frame is the one with
/// every level made, byte for byte: at 480×270 the room's polished floor
/// (0.04, LOD 0.28 of the full chain's eight levels) reads level 0 alone,
/// so its planar image has one level and no blit step (a shader that
/// blended in level 1 of the full chain would differ), and the cube's
/// targets (the dado rail, cabinet, bench, pedestal and sphere, at most
/// 0.45) four of its seven; a floor at 0.3 reads four planar levels; with
/// the cube's targets polished too, the cube has one level and no blit.
/// Mutation check: the planar chain made one level short of `levels_read`
/// differs in 835 px (two levels made for the polished floor's LOD 0.28,
/// before it read level 0 alone).
#[test]
fn the_dynamic_chains_cut_to_the_levels_read_change_no_pixel() {
    // The last case polishes the cube's targets too (0.05: LOD 0.3 of 7), so
    // the cube has one level and no blit step either.
    for (floor_roughness, polished, planar_made, cube_made) in
        [(None, false, (1, 1), (4, 7)), (Some(0.3), false, (4, 8), (4, 7)), (None, true, (1, 1), (1, 1))]
    {
        let mut room = common::room_with_floor(4.0, floor_roughness);
        if polished {
            room.materials
                .iter_mut()
                .filter(|m| m.roughness_factor > 0.05 && m.roughness_factor <= 0.5)
                .for_each(|m| m.roughness_factor = 0.05);
        }
        let frame = |dynamic_full_chains| {
            let ctx = ctx();
            let settings = RenderSettings { width: W, height: H, frames: 8, dynamic_full_chains, ..RenderSettings::default() };
            let mut r = ForwardRenderer::new(&ctx, &room, &settings).expect("renderer");
            let out = r.render(&room).expect("render");
            let (chains, passes) = (r.dynamic_chains(), r.last_frame_passes());
            drop(r);
            assert_eq!(ctx.debug_log().error_count(), 0, "{:#?}", ctx.debug_log().messages());
            (out.ldr_rgba8, chains, passes)
        };
        let (cut, chains, passes) = frame(false);
        assert_eq!((chains.planar, chains.cube), (Some(planar_made), Some(cube_made)), "floor {floor_roughness:?}, polished {polished}");
        let steps = |made: (u32, u32), pass: &'static str, mips: &'static str| if made.1 > 1 { vec![pass, mips] } else { vec![pass] };
        let want =
            [steps(planar_made, "planar", "planar mips"), steps(cube_made, "dynamic cube", "dynamic cube mips"), vec!["forward"]].concat();
        assert_eq!(passes, want);
        let (full, chains, _) = frame(true);
        assert_eq!((chains.planar, chains.cube), (Some((8, 8)), Some((7, 7))));
        let differ = cut.chunks(4).zip(full.chunks(4)).filter(|(a, b)| a != b).count();
        assert_eq!(
            differ, 0,
            "floor {floor_roughness:?}, polished {polished}: {differ} px differ between the cut chains and the full ones"
        );
    }
}

/// The spread (radius of gyration, px) of the magenta that `img` adds to
/// `base` in a window below the sphere at `near`, and the weight it found.
fn spread(img: &[u8], base: &[u8], near: (f32, f32), top: f32) -> (f32, f64) {
    let m = |p: &[u8]| (f64::from(p[0]) + f64::from(p[2])) / 2.0 - f64::from(p[1]);
    let mut pts = Vec::new();
    for y in (top.max(0.0) as u32)..H {
        for x in 0..W {
            if (x as f32 - near.0).abs() > 80.0 {
                continue;
            }
            let i = ((y * W + x) * 4) as usize;
            let w = (m(&img[i..i + 4]) - m(&base[i..i + 4])).max(0.0);
            if w > 2.0 {
                pts.push((x as f64, y as f64, w));
            }
        }
    }
    let total: f64 = pts.iter().map(|p| p.2).sum();
    let (cx, cy) = (pts.iter().map(|p| p.0 * p.2).sum::<f64>() / total, pts.iter().map(|p| p.1 * p.2).sum::<f64>() / total);
    let r2 = pts.iter().map(|p| ((p.0 - cx).powi(2) + (p.1 - cy).powi(2)) * p.2).sum::<f64>() / total;
    (r2.sqrt() as f32, total)
}

/// The dynamic reflection blurs with roughness: its spread grows from a
/// polished floor (where it is as sharp as the sphere itself) to a rough one,
/// because the planar image is sampled at the cube's roughness-to-LOD over
/// its mip chain. (The static reflection of the same sphere cannot be the
/// yardstick here: the box projection places an object inside the box
/// elsewhere, so it is not in the window; see the report.)
#[test]
fn a_rough_floor_blurs_the_dynamic_reflection() {
    let eye = (Vec3::new(0.0, 1.7, 3.0), Vec3::new(0.0, 0.2, -1.0));
    let mut rows = Vec::new();
    for roughness in [0.03, 0.25, 0.5] {
        let (mut s, floor) = mirror_room(roughness);
        s.camera.view = Mat4::look_at_rh(eye.0 + Vec3::Y * floor, eye.1 + Vec3::Y * floor, Vec3::Y);
        let base = render(&s, &settings()).0;
        let c = Vec3::new(0.0, floor + 0.45, -1.0);
        sphere(&mut s, c, 0.15, [4.0, 0.0, 4.0]);
        let (img, passes) = render(&s, &settings());
        // The polished floor's image has one level and no blit step; the rough ones a chain.
        let chain = if roughness < 0.05 { vec!["planar", "forward"] } else { vec!["planar", "planar mips", "forward"] };
        assert_eq!(passes, chain, "roughness {roughness}");
        let (direct, mirrored) = (pixel(&s, c), pixel(&s, Vec3::new(c.x, 2.0 * floor - c.y, c.z)));
        let mid = (direct.1 + mirrored.1) / 2.0;
        let (reflected, weight) = spread(&img, &base, mirrored, mid);
        assert!(weight > 100.0, "no reflection found (roughness {roughness})");
        // The direct sphere, above the midline: the sharpness the mirror should match.
        let mut upper = img.clone();
        upper[(mid as usize * W as usize * 4)..].fill(0);
        let mut upper_base = base.clone();
        upper_base[(mid as usize * W as usize * 4)..].fill(0);
        let (sphere_spread, _) = spread(&upper, &upper_base, direct, 0.0);
        println!("roughness {roughness}: reflection spread {reflected:.2} px, the sphere itself {sphere_spread:.2} px");
        rows.push((roughness, reflected, sphere_spread));
    }
    // Polished: the reflection is about as sharp as the sphere (the control that the measure sees sharpness).
    assert!(rows[0].1 < 1.5 * rows[0].2, "{rows:?}");
    // Rougher floors blur it more (measured 5.86, 6.47, 8.51 px against the sphere's 5.85).
    for w in rows.windows(2) {
        assert!(w[1].1 > w[0].1 * 1.05, "{rows:?}");
    }
    assert!(rows[2].1 > 1.3 * rows[0].1, "{rows:?}");
}
