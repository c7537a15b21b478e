use super::*;
use crate::geometry::{Ray, WatertightIntersector, point_error, spawn_ray_to};
use crate::integrator::{Integrator, LightIntegrator, RayCounts, SampleSettings, Scratch};
use crate::radiometry::quadrature::{TriangleRule, integrate_ring};
use crate::radiometry::{unoccluded_classic, unoccluded_irradiance};
use crate::sampling::{PointSetKey, Rng, hash, square_to_triangle};
use crate::scene::{LightMode, SamplerKind, parse_scene, seed_scene};
use crate::shading::ShadeParams;
use glam::{DVec3, Vec3};

fn light() -> Triangle {
    // Emitting downward (normal -y) toward points below it.
    Triangle::new(
        Vec3::new(-0.3, 1.2, -0.2),
        Vec3::new(0.5, 1.4, -0.4),
        Vec3::new(0.2, 1.1, 0.6),
    )
}

/// Points below the light, with normals from straight up to tilted past the light's edge.
fn unoccluded_points() -> Vec<(Vec3, Vec3)> {
    vec![
        (Vec3::ZERO, Vec3::Y),
        (
            Vec3::new(0.4, 0.3, 0.1),
            Vec3::new(0.2, 1.0, -0.1).normalize(),
        ),
        (
            Vec3::new(-1.0, 0.0, 0.5),
            Vec3::new(1.0, 0.4, 0.0).normalize(),
        ),
        (
            Vec3::new(0.1, 0.9, 0.0),
            Vec3::new(-0.3, 0.2, 1.0).normalize(),
        ),
    ]
}

/// Brute-force Monte Carlo of the two models' area means over the light (occlusion ignored).
fn mc_means(p: Vec3, n: Vec3, light: &Triangle, samples: usize, seed: u64) -> (f64, f64) {
    let mut r = Rng::new(seed);
    let (p, n) = (p.as_dvec3(), n.as_dvec3());
    let v = light.v.map(|v| v.as_dvec3());
    let ln = (v[1] - v[0]).cross(v[2] - v[0]).normalize();
    let (mut classic, mut physical) = (0.0, 0.0);
    for _ in 0..samples {
        // f64 uniforms from two f32 draws, so the estimate is not limited by 24-bit points.
        let u1 = r.uniform() as f64 + r.uniform() as f64 / 16777216.0;
        let u2 = r.uniform() as f64 + r.uniform() as f64 / 16777216.0;
        let (su, sv) = (u1.sqrt(), u2);
        let y = v[0] * (1.0 - su) + v[1] * (su * (1.0 - sv)) + v[2] * (su * sv);
        let w = y - p;
        let d2 = w.length_squared();
        let cx = (n.dot(w) / d2.sqrt()).max(0.0);
        let cy = (-ln.dot(w) / d2.sqrt()).max(0.0);
        classic += cx;
        physical += cx * cy / d2;
    }
    (classic / samples as f64, physical / samples as f64)
}

fn area(t: &Triangle) -> f64 {
    let v = t.v.map(|v| v.as_dvec3());
    0.5 * (v[1] - v[0]).cross(v[2] - v[0]).length()
}

#[test]
fn closed_forms_match_brute_force_monte_carlo() {
    let l = light();
    // The first three points (the fourth is close to the light: 10^6 samples do not reach 1e-3).
    for (i, (p, n)) in unoccluded_points().into_iter().take(3).enumerate() {
        let (mc_c, mc_p) = mc_means(p, n, &l, 1_000_000, 17 + i as u64);
        let exact_p = unoccluded_irradiance(p, n, &l) / area(&l);
        let exact_c = unoccluded_classic(p, n, &l);
        assert!(
            (exact_p - mc_p).abs() <= 1e-3 * exact_p,
            "physical at {p}: {exact_p} vs MC {mc_p}"
        );
        assert!(
            (exact_c - mc_c).abs() <= 1e-3 * exact_c,
            "classic at {p}: {exact_c} vs MC {mc_c}"
        );
    }
}

#[test]
fn closed_forms_match_an_independent_fine_quadrature() {
    let l = light();
    let fine = TriangleRule::new(20);
    for (p, n) in unoccluded_points() {
        let (pd, nd) = (p.as_dvec3(), n.as_dvec3());
        let ring = clip_to_half_space(&l.v.map(|v| v.as_dvec3() - pd), nd);
        // The normal in f64 from the vertices (the f32 one is off by 1e-8).
        let v = l.v.map(|v| v.as_dvec3());
        let ln = (v[1] - v[0]).cross(v[2] - v[0]).normalize();
        // Physical: Lambert's closed form against the quadrature of cos cos / r^2.
        let phys = |y: DVec3| {
            let d2 = y.length_squared();
            (nd.dot(y)).max(0.0) * (-ln.dot(y)).max(0.0) / (d2 * d2)
        };
        let q = integrate_ring(&fine, &ring, ln, 0.25, &phys).abs();
        let e = unoccluded_irradiance(p, n, &l);
        assert!((e - q).abs() <= 1e-9 * e, "physical at {p}: {e} vs {q}");
        // Classic: the default (fast) rule against a far finer one.
        let f = |y: DVec3| (nd.dot(y) / y.length()).max(0.0);
        let q = integrate_ring(&fine, &ring, ln, 0.25, &f).abs() / area(&l);
        let c = unoccluded_classic(p, n, &l);
        assert!((c - q).abs() <= 1e-9 * c, "classic at {p}: {c} vs {q}");
    }
}

