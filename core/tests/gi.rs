//! Global illumination (`--gi path`): the furnace test's exact answer, energy conservation,
//! agreement with direct light where the depth allows no bounce, and an independent brute-force
//! path tracer (no next-event estimation, no shadow classification) on the seed room.

use glam::{DVec3, Vec3};
use penumbra_core::geometry::{Ray, ShadingPoint, WatertightIntersector};
use penumbra_core::integrator::{GiMode, cosine_hemisphere};
use penumbra_core::prepared::{PreparedScene, Prim};
use penumbra_core::render::{RenderSettings, render_image};
use penumbra_core::sampling::hash;
use penumbra_core::scene::{LightMode, Scene, ShadingModel, parse_scene, seed_scene};

/// A closed cube `[-1, 1]^3` whose six faces are area lights of radiance `le` emitting inward,
/// each also reflecting diffusely with albedo `a`; the camera sits inside.
fn furnace(a: f32, le: f32) -> Scene {
    let mut text = String::from(
        r#"
[camera]
eye = [0.1, 0.2, 0.3]
look_at = [0.5, -0.3, -1.0]
vfov_deg = 100.0
width = 24
height = 16
[materials.unused]
albedo = [0.5, 0.5, 0.5]
[render]
model = "physical"
"#,
    );
    // Each face: its axis, its side, and corners ordered so that the normal points inward.
    for axis in 0..3 {
        for side in [-1.0f64, 1.0] {
            let corner = |u: f64, v: f64| {
                let mut p = [0.0; 3];
                p[axis] = side;
                p[(axis + 1) % 3] = u;
                p[(axis + 2) % 3] = v;
                DVec3::from_array(p)
            };
            let mut q = [
                corner(-1., -1.),
                corner(1., -1.),
                corner(1., 1.),
                corner(-1., 1.),
            ];
            let n = (q[1] - q[0]).cross(q[2] - q[0]);
            if n.dot(-q[0]) < 0.0 {
                q.reverse();
            }
            let f = |p: DVec3| format!("[{}, {}, {}]", p.x, p.y, p.z);
            text += &format!(
                "[[area_lights]]\nradiance = {le}\nalbedo = [{a}, {a}, {a}]\ntriangles = [[{}, {}, {}], [{}, {}, {}]]\n",
                f(q[0]),
                f(q[1]),
                f(q[2]),
                f(q[0]),
                f(q[2]),
                f(q[3])
            );
        }
    }
    parse_scene(&text, "furnace.toml").expect("the furnace scene parses")
}

fn gi_settings(scene: &Scene, depth: u32, spp: u32, seed: u64) -> RenderSettings {
    let mut s = RenderSettings::from_scene(scene);
    s.model = ShadingModel::Physical;
    s.gi = GiMode::Path;
    s.max_depth = depth;
    s.spp = spp;
    s.light_samples = 4;
    s.seed = seed;
    s
}

/// Mean and standard error of the mean of `v`.
fn mean_se(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, (var / n).sqrt())
}

/// Mean and standard error of the pixels' red channel.
fn pixel_stats(scene: &Scene, s: &RenderSettings) -> (f64, f64) {
    let film = render_image(scene, s, 2);
    let v: Vec<f64> = (0..s.height)
        .flat_map(|y| (0..s.width).map(move |x| (x, y)))
        .map(|(x, y)| film.pixel(x, y).x as f64)
        .collect();
    assert!(v.iter().all(|x| x.is_finite()));
    mean_se(&v)
}

#[test]
fn furnace_matches_the_geometric_series() {
    // Every vertex sees emission Le over its whole hemisphere: the first hit returns Le, and
    // each of the D + 1 shaded vertices (the first hit and D bounces) adds a^k Le by NEE, so
    // L = Le * sum_{k=0}^{D+1} a^k (Russian roulette, past 3 bounces, adds noise, no bias).
    for (a, le, depth) in [
        (0.5f32, 1.0f32, 0u32),
        (0.5, 2.0, 2),
        (0.8, 1.0, 6),
        (0.3, 1.0, 9),
    ] {
        let scene = furnace(a, le);
        let (mean, se) = pixel_stats(&scene, &gi_settings(&scene, depth, 8, 1));
        let exact: f64 = (0..=depth + 1)
            .map(|k| le as f64 * (a as f64).powi(k as i32))
            .sum();
        assert!(
            (mean - exact).abs() <= 3.0 * se + 2e-5 * exact,
            "a {a}, Le {le}, depth {depth}: {mean} vs {exact} (se {se})"
        );
    }
}

