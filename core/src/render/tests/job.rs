//! The progressive job: determinism, passes, cancellation, generations, wake-ups.

use super::*;
use crate::scene::{SamplerKind, seed_scene};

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

/// A render region traces only the tiles that meet it, and its pixels equal the full
/// render's bit for bit (with adaptive sampling too); pixels of tiles away from it stay
/// without samples.
#[test]
fn a_region_renders_its_pixels_exactly_as_the_full_image_does() {
    let scene = seed_scene();
    for adaptive in [false, true] {
        let mut s = small(&scene);
        if adaptive {
            s.spp = 8;
            s.noise_threshold = 0.02;
            s.min_spp = 2;
        }
        let full = render_image(&scene, &s, 2);
        let region = Tile {
            x0: 37,
            y0: 21,
            w: 20,
            h: 9,
        };
        let mut ctx = RenderContext::new(&scene, &s);
        ctx.region = Some(region);
        let (part, rays) = run_to_film(Arc::new(ctx), final_plan(&s), 2, |_| {});
        assert!(rays.total() > 0);
        let mut outside = 0;
        for y in 0..s.height {
            for x in 0..s.width {
                let p = Tile {
                    x0: x,
                    y0: y,
                    w: 1,
                    h: 1,
                };
                if region.meets(&p) {
                    assert_eq!(
                        part.pixel(x, y).to_array().map(f32::to_bits),
                        full.pixel(x, y).to_array().map(f32::to_bits),
                        "({x}, {y}), adaptive {adaptive}"
                    );
                    assert_eq!(part.samples(x, y), full.samples(x, y));
                } else if part.samples(x, y) == 0 {
                    outside += 1;
                }
            }
        }
        assert!(outside > 0, "tiles away from the region are not traced");
    }
}

/// With the exact integrator the previewer's previews (thrown away) sample shadow rays at
/// their light samples, as the sampled integrator does, tile for tile the same; the passes
/// that count stay exact (no shadow ray). And the plan gives such a render its
/// full-resolution preview, a fraction of an exact pass.
#[test]
fn exact_renders_preview_with_sampled_shadow_rays() {
    let scene = seed_scene();
    let mut s = small(&scene);
    (s.width, s.height) = (160, 120);
    s.light = crate::scene::LightMode::Area;
    s.spp = 2;
    s.light_samples = 4;
    s.light_integrator = crate::integrator::LightIntegrator::Exact;
    let plan = pass_plan(&s);
    let previews = plan.iter().filter(|p| p.preview).count();
    assert!(plan[..previews].iter().all(|p| p.preview), "previews first");
    assert!(
        plan.iter().any(|p| p.preview && p.scale == 1),
        "a full-resolution preview: {plan:?}"
    );
    let (exact, _) = run_plan(&scene, &s, plan.clone());
    let mut sampled_settings = s.clone();
    sampled_settings.light_integrator = crate::integrator::LightIntegrator::Sampled;
    let (sampled, _) = run_plan(&scene, &sampled_settings, plan[..previews].to_vec());
    let key = |t: &crate::render::TileResult| (t.pass, t.tile.x0, t.tile.y0);
    let (mut seen, mut preview_rays) = (0, 0);
    for t in &exact {
        if plan[t.pass as usize].preview {
            let twin = sampled
                .iter()
                .find(|u| key(u) == key(t))
                .expect("the same preview tile");
            assert_eq!(t.sum, twin.sum, "preview tile {:?}", key(t));
            preview_rays += t.rays.shadow;
            seen += 1;
        } else {
            assert_eq!(t.rays.shadow, 0, "an exact pass traces no shadow ray");
        }
    }
    assert_eq!(seen, sampled.len());
    assert!(preview_rays > 0, "the previews sample the soft shadow");
}
