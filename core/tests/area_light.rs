//! The area-light estimator against closed forms: Lambert's polygon irradiance formula for the
//! physical model and a fine independent quadrature for the classic model's area average.

use glam::{DVec3, Vec3};
use penumbra_core::geometry::ShadingPoint;
use penumbra_core::geometry::{Triangle, WatertightIntersector};
use penumbra_core::integrator::{Integrator, RayCounts, SampleSettings, Scratch};
use penumbra_core::prepared::PreparedScene;
use penumbra_core::sampling::{PointSetKey, hash};
use penumbra_core::scene::{SamplerKind, ShadingModel, parse_scene};
use penumbra_core::shading::ShadeParams;

const SCENE: &str = r#"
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
[[area_lights]]
radiance = 3.0
triangles = [
  [[-0.3, 1.2, -0.2], [0.5, 1.4, -0.4], [0.2, 1.1, 0.6]],
  [[-0.3, 1.2, -0.2], [0.2, 1.1, 0.6], [-0.6, 1.0, 0.3]],
]
"#;

/// Lambert's formula: irradiance at `x` (normal `n`) from a polygon of radiance 1 wholly above
/// the horizon: (1/2) * sum of theta_i * (n . unit(r_i x r_{i+1})).
fn lambert(x: DVec3, n: DVec3, poly: &[DVec3]) -> f64 {
    let mut s = 0.0;
    for i in 0..poly.len() {
        let a = (poly[i] - x).normalize();
        let b = (poly[(i + 1) % poly.len()] - x).normalize();
        let theta = a.dot(b).clamp(-1.0, 1.0).acos();
        s += theta * n.dot(a.cross(b).normalize());
    }
    (0.5 * s).abs()
}

/// Area average of max(0, n.w) over a triangle by a fine midpoint rule in f64.
fn classic_quadrature(x: DVec3, n: DVec3, t: [DVec3; 3]) -> f64 {
    let m = 600;
    let mut s = 0.0;
    let mut count = 0.0;
    for i in 0..m {
        for j in 0..m - i {
            // Midpoints of the sub-triangles of a regular subdivision (both orientations).
            for (a, b) in [
                ((i as f64 + 1.0 / 3.0), (j as f64 + 1.0 / 3.0)),
                ((i as f64 + 2.0 / 3.0), (j as f64 + 2.0 / 3.0)),
            ] {
                if a + b > m as f64 {
                    continue;
                }
                let (u, v) = (a / m as f64, b / m as f64);
                let y = t[0] + (t[1] - t[0]) * u + (t[2] - t[0]) * v;
                s += n.dot((y - x).normalize()).max(0.0);
                count += 1.0;
            }
        }
    }
    s / count
}

fn estimate(model: ShadingModel, sampler: SamplerKind, x: Vec3, sets: u64, n: u32) -> (f64, f64) {
    let scene = parse_scene(SCENE, "test.toml").unwrap();
    let accel = PreparedScene::new(&scene, penumbra_core::scene::LightMode::Area);
    let shade = ShadeParams::from_scene(&scene, model);
    let integ = Integrator {
        accel: &accel,
        shade: &shade,
        settings: SampleSettings {
            light_samples: n,
            sampler,
            max_depth: 0,
            // Trace every sample: this tests the samplers, not the skipping.
            classify_shadows: false,
            light_integrator: Default::default(),
            russian_roulette: false,
            signatures: None,
            gi: Default::default(),
        },
    };
    let floor = Triangle::new(
        accel.to_local(DVec3::new(-5.0, 0.0, -5.0)),
        accel.to_local(DVec3::new(-5.0, 0.0, 5.0)),
        accel.to_local(DVec3::new(5.0, 0.0, 5.0)),
    );
    let xl = accel.to_local(x.as_dvec3());
    let sp = ShadingPoint {
        p: xl,
        err: Vec3::ZERO,
        n: floor.n,
    };
    let mut counts = RayCounts::default();
    let mut scratch = Scratch::default();
    let (mut s, mut s2) = (0.0f64, 0.0f64);
    for k in 0..sets {
        let key = PointSetKey {
            pixel: hash(&[k]),
            sample: 0,
            stream: 0,
        };
        let e = integ
            .direct::<WatertightIntersector>(&sp, 0, key, &mut counts, &mut scratch)
            .x as f64;
        s += e;
        s2 += e * e;
    }
    let mean = s / sets as f64;
    let var = (s2 / sets as f64 - mean * mean).max(0.0);
    (mean, (var / sets as f64).sqrt())
}

fn light_tris() -> Vec<[DVec3; 3]> {
    parse_scene(SCENE, "t").unwrap().area_lights[0]
        .triangles
        .clone()
}

#[test]
fn physical_estimate_converges_to_lambert_for_every_sampler() {
    let tris = light_tris();
    let poly = [tris[0][0], tris[0][1], tris[0][2], tris[1][2]];
    for x in [
        Vec3::new(0.0, 0.0, 0.0),
        Vec3::new(1.3, 0.0, -0.7),
        Vec3::new(-2.0, 0.0, 1.5),
    ] {
        let exact = 3.0 * lambert(x.as_dvec3(), DVec3::Y, &poly);
        for sampler in [
            SamplerKind::Halton,
            SamplerKind::Random,
            SamplerKind::Stratified,
            SamplerKind::Sobol,
        ] {
            let (mean, se) = estimate(ShadingModel::Physical, sampler, x, 4000, 16);
            let err = (mean - exact).abs();
            assert!(
                err <= 4.0 * se + 1e-5 * exact,
                "{sampler:?} at {x}: {mean} vs exact {exact} (se {se})"
            );
            assert!(
                err / exact < 2e-3,
                "{sampler:?} at {x}: relative error {}",
                err / exact
            );
        }
    }
}

#[test]
fn classic_estimate_converges_to_quadrature_for_every_sampler() {
    let tris = light_tris();
    let x = Vec3::new(0.9, 0.0, 0.4);
    let areas: Vec<f64> = tris
        .iter()
        .map(|t| 0.5 * (t[1] - t[0]).cross(t[2] - t[0]).length())
        .collect();
    let total: f64 = areas.iter().sum();
    let exact: f64 = tris
        .iter()
        .zip(&areas)
        .map(|(t, a)| a / total * classic_quadrature(x.as_dvec3(), DVec3::Y, *t))
        .sum();
    for sampler in [
        SamplerKind::Halton,
        SamplerKind::Random,
        SamplerKind::Stratified,
        SamplerKind::Sobol,
    ] {
        let (mean, se) = estimate(ShadingModel::Classic, sampler, x, 4000, 16);
        let err = (mean - exact).abs();
        assert!(
            err <= 4.0 * se + 1e-5,
            "{sampler:?}: {mean} vs {exact} (se {se})"
        );
    }
}