#[test]
fn albedo_one_conserves_energy_and_needs_depth() {
    // No absorption: each vertex adds Le, so the radiance grows with depth without bound.
    let scene = furnace(1.0, 1.0);
    for depth in [1u32, 4, 12] {
        let (mean, se) = pixel_stats(&scene, &gi_settings(&scene, depth, 2, 3));
        let exact = (depth + 2) as f64;
        assert!(
            (mean - exact).abs() <= 3.0 * se + 1e-4 * exact,
            "depth {depth}: {mean}"
        );
    }
    // Albedo 0: direct emission only, whatever the depth.
    let scene = furnace(0.0, 1.5);
    let (mean, _) = pixel_stats(&scene, &gi_settings(&scene, 8, 2, 3));
    assert!((mean - 1.5).abs() < 1e-5, "{mean}");
}

/// The seed room, all diffuse, under the physical model at `w x h`.
fn diffuse_seed(w: u32, h: u32) -> Scene {
    let mut scene = seed_scene();
    for m in &mut scene.materials {
        m.ks = 0.0;
    }
    scene.ambient = 0.0;
    scene.camera.width = w;
    scene.camera.height = h;
    scene
}

/// The image's mean luminance over `seeds` renders: mean and standard error across them.
fn image_mean(scene: &Scene, s: &RenderSettings, seeds: u64) -> (f64, f64) {
    let v: Vec<f64> = (0..seeds)
        .map(|k| {
            let mut s = s.clone();
            s.seed = 1000 + k;
            let film = render_image(scene, &s, 2);
            film.mean()
                .iter()
                .map(|c| (c.x + c.y + c.z) as f64 / 3.0)
                .sum::<f64>()
                / (s.width * s.height) as f64
        })
        .collect();
    mean_se(&v)
}

#[test]
fn depth_zero_is_the_direct_light() {
    // With no bounce, GI keeps only the first hit's light: NEE weighted against the cosine
    // lobe's hits of the light (the power heuristic in penumbra, 0 where lit) must add up to
    // the unweighted direct light of `--gi off`.
    let scene = diffuse_seed(48, 36);
    let gi = gi_settings(&scene, 0, 16, 0);
    let mut off = gi.clone();
    off.gi = GiMode::Off;
    let (a, sa) = image_mean(&scene, &gi, 6);
    let (b, sb) = image_mean(&scene, &off, 6);
    let se = (sa * sa + sb * sb).sqrt();
    assert!(
        (a - b).abs() <= 3.0 * se + 1e-4 * b,
        "gi {a} ± {sa}, off {b} ± {sb}"
    );
}

