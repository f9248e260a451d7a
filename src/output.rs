//! Writing images: PNG for the tone-mapped output, OpenEXR for HDR.
//!
//! Files are written atomically (a temporary file in the same directory,
//! then a rename), so an interrupted run never leaves a half-written image
//! that a later comparison would mistake for a result.

use std::path::{Path, PathBuf};

use crate::Error;

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> Error + '_ {
    move |source| Error::Io { path: path.display().to_string(), source }
}

fn temp_path(path: &Path) -> PathBuf {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    path.with_file_name(format!(".{name}.{}.tmp", std::process::id()))
}

fn ensure_parent(path: &Path) -> Result<(), Error> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(io(dir))?;
    }
    Ok(())
}

/// Write RGBA8 pixels as a PNG.
pub fn write_png(path: &Path, width: u32, height: u32, rgba8: &[u8]) -> Result<(), Error> {
    ensure_parent(path)?;
    let img = image::RgbaImage::from_raw(width, height, rgba8.to_vec())
        .ok_or_else(|| Error::Image(format!("{}: pixel buffer does not match {width}×{height}", path.display())))?;
    let tmp = temp_path(path);
    img.save_with_format(&tmp, image::ImageFormat::Png).map_err(|e| Error::Image(format!("{}: {e}", path.display())))?;
    std::fs::rename(&tmp, path).map_err(io(path))
}

/// Write linear RGB floats as an OpenEXR file (32-bit float channels).
pub fn write_exr(path: &Path, width: u32, height: u32, rgb: &[[f32; 3]]) -> Result<(), Error> {
    ensure_parent(path)?;
    if rgb.len() != (width * height) as usize {
        return Err(Error::Image(format!("{}: HDR buffer does not match {width}×{height}", path.display())));
    }
    let tmp = temp_path(path);
    let w = width as usize;
    exr::prelude::write_rgb_file(&tmp, w, height as usize, |x, y| {
        let p = rgb[y * w + x];
        (p[0], p[1], p[2])
    })
    .map_err(|e| Error::Image(format!("{}: {e}", path.display())))?;
    std::fs::rename(&tmp, path).map_err(io(path))
}

/// Write a panorama as Radiance `.hdr` (RGB; alpha dropped).
pub fn write_hdr(path: &Path, p: &crate::cubemap::panorama::Panorama) -> Result<(), Error> {
    ensure_parent(path)?;
    let rgb: Vec<image::Rgb<f32>> = p.pixels.iter().map(|c| image::Rgb([c[0], c[1], c[2]])).collect();
    let tmp = temp_path(path);
    let file = std::fs::File::create(&tmp).map_err(io(&tmp))?;
    image::codecs::hdr::HdrEncoder::new(std::io::BufWriter::new(file))
        .encode(&rgb, p.width as usize, p.height as usize)
        .map_err(|e| Error::Image(format!("{}: {e}", path.display())))?;
    std::fs::rename(&tmp, path).map_err(io(path))
}

/// Write `bytes` to `path` atomically.
pub fn write_bytes(path: &Path, bytes: &[u8]) -> Result<(), Error> {
    ensure_parent(path)?;
    let tmp = temp_path(path);
    std::fs::write(&tmp, bytes).map_err(io(&tmp))?;
    std::fs::rename(&tmp, path).map_err(io(path))
}

/// Linear to sRGB-encoded 8-bit, clamped.
fn srgb8(v: f32) -> u8 {
    let v = if v.is_finite() { v.clamp(0.0, 1.0) } else { 0.0 };
    let s = if v <= 0.003_130_8 { v * 12.92 } else { 1.055 * v.powf(1.0 / 2.4) - 0.055 };
    (s * 255.0 + 0.5) as u8
}