#[test]
fn classic_quadrature_stays_accurate_close_to_the_light() {
    // A point almost on the light's plane and one right under a vertex: the subdivision must
    // keep the default rule within 1e-7.
    let l = light();
    let fine = TriangleRule::new(24);
    for (p, n) in [
        (Vec3::new(0.1, 1.18, 0.1), Vec3::Y),
        (
            Vec3::new(-0.29, 1.15, -0.19),
            Vec3::new(0.3, 1.0, 0.2).normalize(),
        ),
    ] {
        let (pd, nd) = (p.as_dvec3(), n.as_dvec3());
        let ring = clip_to_half_space(&l.v.map(|v| v.as_dvec3() - pd), nd);
        let f = |y: DVec3| (nd.dot(y) / y.length()).max(0.0);
        let q = integrate_ring(&fine, &ring, l.n.as_dvec3(), 0.1, &f).abs() / area(&l);
        let c = unoccluded_classic(p, n, &l);
        assert!((c - q).abs() <= 1e-7 * c, "classic at {p}: {c} vs {q}");
    }
}

const HALF: &str = r#"
[camera]
eye = [0.0, 0.5, 3.0]
look_at = [0.0, 0.0, 0.0]
vfov_deg = 40.0
width = 8
height = 8
[materials.m]
albedo = [0.5, 0.5, 0.5]
[[triangles]]
material = "m"
v = [[-10.0, 0.0, -10.0], [-10.0, 0.0, 20.0], [20.0, 0.0, -10.0]]
[[triangles]]
material = "m"
v = [[0.0, 0.5, -10.0], [-20.0, 0.5, 0.0], [0.0, 0.5, 10.0]]
[[area_lights]]
triangles = [
  [[-0.5, 1.0, -0.5], [0.5, 1.0, -0.5], [0.5, 1.0, 0.5]],
  [[-0.5, 1.0, -0.5], [0.5, 1.0, 0.5], [-0.5, 1.0, 0.5]],
]
"#;

#[test]
fn a_half_plane_occluder_on_the_axis_hides_exactly_half() {
    let scene = parse_scene(HALF, "half.toml").expect("test scene");
    let accel = PreparedScene::new(&scene, LightMode::Area);
    // The floor point on the light's axis, directly below its centre.
    let floor = *accel.bvh.triangle(0);
    let p = accel.to_local(glam::DVec3::ZERO);
    let sp = ShadingPoint {
        p,
        err: Vec3::ZERO,
        n: Vec3::Y,
    };
    assert!(floor.n.dot(Vec3::Y).abs() > 0.99);
    let mut s = ExactScratch::default();
    for model in [ShadingModel::Physical, ShadingModel::Classic] {
        let (mut shadowed, mut open) = (0.0, 0.0);
        for lt in &accel.lights.area_tris {
            let a = area(&lt.tri);
            shadowed += a * light_mean(
                &accel,
                &accel.area_occluders[lt.light as usize],
                &sp,
                0,
                &lt.tri,
                model,
                &mut s,
            );
            open += a * match model {
                ShadingModel::Physical => unoccluded_irradiance(p, sp.n, &lt.tri) / a,
                ShadingModel::Classic => unoccluded_classic(p, sp.n, &lt.tri),
            };
        }
        let ratio = shadowed / open;
        assert!((ratio - 0.5).abs() < 1e-9, "{model:?}: ratio {ratio}");
    }
}

/// A point on the first surface below `(x, y, z)` (world) of the seed scene.
fn floor_point(
    accel: &PreparedScene,
    x: f64,
    y: f64,
    z: f64,
    down: Vec3,
) -> Option<(ShadingPoint, u32)> {
    let o = accel.to_local(glam::DVec3::new(x, y, z));
    let hit = accel
        .bvh
        .closest::<WatertightIntersector>(&Ray::new(o, down), f32::INFINITY)?;
    let tri = accel.bvh.triangle(hit.prim);
    Some((
        ShadingPoint::on(tri, hit.tri.b1, hit.tri.b2, down),
        hit.prim,
    ))
}

