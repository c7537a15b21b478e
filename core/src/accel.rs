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
    /// Per area light: its triangles, as a range of [`Lights::area_tris`].
    pub area_ranges: Vec<std::ops::Range<usize>>,
    /// Per area light: its outline when its triangles are coplanar and tile a convex polygon of
    /// at most [`MAX_POLYGON`] vertices, so that one shadow volume serves them all.
    pub area_polygons: Vec<Option<LightPolygon>>,
    /// Per area light, per surface triangle (BVH input index): where no occluder of the light
    /// meets the convex hull of the triangle (or a cell of it) and the light, so that the
    /// points there see the whole light (above their horizon) and need no shadow
    /// classification. See [`unblocked_surfaces`].
    pub area_unblocked: Vec<Vec<Unblocked>>,
    /// The same per point light: where a shadow ray could only arrive.
    pub point_unblocked: Vec<Vec<Unblocked>>,
    /// Every triangle, as an occluder set (for triangles that belong to no light); built on
    /// first use, since renders never need it.
    all_occluders: std::sync::OnceLock<Occluders>,
}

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

/// The most vertices a [`LightPolygon`] may have.
pub const MAX_POLYGON: usize = 6;

/// The outline of a flat area light whose triangles tile a convex polygon.
#[derive(Clone, Debug)]
pub struct LightPolygon {
    /// The convex polygon's vertices (3 to [`MAX_POLYGON`], in order around it; each is a vertex
    /// of one of the light's triangles, so the polygon holds every triangle).
    pub verts: Vec<Vec3>,
    /// The emitting side's unit normal (that of the light's first triangle).
    pub n: Vec3,
    /// When the polygon is a parallelogram: a corner `c` and the edges `e1`, `e2` from it
    /// (the polygon is `c + s e1 + t e2`, `s, t` in [0, 1]).
    pub parallelogram: Option<[Vec3; 3]>,
    /// The vertices in SIMD form, for the shadow volume.
    pub outline: crate::shadow::Outline,
}

impl LightPolygon {
    /// The polygon of `tris` (all of one light) if they are flat, face the same way and tile a
    /// convex polygon of at most [`MAX_POLYGON`] vertices.
    pub fn new(tris: &[Triangle]) -> Option<LightPolygon> {
        if !flat(tris) {
            return None;
        }
        let n = tris[0].n;
        let nd = n.as_dvec3();
        // A frame of the plane; the hull in it (Andrew's monotone chain, collinear points
        // dropped).
        let e1 = (tris[0].v[1] - tris[0].v[0]).as_dvec3().normalize();
        let e2 = nd.cross(e1);
        let mut pts: Vec<Vec3> = tris.iter().flat_map(|t| t.v).collect();
        let key = |v: &Vec3| (v.as_dvec3().dot(e1), v.as_dvec3().dot(e2));
        pts.sort_by(|a, b| {
            let (ka, kb) = (key(a), key(b));
            ka.0.total_cmp(&kb.0).then(ka.1.total_cmp(&kb.1))
        });
        pts.dedup();
        if pts.len() < 3 {
            return None;
        }
        let cross = |o: &Vec3, a: &Vec3, b: &Vec3| {
            let (o, a, b) = (key(o), key(a), key(b));
            (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0)
        };
        let mut hull: Vec<Vec3> = Vec::new();
        for pass in 0..2 {
            let start = hull.len();
            let iter: Box<dyn Iterator<Item = &Vec3>> = if pass == 0 {
                Box::new(pts.iter())
            } else {
                Box::new(pts.iter().rev())
            };
            for p in iter {
                while hull.len() >= start + 2
                    && cross(&hull[hull.len() - 2], &hull[hull.len() - 1], p) <= 0.0
                {
                    hull.pop();
                }
                hull.push(*p);
            }
            hull.pop();
        }
        if !(3..=MAX_POLYGON).contains(&hull.len()) {
            return None;
        }
        // The triangles must tile the hull (their areas add up to its area); otherwise the one
        // volume would be looser than the triangles' own.
        let tri_area: f64 = tris
            .iter()
            .map(|t| {
                let v = t.v.map(|v| v.as_dvec3());
                0.5 * (v[1] - v[0]).cross(v[2] - v[0]).length()
            })
            .sum();
        let hull_area = 0.5
            * (1..hull.len() - 1)
                .map(|i| cross(&hull[0], &hull[i], &hull[i + 1]))
                .sum::<f64>()
                .abs();
        if (tri_area - hull_area).abs() > 1e-4 * hull_area {
            return None;
        }
        let parallelogram = (hull.len() == 4).then(|| {
            let v = hull.iter().map(|v| v.as_dvec3()).collect::<Vec<_>>();
            let size = (v[2] - v[0]).length().max((v[3] - v[1]).length());
            ((v[0] + v[2] - v[1] - v[3]).length() <= 1e-6 * size)
                .then(|| [hull[0], hull[1] - hull[0], hull[3] - hull[0]])
        });
        Some(LightPolygon {
            outline: crate::shadow::Outline::new(&hull),
            verts: hull,
            n,
            parallelogram: parallelogram.flatten(),
        })
    }
}

