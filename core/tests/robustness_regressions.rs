//! Regressions found by `penumbra stress`: the watertight intersector's `t` error bound must not
//! depend on the length of the ray direction (it used pbrt-v4's unit-direction assumption),
//! offset rays must never re-hit their own triangle whatever their direction's length, walls
//! near slivers must be hit, and shadow segments between neighbouring triangles must not hit
//! either end.

use glam::Vec3;
use penumbra_core::geometry::ShadingPoint;
use penumbra_core::geometry::{
    IntersectorKind, Ray, Triangle, offset_ray_origin, point_error, spawn_ray_to,
};
use penumbra_core::sampling::Rng;

fn rand_vec(r: &mut Rng) -> Vec3 {
    Vec3::new(r.uniform(), r.uniform(), r.uniform()) * 2.0 - 1.0
}

/// A closed bipyramid of `2 m` slivers (aspect ratio about 1000) of half-length `s`.
fn needle(s: f32, m: usize) -> Vec<Triangle> {
    let rad = 0.005 * s;
    let ring: Vec<Vec3> = (0..m)
        .map(|j| {
            let phi = std::f32::consts::TAU * j as f32 / m as f32;
            Vec3::new(rad * phi.cos(), 0.0, rad * phi.sin())
        })
        .collect();
    let (top, bottom) = (Vec3::Y * s, -Vec3::Y * s);
    let mut out = Vec::new();
    for j in 0..m {
        let (a, b) = (ring[j], ring[(j + 1) % m]);
        out.push(Triangle::new(top, b, a));
        out.push(Triangle::new(bottom, a, b));
    }
    out
}

#[test]
fn watertight_needle_does_not_leak_whatever_the_direction_length() {
    let mut r = Rng::new(17);
    for s in [1e-3f32, 1.0, 1e3] {
        let tris = needle(s, 32);
        for _ in 0..3000 {
            let y = (r.uniform() - 0.5) * s;
            let q = rand_vec(&mut r) * (0.001 * s * (1.0 - 2.0 * (y / s).abs()) * 0.5);
            let o = Vec3::new(q.x, y, q.z);
            let t = &tris[(r.uniform() * tris.len() as f32) as usize % tris.len()];
            let a = (r.uniform() * 3.0) as usize % 3;
            let target = (t.v[a] + t.v[(a + 1) % 3]) * 0.5;
            for k in [1e-4f32, 1.0, 1e4] {
                let ray = Ray::new(o, (target - o) * k);
                let hit = tris.iter().any(|t| {
                    IntersectorKind::Watertight
                        .intersect(t, &ray, f32::INFINITY)
                        .is_some()
                });
                assert!(hit, "leak at scale {s}, direction x{k}: {ray:?}");
            }
        }
    }
}

#[test]
fn offset_rays_never_self_hit_whatever_the_direction_length() {
    let mut r = Rng::new(23);
    for scale in [1e-3f32, 1.0, 1e5] {
        for _ in 0..4000 {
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
            if w.dot(tri.n).abs() < 1e-2 * w.length() {
                w += tri.n * 0.1;
            }
            let o = offset_ray_origin(p, err, tri.n, w);
            for k in [1e-6f32, 1e-3, 1.0, 1e3, 1e6] {
                for &kind in IntersectorKind::ALL {
                    assert!(
                        kind.intersect(&tri, &Ray::new(o, w * k), f32::INFINITY)
                            .is_none(),
                        "{kind:?} self-hit at scale {scale}, direction x{k}"
                    );
                }
            }
        }
    }
}

