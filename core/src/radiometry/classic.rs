//! The classic model's fully lit light term, the area average of `max(0, n.w)` over a light:
//! 16-point Gauss rules in `f32` (vectorised) where the integrand is smooth, the closed form in
//! f64 otherwise (and for the exact integrator's visible regions).

use super::clip::clip_to_half_space;
use super::quadrature;
use crate::geometry::{ShadingPoint, Triangle};
use glam::{DVec3, Vec3};

/// The classic model's fully-lit value (area average of `max(0, n.w)` over the light triangle):
/// where the whole triangle is above the horizon the integrand is smooth and a 16-point Gauss
/// product rule is accurate to about 1e-6 unless the light is very close, in which case (and
/// for a triangle the horizon cuts) the closed form takes over.
pub fn unoccluded_classic_fast(sp: &ShadingPoint, tri: &Triangle) -> f32 {
    let r = tri.v.map(|v| v - sp.p);
    let near = r.iter().map(|v| v.length()).fold(f32::INFINITY, f32::min);
    let size = (r[1] - r[0])
        .length()
        .max((r[2] - r[0]).length())
        .max((r[2] - r[1]).length());
    if r.iter().all(|v| sp.n.dot(*v) > 0.0) && size < near {
        classic_mean_gauss16(r, sp.n)
    } else {
        unoccluded_classic(sp.p, sp.n, tri) as f32
    }
}

/// The 4 x 4 collapsed Gauss product rule of [`quadrature::TriangleRule`] for the
/// mean of `n.y / |y|` over the triangle `r` (relative to the shading point), in f32: `n.y`
/// and `|y|^2` are expanded as polynomials in the rule's `(s, s t)` so the 16 evaluations are
/// a few multiply-adds and a square root each, which the compiler vectorises.
fn classic_mean_gauss16(r: [Vec3; 3], n: Vec3) -> f32 {
    use std::sync::OnceLock;
    static RULE: OnceLock<[[f32; 16]; 3]> = OnceLock::new();
    let [s, st, w] = RULE.get_or_init(|| {
        let rule = quadrature::TriangleRule::new(4);
        let mut out = [[0.0f32; 16]; 3];
        for (i, &(s, t, w)) in rule.points().iter().enumerate() {
            out[0][i] = s as f32;
            out[1][i] = (s * t) as f32;
            out[2][i] = w as f32;
        }
        out
    });
    // y = c + s ca + st ab, as TriangleRule::mean places its points.
    let (c, ca, ab) = (r[0], r[1] - r[0], r[2] - r[1]);
    weighted_sum_n_dot_y_over_len([s, st, w], c, ca, ab, n)
}

/// `sum_i w_i n.y_i / |y_i|` for the points `y_i = c + a_i e1 + b_i e2` of a 16-point rule
/// `[a, b, w]`: `n.y` and `|y|^2` expanded as polynomials in `(a, b)`, so each point is a few
/// multiply-adds and a square root, which the compiler vectorises.
#[inline]
fn weighted_sum_n_dot_y_over_len(
    [a, b, w]: [&[f32; 16]; 3],
    c: Vec3,
    e1: Vec3,
    e2: Vec3,
    n: Vec3,
) -> f32 {
    let (nc, n1, n2) = (n.dot(c), n.dot(e1), n.dot(e2));
    let (cc, c1, c2) = (c.dot(c), 2.0 * c.dot(e1), 2.0 * c.dot(e2));
    let (e11, e12, e22) = (e1.dot(e1), 2.0 * e1.dot(e2), e2.dot(e2));
    let mut acc = [0.0f32; 16];
    for i in 0..16 {
        let (a, b) = (a[i], b[i]);
        let ny = nc + a * n1 + b * n2;
        let yy = cc + a * c1 + b * c2 + a * a * e11 + a * b * e12 + b * b * e22;
        acc[i] = w[i] * ny / yy.sqrt();
    }
    acc.iter().sum()
}