/// Whether the triangles of a light are coplanar (every vertex within a few f32 roundings of
/// every triangle's plane, as the f64 light-plane test of [`crate::shadow`] sees it) and face the
/// same way.
pub fn flat(tris: &[Triangle]) -> bool {
    let Some(first) = tris.first() else {
        return false;
    };
    let mag = tris
        .iter()
        .flat_map(|t| t.v)
        .fold(0.0f32, |m, v| m.max(v.abs().max_element())) as f64;
    let tol = crate::geometry::gamma(4) as f64 * mag;
    tris.iter().all(|t| {
        let n = t.n.as_dvec3();
        let d = n.dot(t.v[0].as_dvec3());
        t.n.dot(first.n) > 0.0
            && tris
                .iter()
                .flat_map(|o| o.v)
                .all(|v| (n.dot(v.as_dvec3()) - d).abs() <= tol)
    })
}

impl Occluders {
    /// The occluders of a light with vertices `light_points` among `tris`, leaving out the
    /// indices in `own` (a flat light's own triangles).
    fn new(
        tris: &[Triangle],
        scene_box: (DVec3, DVec3),
        light_points: &[Vec3],
        own: std::ops::Range<usize>,
    ) -> Occluders {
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
            if !boundary && !own.contains(&i) {
                keep_tris.push(*t);
                prims.push(i as u32);
            }
        }
        let light_box = light_points.iter().fold(
            (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
            |(lo, hi), p| (lo.min(*p), hi.max(*p)),
        );
        let margin = 1e-4 * mag as f32;
        let isolated = keep_tris.iter().all(|t| {
            let (lo, hi) = t.bounds();
            let gap = (lo - light_box.1).max(light_box.0 - hi).max_element();
            gap > margin
        });
        Occluders {
            bvh: Bvh::new(keep_tris),
            prims,
            isolated,
        }
    }
}

/// Most separating-axis tests [`unblocked_surfaces`] runs per light (a few microseconds each);
/// past them the remaining surfaces are left to the per-point classification.
pub const UNBLOCKED_TEST_BUDGET: usize = 20_000;

/// Cells per side of a triangle's barycentric grid in [`Unblocked::Cells`].
pub const CELLS: usize = 16;

/// 64-bit words of a cell mask.
const CELL_WORDS: usize = CELLS * CELLS / 64;

/// One bit per cell of a triangle's barycentric grid.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct CellMask(pub [u64; CELL_WORDS]);

impl CellMask {
    /// Sets cell `k`.
    pub fn set(&mut self, k: usize) {
        self.0[k / 64] |= 1 << (k % 64);
    }
    /// Whether cell `k` is set.
    #[inline]
    pub fn get(&self, k: usize) -> bool {
        self.0[k / 64] >> (k % 64) & 1 == 1
    }
    /// Number of cells set.
    pub fn count(&self) -> u32 {
        self.0.iter().map(|w| w.count_ones()).sum()
    }
    /// Whether no cell is set.
    pub fn is_empty(&self) -> bool {
        self.0.iter().all(|w| *w == 0)
    }
    /// The mask of cell `k` alone.
    pub fn single(k: usize) -> CellMask {
        let mut m = CellMask::default();
        m.set(k);
        m
    }
}

