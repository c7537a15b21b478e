//! `penumbra bench`: run time against error.

use super::named::named;
use super::options::{MAX_SAMPLES, SceneOptions, apply_options, check_count, prepare};
use super::outln;
use anyhow::{Context, Result, anyhow, bail};
use clap::Args;
use penumbra::bench::{BenchConfig, BenchEvent, slopes};
use penumbra_core::geometry::IntersectorKind;
use penumbra_core::image_io;
use penumbra_core::scene::{self, SamplerKind};
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct BenchArgs {
    /// Scene file (TOML); the embedded seed scene when absent.
    pub scene: Option<PathBuf>,
    /// Samplers to measure (comma-separated; all by default).
    #[arg(long, value_parser = named::<SamplerKind>(), value_delimiter = ',')]
    pub samplers: Vec<SamplerKind>,
    /// Wall-time budget of the sampled renders in seconds, shared by the sampler/intersector lines.
    #[arg(long, default_value_t = 120.0)]
    pub budget: f64,
    /// Light-sample counts of the ladder (comma-separated; default 1,2,4,...,256).
    #[arg(long, value_delimiter = ',')]
    pub ladder: Vec<u32>,
    /// Only redraw DIR/bench.png from an existing CSV (no rendering).
    #[arg(long, value_name = "CSV")]
    pub replot: Option<PathBuf>,
    /// Output folder for bench.csv and bench.png (created if missing).
    #[arg(long, default_value = "bench-out")]
    pub out: PathBuf,
    /// Worker threads (0: one per core).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// Measure skipping against naive tracing (every shadow ray through the BVH) and report the
    /// time and rays to reach 1 % relative RMSE for each (one sampler, halton unless
    /// --samplers is given; the watertight intersector).
    #[arg(long)]
    pub naive_vs_skipping: bool,
    /// Measure scaling instead: the seed room with a displaced sphere of each of these
    /// triangle counts (build time, bytes per triangle, closest-hit rays/s, render times);
    /// writes DIR/scale.csv and DIR/scale.png. `--scale` alone: 10,1000,...,1000000.
    #[arg(long, value_delimiter = ',', num_args = 0.., value_name = "COUNTS")]
    pub scale: Option<Vec<usize>>,
    /// With `--gi path|radiosity`: the ground truth as an EXR (a high-sample `path` render of the
    /// same scene and settings); without it one is rendered and written to DIR/gi-reference.exr.
    #[arg(long, value_name = "EXR")]
    pub reference: Option<PathBuf>,
    /// With `--gi`: samples per pixel of the rendered ground truth.
    #[arg(long, default_value_t = 1024)]
    pub reference_spp: u32,
    /// Measure convergence instead: time to 1 % and 0.5 % relative RMSE of shadow-ray
    /// sampling and of the exact integrator, each plain and adaptive (`--noise-threshold`,
    /// default 0.003; `--light-samples`, default 16), climbing `--ladder` in samples per pixel,
    /// against `--reference` (else an exact render with `--reference-spp` uniform random
    /// pixel samples, written to DIR/reference.exr).
    #[arg(long)]
    pub convergence: bool,
    #[command(flatten)]
    pub opts: SceneOptions,
}

/// The checks and set-up of a bench against a reference image (`--gi`, `--convergence`): the
/// counts, the output folder, the prepared scene.
fn against_reference(
    a: &BenchArgs,
    scene: &penumbra_core::scene::Scene,
    settings: &penumbra_core::render::RenderSettings,
) -> Result<std::sync::Arc<penumbra_core::prepared::PreparedScene>> {
    check_count("--reference-spp", a.reference_spp)?;
    if let Some(bad) = a.ladder.iter().find(|n| **n == 0 || **n > MAX_SAMPLES) {
        bail!("--ladder: sample counts must be between 1 and {MAX_SAMPLES}, got {bad}");
    }
    std::fs::create_dir_all(&a.out)
        .with_context(|| format!("{}: cannot create the folder", a.out.display()))?;
    Ok(std::sync::Arc::new(
        penumbra_core::prepared::PreparedScene::new(scene, settings.light),
    ))
}

/// Writes `DIR/bench.csv` and `DIR/bench.png` and says so.
fn write_bench(
    out: &std::path::Path,
    rows: &[penumbra::bench::BenchRow],
    title: &str,
) -> Result<()> {
    penumbra::bench::write_outputs(out, rows, title).map_err(|e| anyhow!("{e}"))?;
    outln!(
        "wrote {} and {}",
        out.join("bench.csv").display(),
        out.join("bench.png").display()
    );
    Ok(())
}

