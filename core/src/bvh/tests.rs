use super::*;
use crate::geometry::{ProjectedIntersector, WatertightIntersector};
use glam::Vec3;
use rand_core::{RngCore, SeedableRng};
use rand_pcg::Pcg32;

fn uniform(r: &mut Pcg32) -> f32 {
    (r.next_u32() >> 8) as f32 / (1u32 << 24) as f32
}

fn random_scene(r: &mut Pcg32, n: usize) -> Vec<Triangle> {
    (0..n)
        .map(|_| {
            let c = Vec3::new(uniform(r), uniform(r), uniform(r)) * 10.0;
            let s = 0.2 + uniform(r) * 1.5;
            let mut v = || c + (Vec3::new(uniform(r), uniform(r), uniform(r)) - 0.5) * s;
            Triangle::new(v(), v(), v())
        })
        .filter(|t| t.area() > 1e-4)
        .collect()
}

fn brute_closest<I: Intersector>(tris: &[Triangle], ray: &Ray) -> Option<(u32, f32)> {
    let pre = I::prepare(ray);
    let mut best: Option<(u32, f32)> = None;
    for (i, t) in tris.iter().enumerate() {
        let tmax = best.map_or(f32::INFINITY, |b| b.1);
        if let Some(h) = I::intersect(t, ray, &pre, tmax) {
            best = Some((i as u32, h.t));
        }
    }
    best
}

fn check<I: Intersector>(seed: u64) {
    let mut r = Pcg32::seed_from_u64(seed);
    for n in [1usize, 3, 7, 50, 400] {
        let tris = random_scene(&mut r, n);
        let bvh = Bvh::new(tris.clone());
        for _ in 0..2000 {
            let o = Vec3::new(uniform(&mut r), uniform(&mut r), uniform(&mut r)) * 14.0 - 2.0;
            let d =
                (Vec3::new(uniform(&mut r), uniform(&mut r), uniform(&mut r)) - 0.5).normalize();
            let ray = Ray::new(o, d);
            let brute = brute_closest::<I>(&tris, &ray);
            let got = bvh.closest::<I>(&ray, f32::INFINITY);
            match (brute, got) {
                (None, None) => {}
                (Some((_, tb)), Some(h)) => assert_eq!(tb, h.tri.t, "closest t differs"),
                _ => panic!("bvh {got:?} vs brute {brute:?}"),
            }
            // Any-hit on a segment agrees with brute force.
            let tmax = 3.0;
            let brute_any = tris
                .iter()
                .any(|t| I::intersect(t, &ray, &I::prepare(&ray), tmax).is_some());
            assert_eq!(brute_any, bvh.any_hit::<I>(&ray, tmax));
        }
    }
}

/// An axis-aligned closed box (two triangles per face) plus random triangles inside.
fn room_scene(r: &mut Pcg32) -> Vec<Triangle> {
    let c = |x: f32, y: f32, z: f32| Vec3::new(x, y, z);
    let (lo, hi) = (c(-2.0, 0.0, -3.0), c(2.0, 3.0, 3.0));
    let mut tris = Vec::new();
    for a in 0..3 {
        let (b, d) = ((a + 1) % 3, (a + 2) % 3);
        for side in [lo[a], hi[a]] {
            let p = |u: f32, v: f32| {
                let mut q = Vec3::ZERO;
                q[a] = side;
                q[b] = u;
                q[d] = v;
                q
            };
            tris.push(Triangle::new(
                p(lo[b], lo[d]),
                p(hi[b], lo[d]),
                p(hi[b], hi[d]),
            ));
            tris.push(Triangle::new(
                p(lo[b], lo[d]),
                p(hi[b], hi[d]),
                p(lo[b], hi[d]),
            ));
        }
    }
    tris.extend(random_scene(r, 30).into_iter().map(|t| {
        let m = |v: Vec3| lo + (v / 10.0) * (hi - lo);
        Triangle::new(m(t.v[0]), m(t.v[1]), m(t.v[2]))
    }));
    tris.retain(|t| t.area() > 1e-4);
    tris
}