/// Which points of a surface triangle see a light unblocked whatever their position
/// ([`unblocked_surfaces`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Unblocked {
    /// Not known for any point: classify each.
    No,
    /// Every point.
    Whole,
    /// The points of the cells whose bit is set: cell `CELLS * i + j` holds the barycentrics
    /// `b1` in `[i, i + 1] / CELLS` and `b2` in `[j, j + 1] / CELLS`.
    Cells(CellMask),
}

impl Unblocked {
    /// Whether the point at barycentrics `(b1, b2)` (none: only a whole-triangle answer) is
    /// known unblocked.
    #[inline]
    pub fn at(self, bary: Option<(f32, f32)>) -> bool {
        match (self, bary) {
            (Unblocked::Whole, _) => true,
            (Unblocked::Cells(bits), Some((b1, b2))) => {
                let cell = |b: f32| ((b * CELLS as f32) as usize).min(CELLS - 1);
                bits.get(CELLS * cell(b1) + cell(b2))
            }
            _ => false,
        }
    }
}

/// For each of `surfaces` (the first triangles of `all`): where no occluder of `occ` (other
/// than the surface itself) meets the convex hull of the surface, or of one cell of it, and the
/// light's triangles. A segment from a point of that region to a point of the light lies in
/// the hull, so then nothing can block it: every shading point there is fully lit by the light
/// (where above its horizon). `light` is the light's points: a point light's position, or an
/// area light's vertices. A triangle that is not unblocked whole, and is much larger than the
/// light and than an eighth of the scene, is tried cell by cell ([`Unblocked::Cells`]; a cell's four corners may lie
/// outside the triangle, which only widens its hull). Occluders whose box misses the hull's
/// box are passed over; the rest take [`crate::shadow::hull_may_meet`], with a gap of `1e-6`
/// of the coordinates' size required (f32 shading points lie within ~1e-7 of it of their
/// triangle).
pub fn unblocked_surfaces(
    surfaces: &[Triangle],
    all: &[Triangle],
    light: &[Vec3],
    occ: &Occluders,
) -> Vec<Unblocked> {
    let mut light_pts: Vec<DVec3> = Vec::new();
    for v in light {
        let v = v.as_dvec3();
        if !light_pts.contains(&v) {
            light_pts.push(v);
        }
    }
    if light_pts.is_empty() {
        return vec![Unblocked::No; surfaces.len()];
    }
    let size = |pts: &mut dyn Iterator<Item = DVec3>| {
        let (lo, hi) = pts.fold(
            (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
            |(lo, hi), p| (lo.min(p), hi.max(p)),
        );
        (hi - lo).length()
    };
    let light_size = size(&mut light_pts.iter().copied());
    let scene_size = size(&mut all.iter().flat_map(|t| t.v).map(|v| v.as_dvec3()));
    let mut budget = UNBLOCKED_TEST_BUDGET;
    // Whether no occluder but `s` meets the hull of `region` and the light; false once the
    // budget is spent.
    let mut free = |s: usize, region: &[DVec3]| {
        let mut pts = light_pts.clone();
        pts.extend_from_slice(region);
        let (lo, hi) = pts.iter().fold(
            (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
            |(lo, hi), p| (lo.min(*p), hi.max(*p)),
        );
        for &o in &occ.prims {
            if o as usize == s {
                continue;
            }
            let t = all[o as usize].v.map(|v| v.as_dvec3());
            let (tlo, thi) = (t[0].min(t[1]).min(t[2]), t[0].max(t[1]).max(t[2]));
            let mag = lo
                .abs()
                .max(hi.abs())
                .max(tlo.abs())
                .max(thi.abs())
                .max_element();
            let tol = 1e-6 * mag;
            if (tlo - hi).max_element() > tol || (lo - thi).max_element() > tol {
                continue;
            }
            if budget == 0 {
                return false;
            }
            budget -= 1;
            if crate::shadow::hull_may_meet(&pts, &t, tol) {
                return false;
            }
        }
        true
    };
    let mut out: Vec<Unblocked> = surfaces
        .iter()
        .enumerate()
        .map(|(s, t)| {
            if free(s, &t.v.map(|v| v.as_dvec3())) {
                Unblocked::Whole
            } else {
                Unblocked::No
            }
        })
        .collect();
    // Then the cells of large triangles, largest first (they hold the most shading points).
    let mut large: Vec<(usize, f64)> = surfaces
        .iter()
        .enumerate()
        .filter(|(s, _)| out[*s] == Unblocked::No)
        .map(|(s, t)| (s, size(&mut t.v.iter().map(|v| v.as_dvec3()))))
        .filter(|(_, size)| *size > 4.0 * light_size && *size > scene_size / 8.0)
        .collect();
    large.sort_by(|a, b| b.1.total_cmp(&a.1));
    for (s, _) in large {
        let v = surfaces[s].v.map(|v| v.as_dvec3());
        let at = |b1: f64, b2: f64| v[0] + (v[1] - v[0]) * b1 + (v[2] - v[0]) * b2;
        let mut bits = CellMask::default();
        for i in 0..CELLS {
            for j in 0..CELLS - i {
                let (a1, a2) = (i as f64 / CELLS as f64, j as f64 / CELLS as f64);
                let (c1, c2) = (a1 + 1.0 / CELLS as f64, a2 + 1.0 / CELLS as f64);
                let corners = [at(a1, a2), at(c1, a2), at(c1, c2), at(a1, c2)];
                if free(s, &corners) {
                    bits.set(CELLS * i + j);
                }
            }
        }
        if !bits.is_empty() {
            out[s] = Unblocked::Cells(bits);
        }
    }
    out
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
        let area_ranges: Vec<std::ops::Range<usize>> = (0..lights.areas.len())
            .map(|li| {
                let start = lights.area_tris.partition_point(|t| t.light < li as u32);
                let end = lights.area_tris.partition_point(|t| t.light <= li as u32);
                start..end
            })
            .collect();
        let light_tris = |li: usize| -> Vec<Triangle> {
            lights.area_tris[area_ranges[li].clone()]
                .iter()
                .map(|t| t.tri)
                .collect()
        };
        let area_occluders: Vec<Occluders> = (0..lights.areas.len())
            .map(|li| {
                let pts: Vec<Vec3> = light_tris(li).iter().flat_map(|t| t.v).collect();
                let own = if flat(&light_tris(li)) {
                    let first = scene.triangles.len();
                    first + area_ranges[li].start..first + area_ranges[li].end
                } else {
                    0..0
                };
                Occluders::new(&tris, scene_box, &pts, own)
            })
            .collect();
        let area_polygons = (0..lights.areas.len())
            .map(|li| LightPolygon::new(&light_tris(li)))
            .collect();
        let area_unblocked = (0..lights.areas.len())
            .map(|li| {
                let pts: Vec<Vec3> = light_tris(li).iter().flat_map(|t| t.v).collect();
                unblocked_surfaces(
                    &tris[..scene.triangles.len()],
                    &tris,
                    &pts,
                    &area_occluders[li],
                )
            })
            .collect();
        let point_occluders: Vec<Occluders> = lights
            .points
            .iter()
            .map(|l| Occluders::new(&tris, scene_box, &[l.p], 0..0))
            .collect();
        let point_unblocked = lights
            .points
            .iter()
            .zip(&point_occluders)
            .map(|(l, occ)| unblocked_surfaces(&tris[..scene.triangles.len()], &tris, &[l.p], occ))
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
            area_ranges,
            area_polygons,
            area_unblocked,
            point_unblocked,
        }
    }

    /// Whether the point of surface triangle `prim` at barycentrics `bary` (none: any point)
    /// sees area light `light` unblocked, whatever its position ([`Accel::area_unblocked`]).
    #[inline]
    pub fn unblocked(&self, light: usize, prim: u32, bary: Option<(f32, f32)>) -> bool {
        self.area_unblocked[light]
            .get(prim as usize)
            .is_some_and(|u| u.at(bary))
    }

    /// [`Accel::unblocked`] for point light `light`: its shadow ray could only arrive.
    #[inline]
    pub fn point_unblocked(&self, light: usize, prim: u32, bary: Option<(f32, f32)>) -> bool {
        self.point_unblocked[light]
            .get(prim as usize)
            .is_some_and(|u| u.at(bary))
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
                    isolated: false,
                }
            }),
        }
    }

    /// A world position in local coordinates.
    pub fn to_local(&self, p: DVec3) -> Vec3 {
        (p - self.origin).as_vec3()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampling::{Rng, square_to_triangle};
    use crate::scene::seed_scene;
    use crate::shadow::segment_hits;

    fn bary_point(t: &Triangle, [b0, b1, b2]: [f32; 3]) -> DVec3 {
        t.v[0].as_dvec3() * b0 as f64
            + t.v[1].as_dvec3() * b1 as f64
            + t.v[2].as_dvec3() * b2 as f64
    }

    /// Brute force: no segment from a random point of `s` that `u` calls unblocked to a point
    /// `target` draws crosses any triangle of `all` other than `s` and those in `skip` (the
    /// light's own). Returns how many segments were checked.
    fn never_blocked(
        all: &[Triangle],
        s: usize,
        u: Unblocked,
        skip: &[usize],
        r: &mut Rng,
        target: &dyn Fn(&mut Rng) -> DVec3,
    ) -> usize {
        let mut checked = 0;
        for _ in 0..600 {
            let b = square_to_triangle(r.uniform(), r.uniform());
            if !u.at(Some((b[1], b[2]))) {
                continue;
            }
            let a = bary_point(&all[s], b);
            let y = target(r);
            // Stop just short of both ends: triangles sharing the surface's edges touch it.
            let (a2, y2) = (a + (y - a) * 1e-6, y - (y - a) * 1e-6);
            for (i, o) in all.iter().enumerate() {
                let o = o.v.map(|v| v.as_dvec3());
                assert!(
                    i == s || skip.contains(&i) || !segment_hits(a2, y2, &o),
                    "surface {s} ({u:?}) at {a} is blocked by triangle {i}"
                );
            }
            checked += 1;
        }
        checked
    }

    /// A random point of a random one of the `light` triangles of `all`.
    fn on_light<'a>(all: &'a [Triangle], light: &'a [usize]) -> impl Fn(&mut Rng) -> DVec3 + 'a {
        move |r| {
            let li = light[(r.uniform() * light.len() as f32) as usize % light.len()];
            bary_point(&all[li], square_to_triangle(r.uniform(), r.uniform()))
        }
    }

    /// The seed's walls see the whole light from everywhere (the hexahedron's shadow never
    /// reaches them), its floor only from some cells; every point flagged unblocked survives
    /// brute force.
    #[test]
    fn seed_walls_are_unblocked_and_brute_force_agrees() {
        let scene = seed_scene();
        let accel = Accel::new(&scene, LightMode::Area);
        let mut r = Rng::new(5);
        let nsurf = scene.triangles.len();
        let all: Vec<Triangle> = (0..accel.prims.len() as u32)
            .map(|i| *accel.bvh.triangle(i))
            .collect();
        let light: Vec<usize> = (nsurf..all.len()).collect();
        let mut floor_cells = 0;
        for (i, t) in scene.triangles.iter().enumerate() {
            let name = &scene.materials[t.material as usize].name;
            let u = accel.area_unblocked[0][i];
            match name.as_str() {
                "walls" => assert_eq!(u, Unblocked::Whole, "wall triangle {i}"),
                "floor" => {
                    let Unblocked::Cells(bits) = u else {
                        panic!("floor triangle {i}: {u:?}");
                    };
                    floor_cells += bits.count();
                }
                _ => {}
            }
            if u != Unblocked::No {
                assert!(
                    never_blocked(&all, i, u, &light, &mut r, &on_light(&all, &light)) > 0,
                    "triangle {i}"
                );
            }
        }
        assert!(floor_cells > 0);
    }

    /// The same for the seed's point light: its shadow rays are skipped only where brute-force
    /// segments to the light never meet a triangle; most of the room is such.
    #[test]
    fn seed_point_light_unblocked_points_survive_brute_force() {
        let scene = seed_scene();
        let accel = Accel::new(&scene, LightMode::Point);
        let mut r = Rng::new(6);
        let all: Vec<Triangle> = (0..accel.prims.len() as u32)
            .map(|i| *accel.bvh.triangle(i))
            .collect();
        let p = accel.lights.points[0].p.as_dvec3();
        let mut flagged = 0;
        for (s, &u) in accel.point_unblocked[0].iter().enumerate() {
            if u == Unblocked::No {
                continue;
            }
            flagged += 1;
            never_blocked(&all, s, u, &[], &mut r, &|_| p);
        }
        // The walls, ceiling and floor (in cells) at least.
        assert!(flagged >= 10, "{flagged}");
    }

    /// Random scenes: a light, small occluders and surfaces, and a large floor and wall (cut
    /// into cells) in a box; every point flagged unblocked survives brute force, and whole,
    /// cell and no answers all occur.
    #[test]
    fn unblocked_surfaces_survive_brute_force_on_random_scenes() {
        let mut r = Rng::new(11);
        let (mut whole, mut cells, mut no, mut checked) = (0, 0, 0, 0);
        for _ in 0..100 {
            let u = |r: &mut Rng| Vec3::new(r.uniform(), r.uniform(), r.uniform());
            let mut tris = vec![
                Triangle::new(
                    Vec3::ZERO,
                    Vec3::new(0.0, 0.0, 4.0),
                    Vec3::new(4.0, 0.0, 4.0),
                ),
                Triangle::new(
                    Vec3::ZERO,
                    Vec3::new(4.0, 0.0, 0.0),
                    Vec3::new(4.0, 3.0, 0.0),
                ),
            ];
            for _ in 0..12 {
                let c = u(&mut r) * Vec3::new(4.0, 2.5, 4.0);
                let t = Triangle::new(c, c + u(&mut r) - 0.5, c + u(&mut r) - 0.5);
                if t.n.length() > 0.9 {
                    tris.push(t);
                }
            }
            let nsurf = tris.len();
            let c = Vec3::new(1.0 + 2.0 * r.uniform(), 2.9, 1.0 + 2.0 * r.uniform());
            let light = [
                Triangle::new(
                    c,
                    c + Vec3::new(0.5, 0.0, 0.0),
                    c + Vec3::new(0.0, 0.0, 0.5),
                ),
                Triangle::new(
                    c + Vec3::new(0.5, 0.0, 0.0),
                    c + Vec3::new(0.5, 0.0, 0.5),
                    c + Vec3::new(0.0, 0.0, 0.5),
                ),
            ];
            tris.extend(light.iter().copied());
            let scene_box = (DVec3::splat(-1.0), DVec3::splat(5.0));
            let pts: Vec<Vec3> = light.iter().flat_map(|t| t.v).collect();
            let occ = Occluders::new(&tris, scene_box, &pts, nsurf..nsurf + 2);
            let flags = unblocked_surfaces(&tris[..nsurf], &tris, &pts, &occ);
            let lights: Vec<usize> = (nsurf..nsurf + 2).collect();
            for (s, &f) in flags.iter().enumerate() {
                match f {
                    Unblocked::Whole => whole += 1,
                    Unblocked::Cells(_) => cells += 1,
                    Unblocked::No => no += 1,
                }
                if f != Unblocked::No {
                    checked +=
                        never_blocked(&tris, s, f, &lights, &mut r, &on_light(&tris, &lights));
                }
            }
        }
        assert!(
            whole > 50 && cells > 20 && no > 50,
            "{whole} / {cells} / {no}"
        );
        assert!(checked > 50_000, "{checked}");
    }

    /// A cell lookup finds the cell whose barycentric square holds the point.
    #[test]
    fn cell_lookup_matches_the_grid() {
        for i in 0..CELLS {
            for j in 0..CELLS - i {
                let u = Unblocked::Cells(CellMask::single(CELLS * i + j));
                let c = |k: usize| (k as f32 + 0.5) / CELLS as f32;
                assert!(u.at(Some((c(i), c(j)))));
                assert!(!u.at(Some((c(j), c(i)))) || i == j);
                assert!(!u.at(None));
            }
        }
        assert!(Unblocked::Whole.at(None) && !Unblocked::No.at(Some((0.1, 0.1))));
    }
}
