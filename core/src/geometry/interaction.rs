//! A shading point: where a ray met a surface, with its rounding-error bound and the normal
//! facing the ray. It owns the spawning of secondary rays (pbrt-v4's `Interaction`): every ray
//! that leaves it starts at [`ShadingPoint::spawn`], so integrators never offset by hand.

use super::lanes::{Lane, V3, dot, map};
use super::{Triangle, gamma, offset_ray_origin};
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
        let v = [
            tri.v[0].to_array(),
            tri.v[1].to_array(),
            tri.v[2].to_array(),
        ];
        let (p, err, n) = shading_frame(&v, &tri.n.to_array(), &d.to_array(), b1, b2);
        ShadingPoint {
            p: Vec3::from(p),
            err: Vec3::from(err),
            n: Vec3::from(n),
        }
    }
    /// Origin for a ray leaving toward `w`.
    // Inlined: called right after `on`, whose scalar stores its wide loads would stall on.
    #[inline(always)]
    pub fn spawn(&self, w: Vec3) -> Vec3 {
        offset_ray_origin(self.p, self.err, self.n, w)
    }
}

/// [`ShadingPoint::on`] over [`Lane`]s, for one hit or eight: the point at barycentrics
/// `(b1, b2)` of the triangle with vertices `v` and unit normal `tn` hit along `d`, its
/// rounding-error bound ([`super::point_error`]) and the normal facing against `d`.
#[inline(always)]
pub fn shading_frame<L: Lane>(
    v: &[V3<L>; 3],
    tn: &V3<L>,
    d: &V3<L>,
    b1: L,
    b2: L,
) -> (V3<L>, V3<L>, V3<L>) {
    let b0 = L::splat(1.0) - b1 - b2;
    let flip = dot(tn, d).gt(L::splat(0.0));
    let n = map(tn, |x| L::select(flip, x.neg(), x));
    // Spelled out, not `[0, 1, 2].map(..)`: array `map` is a call LLVM may leave out of line,
    // and then the scalar stores of its result stall the wide loads that read it back.
    let pa = |a: usize| v[0][a] * b0 + v[1][a] * b1 + v[2][a] * b2;
    let p = [pa(0), pa(1), pa(2)];
    let g7 = L::splat(gamma(7));
    let ea = |a: usize| ((v[0][a] * b0).abs() + (v[1][a] * b1).abs() + (v[2][a] * b2).abs()) * g7;
    let err = [ea(0), ea(1), ea(2)];
    (p, err, n)
}
