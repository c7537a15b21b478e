//! Scene description: camera, materials, triangles, lights and color schemes.
//!
//! Positions are kept in `f64` world coordinates so that a scene far from the origin loses no
//! precision before the acceleration structure re-centres it on the camera (see [`crate::prepared`]).

pub mod import;
mod load;
mod mesh;
mod meshes;
mod model;
pub mod procedural;
mod raw;
mod write;

pub use load::{
    MAX_IMAGE_SIDE, MAX_SCENE_BYTES, SceneError, load_scene_file, parse_scene, parse_scene_in,
};
pub use mesh::TriangleMesh;
pub use meshes::file_material_name;
pub use model::{FLOOR_MATERIAL, model_scene, open_scene};
pub use write::{scene_to_toml, scene_to_toml_in};

pub use crate::sampling::SamplerKind;

use glam::{DVec3, Vec3};

/// The embedded default scene (`scenes/seed.toml`).
pub const SEED_SCENE_TOML: &str = include_str!("../../../scenes/seed.toml");

/// Loads the embedded seed scene.
pub fn seed_scene() -> Scene {
    parse_scene(SEED_SCENE_TOML, "seed.toml").expect("the embedded seed scene is valid")
}

/// A pinhole camera.
#[derive(Clone, Debug, PartialEq)]
pub struct Camera {
    /// Position of the eye, world coordinates.
    pub eye: DVec3,
    /// Point the camera looks at.
    pub look_at: DVec3,
    /// Up hint (need not be orthogonal to the view direction).
    pub up: DVec3,
    /// Vertical field of view in degrees.
    pub vfov_deg: f64,
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
}

/// A material: Lambertian albedo plus a mirror coefficient.
#[derive(Clone, Debug, PartialEq)]
pub struct Material {
    /// Name used by triangles and schemes.
    pub name: String,
    /// Linear RGB albedo in [0, 1].
    pub albedo: Vec3,
    /// Specular (mirror) coefficient in [0, 1].
    pub ks: f32,
}

/// A triangle of the scene's geometry.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneTriangle {
    /// Vertices; the geometric normal is `(v1 - v0) x (v2 - v0)`.
    pub v: [DVec3; 3],
    /// Index into [`Scene::materials`].
    pub material: u32,
}

/// A point light.
#[derive(Clone, Debug, PartialEq)]
pub struct PointLight {
    /// Position, world coordinates.
    pub position: DVec3,
    /// Classic-model color.
    pub color: Vec3,
    /// Physical-model intensity in W/sr (multiplied by `color`).
    pub intensity: f32,
}

/// A one-sided polygonal area light made of triangles; it emits on the side of their normals.
#[derive(Clone, Debug, PartialEq)]
pub struct AreaLight {
    /// The emitting triangles.
    pub triangles: Vec<[DVec3; 3]>,
    /// Classic-model color.
    pub color: Vec3,
    /// Physical-model radiance (multiplied by `color`).
    pub radiance: f32,
    /// The mesh of [`Scene::meshes`] whose emissive triangles these are (None: an
    /// `[[area_lights]]` entry of the scene file).
    pub from_mesh: Option<u32>,
    /// Diffuse albedo of the emitting side under path-traced global illumination (default 0:
    /// black, as lights are). Only `--gi path` reads it: a reflective emitter makes the furnace
    /// test's closed room, where every surface emits and reflects.
    pub albedo: Vec3,
}

/// A `[[meshes]]` entry as the scene file gives it.
#[derive(Clone, Debug, PartialEq)]
pub struct MeshSpec {
    /// The file, as written (relative to the scene file's folder, or absolute).
    pub file: String,
    /// The file, resolved.
    pub path: std::path::PathBuf,
    /// One scene material for the whole mesh (else the file's own).
    pub material: Option<String>,
    /// Uniform scale (applied first).
    pub scale: f64,
    /// Rotation in degrees about x, then y, then z (applied after the scale).
    pub rotate_deg: [f64; 3],
    /// Translation (applied last).
    pub translate: [f64; 3],
}

