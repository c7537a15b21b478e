use super::*;

#[test]
fn small_run_is_clean() {
    let cfg = StressConfig {
        rays: 20_000,
        seed: 3,
        threads: 2,
    };
    let r = run(&cfg);
    let table = r.table();
    eprintln!("{table}");
    assert_eq!(r.failures(), Vec::<String>::new());
    // The table says what each row is to the verdict, in the row itself.
    let line = |start: &str| {
        table
            .lines()
            .find(|l| l.starts_with(start))
            .unwrap_or_else(|| panic!("no row {start:?} in\n{table}"))
            .to_string()
    };
    assert!(line("non-finite samples dropped").ends_with("injected on purpose"));
    assert!(line("panics").ends_with("fails the run"));
    let leaks = line("leaks (watertightness)");
    assert!(leaks.ends_with("fails for watertight"));
    // The projected intersector's leak figure is marked as information; the watertight one's not.
    assert_eq!(
        leaks.matches("(info)").count(),
        r.by_intersector.len() - 1,
        "{leaks}"
    );
}

#[test]
fn distance_to_triangle_hand_values() {
    use glam::DVec3;
    let (a, b, c) = (DVec3::ZERO, DVec3::X, DVec3::Y);
    let d = |p: DVec3| samplers::distance_to_triangle(p, a, b, c);
    assert!((d(DVec3::new(0.25, 0.25, 2.0)) - 2.0).abs() < 1e-12);
    assert!((d(DVec3::new(-1.0, 0.5, 0.0)) - 1.0).abs() < 1e-12);
    assert!((d(DVec3::new(1.0, 1.0, 0.0)) - 0.5f64.sqrt()).abs() < 1e-12);
    assert!((d(DVec3::new(2.0, -1.0, 0.0)) - 2f64.sqrt()).abs() < 1e-12);
    // A sliver of aspect 1e6: a point 1e-9 above its plane is 1e-9 away.
    let c = DVec3::new(0.5, 1e-6, 0.0);
    let p = DVec3::new(0.5, 0.5e-6, 1e-9);
    assert!((samplers::distance_to_triangle(p, a, b, c) - 1e-9).abs() < 1e-15);
}

#[test]
#[ignore = "locator: the full-size watertightness test, seeds from PENUMBRA_STRESS_SEEDS (0)"]
fn locate_full_size_leaks() {
    let seeds = std::env::var("PENUMBRA_STRESS_SEEDS").unwrap_or_else(|_| "0".into());
    for seed in seeds.split(',').map(|s| s.trim().parse().expect("a seed")) {
        let cfg = StressConfig {
            seed,
            ..Default::default()
        };
        let leaks = find_leaks::<WatertightIntersector>(&cfg);
        eprintln!("seed {seed}: {} chunks leaked", leaks.len());
        for (mesh, place, ray) in leaks {
            eprintln!(
                "{mesh} {place}: o = {:?} d = {:?}",
                ray.o.to_array().map(f32::to_bits),
                ray.d.to_array().map(f32::to_bits)
            );
        }
    }
}

/// A ray aimed at a vertex with the same `f32` z as its origin (the sphere at x1e3, 10^6 away,
/// camera at the origin), so `d.z` is exactly 0: a slab test that computes 0 x inf = NaN and
/// culls the box would leak it (a binary BVH once did; found by `find_leaks`).
#[test]
fn axis_parallel_ray_at_1e6_does_not_leak() {
    use glam::Vec3;
    use penumbra_core::geometry::{Ray, WatertightIntersector};
    let v = |b: [u32; 3]| Vec3::from_array(b.map(f32::from_bits));
    let ray = Ray::new(
        v([1225947920, 1226591077, 3370803200]), // (599985, 640182.3, -480000)
        v([1145759744, 1136867328, 0]),          // (811.625, 390.4375, 0)
    );
    let ms = meshes::meshes(0);
    let sphere = ms.iter().find(|m| m.name == "sphere").expect("a sphere");
    let place = meshes::placements()
        .into_iter()
        .find(|p| p.label() == "x1e3 +1e6 far")
        .expect("the placement");
    let pm = meshes::Placed::new(sphere, place);
    let bvh = &pm.accel.bvh;
    let direct = (0..bvh.len() as u32).filter(|&k| {
        let t = bvh.triangle(k);
        WatertightIntersector::intersect(
            t,
            &ray,
            &WatertightIntersector::prepare(&ray),
            f32::INFINITY,
        )
        .is_some()
    });
    assert!(direct.count() > 0, "the intersector alone misses");
    assert!(
        bvh.closest::<WatertightIntersector>(&ray, f32::INFINITY)
            .is_some()
    );
    assert!(bvh.any_hit::<WatertightIntersector>(&ray, f32::INFINITY));
}

#[test]
#[ignore = "locator: the full-size self-intersection tests, seeds from PENUMBRA_STRESS_SEEDS (0)"]
fn locate_full_size_acne() {
    let seeds = std::env::var("PENUMBRA_STRESS_SEEDS").unwrap_or_else(|_| "0".into());
    let bits = |v: glam::Vec3| v.to_array().map(f32::to_bits);
    for seed in seeds.split(',').map(|s| s.trim().parse().expect("a seed")) {
        let cfg = StressConfig {
            seed,
            ..Default::default()
        };
        let acne = find_acne::<WatertightIntersector>(&cfg);
        eprintln!("seed {seed}: {} chunks with acne", acne.len());
        for (mesh, place, kinds, a) in acne {
            eprintln!(
                "{mesh} {place} {kinds:?}: kind {} t_max {} o = {:?} d = {:?} tri = {:?}",
                a.kind,
                a.t_max,
                bits(a.ray.o),
                bits(a.ray.d),
                a.tri.v.map(bits)
            );
        }
    }
}
