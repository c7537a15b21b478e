//! Occluder sets: per light, the triangles that may ever block it from some point of the
//! scene.

use crate::bvh::Bvh;
use crate::geometry::{Bounds3, Triangle};
use glam::{DVec3, Vec3};

/// The triangles that may block one light from some point of the scene, with their own small
/// BVH. A triangle is left out when its plane has the light strictly on one side and the whole
/// scene's bounding box on that same (closed) side: a wall of a room, say, can never stand
/// between a point of the room and a light inside it. A flat light's own triangles (coplanar,
/// facing the same way) are left out too: a segment from a point in front of the light to a
/// point of it meets the light's plane only at its end (and the shadow rays stop short of it).
#[derive(Debug)]
pub struct Occluders {
    /// BVH over the occluders; its input index `k` is scene primitive `prims[k]`.
    pub bvh: Bvh,
    /// Scene primitive index of each occluder.
    pub prims: Vec<u32>,
    /// No occluder's bounding box comes within `1e-4` of the scene's size of the light's: no
    /// rounding can put an occluder at a shadow ray's far end, so the rays may end at the
    /// light's sample points themselves, without pbrt's offset of that end (which costs a
    /// few percent of a render with soft shadows).
    pub isolated: bool,
}

impl Occluders {
    /// The occluders of a light with vertices `light_points` among `tris`, leaving out the
    /// indices in `own` (a flat light's own triangles).
    pub(crate) fn new(
        tris: &[Triangle],
        scene_box: &Bounds3,
        light_points: &[Vec3],
        own: std::ops::Range<usize>,
    ) -> Occluders {
        let (lo, hi) = scene_box.as_dvec3();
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
            if !boundary && !own.contains(&i) {
                keep_tris.push(*t);
                prims.push(i as u32);
            }
        }
        let light_box = Bounds3::of_points(light_points.iter().copied());
        let margin = 1e-4 * mag as f32;
        let isolated = keep_tris.iter().all(|t| {
            let b = t.bounds();
            let gap = (b.min - light_box.max)
                .max(light_box.min - b.max)
                .max_element();
            gap > margin
        });
        Occluders {
            bvh: Bvh::new(keep_tris),
            prims,
            isolated,
        }
    }
}
