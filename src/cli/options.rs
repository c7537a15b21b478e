//! Options shared by the commands that render: the scene's look and the render's quality.

use super::named::named;
use anyhow::{Result, anyhow, bail};
use clap::Args;
use penumbra_core::geometry::IntersectorKind;
use penumbra_core::integrator::LightIntegrator;
use penumbra_core::render::RenderSettings;
use penumbra_core::scene::{self, GiMode, LightMode, SamplerKind, Scene, ShadingModel};
use std::path::{Path, PathBuf};

/// Largest number of pixels an image may have (the film keeps 36 bytes a pixel).
pub const MAX_PIXELS: u64 = 1 << 25;

/// Largest sample count per pixel or light triangle accepted.
pub const MAX_SAMPLES: u32 = 1 << 16;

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
    /// Place pixel samples uniformly at random instead of by the scrambled Sobol sequence (a
    /// ground truth by a different estimator).
    #[arg(long, conflicts_with = "pixel_center")]
    pub random_pixels: bool,
    /// Which lights are on.
    #[arg(long, value_parser = named::<LightMode>())]
    pub light: Option<LightMode>,
    /// Shadow samples per light triangle (a flat light of more than 8 triangles: per triangle of
    /// its outline's fan; any other such light, or all lights of a scene with more than 8: per
    /// point, spread by a light BVH or, for a convex light under the physical model, over the
    /// cone of directions its bounding sphere subtends).
    #[arg(long)]
    pub light_samples: Option<u32>,
    /// Placement of light samples.
    #[arg(long, value_parser = named::<SamplerKind>())]
    pub sampler: Option<SamplerKind>,
    /// Light-transport model.
    #[arg(long, value_parser = named::<ShadingModel>())]
    pub model: Option<ShadingModel>,
    /// Maximum number of mirror reflections.
    #[arg(long)]
    pub max_depth: Option<u32>,
    /// Ray/triangle intersector ("seed", the original program's method, is an alias of
    /// "projected").
    #[arg(long, value_parser = named::<IntersectorKind>(), default_value = "watertight")]
    pub intersector: IntersectorKind,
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
    /// Adaptive supersampling: pixels inside one smooth surface stop after an antithetic pair;
    /// the others stop once their neighbours' estimated relative standard errors are below T
    /// (e.g. 0.01); --spp becomes the maximum. 0: off.
    #[arg(long, value_name = "T", default_value_t = 0.0)]
    pub noise_threshold: f32,
    /// Samples every pixel that is not smooth (edges, shadow boundaries, sampled light) gets
    /// before adaptive supersampling may stop it; smooth pixels stop after an antithetic pair.
    #[arg(long, default_value_t = penumbra_core::render::DEFAULT_MIN_SPP)]
    pub min_spp: u32,
    /// Russian roulette on mirror paths whose weight fell below 1 %: fewer reflection rays,
    /// unbiased, but a dim reflection of a bright light becomes fireflies.
    #[arg(long)]
    pub russian_roulette: bool,
    /// Area-light integrator: shadow-ray sampling or exact visible polygons.
    #[arg(long, value_parser = named::<LightIntegrator>())]
    pub light_integrator: Option<LightIntegrator>,
    /// Global illumination (physical model): off, path (path tracing) or radiosity (instant
    /// radiosity). Default: the scene's `[render] gi`, else off.
    #[arg(long, value_parser = named::<GiMode>())]
    pub gi: Option<GiMode>,
    /// Instant radiosity without the clamp on each virtual point light's contribution:
    /// unbiased, but with unbounded variance near corners.
    #[arg(long)]
    pub no_vpl_clamp: bool,
}

/// Loads a scene and applies the options: returns the scene with its overrides and the settings.
pub fn prepare(path: &Path, o: &SceneOptions) -> Result<(Scene, RenderSettings)> {
    let mut scene = scene::open_scene(path).map_err(|e| anyhow!("{e}"))?;
    for w in &scene.warnings {
        eprintln!("penumbra: warning: {w}");
    }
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
        let (name, k) = parse_ks(spec)?;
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
    s.random_pixels = o.random_pixels;
    s.spp = o.spp.unwrap_or(if o.pixel_center { 1 } else { s.spp });
    check_count("--spp", s.spp)?;
    if let Some(l) = o.light {
        s.light = l;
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
        s.sampler = x;
    }
    if let Some(m) = o.model {
        s.model = m;
        // The physical model's ambient defaults to 0 (SPEC §3) unless given explicitly.
        if m == ShadingModel::Physical && o.ambient.is_none() {
            scene.ambient = 0.0;
        }
    }
    if let Some(d) = o.max_depth {
        if d > 64 {
            bail!("--max-depth must be at most 64, got {d}");
        }
        s.max_depth = d;
    }
    s.intersector = o.intersector;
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
        s.light_integrator = li;
    }
    if let Some(g) = o.gi {
        if g != GiMode::Off && s.model != ShadingModel::Physical {
            bail!(
                "--gi {} applies to the physical model only: add --model physical",
                g.name()
            );
        }
        s.gi = g;
    } else if s.model != ShadingModel::Physical {
        // `--model classic` over a scene whose `[render]` asks for GI.
        s.gi = GiMode::Off;
    }
    if s.gi != GiMode::Off {
        if let Some(a) = o.ambient.filter(|a| *a != 0.0) {
            bail!(
                "--ambient {a} with --gi: global illumination replaces the ambient term (it is 0 under GI)"
            );
        }
        scene.ambient = 0.0;
    }
    s.vpl_clamp = !o.no_vpl_clamp;
    Ok(s)
}

/// A `--ks MATERIAL=K` value: the material's name and `K` in [0, 1].
pub fn parse_ks(spec: &str) -> Result<(&str, f32)> {
    let (name, val) = spec
        .split_once('=')
        .ok_or_else(|| anyhow!("--ks {spec}: expected MATERIAL=K"))?;
    let k: f32 = val
        .trim()
        .parse()
        .map_err(|_| anyhow!("--ks {spec}: \"{val}\" is not a number"))?;
    check_unit("--ks", k)?;
    Ok((name.trim(), k))
}

fn check_unit(what: &str, k: f32) -> Result<()> {
    if !(k.is_finite() && (0.0..=1.0).contains(&k)) {
        bail!("{what} must lie in [0, 1], got {k}");
    }
    Ok(())
}

pub fn check_count(what: &str, n: u32) -> Result<()> {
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
