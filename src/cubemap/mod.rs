//! Loading a prefiltered cubemap made elsewhere (`--cubemap DIR|FILE.ktx2`),
//! the talk's workflow without Unity: bake or filter in another tool, then
//! use the result here instead of baking at load.
//!
//! Accepted inputs:
//! - a directory of images per face, named by face (`px nx py ny pz nz`),
//!   optionally per mip as `{face}_mip{m}` (what `refllab bake` writes), as
//!   EXR (linear HDR) or PNG/JPEG (sRGB, decoded to linear); EXR wins when
//!   both exist;
//! - AMD CubeMapGen's export ([`FaceLayout::CubeMapGen`]): files whose names
//!   end in `c00`..`c05` (+X, −X, +Y, −Y, +Z, −Z, optionally `_m{m}` before
//!   the suffix for mips), stored upside down relative to Vulkan's faces;
//! - a KTX2 cube (what the Khronos glTF-IBL-Sampler writes): six faces,
//!   R16G16B16A16_SFLOAT, R32G32B32A32_SFLOAT or RGBA8 (UNORM/SRGB), no
//!   supercompression;
//! - a Radiance `.hdr` equirectangular panorama (what the glTF-IBL-Sampler
//!   reads), resampled to a cube of face size height / 2, one level.
//!
//! Every face of a mip must be square and of the same size, and each mip
//! half the one above; errors name the offending file.

pub mod compare;
pub mod ggx_exact;
pub mod ktx2;
pub mod panorama;

use std::path::{Path, PathBuf};

use crate::Error;
use crate::passes::bake::{CubeData, FACE_NAMES};
use crate::srgb::srgb8_to_linear;

/// How face files are named and oriented.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum FaceLayout {
    /// `px nx py ny pz nz`, Vulkan's orientation (what `refllab bake` writes).
    #[default]
    Vulkan,
    /// AMD CubeMapGen: `c00..c05` in +X −X +Y −Y +Z −Z order, flipped vertically.
    CubeMapGen,
}

fn bad(path: &Path, problem: impl std::fmt::Display) -> Error {
    Error::Image(format!("{}: {problem}", path.display()))
}

/// Load a cubemap from a directory of faces or a `.ktx2` file.
pub fn load(path: &Path, layout: FaceLayout) -> Result<CubeData, Error> {
    if path.is_dir() {
        load_dir(path, layout)
    } else if path.extension().is_some_and(|e| e.eq_ignore_ascii_case("ktx2")) {
        let bytes = std::fs::read(path).map_err(|source| Error::Io { path: path.display().to_string(), source })?;
        ktx2::load(&bytes).map_err(|e| bad(path, e))
    } else if path.extension().is_some_and(|e| e.eq_ignore_ascii_case("hdr")) {
        let p = read_panorama(path)?;
        Ok(p.to_cube((p.height / 2).max(1)))
    } else {
        Err(bad(path, "expected a directory of face images, a .ktx2 cube or a .hdr panorama"))
    }
}

/// A Radiance `.hdr` panorama, which must be twice as wide as it is tall.
pub fn read_panorama(path: &Path) -> Result<panorama::Panorama, Error> {
    let img = image::open(path).map_err(|e| bad(path, e))?.to_rgba32f();
    let (width, height) = img.dimensions();
    if width != 2 * height || height < 2 {
        return Err(bad(path, format!("an equirectangular panorama is twice as wide as tall, this one is {width}×{height}")));
    }
    Ok(panorama::Panorama { width, height, pixels: img.pixels().map(|p| p.0).collect() })
}

/// One face image as linear RGBA, rows top to bottom.
fn read_face(path: &Path) -> Result<(u32, Vec<[f32; 4]>), Error> {
    let is_exr = path.extension().is_some_and(|e| e.eq_ignore_ascii_case("exr"));
    let (w, h, px) = if is_exr {
        let img = exr::prelude::read_first_rgba_layer_from_file(
            path,
            |res, _| (res.width(), res.height(), vec![[0f32; 4]; res.width() * res.height()]),
            |(w, _, v): &mut (usize, usize, Vec<[f32; 4]>), pos, (r, g, b, a): (f32, f32, f32, f32)| {
                v[pos.y() * *w + pos.x()] = [r, g, b, a]
            },
        )
        .map_err(|e| bad(path, e))?;
        let (w, h, v) = img.layer_data.channel_data.pixels;
        (w as u32, h as u32, v)
    } else {
        let img = image::open(path).map_err(|e| bad(path, e))?.to_rgba8();
        let (w, h) = img.dimensions();
        let v =
            img.pixels().map(|p| [srgb8_to_linear(p[0]), srgb8_to_linear(p[1]), srgb8_to_linear(p[2]), f32::from(p[3]) / 255.0]).collect();
        (w, h, v)
    };
    if w != h || w == 0 {
        return Err(bad(path, format!("a cube face must be square, this one is {w}×{h}")));
    }
    Ok((w, px))
}

