use super::simd::F4;
use super::{Hit4, Intersector, Ray, Tri4, TriHit, Triangle, gamma, scalar_lanes};
use glam::Vec3;

/// Woop, Benthin & Wald, "Watertight Ray/Triangle Intersection" (JCGT 2013), as in pbrt-v4:
/// the ray is sheared to +z so edge tests become 2D edge functions that agree exactly on shared
/// edges; a zero edge function is re-evaluated in double precision; the hit `t` must exceed a
/// conservative bound of its own rounding error.
#[derive(Clone, Copy, Debug, Default)]
pub struct WatertightIntersector;

/// Per-ray shear data.
#[derive(Clone, Copy, Debug)]
pub struct Shear {
    k: [usize; 3],
    s: Vec3,
    /// The packet kernel's copies: origin permuted to (kx, ky, kz) and the shear, splatted.
    o4: [F4; 3],
    s4: [F4; 3],
}

impl Intersector for WatertightIntersector {
    type Prepared = Shear;
    const NAME: &'static str = "watertight";

    #[inline(always)]
    fn prepare(ray: &Ray) -> Shear {
        let a = ray.d.abs();
        let kz = if a.x > a.y && a.x > a.z {
            0
        } else if a.y > a.z {
            1
        } else {
            2
        };
        let kx = (kz + 1) % 3;
        let ky = (kx + 1) % 3;
        let d = ray.d.to_array();
        let dz = d[kz];
        let s = Vec3::new(-d[kx] / dz, -d[ky] / dz, 1.0 / dz);
        let o = ray.o.to_array();
        Shear {
            k: [kx, ky, kz],
            s,
            o4: [kx, ky, kz].map(|k| F4::splat(o[k])),
            s4: s.to_array().map(F4::splat),
        }
    }

    /// The scalar method on four lanes at once, operation for operation (same order, no fused
    /// multiply-add), so every lane equals [`Self::intersect`]; lanes with an edge function of
    /// exactly zero take the scalar path and its double-precision re-evaluation.
    #[inline(always)]
    fn intersect4(tris: &[Triangle; 4], p: &Tri4, ray: &Ray, sh: &Shear, t_max: f32) -> Hit4 {
        let [kx, ky, kz] = sh.k;
        let [ox, oy, oz] = sh.o4;
        let [sx, sy, sz] = sh.s4;
        let zero = F4::splat(0.0);
        let rel = |v: &[F4; 3]| {
            let z = v[kz] - oz;
            (v[kx] - ox + sx * z, v[ky] - oy + sy * z, z)
        };
        let (p0x, p0y, p0z) = rel(&p.v[0]);
        let (p1x, p1y, p1z) = rel(&p.v[1]);
        let (p2x, p2y, p2z) = rel(&p.v[2]);
        let e0 = p1x * p2y - p1y * p2x;
        let e1 = p2x * p0y - p2y * p0x;
        let e2 = p0x * p1y - p0y * p1x;
        let on_edge = (e0.eq(zero) | e1.eq(zero) | e2.eq(zero)).bits();
        let outside =
            (e0.lt(zero) | e1.lt(zero) | e2.lt(zero)) & (e0.gt(zero) | e1.gt(zero) | e2.gt(zero));
        let det = e0 + e1 + e2;
        let inf = F4::splat(f32::INFINITY);
        let mut ok = !(outside | det.eq(zero) | !det.abs().lt(inf));
        let mut hits = Hit4 {
            mask: 0,
            t: zero,
            b1: zero,
            b2: zero,
        };
        if ok.bits() & !on_edge != 0 {
            let (p0z, p1z, p2z) = (p0z * sz, p1z * sz, p2z * sz);
            let t_scaled = e0 * p0z + e1 * p1z + e2 * p2z;
            let tmd = F4::splat(t_max) * det;
            let neg = det.lt(zero) & (t_scaled.ge(zero) | t_scaled.lt(tmd));
            let pos = det.gt(zero) & (t_scaled.le(zero) | t_scaled.gt(tmd));
            ok = ok & !(neg | pos);
            let inv_det = F4::splat(1.0) / det;
            let t = t_scaled * inv_det;
            ok = ok & t.lt(F4::splat(t_max));

            // The scalar bound on the rounding error of t, term for term.
            let max_zt = p0z.abs().max(p1z.abs()).max(p2z.abs());
            let delta_z = F4::splat(gamma(3)) * max_zt;
            let max_xt = p0x.abs().max(p1x.abs()).max(p2x.abs());
            let max_yt = p0y.abs().max(p1y.abs()).max(p2y.abs());
            let g5 = F4::splat(gamma(5));
            let delta_x = g5 * (max_xt + max_zt);
            let delta_y = g5 * (max_yt + max_zt);
            let delta_e = F4::splat(2.0)
                * (F4::splat(gamma(2)) * max_xt * max_yt + delta_y * max_xt + delta_x * max_yt);
            let max_e = e0.abs().max(e1.abs()).max(e2.abs());
            let delta_t = F4::splat(3.0)
                * (F4::splat(gamma(3)) * max_e * max_zt + delta_e * max_zt + delta_z * max_e)
                * inv_det.abs();
            ok = ok & !t.le(delta_t);
            hits = Hit4 {
                mask: ok.bits() & !on_edge,
                t,
                b1: e1 * inv_det,
                b2: e2 * inv_det,
            };
        }
        if on_edge != 0 {
            hits = scalar_lanes::<Self>(tris, ray, sh, t_max, on_edge, hits);
        }
        hits
    }