/// The ground truth of `--gi` or `--convergence`: `--reference`, checked against the bench's
/// size, or `render()`'s, written to `DIR/name`.
fn ground_truth(
    a: &BenchArgs,
    settings: &penumbra_core::render::RenderSettings,
    name: &str,
    render: impl FnOnce() -> (Vec<glam::Vec3>, f64),
) -> Result<Vec<glam::Vec3>> {
    Ok(match &a.reference {
        Some(p) => {
            let (w, h, px) = image_io::read_exr(p).map_err(|e| anyhow!("{}: {e}", p.display()))?;
            if (w, h) != (settings.width, settings.height) {
                bail!(
                    "{}: the reference is {w}x{h}, the bench renders {}x{}",
                    p.display(),
                    settings.width,
                    settings.height
                );
            }
            outln!("reference: {}", p.display());
            px
        }
        None => {
            let (px, secs) = render();
            let p = a.out.join(name);
            image_io::write_exr(&p, settings.width, settings.height, &px)
                .map_err(|e| anyhow!("{}: {e}", p.display()))?;
            outln!(
                "reference: {} spp, {secs:.1} s; wrote {}",
                a.reference_spp,
                p.display()
            );
            px
        }
    })
}

/// `penumbra bench --convergence`.
fn bench_convergence(
    a: &BenchArgs,
    scene: &penumbra_core::scene::Scene,
    settings: &penumbra_core::render::RenderSettings,
) -> Result<()> {
    use penumbra::bench::convergence as conv;
    let accel = against_reference(a, scene, settings)?;
    let light_samples = a.opts.light_samples.unwrap_or(16);
    let threshold = if settings.noise_threshold > 0.0 {
        settings.noise_threshold
    } else {
        0.003
    };
    outln!(
        "bench --convergence: {} ({}x{}, {:?}, max depth {}; sampled lines: {} light samples; adaptive: --noise-threshold {}), budget {} s",
        scene.name,
        settings.width,
        settings.height,
        settings.model,
        settings.max_depth,
        light_samples,
        threshold,
        a.budget
    );
    let truth = ground_truth(a, settings, "reference.exr", || {
        conv::reference(
            scene,
            settings,
            &accel,
            a.reference_spp,
            a.threads,
            &mut |_| {},
        )
    })?;
    let ladder: Vec<u32> = if a.ladder.is_empty() {
        (0..=6).map(|k| 1u32 << k).collect()
    } else {
        let mut l = a.ladder.clone();
        l.sort_unstable();
        l.dedup();
        l
    };
    let cfg = conv::ConvergenceConfig {
        ladder,
        light_samples,
        noise_threshold: threshold,
        budget_per_line: a.budget / 4.0,
        threads: a.threads,
    };
    let rows = conv::run(scene, settings, &accel, &truth, &cfg, &mut |ev| {
        if let BenchEvent::Done(r) = ev {
            outln!(
                "  {:<22} spp {:>4}: {:>8.3} s, rel RMSE {:.4e}",
                r.gi,
                r.spp,
                r.seconds,
                r.rel_rmse
            );
        }
    });
    outln!("time to a relative RMSE (interpolated log-log between rungs; - not reached):");
    for label in conv::line_labels(light_samples) {
        let f =
            |t: f64| conv::time_to(&rows, &label, t).map_or("-".into(), |x| format!("{x:.3} s"));
        outln!(
            "  {:<22} 1 %: {:>9}   0.5 %: {:>9}",
            label,
            f(0.01),
            f(0.005)
        );
    }
    let title = format!(
        "{}: convergence, {}x{}, {:?}",
        scene.name, settings.width, settings.height, settings.model
    )
    .to_lowercase();
    write_bench(&a.out, &rows, &title)
}

