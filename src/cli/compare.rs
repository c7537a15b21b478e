//! `penumbra compare`: an image against a reference.

use super::options::check_output;
use super::outln;
use anyhow::{Result, anyhow, bail};
use clap::Args;
use penumbra_core::image_io;
use std::path::{Path, PathBuf};

#[derive(Args, Debug)]
pub struct CompareArgs {
    /// The image to judge (EXR; or PNG, if the reference is one too).
    pub image: PathBuf,
    /// The reference (EXR, or PNG); relative errors divide by its values.
    pub reference: PathBuf,
    /// Write a false-color map of the per-pixel relative error (PNG).
    #[arg(long)]
    pub heatmap: Option<PathBuf>,
    /// Relative error shown as white in the heat map (default: the 99th percentile).
    #[arg(long)]
    pub heatmap_scale: Option<f64>,
}

/// `penumbra compare`.
pub fn compare(a: &CompareArgs) -> Result<()> {
    use image_io::ImageKind;
    let kind =
        |p: &Path| image_io::image_kind(p).map_err(|e| anyhow!("cannot read the image: {e}"));
    let both_png = match (kind(&a.image)?, kind(&a.reference)?) {
        (ImageKind::Exr, ImageKind::Exr) => false,
        (ImageKind::Png, ImageKind::Png) => true,
        (ka, kb) => {
            let name = |k| match k {
                ImageKind::Exr => "a linear EXR",
                ImageKind::Png => "an 8-bit sRGB PNG",
            };
            bail!(
                "{} is {} but {} is {}: a clipped 8-bit PNG cannot be turned back into \
                 radiance; compare EXR with EXR (render --exr), or PNG with PNG",
                a.image.display(),
                name(ka),
                a.reference.display(),
                name(kb)
            );
        }
    };
    let read = |p: &Path| {
        if both_png {
            image_io::read_png_values(p)
        } else {
            image_io::read_exr(p)
        }
        .map_err(|e| anyhow!("cannot read the image: {e}"))
    };
    let (wa, ha, img) = read(&a.image)?;
    let (wb, hb, reference) = read(&a.reference)?;
    if both_png {
        outln!("both images are 8-bit sRGB PNGs: comparing their sRGB values (0-1), not radiance");
    }
    if (wa, ha) != (wb, hb) {
        bail!(
            "{} is {wa}x{ha} but {} is {wb}x{hb}: the images must have the same size",
            a.image.display(),
            a.reference.display()
        );
    }
    let m = penumbra_core::metrics::compare(&img, &reference).map_err(|e| {
        anyhow!(
            "{} against {}: {e}",
            a.image.display(),
            a.reference.display()
        )
    })?;
    outln!("pixels       {}", m.pixels);
    outln!("rmse         {:.6e}", m.rmse);
    outln!(
        "rel_rmse     {:.6e}  (rmse / reference mean {:.6e})",
        m.rel_rmse,
        m.ref_mean
    );
    outln!("max_rel      {:.6e}", m.max_rel);
    outln!("p99_rel      {:.6e}", m.p99_rel);
    if let Some(out) = &a.heatmap {
        check_output(out, &[&a.image, &a.reference])?;
        let scale = a.heatmap_scale.unwrap_or(m.p99_rel);
        if !(scale.is_finite() && scale >= 0.0) {
            bail!("--heatmap-scale must be a finite number >= 0, got {scale}");
        }
        let errors = penumbra_core::metrics::relative_errors(&img, &reference)
            .map_err(|e| anyhow!("{e}"))?;
        let rgb = penumbra_core::metrics::heatmap(&errors, scale);
        let png = image_io::encode_png(
            wa,
            ha,
            &rgb,
            &[(
                "penumbra:heatmap",
                format!("relative error, white = {scale:.4e}"),
            )],
        )
        .map_err(|e| anyhow!("{}: {e}", out.display()))?;
        image_io::write_atomically(out, |f| std::io::Write::write_all(f, &png))?;
        outln!(
            "heat map     {} (black 0, white >= {scale:.3e})",
            out.display()
        );
    }
    Ok(())
}
