//! Two rooms joined by a doorway, a probe per room (tests/data/doorway.gltf,
//! written by tests/data/doorway.py), against an f64 ray tracer.
//!
//! Every wall and ceiling is a flat emissive colour of its own and both
//! floors are white mirrors, so what a floor pixel must show is the colour
//! of the wall that the ray, traced from the eye and mirrored off the floor,
//! reaches first: a reflection taken from the wrong probe (or the wrong
//! wall) is a wrong colour, and one taken from a metal the bake left black
//! is black. The camera stands in room A and looks through the doorway.
//!
//! What this guards: a floor in front of the doorway reflects room B through
//! it; before the bake had bounces, probe A saw room B's mirror floor black
//! (a metal lit by nothing in the first bake pass) and the strip in front of
//! the door reflected black.

use glam::{DMat4, DVec3, Vec4Swizzles};
use refllab::passes::bake::Prefilter;
use refllab::passes::forward::ReflectionMode;
use refllab::render::RenderSettings;
use refllab::scene::Scene;
use refllab::vk::{Context, ContextOptions, ForwardRenderer};

const W: u32 = 192;
const H: u32 = 108;

fn scene() -> Scene {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/doorway.gltf");
    refllab::load_scene(Some(&path)).expect("tests/data/doorway.gltf")
}

/// One triangle in world space (f64): corners, vertex normals, material.
struct Tri {
    p: [DVec3; 3],
    n: [DVec3; 3],
    material: usize,
}

fn triangles(s: &Scene) -> Vec<Tri> {
    let mut out = Vec::new();
    for inst in &s.instances {
        let mesh = &s.meshes[inst.mesh];
        let world = inst.world.as_dmat4();
        let normal = glam::DMat3::from_mat4(world).inverse().transpose();
        for t in mesh.indices.chunks_exact(3) {
            let v = |i: u32| &mesh.vertices[i as usize];
            let corners = [t[0], t[1], t[2]];
            let p = corners.map(|i| world.transform_point3(glam::Vec3::from(v(i).position).as_dvec3()));
            let n = corners.map(|i| (normal * glam::Vec3::from(v(i).normal).as_dvec3()).normalize());
            out.push(Tri { p, n, material: mesh.material });
        }
    }
    out
}

/// The nearest hit along `o + t·d` (t > 1e-7): (t, triangle, interpolated normal).
fn hit(tris: &[Tri], o: DVec3, d: DVec3) -> Option<(f64, &Tri, DVec3)> {
    let mut best: Option<(f64, &Tri, DVec3)> = None;
    for tri in tris {
        let (e1, e2) = (tri.p[1] - tri.p[0], tri.p[2] - tri.p[0]);
        let q = d.cross(e2);
        let det = e1.dot(q);
        if det.abs() < 1e-14 {
            continue;
        }
        let s = o - tri.p[0];
        let u = s.dot(q) / det;
        let r = s.cross(e1);
        let v = d.dot(r) / det;
        let t = e2.dot(r) / det;
        if u < 0.0 || v < 0.0 || u + v > 1.0 || t <= 1e-7 {
            continue;
        }
        if best.is_none_or(|(bt, _, _)| t < bt) {
            let n = (tri.n[0] * (1.0 - u - v) + tri.n[1] * u + tri.n[2] * v).normalize();
            best = Some((t, tri, n));
        }
    }
    best
}

fn is_mirror(s: &Scene, material: usize) -> bool {
    let m = &s.materials[material];
    m.metallic_factor == 1.0 && m.roughness_factor == 0.0
}

/// What a mirror's pixel shows, traced through up to four mirrors.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Surface {
    FloorA,
    FloorB,
    Sphere,
}

