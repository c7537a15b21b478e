//! The ray tests: watertightness (leaks), self-intersection (acne), thin walls (missed near
//! hits) and grazing / degenerate / non-finite rays.

use super::Tally;
use super::meshes::{Placed, Placement, index, rand_ball, rand_box};
use glam::Vec3;
use penumbra_core::bvh::Bvh;
use penumbra_core::geometry::ShadingPoint;
use penumbra_core::geometry::{
    Intersector, Ray, SHADOW_T_MAX, TriHit, Triangle, point_error, spawn_ray_to,
};
use penumbra_core::sampling::{Rng, square_to_triangle};
use std::panic::{AssertUnwindSafe, catch_unwind};

/// Runs `f`, counting a panic instead of unwinding further.
#[inline]
pub(crate) fn guarded<T>(panics: &mut u64, f: impl FnOnce() -> T) -> Option<T> {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(v) => Some(v),
        Err(_) => {
            *panics += 1;
            None
        }
    }
}

/// Counts of the watertightness test for one chunk.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct LeakCounts {
    pub leaks: Tally,
    pub nan: u64,
    pub panics: u64,
    /// The first ray that leaked, to reproduce it ([`super::find_leaks`]).
    pub first_leak: Option<Ray>,
}

/// A watertightness aim on a random triangle of the mesh: exactly one of its vertices, a point
/// on one of its edges (interpolated in `f32`) or an edge midpoint.
fn aim(bvh: &Bvh, r: &mut Rng) -> Vec3 {
    let tri = *bvh.triangle(index(r, bvh.len()) as u32);
    let a = index(r, 3);
    let (va, vb) = (tri.v[a], tri.v[(a + 1) % 3]);
    match index(r, 3) {
        0 => va,
        1 => va + (vb - va) * r.uniform(),
        _ => (va + vb) * 0.5,
    }
}

/// Rays from strictly inside the closed mesh, aimed exactly at one of its vertices, at a
/// point on one of its edges (interpolated in `f32`, as a renderer would) or at an edge
/// midpoint. Every one must hit the mesh; a ray that escapes is a leak.
pub(crate) fn leaks<I: Intersector>(pm: &Placed, rays: u64, seed: u64) -> LeakCounts {
    let mut r = Rng::new(seed);
    let mut c = LeakCounts::default();
    let bvh = &pm.accel.bvh;
    for _ in 0..rays {
        let o = pm.interior_local(&mut r);
        let ray = Ray::new(o, aim(bvh, &mut r) - o);
        c.leaks.of += 1;
        match guarded(&mut c.panics, || bvh.closest::<I>(&ray, f32::INFINITY)) {
            Some(None) => {
                c.leaks.count += 1;
                c.first_leak.get_or_insert(ray);
            }
            Some(Some(h)) if !hit_finite(&h.tri) => c.nan += 1,
            _ => {}
        }
    }
    c
}

/// Segments per origin in [`fan_leaks`].
pub(crate) const FAN_AIMS: u64 = 64;

/// The renderer's shared-origin shadow test ([`penumbra_core::geometry::fan::Fan`]) on the same aims
/// as [`leaks`]: from each of `origins` points strictly inside the closed mesh, a fan over all
/// its triangles and [`FAN_AIMS`] segments aimed at vertices, points on edges and edge
/// midpoints (and on to twice that far). Every segment must be blocked.
pub(crate) fn fan_leaks(pm: &Placed, origins: u64, seed: u64) -> Tally {
    use penumbra_core::geometry::fan::{Fan, Segments};
    let mut r = Rng::new(seed);
    let mut t = Tally::default();
    let bvh = &pm.accel.bvh;
    let n = bvh.len();
    let (mut fan, mut segs, mut blocked) = (Fan::default(), Segments::default(), Vec::new());
    for _ in 0..origins {
        let o = pm.interior_local(&mut r);
        fan.reset(o);
        for i in 0..n {
            fan.push(bvh.triangle(i as u32));
        }
        segs.clear();
        for _ in 0..FAN_AIMS {
            segs.push(aim(bvh, &mut r) - o, 2.0);
        }
        blocked.clear();
        blocked.resize(segs.len(), false);
        fan.occlude(&segs, &mut blocked);
        t.of += segs.len() as u64;
        t.count += blocked.iter().filter(|b| !**b).count() as u64;
    }
    t
}

