//! The probe bake as data: cube-face conventions, the bake and prefilter
//! passes, and the prefilter schedules.
//!
//! **Cube faces.** Vulkan (like D3D) selects a face by the major axis and
//! maps the other two components to (s, t) with t running *down* the image
//! (spec table "Cube map face selection"). Reading that table as camera
//! bases gives, per face, the direction the face looks along (`forward`),
//! the image's right and the image's up:
//!
//! | face | forward | right | up |
//! |------|---------|-------|----|
//! | +X | +X | −Z | +Y |
//! | −X | −X | +Z | +Y |
//! | +Y | +Y | +X | −Z |
//! | −Y | −Y | +X | +Z |
//! | +Z | +Z | +X | +Y |
//! | −Z | −Z | −X | +Y |
//!
//! In every one of these bases right × up = +forward, whereas a right-handed
//! camera (looking down −z) has right × up = −forward: the view matrix that
//! renders a face mirrors the scene (determinant −1), so the bake flips the
//! pipelines' front face, exactly as for a negative-scale instance.
//!
//! **Passes.** Faces are rendered with a render pass into colour
//! attachments (no STORAGE usage), which keeps the cube compressible (AFBC)
//! on Mali. The six faces are the six views of one multiview pass (core in
//! Vulkan 1.1, where the `multiview` feature is required): the static scene
//! is submitted once, not six times, and the tiler bins it once per view. The raw bake is stored because the prefilter samples it; its
//! depth is transient. Prefilter passes write every texel of one face of one
//! mip with a full-screen triangle, so they load nothing (DONT_CARE).

use glam::{Mat4, Vec3, Vec4};

use super::desc::{AttachmentDesc, Consumer, Format, LoadOp, RenderPassDesc, StoreOp, SubpassDesc};

/// File and debug names of the faces, in Vulkan layer order.
pub const FACE_NAMES: [&str; 6] = ["px", "nx", "py", "ny", "pz", "nz"];

/// (forward, right, up) of cube face `face` (0..6, Vulkan layer order).
pub fn face_basis(face: usize) -> (Vec3, Vec3, Vec3) {
    match face {
        0 => (Vec3::X, Vec3::NEG_Z, Vec3::Y),
        1 => (Vec3::NEG_X, Vec3::Z, Vec3::Y),
        2 => (Vec3::Y, Vec3::X, Vec3::NEG_Z),
        3 => (Vec3::NEG_Y, Vec3::X, Vec3::Z),
        4 => (Vec3::Z, Vec3::X, Vec3::Y),
        _ => (Vec3::NEG_Z, Vec3::NEG_X, Vec3::Y),
    }
}

/// World-to-view for rendering `face` from `capture`: view x = right,
/// y = up, and the camera looks down −z = forward.
pub fn face_view(face: usize, capture: Vec3) -> Mat4 {
    let (f, r, u) = face_basis(face);
    let row = |a: Vec3| a.extend(-a.dot(capture));
    Mat4::from_cols(row(r), row(u), row(-f), Vec4::W).transpose()
}

/// 90° square reverse-Z projection with an infinite far plane.
pub fn face_proj(znear: f32) -> Mat4 {
    Mat4::perspective_infinite_reverse_rh(std::f32::consts::FRAC_PI_2, 1.0, znear)
}

/// The direction through image position (u, v) ∈ [0, 1]² of `face`
/// (v = 0 is the top row), not normalised.
pub fn face_dir(face: usize, u: f32, v: f32) -> Vec3 {
    let (f, r, up) = face_basis(face);
    f + r * (2.0 * u - 1.0) + up * (1.0 - 2.0 * v)
}

