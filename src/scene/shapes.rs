//! Procedural mesh builders for the built-in room.
//!
//! Why hand-built meshes: the default scene must render with no asset on disk
//! (first run, CI, a device without storage access), and procedural geometry
//! lets tests know the exact answer: where every face points, its bounds, its
//! volume. A reflection demo is unforgiving about facing: a wall whose normal
//! points out of the room is culled from the probe bake and the reflection
//! shows a hole, so every builder here is tested for it.
//!
//! Conventions (glTF's, shared with the shaders):
//! - Front faces are counter-clockwise seen from the side the normal points
//!   to; the renderer culls back faces.
//! - UV origin is the image's top-left, v grows down the image. Surfaces are
//!   mapped upright: the image's top is the surface's "up" (+Y on walls).
//! - UVs count texture repeats: metres / `tile`, so one texture covers the same
//!   physical size on every surface whatever its dimensions.
//! - Tangent xyz = dP/du; w = ±1 makes the bitangent `cross(N, T) * w` point
//!   along -dP/dv, towards the image's top, which is where a glTF (OpenGL-style,
//!   green-up) normal map's +Y points. Upright mappings therefore have w = +1.

use glam::{Mat3, Mat4, Vec2, Vec3};

use super::{Aabb, Mesh, Vertex};

use std::f32::consts::{PI, TAU};

/// Which way a closed shape's faces point.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Facing {
    /// Seen from outside (props).
    Outward,
    /// Seen from inside (a room, a skybox).
    Inward,
}

fn vertex(p: Vec3, n: Vec3, uv: Vec2, t: Vec3, w: f32) -> Vertex {
    Vertex { position: p.to_array(), normal: n.to_array(), uv: uv.to_array(), tangent: [t.x, t.y, t.z, w], color: [1.0; 4] }
}

/// A mesh from its parts, bounds computed from the vertices.
pub fn mesh(name: &str, vertices: Vec<Vertex>, indices: Vec<u32>, material: usize) -> Mesh {
    let bounds = Aabb::from_points(vertices.iter().map(|v| Vec3::from(v.position)));
    Mesh { name: name.to_string(), vertices, indices, material, bounds, planar: false }
}

/// Appends a rectangle (two triangles) centred at `c`, spanning `±hu` and `±hv`.
/// Its normal is `hu × hv`; seen from the front `hu` points right and `hv` up.
/// UVs start at the bottom-left corner: u = metres right / tile.x and
/// v = 1 - metres up / tile.y, so the image's bottom edge sits on the
/// rectangle's bottom edge (a wall's texture starts at the floor) and a
/// `tile` equal to the full size maps the image exactly once.
fn push_quad(vs: &mut Vec<Vertex>, is: &mut Vec<u32>, c: Vec3, hu: Vec3, hv: Vec3, tile: Vec2) {
    let n = hu.cross(hv).normalize_or_zero();
    let t = hu.normalize_or_zero();
    let (w_m, h_m) = (2.0 * hu.length(), 2.0 * hv.length());
    let base = vs.len() as u32;
    for (a, b) in [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)] {
        let p = c + hu * (2.0 * a - 1.0) + hv * (2.0 * b - 1.0);
        let uv = Vec2::new(a * w_m / tile.x, 1.0 - b * h_m / tile.y);
        vs.push(vertex(p, n, uv, t, 1.0));
    }
    is.extend([base, base + 1, base + 2, base, base + 2, base + 3]);
}

/// A single rectangle; see [`push_quad`] for the orientation and UV rules.
pub fn quad(name: &str, center: Vec3, half_u: Vec3, half_v: Vec3, tile: Vec2, material: usize) -> Mesh {
    let (mut vs, mut is) = (Vec::new(), Vec::new());
    push_quad(&mut vs, &mut is, center, half_u, half_v, tile);
    mesh(name, vs, is, material)
}

