//! [`super::F4`] and [`super::M4`] as plain arrays (targets without SSE2, and the
//! `penumbra_scalar_simd` build that tests this fallback).

/// Four `f32` lanes.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(16))]
pub struct F4(pub(super) [f32; 4]);

/// Four lane masks.
#[derive(Clone, Copy, Debug)]
pub struct M4(pub(super) [bool; 4]);

#[inline(always)]
fn map2(a: [f32; 4], b: [f32; 4], f: impl Fn(f32, f32) -> f32) -> [f32; 4] {
    [f(a[0], b[0]), f(a[1], b[1]), f(a[2], b[2]), f(a[3], b[3])]
}
#[inline(always)]
fn cmp(a: [f32; 4], b: [f32; 4], f: impl Fn(f32, f32) -> bool) -> M4 {
    M4([f(a[0], b[0]), f(a[1], b[1]), f(a[2], b[2]), f(a[3], b[3])])
}

impl F4 {
    /// All lanes `x`.
    #[inline(always)]
    pub fn splat(x: f32) -> F4 {
        F4([x; 4])
    }
    /// Lanes from an array.
    #[inline(always)]
    pub fn from_array(a: [f32; 4]) -> F4 {
        F4(a)
    }
    /// Lanes as an array.
    #[inline(always)]
    pub fn to_array(self) -> [f32; 4] {
        self.0
    }
    /// Lanes from four consecutive `f32`.
    #[inline(always)]
    pub fn load(a: &[f32; 4]) -> F4 {
        F4(*a)
    }
    /// Stores the lanes into four consecutive `f32`.
    #[inline(always)]
    pub fn store(self, a: &mut [f32; 4]) {
        *a = self.0;
    }
    #[inline(always)]
    pub(super) fn add(self, o: F4) -> F4 {
        F4(map2(self.0, o.0, |a, b| a + b))
    }
    #[inline(always)]
    pub(super) fn sub(self, o: F4) -> F4 {
        F4(map2(self.0, o.0, |a, b| a - b))
    }
    #[inline(always)]
    pub(super) fn mul(self, o: F4) -> F4 {
        F4(map2(self.0, o.0, |a, b| a * b))
    }
    #[inline(always)]
    pub(super) fn div(self, o: F4) -> F4 {
        F4(map2(self.0, o.0, |a, b| a / b))
    }
    /// Square root per lane (correctly rounded).
    #[inline(always)]
    pub fn sqrt(self) -> F4 {
        F4(self.0.map(f32::sqrt))
    }
    /// `if self < o { self } else { o }` per lane.
    #[inline(always)]
    pub fn min(self, o: F4) -> F4 {
        F4(map2(self.0, o.0, |a, b| if a < b { a } else { b }))
    }
    /// `if self > o { self } else { o }` per lane.
    #[inline(always)]
    pub fn max(self, o: F4) -> F4 {
        F4(map2(self.0, o.0, |a, b| if a > b { a } else { b }))
    }
    /// One float further along the sign of `dir`, lane by lane (`next_up` where `dir > 0`,
    /// `next_down` where `dir < 0`, unchanged where `dir` is zero or NaN).
    #[inline(always)]
    pub fn next_along(self, dir: F4) -> F4 {
        F4(std::array::from_fn(|i| {
            super::next_along(self.0[i], dir.0[i])
        }))
    }
    /// Absolute value (clears the sign bit).
    #[inline(always)]
    pub fn abs(self) -> F4 {
        F4(self.0.map(f32::abs))
    }
    /// `self < o` per lane.
    #[inline(always)]
    pub fn lt(self, o: F4) -> M4 {
        cmp(self.0, o.0, |a, b| a < b)
    }
    /// `self <= o` per lane.
    #[inline(always)]
    pub fn le(self, o: F4) -> M4 {
        cmp(self.0, o.0, |a, b| a <= b)
    }
    /// `self > o` per lane.
    #[inline(always)]
    pub fn gt(self, o: F4) -> M4 {
        cmp(self.0, o.0, |a, b| a > b)
    }
    /// `self >= o` per lane.
    #[inline(always)]
    pub fn ge(self, o: F4) -> M4 {
        cmp(self.0, o.0, |a, b| a >= b)
    }
    /// `self == o` per lane.
    #[inline(always)]
    pub fn eq(self, o: F4) -> M4 {
        cmp(self.0, o.0, |a, b| a == b)
    }
}

impl M4 {
    /// One bit per lane, lane 0 in bit 0.
    #[inline(always)]
    pub fn bits(self) -> u32 {
        (0..4).map(|i| (self.0[i] as u32) << i).sum()
    }
    /// Whether any lane is set.
    #[inline(always)]
    pub fn any(self) -> bool {
        self.0.iter().any(|&b| b)
    }
    /// Lanes of `a` where set, of `b` elsewhere.
    #[inline(always)]
    pub fn select(self, a: F4, b: F4) -> F4 {
        F4([0, 1, 2, 3].map(|i| if self.0[i] { a.0[i] } else { b.0[i] }))
    }
    /// Mask from one bit per lane.
    #[inline(always)]
    pub fn from_bits(bits: u32) -> M4 {
        M4([0, 1, 2, 3].map(|i| bits >> i & 1 != 0))
    }
    #[inline(always)]
    pub(super) fn and(self, o: M4) -> M4 {
        M4([0, 1, 2, 3].map(|i| self.0[i] && o.0[i]))
    }
    #[inline(always)]
    pub(super) fn or(self, o: M4) -> M4 {
        M4([0, 1, 2, 3].map(|i| self.0[i] || o.0[i]))
    }
    #[inline(always)]
    pub(super) fn not(self) -> M4 {
        M4(self.0.map(|b| !b))
    }
}