/// What a pixel must show: (the mirror it sees first, the emissive
/// material at the end of the mirrored path, whether that path met another
/// mirror on the way). None when the pixel sees no
/// mirror, the path ends on no emitter, or its four sub-pixel rays disagree
/// (an edge in the reflection).
fn truth(s: &Scene, tris: &[Tri], inv: DMat4, eye: DVec3, x: u32, y: u32) -> Option<(Surface, usize, bool)> {
    let mut seen = None;
    for (dx, dy) in [(0.25, 0.25), (0.75, 0.25), (0.25, 0.75), (0.75, 0.75)] {
        let ndc = DVec3::new((x as f64 + dx) / W as f64 * 2.0 - 1.0, 1.0 - (y as f64 + dy) / H as f64 * 2.0, 0.5);
        let far = inv * ndc.extend(1.0);
        let mut d = (far.xyz() / far.w - eye).normalize();
        let (t, first, n) = hit(tris, eye, d)?;
        if !is_mirror(s, first.material) {
            return None;
        }
        let mut p = eye + d * t;
        let surface = match (s.materials[first.material].name.as_str(), p.x < 0.0) {
            ("chrome", _) => Surface::Sphere,
            (_, true) => Surface::FloorA,
            (_, false) => Surface::FloorB,
        };
        d -= 2.0 * d.dot(n) * n;
        let mut end = None;
        for hop in 0..4 {
            let (t, tri, n) = hit(tris, p, d)?;
            if !is_mirror(s, tri.material) {
                end = Some((tri.material, hop > 0));
                break;
            }
            p += d * t;
            d -= 2.0 * d.dot(n) * n;
        }
        let (wall, via) = end?;
        let got = (surface, wall, via);
        if seen.is_some_and(|s| s != got) {
            return None;
        }
        seen = Some(got);
    }
    seen
}

/// Per mirror pixel of the view: (index, surface, the wall it must show,
/// whether it shows it through a second mirror).
fn mirror_truth(s: &Scene) -> Vec<(usize, Surface, usize, bool)> {
    let tris = triangles(s);
    let inv = (s.camera.proj_matrix(W as f32 / H as f32).as_dmat4() * s.camera.view.as_dmat4()).inverse();
    let eye = s.camera.view.as_dmat4().inverse().w_axis.xyz();
    let mut out = Vec::new();
    for y in 0..H {
        for x in 0..W {
            if let Some((surface, wall, via)) = truth(s, &tris, inv, eye, x, y) {
                out.push(((y * W + x) as usize, surface, wall, via));
            }
        }
    }
    out
}

fn render(s: &Scene, bounces: u32) -> Vec<[f32; 3]> {
    let ctx = Context::new(&ContextOptions::default()).expect("lavapipe: apt-get install mesa-vulkan-drivers");
    let settings = RenderSettings {
        width: W,
        height: H,
        hdr_readback: true,
        reflections: ReflectionMode::Local,
        prefilter: Prefilter::GGX,
        bake_bounces: bounces,
        ..RenderSettings::default()
    };
    let mut r = ForwardRenderer::new(&ctx, s, &settings).expect("renderer");
    assert_eq!(r.probe_count(), s.probes.len().max(1));
    assert_eq!(r.bake_passes(), 1 + bounces);
    let out = r.render(s).expect("render");
    assert_eq!(out.non_finite_count(), Some(0));
    out.hdr_rgb.expect("hdr")
}

/// The emissive material whose chromaticity is nearest the pixel's, or
/// None when the pixel is dark (under a quarter of that wall's brightness).
fn classify(s: &Scene, rgb: [f32; 3]) -> Option<usize> {
    let sum = rgb.iter().sum::<f32>().max(1e-6);
    let c = rgb.map(|v| v / sum);
    let walls = (0..s.materials.len()).filter(|&m| s.materials[m].emissive_factor.iter().sum::<f32>() > 0.0);
    let dist = |m: usize| {
        let e = s.materials[m].emissive_factor;
        let es: f32 = e.iter().sum();
        (0..3).map(|i| (c[i] - e[i] / es).powi(2)).sum::<f32>()
    };
    let m = walls.min_by(|&a, &b| dist(a).total_cmp(&dist(b)))?;
    (sum >= 0.25 * s.materials[m].emissive_factor.iter().sum::<f32>()).then_some(m)
}