/// Write every face of every mip as `DIR/{face}_mip{m}.exr` (linear HDR,
/// alpha = geometry coverage dropped) and `.png` (clamped, sRGB, with the
/// coverage as alpha). Face names are Vulkan's layer order: px nx py ny pz nz.
/// The whole cube also goes to `DIR/cube.ktx2` (RGBA16F, every mip), which
/// `--cubemap` loads, and mip 0 to `DIR/panorama.hdr` (equirectangular,
/// 4·size × 2·size), the only input the glTF-IBL-Sampler's CLI takes.
pub fn write_cube(dir: &Path, cube: &crate::passes::bake::CubeData) -> Result<Vec<PathBuf>, Error> {
    std::fs::create_dir_all(dir).map_err(io(dir))?;
    let mut written = Vec::new();
    for m in 0..cube.mips {
        let n = cube.size_at(m);
        for (f, name) in crate::passes::bake::FACE_NAMES.iter().enumerate() {
            let px = cube.face(m, f);
            let exr = dir.join(format!("{name}_mip{m}.exr"));
            let rgb: Vec<[f32; 3]> = px.iter().map(|p| [p[0], p[1], p[2]]).collect();
            write_exr(&exr, n, n, &rgb)?;
            let png = dir.join(format!("{name}_mip{m}.png"));
            let rgba: Vec<u8> =
                px.iter().flat_map(|p| [srgb8(p[0]), srgb8(p[1]), srgb8(p[2]), (p[3].clamp(0.0, 1.0) * 255.0 + 0.5) as u8]).collect();
            write_png(&png, n, n, &rgba)?;
            written.extend([exr, png]);
        }
    }
    let ktx2 = dir.join("cube.ktx2");
    write_bytes(&ktx2, &crate::cubemap::ktx2::write(cube, crate::cubemap::ktx2::Ktx2Format::Rgba16f))?;
    written.push(ktx2);
    let pano = dir.join("panorama.hdr");
    write_hdr(&pano, &crate::cubemap::panorama::Panorama::from_cube(cube, 0, 2 * cube.size))?;
    written.push(pano);
    Ok(written)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn png_round_trips_and_leaves_no_temp_file() {
        let dir = std::env::temp_dir().join(format!("refllab-png-{}", std::process::id()));
        let path = dir.join("sub/x.png");
        let px: Vec<u8> = (0..4 * 3 * 2).map(|i| i as u8 * 10).collect();
        write_png(&path, 3, 2, &px).expect("write");
        let back = image::open(&path).expect("read").to_rgba8();
        assert_eq!(back.dimensions(), (3, 2));
        assert_eq!(back.into_raw(), px);
        let leftovers: Vec<_> = std::fs::read_dir(path.parent().expect("dir"))
            .expect("ls")
            .filter_map(|e| e.ok())
            .filter(|e| e.file_name().to_string_lossy().ends_with(".tmp"))
            .collect();
        assert!(leftovers.is_empty());
        let _ = std::fs::remove_dir_all(dir);
    }

    #[test]
    fn srgb_encoding_endpoints_and_midpoint() {
        assert_eq!(srgb8(0.0), 0);
        assert_eq!(srgb8(1.0), 255);
        assert_eq!(srgb8(2.0), 255);
        assert_eq!(srgb8(f32::NAN), 0);
        // Linear 0.214 is sRGB 0.5.
        assert!((srgb8(0.214) as i32 - 128).abs() <= 1);
    }

    #[test]
    fn exr_round_trips() {
        let dir = std::env::temp_dir().join(format!("refllab-exr-{}", std::process::id()));
        let path = dir.join("x.exr");
        let px = vec![[0.5, 2.0, 100.0], [0.0, 0.25, 1e-3]];
        write_exr(&path, 2, 1, &px).expect("write");
        let img = exr::prelude::read_first_rgba_layer_from_file(
            &path,
            |res, _| vec![[0f32; 3]; res.width() * res.height()],
            |buf: &mut Vec<[f32; 3]>, pos, (r, g, b, _a): (f32, f32, f32, f32)| buf[pos.y() * 2 + pos.x()] = [r, g, b],
        )
        .expect("read");
        assert_eq!(img.layer_data.channel_data.pixels, px);
        let _ = std::fs::remove_dir_all(dir);
    }
}