/// Shading points of the seed room: a grid of `n[0] x n[1]` on the floor at `x0 + dx i`,
/// `z0 + dz j` (`g = [x0, dx, z0, dz]`; under the hexahedron: its shadow and penumbra), and
/// `dirs` points on walls and on the hexahedron, seen along random directions.
fn room_points(
    accel: &PreparedScene,
    r: &mut Rng,
    n: [usize; 2],
    g: [f64; 4],
    dirs: usize,
) -> Vec<(ShadingPoint, u32)> {
    let mut points = Vec::new();
    for i in 0..n[0] {
        for j in 0..n[1] {
            let (x, z) = (g[0] + g[1] * i as f64, g[2] + g[3] * j as f64);
            points.extend(floor_point(accel, x, 0.04, z, -Vec3::Y));
        }
    }
    for _ in 0..dirs {
        let d = Vec3::new(r.uniform() - 0.5, r.uniform() - 0.7, r.uniform() - 0.5).normalize();
        points.extend(floor_point(accel, 0.0, 1.5, 0.5, d));
    }
    points
}

/// Brute-force Monte Carlo of the area mean with shadow rays: (mean, standard error).
fn mc_occluded(
    accel: &PreparedScene,
    sp: &ShadingPoint,
    light: &Triangle,
    model: ShadingModel,
    n: usize,
    r: &mut Rng,
) -> (f64, f64) {
    let (mut s, mut s2) = (0.0f64, 0.0f64);
    let o = sp.spawn(sp.n);
    for _ in 0..n {
        let [b0, b1, b2] = square_to_triangle(r.uniform(), r.uniform());
        let y = light.point(b1, b2);
        let w = (y - sp.p).as_dvec3();
        let d2 = w.length_squared();
        let cx = sp.n.as_dvec3().dot(w) / d2.sqrt();
        let cy = -light.n.as_dvec3().dot(w) / d2.sqrt();
        let mut f = 0.0;
        if cx > 0.0 && cy > 0.0 {
            let err = point_error(&light.v, b0, b1, b2);
            let ray = spawn_ray_to(o, sp.n, y, err, light.n);
            if let Some((ray, t_max)) = ray
                && !accel.bvh.any_hit::<WatertightIntersector>(&ray, t_max)
            {
                f = match model {
                    ShadingModel::Classic => cx,
                    ShadingModel::Physical => cx * cy / d2,
                };
            }
        }
        s += f;
        s2 += f * f;
    }
    let mean = s / n as f64;
    let var = (s2 / n as f64 - mean * mean).max(0.0);
    (mean, (var / n as f64).sqrt())
}

#[test]
fn exact_with_occluders_matches_monte_carlo_in_the_seed_scene() {
    let scene = seed_scene();
    let accel = PreparedScene::new(&scene, LightMode::Area);
    let mut r = Rng::new(99);
    let mut s = ExactScratch::default();
    let points = room_points(&accel, &mut r, [8, 6], [-0.9, 0.25, -1.5, 0.3], 16);
    assert!(points.len() >= 60);
    let (mut penumbra, mut checked) = (0, 0);
    for (sp, prim) in &points {
        for lt in &accel.lights.area_tris {
            for model in [ShadingModel::Physical, ShadingModel::Classic] {
                let exact = light_mean(
                    &accel,
                    &accel.area_occluders[lt.light as usize],
                    sp,
                    *prim,
                    &lt.tri,
                    model,
                    &mut s,
                );
                let (mc, se) = mc_occluded(&accel, sp, &lt.tri, model, 20_000, &mut r);
                assert!(
                    (exact - mc).abs() <= 4.0 * se + 1e-6 * mc.abs(),
                    "{model:?} at {}: exact {exact} MC {mc} (se {se})",
                    sp.p
                );
                checked += 1;
                if model == ShadingModel::Physical {
                    let open = unoccluded_irradiance(sp.p, sp.n, &lt.tri) / area(&lt.tri);
                    if exact > 0.02 * open && exact < 0.98 * open {
                        penumbra += 1;
                    }
                }
            }
        }
    }
    assert!(checked >= 200, "{checked}");
    assert!(penumbra >= 10, "only {penumbra} penumbra cases");
}