fn hit_finite(h: &TriHit) -> bool {
    h.t.is_finite() && h.b1.is_finite() && h.b2.is_finite()
}

/// Counts of the self-intersection tests for one chunk.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct AcneCounts {
    /// False self-hits of reflection and shadow rays.
    pub acne: Tally,
    /// Rays that had to hit a parallel wall at 1e-4 x scale and did not.
    pub missed: Tally,
    pub nan: u64,
    pub panics: u64,
    /// Acne by ray kind: mirror, shadow to a point, shadow to another triangle hitting the
    /// origin triangle, the same hitting the target triangle.
    pub by_kind: [u64; 4],
    /// The first acne ray, to reproduce it ([`super::find_acne`]).
    pub first_acne: Option<AcneCase>,
    /// Shadow segments not traced because they run within the error band of an end's plane.
    pub grazing: u64,
}

/// One false self-hit: the ray, its `t_max`, its kind (index into `by_kind`; 4 for the thin
/// wall test) and the triangle it hit.
#[derive(Clone, Copy, Debug)]
pub struct AcneCase {
    /// The spawned ray.
    pub ray: Ray,
    /// Its `t_max`.
    pub t_max: f32,
    /// Its kind.
    pub kind: usize,
    /// The triangle it hit (its own, or the one it ends on).
    pub tri: Triangle,
}

/// From real hit points on the mesh (rays from inside or outside, exactly as the renderer's
/// closest-hit queries produce them), spawn with penumbra's offset ([`ShadingPoint::spawn`],
/// both ends offset for shadow rays as the integrator does):
/// a mirror-reflection ray, a shadow ray to a random point above the surface, and a shadow ray
/// to a point on another triangle of the mesh. A hit on the triangle the ray leaves from (or,
/// for the second shadow ray, the one it ends on) is acne.
pub(crate) fn acne<I: Intersector>(pm: &Placed, samples: u64, seed: u64) -> AcneCounts {
    let mut r = Rng::new(seed);
    let mut c = AcneCounts::default();
    let bvh = &pm.accel.bvh;
    let n = bvh.len();
    let s = pm.place.scale as f32;
    for _ in 0..samples {
        let k = index(&mut r, n) as u32;
        let tri = *bvh.triangle(k);
        let [_, b1, b2] = square_to_triangle(r.uniform(), r.uniform());
        let q = tri.point(b1, b2);
        let o = if r.uniform() < 0.5 {
            pm.interior_local(&mut r)
        } else {
            q + (tri.n * (0.2 + r.uniform()) + rand_ball(&mut r).as_vec3() * 0.5) * s
        };
        let ray = Ray::new(o, q - o);
        let Some(Some(hit)) = guarded(&mut c.panics, || bvh.closest::<I>(&ray, f32::INFINITY))
        else {
            continue; // a leak (counted by the leak test) or a panic
        };
        if !hit_finite(&hit.tri) {
            c.nan += 1;
            continue;
        }
        let htri = *bvh.triangle(hit.prim);
        let sp = ShadingPoint::on(&htri, hit.tri.b1, hit.tri.b2, ray.d);

        // Mirror reflection.
        let refl = ray.d - 2.0 * ray.d.dot(sp.n) * sp.n;
        let rr = Ray::new(sp.spawn(refl), refl);
        check_self::<I>(&mut c, bvh, &rr, f32::INFINITY, &[hit.prim], 0);

        // Shadow ray to a point light somewhere above the surface.
        let w = (sp.n.as_dvec3() + rand_ball(&mut r) * 0.99).as_vec3();
        if w.dot(sp.n) > 0.0 {
            let light = sp.p + w * s * (0.05 + 2.0 * r.uniform());
            let o = sp.spawn(w);
            check_self::<I>(
                &mut c,
                bvh,
                &Ray::new(o, light - o),
                SHADOW_T_MAX,
                &[hit.prim],
                1,
            );
        }

        // Shadow ray to a sample on another triangle, offset at both ends.
        let j = index(&mut r, n) as u32;
        if j != hit.prim {
            let lt = *bvh.triangle(j);
            let [c0, c1, c2] = square_to_triangle(r.uniform(), r.uniform());
            let y = lt.point(c1, c2);
            let w = y - sp.p;
            // As the integrator spawns a shadow ray to an area-light sample.
            if sp.n.dot(w) > 0.0 {
                let o = sp.spawn(w);
                let err = point_error(&lt.v, c0, c1, c2);
                match spawn_ray_to(o, sp.n, y, err, lt.n) {
                    Some((ray, t_max)) => {
                        check_self::<I>(&mut c, bvh, &ray, t_max, &[hit.prim, j], 2)
                    }
                    None => c.grazing += 1,
                }
            }
        }
    }
    c
}

