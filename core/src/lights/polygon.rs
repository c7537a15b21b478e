//! The outline of a flat area light whose triangles tile a convex polygon, so that one shadow
//! volume and one closed form serve all its triangles.

use crate::geometry::simd::F4;
use crate::geometry::{Triangle, gamma};
use glam::Vec3;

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
    pub outline: super::Outline,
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
            outline: super::Outline::new(&hull),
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
    let tol = gamma(4) as f64 * mag;
    if tris.len() > FLAT_PAIRWISE {
        return flat_bounded(tris, tol);
    }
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

/// Up to this many triangles [`flat`] tests every vertex against every triangle's plane; beyond,
/// [`flat_bounded`]'s linear test.
const FLAT_PAIRWISE: usize = 64;

/// A sufficient condition for [`flat`]'s in linear time: every vertex within `tol / 2` of the
/// first triangle's plane, and every other triangle's plane within `tol / 2` of it over the
/// light (its normal's deviation times the light's radius about the first vertex, plus the
/// offset at that vertex), so that every vertex is within `tol` of every plane.
fn flat_bounded(tris: &[Triangle], tol: f64) -> bool {
    let first = &tris[0];
    let n0 = first.n.as_dvec3();
    let o = first.v[0].as_dvec3();
    let mut radius = 0.0f64;
    for t in tris {
        for v in t.v {
            let v = v.as_dvec3();
            if n0.dot(v - o).abs() > tol / 2.0 {
                return false;
            }
            radius = radius.max((v - o).length());
        }
    }
    tris.iter().all(|t| {
        let n = t.n.as_dvec3();
        t.n.dot(first.n) > 0.0
            && (n - n0).length() * radius + n.dot(o - t.v[0].as_dvec3()).abs() <= tol / 2.0
    })
}

pub(crate) const SIDE_GROUPS: usize = MAX_POLYGON.div_ceil(4);

/// A convex polygon (a light) in SIMD form: its vertices `v` and their successors `w` around
/// it, four to a group by axis.
#[derive(Clone, Copy, Debug)]
pub struct Outline {
    pub(crate) v: [[F4; 3]; SIDE_GROUPS],
    pub(crate) w: [[F4; 3]; SIDE_GROUPS],
    verts: [Vec3; MAX_POLYGON],
    pub(crate) k: usize,
}

impl Outline {
    /// The outline of the convex polygon `verts` (3 to [`MAX_POLYGON`] vertices in order).
    pub fn new(verts: &[Vec3]) -> Outline {
        let k = verts.len();
        assert!((3..=MAX_POLYGON).contains(&k));
        let mut out = Outline {
            v: [[F4::splat(0.0); 3]; SIDE_GROUPS],
            w: [[F4::splat(0.0); 3]; SIDE_GROUPS],
            verts: [Vec3::ZERO; MAX_POLYGON],
            k,
        };
        out.verts[..k].copy_from_slice(verts);
        for g in 0..SIDE_GROUPS {
            let at = |i: usize| verts.get(i).copied().unwrap_or(Vec3::ZERO);
            let next = |i: usize| {
                if i < k {
                    verts[(i + 1) % k]
                } else {
                    Vec3::ZERO
                }
            };
            for a in 0..3 {
                out.v[g][a] = F4::from_array([0, 1, 2, 3].map(|l| at(4 * g + l)[a]));
                out.w[g][a] = F4::from_array([0, 1, 2, 3].map(|l| next(4 * g + l)[a]));
            }
        }
        out
    }

    /// The vertices.
    pub fn verts(&self) -> &[Vec3] {
        &self.verts[..self.k]
    }
}
