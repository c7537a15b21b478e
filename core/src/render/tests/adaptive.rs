//! Adaptive supersampling: where samples go, and that the image converges.

use super::*;
use crate::render::PixelGeo;
use crate::render::PixelTake::{self, All, Kept, Pair, Skip};
use crate::render::adaptive::active_mask;

/// A signature the edge test marks as a row of mixed pixels.
const MIXED: u64 = u64::MAX;
use crate::scene::{SamplerKind, ShadingModel, seed_scene};

#[test]
fn adaptive_sampling_never_starves_a_pixel_and_spends_where_the_noise_is() {
    let scene = seed_scene();
    let mut s = small(&scene);
    // (Big enough pixels curve too much for the midpoint rule: few would keep their probe.)
    s.width = 192;
    s.height = 144;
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
    // Smooth pixels stop at their probe, the others after `min_spp` at least.
    assert!(
        n.iter().all(|&k| k == 1 || (4..=32).contains(&k)),
        "a pixel outside [min, max]"
    );
    let smooth = n.iter().filter(|&&k| k == 1).count();
    let at_max = n.iter().filter(|&&k| k == 32).count();
    assert!(
        smooth > n.len() / 4,
        "only {smooth} pixels stopped as smooth"
    );
    assert!(at_max > 0, "no pixel needed the maximum");
    let taken: u64 = n.iter().map(|&k| k as u64).sum();
    assert_eq!(taken + rays.samples_skipped, 32 * n.len() as u64);
}