/// An axis-aligned box centred at the origin with half-extents `half`, each
/// face mapped upright at `tile` metres per repeat.
pub fn cuboid(name: &str, half: Vec3, tile: f32, facing: Facing, material: usize) -> Mesh {
    let (x, y, z) = (Vec3::X * half.x, Vec3::Y * half.y, Vec3::Z * half.z);
    // (centre, right, up) for each outward face; right × up = outward normal.
    let faces = [(x, -z, y), (-x, z, y), (y, x, -z), (-y, x, z), (z, x, y), (-z, -x, y)];
    let (mut vs, mut is) = (Vec::new(), Vec::new());
    for (c, u, v) in faces {
        // Mirroring "right" flips the normal and keeps the image upright from inside.
        let u = if facing == Facing::Inward { -u } else { u };
        push_quad(&mut vs, &mut is, c, u, v, Vec2::splat(tile));
    }
    mesh(name, vs, is, material)
}

/// A capped cylinder about +Y, centred at the origin. The side's u runs
/// around the circumference and v up the height, both in metres / `tile`.
pub fn cylinder(name: &str, radius: f32, half_height: f32, segments: u32, tile: f32, material: usize) -> Mesh {
    let segments = segments.max(3);
    let (mut vs, mut is) = (Vec::new(), Vec::new());
    let circumference = TAU * radius;
    for i in 0..=segments {
        let th = TAU * i as f32 / segments as f32;
        let (s, c) = th.sin_cos();
        let n = Vec3::new(s, 0.0, c);
        let t = Vec3::new(c, 0.0, -s);
        let u = circumference * i as f32 / segments as f32 / tile;
        for (k, y) in [-half_height, half_height].into_iter().enumerate() {
            let v = 1.0 - k as f32 * 2.0 * half_height / tile;
            vs.push(vertex(Vec3::new(radius * s, y, radius * c), n, Vec2::new(u, v), t, 1.0));
        }
    }
    for i in 0..segments {
        let (b0, t0, b1, t1) = (2 * i, 2 * i + 1, 2 * i + 2, 2 * i + 3);
        is.extend([b0, b1, t1, b0, t1, t0]);
    }
    // Caps: planar UVs seen from outside, +X right on both.
    for (y, ny) in [(half_height, 1.0f32), (-half_height, -1.0)] {
        let n = Vec3::Y * ny;
        let center = vs.len() as u32;
        vs.push(vertex(Vec3::new(0.0, y, 0.0), n, Vec2::ZERO, Vec3::X, 1.0));
        for i in 0..segments {
            let (s, c) = (TAU * i as f32 / segments as f32).sin_cos();
            let (px, pz) = (radius * s, radius * c);
            // Top: image up = -Z so v = +z; bottom: image up = +Z so v = -z.
            let uv = Vec2::new(px / tile, ny * pz / tile);
            vs.push(vertex(Vec3::new(px, y, pz), n, uv, Vec3::X, 1.0));
        }
        for i in 0..segments {
            let (a, b) = (center + 1 + i, center + 1 + (i + 1) % segments);
            if ny > 0.0 { is.extend([center, a, b]) } else { is.extend([center, b, a]) }
        }
    }
    mesh(name, vs, is, material)
}