impl MeshSpec {
    /// A file's point in world coordinates: scaled, rotated about x, y, z in turn, translated.
    pub fn to_world(&self, p: DVec3) -> DVec3 {
        let [rx, ry, rz] = self.rotate_deg.map(f64::to_radians);
        let rot = glam::DQuat::from_rotation_z(rz)
            * glam::DQuat::from_rotation_y(ry)
            * glam::DQuat::from_rotation_x(rx);
        rot * (p * self.scale) + DVec3::from_array(self.translate)
    }
}

/// A mesh of the scene, from a model file.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneMesh {
    /// Where it comes from and how it is placed.
    pub spec: MeshSpec,
    /// Its surface triangles in world coordinates (degenerate ones dropped; emissive ones are
    /// in [`Scene::area_lights`] instead).
    pub mesh: TriangleMesh,
    /// Per triangle of `mesh`: the index into [`Scene::materials`].
    pub materials: Vec<u32>,
}

/// One entry of a color scheme.
#[derive(Clone, Debug, PartialEq)]
pub struct SchemeEntry {
    /// Index into [`Scene::materials`].
    pub material: u32,
    /// Albedo to use.
    pub albedo: Vec3,
    /// Mirror coefficient to use.
    pub ks: f32,
}

/// A camera bookmark: a named view (eye, look-at, up, field of view); the image size stays
/// the scene camera's.
#[derive(Clone, Debug, PartialEq)]
pub struct NamedView {
    /// The view's name.
    pub name: String,
    /// Position of the eye.
    pub eye: DVec3,
    /// Point looked at.
    pub look_at: DVec3,
    /// Up hint.
    pub up: DVec3,
    /// Vertical field of view in degrees.
    pub vfov_deg: f64,
}

impl NamedView {
    /// The view of `cam`, named `name`.
    pub fn of(name: &str, cam: &Camera) -> NamedView {
        NamedView {
            name: name.to_string(),
            eye: cam.eye,
            look_at: cam.look_at,
            up: cam.up,
            vfov_deg: cam.vfov_deg,
        }
    }

    /// `cam` looking as this view does (its image size kept).
    pub fn apply(&self, cam: &mut Camera) {
        cam.eye = self.eye;
        cam.look_at = self.look_at;
        cam.up = self.up;
        cam.vfov_deg = self.vfov_deg;
    }
}

/// A named set of material albedos and mirror coefficients.
#[derive(Clone, Debug, PartialEq)]
pub struct ColorScheme {
    /// Scheme name.
    pub name: String,
    /// Material overrides.
    pub entries: Vec<SchemeEntry>,
}

crate::named_enum! {
    /// Which set of lights is switched on.
    pub enum LightMode: "light set" {
        /// Only the point lights (hard shadows).
        Point = "point",
        /// Only the area lights (soft shadows).
        Area = "area",
    }
}

crate::named_enum! {
    /// Which light-transport model shades hits (SPEC §3).
    pub enum ShadingModel: "light-transport model" {
        /// The seed's model: Lambert + ambient, no distance falloff.
        Classic = "classic",
        /// Radiometric direct illumination.
        Physical = "physical",
    }
}

crate::named_enum! {
    /// Global illumination (physical model only).
    #[derive(Default)]
    pub enum GiMode: "global illumination" {
        /// Direct light and mirror chains only (SPEC §3).
        #[default]
        Off = "off",
        /// Unidirectional path tracing with next-event estimation.
        Path = "path",
        /// Instant radiosity: virtual point lights left by light paths.
        Radiosity = "radiosity",
    }
}

/// Render defaults stored in the scene file (`[render]`).
#[derive(Clone, Debug, PartialEq)]
pub struct RenderDefaults {
    /// Light set switched on.
    pub light: LightMode,
    /// Shadow samples per light triangle.
    pub light_samples: u32,
    /// Rays per pixel.
    pub spp: u32,
    /// Maximum number of mirror reflections.
    pub max_depth: u32,
    /// Shading model.
    pub model: ShadingModel,
    /// Light sampler.
    pub sampler: SamplerKind,
    /// Global illumination (`[render] gi`; only with the physical model).
    pub gi: GiMode,
}

