//! [`super::F4`] and [`super::M4`] in SSE2 registers (x86_64).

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
    /// One float further along the sign of `dir`, lane by lane (`next_up` where `dir > 0`,
    /// `next_down` where `dir < 0`, unchanged where `dir` is zero or NaN): as
    /// [`super::F8::next_along`], in SSE2 (selects by and/andnot/or, SSE4.1's blend not being
    /// baseline).
    #[inline(always)]
    pub fn next_along(self, dir: F4) -> F4 {
        unsafe {
            let zero = _mm_setzero_ps();
            let up = _mm_cmpgt_ps(dir.0, zero);
            let down = _mm_cmplt_ps(dir.0, zero);
            let pos = _mm_cmpgt_ps(self.0, zero);
            let neg = _mm_cmplt_ps(self.0, zero);
            // Away from zero the bit pattern grows by one (infinity stays), toward zero it
            // shrinks by one; a zero becomes the smallest subnormal of `dir`'s sign; a NaN
            // is neither positive nor negative nor zero and stays.
            let away = _mm_or_ps(_mm_and_ps(up, pos), _mm_and_ps(down, neg));
            let toward = _mm_or_ps(_mm_and_ps(up, neg), _mm_and_ps(down, pos));
            let inf = _mm_cmpeq_ps(self.abs().0, _mm_set1_ps(f32::INFINITY));
            let grow = _mm_castps_si128(_mm_andnot_ps(inf, away));
            let bits = _mm_castps_si128(self.0);
            // A set mask is -1: subtracting it adds one, adding it subtracts one.
            let moved = _mm_castsi128_ps(_mm_add_epi32(
                _mm_sub_epi32(bits, grow),
                _mm_castps_si128(toward),
            ));
            let one = _mm_castsi128_ps(_mm_set1_epi32(1));
            let sign = _mm_and_ps(down, _mm_set1_ps(-0.0));
            let tiny = _mm_or_ps(one, sign);
            let at_zero = _mm_and_ps(_mm_cmpeq_ps(self.0, zero), _mm_or_ps(up, down));
            F4(_mm_or_ps(
                _mm_and_ps(at_zero, tiny),
                _mm_andnot_ps(at_zero, moved),
            ))
        }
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
