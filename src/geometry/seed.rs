use super::{Intersector, Ray, TriHit, Triangle, gamma};

/// The seed's intersector: intersect the triangle's plane, then drop the dominant axis of the
/// normal and test the projected point against each edge with 2D cross products (same sign on all
/// three edges means inside). Simple and fast, but not watertight: the rounded hit point can fall
/// outside both triangles sharing an edge.
#[derive(Clone, Copy, Debug, Default)]
pub struct SeedIntersector;

#[inline(always)]
fn cross2(ax: f32, ay: f32, bx: f32, by: f32) -> f32 {
    ax * by - ay * bx
}

impl Intersector for SeedIntersector {
    type Prepared = ();
    const NAME: &'static str = "seed";

    #[inline(always)]
    fn prepare(_ray: &Ray) {}

    #[inline(always)]
    fn intersect(tri: &Triangle, ray: &Ray, _pre: &(), t_max: f32) -> Option<TriHit> {
        let denom = tri.n.dot(ray.d);
        if denom == 0.0 || !denom.is_finite() {
            return None; // parallel to the plane
        }
        let no = tri.n.dot(ray.o);
        let t = (tri.plane_d - no) / denom;
        // t must exceed a conservative bound of its own rounding error (the numerator is a
        // difference of two dot products), so a ray leaving a surface cannot re-hit it.
        let t_err = (gamma(5) * (tri.plane_d.abs() + tri.n.abs().dot(ray.o.abs()) + no.abs())
            + tri.plane_err)
            / denom.abs();
        if !(t > t_err && t < t_max) {
            return None;
        }
        let p = (ray.o + ray.d * t).to_array();
        let [a, b] = tri.proj;
        let (a, b) = (a as usize, b as usize);
        let (px, py) = (p[a], p[b]);
        let [v0, v1, v2] = tri.v.map(|v| v.to_array());
        let c0 = cross2(v1[a] - v0[a], v1[b] - v0[b], px - v0[a], py - v0[b]);
        let c1 = cross2(v2[a] - v1[a], v2[b] - v1[b], px - v1[a], py - v1[b]);
        let c2 = cross2(v0[a] - v2[a], v0[b] - v2[b], px - v2[a], py - v2[b]);
        let inside = (c0 >= 0.0 && c1 >= 0.0 && c2 >= 0.0) || (c0 <= 0.0 && c1 <= 0.0 && c2 <= 0.0);
        if !inside {
            return None;
        }
        let sum = c0 + c1 + c2;
        if sum == 0.0 {
            return None;
        }
        // c0 is proportional to the weight of v2, c2 to that of v1.
        Some(TriHit {
            t,
            b1: c2 / sum,
            b2: c0 / sum,
        })
    }
}
