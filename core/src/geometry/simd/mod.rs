//! A minimal 4-lane `f32` vector for the packet kernels: SSE2 on x86_64 (part of the x86_64
//! baseline, so no runtime detection and no `target-cpu` is needed) and a plain array elsewhere.
//!
//! Every operation is the IEEE single-precision operation of the scalar code, lane by lane, with
//! no fused multiply-add, so a kernel written with `F4` returns bit-for-bit what the scalar
//! intersector returns. `min`/`max` follow `minps`/`maxps`: `a.min(b)` is `if a < b { a } else
//! { b }`, so a NaN in `a` yields `b` (the slab test relies on that to ignore NaN slabs).

use std::ops::{Add, BitAnd, BitOr, Div, Mul, Neg, Not, Sub};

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

#[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
mod imp8 {
    // SAFETY (every `unsafe` block below): this module is compiled only when the target has
    // AVX2 (the masks and `next_along` use its 256-bit integer instructions); none of the intrinsics touches memory except loadu/storeu, whose source or target
    // is an array of exactly eight f32.
    use std::arch::x86_64::*;

    /// Eight `f32` lanes.
    #[derive(Clone, Copy, Debug)]
    #[repr(transparent)]
    pub struct F8(pub(super) __m256);

    /// Eight lane masks (all bits set or clear per lane).
    #[derive(Clone, Copy, Debug)]
    #[repr(transparent)]
    pub struct M8(pub(super) __m256);

    macro_rules! bin {
        ($name:ident, $op:ident) => {
            #[inline(always)]
            pub(super) fn $name(self, o: F8) -> F8 {
                F8(unsafe { $op(self.0, o.0) })
            }
        };
    }
    macro_rules! cmp {
        ($name:ident, $imm:ident) => {
            #[doc = concat!("`self ", stringify!($name), " o` per lane (ordered: false with a NaN).")]
            #[inline(always)]
            pub fn $name(self, o: F8) -> M8 {
                M8(unsafe { _mm256_cmp_ps::<$imm>(self.0, o.0) })
            }
        };
    }