fn check_self<I: Intersector>(
    c: &mut AcneCounts,
    bvh: &Bvh,
    ray: &Ray,
    t_max: f32,
    own: &[u32],
    kind: usize,
) {
    c.acne.of += 1;
    match guarded(&mut c.panics, || bvh.closest::<I>(ray, t_max)) {
        Some(Some(h)) if !hit_finite(&h.tri) => c.nan += 1,
        Some(Some(h)) if own.contains(&h.prim) => {
            c.acne.count += 1;
            let k = kind + (own.len() > 1 && h.prim == own[1]) as usize;
            c.by_kind[k] += 1;
            c.first_acne.get_or_insert(AcneCase {
                ray: *ray,
                t_max,
                kind: k,
                tri: *bvh.triangle(h.prim),
            });
        }
        _ => {}
    }
}

/// Thin walls: a triangle of the mesh and a parallel copy of it (three times as large, same
/// centroid) at `1e-4 x scale` on the side of its normal, both placed like the mesh. From random
/// points on the triangle, reflection-like rays (open-ended) and shadow rays (to a point beyond
/// the wall) leave toward the wall with penumbra's offset; from the wall, rays go back toward
/// the triangle. Each must hit the other surface: a miss means light leaks through a thin wall,
/// a hit on the surface it leaves from is acne.
pub(crate) fn near_hits<I: Intersector>(pm: &Placed, samples: u64, seed: u64) -> AcneCounts {
    let mut r = Rng::new(seed);
    let mut c = AcneCounts::default();
    let place: &Placement = &pm.place;
    let h = 1e-4 * place.scale;
    for _ in 0..samples {
        let w = pm.mesh.tris[index(&mut r, pm.mesh.tris.len())].map(|v| place.world(v));
        let n = (w[1] - w[0]).cross(w[2] - w[0]).normalize();
        let cen = (w[0] + w[1] + w[2]) / 3.0;
        let wall = w.map(|v| cen + (v - cen) * 3.0 + n * h);
        let t0 = Triangle::new(place.local(w[0]), place.local(w[1]), place.local(w[2]));
        let t1 = Triangle::new(
            place.local(wall[0]),
            place.local(wall[1]),
            place.local(wall[2]),
        );
        let tris = [t0, t1];
        let up = if t0.n.dot(n.as_vec3()) >= 0.0 {
            t0.n
        } else {
            -t0.n
        };

        // From the triangle toward the wall.
        let [_, b1, b2] = square_to_triangle(r.uniform(), r.uniform());
        let sp = ShadingPoint::on(&t0, b1, b2, -up);
        let wdir = (sp.n.as_dvec3() + rand_ball(&mut r) * 0.7).as_vec3();
        let o = sp.spawn(wdir);
        thin_wall::<I>(&mut c, &tris, &Ray::new(o, wdir), f32::INFINITY, 1, 0);
        let beyond = sp.p + wdir * place.scale as f32;
        thin_wall::<I>(&mut c, &tris, &Ray::new(o, beyond - o), SHADOW_T_MAX, 1, 0);

        // From the wall back toward the triangle, from above interior points of the triangle.
        let [_, a1, a2] = square_to_triangle(r.uniform(), r.uniform()).map(|b| 0.2 + 0.4 * b);
        let (c1, c2) = (
            (a1 - 1.0 / 3.0) / 3.0 + 1.0 / 3.0,
            (a2 - 1.0 / 3.0) / 3.0 + 1.0 / 3.0,
        );
        let sp = ShadingPoint::on(&t1, c1, c2, up);
        let wdir = (sp.n.as_dvec3() + rand_ball(&mut r) * 0.3).as_vec3();
        let o = sp.spawn(wdir);
        thin_wall::<I>(&mut c, &tris, &Ray::new(o, wdir), f32::INFINITY, 0, 1);
        let beyond = sp.p + wdir * place.scale as f32;
        thin_wall::<I>(&mut c, &tris, &Ray::new(o, beyond - o), SHADOW_T_MAX, 0, 1);
    }
    c
}