/// An independent path tracer: cosine-lobe directions only (no next-event estimation, no
/// classification, no MIS), emission counted wherever a ray meets a light's front, at most
/// `depth` bounces after the first hit plus the emission the last ray reaches.
fn brute_force(scene: &Scene, depth: u32, spp: u32, seed: u64) -> f64 {
    let accel = PreparedScene::new(scene, LightMode::Area);
    let s = gi_settings(scene, depth, spp, 0);
    let ctx = penumbra_core::render::RenderContext::new(scene, &s);
    let cam = &ctx.camera;
    let mut total = 0.0f64;
    for y in 0..s.height {
        for x in 0..s.width {
            for k in 0..spp as u64 {
                let h = hash(&[seed, x as u64, y as u64, k, 0xB0]);
                let u = |i: u64| (hash(&[h, i]) >> 40) as f32 / (1u64 << 24) as f32;
                let mut ray = cam.ray(
                    (x as f32 + u(0)) / s.width as f32,
                    (y as f32 + u(1)) / s.height as f32,
                );
                let mut beta = Vec3::ONE;
                let mut l = Vec3::ZERO;
                for bounce in 0..=depth + 1 {
                    let Some(hit) = accel
                        .bvh
                        .closest::<WatertightIntersector>(&ray, f32::INFINITY)
                    else {
                        break;
                    };
                    let tri = *accel.bvh.triangle(hit.prim);
                    match accel.prims[hit.prim as usize] {
                        Prim::Emitter(i) => {
                            let lt = &accel.lights.area_tris[i as usize];
                            if lt.tri.n.dot(ray.d) < 0.0 {
                                l += beta * accel.lights.areas[lt.light as usize].radiance;
                            }
                            break;
                        }
                        Prim::Surface(m) => {
                            if bounce > depth {
                                break;
                            }
                            let sp = ShadingPoint::on(&tri, hit.tri.b1, hit.tri.b2, ray.d);
                            beta *= scene.materials[m as usize].albedo;
                            let d = cosine_hemisphere(
                                glam::Vec2::new(u(2 + 2 * bounce as u64), u(3 + 2 * bounce as u64)),
                                sp.n,
                            );
                            ray = Ray::new(sp.spawn(sp.n), d);
                        }
                    }
                }
                total += ((l.x + l.y + l.z) / 3.0) as f64;
            }
        }
    }
    total / (s.width * s.height * spp) as f64
}

#[test]
fn agrees_with_brute_force_path_tracing() {
    // Image means over the all-diffuse seed room at two bounces: penumbra's estimator (NEE in
    // closed form where lit, shadow rays in penumbra, MIS against the cosine lobe) against
    // cosine-lobe sampling alone. The brute-force estimate's own spread sets the tolerance,
    // measured over independent batches.
    let scene = diffuse_seed(32, 24);
    let (a, sa) = image_mean(&scene, &gi_settings(&scene, 2, 16, 0), 4);
    let batches: Vec<f64> = (0..8).map(|b| brute_force(&scene, 2, 1024, b)).collect();
    let (m, sb) = mean_se(&batches);
    let se = (sa * sa + sb * sb).sqrt();
    eprintln!("penumbra {a} ± {sa}, brute force {m} ± {sb}");
    assert!(
        (a - m).abs() <= 3.5 * se,
        "penumbra {a} ± {sa}, brute force {m} ± {sb}"
    );
    assert!(sb < 0.01 * m, "brute force too imprecise: {sb} of {m}");
}

/// Two facing plates a unit apart and a small light just under the upper one, shining down;
/// the camera looks at the upper plate, which only the lower plate lights (one bounce).
fn plates() -> Scene {
    let text = r#"
[camera]
eye = [0.0, 0.2, 0.0]
look_at = [0.6, 1.0, 0.0]
vfov_deg = 50.0
width = 24
height = 16
[materials.floor]
albedo = [0.7, 0.6, 0.5]
[materials.top]
albedo = [0.5, 0.5, 0.5]
[render]
model = "physical"
[[triangles]]
material = "floor"
v = [[-3.0, 0.0, -3.0], [-3.0, 0.0, 3.0], [3.0, 0.0, 3.0]]
[[triangles]]
material = "floor"
v = [[-3.0, 0.0, -3.0], [3.0, 0.0, 3.0], [3.0, 0.0, -3.0]]
[[triangles]]
material = "top"
v = [[-3.0, 1.0, -3.0], [3.0, 1.0, 3.0], [-3.0, 1.0, 3.0]]
[[triangles]]
material = "top"
v = [[-3.0, 1.0, -3.0], [3.0, 1.0, -3.0], [3.0, 1.0, 3.0]]
[[area_lights]]
radiance = 200.0
triangles = [[[-1.2, 0.9, -0.2], [-0.8, 0.9, -0.2], [-0.8, 0.9, 0.2]], [[-1.2, 0.9, -0.2], [-0.8, 0.9, 0.2], [-1.2, 0.9, 0.2]]]
"#;
    parse_scene(text, "plates.toml").expect("the plates scene parses")
}