/// A UV sphere centred at the origin: u = longitude (0..1 once around),
/// v = colatitude (0 at the north pole), like an equirectangular image.
pub fn uv_sphere(name: &str, radius: f32, segments: u32, rings: u32, material: usize) -> Mesh {
    let (segments, rings) = (segments.max(3), rings.max(2));
    let mut vs = Vec::new();
    for j in 0..=rings {
        let phi = PI * j as f32 / rings as f32;
        for i in 0..=segments {
            // At the poles, centre u on the triangle it belongs to.
            let fi = if j == 0 || j == rings { i as f32 + 0.5 } else { i as f32 };
            let th = TAU * fi / segments as f32;
            let (s, c) = th.sin_cos();
            let n = Vec3::new(phi.sin() * s, phi.cos(), phi.sin() * c);
            let uv = Vec2::new(fi / segments as f32, j as f32 / rings as f32);
            vs.push(vertex(n * radius, n, uv, Vec3::new(c, 0.0, -s), 1.0));
        }
    }
    let row = segments + 1;
    let mut is = Vec::new();
    for j in 0..rings {
        for i in 0..segments {
            let (ul, ur) = (j * row + i, j * row + i + 1);
            let (ll, lr) = (ul + row, ur + row);
            // Pole rows: one triangle, apex on the pole vertex centred over it.
            if j == 0 {
                is.extend([ll, lr, ul]);
            } else if j == rings - 1 {
                is.extend([ll, ur, ul]);
            } else {
                is.extend([ll, lr, ur, ll, ur, ul]);
            }
        }
    }
    mesh(name, vs, is, material)
}

/// A torus about +Y centred at the origin: `major` is the ring's radius,
/// `minor` the tube's. u runs around the ring, v around the tube, both 0..1.
pub fn torus(name: &str, major: f32, minor: f32, segments: u32, sides: u32, material: usize) -> Mesh {
    let (segments, sides) = (segments.max(3), sides.max(3));
    let mut vs = Vec::new();
    for i in 0..=segments {
        let (s, c) = (TAU * i as f32 / segments as f32).sin_cos();
        for j in 0..=sides {
            let (sp, cp) = (TAU * j as f32 / sides as f32).sin_cos();
            let n = Vec3::new(cp * s, sp, cp * c);
            let p = Vec3::new((major + minor * cp) * s, minor * sp, (major + minor * cp) * c);
            let uv = Vec2::new(i as f32 / segments as f32, 1.0 - j as f32 / sides as f32);
            vs.push(vertex(p, n, uv, Vec3::new(c, 0.0, -s), 1.0));
        }
    }
    let row = sides + 1;
    let mut is = Vec::new();
    for i in 0..segments {
        for j in 0..sides {
            let (a, b) = (i * row + j, (i + 1) * row + j);
            is.extend([a, b, b + 1, a, b + 1, a + 1]);
        }
    }
    mesh(name, vs, is, material)
}

/// Bakes an affine transform into a mesh: positions, normals (inverse
/// transpose), tangents and bounds. A mirroring transform also reverses the
/// winding and the bitangent sign so the result still obeys the conventions.
pub fn transform(mesh: &mut Mesh, m: Mat4) {
    let linear = Mat3::from_mat4(m);
    let normal_m = linear.inverse().transpose();
    let mirrored = linear.determinant() < 0.0;
    for v in &mut mesh.vertices {
        let n = (normal_m * Vec3::from(v.normal)).normalize_or_zero();
        let t = linear * Vec3::new(v.tangent[0], v.tangent[1], v.tangent[2]);
        let t = (t - n * n.dot(t)).normalize_or_zero();
        let w = if mirrored { -v.tangent[3] } else { v.tangent[3] };
        v.position = m.transform_point3(Vec3::from(v.position)).to_array();
        v.normal = n.to_array();
        v.tangent = [t.x, t.y, t.z, w];
    }
    if mirrored {
        for tri in mesh.indices.chunks_exact_mut(3) {
            tri.swap(1, 2);
        }
    }
    mesh.bounds = Aabb::from_points(mesh.vertices.iter().map(|v| Vec3::from(v.position)));
}

