//! Clipping a polygon to a half-space.

use glam::DVec3;

/// Clips a polygon (relative coordinates) to `n . x >= 0` (Sutherland–Hodgman, one plane).
pub fn clip_to_half_space(poly: &[DVec3], n: DVec3) -> Vec<DVec3> {
    let mut out = Vec::with_capacity(poly.len() + 1);
    clip_to_half_space_into(poly, n, &mut out);
    out
}

/// [`clip_to_half_space`] into `out` (cleared first), for callers that reuse one buffer.
pub fn clip_to_half_space_into(poly: &[DVec3], n: DVec3, out: &mut Vec<DVec3>) {
    out.clear();
    for i in 0..poly.len() {
        let a = poly[i];
        let b = poly[(i + 1) % poly.len()];
        let (da, db) = (n.dot(a), n.dot(b));
        if da >= 0.0 {
            out.push(a);
        }
        if (da >= 0.0) != (db >= 0.0) {
            // From the edge's lower end (by coordinates), so that two polygons sharing the edge
            // (neighbouring faces, which run it opposite ways) cut it at the same bits: the
            // exact integrator's union then cancels their shared edges
            // (`integrator::exact::boundary_loops`).
            let (p, q, dp, dq) = if (a.x, a.y, a.z) <= (b.x, b.y, b.z) {
                (a, b, da, db)
            } else {
                (b, a, db, da)
            };
            let t = dp / (dp - dq);
            out.push(p + (q - p) * t);
        }
    }
}
