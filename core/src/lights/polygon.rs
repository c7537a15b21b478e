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
    /// Its area (in f64, from the vertices).
    pub area: f64,
    /// When the polygon is a parallelogram: a corner `c` and the edges `e1`, `e2` from it
    /// (the polygon is `c + s e1 + t e2`, `s, t` in [0, 1]).
    pub parallelogram: Option<[Vec3; 3]>,
    /// With `parallelogram`, its size: the longer diagonal, `|e1 + e2|` or `|e1 - e2|` (in
    /// f32, as the lit classic test compares it); 0 otherwise.
    pub diagonal: f32,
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
        let parallelogram = parallelogram.flatten();
        let diagonal = parallelogram.map_or(0.0, |[_, e1, e2]| {
            (e1 + e2).length().max((e1 - e2).length())
        });
        Some(LightPolygon {
            outline: super::Outline::new(&hull),
            verts: hull,
            n,
            area: hull_area,
            parallelogram,
            diagonal,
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

/// Whether a light's triangles bound a convex region and face out of it: every vertex lies on
/// or behind every triangle's plane (within a few f32 roundings). Then none of them can stand
/// between a point and a sample on a triangle that faces the point: the open segment from `p`
/// to `y` lies strictly in front of `y`'s plane, the whole light on or behind it. Tested
/// pairwise over the distinct vertices, in parallel, for lights of up to
/// [`CONVEX_PAIRS`] triangle-vertex pairs; a larger light only if it is closed, by
/// [`convex_closed`]'s local tests.
pub fn convex_outward(tris: &[Triangle]) -> bool {
    use rayon::prelude::*;
    if tris.is_empty() {
        return false;
    }
    let mut verts: Vec<[u32; 3]> = tris
        .iter()
        .flat_map(|t| t.v)
        .map(|v| v.to_array().map(f32::to_bits))
        .collect();
    verts.sort_unstable();
    verts.dedup();
    let verts: Vec<glam::DVec3> = verts
        .iter()
        .map(|b| glam::DVec3::from_array(b.map(|x| f32::from_bits(x) as f64)))
        .collect();
    let mag = verts
        .iter()
        .fold(0.0f64, |m, v| m.max(v.abs().max_element()));
    let tol = gamma(4) as f64 * mag;
    if tris.len().saturating_mul(verts.len()) > CONVEX_PAIRS {
        return convex_closed(tris, tol);
    }
    tris.par_iter().all(|t| {
        let v = t.v.map(|v| v.as_dvec3());
        let n = (v[1] - v[0]).cross(v[2] - v[0]);
        let len = n.length();
        if len.is_nan() || len <= 0.0 {
            return true; // degenerate: emits nothing, blocks nothing
        }
        let n = n / len;
        let d = n.dot(v[0]);
        verts.iter().all(|p| n.dot(*p) - d <= tol)
    })
}

/// Whether `tris` form a closed surface that bounds a convex region and faces out of it, by
/// tests local to triangles and edges, linear in their number: every edge joins two triangles
/// wound oppositely (closed, oriented), the centre of the vertices' box lies strictly behind
/// every triangle's plane, the solid angles of the triangles seen from it add up to 4π (each
/// direction from it crosses the surface once: it is a radial graph, so embedded and
/// star-shaped), and at every edge each triangle's opposite vertex lies on or behind the other's
/// plane (within `tol`: locally convex). A star-shaped region locally convex at every point of
/// its boundary is convex (Tietze–Nakajima), so then every vertex lies behind every plane, to
/// the same tolerances, as [`convex_outward`]'s pairwise test asks. Degenerate triangles and
/// open surfaces fail (conservatively: an open convex cap passes the pairwise test).
pub(crate) fn convex_closed(tris: &[Triangle], tol: f64) -> bool {
    use glam::DVec3;
    use rayon::prelude::*;
    use std::collections::HashMap;
    let mut ids: HashMap<[u32; 3], u32> = HashMap::with_capacity(tris.len() / 2 + 2);
    let mut verts: Vec<DVec3> = Vec::with_capacity(tris.len() / 2 + 2);
    let mut corners: Vec<[u32; 3]> = Vec::with_capacity(tris.len());
    for t in tris {
        let c = t.v.map(|v| {
            *ids.entry(v.to_array().map(f32::to_bits))
                .or_insert_with(|| {
                    verts.push(v.as_dvec3());
                    (verts.len() - 1) as u32
                })
        });
        if c[0] == c[1] || c[1] == c[2] || c[2] == c[0] {
            return false;
        }
        corners.push(c);
    }
    // Directed edge -> (its triangle, the triangle's third vertex); a repeat is a wrong winding.
    let mut edges: HashMap<(u32, u32), (u32, u32)> = HashMap::with_capacity(3 * tris.len());
    for (f, c) in corners.iter().enumerate() {
        for k in 0..3 {
            let e = (c[k], c[(k + 1) % 3]);
            if edges.insert(e, (f as u32, c[(k + 2) % 3])).is_some() {
                return false;
            }
        }
    }
    let planes: Vec<Option<(DVec3, f64)>> = corners
        .par_iter()
        .map(|c| {
            let [a, b, d] = c.map(|i| verts[i as usize]);
            let n = (b - a).cross(d - a);
            let len = n.length();
            (len.is_finite() && len > 0.0).then(|| (n / len, (n / len).dot(a)))
        })
        .collect();
    let Some(planes) = planes.into_iter().collect::<Option<Vec<_>>>() else {
        return false; // degenerate
    };
    let (lo, hi) = verts.iter().fold(
        (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
        |(lo, hi), v| (lo.min(*v), hi.max(*v)),
    );
    let centre = 0.5 * (lo + hi);
    let behind = planes.par_iter().all(|(n, d)| n.dot(centre) - d < -tol);
    let convex_edges = edges.par_iter().all(|(&(a, b), &(f, _))| {
        let Some(&(_, opp)) = edges.get(&(b, a)) else {
            return false; // open
        };
        let (n, d) = planes[f as usize];
        n.dot(verts[opp as usize]) - d <= tol
    });
    if !(behind && convex_edges) {
        return false;
    }
    // Van Oosterom and Strackee's solid angle of each triangle from the centre.
    let solid: f64 = corners
        .par_iter()
        .map(|c| {
            let [a, b, d] = c.map(|i| verts[i as usize] - centre);
            let (la, lb, ld) = (a.length(), b.length(), d.length());
            let num = a.dot(b.cross(d));
            let den = la * lb * ld + a.dot(b) * ld + a.dot(d) * lb + b.dot(d) * la;
            2.0 * num.atan2(den)
        })
        .sum();
    (solid - 4.0 * std::f64::consts::PI).abs() <= 1e-6 * 4.0 * std::f64::consts::PI
}

/// The most triangle-vertex pairs [`convex_outward`] tests (a 10 000-triangle ball has ~5·10^7).
const CONVEX_PAIRS: usize = 400_000_000;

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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::procedural::uv_sphere;

    fn sphere(outward: bool, radius: impl FnMut(glam::DVec3) -> f64) -> Vec<Triangle> {
        sphere_of(12, 24, outward, radius)
    }

    /// A uv sphere of `rings` x `segments` about (0.3, 1.2, -0.2), facing out or in.
    fn sphere_of(
        rings: usize,
        segments: usize,
        outward: bool,
        radius: impl FnMut(glam::DVec3) -> f64,
    ) -> Vec<Triangle> {
        let mesh = uv_sphere(rings, segments, radius);
        let c = Vec3::new(0.3, 1.2, -0.2);
        mesh.indices
            .iter()
            .map(|f| {
                let v = f.map(|i| c + mesh.positions[i as usize].as_vec3());
                if outward {
                    Triangle::new(v[0], v[1], v[2])
                } else {
                    Triangle::new(v[0], v[2], v[1])
                }
            })
            .collect()
    }

    /// The ball with a dent: its north pole pushed in.
    fn dented() -> Vec<Triangle> {
        let mut first = true;
        sphere(true, |_| {
            if std::mem::replace(&mut first, false) {
                0.3
            } else {
                0.35
            }
        })
    }

    #[test]
    fn convexity_needs_every_vertex_behind_every_emitting_plane() {
        let ball = sphere(true, |_| 0.35);
        // The sphere's triangles face out (their normals point away from its centre).
        let c = Vec3::new(0.3, 1.2, -0.2);
        assert!(ball.iter().all(|t| t.n.dot(t.v[0] - c) > 0.0));
        assert!(convex_outward(&ball));
        assert!(!convex_outward(&sphere(false, |_| 0.35)), "facing in");
        assert!(!convex_outward(&dented()), "dented");
        let bumpy = sphere(true, |d| 0.35 + 0.02 * (7.0 * d.x).sin());
        assert!(!convex_outward(&bumpy), "a bumpy ball is not convex");
        // A roof (ridge up, both halves facing up and out) is; a valley is not.
        let (a, b) = (Vec3::new(-1.0, 0.0, 0.0), Vec3::new(1.0, 0.0, 0.0));
        let (r0, r1) = (Vec3::new(0.0, 0.5, -1.0), Vec3::new(0.0, 0.5, 1.0));
        let roof = [Triangle::new(a, r1, r0), Triangle::new(b, r0, r1)];
        assert!(roof.iter().all(|t| t.n.y > 0.0));
        assert!(convex_outward(&roof));
        let (v0, v1) = (Vec3::new(0.0, -0.5, -1.0), Vec3::new(0.0, -0.5, 1.0));
        let valley = [Triangle::new(a, v1, v0), Triangle::new(b, v0, v1)];
        assert!(valley.iter().all(|t| t.n.y > 0.0));
        assert!(!convex_outward(&valley));
        assert!(!convex_outward(&[]));
    }

    fn tol_of(tris: &[Triangle]) -> f64 {
        let mag = tris
            .iter()
            .flat_map(|t| t.v)
            .fold(0.0f32, |m, v| m.max(v.abs().max_element())) as f64;
        gamma(4) as f64 * mag
    }

    #[test]
    fn the_local_test_agrees_with_the_pairwise_one_on_closed_surfaces() {
        let cases = [
            ("ball", sphere(true, |_| 0.35)),
            ("facing in", sphere(false, |_| 0.35)),
            ("dented", dented()),
            ("bumpy", sphere(true, |d| 0.35 + 0.02 * (7.0 * d.x).sin())),
            (
                "egg",
                sphere(true, |d| 0.35 * (1.0 + 0.3 * d.y.max(0.0).powi(2))),
            ),
        ];
        for (name, tris) in cases {
            assert_eq!(
                convex_closed(&tris, tol_of(&tris)),
                convex_outward(&tris),
                "{name}"
            );
        }
        // Open: the pairwise test takes a convex cap, the local one refuses it.
        let cap: Vec<Triangle> = sphere(true, |_| 0.35)
            .into_iter()
            .filter(|t| t.n.y > 0.5)
            .collect();
        assert!(convex_outward(&cap) && !convex_closed(&cap, tol_of(&cap)));
        // Two copies of the ball: every edge meets three or four triangles' worth of windings.
        let twice: Vec<Triangle> = [sphere(true, |_| 0.35), sphere(true, |_| 0.35)].concat();
        assert!(!convex_closed(&twice, tol_of(&twice)));
    }

    #[test]
    fn a_ball_beyond_the_pairwise_limit_is_convex() {
        let ball = sphere_of(130, 260, true, |_| 0.35);
        assert!(ball.len() * ball.len() / 2 > CONVEX_PAIRS, "{}", ball.len());
        assert!(convex_outward(&ball));
        let bumpy = sphere_of(130, 260, true, |d| 0.35 + 0.01 * (9.0 * d.z).sin());
        assert!(!convex_outward(&bumpy));
    }
}