/// A whole scene.
#[derive(Clone, Debug, PartialEq)]
pub struct Scene {
    /// Display name.
    pub name: String,
    /// The camera.
    pub camera: Camera,
    /// Materials, referenced by index.
    pub materials: Vec<Material>,
    /// Ambient term (classic model; physical model adds `albedo * ambient`).
    pub ambient: f32,
    /// Triangles given in the scene file itself.
    pub triangles: Vec<SceneTriangle>,
    /// Meshes from model files (`[[meshes]]`).
    pub meshes: Vec<SceneMesh>,
    /// Point lights.
    pub point_lights: Vec<PointLight>,
    /// Area lights.
    pub area_lights: Vec<AreaLight>,
    /// Named color schemes.
    pub schemes: Vec<ColorScheme>,
    /// Camera bookmarks (`[views.NAME]`), in name order.
    pub views: Vec<NamedView>,
    /// Defaults for the render settings.
    pub defaults: RenderDefaults,
    /// What loading noticed but did not refuse (dropped degenerate triangles, ignored vertex
    /// normals): one line each, for the front ends to show.
    pub warnings: Vec<String>,
}

impl Scene {
    /// Number of surface triangles (the file's and the meshes').
    pub fn surface_count(&self) -> usize {
        self.triangles.len()
            + self
                .meshes
                .iter()
                .map(|m| m.mesh.indices.len())
                .sum::<usize>()
    }

    /// Every surface triangle and its material, the file's first, then each mesh's.
    pub fn surfaces(&self) -> impl Iterator<Item = ([DVec3; 3], u32)> + '_ {
        self.triangles.iter().map(|t| (t.v, t.material)).chain(
            self.meshes.iter().flat_map(|m| {
                (0..m.mesh.indices.len()).map(|i| (m.mesh.triangle(i), m.materials[i]))
            }),
        )
    }

    /// Index of the material with this name.
    pub fn material_index(&self, name: &str) -> Option<usize> {
        self.materials.iter().position(|m| m.name == name)
    }

    /// Applies the named color scheme; returns false if there is no such scheme.
    pub fn apply_scheme(&mut self, name: &str) -> bool {
        let Some(scheme) = self.schemes.iter().find(|s| s.name == name).cloned() else {
            return false;
        };
        for e in &scheme.entries {
            let m = &mut self.materials[e.material as usize];
            m.albedo = e.albedo;
            m.ks = e.ks;
        }
        true
    }

    /// The current materials as a new color scheme named `name`.
    pub fn current_scheme(&self, name: &str) -> ColorScheme {
        ColorScheme {
            name: name.to_string(),
            entries: self
                .materials
                .iter()
                .enumerate()
                .map(|(i, m)| SchemeEntry {
                    material: i as u32,
                    albedo: m.albedo,
                    ks: m.ks,
                })
                .collect(),
        }
    }

    /// Whether the scene has any light of this kind.
    pub fn has_lights(&self, mode: LightMode) -> bool {
        match mode {
            LightMode::Point => !self.point_lights.is_empty(),
            LightMode::Area => !self.area_lights.is_empty(),
        }
    }

    /// Applies an affine change of coordinates `p -> p * scale + offset` to every position
    /// (used by the stability tests). Radiometric quantities are left unchanged.
    pub fn transformed(&self, scale: f64, offset: DVec3) -> Scene {
        let f = |p: DVec3| p * scale + offset;
        let mut s = self.clone();
        s.camera.eye = f(s.camera.eye);
        s.camera.look_at = f(s.camera.look_at);
        for t in &mut s.triangles {
            t.v = t.v.map(f);
        }
        for m in &mut s.meshes {
            for p in &mut m.mesh.positions {
                *p = f(*p);
            }
        }
        for l in &mut s.point_lights {
            l.position = f(l.position);
        }
        for l in &mut s.area_lights {
            for t in &mut l.triangles {
                *t = t.map(f);
            }
        }
        s
    }
}
