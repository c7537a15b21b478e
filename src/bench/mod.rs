//! `penumbra bench`: run time against error. Every sampler and intersector climbs a ladder of
//! light-sample counts; each image is compared with the exact image ([`penumbra_core::integrator::exact`]) rendered
//! with the same pixel sample positions, so only the light-sampling error is measured.
//!
//! Pixel positions are kept identical by rendering every image through the pixel centres
//! (`pixel_center`), one camera ray per pixel: the exact image is then the exact value of the very
//! same primary (and mirror) rays.

pub mod convergence;
mod csv;
pub mod gi;
mod plot;
pub mod scale;
mod stats;
mod table;

pub use csv::{csv, parse_csv};
pub use plot::{FONT, PLOT_SIZE, plot, write_outputs};
pub use stats::{loglog_slope, median, slopes, time_to};

/// `NaN`, the default of a missing column.
fn nan() -> f64 {
    f64::NAN
}

/// [`BenchRow::naive`] as the CSV's `mode` column: `naive` or `skipping`.
mod mode {
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(naive: &bool, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(if *naive { "naive" } else { "skipping" })
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<bool, D::Error> {
        match String::deserialize(d)?.as_str() {
            "naive" => Ok(true),
            "skipping" | "" => Ok(false),
            other => Err(serde::de::Error::custom(format!(
                "mode \"{other}\" is neither naive nor skipping"
            ))),
        }
    }
}
pub use table::table;

use glam::Vec3;
use penumbra_core::geometry::{IntersectorKind, ShadingPoint, WatertightIntersector};
use penumbra_core::integrator::exact::{ExactScratch, light_mean};
use penumbra_core::integrator::{LightIntegrator, RayCounts};
use penumbra_core::metrics::{Metrics, compare_masked};
use penumbra_core::prepared::PreparedScene;
use penumbra_core::radiometry::unoccluded_irradiance;
use penumbra_core::render::{
    Film, RenderContext, RenderEvent, RenderSettings, final_plan, run_to_film, tiles,
};
use penumbra_core::scene::{SamplerKind, Scene, ShadingModel};
use std::sync::Arc;
use std::time::Instant;

/// One measured image.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BenchRow {
    /// Scene name.
    pub scene: String,
    /// Light-transport model.
    pub model: ShadingModel,
    /// Light sampler.
    pub sampler: SamplerKind,
    /// Ray/triangle intersector.
    pub intersector: IntersectorKind,
    /// Samples per pixel.
    pub spp: u32,
    /// Shadow samples per light triangle.
    pub light_samples: u32,
    /// Render wall time, the median of up to [`REPEATS`] renders for a short rung (the
    /// acceleration structure is built once, outside the timing).
    pub seconds: f64,
    /// Rays traced.
    pub rays: u64,
    /// Relative RMSE of the whole image against exact.
    pub rel_rmse: f64,
    /// Relative RMSE over the penumbra pixels (NaN when the image has none; absent in CSVs
    /// written before the column existed).
    #[serde(default = "nan")]
    pub penumbra_rel_rmse: f64,
    /// Rendered without skipping (every shadow ray through the BVH; `--naive`).
    #[serde(rename = "mode", default, with = "mode")]
    pub naive: bool,
    /// Global illumination: `off` (the light-sampling bench), `path`, `radiosity` or
    /// `radiosity-unclamped` ([`gi`]); absent in older CSVs.
    #[serde(default = "gi_off")]
    pub gi: String,
}

fn gi_off() -> String {
    "off".into()
}

/// What the bench does.
#[derive(Clone, Debug)]
pub struct BenchConfig {
    /// Samplers to measure.
    pub samplers: Vec<SamplerKind>,
    /// Intersectors to measure.
    pub intersectors: Vec<IntersectorKind>,
    /// `(spp, light_samples)` rungs, cheapest first.
    pub ladder: Vec<(u32, u32)>,
    /// Wall-time budget of the sampled renders, in seconds, shared evenly by the lines; a line
    /// stops climbing once it has used its share (after at least two rungs, for a slope).
    pub budget: f64,
    /// Worker threads (0: one per core).
    pub threads: usize,
    /// Also measure every line without skipping (naive), for the naive-vs-skipping report.
    pub naive_too: bool,
}

