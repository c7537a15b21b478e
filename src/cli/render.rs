//! `penumbra render`: a scene to PNG (and EXR) without a display.

use super::options::{SceneOptions, check_output, prepare};
use super::outln;
use anyhow::{Context, Result, bail};
use clap::Args;
use penumbra_core::image_io;
use penumbra_core::render::deep::file::{self as deep_file, DeepMeta};
use penumbra_core::render::{
    Film, RenderContext, RenderEvent, RenderSettings, Reshade, final_plan,
};
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

#[derive(Args, Debug)]
pub struct RenderArgs {
    /// Scene file (TOML).
    pub scene: PathBuf,
    /// Output PNG (8-bit sRGB).
    #[arg(short = 'o', long = "output")]
    pub output: PathBuf,
    /// Also write the linear estimate as EXR.
    #[arg(long)]
    pub exr: Option<PathBuf>,
    /// Exposure applied before the sRGB curve (PNG only).
    #[arg(long, default_value_t = 1.0)]
    pub exposure: f32,
    /// Tone curve of the PNG: clip (values above 1 are white) or aces (Narkowicz's fit of the
    /// ACES filmic curve). The EXR stays linear.
    #[arg(long, default_value = "clip", value_parser = parse_tone)]
    pub tonemap: image_io::ToneCurve,
    /// Worker threads (0: one per core).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// Also write the deep framebuffer (for `penumbra recolor`).
    #[arg(long, value_name = "OUT.pdeep")]
    pub deep: Option<PathBuf>,
    /// Also write the samples each pixel took as a gray PNG (black 0, white --spp): where
    /// adaptive sampling spent them.
    #[arg(long, value_name = "OUT.png")]
    pub spp_map: Option<PathBuf>,
    #[command(flatten)]
    pub opts: SceneOptions,
}

/// A `--tonemap` value.
pub fn parse_tone(s: &str) -> Result<image_io::ToneCurve, String> {
    image_io::ToneCurve::parse(s).ok_or_else(|| {
        let names: Vec<&str> = image_io::ToneCurve::ALL.iter().map(|c| c.name()).collect();
        format!("unknown tone curve \"{s}\" (one of: {})", names.join(", "))
    })
}

