//! Helpers shared by the tests of several modules: independent reference computations and
//! scenes built in code.

use glam::DVec3;

/// Brute-force check for tests: does the segment `a`-`b` meet triangle `t` (f64
/// Moller-Trumbore, independent of the renderer's intersectors)?
pub fn segment_hits(a: DVec3, b: DVec3, t: &[DVec3; 3]) -> bool {
    let d = b - a;
    let (e1, e2) = (t[1] - t[0], t[2] - t[0]);
    let p = d.cross(e2);
    let det = e1.dot(p);
    if det.abs() < 1e-300 {
        return false;
    }
    let s = a - t[0];
    let u = s.dot(p) / det;
    let q = s.cross(e1);
    let v = d.dot(q) / det;
    let w = e2.dot(q) / det;
    u >= 0.0 && v >= 0.0 && u + v <= 1.0 && (0.0..=1.0).contains(&w)
}

pub use crate::scene::procedural::box_triangles;
