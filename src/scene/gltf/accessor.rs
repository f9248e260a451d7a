//! Accessor reading, every range checked before a byte is touched.
//!
//! Why our own reader instead of `gltf::accessor::Reader`: the crate's reader
//! trusts offsets, strides and counts (it slices the buffer with them and
//! panics or reads neighbouring data when they lie), and its sparse path
//! trusts sparse indices. Here each accessor is first checked with
//! [`validate::accessor_layout`] against its view, and the view against the
//! buffer's *actual* bytes, then copied element by element into a tightly
//! packed vector (sparse substitutions applied, each sparse index checked),
//! and only then converted. Components are read with `from_le_bytes` on
//! copied slices, so misaligned data reads correctly and nothing needs
//! `unsafe` or alignment.

use gltf::json::accessor::{ComponentType, Type};
use gltf::json::validation::Checked;

use super::source::Source;
use crate::scene::{SceneError, validate};

/// Accessors with no bufferView are zeros; refuse absurd counts for those
/// rather than trying to allocate them (a view-backed accessor is bounded by
/// its buffer's real size already).
const MAX_SYNTHETIC_BYTES: usize = 256 << 20;

/// An accessor's elements, tightly packed (matrix column padding kept).
pub struct Packed {
    pub component: ComponentType,
    pub ty: Type,
    pub normalized: bool,
    pub count: usize,
    bytes: Vec<u8>,
}

pub fn component_size(c: ComponentType) -> usize {
    match c {
        ComponentType::I8 | ComponentType::U8 => 1,
        ComponentType::I16 | ComponentType::U16 => 2,
        ComponentType::U32 | ComponentType::F32 => 4,
    }
}

/// (rows, columns) of an element.
fn shape(t: Type) -> (usize, usize) {
    match t {
        Type::Scalar => (1, 1),
        Type::Vec2 => (2, 1),
        Type::Vec3 => (3, 1),
        Type::Vec4 => (4, 1),
        Type::Mat2 => (2, 2),
        Type::Mat3 => (3, 3),
        Type::Mat4 => (4, 4),
    }
}

pub fn type_name(t: Type) -> &'static str {
    match t {
        Type::Scalar => "SCALAR",
        Type::Vec2 => "VEC2",
        Type::Vec3 => "VEC3",
        Type::Vec4 => "VEC4",
        Type::Mat2 => "MAT2",
        Type::Mat3 => "MAT3",
        Type::Mat4 => "MAT4",
    }
}

pub fn component_name(c: ComponentType) -> &'static str {
    match c {
        ComponentType::I8 => "BYTE",
        ComponentType::U8 => "UNSIGNED_BYTE",
        ComponentType::I16 => "SHORT",
        ComponentType::U16 => "UNSIGNED_SHORT",
        ComponentType::U32 => "UNSIGNED_INT",
        ComponentType::F32 => "FLOAT",
    }
}

fn to_usize(v: u64) -> usize {
    usize::try_from(v).unwrap_or(usize::MAX)
}

/// Read accessor `index`. `used_as` (e.g. `/meshes/0/primitives/0/indices`)
/// goes into error messages so the user can see why it was read.
pub fn read(src: &mut Source, index: usize, used_as: &str) -> Result<Packed, SceneError> {
    let ptr = format!("/accessors/{index}");
    let fail = |src: &Source, at: &str, p: String| src.err(at, format!("{p} (used as {used_as})"));
    let Some(acc) = src.root.accessors.get(index) else {
        return Err(src.err(used_as, format!("accessor {index} does not exist")));
    };
    let (Checked::Valid(ct), Checked::Valid(ty)) = (acc.component_type, acc.type_) else {
        return Err(fail(src, &ptr, "accessor has an unknown type or componentType".into()));
    };
    let (component, normalized, count) = (ct.0, acc.normalized, to_usize(acc.count.0));
    let (buffer_view, offset, sparse) = (acc.buffer_view, to_usize(acc.byte_offset.map_or(0, |o| o.0)), acc.sparse.clone());
    let csize = component_size(component);
    let (rows, cols) = shape(ty);
    let esize = validate::element_size(csize, rows, cols);
    let total = count.checked_mul(esize).ok_or_else(|| fail(src, &ptr, format!("count {count} is too large")))?;

    let mut bytes = match buffer_view {
        Some(view) => {
            let range = src.view(view.value())?;
            let data = src.bytes(&range);
            let stride = validate::accessor_layout(offset, count, esize, range.stride, data.len()).map_err(|p| fail(src, &ptr, p))?;
            let mut out = Vec::with_capacity(total);
            for i in 0..count {
                let start = offset + i * stride; // in range: checked by accessor_layout
                match data.get(start..start + esize) {
                    Some(e) => out.extend_from_slice(e),
                    None => return Err(src.err(&ptr, "accessor element outside its bufferView")),
                }
            }
            out
        }
        None if total <= MAX_SYNTHETIC_BYTES => vec![0u8; total],
        None => return Err(fail(src, &ptr, format!("count {count} is too large for an accessor without bufferView"))),
    };

    if let Some(sp) = sparse {
        let sptr = format!("{ptr}/sparse");
        let n = to_usize(sp.count.0);
        if n > count {
            return Err(fail(src, &format!("{sptr}/count"), format!("sparse count {n} exceeds accessor count {count}")));
        }
        let Checked::Valid(ict) = sp.indices.component_type else {
            return Err(fail(src, &format!("{sptr}/indices/componentType"), "invalid sparse index componentType".into()));
        };
        let isize_ = component_size(ict.0);
        let ioff = to_usize(sp.indices.byte_offset.0);
        let irange = src.view(sp.indices.buffer_view.value())?;
        let idata = src.bytes(&irange);
        if let Err(p) = validate::accessor_layout(ioff, n, isize_, None, idata.len()) {
            return Err(fail(src, &format!("{sptr}/indices"), p));
        }
        let targets: Vec<usize> = (0..n).map(|k| read_uint(idata, ioff + k * isize_, ict.0) as usize).collect();
        let voff = to_usize(sp.values.byte_offset.0);
        let vrange = src.view(sp.values.buffer_view.value())?;
        let vdata = src.bytes(&vrange);
        if let Err(p) = validate::accessor_layout(voff, n, esize, None, vdata.len()) {
            return Err(fail(src, &format!("{sptr}/values"), p));
        }
        let values = vdata.get(voff..voff + n * esize).map(<[u8]>::to_vec).unwrap_or_default();
        for (k, &t) in targets.iter().enumerate() {
            let (Some(dst), Some(v)) = (bytes.get_mut(t * esize..(t + 1) * esize), values.get(k * esize..(k + 1) * esize)) else {
                return Err(fail(
                    src,
                    &format!("{sptr}/indices"),
                    format!("sparse index {t} at position {k} is out of range (count {count})"),
                ));
            };
            dst.copy_from_slice(v);
        }
    }
    Ok(Packed { component, ty, normalized, count, bytes })
}