/// Rays with zero direction components (either sign), origins exactly on box planes (a
/// vertex coordinate) and inside boxes: the slab test's 0 * inf cases.
fn check_axis_parallel<I: Intersector>(seed: u64) {
    let mut r = Pcg32::seed_from_u64(seed);
    for scene in 0..4 {
        let tris = if scene % 2 == 0 {
            room_scene(&mut r)
        } else {
            random_scene(&mut r, 200)
        };
        let bvh = Bvh::new(tris.clone());
        let coords: Vec<Vec3> = tris.iter().flat_map(|t| t.v).collect();
        for k in 0..4000 {
            let mut o = Vec3::new(uniform(&mut r), uniform(&mut r), uniform(&mut r)) * 12.0
                - Vec3::new(4.0, 1.0, 5.0);
            let v = coords[(r.next_u32() as usize) % coords.len()];
            // Put one or two origin coordinates exactly on a vertex's (so a box's) plane.
            for a in 0..3 {
                if r.next_u32() % 2 == 0 {
                    o[a] = v[a];
                }
            }
            let mut d =
                (Vec3::new(uniform(&mut r), uniform(&mut r), uniform(&mut r)) - 0.5).normalize();
            let zeros = 1 + k % 2;
            for _ in 0..zeros {
                let a = (r.next_u32() % 3) as usize;
                d[a] = if r.next_u32() % 2 == 0 { 0.0 } else { -0.0 };
            }
            if d.length_squared() == 0.0 {
                continue;
            }
            let ray = Ray::new(o, d);
            let brute = brute_closest::<I>(&tris, &ray);
            let got = bvh.closest::<I>(&ray, f32::INFINITY);
            match (brute, got) {
                (None, None) => {}
                (Some((_, tb)), Some(h)) => assert_eq!(tb, h.tri.t, "ray {ray:?}"),
                _ => panic!("bvh {got:?} vs brute {brute:?}, ray {ray:?}"),
            }
            if let Some(h) = got {
                // The reported triangle is one the ray really hits at that t.
                let t = bvh.triangle(h.prim);
                assert_eq!(
                    I::intersect(t, &ray, &I::prepare(&ray), f32::INFINITY).map(|x| x.t),
                    Some(h.tri.t)
                );
            }
            let tmax = 2.0;
            let brute_any = tris
                .iter()
                .any(|t| I::intersect(t, &ray, &I::prepare(&ray), tmax).is_some());
            assert_eq!(brute_any, bvh.any_hit::<I>(&ray, tmax), "ray {ray:?}");
        }
    }
}

/// Packets of 1 to 8 rays: incoherent, coherent (one origin region, nearby directions), and
/// with zero direction components of either sign and origins on box planes.
fn packets(r: &mut Pcg32, coords: &[Vec3]) -> Vec<Vec<Ray>> {
    let mut out = Vec::new();
    for k in 0..600 {
        let n = 1 + k % LANES;
        let o0 = Vec3::new(uniform(r), uniform(r), uniform(r)) * 12.0 - 1.0;
        let d0 = (Vec3::new(uniform(r), uniform(r), uniform(r)) - 0.5).normalize();
        let rays = (0..n)
            .map(|_| {
                let jitter = |r: &mut Pcg32, s: f32| {
                    (Vec3::new(uniform(r), uniform(r), uniform(r)) - 0.5) * s
                };
                match k % 3 {
                    0 => Ray::new(
                        Vec3::new(uniform(r), uniform(r), uniform(r)) * 14.0 - 2.0,
                        jitter(r, 1.0).normalize(),
                    ),
                    1 => Ray::new(o0 + jitter(r, 0.3), (d0 + jitter(r, 0.2)).normalize()),
                    _ => {
                        let mut o = o0 + jitter(r, 0.5);
                        let v = coords[(r.next_u32() as usize) % coords.len()];
                        let mut d = (d0 + jitter(r, 0.3)).normalize();
                        let a = (r.next_u32() % 3) as usize;
                        o[a] = v[a];
                        d[a] = if r.next_u32().is_multiple_of(2) {
                            0.0
                        } else {
                            -0.0
                        };
                        Ray::new(o, d)
                    }
                }
            })
            .filter(|ray| ray.d.length_squared() > 0.0)
            .collect::<Vec<_>>();
        if !rays.is_empty() {
            out.push(rays);
        }
    }
    out
}

