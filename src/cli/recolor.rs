//! `penumbra recolor`: a deep framebuffer (`render --deep`) re-shaded with new materials,
//! ambient and exposure, without tracing a ray.

use super::options::{check_output, parse_ks};
use super::outln;
use anyhow::{Result, anyhow, bail};
use clap::Args;
use glam::Vec3;
use penumbra_core::image_io;
use penumbra_core::render::Exactness;
use penumbra_core::render::deep::file::{self as deep_file, DeepMeta};
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(Args, Debug)]
pub struct RecolorArgs {
    /// Deep framebuffer written by `penumbra render --deep`.
    pub deep: PathBuf,
    /// Output PNG (8-bit sRGB).
    #[arg(short = 'o', long = "output")]
    pub output: PathBuf,
    /// Also write the linear re-shaded image as EXR.
    #[arg(long)]
    pub exr: Option<PathBuf>,
    /// Apply a color scheme of the scene file the render was made from (the only reason the
    /// scene file is read).
    #[arg(long)]
    pub scheme: Option<String>,
    /// The scene file for --scheme, when it moved since the render.
    #[arg(long)]
    pub scene: Option<PathBuf>,
    /// Set one material's albedo, as MATERIAL=R,G,B (linear, each in [0, 1]; repeatable).
    #[arg(long, value_name = "MATERIAL=R,G,B")]
    pub albedo: Vec<String>,
    /// Set one material's mirror coefficient, as MATERIAL=K (repeatable).
    #[arg(long, value_name = "MATERIAL=K")]
    pub ks: Vec<String>,
    /// Ambient term.
    #[arg(long)]
    pub ambient: Option<f32>,
    /// Exposure applied before the sRGB curve (PNG only).
    #[arg(long, default_value_t = 1.0)]
    pub exposure: f32,
    /// Tone curve of the PNG (clip or aces; see `render --tonemap`).
    #[arg(long, default_value = "clip", value_parser = super::render::parse_tone)]
    pub tonemap: image_io::ToneCurve,
}

