//! Wavefront OBJ and MTL, read by `tobj`. tobj's errors carry no line, so on an error (or a
//! non-finite vertex) the text is scanned again to find the line to name.

use super::{FileMaterial, ImportError, Imported};
use glam::{DVec3, Vec3};
use std::path::Path;

/// Reads an OBJ file's bytes; its MTL files are looked up in `dir`.
pub(super) fn read(bytes: &[u8], file: &str, dir: Option<&Path>) -> Result<Imported, ImportError> {
    let text = std::str::from_utf8(bytes).map_err(|e| {
        let line = bytes[..e.valid_up_to()]
            .iter()
            .filter(|&&b| b == b'\n')
            .count()
            + 1;
        ImportError::at(file, line.to_string(), "not UTF-8 text: not an OBJ file")
    })?;
    let options = tobj::LoadOptions {
        triangulate: true,
        single_index: false,
        ignore_points: true,
        ignore_lines: true,
    };
    let mut mtl_problems: Vec<String> = Vec::new();
    let mtl_problems_cell = std::cell::RefCell::new(&mut mtl_problems);
    let loaded = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        tobj::load_obj_buf(&mut text.as_bytes(), &options, |p| {
            let path = dir.map_or_else(|| p.to_path_buf(), |d| d.join(p));
            match read_mtl(&path) {
                Ok(r) => r,
                Err(e) => {
                    mtl_problems_cell.borrow_mut().push(e);
                    Err(tobj::LoadError::OpenFileFailed)
                }
            }
        })
    }));
    let (models, materials) = match loaded {
        Ok(Ok(r)) => r,
        Ok(Err(e)) => return Err(locate(text, file, e)),
        Err(_) => return Err(ImportError::new(file, "the OBJ reader failed on this file")),
    };
    let mut out = Imported::default();
    // A missing or broken MTL leaves the faces without materials; the loader says so.
    let materials = materials.unwrap_or_default();
    for m in &materials {
        out.materials.push(material(m));
        if m.diffuse_texture.is_some() || m.normal_texture.is_some() {
            out.ignore("textures");
        }
    }
    for model in &models {
        let mesh = &model.mesh;
        let base = out.positions.len() as u32;
        out.positions.extend(
            mesh.positions
                .chunks_exact(3)
                .map(|p| DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64)),
        );
        if !mesh.normals.is_empty() {
            out.ignore("vertex normals");
        }
        if !mesh.texcoords.is_empty() {
            out.ignore("texture coordinates");
        }
        let mat = mesh
            .material_id
            .filter(|&i| i < out.materials.len())
            .map(|i| i as u32);
        for t in mesh.indices.chunks_exact(3) {
            out.faces.push([base + t[0], base + t[1], base + t[2]]);
            out.face_material.push(mat);
        }
    }
    for p in mtl_problems {
        out.warnings
            .push(format!("{file}: {p}; its faces get the default material"));
    }
    if out.positions.iter().any(|p| !p.is_finite()) {
        // Name the line of the non-finite coordinate.
        return Err(first_bad_vertex(text, file));
    }
    out.validate(file, |_| String::new())?;
    Ok(out)
}

/// An MTL file, checked before tobj reads it (tobj panics on a color with too few numbers).
fn read_mtl(path: &Path) -> Result<tobj::MTLLoadResult, String> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("cannot read material library {}: {e}", path.display()))?;
    for (i, line) in text.lines().enumerate() {
        let mut words = line.split_whitespace();
        if let Some(key) = words.next()
            && matches!(key, "Ka" | "Kd" | "Ks" | "Ke" | "Tf")
        {
            let nums: Vec<&str> = words.collect();
            if nums.len() < 3 || nums.iter().take(3).any(|w| w.parse::<f32>().is_err()) {
                return Err(format!(
                    "{}:{}: {key} needs three numbers",
                    path.display(),
                    i + 1
                ));
            }
        }
    }
    Ok(tobj::load_mtl_buf(&mut text.as_bytes()))
}

/// A tobj material in penumbra's terms: Kd is the albedo; the mean of Ks the mirror
/// coefficient where `illum` asks for reflection (3 and up: exporters write Ks 0.5 with
/// illum 2, a highlight, not a mirror); Ke the emission.
fn material(m: &tobj::Material) -> FileMaterial {
    let rgb = |c: Option<[f32; 3]>| c.map_or(Vec3::ZERO, Vec3::from_array);
    let albedo = m
        .diffuse
        .map_or(Vec3::splat(0.7), Vec3::from_array)
        .clamp(Vec3::ZERO, Vec3::ONE);
    let ks = if m.illumination_model.is_some_and(|i| i >= 3) {
        let s = rgb(m.specular);
        ((s.x + s.y + s.z) / 3.0).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let emission = rgb(m.emissive).max(Vec3::ZERO);
    FileMaterial {
        name: m.name.clone(),
        albedo: if albedo.is_finite() {
            albedo
        } else {
            Vec3::splat(0.7)
        },
        ks: if ks.is_finite() { ks } else { 0.0 },
        emission: if emission.is_finite() {
            emission
        } else {
            Vec3::ZERO
        },
    }
}

/// The OBJ statements as (line number, keyword, rest).
fn statements(text: &str) -> impl Iterator<Item = (usize, &str, std::str::SplitWhitespace<'_>)> {
    text.lines().enumerate().filter_map(|(i, l)| {
        let mut w = l.split_whitespace();
        let k = w.next()?;
        Some((i + 1, k, w))
    })
}

/// The line of the first vertex with a coordinate that is not a finite number.
fn first_bad_vertex(text: &str, file: &str) -> ImportError {
    for (line, key, words) in statements(text) {
        if key == "v"
            && words
                .take(3)
                .any(|w| !w.parse::<f32>().is_ok_and(f32::is_finite))
        {
            return ImportError::at(file, line.to_string(), "vertex has a non-finite coordinate");
        }
    }
    ImportError::new(file, "a vertex has a non-finite coordinate")
}

/// tobj's error, with the line it comes from where a scan finds it.
fn locate(text: &str, file: &str, e: tobj::LoadError) -> ImportError {
    use tobj::LoadError as E;
    let mut vertices = 0usize;
    for (line, key, mut words) in statements(text) {
        let at = |m: String| ImportError::at(file, line.to_string(), m);
        match (key, e) {
            ("v", _) => {
                let ok = (&mut words)
                    .take(3)
                    .filter(|w| w.parse::<f32>().is_ok())
                    .count()
                    == 3;
                if !ok && e == E::PositionParseError {
                    return at("a vertex needs three numbers".into());
                }
                vertices += 1;
            }
            ("f", E::FaceParseError | E::FaceVertexOutOfBounds | E::InvalidPolygon) => {
                let mut n = 0;
                for w in words {
                    n += 1;
                    let idx = w.split('/').next().unwrap_or("");
                    let Ok(i) = idx.parse::<i64>() else {
                        return at(format!("face vertex \"{w}\" is not an index"));
                    };
                    let resolved = if i < 0 { vertices as i64 + i } else { i - 1 };
                    if i == 0 || resolved < 0 || resolved >= vertices as i64 {
                        return at(format!(
                            "face uses vertex {i}, but {vertices} vertices are defined before it"
                        ));
                    }
                }
                if n < 3 && e == E::InvalidPolygon {
                    return at("a face needs three vertices".into());
                }
            }
            _ => {}
        }
    }
    ImportError::new(file, format!("not a valid OBJ file ({e})"))
}