/// `penumbra bench --gi path|radiosity`: every sampler's `path` line and instant radiosity's
/// (clamped and unclamped) against a high-sample `path` render.
fn bench_gi(
    a: &BenchArgs,
    scene: &penumbra_core::scene::Scene,
    settings: &penumbra_core::render::RenderSettings,
) -> Result<()> {
    use penumbra::bench::gi;
    let accel = against_reference(a, scene, settings)?;
    let quiet = &mut |_: BenchEvent| {};
    outln!(
        "bench --gi: {} ({}x{}, max depth {}, {} light samples), budget {} s",
        scene.name,
        settings.width,
        settings.height,
        settings.max_depth,
        settings.light_samples,
        a.budget
    );
    let truth = ground_truth(a, settings, "gi-reference.exr", || {
        gi::reference(scene, settings, &accel, a.reference_spp, a.threads, quiet)
    })?;
    let samplers: Vec<SamplerKind> = if a.samplers.is_empty() {
        SamplerKind::ALL.to_vec()
    } else {
        a.samplers.clone()
    };
    let ladder: Vec<u32> = if a.ladder.is_empty() {
        (0..=8).map(|k| 1u32 << k).collect()
    } else {
        let mut l = a.ladder.clone();
        l.sort_unstable();
        l.dedup();
        l
    };
    let lines = samplers.len() + 2;
    let cfg = gi::GiBenchConfig {
        samplers: samplers.clone(),
        ladder,
        budget_per_line: a.budget / lines as f64,
        threads: a.threads,
        radiosity: true,
    };
    let rows = gi::run(scene, settings, &accel, &truth, &cfg, &mut |ev| {
        if let BenchEvent::Done(r) = ev {
            outln!(
                "  {:<20} {:<10} spp {:>4}: {:>8.3} s, rel RMSE {:.4}",
                r.gi,
                r.sampler.name(),
                r.spp,
                r.seconds,
                r.rel_rmse
            );
        }
    });
    outln!("time to a relative RMSE (interpolated; - not reached):");
    let mut keys: Vec<(String, SamplerKind)> = Vec::new();
    for r in &rows {
        if !keys.contains(&(r.gi.clone(), r.sampler)) {
            keys.push((r.gi.clone(), r.sampler));
        }
    }
    for (g, s) in &keys {
        let f = |t: f64| gi::time_to(&rows, g, *s, t).map_or("-".into(), |x| format!("{x:.2} s"));
        outln!(
            "  {:<20} {:<10} 5 %: {:>9}   1 %: {:>9}",
            g,
            s.name(),
            f(0.05),
            f(0.01)
        );
    }
    let title = format!(
        "{}: gi, {}x{}, depth {}",
        scene.name, settings.width, settings.height, settings.max_depth
    )
    .to_lowercase();
    write_bench(&a.out, &rows, &title)
}

/// `penumbra bench --scale`.
fn bench_scale(a: &BenchArgs, counts: &[usize]) -> Result<()> {
    use penumbra::bench::scale;
    let counts: Vec<usize> = if counts.is_empty() {
        scale::DEFAULT_COUNTS.to_vec()
    } else {
        counts.to_vec()
    };
    if let Some(bad) = counts.iter().find(|n| **n == 0 || **n > 20_000_000) {
        bail!("--scale: triangle counts must be between 1 and 20000000, got {bad}");
    }
    if a.out.exists() && !a.out.is_dir() {
        bail!("{}: exists and is not a folder", a.out.display());
    }
    std::fs::create_dir_all(&a.out)
        .with_context(|| format!("{}: cannot create the folder", a.out.display()))?;
    outln!("bench --scale: the seed room + a displaced sphere, 640x480, physical model");
    let rows = scale::run_scale(&counts, (640, 480), a.threads, |r| {
        outln!("  measured {} triangles", r.triangles);
    });
    outln!("{}", scale::scale_table(&rows));
    let csv = a.out.join("scale.csv");
    let text = scale::scale_csv(&rows).map_err(|e| anyhow!("{e}"))?;
    image_io::write_atomically(&csv, |f| std::io::Write::write_all(f, text.as_bytes()))?;
    let png = a.out.join("scale.png");
    let rgb = scale::scale_plot(&rows).map_err(|e| anyhow!("{e}"))?;
    let (w, h) = scale::SCALE_PLOT_SIZE;
    let data = image_io::encode_png(w, h, &rgb, &[]).map_err(|e| anyhow!("{e}"))?;
    image_io::write_atomically(&png, |f| std::io::Write::write_all(f, &data))?;
    outln!("wrote {} and {}", csv.display(), png.display());
    Ok(())
}

