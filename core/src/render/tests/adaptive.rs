//! Adaptive supersampling: where samples go, and that the image converges.

use super::*;
use crate::render::adaptive::active_mask;
use crate::scene::{SamplerKind, ShadingModel, seed_scene};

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
