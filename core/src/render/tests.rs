use super::*;
use crate::prepared::PreparedScene;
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
    trace(scene, glam::DVec3::new(x as f64, 1.0, z as f64), -Vec3::Y).0
}

/// Radiance (physical, direct only) along a ray, and its path signature.
fn trace(scene: &Scene, o: glam::DVec3, d: Vec3) -> (Vec3, u64) {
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
            signatures: true,
        },
    };
    let ray = crate::geometry::Ray::new(accel.to_local(o), d);
    let mut c = RayCounts::default();
    let mut scratch = Scratch::default();
    let l =
        integ.radiance::<crate::geometry::WatertightIntersector>(ray, 1, 0, &mut c, &mut scratch);
    (l, scratch.surfaces)
}

#[test]
fn path_signatures_tell_surfaces_and_shadows_apart() {
    let scene = seed_scene();
    let down = |x: f64, z: f64| trace(&scene, glam::DVec3::new(x, 1.0, z), -Vec3::Y);
    // Lit points on the floor's two triangles (either side of its diagonal x / 2 = z / 3).
    let (a, sa) = down(1.5, -2.0);
    let (b, sb) = down(-1.5, 2.0);
    assert!(a.x > 0.0 && b.x > 0.0);
    assert_eq!(sa, sb, "one surface, two triangles");
    // Under the hexahedron: the same surface, but the light is (partly) hidden.
    let (_, su) = down(0.0, -0.6);
    assert_ne!(su, sa, "a shadow's edge is an edge");
    // The back wall.
    let (_, sw) = trace(&scene, glam::DVec3::new(0.0, 1.0, 0.0), -Vec3::Z);
    assert_ne!(sw, sa);
    assert_ne!(sw, su);
    assert!(sa != 0 && su != 0 && sw != 0);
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
        // The first pass of a big image is a blocky preview; reduced passes are only previews.
        assert_eq!(plan[0].scale, PREVIEW_SCALE);
        assert!(plan.iter().all(|p| p.scale == 1 || p.preview));
    }
    // A small image needs no blocky preview.
    s.width = 40;
    s.height = 30;
    assert!(pass_plan(&s).iter().all(|p| p.scale == 1));
}