/// An unsigned integer component at `at` (0 when outside `data`; callers
/// have range-checked already).
fn read_uint(data: &[u8], at: usize, c: ComponentType) -> u32 {
    let b = |n: usize| data.get(at..at + n);
    match c {
        ComponentType::U8 | ComponentType::I8 => b(1).map_or(0, |b| u32::from(b[0])),
        ComponentType::U16 | ComponentType::I16 => b(2).and_then(|b| b.try_into().ok()).map_or(0, |b| u32::from(u16::from_le_bytes(b))),
        ComponentType::U32 | ComponentType::F32 => b(4).and_then(|b| b.try_into().ok()).map_or(0, u32::from_le_bytes),
    }
}

impl Packed {
    /// Check the element type and component encoding, glTF §3.7.2.1: floats,
    /// or (when `normalized_ok`) normalised integers of the listed types.
    pub fn expect(&self, types: &[Type], normalized_ok: &[ComponentType]) -> Result<(), String> {
        let ok_component = self.component == ComponentType::F32 || (self.normalized && normalized_ok.contains(&self.component));
        if types.contains(&self.ty) && ok_component {
            return Ok(());
        }
        let wanted: Vec<&str> = types.iter().map(|&t| type_name(t)).collect();
        let mut enc: Vec<String> = vec!["FLOAT".into()];
        enc.extend(normalized_ok.iter().map(|&c| format!("normalized {}", component_name(c))));
        Err(format!(
            "accessor is {} {}{}, expected {} of {}",
            type_name(self.ty),
            if self.normalized { "normalized " } else { "" },
            component_name(self.component),
            wanted.join("/"),
            enc.join(", ")
        ))
    }

    /// Elements as floats, `N` wide: the element's components overwrite the
    /// start of `fill` (so a VEC3 colour keeps `fill`'s alpha).
    pub fn floats<const N: usize>(&self, fill: [f32; N]) -> Vec<[f32; N]> {
        let csize = component_size(self.component);
        let (rows, cols) = shape(self.ty);
        let esize = validate::element_size(csize, rows, cols);
        if esize == 0 {
            return Vec::new();
        }
        self.bytes
            .chunks_exact(esize)
            .map(|e| {
                let mut out = fill;
                for (i, o) in out.iter_mut().enumerate().take(rows) {
                    *o = self.component_f32(e, i * csize);
                }
                out
            })
            .collect()
    }

    fn component_f32(&self, e: &[u8], at: usize) -> f32 {
        let n = self.normalized;
        let b = |k: usize| e.get(at..at + k);
        match self.component {
            ComponentType::F32 => b(4).and_then(|b| b.try_into().ok()).map_or(0.0, f32::from_le_bytes),
            ComponentType::U8 => b(1).map_or(0.0, |b| f32::from(b[0]) / if n { 255.0 } else { 1.0 }),
            ComponentType::I8 => b(1).map_or(0.0, |b| {
                let v = f32::from(b[0] as i8);
                if n { (v / 127.0).max(-1.0) } else { v }
            }),
            ComponentType::U16 => {
                b(2).and_then(|b| b.try_into().ok()).map_or(0.0, |b| f32::from(u16::from_le_bytes(b)) / if n { 65535.0 } else { 1.0 })
            }
            ComponentType::I16 => b(2).and_then(|b| b.try_into().ok()).map_or(0.0, |b| {
                let v = f32::from(i16::from_le_bytes(b));
                if n { (v / 32767.0).max(-1.0) } else { v }
            }),
            ComponentType::U32 => b(4).and_then(|b| b.try_into().ok()).map_or(0.0, |b| u32::from_le_bytes(b) as f32),
        }
    }

    /// Scalar unsigned indices widened to u32 (glTF §3.7.2.1: u8, u16, u32).
    pub fn indices(&self) -> Result<Vec<u32>, String> {
        if self.ty != Type::Scalar
            || !matches!(self.component, ComponentType::U8 | ComponentType::U16 | ComponentType::U32)
            || self.normalized
        {
            return Err(format!(
                "index accessor is {} {}, expected SCALAR UNSIGNED_BYTE/UNSIGNED_SHORT/UNSIGNED_INT",
                type_name(self.ty),
                component_name(self.component)
            ));
        }
        let size = component_size(self.component);
        Ok((0..self.count).map(|i| read_uint(&self.bytes, i * size, self.component)).collect())
    }
}
