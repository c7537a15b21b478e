//! The deep framebuffer against fresh renders: re-shaded images equal renders made with the
//! new parameters, and what cannot be re-shaded is refused.

use super::*;
use crate::integrator::LightIntegrator;
use crate::render::{
    Film, PixelTake, RenderContext, RenderSettings, final_plan, render_tile, run_to_film,
};
use crate::sampling::Rng;
use crate::scene::{LightMode, Scene, ShadingModel, seed_scene};
use glam::Vec3;
use std::sync::Arc;

fn settings(scene: &Scene, light: LightMode, model: ShadingModel, depth: u32) -> RenderSettings {
    let mut s = RenderSettings::from_scene(scene);
    s.width = 40;
    s.height = 30;
    s.spp = 3;
    s.light_samples = 3;
    s.light = light;
    s.model = model;
    s.max_depth = depth;
    s
}

/// A render of `scene` that keeps its deep framebuffer.
fn deep_render(scene: &Scene, s: &RenderSettings) -> Film {
    let ctx = RenderContext::new(scene, s)
        .with_deep()
        .expect("deep layout");
    run_to_film(Arc::new(ctx), final_plan(s), 2, |_| {}).0
}

/// A fresh render (no deep framebuffer).
fn fresh(scene: &Scene, s: &RenderSettings) -> Vec<Vec3> {
    crate::render::render_image(scene, s, 2).mean()
}

/// Per pixel and channel, |a - b| <= 1e-5 max(|b|, 1e-3 x the image mean).
fn assert_close(a: &[Vec3], b: &[Vec3], what: &str) {
    assert_eq!(a.len(), b.len());
    let mean = b.iter().map(|p| p.element_sum() as f64).sum::<f64>() / (3 * b.len()) as f64;
    let floor = (1e-3 * mean) as f32;
    let mut worst = 0.0f32;
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        for c in 0..3 {
            let e = (x[c] - y[c]).abs() / y[c].abs().max(floor);
            worst = worst.max(e);
            assert!(
                e <= 1e-5,
                "{what}: pixel {i} channel {c}: {} vs fresh {} (relative {e:e})",
                x[c],
                y[c]
            );
        }
    }
    assert!(worst.is_finite());
}

/// The scene with random materials (a `ks` of 0 stays 0: its reflections were never
/// traced), ambient and light colors.
fn perturbed(scene: &Scene, r: &mut Rng) -> Scene {
    let mut s = scene.clone();
    for m in &mut s.materials {
        m.albedo = Vec3::new(r.uniform(), r.uniform(), r.uniform());
        if m.ks > 0.0 {
            m.ks = r.uniform() * 0.9;
        }
    }
    s.ambient = r.uniform() * 0.2;
    for l in &mut s.area_lights {
        l.color = Vec3::new(0.2 + r.uniform(), 0.2 + r.uniform(), 0.2 + r.uniform());
    }
    for l in &mut s.point_lights {
        l.color = Vec3::new(0.2 + r.uniform(), 0.2 + r.uniform(), 0.2 + r.uniform());
    }
    s
}

fn reshade_equals_fresh(s: &RenderSettings, seed: u64) {
    let scene = seed_scene();
    let mut film = deep_render(&scene, s);
    let old = Reshade::from_scene(&scene, s);
    let deep = film.deep.as_ref().expect("deep");
    // The unchanged parameters give back the render itself.
    let before = film.mean();
    let mut same = film.clone();
    same.reshade(&old).expect("reshade");
    assert_close(&same.mean(), &before, "same parameters");
    let mut r = Rng::new(seed);
    let new_scene = perturbed(&scene, &mut r);
    let new = Reshade::from_scene(&new_scene, s);
    assert_eq!(deep.check(&old, &new, false), Ok(Exactness::Exact));
    film.reshade(&new).expect("reshade");
    let what = format!(
        "{:?} {:?} depth {} seed {seed}",
        s.light, s.model, s.max_depth
    );
    assert_close(&film.mean(), &fresh(&new_scene, s), &what);
    assert!(
        film.noise().is_none(),
        "the noise is unknown after a re-shade"
    );
}

