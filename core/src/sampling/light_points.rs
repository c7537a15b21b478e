//! The four light-sample point sets: Halton, random, stratified and Sobol.

use super::SamplerKind;
use super::hash::{Rng, hash};
use super::radical_inverse::radical_inverse;
use super::sobol::{sobol2, sobol2x4};
use glam::Vec2;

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
            sobol_run(base, hash(&[key.pixel, key.stream, 0x5342]), out);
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

/// Sobol points `base ..` under `seed` into `out`: four at a time in vector lanes (the same
/// points as [`sobol2`] one by one), the rest one by one.
fn sobol_run(base: u64, seed: u64, out: &mut [Vec2]) {
    let mut quads = out.chunks_exact_mut(4);
    let mut i = base;
    for q in &mut quads {
        let idx = [0, 1, 2, 3].map(|l| i.wrapping_add(l));
        q.copy_from_slice(&sobol2x4(idx, [seed; 4]));
        i = i.wrapping_add(4);
    }
    for p in quads.into_remainder() {
        *p = sobol2(i, seed);
        i = i.wrapping_add(1);
    }
}

/// Fills `out` with `out.len()` numbers in [0, 1) for the given key: the dimension that picks a
/// light triangle among many ([`crate::lights::LightTree`]), independent of the points
/// [`light_points`] places on it. Like those, successive pixel samples continue one sequence:
/// Halton in base 5 (bases 2 and 3 place the points) with a per-pixel shift, Sobol's first
/// dimension under its own scramble, a stratified 1D set, or independent numbers.
pub fn selection_points(kind: SamplerKind, key: PointSetKey, out: &mut [f32]) {
    let n = out.len() as u64;
    let base = key.sample.wrapping_mul(n);
    match kind {
        SamplerKind::Halton => {
            let shift = Rng::new(hash(&[key.pixel, key.stream, 0x5345])).uniform();
            for (i, u) in out.iter_mut().enumerate() {
                *u = wrap(radical_inverse(5, base.wrapping_add(i as u64)) + shift);
            }
        }
        SamplerKind::Sobol => {
            let seed = hash(&[key.pixel, key.stream, 0x5353]);
            for (i, u) in out.iter_mut().enumerate() {
                *u = sobol2(base.wrapping_add(i as u64), seed).x;
            }
        }
        SamplerKind::Random => {
            let mut r = Rng::new(hash(&[key.pixel, key.stream, key.sample, 0x5352]));
            for u in out.iter_mut() {
                *u = r.uniform();
            }
        }
        SamplerKind::Stratified => {
            let mut r = Rng::new(hash(&[key.pixel, key.stream, key.sample, 0x5354, 1]));
            let m = out.len() as f32;
            // A random permutation of the strata, so that the order carries no pattern.
            let mut strata: Vec<usize> = (0..out.len()).collect();
            for i in (1..strata.len()).rev() {
                let j = ((r.uniform() * (i + 1) as f32) as usize).min(i);
                strata.swap(i, j);
            }
            for (u, k) in out.iter_mut().zip(strata) {
                *u = ((k as f32 + r.uniform()) / m).min(1.0f32.next_down());
            }
        }
    }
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

#[cfg(test)]
mod tests {
    use super::*;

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

    /// Sobol sets, filled four at a time, are the sequence's points one by one, bit for bit,
    /// at every length (whole quads and remainders) and across the 2^16-point blocks.
    #[test]
    fn sobol_sets_are_the_sequence_point_by_point() {
        for n in 1..=41usize {
            for sample in [0u64, 3, 65_535 / n as u64, 1 << 20] {
                let key = PointSetKey {
                    pixel: 0x9e37_79b9 ^ n as u64,
                    sample,
                    stream: 5,
                };
                let mut pts = vec![Vec2::ZERO; n];
                light_points(SamplerKind::Sobol, key, &mut pts);
                let seed = hash(&[key.pixel, key.stream, 0x5342]);
                for (i, p) in pts.iter().enumerate() {
                    let want = sobol2(sample * n as u64 + i as u64, seed);
                    assert_eq!(
                        p.to_array().map(f32::to_bits),
                        want.to_array().map(f32::to_bits)
                    );
                }
            }
        }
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