impl BenchConfig {
    /// All samplers and intersectors, light samples 1, 2, 4, ... 256 at 1 spp.
    pub fn default_ladder() -> Vec<(u32, u32)> {
        (0..=8).map(|k| (1, 1u32 << k)).collect()
    }
}

/// Progress of a bench run.
#[derive(Clone, Debug)]
pub enum BenchEvent {
    /// A render starts: a label and its number of tiles.
    Start(String, u64),
    /// One tile done.
    Tile,
    /// A render finished.
    Done(BenchRow),
}

/// Result of a bench run.
#[derive(Clone, Debug)]
pub struct BenchResult {
    /// Wall time of the exact image.
    pub exact_seconds: f64,
    /// Pixels in the penumbra mask.
    pub penumbra_pixels: usize,
    /// The measured rows.
    pub rows: Vec<BenchRow>,
    /// The exact image (linear RGB, row-major from the top).
    pub exact: Vec<Vec3>,
}

/// Renders `settings` with a prepared acceleration structure; returns the film, rays, seconds.
pub fn render_timed(
    scene: &Scene,
    settings: &RenderSettings,
    accel: &Arc<PreparedScene>,
    threads: usize,
    progress: &mut dyn FnMut(BenchEvent),
) -> (Film, RayCounts, f64) {
    let t0 = Instant::now();
    let ctx = Arc::new(RenderContext::with_accel(scene, settings, accel.clone()));
    let (film, rays) = run_to_film(ctx, final_plan(settings), threads, |ev| {
        if let RenderEvent::Tile(_) = ev {
            progress(BenchEvent::Tile);
        }
    });
    (film, rays, t0.elapsed().as_secs_f64())
}

/// The pixels whose camera ray (through the pixel centre) hits a surface point in penumbra:
/// between 2 % and 98 % of the area lights' unoccluded irradiance reaches it.
pub fn penumbra_mask(scene: &Scene, settings: &RenderSettings, accel: &PreparedScene) -> Vec<bool> {
    let cam =
        penumbra_core::render::PinholeCamera::new(&scene.camera, settings.width, settings.height);
    let mut scratch = ExactScratch::default();
    let mut out = Vec::with_capacity((settings.width * settings.height) as usize);
    for j in 0..settings.height {
        for i in 0..settings.width {
            let ray = cam.pixel_center_ray(i, j);
            let mut pen = false;
            if let Some(hit) = accel
                .bvh
                .closest::<WatertightIntersector>(&ray, f32::INFINITY)
                && matches!(
                    accel.prims[hit.prim as usize],
                    penumbra_core::prepared::Prim::Surface(_)
                )
            {
                let tri = accel.bvh.triangle(hit.prim);
                let sp = ShadingPoint::on(tri, hit.tri.b1, hit.tri.b2, ray.d);
                let (mut e, mut open) = (0.0, 0.0);
                for lt in &accel.lights.area_tris {
                    let m = light_mean(
                        accel,
                        &accel.area_occluders[lt.light as usize],
                        &sp,
                        hit.prim,
                        &lt.tri,
                        penumbra_core::scene::ShadingModel::Physical,
                        &mut scratch,
                    );
                    e += m * lt.area as f64;
                    open += unoccluded_irradiance(sp.p, sp.n, &lt.tri);
                }
                pen = open > 0.0 && e > 0.02 * open && e < 0.98 * open;
            }
            out.push(pen);
        }
    }
    out
}

