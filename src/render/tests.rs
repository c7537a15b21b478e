use super::*;
use crate::scene::seed_scene;
use glam::Vec3;
use std::sync::Arc;

fn small(scene: &Scene) -> RenderSettings {
    let mut s = RenderSettings::from_scene(scene);
    s.width = 96;
    s.height = 72;
    s.spp = 2;
    s.light_samples = 8;
    s
}

#[test]
fn seed_scene_renders_finite_and_plausible() {
    let mut scene = seed_scene();
    // The seed camera does not see the light itself (only its reflections): tilt it up.
    scene.camera.look_at = glam::DVec3::new(0.0, 2.4, -0.6);
    let mut s = small(&scene);
    s.pixel_center = true;
    for model in [ShadingModel::Classic, ShadingModel::Physical] {
        s.model = model;
        scene.ambient = if model == ShadingModel::Physical {
            0.0
        } else {
            0.08
        };
        let film = render_image(&scene, &s, 2);
        let img = film.mean();
        assert!(
            img.iter().all(|p| p.is_finite() && p.min_element() >= 0.0),
            "{model:?}: non-finite pixel"
        );
        assert_eq!(film.nonfinite, 0);
        if model == ShadingModel::Classic {
            // The classic model does not conserve energy (albedo + ks may exceed 1, so mirror
            // chains can outshine the light); only the physical model promises the next check.
            continue;
        }
        // The light is the brightest thing visible: no pixel exceeds its radiance (12), and the
        // pixels that see it reach it.
        let le = 12.0f32;
        let max = img.iter().map(|p| p.max_element()).fold(0.0f32, f32::max);
        assert!(
            max <= le * (1.0 + 1e-5),
            "{model:?}: a pixel ({max}) is brighter than the light"
        );
        assert!(
            max >= le * (1.0 - 1e-5),
            "{model:?}: no pixel sees the light at full radiance ({max})"
        );
        let brightest_non_light = img
            .iter()
            .filter(|p| p.max_element() < le * 0.999)
            .map(|p| p.max_element())
            .fold(0.0f32, f32::max);
        assert!(brightest_non_light < le);
    }
}

/// Radiance (physical, direct only) at a floor point, by the integrator with many samples.
fn floor_point(scene: &Scene, x: f32, z: f32) -> Vec3 {
    use crate::integrator::*;
    let accel = crate::accel::Accel::new(scene, LightMode::Area);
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
        },
    };
    let o = accel.to_local(glam::DVec3::new(x as f64, 1.0, z as f64));
    let ray = crate::geometry::Ray::new(o, -Vec3::Y);
    let mut c = RayCounts::default();
    integ.radiance::<crate::geometry::WatertightIntersector>(
        ray,
        1,
        0,
        &mut c,
        &mut Scratch::default(),
    )
}

#[test]
fn point_under_the_hexahedron_is_darker_than_a_lit_floor_point() {
    let mut scene = seed_scene();
    scene.ambient = 0.0;
    let under = floor_point(&scene, 0.0, -0.6);
    let lit = floor_point(&scene, 1.2, 1.0);
    assert!(lit.x > 0.0);
    assert!(under.x < 0.5 * lit.x, "under {under} lit {lit}");
}

#[test]
fn deterministic_across_thread_counts() {
    let scene = seed_scene();
    let mut s = small(&scene);
    for sampler in [
        SamplerKind::Halton,
        SamplerKind::Random,
        SamplerKind::Stratified,
        SamplerKind::Sobol,
    ] {
        s.sampler = sampler;
        let a = render_image(&scene, &s, 1).mean();
        let b = render_image(&scene, &s, 3).mean();
        let ab: Vec<u32> = a
            .iter()
            .flat_map(|p| p.to_array().map(f32::to_bits))
            .collect();
        let bb: Vec<u32> = b
            .iter()
            .flat_map(|p| p.to_array().map(f32::to_bits))
            .collect();
        assert!(
            ab == bb,
            "{sampler:?}: images differ between 1 and 3 threads"
        );
    }
    // A different seed gives a different image.
    let a = render_image(&scene, &s, 2).mean();
    s.seed = 99;
    let b = render_image(&scene, &s, 2).mean();
    assert_ne!(a, b);
}

#[test]
fn passes_accumulate_to_the_same_mean_as_one_pass() {
    let scene = seed_scene();
    let mut s = small(&scene);
    s.spp = 8;
    let ctx = Arc::new(RenderContext::new(&scene, &s));
    let renderer = Renderer::new(2);
    let (tx, rx) = crossbeam_channel::unbounded();
    let plan: Vec<PassPlan> = pass_plan(&s).into_iter().filter(|p| !p.preview).collect();
    assert_eq!(plan.iter().map(|p| p.samples.len() as u32).sum::<u32>(), 8);
    renderer.start(ctx, plan, tx);
    let mut film = Film::new(s.width, s.height);
    for ev in rx {
        if let RenderEvent::Tile(t) = ev {
            film.merge(&t);
        }
    }
    let one = render_image(&scene, &s, 2);
    for (a, b) in film.mean().iter().zip(one.mean()) {
        assert!((*a - b).abs().max_element() <= 1e-5 * (1.0 + b.max_element()));
    }
    assert_eq!(film.samples(0, 0), 8);
}

