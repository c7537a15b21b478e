//! [`super::F8`] and [`super::M8`] as plain arrays (targets without AVX2, and the
//! `penumbra_scalar_simd` build that tests this fallback).

/// Eight `f32` lanes.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(32))]
pub struct F8(pub(super) [f32; 8]);

/// Eight lane masks.
#[derive(Clone, Copy, Debug)]
pub struct M8(pub(super) [bool; 8]);

macro_rules! bin {
    ($name:ident, $op:tt) => {
        #[inline(always)]
        pub(super) fn $name(self, o: F8) -> F8 {
            F8(std::array::from_fn(|i| self.0[i] $op o.0[i]))
        }
    };
}
macro_rules! cmp {
    ($name:ident, $op:tt) => {
        #[doc = concat!("`self ", stringify!($op), " o` per lane.")]
        #[inline(always)]
        pub fn $name(self, o: F8) -> M8 {
            M8(std::array::from_fn(|i| self.0[i] $op o.0[i]))
        }
    };
}

impl F8 {
    /// All lanes `x`.
    #[inline(always)]
    pub fn splat(x: f32) -> F8 {
        F8([x; 8])
    }
    /// Lanes from an array.
    #[inline(always)]
    pub fn from_array(a: [f32; 8]) -> F8 {
        F8(a)
    }
    /// Lanes as an array.
    #[inline(always)]
    pub fn to_array(self) -> [f32; 8] {
        self.0
    }
    bin!(add, +);
    bin!(sub, -);
    bin!(mul, *);
    bin!(div, /);
    /// Square root per lane (correctly rounded, as the scalar `sqrt`).
    #[inline(always)]
    pub fn sqrt(self) -> F8 {
        F8(self.0.map(f32::sqrt))
    }
    /// `if self < o { self } else { o }` per lane (`minps`).
    #[inline(always)]
    pub fn min(self, o: F8) -> F8 {
        F8(std::array::from_fn(|i| {
            if self.0[i] < o.0[i] {
                self.0[i]
            } else {
                o.0[i]
            }
        }))
    }
    /// `if self > o { self } else { o }` per lane (`maxps`).
    #[inline(always)]
    pub fn max(self, o: F8) -> F8 {
        F8(std::array::from_fn(|i| {
            if self.0[i] > o.0[i] {
                self.0[i]
            } else {
                o.0[i]
            }
        }))
    }
    #[inline(always)]
    pub(super) fn negate(self) -> F8 {
        F8(self.0.map(|x| -x))
    }
    /// Absolute value (clears the sign bit).
    #[inline(always)]
    pub fn abs(self) -> F8 {
        F8(self.0.map(f32::abs))
    }
    /// Per lane, the next float after `self` in the direction of `dir`'s sign (`next_up`
    /// where `dir > 0`, `next_down` where `dir < 0`, unchanged where `dir` is zero or NaN):
    /// [`crate::geometry::round_away`] in lanes.
    #[inline(always)]
    pub fn next_along(self, dir: F8) -> F8 {
        F8(std::array::from_fn(|i| {
            super::next_along(self.0[i], dir.0[i])
        }))
    }
    cmp!(lt, <);
    cmp!(le, <=);
    cmp!(gt, >);
    cmp!(ge, >=);
    cmp!(eq, ==);
    #[inline(always)]
    pub(super) fn reduce_min(self) -> f32 {
        self.0.into_iter().fold(f32::INFINITY, f32::min)
    }
    #[inline(always)]
    pub(super) fn reduce_max(self) -> f32 {
        self.0.into_iter().fold(f32::NEG_INFINITY, f32::max)
    }
}

impl M8 {
    /// One bit per lane, lane 0 in bit 0.
    #[inline(always)]
    pub fn bits(self) -> u32 {
        (0..8).map(|i| (self.0[i] as u32) << i).sum()
    }
    /// Mask from one bit per lane.
    #[inline(always)]
    pub fn from_bits(bits: u32) -> M8 {
        M8(std::array::from_fn(|i| bits >> i & 1 != 0))
    }
    /// Lanes of `a` where set, of `b` elsewhere.
    #[inline(always)]
    pub fn select(self, a: F8, b: F8) -> F8 {
        F8(std::array::from_fn(
            |i| if self.0[i] { a.0[i] } else { b.0[i] },
        ))
    }
    #[inline(always)]
    pub(super) fn and(self, o: M8) -> M8 {
        M8(std::array::from_fn(|i| self.0[i] && o.0[i]))
    }
    #[inline(always)]
    pub(super) fn or(self, o: M8) -> M8 {
        M8(std::array::from_fn(|i| self.0[i] || o.0[i]))
    }
    #[inline(always)]
    pub(super) fn not(self) -> M8 {
        M8(self.0.map(|b| !b))
    }
}