/// Runs the bench on `scene` with `base` settings (size, model, light; `pixel_center` is forced).
pub fn run(
    scene: &Scene,
    base: &RenderSettings,
    cfg: &BenchConfig,
    progress: &mut dyn FnMut(BenchEvent),
) -> BenchResult {
    let mut base = base.clone();
    base.pixel_center = true;
    let accel = Arc::new(PreparedScene::new(scene, base.light));
    let ntiles = tiles(base.width, base.height).len() as u64;
    let mut exact_s = base.clone();
    exact_s.light_integrator = LightIntegrator::Exact;
    exact_s.spp = 1;
    progress(BenchEvent::Start("exact".into(), ntiles));
    let (film, _, exact_seconds) = render_timed(scene, &exact_s, &accel, cfg.threads, progress);
    let exact = film.mean();
    let mask = penumbra_mask(scene, &base, &accel);
    let penumbra_pixels = mask.iter().filter(|m| **m).count();
    let model = base.model;
    let lines = (cfg.samplers.len() * cfg.intersectors.len()).max(1);
    let share = cfg.budget / lines as f64;
    let mut rows = Vec::new();
    let modes: &[bool] = if cfg.naive_too {
        &[false, true]
    } else {
        &[false]
    };
    for &sampler in &cfg.samplers {
        for &intersector in &cfg.intersectors {
            for &naive in modes {
                let mut used = 0.0;
                for (k, &(spp, ls)) in cfg.ladder.iter().enumerate() {
                    if k >= 2 && used >= share {
                        break;
                    }
                    let mut s = base.clone();
                    s.light_integrator = LightIntegrator::Sampled;
                    s.sampler = sampler;
                    s.intersector = intersector;
                    s.spp = spp;
                    s.light_samples = ls;
                    s.classify_shadows = !naive;
                    progress(BenchEvent::Start(
                        format!(
                            "{} {}{} spp={spp} light={ls}",
                            sampler.name(),
                            intersector.name(),
                            if naive { " naive" } else { "" }
                        ),
                        ntiles,
                    ));
                    let (film, rays, first) =
                        render_timed(scene, &s, &accel, cfg.threads, progress);
                    // A short render's time is at the mercy of the machine's noise: repeat it
                    // (the image is deterministic) and keep the median.
                    let mut times = vec![first];
                    while times.len() < REPEATS && times.iter().sum::<f64>() < REPEAT_WINDOW {
                        let quiet = &mut |_: BenchEvent| {};
                        times.push(render_timed(scene, &s, &accel, cfg.threads, quiet).2);
                    }
                    let seconds = median(&mut times);
                    used += seconds;
                    let img = film.mean();
                    let all = metric(&img, &exact, None).map_or(f64::NAN, |m| m.rel_rmse);
                    let pen = if penumbra_pixels > 0 {
                        metric(&img, &exact, Some(&mask)).map_or(f64::NAN, |m| m.rel_rmse)
                    } else {
                        f64::NAN
                    };
                    let row = BenchRow {
                        scene: scene.name.clone(),
                        model,
                        sampler,
                        intersector,
                        spp,
                        light_samples: ls,
                        seconds,
                        rays: rays.total(),
                        rel_rmse: all,
                        penumbra_rel_rmse: pen,
                        naive,
                        gi: gi_off(),
                    };
                    progress(BenchEvent::Done(row.clone()));
                    rows.push(row);
                }
            }
        }
    }
    BenchResult {
        exact_seconds,
        penumbra_pixels,
        rows,
        exact,
    }
}

/// A rung of a line measured against a `reference` image: renders `s` (again while under
/// [`REPEAT_WINDOW`], up to [`REPEATS`] times) and returns the row (`gi` labels the line), with
/// the median time and the relative RMSE.
pub(crate) fn rung(
    scene: &Scene,
    s: &RenderSettings,
    accel: &Arc<PreparedScene>,
    threads: usize,
    reference: &[glam::Vec3],
    label: &str,
    progress: &mut dyn FnMut(BenchEvent),
) -> BenchRow {
    let (film, rays, first) = render_timed(scene, s, accel, threads, progress);
    let mut times = vec![first];
    while times.len() < REPEATS && times.iter().sum::<f64>() < REPEAT_WINDOW {
        times.push(render_timed(scene, s, accel, threads, &mut |_| {}).2);
    }
    BenchRow {
        scene: scene.name.clone(),
        model: s.model,
        sampler: s.sampler,
        intersector: IntersectorKind::Watertight,
        spp: s.spp,
        light_samples: s.light_samples,
        seconds: median(&mut times),
        rays: rays.total(),
        rel_rmse: penumbra_core::metrics::compare(&film.mean(), reference)
            .map_or(f64::NAN, |m| m.rel_rmse),
        penumbra_rel_rmse: f64::NAN,
        naive: false,
        gi: label.into(),
    }
}