/// The mean of `n.y / |y|` over the parallelogram `c + s e1 + t e2` (relative to the shading
/// point; `s, t` in [0, 1]) by the 4 x 4 Gauss-Legendre product rule, in f32, expanded as in
/// [`classic_mean_gauss16`].
pub fn classic_mean_parallelogram(c: Vec3, e1: Vec3, e2: Vec3, n: Vec3) -> f32 {
    use std::sync::OnceLock;
    static RULE: OnceLock<[[f32; 16]; 3]> = OnceLock::new();
    let [s, t, w] = RULE.get_or_init(|| {
        let g = quadrature::gauss_legendre(4);
        let mut out = [[0.0f32; 16]; 3];
        for (i, &(s, ws)) in g.iter().enumerate() {
            for (j, &(t, wt)) in g.iter().enumerate() {
                out[0][4 * i + j] = s as f32;
                out[1][4 * i + j] = t as f32;
                out[2][4 * i + j] = (ws * wt) as f32;
            }
        }
        out
    });
    weighted_sum_n_dot_y_over_len([s, t, w], c, e1, e2, n)
}

/// Subdivision threshold of the classic quadrature: triangle diameter over distance from the
/// shading point. With the 8 x 8 rule this keeps the classic integral's relative error below
/// 1e-9 (tested against a much finer rule).
pub const KAPPA: f64 = 1.0;

/// `integral of max(0, n.w) dA` over the polygon `ring` (relative to the shading point, in the
/// plane with unit normal `ln`, off that plane), for a ring on or above the point's horizon
/// (`n.y >= 0` on it, as clipped rings are): [`classic_ring_closed`].
pub fn classic_ring_integral(ring: &[DVec3], n: DVec3, ln: DVec3) -> f64 {
    classic_ring_closed(ring, n, ln).abs()
}

/// `integral of n.y / |y| dA` over the planar polygon `ring` (relative to the shading point; its
/// plane's unit normal `ln`), in closed form, signed by the ring's turn about `ln`. With `d` the
/// plane's height along `ln`, `q = d ln` the point's foot and `u = y - q`:
/// `n.y / |y| = d (n.ln) / |y| + n.u / |y|`. In the plane `u / |y|` is the gradient of `|y|`,
/// and `1 / |y|` the divergence of `u (|y| - |d|) / |u|^2`, so both integrals become sums over
/// the edges (outward normal `nu`, offset `t = nu.a` from the foot, arc length `sigma` from the
/// foot's projection, `m^2 = t^2 + d^2`):
/// - `integral over the edge of |y| = [sigma |y| + m^2 ln(sigma + |y|)] / 2`;
/// - `integral of 1/|y| dA = sum t [ln(sigma + |y|)] + |d| [atan2(sigma t (|d| - |y|),
///   t^2 |y| + sigma^2 |d|)]`, the second the difference `atan(sigma |d| / (t |y|)) -
///   atan(sigma / t)` in one `atan2`, defined at `t = 0`.
///
/// `sigma + |y|` for `sigma < 0` as `m^2 / (|y| - sigma)`, without cancellation; one `ln` and
/// one `atan2` per edge.
pub fn classic_ring_closed(ring: &[DVec3], n: DVec3, ln: DVec3) -> f64 {
    let k = ring.len();
    if k < 3 {
        return 0.0;
    }
    let d = ln.dot(ring[0]);
    let ad = d.abs();
    let (mut inv, mut grad) = (0.0f64, 0.0f64);
    for i in 0..k {
        let (a, b) = (ring[i], ring[(i + 1) % k]);
        let e = b - a;
        let len = e.length();
        if len == 0.0 {
            continue;
        }
        let eh = e / len;
        let nu = eh.cross(ln);
        let t = nu.dot(a);
        let (s1, s2) = (a.dot(eh), b.dot(eh));
        let (r1, r2) = (a.length(), b.length());
        let m2 = t * t + d * d;
        // m2 = 0 only with the point on the edge's line, in the plane: no such ring here.
        let arg = |s: f64, r: f64| if s >= 0.0 { s + r } else { m2 / (r - s) };
        let dlog = if m2 > 0.0 {
            (arg(s2, r2) / arg(s1, r1)).ln()
        } else {
            0.0
        };
        // Each angle atan2(y, x) lies in [-pi/2, pi/2] (x >= 0), so their difference is the
        // angle of (x1 x2 + y1 y2, x1 y2 - y1 x2), in one atan2.
        let (y1, x1) = (s1 * t * (ad - r1), t * t * r1 + s1 * s1 * ad);
        let (y2, x2) = (s2 * t * (ad - r2), t * t * r2 + s2 * s2 * ad);
        let dphi = (x1 * y2 - y1 * x2).atan2(x1 * x2 + y1 * y2);
        inv += t * dlog + ad * dphi;
        grad += n.dot(nu) * 0.5 * (s2 * r2 - s1 * r1 + m2 * dlog);
    }
    d * n.dot(ln) * inv + grad
}

