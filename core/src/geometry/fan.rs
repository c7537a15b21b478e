//! Many shadow segments from one origin against a few triangles.
//!
//! Every shadow ray of a shading point starts at the same spawned origin `o`. Seen from `o`, a
//! triangle with vertices `a_i = v_i - o` blocks the direction `d` where `d` lies in the cone
//! spanned by the `a_i` (the three edge planes through `o`, `e_i . d >= 0` with `e_0 = a_1 x
//! a_2`, ...) and the hit `t = det / (e_0 + e_1 + e_2) . d` (with `det = a_0 . e_0`, since `d =
//! sum (e_i . d / det) a_i`) is below the segment's end. The edge planes and `det` are computed
//! once per origin and triangle, so each segment costs three dot products per triangle, in
//! vector lanes across the segments, instead of a full ray/triangle test.
//!
//! **Watertight.** Each edge value `e_i . d` is compared with minus its rounding-error bound
//! (`gamma(10) |a_p|_1 |a_q|_1 |d|_1`, covering the rounding of the differences, the cross
//! product and the dot product), so a direction the exact cone of a triangle contains (edges and
//! vertices included) always passes its test: a segment toward a closed mesh from inside never
//! slips through it, at a shared edge or a shared vertex (the test
//! `fan_is_watertight_on_a_closed_perturbed_sphere` aims segments at both). The price is that
//! each triangle is widened by that bound, about 1e-6 of its distance from the origin.
//!
//! **Near the origin.** A triangle whose plane passes within the rounding error of `det` of the
//! origin is left out (like pbrt's rejection of hits with `t` below its error bound): it could
//! only be met at `t ~ 0`, which is the surface the segment leaves.
//!
//! **Far end.** `t < t_max` is decided on the rounded `det` and edge values, without an error
//! bound, so the renderer uses the fan only where nothing lies near a segment's end: shadow
//! rays to an isolated light (`accel::Occluders::isolated`).

use super::{Triangle, gamma};
use glam::Vec3;

/// Shadow segments from one origin, `o + t d` for `t` in (0, `t_max`), stored as a structure of
/// arrays so that [`Fan::occlude`] runs in vector lanes across them.
#[derive(Clone, Debug, Default)]
pub struct Segments {
    /// Direction x components.
    pub x: Vec<f32>,
    /// Direction y components.
    pub y: Vec<f32>,
    /// Direction z components.
    pub z: Vec<f32>,
    /// Segment ends (parameter along `d`).
    pub t_max: Vec<f32>,
}

impl Segments {
    /// Removes every segment.
    pub fn clear(&mut self) {
        self.x.clear();
        self.y.clear();
        self.z.clear();
        self.t_max.clear();
    }
    /// Adds the segment along `d` up to `t_max`.
    #[inline]
    pub fn push(&mut self, d: Vec3, t_max: f32) {
        self.x.push(d.x);
        self.y.push(d.y);
        self.z.push(d.z);
        self.t_max.push(t_max);
    }
    /// Makes room for `n` segments (their values unspecified) and returns their direction
    /// components and ends, to be filled in place.
    pub fn lanes_mut(&mut self, n: usize) -> (&mut [f32], &mut [f32], &mut [f32], &mut [f32]) {
        for v in [&mut self.x, &mut self.y, &mut self.z, &mut self.t_max] {
            v.resize(n, 0.0);
        }
        (&mut self.x, &mut self.y, &mut self.z, &mut self.t_max)
    }

    /// Number of segments.
    pub fn len(&self) -> usize {
        self.x.len()
    }
    /// Whether there is no segment.
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }
}

/// One triangle seen from the origin: edge planes oriented so that `det > 0`, and the error
/// bounds of their values per unit `|d|_1`.
#[derive(Clone, Copy, Debug)]
struct Facet {
    e: [Vec3; 3],
    k: [f32; 3],
    det: f32,
}

/// Triangles seen from one origin ([module docs](self)).
#[derive(Clone, Debug, Default)]
pub struct Fan {
    o: Vec3,
    facets: Vec<Facet>,
    /// Per segment of the current [`Fan::occlude`]: `|d|_1`, which scales the error bounds.
    l1: Vec<f32>,
}

impl Fan {
    /// Starts a fan at origin `o`, with no triangle.
    pub fn reset(&mut self, o: Vec3) {
        self.o = o;
        self.facets.clear();
    }

    /// Number of triangles kept (those whose plane is clear of the origin).
    pub fn len(&self) -> usize {
        self.facets.len()
    }

    /// Whether no triangle was kept.
    pub fn is_empty(&self) -> bool {
        self.facets.is_empty()
    }