#[test]
fn cancellation_stops_a_render_within_one_tile() {
    let scene = seed_scene();
    let mut s = RenderSettings::from_scene(&scene);
    s.spp = 64; // long enough that it cannot finish before the cancel
    let ctx = Arc::new(RenderContext::new(&scene, &s));
    let renderer = Renderer::new(2);
    let (tx, rx) = crossbeam_channel::unbounded();
    let generation = renderer.start(ctx, vec![PassPlan::full(&s)], tx);
    // Wait for the first tile, then cancel.
    let first = rx.recv().unwrap();
    assert!(matches!(first, RenderEvent::Tile(_)));
    renderer.cancel();
    let mut tiles_after = 0;
    let mut finished = None;
    for ev in rx.iter() {
        match ev {
            RenderEvent::Tile(t) => {
                assert_eq!(t.generation, generation);
                tiles_after += 1;
            }
            RenderEvent::Finished {
                completed,
                generation: g,
                ..
            } => {
                assert_eq!(g, generation);
                finished = Some(completed);
            }
            RenderEvent::PassDone { .. } => panic!("a cancelled pass must not complete"),
        }
    }
    assert_eq!(finished, Some(false));
    // Each of the 2 workers may finish at most the tile it was in when cancelled... and a tile
    // polls the flag per row, so usually none.
    assert!(
        tiles_after <= 2,
        "{tiles_after} tiles arrived after the cancel"
    );
    let total = tiles(s.width, s.height).len();
    assert!(tiles_after + 1 < total);
}

#[test]
fn a_new_job_supersedes_the_old_generation() {
    let scene = seed_scene();
    let s = small(&scene);
    let ctx = Arc::new(RenderContext::new(&scene, &s));
    let renderer = Renderer::new(2);
    let (tx, rx) = crossbeam_channel::unbounded();
    let g1 = renderer.start(ctx.clone(), vec![PassPlan::full(&s)], tx.clone());
    let g2 = renderer.start(ctx, vec![PassPlan::full(&s)], tx);
    assert!(g2 > g1);
    assert_eq!(renderer.generation(), g2);
    let mut done = std::collections::HashMap::new();
    for ev in rx {
        if let RenderEvent::Finished {
            generation,
            completed,
            ..
        } = ev
        {
            done.insert(generation, completed);
        }
    }
    assert_eq!(done.get(&g2), Some(&true));
    assert_eq!(done.get(&g1), Some(&false));
}

#[test]
fn pass_plan_covers_every_sample_once() {
    let scene = seed_scene();
    let mut s = RenderSettings::from_scene(&scene);
    for spp in [1, 2, 3, 16, 100] {
        s.spp = spp;
        let plan = pass_plan(&s);
        let mut next = 0;
        for p in plan.iter().filter(|p| !p.preview) {
            assert_eq!(p.samples.start, next);
            next = p.samples.end;
        }
        assert_eq!(next, spp);
    }
}

#[test]
fn shadow_classification_keeps_the_answer() {
    // Skipping shadow rays (lit: closed form; umbra: zero; penumbra: candidates only) must give
    // the same expected image as tracing every shadow ray through the BVH.
    let mut scene = seed_scene();
    scene.ambient = 0.0;
    let mut s = RenderSettings::from_scene(&scene);
    s.width = 40;
    s.height = 30;
    s.pixel_center = true;
    s.model = ShadingModel::Physical;
    s.light_samples = 16;
    s.spp = 64;
    s.sampler = SamplerKind::Sobol;
    s.classify_shadows = true;
    let fast = render_image(&scene, &s, 2);
    s.classify_shadows = false;
    let naive = render_image(&scene, &s, 2);
    let (a, b) = (fast.mean(), naive.mean());
    let mean_b: f32 = b.iter().map(|p| p.element_sum()).sum::<f32>() / b.len() as f32;
    let mse: f32 = a
        .iter()
        .zip(&b)
        .map(|(x, y)| (*x - *y).length_squared())
        .sum::<f32>()
        / a.len() as f32;
    let rel_rmse = mse.sqrt() / mean_b;
    assert!(
        rel_rmse < 0.01,
        "classified vs naive: relative RMSE {rel_rmse}"
    );
    let mean_a: f32 = a.iter().map(|p| p.element_sum()).sum::<f32>() / a.len() as f32;
    assert!(
        (mean_a - mean_b).abs() / mean_b < 2e-3,
        "image means {mean_a} vs {mean_b}"
    );
}

#[test]
fn point_light_occluder_sets_keep_hard_shadows() {
    let scene = seed_scene();
    let mut s = small(&scene);
    s.light = LightMode::Point;
    s.classify_shadows = true;
    let a = render_image(&scene, &s, 2).mean();
    s.classify_shadows = false;
    let b = render_image(&scene, &s, 2).mean();
    // Same shadow rays, fewer triangles tested: the images are identical.
    assert_eq!(a, b);
}
