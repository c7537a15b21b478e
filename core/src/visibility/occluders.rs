//! Occluder sets: per light, the triangles that may ever block it from some point of the
//! scene.

use crate::bvh::Bvh;
use crate::geometry::simd::F4;
use crate::geometry::{Bounds3, Intersector, Ray, Triangle};
use glam::{DVec3, Vec3};

/// At least this many occluders and the set refers to the scene's BVH (minus a bit set of the
/// left-out triangles) instead of building its own: a copy costs ~150 bytes per triangle, and
/// in a big scene nearly every triangle may block (only walls and the like are left out), so
/// the copy's smaller trees would save little traversal.
pub const SHARE_MIN: usize = 32_768;

/// Lights with more vertices than this are tested by their bounding box's corners (a convex
/// superset of the light) when deciding which triangles can never block them.
pub(crate) const MAX_LIGHT_POINTS: usize = 8;

/// The triangles that may block one light from some point of the scene. A triangle is left
/// out when its plane has the light strictly on one side and the whole scene's bounding box on
/// that same (closed) side: a wall of a room, say, can never stand between a point of the room
/// and a light inside it. The light's own triangles are left out too when it cannot shadow
/// itself: a flat light (a segment from a point in front of it to a point of it meets its plane
/// only at its end, and the shadow rays stop short of it), or a convex one facing out
/// ([`crate::lights::convex_outward`]).
#[derive(Debug)]
pub struct Occluders {
    set: Set,
    /// No occluder's bounding box comes within `1e-4` of the scene's size of the light's: no
    /// rounding can put an occluder at a shadow ray's far end, so the rays may end at the
    /// light's sample points themselves, without pbrt's offset of that end (which costs a
    /// few percent of a render with soft shadows).
    pub isolated: bool,
}

#[derive(Debug)]
enum Set {
    /// A BVH of its own; its input index `k` is scene primitive `prims[k]` (ascending).
    Own { bvh: Bvh, prims: Vec<u32> },
    /// The scene's BVH without the primitives whose bit is set.
    Shared {
        left_out: Vec<u64>,
        len: usize,
        bounds: Bounds3,
    },
}

#[inline]
fn bit(set: &[u64], i: u32) -> bool {
    set[i as usize / 64] >> (i % 64) & 1 == 1
}

impl Occluders {
    /// The occluders among the triangles of `scene` of a light with vertices `light_points`,
    /// leaving out the indices in `own` (the light's own triangles, where they cannot block it).
    pub fn new(
        scene: &Bvh,
        scene_box: &Bounds3,
        light_points: &[Vec3],
        own: std::ops::Range<usize>,
    ) -> Occluders {
        Self::new_sharing_from(scene, scene_box, light_points, own, SHARE_MIN)
    }

    /// [`Occluders::new`], sharing the scene's BVH from `share_min` occluders on.
    fn new_sharing_from(
        scene: &Bvh,
        scene_box: &Bounds3,
        light_points: &[Vec3],
        own: std::ops::Range<usize>,
        share_min: usize,
    ) -> Occluders {
        let box_corners = scene_box.corners_f64();
        let light: Vec<DVec3> = if light_points.len() > MAX_LIGHT_POINTS {
            Bounds3::of_points(light_points.iter().copied())
                .corners_f64()
                .to_vec()
        } else {
            light_points.iter().map(|p| p.as_dvec3()).collect()
        };
        let mag = box_corners
            .iter()
            .fold(0.0f64, |m, c| m.max(c.abs().max_element()));
        let tol = 1e-9 * mag.max(1e-30);
        let n = scene.len();
        let mut keep = vec![false; n];
        let mut kept = 0usize;
        for (i, k) in keep.iter_mut().enumerate() {
            if own.contains(&i) {
                continue;
            }
            let t = scene.triangle(i as u32);
            let v = t.v.map(|v| v.as_dvec3());
            let nrm = (v[1] - v[0]).cross(v[2] - v[0]);
            let nrm = nrm / nrm.length();
            let d = nrm.dot(v[0]);
            let side = |p: &DVec3| nrm.dot(*p) - d;
            let boundary = if light.iter().all(|p| side(p) > tol) {
                box_corners.iter().all(|c| side(c) >= -tol)
            } else if light.iter().all(|p| side(p) < -tol) {
                box_corners.iter().all(|c| side(c) <= tol)
            } else {
                false
            };
            if !boundary {
                *k = true;
                kept += 1;
            }
        }
        let light_box = Bounds3::of_points(light_points.iter().copied());
        Self::from_mask(scene, &keep, kept, &light_box, mag, share_min)
    }