/// Root-mean-square relative error, over `seeds` pixel keys, of the sampled direct term against
/// exact at each point.
fn sampled_error(
    accel: &PreparedScene,
    points: &[(ShadingPoint, u32)],
    sampler: SamplerKind,
    n: u32,
    seeds: u64,
) -> f64 {
    let shade = ShadeParams::from_scene(&seed_scene(), ShadingModel::Physical);
    let mk = |li| Integrator {
        accel,
        shade: &shade,
        settings: SampleSettings {
            light_samples: n,
            sampler,
            max_depth: 0,
            light_integrator: li,
            russian_roulette: false,
            signatures: None,
            gi: Default::default(),
            // Trace every shadow ray: this measures the samplers themselves.
            classify_shadows: false,
        },
    };
    let (sampled, exact) = (mk(LightIntegrator::Sampled), mk(LightIntegrator::Exact));
    let mut scratch = Scratch::default();
    let mut c = RayCounts::default();
    let mut acc = 0.0;
    let mut count = 0.0;
    for (k, (sp, prim)) in points.iter().enumerate() {
        let key = PointSetKey {
            pixel: 0,
            sample: 0,
            stream: 0,
        };
        let e = exact
            .direct::<WatertightIntersector>(sp, *prim, key, &mut c, &mut scratch)
            .x as f64;
        for seed in 0..seeds {
            let key = PointSetKey {
                pixel: hash(&[seed, k as u64, 7]),
                ..key
            };
            let v = sampled
                .direct::<WatertightIntersector>(sp, *prim, key, &mut c, &mut scratch)
                .x as f64;
            acc += ((v - e) / e).powi(2);
            count += 1.0;
        }
    }
    (acc / count).sqrt()
}

/// Floor points in the hexahedron's penumbra (partly lit from both light triangles' union).
fn penumbra_points(accel: &PreparedScene) -> Vec<(ShadingPoint, u32)> {
    let mut s = ExactScratch::default();
    let mut out = Vec::new();
    for i in 0..40 {
        for j in 0..40 {
            let (x, z) = (-1.0 + 0.05 * i as f64, -1.6 + 0.05 * j as f64);
            let Some((sp, prim)) = floor_point(accel, x, 0.04, z, -Vec3::Y) else {
                continue;
            };
            let (mut e, mut open) = (0.0, 0.0);
            for lt in &accel.lights.area_tris {
                e += area(&lt.tri)
                    * light_mean(
                        accel,
                        &accel.area_occluders[lt.light as usize],
                        &sp,
                        prim,
                        &lt.tri,
                        ShadingModel::Physical,
                        &mut s,
                    );
                open += unoccluded_irradiance(sp.p, sp.n, &lt.tri);
            }
            if e > 0.1 * open && e < 0.9 * open {
                out.push((sp, prim));
            }
        }
    }
    out
}

#[test]
fn every_sampler_converges_to_exact_and_qmc_beats_random_in_penumbra() {
    let scene = seed_scene();
    let accel = PreparedScene::new(&scene, LightMode::Area);
    let points = penumbra_points(&accel);
    assert!(points.len() >= 20, "{} penumbra points", points.len());
    let points: Vec<_> = points.into_iter().step_by(2).take(24).collect();
    let mut at64 = Vec::new();
    for sampler in [
        SamplerKind::Halton,
        SamplerKind::Random,
        SamplerKind::Stratified,
        SamplerKind::Sobol,
    ] {
        let e_n = sampled_error(&accel, &points, sampler, 16, 24);
        let e_16n = sampled_error(&accel, &points, sampler, 256, 24);
        // Monte Carlo alone gives a factor 4; the quasi-random sets do better.
        assert!(
            e_16n < 0.4 * e_n,
            "{sampler:?}: error {e_n} at 16 samples, {e_16n} at 256"
        );
        at64.push((sampler, sampled_error(&accel, &points, sampler, 64, 24)));
    }
    let err = |k: SamplerKind| {
        at64.iter()
            .find(|(s, _)| *s == k)
            .map(|x| x.1)
            .unwrap_or(0.0)
    };
    for k in [SamplerKind::Halton, SamplerKind::Sobol] {
        assert!(
            err(k) < 0.8 * err(SamplerKind::Random),
            "{k:?} {} vs random {}",
            err(k),
            err(SamplerKind::Random)
        );
    }
}

#[test]
fn exact_image_has_no_noise_and_matches_many_samples() {
    use crate::render::{RenderSettings, render_image};
    let scene = seed_scene();
    let mut s = RenderSettings::from_scene(&scene);
    s.width = 64;
    s.height = 48;
    s.pixel_center = true;
    s.spp = 1;
    s.model = ShadingModel::Physical;
    s.light_integrator = LightIntegrator::Exact;
    let exact = render_image(&scene, &s, 2).mean();
    s.seed = 5;
    let again = render_image(&scene, &s, 2).mean();
    assert_eq!(exact, again, "the exact image does not depend on the seed");
    s.light_integrator = LightIntegrator::Sampled;
    s.light_samples = 1024;
    s.sampler = SamplerKind::Sobol;
    let sampled = render_image(&scene, &s, 2).mean();
    let m = crate::metrics::compare(&sampled, &exact).expect("same size");
    assert!(m.rel_rmse < 0.01, "rel rmse {}", m.rel_rmse);
}