fn closest_of<I: Intersector>(tris: &[Triangle], ray: &Ray, t_max: f32) -> Option<(usize, TriHit)> {
    let pre = I::prepare(ray);
    let mut best: Option<(usize, TriHit)> = None;
    let mut t_max = t_max;
    for (i, t) in tris.iter().enumerate() {
        if let Some(h) = I::intersect(t, ray, &pre, t_max) {
            t_max = h.t;
            best = Some((i, h));
        }
    }
    best
}

fn thin_wall<I: Intersector>(
    c: &mut AcneCounts,
    tris: &[Triangle],
    ray: &Ray,
    t_max: f32,
    want: usize,
    own: usize,
) {
    c.missed.of += 1;
    c.acne.of += 1;
    match guarded(&mut c.panics, || closest_of::<I>(tris, ray, t_max)) {
        Some(Some((_, h))) if !hit_finite(&h) => c.nan += 1,
        Some(Some((i, _))) if i == want => {}
        Some(Some((i, _))) if i == own => {
            c.acne.count += 1;
            c.missed.count += 1;
            c.first_acne.get_or_insert(AcneCase {
                ray: *ray,
                t_max,
                kind: 4,
                tri: tris[own],
            });
        }
        Some(_) => c.missed.count += 1,
        None => {}
    }
}

/// Counts of the degenerate-ray test for one chunk.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct DegenerateCounts {
    /// Hits (or spawned origins) with a NaN or infinite value, out of the rays tried.
    pub nan: Tally,
    /// Hits with `t <= 0`, `t > t_max` or barycentrics outside [0, 1].
    pub bad_hits: u64,
    pub panics: u64,
}

/// Test triangles for the degenerate rays: random shapes (slivers included) at scales
/// 1e-3 … 1e5, plus a few zero-area ones (which the loader refuses, but the intersectors must
/// still survive).
pub(crate) fn degenerate_triangles(seed: u64) -> Vec<Triangle> {
    let mut r = Rng::new(seed);
    let mut out = Vec::new();
    for e in -3..=5 {
        let s = 10f32.powi(e);
        for k in 0..24u32 {
            let c = rand_box(&mut r).as_vec3() * s * 3.0;
            let mut v = [0; 3].map(|_| c + rand_box(&mut r).as_vec3() * s);
            if k.is_multiple_of(4) {
                // A sliver: the third vertex almost on the first edge.
                let a = r.uniform();
                v[2] = v[0] + (v[1] - v[0]) * a + rand_box(&mut r).as_vec3() * s * 1e-4;
            }
            out.push(Triangle::new(v[0], v[1], v[2]));
        }
        let p = rand_box(&mut r).as_vec3() * s;
        let q = rand_box(&mut r).as_vec3() * s;
        out.push(Triangle::new(p, q, p + (q - p) * 0.5)); // collinear
        out.push(Triangle::new(p, p, q)); // two equal vertices
        out.push(Triangle::new(p, p, p)); // a point
    }
    out
}

const NONFINITE: [f32; 3] = [f32::NAN, f32::INFINITY, f32::NEG_INFINITY];

