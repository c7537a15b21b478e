//! glTF 2.0 (`.gltf` with external or embedded buffers) and GLB, read by the `gltf` crate
//! without decoding images: the default scene's node tree with its transforms applied, every
//! triangle primitive, its material's base color, metallic-roughness and emission.

use super::{FileMaterial, ImportError, Imported, ModelFormat};
use glam::{DMat4, DVec3, Vec3};
use gltf::mesh::Mode;
use std::path::Path;

/// Reads a glTF or GLB file's bytes; external buffers are looked up in `dir`.
pub(super) fn read(
    bytes: &[u8],
    format: ModelFormat,
    file: &str,
    dir: Option<&Path>,
) -> Result<Imported, ImportError> {
    if format == ModelFormat::Glb && !bytes.starts_with(b"glTF") {
        return Err(ImportError::new(file, "not a GLB file (no glTF header)"));
    }
    // The crate slices buffers with checked ranges, but some counts it trusts; a file that
    // still trips it is an error, not a crash.
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        read_unguarded(bytes, file, dir)
    }))
    .unwrap_or_else(|_| {
        Err(ImportError::new(
            file,
            "the glTF reader failed on this file",
        ))
    })
}

fn read_unguarded(bytes: &[u8], file: &str, dir: Option<&Path>) -> Result<Imported, ImportError> {
    let gltf = gltf::Gltf::from_slice(bytes)
        .map_err(|e| ImportError::new(file, format!("not a valid glTF file: {e}")))?;
    let buffers = gltf::import_buffers(&gltf.document, dir, gltf.blob.clone())
        .map_err(|e| ImportError::new(file, format!("cannot read its buffers: {e}")))?;
    let doc = &gltf.document;
    let mut out = Imported::default();
    for m in doc.materials() {
        out.materials.push(material(&m, &mut out.ignored));
    }
    // glTF's default material (white, metallic 1, roughness 1): diffuse, so ks = 0.
    let mut default_material: Option<u32> = None;
    let roots: Vec<gltf::Node> = match doc.default_scene().or_else(|| doc.scenes().next()) {
        Some(s) => s.nodes().collect(),
        None => doc.nodes().collect(),
    };
    let mut stack: Vec<(gltf::Node, DMat4)> =
        roots.into_iter().map(|n| (n, DMat4::IDENTITY)).collect();
    let mut visited = 0usize;
    while let Some((node, parent)) = stack.pop() {
        visited += 1;
        if visited > 1 << 20 {
            return Err(ImportError::new(
                file,
                "the node tree is too deep (a cycle?)",
            ));
        }
        let local = DMat4::from_cols_array_2d(&node.transform().matrix().map(|c| c.map(f64::from)));
        let world = if local == DMat4::IDENTITY {
            parent
        } else {
            parent * local
        };
        for child in node.children() {
            stack.push((child, world));
        }
        let Some(mesh) = node.mesh() else { continue };
        for prim in mesh.primitives() {
            let where_ = format!("mesh {}, primitive {}", mesh.index(), prim.index());
            if !matches!(
                prim.mode(),
                Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan
            ) {
                continue;
            }
            let reader = prim.reader(|b| buffers.get(b.index()).map(|d| &d.0[..]));
            let Some(positions) = reader.read_positions() else {
                return Err(ImportError::at(
                    file,
                    where_,
                    "a primitive has no positions",
                ));
            };
            if prim.get(&gltf::Semantic::Normals).is_some() {
                out.ignore("vertex normals");
            }
            if prim.get(&gltf::Semantic::TexCoords(0)).is_some() {
                out.ignore("texture coordinates");
            }
            let base = out.positions.len();
            let identity = world == DMat4::IDENTITY;
            out.positions.extend(positions.map(|p| {
                let p = DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64);
                if identity {
                    p
                } else {
                    world.transform_point3(p)
                }
            }));
            let count = out.positions.len() - base;
            let indices: Vec<u32> = match reader.read_indices() {
                Some(ix) => ix.into_u32().collect(),
                None => (0..count as u32).collect(),
            };
            if let Some(&bad) = indices.iter().find(|&&i| i as usize >= count) {
                return Err(ImportError::at(
                    file,
                    where_,
                    format!("index {bad} is past the primitive's {count} vertices"),
                ));
            }
            let mat = match prim.material().index() {
                Some(i) if i < out.materials.len() => Some(i as u32),
                _ => Some(*default_material.get_or_insert_with(|| {
                    out.materials.push(FileMaterial {
                        name: "default".into(),
                        albedo: Vec3::ONE,
                        ks: 0.0,
                        emission: Vec3::ZERO,
                    });
                    (out.materials.len() - 1) as u32
                })),
            };
            let b = base as u32;
            let before = out.faces.len();
            match prim.mode() {
                Mode::Triangles => {
                    for t in indices.chunks_exact(3) {
                        out.faces.push([b + t[0], b + t[1], b + t[2]]);
                    }
                }
                Mode::TriangleStrip => {
                    for i in 2..indices.len() {
                        let (x, y, z) = (indices[i - 2], indices[i - 1], indices[i]);
                        // Every other triangle of a strip is wound the other way.
                        let t = if i % 2 == 0 { [x, y, z] } else { [y, x, z] };
                        out.faces.push(t.map(|k| b + k));
                    }
                }
                _ => {
                    for i in 2..indices.len() {
                        out.faces
                            .push([b + indices[0], b + indices[i - 1], b + indices[i]]);
                    }
                }
            }
            out.face_material.resize(out.faces.len().max(before), mat);
        }
    }
    out.validate(file, |k| format!("vertex #{}", k + 1))?;
    Ok(out)
}

/// A glTF material in penumbra's terms: the base color factor is the albedo; the mirror
/// coefficient is `metallic x (1 - roughness)` (glTF's defaults, 1 and 1, give a diffuse
/// surface); the emission is the emissive factor times `KHR_materials_emissive_strength`.
fn material(m: &gltf::Material, ignored: &mut Vec<&'static str>) -> FileMaterial {
    let pbr = m.pbr_metallic_roughness();
    if (pbr.base_color_texture().is_some() || m.emissive_texture().is_some())
        && !ignored.contains(&"textures")
    {
        ignored.push("textures");
    }
    let c = pbr.base_color_factor();
    let albedo = Vec3::new(c[0], c[1], c[2]).clamp(Vec3::ZERO, Vec3::ONE);
    let ks = (pbr.metallic_factor() * (1.0 - pbr.roughness_factor())).clamp(0.0, 1.0);
    let strength = m.emissive_strength().unwrap_or(1.0);
    let emission = (Vec3::from_array(m.emissive_factor()) * strength).max(Vec3::ZERO);
    FileMaterial {
        name: m
            .name()
            .map(str::to_string)
            .unwrap_or_else(|| format!("material{}", m.index().unwrap_or(0))),
        albedo: if albedo.is_finite() {
            albedo
        } else {
            Vec3::ONE
        },
        ks: if ks.is_finite() { ks } else { 0.0 },
        emission: if emission.is_finite() {
            emission
        } else {
            Vec3::ZERO
        },
    }
}
