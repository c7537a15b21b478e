//! Everything that determines a rendered image besides the scene.

use crate::geometry::IntersectorKind;
use crate::integrator::LightIntegrator;
use crate::scene::{GiMode, LightMode, SamplerKind, Scene, ShadingModel};

/// Everything that determines a rendered image besides the scene (SPEC §5's options).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RenderSettings {
    /// Image width.
    pub width: u32,
    /// Image height.
    pub height: u32,
    /// Samples per pixel.
    pub spp: u32,
    /// Shoot every pixel sample through the pixel centre instead of spreading them.
    pub pixel_center: bool,
    /// Place pixel samples uniformly at random (independent points) instead of by the
    /// Owen-scrambled Sobol sequence: a ground truth made by a different estimator.
    #[serde(default)]
    pub random_pixels: bool,
    /// Which lights are on.
    pub light: LightMode,
    /// Shadow samples per light triangle.
    pub light_samples: u32,
    /// Light sample placement.
    pub sampler: SamplerKind,
    /// Shading model.
    pub model: ShadingModel,
    /// Maximum reflection depth.
    pub max_depth: u32,
    /// Ray/triangle intersector.
    pub intersector: IntersectorKind,
    /// Seed of every random choice.
    pub seed: u64,
    /// Area lights by shadow rays (sampled) or exactly; absent in older settings files.
    #[serde(default)]
    pub light_integrator: LightIntegrator,
    /// Skip shadow rays a point does not need (fully lit or umbra), and test penumbra shadow rays
    /// against the possible occluders only. Off: every shadow ray traverses the BVH.
    #[serde(default = "yes")]
    pub classify_shadows: bool,
    /// Adaptive supersampling: after `min_spp` samples a pixel whose estimated relative standard
    /// error (of its mean luminance) is below this threshold gets no more samples; `spp` is then
    /// the maximum. 0: off, every pixel gets `spp` samples.
    #[serde(default)]
    pub noise_threshold: f32,
    /// Samples every pixel gets before adaptive supersampling may stop it.
    #[serde(default = "default_min_spp")]
    pub min_spp: u32,
    /// Russian roulette on mirror paths whose weight has become small (see
    /// [`crate::integrator::RR_WEIGHT`]); unbiased but noisy, so off by default: every
    /// reflection with `ks > 0` is traced to `max_depth`.
    #[serde(default)]
    pub russian_roulette: bool,
    /// Global illumination (physical model only; off: SPEC §3's direct light and mirrors).
    #[serde(default)]
    pub gi: GiMode,
    /// Instant radiosity: bound each virtual point light's contribution (biased, bounded
    /// variance); off, the estimate converges to path tracing's.
    #[serde(default = "yes")]
    pub vpl_clamp: bool,
}

/// Default of [`RenderSettings::min_spp`].
pub const DEFAULT_MIN_SPP: u32 = 4;

fn default_min_spp() -> u32 {
    DEFAULT_MIN_SPP
}

fn yes() -> bool {
    true
}

impl RenderSettings {
    /// The scene's own defaults.
    pub fn from_scene(scene: &Scene) -> Self {
        let d = &scene.defaults;
        RenderSettings {
            width: scene.camera.width,
            height: scene.camera.height,
            spp: d.spp,
            pixel_center: false,
            random_pixels: false,
            light: d.light,
            light_samples: d.light_samples,
            sampler: d.sampler,
            model: d.model,
            max_depth: d.max_depth,
            intersector: IntersectorKind::Watertight,
            seed: 0,
            classify_shadows: true,
            light_integrator: LightIntegrator::Sampled,
            noise_threshold: 0.0,
            min_spp: DEFAULT_MIN_SPP,
            russian_roulette: false,
            gi: d.gi,
            vpl_clamp: true,
        }
    }

    /// A one-line description, recorded in PNG text chunks.
    pub fn describe(&self) -> String {
        let gi = match self.gi {
            GiMode::Off => String::new(),
            GiMode::Path => " gi=path".into(),
            GiMode::Radiosity if self.vpl_clamp => " gi=radiosity".into(),
            GiMode::Radiosity => " gi=radiosity no-vpl-clamp".into(),
        };
        format!(
            "{}x{} spp={}{}{} light={:?} light_samples={} sampler={:?} model={:?} max_depth={} intersector={} seed={}{}{}{}{}",
            self.width,
            self.height,
            self.spp,
            if self.pixel_center {
                " pixel-center"
            } else if self.random_pixels {
                " random-pixels"
            } else {
                ""
            },
            if self.adaptive() {
                format!(" noise-threshold={} min-spp={}", self.noise_threshold, self.min_spp)
            } else {
                String::new()
            },
            self.light,
            self.light_samples,
            self.sampler,
            self.model,
            self.max_depth,
            self.intersector.name(),
            self.seed,
            if self.classify_shadows { "" } else { " naive" },
            if self.light_integrator == LightIntegrator::Exact {
                " light-integrator=exact"
            } else {
                ""
            },
            if self.russian_roulette { " russian-roulette" } else { "" },
            gi
        )
        .to_lowercase()
    }

    /// Whether adaptive supersampling is on.
    pub fn adaptive(&self) -> bool {
        self.noise_threshold > 0.0 && self.min_spp < self.spp
    }

    /// Whether an adaptive final render starts with a probe pass of pixel centres
    /// ([`crate::render::PassPlan::probe`]): only where smooth pixels can stop (antialiased,
    /// no global illumination) and pixel positions are the scrambled sequence's (a
    /// `random_pixels` ground truth keeps its uniform positions).
    pub fn probes(&self) -> bool {
        self.adaptive()
            && !self.pixel_center
            && !self.random_pixels
            && self.gi == crate::scene::GiMode::Off
    }
}
