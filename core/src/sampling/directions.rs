//! Maps from the unit square to directions: Shirley's concentric disk, the cosine-weighted
//! hemisphere built on it (`integrator::gi`), and the cone of uniform solid angle.

use crate::geometry::simd::F8;
use glam::{Vec2, Vec3};
use std::f32::consts::FRAC_PI_4;

/// Shirley and Chiu's concentric map of `u` in [0, 1)^2 to the unit disk: area-preserving,
/// and it keeps a point set's stratification.
#[inline]
pub fn concentric_disk(u: Vec2) -> Vec2 {
    let (a, b) = (2.0 * u.x - 1.0, 2.0 * u.y - 1.0);
    // The concentric map's angle is `theta` (|theta| <= pi/4) from the x axis, or from the y
    // axis the other way: cosine and sine of `theta` by their Taylor series, whose error there
    // is below 4e-7 (exact enough for a direction, and no libm call).
    let (r, theta, x_axis) = if a == 0.0 && b == 0.0 {
        (0.0, 0.0, true)
    } else if a.abs() > b.abs() {
        (a, FRAC_PI_4 * (b / a), true)
    } else {
        (b, FRAC_PI_4 * (a / b), false)
    };
    // The series' divisions by constants as products with their reciprocals (a division is
    // not turned into one by the compiler, and each costs a dependent divide).
    let t2 = theta * theta;
    let sin =
        theta * (1.0 - t2 * (1.0 / 6.0) * (1.0 - t2 * (1.0 / 20.0) * (1.0 - t2 * (1.0 / 42.0))));
    let cos = 1.0
        - t2 * 0.5
            * (1.0 - t2 * (1.0 / 12.0) * (1.0 - t2 * (1.0 / 30.0) * (1.0 - t2 * (1.0 / 56.0))));
    if x_axis {
        Vec2::new(r * cos, r * sin)
    } else {
        Vec2::new(r * sin, r * cos)
    }
}

/// [`concentric_disk`] of eight points at once (the same operations lane by lane, so the same
/// bits): the points' x and y in, the disk's x and y out.
#[inline]
pub fn concentric_disk8(ux: F8, uy: F8) -> (F8, F8) {
    let (one, two) = (F8::splat(1.0), F8::splat(2.0));
    let (a, b) = (two * ux - one, two * uy - one);
    let x_axis = a.abs().gt(b.abs());
    let (r, num) = (x_axis.select(a, b), x_axis.select(b, a));
    // Both 0 only at the centre, where r = 0 makes the angle irrelevant.
    let den = r.eq(F8::splat(0.0)).select(one, r);
    let theta = F8::splat(FRAC_PI_4) * (num / den);
    let t2 = theta * theta;
    let c = |k: f32| F8::splat(k);
    let sin =
        theta * (one - t2 * c(1.0 / 6.0) * (one - t2 * c(1.0 / 20.0) * (one - t2 * c(1.0 / 42.0))));
    let cos = one
        - t2 * c(0.5)
            * (one - t2 * c(1.0 / 12.0) * (one - t2 * c(1.0 / 30.0) * (one - t2 * c(1.0 / 56.0))));
    (
        x_axis.select(r * cos, r * sin),
        x_axis.select(r * sin, r * cos),
    )
}

/// The directions within angle `theta_max` of a unit axis, uniform in solid angle (density
/// `1 / (2 pi one_minus_cos)`, `one_minus_cos` = `1 - cos(theta_max)` in (0, 2]).
#[derive(Clone, Copy, Debug)]
pub struct UniformCone {
    axis: Vec3,
    tx: Vec3,
    ty: Vec3,
    one_minus_cos: f32,
}

impl UniformCone {
    /// The cone about unit `axis`.
    pub fn new(axis: Vec3, one_minus_cos: f32) -> UniformCone {
        let (tx, ty) = axis.any_orthonormal_pair();
        UniformCone {
            axis,
            tx,
            ty,
            one_minus_cos,
        }
    }

    /// The directions of eight points of [0, 1)^2 (x and y), through the concentric disk (its
    /// radius squared is the share of the cone's solid angle within a direction's angle): their
    /// x, y and z.
    #[inline]
    pub fn sample8(&self, ux: F8, uy: F8) -> [F8; 3] {
        let (dx, dy) = concentric_disk8(ux, uy);
        let omc = F8::splat(self.one_minus_cos);
        // 1 - cos(theta) = r^2 (1 - cos(theta_max)); sin(theta) / r from it without cancellation.
        let t = (dx * dx + dy * dy) * omc;
        let s = (omc * (F8::splat(2.0) - t)).max(F8::splat(0.0)).sqrt();
        let c = F8::splat(1.0) - t;
        let axis = |i: usize| {
            F8::splat(self.axis[i]) * c
                + (F8::splat(self.tx[i]) * dx + F8::splat(self.ty[i]) * dy) * s
        };
        [axis(0), axis(1), axis(2)]
    }
}