#[test]
fn reshaded_images_equal_fresh_renders_for_both_models_lights_and_depths() {
    let scene = seed_scene();
    let mut seed = 1;
    for light in [LightMode::Area, LightMode::Point] {
        for model in [ShadingModel::Classic, ShadingModel::Physical] {
            for depth in 0..=4 {
                seed += 1;
                reshade_equals_fresh(&settings(&scene, light, model, depth), seed);
            }
        }
    }
}

#[test]
fn reshaded_images_equal_fresh_renders_with_the_exact_integrator_and_every_sampler() {
    let scene = seed_scene();
    for model in [ShadingModel::Classic, ShadingModel::Physical] {
        let mut s = settings(&scene, LightMode::Area, model, 4);
        s.light_integrator = LightIntegrator::Exact;
        s.spp = 2;
        reshade_equals_fresh(&s, 40);
    }
    for sampler in [
        crate::scene::SamplerKind::Random,
        crate::scene::SamplerKind::Stratified,
        crate::scene::SamplerKind::Sobol,
    ] {
        let mut s = settings(&scene, LightMode::Area, ShadingModel::Physical, 2);
        s.sampler = sampler;
        reshade_equals_fresh(&s, 50);
        s.classify_shadows = false;
        reshade_equals_fresh(&s, 51);
    }
}

/// Scenes of more than eight lights share one light BVH: the terms are kept as RGB, materials
/// still re-shade, light colors do not.
#[test]
fn many_lights_reshade_materials_and_refuse_light_colors() {
    let mut scene = seed_scene();
    let base = scene.area_lights[0].clone();
    for k in 0..9 {
        let mut l = base.clone();
        for t in &mut l.triangles {
            for v in t.iter_mut() {
                v.x += (k as f64 - 4.0) * 0.09;
            }
        }
        l.color = Vec3::new(1.0, 0.5 + 0.05 * k as f32, 0.8);
        scene.area_lights.push(l);
    }
    let s = settings(&scene, LightMode::Area, ShadingModel::Physical, 2);
    let mut film = deep_render(&scene, &s);
    let deep = film.deep.as_ref().expect("deep");
    assert!(!deep.layout.per_light);
    let old = Reshade::from_scene(&scene, &s);
    let mut r = Rng::new(9);
    let mut new_scene = scene.clone();
    for m in &mut new_scene.materials {
        m.albedo = Vec3::new(r.uniform(), r.uniform(), r.uniform());
    }
    let new = Reshade::from_scene(&new_scene, &s);
    assert_eq!(deep.check(&old, &new, false), Ok(Exactness::Exact));
    let mut lit = new_scene.clone();
    lit.area_lights[3].color = Vec3::ONE;
    assert!(
        deep.check(&old, &Reshade::from_scene(&lit, &s), false)
            .is_err()
    );
    film.reshade(&new).expect("reshade");
    assert_close(&film.mean(), &fresh(&new_scene, &s), "many lights");
}