struct Agreement {
    /// Pixels of room A's floor, room B's floor and the sphere compared
    /// (for the floors, those that see a wall directly in the mirror).
    n: [usize; 3],
    /// Share of them reflecting the wall the tracer says.
    share: [f64; 3],
    /// Floor pixels of room A whose reflection leaves through the doorway
    /// (the truth is a room B wall or ceiling), and the share that agree.
    through_door: (usize, f64),
    /// Mirror pixels darker than a quarter of the wall they must show.
    dark: usize,
    /// Floor pixels whose reflection shows the sphere (a wall seen in a
    /// second mirror), and the share that agree: a local cubemap places
    /// what it saw on its box, so an object inside the room is where the
    /// technique is approximate.
    via_sphere: (usize, f64),
}

fn agreement(s: &Scene, truth: &[(usize, Surface, usize, bool)], hdr: &[[f32; 3]]) -> Agreement {
    let room_b = |m: usize| s.materials[m].name.starts_with("b_");
    let (mut n, mut agree, mut door, mut door_ok, mut dark, mut via, mut via_ok) = ([0usize; 3], [0usize; 3], 0, 0, 0, 0, 0);
    for &(i, surface, wall, through_mirror) in truth {
        let got = classify(s, hdr[i]);
        dark += usize::from(got.is_none());
        if surface != Surface::Sphere && through_mirror {
            via += 1;
            via_ok += usize::from(got == Some(wall));
            continue;
        }
        let k = surface as usize;
        n[k] += 1;
        agree[k] += usize::from(got == Some(wall));
        if surface == Surface::FloorA && room_b(wall) {
            door += 1;
            door_ok += usize::from(got == Some(wall));
        }
    }
    let share = |k: usize| agree[k] as f64 / n[k].max(1) as f64;
    let ratio = |a: usize, n: usize| a as f64 / n.max(1) as f64;
    Agreement {
        n,
        share: [share(0), share(1), share(2)],
        through_door: (door, ratio(door_ok, door)),
        dark,
        via_sphere: (via, ratio(via_ok, via)),
    }
}

impl std::fmt::Display for Agreement {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "floor A {} px {:.1}%, floor B {} px {:.1}%, sphere {} px {:.1}%, through the door {} px {:.1}%, floor showing the sphere {} px {:.1}%, dark {}",
            self.n[0],
            self.share[0] * 100.0,
            self.n[1],
            self.share[1] * 100.0,
            self.n[2],
            self.share[2] * 100.0,
            self.through_door.0,
            self.through_door.1 * 100.0,
            self.via_sphere.0,
            self.via_sphere.1 * 100.0,
            self.dark
        )
    }
}

/// Agreement per surface, and what the bounces buy. Measured (192×108,
/// GGX, 128² probes): floors 98.9% (A) and 100% (B) at every bounce count,
/// through the doorway 97.2%; the sphere 63.6% with no bounce (its lower
/// half shows the floor, which the first bake pass saw black: 901 dark
/// pixels), 90.2% with one and two (5 and 0 dark pixels).
#[test]
fn the_doorway_reflects_the_room_behind_it() {
    let s = scene();
    assert_eq!(s.probes.len(), 2, "two probes declared in node extras");
    let truth = mirror_truth(&s);
    let report: Vec<Agreement> = [0, 1, 2].map(|b| agreement(&s, &truth, &render(&s, b))).into_iter().collect();
    for (b, a) in report.iter().enumerate() {
        eprintln!("two probes, {b} bounce(s): {a}");
    }
    let [none, one, two] = [&report[0], &report[1], &report[2]];
    assert!(
        one.n[0] > 3000 && one.n[1] > 300 && one.n[2] > 300 && one.through_door.0 > 300,
        "the view must show both floors, the sphere and the doorway strip: {one}"
    );
    for (b, a) in report.iter().enumerate() {
        assert!(a.share[0] > 0.97 && a.share[1] > 0.97, "{b} bounce(s): {a}");
        assert!(a.through_door.1 > 0.95, "{b} bounce(s): the doorway strip: {a}");
    }
    // Bounces: the sphere's reflection of the mirror floor.
    assert!(none.share[2] < 0.75 && none.dark > 300, "without a bounce the floor in the bake is black: {none}");
    for a in [one, two] {
        assert!(a.share[2] > 0.85 && a.dark < 20, "{a}");
    }
}

