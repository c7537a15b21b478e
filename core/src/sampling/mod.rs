//! Sample generation: deterministic hashing into per-pixel random streams, the four light-sample
//! point sets (Halton, random, stratified, Sobol), pixel sample positions, and the square to
//! triangle map.
//!
//! Every point set is randomized so that each point is uniformly distributed on the unit square;
//! with an area-preserving map to the triangle this makes every estimator unbiased.

mod triangle_map;

pub use triangle_map::square_to_triangle;

use crate::scene::SamplerKind;
use glam::Vec2;
use rand_core::{RngCore, SeedableRng};
use rand_pcg::Pcg32;

/// A strong 64-bit mixer (splitmix64 finalizer) for deriving independent seeds.
#[inline]
pub fn mix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Hashes a few words into one seed.
#[inline]
pub fn hash(words: &[u64]) -> u64 {
    words
        .iter()
        .fold(0x243F_6A88_85A3_08D3, |h, &w| mix64(h ^ w))
}

/// A small, fast, seedable random stream (PCG32).
pub struct Rng(Pcg32);

impl Rng {
    /// A stream determined by `seed`.
    pub fn new(seed: u64) -> Self {
        Rng(Pcg32::seed_from_u64(seed))
    }
    /// Uniform in [0, 1).
    #[inline]
    pub fn uniform(&mut self) -> f32 {
        (self.0.next_u32() >> 8) as f32 * (1.0 / (1u32 << 24) as f32)
    }
    /// Uniform point in [0, 1)^2.
    #[inline]
    pub fn uniform2(&mut self) -> Vec2 {
        Vec2::new(self.uniform(), self.uniform())
    }
}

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
/// pixel at up to 119 000 samples of 40 points): the per-digit division loop was the seed
/// renders' main cost of placing light samples.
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

/// Identifies one set of light sample points: the pixel (already hashed with the user seed),
/// the pixel sample index and the stream (light triangle and bounce).
#[derive(Clone, Copy, Debug)]
pub struct PointSetKey {
    /// Hash of the render seed and the pixel.
    pub pixel: u64,
    /// Index of the pixel sample.
    pub sample: u64,
    /// Which light triangle at which bounce.
    pub stream: u64,
}

#[inline]
fn wrap(x: f32) -> f32 {
    if x >= 1.0 { x - 1.0 } else { x }
}

/// Fills `out` with `out.len()` points in [0, 1)^2 for the given key.
///
/// Halton and Sobol points of successive pixel samples continue one sequence (indices
/// `sample * n ..`), so all the light samples a pixel receives over all passes stay stratified
/// together; Halton is randomized by a per-pixel Cranley-Patterson shift (the seed's "jittered
/// Halton"), Sobol by Owen scrambling with a per-pixel seed.
pub fn light_points(kind: SamplerKind, key: PointSetKey, out: &mut [Vec2]) {
    let n = out.len() as u64;
    match kind {
        SamplerKind::Halton => {
            let mut r = Rng::new(hash(&[key.pixel, key.stream, 0x4841]));
            let shift = r.uniform2();
            let base = key.sample.wrapping_mul(n);
            for (i, p) in out.iter_mut().enumerate() {
                let idx = base.wrapping_add(i as u64);
                *p = Vec2::new(
                    wrap(radical_inverse(2, idx) + shift.x),
                    wrap(radical_inverse(3, idx) + shift.y),
                );
            }
        }
        SamplerKind::Sobol => {
            let base = key.sample.wrapping_mul(n);
            for (i, p) in out.iter_mut().enumerate() {
                *p = sobol2(
                    base.wrapping_add(i as u64),
                    hash(&[key.pixel, key.stream, 0x5342]),
                );
            }
        }
        SamplerKind::Random => {
            let mut r = Rng::new(hash(&[key.pixel, key.stream, key.sample, 0x524E]));
            for p in out.iter_mut() {
                *p = r.uniform2();
            }
        }
        SamplerKind::Stratified => {
            let mut r = Rng::new(hash(&[key.pixel, key.stream, key.sample, 0x5354]));
            stratified(&mut r, out);
        }
    }
}

