//! Procedural textures for the built-in room.
//!
//! Why procedural: the default scene must render with nothing on disk, and it
//! must be bit-for-bit reproducible so golden images and probe bakes compare
//! across runs and machines. So there is no RNG crate and no float-order
//! sensitive state: every texel is a pure function of its coordinates through
//! a small integer hash.
//!
//! Why these patterns: a local-cubemap reflection is judged by whether the
//! reflected image lines up with the geometry it reflects. Strong, regular,
//! high-contrast structure (brick courses, tile grout, panel frames, window
//! mullions) makes a misaligned reflection (an infinite cubemap, a wrong probe
//! box) obvious where smooth gradients would hide it. Wall albedos are neutral
//! and tinted per wall by the material's factor, so four distinct wall colours
//! cost one image each for bricks and panels.
//!
//! Every tiling image is seamless (noise lattices and brick bonds wrap at the
//! edge) because walls sample it with REPEAT. Colours are authored as sRGB
//! bytes, to be used with `ColorSpace::Srgb`; the brick normal map is linear,
//! tangent space, +Z out of the surface and +Y towards the image's top (glTF).

use super::Image;

/// lowbias32-style integer hash of a lattice point: well mixed, branch-free.
fn hash(x: u32, y: u32, seed: u32) -> u32 {
    let mut h = x.wrapping_mul(0x8da6_b343) ^ y.wrapping_mul(0xd816_3841) ^ seed.wrapping_mul(0xcb1a_b31f);
    h ^= h >> 16;
    h = h.wrapping_mul(0x7feb_352d);
    h ^= h >> 15;
    h = h.wrapping_mul(0x846c_a68b);
    h ^ (h >> 16)
}

/// Uniform in [0, 1) from a lattice point.
fn rand(x: u32, y: u32, seed: u32) -> f32 {
    (hash(x, y, seed) >> 8) as f32 / (1u32 << 24) as f32
}