    #[inline(always)]
    fn intersect(tri: &Triangle, ray: &Ray, sh: &Shear, t_max: f32) -> Option<TriHit> {
        let [kx, ky, kz] = sh.k;
        let p0 = (tri.v[0] - ray.o).to_array();
        let p1 = (tri.v[1] - ray.o).to_array();
        let p2 = (tri.v[2] - ray.o).to_array();
        let (p0z, p1z, p2z) = (p0[kz], p1[kz], p2[kz]);
        let p0x = p0[kx] + sh.s.x * p0z;
        let p0y = p0[ky] + sh.s.y * p0z;
        let p1x = p1[kx] + sh.s.x * p1z;
        let p1y = p1[ky] + sh.s.y * p1z;
        let p2x = p2[kx] + sh.s.x * p2z;
        let p2y = p2[ky] + sh.s.y * p2z;

        let mut e0 = p1x * p2y - p1y * p2x;
        let mut e1 = p2x * p0y - p2y * p0x;
        let mut e2 = p0x * p1y - p0y * p1x;
        if e0 == 0.0 || e1 == 0.0 || e2 == 0.0 {
            // Exactly on an edge in single precision: decide in double precision.
            let d = |ax: f32, by: f32, ay: f32, bx: f32| {
                (ax as f64 * by as f64 - ay as f64 * bx as f64) as f32
            };
            e0 = d(p1x, p2y, p1y, p2x);
            e1 = d(p2x, p0y, p2y, p0x);
            e2 = d(p0x, p1y, p0y, p1x);
        }
        if (e0 < 0.0 || e1 < 0.0 || e2 < 0.0) && (e0 > 0.0 || e1 > 0.0 || e2 > 0.0) {
            return None;
        }
        let det = e0 + e1 + e2;
        if det == 0.0 || !det.is_finite() {
            return None;
        }
        let (p0z, p1z, p2z) = (p0z * sh.s.z, p1z * sh.s.z, p2z * sh.s.z);
        let t_scaled = e0 * p0z + e1 * p1z + e2 * p2z;
        if det < 0.0 && (t_scaled >= 0.0 || t_scaled < t_max * det) {
            return None;
        }
        if det > 0.0 && (t_scaled <= 0.0 || t_scaled > t_max * det) {
            return None;
        }
        let inv_det = 1.0 / det;
        let t = t_scaled * inv_det;
        // Written negated so that a NaN t is rejected.
        #[allow(clippy::neg_cmp_op_on_partial_ord)]
        if !(t < t_max) {
            return None;
        }

        // Conservative bound on the rounding error of t (pbrt-v4 §6.8.7): t must be clearly > 0.
        let max_zt = p0z.abs().max(p1z.abs()).max(p2z.abs());
        let delta_z = gamma(3) * max_zt;
        let max_xt = p0x.abs().max(p1x.abs()).max(p2x.abs());
        let max_yt = p0y.abs().max(p1y.abs()).max(p2y.abs());
        let delta_x = gamma(5) * (max_xt + max_zt);
        let delta_y = gamma(5) * (max_yt + max_zt);
        let delta_e = 2.0 * (gamma(2) * max_xt * max_yt + delta_y * max_xt + delta_x * max_yt);
        let max_e = e0.abs().max(e1.abs()).max(e2.abs());
        let delta_t =
            3.0 * (gamma(3) * max_e * max_zt + delta_e * max_zt + delta_z * max_e) * inv_det.abs();
        if t <= delta_t {
            return None;
        }
        Some(TriHit {
            t,
            b1: e1 * inv_det,
            b2: e2 * inv_det,
        })
    }
}