/// Owen-scrambled Sobol point `index` of dimensions 0 and 1. `sobol_burley` supports 2^16 points
/// per seed, so longer sequences continue in independently scrambled blocks.
#[inline]
pub fn sobol2(index: u64, seed: u64) -> Vec2 {
    let block = index >> 16;
    let s = (if block == 0 {
        seed
    } else {
        hash(&[seed, block])
    }) as u32;
    let [x, y] = sobol_burley_2d((index & 0xFFFF) as u32, s);
    Vec2::new(x.min(1.0f32.next_down()), y.min(1.0f32.next_down()))
}

/// [`sobol2`] of four `(index, seed)` pairs at once, lane by lane the same points (tested):
/// the hashes, scrambles, direction vectors and bit reversals run in the 4-wide integer lanes of
/// `sobol_burley`'s own `Int4` (SSE). One point at a time is a chain of dependent multiplies,
/// about 60 cycles per pixel of a 1-spp render.
#[inline]
pub fn sobol2x4(index: [u64; 4], seed: [u64; 4]) -> [Vec2; 4] {
    let s: [u32; 4] = std::array::from_fn(|l| {
        let block = index[l] >> 16;
        (if block == 0 {
            seed[l]
        } else {
            hash(&[seed[l], block])
        }) as u32
    });
    let [x, y] = sobol_burley_2d_x4(index.map(|i| (i & 0xFFFF) as u32), s);
    std::array::from_fn(|l| Vec2::new(x[l].min(1.0f32.next_down()), y[l].min(1.0f32.next_down())))
}

/// [`sobol_burley_2d`] in four lanes.
#[inline]
fn sobol_burley_2d_x4(i: [u32; 4], s: [u32; 4]) -> [[f32; 4]; 2] {
    use sobol_burley::parts::{Int4, hash_int4, owen_scramble_int4_rev};
    let splat = |v: u32| Int4::from([v; 4]);
    let s = Int4::from(s);
    let index_rev = owen_scramble_int4_rev(
        Int4::from(i).reverse_bits(),
        hash_int4(s ^ splat(0x79c6_8e4a)),
    );
    let (mut x, mut y) = (splat(0), splat(0));
    for (b, v) in SOBOL_DIRECTIONS.iter().enumerate() {
        let m = splat(0) - ((index_rev >> (31 - b as i32)) & splat(1));
        x ^= splat(v[0]) & m;
        y ^= splat(v[1]) & m;
    }
    let seed = s * splat(0x9c8f_2d3b);
    let scrambled = |v: Int4, c: u32| {
        owen_scramble_int4_rev(v, hash_int4(seed ^ splat(c)))
            .reverse_bits()
            .to_f32_norm()
    };
    [scrambled(x, 0x912f_69ba), scrambled(y, 0x174f_18ab)]
}

/// The direction vectors (bit-reversed) of Sobol dimensions 0 and 1 for the 16 index bits,
/// read from `sobol_burley` itself: `sobol_rev` of an index with one bit set is that bit's
/// vector.
static SOBOL_DIRECTIONS: std::sync::LazyLock<[[u32; 2]; 16]> = std::sync::LazyLock::new(|| {
    std::array::from_fn(|b| [0, 1].map(|d| sobol_burley::parts::sobol_rev(1 << (31 - b), d)))
});

/// `[sobol_burley::sample(i, 0, s), sobol_burley::sample(i, 1, s)]` (tested equal), composed
/// from the crate's public parts with the direction-vector lookup made branch-free: the crate's
/// loop over the shuffled index's set bits runs a random number of times and mispredicted on
/// every pixel (47 ns per pixel position, 12 % of a 1-spp render).
#[inline]
fn sobol_burley_2d(i: u32, s: u32) -> [f32; 2] {
    use sobol_burley::parts::{hash, owen_scramble_rev, u32_to_f32_norm};
    // As `sample`: shuffle the index by the seed, Sobol, Owen-scramble per dimension.
    let index_rev = owen_scramble_rev(i.reverse_bits(), hash(s ^ 0x79c6_8e4a));
    let dirs = &*SOBOL_DIRECTIONS;
    let (mut x, mut y) = (0u32, 0u32);
    for (b, v) in dirs.iter().enumerate() {
        let m = 0u32.wrapping_sub(index_rev >> (31 - b) & 1);
        x ^= v[0] & m;
        y ^= v[1] & m;
    }
    let seed = s.wrapping_mul(0x9c8f_2d3b);
    let scrambled =
        |v: u32, c: u32| u32_to_f32_norm(owen_scramble_rev(v, hash(seed ^ c)).reverse_bits());
    [scrambled(x, 0x912f_69ba), scrambled(y, 0x174f_18ab)]
}