    /// Adds a triangle, unless its plane passes within rounding error of the origin.
    pub fn push(&mut self, tri: &Triangle) {
        let a = tri.v.map(|v| v - self.o);
        let e = [a[1].cross(a[2]), a[2].cross(a[0]), a[0].cross(a[1])];
        let det = a[0].dot(e[0]);
        // Rounding of the differences (one ulp each) and of the triple product's six terms.
        let l1 = |v: Vec3| v.abs().element_sum();
        let err = gamma(8) * l1(a[0]) * l1(a[1]) * l1(a[2]);
        if det.is_nan() || det.abs() <= err {
            return;
        }
        // Oriented so that inside the cone every edge value is >= 0 (up to its bound).
        let (e, det) = if det > 0.0 {
            (e, det)
        } else {
            (e.map(|x| -x), -det)
        };
        let k = [
            gamma(10) * l1(a[1]) * l1(a[2]),
            gamma(10) * l1(a[2]) * l1(a[0]),
            gamma(10) * l1(a[0]) * l1(a[1]),
        ];
        self.facets.push(Facet { e, k, det });
    }

    /// Whether a kept triangle blocks the segment `o + t d`, `t` in (0, `t_max`).
    pub fn blocks(&self, d: Vec3, t_max: f32) -> bool {
        let l1 = d.abs().element_sum();
        self.facets
            .iter()
            .any(|f| facet_blocks(f, d.x, d.y, d.z, l1, t_max))
    }

    /// Sets `blocked[j]` where a kept triangle blocks segment `j` (and leaves the others).
    pub fn occlude(&mut self, s: &Segments, blocked: &mut [bool]) {
        let n = s.len();
        let (x, y, z, tm) = (&s.x[..n], &s.y[..n], &s.z[..n], &s.t_max[..n]);
        self.l1.clear();
        self.l1
            .extend((0..n).map(|j| x[j].abs() + y[j].abs() + z[j].abs()));
        let l1 = &self.l1[..n];
        let blocked = &mut blocked[..n];
        for f in &self.facets {
            for j in 0..n {
                blocked[j] |= facet_blocks(f, x[j], y[j], z[j], l1[j], tm[j]);
            }
        }
    }
}

