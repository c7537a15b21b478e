//! Lights in local (camera-relative) coordinates: point lights and the triangles of area lights.

pub(crate) mod polygon;
pub mod sphere;
pub mod tree;

pub use polygon::{LightPolygon, MAX_POLYGON, Outline, convex_outward, flat};
pub use sphere::LightSphere;
pub use tree::{ClusterWeights, LightTree};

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
    /// Diffuse albedo of the emitting side under global illumination (0: black).
    pub albedo: Vec3,
}

/// An area light of up to this many triangles keeps the seed's rule (N shadow samples per
/// triangle) while the scene has at most [`SEED_RULE_LIGHTS`] area lights.
pub const SEED_RULE_TRIANGLES: usize = 8;

/// Up to this many area lights, each light is estimated on its own; beyond, all of them form one
/// [`LightGroup`].
pub const SEED_RULE_LIGHTS: usize = 8;

/// Area-light triangles that share N shadow samples per shading point, spent by a light BVH
/// over them (by area, orientation and distance): a large light, or every light of a scene with
/// many.
#[derive(Clone, Debug)]
pub struct LightGroup {
    /// The BVH over the group's triangles.
    pub tree: LightTree,
    /// The light, when the group is one light (else every area light of the scene).
    pub light: Option<u32>,
}

/// The lights switched on for a light mode.
#[derive(Clone, Debug, Default)]
pub struct Lights {
    /// Point lights (point mode).
    pub points: Vec<PointSource>,
    /// Area lights (area mode).
    pub areas: Vec<AreaSource>,
    /// All triangles of the area lights, light by light.
    pub area_tris: Vec<LightTriangle>,
    /// The lights sampled through a light BVH (see [`SEED_RULE_TRIANGLES`]).
    pub groups: Vec<LightGroup>,
    /// Per area light: its group in [`Lights::groups`] (None: estimated on its own).
    pub group_of: Vec<Option<u32>>,
    /// Per area light: the triangles its samples are placed on when not its own (empty): a flat
    /// light of more than [`SEED_RULE_TRIANGLES`] triangles that tile a convex polygon is the
    /// same emitter as the polygon's fan of at most [`MAX_POLYGON`] - 2 triangles, so it costs
    /// what the seed's square costs.
    pub fans: Vec<Vec<LightTriangle>>,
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
                        albedo: l.albedo,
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
                out.group_lights();
            }
        }
        out
    }

    /// Assigns the lights that the seed's rule would make too costly to [`LightGroup`]s.
    fn group_lights(&mut self) {
        let n = self.areas.len();
        self.group_of = vec![None; n];
        self.fans = vec![Vec::new(); n];
        let range_of = |tris: &[LightTriangle], li: u32| {
            tris.partition_point(|t| t.light < li)..tris.partition_point(|t| t.light <= li)
        };
        let group = |tris: &[LightTriangle], range: std::ops::Range<usize>| {
            let items: Vec<(Triangle, f32)> = tris[range.clone()]
                .iter()
                .map(|t| (t.tri, t.weight))
                .collect();
            LightTree::new(range.start as u32, &items)
        };
        if n > SEED_RULE_LIGHTS {
            let range = 0..self.area_tris.len();
            self.groups.push(LightGroup {
                tree: group(&self.area_tris, range),
                light: None,
            });
            self.group_of = vec![Some(0); n];
            return;
        }
        for li in 0..n as u32 {
            let range = range_of(&self.area_tris, li);
            if range.len() <= SEED_RULE_TRIANGLES {
                continue;
            }
            let tris: Vec<Triangle> = self.area_tris[range.clone()]
                .iter()
                .map(|t| t.tri)
                .collect();
            if let Some(poly) = LightPolygon::new(&tris) {
                self.fans[li as usize] = fan(&poly, li);
            } else {
                self.group_of[li as usize] = Some(self.groups.len() as u32);
                self.groups.push(LightGroup {
                    tree: group(&self.area_tris, range),
                    light: Some(li),
                });
            }
        }
    }

    /// The triangles light `light` (its triangles `range` of [`Lights::area_tris`]) is sampled
    /// and integrated on, and the number that identifies the first one's sample stream (a
    /// triangle's index, or one past every triangle for a fan).
    pub fn sampling_triangles(
        &self,
        light: usize,
        range: std::ops::Range<usize>,
    ) -> (&[LightTriangle], usize) {
        match self.fans.get(light) {
            Some(fan) if !fan.is_empty() => (fan, self.area_tris.len() + light * MAX_POLYGON),
            _ => (&self.area_tris[range.clone()], range.start),
        }
    }

    /// Whether no light is on.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty() && self.area_tris.is_empty()
    }
}

/// The fan of triangles from a convex polygon's first vertex, as light `light`'s triangles.
fn fan(poly: &LightPolygon, light: u32) -> Vec<LightTriangle> {
    let v = &poly.verts;
    let tris: Vec<Triangle> = (1..v.len() - 1)
        .map(|i| {
            let t = Triangle::new(v[0], v[i], v[i + 1]);
            // Emitting on the polygon's side.
            if t.n.dot(poly.n) > 0.0 {
                t
            } else {
                Triangle::new(v[0], v[i + 1], v[i])
            }
        })
        .collect();
    let total: f32 = tris.iter().map(|t| t.area()).sum();
    tris.into_iter()
        .map(|tri| LightTriangle {
            tri,
            area: tri.area(),
            weight: tri.area() / total,
            light,
        })
        .collect()
}
