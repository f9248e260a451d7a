//! The rasterizer's material and lighting model (shaders/mesh.wgsl), in f64,
//! and the GGX lobe the truth integrates.
//!
//! Why a port and not a new model: the truth must differ from the renderer
//! only where the reflection technique approximates (the probe's box, its
//! texels, its prefilter, the split sum), so everything else is the same
//! formula: Lambert plus GGX with height-correlated Smith and Schlick,
//! punctual lights with the KHR_lights_punctual range window and no shadows
//! (the rasterizer has none), the flat ambient term, emissive, and the
//! default key light of a scene without lights (`vk/draw.rs`
//! `frame_uniforms`). Textures are sampled at level 0, bilinear (or nearest,
//! per the sampler's magnification filter), with the sampler's wrap, sRGB
//! decoded before filtering as the GPU's sRGB formats do: a ray has no
//! screen-space footprint, so the truth takes the unfiltered texture the
//! mip chain approximates.

use std::f64::consts::PI;

use glam::{DVec2, DVec3};

use super::geometry::SurfaceHit;
use crate::scene::{ColorSpace, Filter, LightKind, Scene, TextureRef, Wrap};

/// The distant environment a ray that leaves the scene sees: `vk/probe_sets.rs`
/// `SKY`, what the renderer shows where no probe saw geometry.
pub const SKY: [f64; 3] = [0.1, 0.1, 0.11];
/// `vk/draw.rs` `frame_uniforms`: the ambient radiance with scene lights, and without.
pub const AMBIENT_LIT: [f64; 3] = [0.1, 0.1, 0.11];
pub const AMBIENT_DEFAULT: [f64; 3] = [0.3, 0.3, 0.32];
/// The default key light (travel direction, colour × intensity) of a scene without lights.
pub const KEY_LIGHT: ([f64; 3], f64) = ([-0.4, -1.0, -0.6], 3.0);
/// The shader's `MAX_LIGHTS`.
pub const MAX_LIGHTS: usize = 4;
/// The shader's lower clamp on roughness.
pub const MIN_ROUGHNESS: f64 = 0.03;

/// A surface's material after its textures, as `fs_main` computes it.
pub struct Shading {
    pub base: [f64; 4],
    pub metallic: f64,
    /// Clamped to [MIN_ROUGHNESS, 1] like the shader.
    pub roughness: f64,
    pub ao: f64,
    pub emissive: DVec3,
    /// The shading normal (normal map applied), on the viewer's side for a back face.
    pub normal: DVec3,
    pub f0: DVec3,
    pub diffuse: DVec3,
    /// `extras.refllab.reflection` (1 when absent).
    pub reflection: f64,
}

fn srgb_to_linear(c: f64) -> f64 {
    if c <= 0.04045 { c / 12.92 } else { ((c + 0.055) / 1.055).powf(2.4) }
}

/// [`srgb_to_linear`] of every 8-bit value: texels are decoded by table, since
/// `powf` per texel was an eighth of the truth's time.
fn srgb_table() -> &'static [f64; 256] {
    static TABLE: std::sync::OnceLock<[f64; 256]> = std::sync::OnceLock::new();
    TABLE.get_or_init(|| std::array::from_fn(|i| srgb_to_linear(i as f64 / 255.0)))
}

fn wrap(i: i64, n: i64, mode: Wrap) -> usize {
    (match mode {
        Wrap::Repeat => i.rem_euclid(n),
        Wrap::ClampToEdge => i.clamp(0, n - 1),
        Wrap::MirroredRepeat => {
            let m = i.rem_euclid(2 * n);
            if m < n { m } else { 2 * n - 1 - m }
        }
    }) as usize
}

