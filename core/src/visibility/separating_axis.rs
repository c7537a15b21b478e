//! A separating-axis test between the convex hull of a few points and a triangle.

use glam::DVec3;

/// Whether the convex hull of `points` may meet the triangle `tri` (false only when a
/// separating plane leaves a gap of more than `tol` between them). The separating axis test,
/// with a superset of the axes it needs: the normal of every triple of points (among them the
/// hull's faces), the triangle's normal, and every pair of points' direction crossed with every
/// edge of the triangle (among them the hull's edges). Any axis with a gap proves the two
/// disjoint; if none of the superset has one, neither has any of the hull's own, so they meet.
/// Brute force (`O(points^3)`), meant for a few points.
pub fn hull_may_meet(points: &[DVec3], tri: &[DVec3; 3], tol: f64) -> bool {
    let separates = |axis: DVec3| {
        let len = axis.length();
        if !(len > 0.0 && len.is_finite()) {
            return false;
        }
        let a = axis / len;
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for p in points {
            let d = a.dot(*p);
            lo = lo.min(d);
            hi = hi.max(d);
        }
        let (mut tlo, mut thi) = (f64::INFINITY, f64::NEG_INFINITY);
        for v in tri {
            let d = a.dot(*v);
            tlo = tlo.min(d);
            thi = thi.max(d);
        }
        tlo > hi + tol || lo > thi + tol
    };
    if separates((tri[1] - tri[0]).cross(tri[2] - tri[0])) {
        return false;
    }
    let edges = [tri[1] - tri[0], tri[2] - tri[1], tri[0] - tri[2]];
    let k = points.len();
    for i in 0..k {
        for j in i + 1..k {
            let d = points[j] - points[i];
            if edges.iter().any(|e| separates(d.cross(*e))) {
                return false;
            }
            for l in j + 1..k {
                if separates(d.cross(points[l] - points[i])) {
                    return false;
                }
            }
        }
    }
    true
}

/// A conservative box test against the convex hull of a few points: the hull's interval on
/// each of the three coordinate axes and on the normal of every triple of its points (among
/// them its faces). [`HullAxes::may_meet_box`] is false only when one of these axes separates
/// the box from the hull by more than the tolerance; the edge-cross axes are left out, so a
/// disjoint box may still pass (which only costs a finer test later).
pub struct HullAxes {
    axes: Vec<(DVec3, f64, f64)>,
    tol: f64,
}

impl HullAxes {
    /// The axes of the hull of `points`, with gap tolerance `tol`.
    pub fn new(points: &[DVec3], tol: f64) -> HullAxes {
        let mut axes = Vec::new();
        let mut push = |a: DVec3| {
            let len = a.length();
            if !(len > 0.0 && len.is_finite()) {
                return;
            }
            let a = a / len;
            let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
            for p in points {
                let d = a.dot(*p);
                lo = lo.min(d);
                hi = hi.max(d);
            }
            axes.push((a, lo, hi));
        };
        push(DVec3::X);
        push(DVec3::Y);
        push(DVec3::Z);
        let k = points.len();
        for i in 0..k {
            for j in i + 1..k {
                for l in j + 1..k {
                    push((points[j] - points[i]).cross(points[l] - points[i]));
                }
            }
        }
        HullAxes { axes, tol }
    }

