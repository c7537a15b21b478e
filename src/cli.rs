//! The command line (SPEC §5). Front end only: it parses, calls the library and reports.

use anyhow::{Context, Result, anyhow, bail};
use clap::{Args, Parser, Subcommand, ValueEnum};
use penumbra_core::geometry::IntersectorKind;
use penumbra_core::image_io;
use penumbra_core::integrator::LightIntegrator;
use penumbra_core::render::{Film, RenderContext, RenderEvent, RenderSettings, final_plan};
use penumbra_core::scene::{self, LightMode, SamplerKind, Scene, ShadingModel};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

/// `println!` that ignores a closed stdout (`penumbra render ... | head -1` must not panic).
macro_rules! outln {
    ($($t:tt)*) => {{
        use std::io::Write;
        let _ = writeln!(std::io::stdout(), $($t)*);
    }};
}

/// Largest number of pixels an image may have (the film keeps 36 bytes a pixel).
pub const MAX_PIXELS: u64 = 1 << 25;
/// Largest sample count per pixel or light triangle accepted.
pub const MAX_SAMPLES: u32 = 1 << 16;

#[derive(Parser, Debug)]
#[command(
    name = "penumbra",
    version,
    about = "A triangle-only ray tracer with area-light soft shadows.\n\nWith no command, opens the previewer on the embedded seed scene."
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Option<Command>,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Render a scene to PNG (and optionally EXR) without a display.
    Render(RenderArgs),
    /// Compare an image with a reference (EXR files): RMSE, relative RMSE, max and 99th-percentile
    /// relative error.
    Compare(CompareArgs),
    /// Run time against error: every sampler and intersector against the exact image.
    Bench(BenchArgs),
    /// Run the numerical-stability suite and print its table (exit status 1 on any failure).
    Stress(StressArgs),
    /// Open the previewer on a scene file.
    View {
        /// Scene file (TOML).
        scene: PathBuf,
    },
}

#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum LightArg {
    Point,
    Area,
}

#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum SamplerArg {
    Halton,
    Random,
    Stratified,
    Sobol,
}

#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum ModelArg {
    Classic,
    Physical,
}

#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum LightIntegratorArg {
    /// Shadow rays toward light samples.
    Sampled,
    /// Visible polygons in closed form (noise-free soft shadows).
    Exact,
}

#[derive(Clone, Copy, Debug, Default, ValueEnum)]
pub enum IntersectorArg {
    Seed,
    #[default]
    Watertight,
}

/// Options that select a scene's look and the render's quality (shared with other commands).
#[derive(Args, Debug, Clone, Default)]
pub struct SceneOptions {
    /// Image width in pixels (default: the scene's).
    #[arg(long)]
    pub width: Option<u32>,
    /// Image height in pixels (default: the scene's).
    #[arg(long)]
    pub height: Option<u32>,
    /// Samples per pixel (default: the scene's, or 1 with --pixel-center).
    #[arg(long)]
    pub spp: Option<u32>,
    /// Shoot every pixel sample through the pixel centre.
    #[arg(long)]
    pub pixel_center: bool,
    /// Which lights are on.
    #[arg(long, value_enum)]
    pub light: Option<LightArg>,
    /// Shadow samples per light triangle.
    #[arg(long)]
    pub light_samples: Option<u32>,
    /// Placement of light samples.
    #[arg(long, value_enum)]
    pub sampler: Option<SamplerArg>,
    /// Light-transport model.
    #[arg(long, value_enum)]
    pub model: Option<ModelArg>,
    /// Maximum number of mirror reflections.
    #[arg(long)]
    pub max_depth: Option<u32>,
    /// Ray/triangle intersector.
    #[arg(long, value_enum, default_value = "watertight")]
    pub intersector: IntersectorArg,
    /// Set every material's mirror coefficient.
    #[arg(long)]
    pub ks_all: Option<f32>,
    /// Set one material's mirror coefficient, as MATERIAL=K (repeatable).
    #[arg(long, value_name = "MATERIAL=K")]
    pub ks: Vec<String>,
    /// Ambient term.
    #[arg(long)]
    pub ambient: Option<f32>,
    /// Apply a color scheme from the scene file.
    #[arg(long)]
    pub scheme: Option<String>,
    /// Seed of all random choices.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Trace every shadow ray through the BVH (no lit/penumbra/umbra classification).
    #[arg(long)]
    pub naive: bool,
    /// Adaptive supersampling: stop sampling a pixel once the estimated relative standard error
    /// of its mean is below T (e.g. 0.01); --spp becomes the maximum. 0: off.
    #[arg(long, value_name = "T", default_value_t = 0.0)]
    pub noise_threshold: f32,
    /// Samples every pixel gets before adaptive supersampling may stop it.
    #[arg(long, default_value_t = penumbra_core::render::DEFAULT_MIN_SPP)]
    pub min_spp: u32,
    /// Russian roulette on mirror paths whose weight fell below 1 %: fewer reflection rays,
    /// unbiased, but a dim reflection of a bright light becomes fireflies.
    #[arg(long)]
    pub russian_roulette: bool,
    /// Area-light integrator: shadow-ray sampling or exact visible polygons.
    #[arg(long, value_enum)]
    pub light_integrator: Option<LightIntegratorArg>,
}

