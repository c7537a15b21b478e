//! Robust spawning of secondary rays without a fixed epsilon (pbrt-v4 §6.8.6): a hit point is
//! reconstructed from barycentrics with a conservative error bound, then pushed along the
//! geometric normal just past that bound and rounded away from the surface. The offset scales
//! with the coordinates' magnitude, so it works the same for millimetre and kilometre scenes.

use glam::Vec3;

/// `gamma(n) = n u / (1 - n u)`, with `u` the unit roundoff of `f32` (pbrt's error-bound constant).
#[inline(always)]
pub const fn gamma(n: i32) -> f32 {
    let u = f32::EPSILON * 0.5;
    (n as f32 * u) / (1.0 - n as f32 * u)
}

/// The next representable float above `x`.
#[inline]
pub fn next_float_up(x: f32) -> f32 {
    x.next_up()
}

/// The next representable float below `x`.
#[inline]
pub fn next_float_down(x: f32) -> f32 {
    x.next_down()
}

/// Bound on the absolute error of the point `b0 v0 + b1 v1 + b2 v2` computed in `f32`.
#[inline]
pub fn point_error(v: &[Vec3; 3], b0: f32, b1: f32, b2: f32) -> Vec3 {
    ((v[0] * b0).abs() + (v[1] * b1).abs() + (v[2] * b2).abs()) * gamma(7)
}

/// Moves `p` (with error bound `err`) off its surface with unit normal `n`, to the side of
/// direction `w`, far enough that a ray leaving from the result toward `w` cannot hit the surface.
#[inline]
pub fn offset_ray_origin(p: Vec3, err: Vec3, n: Vec3, w: Vec3) -> Vec3 {
    let d = n.abs().dot(err);
    let mut offset = n * d;
    if w.dot(n) < 0.0 {
        offset = -offset;
    }
    let mut po = p + offset;
    for i in 0..3 {
        if offset[i] > 0.0 {
            po[i] = next_float_up(po[i]);
        } else if offset[i] < 0.0 {
            po[i] = next_float_down(po[i]);
        }
    }
    po
}