fn check_packets<I: Intersector>(seed: u64) {
    let mut r = Pcg32::seed_from_u64(seed);
    for scene in 0..6 {
        let tris = match scene {
            0 | 1 => room_scene(&mut r),
            _ => random_scene(&mut r, [1, 7, 60, 400][scene - 2]),
        };
        let bvh = Bvh::new(tris.clone());
        let coords: Vec<Vec3> = tris.iter().flat_map(|t| t.v).collect();
        for rays in packets(&mut r, &coords) {
            let got = bvh.closest8::<I>(&rays, f32::INFINITY);
            for (i, ray) in rays.iter().enumerate() {
                let one = bvh.closest::<I>(ray, f32::INFINITY);
                match (one, got[i]) {
                    (None, None) => {}
                    (Some(a), Some(b)) if a == b => {}
                    (Some(a), Some(b)) => {
                        // Only a tie may resolve differently: both triangles at that t.
                        assert_eq!(a.tri.t, b.tri.t, "ray {ray:?}");
                        let hit =
                            |p| I::intersect(bvh.triangle(p), ray, &I::prepare(ray), f32::INFINITY);
                        assert_eq!(hit(b.prim), Some(b.tri), "ray {ray:?}");
                    }
                    _ => panic!("packet {:?} vs one ray {one:?}, ray {ray:?}", got[i]),
                }
            }
            assert!(got[rays.len()..].iter().all(Option::is_none));
            let t_max: Vec<f32> = (0..rays.len())
                .map(|_| 0.5 + uniform(&mut r) * 6.0)
                .collect();
            let blocked = bvh.any_hit8::<I>(&rays, &t_max);
            for (i, ray) in rays.iter().enumerate() {
                assert_eq!(
                    blocked >> i & 1 != 0,
                    bvh.any_hit::<I>(ray, t_max[i]),
                    "ray {ray:?} t_max {}",
                    t_max[i]
                );
            }
            assert_eq!(blocked >> rays.len(), 0);
        }
    }
}

#[test]
fn packets_equal_one_ray_queries() {
    check_packets::<WatertightIntersector>(11);
    check_packets::<ProjectedIntersector>(12);
}

/// Each lane of the 8-ray kernels is bit for bit the one-ray test of its ray, with one
/// axis permutation per packet (coherent rays) and with several (the fallback).
fn check_kernel8<I: Intersector>(seed: u64) {
    let mut r = Pcg32::seed_from_u64(seed);
    let tris = random_scene(&mut r, 300);
    let mut agree = [0usize; 2];
    for (k, tri) in tris.iter().enumerate() {
        // Rays from around the scene aimed near the triangle, so about half of them hit.
        let c = (tri.v[0] + tri.v[1] + tri.v[2]) / 3.0;
        let o0 = Vec3::new(uniform(&mut r), uniform(&mut r), uniform(&mut r)) * 12.0 - 1.0;
        let spread = if k % 2 == 0 { 0.05 } else { 3.0 };
        let on_tri = |r: &mut Pcg32| {
            let (u, v) = (uniform(r), uniform(r));
            let (u, v) = if u + v > 1.0 {
                (1.0 - u, 1.0 - v)
            } else {
                (u, v)
            };
            tri.point(u, v)
        };
        let rays: Vec<Ray> = (0..LANES)
            .map(|_| {
                let mut aim = c
                    + (Vec3::new(uniform(&mut r), uniform(&mut r), uniform(&mut r)) - 0.5)
                        * (tri.v[1] - tri.v[0]).length()
                        * 0.5;
                let mut o = o0
                    + (Vec3::new(uniform(&mut r), uniform(&mut r), uniform(&mut r)) - 0.5) * spread;
                match k % 4 {
                    // Leaving the triangle: the self-hit bound decides.
                    2 => o = on_tri(&mut r),
                    // Ending on the triangle (t_max 1): the far-end bound decides.
                    3 => aim = on_tri(&mut r),
                    _ => {}
                }
                Ray::new(o, aim - o)
            })
            .collect();
        let packet = Ray8::new(&rays);
        let t_max = F8::from_array(std::array::from_fn(|i| {
            if i % 3 == 0 || k % 4 == 3 {
                1.0
            } else {
                f32::INFINITY
            }
        }));
        let lanes = 0b1011_1111;
        let h = I::intersect8(tri, &packet, &I::prepare8(&packet), t_max, lanes);
        for (i, ray) in rays.iter().enumerate() {
            let one = I::intersect(tri, ray, &I::prepare(ray), t_max.lane(i));
            let got = (lanes >> i & 1 != 0 && h.mask >> i & 1 != 0).then(|| TriHit {
                t: h.t.lane(i),
                b1: h.b1.lane(i),
                b2: h.b2.lane(i),
            });
            let one = one.filter(|_| lanes >> i & 1 != 0);
            assert_eq!(
                one.map(|x| x.t.to_bits()),
                got.map(|x| x.t.to_bits()),
                "t, ray {ray:?}"
            );
            assert_eq!(one.map(|x| x.b1.to_bits()), got.map(|x| x.b1.to_bits()));
            assert_eq!(one.map(|x| x.b2.to_bits()), got.map(|x| x.b2.to_bits()));
            agree[one.is_some() as usize] += 1;
        }
    }
    // Both outcomes were exercised.
    assert!(agree[0] > 200 && agree[1] > 200, "{agree:?}");
}