/// Branch-free, so that [`Fan::occlude`]'s inner loop vectorizes.
#[inline(always)]
fn facet_blocks(f: &Facet, x: f32, y: f32, z: f32, l1: f32, t_max: f32) -> bool {
    let m0 = f.e[0].x * x + f.e[0].y * y + f.e[0].z * z;
    let m1 = f.e[1].x * x + f.e[1].y * y + f.e[1].z * z;
    let m2 = f.e[2].x * x + f.e[2].y * y + f.e[2].z * z;
    // Inside the (widened) cone, and t = det / (m0 + m1 + m2) < t_max.
    let inside = (m0 + f.k[0] * l1 >= 0.0) & (m1 + f.k[1] * l1 >= 0.0) & (m2 + f.k[2] * l1 >= 0.0);
    inside & (f.det < t_max * (m0 + m1 + m2))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{Intersector, Ray, WatertightIntersector, offset_ray_origin};
    use rand_core::{RngCore, SeedableRng};
    use rand_pcg::Pcg32;

    fn uniform(r: &mut Pcg32) -> f32 {
        (r.next_u32() >> 8) as f32 * (1.0 / (1u32 << 24) as f32)
    }

    fn point(r: &mut Pcg32, s: f32) -> Vec3 {
        Vec3::new(uniform(r), uniform(r), uniform(r)) * (2.0 * s) - Vec3::splat(s)
    }

    /// Exact (f64, with margins) answer, or `None` where the segment passes within `tol` of the
    /// triangle's boundary or its ends lie within `tol` of its plane.
    fn exact(tri: &Triangle, o: Vec3, d: Vec3, t_max: f32, tol: f64) -> Option<bool> {
        let v = tri.v.map(|p| p.as_dvec3());
        let (o, d) = (o.as_dvec3(), d.as_dvec3());
        let n = (v[1] - v[0]).cross(v[2] - v[0]);
        let nd = n.dot(d);
        if nd == 0.0 {
            return Some(false);
        }
        let t = n.dot(v[0] - o) / nd;
        if (t * d.length()).abs() < tol || ((t - t_max as f64) * d.length()).abs() < tol {
            return None;
        }
        if t <= 0.0 || t >= t_max as f64 {
            return Some(false);
        }
        let p = o + d * t;
        // Signed distances to the edges, in the plane.
        let nn = n / n.length();
        let mut inside = true;
        for i in 0..3 {
            let (a, b) = (v[i], v[(i + 1) % 3]);
            let dist = (b - a).cross(p - a).dot(nn) / (b - a).length();
            if dist.abs() < tol {
                return None;
            }
            inside &= dist > 0.0;
        }
        Some(inside)
    }

    fn random_triangle(r: &mut Pcg32) -> Option<Triangle> {
        let v = [point(r, 2.0), point(r, 2.0), point(r, 2.0)];
        let n = (v[1] - v[0]).as_dvec3().cross((v[2] - v[0]).as_dvec3());
        (n.length() > 1e-3).then(|| Triangle::new(v[0], v[1], v[2]))
    }

    #[test]
    #[allow(clippy::needless_range_loop)] // j indexes five arrays
    fn fan_agrees_with_exact_arithmetic_and_the_watertight_intersector() {
        let mut r = Pcg32::seed_from_u64(7);
        let (mut checked, mut hits) = (0, 0);
        for _ in 0..400 {
            let o = point(&mut r, 1.0);
            let tris: Vec<Triangle> = (0..6).filter_map(|_| random_triangle(&mut r)).collect();
            let mut fan = Fan::default();
            fan.reset(o);
            for t in &tris {
                fan.push(t);
            }
            let mut segs = Segments::default();
            for _ in 0..40 {
                let d = point(&mut r, 3.0);
                let t_max = if r.next_u32() % 2 == 0 { 1.0 } else { 0.3 };
                segs.push(d, t_max);
            }
            let mut blocked = vec![false; segs.len()];
            fan.occlude(&segs, &mut blocked);
            for j in 0..segs.len() {
                let d = Vec3::new(segs.x[j], segs.y[j], segs.z[j]);
                let t_max = segs.t_max[j];
                assert_eq!(blocked[j], fan.blocks(d, t_max), "batched vs scalar");
                let each: Vec<Option<bool>> =
                    tris.iter().map(|t| exact(t, o, d, t_max, 1e-4)).collect();
                if each.iter().any(|e| e.is_none()) {
                    continue;
                }
                let truth = each.contains(&Some(true));
                assert_eq!(blocked[j], truth, "fan vs exact: o {o} d {d} t_max {t_max}");
                let ray = Ray::new(o, d);
                let pre = WatertightIntersector::prepare(&ray);
                let wt = tris
                    .iter()
                    .any(|t| WatertightIntersector::intersect(t, &ray, &pre, t_max).is_some());
                assert_eq!(blocked[j], wt, "fan vs watertight");
                checked += 1;
                hits += truth as usize;
            }
        }
        assert!(
            checked > 10_000 && hits > 1000,
            "{checked} checked, {hits} hits"
        );
    }

    /// pbrt-v4's `TEST(Triangle, Watertight)` for the fan: from points inside a closed,
    /// perturbed, tessellated sphere, segments aimed at its shared vertices and edge midpoints
    /// (and random ones) must all be blocked.
    #[test]
    fn fan_is_watertight_on_a_closed_perturbed_sphere() {
        let mut r = Pcg32::seed_from_u64(11);
        // A pole stays at radius 1; every other vertex is pushed by up to 5 %.
        let mesh = crate::scene::procedural::uv_sphere(24, 48, |d| {
            if d.y.abs() == 1.0 {
                1.0
            } else {
                1.0 + 0.1 * (uniform(&mut r) as f64 - 0.5)
            }
        });
        let tris: Vec<Triangle> = mesh
            .triangles()
            .map(|t| {
                let v = t.map(|p| p.as_vec3());
                Triangle::new(v[0], v[1], v[2])
            })
            .collect();
        let mut aims = 0;
        for _ in 0..20 {
            let o = point(&mut r, 0.3);
            let mut fan = Fan::default();
            fan.reset(o);
            for t in &tris {
                fan.push(t);
            }
            assert_eq!(fan.len(), tris.len());
            let mut segs = Segments::default();
            for t in &tris {
                for i in 0..3 {
                    segs.push(t.v[i] - o, 4.0);
                    segs.push((t.v[i] + t.v[(i + 1) % 3]) * 0.5 - o, 4.0);
                }
            }
            for _ in 0..2000 {
                segs.push(point(&mut r, 1.0).normalize_or(Vec3::X) * 3.0, 1.0);
            }
            let mut blocked = vec![false; segs.len()];
            fan.occlude(&segs, &mut blocked);
            let leaks = blocked.iter().filter(|b| !**b).count();
            assert_eq!(
                leaks,
                0,
                "{leaks} of {} segments leaked from {o}",
                segs.len()
            );
            aims += segs.len();
        }
        assert!(aims > 100_000);
    }

    /// A segment leaving a triangle from its spawned origin is never blocked by the triangle
    /// itself, however close to its plane the origin was pushed.
    #[test]
    fn fan_skips_the_surface_the_segments_leave() {
        let mut r = Pcg32::seed_from_u64(13);
        for _ in 0..2000 {
            let Some(tri) = random_triangle(&mut r) else {
                continue;
            };
            let (b1, b2) = (uniform(&mut r) * 0.5, uniform(&mut r) * 0.5);
            let p = tri.point(b1, b2);
            let err = crate::geometry::point_error(&tri.v, 1.0 - b1 - b2, b1, b2);
            let o = offset_ray_origin(p, err, tri.n, tri.n);
            let mut fan = Fan::default();
            fan.reset(o);
            fan.push(&tri);
            for _ in 0..50 {
                let d = point(&mut r, 1.0);
                let d = if d.dot(tri.n) < 0.0 { -d } else { d };
                assert!(!fan.blocks(d, 1.0), "self-blocked: {tri:?} from {o}");
            }
        }
    }
}
