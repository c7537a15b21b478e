//! Owen-scrambled Sobol points in two dimensions (Burley 2020), one at a time and four at a
//! time in `sobol_burley`'s SSE lanes.

use super::hash::hash;
use glam::Vec2;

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
/// loop over the shuffled index's set bits runs a random number of times, a branch that
/// mispredicts on almost every pixel.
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampling::{pixel_sample, pixel_samples4};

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
}