/// Ambient light only: no noise anywhere and one color per surface. Pixels inside a wall stop
/// at their probe, pixels along the room's creases after `min_spp` (their neighbours'
/// means agree across the crease, so no sliver can matter).
#[test]
fn a_uniform_scene_stops_at_the_probe_inside_surfaces_and_at_the_minimum_on_creases() {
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
    let mut taken = 0u64;
    let (mut one, mut three) = (0, 0);
    for y in 0..s.height {
        for x in 0..s.width {
            let k = film.samples(x, y);
            assert!(k == 1 || k == 3, "pixel ({x}, {y}): {k} samples");
            (one, three) = if k == 1 {
                (one + 1, three)
            } else {
                (one, three + 1)
            };
            taken += k as u64;
        }
    }
    assert!(one > 4 * three, "{one} smooth pixels, {three} on creases");
    assert!(three > 0, "no crease found");
    assert_eq!(
        rays.samples_skipped,
        64 * (s.width * s.height) as u64 - taken
    );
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
/// sees the other side of: no pixel has any variance, yet both rows go on (each has the other
/// among its neighbours), until a sliver they missed could no longer matter; with one surface
/// everywhere, or one color, or at pixel centres, every pixel stops.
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
                            geo: PixelGeo {
                                // A mixed pixel: its first sample saw surface 7.
                                surfaces: if sig(y) == MIXED { 7 } else { sig(y) },
                                mixed: sig(y) == MIXED,
                                ..Default::default()
                            },
                            kept: false,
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
    let mask = active_mask(
        &all,
        &make(&two, &color, 4),
        &s,
        &mut Default::default(),
        false,
    );
    for (i, a) in mask.iter().enumerate() {
        let y = i / w;
        let want = if (19..=20).contains(&y) { All } else { Skip };
        assert_eq!(*a, want, "pixel {} row {y}", i % w);
    }
    // After the first sample the rows along the edge go on, the others complete their pairs;
    // after the pairs those stop.
    for (n, smooth) in [(1, Pair), (2, Skip)] {
        let mask = active_mask(
            &all,
            &make(&two, &|_| 0.5, n),
            &s,
            &mut Default::default(),
            false,
        );
        for (i, a) in mask.iter().enumerate() {
            let y = i / w;
            let want = if (19..=20).contains(&y) { All } else { smooth };
            assert_eq!(*a, want, "{n} samples: pixel {} row {y}", i % w);
        }
    }
    // After a probe pass the smooth rows keep their probe and the rows along the edge start
    // over; in later masks a kept pixel takes nothing, and its one sample, whose variance is
    // unknown, does not keep its neighbours going.
    let probed = make(&two, &|_| 0.5, 1);
    let mask = active_mask(&all, &probed, &s, &mut Default::default(), true);
    for (i, a) in mask.iter().enumerate() {
        let (x, y) = (i % w, i / w);
        // (The image's border has no second differences to bound the midpoint rule by.)
        let border = x == 0 || y == 0 || x + 1 == w || y as u32 + 1 == s.height;
        let want = if (19..=20).contains(&y) || border {
            All
        } else {
            Kept
        };
        assert_eq!(*a, want, "after the probe: pixel {x} row {y}");
    }
    // A curved integrand (the means grow as the square of the row): kept only where the
    // second difference bounds the midpoint rule's error within its tolerance, 1e-4.
    for (c, keep) in [(1e-7, true), (1e-3, false)] {
        let curved = make(&|_| 7, &|y| 0.5 + c * (y as f64).powi(2), 1);
        let mask = active_mask(&all, &curved, &s, &mut Default::default(), true);
        let inner = s.width as usize + 1;
        assert_eq!(mask[inner], if keep { Kept } else { All }, "curvature {c}");
    }
    let later = make(&two, &|_| 0.5, 80);
    for (t, st) in all.iter().zip(&later) {
        let mut st = st.lock().unwrap();
        for (k, p) in st.iter_mut().enumerate() {
            let y = t.y0 + k as u32 / t.w;
            if !(19..=20).contains(&y) {
                *p = PixelStats {
                    n: 1,
                    sum: 0.5,
                    sum2: 0.25,
                    kept: true,
                    ..*p
                };
            }
        }
    }
    let mask = active_mask(&all, &later, &s, &mut Default::default(), false);
    assert!(mask.iter().all(|a| *a == Skip), "kept pixels sampled again");
    let none = |mask: Vec<PixelTake>| mask.iter().all(|a| *a == Skip);
    // Enough samples that a missed sliver is below the threshold.
    assert!(none(active_mask(
        &all,
        &make(&two, &color, 80),
        &s,
        &mut Default::default(),
        false
    )));
    // One surface; two surfaces of one color.
    assert!(none(active_mask(
        &all,
        &make(&|_| 7, &color, 4),
        &s,
        &mut Default::default(),
        false
    )));
    assert!(none(active_mask(
        &all,
        &make(&two, &|_| 0.5, 4),
        &s,
        &mut Default::default(),
        false
    )));
    // A row whose own samples differ is left to its neighbours' variance: none here.
    let mixed = |y: u32| if y == 20 { MIXED } else { 7 };
    assert!(none(active_mask(
        &all,
        &make(&mixed, &color, 4),
        &s,
        &mut Default::default(),
        false
    )));
    // The edges a job's first mask found are kept for its later ones, where the means and
    // counts have changed but the first samples have not: the same masks as found afresh. A
    // tile without samples yet (a region render) is looked at again once it has some.
    let mut kept = Default::default();
    let mut first = make(&two, &|_| 0.5, 1);
    let late = all
        .iter()
        .position(|t| t.y0 <= 20 && 20 < t.y0 + t.h)
        .unwrap();
    first[late] = std::sync::Mutex::new(Vec::new());
    let cold = active_mask(&all, &first, &s, &mut kept, false);
    assert_eq!(
        cold,
        active_mask(&all, &first, &s, &mut Default::default(), false)
    );
    for (n, value) in [
        (1, &color as &dyn Fn(u32) -> f64),
        (4, &color),
        (80, &|_| 0.5),
    ] {
        let later = make(&two, value, n);
        let warm = active_mask(&all, &later, &s, &mut kept, false);
        assert_eq!(
            warm,
            active_mask(&all, &later, &s, &mut Default::default(), false),
            "{n}"
        );
    }
    // At pixel centres every sample takes the same path: nothing more to find.
    s.pixel_center = true;
    assert!(none(active_mask(
        &all,
        &make(&two, &color, 4),
        &s,
        &mut Default::default(),
        false
    )));
}