/// Splits every triangle into four at its edge midpoints, `levels` times.
/// Planar pieces keep their exact shape; attributes are interpolated
/// linearly. Used to give large flat surfaces enough indices that a view of
/// them is not a handful of tiny draws (Arm flags ten or more draws of at
/// most 10 indices in a command buffer), and no more than that: each level
/// adds internal edges, and a block or quad that an edge crosses is shaded
/// once for each triangle.
pub fn subdivide(mut m: Mesh, levels: u32) -> Mesh {
    let lerp = |a: &Vertex, b: &Vertex| -> Vertex {
        let mix = |x: &[f32], y: &[f32], out: &mut [f32]| {
            for i in 0..out.len() {
                out[i] = 0.5 * (x[i] + y[i]);
            }
        };
        let mut v = *a;
        mix(&a.position, &b.position, &mut v.position);
        mix(&a.normal, &b.normal, &mut v.normal);
        mix(&a.uv, &b.uv, &mut v.uv);
        mix(&a.tangent, &b.tangent, &mut v.tangent);
        mix(&a.color, &b.color, &mut v.color);
        let n = Vec3::from(v.normal).normalize_or_zero();
        v.normal = n.to_array();
        v.tangent[3] = a.tangent[3];
        v
    };
    for _ in 0..levels {
        let mut is = Vec::with_capacity(m.indices.len() * 4);
        for tri in m.indices.chunks_exact(3) {
            let [a, b, c] = [tri[0], tri[1], tri[2]];
            let (va, vb, vc) = (m.vertices[a as usize], m.vertices[b as usize], m.vertices[c as usize]);
            let base = m.vertices.len() as u32;
            m.vertices.extend([lerp(&va, &vb), lerp(&vb, &vc), lerp(&vc, &va)]);
            let (ab, bc, ca) = (base, base + 1, base + 2);
            is.extend([a, ab, ca, ab, b, bc, ca, bc, c, ab, bc, ca]);
        }
        m.indices = is;
    }
    m
}