fn smoothstep(e0: f32, e1: f32, x: f32) -> f32 {
    let t = ((x - e0) / (e1 - e0)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

fn mix(a: [f32; 3], b: [f32; 3], t: f32) -> [f32; 3] {
    [a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t, a[2] + (b[2] - a[2]) * t]
}

fn scale(c: [f32; 3], k: f32) -> [f32; 3] {
    [c[0] * k, c[1] * k, c[2] * k]
}

/// Tileable value noise in [0, 1]: a `px` × `py` lattice over one repeat of
/// (u, v) ∈ [0, 1)², wrapping at the edges.
fn noise(u: f32, v: f32, px: u32, py: u32, seed: u32) -> f32 {
    let (x, y) = (u.rem_euclid(1.0) * px as f32, v.rem_euclid(1.0) * py as f32);
    let (xf, yf) = (x.floor(), y.floor());
    let (xi, yi) = (xf as u32 % px, yf as u32 % py);
    let (sx, sy) = (smoothstep(0.0, 1.0, x - xf), smoothstep(0.0, 1.0, y - yf));
    let c = |i: u32, j: u32| rand((xi + i) % px, (yi + j) % py, seed);
    let top = c(0, 0) + (c(1, 0) - c(0, 0)) * sx;
    let bottom = c(0, 1) + (c(1, 1) - c(0, 1)) * sx;
    top + (bottom - top) * sy
}

/// Tileable fractal noise in [0, 1]: octaves double the lattice each time.
fn fbm(u: f32, v: f32, px: u32, py: u32, octaves: u32, seed: u32) -> f32 {
    let (mut sum, mut amp, mut norm) = (0.0, 1.0, 0.0);
    for o in 0..octaves {
        sum += amp * noise(u, v, px << o, py << o, seed.wrapping_add(o));
        norm += amp;
        amp *= 0.5;
    }
    sum / norm
}

fn to_u8(x: f32) -> u8 {
    (x.clamp(0.0, 1.0) * 255.0 + 0.5) as u8
}

/// An opaque `size`² image from a colour function of (u, v) at texel centres.
fn build(name: &str, size: u32, f: impl Fn(f32, f32) -> [f32; 3]) -> Image {
    let mut rgba8 = Vec::with_capacity((size * size * 4) as usize);
    for y in 0..size {
        for x in 0..size {
            let c = f((x as f32 + 0.5) / size as f32, (y as f32 + 0.5) / size as f32);
            rgba8.extend([to_u8(c[0]), to_u8(c[1]), to_u8(c[2]), 255]);
        }
    }
    Image { name: name.to_string(), width: size, height: size, rgba8 }
}

/// Running-bond bricks, 4 across × 16 courses per repeat (0.3 × 0.075 m at a
/// 1.2 m tile). Returns (sRGB albedo, linear normal map), both `size`².
pub fn bricks(size: u32) -> (Image, Image) {
    let (courses, across) = (16.0, 4.0);
    let mortar = 0.01; // in repeats: 12 mm at a 1.2 m tile
    let bevel = 0.008;
    // (height, brick id or none) at (u, v); the bond wraps so the image tiles.
    let cell = |u: f32, v: f32| -> (f32, Option<(u32, u32)>) {
        let row_f = v.rem_euclid(1.0) * courses;
        let row = row_f.floor();
        let shift = if row as u32 % 2 == 1 { 0.5 / across } else { 0.0 };
        let col_f = (u + shift).rem_euclid(1.0) * across;
        let col = col_f.floor();
        // Distance to the brick's edge, in repeats (x and y scaled alike).
        let (lx, ly) = ((col_f - col) / across, (row_f - row) / courses);
        let edge = lx.min(1.0 / across - lx).min(ly).min(1.0 / courses - ly) - mortar * 0.5;
        if edge <= 0.0 {
            return (0.0, None);
        }
        let id = ((col as u32) % across as u32, (row as u32) % courses as u32);
        (smoothstep(0.0, bevel, edge), Some(id))
    };
    let albedo = build("builtin:bricks", size, |u, v| {
        let grit = fbm(u, v, 64, 64, 2, 11);
        match cell(u, v).1 {
            None => scale([0.9, 0.89, 0.86], 0.9 + 0.1 * grit),
            Some((c, r)) => {
                let shade = 0.58 + 0.26 * rand(c, r, 7);
                let warm = 0.04 * rand(c, r, 8);
                scale([1.0, 0.95 - warm, 0.9 - 2.0 * warm], shade * (0.88 + 0.12 * grit))
            }
        }
    });
    // Normal from the height field (sampled once per texel) by central
    // differences that wrap, with a little noise so bricks are not flat.
    let n = size as usize;
    let texel = |i: usize| ((i % n) as f32 + 0.5) / size as f32;
    let heights: Vec<f32> = (0..n * n)
        .map(|i| {
            let (u, v) = (texel(i), texel(i / n));
            cell(u, v).0 * (0.9 + 0.1 * noise(u, v, 32, 32, 5))
        })
        .collect();
    let h = |x: usize, y: usize| heights[(y % n) * n + x % n];
    // Scaled so a bevel's normal tilts about 45° whatever the image size.
    let strength = bevel * size as f32;
    let normal = build("builtin:bricks_normal", size, |u, v| {
        let (x, y) = ((u * size as f32) as usize, (v * size as f32) as usize);
        let dx = (h(x + 1, y) - h(x + n - 1, y)) * 0.5;
        let d_row = (h(x, y + 1) - h(x, y + n - 1)) * 0.5;
        // +Y is the image's top (decreasing v): n ∝ (-∂h/∂x, +∂h/∂v, 1).
        let v3 = [-dx * strength, d_row * strength, 1.0];
        let len = (v3[0] * v3[0] + v3[1] * v3[1] + v3[2] * v3[2]).sqrt();
        [v3[0] / len * 0.5 + 0.5, v3[1] / len * 0.5 + 0.5, v3[2] / len * 0.5 + 0.5]
    });
    (albedo, normal)
}

/// One raised, framed panel per repeat (wainscot-style), light and neutral;
/// bevels are pre-shaded (lit from the top-left) so they read in reflections.
pub fn panels(size: u32) -> Image {
    build("builtin:panels", size, |u, v| {
        let grain = fbm(u, v, 4, 48, 2, 21);
        let paint = scale([0.9, 0.9, 0.88], 0.94 + 0.06 * grain);
        let edge = u.min(1.0 - u).min(v).min(1.0 - v);
        let frame = 0.1;
        if edge < 0.008 {
            return scale(paint, 0.35); // seam between panels
        }
        if edge < frame {
            return paint;
        }
        let inner = edge - frame;
        if inner < 0.012 {
            return scale(paint, 0.5); // groove around the field
        }
        if inner < 0.06 {
            // Bevel: which side is nearest decides the light.
            let lit = u.min(v) < (1.0 - u).min(1.0 - v);
            return scale(paint, if lit { 1.08 } else { 0.72 });
        }
        scale(paint, 0.97)
    })
}

/// Polished dark stone tiles, 2 × 2 per repeat, two close shades with faint
/// veins and thin grout lines: low contrast and dark, so the floor's
/// reflection (walls, pillars, door) reads clearly and the difference between
/// infinite and local reflections shows at a glance, while the grout still
/// gives the eye a plane to judge the reflection's placement by.
pub fn floor_tiles(size: u32) -> Image {
    build("builtin:floor_tiles", size, |u, v| {
        let (tx, ty) = ((u * 2.0).floor(), (v * 2.0).floor());
        let (lx, ly) = (u * 2.0 - tx, v * 2.0 - ty);
        if lx.min(1.0 - lx).min(ly).min(1.0 - ly) < 0.008 {
            return [0.2, 0.19, 0.18];
        }
        let (ix, iy) = (tx as u32 % 2, ty as u32 % 2);
        let jitter = 0.96 + 0.08 * rand(ix, iy, 31);
        let swirl = fbm(u, v, 4, 4, 3, 33);
        let vein = (1.0 - ((lx + 0.6 * ly) * 9.0 + swirl * 10.0).sin().abs()).powi(12);
        if (ix + iy) % 2 == 0 {
            scale(mix([0.06, 0.06, 0.065], [0.14, 0.135, 0.13], vein * 0.5), jitter)
        } else {
            scale(mix([0.08, 0.075, 0.07], [0.15, 0.14, 0.13], vein * 0.5), jitter)
        }
    })
}

/// Suspended-ceiling tiles, 2 × 2 per repeat, off-white with speckle and a
/// grey T-bar grid.
pub fn ceiling_tiles(size: u32) -> Image {
    build("builtin:ceiling_tiles", size, |u, v| {
        let (lx, ly) = ((u * 2.0).fract(), (v * 2.0).fract());
        if lx.min(1.0 - lx).min(ly).min(1.0 - ly) < 0.015 {
            return [0.55, 0.56, 0.58];
        }
        let (x, y) = ((u * size as f32) as u32, (v * size as f32) as u32);
        let speck = if rand(x, y, 41) < 0.07 { 0.8 } else { 1.0 };
        scale([0.92, 0.91, 0.88], speck * (0.95 + 0.05 * fbm(u, v, 8, 8, 2, 43)))
    })
}

/// Horizontal wooden planks, 4 per repeat, with streaky grain and dark gaps.
/// Nearly neutral so one image serves a brown crate and painted boxes, each
/// tinted by its material factor.
pub fn wood(size: u32) -> Image {
    build("builtin:wood", size, |u, v| {
        let row = (v * 4.0).floor();
        let ly = v * 4.0 - row;
        if !(0.03..=0.97).contains(&ly) {
            return [0.12, 0.11, 0.1];
        }
        let plank = rand(row as u32 % 4, 0, 51);
        let grain = fbm(u, v, 3, 96, 3, 53 + row as u32);
        scale([0.88, 0.84, 0.78], (0.72 + 0.22 * grain) * (0.9 + 0.2 * plank))
    })
}

/// Board-marked concrete (pillars, pedestals): mottled grey with a
/// horizontal formwork seam every half repeat.
pub fn concrete(size: u32) -> Image {
    build("builtin:concrete", size, |u, v| {
        let seam = ((v * 2.0).fract() - 0.5).abs() > 0.494;
        let (x, y) = ((u * size as f32) as u32, (v * size as f32) as u32);
        let pore = if rand(x, y, 61) < 0.01 { 0.7 } else { 1.0 };
        let k = (0.78 + 0.3 * fbm(u, v, 6, 6, 4, 63)) * pore * if seam { 0.75 } else { 1.0 };
        scale([0.66, 0.66, 0.64], k)
    })
}

/// A four-pane window showing sky (used once per window, ClampToEdge), as
/// both base colour and emissive: the frame is dark so only glass glows.
pub fn window(size: u32) -> Image {
    build("builtin:window", size, |u, v| {
        let frame = u.min(1.0 - u) < 0.07 || v.min(1.0 - v) < 0.07;
        let mullion = (u - 0.5).abs() < 0.02 || (v - 0.42).abs() < 0.02;
        if frame || mullion {
            return [0.1, 0.1, 0.11];
        }
        let sky = mix([0.42, 0.62, 0.95], [0.85, 0.9, 0.96], v);
        let cloud = smoothstep(0.55, 0.8, fbm(u, v * 2.0, 3, 3, 3, 71)) * (1.0 - v);
        mix(sky, [1.0, 1.0, 1.0], cloud * 0.8)
    })
}

/// A stained wooden door with two raised panels and a brass handle, mapped
/// once onto a 1 × 2.1 m quad (ClampToEdge), so shapes are drawn stretched.
pub fn door(size: u32) -> Image {
    build("builtin:door", size, |u, v| {
        let aspect = 2.1;
        let (hx, hy) = ((u - 0.87) / 0.04, (v - 0.52) * aspect / 0.04);
        if hx * hx + hy * hy < 1.0 {
            return scale([0.85, 0.66, 0.3], 1.0 - 0.3 * hy.max(0.0));
        }
        let wood = scale([0.36, 0.21, 0.12], 0.75 + 0.35 * fbm(u, v, 48, 3, 3, 81));
        let in_panel = |v0: f32, v1: f32| {
            let (dx, dy) = ((u - 0.16).min(0.76 - u), ((v - v0).min(v1 - v)) * aspect);
            dx.min(dy)
        };
        let d = in_panel(0.08, 0.46).max(in_panel(0.56, 0.93));
        if d > 0.0 && d < 0.025 {
            return scale(wood, 0.55);
        }
        if (0.025..0.045).contains(&d) {
            return scale(wood, 1.2);
        }
        wood
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn images_have_expected_size_and_are_opaque() {
        let (b, n) = bricks(64);
        let all = [b, n, panels(64), floor_tiles(64), ceiling_tiles(64), wood(64), concrete(64), window(64), door(64)];
        for img in &all {
            assert_eq!(img.rgba8.len(), (img.width * img.height * 4) as usize, "{}", img.name);
            assert!(img.rgba8.chunks_exact(4).all(|p| p[3] == 255), "{}", img.name);
            // Not a flat colour: each has visible structure.
            let first = &img.rgba8[..3];
            assert!(img.rgba8.chunks_exact(4).any(|p| &p[..3] != first), "{} is flat", img.name);
        }
    }

    #[test]
    fn deterministic() {
        assert_eq!(bricks(32), bricks(32));
        assert_eq!(floor_tiles(32), floor_tiles(32));
    }

    #[test]
    fn noise_tiles_and_stays_in_range() {
        for i in 0..50 {
            let (u, v) = (i as f32 * 0.137 % 1.0, i as f32 * 0.291 % 1.0);
            let a = fbm(u, v, 4, 8, 3, 9);
            assert!((0.0..=1.0).contains(&a));
            assert!((noise(u, v, 4, 8, 9) - noise(u + 1.0, v - 1.0, 4, 8, 9)).abs() < 1e-5);
        }
        // Across the wrap edge the noise is continuous.
        assert!((noise(0.9999, 0.3, 4, 4, 1) - noise(0.0, 0.3, 4, 4, 1)).abs() < 1e-2);
    }

    #[test]
    fn brick_normals_are_unit_and_mostly_face_out() {
        let (_, n) = bricks(256);
        let (mut flat, mut sum_z) = (0, 0.0);
        for p in n.rgba8.chunks_exact(4) {
            let v = [p[0], p[1], p[2]].map(|c| c as f32 / 255.0 * 2.0 - 1.0);
            let len = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            assert!((len - 1.0).abs() < 0.02 && v[2] > 0.0);
            flat += (v[2] > 0.98) as u32;
            sum_z += v[2];
        }
        let texels = (256 * 256) as f32;
        assert!(flat as f32 > 0.3 * texels, "brick faces should be mostly flat: {flat}");
        assert!(sum_z / texels > 0.9, "mean z {}", sum_z / texels);
    }

    #[test]
    fn brick_top_edges_tilt_up() {
        // Just below a course joint (the top edge of a brick), +Y must be positive:
        // the bevel faces the image's top.
        let (_, n) = bricks(256);
        let course = 256 / 16;
        let (x, y) = (64, course + 2); // mid-brick, inside the top bevel
        let g = n.rgba8[((y * 256 + x) * 4 + 1) as usize];
        assert!(g > 140, "green {g} should tilt up at a brick's top edge");
    }
}