/// Most renders of one rung (see [`REPEAT_WINDOW`]).
pub const REPEATS: usize = 5;

/// A rung is rendered again while its renders so far took less than this many seconds in all.
pub const REPEAT_WINDOW: f64 = 1.0;

fn metric(img: &[Vec3], exact: &[Vec3], mask: Option<&[bool]>) -> Option<Metrics> {
    compare_masked(img, exact, mask).ok()
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    pub(crate) fn row(seconds: f64, rays: u64, rel_rmse: f64, naive: bool) -> BenchRow {
        BenchRow {
            scene: "t".into(),
            model: ShadingModel::Physical,
            sampler: SamplerKind::Halton,
            intersector: IntersectorKind::Watertight,
            spp: 1,
            light_samples: 1,
            seconds,
            rays,
            rel_rmse,
            penumbra_rel_rmse: f64::NAN,
            naive,
            gi: gi_off(),
        }
    }

    #[test]
    fn a_small_bench_writes_a_csv_and_a_plot() {
        let scene = penumbra_core::scene::seed_scene();
        let mut s = RenderSettings::from_scene(&scene);
        s.width = 40;
        s.height = 30;
        s.model = penumbra_core::scene::ShadingModel::Physical;
        let cfg = BenchConfig {
            samplers: vec![SamplerKind::Halton, SamplerKind::Random],
            intersectors: IntersectorKind::ALL.to_vec(),
            ladder: vec![(1, 1), (1, 4), (1, 16)],
            budget: 60.0,
            threads: 2,
            naive_too: false,
        };
        let mut tiles = 0;
        let res = run(&scene, &s, &cfg, &mut |e| {
            if matches!(e, BenchEvent::Tile) {
                tiles += 1
            }
        });
        assert_eq!(res.rows.len(), 12);
        assert!(tiles > 12);
        // More samples, less error.
        for l in res.rows.chunks(3) {
            assert!(l[2].rel_rmse < l[0].rel_rmse, "{l:?}");
        }
        let dir = tempfile::tempdir().expect("temp dir");
        write_outputs(dir.path(), &res.rows, "test").expect("outputs");
        let text = std::fs::read_to_string(dir.path().join("bench.csv")).expect("csv");
        assert!(text.starts_with(
            "scene,model,sampler,intersector,spp,light_samples,seconds,rays,rel_rmse"
        ));
        assert_eq!(text.lines().count(), 13);
        // The CSV keeps every value exactly.
        assert_eq!(parse_csv(&text).expect("parses"), res.rows);
        let png = std::fs::read(dir.path().join("bench.png")).expect("png");
        assert_eq!(&png[1..4], b"PNG");
    }

    #[test]
    fn skipping_spends_fewer_rays_for_no_more_error_than_naive() {
        let scene = penumbra_core::scene::seed_scene();
        let mut s = RenderSettings::from_scene(&scene);
        s.width = 40;
        s.height = 30;
        s.model = penumbra_core::scene::ShadingModel::Physical;
        let cfg = BenchConfig {
            samplers: vec![SamplerKind::Halton],
            intersectors: vec![IntersectorKind::Watertight],
            ladder: vec![(1, 2), (1, 8), (1, 32)],
            budget: 60.0,
            threads: 2,
            naive_too: true,
        };
        let res = run(&scene, &s, &cfg, &mut |_| {});
        assert_eq!(res.rows.len(), 6);
        let (skip, naive) = res.rows.split_at(3);
        for (a, b) in skip.iter().zip(naive) {
            assert!(!a.naive && b.naive);
            assert_eq!(a.light_samples, b.light_samples);
            assert!(
                a.rays < b.rays,
                "skipping {} rays vs naive {}",
                a.rays,
                b.rays
            );
            // Lit points are exact when skipping, so the error can only shrink (within noise).
            assert!(a.rel_rmse <= 1.1 * b.rel_rmse, "{a:?} vs {b:?}");
        }
        let csv_rows = parse_csv(&csv(&res.rows).expect("writes")).expect("parses");
        assert_eq!(csv_rows.iter().filter(|r| r.naive).count(), 3);
    }
}