    impl F8 {
        /// All lanes `x`.
        #[inline(always)]
        pub fn splat(x: f32) -> F8 {
            F8(unsafe { _mm256_set1_ps(x) })
        }
        /// Lanes from an array.
        #[inline(always)]
        pub fn from_array(a: [f32; 8]) -> F8 {
            F8(unsafe { _mm256_loadu_ps(a.as_ptr()) })
        }
        /// Lanes as an array.
        #[inline(always)]
        pub fn to_array(self) -> [f32; 8] {
            let mut out = [0.0f32; 8];
            unsafe { _mm256_storeu_ps(out.as_mut_ptr(), self.0) };
            out
        }
        bin!(add, _mm256_add_ps);
        bin!(sub, _mm256_sub_ps);
        bin!(mul, _mm256_mul_ps);
        bin!(div, _mm256_div_ps);
        /// Square root per lane (correctly rounded, as the scalar `sqrt`).
        #[inline(always)]
        pub fn sqrt(self) -> F8 {
            F8(unsafe { _mm256_sqrt_ps(self.0) })
        }
        /// `if self < o { self } else { o }` per lane (`minps`).
        #[inline(always)]
        pub fn min(self, o: F8) -> F8 {
            F8(unsafe { _mm256_min_ps(self.0, o.0) })
        }
        /// `if self > o { self } else { o }` per lane (`maxps`).
        #[inline(always)]
        pub fn max(self, o: F8) -> F8 {
            F8(unsafe { _mm256_max_ps(self.0, o.0) })
        }
        #[inline(always)]
        pub(super) fn negate(self) -> F8 {
            F8(unsafe { _mm256_xor_ps(self.0, _mm256_set1_ps(-0.0)) })
        }
        /// Absolute value (clears the sign bit).
        #[inline(always)]
        pub fn abs(self) -> F8 {
            F8(unsafe { _mm256_andnot_ps(_mm256_set1_ps(-0.0), self.0) })
        }
        /// Per lane, the next float after `self` in the direction of `dir`'s sign (`next_up`
        /// where `dir > 0`, `next_down` where `dir < 0`, unchanged where `dir` is zero or NaN):
        /// [`crate::geometry::round_away`] in lanes, branch-free.
        #[inline(always)]
        pub fn next_along(self, dir: F8) -> F8 {
            unsafe {
                let zero = _mm256_setzero_ps();
                let up = _mm256_cmp_ps::<_CMP_GT_OQ>(dir.0, zero);
                let down = _mm256_cmp_ps::<_CMP_LT_OQ>(dir.0, zero);
                let pos = _mm256_cmp_ps::<_CMP_GT_OQ>(self.0, zero);
                let neg = _mm256_cmp_ps::<_CMP_LT_OQ>(self.0, zero);
                // Away from zero the bit pattern grows by one (infinity stays), toward zero it
                // shrinks by one; a zero becomes the smallest subnormal of `dir`'s sign; a NaN
                // is neither positive nor negative nor zero and stays.
                let away = _mm256_or_ps(_mm256_and_ps(up, pos), _mm256_and_ps(down, neg));
                let toward = _mm256_or_ps(_mm256_and_ps(up, neg), _mm256_and_ps(down, pos));
                let inf = _mm256_cmp_ps::<_CMP_EQ_OQ>(self.abs().0, _mm256_set1_ps(f32::INFINITY));
                let grow = _mm256_castps_si256(_mm256_andnot_ps(inf, away));
                let bits = _mm256_castps_si256(self.0);
                // A set mask is -1: subtracting it adds one, adding it subtracts one.
                let moved =
                    _mm256_add_epi32(_mm256_sub_epi32(bits, grow), _mm256_castps_si256(toward));
                let tiny = _mm256_blendv_ps(
                    _mm256_castsi256_ps(_mm256_set1_epi32(1)),
                    _mm256_castsi256_ps(_mm256_set1_epi32(0x8000_0001u32 as i32)),
                    down,
                );
                let at_zero = _mm256_and_ps(
                    _mm256_cmp_ps::<_CMP_EQ_OQ>(self.0, zero),
                    _mm256_or_ps(up, down),
                );
                F8(_mm256_blendv_ps(_mm256_castsi256_ps(moved), tiny, at_zero))
            }
        }
        cmp!(lt, _CMP_LT_OQ);
        cmp!(le, _CMP_LE_OQ);
        cmp!(gt, _CMP_GT_OQ);
        cmp!(ge, _CMP_GE_OQ);
        cmp!(eq, _CMP_EQ_OQ);
        /// The smallest lane (halving shuffles).
        #[inline(always)]
        pub(super) fn reduce_min(self) -> f32 {
            unsafe {
                let m = _mm_min_ps(
                    _mm256_castps256_ps128(self.0),
                    _mm256_extractf128_ps::<1>(self.0),
                );
                let m = _mm_min_ps(m, _mm_movehl_ps(m, m));
                _mm_cvtss_f32(_mm_min_ss(m, _mm_shuffle_ps::<1>(m, m)))
            }
        }
        /// The largest lane (halving shuffles).
        #[inline(always)]
        pub(super) fn reduce_max(self) -> f32 {
            unsafe {
                let m = _mm_max_ps(
                    _mm256_castps256_ps128(self.0),
                    _mm256_extractf128_ps::<1>(self.0),
                );
                let m = _mm_max_ps(m, _mm_movehl_ps(m, m));
                _mm_cvtss_f32(_mm_max_ss(m, _mm_shuffle_ps::<1>(m, m)))
            }
        }
    }

    impl M8 {
        /// One bit per lane, lane 0 in bit 0.
        #[inline(always)]
        pub fn bits(self) -> u32 {
            (unsafe { _mm256_movemask_ps(self.0) }) as u32
        }
        /// Mask from one bit per lane.
        #[inline(always)]
        pub fn from_bits(bits: u32) -> M8 {
            unsafe {
                let b = _mm256_set1_epi32(bits as i32);
                let sel = _mm256_setr_epi32(1, 2, 4, 8, 16, 32, 64, 128);
                M8(_mm256_castsi256_ps(_mm256_cmpeq_epi32(
                    _mm256_and_si256(b, sel),
                    sel,
                )))
            }
        }
        /// Lanes of `a` where set, of `b` elsewhere.
        #[inline(always)]
        pub fn select(self, a: F8, b: F8) -> F8 {
            F8(unsafe { _mm256_blendv_ps(b.0, a.0, self.0) })
        }
        #[inline(always)]
        pub(super) fn and(self, o: M8) -> M8 {
            M8(unsafe { _mm256_and_ps(self.0, o.0) })
        }
        #[inline(always)]
        pub(super) fn or(self, o: M8) -> M8 {
            M8(unsafe { _mm256_or_ps(self.0, o.0) })
        }
        #[inline(always)]
        pub(super) fn not(self) -> M8 {
            M8(unsafe { _mm256_xor_ps(self.0, _mm256_castsi256_ps(_mm256_set1_epi32(-1))) })
        }
    }
}