/// Grazing and degenerate rays against `tris` (directly with the intersector and through a BVH
/// over all of them): directions in the triangle's plane, along and almost along an edge, rays
/// through a vertex in the plane, direction vectors of length 1e-20 … 1e-45 and 0, non-finite
/// origins and directions, and huge coordinates. Every hit must be finite, have `t` in
/// (0, t_max] and barycentrics in [0, 1], and a ray spawned from it a finite origin.
pub(crate) fn degenerate<I: Intersector>(
    tris: &[Triangle],
    bvh: &Bvh,
    rays: u64,
    seed: u64,
) -> DegenerateCounts {
    let mut r = Rng::new(seed);
    let mut c = DegenerateCounts::default();
    for _ in 0..rays {
        let tri = tris[index(&mut r, tris.len())];
        let s = (tri.v[1] - tri.v[0]).length().max(1e-3);
        let n = if tri.n == Vec3::ZERO { Vec3::Y } else { tri.n };
        let [_, b1, b2] = square_to_triangle(r.uniform(), r.uniform());
        let q = tri.point(b1, b2);
        let rv = rand_box(&mut r).as_vec3();
        let a = index(&mut r, 3);
        let (va, vb) = (tri.v[a], tri.v[(a + 1) % 3]);
        let tiny = [0.0, 1e-30, -1e-30, f32::MIN_POSITIVE, 1e-7 * s][index(&mut r, 5)];
        let ray = match index(&mut r, 10) {
            // In the plane, from a point of the triangle (or just off it).
            0 => Ray::new(q + n * tiny, n.cross(rv)),
            // Along an edge, from before its start.
            1 => Ray::new(va - (vb - va) * r.uniform(), vb - va),
            // Almost along an edge.
            2 => Ray::new(va - (vb - va) * r.uniform(), vb - va + n * tiny),
            // From a vertex, in the plane.
            3 => Ray::new(va, (vb - va) * r.uniform() + n.cross(vb - va) * 1e-3),
            // Tiny direction toward the triangle (down to subnormal and exactly zero).
            4 => {
                let e = -(20.0 + 26.0 * r.uniform());
                let o = q + (n + rv * 0.5) * s;
                Ray::new(o, (q - o) * 10f32.powf(e))
            }
            5 => Ray::new(q + n * s, Vec3::ZERO),
            // Non-finite origin or direction components.
            6 => {
                let mut o = (q + n * s).to_array();
                o[index(&mut r, 3)] = NONFINITE[index(&mut r, 3)];
                Ray::new(Vec3::from_array(o), -n)
            }
            7 => {
                let mut d = (-n + rv * 0.1).to_array();
                d[index(&mut r, 3)] = NONFINITE[index(&mut r, 3)];
                Ray::new(q + n * s, Vec3::from_array(d))
            }
            // Huge coordinates and directions.
            8 => Ray::new(q + n * 1e30, -n * f32::MAX),
            _ => Ray::new(q + rv * 1e35, (q - rv * 1e35) * 1e3),
        };
        let t_max = if r.uniform() < 0.5 {
            f32::INFINITY
        } else {
            10f32.powf(10.0 * r.uniform() - 5.0)
        };
        c.nan.of += 1;
        let res = guarded(&mut c.panics, || {
            let direct = I::intersect(&tri, &ray, &I::prepare(&ray), t_max).map(|h| (h, tri));
            let viabvh = bvh
                .closest::<I>(&ray, t_max)
                .map(|h| (h.tri, *bvh.triangle(h.prim)));
            let any = bvh.any_hit::<I>(&ray, t_max);
            (direct, viabvh, any)
        });
        let Some((direct, viabvh, any)) = res else {
            continue;
        };
        let mut bad_nan = false;
        for (h, t) in [direct, viabvh].into_iter().flatten() {
            if !hit_finite(&h) {
                bad_nan = true;
                continue;
            }
            let b0 = 1.0 - h.b1 - h.b2;
            let eps = 1e-6;
            if !(h.t > 0.0 && h.t <= t_max)
                || h.b1 < 0.0
                || h.b2 < 0.0
                || b0 < -eps
                || h.b1 > 1.0 + eps
                || h.b2 > 1.0 + eps
            {
                c.bad_hits += 1;
            }
            let sp = ShadingPoint::on(&t, h.b1, h.b2, ray.d);
            let o = sp.spawn(n);
            if !(sp.p.is_finite() && o.is_finite()) && ray.o.is_finite() && ray.d.is_finite() {
                bad_nan = true;
            }
        }
        if viabvh.is_some() && !any {
            c.bad_hits += 1; // closest found a hit that any_hit did not
        }
        c.nan.count += bad_nan as u64;
    }
    c
}
