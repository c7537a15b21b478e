//! Stanford PLY (ASCII, binary little- and big-endian), read by `ply-rs-bw` into small structs
//! (no per-element maps): the `vertex` element's `x`, `y`, `z` (any scalar type) and the
//! `face` element's `vertex_indices` (or `vertex_index`) list. PLY has no materials.

use super::{ImportError, Imported, fan};
use glam::DVec3;
use ply_rs_bw::parser::Parser;
use ply_rs_bw::ply::{Encoding, Header, Property, PropertyAccess, PropertyType, ScalarType};

#[derive(Default)]
struct Vertex([f64; 3], bool);

fn scalar(p: &Property) -> Option<f64> {
    Some(match *p {
        Property::Char(v) => v as f64,
        Property::UChar(v) => v as f64,
        Property::Short(v) => v as f64,
        Property::UShort(v) => v as f64,
        Property::Int(v) => v as f64,
        Property::UInt(v) => v as f64,
        Property::Float(v) => v as f64,
        Property::Double(v) => v,
        _ => return None,
    })
}

impl PropertyAccess for Vertex {
    fn new() -> Self {
        Vertex::default()
    }
    fn set_property(&mut self, name: &str, p: Property) {
        let axis = match name {
            "x" => 0,
            "y" => 1,
            "z" => 2,
            "nx" | "ny" | "nz" => {
                self.1 = true;
                return;
            }
            _ => return,
        };
        // A list where a coordinate should be reads as NaN, which validation refuses.
        self.0[axis] = scalar(&p).unwrap_or(f64::NAN);
    }
}

/// A face's vertex indices; `None` when an index is negative or not an integer list.
#[derive(Default)]
struct Face(Option<Vec<u32>>);

impl PropertyAccess for Face {
    fn new() -> Self {
        Face::default()
    }
    fn set_property(&mut self, name: &str, p: Property) {
        if name != "vertex_indices" && name != "vertex_index" {
            return;
        }
        let list: Option<Vec<u32>> = match p {
            Property::ListChar(v) => v.iter().map(|&i| u32::try_from(i).ok()).collect(),
            Property::ListUChar(v) => Some(v.iter().map(|&i| i as u32).collect()),
            Property::ListShort(v) => v.iter().map(|&i| u32::try_from(i).ok()).collect(),
            Property::ListUShort(v) => Some(v.iter().map(|&i| i as u32).collect()),
            Property::ListInt(v) => v.iter().map(|&i| u32::try_from(i).ok()).collect(),
            Property::ListUInt(v) => Some(v),
            _ => None,
        };
        self.0 = list;
    }
}

/// Reads a PLY file's bytes.
pub(super) fn read(bytes: &[u8], file: &str) -> Result<Imported, ImportError> {
    if !bytes.starts_with(b"ply") {
        return Err(ImportError::new(
            file,
            "not a PLY file (no \"ply\" magic line)",
        ));
    }
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        read_unguarded(bytes, file, true)
    }))
    .unwrap_or_else(|_| Err(ImportError::new(file, "the PLY reader failed on this file")))
}

/// [`read`] with the generic reader only (tests compare the two).
#[cfg(test)]
pub(super) fn read_generic(bytes: &[u8], file: &str) -> Result<Imported, ImportError> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        read_unguarded(bytes, file, false)
    }))
    .unwrap_or_else(|_| Err(ImportError::new(file, "the PLY reader failed on this file")))
}