#[cfg(not(all(target_arch = "x86_64", target_feature = "avx2")))]
mod imp8 {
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
                let (x, d) = (self.0[i], dir.0[i]);
                if d > 0.0 {
                    x.next_up()
                } else if d < 0.0 {
                    x.next_down()
                } else {
                    x
                }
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
}

/// Eight `f32` lanes for kernels that run across eight rays (lane `i` = ray `i`): AVX where the
/// build target has it (`.cargo/config.toml` builds for the build machine), a plain array
/// otherwise. Each lane is the scalar IEEE operation (no fused multiply-add), so a kernel
/// written with `F8` returns bit-for-bit what the scalar code returns per ray; `min`/`max`
/// follow `minps`/`maxps` as [`F4`]'s do.
pub use imp8::{F8, M8};

impl F8 {
    /// Lane `i`.
    #[inline(always)]
    pub fn lane(self, i: usize) -> f32 {
        self.to_array()[i]
    }
    /// The smallest lane among `lanes` (one bit per lane; +inf if none; no lane is NaN).
    #[inline(always)]
    pub fn min_of(self, lanes: u32) -> f32 {
        M8::from_bits(lanes)
            .select(self, F8::splat(f32::INFINITY))
            .reduce_min()
    }
    /// The largest lane among `lanes` (-inf if none; no lane is NaN).
    #[inline(always)]
    pub fn max_of(self, lanes: u32) -> f32 {
        M8::from_bits(lanes)
            .select(self, F8::splat(f32::NEG_INFINITY))
            .reduce_max()
    }
}

