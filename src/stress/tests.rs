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
