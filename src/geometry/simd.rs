//! A minimal 4-lane `f32` vector for the packet kernels: SSE2 on x86_64 (part of the x86_64
//! baseline, so no runtime detection and no `target-cpu` is needed) and a plain array elsewhere.
//!
//! Every operation is the IEEE single-precision operation of the scalar code, lane by lane, with
//! no fused multiply-add, so a kernel written with `F4` returns bit-for-bit what the scalar
//! intersector returns. `min`/`max` follow `minps`/`maxps`: `a.min(b)` is `if a < b { a } else
//! { b }`, so a NaN in `a` yields `b` (the slab test relies on that to ignore NaN slabs).

use std::ops::{Add, BitAnd, BitOr, Div, Mul, Not, Sub};

#[cfg(target_arch = "x86_64")]
mod imp {
    // SAFETY (every `unsafe` block below): SSE and SSE2 are part of the x86_64 baseline, so
    // these intrinsics are always available; none of them touches memory except storeu, whose
    // target is a local array of the right size.
    use std::arch::x86_64::*;

    /// Four `f32` lanes.
    #[derive(Clone, Copy, Debug)]
    #[repr(transparent)]
    pub struct F4(pub(super) __m128);

    /// Four lane masks (all bits set or clear per lane).
    #[derive(Clone, Copy, Debug)]
    #[repr(transparent)]
    pub struct M4(pub(super) __m128);

    impl F4 {
        /// All lanes `x`.
        #[inline(always)]
        pub fn splat(x: f32) -> F4 {
            F4(unsafe { _mm_set1_ps(x) })
        }
        /// Lanes from an array.
        #[inline(always)]
        pub fn from_array(a: [f32; 4]) -> F4 {
            F4(unsafe { _mm_setr_ps(a[0], a[1], a[2], a[3]) })
        }
        /// Lanes as an array.
        #[inline(always)]
        pub fn to_array(self) -> [f32; 4] {
            let mut out = [0.0f32; 4];
            // SAFETY: `out` holds exactly four f32; storeu has no alignment requirement.
            unsafe { _mm_storeu_ps(out.as_mut_ptr(), self.0) };
            out
        }
        /// Lanes from four consecutive `f32` (one unaligned load).
        #[inline(always)]
        pub fn load(a: &[f32; 4]) -> F4 {
            // SAFETY: `a` holds exactly four f32; loadu has no alignment requirement.
            F4(unsafe { _mm_loadu_ps(a.as_ptr()) })
        }
        /// Stores the lanes into four consecutive `f32`.
        #[inline(always)]
        pub fn store(self, a: &mut [f32; 4]) {
            // SAFETY: `a` holds exactly four f32; storeu has no alignment requirement.
            unsafe { _mm_storeu_ps(a.as_mut_ptr(), self.0) };
        }
        #[inline(always)]
        pub(super) fn add(self, o: F4) -> F4 {
            F4(unsafe { _mm_add_ps(self.0, o.0) })
        }
        #[inline(always)]
        pub(super) fn sub(self, o: F4) -> F4 {
            F4(unsafe { _mm_sub_ps(self.0, o.0) })
        }
        #[inline(always)]
        pub(super) fn mul(self, o: F4) -> F4 {
            F4(unsafe { _mm_mul_ps(self.0, o.0) })
        }
        #[inline(always)]
        pub(super) fn div(self, o: F4) -> F4 {
            F4(unsafe { _mm_div_ps(self.0, o.0) })
        }
        /// Square root per lane (correctly rounded).
        #[inline(always)]
        pub fn sqrt(self) -> F4 {
            F4(unsafe { _mm_sqrt_ps(self.0) })
        }
        /// `if self < o { self } else { o }` per lane.
        #[inline(always)]
        pub fn min(self, o: F4) -> F4 {
            F4(unsafe { _mm_min_ps(self.0, o.0) })
        }
        /// `if self > o { self } else { o }` per lane.
        #[inline(always)]
        pub fn max(self, o: F4) -> F4 {
            F4(unsafe { _mm_max_ps(self.0, o.0) })
        }
        /// Absolute value (clears the sign bit).
        #[inline(always)]
        pub fn abs(self) -> F4 {
            F4(unsafe { _mm_andnot_ps(_mm_set1_ps(-0.0), self.0) })
        }
        /// `self < o` per lane.
        #[inline(always)]
        pub fn lt(self, o: F4) -> M4 {
            M4(unsafe { _mm_cmplt_ps(self.0, o.0) })
        }
        /// `self <= o` per lane.
        #[inline(always)]
        pub fn le(self, o: F4) -> M4 {
            M4(unsafe { _mm_cmple_ps(self.0, o.0) })
        }
        /// `self > o` per lane.
        #[inline(always)]
        pub fn gt(self, o: F4) -> M4 {
            M4(unsafe { _mm_cmpgt_ps(self.0, o.0) })
        }
        /// `self >= o` per lane.
        #[inline(always)]
        pub fn ge(self, o: F4) -> M4 {
            M4(unsafe { _mm_cmpge_ps(self.0, o.0) })
        }
        /// `self == o` per lane.
        #[inline(always)]
        pub fn eq(self, o: F4) -> M4 {
            M4(unsafe { _mm_cmpeq_ps(self.0, o.0) })
        }
    }

