//! Lights of many triangles and scenes of many lights: the estimate converges to the
//! closed-form irradiance (Lambert's formula per triangle, the classic model's exact area
//! average) for a finely tessellated square (sampled on its square), an emissive sphere and
//! twenty separate lights of different radiance (sampled through the light BVH), with and
//! without the shadow classification; in penumbra, a folded light's estimate converges to the
//! exact visible-polygon integral of the same light, and so do a sphere's and a cube's, sampled
//! through the cones of their bounding spheres.

use glam::{DVec3, Vec3};
use penumbra_core::geometry::{ShadingPoint, WatertightIntersector};
use penumbra_core::integrator::{Integrator, LightIntegrator, RayCounts, SampleSettings, Scratch};
use penumbra_core::lights::{SEED_RULE_LIGHTS, SEED_RULE_TRIANGLES, convex_outward};
use penumbra_core::prepared::PreparedScene;
use penumbra_core::radiometry::{unoccluded_classic, unoccluded_irradiance};
use penumbra_core::sampling::{PointSetKey, hash};
use penumbra_core::scene::procedural::{box_triangles, uv_sphere};
use penumbra_core::scene::{AreaLight, LightMode, SamplerKind, Scene, ShadingModel, parse_scene};
use penumbra_core::shading::ShadeParams;

/// A floor (material 0) and, when `blocker`, a small square blocker above the origin.
fn base(blocker: bool) -> Scene {
    let blocker = if blocker {
        r#"
[[triangles]]
material = "m"
v = [[-0.15, 0.6, -0.15], [0.15, 0.6, 0.15], [0.15, 0.6, -0.15]]
[[triangles]]
material = "m"
v = [[-0.15, 0.6, -0.15], [-0.15, 0.6, 0.15], [0.15, 0.6, 0.15]]
"#
    } else {
        ""
    };
    let text = format!(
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
{blocker}
"#
    );
    let mut s = parse_scene(&text, "test.toml").expect("the test scene parses");
    s.area_lights.clear();
    s
}

