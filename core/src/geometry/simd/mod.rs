//! A minimal 4-lane `f32` vector for the packet kernels: SSE2 on x86_64 (part of the x86_64
//! baseline, so no runtime detection and no `target-cpu` is needed) and a plain array elsewhere.
//!
//! Every operation is the IEEE single-precision operation of the scalar code, lane by lane, with
//! no fused multiply-add, so a kernel written with `F4` returns bit-for-bit what the scalar
//! intersector returns. `min`/`max` follow `minps`/`maxps`: `a.min(b)` is `if a < b { a } else
//! { b }`, so a NaN in `a` yields `b` (the slab test relies on that to ignore NaN slabs).

use std::ops::{Add, BitAnd, BitOr, Div, Mul, Neg, Not, Sub};

#[cfg(all(target_arch = "x86_64", not(penumbra_scalar_simd)))]
#[path = "f4_sse.rs"]
mod imp;

#[cfg(any(not(target_arch = "x86_64"), penumbra_scalar_simd))]
#[path = "f4_array.rs"]
mod imp;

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

#[cfg(all(
    target_arch = "x86_64",
    target_feature = "avx2",
    not(penumbra_scalar_simd)
))]
#[path = "f8_avx.rs"]
mod imp8;

#[cfg(any(
    not(all(target_arch = "x86_64", target_feature = "avx2")),
    penumbra_scalar_simd
))]
#[path = "f8_array.rs"]
mod imp8;

/// Eight `f32` lanes for kernels that run across eight rays (lane `i` = ray `i`): AVX where the
/// build target has it (`.cargo/config.toml` builds for the build machine), a plain array
/// otherwise. Each lane is the scalar IEEE operation (no fused multiply-add), so a kernel
/// written with `F8` returns bit-for-bit what the scalar code returns per ray; `min`/`max`
/// follow `minps`/`maxps` as [`F4`]'s do.
pub use imp8::{F8, M8};

/// The next float after `x` in the direction of `dir`'s sign (`next_up` where `dir > 0`,
/// `next_down` where `dir < 0`, unchanged where `dir` is zero or NaN): one lane of
/// [`F4::next_along`] and [`F8::next_along`], and the step of [`crate::geometry::round_away`].
#[inline(always)]
pub fn next_along(x: f32, dir: f32) -> f32 {
    if dir > 0.0 {
        x.next_up()
    } else if dir < 0.0 {
        x.next_down()
    } else {
        x
    }
}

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

    /// `F4::next_along` and the scalar `next_along` are `next_up` / `next_down` by `dir`'s
    /// sign, on specials and on arbitrary bit patterns.
    #[test]
    fn f4_and_scalar_next_along_are_next_up_or_next_down() {
        let specials = [
            0.0f32,
            -0.0,
            1.0,
            -1.0,
            f32::MIN_POSITIVE,
            -f32::MIN_POSITIVE,
            f32::from_bits(1),
            f32::from_bits(0x8000_0001),
            f32::MAX,
            f32::MIN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::NAN,
            3.5e-12,
            -7.25e9,
        ];
        let random = (0..4000u64).map(|i| f32::from_bits(crate::sampling::mix64(i) as u32));
        for x in specials.into_iter().chain(random) {
            for d in [1.0f32, -1.0, 0.0, -0.0, f32::NAN, 1e-30, -1e30] {
                let want = if d > 0.0 {
                    x.next_up()
                } else if d < 0.0 {
                    x.next_down()
                } else {
                    x
                };
                let four = F4::splat(x).next_along(F4::splat(d)).to_array();
                for got in [next_along(x, d), four[0], four[3]] {
                    assert!(
                        got.to_bits() == want.to_bits() || (got.is_nan() && want.is_nan()),
                        "{x:e} ({:#x}) along {d}: {got:e}, want {want:e}",
                        x.to_bits()
                    );
                }
            }
        }
    }
}
