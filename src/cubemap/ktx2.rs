//! KTX2 cubes in and out: the container the Khronos glTF-IBL-Sampler writes
//! (and reads with `-inputIsCubeMap`), so a cube can go from refllab's bake
//! to the peer tool and back without conversion.
//!
//! Reading accepts six-face, uncompressed RGBA16F/RGBA32F/RGBA8 files.
//! Writing produces what libktx validates: a basic data format descriptor
//! (RGBSDA, linear, float samples with the ±1.0 bounds the spec asks of
//! float channels), mip levels stored smallest first, each aligned to the
//! texel size (KTX2 §3.9: `lcm(texel block size, 4)`), and a level index
//! that still lists level 0 first.

use crate::passes::bake::CubeData;

/// Decodes one texel's bytes to linear RGBA.
type TexelDecoder = fn(&[u8]) -> [f32; 4];

/// Parse a KTX2 cube (see the module docs for what is accepted).
pub fn load(bytes: &[u8]) -> Result<CubeData, String> {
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
        43 => (4, |c| {
            [
                crate::srgb::srgb8_to_linear(c[0]),
                crate::srgb::srgb8_to_linear(c[1]),
                crate::srgb::srgb8_to_linear(c[2]),
                f32::from(c[3]) / 255.0,
            ]
        }),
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

/// Texel formats the writer produces.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Ktx2Format {
    /// VK_FORMAT_R16G16B16A16_SFLOAT (97): what the bake holds.
    Rgba16f,
    /// VK_FORMAT_R32G32B32A32_SFLOAT (109).
    Rgba32f,
}

impl Ktx2Format {
    fn vk_format(self) -> u32 {
        match self {
            Ktx2Format::Rgba16f => 97,
            Ktx2Format::Rgba32f => 109,
        }
    }

    fn channel_bytes(self) -> u32 {
        match self {
            Ktx2Format::Rgba16f => 2,
            Ktx2Format::Rgba32f => 4,
        }
    }

    fn encode(self, out: &mut Vec<u8>, texel: [f32; 4]) {
        for c in texel {
            match self {
                Ktx2Format::Rgba16f => out.extend_from_slice(&crate::hdr::f32_to_half(c).to_le_bytes()),
                Ktx2Format::Rgba32f => out.extend_from_slice(&c.to_le_bytes()),
            }
        }
    }
}

/// The basic data format descriptor of a linear RGBA float format.
fn float_rgba_dfd(channel_bytes: u32) -> Vec<u8> {
    const SAMPLE_FLOAT: u8 = 0x80;
    const SAMPLE_SIGNED: u8 = 0x40;
    let block_size: u32 = 24 + 16 * 4;
    let mut d = Vec::with_capacity(4 + block_size as usize);
    d.extend_from_slice(&(4 + block_size).to_le_bytes());
    // vendorId 0 (Khronos) and descriptorType 0 (basic).
    d.extend_from_slice(&0u32.to_le_bytes());
    // versionNumber 2 (KDF 1.3), descriptorBlockSize.
    d.extend_from_slice(&2u16.to_le_bytes());
    d.extend_from_slice(&(block_size as u16).to_le_bytes());
    // colorModel RGBSDA, primaries BT.709, transfer linear, straight alpha.
    d.extend_from_slice(&[1, 1, 1, 0]);
    // texelBlockDimension 1×1×1×1 (stored minus one), then bytesPlane0..7.
    d.extend_from_slice(&[0, 0, 0, 0]);
    d.extend_from_slice(&[(channel_bytes * 4) as u8, 0, 0, 0, 0, 0, 0, 0]);
    for (i, channel) in [0u8, 1, 2, 15].into_iter().enumerate() {
        let bits = channel_bytes * 8;
        d.extend_from_slice(&((i as u32 * bits) as u16).to_le_bytes());
        d.push((bits - 1) as u8);
        d.push(channel | SAMPLE_FLOAT | SAMPLE_SIGNED);
        d.extend_from_slice(&[0, 0, 0, 0]);
        // sampleLower/Upper of a float channel: -1.0 and 1.0.
        d.extend_from_slice(&(-1.0f32).to_bits().to_le_bytes());
        d.extend_from_slice(&1.0f32.to_bits().to_le_bytes());
    }
    d
}

