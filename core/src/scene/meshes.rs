//! `[[meshes]]`: model files placed in the scene. Each is read ([`super::import`]), its
//! vertices taken to world coordinates, its degenerate triangles dropped (and counted), its
//! materials added to the scene's as `file:material` (a scene material of that name sets their
//! values), and its emissive triangles made area lights.

use super::import::{self, Imported};
use super::load::{Ctx, degenerate};
use super::raw::RawMesh;
use super::{AreaLight, Material, MeshSpec, SceneError, SceneMesh, TriangleMesh};
use glam::{DVec3, Vec3};
use std::path::{Path, PathBuf};
use toml::Spanned;

/// Albedo of the material given to faces a model file leaves without one.
pub const DEFAULT_ALBEDO: f32 = 0.7;

/// Loads the scene's `[[meshes]]`, adding to `materials`, `area_lights` and `warnings`.
pub(super) fn load_meshes(
    cx: &Ctx,
    raw: &[Spanned<RawMesh>],
    dir: Option<&Path>,
    materials: &mut Vec<Material>,
    area_lights: &mut Vec<AreaLight>,
    warnings: &mut Vec<String>,
) -> Result<Vec<SceneMesh>, SceneError> {
    let mut out = Vec::with_capacity(raw.len());
    for (k, r) in raw.iter().enumerate() {
        let r = r.get_ref();
        let what = format!("mesh #{}", k + 1);
        let spec = spec(cx, r, dir, &what)?;
        let imported = import::import(&spec.path)
            .map_err(|e| cx.at(r.file.span(), format!("{what}: cannot load it: {e}")))?;
        let given = match &r.material {
            Some(name) => Some(
                materials
                    .iter()
                    .position(|m| &m.name == name.get_ref())
                    .ok_or_else(|| {
                        cx.at(
                            name.span(),
                            format!("{what}: unknown material \"{}\"", name.get_ref()),
                        )
                    })? as u32,
            ),
            None => None,
        };
        let mesh = place(
            imported,
            spec,
            given,
            k as u32,
            materials,
            area_lights,
            warnings,
        );
        out.push(mesh);
    }
    Ok(out)
}

fn spec(cx: &Ctx, r: &RawMesh, dir: Option<&Path>, what: &str) -> Result<MeshSpec, SceneError> {
    let file = r.file.get_ref().clone();
    if file.trim().is_empty() {
        return Err(cx.at(r.file.span(), format!("{what}: file is empty")));
    }
    let path = match dir {
        Some(d) if Path::new(&file).is_relative() => d.join(&file),
        _ => PathBuf::from(&file),
    };
    let scale = match &r.scale {
        Some(s) => {
            let v = *s.get_ref();
            if !(v.is_finite() && v > 0.0) {
                return Err(cx.at(
                    s.span(),
                    format!("{what}: scale must be a finite number > 0, got {v}"),
                ));
            }
            v
        }
        None => 1.0,
    };
    let vec =
        |v: &Option<Spanned<super::raw::V3<f64>>>, key: &str| -> Result<[f64; 3], SceneError> {
            match v {
                Some(v) => Ok(super::load::finite_vec(cx, v, &format!("{what} {key}"))?.to_array()),
                None => Ok([0.0; 3]),
            }
        };
    Ok(MeshSpec {
        file,
        path,
        material: r.material.as_ref().map(|m| m.get_ref().clone()),
        scale,
        rotate_deg: vec(&r.rotate_deg, "rotate_deg")?,
        translate: vec(&r.translate, "translate")?,
    })
}

/// The scene name of a file's material: `file:material`, with the file's name (not its folder).
pub fn file_material_name(spec: &MeshSpec, material: &str) -> String {
    let stem = Path::new(&spec.file)
        .file_name()
        .map_or_else(|| spec.file.clone(), |n| n.to_string_lossy().to_string());
    format!("{stem}:{material}")
}

/// The imported file as a scene mesh, in world coordinates.
pub(super) fn place(
    imported: Imported,
    spec: MeshSpec,
    given: Option<u32>,
    index: u32,
    materials: &mut Vec<Material>,
    area_lights: &mut Vec<AreaLight>,
    warnings: &mut Vec<String>,
) -> SceneMesh {
    let Imported {
        positions,
        faces,
        face_material,
        materials: file_materials,
        ignored,
        warnings: file_warnings,
    } = imported;
    warnings.extend(file_warnings);
    if !ignored.is_empty() {
        warnings.push(format!(
            "{}: {} ignored (shading is flat and untextured)",
            spec.file,
            ignored.join(", ")
        ));
    }
    // Per file material: its scene material, or its area light (emissive ones).
    enum Dest {
        Surface(u32),
        Light(usize),
    }
    let scene_material =
        |name: String, albedo: Vec3, ks: f32, materials: &mut Vec<Material>| match materials
            .iter()
            .position(|m| m.name == name)
        {
            Some(i) => i as u32,
            None => {
                materials.push(Material { name, albedo, ks });
                (materials.len() - 1) as u32
            }
        };
    let mut dest: Vec<Dest> = Vec::with_capacity(file_materials.len());
    let first_light = area_lights.len();
    if given.is_none() {
        for m in &file_materials {
            if m.emission.max_element() > 0.0 {
                area_lights.push(AreaLight {
                    triangles: Vec::new(),
                    color: m.emission,
                    radiance: 1.0,
                    from_mesh: Some(index),
                    albedo: Vec3::ZERO,
                });
                dest.push(Dest::Light(area_lights.len() - 1));
            } else {
                let name = file_material_name(&spec, &m.name);
                dest.push(Dest::Surface(scene_material(
                    name, m.albedo, m.ks, materials,
                )));
            }
        }
    }
    let mut default_material: Option<u32> = None;
    let world: Vec<DVec3> = positions.iter().map(|p| spec.to_world(*p)).collect();
    let mut mesh = TriangleMesh {
        positions: world,
        indices: Vec::with_capacity(faces.len()),
    };
    let mut per_face = Vec::with_capacity(faces.len());
    let mut dropped = 0usize;
    for (f, fm) in faces.iter().zip(&face_material) {
        let v = f.map(|i| mesh.positions[i as usize]);
        if degenerate(&v) {
            dropped += 1;
            continue;
        }
        let m = match (given, fm) {
            (Some(g), _) => Dest::Surface(g),
            (None, Some(i)) => match dest[*i as usize] {
                Dest::Surface(s) => Dest::Surface(s),
                Dest::Light(l) => Dest::Light(l),
            },
            (None, None) => Dest::Surface(*default_material.get_or_insert_with(|| {
                let name = file_material_name(&spec, "default");
                scene_material(name, Vec3::splat(DEFAULT_ALBEDO), 0.0, materials)
            })),
        };
        match m {
            Dest::Surface(s) => {
                mesh.indices.push(*f);
                per_face.push(s);
            }
            Dest::Light(l) => area_lights[l].triangles.push(v),
        }
    }
    // A light whose triangles were all degenerate is no light.
    let mut k = first_light;
    while k < area_lights.len() {
        if area_lights[k].triangles.is_empty() && area_lights[k].from_mesh == Some(index) {
            area_lights.remove(k);
        } else {
            k += 1;
        }
    }
    if dropped > 0 {
        warnings.push(format!(
            "{}: {dropped} degenerate (zero-area) triangle{} dropped",
            spec.file,
            if dropped == 1 { "" } else { "s" }
        ));
    }
    SceneMesh {
        spec,
        mesh,
        materials: per_face,
    }
}