impl Neg for F8 {
    type Output = F8;
    /// Flips the sign bit, as the scalar `-x`.
    #[inline(always)]
    fn neg(self) -> F8 {
        self.negate()
    }
}
impl Add for F8 {
    type Output = F8;
    #[inline(always)]
    fn add(self, o: F8) -> F8 {
        F8::add(self, o)
    }
}
impl Sub for F8 {
    type Output = F8;
    #[inline(always)]
    fn sub(self, o: F8) -> F8 {
        F8::sub(self, o)
    }
}
impl Mul for F8 {
    type Output = F8;
    #[inline(always)]
    fn mul(self, o: F8) -> F8 {
        F8::mul(self, o)
    }
}
impl Div for F8 {
    type Output = F8;
    #[inline(always)]
    fn div(self, o: F8) -> F8 {
        F8::div(self, o)
    }
}
impl BitAnd for M8 {
    type Output = M8;
    #[inline(always)]
    fn bitand(self, o: M8) -> M8 {
        self.and(o)
    }
}
impl BitOr for M8 {
    type Output = M8;
    #[inline(always)]
    fn bitor(self, o: M8) -> M8 {
        self.or(o)
    }
}
impl Not for M8 {
    type Output = M8;
    #[inline(always)]
    fn not(self) -> M8 {
        M8::not(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::round_away;
    use glam::Vec3;

    /// Every `F8` operation is the scalar operation lane by lane (NaN and signed zeros
    /// included), and the masks and reductions agree with their definitions.
    #[test]
    fn f8_lanes_are_the_scalar_operations() {
        let a = [
            1.5f32,
            -0.0,
            0.0,
            f32::NAN,
            -3.25,
            f32::INFINITY,
            1e-30,
            7.0,
        ];
        let b = [2.0f32, 0.0, -0.0, 1.0, f32::NAN, -1.0, -1e-30, 7.0];
        let (fa, fb) = (F8::from_array(a), F8::from_array(b));
        // NaN payloads are not specified (constant folding and the vector unit differ).
        let canon = |x: f32| if x.is_nan() { u32::MAX } else { x.to_bits() };
        let bits = |x: F8| x.to_array().map(canon);
        let lanes = |f: &dyn Fn(f32, f32) -> f32| {
            std::array::from_fn::<u32, 8, _>(|i| canon(f(a[i], b[i])))
        };
        assert_eq!(bits(fa + fb), lanes(&|x, y| x + y));
        assert_eq!(bits(fa - fb), lanes(&|x, y| x - y));
        assert_eq!(bits(fa * fb), lanes(&|x, y| x * y));
        assert_eq!(bits(fa / fb), lanes(&|x, y| x / y));
        assert_eq!(bits(fa.min(fb)), lanes(&|x, y| if x < y { x } else { y }));
        assert_eq!(bits(fa.max(fb)), lanes(&|x, y| if x > y { x } else { y }));
        assert_eq!(bits(-fa), lanes(&|x, _| -x));
        assert_eq!(bits(fa.abs()), lanes(&|x, _| x.abs()));
        assert_eq!(bits(fb.sqrt()), lanes(&|_, y| y.sqrt()));
        let mask =
            |f: &dyn Fn(f32, f32) -> bool| (0..8).map(|i| (f(a[i], b[i]) as u32) << i).sum::<u32>();
        assert_eq!(fa.lt(fb).bits(), mask(&|x, y| x < y));
        assert_eq!(fa.le(fb).bits(), mask(&|x, y| x <= y));
        assert_eq!(fa.gt(fb).bits(), mask(&|x, y| x > y));
        assert_eq!(fa.ge(fb).bits(), mask(&|x, y| x >= y));
        assert_eq!(fa.eq(fb).bits(), mask(&|x, y| x == y));
        assert_eq!(
            (fa.lt(fb) | fa.gt(fb)).bits(),
            mask(&|x, y| x.partial_cmp(&y).is_some_and(|o| o.is_ne()))
        );
        assert_eq!((fa.le(fb) & fa.ge(fb)).bits(), mask(&|x, y| x == y));
        assert_eq!((!fa.eq(fb)).bits(), mask(&|x, y| x != y));
        for m in [0u32, 1, 0b1010_0110, 0xff] {
            assert_eq!(M8::from_bits(m).bits(), m);
            let sel = M8::from_bits(m).select(fa, fb).to_array();
            for i in 0..8 {
                let want = if m >> i & 1 != 0 { a[i] } else { b[i] };
                assert_eq!(sel[i].to_bits(), want.to_bits());
            }
        }
        // `next_along` is `round_away`'s step, on every kind of value and direction.
        let xs = [
            0.0f32,
            -0.0,
            f32::from_bits(1),
            -f32::from_bits(1),
            f32::MIN_POSITIVE,
            1.0,
            -1.0,
            3.7e5,
            -2.5e-3,
            f32::MAX,
            f32::MIN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::NAN,
            1.0f32.next_down(),
            -8.0,
        ];
        let dirs = [
            1.0f32,
            -1.0,
            0.0,
            -0.0,
            f32::NAN,
            1e-40,
            -1e-40,
            f32::INFINITY,
        ];
        for x8 in xs.chunks(8) {
            let x8: [f32; 8] = x8.try_into().expect("eight");
            for r in 0..8 {
                let d: [f32; 8] = std::array::from_fn(|i| dirs[(i + r) % 8]);
                let got = bits(F8::from_array(x8).next_along(F8::from_array(d)));
                let want: [u32; 8] = std::array::from_fn(|i| {
                    canon(round_away(Vec3::splat(x8[i]), Vec3::splat(d[i])).x)
                });
                assert_eq!(got, want, "{x8:?} along {d:?}");
            }
        }
        let t = F8::from_array([3.0, -1.0, 8.0, 0.5, 2.0, -7.0, 9.0, 4.0]);
        assert_eq!(t.min_of(0xff), -7.0);
        assert_eq!(t.max_of(0xff), 9.0);
        assert_eq!(t.min_of(0b0000_1101), 0.5);
        assert_eq!(t.max_of(0b0001_0011), 3.0);
        assert_eq!(t.min_of(0), f32::INFINITY);
        assert_eq!(t.max_of(0), f32::NEG_INFINITY);
        assert_eq!(t.lane(6), 9.0);
    }
}