#[test]
fn eight_ray_kernels_equal_the_one_ray_tests() {
    check_kernel8::<WatertightIntersector>(13);
    check_kernel8::<ProjectedIntersector>(14);
}

#[test]
fn bvh_equals_brute_force_axis_parallel_rays() {
    check_axis_parallel::<WatertightIntersector>(4);
    check_axis_parallel::<ProjectedIntersector>(5);
}

#[test]
fn any_hit_filtered_equals_brute_force() {
    let mut r = Pcg32::seed_from_u64(6);
    let tris = room_scene(&mut r);
    let bvh = Bvh::new(tris.clone());
    for _ in 0..2000 {
        let o = Vec3::new(
            uniform(&mut r) * 4.0 - 2.0,
            uniform(&mut r) * 3.0,
            uniform(&mut r) * 6.0 - 3.0,
        );
        let d = (Vec3::new(uniform(&mut r), uniform(&mut r), uniform(&mut r)) - 0.5).normalize();
        let ray = Ray::new(o, d);
        let skip = |i: u32| i.is_multiple_of(3);
        let pre = WatertightIntersector::prepare(&ray);
        let want = tris.iter().enumerate().any(|(i, t)| {
            !skip(i as u32) && WatertightIntersector::intersect(t, &ray, &pre, 4.0).is_some()
        });
        assert_eq!(
            want,
            bvh.any_hit_filtered::<WatertightIntersector>(&ray, 4.0, skip)
        );
    }
}

#[test]
fn bvh_equals_brute_force_watertight() {
    check::<WatertightIntersector>(1);
}

#[test]
fn bvh_equals_brute_force_seed() {
    check::<ProjectedIntersector>(2);
}

#[test]
fn query_box_equals_brute_force() {
    let mut r = Pcg32::seed_from_u64(3);
    let tris = random_scene(&mut r, 300);
    let bvh = Bvh::new(tris.clone());
    for _ in 0..200 {
        let a = Vec3::new(uniform(&mut r), uniform(&mut r), uniform(&mut r)) * 10.0;
        let b = a + Vec3::new(uniform(&mut r), uniform(&mut r), uniform(&mut r)) * 3.0;
        let mut got = Vec::new();
        bvh.query_box(&Bounds3::new(a, b), |_, _| true, &mut got);
        got.sort();
        let want: Vec<u32> = tris
            .iter()
            .enumerate()
            .filter(|(_, t)| {
                let crate::geometry::Bounds3 { min: mn, max: mx } = t.bounds();
                mn.cmple(b).all() && mx.cmpge(a).all()
            })
            .map(|(i, _)| i as u32)
            .collect();
        assert_eq!(got, want);
    }
}

#[test]
fn degenerate_inputs_build() {
    // Many triangles with the same centroid still build and are all found.
    let t = Triangle::new(Vec3::ZERO, Vec3::X, Vec3::Y);
    let bvh = Bvh::new(vec![t; 100]);
    assert_eq!(bvh.len(), 100);
    let ray = Ray::new(Vec3::new(0.2, 0.2, 1.0), Vec3::NEG_Z);
    assert!(
        bvh.closest::<WatertightIntersector>(&ray, f32::INFINITY)
            .is_some()
    );
    assert!(
        Bvh::new(vec![])
            .closest::<WatertightIntersector>(&ray, f32::INFINITY)
            .is_none()
    );
}