/// A downward-facing square of side `size` centred at `c`, as `k x k` cells of two triangles.
fn square(c: DVec3, size: f64, k: usize) -> Vec<[DVec3; 3]> {
    let at = |i: usize, j: usize| {
        c + DVec3::new(
            size * (i as f64 / k as f64 - 0.5),
            0.0,
            size * (j as f64 / k as f64 - 0.5),
        )
    };
    let mut tris = Vec::new();
    for i in 0..k {
        for j in 0..k {
            let (a, b, cc, d) = (at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
            // Normal -y: (b - a) x (c - a) with b along +x and c along +z gives -y.
            tris.push([a, b, cc]);
            tris.push([a, cc, d]);
        }
    }
    tris
}

fn light(triangles: Vec<[DVec3; 3]>, radiance: f32, color: Vec3) -> AreaLight {
    AreaLight {
        triangles,
        color,
        radiance,
        from_mesh: None,
        albedo: Vec3::ZERO,
    }
}

struct Setup {
    scene: Scene,
    accel: PreparedScene,
}

impl Setup {
    fn new(scene: Scene) -> Setup {
        let accel = PreparedScene::new(&scene, LightMode::Area);
        Setup { scene, accel }
    }

    /// Mean and standard error of the floor's light term (red channel) at `x` over `sets`
    /// independent point sets.
    fn estimate(
        &self,
        model: ShadingModel,
        sampler: SamplerKind,
        classify: bool,
        integrator: LightIntegrator,
        x: Vec3,
        sets: u64,
    ) -> (f64, f64) {
        let shade = ShadeParams::from_scene(&self.scene, model);
        let integ = Integrator {
            accel: &self.accel,
            shade: &shade,
            settings: SampleSettings {
                light_samples: 16,
                sampler,
                max_depth: 0,
                classify_shadows: classify,
                light_integrator: integrator,
                russian_roulette: false,
                signatures: None,
                gi: Default::default(),
            },
        };
        let sp = ShadingPoint {
            p: self.accel.to_local(x.as_dvec3()),
            err: Vec3::ZERO,
            n: Vec3::Y,
        };
        let mut counts = RayCounts::default();
        let mut scratch = Scratch::default();
        let (mut s, mut s2) = (0.0f64, 0.0f64);
        for k in 0..sets {
            let key = PointSetKey {
                pixel: hash(&[k, 77]),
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

    /// The unoccluded light term at `x` (normal +y) in closed form, triangle by triangle.
    fn closed_form(&self, model: ShadingModel, x: Vec3) -> f64 {
        let (p, n) = (self.accel.to_local(x.as_dvec3()), Vec3::Y);
        let lights = &self.accel.lights;
        lights
            .area_tris
            .iter()
            .filter(|lt| lt.tri.n.dot(p - lt.tri.v[0]) > 0.0)
            .map(|lt| {
                let l = &lights.areas[lt.light as usize];
                match model {
                    ShadingModel::Physical => {
                        (l.radiance.x as f64) * unoccluded_irradiance(p, n, &lt.tri)
                    }
                    ShadingModel::Classic => {
                        (l.color.x * lt.weight) as f64 * unoccluded_classic(p, n, &lt.tri)
                    }
                }
            })
            .sum()
    }
}

fn assert_converges(what: &str, (mean, se): (f64, f64), exact: f64) {
    let err = (mean - exact).abs();
    assert!(
        err <= 4.0 * se + 1e-4 * exact.abs(),
        "{what}: {mean} vs exact {exact} (se {se})"
    );
    assert!(
        se < 0.02 * exact.abs(),
        "{what}: the test has too little precision: se {se} of {exact}"
    );
}

const SAMPLERS: [SamplerKind; 4] = [
    SamplerKind::Halton,
    SamplerKind::Random,
    SamplerKind::Stratified,
    SamplerKind::Sobol,
];

#[test]
fn a_finely_tessellated_square_light_is_sampled_as_its_square() {
    let mut scene = base(false);
    let tris = square(DVec3::new(0.2, 1.4, -0.1), 0.8, 30);
    assert!(tris.len() > SEED_RULE_TRIANGLES);
    scene.area_lights.push(light(tris, 3.0, Vec3::ONE));
    let s = Setup::new(scene);
    // Flat and tiling a square: sampled on the square's two triangles, as the seed's light.
    assert!(s.accel.lights.groups.is_empty());
    assert_eq!(s.accel.lights.fans[0].len(), 2);
    for x in [
        Vec3::ZERO,
        Vec3::new(1.3, 0.0, -0.7),
        Vec3::new(-2.0, 0.0, 1.5),
    ] {
        for model in [ShadingModel::Physical, ShadingModel::Classic] {
            let exact = s.closed_form(model, x);
            for sampler in SAMPLERS {
                for classify in [true, false] {
                    let est =
                        s.estimate(model, sampler, classify, LightIntegrator::Sampled, x, 3000);
                    assert_converges(
                        &format!("{model:?} {sampler:?} classify {classify} at {x}"),
                        est,
                        exact,
                    );
                    if classify {
                        // Unblocked and flat: the closed form over the polygon, no noise.
                        assert!(est.1 < 1e-6 * exact, "{est:?}");
                    }
                }
            }
        }
    }
}

#[test]
fn an_emissive_sphere_gives_the_sum_of_its_triangles_closed_forms() {
    let mut scene = base(false);
    let c = DVec3::new(0.3, 1.2, -0.2);
    let mesh = uv_sphere(24, 48, |_| 0.35);
    let tris: Vec<[DVec3; 3]> = mesh
        .indices
        .iter()
        .map(|f| f.map(|i| c + mesh.positions[i as usize]))
        .collect();
    scene.area_lights.push(light(tris.clone(), 2.0, Vec3::ONE));
    let s = Setup::new(scene);
    assert!(s.accel.area_polygons[0].is_none(), "not flat");
    // Seen unblocked, the exact integrator takes Lambert's formula over the sphere's
    // silhouette (convex, closed): the sum of its triangles' closed forms, to f64 roundings,
    // from points whose horizon cuts the sphere too.
    assert!(s.accel.area_silhouettes[0].is_some());
    // Convex, closed and filling its bounding sphere: physical samples take the sphere's cone.
    let cone = s.accel.area_cones[0].as_ref().expect("a cone light");
    assert!(cone.clear && cone.inner > 0.99 * cone.sphere.radius);
    for x in [
        Vec3::ZERO,
        Vec3::new(1.5, 0.0, 0.8),
        Vec3::new(0.3, 0.0, -0.2),
        Vec3::new(-0.5, 0.0, 2.0),
    ] {
        let exact = s.closed_form(ShadingModel::Physical, x);
        let got = s.estimate(
            ShadingModel::Physical,
            SamplerKind::Sobol,
            true,
            LightIntegrator::Exact,
            x,
            1,
        );
        assert!(
            (got.0 - exact).abs() <= 1e-6 * exact,
            "exact at {x}: {got:?} vs {exact}"
        );
    }
    for x in [Vec3::ZERO, Vec3::new(1.5, 0.0, 0.8)] {
        for model in [ShadingModel::Physical, ShadingModel::Classic] {
            let exact = s.closed_form(model, x);
            for sampler in SAMPLERS {
                for classify in [true, false] {
                    let est =
                        s.estimate(model, sampler, classify, LightIntegrator::Sampled, x, 3000);
                    assert_converges(
                        &format!("sphere {model:?} {sampler:?} classify {classify} at {x}"),
                        est,
                        exact,
                    );
                }
            }
        }
    }
    // Behind a blocker, in penumbra: the sphere is convex and faces out, so its own triangles
    // are left out of its occluders; the estimate equals the one whose shadow rays test every
    // triangle of the scene, the sphere's own included (the same samples).
    assert!(convex_outward(
        &s.accel
            .lights
            .area_tris
            .iter()
            .map(|t| t.tri)
            .collect::<Vec<_>>()
    ));
    let mut scene = base(true);
    scene.area_lights.push(light(tris, 2.0, Vec3::ONE));
    let s = Setup::new(scene);
    for x in [Vec3::ZERO, Vec3::new(-0.1, 0.0, 0.1)] {
        for model in [ShadingModel::Physical, ShadingModel::Classic] {
            let est = |classify| {
                s.estimate(
                    model,
                    SamplerKind::Sobol,
                    classify,
                    LightIntegrator::Sampled,
                    x,
                    2000,
                )
            };
            let (own_left_out, every_triangle) = (est(true), est(false));
            let unblocked = s.closed_form(model, x);
            assert!(
                every_triangle.0 < 0.9 * unblocked && every_triangle.0 > 0.1 * unblocked,
                "{x} is in penumbra: {every_triangle:?} of {unblocked}"
            );
            assert!(
                (own_left_out.0 - every_triangle.0).abs() <= 1e-5 * every_triangle.0,
                "{model:?} at {x}: {own_left_out:?} vs {every_triangle:?}"
            );
        }
    }
}

#[test]
fn many_separate_lights_share_one_tree_and_keep_their_own_radiance() {
    let mut scene = base(false);
    let mut k = 0;
    for i in 0..5 {
        for j in 0..4 {
            k += 1;
            let c = DVec3::new(-2.0 + i as f64, 1.0 + 0.1 * j as f64, -1.5 + j as f64);
            scene.area_lights.push(light(
                square(c, 0.3, 1),
                0.5 + 0.25 * k as f32,
                Vec3::new(0.2 + 0.04 * k as f32, 1.0, 1.0),
            ));
        }
    }
    assert!(scene.area_lights.len() > SEED_RULE_LIGHTS);
    let s = Setup::new(scene);
    assert_eq!(s.accel.lights.groups.len(), 1);
    assert!(
        s.accel.lights.groups[0].light.is_none(),
        "one group of every light"
    );
    for x in [Vec3::ZERO, Vec3::new(-1.2, 0.0, 0.9)] {
        for model in [ShadingModel::Physical, ShadingModel::Classic] {
            let exact = s.closed_form(model, x);
            for sampler in [SamplerKind::Halton, SamplerKind::Sobol] {
                for classify in [true, false] {
                    let est =
                        s.estimate(model, sampler, classify, LightIntegrator::Sampled, x, 4000);
                    assert_converges(
                        &format!("20 lights {model:?} {sampler:?} classify {classify} at {x}"),
                        est,
                        exact,
                    );
                }
            }
        }
    }
}

#[test]
fn in_penumbra_the_sampled_large_light_converges_to_the_exact_visible_integral() {
    let mut scene = base(true);
    // Folded along its middle (a shallow V, still facing down): not flat, so the BVH samples it.
    let folded = square(DVec3::new(0.0, 1.4, 0.0), 0.8, 20)
        .into_iter()
        .map(|t| t.map(|v| v + DVec3::Y * 0.2 * v.x.abs()))
        .collect();
    scene.area_lights.push(light(folded, 3.0, Vec3::ONE));
    let s = Setup::new(scene);
    assert_eq!(s.accel.lights.groups.len(), 1, "a light BVH samples it");
    // Under the blocker's edge: part of the light is hidden.
    for x in [Vec3::new(0.2, 0.0, 0.1), Vec3::new(0.05, 0.0, -0.3)] {
        for model in [ShadingModel::Physical, ShadingModel::Classic] {
            let (exact, _) = s.estimate(
                model,
                SamplerKind::Halton,
                true,
                LightIntegrator::Exact,
                x,
                1,
            );
            let open = s.closed_form(model, x);
            assert!(
                exact < 0.95 * open && exact > 0.05 * open,
                "{x} is in penumbra"
            );
            for classify in [true, false] {
                let est = s.estimate(
                    model,
                    SamplerKind::Sobol,
                    classify,
                    LightIntegrator::Sampled,
                    x,
                    3000,
                );
                assert_converges(
                    &format!("penumbra {model:?} classify {classify} at {x}"),
                    est,
                    exact,
                );
            }
        }
    }
}

/// A light of up to eight triangles keeps the seed's estimator (N samples per triangle): no
/// group, so every image of the fixed list stays as it was.
#[test]
fn small_lights_keep_the_seeds_rule() {
    let mut scene = base(false);
    scene.area_lights.push(light(
        square(DVec3::new(0.0, 1.4, 0.0), 0.8, 2),
        3.0,
        Vec3::ONE,
    ));
    let s = Setup::new(scene);
    assert_eq!(s.accel.lights.area_tris.len(), 8);
    assert!(s.accel.lights.groups.is_empty());
}

/// The seed scene with its square light as an emissive OBJ of 288 triangles renders the seed's
/// image: the same light, estimated through the BVH instead of per triangle.
#[test]
fn the_seed_with_its_light_as_an_emissive_mesh_renders_the_seed_image() {
    use penumbra_core::render::{RenderSettings, render_image};
    use penumbra_core::scene::procedural::tessellated_light_scene;
    use penumbra_core::scene::{load_scene_file, scene_to_toml, seed_scene};
    let dir = tempfile::tempdir().expect("temp dir");
    let (scene, models) = tessellated_light_scene("light", 12);
    for (name, bytes) in &models {
        std::fs::write(dir.path().join(name), bytes).expect("writes the model");
    }
    let text = scene_to_toml(&scene, "test").expect("the scene writes");
    std::fs::write(dir.path().join("light.toml"), text).expect("writes the scene");
    let mesh_lit = load_scene_file(&dir.path().join("light.toml")).expect("the scene loads");
    assert_eq!(mesh_lit.area_lights.len(), 1);
    assert_eq!(mesh_lit.area_lights[0].triangles.len(), 288);
    let image = |s: &Scene| {
        let mut st = RenderSettings::from_scene(s);
        st.width = 64;
        st.height = 48;
        st.spp = 16;
        st.light = LightMode::Area;
        st.model = ShadingModel::Physical;
        render_image(s, &st, 2).mean()
    };
    let (a, b) = (image(&seed_scene()), image(&mesh_lit));
    let (mut num, mut den, mut sa, mut sb) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for (x, y) in a.iter().zip(&b) {
        let d = (*x - *y).x as f64;
        num += d * d;
        den += (x.x as f64).powi(2);
        sa += x.x as f64;
        sb += y.x as f64;
    }
    let rel = (num / den).sqrt();
    let mean = (sb - sa).abs() / sa;
    eprintln!("relative RMSE {rel}, mean {mean}");
    assert!(mean < 1e-3, "image means differ by {mean}");
    assert!(rel < 5e-3, "relative RMSE {rel}");
}

/// Sampled through the cone of its bounding sphere, a convex light's estimate converges to
/// the exact visible integral in penumbra, with and without the classification (which tests
/// occluders only up to the sphere when none reaches into it, else finds each direction's
/// first hit): a sphere behind the square blocker, and a cube whose sphere holds a sliver of
/// an occluder beside the cube.
#[test]
fn convex_lights_sampled_through_their_cones_converge_to_the_exact_integral() {
    let sphere: Vec<[DVec3; 3]> = {
        let c = DVec3::new(0.0, 1.2, 0.0);
        let mesh = uv_sphere(24, 48, |_| 0.35);
        mesh.indices
            .iter()
            .map(|f| f.map(|i| c + mesh.positions[i as usize]))
            .collect()
    };
    let c = DVec3::new(0.1, 1.3, 0.0);
    let mut cube_scene = base(true);
    cube_scene
        .area_lights
        .push(light(box_triangles(c - 0.25, c + 0.25), 2.0, Vec3::ONE));
    // A sliver inside the cube's bounding sphere (radius 0.43) but outside the cube, below it.
    let m = cube_scene.triangles[0].material;
    cube_scene
        .triangles
        .push(penumbra_core::scene::SceneTriangle {
            v: [
                c + DVec3::new(-0.3, -0.3, -0.05),
                c + DVec3::new(0.3, -0.3, -0.05),
                c + DVec3::new(0.0, -0.3, 0.05),
            ],
            material: m,
        });
    let mut sphere_scene = base(true);
    sphere_scene.area_lights.push(light(sphere, 2.0, Vec3::ONE));
    for (what, scene, clear) in [("sphere", sphere_scene, true), ("cube", cube_scene, false)] {
        let s = Setup::new(scene);
        let cone = s.accel.area_cones[0].as_ref().expect("a cone light");
        assert_eq!(cone.clear, clear, "{what}");
        for x in [Vec3::new(0.2, 0.0, 0.1), Vec3::new(-0.1, 0.0, 0.05)] {
            let (exact, _) = s.estimate(
                ShadingModel::Physical,
                SamplerKind::Halton,
                true,
                LightIntegrator::Exact,
                x,
                1,
            );
            let open = s.closed_form(ShadingModel::Physical, x);
            assert!(
                exact < 0.95 * open && exact > 0.05 * open,
                "{what}: {x} is in penumbra ({exact} of {open})"
            );
            for classify in [true, false] {
                for sampler in [SamplerKind::Sobol, SamplerKind::Random] {
                    let est = s.estimate(
                        ShadingModel::Physical,
                        sampler,
                        classify,
                        LightIntegrator::Sampled,
                        x,
                        8000,
                    );
                    assert_converges(
                        &format!("{what} {sampler:?} classify {classify} at {x}"),
                        est,
                        exact,
                    );
                }
            }
        }
    }
}
