//! Axis-aligned bounding boxes (pbrt-v4's `Bounds3f`): one type for every box of the tracer.

use glam::{DVec3, Vec3};

/// An axis-aligned box `[min, max]`. The empty box has `min = +inf`, `max = -inf`, so that
/// growing it by anything gives that thing, and no ray or box meets it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bounds3 {
    /// Smallest coordinates.
    pub min: Vec3,
    /// Largest coordinates.
    pub max: Vec3,
}

impl Default for Bounds3 {
    fn default() -> Self {
        Bounds3::EMPTY
    }
}

impl Bounds3 {
    /// The empty box.
    pub const EMPTY: Bounds3 = Bounds3 {
        min: Vec3::splat(f32::INFINITY),
        max: Vec3::splat(f32::NEG_INFINITY),
    };

    /// The box `[min, max]`.
    #[inline]
    pub fn new(min: Vec3, max: Vec3) -> Bounds3 {
        Bounds3 { min, max }
    }

    /// The smallest box holding every point (empty for none).
    pub fn of_points(points: impl IntoIterator<Item = Vec3>) -> Bounds3 {
        points.into_iter().fold(Bounds3::EMPTY, |b, p| b.with(p))
    }

    /// This box grown to hold `p`.
    #[inline]
    pub fn with(self, p: Vec3) -> Bounds3 {
        Bounds3 {
            min: self.min.min(p),
            max: self.max.max(p),
        }
    }

    /// The smallest box holding both.
    #[inline]
    pub fn union(self, o: Bounds3) -> Bounds3 {
        Bounds3 {
            min: self.min.min(o.min),
            max: self.max.max(o.max),
        }
    }

    /// Whether the box holds nothing.
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.min.cmpgt(self.max).any()
    }

    /// Whether the two boxes share a point (touching counts).
    #[inline]
    pub fn overlaps(&self, o: &Bounds3) -> bool {
        self.min.cmple(o.max).all() && self.max.cmpge(o.min).all()
    }

    /// The surface area (0 for an empty or flat box).
    #[inline]
    pub fn surface_area(&self) -> f32 {
        let d = (self.max - self.min).max(Vec3::ZERO);
        2.0 * (d.x * d.y + d.y * d.z + d.z * d.x)
    }

    /// The centre.
    #[inline]
    pub fn centroid(&self) -> Vec3 {
        (self.min + self.max) * 0.5
    }

    /// The largest absolute coordinate of the box's points.
    #[inline]
    pub fn magnitude(&self) -> f32 {
        self.min.abs().max(self.max.abs()).max_element()
    }

    /// The corners in `f64` (exact: every `f32` is a `f64`).
    #[inline]
    pub fn as_dvec3(&self) -> (DVec3, DVec3) {
        (self.min.as_dvec3(), self.max.as_dvec3())
    }

    /// The eight corners in `f64`, corner `i` taking `max` on the axes of `i`'s set bits
    /// (x: 1, y: 2, z: 4).
    pub fn corners_f64(&self) -> [DVec3; 8] {
        let (lo, hi) = self.as_dvec3();
        std::array::from_fn(|i| {
            DVec3::new(
                if i & 1 == 0 { lo.x } else { hi.x },
                if i & 2 == 0 { lo.y } else { hi.y },
                if i & 4 == 0 { lo.z } else { hi.z },
            )
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn empty_box_is_the_identity_of_union_and_meets_nothing() {
        let b = Bounds3::new(Vec3::new(-1.0, 0.0, 2.0), Vec3::new(1.0, 3.0, 2.5));
        assert_eq!(Bounds3::EMPTY.union(b), b);
        assert!(Bounds3::EMPTY.is_empty() && !b.is_empty());
        assert!(!Bounds3::EMPTY.overlaps(&b) && !b.overlaps(&Bounds3::EMPTY));
        assert_eq!(Bounds3::EMPTY.surface_area(), 0.0);
        assert_eq!(b.surface_area(), 2.0 * (2.0 * 3.0 + 3.0 * 0.5 + 0.5 * 2.0));
        let p = Bounds3::of_points([Vec3::ONE, -Vec3::ONE, Vec3::ZERO]);
        assert_eq!(p, Bounds3::new(-Vec3::ONE, Vec3::ONE));
        assert!(p.overlaps(&Bounds3::new(Vec3::ONE, Vec3::splat(2.0))));
        assert!(!p.overlaps(&Bounds3::new(Vec3::splat(1.5), Vec3::splat(2.0))));
    }
}