/// The integrator of an [`exact_room`] render, for single rays through it.
fn exact_integrator(ctx: &RenderContext) -> crate::integrator::Integrator<'_> {
    use crate::integrator::*;
    Integrator {
        accel: &ctx.accel,
        shade: &ctx.shade,
        settings: SampleSettings {
            light_samples: 1,
            sampler: SamplerKind::Sobol,
            max_depth: 0,
            classify_shadows: true,
            light_integrator: LightIntegrator::Exact,
            russian_roulette: false,
            signatures: None,
            gi: Default::default(),
        },
    }
}

/// The physical seed room, direct light only, by the exact light integrator: no sampling noise,
/// so a pixel's samples differ only by where they land in it.
fn exact_room(w: u32, h: u32) -> (Scene, RenderSettings) {
    let mut scene = seed_scene();
    scene.ambient = 0.0;
    let mut s = RenderSettings::from_scene(&scene);
    (s.width, s.height) = (w, h);
    s.model = ShadingModel::Physical;
    s.max_depth = 0;
    s.light_integrator = crate::integrator::LightIntegrator::Exact;
    (scene, s)
}

/// Where the samples go, against a brute-force map of each pixel: a 4 x 4 grid of camera rays
/// per pixel, each keyed by the plane and material it hits and the shadow class there. A pixel
/// whose 3 x 3 block of grids sees one key lies inside one smooth surface with one shadow
/// class: lit or in umbra, it keeps its centre probe. A pixel whose own grid sees two keys holds an
/// edge (a silhouette, a crease, a shadow's boundary): it gets many more.
#[test]
fn samples_go_to_edges_and_shadow_boundaries_and_not_to_smooth_pixels() {
    use crate::integrator::*;
    // (At a real pixel size: bigger pixels curve too much for the midpoint rule.)
    let (scene, mut s) = exact_room(640, 480);
    s.spp = 16;
    s.min_spp = 4;
    s.noise_threshold = 0.01;
    let (film, _) = render_counted(&scene, &s);
    let ctx = RenderContext::new(&scene, &s);
    let integ = exact_integrator(&ctx);
    let (w, h) = (s.width as usize, s.height as usize);
    let mut scratch = Scratch::default();
    let mut counts = RayCounts::default();
    type Key = (u32, u32, u32, u8);
    // What a 4 x 4 grid of points in pixel `i` sees: material, plane and shadow class.
    let mut memo: Vec<Option<Vec<Key>>> = vec![None; w * h];
    let mut keys = |i: usize| -> Vec<Key> {
        if let Some(k) = &memo[i] {
            return k.clone();
        }
        let (x, y) = ((i % w) as f32, (i / w) as f32);
        let k: Vec<Key> = (0..16)
            .map(|k| {
                let (u, v) = ((k % 4) as f32 + 0.5, (k / 4) as f32 + 0.5);
                let ray = ctx
                    .camera
                    .ray((x + u / 4.0) / w as f32, (y + v / 4.0) / h as f32);
                let hit = ctx
                    .accel
                    .bvh
                    .closest::<crate::geometry::WatertightIntersector>(&ray, f32::INFINITY);
                integ.radiance::<crate::geometry::WatertightIntersector>(
                    ray,
                    1,
                    0,
                    &mut counts,
                    &mut scratch,
                );
                hit.map_or((u32::MAX, 0, 0, 0), |hit| {
                    let t = ctx.accel.bvh.triangle(hit.prim);
                    let n = t.n + Vec3::ZERO;
                    let m = match ctx.accel.prims[hit.prim as usize] {
                        crate::prepared::Prim::Surface(m) => m,
                        crate::prepared::Prim::Emitter(e) => 1000 + e,
                    };
                    let plane = (n.x + 2.0 * n.y + 4.0 * n.z).to_bits() ^ t.plane_d.to_bits();
                    (m, plane, 0, scratch.primary_class)
                })
            })
            .collect();
        memo[i] = Some(k.clone());
        k
    };
    let (mut inside, mut inside_flat, mut flat_kept, mut edges, mut edges_many) = (0, 0, 0, 0, 0);
    let (mut inside_spp, mut edge_spp) = (0u64, 0u64);
    // Every sixth pixel in both directions, with its neighbours.
    for y in (1..h - 1).step_by(6) {
        for x in (1..w - 1).step_by(6) {
            let i = y * w + x;
            let k = film.samples(x as u32, y as u32);
            let mine = keys(i);
            let uniform = |k: &[Key]| k.iter().all(|a| *a == k[0]);
            let block = (0..9).all(|b| {
                let j = (y + b / 3 - 1) * w + x + b % 3 - 1;
                let theirs = keys(j);
                uniform(&theirs) && theirs[0] == mine[0]
            });
            if block {
                inside += 1;
                inside_spp += k as u64;
                // Lit or in umbra: the light term is smooth there (Lambert's law, or 0).
                if mine[0].3 & class_bits::PENUMBRA == 0 {
                    inside_flat += 1;
                    flat_kept += (k == 1) as u32;
                }
            } else if !uniform(&mine) {
                edges += 1;
                edges_many += (k >= s.min_spp) as u32;
                edge_spp += k as u64;
            }
        }
    }
    assert!(
        inside_flat > 2000 && edges > 100,
        "{inside} inside ({inside_flat} lit or in umbra), {edges} edges"
    );
    assert!(
        flat_kept as f64 >= 0.97 * inside_flat as f64,
        "{flat_kept} of {inside_flat} smooth pixels, lit or in umbra, stopped at their probe"
    );
    assert!(
        edges_many as f64 >= 0.95 * edges as f64,
        "{edges_many} of {edges} edge pixels got {} samples or more",
        s.min_spp
    );
    let (mi, me) = (
        inside_spp as f64 / inside as f64,
        edge_spp as f64 / edges as f64,
    );
    assert!(me > 4.0 * mi, "{me} samples per edge pixel, {mi} inside");
}

