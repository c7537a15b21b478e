//! Whole images: what the integrator computes, seen through the renderer.

use super::*;
use crate::scene::{LightMode, SamplerKind, ShadingModel, seed_scene};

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
    let cam = crate::render::PinholeCamera::new(&scene.camera, s.width, s.height);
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

/// Paths traced together as ray packets (what tiles do) give each path exactly what tracing it
/// alone gives: radiance, first-hit class, signature and ray counts, for both light modes,
/// models and intersectors, with and without signatures (and so with and without shading in
/// vector lanes), and for path-traced global illumination (a batch's paths advance together,
/// one bounce a round, their rays in packets of one dominant axis).
#[test]
fn packet_paths_equal_paths_traced_alone() {
    use crate::geometry::{Intersector, ProjectedIntersector, WatertightIntersector};
    use crate::integrator::*;
    use crate::render::PinholeCamera;
    fn check<I: Intersector>(light: LightMode, model: ShadingModel, signatures: bool, gi: GiMode) {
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
                signatures: signatures.then_some(SURFACE_WEIGHT),
                gi,
            },
        };
        let (w, h) = (80u32, 60u32);
        let cam = PinholeCamera::new(&scene.camera, w, h);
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
                check::<WatertightIntersector>(light, model, signatures, GiMode::Off);
                check::<ProjectedIntersector>(light, model, signatures, GiMode::Off);
            }
        }
    }
    for signatures in [true, false] {
        for light in [LightMode::Area, LightMode::Point] {
            let m = ShadingModel::Physical;
            check::<WatertightIntersector>(light, m, signatures, GiMode::Path);
            check::<ProjectedIntersector>(light, m, signatures, GiMode::Path);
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
    let one = render_tile(
        &ctx,
        tile,
        0..40,
        s.light_samples,
        s.light_integrator,
        1,
        None,
        false,
        &never,
    )
    .expect("tile");
    let parts: Vec<_> = (0..5)
        .map(|i| {
            render_tile(
                &ctx,
                tile,
                i * 8..i * 8 + 8,
                s.light_samples,
                s.light_integrator,
                1,
                None,
                false,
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

/// The exact integrator's shortcuts (no occluder search where the light is known unblocked, a
/// flat light classified once as a whole, Lambert's formula over its polygon where it is
/// lit) change no pixel beyond rounding: the same image as the exact integrals of every
/// triangle with every occluder from the BVH (`classify_shadows` off), both models, with
/// mirrors. Physical lit points take Lambert's formula in f32 lanes (held within 2e-6
/// relative plus 2e-6 absolute of f64 by `radiometry::lambert`'s test), hence its looser bound.
#[test]
fn exact_shortcuts_keep_the_exact_image() {
    let mut scene = crate::scene::seed_scene();
    scene.ambient = 0.0;
    for model in [ShadingModel::Physical, ShadingModel::Classic] {
        let mut s = RenderSettings::from_scene(&scene);
        (s.width, s.height) = (80, 60);
        s.model = model;
        s.spp = 1;
        s.light_integrator = crate::integrator::LightIntegrator::Exact;
        let fast = render_image(&scene, &s, 2).mean();
        s.classify_shadows = false;
        let full = render_image(&scene, &s, 2).mean();
        let mut worst = 0.0f32;
        for (a, b) in fast.iter().zip(&full) {
            let d = (*a - *b).abs().max_element() / b.max_element().max(1e-3);
            worst = worst.max(d);
        }
        let bound = match model {
            ShadingModel::Physical => 1e-5,
            ShadingModel::Classic => 2e-6,
        };
        assert!(worst < bound, "{model:?}: relative difference {worst}");
    }
}
