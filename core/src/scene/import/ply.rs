//! Stanford PLY (ASCII, binary little- and big-endian), read by `ply-rs-bw` into small structs
//! (no per-element maps): the `vertex` element's `x`, `y`, `z` (any scalar type) and the
//! `face` element's `vertex_indices` (or `vertex_index`) list. PLY has no materials.

use super::{ImportError, Imported, fan};
use glam::DVec3;
use ply_rs_bw::parser::Parser;
use ply_rs_bw::ply::{Property, PropertyAccess};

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
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| read_unguarded(bytes, file)))
        .unwrap_or_else(|_| Err(ImportError::new(file, "the PLY reader failed on this file")))
}

fn read_unguarded(bytes: &[u8], file: &str) -> Result<Imported, ImportError> {
    let mut reader = std::io::BufReader::new(bytes);
    let vp = Parser::<Vertex>::new();
    let fp = Parser::<Face>::new();
    let header = vp
        .read_header(&mut reader)
        .map_err(|e| ImportError::at(file, "header", e.to_string()))?;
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