/// Adaptive sampling keeps the samples each pixel took; the re-shade equals a render that
/// takes exactly those samples (a pixel may stop and resume when a neighbour needs samples, so
/// which samples, pass by pass, not only how many).
#[test]
fn adaptive_reshade_equals_a_render_of_the_same_per_pixel_samples() {
    let scene = seed_scene();
    let mut s = settings(&scene, LightMode::Area, ShadingModel::Classic, 3);
    // (Pixels small enough for some to keep their probe.)
    (s.width, s.height) = (160, 120);
    s.spp = 12;
    // (The pass after the probe, samples 0 to 2, tells a pixel that took the pass from one
    // that kept its probe.)
    s.min_spp = 3;
    s.noise_threshold = 0.05;
    let ctx = RenderContext::new(&scene, &s)
        .with_deep()
        .expect("deep layout");
    let plan = final_plan(&s);
    // Per pass, per tile: which pixels took samples.
    let mut took: Vec<(u32, crate::render::Tile, Vec<PixelTake>)> = Vec::new();
    let (mut film, _) = run_to_film(Arc::new(ctx), plan.clone(), 2, |ev| {
        if let crate::render::RenderEvent::Tile(t) = ev {
            // What each pixel took: nothing, the pass, or (one sample of a longer pass) its
            // probe, kept, right after the probe pass, else the second of its antithetic pair.
            let len = plan[t.pass as usize].samples.len() as u32;
            let after_probe = t.pass > 0 && plan[t.pass as usize - 1].probe;
            took.push((
                t.pass,
                t.tile,
                t.n.iter()
                    .map(|&n| match n {
                        0 => PixelTake::Skip,
                        n if n == len => PixelTake::All,
                        1 if after_probe => PixelTake::Centre,
                        _ => PixelTake::Pair,
                    })
                    .collect::<Vec<_>>(),
            ));
        }
    });
    let counts: Vec<u32> = (0..s.height)
        .flat_map(|y| (0..s.width).map(move |x| (x, y)))
        .map(|(x, y)| film.samples(x, y))
        .collect();
    assert!(counts.iter().any(|&n| n < s.spp) && counts.contains(&s.spp));
    assert!(counts.contains(&1), "no pixel kept its probe");
    let by_samples = |scene: &Scene| {
        let ctx = RenderContext::new(scene, &s);
        let mut want = Film::new(s.width, s.height);
        for (pass, tile, active) in &took {
            let p = &plan[*pass as usize];
            let t = render_tile(
                &ctx,
                *tile,
                p.samples.clone(),
                p.light_samples,
                p.light_integrator,
                1,
                Some(active),
                false,
                &|| false,
            )
            .expect("tile");
            want.merge(&t);
        }
        want.mean()
    };
    assert_close(&film.mean(), &by_samples(&scene), "adaptive, as rendered");
    let new_scene = perturbed(&scene, &mut Rng::new(3));
    film.reshade(&Reshade::from_scene(&new_scene, &s))
        .expect("reshade");
    assert_close(&film.mean(), &by_samples(&new_scene), "adaptive");
}

/// Tiles that arrive after a re-shade (a change mid-render) are shown re-shaded too.
#[test]
fn tiles_after_a_reshade_are_reshaded() {
    let scene = seed_scene();
    let s = settings(&scene, LightMode::Area, ShadingModel::Physical, 2);
    let ctx = RenderContext::new(&scene, &s).with_deep().expect("layout");
    let all = crate::render::tiles(s.width, s.height);
    let mut film = ctx.film();
    let (first, rest) = all.split_at(all.len() / 2);
    let tile = |t: &crate::render::Tile, k: u32| {
        render_tile(
            &ctx,
            *t,
            k..k + 1,
            3,
            s.light_integrator,
            1,
            None,
            true,
            &|| false,
        )
        .expect("tile")
    };
    for t in first {
        film.merge_owned(Box::new(tile(t, 0)));
    }
    let new_scene = perturbed(&scene, &mut Rng::new(5));
    film.reshade(&Reshade::from_scene(&new_scene, &s))
        .expect("reshade");
    for t in rest {
        film.merge_owned(Box::new(tile(t, 0)));
    }
    for t in &all {
        film.merge(&tile(t, 1));
        film.merge_owned(Box::new(tile(t, 2)));
    }
    assert_close(&film.mean(), &fresh(&new_scene, &s), "mid-render change");
}

