//! `penumbra bench --gi path|radiosity`: run time against error of global illumination. Each
//! of the four light samplers climbs a ladder of pixel samples with `--gi path`, instant
//! radiosity climbs it with and without the clamp, and every image is compared with a
//! high-sample `path` render under another seed (the ground truth), so the figures include
//! radiosity's bias.

use super::{BenchEvent, BenchRow, render_timed};
use glam::Vec3;
use penumbra_core::geometry::IntersectorKind;
use penumbra_core::prepared::PreparedScene;
use penumbra_core::render::{RenderSettings, tiles};
use penumbra_core::scene::{GiMode, SamplerKind, Scene};
use std::sync::Arc;

/// What the GI bench does.
#[derive(Clone, Debug)]
pub struct GiBenchConfig {
    /// Samplers of the `path` lines.
    pub samplers: Vec<SamplerKind>,
    /// Pixel-sample counts of the ladder, cheapest first.
    pub ladder: Vec<u32>,
    /// Wall-time budget per line, in seconds: a line stops climbing once past it (after two
    /// rungs at least).
    pub budget_per_line: f64,
    /// Worker threads (0: one per core).
    pub threads: usize,
    /// Also measure instant radiosity (clamped and not).
    pub radiosity: bool,
}

/// The ground truth: a `path` render of `spp` samples per pixel under a seed no measured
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
    s.gi = GiMode::Path;
    s.spp = spp;
    s.sampler = SamplerKind::Sobol;
    s.seed = 0x005E_ED0F_7207;
    let n = tiles(s.width, s.height).len() as u64;
    progress(BenchEvent::Start(format!("reference path spp={spp}"), n));
    let (film, _, secs) = render_timed(scene, &s, accel, threads, progress);
    (film.mean(), secs)
}

/// Measures every line against `reference`.
pub fn run(
    scene: &Scene,
    base: &RenderSettings,
    accel: &Arc<PreparedScene>,
    reference: &[Vec3],
    cfg: &GiBenchConfig,
    progress: &mut dyn FnMut(BenchEvent),
) -> Vec<BenchRow> {
    let mut lines: Vec<(SamplerKind, GiMode, bool)> = cfg
        .samplers
        .iter()
        .map(|&s| (s, GiMode::Path, true))
        .collect();
    if cfg.radiosity {
        let s = cfg.samplers.first().copied().unwrap_or(SamplerKind::Sobol);
        lines.push((s, GiMode::Radiosity, true));
        lines.push((s, GiMode::Radiosity, false));
    }
    let ntiles = tiles(base.width, base.height).len() as u64;
    let mut rows = Vec::new();
    for (sampler, gi, clamp) in lines {
        let label = match (gi, clamp) {
            (GiMode::Radiosity, true) => "radiosity",
            (GiMode::Radiosity, false) => "radiosity-unclamped",
            _ => "path",
        };
        let mut used = 0.0;
        for (k, &spp) in cfg.ladder.iter().enumerate() {
            if k >= 2 && used >= cfg.budget_per_line {
                break;
            }
            let mut s = base.clone();
            s.gi = gi;
            s.vpl_clamp = clamp;
            s.sampler = sampler;
            s.spp = spp;
            s.seed = 0;
            progress(BenchEvent::Start(
                format!(
                    "{label} {} spp={spp}",
                    penumbra_core::names::Named::name(sampler)
                ),
                ntiles,
            ));
            let row = super::rung(scene, &s, accel, cfg.threads, reference, label, progress);
            used += row.seconds;
            progress(BenchEvent::Done(row.clone()));
            rows.push(row);
        }
    }
    rows
}

/// Where the rows of one line (`gi` label and sampler) first reach `target`: seconds,
/// interpolated log-log between the rungs around it (see [`super::time_to`]).
pub fn time_to(rows: &[BenchRow], gi: &str, sampler: SamplerKind, target: f64) -> Option<f64> {
    let line: Vec<BenchRow> = rows
        .iter()
        .filter(|r| r.gi == gi && r.sampler == sampler)
        .cloned()
        .collect();
    super::time_to(&line, target, sampler, IntersectorKind::Watertight, false).map(|t| t.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_small_gi_bench_converges_toward_its_reference() {
        let mut scene = penumbra_core::scene::seed_scene();
        for m in &mut scene.materials {
            m.ks = 0.0;
        }
        scene.ambient = 0.0;
        let mut s = RenderSettings::from_scene(&scene);
        s.width = 32;
        s.height = 24;
        s.model = penumbra_core::scene::ShadingModel::Physical;
        s.light_samples = 1;
        s.max_depth = 3;
        let accel = Arc::new(PreparedScene::new(&scene, s.light));
        let (truth, _) = reference(&scene, &s, &accel, 256, 2, &mut |_| {});
        let cfg = GiBenchConfig {
            samplers: vec![SamplerKind::Sobol, SamplerKind::Random],
            ladder: vec![1, 4, 16],
            budget_per_line: 60.0,
            threads: 2,
            radiosity: true,
        };
        let rows = run(&scene, &s, &accel, &truth, &cfg, &mut |_| {});
        assert_eq!(rows.len(), 12);
        for l in rows.chunks(3) {
            // More samples, less error (radiosity's bias aside, which is far below 1 spp's noise).
            assert!(l[2].rel_rmse < l[0].rel_rmse, "{l:?}");
        }
        // The CSV keeps every value (the penumbra column is NaN here, which no row equals).
        let csv = super::super::csv(&rows).expect("writes");
        let back = super::super::parse_csv(&csv).expect("reads");
        assert_eq!(super::super::csv(&back).expect("writes"), csv);
        assert!(
            back.iter()
                .zip(&rows)
                .all(|(a, b)| a.rel_rmse == b.rel_rmse && a.gi == b.gi)
        );
        assert!(time_to(&rows, "path", SamplerKind::Sobol, 10.0).is_some());
    }
}
