//! The radical inverse (van der Corput sequences) for the Halton points.

/// Van der Corput radical inverse of `i` in `base`, in [0, 1).
#[inline]
pub fn radical_inverse(base: u64, i: u64) -> f32 {
    // Constant bases let the compiler turn the divisions into multiplications.
    match base {
        2 => {
            // Base 2 is a bit reversal, exact.
            let v = (i.reverse_bits() >> 40) as f32 * (1.0 / (1u64 << 24) as f32);
            v.min(1.0f32.next_down())
        }
        3 => radical_inverse_3(i),
        5 => radical_inverse_generic::<5>(i),
        _ => radical_inverse_dyn(base, i),
    }
}

/// Digits per lookup of [`RI3_TABLE`].
const RI3_DIGITS: u32 = 7;

/// `3^RI3_DIGITS`.
const RI3_SIZE: u64 = 3u64.pow(RI3_DIGITS);

/// `RI3_TABLE[k]`: the base-3 digits of `k` (seven of them) mirrored about the point, exactly
/// (`rev(k) / 3^7` in `f64`).
static RI3_TABLE: [f64; RI3_SIZE as usize] = {
    let mut t = [0.0f64; RI3_SIZE as usize];
    let mut k = 0;
    while k < RI3_SIZE {
        let (mut i, mut r, mut d) = (k, 0u64, 0);
        while d < RI3_DIGITS {
            r = r * 3 + i % 3;
            i /= 3;
            d += 1;
        }
        t[k as usize] = r as f64 / RI3_SIZE as f64;
        k += 1;
    }
    t
};

/// Base-3 radical inverse by two table lookups (indices below `3^14`, every light sample of a
/// pixel at up to 119 000 samples of 40 points), instead of a division per digit in the hot
/// loop that places light samples.
#[inline]
fn radical_inverse_3(i: u64) -> f32 {
    if i >= RI3_SIZE * RI3_SIZE {
        return radical_inverse_dyn(3, i);
    }
    let lo = RI3_TABLE[(i % RI3_SIZE) as usize];
    let hi = RI3_TABLE[(i / RI3_SIZE) as usize];
    let v = (lo + hi * (1.0 / RI3_SIZE as f64)) as f32;
    if v >= 1.0 { 1.0f32.next_down() } else { v }
}

#[inline]
fn radical_inverse_generic<const B: u64>(i: u64) -> f32 {
    radical_inverse_dyn(B, i)
}

#[inline(always)]
fn radical_inverse_dyn(base: u64, mut i: u64) -> f32 {
    let inv_base = 1.0 / base as f64;
    let mut inv = 1.0f64;
    let mut r = 0u64;
    // Stop before `r * base + digit` overflows (pbrt-v4's limit): the digits left out are far
    // below f32 precision, and indices >= 2^32 in base 3 would otherwise overflow.
    let limit = u64::MAX / base - base;
    while i > 0 && r < limit {
        let next = i / base;
        r = r * base + (i - next * base);
        inv *= inv_base;
        i = next;
    }
    // Round down so the result stays below 1.
    let v = (r as f64 * inv) as f32;
    if v >= 1.0 { 1.0f32.next_down() } else { v }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampling::Rng;

    #[test]
    fn radical_inverse_matches_hand_values() {
        assert_eq!(radical_inverse(2, 0), 0.0);
        assert_eq!(radical_inverse(2, 1), 0.5);
        assert_eq!(radical_inverse(2, 6), 0.375);
        assert!((radical_inverse(3, 1) - 1.0 / 3.0).abs() < 1e-7);
        // 5 = 12 in base 3, mirrored: 0.21 in base 3 = 2/3 + 1/9.
        assert!((radical_inverse(3, 5) - 7.0 / 9.0).abs() < 1e-7);
        assert!(radical_inverse(2, u64::MAX) < 1.0);
        assert!(radical_inverse(3, u64::MAX) < 1.0);
    }

    #[test]
    fn base_3_table_matches_the_digit_loop() {
        let mut r = Rng::new(5);
        let check = |i: u64| {
            let (a, b) = (radical_inverse_3(i), radical_inverse_dyn(3, i));
            assert!(
                (a - b).abs() <= f32::EPSILON * 0.5 * b.max(1e-30),
                "{i}: {a} vs {b}"
            );
        };
        for i in 0..200_000 {
            check(i);
        }
        for _ in 0..200_000 {
            check((r.uniform2().x as f64 * (RI3_SIZE * RI3_SIZE) as f64 * 1.5) as u64);
        }
        check(RI3_SIZE * RI3_SIZE - 1);
        check(RI3_SIZE * RI3_SIZE);
    }

    #[test]
    fn radical_inverse_is_exact_beyond_2_pow_32() {
        // Indices where a naive reversal of the base-3 digits overflows u64.
        for base in [2u64, 3] {
            for i in [
                (1u64 << 32) + 7,
                (1u64 << 40) * 3 + 1,
                u64::MAX / 2,
                u64::MAX - 12345,
                u64::MAX,
            ] {
                let (mut x, mut f, mut reference) = (i, 1.0f64 / base as f64, 0.0f64);
                while x > 0 {
                    reference += (x % base) as f64 * f;
                    f /= base as f64;
                    x /= base;
                }
                let got = radical_inverse(base, i) as f64;
                assert!(
                    (got - reference).abs() < 1e-6 && got < 1.0,
                    "base {base} index {i}: {got} vs {reference}"
                );
            }
        }
    }
}