/// Concatenates meshes into one (one draw), with `material`.
pub fn merge(name: &str, parts: &[Mesh], material: usize) -> Mesh {
    let (mut vs, mut is) = (Vec::new(), Vec::new());
    for p in parts {
        let base = vs.len() as u32;
        vs.extend_from_slice(&p.vertices);
        is.extend(p.indices.iter().map(|i| i + base));
    }
    mesh(name, vs, is, material)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    #[test]
    fn subdivision_keeps_the_shape_and_multiplies_triangles() {
        let q = quad("q", Vec3::ZERO, Vec3::X, Vec3::Y, Vec2::ONE, 0);
        let s = subdivide(q.clone(), 2);
        assert_eq!(s.indices.len(), q.indices.len() * 16);
        check_mesh(&s);
        assert_eq!(s.bounds, q.bounds);
        let area = |m: &Mesh| -> f32 {
            m.indices.chunks_exact(3).map(|t| (pos(m, t[1]) - pos(m, t[0])).cross(pos(m, t[2]) - pos(m, t[0])).length() * 0.5).sum()
        };
        assert!((area(&s) - area(&q)).abs() < 1e-5);
    }

    fn pos(m: &Mesh, i: u32) -> Vec3 {
        Vec3::from(m.vertices[i as usize].position)
    }

    /// Checks every convention in the module docs; panics with the mesh name.
    pub(crate) fn check_mesh(m: &Mesh) {
        let name = &m.name;
        assert_eq!(m.indices.len() % 3, 0, "{name}: not a triangle list");
        assert!(m.indices.iter().all(|&i| (i as usize) < m.vertices.len()), "{name}: index out of range");
        for v in &m.vertices {
            let n = Vec3::from(v.normal);
            let t = Vec3::new(v.tangent[0], v.tangent[1], v.tangent[2]);
            assert!((n.length() - 1.0).abs() < 1e-4, "{name}: normal not unit");
            assert!((t.length() - 1.0).abs() < 1e-4, "{name}: tangent not unit");
            assert!(n.dot(t).abs() < 1e-4, "{name}: tangent not orthogonal to normal");
            assert!(v.tangent[3] == 1.0 || v.tangent[3] == -1.0, "{name}: tangent.w not ±1");
            assert_eq!(v.color, [1.0; 4], "{name}: vertex colour not white");
        }
        let expect = Aabb::from_points(m.vertices.iter().map(|v| Vec3::from(v.position)));
        assert_eq!(m.bounds, expect, "{name}: bounds");
        for tri in m.indices.chunks_exact(3) {
            let (a, b, c) = (pos(m, tri[0]), pos(m, tri[1]), pos(m, tri[2]));
            let g = (b - a).cross(c - a);
            if g.length() < 1e-9 {
                continue;
            }
            let uv = |i: u32| Vec2::from(m.vertices[i as usize].uv);
            let (d1, d2) = (uv(tri[1]) - uv(tri[0]), uv(tri[2]) - uv(tri[0]));
            let det = d1.x * d2.y - d2.x * d1.y;
            // dP/du and dP/dv of this triangle's (affine) UV mapping.
            let (dpdu, dpdv) = ((b - a) * d2.y - (c - a) * d1.y, (c - a) * d1.x - (b - a) * d2.x);
            for &i in tri {
                let v = &m.vertices[i as usize];
                let n = Vec3::from(v.normal);
                assert!(n.dot(g) > 0.0, "{name}: triangle {tri:?} winds against its normals");
                if det.abs() > 1e-9 {
                    let t = Vec3::new(v.tangent[0], v.tangent[1], v.tangent[2]);
                    let bit = n.cross(t) * v.tangent[3];
                    assert!(t.dot(dpdu / det) > 0.0, "{name}: tangent against dP/du at {tri:?}");
                    assert!(bit.dot(-dpdv / det) > 0.0, "{name}: bitangent not towards image top at {tri:?}");
                }
            }
        }
    }

    /// Signed volume by the divergence theorem: > 0 for closed outward meshes.
    fn volume(m: &Mesh) -> f32 {
        m.indices.chunks_exact(3).map(|t| pos(m, t[0]).dot(pos(m, t[1]).cross(pos(m, t[2]))) / 6.0).sum()
    }

    fn close(a: f32, b: f32, rel: f32) -> bool {
        (a - b).abs() <= rel * b.abs().max(1e-6)
    }

    #[test]
    fn quad_faces_half_u_cross_half_v_and_maps_upright() {
        let q = quad("q", Vec3::new(1.0, 2.0, 3.0), Vec3::new(0.0, 0.0, 2.0), Vec3::new(0.0, 1.5, 0.0), Vec2::splat(1.0), 0);
        check_mesh(&q);
        assert_eq!((q.vertices.len(), q.indices.len()), (4, 6));
        assert!(q.vertices.iter().all(|v| Vec3::from(v.normal).abs_diff_eq(-Vec3::X, 1e-6)));
        assert_eq!(q.bounds, Aabb { min: Vec3::new(1.0, 0.5, 1.0), max: Vec3::new(1.0, 3.5, 5.0) });
        // Bottom-left corner at uv (0, 1); top-right at (4 m / 1, 1 - 3 m / 1).
        assert_eq!(q.vertices[0].uv, [0.0, 1.0]);
        assert_eq!(q.vertices[2].uv, [4.0, -2.0]);
        // A tile equal to the size maps the image exactly once.
        let once = quad("d", Vec3::ZERO, Vec3::X, Vec3::Y * 2.0, Vec2::new(2.0, 4.0), 0);
        assert_eq!(once.vertices[2].uv, [1.0, 0.0]);
    }

    #[test]
    fn boxes_face_out_or_in() {
        let half = Vec3::new(0.5, 1.0, 1.5);
        for facing in [Facing::Outward, Facing::Inward] {
            let b = cuboid("b", half, 0.7, facing, 0);
            check_mesh(&b);
            assert_eq!((b.vertices.len(), b.indices.len()), (24, 36));
            assert_eq!(b.bounds, Aabb { min: -half, max: half });
            let sign = if facing == Facing::Outward { 1.0 } else { -1.0 };
            assert!(close(volume(&b) * sign, 8.0 * half.x * half.y * half.z, 1e-5));
            for v in &b.vertices {
                // Normals point away from (outward) or towards (inward) the centre.
                assert!(Vec3::from(v.normal).dot(Vec3::from(v.position)) * sign > 0.0);
            }
        }
    }

    #[test]
    fn cylinder_is_closed_and_outward() {
        let c = cylinder("c", 0.3, 1.75, 24, 1.2, 0);
        check_mesh(&c);
        assert_eq!(c.indices.len(), 12 * 24);
        assert!(c.bounds.min.abs_diff_eq(Vec3::new(-0.3, -1.75, -0.3), 1e-5));
        assert!(c.bounds.max.abs_diff_eq(Vec3::new(0.3, 1.75, 0.3), 1e-5));
        // Inscribed 24-gon prism: area = n/2 · r² · sin(2π/n).
        let area = 12.0 * 0.09 * (TAU / 24.0).sin();
        assert!(close(volume(&c), area * 3.5, 1e-4));
        // Side v spans the height in metres: 3.5 m at 1.2 m per repeat.
        let (vmin, vmax) = c.vertices[..50].iter().fold((f32::MAX, f32::MIN), |(a, b), v| (a.min(v.uv[1]), b.max(v.uv[1])));
        assert!(close(vmax - vmin, 3.5 / 1.2, 1e-5));
    }

    #[test]
    fn sphere_is_closed_and_outward() {
        let s = uv_sphere("s", 0.4, 32, 16, 0);
        check_mesh(&s);
        assert_eq!(s.indices.len() as u32, 6 * 32 * (16 - 1));
        assert!(s.bounds.max.abs_diff_eq(Vec3::splat(0.4), 1e-3) && s.bounds.min.abs_diff_eq(Vec3::splat(-0.4), 1e-3));
        let exact = 4.0 / 3.0 * PI * 0.4f32.powi(3);
        assert!(volume(&s) > 0.95 * exact && volume(&s) < exact);
        for v in &s.vertices {
            assert!(Vec3::from(v.normal).abs_diff_eq(Vec3::from(v.position) / 0.4, 1e-5));
        }
    }

    #[test]
    fn torus_is_closed_and_outward() {
        let t = torus("t", 0.45, 0.12, 48, 16, 0);
        check_mesh(&t);
        assert_eq!(t.indices.len(), 6 * 48 * 16);
        assert!(t.bounds.max.abs_diff_eq(Vec3::new(0.57, 0.12, 0.57), 1e-3));
        let exact = 2.0 * PI * PI * 0.45 * 0.12 * 0.12;
        assert!(volume(&t) > 0.95 * exact && volume(&t) < exact);
    }

    #[test]
    fn transform_keeps_conventions_even_when_mirroring() {
        let rot = Mat4::from_translation(Vec3::new(1.0, 2.0, 3.0)) * Mat4::from_rotation_x(1.0) * Mat4::from_rotation_y(0.3);
        for m in [rot, rot * Mat4::from_scale(Vec3::new(-1.0, 2.0, 0.5))] {
            let mut t = torus("t", 0.45, 0.12, 24, 12, 0);
            let before = volume(&t);
            transform(&mut t, m);
            check_mesh(&t);
            // Still outward: the volume keeps its sign (scaled by |det|).
            let det = Mat3::from_mat4(m).determinant().abs();
            assert!(close(volume(&t), before * det, 1e-3), "{} vs {}", volume(&t), before * det);
        }
    }

    #[test]
    fn merge_offsets_indices() {
        let a = quad("a", Vec3::ZERO, Vec3::X, Vec3::Y, Vec2::ONE, 0);
        let b = quad("b", Vec3::Z, Vec3::X, Vec3::Y, Vec2::ONE, 0);
        let m = merge("ab", &[a, b], 3);
        check_mesh(&m);
        assert_eq!((m.vertices.len(), m.indices.len(), m.material), (8, 12, 3));
        assert_eq!(&m.indices[6..], &[4, 5, 6, 4, 6, 7]);
    }
}
