//! Image error metrics against a reference, and a false-color map of the per-pixel error.
//!
//! Errors are measured on luminance (Rec. 709 weights of linear RGB), the quantity the eye and
//! the film's noise estimate use; per-pixel relative errors divide by the reference pixel's
//! luminance with a floor of 1 % of the reference image's mean, so black pixels (shadow, the
//! light's back) do not turn a tiny absolute error into an infinite relative one.

use glam::Vec3;

/// Error statistics of an image against a reference.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Metrics {
    /// Root-mean-square luminance error.
    pub rmse: f64,
    /// `rmse` divided by the reference's mean luminance.
    pub rel_rmse: f64,
    /// Largest per-pixel relative error.
    pub max_rel: f64,
    /// 99th percentile of the per-pixel relative error.
    pub p99_rel: f64,
    /// Mean luminance of the reference.
    pub ref_mean: f64,
    /// Pixels compared.
    pub pixels: usize,
}

/// Why two images cannot be compared.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum CompareError {
    /// Different sizes.
    #[error("the images differ in size: {0} pixels against {1}")]
    Size(usize, usize),
    /// Nothing to compare.
    #[error("the images are empty")]
    Empty,
    /// The reference is black: a relative error is undefined.
    #[error("the reference image is black (mean luminance 0): relative errors are undefined")]
    BlackReference,
}

use crate::color::luminance_f64 as luminance;

/// Per-pixel relative errors of `img` against `reference` (see the module docs for the floor).
pub fn relative_errors(img: &[Vec3], reference: &[Vec3]) -> Result<Vec<f64>, CompareError> {
    let ref_mean = check(img, reference)?;
    let floor = 0.01 * ref_mean;
    Ok(img
        .iter()
        .zip(reference)
        .map(|(a, b)| {
            let (la, lb) = (luminance(*a), luminance(*b));
            (la - lb).abs() / lb.abs().max(floor)
        })
        .collect())
}

fn check(img: &[Vec3], reference: &[Vec3]) -> Result<f64, CompareError> {
    if img.len() != reference.len() {
        return Err(CompareError::Size(img.len(), reference.len()));
    }
    if img.is_empty() {
        return Err(CompareError::Empty);
    }
    let mean = reference.iter().map(|c| luminance(*c)).sum::<f64>() / reference.len() as f64;
    if mean.abs() == 0.0 || !mean.is_finite() {
        return Err(CompareError::BlackReference);
    }
    Ok(mean.abs())
}

/// The metrics of `img` against `reference` (same pixel order and count).
pub fn compare(img: &[Vec3], reference: &[Vec3]) -> Result<Metrics, CompareError> {
    compare_masked(img, reference, None)
}

/// Like [`compare`], restricted to the pixels where `mask` is true (all when `None`); the
/// relative RMSE divides by the reference's mean over the same pixels.
pub fn compare_masked(
    img: &[Vec3],
    reference: &[Vec3],
    mask: Option<&[bool]>,
) -> Result<Metrics, CompareError> {
    check(img, reference)?;
    let keep = |i: usize| mask.is_none_or(|m| m.get(i).copied().unwrap_or(false));
    let idx: Vec<usize> = (0..img.len()).filter(|&i| keep(i)).collect();
    if idx.is_empty() {
        return Err(CompareError::Empty);
    }
    let ref_mean = idx.iter().map(|&i| luminance(reference[i])).sum::<f64>() / idx.len() as f64;
    if ref_mean.abs() == 0.0 || !ref_mean.is_finite() {
        return Err(CompareError::BlackReference);
    }
    let floor = 0.01 * ref_mean.abs();
    let mut se = 0.0;
    let mut rel = Vec::with_capacity(idx.len());
    for &i in &idx {
        let (la, lb) = (luminance(img[i]), luminance(reference[i]));
        se += (la - lb) * (la - lb);
        rel.push((la - lb).abs() / lb.abs().max(floor));
    }
    let rmse = (se / idx.len() as f64).sqrt();
    rel.sort_by(f64::total_cmp);
    // Nearest-rank percentile.
    let rank = ((0.99 * rel.len() as f64).ceil() as usize).clamp(1, rel.len());
    Ok(Metrics {
        rmse,
        rel_rmse: rmse / ref_mean.abs(),
        max_rel: rel.last().copied().unwrap_or(0.0),
        p99_rel: rel[rank - 1],
        ref_mean,
        pixels: idx.len(),
    })
}