#[test]
fn what_cannot_be_reshaded_is_detected() {
    let scene = seed_scene();
    let s = settings(&scene, LightMode::Area, ShadingModel::Classic, 4);
    let film = deep_render(&scene, &s);
    let deep = film.deep.as_ref().expect("deep");
    let old = Reshade::from_scene(&scene, &s);
    // A ks raised from 0 (the seed's walls have 0.08: render them with 0 first).
    let mut zero = scene.clone();
    let walls = zero
        .materials
        .iter()
        .position(|m| m.name == "walls")
        .expect("walls");
    zero.materials[walls].ks = 0.0;
    let film0 = deep_render(&zero, &s);
    let old0 = Reshade::from_scene(&zero, &s);
    let raised = Reshade::from_scene(&scene, &s);
    let e = film0
        .deep
        .as_ref()
        .expect("deep")
        .check(&old0, &raised, false);
    assert!(e.is_err_and(|e| e.contains("ks was 0")), "ks raised from 0");
    // Lowering a ks to 0 is fine.
    assert_eq!(
        deep.check(&old, &old0, false),
        Ok(Exactness::Exact),
        "ks lowered to 0"
    );
    // The model.
    let other = Reshade::from_scene(
        &scene,
        &RenderSettings {
            model: ShadingModel::Physical,
            ..s.clone()
        },
    );
    assert!(deep.check(&old, &other, false).is_err(), "model");
    // A light that was black.
    let mut dark = scene.clone();
    dark.area_lights[0].color = Vec3::ZERO;
    let film_dark = deep_render(&dark, &s);
    assert!(
        film_dark
            .deep
            .as_ref()
            .expect("deep")
            .check(&Reshade::from_scene(&dark, &s), &old, false)
            .is_err(),
        "a black light"
    );
    // Russian roulette: ks changes are unbiased but only equal in expectation.
    let mut ks = scene.clone();
    ks.materials[walls].ks = 0.3;
    let new = Reshade::from_scene(&ks, &s);
    assert_eq!(deep.check(&old, &new, true), Ok(Exactness::InExpectation));
    let mut alb = scene.clone();
    alb.materials[walls].albedo = Vec3::ONE;
    let new = Reshade::from_scene(&alb, &s);
    assert_eq!(deep.check(&old, &new, true), Ok(Exactness::Exact));
    // Too many materials for the chain keys at this depth.
    let mut many = scene.clone();
    for k in 0..5000 {
        many.materials.push(crate::scene::Material {
            name: format!("m{k}"),
            albedo: Vec3::ONE,
            ks: 0.5,
        });
    }
    assert!(RenderContext::new(&many, &s).with_deep().is_err());
}

/// Russian roulette records its decisions: with the `ks` unchanged the re-shade equals the
/// fresh render; with new `ks` it stays unbiased (its mean over seeds matches).
#[test]
fn russian_roulette_reshades_albedo_exactly() {
    let scene = seed_scene();
    let mut s = settings(&scene, LightMode::Area, ShadingModel::Classic, 4);
    s.russian_roulette = true;
    let mut film = deep_render(&scene, &s);
    assert!(film.deep.is_some());
    let mut new_scene = scene.clone();
    for m in &mut new_scene.materials {
        m.albedo = Vec3::new(0.9, 0.1, 0.5);
    }
    film.reshade(&Reshade::from_scene(&new_scene, &s))
        .expect("reshade");
    assert_close(&film.mean(), &fresh(&new_scene, &s), "roulette, albedo");
}

/// The bound of the deep framebuffer issue: the seed at 640 x 480, 16 spp, depth 4 keeps at
/// most 64 MB of terms (light samples do not change the terms' size, so one is used).
#[test]
fn seed_deep_framebuffer_at_640x480_16spp_depth4_fits_64_mb() {
    let scene = seed_scene();
    for light in [LightMode::Area, LightMode::Point] {
        let mut s = RenderSettings::from_scene(&scene);
        (s.width, s.height, s.spp, s.max_depth) = (640, 480, 16, 4);
        s.light_samples = 1;
        s.light = light;
        let film = deep_render(&scene, &s);
        let deep = film.deep.as_ref().expect("deep");
        let bytes = deep.heap_bytes();
        assert!(deep.broken().is_none());
        assert!(
            bytes <= 64 << 20,
            "{light:?}: {bytes} bytes in {} entries",
            deep.entries()
        );
        // Every sampled pixel has at least one chain.
        assert!(deep.entries() >= 640 * 480);
    }
}