fn read_unguarded(bytes: &[u8], file: &str, fast: bool) -> Result<Imported, ImportError> {
    let mut cursor = std::io::Cursor::new(bytes);
    let vp = Parser::<Vertex>::new();
    let fp = Parser::<Face>::new();
    let header = vp
        .read_header(&mut cursor)
        .map_err(|e| ImportError::at(file, "header", e.to_string()))?;
    if let Some(layout) = binary_layout(&header).filter(|_| fast) {
        let start = cursor.position() as usize;
        return read_binary(&bytes[start.min(bytes.len())..], &header, &layout, file);
    }
    let mut reader = cursor;
    let mut out = Imported::default();
    let mut have_faces = false;
    for (_, element) in &header.elements {
        let bad = |e: std::io::Error| {
            ImportError::at(file, format!("element \"{}\"", element.name), e.to_string())
        };
        match element.name.as_str() {
            "vertex" => {
                let names: Vec<&str> = element.properties.iter().map(|(k, _)| k.as_str()).collect();
                if !["x", "y", "z"].iter().all(|a| names.contains(a)) {
                    return Err(ImportError::at(
                        file,
                        "header",
                        "the vertex element lacks x, y or z",
                    ));
                }
                let vs = vp
                    .read_payload_for_element(&mut reader, element, &header)
                    .map_err(bad)?;
                if vs.iter().any(|v| v.1) {
                    out.ignore("vertex normals");
                }
                out.positions = vs.into_iter().map(|v| DVec3::from_array(v.0)).collect();
            }
            "face" => {
                have_faces = true;
                let fs = fp
                    .read_payload_for_element(&mut reader, element, &header)
                    .map_err(bad)?;
                out.faces.reserve(fs.len());
                for (k, f) in fs.into_iter().enumerate() {
                    let Some(poly) = f.0 else {
                        return Err(ImportError::at(
                            file,
                            format!("face #{}", k + 1),
                            "the face has no vertex index list (or a negative index)",
                        ));
                    };
                    if fan(&poly, &mut out.faces) == 0 {
                        return Err(ImportError::at(
                            file,
                            format!("face #{}", k + 1),
                            "a face needs three vertices",
                        ));
                    }
                }
            }
            _ => {
                // Other elements (edges, materials of some exporters) are read past.
                Parser::<ply_rs_bw::ply::DefaultElement>::new()
                    .read_payload_for_element(&mut reader, element, &header)
                    .map_err(bad)?;
            }
        }
    }
    if !have_faces {
        return Err(ImportError::new(file, "the file has no face element"));
    }
    out.face_material = vec![None; out.faces.len()];
    out.validate(file, |k| format!("vertex #{}", k + 1))?;
    Ok(out)
}

/// Bytes of a binary scalar.
fn size_of(t: &ScalarType) -> usize {
    match t {
        ScalarType::Char | ScalarType::UChar => 1,
        ScalarType::Short | ScalarType::UShort => 2,
        ScalarType::Int | ScalarType::UInt | ScalarType::Float => 4,
        ScalarType::Double => 8,
    }
}

/// One element's binary record: fixed-size scalars, and for `face` one index list between
/// them.
struct Record {
    /// Bytes of the scalars before the list (all of them without a list).
    before: usize,
    /// The list's count and index types, and the bytes of the scalars after it.
    list: Option<(ScalarType, ScalarType, usize)>,
    /// Offset and type of each named scalar, for `x`, `y`, `z`.
    scalars: Vec<(String, usize, ScalarType)>,
}

/// What a binary file that nearly every exporter writes looks like (scalars only, but for
/// one integer index list in `face`): read directly from its bytes, without the generic
/// reader's per-face allocations. None: another layout, for the generic reader.
fn binary_layout(h: &Header) -> Option<Vec<Record>> {
    if h.encoding == Encoding::Ascii {
        return None;
    }
    let mut out = Vec::new();
    for (_, e) in &h.elements {
        let mut r = Record {
            before: 0,
            list: None,
            scalars: Vec::new(),
        };
        for (name, p) in &e.properties {
            match &p.data_type {
                PropertyType::Scalar(t) => match &mut r.list {
                    None => {
                        r.scalars.push((name.clone(), r.before, t.clone()));
                        r.before += size_of(t);
                    }
                    Some((_, _, after)) => *after += size_of(t),
                },
                PropertyType::List(count, index) => {
                    let ok_name = name == "vertex_indices" || name == "vertex_index";
                    let int = |t: &ScalarType| !matches!(t, ScalarType::Float | ScalarType::Double);
                    if e.name != "face"
                        || !ok_name
                        || r.list.is_some()
                        || !int(count)
                        || !int(index)
                    {
                        return None;
                    }
                    r.list = Some((count.clone(), index.clone(), 0));
                }
            }
        }
        out.push(r);
    }
    Some(out)
}

/// Reads binary scalars of one byte order.
struct Bytes<'a> {
    b: &'a [u8],
    big: bool,
}

impl Bytes<'_> {
    #[inline]
    fn arr<const N: usize>(&self, at: usize) -> Option<[u8; N]> {
        let s = self.b.get(at..at + N)?;
        let mut a = [0u8; N];
        a.copy_from_slice(s);
        if self.big {
            a.reverse();
        }
        Some(a)
    }

    /// The scalar of type `t` at `at` as `f64` (what the generic reader's `scalar` gives).
    #[inline]
    fn f64(&self, at: usize, t: &ScalarType) -> Option<f64> {
        Some(match t {
            ScalarType::Char => i8::from_le_bytes(self.arr(at)?) as f64,
            ScalarType::UChar => u8::from_le_bytes(self.arr(at)?) as f64,
            ScalarType::Short => i16::from_le_bytes(self.arr(at)?) as f64,
            ScalarType::UShort => u16::from_le_bytes(self.arr(at)?) as f64,
            ScalarType::Int => i32::from_le_bytes(self.arr(at)?) as f64,
            ScalarType::UInt => u32::from_le_bytes(self.arr(at)?) as f64,
            ScalarType::Float => f32::from_le_bytes(self.arr(at)?) as f64,
            ScalarType::Double => f64::from_le_bytes(self.arr(at)?),
        })
    }

    /// The integer of type `t` at `at` (None past the end; negative values as they are).
    #[inline]
    fn int(&self, at: usize, t: &ScalarType) -> Option<i64> {
        Some(match t {
            ScalarType::Char => i8::from_le_bytes(self.arr(at)?) as i64,
            ScalarType::UChar => u8::from_le_bytes(self.arr(at)?) as i64,
            ScalarType::Short => i16::from_le_bytes(self.arr(at)?) as i64,
            ScalarType::UShort => u16::from_le_bytes(self.arr(at)?) as i64,
            ScalarType::Int => i32::from_le_bytes(self.arr(at)?) as i64,
            ScalarType::UInt => u32::from_le_bytes(self.arr(at)?) as i64,
            ScalarType::Float | ScalarType::Double => return None,
        })
    }
}

