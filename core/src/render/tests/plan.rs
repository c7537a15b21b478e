//! Pass plans: every sample once, reduced previews, the adaptive schedule.

use super::*;
use crate::scene::seed_scene;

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
        light_integrator: s.light_integrator,
        preview: true,
        scale: 2,
        probe: false,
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
        light_integrator: s.light_integrator,
        preview: true,
        scale: 4,
        probe: false,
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
        // A probe of pixel centres first (not samples of the sequence), then every sample once.
        assert!(plan[0].probe && plan[0].samples == (0..1), "{plan:?}");
        let mut next = 0;
        for p in &plan[1..] {
            assert!(!p.preview && !p.probe);
            assert_eq!(p.samples.start, next);
            next = p.samples.end;
        }
        assert_eq!(next, spp);
    }
    // Where smooth pixels cannot stop, or positions must stay uniform random, no probe.
    for f in [
        |s: &mut RenderSettings| s.pixel_center = true,
        |s: &mut RenderSettings| s.random_pixels = true,
    ] {
        let mut t = s.clone();
        f(&mut t);
        assert!(final_plan(&t).iter().all(|p| !p.probe));
    }
    // Off: one pass with everything.
    s.noise_threshold = 0.0;
    assert_eq!(final_plan(&s), vec![PassPlan::full(&s)]);
}
