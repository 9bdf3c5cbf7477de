//! Accessor reading for the glTF importer: bufferView byte ranges,
//! typed elements (normalized integers included), float vectors with
//! finiteness checks, indices, and sparse accessors, every range checked
//! so a malformed file is an [`ImportError`] naming the element.

use super::{MAX_FILE_BYTES, Reader};
use crate::import::ImportError;
use ::gltf::accessor::{DataType, Dimensions};

impl Reader<'_> {
    /// The byte slice and stride of `count` elements of `elem` bytes
    /// from byte `offset` of bufferView `view`, every byte in range;
    /// `ael` names the reader (`... (accessors[2])`,
    /// `... (accessors[2].sparse.indices)`).
    pub(super) fn view_bytes(
        &self,
        ael: &str,
        view: &::gltf::buffer::View,
        offset: usize,
        count: usize,
        elem: usize,
    ) -> Result<(&[u8], usize), ImportError> {
        let vi = view.index();
        let data = &self.buffers[view.buffer().index()];
        let (vo, vl) = (view.offset(), view.length());
        let Some(view_bytes) = vo.checked_add(vl).and_then(|end| data.get(vo..end)) else {
            return Err(self.err(
                format!("bufferViews[{vi}]"),
                format!(
                    "bytes {vo}..{} are past the end of buffers[{}] ({} bytes), read by {ael}",
                    vo.saturating_add(vl),
                    view.buffer().index(),
                    data.len()
                ),
            ));
        };
        let stride = view.stride().unwrap_or(elem);
        if stride < elem {
            return Err(self.err(
                format!("bufferViews[{vi}].byteStride"),
                format!("is {stride}, less than the element size {elem} of {ael}"),
            ));
        }
        if count == 0 {
            return Ok((&[], stride));
        }
        let end = (count - 1)
            .checked_mul(stride)
            .and_then(|x| x.checked_add(elem))
            .and_then(|x| x.checked_add(offset));
        match end {
            Some(end) if end <= view_bytes.len() => Ok((&view_bytes[offset..end], stride)),
            _ => Err(self.err(
                ael,
                format!(
                    "is out of range: {count} elements of {elem} bytes (stride {stride}) from byte {offset} need more than the {} bytes of bufferViews[{vi}]",
                    view_bytes.len()
                ),
            )),
        }
    }

    /// The `count` elements of accessor `a`, each `elem` bytes decoded by
    /// `read`: from its bufferView, or `zero`s where a sparse accessor
    /// has none; then, for a sparse accessor, element
    /// `indices[k]` replaced by `values[k]` for each `k < sparse.count`
    /// (indices strictly increasing and below `count`, as glTF requires;
    /// anything else is an error naming `accessors[i].sparse.indices`).
    pub(super) fn elements<T: Copy>(
        &self,
        el: &str,
        a: &::gltf::Accessor,
        elem: usize,
        zero: T,
        read: impl Fn(&[u8]) -> T,
    ) -> Result<Vec<T>, ImportError> {
        let ai = a.index();
        let ael = format!("{el} (accessors[{ai}])");
        let count = a.count();
        let mut out: Vec<T> = match a.view() {
            Some(view) => {
                let (bytes, stride) = self.view_bytes(&ael, &view, a.offset(), count, elem)?;
                (0..count)
                    .map(|k| read(&bytes[k * stride..k * stride + elem]))
                    .collect()
            }
            None if a.sparse().is_none() => {
                return Err(self.err(&ael, "has neither a bufferView nor sparse data"));
            }
            None => {
                // All zeros but the sparse values: bounded like a buffer.
                let bytes = count.checked_mul(std::mem::size_of::<T>().max(elem));
                if bytes.is_none_or(|b| b as u64 > MAX_FILE_BYTES) {
                    return Err(self.err(
                        format!("{el} (accessors[{ai}].count)"),
                        format!(
                            "is {count}: a sparse accessor without a bufferView may hold at most {} GiB",
                            MAX_FILE_BYTES >> 30
                        ),
                    ));
                }
                vec![zero; count]
            }
        };
        let Some(sparse) = a.sparse() else {
            return Ok(out);
        };
        let n = sparse.count();
        if n > count {
            return Err(self.err(
                format!("{el} (accessors[{ai}].sparse.count)"),
                format!("is {n}, more than the accessor's count {count}"),
            ));
        }
        let iel = format!("{el} (accessors[{ai}].sparse.indices)");
        let ix = sparse.indices();
        let isize = ix.index_type().size();
        let (ib, istride) = self.view_bytes(&iel, &ix.view(), ix.offset(), n, isize)?;
        let vel = format!("{el} (accessors[{ai}].sparse.values)");
        let vals = sparse.values();
        let (vb, vstride) = self.view_bytes(&vel, &vals.view(), vals.offset(), n, elem)?;
        let mut prev: Option<usize> = None;
        for k in 0..n {
            let b = &ib[k * istride..k * istride + isize];
            let i = match isize {
                1 => usize::from(b[0]),
                2 => usize::from(u16::from_le_bytes([b[0], b[1]])),
                _ => u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize,
            };
            if i >= count {
                return Err(self.err(
                    &iel,
                    format!("index {k} is {i}, past the accessor's count {count}"),
                ));
            }
            if let Some(p) = prev
                && i <= p
            {
                return Err(self.err(
                    &iel,
                    format!("must strictly increase: index {k} is {i}, after {p}"),
                ));
            }
            prev = Some(i);
            out[i] = read(&vb[k * vstride..k * vstride + elem]);
        }
        Ok(out)
    }

    /// A float accessor of `N` components (`VEC2`/`VEC3`/`VEC4`): `f32`,
    /// or normalized `u8`/`u16` where `normalized_ok` (texture
    /// coordinates); sparse or not.
    pub(super) fn floats<const N: usize>(
        &self,
        el: &str,
        a: &::gltf::Accessor,
        normalized_ok: bool,
    ) -> Result<Vec<[f32; N]>, ImportError> {
        let dims = match a.dimensions() {
            Dimensions::Vec2 => 2,
            Dimensions::Vec3 => 3,
            Dimensions::Scalar => 1,
            Dimensions::Vec4 => 4,
            Dimensions::Mat2 | Dimensions::Mat3 | Dimensions::Mat4 => 0,
        };
        if dims != N {
            return Err(self.err(
                format!("{el} (accessors[{}])", a.index()),
                format!("has type {:?}, expected VEC{N}", a.dimensions()),
            ));
        }
        let (size, read): (usize, fn(&[u8]) -> f32) = match (a.data_type(), a.normalized()) {
            (DataType::F32, _) => (4, |b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])),
            (DataType::U8, true) if normalized_ok => (1, |b| f32::from(b[0]) / 255.0),
            (DataType::U16, true) if normalized_ok => {
                (2, |b| f32::from(u16::from_le_bytes([b[0], b[1]])) / 65535.0)
            }
            (t, n) => {
                return Err(self.err(
                    format!("{el} (accessors[{}])", a.index()),
                    format!(
                        "has component type {t:?}{}: expected FLOAT{}",
                        if n { " (normalized)" } else { "" },
                        if normalized_ok {
                            " or normalized UNSIGNED_BYTE / UNSIGNED_SHORT"
                        } else {
                            ""
                        }
                    ),
                ));
            }
        };
        self.elements(el, a, size * N, [0.0; N], |e| {
            let mut v = [0.0f32; N];
            for (c, slot) in v.iter_mut().enumerate() {
                *slot = read(&e[c * size..]);
            }
            v
        })
    }

    /// An index accessor: `SCALAR` of u8, u16 or u32 (sparse or not).
    pub(super) fn indices(&self, el: &str, a: &::gltf::Accessor) -> Result<Vec<u32>, ImportError> {
        let size = match (a.dimensions(), a.data_type()) {
            (Dimensions::Scalar, DataType::U8) => 1,
            (Dimensions::Scalar, DataType::U16) => 2,
            (Dimensions::Scalar, DataType::U32) => 4,
            (d, t) => {
                return Err(self.err(
                    format!("{el} (accessors[{}])", a.index()),
                    format!(
                        "has type {d:?} of {t:?}: indices must be SCALAR UNSIGNED_BYTE, UNSIGNED_SHORT or UNSIGNED_INT"
                    ),
                ));
            }
        };
        self.elements(el, a, size, 0, |b| match size {
            1 => u32::from(b[0]),
            2 => u32::from(u16::from_le_bytes([b[0], b[1]])),
            _ => u32::from_le_bytes([b[0], b[1], b[2], b[3]]),
        })
    }

    /// glTF forbids an index of the largest value of its type (255,
    /// 65535, 2³² − 1: the primitive restart values of graphics APIs) in
    /// the indices `idx` of accessor `a` (element `el`).
    pub(super) fn no_restart(
        &self,
        el: &str,
        a: &::gltf::Accessor,
        idx: &[u32],
    ) -> Result<(), ImportError> {
        let restart = match a.data_type() {
            DataType::U8 => u32::from(u8::MAX),
            DataType::U16 => u32::from(u16::MAX),
            DataType::U32 | DataType::I8 | DataType::I16 | DataType::F32 => u32::MAX,
        };
        match idx.iter().position(|&i| i == restart) {
            Some(k) => Err(self.err(
                format!("{el} (accessors[{}])", a.index()),
                format!(
                    "index {k} is {restart}, the primitive restart value of {:?}, which glTF forbids in indices",
                    a.data_type()
                ),
            )),
            None => Ok(()),
        }
    }
}