#[test]
fn unclamped_radiosity_converges_to_path_tracing() {
    // Every VPL the upper plate gathers lies on the lower plate, a unit away: the estimator's
    // variance is finite, so unclamped instant radiosity must agree with path tracing.
    let scene = plates();
    let path = gi_settings(&scene, 1, 16, 0);
    let mut rad = path.clone();
    rad.gi = GiMode::Radiosity;
    rad.vpl_clamp = false;
    let mut off = path.clone();
    off.gi = GiMode::Off;
    let (direct, _) = image_mean(&scene, &off, 1);
    assert_eq!(direct, 0.0, "the light shines away from the upper plate");
    let (a, sa) = image_mean(&scene, &path, 8);
    let (b, sb) = image_mean(&scene, &rad, 8);
    let se = (sa * sa + sb * sb).sqrt();
    assert!(a > 1e-3, "the upper plate is lit: {a}");
    assert!(
        (a - b).abs() <= 3.0 * se,
        "path {a} ± {sa}, radiosity {b} ± {sb}"
    );
    assert!(se < 0.02 * a, "too imprecise: {se} of {a}");
}

#[test]
fn clamped_radiosity_is_close_to_path_tracing_on_the_seed_room() {
    // The clamp removes light near corners: a bias, small over the whole image.
    let scene = diffuse_seed(32, 24);
    let path = gi_settings(&scene, 4, 32, 0);
    let mut rad = path.clone();
    rad.gi = GiMode::Radiosity;
    rad.spp = 8;
    let (a, sa) = image_mean(&scene, &path, 4);
    let (b, sb) = image_mean(&scene, &rad, 4);
    let mut off = path.clone();
    off.gi = GiMode::Off;
    let (direct, _) = image_mean(&scene, &off, 1);
    eprintln!("direct {direct}, path {a} ± {sa}, radiosity {b} ± {sb}");
    assert!(
        a > 1.2 * direct,
        "indirect light adds at least a fifth here"
    );
    assert!(
        b <= a + 3.0 * (sa * sa + sb * sb).sqrt(),
        "the clamp only removes light"
    );
    assert!(
        (a - b).abs() < 0.05 * a,
        "path {a} ± {sa}, radiosity {b} ± {sb}"
    );
}

#[test]
fn gi_renders_are_deterministic_and_finite() {
    let scene = diffuse_seed(24, 18);
    for gi in [GiMode::Path, GiMode::Radiosity] {
        let mut s = gi_settings(&scene, 3, 4, 5);
        s.gi = gi;
        let a = render_image(&scene, &s, 2).mean();
        let b = render_image(&scene, &s, 1).mean();
        assert_eq!(a, b, "{gi:?}: same seed, same image (any thread count)");
        assert!(a.iter().all(|c| c.is_finite() && c.min_element() >= 0.0));
    }
}

#[test]
fn interior_occluders_block_every_segment_the_scene_blocks() {
    // Radiosity's shadow segments run between points of the scene; only triangles whose plane
    // cuts the bounding box can block those. Brute force: random segments inside the seed
    // room's box meet a triangle exactly when they meet an interior occluder.
    let scene = seed_scene();
    let accel = PreparedScene::new(&scene, LightMode::Area);
    let occ = accel.interior_occluders();
    assert!(
        !occ.is_empty() && occ.len() < accel.bvh.len(),
        "{} of {}",
        occ.len(),
        accel.bvh.len()
    );
    let b = accel.bvh.bounds();
    let at = |h: u64| {
        let u = |i: u64| (hash(&[h, i]) >> 40) as f32 / (1u64 << 24) as f32;
        b.min + (b.max - b.min) * Vec3::new(u(0), u(1), u(2))
    };
    let mut blocked = 0;
    for k in 0..20_000u64 {
        let (p, q) = (at(2 * k), at(2 * k + 1));
        let ray = Ray::new(p, q - p);
        let all = accel.bvh.any_hit::<WatertightIntersector>(&ray, 1.0);
        let inner = occ.any_hit::<WatertightIntersector>(&accel.bvh, &ray, 1.0);
        assert_eq!(all, inner, "segment {k}: {p} -> {q}");
        blocked += all as u32;
    }
    assert!(blocked > 100, "the test must meet occluders: {blocked}");
}