/// [`read_unguarded`] for a [`binary_layout`]: the payload `data` after the header.
fn read_binary(
    data: &[u8],
    h: &Header,
    layout: &[Record],
    file: &str,
) -> Result<Imported, ImportError> {
    let b = Bytes {
        b: data,
        big: h.encoding == Encoding::BinaryBigEndian,
    };
    let mut at = 0usize;
    let mut out = Imported::default();
    let mut have_faces = false;
    let mut poly: Vec<u32> = Vec::new();
    for ((_, e), r) in h.elements.iter().zip(layout) {
        let truncated = || {
            ImportError::at(
                file,
                format!("element \"{}\"", e.name),
                "unexpected end of file",
            )
        };
        match e.name.as_str() {
            "vertex" => {
                let find = |a: &str| r.scalars.iter().find(|(n, _, _)| n == a);
                let (Some(x), Some(y), Some(z)) = (find("x"), find("y"), find("z")) else {
                    return Err(ImportError::at(
                        file,
                        "header",
                        "the vertex element lacks x, y or z",
                    ));
                };
                if e.count > 0
                    && r.scalars
                        .iter()
                        .any(|(n, _, _)| n == "nx" || n == "ny" || n == "nz")
                {
                    out.ignore("vertex normals");
                }
                let size = r.before;
                let end = e.count.checked_mul(size).and_then(|n| n.checked_add(at));
                if end.is_none_or(|end| end > data.len()) {
                    return Err(truncated());
                }
                out.positions.reserve_exact(e.count);
                for k in 0..e.count {
                    let base = at + k * size;
                    let c = |(_, o, t): &(String, usize, ScalarType)| b.f64(base + o, t);
                    let (Some(px), Some(py), Some(pz)) = (c(x), c(y), c(z)) else {
                        return Err(truncated());
                    };
                    out.positions.push(DVec3::new(px, py, pz));
                }
                at += e.count * size;
            }
            "face" => {
                have_faces = true;
                let Some((count_t, index_t, after)) = &r.list else {
                    if e.count == 0 {
                        continue;
                    }
                    return Err(ImportError::at(
                        file,
                        "face #1",
                        "the face has no vertex index list (or a negative index)",
                    ));
                };
                let (cs, is) = (size_of(count_t), size_of(index_t));
                out.faces.reserve(e.count);
                for k in 0..e.count {
                    at += r.before;
                    let n = b.int(at, count_t).ok_or_else(truncated)?;
                    at += cs;
                    let bad = || {
                        ImportError::at(
                            file,
                            format!("face #{}", k + 1),
                            "the face has no vertex index list (or a negative index)",
                        )
                    };
                    if n < 0 {
                        return Err(bad());
                    }
                    poly.clear();
                    for j in 0..n as usize {
                        let i = b.int(at + j * is, index_t).ok_or_else(truncated)?;
                        poly.push(u32::try_from(i).map_err(|_| bad())?);
                    }
                    at += n as usize * is + after;
                    if fan(&poly, &mut out.faces) == 0 {
                        return Err(ImportError::at(
                            file,
                            format!("face #{}", k + 1),
                            "a face needs three vertices",
                        ));
                    }
                }
                if at > data.len() {
                    return Err(truncated());
                }
            }
            _ => {
                // Other elements (all scalars here) are skipped.
                let end = e
                    .count
                    .checked_mul(r.before)
                    .and_then(|n| n.checked_add(at));
                match end {
                    Some(end) if end <= data.len() => at = end,
                    _ => return Err(truncated()),
                }
            }
        }
    }
    if !have_faces {
        return Err(ImportError::new(file, "the file has no face element"));
    }
    out.face_material = vec![None; out.faces.len()];
    out.validate(file, |k| format!("vertex #{}", k + 1))?;
    Ok(out)
}
