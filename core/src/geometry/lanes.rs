//! One code path for one path and for eight in vector lanes: kernels written over [`Lane`] run
//! with `f32` (a single path) and with [`F8`] (eight paths), the same IEEE operations in the same
//! order, so a path shaded in lanes gets bit for bit what it gets alone.

use super::simd::{F8, M8};
use std::ops::{Add, Div, Mul, Sub};

/// A number type a kernel is written over: `f32`, or eight of them in [`F8`].
pub trait Lane:
    Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + Div<Output = Self>
{
    /// Per-lane booleans.
    type Mask: Copy + std::ops::Not<Output = Self::Mask>;
    /// Every lane `x`.
    fn splat(x: f32) -> Self;
    /// `|x|`.
    fn abs(self) -> Self;
    /// `-x` (the sign bit flipped).
    fn neg(self) -> Self;
    /// `sqrt(x)`.
    fn sqrt(self) -> Self;
    /// `self > o`.
    fn gt(self, o: Self) -> Self::Mask;
    /// `self < o`.
    fn lt(self, o: Self) -> Self::Mask;
    /// `self <= o`.
    fn le(self, o: Self) -> Self::Mask;
    /// `a` where `m`, else `b`.
    fn select(m: Self::Mask, a: Self, b: Self) -> Self;
    /// One float further along the sign of `dir` (unchanged where `dir` is 0): the last step
    /// of [`super::offset_ray_origin`].
    fn next_along(self, dir: Self) -> Self;
}

impl Lane for f32 {
    type Mask = bool;
    #[inline(always)]
    fn splat(x: f32) -> f32 {
        x
    }
    #[inline(always)]
    fn abs(self) -> f32 {
        f32::abs(self)
    }
    #[inline(always)]
    fn neg(self) -> f32 {
        -self
    }
    #[inline(always)]
    fn sqrt(self) -> f32 {
        f32::sqrt(self)
    }
    #[inline(always)]
    fn gt(self, o: f32) -> bool {
        self > o
    }
    #[inline(always)]
    fn lt(self, o: f32) -> bool {
        self < o
    }
    #[inline(always)]
    fn le(self, o: f32) -> bool {
        self <= o
    }
    #[inline(always)]
    fn select(m: bool, a: f32, b: f32) -> f32 {
        if m { a } else { b }
    }
    #[inline(always)]
    fn next_along(self, dir: f32) -> f32 {
        super::simd::next_along(self, dir)
    }
}

impl Lane for F8 {
    type Mask = M8;
    #[inline(always)]
    fn splat(x: f32) -> F8 {
        F8::splat(x)
    }
    #[inline(always)]
    fn abs(self) -> F8 {
        F8::abs(self)
    }
    #[inline(always)]
    fn neg(self) -> F8 {
        -self
    }
    #[inline(always)]
    fn sqrt(self) -> F8 {
        F8::sqrt(self)
    }
    #[inline(always)]
    fn gt(self, o: F8) -> M8 {
        F8::gt(self, o)
    }
    #[inline(always)]
    fn lt(self, o: F8) -> M8 {
        F8::lt(self, o)
    }
    #[inline(always)]
    fn le(self, o: F8) -> M8 {
        F8::le(self, o)
    }
    #[inline(always)]
    fn select(m: M8, a: F8, b: F8) -> F8 {
        m.select(a, b)
    }
    #[inline(always)]
    fn next_along(self, dir: F8) -> F8 {
        F8::next_along(self, dir)
    }
}

/// A 3-vector of lanes.
pub type V3<L> = [L; 3];

/// `a . b`, summed left to right (as glam's `Vec3::dot`).
#[inline(always)]
pub fn dot<L: Lane>(a: &V3<L>, b: &V3<L>) -> L {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// The mirror direction of `d` about the unit normal `n`: `d - 2 (d . n) n`.
#[inline(always)]
pub fn reflect<L: Lane>(d: &V3<L>, n: &V3<L>) -> V3<L> {
    let dn2 = L::splat(2.0) * dot(d, n);
    [d[0] - dn2 * n[0], d[1] - dn2 * n[1], d[2] - dn2 * n[2]]
}

/// Componentwise `f` of one vector.
#[inline(always)]
pub fn map<L: Lane>(a: &V3<L>, f: impl Fn(L) -> L) -> V3<L> {
    [f(a[0]), f(a[1]), f(a[2])]
}

/// Componentwise `f` of two vectors.
#[inline(always)]
pub fn zip<L: Lane>(a: &V3<L>, b: &V3<L>, f: impl Fn(L, L) -> L) -> V3<L> {
    [f(a[0], b[0]), f(a[1], b[1]), f(a[2], b[2])]
}