/// The face and (u, v) a direction samples (the spec's selection; ties go
/// to X, then Y, like hardware). Zero is not a direction: it maps to +X's centre.
pub fn dir_to_face_uv(d: Vec3) -> (usize, f32, f32) {
    let a = d.abs();
    let face = if a.x >= a.y && a.x >= a.z {
        if d.x >= 0.0 { 0 } else { 1 }
    } else if a.y >= a.z {
        if d.y >= 0.0 { 2 } else { 3 }
    } else if d.z >= 0.0 {
        4
    } else {
        5
    };
    let (f, r, up) = face_basis(face);
    let m = d.dot(f);
    if m <= 0.0 {
        return (0, 0.5, 0.5);
    }
    let sc = d.dot(r) / m;
    let tc = -d.dot(up) / m;
    (face, (sc + 1.0) * 0.5, (tc + 1.0) * 0.5)
}

/// Which roughness a GGX chain's levels hold (`reflect::lod_schedule`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum ProbeLevels {
    /// The probe's materials claim the levels nearest their roughness, so
    /// their lookups read one level.
    #[default]
    Claimed,
    /// Level `i` holds roughness `i / (mips − 1)` everywhere: the common
    /// convention, what an exported chain follows (`refllab bake`).
    Linear,
}

/// How the mip chain is prefiltered.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Prefilter {
    /// AMD CubeMapGen's Gaussian settings from Arm's talk: base filter 8°,
    /// first mip 5°, ×2 per mip, each mip filtered from the one above.
    Gaussian,
    /// GGX importance sampling, one roughness per mip, reading lower mips of
    /// the raw bake for distant samples (Křivánek and Colbert's filtered
    /// importance sampling), with `samples` Hammersley samples per texel.
    Ggx { samples: u32 },
}

impl Prefilter {
    /// GGX with the sample count the bake uses by default: with filtered
    /// importance sampling, 64 samples are within a few percent of 1024
    /// (see the README's comparison with the glTF-IBL-Sampler).
    pub const GGX: Prefilter = Prefilter::Ggx { samples: DEFAULT_GGX_SAMPLES };
}

/// Default GGX sample count per texel.
pub const DEFAULT_GGX_SAMPLES: u32 = 64;

/// Gaussian filter angle in degrees applied to produce each mip.
pub fn gaussian_angles_deg(mips: u32) -> Vec<f32> {
    (0..mips).map(|m| if m == 0 { 8.0 } else { 5.0 * 2f32.powi(m as i32 - 1) }).collect()
}

/// Full mip count of a cube of `size` (down to 1×1).
pub fn mip_count(size: u32) -> u32 {
    32 - size.max(1).leading_zeros()
}

/// The raw bake into the HDR cube, depth transient: all six faces as the
/// views of one multiview pass (`views` = 6), or one face (`views` = 1).
pub fn bake_pass(views: u32) -> RenderPassDesc {
    RenderPassDesc {
        views,
        name: "probe bake",
        attachments: vec![
            AttachmentDesc {
                name: "probe face",
                format: Format::Rgba16Float,
                samples: 1,
                load: LoadOp::Clear,
                store: StoreOp::Store,
                transient: false,
                // Sampled next: by the first downsample pass of the raw chain.
                consumer: Consumer::Sampled,
            },
            AttachmentDesc {
                name: "probe depth",
                format: Format::Depth32Float,
                samples: 1,
                load: LoadOp::Clear,
                store: StoreOp::DontCare,
                transient: true,
                consumer: Consumer::None,
            },
        ],
        subpasses: vec![SubpassDesc { name: "bake face", colors: vec![0], resolves: vec![None], inputs: vec![], depth: Some(1) }],
    }
}

