//! Robust spawning of secondary rays without a fixed epsilon (pbrt-v4 §6.8.6): a hit point is
//! reconstructed from barycentrics with a conservative error bound, then pushed along the
//! geometric normal just past that bound and rounded away from the surface. The offset scales
//! with the coordinates' magnitude, so it works the same for millimetre and kilometre scenes.

use super::lanes::{Lane, V3, dot, map, zip};
use super::simd::F4;
use super::{Ray, SHADOW_T_MAX};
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
#[inline(always)]
pub fn point_error(v: &[Vec3; 3], b0: f32, b1: f32, b2: f32) -> Vec3 {
    ((v[0] * b0).abs() + (v[1] * b1).abs() + (v[2] * b2).abs()) * gamma(7)
}

/// Moves `p` (with error bound `err`) off its surface with unit normal `n`, to the side of
/// direction `w`, far enough that a ray leaving from the result toward `w` cannot hit the surface.
// Inlined: a call passes the freshly computed point, bound and normal through memory, and the
// callee's wide loads of the caller's scalar stores stall (no store forwarding).
#[inline(always)]
pub fn offset_ray_origin(p: Vec3, err: Vec3, n: Vec3, w: Vec3) -> Vec3 {
    let (po, offset) = offset_point(&p.to_array(), &err.to_array(), &n.to_array(), &w.to_array());
    round_away(Vec3::from(po), Vec3::from(offset))
}

/// [`offset_ray_origin`] over [`Lane`]s, for one point or eight (the same bits).
#[inline(always)]
pub fn offset_ray_origin_lanes<L: Lane>(p: &V3<L>, err: &V3<L>, n: &V3<L>, w: &V3<L>) -> V3<L> {
    let (po, offset) = offset_point(p, err, n, w);
    zip(&po, &offset, |p, o| p.next_along(o))
}

/// [`offset_ray_origin`] before its last step: the moved point and the offset, the one
/// definition for one point and for eight.
#[inline(always)]
fn offset_point<L: Lane>(p: &V3<L>, err: &V3<L>, n: &V3<L>, w: &V3<L>) -> (V3<L>, V3<L>) {
    let d = dot(&map(n, L::abs), err);
    let offset = map(n, |x| x * d);
    let flip = dot(w, n).lt(L::splat(0.0));
    let offset = map(&offset, |x| L::select(flip, x.neg(), x));
    (zip(p, &offset, |p, o| p + o), offset)
}

/// `po` (a point just moved by `offset`) rounded one float further along `offset` on each axis
/// it moved: the last step of [`offset_ray_origin`], its three axes in one SSE register (the
/// offset's signs are coin tosses for incoherent rays, and one point's scalar steps are three
/// chains of compares).
#[inline(always)]
pub fn round_away(po: Vec3, offset: Vec3) -> Vec3 {
    let pad = |v: Vec3| F4::from_array([v.x, v.y, v.z, 0.0]);
    let r = pad(po).next_along(pad(offset)).to_array();
    Vec3::new(r[0], r[1], r[2])
}

/// A shadow segment from `o`, a point already spawned off its surface to the side of that
/// surface's unit normal `n_o`, to the point `y` (error bound `err_y`) of a surface with unit
/// normal `n_y`: the ray and its `t_max`, or `None` if the offset segment does not clearly leave
/// the one plane and approach the other (one end lies within the other surface's error band:
/// the cosine there is at most ~(error bound / length), and the sample adds nothing, as one
/// below the horizon).
///
/// As pbrt-v4's `SpawnRayTo`, the far end is pushed off its surface toward `o`, not toward the
/// unoffset point: near a shared edge the origin's offset can carry it across the target's
/// plane, and the segment then really crosses the target. Two checks make both ends safe:
/// the segment must leave `o`'s plane and approach `y`'s plane by more than the rounding of
/// `d = yo - o` and of the dot products (`gamma(5) |d|_1` bounds `gamma(5) |n|.|d|`; the normals
/// are exact to f32), so neither surface lies between the ends; and `t_max` stops short of
/// `yo` by the rounding of `d` seen along `n_y` (`gamma(2) |d|_1 / |n_y.d|`: a relative margin
/// alone is too small at grazing angles). The intersectors reject the rest: hits within their
/// own `t` error of either end.
#[inline]
pub fn spawn_ray_to(o: Vec3, n_o: Vec3, y: Vec3, err_y: Vec3, n_y: Vec3) -> Option<(Ray, f32)> {
    let to_o = o - y;
    let yo = offset_ray_origin(y, err_y, n_y, to_o);
    let d = yo - o;
    let ad = d.abs();
    let l1 = ad.x + ad.y + ad.z;
    let leave = n_o.dot(d);
    // `yo` was pushed to the side of `o`: the segment must arrive from there.
    let arrive = if to_o.dot(n_y) < 0.0 { 1.0 } else { -1.0 } * n_y.dot(d);
    if !(leave > gamma(5) * l1 && arrive > gamma(5) * l1) {
        return None;
    }
    // Unless grazing, SHADOW_T_MAX's 16 eps already exceeds gamma(2) |d|_1 / |n_y.d|: this
    // spares most segments a division.
    let t_max = if arrive * 8.0 >= l1 {
        SHADOW_T_MAX
    } else {
        SHADOW_T_MAX - gamma(2) * l1 / arrive
    };
    Some((Ray::new(o, d), t_max))
}
