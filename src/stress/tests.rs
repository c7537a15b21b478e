use super::*;

#[test]
fn small_run_is_clean() {
    let cfg = StressConfig {
        rays: 20_000,
        seed: 3,
        threads: 2,
    };
    let r = run(&cfg);
    eprintln!("{}", r.table());
    assert_eq!(r.failures(), Vec::<String>::new());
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
#[ignore]
fn debug_needle_leaks() {
    use crate::geometry::{IntersectorKind, Ray, WatertightIntersector};
    use crate::sampling::Rng;
    let ms = meshes::meshes(0);
    let needle = &ms[2];
    let place = meshes::placements().into_iter().find(|p| p.scale == 1e-3).unwrap();
    let pm = meshes::Placed::new(needle, place);
    let bvh = &pm.accel.bvh;
    let mut r = Rng::new(1);
    let mut shown = 0;
    for _ in 0..20000 {
        let o = pm.interior_local(&mut r);
        let k = meshes::index(&mut r, bvh.len()) as u32;
        let tri = *bvh.triangle(k);
        let a = meshes::index(&mut r, 3);
        let target = (tri.v[a] + tri.v[(a + 1) % 3]) * 0.5;
        let ray = Ray::new(o, target - o);
        if bvh.closest::<WatertightIntersector>(&ray, f32::INFINITY).is_none() {
            let brute = (0..bvh.len() as u32)
                .filter_map(|i| IntersectorKind::Watertight.intersect(bvh.triangle(i), &ray, f32::INFINITY).map(|h| (i, h)))
                .collect::<Vec<_>>();
            eprintln!("leak o={o:?} target={target:?} k={k} brute={brute:?}");
            shown += 1;
            if shown > 5 { break; }
        }
    }
}

#[test]
#[ignore]
fn debug_watertight_acne() {
    use crate::geometry::WatertightIntersector;
    let ms = meshes::meshes(0);
    for m in &ms {
        for p in meshes::placements() {
            let label = p.label();
            let pm = meshes::Placed::new(m, p);
            let a = rays::acne::<WatertightIntersector>(&pm, 3000, 5);
            let n = rays::near_hits::<WatertightIntersector>(&pm, 1000, 6);
            let l = rays::leaks::<WatertightIntersector>(&pm, 3000, 7);
            if a.acne.count + n.acne.count + n.missed.count + l.leaks.count > 0 {
                eprintln!("{} {label}: acne {:?} near-acne {:?} near-missed {:?} leaks {:?}", m.name, a.acne, n.acne, n.missed, l.leaks);
            }
        }
    }
}
