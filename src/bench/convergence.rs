//! `penumbra bench --convergence`: time to a given error of the whole estimate (pixel
//! antialiasing and soft shadows together), against a ground truth made by another
//! estimator: the exact light integrator with uniform random pixel positions. Four lines:
//! shadow-ray sampling and the exact integrator, each with plain sampling and with adaptive
//! sampling (whose `--spp` cap climbs the ladder).

use super::{BenchEvent, BenchRow, render_timed};
use glam::Vec3;
use penumbra_core::integrator::LightIntegrator;
use penumbra_core::prepared::PreparedScene;
use penumbra_core::render::{RenderSettings, tiles};
use penumbra_core::scene::{SamplerKind, Scene};
use std::sync::Arc;

/// What the convergence bench does.
#[derive(Clone, Debug)]
pub struct ConvergenceConfig {
    /// Pixel-sample counts of the ladder (the cap, for adaptive lines), cheapest first.
    pub ladder: Vec<u32>,
    /// Shadow samples per light triangle of the sampled lines.
    pub light_samples: u32,
    /// Noise threshold of the adaptive lines.
    pub noise_threshold: f32,
    /// Wall-time budget per line, in seconds: a line stops climbing once past it (after two
    /// rungs at least).
    pub budget_per_line: f64,
    /// Worker threads (0: one per core).
    pub threads: usize,
}

/// The ground truth: the exact light integrator with `spp` uniform random pixel samples
/// (neither the sequence nor the estimator of any measured line) under a seed no measured
/// image uses.
pub fn reference(
    scene: &Scene,
    base: &RenderSettings,
    accel: &Arc<PreparedScene>,
    spp: u32,
    threads: usize,
    progress: &mut dyn FnMut(BenchEvent),
) -> (Vec<Vec3>, f64) {
    let mut s = base.clone();
    s.light_integrator = LightIntegrator::Exact;
    s.random_pixels = true;
    s.pixel_center = false;
    s.noise_threshold = 0.0;
    s.spp = spp;
    s.seed = 0x0005_EED0_0019;
    let n = tiles(s.width, s.height).len() as u64;
    progress(BenchEvent::Start(format!("reference exact spp={spp}"), n));
    let (film, _, secs) = render_timed(scene, &s, accel, threads, progress);
    (film.mean(), secs)
}

/// The line labels, in the order [`run`] measures them.
pub fn line_labels(light_samples: u32) -> [String; 4] {
    [
        format!("sampled-{light_samples}"),
        format!("sampled-{light_samples}+adaptive"),
        "exact".into(),
        "exact+adaptive".into(),
    ]
}

/// Measures every line against `reference`.
pub fn run(
    scene: &Scene,
    base: &RenderSettings,
    accel: &Arc<PreparedScene>,
    reference: &[Vec3],
    cfg: &ConvergenceConfig,
    progress: &mut dyn FnMut(BenchEvent),
) -> Vec<BenchRow> {
    let labels = line_labels(cfg.light_samples);
    let lines = [
        (LightIntegrator::Sampled, false),
        (LightIntegrator::Sampled, true),
        (LightIntegrator::Exact, false),
        (LightIntegrator::Exact, true),
    ];
    let ntiles = tiles(base.width, base.height).len() as u64;
    let mut rows = Vec::new();
    for ((integrator, adaptive), label) in lines.into_iter().zip(labels) {
        let mut used = 0.0;
        for (k, &spp) in cfg.ladder.iter().enumerate() {
            if k >= 2 && used >= cfg.budget_per_line {
                break;
            }
            // An adaptive line's cap below 2 would be plain sampling.
            if adaptive && spp < 2 {
                continue;
            }
            let mut s = base.clone();
            s.light_integrator = integrator;
            s.light_samples = cfg.light_samples;
            s.sampler = SamplerKind::Sobol;
            s.pixel_center = false;
            s.random_pixels = false;
            s.spp = spp;
            s.seed = 0;
            s.noise_threshold = if adaptive { cfg.noise_threshold } else { 0.0 };
            s.min_spp = s.min_spp.min(spp.saturating_sub(1)).max(1);
            progress(BenchEvent::Start(format!("{label} spp={spp}"), ntiles));
            let row = super::rung(scene, &s, accel, cfg.threads, reference, &label, progress);
            used += row.seconds;
            progress(BenchEvent::Done(row.clone()));
            rows.push(row);
        }
    }
    rows
}

/// Where the rows of line `label` first reach `target`: seconds, interpolated log-log between
/// the rungs around it (see [`super::time_to`]).
pub fn time_to(rows: &[BenchRow], label: &str, target: f64) -> Option<f64> {
    super::gi::time_to(rows, label, SamplerKind::Sobol, target)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_small_convergence_bench_converges_toward_its_reference() {
        let mut scene = penumbra_core::scene::seed_scene();
        scene.ambient = 0.0;
        let mut s = RenderSettings::from_scene(&scene);
        s.width = 32;
        s.height = 24;
        s.model = penumbra_core::scene::ShadingModel::Physical;
        s.max_depth = 0;
        let accel = Arc::new(PreparedScene::new(&scene, s.light));
        let (truth, _) = reference(&scene, &s, &accel, 256, 2, &mut |_| {});
        let cfg = ConvergenceConfig {
            ladder: vec![1, 4, 16],
            light_samples: 8,
            noise_threshold: 0.003,
            budget_per_line: 60.0,
            threads: 2,
        };
        let rows = run(&scene, &s, &accel, &truth, &cfg, &mut |_| {});
        // Plain lines: 3 rungs; adaptive lines: caps 4 and 16.
        assert_eq!(rows.len(), 10);
        for label in line_labels(8) {
            let l: Vec<&BenchRow> = rows.iter().filter(|r| r.gi == label).collect();
            assert!(
                l.last().expect("rows").rel_rmse < l[0].rel_rmse,
                "{label}: {l:?}"
            );
        }
        assert!(time_to(&rows, "exact", 1.0).is_some());
    }
}