/// A false-color heat map of per-pixel relative errors as 8-bit RGB: black at 0 through blue,
/// magenta and yellow to white at `scale` and above (an "inferno"-like ramp, monotone in
/// brightness so it also reads in grey).
pub fn heatmap(errors: &[f64], scale: f64) -> Vec<u8> {
    const RAMP: [[f32; 3]; 5] = [
        [0.0, 0.0, 0.0],
        [0.25, 0.05, 0.55],
        [0.85, 0.2, 0.4],
        [1.0, 0.75, 0.1],
        [1.0, 1.0, 1.0],
    ];
    let mut out = Vec::with_capacity(errors.len() * 3);
    for &e in errors {
        let t = if scale > 0.0 && e.is_finite() {
            (e / scale).clamp(0.0, 1.0) as f32
        } else if e.is_finite() {
            0.0
        } else {
            1.0
        };
        let x = t * (RAMP.len() - 1) as f32;
        let k = (x.floor() as usize).min(RAMP.len() - 2);
        let f = x - k as f32;
        for (lo, hi) in RAMP[k].iter().zip(&RAMP[k + 1]) {
            let v = lo * (1.0 - f) + hi * f;
            out.push((v * 255.0 + 0.5) as u8);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn image(n: usize) -> Vec<Vec3> {
        (0..n)
            .map(|i| Vec3::new(0.1 + i as f32 * 0.01, 0.5, 0.2 + (i % 7) as f32 * 0.05))
            .collect()
    }

    #[test]
    fn an_image_against_itself_has_zero_error() {
        let a = image(100);
        let m = compare(&a, &a).expect("same size");
        assert_eq!(m.rmse, 0.0);
        assert_eq!(m.rel_rmse, 0.0);
        assert_eq!(m.max_rel, 0.0);
        assert_eq!(m.p99_rel, 0.0);
    }

    #[test]
    fn a_known_perturbation_gives_the_known_values() {
        // A grey reference of luminance 0.5; the image is 10 % brighter in exactly 1 pixel of
        // 100 and 2 % brighter elsewhere.
        let reference = vec![Vec3::splat(0.5); 100];
        let mut img = vec![Vec3::splat(0.51); 100];
        img[37] = Vec3::splat(0.55);
        let m = compare(&img, &reference).expect("same size");
        let want_rmse = ((99.0 * 0.01f64.powi(2) + 0.05f64.powi(2)) / 100.0).sqrt();
        assert!(
            (m.rmse - want_rmse).abs() < 1e-6,
            "{} {}",
            m.rmse,
            want_rmse
        );
        assert!((m.rel_rmse - want_rmse / 0.5).abs() < 1e-6);
        assert!((m.max_rel - 0.1).abs() < 1e-6, "{}", m.max_rel);
        // 99th percentile by nearest rank: the 99th of 100 sorted values, a 2 % pixel.
        assert!((m.p99_rel - 0.02).abs() < 1e-6, "{}", m.p99_rel);
        // A uniform scale by 1 + e gives relative RMSE e.
        let grey = vec![Vec3::splat(0.3); 50];
        let scaled: Vec<Vec3> = grey.iter().map(|c| *c * 1.03).collect();
        let m = compare(&scaled, &grey).expect("same size");
        assert!((m.rel_rmse - 0.03).abs() < 1e-5 * 3.0, "{}", m.rel_rmse);
    }

    #[test]
    fn mismatched_or_black_images_are_errors() {
        assert_eq!(compare(&image(3), &image(4)), Err(CompareError::Size(3, 4)));
        assert_eq!(
            compare(&image(3), &[Vec3::ZERO; 3]),
            Err(CompareError::BlackReference)
        );
        assert_eq!(compare(&[], &[]), Err(CompareError::Empty));
    }

    #[test]
    fn the_heatmap_ramp_is_monotone_from_black_to_white() {
        let e: Vec<f64> = (0..=20).map(|i| i as f64 / 10.0).collect();
        let rgb = heatmap(&e, 1.0);
        assert_eq!(&rgb[0..3], &[0, 0, 0]);
        assert_eq!(&rgb[30..33], &[255, 255, 255]);
        let lum: Vec<u32> = rgb
            .chunks(3)
            .map(|c| c[0] as u32 * 2 + c[1] as u32 * 7 + c[2] as u32)
            .collect();
        assert!(lum.windows(2).all(|w| w[0] <= w[1]), "{lum:?}");
    }
}
