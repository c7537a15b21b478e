//! Intersector tests: agreement with an independent double-precision reference and with hand
//! values, and pbrt-v4's `TEST(Triangle, Watertight)` idea for the watertight method.

use super::*;
use crate::geometry::*;
use crate::sampling::Rng;
use glam::{DVec3, Vec3};

/// Möller–Trumbore in f64: the independent reference. Returns (t, b1, b2) of the plane hit and
/// whether the barycentrics are inside.
fn reference(tri: &Triangle, ray: &Ray) -> Option<(f64, f64, f64)> {
    let v0 = tri.v[0].as_dvec3();
    let e1 = tri.v[1].as_dvec3() - v0;
    let e2 = tri.v[2].as_dvec3() - v0;
    let o = ray.o.as_dvec3();
    let d = ray.d.as_dvec3();
    let p = d.cross(e2);
    let det = e1.dot(p);
    if det.abs() < 1e-300 {
        return None;
    }
    let s = o - v0;
    let b1 = s.dot(p) / det;
    let q = s.cross(e1);
    let b2 = d.dot(q) / det;
    let t = e2.dot(q) / det;
    Some((t, b1, b2))
}

fn rand_vec(r: &mut Rng) -> Vec3 {
    Vec3::new(r.uniform(), r.uniform(), r.uniform()) * 2.0 - 1.0
}

#[test]
fn hand_computed_hit() {
    // Triangle in the plane z = 1; a ray from the origin straight up +z through (0.25, 0.25).
    let tri = Triangle::new(
        Vec3::new(0.0, 0.0, 1.0),
        Vec3::new(1.0, 0.0, 1.0),
        Vec3::new(0.0, 1.0, 1.0),
    );
    let ray = Ray::new(Vec3::new(0.25, 0.25, 0.0), Vec3::Z);
    for &k in IntersectorKind::ALL {
        let h = k
            .intersect(&tri, &ray, f32::INFINITY)
            .unwrap_or_else(|| panic!("{k:?} missed"));
        assert!((h.t - 1.0).abs() < 1e-6, "{k:?} t={}", h.t);
        assert!(
            (h.b1 - 0.25).abs() < 1e-6 && (h.b2 - 0.25).abs() < 1e-6,
            "{k:?} {h:?}"
        );
        // Limited by t_max.
        assert!(k.intersect(&tri, &ray, 0.99).is_none());
        // Behind the origin.
        assert!(
            k.intersect(&tri, &Ray::new(ray.o, -Vec3::Z), f32::INFINITY)
                .is_none()
        );
        // Outside the triangle.
        assert!(
            k.intersect(
                &tri,
                &Ray::new(Vec3::new(0.6, 0.6, 0.0), Vec3::Z),
                f32::INFINITY
            )
            .is_none()
        );
        // Parallel to the plane.
        assert!(
            k.intersect(
                &tri,
                &Ray::new(Vec3::new(0.1, 0.1, 1.0), Vec3::X),
                f32::INFINITY
            )
            .is_none()
        );
    }
    // A slanted ray with a hand-computed answer: o=(0,0,-1), d=(0.2,0.1,1) reaches z=1 at t=2,
    // point (0.4, 0.2): b1 = 0.4, b2 = 0.2.
    let ray = Ray::new(Vec3::new(0.0, 0.0, -1.0), Vec3::new(0.2, 0.1, 1.0));
    for &k in IntersectorKind::ALL {
        let h = k.intersect(&tri, &ray, f32::INFINITY).unwrap();
        assert!(
            (h.t - 2.0).abs() < 1e-6 && (h.b1 - 0.4).abs() < 1e-6 && (h.b2 - 0.2).abs() < 1e-6,
            "{k:?} {h:?}"
        );
    }
}