/// A jittered grid of `out.len()` points: `nx * ny` cells as close to square as the count allows;
/// when the count does not factor well, a random subset of a slightly larger grid's cells (each
/// point is still uniform on the square).
fn stratified(r: &mut Rng, out: &mut [Vec2]) {
    let n = out.len();
    if n == 0 {
        return;
    }
    let mut nx = (n as f64).sqrt() as usize;
    while nx > 1 && !n.is_multiple_of(nx) {
        nx -= 1;
    }
    let exact = nx * nx * 4 >= n; // factors into a grid no worse than 1:4
    let (nx, ny) = if exact {
        (nx, n / nx)
    } else {
        let nx = (n as f64).sqrt().ceil() as usize;
        (nx, n.div_ceil(nx))
    };
    let cells = nx * ny;
    // Pick `n` distinct cells (all of them when the grid is exact) by a partial shuffle.
    let mut chosen: Vec<usize> = (0..cells).collect();
    if cells > n {
        for i in 0..n {
            let j = i + ((r.uniform() * (cells - i) as f32) as usize).min(cells - i - 1);
            chosen.swap(i, j);
        }
    }
    for (p, &c) in out.iter_mut().zip(&chosen) {
        let (cx, cy) = (c % nx, c / nx);
        let j = r.uniform2();
        *p = Vec2::new(
            ((cx as f32 + j.x) / nx as f32).min(1.0f32.next_down()),
            ((cy as f32 + j.y) / ny as f32).min(1.0f32.next_down()),
        );
    }
}

/// Position of pixel sample `sample` inside its pixel, in [0, 1)^2: Owen-scrambled Sobol, so any
/// prefix of a pixel's samples (one pass, or several) is well spread over the pixel.
#[inline]
pub fn pixel_sample(pixel: u64, sample: u64) -> Vec2 {
    sobol2(sample, pixel_seed(pixel))
}

/// [`pixel_sample`] of four pixel samples at once (the same points).
#[inline]
pub fn pixel_samples4(pixel: [u64; 4], sample: [u64; 4]) -> [Vec2; 4] {
    sobol2x4(sample, pixel.map(pixel_seed))
}

