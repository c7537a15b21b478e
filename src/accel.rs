//! The scene prepared for tracing: geometry re-centred on the camera and converted to `f32`
//! (so a scene 10^6 m from the origin keeps full precision), a BVH over it, and the lights.
//! Built once per scene geometry and light mode; materials are not baked in, so recoloring a
//! scene reuses it.

use crate::bvh::Bvh;
use crate::geometry::Triangle;
use crate::lights::Lights;
use crate::scene::{LightMode, Scene};
use glam::{DVec3, Vec3};

/// What a primitive of the BVH is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Prim {
    /// A surface with this material index.
    Surface(u32),
    /// A triangle of an area light: index into [`Lights::area_tris`].
    Emitter(u32),
}

/// The acceleration structure and lights of a scene for one light mode.
#[derive(Debug)]
pub struct Accel {
    /// World position of the local origin (the camera eye).
    pub origin: DVec3,
    /// BVH over surfaces and (in area mode) emitters.
    pub bvh: Bvh,
    /// Primitive kinds by BVH input index.
    pub prims: Vec<Prim>,
    /// The lights switched on.
    pub lights: Lights,
    /// Which lights are on.
    pub mode: LightMode,
    /// Per area light (same order as `lights.areas`): the triangles that can ever block it.
    pub area_occluders: Vec<Occluders>,
    /// Per point light: the triangles that can ever block it.
    pub point_occluders: Vec<Occluders>,
    /// Every triangle, as an occluder set (for triangles that belong to no light); built on
    /// first use, since renders never need it.
    all_occluders: std::sync::OnceLock<Occluders>,
}

/// The triangles that may block one light from some point of the scene, with their own small
/// BVH. A triangle is left out when its plane has the light strictly on one side and the whole
/// scene's bounding box on that same (closed) side: a wall of a room, say, can never stand
/// between a point of the room and a light inside it.
#[derive(Debug)]
pub struct Occluders {
    /// BVH over the occluders; its input index `k` is scene primitive `prims[k]`.
    pub bvh: Bvh,
    /// Scene primitive index of each occluder.
    pub prims: Vec<u32>,
}

impl Occluders {
    fn new(tris: &[Triangle], scene_box: (DVec3, DVec3), light_points: &[Vec3]) -> Occluders {
        let (lo, hi) = scene_box;
        let corners: Vec<DVec3> = (0..8)
            .map(|i| {
                DVec3::new(
                    if i & 1 == 0 { lo.x } else { hi.x },
                    if i & 2 == 0 { lo.y } else { hi.y },
                    if i & 4 == 0 { lo.z } else { hi.z },
                )
            })
            .collect();
        let mag = corners
            .iter()
            .fold(0.0f64, |m, c| m.max(c.abs().max_element()));
        let tol = 1e-9 * mag.max(1e-30);
        let mut keep_tris = Vec::new();
        let mut prims = Vec::new();
        for (i, t) in tris.iter().enumerate() {
            let v = t.v.map(|v| v.as_dvec3());
            let n = (v[1] - v[0]).cross(v[2] - v[0]);
            let n = n / n.length();
            let d = n.dot(v[0]);
            let side = |p: DVec3| n.dot(p) - d;
            let l: Vec<f64> = light_points.iter().map(|p| side(p.as_dvec3())).collect();
            let boundary = if l.iter().all(|&x| x > tol) {
                corners.iter().all(|c| side(*c) >= -tol)
            } else if l.iter().all(|&x| x < -tol) {
                corners.iter().all(|c| side(*c) <= tol)
            } else {
                false
            };
            if !boundary {
                keep_tris.push(*t);
                prims.push(i as u32);
            }
        }
        Occluders {
            bvh: Bvh::new(keep_tris),
            prims,
        }
    }
}

impl Accel {
    /// Prepares `scene` with the lights of `mode` switched on.
    pub fn new(scene: &Scene, mode: LightMode) -> Accel {
        let origin = scene.camera.eye;
        let local = |p: DVec3| (p - origin).as_vec3();
        let mut tris = Vec::with_capacity(scene.triangles.len());
        let mut prims = Vec::with_capacity(scene.triangles.len());
        for t in &scene.triangles {
            tris.push(Triangle::new(local(t.v[0]), local(t.v[1]), local(t.v[2])));
            prims.push(Prim::Surface(t.material));
        }
        let lights = Lights::new(scene, mode, origin);
        for (i, lt) in lights.area_tris.iter().enumerate() {
            tris.push(lt.tri);
            prims.push(Prim::Emitter(i as u32));
        }
        let scene_box = tris.iter().fold(
            (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
            |(lo, hi), t| {
                let (a, b) = t.bounds();
                (lo.min(a.as_dvec3()), hi.max(b.as_dvec3()))
            },
        );
        let area_occluders = (0..lights.areas.len())
            .map(|li| {
                let pts: Vec<Vec3> = lights
                    .area_tris
                    .iter()
                    .filter(|t| t.light == li as u32)
                    .flat_map(|t| t.tri.v)
                    .collect();
                Occluders::new(&tris, scene_box, &pts)
            })
            .collect();
        let point_occluders = lights
            .points
            .iter()
            .map(|l| Occluders::new(&tris, scene_box, &[l.p]))
            .collect();
        Accel {
            origin,
            all_occluders: std::sync::OnceLock::new(),
            bvh: Bvh::new(tris),
            prims,
            lights,
            mode,
            area_occluders,
            point_occluders,
        }
    }

    /// The occluder set of the area light that `light` belongs to; for a triangle of no light,
    /// every triangle of the scene.
    pub fn occluders_for(&self, light: &Triangle) -> &Occluders {
        match self.lights.area_tris.iter().find(|t| t.tri == *light) {
            Some(t) => &self.area_occluders[t.light as usize],
            None => self.all_occluders.get_or_init(|| {
                let n = self.prims.len() as u32;
                Occluders {
                    bvh: Bvh::new((0..n).map(|i| *self.bvh.triangle(i)).collect()),
                    prims: (0..n).collect(),
                }
            }),
        }
    }

    /// A world position in local coordinates.
    pub fn to_local(&self, p: DVec3) -> Vec3 {
        (p - self.origin).as_vec3()
    }
}
