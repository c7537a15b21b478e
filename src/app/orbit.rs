//! Orbit / pan / dolly of the scene camera around its look-at point.

use glam::DVec3;
use penumbra_core::scene::Camera;

/// Orbits the eye around `look_at` by `yaw` (about the up axis) and `pitch` (radians), keeping
/// the pitch away from the poles so the view never flips over `up`.
pub fn orbit(cam: &mut Camera, yaw: f64, pitch: f64) {
    let up = cam.up.normalize();
    let off = cam.eye - cam.look_at;
    let r = off.length();
    if r <= 0.0 || !r.is_finite() {
        return;
    }
    let d = off / r;
    // Current elevation angle above the plane orthogonal to `up`.
    let elev = d.dot(up).clamp(-1.0, 1.0).asin();
    let new_elev = (elev + pitch).clamp(-1.45, 1.45);
    let flat = d - up * d.dot(up);
    let flat = if flat.length_squared() > 1e-12 {
        flat.normalize()
    } else {
        up.any_orthonormal_vector()
    };
    let rot = glam::DQuat::from_axis_angle(up, yaw);
    let flat = rot * flat;
    let dir = flat * new_elev.cos() + up * new_elev.sin();
    cam.eye = cam.look_at + dir * r;
}

/// Moves eye and look-at together in the view plane; `dx`, `dy` are fractions of the image
/// height (so the point under the cursor follows it, at the look-at distance).
pub fn pan(cam: &mut Camera, dx: f64, dy: f64) {
    let f = cam.look_at - cam.eye;
    let dist = f.length();
    let f = f / dist;
    let right = f.cross(cam.up).normalize();
    let up = right.cross(f);
    let h = 2.0 * dist * (cam.vfov_deg.to_radians() * 0.5).tan();
    let m: DVec3 = (-right * dx + up * dy) * h;
    if m.is_finite() {
        cam.eye += m;
        cam.look_at += m;
    }
}

/// Moves the eye toward (positive `amount`) or away from the look-at point; the distance scales
/// by `exp(-amount)` and never reaches zero.
pub fn dolly(cam: &mut Camera, amount: f64) {
    let off = cam.eye - cam.look_at;
    let r = off.length();
    let nr = (r * (-amount).exp()).max(1e-3);
    if nr.is_finite() && r > 0.0 {
        cam.eye = cam.look_at + off * (nr / r);
    }
}

/// Frames the points (a scene's vertices): the look-at at the centre of their bounding box,
/// the eye back along the current view direction so that the bounding sphere fills about 80 %
/// of the image height. False (camera untouched) without finite points.
pub fn frame(cam: &mut Camera, points: impl Iterator<Item = DVec3>) -> bool {
    let (mut lo, mut hi) = (DVec3::INFINITY, DVec3::NEG_INFINITY);
    for p in points.filter(|p| p.is_finite()) {
        (lo, hi) = (lo.min(p), hi.max(p));
    }
    if lo.x > hi.x {
        return false;
    }
    let centre = (lo + hi) * 0.5;
    let radius = ((hi - lo).length() * 0.5).max(1e-6);
    let dir = (cam.eye - cam.look_at).try_normalize().unwrap_or(DVec3::Z);
    let half = (cam.vfov_deg.to_radians() * 0.5).clamp(1e-3, 1.5);
    let distance = radius / (0.8 * half.sin());
    cam.look_at = centre;
    cam.eye = centre + dir * distance;
    true
}

#[cfg(test)]
mod tests {
    use super::*;
    use penumbra_core::scene::seed_scene;

    #[test]
    fn orbit_keeps_distance_and_dolly_scales_it() {
        let mut c = seed_scene().camera;
        let r0 = (c.eye - c.look_at).length();
        orbit(&mut c, 0.7, 0.3);
        assert!(((c.eye - c.look_at).length() - r0).abs() < 1e-9);
        dolly(&mut c, 2f64.ln());
        assert!(((c.eye - c.look_at).length() - r0 / 2.0).abs() < 1e-9);
        let before = c.clone();
        pan(&mut c, 0.1, 0.0);
        assert!(((c.eye - c.look_at) - (before.eye - before.look_at)).length() < 1e-9);
        assert!((c.eye - before.eye).length() > 0.0);
    }

    /// Framing puts the look-at at the bounds' centre, keeps the view direction, and the
    /// bounding sphere's silhouette (half-angle asin(r / d)) spans 80 % of the field of view.
    #[test]
    fn frame_fits_the_bounding_sphere_along_the_view_direction() {
        let mut c = seed_scene().camera;
        let dir0 = (c.eye - c.look_at).normalize();
        let pts = [DVec3::new(-1.0, 2.0, 3.0), DVec3::new(5.0, 4.0, -1.0)];
        assert!(frame(&mut c, pts.into_iter()));
        assert!((c.look_at - DVec3::new(2.0, 3.0, 1.0)).length() < 1e-12);
        assert!(((c.eye - c.look_at).normalize() - dir0).length() < 1e-12);
        let r = (pts[1] - pts[0]).length() * 0.5;
        let d = (c.eye - c.look_at).length();
        let half = (c.vfov_deg.to_radians() * 0.5).sin();
        assert!(((r / d) - 0.8 * half).abs() < 1e-12);
        let before = c.clone();
        assert!(!frame(&mut c, std::iter::empty()));
        assert_eq!(c, before);
    }
}