/// `penumbra bench`.
pub fn bench(a: &BenchArgs) -> Result<()> {
    if let Some(counts) = &a.scale {
        return bench_scale(a, counts);
    }
    let (scene, settings) = match &a.scene {
        Some(p) => prepare(p, &a.opts)?,
        None => {
            let mut scene = scene::seed_scene();
            let s = apply_options(&mut scene, &a.opts)?;
            (scene, s)
        }
    };
    if !(a.budget.is_finite() && a.budget >= 0.0) {
        bail!(
            "--budget must be a finite number of seconds >= 0, got {}",
            a.budget
        );
    }
    if a.out.exists() && !a.out.is_dir() {
        bail!("{}: exists and is not a folder", a.out.display());
    }
    if a.convergence && a.replot.is_none() {
        if settings.gi != penumbra_core::scene::GiMode::Off {
            bail!("--convergence measures direct light: drop --gi (or use `bench --gi`)");
        }
        return bench_convergence(a, &scene, &settings);
    }
    if settings.gi != penumbra_core::scene::GiMode::Off && a.replot.is_none() {
        return bench_gi(a, &scene, &settings);
    }
    if let Some(bad) = a.ladder.iter().find(|n| **n == 0 || **n > MAX_SAMPLES) {
        bail!("--ladder: light-sample counts must be between 1 and {MAX_SAMPLES}, got {bad}");
    }
    std::fs::create_dir_all(&a.out)
        .with_context(|| format!("{}: cannot create the folder", a.out.display()))?;
    if let Some(csv) = &a.replot {
        let text = std::fs::read_to_string(csv)
            .with_context(|| format!("{}: cannot read", csv.display()))?;
        let rows =
            penumbra::bench::parse_csv(&text).map_err(|e| anyhow!("{}: {e}", csv.display()))?;
        let title = rows
            .first()
            .map_or(String::new(), |r| format!("{}: {} model", r.scene, r.model));
        let png = a.out.join("bench.png");
        let rgb = penumbra::bench::plot(&rows, &title).map_err(|e| anyhow!("{e}"))?;
        let (w, h) = penumbra::bench::PLOT_SIZE;
        let data = image_io::encode_png(w, h, &rgb, &[]).map_err(|e| anyhow!("{e}"))?;
        image_io::write_atomically(&png, |f| std::io::Write::write_all(f, &data))?;
        outln!("wrote {}", png.display());
        return Ok(());
    }
    let samplers: Vec<SamplerKind> = if a.samplers.is_empty() {
        SamplerKind::ALL.to_vec()
    } else {
        a.samplers.clone()
    };
    let ladder = if a.ladder.is_empty() {
        BenchConfig::default_ladder()
    } else {
        let mut l: Vec<u32> = a.ladder.clone();
        l.sort_unstable();
        l.dedup();
        l.into_iter().map(|n| (1, n)).collect()
    };
    let (samplers, intersectors) = if a.naive_vs_skipping {
        (vec![samplers[0]], vec![IntersectorKind::Watertight])
    } else {
        (samplers, IntersectorKind::ALL.to_vec())
    };
    let cfg = BenchConfig {
        samplers: samplers.clone(),
        intersectors: intersectors.clone(),
        ladder,
        budget: a.budget,
        threads: a.threads,
        naive_too: a.naive_vs_skipping,
    };
    let bar = if std::io::IsTerminal::is_terminal(&std::io::stderr()) {
        indicatif::ProgressBar::new(1)
    } else {
        indicatif::ProgressBar::hidden()
    };
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{spinner} [{elapsed_precise}] {msg:<32} {wide_bar} {pos}/{len} tiles",
        )
        .context("progress template")?,
    );
    outln!(
        "bench: {} ({}x{}, model {:?}, light {:?}, pixel centres), budget {} s",
        scene.name,
        settings.width,
        settings.height,
        settings.model,
        settings.light,
        a.budget
    );
    let res = penumbra::bench::run(&scene, &settings, &cfg, &mut |ev| match ev {
        BenchEvent::Start(label, n) => {
            bar.reset();
            bar.set_length(n);
            bar.set_message(label);
        }
        BenchEvent::Tile => bar.inc(1),
        BenchEvent::Done(_) => {}
    });
    bar.finish_and_clear();
    outln!(
        "exact image: {:.3} s; penumbra pixels: {}",
        res.exact_seconds,
        res.penumbra_pixels
    );
    print!("{}", penumbra::bench::table(&res.rows));
    if a.naive_vs_skipping {
        let npx = (settings.width * settings.height) as f64;
        let (s, i) = (samplers[0], IntersectorKind::Watertight);
        let fmt = |x: Option<(f64, f64)>| match x {
            Some((t, n)) => format!("{t:.3} s, {:.1} rays per pixel", n / npx),
            None => "not reached".to_string(),
        };
        let skip = penumbra::bench::time_to(&res.rows, 0.01, s, i, false);
        let naive = penumbra::bench::time_to(&res.rows, 0.01, s, i, true);
        outln!(
            "time to 1 % relative RMSE: skipping {}; naive {}",
            fmt(skip),
            fmt(naive)
        );
        if let (Some((ts, ns)), Some((tn, nn))) = (skip, naive) {
            outln!(
                "skipping: {:.1}x less time, {:.1}x fewer rays ({:.1} rays per pixel saved)",
                tn / ts,
                nn / ns,
                (nn - ns) / npx
            );
        }
    }
    outln!("fitted log-log slopes (rel_rmse vs seconds; vs samples; penumbra vs samples):");
    for s in &samplers {
        for &i in &intersectors {
            let (t, n, p) = slopes(&res.rows, *s, i);
            outln!(
                "  {:<11} {:<11} {:>7.3} {:>7.3} {:>7.3}",
                s.name(),
                i.name(),
                t,
                n,
                p
            );
        }
    }
    let title = format!(
        "{}: {:?} model, {}x{} pixel centres",
        scene.name, settings.model, settings.width, settings.height
    )
    .to_lowercase();
    penumbra::bench::write_outputs(&a.out, &res.rows, &title).map_err(|e| anyhow!("{e}"))?;
    outln!(
        "wrote {} and {}",
        a.out.join("bench.csv").display(),
        a.out.join("bench.png").display()
    );
    Ok(())
}