/// A floor lit by a square light at height 2 through a sieve of 30 x 30 small triangles (900)
/// at half height: each blocks part of the light, and a floor point's volume toward the light
/// holds some 300 of them, far more than [`crate::visibility::GATHER_CAP`].
fn sieve_scene() -> crate::scene::Scene {
    let mut text = String::from(
        r#"
[camera]
eye = [0.0, 1.0, 3.0]
look_at = [0.0, 0.0, 0.0]
vfov_deg = 40.0
width = 8
height = 8
[materials.m]
albedo = [0.5, 0.5, 0.5]
[[triangles]]
material = "m"
v = [[-5.0, 0.0, -5.0], [-5.0, 0.0, 5.0], [5.0, 0.0, 5.0]]
[[triangles]]
material = "m"
v = [[-5.0, 0.0, -5.0], [5.0, 0.0, 5.0], [5.0, 0.0, -5.0]]
[[area_lights]]
color = [1.0, 1.0, 1.0]
radiance = 5.0
triangles = [
  [[-0.5, 2.0, -0.5], [0.5, 2.0, -0.5], [0.5, 2.0, 0.5]],
  [[-0.5, 2.0, -0.5], [0.5, 2.0, 0.5], [-0.5, 2.0, 0.5]],
]
"#,
    );
    let k = 30;
    for i in 0..k {
        for j in 0..k {
            let (x, z) = (
                -0.4 + 0.8 * i as f64 / k as f64,
                -0.4 + 0.8 * j as f64 / k as f64,
            );
            let s = 0.015;
            text.push_str(&format!(
                "[[triangles]]\nmaterial = \"m\"\nv = [[{x}, 1.0, {z}], [{}, 1.0, {z}], [{x}, 1.0, {}]]\n",
                x + s,
                z + s
            ));
        }
    }
    parse_scene(&text, "sieve.toml").expect("the test scene parses")
}

/// The light term at floor points `(x, z)` below the sieve, with the shadow classification
/// and without it (`--naive`), by `integrator` with `light_samples` Sobol light samples; and
/// the unblocked light's term at the floor's centre, for scale.
fn sieve_terms(
    accel: &PreparedScene,
    integrator: LightIntegrator,
    light_samples: u32,
    at: &[(f64, f64)],
) -> (Vec<(f64, f64)>, f64) {
    let scene = sieve_scene();
    let shade = ShadeParams::from_scene(&scene, ShadingModel::Physical);
    let mk = |classify| Integrator {
        accel,
        shade: &shade,
        settings: SampleSettings {
            light_samples,
            sampler: SamplerKind::Sobol,
            max_depth: 0,
            light_integrator: integrator,
            russian_roulette: false,
            signatures: None,
            gi: Default::default(),
            classify_shadows: classify,
        },
    };
    let (classified, every) = (mk(true), mk(false));
    let mut scratch = Scratch::default();
    let mut c = RayCounts::default();
    let key = PointSetKey {
        pixel: 0,
        sample: 0,
        stream: 0,
    };
    let terms = at
        .iter()
        .map(|&(x, z)| {
            let (sp, prim) = floor_point(accel, x, 0.5, z, -Vec3::Y).expect("the floor is below");
            let mut term = |i: &Integrator| {
                i.direct::<WatertightIntersector>(&sp, prim, key, &mut c, &mut scratch)
                    .x as f64
            };
            (term(&classified), term(&every))
        })
        .collect();
    let o = accel.to_local(glam::DVec3::ZERO);
    let full = 5.0
        * (unoccluded_irradiance(o, Vec3::Y, &accel.lights.area_tris[0].tri)
            + unoccluded_irradiance(o, Vec3::Y, &accel.lights.area_tris[1].tri));
    (terms, full)
}

/// Floor points below the sieve, off its grid's symmetries.
const SIEVE_POINTS: [(f64, f64); 3] = [(0.0, 0.0), (0.013, -0.21), (-0.3, 0.17)];

/// Where a flat light's polygon has more possible occluders than the classification gathers
/// ([`crate::visibility::GATHER_CAP`]), its incomplete list must not stand for every occluder:
/// the exact term equals the one computed without classification (every occluder clipped).
#[test]
fn exact_light_behind_more_occluders_than_the_gather_cap_sees_them_all() {
    let accel = PreparedScene::new(&sieve_scene(), LightMode::Area);
    let (terms, full) = sieve_terms(&accel, LightIntegrator::Exact, 1, &SIEVE_POINTS);
    for (&(x, z), &(a, b)) in SIEVE_POINTS.iter().zip(&terms) {
        // The sieve hides a good part of the light: a wrong candidate list shows.
        assert!(b < 0.9 * full, "{b} of {full}");
        assert!(
            (a - b).abs() <= 1e-5 * b,
            "at ({x}, {z}): {a} classified vs {b}"
        );
    }
}