/// One prefilter step: writes every texel of one face of one mip.
pub fn filter_pass() -> RenderPassDesc {
    RenderPassDesc {
        views: 1,
        name: "probe prefilter",
        attachments: vec![AttachmentDesc {
            name: "filtered face",
            format: Format::Rgba16Float,
            samples: 1,
            load: LoadOp::DontCare,
            store: StoreOp::Store,
            transient: false,
            consumer: Consumer::Sampled,
        }],
        subpasses: vec![SubpassDesc { name: "filter face", colors: vec![0], resolves: vec![None], inputs: vec![], depth: None }],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn face_bases_are_orthonormal_and_left_handed() {
        for face in 0..6 {
            let (f, r, u) = face_basis(face);
            assert!(f.dot(r).abs() < 1e-6 && f.dot(u).abs() < 1e-6 && r.dot(u).abs() < 1e-6);
            assert!((r.cross(u) - f).length() < 1e-6, "face {face}: right × up should be +forward (mirrored camera)");
            assert!(face_view(face, Vec3::new(1.0, 2.0, 3.0)).determinant() < 0.0);
        }
    }

    #[test]
    fn face_selection_round_trips_texel_directions() {
        for face in 0..6 {
            for (u, v) in [(0.5, 0.5), (0.1, 0.2), (0.9, 0.7), (0.02, 0.98)] {
                let d = face_dir(face, u, v);
                let (f2, u2, v2) = dir_to_face_uv(d);
                assert_eq!(f2, face, "({u},{v})");
                assert!((u2 - u).abs() < 1e-5 && (v2 - v).abs() < 1e-5, "face {face}: ({u},{v}) -> ({u2},{v2})");
            }
        }
    }

    #[test]
    fn face_view_projects_face_directions_to_their_image_position() {
        let c = Vec3::new(0.5, -2.0, 7.0);
        let proj = face_proj(0.01);
        for face in 0..6 {
            let vp = proj * face_view(face, c);
            for (u, v) in [(0.25f32, 0.25f32), (0.75, 0.4)] {
                let p = c + face_dir(face, u, v) * 3.0;
                let clip = vp * p.extend(1.0);
                let ndc = clip.truncate() / clip.w;
                // NDC +Y is up (naga flips Y for Vulkan), so image v = (1 - y) / 2.
                assert!(((ndc.x + 1.0) * 0.5 - u).abs() < 1e-5, "face {face} u");
                assert!(((1.0 - ndc.y) * 0.5 - v).abs() < 1e-5, "face {face} v");
                assert!(ndc.z > 0.0 && ndc.z < 1.0);
            }
        }
    }

    #[test]
    fn the_spec_table_matches_known_directions() {
        // +X face: sc = -rz, tc = -ry.
        let (f, u, v) = dir_to_face_uv(Vec3::new(1.0, 0.5, -0.5));
        assert_eq!(f, 0);
        assert!((u - 0.75).abs() < 1e-6 && (v - 0.25).abs() < 1e-6);
        // -Y face: sc = +rx, tc = -rz.
        let (f, u, v) = dir_to_face_uv(Vec3::new(0.5, -1.0, 0.5));
        assert_eq!(f, 3);
        assert!((u - 0.75).abs() < 1e-6 && (v - 0.25).abs() < 1e-6);
    }

    #[test]
    fn gaussian_schedule_follows_cubemapgen_settings() {
        assert_eq!(gaussian_angles_deg(5), vec![8.0, 5.0, 10.0, 20.0, 40.0]);
        assert_eq!(mip_count(256), 9);
        assert_eq!(mip_count(1), 1);
    }

    #[test]
    fn bake_passes_pass_the_tile_audit() {
        assert!(bake_pass(6).audit().is_empty() && bake_pass(1).audit().is_empty());
        assert!(filter_pass().audit().is_empty());
    }
}

/// A probe cube read back to the host: RGBA (alpha = geometry coverage),
/// linear HDR, every face of every mip.
#[derive(Clone, Debug, PartialEq)]
pub struct CubeData {
    pub size: u32,
    pub mips: u32,
    /// `faces[mip * 6 + face]`: rows top to bottom.
    pub faces: Vec<Vec<[f32; 4]>>,
}

impl CubeData {
    pub fn size_at(&self, mip: u32) -> u32 {
        (self.size >> mip).max(1)
    }

    pub fn face(&self, mip: u32, face: usize) -> &[[f32; 4]] {
        &self.faces[mip as usize * 6 + face]
    }

    /// Nearest texel of `mip` in direction `d`.
    pub fn texel(&self, mip: u32, d: Vec3) -> [f32; 4] {
        let (face, u, v) = dir_to_face_uv(d);
        let n = self.size_at(mip);
        let x = ((u * n as f32) as u32).min(n - 1);
        let y = ((v * n as f32) as u32).min(n - 1);
        self.face(mip, face)[(y * n + x) as usize]
    }
}

/// The seam metric of one mip: the mean colour step between a border texel
/// and its neighbour across the face edge, divided by the mean step between
/// horizontally and vertically adjacent texels inside the faces. Seamless
/// (and correctly oriented) faces give about 1; a flipped or misordered face
/// makes its edges jump to neighbours far away, giving several times more.
/// Returns None for mips too small to have an interior.
pub fn seam_ratio(cube: &CubeData, mip: u32) -> Option<f32> {
    let n = cube.size_at(mip);
    if n < 4 {
        return None;
    }
    let diff = |a: [f32; 4], b: [f32; 4]| (0..3).map(|i| (a[i] - b[i]).abs()).sum::<f32>();
    let (mut inner, mut inner_n) = (0.0f64, 0u64);
    for face in 0..6 {
        let px = cube.face(mip, face);
        for y in 0..n {
            for x in 0..n {
                let c = px[(y * n + x) as usize];
                if x + 1 < n {
                    inner += f64::from(diff(c, px[(y * n + x + 1) as usize]));
                    inner_n += 1;
                }
                if y + 1 < n {
                    inner += f64::from(diff(c, px[((y + 1) * n + x) as usize]));
                    inner_n += 1;
                }
            }
        }
    }
    let (mut edge, mut edge_n) = (0.0f64, 0u64);
    let step = 1.0 / n as f32;
    for face in 0..6 {
        let px = cube.face(mip, face);
        for i in 0..n {
            let t = (i as f32 + 0.5) * step;
            // Border texels on the four sides, and the direction half a texel outside.
            for (x, y, u_out, v_out) in
                [(0, i, -0.5 * step, t), (n - 1, i, 1.0 + 0.5 * step, t), (i, 0, t, -0.5 * step), (i, n - 1, t, 1.0 + 0.5 * step)]
            {
                let inside = px[(y * n + x) as usize];
                let across = cube.texel(mip, face_dir(face, u_out, v_out));
                edge += f64::from(diff(inside, across));
                edge_n += 1;
            }
        }
    }
    let inner = inner / inner_n.max(1) as f64;
    let edge = edge / edge_n.max(1) as f64;
    Some(if inner > 0.0 {
        (edge / inner) as f32
    } else if edge > 0.0 {
        f32::INFINITY
    } else {
        1.0
    })
}

#[cfg(test)]
mod seam_tests {
    use super::*;

    /// A cube whose texels hold a smooth function of their direction.
    fn smooth_cube(size: u32, flip_face: Option<usize>) -> CubeData {
        let mut faces = Vec::new();
        for face in 0..6 {
            let mut px = Vec::new();
            for y in 0..size {
                for x in 0..size {
                    let (mut u, v) = ((x as f32 + 0.5) / size as f32, (y as f32 + 0.5) / size as f32);
                    if flip_face == Some(face) {
                        u = 1.0 - u;
                    }
                    let d = face_dir(face, u, v).normalize();
                    px.push([d.x * 0.5 + 0.5, d.y * 0.5 + 0.5, d.z * 0.5 + 0.5, 1.0]);
                }
            }
            faces.push(px);
        }
        CubeData { size, mips: 1, faces }
    }

    #[test]
    fn a_smooth_cube_has_no_seams_and_a_flipped_face_shows() {
        let good = seam_ratio(&smooth_cube(32, None), 0).expect("ratio");
        assert!(good < 1.5, "{good}");
        let bad = seam_ratio(&smooth_cube(32, Some(2)), 0).expect("ratio");
        assert!(bad > 3.0, "{bad}");
    }
}
