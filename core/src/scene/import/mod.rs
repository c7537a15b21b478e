//! Model files: Wavefront OBJ (+ MTL, through `tobj`), glTF 2.0 and GLB (through `gltf`), and
//! PLY (ASCII and binary, either endianness, through `ply-rs-bw`), read into one form: vertex
//! positions, fan-triangulated faces, and the file's materials. Shading stays flat and
//! untextured, so vertex normals, texture coordinates and textures are ignored (and said so).
//!
//! Every malformed file is an [`ImportError`] naming the file and, where the format has one,
//! the line or element; none panics.

mod gltf;
mod obj;
mod ply;
pub mod write;

use glam::{DVec3, Vec3};
use std::path::Path;

/// Largest model file read, in bytes.
pub const MAX_MODEL_BYTES: u64 = 4 << 30;

/// A material of a model file, in penumbra's terms.
#[derive(Clone, Debug, PartialEq)]
pub struct FileMaterial {
    /// The file's name for it.
    pub name: String,
    /// Linear RGB albedo, clamped to [0, 1].
    pub albedo: Vec3,
    /// Mirror coefficient in [0, 1].
    pub ks: f32,
    /// Emitted radiance (linear RGB); nonzero makes its triangles an area light.
    pub emission: Vec3,
}

/// A model file's contents.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Imported {
    /// Vertex positions, the file's coordinates.
    pub positions: Vec<DVec3>,
    /// Triangles (polygons fan-triangulated), as indices into `positions`.
    pub faces: Vec<[u32; 3]>,
    /// Per face: its material, an index into `materials`, or `None` where the file gives none.
    pub face_material: Vec<Option<u32>>,
    /// The file's materials.
    pub materials: Vec<FileMaterial>,
    /// What the file holds that penumbra ignores ("vertex normals", "texture coordinates",
    /// "textures"), each once.
    pub ignored: Vec<&'static str>,
    /// Problems that did not stop the reading (a material library that cannot be read).
    pub warnings: Vec<String>,
}

impl Imported {
    fn ignore(&mut self, what: &'static str) {
        if !self.ignored.contains(&what) {
            self.ignored.push(what);
        }
    }

    /// Checks every index and position; `locate(k)` says where vertex `k` is in the file.
    fn validate(&self, file: &str, vertex_at: impl Fn(usize) -> String) -> Result<(), ImportError> {
        for (k, p) in self.positions.iter().enumerate() {
            if !p.is_finite() {
                return Err(ImportError::at(
                    file,
                    vertex_at(k),
                    format!("vertex #{} has a non-finite coordinate ({p})", k + 1),
                ));
            }
        }
        let n = self.positions.len();
        for (f, t) in self.faces.iter().enumerate() {
            if let Some(&bad) = t.iter().find(|&&i| i as usize >= n) {
                return Err(ImportError::new(
                    file,
                    format!(
                        "face #{} uses vertex index {bad}, but the file has {n} vertices",
                        f + 1
                    ),
                ));
            }
        }
        Ok(())
    }
}

/// A model file that could not be read.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{file}{}: {message}", location.as_ref().map(|l| format!(":{l}")).unwrap_or_default())]
pub struct ImportError {
    /// The file, as given.
    pub file: String,
    /// Where in it ("12" for a line, "mesh 0, primitive 1" for a glTF element), when known.
    pub location: Option<String>,
    /// What is wrong.
    pub message: String,
}

impl ImportError {
    fn new(file: &str, message: impl Into<String>) -> ImportError {
        ImportError {
            file: file.to_string(),
            location: None,
            message: message.into(),
        }
    }

    fn at(file: &str, location: impl Into<String>, message: impl Into<String>) -> ImportError {
        ImportError {
            file: file.to_string(),
            location: Some(location.into()),
            message: message.into(),
        }
    }
}

/// The model formats penumbra reads, by file name ending.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ModelFormat {
    /// Wavefront OBJ (materials from the MTL files it names).
    Obj,
    /// glTF 2.0, JSON with external or embedded buffers.
    Gltf,
    /// glTF 2.0 binary.
    Glb,
    /// Stanford PLY.
    Ply,
}

impl ModelFormat {
    /// The format a file name's ending names (case-insensitive), if any.
    pub fn of(path: &Path) -> Option<ModelFormat> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        match ext.as_str() {
            "obj" => Some(ModelFormat::Obj),
            "gltf" => Some(ModelFormat::Gltf),
            "glb" => Some(ModelFormat::Glb),
            "ply" => Some(ModelFormat::Ply),
            _ => None,
        }
    }
}

/// Whether `path` names a model file penumbra reads (by its ending).
pub fn is_model_file(path: &Path) -> bool {
    ModelFormat::of(path).is_some()
}

/// Reads a model file.
pub fn import(path: &Path) -> Result<Imported, ImportError> {
    let file = path.display().to_string();
    let format = ModelFormat::of(path).ok_or_else(|| {
        ImportError::new(
            &file,
            "not a model file: penumbra reads .obj, .gltf, .glb and .ply",
        )
    })?;
    let meta = std::fs::metadata(path)
        .map_err(|e| ImportError::new(&file, format!("cannot read: {e}")))?;
    if meta.is_dir() {
        return Err(ImportError::new(&file, "is a directory, not a model file"));
    }
    if meta.len() > MAX_MODEL_BYTES {
        return Err(ImportError::new(
            &file,
            format!(
                "file is {} bytes; model files are limited to {MAX_MODEL_BYTES}",
                meta.len()
            ),
        ));
    }
    let bytes =
        std::fs::read(path).map_err(|e| ImportError::new(&file, format!("cannot read: {e}")))?;
    import_bytes(&bytes, format, &file, path.parent())
}

/// Reads a model file's bytes; `dir` is where the files it refers to (MTL, glTF buffers) are.
pub fn import_bytes(
    bytes: &[u8],
    format: ModelFormat,
    file: &str,
    dir: Option<&Path>,
) -> Result<Imported, ImportError> {
    let m = match format {
        ModelFormat::Obj => obj::read(bytes, file, dir)?,
        ModelFormat::Gltf | ModelFormat::Glb => gltf::read(bytes, format, file, dir)?,
        ModelFormat::Ply => ply::read(bytes, file)?,
    };
    if m.faces.len() != m.face_material.len() {
        return Err(ImportError::new(
            file,
            "internal: faces and materials differ in number",
        ));
    }
    Ok(m)
}

/// Fan-triangulates a polygon of vertex indices `poly` into `out` (a triangle stays as it
/// is; fewer than three vertices give nothing).
fn fan(poly: &[u32], out: &mut Vec<[u32; 3]>) -> usize {
    if poly.len() < 3 {
        return 0;
    }
    for i in 1..poly.len() - 1 {
        out.push([poly[0], poly[i], poly[i + 1]]);
    }
    poly.len() - 2
}

#[cfg(test)]
mod tests;