fn meta_of(scene: &Scene, s: &RenderSettings) -> file::DeepMeta {
    file::DeepMeta {
        scene: scene.name.clone(),
        scene_file: None,
        settings: s.clone(),
        materials: scene.materials.iter().map(|m| m.name.clone()).collect(),
        recorded: Reshade::from_scene(scene, s),
    }
}

#[test]
fn pdeep_files_round_trip() {
    let scene = seed_scene();
    let s = settings(&scene, LightMode::Area, ShadingModel::Physical, 3);
    let film = deep_render(&scene, &s);
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("seed.pdeep");
    let meta = meta_of(&scene, &s);
    file::write(&path, &film, &meta).expect("write");
    let (mut back, m) = file::read(&path).expect("read");
    assert_eq!(m, meta);
    assert_eq!(back.deep, film.deep);
    assert_close(&back.mean(), &film.mean(), "as recorded");
    let new_scene = perturbed(&scene, &mut Rng::new(11));
    let new = Reshade::from_scene(&new_scene, &s);
    back.reshade(&new).expect("reshade");
    assert_close(&back.mean(), &fresh(&new_scene, &s), "read back, re-shaded");
    for y in 0..s.height {
        for x in 0..s.width {
            assert_eq!(back.samples(x, y), film.samples(x, y));
            assert_eq!(back.class(x, y), film.class(x, y));
        }
    }
}

#[test]
fn every_bad_pdeep_file_is_a_clear_error() {
    let scene = seed_scene();
    let s = settings(&scene, LightMode::Area, ShadingModel::Classic, 2);
    let film = deep_render(&scene, &s);
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("a.pdeep");
    file::write(&path, &film, &meta_of(&scene, &s)).expect("write");
    let good = std::fs::read(&path).expect("read");
    let err = |b: &[u8]| file::parse(b).err().unwrap_or_default();
    assert!(err(b"[camera]\neye = [0, 1, 2]\n").contains("not a penumbra deep framebuffer"));
    assert!(err(&[]).contains("not a penumbra deep framebuffer"));
    // Truncated anywhere: the checksum (or the header) notices.
    for cut in [9, 15, 40, good.len() / 2, good.len() - 1] {
        let e = err(&good[..cut]);
        assert!(
            e.contains("truncated") || e.contains("checksum"),
            "cut at {cut}: {e}"
        );
    }
    // One flipped bit.
    let mut bad = good.clone();
    let k = bad.len() * 2 / 3;
    bad[k] ^= 0x10;
    assert!(err(&bad).contains("checksum"));
    // Another version.
    let mut v2 = good.clone();
    v2[8..12].copy_from_slice(&2u32.to_le_bytes());
    assert!(err(&v2).contains("version 2"));
    // A consistent checksum over inconsistent data: each check names the problem.
    let resum = |mut b: Vec<u8>| {
        let n = b.len() - 4;
        let c = crc32fast::hash(&b[..n]);
        b[n..].copy_from_slice(&c.to_le_bytes());
        b
    };
    let mut extra = good[..good.len() - 4].to_vec();
    extra.extend_from_slice(&[0, 0, 0, 0, 0]);
    extra.extend_from_slice(&[0; 4]);
    assert!(err(&resum(extra)).contains("bytes after the data"));
    let hlen = u32::from_le_bytes([good[12], good[13], good[14], good[15]]) as usize;
    let mut hdr = good.clone();
    hdr[16 + hlen / 2] = b'\x01';
    assert!(err(&resum(hdr)).contains("header"));
    // Every prefix is refused without a panic.
    for cut in (0..good.len()).step_by(97) {
        assert!(file::parse(&good[..cut]).is_err());
    }
    assert!(
        file::read(&dir.path().join("missing.pdeep")).is_err_and(|e| e.contains("missing.pdeep"))
    );
}