/// Adaptive sampling's mean image equals brute-force uniform sampling's, within their
/// standard errors, at every pixel that took samples of the sequence: the stopping rule does
/// not bias them (exact light, so only where the samples land varies; 16 seeds of each). A
/// pixel that kept its centre probe is a midpoint rule instead, biased by its integrand's
/// curvature within a tolerance (tested on its own below, at a real pixel size).
#[test]
fn adaptive_sampling_is_unbiased_against_uniform_random_pixel_sampling() {
    let (scene, mut s) = exact_room(24, 18);
    let runs = 16u64;
    let stats = |s: &RenderSettings| {
        let n = (s.width * s.height) as usize;
        let (mut sum, mut sum2) = (vec![0.0f64; n], vec![0.0f64; n]);
        let mut spp = 0.0;
        let mut counts = vec![0u32; n];
        for seed in 0..runs {
            let mut s = s.clone();
            s.seed = 1000 + seed;
            let (film, rays) = render_counted(&scene, &s);
            spp += (s.spp as u64 * n as u64 - rays.samples_skipped) as f64 / n as f64;
            for (i, c) in film.mean().iter().enumerate() {
                let l = crate::color::luminance(*c) as f64;
                sum[i] += l;
                sum2[i] += l * l;
                counts[i] = counts[i].max(film.samples(i as u32 % s.width, i as u32 / s.width));
            }
        }
        let k = runs as f64;
        let mean: Vec<f64> = sum.iter().map(|v| v / k).collect();
        let var: Vec<f64> = (0..n)
            .map(|i| ((sum2[i] - k * mean[i] * mean[i]) / (k - 1.0)).max(0.0) / k)
            .collect();
        (mean, var, spp / k, counts)
    };
    s.spp = 16;
    s.min_spp = 4;
    s.noise_threshold = 0.005;
    let (a, va, spp, counts) = stats(&s);
    let mut b = s.clone();
    b.noise_threshold = 0.0;
    b.random_pixels = true;
    b.spp = 32;
    let (u, vu, _, _) = stats(&b);
    let level = u.iter().sum::<f64>() / u.len() as f64;
    // (A probe is deterministic: a pixel keeps it under every seed or under none.)
    let sampled: Vec<usize> = (0..a.len()).filter(|&i| counts[i] > 1).collect();
    assert!(
        sampled.len() > a.len() / 4,
        "{} of {} pixels sampled",
        sampled.len(),
        a.len()
    );
    // z-scores, with a floor on the variance for pixels both sample alike everywhere.
    let z2: Vec<f64> = sampled
        .iter()
        .map(|&i| (a[i] - u[i]).powi(2) / (va[i] + vu[i] + (1e-5 * level).powi(2)))
        .collect();
    let mean_z2 = z2.iter().sum::<f64>() / z2.len() as f64;
    assert!(mean_z2 < 1.5, "mean squared z-score {mean_z2}");
    // Their mean, where a bias of every edge pixel toward one side would add up.
    let diff: f64 = sampled.iter().map(|&i| a[i] - u[i]).sum::<f64>();
    let se = sampled.iter().map(|&i| va[i] + vu[i]).sum::<f64>().sqrt();
    assert!(diff.abs() < 4.0 * se, "image mean off by {diff} (se {se})");
    // (A small image is mostly edges.)
    assert!(spp < 13.0, "adaptive took {spp} samples per pixel");
}