/// A texture's RGBA at `uv`, linear, level 0; `None` (no texture) reads as
/// white, the renderer's default texel.
pub fn sample(scene: &Scene, tex: Option<TextureRef>, uv: DVec2) -> [f64; 4] {
    let Some(t) = tex.and_then(|r| scene.textures.get(r.texture)) else { return [1.0; 4] };
    let Some(img) = scene.images.get(t.image).filter(|i| i.width > 0 && i.height > 0) else { return [1.0; 4] };
    let (w, h) = (i64::from(img.width), i64::from(img.height));
    let texel = |x: i64, y: i64| -> [f64; 4] {
        let i = (wrap(y, h, t.sampler.wrap_v) * img.width as usize + wrap(x, w, t.sampler.wrap_u)) * 4;
        let c: [f64; 4] = std::array::from_fn(|k| f64::from(img.rgba8[i + k]) / 255.0);
        match t.color_space {
            ColorSpace::Srgb => {
                let lin = srgb_table();
                [lin[usize::from(img.rgba8[i])], lin[usize::from(img.rgba8[i + 1])], lin[usize::from(img.rgba8[i + 2])], c[3]]
            }
            ColorSpace::Linear => c,
        }
    };
    let (x, y) = (uv.x * w as f64 - 0.5, uv.y * h as f64 - 0.5);
    if t.sampler.mag == Filter::Nearest {
        return texel((x + 0.5).floor() as i64, (y + 0.5).floor() as i64);
    }
    let (x0, y0) = (x.floor(), y.floor());
    let (fx, fy) = (x - x0, y - y0);
    let (x0, y0) = (x0 as i64, y0 as i64);
    let (a, b, c, d) = (texel(x0, y0), texel(x0 + 1, y0), texel(x0, y0 + 1), texel(x0 + 1, y0 + 1));
    std::array::from_fn(|k| (a[k] * (1.0 - fx) + b[k] * fx) * (1.0 - fy) + (c[k] * (1.0 - fx) + d[k] * fx) * fy)
}

/// The base colour's alpha at a hit (the MASK test).
pub fn base_alpha(scene: &Scene, s: &SurfaceHit) -> f64 {
    let m = &scene.materials[s.material];
    sample(scene, m.base_color_texture, s.uv)[3] * f64::from(m.base_color_factor[3]) * s.color.w
}

/// `shading_normal` of mesh.wgsl: the vertex tangent frame when there are
/// tangents, else the cotangent frame the shader builds from screen-space
/// derivatives, here from the triangle's edges (the same frame: it is
/// invariant to which two directions in the plane are used, up to the sign
/// the edge order fixes).
fn shading_normal(scene: &Scene, s: &SurfaceHit) -> DVec3 {
    let m = &scene.materials[s.material];
    let n = s.normal;
    if m.normal_texture.is_none() {
        return n;
    }
    let t = sample(scene, m.normal_texture, s.uv);
    let scale = f64::from(m.normal_scale);
    let scaled = DVec3::new((t[0] * 2.0 - 1.0) * scale, (t[1] * 2.0 - 1.0) * scale, t[2] * 2.0 - 1.0).normalize_or_zero();
    let (tt, bb) = if s.tangent.w != 0.0 {
        let tg = s.tangent.truncate();
        let tt = (tg - n * n.dot(tg)).normalize_or_zero();
        (tt, n.cross(tt) * s.tangent.w)
    } else {
        // Screen derivatives (x right, y down) span the plane with dp1 × dp2 facing away from the viewer.
        let (e1, e2) = s.edges;
        let ((dp1, duv1), (dp2, duv2)) =
            if e1.cross(e2).dot(n) < 0.0 { ((e1, s.duv.0), (e2, s.duv.1)) } else { ((e2, s.duv.1), (e1, s.duv.0)) };
        let (p2, p1) = (dp2.cross(n), n.cross(dp1));
        let tt = p2 * duv1.x + p1 * duv2.x;
        let bb = p2 * duv1.y + p1 * duv2.y;
        let inv = 1.0 / tt.length_squared().max(bb.length_squared()).max(1e-20).sqrt();
        (tt * inv, -bb * inv)
    };
    let mapped = tt * scaled.x + bb * scaled.y + n * scaled.z;
    if mapped.length_squared() < 1e-12 { n } else { mapped.normalize() }
}