    /// The triangles that can stand between two points of the scene's bounding box
    /// `scene_box`: those whose plane has part of the box strictly on each side. A wall on the
    /// box's face cannot (instant radiosity's shadow rays run between two surface points).
    pub fn interior(scene: &Bvh, scene_box: &Bounds3) -> Occluders {
        let corners = scene_box.corners_f64();
        let mag = corners
            .iter()
            .fold(0.0f64, |m, c| m.max(c.abs().max_element()));
        let tol = 1e-9 * mag.max(1e-30);
        let n = scene.len();
        let keep: Vec<bool> = (0..n as u32)
            .map(|i| {
                let v = scene.triangle(i).v.map(|v| v.as_dvec3());
                let nrm = (v[1] - v[0]).cross(v[2] - v[0]);
                let len = nrm.length();
                if len.is_nan() || len <= 0.0 {
                    return false; // degenerate: blocks nothing
                }
                let nrm = nrm / len;
                let d = nrm.dot(v[0]);
                let below = corners.iter().any(|c| nrm.dot(*c) - d < -tol);
                let above = corners.iter().any(|c| nrm.dot(*c) - d > tol);
                below && above
            })
            .collect();
        let kept = keep.iter().filter(|k| **k).count();
        Self::from_mask(scene, &keep, kept, &Bounds3::EMPTY, mag, SHARE_MIN)
    }

    /// The set of the `kept` triangles that `keep` marks, isolated from `light_box` if no
    /// triangle comes near it (`mag`: the scene's size).
    fn from_mask(
        scene: &Bvh,
        keep: &[bool],
        kept: usize,
        light_box: &Bounds3,
        mag: f64,
        share_min: usize,
    ) -> Occluders {
        let n = scene.len();
        let margin = 1e-4 * mag as f32;
        let mut bounds = Bounds3::EMPTY;
        let mut isolated = true;
        for (i, _) in keep.iter().enumerate().filter(|(_, k)| **k) {
            let b = scene.triangle(i as u32).bounds();
            bounds = bounds.union(b);
            let gap = (b.min - light_box.max)
                .max(light_box.min - b.max)
                .max_element();
            isolated &= gap > margin;
        }
        let set = if kept >= share_min {
            let mut left_out = vec![0u64; n.div_ceil(64)];
            for (i, _) in keep.iter().enumerate().filter(|(_, k)| !**k) {
                left_out[i / 64] |= 1 << (i % 64);
            }
            Set::Shared {
                left_out,
                len: kept,
                bounds,
            }
        } else {
            let prims: Vec<u32> = (0..n as u32).filter(|&i| keep[i as usize]).collect();
            let tris: Vec<Triangle> = prims.iter().map(|&i| *scene.triangle(i)).collect();
            Set::Own {
                bvh: Bvh::new(tris),
                prims,
            }
        };
        Occluders { set, isolated }
    }

    /// Every triangle of `scene` (for a light that is not part of the scene: tests of the
    /// exact integrator), as a copy below [`SHARE_MIN`] triangles.
    pub fn everything(scene: &Bvh) -> Occluders {
        let n = scene.len();
        let set = if n >= SHARE_MIN {
            Set::Shared {
                left_out: vec![0; n.div_ceil(64)],
                len: n,
                bounds: scene.bounds(),
            }
        } else {
            Set::Own {
                bvh: Bvh::new((0..n as u32).map(|i| *scene.triangle(i)).collect()),
                prims: (0..n as u32).collect(),
            }
        };
        Occluders {
            set,
            isolated: false,
        }
    }

    /// Bytes the set holds on the heap (its own BVH, or its bit set).
    pub fn heap_bytes(&self) -> usize {
        match &self.set {
            Set::Own { bvh, prims } => bvh.heap_bytes() + prims.capacity() * 4,
            Set::Shared { left_out, .. } => left_out.capacity() * 8,
        }
    }

    /// Number of occluders.
    pub fn len(&self) -> usize {
        match &self.set {
            Set::Own { prims, .. } => prims.len(),
            Set::Shared { len, .. } => *len,
        }
    }

    /// Whether no triangle can block the light.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Whether the set refers to the scene's BVH rather than holding its own.
    pub fn is_shared(&self) -> bool {
        matches!(self.set, Set::Shared { .. })
    }

    /// Bounds of the occluders (empty when there are none).
    pub fn bounds(&self) -> Bounds3 {
        match &self.set {
            Set::Own { bvh, .. } => bvh.bounds(),
            Set::Shared { bounds, .. } => *bounds,
        }
    }

    /// Whether scene primitive `prim` is an occluder.
    pub fn contains(&self, prim: u32) -> bool {
        match &self.set {
            Set::Own { prims, .. } => prims.binary_search(&prim).is_ok(),
            Set::Shared { left_out, .. } => !bit(left_out, prim),
        }
    }

    /// The occluders' scene primitive indices, ascending (`scene` is the scene's BVH).
    pub fn prims<'a>(&'a self, scene: &'a Bvh) -> Box<dyn Iterator<Item = u32> + 'a> {
        match &self.set {
            Set::Own { prims, .. } => Box::new(prims.iter().copied()),
            Set::Shared { left_out, .. } => {
                Box::new((0..scene.len() as u32).filter(move |&i| !bit(left_out, i)))
            }
        }
    }

