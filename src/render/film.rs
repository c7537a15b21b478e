use super::tile::{TileResult, luminance};
use glam::Vec3;

/// The accumulated image: per pixel the running sum and sum of squared luminance of its samples,
/// so that it holds the running mean and an estimate of its variance.
#[derive(Clone, Debug)]
pub struct Film {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    sum: Vec<[f64; 3]>,
    sum_lum2: Vec<f64>,
    n: Vec<u32>,
    class: Vec<u8>,
    /// Non-finite samples dropped so far.
    pub nonfinite: u64,
}

/// `n` copies of `v` in memory already written once. A zeroed `vec!` of this size is mapped
/// lazily, so every page faults on its first write, while the tracer threads run; each such
/// copy-on-write fault flushes the TLBs of every core (14 % of a 1-spp render's CPU samples).
/// `black_box` keeps the fill from being turned back into a lazily mapped `calloc`.
fn prefaulted<T: Copy>(n: usize, v: T) -> Vec<T> {
    let mut x = Vec::with_capacity(n);
    x.resize(n, std::hint::black_box(v));
    x
}

impl Film {
    /// An empty film.
    pub fn new(width: u32, height: u32) -> Film {
        let n = (width as usize) * (height as usize);
        Film {
            width,
            height,
            sum: prefaulted(n, [0.0; 3]),
            sum_lum2: prefaulted(n, 0.0),
            n: prefaulted(n, 0),
            class: prefaulted(n, 0),
            nonfinite: 0,
        }
    }

    /// Adds a tile's samples. A tile of a reduced-resolution pass (a preview) is not part of
    /// the estimate and is ignored.
    pub fn merge(&mut self, t: &TileResult) {
        if t.scale > 1 {
            return;
        }
        for ty in 0..t.tile.h {
            for tx in 0..t.tile.w {
                let k = (ty * t.tile.w + tx) as usize;
                let i = ((t.tile.y0 + ty) * self.width + t.tile.x0 + tx) as usize;
                let s = t.sum[k];
                let acc = &mut self.sum[i];
                acc[0] += s.x as f64;
                acc[1] += s.y as f64;
                acc[2] += s.z as f64;
                self.sum_lum2[i] += t.sum_lum2[k] as f64;
                self.n[i] += t.n[k];
                self.class[i] |= t.class[k];
            }
        }
        self.nonfinite += t.nonfinite;
    }

    /// Mean of pixel `(x, y)` (black before its first sample).
    pub fn pixel(&self, x: u32, y: u32) -> Vec3 {
        self.mean_at((y * self.width + x) as usize)
    }

    fn mean_at(&self, i: usize) -> Vec3 {
        let n = self.n[i];
        if n == 0 {
            return Vec3::ZERO;
        }
        let s = self.sum[i];
        Vec3::new(
            (s[0] / n as f64) as f32,
            (s[1] / n as f64) as f32,
            (s[2] / n as f64) as f32,
        )
    }

    /// Samples accumulated in pixel `(x, y)`.
    pub fn samples(&self, x: u32, y: u32) -> u32 {
        self.n[(y * self.width + x) as usize]
    }

    /// The shadow classes seen by pixel `(x, y)`'s samples
    /// ([`crate::integrator::class_bits`], or-ed).
    pub fn class(&self, x: u32, y: u32) -> u8 {
        self.class[(y * self.width + x) as usize]
    }

    /// The running mean, row-major from the top.
    pub fn mean(&self) -> Vec<Vec3> {
        (0..self.n.len()).map(|i| self.mean_at(i)).collect()
    }

    /// Estimated relative standard error of pixel `i`'s mean luminance (None below 2 samples).
    pub fn relative_error(&self, x: u32, y: u32) -> Option<f64> {
        let i = (y * self.width + x) as usize;
        let n = self.n[i] as f64;
        if n < 2.0 {
            return None;
        }
        let s = self.sum[i];
        let mean = luminance(Vec3::new(s[0] as f32, s[1] as f32, s[2] as f32)) as f64 / n;
        let var = ((self.sum_lum2[i] - n * mean * mean) / (n - 1.0)).max(0.0);
        Some((var / n).sqrt() / mean.abs().max(1e-4))
    }

    /// An image-wide noise figure: the RMS over pixels of the relative standard error of each
    /// pixel's mean (0 when converged). None until every pixel has 2 samples.
    pub fn noise(&self) -> Option<f64> {
        let mut acc = 0.0;
        for y in 0..self.height {
            for x in 0..self.width {
                let e = self.relative_error(x, y)?;
                acc += e * e;
            }
        }
        Some((acc / (self.width as f64 * self.height as f64)).sqrt())
    }
}