/// The sampled integrator past the gather's cap: a floor point behind the sieve has more
/// possible occluders than the classification keeps, so its shadow rays go through the light's
/// whole occluder set, and they must meet every occluder that rays through the whole scene
/// (`--naive`, the same light points) meet.
#[test]
fn sampled_light_behind_more_occluders_than_the_gather_cap_sees_them_all() {
    let accel = PreparedScene::new(&sieve_scene(), LightMode::Area);
    let poly = accel.area_polygons[0]
        .as_ref()
        .expect("the square light is one polygon");
    for &(x, z) in &SIEVE_POINTS {
        // The case under test: the gather stops at its cap.
        let (sp, prim) = floor_point(&accel, x, 0.5, z, -Vec3::Y).expect("the floor is below");
        let mut candidates = Vec::new();
        let class = crate::visibility::classify_polygon(
            &accel.bvh,
            &accel.area_occluders[0],
            &sp,
            prim,
            poly,
            &mut candidates,
        );
        assert!(candidates.len() > crate::visibility::GATHER_CAP);
        assert_ne!(class, crate::visibility::ShadowClass::Lit);
    }
    let n = 256;
    let (terms, full) = sieve_terms(&accel, LightIntegrator::Sampled, n, &SIEVE_POINTS);
    for (&(x, z), &(a, b)) in SIEVE_POINTS.iter().zip(&terms) {
        assert!(b < 0.9 * full, "{b} of {full}");
        // The two set their rays up apart (each watertight): a ray grazing a sieve
        // triangle's edge may go either way, one sample in `n` of the light's term each.
        assert!(
            (a - b).abs() <= 3.0 / f64::from(n) * full,
            "at ({x}, {z}): {a} classified vs {b} naive"
        );
    }
}

/// Leaving a closed mesh's near faces out of the occluders (`ClosedShells`) changes no exact
/// value beyond rounding: the seed scene (its hexahedron is a closed convex mesh: no boolean),
/// the seed with a floating cube whose shadow overlaps the hexahedron's (the boolean still
/// needed), and the bunny scene (a closed non-convex mesh of 3 936 triangles), against the same scenes with no shells found, at floor, wall and hexahedron points.
#[test]
fn closed_shells_leave_the_exact_light_unchanged() {
    let mut cube_scene = seed_scene();
    let m = cube_scene.triangles[0].material;
    let (lo, hi) = (DVec3::new(-0.35, 0.9, -1.0), DVec3::new(0.05, 1.2, -0.6));
    for v in crate::test_support::box_triangles(lo, hi) {
        cube_scene
            .triangles
            .push(crate::scene::SceneTriangle { v, material: m });
    }
    let mut r = Rng::new(5);
    let mut s = ExactScratch::default();
    // The room itself is a closed mesh too (normals in; the light inside its bounds).
    let bunny = crate::scene::procedural::bunny_scene();
    for (scene, shells) in [(seed_scene(), 2), (cube_scene, 3), (bunny, 2)] {
        let accel = PreparedScene::new(&scene, LightMode::Area);
        assert_eq!(accel.shells.len(), shells);
        let mut plain = PreparedScene::new(&scene, LightMode::Area);
        plain.shells = crate::prepared::ClosedShells::default();
        let points = room_points(&accel, &mut r, [30, 24], [-1.0, 0.07, -1.7, 0.08], 200);
        let mut penumbra = 0;
        for (sp, prim) in &points {
            for lt in &accel.lights.area_tris {
                for model in [ShadingModel::Physical, ShadingModel::Classic] {
                    let li = lt.light as usize;
                    let open = match model {
                        ShadingModel::Physical => {
                            unoccluded_irradiance(sp.p, sp.n, &lt.tri) / area(&lt.tri)
                        }
                        ShadingModel::Classic => unoccluded_classic(sp.p, sp.n, &lt.tri),
                    };
                    let mean = |a: &PreparedScene, s: &mut ExactScratch| {
                        light_mean(a, &a.area_occluders[li], sp, *prim, &lt.tri, model, s)
                    };
                    let got = mean(&accel, &mut s);
                    penumbra += (s.class == Some(ShadowClass::Penumbra)) as usize;
                    let want = mean(&plain, &mut s);
                    assert!(
                        (got - want).abs() <= 1e-8 * open + 1e-12,
                        "{model:?} at {}: {got} with shells, {want} without (open {open})",
                        sp.p
                    );
                }
            }
        }
        assert!(penumbra >= 100, "only {penumbra} penumbra cases");
    }
}

