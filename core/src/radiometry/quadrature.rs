//! Quadrature on triangles and polygons for smooth integrands: a collapsed (Duffy / Stroud
//! conical) product of Gauss–Legendre rules, with a priori subdivision so that no triangle is
//! large compared with its distance from the integrand's singular point.
//!
//! The integrands used here (`n.w` and `cos cos / r^2` seen from a shading point) are analytic
//! except at the shading point itself; a triangle of diameter `D` at distance `d` from it is
//! integrated to about `(1 + 2 d / D)^(-2 order)` relative error, so keeping `D <= kappa d`
//! bounds the error without any a posteriori estimate (which would double the cost of the hot,
//! fully-lit case).

use glam::DVec3;
use std::sync::OnceLock;

/// Gauss–Legendre nodes and weights on [0, 1] (Newton iteration on the Legendre polynomial).
pub fn gauss_legendre(n: usize) -> Vec<(f64, f64)> {
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        // Chebyshev-like initial guess, then Newton on P_n.
        let mut x = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
        let mut dp = 1.0;
        for _ in 0..100 {
            let (mut p0, mut p1) = (1.0f64, x);
            for k in 2..=n {
                let p2 = ((2 * k - 1) as f64 * x * p1 - (k - 1) as f64 * p0) / k as f64;
                p0 = p1;
                p1 = p2;
            }
            let pn = if n == 0 { 1.0 } else { p1 };
            let pn1 = if n == 0 { 0.0 } else { p0 };
            dp = n as f64 * (x * pn - pn1) / (x * x - 1.0);
            let dx = pn / dp;
            x -= dx;
            if dx.abs() < 1e-16 {
                break;
            }
        }
        let w = 2.0 / ((1.0 - x * x) * dp * dp);
        out.push((0.5 * (1.0 - x), 0.5 * w));
    }
    out
}

/// A product rule on the reference triangle: points `(s, t)` and weights summing to 1, for
/// `c + s (a - c) + s t (b - a)` (the weight includes the Jacobian `s`).
#[derive(Clone, Debug)]
pub struct TriangleRule {
    points: Vec<(f64, f64, f64)>,
}

impl TriangleRule {
    /// The collapsed product of two `order`-point Gauss–Legendre rules (exact for polynomials
    /// of degree `2 order - 2` on the triangle).
    pub fn new(order: usize) -> TriangleRule {
        let g = gauss_legendre(order);
        let mut points = Vec::with_capacity(order * order);
        for &(s, ws) in &g {
            for &(t, wt) in &g {
                points.push((s, t, 2.0 * ws * wt * s));
            }
        }
        TriangleRule { points }
    }

    /// The points `(s, t)` and weights.
    pub fn points(&self) -> &[(f64, f64, f64)] {
        &self.points
    }

    /// The default rule (8 x 8 points).
    pub fn default_rule() -> &'static TriangleRule {
        static RULE: OnceLock<TriangleRule> = OnceLock::new();
        RULE.get_or_init(|| TriangleRule::new(8))
    }

    /// `sum w_i f(x_i)` over the triangle `(c, a, b)`: the mean of `f` (multiply by the area for
    /// the integral).
    #[inline]
    pub fn mean(&self, c: DVec3, a: DVec3, b: DVec3, f: &impl Fn(DVec3) -> f64) -> f64 {
        let (ca, ab) = (a - c, b - a);
        self.points
            .iter()
            .map(|&(s, t, w)| w * f(c + s * ca + (s * t) * ab))
            .sum()
    }
}

/// Integral of `f` over the triangle `(a, b, c)` (points relative to the singular point, the
/// origin), subdividing into four until every piece has diameter `<= kappa * distance`.
/// Returns the integral with the sign of `(b - a) x (c - a) . orient`.
pub fn integrate_triangle(
    rule: &TriangleRule,
    a: DVec3,
    b: DVec3,
    c: DVec3,
    orient: DVec3,
    kappa: f64,
    f: &impl Fn(DVec3) -> f64,
) -> f64 {
    fn rec(
        rule: &TriangleRule,
        a: DVec3,
        b: DVec3,
        c: DVec3,
        kappa: f64,
        depth: u32,
        f: &impl Fn(DVec3) -> f64,
    ) -> f64 {
        let diam = (b - a).length().max((c - b).length()).max((a - c).length());
        // A lower bound on the distance from the origin to the triangle: its centroid's distance
        // less the centroid's farthest vertex (cheap, never larger than the true distance).
        let g = (a + b + c) / 3.0;
        let rad = (a - g).length().max((b - g).length()).max((c - g).length());
        let dist = g.length() - rad;
        if depth >= 14 || diam <= kappa * dist {
            let area = 0.5 * (b - a).cross(c - a).length();
            return area * rule.mean(a, b, c, f);
        }
        let (ab, bc, ca) = ((a + b) * 0.5, (b + c) * 0.5, (c + a) * 0.5);
        rec(rule, a, ab, ca, kappa, depth + 1, f)
            + rec(rule, ab, b, bc, kappa, depth + 1, f)
            + rec(rule, ca, bc, c, kappa, depth + 1, f)
            + rec(rule, ab, bc, ca, kappa, depth + 1, f)
    }
    let s = (b - a).cross(c - a).dot(orient);
    if s == 0.0 {
        return 0.0;
    }
    s.signum() * rec(rule, a, b, c, kappa, 0, f)
}

/// Integral of `f` over a planar polygon (a closed ring, points relative to the singular point),
/// signed by the ring's orientation about `orient`: a fan of triangles from the first vertex,
/// each signed, so that any simple ring (convex or not) integrates correctly as long as `f` is
/// smooth on the ring's convex hull.
pub fn integrate_ring(
    rule: &TriangleRule,
    ring: &[DVec3],
    orient: DVec3,
    kappa: f64,
    f: &impl Fn(DVec3) -> f64,
) -> f64 {
    if ring.len() < 3 {
        return 0.0;
    }
    let c = ring[0];
    (1..ring.len() - 1)
        .map(|i| integrate_triangle(rule, c, ring[i], ring[i + 1], orient, kappa, f))
        .sum()
}