/// `penumbra render`.
pub fn render(a: &RenderArgs) -> Result<()> {
    let t_load = Instant::now();
    let (scene, settings) = prepare(&a.scene, &a.opts)?;
    let load_secs = t_load.elapsed().as_secs_f64();
    if !(a.exposure.is_finite() && a.exposure >= 0.0) {
        bail!(
            "--exposure must be a finite number >= 0, got {}",
            a.exposure
        );
    }
    check_output(&a.output, &[&a.scene])?;
    super::log_to_stderr_if_stdout([
        Some(&a.output),
        a.exr.as_ref(),
        a.deep.as_ref(),
        a.spp_map.as_ref(),
    ]);
    let ext = |p: &std::path::Path, e: &str| {
        p.extension()
            .is_some_and(|x| x.to_string_lossy().eq_ignore_ascii_case(e))
    };
    if ext(&a.output, "exr") {
        bail!(
            "{}: --output writes an 8-bit PNG; give the EXR with --exr (and a .png for -o)",
            a.output.display()
        );
    }
    if let Some(e) = &a.exr {
        check_output(e, &[&a.scene, &a.output])?;
    }
    if let Some(d) = &a.deep {
        check_output(d, &[&a.scene, &a.output])?;
    }
    let t_build = Instant::now();
    let mut ctx = RenderContext::new(&scene, &settings);
    if a.deep.is_some() {
        ctx = ctx
            .with_deep()
            .map_err(|e| anyhow::anyhow!("--deep: {e}"))?;
    }
    let ctx = Arc::new(ctx);
    let build_secs = t_build.elapsed().as_secs_f64();
    outln!(
        "scene: {} triangles, {} area and {} point lights; loaded in {:.3} s, acceleration built in {:.3} s",
        scene.surface_count(),
        scene.area_lights.len(),
        scene.point_lights.len(),
        load_secs,
        build_secs
    );
    let t0 = Instant::now();
    let (film, rays) = render_with_progress(ctx, &settings, a.threads)?;
    let elapsed = t0.elapsed();
    let mean = film.mean();
    let text = [
        (
            "Software",
            format!("penumbra {}", env!("CARGO_PKG_VERSION")),
        ),
        ("penumbra:scene", a.scene.display().to_string()),
        (
            "penumbra:settings",
            format!(
                "{} exposure={} tone={}",
                settings.describe(),
                a.exposure,
                a.tonemap.name()
            ),
        ),
    ];
    image_io::write_png_toned(
        &a.output,
        settings.width,
        settings.height,
        &mean,
        a.exposure,
        a.tonemap,
        &text,
    )?;
    if let Some(e) = &a.exr {
        image_io::write_exr(e, settings.width, settings.height, &mean)?;
    }
    if let Some(p) = &a.spp_map {
        // Samples per pixel as gray: black 0, white `--spp` (linear in the count, written
        // without the sRGB curve's distortion by passing the sRGB-decoded level).
        let spp = settings.spp.max(1) as f32;
        let levels: Vec<glam::Vec3> = (0..settings.height)
            .flat_map(|y| (0..settings.width).map(move |x| (x, y)))
            .map(|(x, y)| {
                let v = film.samples(x, y) as f32 / spp;
                let v = v.min(1.0);
                let linear = if v <= 0.04045 {
                    v / 12.92
                } else {
                    ((v + 0.055) / 1.055).powf(2.4)
                };
                glam::Vec3::splat(linear)
            })
            .collect();
        image_io::write_png_toned(
            p,
            settings.width,
            settings.height,
            &levels,
            1.0,
            image_io::ToneCurve::Clip,
            &text,
        )?;
    }
    if let Some(path) = &a.deep {
        let meta = DeepMeta {
            scene: scene.name.clone(),
            scene_file: a.scene.canonicalize().ok(),
            settings: settings.clone(),
            materials: scene.materials.iter().map(|m| m.name.clone()).collect(),
            recorded: Reshade::from_scene(&scene, &settings),
        };
        deep_file::write(path, &film, &meta).map_err(|e| anyhow::anyhow!("--deep: {e}"))?;
        if let Some(d) = &film.deep {
            let size = std::fs::metadata(path).map(|m| m.len()).unwrap_or(0);
            outln!(
                "deep framebuffer: {} entries over {} material chains, {:.1} MB in memory, {:.1} MB in {}",
                d.entries(),
                d.chain_count(),
                d.heap_bytes() as f64 / 1e6,
                size as f64 / 1e6,
                path.display()
            );
        }
    }
    let secs = elapsed.as_secs_f64();
    use penumbra::format::count;
    outln!(
        "rays traced: {} (primary {}, shadow {}, reflection {}{}); {:.1} M rays/s; wall time {:.3} s",
        count(rays.total()),
        count(rays.primary),
        count(rays.shadow),
        count(rays.reflection),
        if rays.indirect > 0 {
            format!(", indirect {}", count(rays.indirect))
        } else {
            String::new()
        },
        rays.total() as f64 / secs / 1e6,
        secs
    );
    let npx = settings.width as u64 * settings.height as u64;
    outln!(
        "skipped: {} shadow rays (lit or umbra), {} reflection rays (Russian roulette), {} pixel samples (adaptive; {:.2} samples per pixel taken of {}{})",
        count(rays.shadow_skipped),
        count(rays.reflection_skipped),
        count(rays.samples_skipped),
        (npx * settings.spp as u64 - rays.samples_skipped) as f64 / npx as f64,
        settings.spp,
        if rays.probes_dropped > 0 {
            format!(
                ", and {:.2} per pixel of centre probes dropped",
                rays.probes_dropped as f64 / npx as f64
            )
        } else {
            String::new()
        }
    );
    if film.nonfinite > 0 {
        eprintln!(
            "penumbra: warning: {} non-finite samples were dropped",
            film.nonfinite
        );
    }
    Ok(())
}

/// Renders in one pass with a progress bar on a terminal.
pub fn render_with_progress(
    ctx: Arc<RenderContext>,
    settings: &RenderSettings,
    threads: usize,
) -> Result<(Film, penumbra_core::integrator::RayCounts)> {
    let plan = final_plan(settings);
    let ntiles = penumbra_core::render::tiles(settings.width, settings.height).len() as u64
        * plan.len() as u64;
    let bar = if std::io::IsTerminal::is_terminal(&std::io::stderr()) {
        indicatif::ProgressBar::new(ntiles)
    } else {
        indicatif::ProgressBar::hidden()
    };
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{spinner} [{elapsed_precise}] {wide_bar} {pos}/{len} tiles (eta {eta})",
        )
        .context("progress template")?,
    );
    let (film, rays) = penumbra_core::render::run_to_film(ctx, plan, threads, |ev| {
        if let RenderEvent::Tile(_) = ev {
            bar.inc(1);
        }
    });
    bar.finish_and_clear();
    Ok((film, rays))
}