#[test]
fn disjoint_rings_are_told_from_overlapping_ones() {
    let square = |x: f64, y: f64| vec![[x, y], [x + 1.0, y], [x + 1.0, y + 1.0], [x, y + 1.0]];
    // Apart, and touching along an edge (the far faces of a box seen from outside).
    assert!(pairwise_disjoint(
        &[square(0.0, 0.0), square(3.0, 0.5)],
        1e-9
    ));
    assert!(pairwise_disjoint(
        &[square(0.0, 0.0), square(1.0, 0.3), square(0.0, 1.0)],
        1e-9
    ));
    // Overlapping, also by a sliver wider than eps, or one inside the other.
    assert!(!pairwise_disjoint(
        &[square(0.0, 0.0), square(0.5, 0.5)],
        1e-9
    ));
    assert!(!pairwise_disjoint(
        &[square(0.0, 0.0), square(1.0 - 1e-6, 0.0)],
        1e-9
    ));
    let small = vec![[0.4, 0.4], [0.6, 0.4], [0.5, 0.6]];
    assert!(!pairwise_disjoint(&[square(0.0, 0.0), small.clone()], 1e-9));
    // Repeated vertices (zero-length edges, as clipping leaves) separate nothing.
    let mut repeated = square(0.5, 0.5);
    repeated.insert(1, repeated[0]);
    assert!(!pairwise_disjoint(&[repeated, square(0.0, 0.0)], 1e-9));
}

/// The winding number of `rings` about `q` (each ring's crossings of the ray to +x).
fn winding(rings: &[Vec<[f64; 2]>], q: [f64; 2]) -> i64 {
    let mut w = 0;
    for r in rings {
        for i in 0..r.len() {
            let (a, b) = (r[i], r[(i + 1) % r.len()]);
            let side = (b[0] - a[0]) * (q[1] - a[1]) - (q[0] - a[0]) * (b[1] - a[1]);
            if a[1] <= q[1] && b[1] > q[1] && side > 0.0 {
                w += 1;
            } else if a[1] > q[1] && b[1] <= q[1] && side < 0.0 {
                w -= 1;
            }
        }
    }
    w
}

#[test]
fn boundary_loops_keep_every_winding_number_and_drop_shared_edges() {
    // A 12 x 12 grid of squares cut into triangles (vertices shared bit for bit, as one mesh's
    // projected faces are), counter-clockwise, with a second grid over part of it and a few
    // random triangles of either orientation, some repeated.
    let grid = |n: usize, x0: f64, y0: f64, h: f64| {
        let v = |i: usize, j: usize| [x0 + i as f64 * h, y0 + j as f64 * h];
        let mut t = Vec::new();
        for i in 0..n {
            for j in 0..n {
                t.push(vec![v(i, j), v(i + 1, j), v(i + 1, j + 1)]);
                t.push(vec![v(i, j), v(i + 1, j + 1), v(i, j + 1)]);
            }
        }
        t
    };
    let mut loops = Vec::new();
    let one = grid(12, 0.0, 0.0, 0.1);
    let mut open = Default::default();
    assert!(boundary_loops(&one, &mut open, &mut loops));
    // Only the square's outline is left: 4 x 12 edges in one loop.
    assert_eq!(loops.len(), 1);
    assert_eq!(loops[0].len(), 48);
    let mut rings = one;
    rings.extend(grid(7, 0.35, 0.42, 0.13));
    let mut rng = Rng::new(7);
    for k in 0..20 {
        let mut t: Vec<[f64; 2]> = (0..3)
            .map(|_| {
                [
                    rng.uniform() as f64 * 1.6 - 0.3,
                    rng.uniform() as f64 * 1.6 - 0.3,
                ]
            })
            .collect();
        if k % 3 == 0 {
            t.reverse();
        }
        if k % 5 == 0 {
            rings.push(t.clone());
        }
        rings.push(t);
    }
    assert!(boundary_loops(&rings, &mut open, &mut loops));
    let edges = |r: &[Vec<[f64; 2]>]| r.iter().map(|r| r.len()).sum::<usize>();
    assert!(
        edges(&loops) < edges(&rings) / 4,
        "{} of {}",
        edges(&loops),
        edges(&rings)
    );
    for _ in 0..4000 {
        let q = [
            rng.uniform() as f64 * 2.0 - 0.5,
            rng.uniform() as f64 * 2.0 - 0.5,
        ];
        assert_eq!(winding(&loops, q), winding(&rings, q), "at {q:?}");
    }
}

