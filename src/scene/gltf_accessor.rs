//! glTF accessors decoded: takes a file's buffers and one accessor, gives its elements as
//! f64 components or its raw index bytes, every byte range checked against its buffer
//! view and buffer. Components are float, or (`KHR_mesh_quantization`, what gltfpack and
//! meshoptimizer write) signed or unsigned bytes and shorts, normalized by glTF's rule
//! (`max(c / 127, -1)`, `c / 255`, `max(c / 32767, -1)`, `c / 65535`) or taken as they are;
//! a sparse accessor's substitutions are applied over its base (zeros without a buffer
//! view). Errors are messages for the reader ([`super::gltf`]) to prefix with the
//! accessor's JSON path.

use gltf::Accessor;
use gltf::accessor::sparse::IndexType;
use gltf::accessor::{DataType, Dimensions};
use gltf::buffer::View;

/// The elements of `acc`, `N` components each (`SCALAR`, `VEC2`, `VEC3`, `VEC4` for N = 1
/// to 4), as f64, each component finite.
pub(crate) fn floats<const N: usize>(
    buffers: &[Vec<u8>],
    acc: &Accessor,
) -> Result<Vec<[f64; N]>, String> {
    let dims = [
        Dimensions::Scalar,
        Dimensions::Vec2,
        Dimensions::Vec3,
        Dimensions::Vec4,
    ];
    let ty = acc.data_type();
    if acc.dimensions() != dims[N - 1] || matches!(ty, DataType::U32) {
        return Err(format!(
            "expected {:?} elements of float, byte or short components, got {:?} of {ty:?}",
            dims[N - 1],
            acc.dimensions()
        ));
    }
    let decode = Component::new(ty, acc.normalized());
    let size = N * decode.width;
    let mut out = match acc.view() {
        Some(view) => {
            let stride = view.stride().unwrap_or(size);
            let bytes = view_bytes(buffers, &view, acc.offset(), acc.count(), size, stride)?;
            (0..acc.count())
                .map(|i| decode.element::<N>(&bytes[i * stride..]))
                .collect()
        }
        None if acc.sparse().is_some() => vec![[0.0; N]; acc.count()],
        None => return Err("has no bufferView and is not sparse".into()),
    };
    if let Some(sparse) = acc.sparse() {
        let (indices, values) = (sparse.indices(), sparse.values());
        let width = match indices.index_type() {
            IndexType::U8 => 1,
            IndexType::U16 => 2,
            IndexType::U32 => 4,
        };
        let k = sparse.count();
        let at = view_bytes(buffers, &indices.view(), indices.offset(), k, width, width)
            .map_err(|m| format!("sparse.indices: {m}"))?;
        let vals = view_bytes(buffers, &values.view(), values.offset(), k, size, size)
            .map_err(|m| format!("sparse.values: {m}"))?;
        for j in 0..k {
            let i = unsigned(&at[j * width..], width) as usize;
            let slot = out.get_mut(i).ok_or_else(|| {
                format!(
                    "sparse.indices: element {j} is {i}, past the {} elements",
                    acc.count()
                )
            })?;
            *slot = decode.element::<N>(&vals[j * size..]);
        }
    }
    match out.iter().position(|e| !e.iter().all(|c| c.is_finite())) {
        Some(i) => Err(format!("element {i} is not finite: {:?}", out[i])),
        None => Ok(out),
    }
}

/// The bytes from an accessor's first element to the end of its last (`stride` apart,
/// `size` each), checked to lie in its buffer view and buffer; a sparse accessor is an
/// error (its reader is [`floats`]).
pub(crate) fn dense_bytes<'b>(
    buffers: &'b [Vec<u8>],
    acc: &Accessor,
) -> Result<(&'b [u8], usize), String> {
    if acc.sparse().is_some() {
        return Err("a sparse accessor is not supported here".into());
    }
    let view = acc.view().ok_or("has no bufferView")?;
    let size = acc.size();
    let stride = view.stride().unwrap_or(size);
    Ok((
        view_bytes(buffers, &view, acc.offset(), acc.count(), size, stride)?,
        stride,
    ))
}

/// `count` elements of `size` bytes, `stride` apart, from `offset` in `view`.
fn view_bytes<'b>(
    buffers: &'b [Vec<u8>],
    view: &View,
    offset: usize,
    count: usize,
    size: usize,
    stride: usize,
) -> Result<&'b [u8], String> {
    if stride < size {
        return Err(format!("byteStride {stride} < element size {size}"));
    }
    let span = match count {
        0 => 0,
        c => (c - 1) as u128 * stride as u128 + size as u128,
    };
    let start = view.offset() as u128 + offset as u128;
    let in_view = offset as u128 + span <= view.length() as u128;
    let buffer = &buffers[view.buffer().index()];
    let end = start + span;
    if !in_view || end > buffer.len() as u128 {
        return Err(format!(
            "its {count} elements (bytes {start}..{end}) lie outside bufferViews[{}] or its \
             buffer of {} bytes",
            view.index(),
            buffer.len()
        ));
    }
    Ok(&buffer[start as usize..end as usize])
}

/// A little-endian unsigned integer of `width` bytes at the start of `b`.
pub(crate) fn unsigned(b: &[u8], width: usize) -> u32 {
    let mut w = [0u8; 4];
    w[..width].copy_from_slice(&b[..width]);
    u32::from_le_bytes(w)
}

/// How one component is stored.
struct Component {
    ty: DataType,
    normalized: bool,
    width: usize,
}

impl Component {
    fn new(ty: DataType, normalized: bool) -> Component {
        let width = match ty {
            DataType::I8 | DataType::U8 => 1,
            DataType::I16 | DataType::U16 => 2,
            DataType::U32 | DataType::F32 => 4,
        };
        Component {
            ty,
            normalized,
            width,
        }
    }

    /// The `N` components at the start of `b`.
    fn element<const N: usize>(&self, b: &[u8]) -> [f64; N] {
        std::array::from_fn(|k| self.value(&b[k * self.width..]))
    }

    /// One component at the start of `b`, by glTF's rule for its type.
    fn value(&self, b: &[u8]) -> f64 {
        let n = self.normalized;
        match self.ty {
            DataType::F32 => f64::from(f32::from_le_bytes([b[0], b[1], b[2], b[3]])),
            DataType::I8 if n => (f64::from(b[0] as i8) / 127.0).max(-1.0),
            DataType::I8 => f64::from(b[0] as i8),
            DataType::U8 if n => f64::from(b[0]) / 255.0,
            DataType::U8 => f64::from(b[0]),
            DataType::I16 if n => (f64::from(i16::from_le_bytes([b[0], b[1]])) / 32767.0).max(-1.0),
            DataType::I16 => f64::from(i16::from_le_bytes([b[0], b[1]])),
            DataType::U16 if n => f64::from(u16::from_le_bytes([b[0], b[1]])) / 65535.0,
            DataType::U16 => f64::from(u16::from_le_bytes([b[0], b[1]])),
            DataType::U32 => f64::from(u32::from_le_bytes([b[0], b[1], b[2], b[3]])),
        }
    }
}