    /// Whether an occluder is hit with `t` in (0, `t_max`).
    #[inline]
    pub fn any_hit<I: Intersector>(&self, scene: &Bvh, ray: &Ray, t_max: f32) -> bool {
        match &self.set {
            Set::Own { bvh, .. } => bvh.any_hit::<I>(ray, t_max),
            Set::Shared { left_out, .. } => {
                scene.any_hit_filtered::<I>(ray, t_max, |p| bit(left_out, p))
            }
        }
    }

    /// [`Bvh::query_wide`] over the occluders: `keep` and `out` see scene primitive indices.
    pub fn query_wide(
        &self,
        scene: &Bvh,
        half_test: impl Fn(&[F4; 6]) -> u32,
        mut keep: impl FnMut(u32, &Triangle) -> bool,
        out: &mut Vec<u32>,
    ) {
        match &self.set {
            Set::Own { bvh, prims } => {
                let start = out.len();
                bvh.query_wide(half_test, |k, t| keep(prims[k as usize], t), out);
                for c in &mut out[start..] {
                    *c = prims[*c as usize];
                }
            }
            Set::Shared { left_out, .. } => {
                scene.query_wide(half_test, |k, t| !bit(left_out, k) && keep(k, t), out)
            }
        }
    }

    /// The occluders that pass `keep` (given scene primitive indices), visiting only subtrees
    /// whose boxes pass `node_test` ([`Bvh::query`]).
    pub fn query(
        &self,
        scene: &Bvh,
        node_test: impl Fn(&Bounds3) -> bool,
        mut keep: impl FnMut(u32, &Triangle) -> bool,
        out: &mut Vec<u32>,
    ) {
        match &self.set {
            Set::Own { bvh, prims } => {
                let start = out.len();
                bvh.query(node_test, |k, t| keep(prims[k as usize], t), out);
                for c in &mut out[start..] {
                    *c = prims[*c as usize];
                }
            }
            Set::Shared { left_out, .. } => {
                scene.query(node_test, |k, t| !bit(left_out, k) && keep(k, t), out)
            }
        }
    }

    /// The occluders whose bounds overlap `region`, as scene primitive indices.
    pub fn query_box(&self, scene: &Bvh, region: &Bounds3, out: &mut Vec<u32>) {
        self.query(
            scene,
            |b| b.overlaps(region),
            |_, t| t.bounds().overlaps(region),
            out,
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::WatertightIntersector;
    use crate::prepared::PreparedScene;
    use crate::sampling::Rng;
    use crate::scene::{LightMode, procedural};

    /// A set that shares the scene's BVH answers every query as a copy does: the same
    /// triangles, bounds, isolation, any-hit answers and box queries.
    #[test]
    fn a_shared_set_answers_as_its_copy() {
        let scene = procedural::grid();
        let accel = PreparedScene::new(&scene, LightMode::Area);
        let bvh = &accel.bvh;
        let pts: Vec<Vec3> = accel
            .lights
            .area_tris
            .iter()
            .flat_map(|t| t.tri.v)
            .collect();
        let n = scene.surface_count();
        let own = n..n + accel.lights.area_tris.len();
        let copy = Occluders::new_sharing_from(bvh, &bvh.bounds(), &pts, own.clone(), usize::MAX);
        let shared = Occluders::new_sharing_from(bvh, &bvh.bounds(), &pts, own, 0);
        assert!(shared.is_shared() && !copy.is_shared());
        assert!(shared.heap_bytes() * 50 < copy.heap_bytes());
        assert_eq!(copy.len(), shared.len());
        assert!(
            copy.len() > 1000 && copy.len() < bvh.len(),
            "{}",
            copy.len()
        );
        assert_eq!(copy.bounds(), shared.bounds());
        assert_eq!(copy.isolated, shared.isolated);
        assert!(copy.prims(bvh).eq(shared.prims(bvh)));
        for i in 0..bvh.len() as u32 {
            assert_eq!(copy.contains(i), shared.contains(i));
        }
        let mut r = Rng::new(3);
        let b = bvh.bounds();
        let at = |r: &mut Rng| {
            b.min + (b.max - b.min) * Vec3::new(r.uniform(), r.uniform(), r.uniform())
        };
        let (mut hits, mut found) = (0, 0);
        for _ in 0..20_000 {
            let (o, y) = (at(&mut r), at(&mut r));
            let ray = Ray::new(o, y - o);
            let h = copy.any_hit::<WatertightIntersector>(bvh, &ray, 1.0);
            assert_eq!(h, shared.any_hit::<WatertightIntersector>(bvh, &ray, 1.0));
            hits += h as usize;
        }
        for _ in 0..300 {
            let (p, q) = (at(&mut r), at(&mut r));
            let region = Bounds3::new(p.min(q), p.max(q));
            let (mut a, mut c) = (Vec::new(), Vec::new());
            copy.query_box(bvh, &region, &mut a);
            shared.query_box(bvh, &region, &mut c);
            a.sort_unstable();
            c.sort_unstable();
            assert_eq!(a, c);
            found += a.len();
        }
        assert!(hits > 1000 && found > 1000, "{hits} {found}");
    }
}