/// A fine non-convex mesh: the bunny midpoint-subdivided twice (62 976 triangles, the same
/// surface, up to the f32 rounding of the new vertices) casts the shadow of the bunny of
/// 3 936, so the exact light is the same at floor points in its penumbra (its union comes from thousands of faces, [`boundary_loops`]); and
/// both agree with brute-force shadow rays.
#[test]
fn a_subdivided_mesh_casts_the_exact_shadow_of_the_coarse_one() {
    let coarse = crate::scene::procedural::bunny_scene();
    let mut fine = coarse.clone();
    let m = &mut fine.meshes[0];
    m.mesh = crate::scene::procedural::subdivide(&m.mesh, 2);
    m.materials = vec![m.materials[0]; m.mesh.indices.len()];
    assert!(m.mesh.indices.len() > 60_000);
    let (a, b) = (
        PreparedScene::new(&coarse, LightMode::Area),
        PreparedScene::new(&fine, LightMode::Area),
    );
    let mut r = Rng::new(11);
    let mut s = ExactScratch::default();
    let (mut penumbra, mut mc_checked) = (0, 0);
    for i in 0..14 {
        for j in 0..12 {
            // The same floor point in both scenes (the floor's triangles are the same).
            let (x, z) = (-0.7 + 0.1 * i as f64, -1.5 + 0.11 * j as f64);
            let (Some((sa, pa)), Some((sp, prim))) = (
                floor_point(&a, x, 0.04, z, -Vec3::Y),
                floor_point(&b, x, 0.04, z, -Vec3::Y),
            ) else {
                continue;
            };
            let (sp, prim) = (&sp, &prim);
            for (k, lt) in b.lights.area_tris.iter().enumerate() {
                let li = lt.light as usize;
                for model in [ShadingModel::Physical, ShadingModel::Classic] {
                    let want = light_mean(
                        &a,
                        &a.area_occluders[li],
                        &sa,
                        pa,
                        &a.lights.area_tris[k].tri,
                        model,
                        &mut s,
                    );
                    let got =
                        light_mean(&b, &b.area_occluders[li], sp, *prim, &lt.tri, model, &mut s);
                    let open = match model {
                        ShadingModel::Physical => {
                            unoccluded_irradiance(sp.p, sp.n, &lt.tri) / area(&lt.tri)
                        }
                        ShadingModel::Classic => unoccluded_classic(sp.p, sp.n, &lt.tri),
                    };
                    assert!(
                        (got - want).abs() <= 1e-5 * open,
                        "{model:?} at {}: fine {got}, coarse {want} (open {open})",
                        sp.p
                    );
                    if model == ShadingModel::Physical && got > 0.05 * open && got < 0.95 * open {
                        penumbra += 1;
                        if mc_checked < 12 {
                            let (mc, se) = mc_occluded(&b, sp, &lt.tri, model, 20_000, &mut r);
                            assert!(
                                (got - mc).abs() <= 4.0 * se + 1e-6 * mc,
                                "at {}: exact {got} MC {mc} (se {se})",
                                sp.p
                            );
                            mc_checked += 1;
                        }
                    }
                }
            }
        }
    }
    assert!(penumbra >= 20, "only {penumbra} penumbra cases");
    assert_eq!(mc_checked, 12);
}

/// A flat light's visible region taken once over its polygon equals the sum over its
/// triangles (each triangle's mean times its area), in penumbra too: the seed scene and the
/// bunny scene, at floor, wall and object points.
#[test]
fn a_flat_lights_polygon_region_sums_its_triangles() {
    let mut r = Rng::new(21);
    let mut s = ExactScratch::default();
    for scene in [seed_scene(), crate::scene::procedural::bunny_scene()] {
        let accel = PreparedScene::new(&scene, LightMode::Area);
        let points = room_points(&accel, &mut r, [24, 20], [-1.0, 0.085, -1.7, 0.1], 200);
        let mut penumbra = 0;
        for (li, poly) in accel.area_polygons.iter().enumerate() {
            let poly = poly.as_ref().expect("the seed's light is a flat square");
            let occ = &accel.area_occluders[li];
            for (sp, prim) in &points {
                for model in [ShadingModel::Physical, ShadingModel::Classic] {
                    let whole = poly.area
                        * light_mean_polygon(
                            &accel,
                            occ,
                            sp,
                            *prim,
                            poly,
                            model,
                            Known::Nothing,
                            &mut s,
                        );
                    penumbra += (s.class == Some(ShadowClass::Penumbra)) as usize;
                    let parts: f64 = accel
                        .lights
                        .area_tris
                        .iter()
                        .filter(|lt| lt.light as usize == li)
                        .map(|lt| {
                            area(&lt.tri)
                                * light_mean(&accel, occ, sp, *prim, &lt.tri, model, &mut s)
                        })
                        .sum();
                    assert!(
                        (whole - parts).abs() <= 1e-7 * parts.abs().max(1e-3 * poly.area),
                        "{model:?} at {}: polygon {whole}, triangles {parts}",
                        sp.p
                    );
                }
            }
        }
        assert!(penumbra >= 100, "only {penumbra} penumbra cases");
    }
}
