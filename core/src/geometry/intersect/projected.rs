use super::Intersector;
use crate::geometry::simd::{F4, F8};
use crate::geometry::{
    Hit4, Hit8, PacketTris, Ray, Ray8, Tri4, Tri4Plane, TriHit, Triangle, gamma,
};

/// The original program's (the seed's) intersector: intersect the triangle's plane, then drop the dominant axis of the
/// normal and test the projected point against each edge with 2D cross products (same sign on all
/// three edges means inside). Simple and fast, but not watertight: the rounded hit point can fall
/// outside both triangles sharing an edge.
#[derive(Clone, Copy, Debug, Default)]
pub struct ProjectedIntersector;

#[inline(always)]
fn cross2(ax: f32, ay: f32, bx: f32, by: f32) -> f32 {
    ax * by - ay * bx
}

impl Intersector for ProjectedIntersector {
    type Prepared = ();
    const NAME: &'static str = "projected";
    const WATERTIGHT: bool = false;
    const READS_PLANE: bool = true;

    #[inline(always)]
    fn prepare(_ray: &Ray) {}

    type Prepared8 = ();
    #[inline(always)]
    fn prepare8(_rays: &Ray8) {}

    #[inline(always)]
    fn intersect(tri: &Triangle, ray: &Ray, _pre: &(), t_max: f32) -> Option<TriHit> {
        let denom = tri.n.dot(ray.d);
        if denom == 0.0 || !denom.is_finite() {
            return None; // parallel to the plane
        }
        let no = tri.n.dot(ray.o);
        let t = (tri.plane_d - no) / denom;
        // t must exceed a conservative bound of its own rounding error (the numerator is a
        // difference of two dot products), so a ray leaving a surface cannot re-hit it; and lie
        // that far before t_max, so a shadow segment cannot hit the surface it ends on.
        let t_err = (gamma(5) * (tri.plane_d.abs() + tri.n.abs().dot(ray.o.abs()) + no.abs())
            + tri.plane_err)
            / denom.abs();
        if !(t > t_err && t + t_err < t_max) {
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

    /// The scalar method on four lanes at once, operation for operation (same order, no fused
    /// multiply-add), so every lane equals [`Self::intersect`].
    #[inline(always)]
    fn intersect4(
        _tris: PacketTris<'_>,
        packet: &Tri4,
        plane: Option<&Tri4Plane>,
        ray: &Ray,
        _pre: &(),
        t_max: f32,
    ) -> Hit4 {
        // READS_PLANE: the BVH always passes the planes to this intersector.
        let Some(p) = plane else {
            return Hit4 {
                mask: 0,
                t: F4::splat(0.0),
                b1: F4::splat(0.0),
                b2: F4::splat(0.0),
            };
        };
        let zero = F4::splat(0.0);
        let o = ray.o.to_array().map(F4::splat);
        let d = ray.d.to_array().map(F4::splat);
        let oa = ray.o.abs().to_array().map(F4::splat);
        let dot = |a: &[F4; 3], b: &[F4; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
        let denom = dot(&packet.n, &d);
        let mut ok = !(denom.eq(zero) | !denom.abs().lt(F4::splat(f32::INFINITY)));
        let no = dot(&packet.n, &o);
        let t = (p.plane_d - no) / denom;
        let t_err = (F4::splat(gamma(5)) * (p.plane_d.abs() + dot(&packet.n_abs, &oa) + no.abs())
            + p.plane_err)
            / denom.abs();
        ok = ok & t.gt(t_err) & (t + t_err).lt(F4::splat(t_max));
        let hit_pt = [0, 1, 2].map(|a| o[a] + d[a] * t);
        let [px, py, pz] = hit_pt;
        // Per lane, the two coordinates the triangle's projection keeps.
        let pa = p.drop_x.select(py, p.drop_y.select(pz, px));
        let pb = p.drop_x.select(pz, p.drop_y.select(px, py));
        let c = [0, 1, 2].map(|j| {
            let [ea, eb] = p.pe[j];
            let [va, vb] = p.pv[j];
            ea * (pb - vb) - eb * (pa - va)
        });
        let [c0, c1, c2] = c;
        let inside =
            (c0.ge(zero) & c1.ge(zero) & c2.ge(zero)) | (c0.le(zero) & c1.le(zero) & c2.le(zero));
        let sum = c0 + c1 + c2;
        ok = ok & inside & !sum.eq(zero);
        Hit4 {
            mask: ok.bits(),
            t,
            b1: c2 / sum,
            b2: c0 / sum,
        }
    }
    /// The scalar method across eight rays, operation for operation, so every lane equals
    /// [`Self::intersect`] for its ray.
    #[inline(always)]
    fn intersect8(tri: &Triangle, rays: &Ray8, _pre: &(), t_max: F8, lanes: u32) -> Hit8 {
        let zero = F8::splat(0.0);
        let [o, d] = [rays.o, rays.d];
        let n = tri.n.to_array().map(F8::splat);
        let na = tri.n.abs().to_array().map(F8::splat);
        let dot = |a: &[F8; 3], b: &[F8; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
        let denom = dot(&n, &d);
        let mut ok = !(denom.eq(zero) | !denom.abs().lt(F8::splat(f32::INFINITY)));
        let no = dot(&n, &o);
        let pd = F8::splat(tri.plane_d);
        let t = (pd - no) / denom;
        let t_err = (F8::splat(gamma(5)) * (pd.abs() + dot(&na, &o.map(F8::abs)) + no.abs())
            + F8::splat(tri.plane_err))
            / denom.abs();
        ok = ok & t.gt(t_err) & (t + t_err).lt(t_max);
        let [a, b] = tri.proj.map(|k| k as usize);
        let (pa, pb) = (o[a] + d[a] * t, o[b] + d[b] * t);
        let v = tri.v.map(|v| v.to_array());
        let c = [0, 1, 2].map(|j| {
            let (p, q) = (v[j], v[(j + 1) % 3]);
            let (ea, eb) = (F8::splat(q[a] - p[a]), F8::splat(q[b] - p[b]));
            ea * (pb - F8::splat(p[b])) - eb * (pa - F8::splat(p[a]))
        });
        let [c0, c1, c2] = c;
        let inside =
            (c0.ge(zero) & c1.ge(zero) & c2.ge(zero)) | (c0.le(zero) & c1.le(zero) & c2.le(zero));
        let sum = c0 + c1 + c2;
        ok = ok & inside & !sum.eq(zero);
        Hit8 {
            mask: ok.bits() & lanes,
            t,
            b1: c2 / sum,
            b2: c0 / sum,
        }
    }
}
