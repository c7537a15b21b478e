use super::{Intersector, scalar_lanes};
use crate::geometry::ray8::scalar_lanes8;
use crate::geometry::simd::{F4, F8};
use crate::geometry::{
    Hit4, Hit8, PacketTris, Ray, Ray8, Tri4, Tri4Plane, TriHit, Triangle, gamma,
};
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

/// Per-packet shear data: the axis permutation, if every ray of the packet has the same one,
/// and each ray's shear.
#[derive(Clone, Copy, Debug)]
pub struct Shear8 {
    k: Option<[usize; 3]>,
    s: [F8; 3],
}

/// The axis permutation of a ray with direction `d`: `kz` its dominant axis.
#[inline(always)]
fn axes(d: Vec3) -> [usize; 3] {
    let a = d.abs();
    let kz = if a.x > a.y && a.x > a.z {
        0
    } else if a.y > a.z {
        1
    } else {
        2
    };
    let kx = (kz + 1) % 3;
    [kx, (kx + 1) % 3, kz]
}

impl Intersector for WatertightIntersector {
    type Prepared = Shear;
    const NAME: &'static str = "watertight";
    const WATERTIGHT: bool = true;

    #[inline(always)]
    fn prepare(ray: &Ray) -> Shear {
        let [kx, ky, kz] = axes(ray.d);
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

    type Prepared8 = Shear8;

    #[inline(always)]
    fn prepare8(rays: &Ray8) -> Shear8 {
        // `axes` in lanes: which lanes have x, or else y, as the dominant axis.
        let a = rays.d.map(F8::abs);
        let x = (a[0].gt(a[1]) & a[0].gt(a[2])).bits();
        let y = !x & a[1].gt(a[2]).bits();
        let k = axes(rays.rays[0].d);
        let dominant = [x, y, !(x | y)][k[2]] & rays.lanes;
        let same = dominant == rays.lanes;
        let [kx, ky, kz] = k;
        let d = rays.d;
        Shear8 {
            k: same.then_some(k),
            s: [-d[kx] / d[kz], -d[ky] / d[kz], F8::splat(1.0) / d[kz]],
        }
    }

    /// The scalar method across eight rays with one axis permutation, operation for
    /// operation, so every lane equals [`Self::intersect`] for its ray; lanes with an edge
    /// function of exactly zero, and packets whose rays' permutations differ, take the scalar
    /// path.
    #[inline(always)]
    fn intersect8(tri: &Triangle, rays: &Ray8, sh: &Shear8, t_max: F8, lanes: u32) -> Hit8 {
        let Some([kx, ky, kz]) = sh.k else {
            return scalar_lanes8::<Self>(tri, rays, t_max, lanes, Hit8::none());
        };
        let zero = F8::splat(0.0);
        let [sx, sy, sz] = sh.s;
        let o = rays.o;
        // p_j = v_j - o per axis, as the scalar `tri.v[j] - ray.o`.
        let p = tri.v.map(|v| {
            let v = v.to_array();
            [0, 1, 2].map(|a| F8::splat(v[a]) - o[a])
        });
        let sheared = |q: &[F8; 3]| (q[kx] + sx * q[kz], q[ky] + sy * q[kz]);
        let (p0x, p0y) = sheared(&p[0]);
        let (p1x, p1y) = sheared(&p[1]);
        let (p2x, p2y) = sheared(&p[2]);
        let e0 = p1x * p2y - p1y * p2x;
        let e1 = p2x * p0y - p2y * p0x;
        let e2 = p0x * p1y - p0y * p1x;
        let on_edge = (e0.eq(zero) | e1.eq(zero) | e2.eq(zero)).bits() & lanes;
        let outside =
            (e0.lt(zero) | e1.lt(zero) | e2.lt(zero)) & (e0.gt(zero) | e1.gt(zero) | e2.gt(zero));
        let det = e0 + e1 + e2;
        let mut ok = !(outside | det.eq(zero) | !det.abs().lt(F8::splat(f32::INFINITY)));
        let mut hits = Hit8::none();
        if ok.bits() & lanes & !on_edge != 0 {
            let t_scaled = e0 * (p[0][kz] * sz) + e1 * (p[1][kz] * sz) + e2 * (p[2][kz] * sz);
            let tmd = t_max * det;
            let neg = det.lt(zero) & (t_scaled.ge(zero) | t_scaled.lt(tmd));
            let pos = det.gt(zero) & (t_scaled.le(zero) | t_scaled.gt(tmd));
            ok = ok & !(neg | pos);
            let inv_det = F8::splat(1.0) / det;
            let t = t_scaled * inv_det;
            ok = ok & t.lt(t_max);
            // The scalar's plane-distance test, term for term.
            let n = tri.n.to_array().map(F8::splat);
            let na = tri.n.abs().to_array().map(F8::splat);
            let dot = |a: &[F8; 3], b: &[F8; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
            let denom = dot(&n, &rays.d);
            let dev = |v: Vec3| {
                let e = v - tri.v[0];
                tri.n.dot(e).abs() + gamma(4) * tri.n.abs().dot(e.abs())
            };
            let dev = F8::splat(dev(tri.v[1]).max(dev(tri.v[2])));
            let to_v0 = &p[0];
            let t_plane = dot(&n, to_v0) / denom;
            let t_err = (F8::splat(gamma(4)) * dot(&na, &to_v0.map(F8::abs)) + dev)
                * F8::splat(1.0 + gamma(3))
                / denom.abs();
            ok = ok & t_plane.gt(t_err) & (t_plane + t_err).lt(t_max);
            hits = Hit8 {
                mask: ok.bits() & lanes & !on_edge,
                t,
                b1: e1 * inv_det,
                b2: e2 * inv_det,
            };
        }
        if on_edge != 0 {
            hits = scalar_lanes8::<Self>(tri, rays, t_max, on_edge, hits);
        }
        hits
    }

    /// The scalar method on four lanes at once, operation for operation (same order, no fused
    /// multiply-add), so every lane equals [`Self::intersect`]; lanes with an edge function of
    /// exactly zero take the scalar path and its double-precision re-evaluation.
    #[inline(always)]
    fn intersect4(
        tris: PacketTris<'_>,
        p: &Tri4,
        _plane: Option<&Tri4Plane>,
        ray: &Ray,
        sh: &Shear,
        t_max: f32,
    ) -> Hit4 {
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

            // The scalar's plane-distance test (see `intersect`), term for term and in the same
            // operation order, so packet and scalar results stay bit-identical.
            let dot = |a: [F4; 3], b: [F4; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
            let d4 = ray.d.to_array().map(F4::splat);
            let o4 = ray.o.to_array().map(F4::splat);
            let g4 = F4::splat(gamma(4));
            let denom = dot(p.n, d4);
            let dev = |j: usize| {
                let e = [0, 1, 2].map(|a| p.v[j][a] - p.v[0][a]);
                dot(p.n, e).abs() + g4 * dot(p.n_abs, e.map(|x| x.abs()))
            };
            let to_v0 = [0, 1, 2].map(|a| p.v[0][a] - o4[a]);
            let t_plane = dot(p.n, to_v0) / denom;
            let t_err = (g4 * dot(p.n_abs, to_v0.map(|x| x.abs())) + dev(1).max(dev(2)))
                * F4::splat(1.0 + gamma(3))
                / denom.abs();
            ok = ok & t_plane.gt(t_err) & (t_plane + t_err).lt(F4::splat(t_max));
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
        if t.is_nan() || t >= t_max {
            return None;
        }

        // Is the hit clearly in front of the origin? pbrt-v4's bound on the error of the sheared
        // `t` (§6.8.7) grows with the triangle's projected extent over its projected area, so on
        // slivers it rejects real hits closer than ~aspect x eps x size (a wall 1e-4 x scale away
        // goes missing) while still letting some self-hits through. Decide instead, as the projected
        // intersector does, from the plane distance `(d - n.o) / n.d` against a conservative
        // bound of its own rounding error plus the vertices' distance from the stored plane
        // (`penumbra stress` measures both; see the README's "Numerical robustness").
        // Measured from a vertex, so the bound stays small when the ray starts far from the
        // local origin but near the triangle; the other two vertices' distances from the plane
        // (n, v0), with their own rounding, widen it.
        let denom = tri.n.dot(ray.d);
        let na = tri.n.abs();
        let dev = |v: Vec3| {
            let e = v - tri.v[0];
            tri.n.dot(e).abs() + gamma(4) * na.dot(e.abs())
        };
        let to_v0 = tri.v[0] - ray.o;
        let t_plane = tri.n.dot(to_v0) / denom;
        let t_err = (gamma(4) * na.dot(to_v0.abs()) + dev(tri.v[1]).max(dev(tri.v[2])))
            * (1.0 + gamma(3))
            / denom.abs();
        // The far end too, with the same bound: a hit within the error of `t_max` may be the
        // surface a shadow segment ends on (grazing, `t_plane` is only known to `t_err`), and a
        // closest-hit query loses nothing by keeping the hit it already has there.
        if !(t_plane > t_err && t_plane + t_err < t_max) {
            return None;
        }
        Some(TriHit {
            t,
            b1: e1 * inv_det,
            b2: e2 * inv_det,
        })
    }
}