fn find(dir: &Path, stem_matches: impl Fn(&str) -> bool) -> Option<PathBuf> {
    let mut found: Vec<PathBuf> = std::fs::read_dir(dir)
        .ok()?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            let ext = p.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
            matches!(ext.as_str(), "exr" | "png" | "jpg" | "jpeg") && p.file_stem().and_then(|s| s.to_str()).is_some_and(&stem_matches)
        })
        .collect();
    // EXR (HDR) before LDR images.
    found.sort_by_key(|p| !p.extension().is_some_and(|e| e.eq_ignore_ascii_case("exr")));
    found.into_iter().next()
}

fn load_dir(dir: &Path, layout: FaceLayout) -> Result<CubeData, Error> {
    let mut faces = Vec::new();
    let mut size = 0;
    let mut mips = 0;
    loop {
        let mut level = Vec::with_capacity(6);
        for (f, name) in FACE_NAMES.iter().enumerate() {
            let path = match layout {
                FaceLayout::Vulkan => find(dir, |s| s == format!("{name}_mip{mips}") || (mips == 0 && s == *name)),
                FaceLayout::CubeMapGen => {
                    let suffix = format!("c{f:02}");
                    find(dir, |s| {
                        let s = s.to_ascii_lowercase();
                        if mips == 0 {
                            s.ends_with(&suffix) && (!s.contains("_m") || s.ends_with(&format!("_m00_{suffix}")))
                        } else {
                            s.ends_with(&format!("_m{mips:02}_{suffix}"))
                        }
                    })
                }
            };
            let Some(path) = path else {
                if f == 0 && mips > 0 {
                    break;
                }
                return Err(bad(dir, format!("no image for face {name} of mip {mips}")));
            };
            let (n, mut px) = read_face(&path)?;
            if mips == 0 && f == 0 {
                size = n;
            }
            let want = (size >> mips).max(1);
            if n != want {
                return Err(bad(&path, format!("face is {n}² but mip {mips} of a {size}² cube must be {want}²")));
            }
            if layout == FaceLayout::CubeMapGen {
                let w = n as usize;
                px = (0..w).rev().flat_map(|y| px[y * w..(y + 1) * w].to_vec()).collect();
            }
            level.push(px);
        }
        if level.is_empty() {
            break;
        }
        faces.extend(level);
        mips += 1;
        if (size >> mips) == 0 {
            break;
        }
    }
    Ok(CubeData { size, mips, faces })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_directory_in_vulkan_or_cubemapgen_layout_loads_the_same_cube() {
        let dir = std::env::temp_dir().join(format!("refllab-cube-{}", std::process::id()));
        let (vk, cmg) = (dir.join("vk"), dir.join("cmg"));
        std::fs::create_dir_all(&vk).expect("dir");
        std::fs::create_dir_all(&cmg).expect("dir");
        let n = 4u32;
        for (f, name) in FACE_NAMES.iter().enumerate() {
            let px: Vec<[f32; 3]> = (0..n * n).map(|i| [f as f32, (i / n) as f32, (i % n) as f32]).collect();
            crate::output::write_exr(&vk.join(format!("{name}_mip0.exr")), n, n, &px).expect("write");
            // CubeMapGen stores faces upside down.
            let flipped: Vec<[f32; 3]> = (0..n).rev().flat_map(|y| px[(y * n) as usize..((y + 1) * n) as usize].to_vec()).collect();
            crate::output::write_exr(&cmg.join(format!("room_c{f:02}.exr")), n, n, &flipped).expect("write");
        }
        let a = load(&vk, FaceLayout::Vulkan).expect("vulkan layout");
        let b = load(&cmg, FaceLayout::CubeMapGen).expect("cubemapgen layout");
        assert_eq!((a.size, a.mips), (4, 1));
        assert_eq!(a, b);
        assert_eq!(a.face(0, 3)[(n + 2) as usize], [3.0, 1.0, 2.0, 1.0]);
        // A missing face is named.
        std::fs::remove_file(vk.join("pz_mip0.exr")).expect("rm");
        let err = load(&vk, FaceLayout::Vulkan).expect_err("missing face").to_string();
        assert!(err.contains("face pz"), "{err}");
        let _ = std::fs::remove_dir_all(dir);
    }
}