    impl M4 {
        /// One bit per lane, lane 0 in bit 0.
        #[inline(always)]
        pub fn bits(self) -> u32 {
            (unsafe { _mm_movemask_ps(self.0) }) as u32
        }
        /// Whether any lane is set.
        #[inline(always)]
        pub fn any(self) -> bool {
            self.bits() != 0
        }
        /// Lanes of `a` where set, of `b` elsewhere.
        #[inline(always)]
        pub fn select(self, a: F4, b: F4) -> F4 {
            F4(unsafe { _mm_or_ps(_mm_and_ps(self.0, a.0), _mm_andnot_ps(self.0, b.0)) })
        }
        /// Mask from one bit per lane.
        #[inline(always)]
        pub fn from_bits(bits: u32) -> M4 {
            let l = |i: u32| if bits >> i & 1 != 0 { -1i32 } else { 0 };
            M4(unsafe { _mm_castsi128_ps(_mm_setr_epi32(l(0), l(1), l(2), l(3))) })
        }
        #[inline(always)]
        pub(super) fn and(self, o: M4) -> M4 {
            M4(unsafe { _mm_and_ps(self.0, o.0) })
        }
        #[inline(always)]
        pub(super) fn or(self, o: M4) -> M4 {
            M4(unsafe { _mm_or_ps(self.0, o.0) })
        }
        #[inline(always)]
        pub(super) fn not(self) -> M4 {
            M4(unsafe { _mm_xor_ps(self.0, _mm_castsi128_ps(_mm_set1_epi32(-1))) })
        }
    }
}

#[cfg(not(target_arch = "x86_64"))]
mod imp {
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
}

pub use imp::{F4, M4};

impl Default for F4 {
    fn default() -> F4 {
        F4::splat(0.0)
    }
}

impl Add for F4 {
    type Output = F4;
    #[inline(always)]
    fn add(self, o: F4) -> F4 {
        F4::add(self, o)
    }
}
impl Sub for F4 {
    type Output = F4;
    #[inline(always)]
    fn sub(self, o: F4) -> F4 {
        F4::sub(self, o)
    }
}
impl Mul for F4 {
    type Output = F4;
    #[inline(always)]
    fn mul(self, o: F4) -> F4 {
        F4::mul(self, o)
    }
}
impl Div for F4 {
    type Output = F4;
    #[inline(always)]
    fn div(self, o: F4) -> F4 {
        F4::div(self, o)
    }
}
impl BitAnd for M4 {
    type Output = M4;
    #[inline(always)]
    fn bitand(self, o: M4) -> M4 {
        self.and(o)
    }
}
impl BitOr for M4 {
    type Output = M4;
    #[inline(always)]
    fn bitor(self, o: M4) -> M4 {
        self.or(o)
    }
}
impl Not for M4 {
    type Output = M4;
    #[inline(always)]
    fn not(self) -> M4 {
        M4::not(self)
    }
}
