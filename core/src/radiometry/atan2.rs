//! A branch-free `atan2` for the upper half-plane, for Lambert's formula in vector lanes.

/// `atan2(y, x)` for `y >= 0` (an angle in [0, pi]) without a libm call: the lit closed forms
/// take one per light edge per shading point, and a call cannot run in vector lanes.
/// Cephes' `atanf` (reduction to [0, tan(pi/8)], degree-9 odd polynomial; relative error below
/// 2e-7) of min/max of |x| and y, then the octant's reflections. Error below 3e-7 (tested).
/// Selects only, no branches, so that loops over it vectorise.
#[inline(always)]
pub fn atan2_upper(y: f32, x: f32) -> f32 {
    use std::f32::consts::{FRAC_PI_2, FRAC_PI_4, PI};
    let ax = x.abs();
    let steep = y > ax;
    let lo = if steep { ax } else { y };
    let hi = if steep { y } else { ax };
    // `hi == 0` (x = y = 0): angle 0, or pi for a negative x.
    let a = if hi > 0.0 { lo / hi } else { 0.0 }; // in [0, 1]
    // tan(pi/8): above it, atan(a) = pi/4 + atan((a - 1) / (a + 1)).
    let big = a > 0.414_213_57;
    let t = if big { (a - 1.0) / (a + 1.0) } else { a };
    let z = t * t;
    let p =
        (((8.053_744_5e-2 * z - 1.387_768_6e-1) * z + 1.997_771_1e-1) * z - 3.333_295e-1) * z * t
            + t;
    let r = if big { FRAC_PI_4 + p } else { p };
    let r = if steep { FRAC_PI_2 - r } else { r };
    if x < 0.0 { PI - r } else { r }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The libm-free atan2 agrees with f64's over the upper half-plane: dense angles, both
    /// tiny and near-pi ones, at magnitudes from 1e-20 to 1e20, and the axes.
    #[test]
    fn atan2_upper_matches_f64_atan2() {
        let mut worst = 0.0f64;
        for k in 0..=200_000 {
            let theta = std::f64::consts::PI * k as f64 / 200_000.0;
            for scale in [1e-20, 1e-3, 1.0, 7.5, 1e20] {
                let (y, x) = ((theta.sin() * scale) as f32, (theta.cos() * scale) as f32);
                let y = y.max(0.0);
                let want = (y as f64).atan2(x as f64);
                let got = atan2_upper(y, x) as f64;
                if want == 0.0 {
                    assert_eq!(got, 0.0, "atan2({y}, {x})");
                    continue;
                }
                let err = (got - want).abs() / want;
                assert!(err <= 3e-7, "atan2({y}, {x}): {got} vs {want}");
                worst = worst.max(err);
            }
        }
        for (y, x, want) in [
            (0.0f32, 1.0f32, 0.0f32),
            (1.0, 0.0, 1.570_796_4),
            (0.0, -1.0, std::f32::consts::PI),
            (0.0, 0.0, 0.0),
        ] {
            assert_eq!(atan2_upper(y, x), want, "atan2({y}, {x})");
        }
        println!("worst relative error {worst:e}");
    }
}