/// Negative controls: the same measure must reject a scene whose second
/// probe is gone (room B's floor then takes room A's probe and its outside
/// fallback) and one probe spanning both rooms (the default probe: the
/// doorway strip and the walls no longer line up).
#[test]
fn the_measure_sees_a_missing_or_merged_probe() {
    let s = scene();
    let truth = mirror_truth(&s);
    let mut only_a = s.clone();
    only_a.probes.truncate(1);
    let a = agreement(&only_a, &truth, &render(&only_a, 1));
    eprintln!("probe B removed: {a}");
    assert!(a.share[1] < 0.8, "room B's floor without its probe: {a}");
    let mut merged = s.clone();
    merged.probes.clear();
    let m = agreement(&merged, &truth, &render(&merged, 1));
    eprintln!("one probe for both rooms: {m}");
    assert!(m.share[0] < 0.9 || m.through_door.1 < 0.9, "one probe for both rooms: {m}");
}

/// The blend zone: floor pixels within 0.5 of the shared face x = 0, in the
/// doorway (|z| < 1.5), where room A's probe hands over to room B's. Where
/// two neighbouring pixels must show the same wall, their colours must not
/// step: a seam between the probes (or a black texel) would. Measured: the
/// largest relative step 0.064 over 470 pairs, median 0.0002; with room B's
/// probe removed the same pairs step by up to 0.99.
#[test]
fn the_blend_zone_at_the_doorway_has_no_seam() {
    let s = scene();
    let tris = triangles(&s);
    let inv = (s.camera.proj_matrix(W as f32 / H as f32).as_dmat4() * s.camera.view.as_dmat4()).inverse();
    let eye = s.camera.view.as_dmat4().inverse().w_axis.xyz();
    // Per pixel: the wall it must show, when its centre ray meets a floor in the zone.
    let zone: Vec<Option<usize>> = (0..W * H)
        .map(|i| {
            let (x, y) = (i % W, i / W);
            let ndc = DVec3::new((x as f64 + 0.5) / W as f64 * 2.0 - 1.0, 1.0 - (y as f64 + 0.5) / H as f64 * 2.0, 0.5);
            let far = inv * ndc.extend(1.0);
            let d = (far.xyz() / far.w - eye).normalize();
            let (t, first, _) = hit(&tris, eye, d)?;
            let p = eye + d * t;
            let in_zone = s.materials[first.material].name == "mirror" && p.x.abs() < 0.5 && p.z.abs() < 1.5;
            in_zone.then(|| truth(&s, &tris, inv, eye, x, y)).flatten().filter(|t| !t.2).map(|t| t.1)
        })
        .collect();
    let steps = |hdr: &[[f32; 3]]| {
        let mut out = Vec::new();
        for i in 0..(W * H) as usize {
            for j in [i + 1, i + W as usize] {
                let (Some(a), Some(b)) = (zone[i], zone.get(j).copied().flatten()) else { continue };
                if a != b || (j == i + 1 && j % W as usize == 0) {
                    continue;
                }
                let (ca, cb) = (glam::Vec3::from(hdr[i]), glam::Vec3::from(hdr[j]));
                out.push((ca - cb).length() / ca.length().max(cb.length()).max(1e-3));
            }
        }
        out.sort_by(f32::total_cmp);
        out
    };
    let two = steps(&render(&s, 1));
    let (worst, median) = (two.last().copied().unwrap_or(0.0), two.get(two.len() / 2).copied().unwrap_or(0.0));
    eprintln!("blend zone: {} neighbouring pairs, largest relative step {worst:.3}, median {median:.4}", two.len());
    let mut only_a = s.clone();
    only_a.probes.truncate(1);
    let control = steps(&render(&only_a, 1));
    let control_worst = control.last().copied().unwrap_or(0.0);
    eprintln!("blend zone with room B's probe removed: largest relative step {control_worst:.3}");
    assert!(two.len() > 200, "the zone must be in view: {} pairs", two.len());
    assert!(worst < 0.1 && median < 0.01, "a seam in the blend zone: step {worst}, median {median}");
    assert!(control_worst > 0.3, "the measure must see a seam when a probe is missing: {control_worst}");
}
