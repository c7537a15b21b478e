//! Color: the one definition of luminance.

use glam::Vec3;

/// Rec. 709 luminance weights of linear RGB.
pub const LUMINANCE_WEIGHTS: [f64; 3] = [0.2126, 0.7152, 0.0722];

/// Luminance of linear RGB, in `f32` (the renderer's per-sample statistics).
#[inline]
pub fn luminance(c: Vec3) -> f32 {
    let [r, g, b] = LUMINANCE_WEIGHTS;
    c.dot(Vec3::new(r as f32, g as f32, b as f32))
}

/// Luminance of linear RGB, in `f64` (image comparisons).
#[inline]
pub fn luminance_f64(c: Vec3) -> f64 {
    c.as_dvec3().dot(glam::DVec3::from_array(LUMINANCE_WEIGHTS))
}