    /// Whether the box `lo..hi` may meet the hull.
    pub fn may_meet_box(&self, lo: DVec3, hi: DVec3) -> bool {
        let (c, h) = ((lo + hi) * 0.5, (hi - lo) * 0.5);
        self.axes.iter().all(|(a, alo, ahi)| {
            let (m, r) = (a.dot(c), a.abs().dot(h));
            m - r <= ahi + self.tol && m + r >= alo - self.tol
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampling::Rng;
    use crate::test_support::segment_hits;

    /// A box is called disjoint from a hull only when it is: random boxes against random
    /// hulls, with a random point of the box inside the hull (by construction) never culled,
    /// and boxes moved past the hull along an axis always culled.
    #[test]
    fn hull_axes_never_cull_a_box_that_meets() {
        let mut r = Rng::new(5);
        let u3 = |r: &mut Rng| {
            DVec3::new(r.uniform() as f64, r.uniform() as f64, r.uniform() as f64) * 2.0 - 1.0
        };
        let mut culled = 0;
        for _ in 0..3000 {
            let pts: Vec<DVec3> = (0..5).map(|_| u3(&mut r)).collect();
            let axes = HullAxes::new(&pts, 1e-12);
            // A point of the hull, and a box around it: they meet.
            let w: Vec<f64> = (0..5).map(|_| r.uniform() as f64 + 1e-3).collect();
            let sum: f64 = w.iter().sum();
            let q = pts.iter().zip(&w).map(|(p, w)| *p * *w).sum::<DVec3>() / sum;
            let (a, b) = (u3(&mut r).abs() * 0.3, u3(&mut r).abs() * 0.3);
            assert!(axes.may_meet_box(q - a, q + b));
            // Past the hull along x: disjoint, and culled.
            let top = pts.iter().map(|p| p.x).fold(f64::MIN, f64::max);
            let lo = DVec3::new(top + 0.01, -5.0, -5.0);
            assert!(!axes.may_meet_box(lo, lo + DVec3::splat(1.0)));
            // Random boxes: count the culled ones (the test's reach).
            let c = u3(&mut r) * 2.0;
            culled += !axes.may_meet_box(c - a, c + b) as usize;
        }
        assert!(culled > 300, "{culled}");
    }

    /// `hull_may_meet` against independent facts on random configurations: a triangle moved
    /// past the hull's support along a random direction (disjoint by construction) is always
    /// found disjoint; where it answers "disjoint", no segment between random points of the
    /// hull crosses the triangle (what skipping relies on); a triangle through the hull's
    /// centroid always meets it.
    #[test]
    fn hull_may_meet_is_exact_on_random_configurations() {
        let mut r = Rng::new(77);
        let u3 = |r: &mut Rng| {
            DVec3::new(r.uniform() as f64, r.uniform() as f64, r.uniform() as f64) * 2.0 - 1.0
        };
        let (mut disjoint_seen, mut meet_seen) = (0, 0);
        for it in 0..3000 {
            let k = 4 + it % 6;
            let pts: Vec<DVec3> = (0..k).map(|_| u3(&mut r)).collect();
            let c = pts.iter().copied().sum::<DVec3>() / k as f64;
            // Through the centroid: meets.
            let (e1, e2) = (u3(&mut r), u3(&mut r));
            let through = [c - e1 - e2, c + 2.0 * e1 - e2, c - e1 + 2.0 * e2];
            assert!(hull_may_meet(&pts, &through, 1e-9), "centroid case {it}");
            // Beyond the support along `a` by a real gap: disjoint.
            let a = u3(&mut r).normalize();
            let top = pts.iter().map(|p| a.dot(*p)).fold(f64::MIN, f64::max);
            let gap = 1e-3 + r.uniform() as f64;
            let base = c + a * (top - a.dot(c) + gap);
            let (f1, f2) = (u3(&mut r), u3(&mut r));
            let (f1, f2) = (f1 - a * a.dot(f1), f2 - a * a.dot(f2));
            let beyond = [base, base + f1 * 3.0, base + f2 * 3.0];
            assert!(!hull_may_meet(&pts, &beyond, 1e-9), "separated case {it}");
            // Random triangles: "disjoint" answers survive brute force.
            let t = [u3(&mut r), u3(&mut r), u3(&mut r)];
            if hull_may_meet(&pts, &t, 1e-9) {
                meet_seen += 1;
                continue;
            }
            disjoint_seen += 1;
            for _ in 0..200 {
                let mut seg = [DVec3::ZERO; 2];
                for q in &mut seg {
                    let w: Vec<f64> = (0..k).map(|_| r.uniform() as f64 + 1e-6).collect();
                    let sum: f64 = w.iter().sum();
                    *q = pts.iter().zip(&w).map(|(p, w)| *p * *w).sum::<DVec3>() / sum;
                }
                assert!(
                    !segment_hits(seg[0], seg[1], &t),
                    "case {it}: a segment hits"
                );
            }
        }
        assert!(
            disjoint_seen > 300 && meet_seen > 300,
            "{disjoint_seen} / {meet_seen}"
        );
    }
}
