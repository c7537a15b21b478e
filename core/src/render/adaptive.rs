//! Adaptive supersampling: per-pixel running statistics and, between passes, which pixels
//! still need samples.

use super::RenderSettings;
use super::tile::{MIXED, Tile};
use rayon::prelude::*;
use std::sync::Mutex;

/// Running luminance statistics of one pixel, for adaptive supersampling.
#[derive(Clone, Copy, Debug, Default)]
pub struct PixelStats {
    /// Samples.
    pub n: u32,
    /// Sum of the samples' luminance.
    pub sum: f64,
    /// Sum of their squares.
    pub sum2: f64,
    /// The surface signature its samples share ([`super::tile::TileResult::surfaces`]).
    pub surfaces: u64,
}

impl PixelStats {
    /// Estimated relative standard error of the mean (infinite below 2 samples). The mean is
    /// floored at 1e-3 so that near-black pixels, whose relative error is meaningless, stop
    /// on their absolute error instead.
    pub fn relative_error(&self) -> f64 {
        if self.n < 2 {
            return f64::INFINITY;
        }
        let n = self.n as f64;
        let mean = self.sum / n;
        let var = ((self.sum2 - n * mean * mean) / (n - 1.0)).max(0.0);
        (var / n).sqrt() / mean.abs().max(1e-3)
    }

    /// Whether the pixel still needs samples.
    pub fn active(&self, min_spp: u32, threshold: f32) -> bool {
        self.n < min_spp || self.relative_error() > threshold as f64
    }
}

/// Per pixel of the image (row-major), whether it still needs samples: its own statistics say
/// so ([`PixelStats::active`]), or a neighbour's do (Cycles' filtered convergence: an edge pixel
/// whose first samples all happened to land on one side must not stop while the pixel next to
/// it, which saw both, goes on).
///
/// An edge that no pixel has seen both sides of yet (one nearly along a row or column, where
/// every sample of one row lands on one surface and every sample of the next on the other)
/// gives no pixel any variance. So a pixel whose `n` samples all saw one set of surfaces
/// ([`TileResult::surfaces`]) while a 4-neighbour's all saw another also goes on while the
/// error such an edge could still cause, a sliver its samples missed (coverage about `1 / n`)
/// of the two sides' difference `delta`, exceeds the threshold: `delta / (n mean) > T`, the
/// mean floored as in [`PixelStats::relative_error`]. It stops sooner if its own samples find
/// the edge (they then differ, and its variance decides). Neighbours of one color (a
/// uniform scene) never trigger this, and neither do pixels sampled at their centre only.
pub(super) fn active_mask(
    tiles: &[Tile],
    stats: &[Mutex<Vec<PixelStats>>],
    s: &RenderSettings,
) -> Vec<bool> {
    let (w, h) = (s.width as usize, s.height as usize);
    // Per tile in parallel (the driver runs this between passes while the tracers wait).
    let per_tile: Vec<Vec<(bool, u64, f64, u32)>> = stats
        .par_iter()
        .map(|st| {
            let st = match st.lock() {
                Ok(g) => g,
                Err(p) => p.into_inner(),
            };
            st.iter()
                .map(|p| {
                    let mean = if p.n > 0 { p.sum / p.n as f64 } else { 0.0 };
                    (
                        p.active(s.min_spp, s.noise_threshold),
                        p.surfaces,
                        mean,
                        p.n,
                    )
                })
                .collect()
        })
        .collect();
    let mut own = vec![false; w * h];
    let mut surfaces = vec![0u64; w * h];
    let mut mean = vec![0.0f64; w * h];
    let mut n = vec![0u32; w * h];
    for (t, px) in tiles.iter().zip(&per_tile) {
        for ty in 0..t.h as usize {
            let row = (t.y0 as usize + ty) * w + t.x0 as usize;
            for (tx, &(a, sig, m, k)) in px[ty * t.w as usize..][..t.w as usize].iter().enumerate()
            {
                (
                    own[row + tx],
                    surfaces[row + tx],
                    mean[row + tx],
                    n[row + tx],
                ) = (a, sig, m, k);
            }
        }
    }
    let tau = s.noise_threshold as f64;
    let edge = !s.pixel_center;
    let mut out = own.clone();
    out.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        if !edge {
            return;
        }
        for (x, o) in row.iter_mut().enumerate() {
            let i = y * w + x;
            let sig = surfaces[i];
            if *o || sig == 0 || sig == MIXED {
                continue;
            }
            let limit = tau * n[i] as f64 * mean[i].abs().max(1e-3);
            let differs = |j: usize| {
                surfaces[j] != sig
                    && surfaces[j] != MIXED
                    && surfaces[j] != 0
                    && (mean[j] - mean[i]).abs() > limit
            };
            *o = (x > 0 && differs(i - 1))
                || (x + 1 < w && differs(i + 1))
                || (y > 0 && differs(i - w))
                || (y + 1 < h && differs(i + w));
        }
    });
    dilate(&out, w, h)
}

/// `mask` grown by one pixel in each direction (3 x 3), as a horizontal and a vertical pass
/// (rows in parallel).
fn dilate(mask: &[bool], w: usize, h: usize) -> Vec<bool> {
    let mut rows = vec![false; w * h];
    rows.par_chunks_mut(w).enumerate().for_each(|(y, r)| {
        let m = &mask[y * w..(y + 1) * w];
        for (x, v) in r.iter_mut().enumerate() {
            *v = m[x] || (x > 0 && m[x - 1]) || (x + 1 < w && m[x + 1]);
        }
    });
    let mut out = vec![false; w * h];
    out.par_chunks_mut(w).enumerate().for_each(|(y, o)| {
        for (x, v) in o.iter_mut().enumerate() {
            let i = y * w + x;
            *v = rows[i] || (y > 0 && rows[i - w]) || (y + 1 < h && rows[i + w]);
        }
    });
    out
}

#[cfg(test)]
mod tests {
    use super::dilate;

    /// Dilation equals the brute-force 3 x 3 neighbourhood test, edges included.
    #[test]
    fn dilation_is_the_three_by_three_neighbourhood() {
        let (w, h) = (7usize, 5usize);
        for seed in 0..200u64 {
            let mask: Vec<bool> = (0..w * h)
                .map(|i| crate::sampling::hash(&[seed, i as u64]).is_multiple_of(9))
                .collect();
            let got = dilate(&mask, w, h);
            for y in 0..h as i64 {
                for x in 0..w as i64 {
                    let want = (-1..=1).any(|dy| {
                        (-1..=1).any(|dx| {
                            let (xx, yy) = (x + dx, y + dy);
                            xx >= 0
                                && yy >= 0
                                && xx < w as i64
                                && yy < h as i64
                                && mask[(yy * w as i64 + xx) as usize]
                        })
                    });
                    assert_eq!(got[(y * w as i64 + x) as usize], want, "({x}, {y})");
                }
            }
        }
    }
}