#[test]
fn watertight_hits_a_wall_1e_4_away_from_a_sliver() {
    // pbrt-v4's sheared-t error bound rejected these hits on slivers of aspect ~1000; the plane
    // distance bound that replaced it widened with the sliver's normal error (~eps x aspect
    // while the normal was computed in f32), so a wall 1e-4 x scale away could be missed.
    let mut r = Rng::new(29);
    for scale in [1e-3f32, 1.0, 1e4] {
        for _ in 0..2000 {
            let c = rand_vec(&mut r) * scale;
            let u = rand_vec(&mut r).normalize();
            let w = u.cross(rand_vec(&mut r)).normalize();
            let v = [
                c,
                c + u * scale,
                c + u * (scale * r.uniform()) + w * (scale * 1e-3),
            ];
            let t0 = Triangle::new(v[0], v[1], v[2]);
            let cen = (v[0] + v[1] + v[2]) / 3.0;
            let h = 1e-4 * scale;
            let t1 = Triangle::new(
                cen + (v[0] - cen) * 3.0 + t0.n * h,
                cen + (v[1] - cen) * 3.0 + t0.n * h,
                cen + (v[2] - cen) * 3.0 + t0.n * h,
            );
            let (b1, b2) = (0.1 + 0.4 * r.uniform(), 0.1 + 0.4 * r.uniform());
            let p = t0.point(b1, b2);
            let o = offset_ray_origin(p, point_error(&t0.v, 1.0 - b1 - b2, b1, b2), t0.n, t0.n);
            let ray = Ray::new(o, t0.n * (0.5 + r.uniform()));
            assert!(
                IntersectorKind::Watertight
                    .intersect(&t1, &ray, f32::INFINITY)
                    .is_some(),
                "missed a wall {h} away at scale {scale}"
            );
        }
    }
}

/// Two triangles sharing an edge (dihedral angles from nearly flat to sharp), 10^6 from the
/// origin or near it: shadow segments from points of one near the shared edge to points of the
/// other, spawned as the integrator does. Before `spawn_ray_to`, the far end was pushed off
/// its triangle toward the unoffset point, and near the edge the two offsets could carry each
/// end across the other triangle's plane (71 acne in the full-size stress run): the segment
/// then really crossed a triangle it starts or ends on.
#[test]
fn shadow_segments_between_neighbours_never_hit_their_ends() {
    let mut r = Rng::new(31);
    let mut traced = 0;
    for (far, scale) in [
        (0.0f32, 1.0f32),
        (1e6, 1.0),
        (1e6, 100.0),
        (0.0, 1e-3),
        (1e3, 10.0),
    ] {
        for _ in 0..20_000 {
            let c = Vec3::new(0.6, 0.64, -0.48) * far + rand_vec(&mut r) * scale;
            let e = rand_vec(&mut r).normalize() * scale;
            let u = e.any_orthonormal_vector();
            let fold = (r.uniform() * 2.0 - 1.0).powi(3) * 3.0; // dihedral, mostly near flat
            let w = e.normalize().cross(u);
            let (a0, a1) = (c, c + e);
            let pa = c + e * r.uniform() + u * (scale * (0.2 + r.uniform()));
            let pb = c + e * r.uniform() - (u * fold.cos() + w * fold.sin()) * scale;
            let ta = Triangle::new(a0, a1, pa);
            let tb = Triangle::new(a1, a0, pb);
            // Points within a few 1e-4 of the shared edge (barycentric of the third vertex).
            let near = |r: &mut Rng| (r.uniform() * 1e-3).powi(2) * 1e2;
            let (h, s) = (near(&mut r), r.uniform());
            let (b1, b2) = ((1.0 - h) * s, h);
            let sp = ShadingPoint::on(&ta, b1, b2, rand_vec(&mut r));
            let (h, s) = (near(&mut r), r.uniform());
            let (c1, c2) = ((1.0 - h) * s, h);
            let y = tb.point(c1, c2);
            if sp.n.dot(y - sp.p) <= 0.0 {
                continue;
            }
            let o = sp.spawn(sp.n);
            let err = point_error(&tb.v, 1.0 - c1 - c2, c1, c2);
            let Some((ray, t_max)) = spawn_ray_to(o, sp.n, y, err, tb.n) else {
                continue;
            };
            traced += 1;
            for (name, t) in [("origin", &ta), ("target", &tb)] {
                assert!(
                    IntersectorKind::Watertight
                        .intersect(t, &ray, t_max)
                        .is_none(),
                    "hit its {name} triangle: {ray:?} t_max {t_max} far {far} scale {scale}"
                );
            }
        }
    }
    // Most are nearly flat folds, whose segments are too close to parallel to be traced.
    assert!(traced > 10_000, "only {traced} segments traced");
}