/// The fully-lit classic value: the area average over `light` of `max(0, n.w)` seen from `p`
/// (occlusion ignored; 0 behind the emitting side), in closed form over the light clipped to the
/// horizon.
pub fn unoccluded_classic(p: Vec3, n: Vec3, light: &Triangle) -> f64 {
    let (p, nd) = (p.as_dvec3(), n.as_dvec3());
    let l = light.v.map(|v| v.as_dvec3() - p);
    let ln = (l[1] - l[0]).cross(l[2] - l[0]).normalize();
    let hp = -ln.dot(l[0]);
    if !(hp > 0.0 && hp.is_finite()) {
        return 0.0;
    }
    let area = 0.5 * (l[1] - l[0]).cross(l[2] - l[0]).length();
    let ring = clip_to_half_space(&l, nd);
    classic_ring_integral(&ring, nd, ln) / area
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::radiometry::quadrature::{TriangleRule, integrate_ring};
    use crate::sampling::Rng;

    /// `integral of max(0, n.w) dA` over the polygon `ring` (relative to the shading point; in
    /// the plane with unit normal `ln`), by the collapsed Gauss product rule on a signed fan of
    /// it, subdivided by [`KAPPA`]: the reference [`classic_ring_closed`] is tested against.
    fn classic_ring_quadrature(ring: &[DVec3], n: DVec3, ln: DVec3) -> f64 {
        let rule = TriangleRule::default_rule();
        let f = |y: DVec3| (n.dot(y) / y.length()).max(0.0);
        integrate_ring(rule, ring, ln, KAPPA, &f).abs()
    }

    /// The closed form equals the adaptive quadrature (relative error below 1e-9) on random
    /// triangles and quads, clipped to the horizons of random points and normals, near and far,
    /// seen from either side of the plane.
    #[test]
    fn the_closed_classic_integral_equals_the_quadrature() {
        let mut r = Rng::new(5);
        let mut v = |s: f64| {
            DVec3::new(r.uniform() as f64, r.uniform() as f64, r.uniform() as f64) * 2.0 * s
                - DVec3::splat(s)
        };
        let mut checked = 0;
        let mut worst = 0.0f64;
        for i in 0..3000 {
            let scale = [0.05, 1.0, 20.0][i % 3];
            let (c, e1, e2) = (v(1.0) + DVec3::new(0.0, 1.5, 0.0), v(scale), v(scale));
            let ln = e1.cross(e2).normalize();
            if !ln.is_finite() {
                continue;
            }
            let ring: Vec<DVec3> = if i % 2 == 0 {
                vec![c, c + e1, c + e2]
            } else {
                vec![c, c + e1, c + e1 + e2, c + e2]
            };
            let n = v(1.0).normalize();
            let ring = clip_to_half_space(&ring, n);
            if ring.len() < 3 || ln.dot(ring[0]).abs() < 1e-6 {
                continue;
            }
            let q = classic_ring_quadrature(&ring, n, ln);
            let f = classic_ring_integral(&ring, n, ln);
            let area: f64 = (1..ring.len() - 1)
                .map(|j| 0.5 * (ring[j] - ring[0]).cross(ring[j + 1] - ring[0]).length())
                .sum();
            // Relative to the integrand's scale over the area (the mean of n.w is at most 1).
            let err = (f - q).abs() / area;
            worst = worst.max(err);
            assert!(
                err <= 1e-9 || err <= 1e-9 * q / area,
                "{ring:?} {n}: {f} vs {q}"
            );
            checked += 1;
        }
        assert!(checked > 2000, "{checked}");
        assert!(worst < 1e-9, "{worst:e}");
    }

    /// The parallelogram rule of a fully lit flat light agrees with the closed form over its
    /// two triangles to 4e-6 relative wherever it is used (the whole light above the horizon,
    /// farther than its size), so the exact integrator takes it for such lit points.
    #[test]
    fn parallelogram_classic_lit_value_matches_the_closed_form() {
        let mut r = Rng::new(9);
        let mut used = 0;
        let mut worst = 0.0f64;
        for _ in 0..40_000 {
            let mut u = || Vec3::new(r.uniform(), r.uniform(), r.uniform()) * 2.0 - 1.0;
            let c = Vec3::new(0.0, 2.5, 0.0) + u();
            let s = 0.2 + 1.5 * u().x.abs();
            let (e1, e2) = (u() * s, u() * s);
            let n = (Vec3::Y + 0.7 * u()).normalize();
            let p = u() * 0.3;
            let verts = [c, c + e1, c + e1 + e2, c + e2];
            let (t1, t2) = (
                Triangle::new(verts[0], verts[1], verts[2]),
                Triangle::new(verts[0], verts[2], verts[3]),
            );
            let rel = verts.map(|v| v - p);
            let near = rel.iter().map(|v| v.length()).fold(f32::INFINITY, f32::min);
            let size = (e1 + e2).length().max((e1 - e2).length());
            // (The integrator never asks about a light seen from behind.)
            if rel.iter().any(|v| n.dot(*v) <= 0.0) || size >= near || t1.n.dot(rel[0]) >= 0.0 {
                continue;
            }
            used += 1;
            let fast = classic_mean_parallelogram(c - p, e1, e2, n) as f64;
            let (a1, a2) = (t1.area() as f64, t2.area() as f64);
            let exact = (unoccluded_classic(p, n, &t1) * a1 + unoccluded_classic(p, n, &t2) * a2)
                / (a1 + a2);
            worst = worst.max((fast - exact).abs() / exact);
            assert!(
                (fast - exact).abs() <= 4e-6 * exact,
                "fast {fast} vs exact {exact} for {verts:?} seen from {p} n {n}"
            );
        }
        assert!(used > 5000, "only {used} configurations took the fast path");
        println!("worst relative error {worst:e} over {used}");
    }

    /// The f32 16-point rule of the fully-lit classic case agrees with the adaptive f64
    /// quadrature wherever it is used (the whole light above the horizon, farther than its size).
    #[test]
    fn fast_classic_lit_value_matches_the_exact_quadrature() {
        let mut r = Rng::new(7);
        let mut fast_path = 0;
        for _ in 0..4000 {
            let mut u = || Vec3::new(r.uniform(), r.uniform(), r.uniform()) * 2.0 - 1.0;
            let c = Vec3::new(0.0, 2.5, 0.0) + u();
            let s = 0.2 + 1.5 * u().x.abs();
            let tri = Triangle::new(c + u() * s, c + u() * s, c + u() * s);
            let n = (Vec3::Y + 0.7 * u()).normalize();
            let sp = ShadingPoint {
                p: u() * 0.3,
                err: Vec3::ZERO,
                n,
            };
            let rel = tri.v.map(|v| v - sp.p);
            let near = rel.iter().map(|v| v.length()).fold(f32::INFINITY, f32::min);
            let size = (0..3)
                .map(|k| (tri.v[k] - tri.v[(k + 1) % 3]).length())
                .fold(0.0, f32::max);
            // (The integrator never asks about a light seen from behind.)
            if rel.iter().any(|v| n.dot(*v) <= 0.0) || size >= near || tri.n.dot(rel[0]) >= 0.0 {
                continue;
            }
            fast_path += 1;
            let fast = classic_mean_gauss16(rel, n) as f64;
            let exact = unoccluded_classic(sp.p, sp.n, &tri);
            assert!(
                (fast - exact).abs() <= 2e-4 * exact,
                "fast {fast} vs exact {exact} for {tri:?} seen from {sp:?}"
            );
        }
        assert!(
            fast_path > 500,
            "only {fast_path} configurations took the fast path"
        );
    }
}