#[test]
fn intersectors_agree_with_reference_on_random_rays() {
    let mut r = Rng::new(11);
    let mut hits = 0;
    for _ in 0..200_000 {
        let tri = Triangle::new(rand_vec(&mut r), rand_vec(&mut r), rand_vec(&mut r));
        if tri.area() < 1e-3 {
            continue;
        }
        // Half the rays are aimed near the triangle so that hits and near-misses are common.
        let o = rand_vec(&mut r) * 3.0;
        let d = if r.uniform() < 0.5 {
            tri.point(r.uniform() * 1.2 - 0.1, r.uniform() * 0.6 - 0.1) - o
        } else {
            rand_vec(&mut r)
        };
        let ray = Ray::new(o, d);
        let Some((t, b1, b2)) = reference(&tri, &ray) else {
            continue;
        };
        let b0 = 1.0 - b1 - b2;
        let margin = b0.min(b1).min(b2);
        // Grazing hits are ill-conditioned in any method; compare t only where the angle is sane.
        let cos = (tri.n.dot(ray.d) / ray.d.length()).abs();
        let clear_hit = margin > 1e-4 && t > 1e-3 && cos > 0.05;
        let clear_miss = margin < -1e-4 || t < -1e-3;
        for &k in IntersectorKind::ALL {
            let got = k.intersect(&tri, &ray, f32::INFINITY);
            if clear_hit {
                let h = got.unwrap_or_else(|| panic!("{k:?} missed a clear hit"));
                let tol = 1e-5 * (1.0 + t) / cos as f64;
                assert!((h.t as f64 - t).abs() < tol, "{k:?}: t {} vs {t}", h.t);
                // Barycentrics are ill-conditioned on slivers: compare the points they name.
                let p_ref = (ray.o.as_dvec3() + ray.d.as_dvec3() * t).as_vec3();
                let p = tri.point(h.b1, h.b2);
                assert!(
                    (p - p_ref).length() < 1e-4,
                    "{k:?} barycentrics name {p}, not {p_ref}"
                );
            } else if clear_miss {
                assert!(got.is_none(), "{k:?} hit a clear miss");
            }
        }
        hits += clear_hit as usize;
    }
    assert!(hits > 10_000, "too few hits exercised: {hits}");
}

/// A closed UV sphere with shared vertices, each vertex pushed to a random radius in
/// `scale` x [0.8, 1.2], around `center`.
pub(crate) fn perturbed_sphere(
    r: &mut Rng,
    rings: usize,
    segments: usize,
    scale: f32,
    center: Vec3,
) -> Vec<Triangle> {
    let m =
        crate::scene::procedural::uv_sphere(rings, segments, |_| 0.8 + 0.4 * r.uniform() as f64);
    m.triangles()
        .map(|t| {
            let v = t.map(|p| center + (p * scale as f64).as_vec3());
            Triangle::new(v[0], v[1], v[2])
        })
        .collect()
}

#[test]
fn watertight_never_misses_shared_edges_or_vertices() {
    let mut r = Rng::new(5);
    let mut rays = 0usize;
    for _ in 0..20 {
        let center = rand_vec(&mut r) * 10.0;
        let scale = 0.5 + 4.0 * r.uniform();
        let tris = perturbed_sphere(&mut r, 12, 17, scale, center);
        for _ in 0..1000 {
            // From a random point well inside, toward a vertex, an edge point, or anywhere.
            let o = center + rand_vec(&mut r) * scale * 0.3;
            let t = &tris[(r.uniform() * tris.len() as f32) as usize % tris.len()];
            let target = match (r.uniform() * 3.0) as usize {
                0 => t.v[(r.uniform() * 3.0) as usize % 3],
                1 => {
                    let a = r.uniform();
                    t.v[0] * a + t.v[1] * (1.0 - a)
                }
                _ => t.point(r.uniform() * 0.5, r.uniform() * 0.5),
            };
            let ray = Ray::new(o, target - o);
            rays += 1;
            let hit = tris.iter().any(|t| {
                IntersectorKind::Watertight
                    .intersect(t, &ray, f32::INFINITY)
                    .is_some()
            });
            assert!(hit, "watertight leak: ray {ray:?}");
        }
    }
    assert_eq!(rays, 20_000);
}

#[test]
fn offset_origin_escapes_its_surface() {
    // From random points on random triangles at many scales, rays leaving on either side never
    // hit the triangle they start on.
    let mut r = Rng::new(9);
    for scale in [1e-3f32, 1.0, 1e3, 1e5] {
        for _ in 0..5000 {
            let c = rand_vec(&mut r) * scale;
            let tri = Triangle::new(
                c + rand_vec(&mut r) * scale,
                c + rand_vec(&mut r) * scale,
                c + rand_vec(&mut r) * scale,
            );
            if tri.area() < 1e-3 * scale * scale {
                continue;
            }
            let (b1, b2) = (r.uniform() * 0.5, r.uniform() * 0.5);
            let p = tri.point(b1, b2);
            let err = point_error(&tri.v, 1.0 - b1 - b2, b1, b2);
            let mut w = rand_vec(&mut r);
            if w.dot(tri.n).abs() < 1e-3 {
                w += tri.n * 0.1;
            }
            let o = offset_ray_origin(p, err, tri.n, w);
            for &k in IntersectorKind::ALL {
                assert!(
                    k.intersect(&tri, &Ray::new(o, w), f32::INFINITY).is_none(),
                    "{k:?} self-hit at scale {scale}"
                );
            }
        }
    }
    let _ = DVec3::ZERO;
}