/// The material at a hit, textures applied (the top of `fs_main`).
pub fn shading(scene: &Scene, s: &SurfaceHit) -> Shading {
    let m = &scene.materials[s.material];
    let tex = sample(scene, m.base_color_texture, s.uv);
    let base: [f64; 4] = std::array::from_fn(|k| tex[k] * f64::from(m.base_color_factor[k]) * s.color[k]);
    let mr = sample(scene, m.metallic_roughness_texture, s.uv);
    let metallic = (f64::from(m.metallic_factor) * mr[2]).clamp(0.0, 1.0);
    let roughness = (f64::from(m.roughness_factor) * mr[1]).clamp(MIN_ROUGHNESS, 1.0);
    let ao = 1.0 + f64::from(m.occlusion_strength) * (sample(scene, m.occlusion_texture, s.uv)[0] - 1.0);
    let e = sample(scene, m.emissive_texture, s.uv);
    let emissive = DVec3::new(e[0], e[1], e[2]) * DVec3::from(m.emissive_factor.map(f64::from));
    let rgb = DVec3::new(base[0], base[1], base[2]);
    Shading {
        base,
        metallic,
        roughness,
        ao,
        emissive,
        normal: shading_normal(scene, s),
        f0: DVec3::splat(0.04).lerp(rgb, metallic),
        diffuse: rgb * (1.0 - metallic),
        reflection: f64::from(m.reflection.unwrap_or(1.0)),
    }
}

pub fn d_ggx(n_h: f64, a: f64) -> f64 {
    let a2 = a * a;
    let d = n_h * n_h * (a2 - 1.0) + 1.0;
    a2 / (PI * d * d)
}

/// Height-correlated Smith visibility, including 1 / (4 n·l n·v).
pub fn v_smith(n_v: f64, n_l: f64, a: f64) -> f64 {
    let a2 = a * a;
    let gv = n_l * (n_v * n_v * (1.0 - a2) + a2).sqrt();
    let gl = n_v * (n_l * n_l * (1.0 - a2) + a2).sqrt();
    0.5 / (gv + gl).max(1e-5)
}

pub fn fresnel_schlick(f0: DVec3, v_h: f64) -> DVec3 {
    f0 + (DVec3::ONE - f0) * (1.0 - v_h).powi(5)
}

/// Karis' analytic split-sum fit, `env_brdf_approx` of mesh.wgsl.
pub fn env_brdf_approx(f0: DVec3, roughness: f64, n_v: f64) -> DVec3 {
    let r = [1.0 - roughness, roughness * -0.0275 + 0.0425, roughness * -0.572 + 1.04, roughness * 0.022 - 0.04];
    let a004 = (r[0] * r[0]).min((-9.28 * n_v).exp2()) * r[0] + r[1];
    let (ab_x, ab_y) = (-1.04 * a004 + r[2], 1.04 * a004 + r[3]);
    f0 * ab_x + DVec3::splat(ab_y)
}

/// The lights `fs_main` loops over, as (world position or travel direction, is point, colour × intensity, range or 0).
fn lights(scene: &Scene) -> (Vec<(DVec3, bool, DVec3, f64)>, DVec3) {
    if scene.lights.is_empty() {
        let (d, c) = KEY_LIGHT;
        return (vec![(DVec3::from(d).normalize(), false, DVec3::splat(c), 0.0)], DVec3::from(AMBIENT_DEFAULT));
    }
    let l = scene.lights.iter().take(MAX_LIGHTS).map(|l| {
        let c = (l.color * l.intensity).as_dvec3();
        match l.kind {
            LightKind::Directional { direction } => (direction.as_dvec3(), false, c, 0.0),
            LightKind::Point { position, range } => (position.as_dvec3() + scene.anchor, true, c, f64::from(range.unwrap_or(0.0))),
        }
    });
    (l.collect(), DVec3::from(AMBIENT_LIT))
}