/// A pixel that stops at its centre probe is the midpoint rule over a smooth integrand: at a
/// real image's pixel size (the seed room at 640 x 480) it gives the pixel's mean to 1e-4,
/// against an 8 x 8 grid of the same exact integrand over the pixel; and no pixel that a
/// surface's edge or a shadow's boundary crosses keeps its probe.
#[test]
fn a_kept_probe_gives_a_smooth_pixels_mean_to_1e_4() {
    use crate::geometry::WatertightIntersector;
    use crate::integrator::*;
    let (scene, mut s) = exact_room(640, 480);
    s.spp = 16;
    s.min_spp = 4;
    s.noise_threshold = 0.005;
    let (film, _) = render_counted(&scene, &s);
    let ctx = RenderContext::new(&scene, &s);
    let integ = exact_integrator(&ctx);
    let (w, h) = (s.width, s.height);
    let mut scratch = Scratch::default();
    let mut rays = RayCounts::default();
    let mut at = |x: f32, y: f32| {
        let ray = ctx.camera.ray(x / w as f32, y / h as f32);
        let c = integ.radiance::<WatertightIntersector>(ray, 1, 0, &mut rays, &mut scratch);
        let class = scratch.primary_class;
        (crate::color::luminance(c) as f64, class)
    };
    let level = film
        .mean()
        .iter()
        .map(|c| crate::color::luminance(*c) as f64)
        .sum::<f64>()
        / (w * h) as f64;
    let (mut checked, mut worst) = (0, 0.0f64);
    // Every 13th pixel in both directions: some 1 500, spread over the image.
    for y in (3..h).step_by(13) {
        for x in (3..w).step_by(13) {
            if film.samples(x, y) != 1 {
                continue;
            }
            let mut sum = 0.0;
            let mut classes = Vec::new();
            for k in 0..64 {
                let (u, v) = ((k % 8) as f32 + 0.5, (k / 8) as f32 + 0.5);
                let (l, class) = at(x as f32 + u / 8.0, y as f32 + v / 8.0);
                sum += l;
                if !classes.contains(&class) {
                    classes.push(class);
                }
            }
            assert_eq!(
                classes.len(),
                1,
                "pixel ({x}, {y}) kept its probe across a boundary"
            );
            let want = sum / 64.0;
            let got = crate::color::luminance(film.pixel(x, y)) as f64;
            let err = (got - want).abs() / want.max(level);
            worst = worst.max(err);
            assert!(
                err <= 1e-4,
                "pixel ({x}, {y}): {got} against {want} ({err:.2e})"
            );
            checked += 1;
        }
    }
    assert!(checked > 800, "only {checked} kept pixels checked");
    eprintln!("{checked} kept pixels, worst relative error {worst:.2e}");
}