/// Lane `i` of the packet test must be bit-for-bit the scalar result for triangle `i`.
fn check_packet<I: Intersector>(tris: &[Triangle; 4], ray: &Ray, t_max: f32) {
    let pre = I::prepare(ray);
    let plane = Tri4Plane::new(tris);
    let h = I::intersect4(
        PacketTris::new(tris, &[0, 1, 2, 3]),
        &Tri4::new(tris),
        Some(&plane),
        ray,
        &pre,
        t_max,
    );
    let (t, b1, b2) = (h.t.to_array(), h.b1.to_array(), h.b2.to_array());
    for (i, tri) in tris.iter().enumerate() {
        let want = I::intersect(tri, ray, &pre, t_max);
        match want {
            None => assert_eq!(h.mask >> i & 1, 0, "{} lane {i} hit; ray {ray:?}", I::NAME),
            Some(w) => {
                assert_eq!(
                    h.mask >> i & 1,
                    1,
                    "{} lane {i} missed; ray {ray:?}",
                    I::NAME
                );
                assert_eq!(
                    [w.t, w.b1, w.b2].map(f32::to_bits),
                    [t[i], b1[i], b2[i]].map(f32::to_bits),
                    "{} lane {i} differs; ray {ray:?}",
                    I::NAME
                );
            }
        }
    }
}

#[test]
fn packet_kernels_equal_scalar_bit_for_bit() {
    let mut r = Rng::new(21);
    // Integer grid coordinates make exact zero edge functions (the double fallback) common.
    let grid =
        |r: &mut Rng| Vec3::new(r.uniform(), r.uniform(), r.uniform()).map(|x| (x * 4.0).floor());
    for case in 0..40_000 {
        let on_grid = case % 2 == 0;
        let mut tris = [Triangle::new(Vec3::ZERO, Vec3::X, Vec3::Y); 4];
        for t in &mut tris {
            loop {
                let c = if on_grid {
                    Triangle::new(grid(&mut r), grid(&mut r), grid(&mut r))
                } else {
                    Triangle::new(rand_vec(&mut r), rand_vec(&mut r), rand_vec(&mut r))
                };
                if c.area() > 1e-4 {
                    *t = c;
                    break;
                }
            }
        }
        let o = if on_grid {
            grid(&mut r) - Vec3::splat(0.5)
        } else {
            rand_vec(&mut r) * 3.0
        };
        let target = tris[case % 4].point(r.uniform(), r.uniform() * 0.5);
        let mut d = match case % 3 {
            0 => target - o,
            1 => tris[case % 4].v[case % 3] - o,
            _ => rand_vec(&mut r),
        };
        // Zero direction components (axis-parallel rays).
        if case % 5 == 0 {
            d.x = 0.0;
        }
        if case % 7 == 0 {
            d.y = -0.0;
        }
        if d == Vec3::ZERO {
            continue;
        }
        let ray = Ray::new(o, d);
        let t_max = if case % 4 == 0 { 1.0 } else { f32::INFINITY };
        check_packet::<WatertightIntersector>(&tris, &ray, t_max);
        check_packet::<ProjectedIntersector>(&tris, &ray, t_max);
    }
    // A packet of fewer triangles repeats the first.
    let one = Triangle::new(Vec3::ZERO, Vec3::X, Vec3::Y);
    let p = Tri4::new(&[one]);
    let ray = Ray::new(Vec3::new(0.2, 0.2, 1.0), Vec3::NEG_Z);
    let h = WatertightIntersector::intersect4(
        PacketTris::new(&[one], &[0; 4]),
        &p,
        None,
        &ray,
        &WatertightIntersector::prepare(&ray),
        f32::INFINITY,
    );
    assert_eq!(h.mask, 0b1111);
}

#[test]
fn watertight_bvh_never_misses_shared_edges_or_vertices() {
    // The same closed meshes through the BVH: its widened box test and the packet kernel must
    // not open a leak either.
    let mut r = Rng::new(6);
    for _ in 0..10 {
        let center = rand_vec(&mut r) * 10.0;
        let scale = 0.5 + 4.0 * r.uniform();
        let tris = perturbed_sphere(&mut r, 12, 17, scale, center);
        let bvh = crate::bvh::Bvh::new(tris.clone());
        for _ in 0..1000 {
            let o = center + rand_vec(&mut r) * scale * 0.3;
            let t = &tris[(r.uniform() * tris.len() as f32) as usize % tris.len()];
            let target = if r.uniform() < 0.5 {
                t.v[(r.uniform() * 3.0) as usize % 3]
            } else {
                let a = r.uniform();
                t.v[0] * a + t.v[1] * (1.0 - a)
            };
            let ray = Ray::new(o, target - o);
            assert!(
                bvh.closest::<WatertightIntersector>(&ray, f32::INFINITY)
                    .is_some(),
                "BVH leak: ray {ray:?}"
            );
            assert!(bvh.any_hit::<WatertightIntersector>(&ray, f32::INFINITY));
        }
    }
}