/// Emissive, ambient and direct light leaving a surface towards `v` (unit,
/// from the surface): `fs_main`'s colour before its reflection term.
pub fn direct(scene: &Scene, sh: &Shading, p: DVec3, v: DVec3) -> DVec3 {
    let n = sh.normal;
    let n_v = n.dot(v).abs().max(1e-4);
    let a = sh.roughness * sh.roughness;
    let (lights, ambient) = lights(scene);
    let mut color = ambient * sh.diffuse * sh.ao + sh.emissive;
    for (pos, point, c, range) in lights {
        let (l, radiance) = if point {
            let to = pos - p;
            let d2 = to.length_squared().max(1e-8);
            let window = if range > 0.0 {
                let r = d2 / (range * range);
                (1.0 - r * r).clamp(0.0, 1.0)
            } else {
                1.0
            };
            (to / d2.sqrt(), c * window / d2)
        } else {
            (-pos.normalize(), c)
        };
        let n_l = n.dot(l);
        if n_l <= 0.0 {
            continue;
        }
        let h = (l + v).normalize();
        let f = fresnel_schlick(sh.f0, v.dot(h).max(0.0));
        let spec = f * d_ggx(n.dot(h).max(0.0), a) * v_smith(n_v, n_l, a);
        let diff = (DVec3::ONE - f) * sh.diffuse / PI;
        color += (diff + spec) * radiance * n_l;
    }
    color
}

/// Smith G1 of the GGX lobe for a direction at cosine `c` to the normal.
fn g1(c: f64, a: f64) -> f64 {
    2.0 * c / (c + (a * a + (1.0 - a * a) * c * c).sqrt())
}

/// An orthonormal basis (t, b) around unit `n`.
fn basis(n: DVec3) -> (DVec3, DVec3) {
    let t = if n.x.abs() < 0.9 { DVec3::X } else { DVec3::Y };
    let t = (t - n * n.dot(t)).normalize();
    (t, n.cross(t))
}

/// One sample of the specular lobe at a surface seen from `v` (unit, on the
/// normal's side): a light direction drawn from the GGX distribution of
/// visible normals (Heitz 2018) and its weight f·cos / pdf, which for
/// height-correlated Smith is F · G2 / G1(v). A weight of zero means the
/// sample fell below the horizon.
pub fn sample_lobe(n: DVec3, v: DVec3, f0: DVec3, a: f64, u1: f64, u2: f64) -> (DVec3, DVec3) {
    let (t, b) = basis(n);
    let vl = DVec3::new(v.dot(t), v.dot(b), v.dot(n));
    let vh = DVec3::new(a * vl.x, a * vl.y, vl.z).normalize();
    let len2 = vh.x * vh.x + vh.y * vh.y;
    let t1 = if len2 > 0.0 { DVec3::new(-vh.y, vh.x, 0.0) / len2.sqrt() } else { DVec3::X };
    let t2 = vh.cross(t1);
    let r = u1.sqrt();
    let phi = 2.0 * PI * u2;
    let p1 = r * phi.cos();
    let s = 0.5 * (1.0 + vh.z);
    let p2 = (1.0 - s) * (1.0 - p1 * p1).sqrt() + s * r * phi.sin();
    let nh = t1 * p1 + t2 * p2 + vh * (1.0 - p1 * p1 - p2 * p2).max(0.0).sqrt();
    let hl = DVec3::new(a * nh.x, a * nh.y, nh.z.max(0.0)).normalize();
    let h = t * hl.x + b * hl.y + n * hl.z;
    let l = 2.0 * v.dot(h) * h - v;
    let (n_l, n_v) = (n.dot(l), vl.z);
    if n_l <= 0.0 {
        return (l, DVec3::ZERO);
    }
    let g2 = v_smith(n_v, n_l, a) * 4.0 * n_l * n_v;
    (l, fresnel_schlick(f0, v.dot(h).max(0.0)) * g2 / g1(n_v, a))
}
