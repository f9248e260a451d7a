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
//!   supercompression.
//!
//! Every face of a mip must be square and of the same size, and each mip
//! half the one above; errors name the offending file.

use std::path::{Path, PathBuf};

use crate::Error;
use crate::passes::bake::{CubeData, FACE_NAMES};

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
        load_ktx2(&bytes).map_err(|e| bad(path, e))
    } else {
        Err(bad(path, "expected a directory of face images or a .ktx2 file"))
    }
}

fn srgb_to_linear(v: u8) -> f32 {
    let c = f32::from(v) / 255.0;
    if c <= 0.04045 { c / 12.92 } else { ((c + 0.055) / 1.055).powf(2.4) }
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
        let v = img.pixels().map(|p| [srgb_to_linear(p[0]), srgb_to_linear(p[1]), srgb_to_linear(p[2]), f32::from(p[3]) / 255.0]).collect();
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

/// Decodes one texel's bytes to linear RGBA.
type TexelDecoder = fn(&[u8]) -> [f32; 4];

/// Parse a KTX2 cube (see the module docs for what is accepted).
pub fn load_ktx2(bytes: &[u8]) -> Result<CubeData, String> {
    let reader = ktx2::Reader::new(bytes).map_err(|e| format!("not a KTX2 file: {e:?}"))?;
    let h = reader.header();
    if h.face_count != 6 {
        return Err(format!("not a cubemap ({} faces)", h.face_count));
    }
    if h.supercompression_scheme.is_some() {
        return Err("supercompressed KTX2 is not supported".into());
    }
    if h.pixel_width != h.pixel_height || h.pixel_width == 0 {
        return Err(format!("faces are {}×{}, not square", h.pixel_width, h.pixel_height));
    }
    let format = h.format.map(|f| f.value()).unwrap_or(0);
    let (bpp, decode): (usize, TexelDecoder) = match format {
        97 => (8, |c| {
            let f = |i: usize| crate::hdr::half_to_f32(u16::from_le_bytes([c[i], c[i + 1]]));
            [f(0), f(2), f(4), f(6)]
        }),
        109 => (16, |c| {
            let f = |i: usize| f32::from_le_bytes([c[i], c[i + 1], c[i + 2], c[i + 3]]);
            [f(0), f(4), f(8), f(12)]
        }),
        37 => (4, |c| [f32::from(c[0]) / 255.0, f32::from(c[1]) / 255.0, f32::from(c[2]) / 255.0, f32::from(c[3]) / 255.0]),
        43 => (4, |c| [srgb_to_linear(c[0]), srgb_to_linear(c[1]), srgb_to_linear(c[2]), f32::from(c[3]) / 255.0]),
        other => return Err(format!("vkFormat {other} is not supported (RGBA16F, RGBA32F or RGBA8)")),
    };
    let size = h.pixel_width;
    let mut faces = Vec::new();
    let mut mips = 0;
    for (m, level) in reader.levels().enumerate() {
        let n = (size >> m).max(1) as usize;
        let face_bytes = n * n * bpp;
        if level.data.len() < face_bytes * 6 {
            return Err(format!("mip {m} holds {} bytes, six {n}² faces need {}", level.data.len(), face_bytes * 6));
        }
        for f in 0..6 {
            let d = &level.data[f * face_bytes..(f + 1) * face_bytes];
            faces.push(d.chunks_exact(bpp).map(decode).collect());
        }
        mips += 1;
    }
    if mips == 0 {
        return Err("no mip levels".into());
    }
    Ok(CubeData { size, mips, faces })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A minimal uncompressed RGBA32F KTX2 cube: header, level index, an
    /// empty DFD (just its 4-byte total size), no KVD or SGD.
    pub(crate) fn ktx2_bytes(size: u32, mips: u32, texel: impl Fn(u32, usize, u32, u32) -> [f32; 4]) -> Vec<u8> {
        let dfd_offset = 80 + 24 * mips as usize;
        let header_len = dfd_offset + 4;
        let mut levels: Vec<Vec<u8>> = Vec::new();
        for m in 0..mips {
            let n = (size >> m).max(1);
            let mut d = Vec::new();
            for f in 0..6 {
                for y in 0..n {
                    for x in 0..n {
                        for c in texel(m, f, x, y) {
                            d.extend_from_slice(&c.to_le_bytes());
                        }
                    }
                }
            }
            levels.push(d);
        }
        let mut out = vec![0xAB, 0x4B, 0x54, 0x58, 0x20, 0x32, 0x30, 0xBB, 0x0D, 0x0A, 0x1A, 0x0A];
        for v in [109u32, 4, size, size, 0, 0, 6, mips, 0] {
            out.extend_from_slice(&v.to_le_bytes());
        }
        // dfd offset/len, kvd offset/len (u32), sgd offset/len (u64).
        out.extend_from_slice(&(dfd_offset as u32).to_le_bytes());
        out.extend_from_slice(&4u32.to_le_bytes());
        out.extend_from_slice(&[0u8; 4 * 2 + 8 * 2]);
        let mut offset = header_len as u64;
        let mut index = Vec::new();
        for l in &levels {
            index.extend_from_slice(&offset.to_le_bytes());
            index.extend_from_slice(&(l.len() as u64).to_le_bytes());
            index.extend_from_slice(&(l.len() as u64).to_le_bytes());
            offset += l.len() as u64;
        }
        out.extend(index);
        out.extend_from_slice(&4u32.to_le_bytes());
        for l in levels {
            out.extend(l);
        }
        out
    }

    #[test]
    fn ktx2_cube_round_trips_every_face_and_mip() {
        let bytes = ktx2_bytes(8, 4, |m, f, x, y| [m as f32, f as f32, x as f32, y as f32]);
        let cube = load_ktx2(&bytes).expect("parse");
        assert_eq!((cube.size, cube.mips, cube.faces.len()), (8, 4, 24));
        // Mip 2 is 2×2: texel (x 1, y 1) is index 3.
        assert_eq!(cube.face(2, 5)[3], [2.0, 5.0, 1.0, 1.0]);
        assert_eq!(cube.face(0, 3).len(), 64);
    }

    #[test]
    fn ktx2_refuses_what_it_cannot_read() {
        assert!(load_ktx2(b"not ktx").is_err());
        let mut bytes = ktx2_bytes(4, 1, |_, _, _, _| [0.0; 4]);
        bytes.truncate(bytes.len() - 10);
        assert!(load_ktx2(&bytes).is_err(), "truncated level data");
    }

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