#[derive(Args, Debug)]
pub struct CompareArgs {
    /// The image to judge (EXR).
    pub image: PathBuf,
    /// The reference (EXR); relative errors divide by its values.
    pub reference: PathBuf,
    /// Write a false-color map of the per-pixel relative error (PNG).
    #[arg(long)]
    pub heatmap: Option<PathBuf>,
    /// Relative error shown as white in the heat map (default: the 99th percentile).
    #[arg(long)]
    pub heatmap_scale: Option<f64>,
}

#[derive(Args, Debug)]
pub struct BenchArgs {
    /// Scene file (TOML); the embedded seed scene when absent.
    pub scene: Option<PathBuf>,
    /// Samplers to measure (comma-separated; all by default).
    #[arg(long, value_enum, value_delimiter = ',')]
    pub samplers: Vec<SamplerArg>,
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
    #[command(flatten)]
    pub opts: SceneOptions,
}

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
    /// Worker threads (0: one per core).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    #[command(flatten)]
    pub opts: SceneOptions,
}

/// Loads a scene and applies the options: returns the scene with its overrides and the settings.
pub fn prepare(path: &Path, o: &SceneOptions) -> Result<(Scene, RenderSettings)> {
    let mut scene = scene::load_scene_file(path).map_err(|e| anyhow!("{e}"))?;
    apply_options(&mut scene, o).map(|s| (scene, s))
}

/// Applies the options to `scene` and derives the settings.
pub fn apply_options(scene: &mut Scene, o: &SceneOptions) -> Result<RenderSettings> {
    if let Some(name) = &o.scheme
        && !scene.apply_scheme(name)
    {
        let names: Vec<&str> = scene.schemes.iter().map(|s| s.name.as_str()).collect();
        bail!(
            "--scheme: no color scheme \"{name}\" in the scene (it has: {})",
            if names.is_empty() {
                "none".into()
            } else {
                names.join(", ")
            }
        );
    }
    if let Some(k) = o.ks_all {
        check_unit("--ks-all", k)?;
        for m in &mut scene.materials {
            m.ks = k;
        }
    }
    for spec in &o.ks {
        let (name, val) = spec
            .split_once('=')
            .ok_or_else(|| anyhow!("--ks {spec}: expected MATERIAL=K"))?;
        let k: f32 = val
            .trim()
            .parse()
            .map_err(|_| anyhow!("--ks {spec}: \"{val}\" is not a number"))?;
        check_unit("--ks", k)?;
        let i = scene.material_index(name.trim()).ok_or_else(|| {
            let names: Vec<&str> = scene.materials.iter().map(|m| m.name.as_str()).collect();
            anyhow!(
                "--ks {spec}: no material \"{name}\" (the scene has: {})",
                names.join(", ")
            )
        })?;
        scene.materials[i].ks = k;
    }
    if let Some(a) = o.ambient {
        if !(a.is_finite() && a >= 0.0) {
            bail!("--ambient must be a finite number >= 0, got {a}");
        }
        scene.ambient = a;
    }
    let mut s = RenderSettings::from_scene(scene);
    if let Some(w) = o.width {
        s.width = w;
    }
    if let Some(h) = o.height {
        s.height = h;
    }
    if s.width == 0 || s.height == 0 {
        bail!(
            "image size {}x{} is empty: width and height must be at least 1",
            s.width,
            s.height
        );
    }
    if s.width as u64 * s.height as u64 > MAX_PIXELS {
        bail!(
            "image size {}x{} is too large: at most {} pixels",
            s.width,
            s.height,
            MAX_PIXELS
        );
    }
    s.pixel_center = o.pixel_center;
    s.spp = o.spp.unwrap_or(if o.pixel_center { 1 } else { s.spp });
    check_count("--spp", s.spp)?;
    if let Some(l) = o.light {
        s.light = match l {
            LightArg::Point => LightMode::Point,
            LightArg::Area => LightMode::Area,
        };
    }
    if !scene.has_lights(s.light) {
        eprintln!(
            "penumbra: warning: the scene has no {:?} lights; only ambient light remains",
            s.light
        );
    }
    if let Some(n) = o.light_samples {
        s.light_samples = n;
    }
    check_count("--light-samples", s.light_samples)?;
    if let Some(x) = o.sampler {
        s.sampler = match x {
            SamplerArg::Halton => SamplerKind::Halton,
            SamplerArg::Random => SamplerKind::Random,
            SamplerArg::Stratified => SamplerKind::Stratified,
            SamplerArg::Sobol => SamplerKind::Sobol,
        };
    }
    if let Some(m) = o.model {
        s.model = match m {
            ModelArg::Classic => ShadingModel::Classic,
            ModelArg::Physical => ShadingModel::Physical,
        };
        // The physical model's ambient defaults to 0 (SPEC §3) unless given explicitly.
        if matches!(m, ModelArg::Physical) && o.ambient.is_none() {
            scene.ambient = 0.0;
        }
    }
    if let Some(d) = o.max_depth {
        if d > 64 {
            bail!("--max-depth must be at most 64, got {d}");
        }
        s.max_depth = d;
    }
    s.intersector = match o.intersector {
        IntersectorArg::Seed => IntersectorKind::Projected,
        IntersectorArg::Watertight => IntersectorKind::Watertight,
    };
    s.seed = o.seed;
    s.classify_shadows = !o.naive;
    s.russian_roulette = o.russian_roulette;
    if !(o.noise_threshold.is_finite() && o.noise_threshold >= 0.0) {
        bail!(
            "--noise-threshold must be a finite number >= 0 (0 turns adaptive sampling off), got {}",
            o.noise_threshold
        );
    }
    s.noise_threshold = o.noise_threshold;
    if o.min_spp == 0 {
        bail!("--min-spp must be at least 1");
    }
    s.min_spp = o.min_spp;
    if let Some(li) = o.light_integrator {
        s.light_integrator = match li {
            LightIntegratorArg::Sampled => LightIntegrator::Sampled,
            LightIntegratorArg::Exact => LightIntegrator::Exact,
        };
    }
    Ok(s)
}