/// Runs `plan` and returns the tiles it sent and the number of waker calls.
fn run_plan(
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

#[test]
fn a_reduced_pass_traces_one_ray_through_the_centre_of_each_block() {
    // A scale-2 pass through block centres sees exactly what a half-size image sees through its
    // pixel centres (a point light: no random light samples). The blocks of an odd size clip at
    // the image's edge and still cover it.
    let scene = seed_scene();
    let mut s = small(&scene);
    s.light = crate::scene::LightMode::Point;
    s.pixel_center = true;
    s.spp = 1;
    let plan = vec![PassPlan {
        samples: 0..1,
        light_samples: 1,
        preview: true,
        scale: 2,
    }];
    let (tiles, _) = run_plan(&scene, &s, plan);
    let mut half = s.clone();
    half.width /= 2;
    half.height /= 2;
    let reference = render_image(&scene, &half, 1);
    let mut covered = 0;
    for t in &tiles {
        assert_eq!(t.scale, 2);
        for ty in 0..t.tile.h {
            for tx in 0..t.tile.w {
                let k = (ty * t.tile.w + tx) as usize;
                assert_eq!(t.n[k], 1);
                let want = reference.pixel(t.tile.x0 + tx, t.tile.y0 + ty);
                assert!(
                    (t.sum[k] - want).abs().max_element() <= 1e-6 * (1.0 + want.max_element()),
                    "block ({}, {}): {} vs {want}",
                    t.tile.x0 + tx,
                    t.tile.y0 + ty,
                    t.sum[k]
                );
                covered += 1;
            }
        }
    }
    assert_eq!(covered, half.width * half.height);
    // Odd sizes: the blocks still cover every pixel once, and every ray stays in the image.
    s.width = 97;
    s.height = 71;
    s.pixel_center = false;
    let plan = vec![PassPlan {
        samples: 0..1,
        light_samples: 1,
        preview: true,
        scale: 4,
    }];
    let (tiles, _) = run_plan(&scene, &s, plan);
    let mut hits = vec![0u32; (s.width * s.height) as usize];
    for t in &tiles {
        for ty in 0..t.tile.h {
            for tx in 0..t.tile.w {
                assert!(t.sum[(ty * t.tile.w + tx) as usize].is_finite());
                for y in ((t.tile.y0 + ty) * 4..(t.tile.y0 + ty + 1) * 4).filter(|y| *y < s.height)
                {
                    for x in
                        ((t.tile.x0 + tx) * 4..(t.tile.x0 + tx + 1) * 4).filter(|x| *x < s.width)
                    {
                        hits[(y * s.width + x) as usize] += 1;
                    }
                }
            }
        }
    }
    assert!(hits.iter().all(|&h| h == 1));
    // And a film ignores them: previews are not part of the estimate.
    let mut film = Film::new(s.width, s.height);
    for t in &tiles {
        film.merge(t);
    }
    assert_eq!(film.samples(0, 0), 0);
}

#[test]
fn the_waker_is_called_per_pass_not_per_tile() {
    let scene = seed_scene();
    let mut s = small(&scene);
    s.spp = 4;
    let plan = pass_plan(&s);
    let passes = plan.len();
    let (tiles, wakes) = run_plan(&scene, &s, plan);
    // First tile and end of every pass, and the job's end.
    assert_eq!(wakes, 2 * passes + 1);
    assert!(tiles.len() > wakes, "{} tiles, {wakes} wakes", tiles.len());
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

/// Renders with the final (non-interactive) plan and returns the film and the ray counts.
fn render_counted(scene: &Scene, s: &RenderSettings) -> (Film, crate::integrator::RayCounts) {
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

#[test]
fn adaptive_plan_stops_a_pass_at_the_minimum() {
    let scene = seed_scene();
    let mut s = RenderSettings::from_scene(&scene);
    s.noise_threshold = 0.01;
    for (spp, min) in [(16, 4), (16, 3), (16, 5), (100, 7), (8, 1)] {
        s.spp = spp;
        s.min_spp = min;
        let plan = final_plan(&s);
        assert!(
            plan.iter().any(|p| p.samples.end == min),
            "{spp}/{min}: {plan:?}"
        );
        let mut next = 0;
        for p in &plan {
            assert!(!p.preview);
            assert_eq!(p.samples.start, next);
            next = p.samples.end;
        }
        assert_eq!(next, spp);
    }
    // Off: one pass with everything.
    s.noise_threshold = 0.0;
    assert_eq!(final_plan(&s), vec![PassPlan::full(&s)]);
}

#[test]
fn adaptive_sampling_never_starves_a_pixel_and_spends_where_the_noise_is() {
    let scene = seed_scene();
    let mut s = small(&scene);
    s.width = 64;
    s.height = 48;
    s.spp = 32;
    s.min_spp = 4;
    s.noise_threshold = 0.02;
    let (film, rays) = render_counted(&scene, &s);
    let mut n = Vec::new();
    for y in 0..s.height {
        for x in 0..s.width {
            n.push(film.samples(x, y));
        }
    }
    assert!(
        n.iter().all(|&k| (4..=32).contains(&k)),
        "a pixel outside [min, max]"
    );
    let at_min = n.iter().filter(|&&k| k == 4).count();
    let at_max = n.iter().filter(|&&k| k == 32).count();
    assert!(
        at_min > n.len() / 4,
        "only {at_min} pixels stopped at the minimum"
    );
    assert!(at_max > 0, "no pixel needed the maximum");
    let taken: u64 = n.iter().map(|&k| k as u64).sum();
    assert_eq!(taken + rays.samples_skipped, 32 * n.len() as u64);
    // Every stopped pixel met the threshold when it stopped (it was below at its last pass).
    for y in 0..s.height {
        for x in 0..s.width {
            if film.samples(x, y) < 32 {
                let e = film.relative_error(x, y).expect("at least 2 samples");
                assert!(e <= 0.02 * 1.0001 || film.pixel(x, y).max_element() < 1e-3);
            }
        }
    }
}

#[test]
fn a_uniform_scene_stops_at_the_minimum_everywhere() {
    let mut scene = seed_scene();
    scene.point_lights.clear();
    scene.area_lights.clear();
    for m in &mut scene.materials {
        m.albedo = Vec3::new(0.5, 0.4, 0.3);
        m.ks = 0.0;
    }
    scene.ambient = 0.5;
    let mut s = small(&scene);
    s.model = ShadingModel::Classic;
    s.spp = 64;
    s.min_spp = 3;
    // (Thresholds much below 1e-3 meet the f32 rounding of the sums of squares.)
    s.noise_threshold = 1e-3;
    let (film, rays) = render_counted(&scene, &s);
    for y in 0..s.height {
        for x in 0..s.width {
            assert_eq!(film.samples(x, y), 3, "pixel ({x}, {y})");
        }
    }
    assert_eq!(rays.samples_skipped, 61 * (s.width * s.height) as u64);
}

/// Relative RMSE of `img` against `reference`.
fn rel_rmse(img: &[Vec3], reference: &[Vec3]) -> f64 {
    crate::metrics::compare(img, reference)
        .expect("same size")
        .rel_rmse
}

#[test]
fn adaptive_renders_converge_to_the_exact_image_at_least_as_well_as_plain_sampling() {
    let mut scene = seed_scene();
    scene.ambient = 0.0;
    let mut s = RenderSettings::from_scene(&scene);
    (s.width, s.height) = (80, 60);
    s.pixel_center = true; // the exact image is then the exact value of every sample
    s.model = ShadingModel::Physical;
    s.light_samples = 4;
    s.sampler = SamplerKind::Sobol;
    let mut e = s.clone();
    e.light_integrator = crate::integrator::LightIntegrator::Exact;
    e.spp = 1;
    let exact = render_image(&scene, &e, 2).mean();
    s.spp = 64;
    s.min_spp = 4;
    s.noise_threshold = 0.01;
    let (adaptive, a_rays) = render_counted(&scene, &s);
    let mean_spp = 64.0 - a_rays.samples_skipped as f64 / (80.0 * 60.0);
    assert!(
        mean_spp < 32.0,
        "adaptive took {mean_spp} samples per pixel"
    );
    let ea = rel_rmse(&adaptive.mean(), &exact);
    // Plain sampling with as many rays (each sample through a pixel centre costs the same).
    s.noise_threshold = 0.0;
    s.spp = 1;
    let (_, one) = render_counted(&scene, &s);
    s.spp = (a_rays.total() as f64 / one.total() as f64).round() as u32;
    let (mut plain, mut p_rays) = render_counted(&scene, &s);
    // The first sample's ray count is only an estimate of the others' (light samples below
    // the horizon or at grazing angles are not traced): add samples until the budgets match.
    while (a_rays.total() as f64) > 1.05 * p_rays.total() as f64 {
        s.spp += 1;
        (plain, p_rays) = render_counted(&scene, &s);
    }
    let ep = rel_rmse(&plain.mean(), &exact);
    assert!(
        a_rays.total() as f64 <= 1.05 * p_rays.total() as f64,
        "adaptive traced {} rays, plain {}",
        a_rays.total(),
        p_rays.total()
    );
    assert!(ea < 0.01, "adaptive: relative RMSE {ea} against exact");
    assert!(ea <= ep, "adaptive {ea} vs plain {ep} at equal rays");
}

#[test]
fn russian_roulette_keeps_the_expected_image() {
    // Every first reflection has weight 0.009 < RR_WEIGHT: roulette continues 90 % of the
    // paths at weight 0.01. The physical model's bright light makes the reflected part large,
    // so dropping paths without reweighting (a biased rule) would show.
    let mut scene = seed_scene();
    for m in &mut scene.materials {
        m.ks = 0.009;
    }
    scene.ambient = 0.0;
    let mut s = RenderSettings::from_scene(&scene);
    (s.width, s.height) = (48, 36);
    s.pixel_center = true;
    s.model = ShadingModel::Physical;
    s.light_samples = 4;
    s.spp = 64;
    s.max_depth = 1;
    let total = |img: Vec<Vec3>| img.iter().map(|p| p.element_sum() as f64).sum::<f64>();
    let (full, full_rays) = render_counted(&scene, &s);
    s.russian_roulette = true;
    let (rr, rr_rays) = render_counted(&scene, &s);
    s.russian_roulette = false;
    s.max_depth = 0;
    let (direct, _) = render_counted(&scene, &s);
    let (full, rr, direct) = (total(full.mean()), total(rr.mean()), total(direct.mean()));
    let reflected = full - direct;
    assert!(
        reflected > 0.005 * full,
        "the test needs a visible reflection"
    );
    assert!(
        (rr - full).abs() < 0.03 * reflected,
        "roulette changed the image: {rr} vs {full} (reflected part {reflected})"
    );
    let tried = rr_rays.reflection + rr_rays.reflection_skipped;
    assert_eq!(tried, full_rays.reflection);
    let skipped = rr_rays.reflection_skipped as f64 / tried as f64;
    assert!(
        (0.08..0.12).contains(&skipped),
        "skipped {skipped} of the reflections"
    );
}

#[test]
fn pixel_shadow_classes_agree_with_the_exact_visible_fraction() {
    use crate::geometry::ShadingPoint;
    use crate::integrator::class_bits;
    let scene = seed_scene();
    let mut s = RenderSettings::from_scene(&scene);
    (s.width, s.height) = (64, 48);
    s.pixel_center = true;
    s.spp = 1;
    s.light_samples = 4;
    let film = render_image(&scene, &s, 2);
    let accel = crate::prepared::PreparedScene::new(&scene, s.light);
    let cam = crate::camera::Camera::new(&scene.camera, s.width, s.height);
    let mut scratch = crate::integrator::exact::ExactScratch::default();
    let mut seen = [0usize; 3];
    for y in 0..s.height {
        for x in 0..s.width {
            let ray = cam.pixel_center_ray(x, y);
            let Some(hit) = accel
                .bvh
                .closest::<crate::geometry::WatertightIntersector>(&ray, f32::INFINITY)
            else {
                continue;
            };
            if !matches!(
                accel.prims[hit.prim as usize],
                crate::prepared::Prim::Surface(_)
            ) {
                continue;
            }
            let sp = ShadingPoint::on(accel.bvh.triangle(hit.prim), hit.tri.b1, hit.tri.b2, ray.d);
            let (mut vis, mut open) = (0.0, 0.0);
            for lt in &accel.lights.area_tris {
                let m = crate::integrator::exact::light_mean(
                    &accel,
                    &accel.area_occluders[lt.light as usize],
                    &sp,
                    hit.prim,
                    &lt.tri,
                    ShadingModel::Physical,
                    &mut scratch,
                );
                vis += m * lt.area as f64;
                open += crate::radiometry::unoccluded_irradiance(sp.p, sp.n, &lt.tri);
            }
            if open <= 0.0 {
                continue;
            }
            let f = vis / open;
            let c = film.class(x, y);
            if c == class_bits::LIT {
                seen[0] += 1;
                assert!(f > 1.0 - 1e-4, "({x}, {y}) classed lit, {f} visible");
            }
            if c == class_bits::UMBRA {
                seen[2] += 1;
                assert!(f < 1e-4, "({x}, {y}) classed umbra, {f} visible");
            }
            if f > 0.02 && f < 0.98 {
                seen[1] += 1;
                assert!(
                    c & class_bits::PENUMBRA != 0,
                    "({x}, {y}): {f} visible, class {c}"
                );
            }
        }
    }
    assert!(
        seen[0] > 500 && seen[1] > 20 && seen[2] > 5,
        "lit/penumbra/umbra pixels seen: {seen:?}"
    );
}

/// Renders `s` with a prepared acceleration structure.
fn render_with(scene: &Scene, s: &RenderSettings, accel: PreparedScene) -> Vec<Vec3> {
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

/// The seed's light is far from every occluder, so its shadow rays end at the sample points
/// themselves; the image is the one of pbrt's offset far ends (the robust path) up to rounding.
/// A triangle touching the light, or closer than the margin, turns the shortcut off.
#[test]
fn isolated_lights_end_shadow_rays_at_their_samples_and_keep_the_image() {
    let scene = seed_scene();
    let mut s = small(&scene);
    s.light = crate::scene::LightMode::Area;
    for model in [ShadingModel::Classic, ShadingModel::Physical] {
        s.model = model;
        let fast = PreparedScene::new(&scene, s.light);
        assert!(fast.area_occluders[0].isolated);
        let mut robust = PreparedScene::new(&scene, s.light);
        robust.area_occluders[0].isolated = false;
        let a = render_with(&scene, &s, fast);
        let b = render_with(&scene, &s, robust);
        let mean = b.iter().map(|p| p.element_sum()).sum::<f32>() / b.len() as f32;
        let worst = a
            .iter()
            .zip(&b)
            .map(|(x, y)| (*x - *y).abs().max_element())
            .fold(0.0f32, f32::max);
        // One of 8 light samples flipping would move a pixel by ~mean / 16.
        assert!(worst < 1e-3 * mean, "{model:?}: {worst} (mean {mean})");
    }
    // The light's corner is at (-0.35, 2.9, -0.95); the seed's occluders are its hexahedron.
    for (gap, want) in [(0.0, false), (1e-5, false), (0.05, true)] {
        let mut sc = seed_scene();
        let m = sc.triangles[0].material;
        let c = glam::DVec3::new(-0.35 - gap, 2.9 - gap, -0.95 - gap);
        sc.triangles.push(crate::scene::SceneTriangle {
            v: [
                c,
                c - glam::DVec3::new(0.0, 0.5, 0.0),
                c - glam::DVec3::new(0.3, 0.5, 0.0),
            ],
            material: m,
        });
        let accel = PreparedScene::new(&sc, crate::scene::LightMode::Area);
        assert_eq!(accel.area_occluders[0].isolated, want, "gap {gap}");
    }
}

/// An edge along a row that every sample of one row misses and every sample of the next row
/// sees the other side of: no pixel has any variance, yet both rows (and, by the dilation,
/// their neighbours) go on, until a sliver they missed could no longer matter; with one
/// surface everywhere, or one color, or at pixel centres, every pixel stops.
#[test]
fn adaptive_keeps_sampling_both_sides_of_an_edge_no_pixel_has_seen() {
    let mut s = RenderSettings::from_scene(&seed_scene());
    (s.width, s.height) = (64, 40);
    s.spp = 16;
    s.min_spp = 4;
    s.noise_threshold = 0.01;
    let all = tiles(s.width, s.height);
    let make = |sig: &dyn Fn(u32) -> u64,
                value: &dyn Fn(u32) -> f64,
                n: u32|
     -> Vec<std::sync::Mutex<Vec<PixelStats>>> {
        all.iter()
            .map(|t| {
                let mut v = Vec::new();
                for y in t.y0..t.y0 + t.h {
                    for _ in 0..t.w {
                        // n samples of one value: no variance.
                        let x = value(y);
                        v.push(PixelStats {
                            n,
                            sum: n as f64 * x,
                            sum2: n as f64 * x * x,
                            surfaces: sig(y),
                        });
                    }
                }
                std::sync::Mutex::new(v)
            })
            .collect()
    };
    let w = s.width as usize;
    let two = |y: u32| if y < 20 { 7 } else { 9 };
    // Sides of 0.5 and 0.3: a missed sliver could be 0.2 / n, above 1 % of the 0.3 side for
    // n < 67.
    let color = |y: u32| if y < 20 { 0.5 } else { 0.3 };
    let mask = active_mask(&all, &make(&two, &color, 4), &s);
    for (i, a) in mask.iter().enumerate() {
        let y = i / w;
        assert_eq!(*a, (18..=21).contains(&y), "pixel {} row {y}", i % w);
    }
    let none = |mask: Vec<bool>| mask.iter().all(|a| !a);
    // Enough samples that a missed sliver is below the threshold.
    assert!(none(active_mask(&all, &make(&two, &color, 80), &s)));
    // One surface; two surfaces of one color.
    assert!(none(active_mask(&all, &make(&|_| 7, &color, 4), &s)));
    assert!(none(active_mask(&all, &make(&two, &|_| 0.5, 4), &s)));
    // A pixel whose own samples differ (MIXED) is left to its variance: none here.
    let mixed = |y: u32| if y == 20 { tile::MIXED } else { 7 };
    assert!(none(active_mask(&all, &make(&mixed, &color, 4), &s)));
    // At pixel centres every sample takes the same path: nothing more to find.
    s.pixel_center = true;
    assert!(none(active_mask(&all, &make(&two, &color, 4), &s)));
}

/// Paths traced together as ray packets (what tiles do) give each path exactly what tracing it
/// alone gives: radiance, first-hit class, signature and ray counts, for both light modes,
/// models and intersectors, with and without signatures (and so with and without shading in
/// vector lanes).
#[test]
fn packet_paths_equal_paths_traced_alone() {
    use crate::camera::Camera;
    use crate::geometry::{Intersector, ProjectedIntersector, WatertightIntersector};
    use crate::integrator::*;
    fn check<I: Intersector>(light: LightMode, model: ShadingModel, signatures: bool) {
        let scene = seed_scene();
        let accel = PreparedScene::new(&scene, light);
        let shade = crate::shading::ShadeParams::from_scene(&scene, model);
        let integ = Integrator {
            accel: &accel,
            shade: &shade,
            settings: SampleSettings {
                light_samples: 4,
                sampler: SamplerKind::Halton,
                max_depth: 4,
                classify_shadows: true,
                light_integrator: Default::default(),
                russian_roulette: false,
                signatures,
            },
        };
        let (w, h) = (80u32, 60u32);
        let cam = Camera::new(&scene.camera, w, h);
        let mut paths = Vec::new();
        let mut alone = Vec::new();
        let (mut c1, mut c2) = (RayCounts::default(), RayCounts::default());
        let mut scratch = Scratch::default();
        for j in 0..h {
            for i in 0..w {
                for sample in 0..2u64 {
                    let pixel = crate::sampling::hash(&[7, i as u64, j as u64]);
                    let off = crate::sampling::pixel_sample(pixel, sample);
                    let ray = cam.ray((i as f32 + off.x) / w as f32, (j as f32 + off.y) / h as f32);
                    let l = integ.radiance::<I>(ray, pixel, sample, &mut c1, &mut scratch);
                    alone.push((l, scratch.primary_class, scratch.surfaces));
                    paths.push(integ.start(ray, pixel, sample, &mut c2));
                }
            }
        }
        integ.radiance_packets::<I>(&mut paths, &mut c2, &mut scratch);
        let mut lit = 0;
        for (p, a) in paths.iter().zip(&alone) {
            assert!(p.done);
            assert_eq!(
                p.radiance.to_array().map(f32::to_bits),
                a.0.to_array().map(f32::to_bits)
            );
            assert_eq!((p.primary_class, p.surfaces), (a.1, a.2));
            lit += (p.radiance.max_element() > 0.0) as usize;
        }
        assert!(lit > paths.len() / 2);
        assert_eq!(format!("{c1:?}"), format!("{c2:?}"));
    }
    for light in [LightMode::Area, LightMode::Point] {
        for model in [ShadingModel::Classic, ShadingModel::Physical] {
            // Without signatures, point-light scenes shade eight paths in vector lanes.
            for signatures in [true, false] {
                check::<WatertightIntersector>(light, model, signatures);
                check::<ProjectedIntersector>(light, model, signatures);
            }
        }
    }
}

/// A tile whose rows hold more samples than one batch of paths (32 pixels x 40 samples > 1024)
/// traces every sample once: the same counts and, up to f32 summation order, the same sums as
/// five passes of 8 samples (rows of 256 paths).
#[test]
fn batches_of_paths_trace_every_sample_once() {
    let scene = seed_scene();
    let mut s = small(&scene);
    s.light = LightMode::Point;
    s.spp = 40;
    let ctx = RenderContext::new(&scene, &s);
    let tile = Tile {
        x0: 32,
        y0: 20,
        w: 32,
        h: 12,
    };
    let never = || false;
    let one = render_tile(&ctx, tile, 0..40, s.light_samples, 1, None, &never).expect("tile");
    let parts: Vec<_> = (0..5)
        .map(|i| {
            render_tile(
                &ctx,
                tile,
                i * 8..i * 8 + 8,
                s.light_samples,
                1,
                None,
                &never,
            )
        })
        .map(|t| t.expect("tile"))
        .collect();
    assert_eq!(one.rays.primary, 32 * 12 * 40);
    for k in 0..(tile.w * tile.h) as usize {
        assert_eq!(one.n[k], 40);
        assert_eq!(parts.iter().map(|p| p.n[k]).sum::<u32>(), 40);
        let sum: Vec3 = parts.iter().map(|p| p.sum[k]).sum();
        let d = (one.sum[k] - sum).abs().max_element();
        assert!(
            d <= 1e-5 * (1.0 + sum.max_element()),
            "pixel {k}: {} vs {sum}",
            one.sum[k]
        );
    }
    let rays: u64 = parts.iter().map(|p| p.rays.total()).sum();
    assert_eq!(one.rays.total(), rays);
}
