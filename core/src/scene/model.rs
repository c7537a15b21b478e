//! A default scene around a model file opened on its own (`penumbra view bunny.obj`): the
//! model on a floor, a camera that frames its bounding sphere, a square area light above it
//! sized to the model, and a point light at the area light's centre.
//!
//! The set-up is the seed scene's at the model's scale: the light's side is 0.8 of the
//! model's bounding radius, its radiance the seed light's 12 and the point light's intensity
//! that of the square (radiance × area), so irradiance — and the image's brightness — does
//! not depend on the model's size.

use super::import::{self, is_model_file};
use super::load::{SceneError, load_scene_file};
use super::meshes::place;
use super::{
    AreaLight, Camera, LightMode, Material, MeshSpec, PointLight, RenderDefaults, SamplerKind,
    Scene, SceneTriangle, ShadingModel,
};
use glam::{DVec3, Vec3};
use std::path::Path;

/// Radiance of the default scene's area light (the seed light's).
const LIGHT_RADIANCE: f32 = 12.0;
/// Name of the default scene's floor material.
pub const FLOOR_MATERIAL: &str = "floor";

/// Opens a scene file, or builds the default scene around a model file (by its extension).
pub fn open_scene(path: &Path) -> Result<Scene, SceneError> {
    if is_model_file(path) {
        model_scene(path)
    } else {
        load_scene_file(path)
    }
}

/// The default scene around the model at `path`.
pub fn model_scene(path: &Path) -> Result<Scene, SceneError> {
    let file = path.display().to_string();
    let err = |message: String| SceneError {
        file: file.clone(),
        location: None,
        message,
    };
    let imported = import::import(path).map_err(|e| SceneError {
        file: match &e.location {
            Some(l) => format!("{}:{l}", e.file),
            None => e.file.clone(),
        },
        location: None,
        message: e.message,
    })?;
    let spec = MeshSpec {
        file: file.clone(),
        path: path.to_path_buf(),
        material: None,
        scale: 1.0,
        rotate_deg: [0.0; 3],
        translate: [0.0; 3],
    };
    let mut materials = Vec::new();
    let mut area_lights = Vec::new();
    let mut warnings = Vec::new();
    let mesh = place(
        imported,
        spec,
        None,
        0,
        &mut materials,
        &mut area_lights,
        &mut warnings,
    );
    // Bounds in f64: the model may sit far from the origin.
    let (mut lo, mut hi) = (DVec3::INFINITY, DVec3::NEG_INFINITY);
    let lit = area_lights
        .iter()
        .flat_map(|l| l.triangles.iter().flatten().copied());
    for p in mesh.mesh.triangles().flatten().chain(lit) {
        (lo, hi) = (lo.min(p), hi.max(p));
    }
    if lo.x > hi.x || lo.x.is_nan() {
        return Err(err(
            "the model has no triangles (all were degenerate or absent)".into(),
        ));
    }
    let centre = (lo + hi) * 0.5;
    let radius = ((hi - lo).length() * 0.5).max(1e-9 * centre.length().max(1.0));
    let name = path
        .file_stem()
        .map_or_else(|| "model".to_string(), |s| s.to_string_lossy().to_string());
    let vfov_deg: f64 = 40.0;
    // Looking slightly down from the front-right, far enough that the bounding sphere fills
    // about 80 % of the image height.
    let dir = DVec3::new(0.45, 0.35, 1.0).normalize();
    let distance = radius / (0.8 * (vfov_deg.to_radians() * 0.5).sin());
    let camera = Camera {
        eye: centre + dir * distance,
        look_at: centre,
        up: DVec3::Y,
        vfov_deg,
        width: 640,
        height: 480,
    };
    // The floor: under the model, eight radii on a side.
    let floor_material = materials.len() as u32;
    materials.push(Material {
        name: FLOOR_MATERIAL.into(),
        albedo: Vec3::new(0.6, 0.6, 0.6),
        ks: 0.0,
    });
    let (y, h) = (lo.y, 4.0 * radius);
    let c = |dx: f64, dz: f64| DVec3::new(centre.x + dx * h, y, centre.z + dz * h);
    // Counter-clockwise seen from above, so the normal is +y.
    let triangles = vec![
        SceneTriangle {
            v: [c(-1.0, -1.0), c(-1.0, 1.0), c(1.0, 1.0)],
            material: floor_material,
        },
        SceneTriangle {
            v: [c(-1.0, -1.0), c(1.0, 1.0), c(1.0, -1.0)],
            material: floor_material,
        },
    ];
    // The square light, facing down (clockwise seen from above).
    let (side, ly) = (0.8 * radius, hi.y + 1.4 * radius);
    let q =
        |dx: f64, dz: f64| DVec3::new(centre.x + dx * side * 0.5, ly, centre.z + dz * side * 0.5);
    area_lights.push(AreaLight {
        triangles: vec![
            [q(-1.0, -1.0), q(1.0, -1.0), q(1.0, 1.0)],
            [q(-1.0, -1.0), q(1.0, 1.0), q(-1.0, 1.0)],
        ],
        color: Vec3::ONE,
        radiance: LIGHT_RADIANCE,
        from_mesh: None,
        albedo: Vec3::ZERO,
    });
    let point_lights = vec![PointLight {
        position: DVec3::new(centre.x, ly - 0.02 * radius, centre.z),
        color: Vec3::ONE,
        intensity: LIGHT_RADIANCE * (side * side) as f32,
    }];
    Ok(Scene {
        name,
        camera,
        materials,
        ambient: 0.08,
        triangles,
        meshes: vec![mesh],
        point_lights,
        area_lights,
        schemes: Vec::new(),
        views: Vec::new(),
        defaults: RenderDefaults {
            light: LightMode::Area,
            light_samples: 16,
            spp: 16,
            max_depth: 4,
            model: ShadingModel::Classic,
            sampler: SamplerKind::Halton,
            gi: super::GiMode::Off,
        },
        warnings,
    })
}
