//! Tests of rendering, one file per concept: the job, the plans, adaptive sampling, and
//! whole images (the integrator seen through the renderer).

mod adaptive;
mod images;
mod job;
mod plan;

use super::*;
use crate::prepared::PreparedScene;
use crate::scene::{LightMode, SamplerKind, Scene, ShadingModel};
use glam::Vec3;
use std::sync::Arc;

pub(super) fn small(scene: &Scene) -> RenderSettings {
    let mut s = RenderSettings::from_scene(scene);
    s.width = 96;
    s.height = 72;
    s.spp = 2;
    s.light_samples = 8;
    s
}

/// Radiance (physical, direct only) at a floor point, by the integrator with many samples.
pub(super) fn floor_point(scene: &Scene, x: f32, z: f32) -> Vec3 {
    trace(scene, glam::DVec3::new(x as f64, 1.0, z as f64), -Vec3::Y).0
}

/// Radiance (physical, direct only) along a ray, and its path signature.
pub(super) fn trace(scene: &Scene, o: glam::DVec3, d: Vec3) -> (Vec3, u64) {
    use crate::integrator::*;
    let accel = crate::prepared::PreparedScene::new(scene, LightMode::Area);
    let shade = crate::shading::ShadeParams::from_scene(scene, ShadingModel::Physical);
    let integ = Integrator {
        accel: &accel,
        shade: &shade,
        settings: SampleSettings {
            light_samples: 256,
            sampler: SamplerKind::Sobol,
            max_depth: 0,
            classify_shadows: true,
            light_integrator: Default::default(),
            russian_roulette: false,
            signatures: Some(crate::integrator::SURFACE_WEIGHT),
            gi: Default::default(),
        },
    };
    let ray = crate::geometry::Ray::new(accel.to_local(o), d);
    let mut c = RayCounts::default();
    let mut scratch = Scratch::default();
    let l =
        integ.radiance::<crate::geometry::WatertightIntersector>(ray, 1, 0, &mut c, &mut scratch);
    (l, scratch.surfaces)
}

/// Runs `plan` and returns the tiles it sent and the number of waker calls.
pub(super) fn run_plan(
    scene: &Scene,
    s: &RenderSettings,
    plan: Vec<PassPlan>,
) -> (Vec<crate::render::TileResult>, usize) {
    use std::sync::atomic::{AtomicUsize, Ordering};
    let ctx = Arc::new(RenderContext::new(scene, s));
    let mut renderer = Renderer::new(2);
    let wakes = Arc::new(AtomicUsize::new(0));
    let w = wakes.clone();
    renderer.set_waker(Arc::new(move || {
        w.fetch_add(1, Ordering::Relaxed);
    }));
    let (tx, rx) = crossbeam_channel::unbounded();
    renderer.start(ctx, plan, tx);
    let mut out = Vec::new();
    for ev in rx {
        if let RenderEvent::Tile(t) = ev {
            out.push(*t);
        }
    }
    // The driver wakes after sending Finished; the channel closes when it returns.
    (out, wakes.load(Ordering::Relaxed))
}

/// Renders with the final (non-interactive) plan and returns the film and the ray counts.
pub(super) fn render_counted(
    scene: &Scene,
    s: &RenderSettings,
) -> (Film, crate::integrator::RayCounts) {
    let ctx = Arc::new(RenderContext::new(scene, s));
    let renderer = Renderer::new(2);
    let (tx, rx) = crossbeam_channel::unbounded();
    renderer.start(ctx, final_plan(s), tx);
    let mut film = Film::new(s.width, s.height);
    let mut rays = Default::default();
    for ev in rx {
        match ev {
            RenderEvent::Tile(t) => film.merge(&t),
            RenderEvent::Finished { rays: r, .. } => rays = r,
            RenderEvent::PassDone { .. } => {}
        }
    }
    (film, rays)
}

/// Relative RMSE of `img` against `reference`.
pub(super) fn rel_rmse(img: &[Vec3], reference: &[Vec3]) -> f64 {
    crate::metrics::compare(img, reference)
        .expect("same size")
        .rel_rmse
}

/// Renders `s` with a prepared acceleration structure.
pub(super) fn render_with(scene: &Scene, s: &RenderSettings, accel: PreparedScene) -> Vec<Vec3> {
    let ctx = Arc::new(RenderContext::with_accel(scene, s, Arc::new(accel)));
    let renderer = Renderer::new(2);
    let (tx, rx) = crossbeam_channel::unbounded();
    renderer.start(ctx, final_plan(s), tx);
    let mut film = Film::new(s.width, s.height);
    for ev in rx {
        if let RenderEvent::Tile(t) = ev {
            film.merge(&t);
        }
    }
    film.mean()
}