/// `1 - cos(theta)` for the half-angle `theta` of the cone a sphere of radius `r` subtends at
/// squared distance `d2 > r^2` from its centre, without the cancellation of `1 - sqrt(..)`
/// for small cones.
#[inline]
pub fn cone_one_minus_cos(r: f32, d2: f32) -> f32 {
    let sin2 = (r * r / d2).min(1.0);
    sin2 / (1.0 + (1.0 - sin2).sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampling::sobol2;

    #[test]
    fn the_disk_is_covered_uniformly() {
        // Four quadrants and an inner disk of half the area get their shares.
        let k = 1 << 14;
        let (mut inner, mut quad) = (0usize, [0usize; 4]);
        for i in 0..k {
            let d = concentric_disk(sobol2(i, 3));
            assert!(d.length() <= 1.0 + 1e-6);
            inner += (d.length_squared() < 0.5) as usize;
            quad[(d.x >= 0.0) as usize * 2 + (d.y >= 0.0) as usize] += 1;
        }
        assert!((inner as f64 / k as f64 - 0.5).abs() < 2e-3);
        for q in quad {
            assert!((q as f64 / k as f64 - 0.25).abs() < 2e-3);
        }
    }

    fn one_direction(cone: &UniformCone, u: Vec2) -> Vec3 {
        let [x, y, z] = cone
            .sample8(F8::splat(u.x), F8::splat(u.y))
            .map(|c| c.lane(0));
        Vec3::new(x, y, z)
    }

    #[test]
    fn the_disks_lanes_are_the_scalar_map() {
        let mut rng = crate::sampling::Rng::new(5);
        let mut pts: Vec<Vec2> = (0..4096).map(|_| rng.uniform2()).collect();
        // The centre, the diagonals and the corners, where the map switches branches.
        pts.extend(
            [
                (0.5, 0.5),
                (0.0, 0.0),
                (0.25, 0.25),
                (0.75, 0.25),
                (0.5, 0.0),
                (0.0, 0.5),
            ]
            .map(|(x, y)| Vec2::new(x, y)),
        );
        for c in pts.chunks(8) {
            let lane = |f: fn(&Vec2) -> f32| {
                F8::from_array(std::array::from_fn(|i| c.get(i).map_or(0.5, f)))
            };
            let (x, y) = concentric_disk8(lane(|p| p.x), lane(|p| p.y));
            for (i, p) in c.iter().enumerate() {
                let d = concentric_disk(*p);
                assert_eq!(
                    (x.lane(i).to_bits(), y.lane(i).to_bits()),
                    (d.x.to_bits(), d.y.to_bits()),
                    "{p}"
                );
            }
        }
    }

    #[test]
    fn cone_directions_are_unit_inside_and_uniform_in_solid_angle() {
        let axis = Vec3::new(-0.2, 0.9, 0.4).normalize();
        for omc in [1e-6f32, 0.01, 0.3, 1.0, 2.0] {
            let k = 1 << 13;
            let (mut mean_cos, mut inner) = (0.0f64, 0usize);
            let cone = UniformCone::new(axis, omc);
            for i in 0..k {
                let w = one_direction(&cone, sobol2(i, 11));
                assert!((w.length() - 1.0).abs() < 1e-5, "{w}");
                let c = w.dot(axis);
                assert!(c >= 1.0 - omc - 1e-5, "{c} outside 1 - {omc}");
                mean_cos += c as f64;
                // Half the solid angle lies within 1 - cos = omc / 2.
                inner += ((1.0 - c) < omc / 2.0) as usize;
            }
            // (f32's spacing near 1 is too coarse to split a cone of 1e-6.)
            if omc < 1e-3 {
                continue;
            }
            // Uniform in solid angle: cos is uniform on [1 - omc, 1].
            let want = 1.0 - omc as f64 / 2.0;
            assert!((mean_cos / k as f64 - want).abs() < 1e-3 * omc as f64 + 1e-6);
            assert!(
                (inner as f64 / k as f64 - 0.5).abs() < 5e-3,
                "{omc}: {inner}"
            );
        }
    }

    #[test]
    fn one_minus_cos_matches_f64() {
        for (r, d2) in [(0.2f32, 4.0f32), (1e-3, 100.0), (1.0, 1.0001), (0.5, 0.3)] {
            let s2 = ((r as f64).powi(2) / d2 as f64).min(1.0);
            let want = 1.0 - (1.0 - s2).sqrt();
            let got = cone_one_minus_cos(r, d2) as f64;
            assert!(
                (got - want).abs() <= 1e-6 * want,
                "{r} {d2}: {got} vs {want}"
            );
        }
    }
}