/// `penumbra recolor`.
pub fn recolor(a: &RecolorArgs) -> Result<()> {
    if !(a.exposure.is_finite() && a.exposure >= 0.0) {
        bail!(
            "--exposure must be a finite number >= 0, got {}",
            a.exposure
        );
    }
    check_output(&a.output, &[&a.deep])?;
    if let Some(e) = &a.exr {
        check_output(e, &[&a.deep, &a.output])?;
    }
    super::log_to_stderr_if_stdout([Some(&a.output), a.exr.as_ref()]);
    let t_read = Instant::now();
    let (mut film, meta) = deep_file::read(&a.deep).map_err(|e| anyhow!("{e}"))?;
    let read_secs = t_read.elapsed().as_secs_f64();
    let mut new = meta.recorded.clone();
    if let Some(name) = &a.scheme {
        scheme_materials(&meta, a.scene.as_deref(), name, &mut new.shade.materials)?;
    }
    let index = |spec: &str, name: &str| {
        meta.materials
            .iter()
            .position(|m| m == name.trim())
            .ok_or_else(|| {
                anyhow!(
                    "{spec}: no material \"{name}\" in the deep framebuffer (it has: {})",
                    meta.materials.join(", ")
                )
            })
    };
    for spec in &a.albedo {
        let (name, val) = spec
            .split_once('=')
            .ok_or_else(|| anyhow!("--albedo {spec}: expected MATERIAL=R,G,B"))?;
        let c: Vec<f32> = val
            .split(',')
            .map(|x| x.trim().parse::<f32>())
            .collect::<Result<_, _>>()
            .map_err(|_| anyhow!("--albedo {spec}: \"{val}\" is not three numbers R,G,B"))?;
        if c.len() != 3
            || c.iter()
                .any(|x| !(x.is_finite() && (0.0..=1.0).contains(x)))
        {
            bail!("--albedo {spec}: expected three numbers in [0, 1]");
        }
        let i = index(&format!("--albedo {spec}"), name)?;
        new.shade.materials[i].albedo = Vec3::new(c[0], c[1], c[2]);
    }
    for spec in &a.ks {
        let (name, k) = parse_ks(spec)?;
        let i = index(&format!("--ks {spec}"), name)?;
        new.shade.materials[i].ks = k;
    }
    if let Some(x) = a.ambient {
        if !(x.is_finite() && x >= 0.0) {
            bail!("--ambient must be a finite number >= 0, got {x}");
        }
        new.shade.ambient = x;
    }
    let deep = film
        .deep
        .as_ref()
        .ok_or_else(|| anyhow!("the file holds no deep framebuffer"))?;
    let exactness = deep
        .check(&meta.recorded, &new, meta.settings.russian_roulette)
        .map_err(|why| {
            anyhow!("cannot re-shade: {why}; render again (penumbra render) with the new values")
        })?;
    let (entries, chains) = (deep.entries(), deep.chain_count());
    if exactness == Exactness::InExpectation {
        eprintln!(
            "penumbra: warning: the render used Russian roulette, whose decisions read ks: the \
             re-shaded image is unbiased but equals a fresh render only in expectation"
        );
    }
    let t0 = Instant::now();
    film.reshade(&new).map_err(|e| anyhow!("{e}"))?;
    let mean = film.mean();
    let secs = t0.elapsed().as_secs_f64();
    let s = &meta.settings;
    let text = [
        (
            "Software",
            format!("penumbra {}", env!("CARGO_PKG_VERSION")),
        ),
        (
            "penumbra:scene",
            meta.scene_file
                .as_ref()
                .map_or(meta.scene.clone(), |p| p.display().to_string()),
        ),
        (
            "penumbra:settings",
            format!(
                "{} exposure={} tone={} recolored",
                s.describe(),
                a.exposure,
                a.tonemap.name()
            ),
        ),
    ];
    image_io::write_png_toned(
        &a.output, s.width, s.height, &mean, a.exposure, a.tonemap, &text,
    )?;
    if let Some(e) = &a.exr {
        image_io::write_exr(e, s.width, s.height, &mean)?;
    }
    outln!(
        "re-shaded {}x{} ({} entries, {} material chains) in {:.2} ms, no rays traced; file read in {:.3} s",
        s.width,
        s.height,
        entries,
        chains,
        secs * 1e3,
        read_secs
    );
    Ok(())
}

/// The materials of scheme `name` of the scene the deep framebuffer was rendered from.
fn scheme_materials(
    meta: &DeepMeta,
    scene_path: Option<&Path>,
    name: &str,
    out: &mut [penumbra_core::shading::MaterialParams],
) -> Result<()> {
    let path = scene_path
        .map(Path::to_path_buf)
        .or_else(|| meta.scene_file.clone())
        .ok_or_else(|| {
            anyhow!("--scheme: the deep framebuffer names no scene file; give --scene")
        })?;
    let mut scene =
        penumbra_core::scene::open_scene(&path).map_err(|e| anyhow!("--scheme: {e}"))?;
    let names: Vec<&str> = scene.materials.iter().map(|m| m.name.as_str()).collect();
    if scene.name != meta.scene || names != meta.materials {
        bail!(
            "--scheme: {} is another scene (\"{}\" with materials {}) than the deep framebuffer's (\"{}\" with {})",
            path.display(),
            scene.name,
            names.join(", "),
            meta.scene,
            meta.materials.join(", ")
        );
    }
    if !scene.apply_scheme(name) {
        let have: Vec<&str> = scene.schemes.iter().map(|s| s.name.as_str()).collect();
        bail!(
            "--scheme: no color scheme \"{name}\" in {} (it has: {})",
            path.display(),
            if have.is_empty() {
                "none".into()
            } else {
                have.join(", ")
            }
        );
    }
    for (o, m) in out.iter_mut().zip(&scene.materials) {
        o.albedo = m.albedo;
        o.ks = m.ks;
    }
    Ok(())
}
