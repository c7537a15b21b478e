//! The integrator: radiance along camera rays. A [`Path`] is advanced one hit at a time
//! ([`path`]), many paths trace together as packets ([`packets`]); at each hit the direct
//! light ([`direct`]) comes from point lights, from area lights by classification and shadow
//! rays ([`area`]) or exactly ([`exact`]).

mod area;
mod cone;
mod counts;
mod direct;
pub mod exact;
mod gi;
mod group;
mod packets;
mod path;
mod radiosity;
mod record;

pub use counts::RayCounts;
pub use gi::{GI_RR_DEPTH, cosine_hemisphere};
pub use path::{GEO_VERTICES, GeoPoint, Path, SURFACE_WEIGHT, surface_weight};
pub use radiosity::{VPL_CLAMP, VPL_PATHS, Vpl, VplSets, trace_vpls};
pub use record::{DeepLayout, MAX_SLOTTED_LIGHTS, Recorder, Term, light_factors};

use crate::geometry::fan::{Fan, Segments};
use crate::prepared::PreparedScene;
pub use crate::scene::GiMode;
use crate::scene::SamplerKind;
use crate::shading::ShadeParams;
use exact::ExactScratch;
use glam::Vec2;

crate::named_enum! {
    /// Which light integrator the renderer uses for area lights.
    #[derive(Default)]
    pub enum LightIntegrator: "light integrator" {
        /// Shadow rays toward sample points (SPEC §3's estimator).
        #[default]
        Sampled = "sampled",
        /// The visible polygons in closed form / by quadrature (no noise).
        Exact = "exact",
    }
}

/// Sampling settings of the integrator.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SampleSettings {
    /// Shadow samples per light triangle (per triangle of the polygon's fan for a large flat
    /// light, per group for [`crate::lights::Lights::groups`]).
    pub light_samples: u32,
    /// Light sample placement.
    pub sampler: SamplerKind,
    /// Maximum number of reflections.
    pub max_depth: u32,
    /// Classify each light triangle per shading point (lit / penumbra / umbra) and trace shadow
    /// rays only in the penumbra, against the possible occluders only.
    pub classify_shadows: bool,
    /// Area lights by shadow rays or exactly ([`crate::integrator::exact`]).
    pub light_integrator: LightIntegrator,
    /// Russian roulette on low-weight mirror paths (see [`RR_WEIGHT`]).
    pub russian_roulette: bool,
    /// Compute each path's surface signature ([`Path::surfaces`]), counting the surfaces met
    /// while the path's weight is at least this ([`surface_weight`]); only adaptive sampling
    /// reads it, so other renders skip the hashing (None: every signature is 1).
    pub signatures: Option<f32>,
    /// Global illumination.
    pub gi: GiMode,
}

/// Russian roulette threshold (opt-in, [`SampleSettings::russian_roulette`]): a mirror path whose
/// weight (product of the `ks` so far) falls below this continues with probability
/// `weight / RR_WEIGHT` and, if it does, with its weight raised to `RR_WEIGHT`, so the expected
/// contribution is unchanged (unbiased). It is not the default: mirror paths carry no noise of
/// their own, and roulette turns a dim reflection of a bright light into fireflies (README,
/// Skipping, has the figures).
pub const RR_WEIGHT: f32 = 0.01;

/// Above this many occluder candidates, penumbra shadow rays go through the light's occluder BVH
/// instead of a loop over the candidates.
const PACKET_CANDIDATES: usize = 4;

/// Up to this many occluder candidates, penumbra shadow rays (which share their origin) go to
/// the [`Fan`]: three dot products per candidate and ray, in vector lanes across the rays.
/// The gather's cap: a list longer than that is incomplete (cap + 1), so never the fan's.
const FAN_CANDIDATES: usize = crate::visibility::GATHER_CAP;

/// Traces radiance for one scene, shading parameters and sampling settings.
pub struct Integrator<'a> {
    /// Geometry and lights.
    pub accel: &'a PreparedScene,
    /// Materials, ambient, model.
    pub shade: &'a ShadeParams,
    /// Sample counts and placement.
    pub settings: SampleSettings,
}

/// Bits of [`Scratch::primary_class`]: what the lights looked like from the camera ray's first
/// hit. A point light counts as lit or umbra by its shadow ray; an area light triangle by its
/// classification (unclassified, e.g. `--naive`, counts as penumbra).
pub mod class_bits {
    /// Some light fully visible.
    pub const LIT: u8 = 1;
    /// Some light partly hidden (or not classified).
    pub const PENUMBRA: u8 = 2;
    /// Some light wholly hidden.
    pub const UMBRA: u8 = 4;
}

/// Reusable per-thread buffers.
#[derive(Default)]
pub struct Scratch {
    /// After [`Integrator::radiance`]: the [`class_bits`] of the first hit (0: no light
    /// reaches it, or the ray hit a light or nothing).
    pub primary_class: u8,
    /// After [`Integrator::radiance`]: a hash of the surfaces the path met while its weight
    /// was at least [`SampleSettings::signatures`] (never 0). Two samples with different
    /// signatures saw different surfaces, so an edge lies between them even where their
    /// colors agree.
    pub surfaces: u64,
    /// When present, paths record their terms for the deep framebuffer here.
    pub record: Option<Recorder>,
    /// With [`Self::record`] per light: each light's term at the last shading point.
    light_terms: Vec<(u32, glam::Vec3)>,
    classes: u8,
    /// Whether a light term at the current shading point came from random samples (shadow
    /// rays in penumbra, a light BVH's picks): reset with [`Self::classes`].
    noisy: bool,
    points: Vec<Vec2>,
    candidates: Vec<u32>,
    segments: Segments,
    weights: Vec<f32>,
    /// A light BVH's cluster weights at the current shading point.
    cut: crate::lights::ClusterWeights,
    blocked: Vec<bool>,
    fan: Fan,
    poly_candidates: Vec<u32>,
    /// A convex emitter's silhouette edges (indices, then vertex pairs), and the edges clipped
    /// to the horizon (the exact integrator's closed form).
    silhouette_ids: Vec<u32>,
    silhouette_pairs: Vec<[u32; 2]>,
    silhouette_edges64: Vec<[glam::DVec3; 2]>,
    exact: ExactScratch,
    live: Vec<u32>,
    mis: gi::MisScratch,
    /// Path tracing's vertices leave a flat light's lit closed form for later (it runs for a
    /// whole round in vector lanes): the lights so left at the current shading point, which
    /// then add nothing to the direct term returned.
    defer_lit: bool,
    deferred_lit: Vec<u32>,
    gi: gi::GiQueues,
    /// Instant radiosity's VPL sets for the pixel samples being traced (`--gi radiosity`).
    pub vpls: VplSets,
}
