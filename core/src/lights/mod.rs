//! Lights in local (camera-relative) coordinates: point lights and the triangles of area lights.

pub(crate) mod polygon;

pub use polygon::{LightPolygon, MAX_POLYGON, Outline, flat};

use crate::geometry::Triangle;
use crate::scene::{LightMode, Scene};
use glam::{DVec3, Vec3};

/// A point light.
#[derive(Clone, Copy, Debug)]
pub struct PointSource {
    /// Position.
    pub p: Vec3,
    /// Classic color.
    pub color: Vec3,
    /// Physical intensity (W/sr, RGB).
    pub intensity: Vec3,
}

/// One triangle of an area light.
#[derive(Clone, Copy, Debug)]
pub struct LightTriangle {
    /// The triangle; it emits on the side of `tri.n`.
    pub tri: Triangle,
    /// Its area.
    pub area: f32,
    /// `area / total area of its light`: the weight of its samples in the classic average.
    pub weight: f32,
    /// Index of its area light.
    pub light: u32,
}

/// An area light.
#[derive(Clone, Copy, Debug)]
pub struct AreaSource {
    /// Classic color.
    pub color: Vec3,
    /// Physical radiance (RGB).
    pub radiance: Vec3,
}

/// The lights switched on for a light mode.
#[derive(Clone, Debug, Default)]
pub struct Lights {
    /// Point lights (point mode).
    pub points: Vec<PointSource>,
    /// Area lights (area mode).
    pub areas: Vec<AreaSource>,
    /// All triangles of the area lights.
    pub area_tris: Vec<LightTriangle>,
}

impl Lights {
    /// The lights of `scene` for `mode`, relative to `origin`.
    pub fn new(scene: &Scene, mode: LightMode, origin: DVec3) -> Lights {
        let local = |p: DVec3| (p - origin).as_vec3();
        let mut out = Lights::default();
        match mode {
            LightMode::Point => {
                for l in &scene.point_lights {
                    out.points.push(PointSource {
                        p: local(l.position),
                        color: l.color,
                        intensity: l.color * l.intensity,
                    });
                }
            }
            LightMode::Area => {
                for (i, l) in scene.area_lights.iter().enumerate() {
                    out.areas.push(AreaSource {
                        color: l.color,
                        radiance: l.color * l.radiance,
                    });
                    let tris: Vec<Triangle> = l
                        .triangles
                        .iter()
                        .map(|t| Triangle::new(local(t[0]), local(t[1]), local(t[2])))
                        .collect();
                    let total: f32 = tris.iter().map(|t| t.area()).sum();
                    for tri in tris {
                        let area = tri.area();
                        out.area_tris.push(LightTriangle {
                            tri,
                            area,
                            weight: area / total,
                            light: i as u32,
                        });
                    }
                }
            }
        }
        out
    }

    /// Whether no light is on.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty() && self.area_tris.is_empty()
    }
}
