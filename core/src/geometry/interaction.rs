//! A shading point: where a ray met a surface, with its rounding-error bound and the normal
//! facing the ray. It owns the spawning of secondary rays (pbrt-v4's `Interaction`): every ray
//! that leaves it starts at [`ShadingPoint::spawn`], so integrators never offset by hand.

use super::{Triangle, offset_ray_origin, point_error};
use glam::Vec3;

/// A shading point: position with its rounding-error bound and the normal facing the ray.
#[derive(Clone, Copy, Debug)]
pub struct ShadingPoint {
    /// Position.
    pub p: Vec3,
    /// Error bound of `p`.
    pub err: Vec3,
    /// Unit geometric normal, flipped to face the incoming ray.
    pub n: Vec3,
}

impl ShadingPoint {
    /// The point of `tri` at barycentrics `(b1, b2)`, its normal facing against `d`.
    #[inline(always)]
    pub fn on(tri: &Triangle, b1: f32, b2: f32, d: Vec3) -> ShadingPoint {
        let b0 = 1.0 - b1 - b2;
        let n = if tri.n.dot(d) > 0.0 { -tri.n } else { tri.n };
        ShadingPoint {
            p: tri.point(b1, b2),
            err: point_error(&tri.v, b0, b1, b2),
            n,
        }
    }
    /// Origin for a ray leaving toward `w`.
    // Inlined: called right after `on`, whose scalar stores its wide loads would stall on.
    #[inline(always)]
    pub fn spawn(&self, w: Vec3) -> Vec3 {
        offset_ray_origin(self.p, self.err, self.n, w)
    }
}