#[inline]
fn pixel_seed(pixel: u64) -> u64 {
    hash(&[pixel, 0x5058])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn four_lane_points_equal_one_at_a_time() {
        let mut k = 0u64;
        let mut word = || {
            k += 1;
            hash(&[k])
        };
        let indices = (0..40u64).chain([65_535, 65_536, 65_537, 1 << 20, u64::MAX]);
        let indices: Vec<u64> = indices.chain((0..200).map(|_| word() >> 40)).collect();
        for (n, chunk) in indices.chunks(4).enumerate() {
            let mut idx = [0u64; 4];
            idx[..chunk.len()].copy_from_slice(chunk);
            let seeds: [u64; 4] = std::array::from_fn(|l| match (n + l) % 3 {
                0 => 0,
                1 => u64::MAX,
                _ => word(),
            });
            let lanes = sobol2x4(idx, seeds);
            let pix = pixel_samples4(seeds, idx);
            for l in 0..4 {
                let one = sobol2(idx[l], seeds[l]);
                assert_eq!(
                    lanes[l].to_array().map(f32::to_bits),
                    one.to_array().map(f32::to_bits)
                );
                let p = pixel_sample(seeds[l], idx[l]);
                assert_eq!(
                    pix[l].to_array().map(f32::to_bits),
                    p.to_array().map(f32::to_bits)
                );
            }
        }
    }

    #[test]
    fn sobol2_equals_the_one_dimension_samples() {
        for seed in [0u64, 1, 0x5058, u64::MAX, 0x1234_5678_9abc_def0] {
            for index in (0..70_000u64).step_by(7).chain([65_535, 65_536, 1 << 20]) {
                let p = sobol2(index, seed);
                let block = index >> 16;
                let s = if block == 0 {
                    seed
                } else {
                    hash(&[seed, block])
                } as u32;
                let i = (index & 0xFFFF) as u32;
                let one = |d| sobol_burley::sample(i, d, s).min(1.0f32.next_down());
                assert_eq!(
                    (p.x.to_bits(), p.y.to_bits()),
                    (one(0).to_bits(), one(1).to_bits())
                );
            }
        }
    }

    fn mean_and_cells(kind: SamplerKind, n: usize) -> (Vec2, Vec<usize>) {
        let mut pts = vec![Vec2::ZERO; n];
        let mut sum = Vec2::ZERO;
        let mut cells = vec![0usize; 16];
        let sets = 20_000;
        for p in 0..sets {
            light_points(
                kind,
                PointSetKey {
                    pixel: hash(&[p]),
                    sample: 0,
                    stream: 0,
                },
                &mut pts,
            );
            for q in &pts {
                assert!(
                    (0.0..1.0).contains(&q.x) && (0.0..1.0).contains(&q.y),
                    "{kind:?} {q}"
                );
                sum += *q;
                cells[(q.x * 4.0) as usize + 4 * (q.y * 4.0) as usize] += 1;
            }
        }
        (sum / (sets as usize * n) as f32, cells)
    }

    #[test]
    fn every_sampler_is_uniform_on_the_square() {
        for kind in [
            SamplerKind::Halton,
            SamplerKind::Random,
            SamplerKind::Stratified,
            SamplerKind::Sobol,
        ] {
            for n in [1usize, 7, 40] {
                let (mean, cells) = mean_and_cells(kind, n);
                // Five standard errors, treating each set's mean as one sample (points within a
                // set are negatively correlated, so this is conservative).
                let sets = 20_000f32;
                let tol_mean = 5.0 * (1.0f32 / 12.0).sqrt() / sets.sqrt();
                assert!(
                    (mean - Vec2::splat(0.5)).abs().max_element() < tol_mean,
                    "{kind:?} n={n} mean {mean}"
                );
                let total: usize = cells.iter().sum();
                for c in cells {
                    let f = c as f64 / total as f64;
                    let tol = 5.0 * (1.0 / 16.0 * 15.0 / 16.0f64).sqrt() / 20_000f64.sqrt();
                    assert!(
                        (f - 1.0 / 16.0).abs() < tol,
                        "{kind:?} n={n} cell fraction {f}"
                    );
                }
            }
        }
    }

    #[test]
    fn stratified_fills_every_cell_once() {
        let mut r = Rng::new(1);
        let mut pts = vec![Vec2::ZERO; 40];
        stratified(&mut r, &mut pts);
        let mut seen = [[false; 8]; 5];
        for p in &pts {
            let (x, y) = ((p.x * 5.0) as usize, (p.y * 8.0) as usize);
            assert!(!seen[x][y]);
            seen[x][y] = true;
        }
    }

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
        // Indices where reversing the base-3 digits used to overflow u64.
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

    #[test]
    fn sampling_is_deterministic() {
        let key = PointSetKey {
            pixel: 42,
            sample: 3,
            stream: 1,
        };
        for kind in [
            SamplerKind::Halton,
            SamplerKind::Random,
            SamplerKind::Stratified,
            SamplerKind::Sobol,
        ] {
            let mut a = vec![Vec2::ZERO; 10];
            let mut b = vec![Vec2::ZERO; 10];
            light_points(kind, key, &mut a);
            light_points(kind, key, &mut b);
            assert_eq!(a, b);
        }
    }
}
