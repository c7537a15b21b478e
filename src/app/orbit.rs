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
}
