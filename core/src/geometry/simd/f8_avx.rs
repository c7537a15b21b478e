//! [`super::F8`] and [`super::M8`] in AVX2 registers.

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
            let moved = _mm256_add_epi32(_mm256_sub_epi32(bits, grow), _mm256_castps_si256(toward));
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