/// Encode every face of every mip of `cube` as a KTX2 cube.
pub fn write(cube: &CubeData, format: Ktx2Format) -> Vec<u8> {
    let texel_bytes = format.channel_bytes() as usize * 4;
    let levels: Vec<Vec<u8>> = (0..cube.mips)
        .map(|m| {
            let mut d = Vec::with_capacity(cube.size_at(m).pow(2) as usize * 6 * texel_bytes);
            for f in 0..6 {
                cube.face(m, f).iter().for_each(|&t| format.encode(&mut d, t));
            }
            d
        })
        .collect();
    let dfd = float_rgba_dfd(format.channel_bytes());
    let index_at = 80;
    let dfd_at = index_at + 24 * levels.len();
    let mut offsets = vec![0u64; levels.len()];
    let mut cursor = dfd_at + dfd.len();
    let align = texel_bytes.max(4);
    // Smallest level first in the file (KTX2 §3.9).
    for m in (0..levels.len()).rev() {
        cursor = cursor.div_ceil(align) * align;
        offsets[m] = cursor as u64;
        cursor += levels[m].len();
    }
    let mut out = Vec::with_capacity(cursor);
    out.extend_from_slice(&[0xAB, 0x4B, 0x54, 0x58, 0x20, 0x32, 0x30, 0xBB, 0x0D, 0x0A, 0x1A, 0x0A]);
    // vkFormat, typeSize, width, height, depth, layers, faces, levels, supercompression.
    for v in [format.vk_format(), format.channel_bytes(), cube.size, cube.size, 0, 0, 6, cube.mips, 0] {
        out.extend_from_slice(&v.to_le_bytes());
    }
    out.extend_from_slice(&(dfd_at as u32).to_le_bytes());
    out.extend_from_slice(&(dfd.len() as u32).to_le_bytes());
    // No key/value data, no supercompression global data.
    out.extend_from_slice(&[0u8; 4 * 2 + 8 * 2]);
    for (l, &offset) in levels.iter().zip(&offsets) {
        out.extend_from_slice(&offset.to_le_bytes());
        out.extend_from_slice(&(l.len() as u64).to_le_bytes());
        out.extend_from_slice(&(l.len() as u64).to_le_bytes());
    }
    out.extend_from_slice(&dfd);
    for m in (0..levels.len()).rev() {
        out.resize(offsets[m] as usize, 0);
        out.extend_from_slice(&levels[m]);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cube(size: u32, mips: u32, texel: impl Fn(u32, usize, u32, u32) -> [f32; 4]) -> CubeData {
        let mut faces = Vec::new();
        for m in 0..mips {
            let n = (size >> m).max(1);
            for f in 0..6 {
                faces.push((0..n * n).map(|i| texel(m, f, i % n, i / n)).collect());
            }
        }
        CubeData { size, mips, faces }
    }

    #[test]
    fn every_face_and_mip_round_trips_in_both_formats() {
        let c = cube(8, 4, |m, f, x, y| [m as f32, f as f32, x as f32, y as f32 + 0.5]);
        for format in [Ktx2Format::Rgba16f, Ktx2Format::Rgba32f] {
            let back = load(&write(&c, format)).expect("parse");
            assert_eq!(back, c, "{format:?}");
            // Mip 2 is 2×2: texel (x 1, y 1) is index 3.
            assert_eq!(back.face(2, 5)[3], [2.0, 5.0, 1.0, 1.5]);
        }
    }

    #[test]
    fn levels_are_stored_smallest_first_and_aligned() {
        let bytes = write(&cube(4, 3, |_, _, _, _| [1.0; 4]), Ktx2Format::Rgba16f);
        let offset = |m: usize| u64::from_le_bytes(bytes[80 + 24 * m..88 + 24 * m].try_into().expect("8 bytes"));
        assert!(offset(2) < offset(1) && offset(1) < offset(0), "{} {} {}", offset(0), offset(1), offset(2));
        assert!((0..3).all(|m| offset(m) % 8 == 0));
        // The last level (level 0) ends the file.
        assert_eq!(offset(0) as usize + 4 * 4 * 8 * 6, bytes.len());
    }

    #[test]
    fn what_it_cannot_read_is_refused_with_a_reason() {
        assert!(load(b"not ktx").expect_err("garbage").contains("not a KTX2 file"));
        let mut bytes = write(&cube(4, 1, |_, _, _, _| [0.0; 4]), Ktx2Format::Rgba32f);
        bytes.truncate(bytes.len() - 10);
        assert!(load(&bytes).is_err(), "truncated level data");
    }
}
