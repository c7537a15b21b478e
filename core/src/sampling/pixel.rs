//! Pixel sample positions: Owen-scrambled Sobol points per pixel.

use super::hash::hash;
use super::sobol::{sobol2, sobol2x4};
use glam::Vec2;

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
