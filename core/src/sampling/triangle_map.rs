/// Maps a point of [0, 1)^2 to barycentric weights `(b0, b1, b2)`, uniformly by area, with the
/// low-distortion map of Heitz 2019 (as pbrt-v4's `SampleUniformTriangle`), which keeps the
/// stratification of the square's point set. Every weight is >= 0 and `b2` is computed directly
/// so the weights sum to 1 up to one rounding.
#[inline]
pub fn square_to_triangle(u0: f32, u1: f32) -> [f32; 3] {
    if u0 < u1 {
        let b0 = u0 * 0.5;
        let b1 = u1 - b0;
        [b0, b1, 1.0 - u1]
    } else {
        let b1 = u1 * 0.5;
        let b0 = u0 - b1;
        [b0, b1, 1.0 - u0]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampling::Rng;

    #[test]
    fn map_is_area_uniform_and_inside() {
        // Split the triangle into 4 congruent sub-triangles (midpoint subdivision): each must
        // receive a quarter of the points.
        let mut r = Rng::new(7);
        let mut counts = [0usize; 4];
        let n = 400_000;
        for _ in 0..n {
            let [b0, b1, b2] = square_to_triangle(r.uniform(), r.uniform());
            assert!(b0 >= 0.0 && b1 >= 0.0 && b2 >= 0.0);
            assert!((b0 + b1 + b2 - 1.0).abs() <= 2.0 * f32::EPSILON);
            let k = if b0 > 0.5 {
                0
            } else if b1 > 0.5 {
                1
            } else if b2 > 0.5 {
                2
            } else {
                3
            };
            counts[k] += 1;
        }
        for c in counts {
            assert!((c as f64 / n as f64 - 0.25).abs() < 0.004, "{counts:?}");
        }
    }
}