fn check_unit(what: &str, k: f32) -> Result<()> {
    if !(k.is_finite() && (0.0..=1.0).contains(&k)) {
        bail!("{what} must lie in [0, 1], got {k}");
    }
    Ok(())
}

fn check_count(what: &str, n: u32) -> Result<()> {
    if n == 0 || n > MAX_SAMPLES {
        bail!("{what} must be between 1 and {MAX_SAMPLES}, got {n}");
    }
    Ok(())
}

/// Refuses an output path that is the input scene (or a folder), before any work is done.
pub fn check_output(output: &Path, inputs: &[&Path]) -> Result<()> {
    let resolved = resolve(output);
    for i in inputs {
        if let Ok(inp) = i.canonicalize()
            && resolved.as_deref() == Some(inp.as_path())
        {
            bail!(
                "{}: refusing to write over the input file",
                output.display()
            );
        }
    }
    if output.is_dir() {
        bail!("{}: is a directory", output.display());
    }
    let parent = output
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    if !parent.is_dir() {
        bail!(
            "{}: folder {} does not exist",
            output.display(),
            parent.display()
        );
    }
    Ok(())
}

fn resolve(p: &Path) -> Option<PathBuf> {
    if let Ok(c) = p.canonicalize() {
        return Some(c);
    }
    let parent = p
        .parent()
        .filter(|x| !x.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    Some(parent.canonicalize().ok()?.join(p.file_name()?))
}

/// `penumbra render`.
pub fn render(a: &RenderArgs) -> Result<()> {
    let (scene, settings) = prepare(&a.scene, &a.opts)?;
    if !(a.exposure.is_finite() && a.exposure >= 0.0) {
        bail!(
            "--exposure must be a finite number >= 0, got {}",
            a.exposure
        );
    }
    check_output(&a.output, &[&a.scene])?;
    if let Some(e) = &a.exr {
        check_output(e, &[&a.scene, &a.output])?;
    }
    let t0 = Instant::now();
    let film = render_with_progress(&scene, &settings, a.threads)?;
    let elapsed = t0.elapsed();
    let (film, rays) = film;
    let mean = film.mean();
    let text = [
        (
            "Software",
            format!("penumbra {}", env!("CARGO_PKG_VERSION")),
        ),
        ("penumbra:scene", a.scene.display().to_string()),
        (
            "penumbra:settings",
            format!("{} exposure={}", settings.describe(), a.exposure),
        ),
    ];
    image_io::write_png(
        &a.output,
        settings.width,
        settings.height,
        &mean,
        a.exposure,
        &text,
    )?;
    if let Some(e) = &a.exr {
        image_io::write_exr(e, settings.width, settings.height, &mean)?;
    }
    let secs = elapsed.as_secs_f64();
    outln!(
        "rays traced: {} (primary {}, shadow {}, reflection {}); {:.1} M rays/s; wall time {:.3} s",
        rays.total(),
        rays.primary,
        rays.shadow,
        rays.reflection,
        rays.total() as f64 / secs / 1e6,
        secs
    );
    let npx = settings.width as u64 * settings.height as u64;
    outln!(
        "skipped: {} shadow rays (lit or umbra), {} reflection rays (Russian roulette), {} pixel samples (adaptive; {:.2} samples per pixel taken of {})",
        rays.shadow_skipped,
        rays.reflection_skipped,
        rays.samples_skipped,
        (npx * settings.spp as u64 - rays.samples_skipped) as f64 / npx as f64,
        settings.spp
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
    scene: &Scene,
    settings: &RenderSettings,
    threads: usize,
) -> Result<(Film, penumbra_core::integrator::RayCounts)> {
    let ctx = Arc::new(RenderContext::new(scene, settings));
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

/// `penumbra compare`.
pub fn compare(a: &CompareArgs) -> Result<()> {
    let read = |p: &Path| {
        image_io::read_exr(p).map_err(|e| anyhow!("{}: cannot read the image: {e}", p.display()))
    };
    let (wa, ha, img) = read(&a.image)?;
    let (wb, hb, reference) = read(&a.reference)?;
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

/// `penumbra bench`.
pub fn bench(a: &BenchArgs) -> Result<()> {
    use penumbra::bench::{BenchConfig, BenchEvent, sampler_name, slopes};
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
    if let Some(bad) = a.ladder.iter().find(|n| **n == 0 || **n > MAX_SAMPLES) {
        bail!("--ladder: light-sample counts must be between 1 and {MAX_SAMPLES}, got {bad}");
    }
    if a.out.exists() && !a.out.is_dir() {
        bail!("{}: exists and is not a folder", a.out.display());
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
        vec![
            SamplerKind::Halton,
            SamplerKind::Random,
            SamplerKind::Stratified,
            SamplerKind::Sobol,
        ]
    } else {
        a.samplers
            .iter()
            .map(|x| match x {
                SamplerArg::Halton => SamplerKind::Halton,
                SamplerArg::Random => SamplerKind::Random,
                SamplerArg::Stratified => SamplerKind::Stratified,
                SamplerArg::Sobol => SamplerKind::Sobol,
            })
            .collect()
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
                sampler_name(*s),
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

#[derive(Args, Debug)]
pub struct StressArgs {
    /// Watertightness rays per intersector; the other tests are sized from it.
    #[arg(long, default_value_t = penumbra::stress::StressConfig::FULL_RAYS)]
    pub rays: u64,
    /// Print one JSON object keyed by intersector name instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Seed of every random choice.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Worker threads (0: one per core).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
}

/// `penumbra stress`.
pub fn stress(a: &StressArgs) -> Result<()> {
    if a.rays == 0 || a.rays > 1 << 40 {
        bail!(
            "--rays must be between 1 and {}, got {}",
            1u64 << 40,
            a.rays
        );
    }
    let cfg = penumbra::stress::StressConfig {
        rays: a.rays,
        seed: a.seed,
        threads: a.threads,
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(a.threads)
        .build()
        .context("cannot start the worker threads")?;
    // Panics are caught and counted by the suite; keep their messages to one line each.
    let default_hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|info| {
        eprintln!("penumbra stress: caught panic: {info}");
    }));
    let t0 = Instant::now();
    let report = pool.install(|| penumbra::stress::run(&cfg));
    let secs = t0.elapsed().as_secs_f64();
    std::panic::set_hook(default_hook);
    if a.json {
        outln!("{}", report.to_json());
    } else {
        outln!(
            "penumbra stress: --rays {} --seed {} ({:.1} s)\n",
            a.rays,
            a.seed,
            secs
        );
        print!("{}", report.table());
    }
    let failures = report.failures();
    if failures.is_empty() {
        if !a.json {
            outln!("\nstress: PASS");
        }
        Ok(())
    } else {
        bail!("stress: FAIL: {}", failures.join("; "))
    }
}
