//! Shadow classification of a shading point against a light (one triangle, or the convex polygon
//! a flat area light's triangles tile): the "shadow volume" of the point and the light is their
//! convex hull (a pyramid with apex at the point). The BVH gathers the triangles whose boxes may
//! meet the volume, and plane tests discard those that cannot block any segment from the point to
//! the light. No candidate left means the point is fully lit (no shadow ray is needed); one
//! candidate covering the whole light from the point means umbra.
//!
//! Two stages keep this cheap and conservative. [`FastVolume`] tests boxes (four BVH children at
//! once) and triangles in f32 SIMD against the volume's planes, with rounding bounds that only
//! ever make it keep more. The few triangles it keeps then face [`ShadowVolume`], the same
//! planes in f64 with margins that follow f32 rounding (tangent_tol, light_tol, side_tol), which
//! decides.

use super::volume::ShadowVolume;
use super::{FastVolume, Occluders};
use crate::bvh::Bvh;
use crate::geometry::{Bounds3, ShadingPoint, Triangle};
use crate::lights::{LightPolygon, Outline};
use glam::Vec3;

/// What a light (triangle or polygon) looks like from a shading point.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ShadowClass {
    /// Nothing can block it: every shadow ray would reach the light.
    Lit,
    /// Some triangles may block part of it (they are in the candidate list).
    Penumbra,
    /// It is wholly hidden behind one triangle.
    Umbra,
}

/// Most candidates a classification gathers before it stops looking (the cost model that keeps
/// classification cheaper than the shadow rays it may save, by counts, not time): a point
/// that sees more possible occluders than this is in penumbra or umbra, never lit, and its
/// shadow rays are traced through the light's whole occluder set. Consumers take the list as
/// complete only up to this length ([`crate::integrator`]'s fan limit is this cap). Only the
/// exact integrator, which clips every candidate, then gathers them all. Past a few dozen
/// candidates a point is in penumbra or umbra either way, and the sampled answer is the same
/// (an umbra's rays all blocked), so a small cap only saves the search (README, Models and large scenes).
pub const GATHER_CAP: usize = 16;

/// Collects into `out` (cleared first) the scene indices of the occluders that may block some
/// segment from `sp` to a point of the convex polygon `verts` (emitting toward `ln`), skipping
/// `self_prim` (the triangle `sp` lies on).
/// Conservative: a triangle that blocks any such segment is always listed, unless more than
/// `cap` are found: then the search stops with `cap + 1` of them.
#[allow(clippy::too_many_arguments)]
fn gather(
    scene: &Bvh,
    occ: &Occluders,
    sp: &ShadingPoint,
    self_prim: u32,
    outline: &Outline,
    ln: Vec3,
    cap: usize,
    out: &mut Vec<u32>,
) {
    out.clear();
    let verts = outline.verts();
    // Cheap first: the volume lies in the box of the point and the light (padded as
    // ShadowVolume pads it); no occluder in reach, no volume to build.
    let reach = Bounds3::of_points(verts.iter().copied()).with(sp.p);
    let pad = Vec3::splat(1e-5 * reach.magnitude());
    if !occ
        .bounds()
        .overlaps(&Bounds3::new(reach.min - pad, reach.max + pad))
    {
        return;
    }
    let fv = FastVolume::new(sp, outline, ln);
    // The f64 volume only if some triangle passes the f32 tests.
    let mut exact: Option<ShadowVolume> = None;
    let found = std::cell::Cell::new(0usize);
    occ.query_wide(
        scene,
        |b| {
            if found.get() > cap {
                0
            } else {
                fv.touch_mask(b)
            }
        },
        |prim, tri| {
            let keep = found.get() <= cap
                && prim != self_prim
                && fv.may_block(tri)
                && exact
                    .get_or_insert_with(|| ShadowVolume::polygon(sp, self_prim, verts, ln))
                    .may_block(prim, tri);
            found.set(found.get() + keep as usize);
            keep
        },
        out,
    );
}

/// Collects into `out` (cleared first) the scene indices of the triangles that may block some
/// segment from `sp` to a point of `light`, skipping `self_prim` (the triangle `sp` lies on).
/// Conservative: a triangle that blocks any such segment is always listed.
pub fn occluder_candidates(
    scene: &Bvh,
    occ: &Occluders,
    sp: &ShadingPoint,
    self_prim: u32,
    light: &Triangle,
    out: &mut Vec<u32>,
) {
    let outline = Outline::new(&light.v);
    gather(
        scene,
        occ,
        sp,
        self_prim,
        &outline,
        light.n,
        usize::MAX,
        out,
    );
}

/// [`occluder_candidates`] for a flat light's convex polygon (which its triangles tile): every
/// triangle that may block some segment from `sp` to a point of `poly`.
pub fn polygon_occluder_candidates(
    scene: &Bvh,
    occ: &Occluders,
    sp: &ShadingPoint,
    self_prim: u32,
    poly: &LightPolygon,
    out: &mut Vec<u32>,
) {
    let outline = &poly.outline;
    gather(scene, occ, sp, self_prim, outline, poly.n, usize::MAX, out);
}

/// Whether `occluder` hides the whole of `light` from `p`: the rays from `p` to the light's three
/// vertices all cross the occluder's interior before the light (the occluder's central projection
/// is convex, so it then covers the whole light triangle).
pub fn covers(p: Vec3, light: &Triangle, occluder: &Triangle) -> bool {
    covers_polygon(p, &light.v, occluder)
}

/// [`covers`] for a convex polygon (or any set of points: the occluder then hides their convex
/// hull).
pub fn covers_polygon(p: Vec3, verts: &[Vec3], occluder: &Triangle) -> bool {
    let p = p.as_dvec3();
    let o = occluder.v.map(|v| v.as_dvec3());
    let e1 = o[1] - o[0];
    let e2 = o[2] - o[0];
    verts.iter().all(|y| {
        let d = y.as_dvec3() - p;
        let q = d.cross(e2);
        let det = e1.dot(q);
        if det.abs() < 1e-300 {
            return false;
        }
        let s = p - o[0];
        let b1 = s.dot(q) / det;
        let r = s.cross(e1);
        let b2 = d.dot(r) / det;
        let t = e2.dot(r) / det;
        // A clear margin inside: the test is in f64 while the rays are traced in f32.
        let m = 1e-4;
        b1 > m && b2 > m && b1 + b2 < 1.0 - m && t > m && t < 1.0 - m
    })
}

/// Classifies `light` as seen from `sp`, filling `candidates` with the possible occluders
/// (indices of `scene`, the BVH of the whole scene; at most [`GATHER_CAP`] + 1 of them, so
/// beyond [`GATHER_CAP`] the list is not complete).
pub fn classify(
    scene: &Bvh,
    occ: &Occluders,
    sp: &ShadingPoint,
    self_prim: u32,
    light: &Triangle,
    candidates: &mut Vec<u32>,
) -> ShadowClass {
    let outline = Outline::new(&light.v);
    gather(
        scene, occ, sp, self_prim, &outline, light.n, GATHER_CAP, candidates,
    );
    class_of(scene, sp.p, &light.v, candidates)
}

/// Classifies a flat light's polygon `poly` as seen from `sp`, filling `candidates` with the
/// possible occluders of the whole polygon (every triangle that can block a segment to any of
/// its points, so to any of its triangles). Lit
/// and Umbra hold for every triangle of the light; Penumbra says nothing about a single triangle
/// (its shadow rays are then tested against all of `candidates`).
pub fn classify_polygon(
    scene: &Bvh,
    occ: &Occluders,
    sp: &ShadingPoint,
    self_prim: u32,
    poly: &LightPolygon,
    candidates: &mut Vec<u32>,
) -> ShadowClass {
    gather(
        scene,
        occ,
        sp,
        self_prim,
        &poly.outline,
        poly.n,
        GATHER_CAP,
        candidates,
    );
    class_of(scene, sp.p, &poly.verts, candidates)
}

/// The class given the possible occluders of the light with vertices `verts` seen from `p`
/// (every one of them, as [`occluder_candidates`] lists them, for a lit answer to hold).
pub fn class_of(scene: &Bvh, p: Vec3, verts: &[Vec3], candidates: &[u32]) -> ShadowClass {
    if candidates.is_empty() {
        ShadowClass::Lit
    } else if candidates
        .iter()
        .any(|&c| covers_polygon(p, verts, scene.triangle(c)))
    {
        ShadowClass::Umbra
    } else {
        ShadowClass::Penumbra
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{IntersectorKind, Ray, SHADOW_T_MAX, point_error, spawn_ray_to};
    use crate::prepared::PreparedScene;
    use crate::sampling::{Rng, square_to_triangle};
    use crate::scene::{LightMode, seed_scene};

    /// Brute force: does any of `n` shadow rays from `sp` to `light` hit any triangle?
    fn brute_blocked(
        accel: &PreparedScene,
        sp: &ShadingPoint,
        light: &Triangle,
        r: &mut Rng,
        n: usize,
    ) -> bool {
        let o = sp.spawn(sp.n);
        (0..n).any(|_| {
            let [b0, b1, b2] = square_to_triangle(r.uniform(), r.uniform());
            let y = light.point(b1, b2);
            if sp.n.dot(y - sp.p) <= 0.0 {
                return false;
            }
            let err = point_error(&light.v, b0, b1, b2);
            let Some((ray, t_max)) = spawn_ray_to(o, sp.n, y, err, light.n) else {
                return false;
            };
            (0..accel.prims.len() as u32).any(|i| {
                IntersectorKind::Watertight
                    .intersect(accel.bvh.triangle(i), &ray, t_max)
                    .is_some()
            })
        })
    }

    #[test]
    fn fully_lit_never_fires_for_a_shadowed_point() {
        let scene = seed_scene();
        let accel = PreparedScene::new(&scene, LightMode::Area);
        let mut r = Rng::new(3);
        let mut cand = Vec::new();
        let (mut lit, mut shadowed) = (0, 0);
        for _ in 0..4000 {
            // Random points on random surfaces, including grazing spots near walls and the
            // hexahedron's faces.
            let prim =
                (r.uniform() * scene.triangles.len() as f32) as u32 % scene.triangles.len() as u32;
            let tri = *accel.bvh.triangle(prim);
            let [_, b1, b2] = square_to_triangle(r.uniform(), r.uniform());
            let sp = ShadingPoint::on(&tri, b1, b2, -tri.n);
            for lt in &accel.lights.area_tris {
                if lt.tri.n.dot(sp.p - lt.tri.v[0]) <= 0.0 {
                    continue;
                }
                let occ = &accel.area_occluders[lt.light as usize];
                let class = classify(&accel.bvh, occ, &sp, prim, &lt.tri, &mut cand);
                let blocked = brute_blocked(&accel, &sp, &lt.tri, &mut r, 64);
                if class == ShadowClass::Lit {
                    lit += 1;
                    assert!(
                        !blocked,
                        "classified lit but a shadow ray is blocked at {:?}",
                        sp.p
                    );
                }
                if blocked {
                    shadowed += 1;
                }
                if class == ShadowClass::Umbra {
                    // No ray may get through.
                    let o = sp.spawn(sp.n);
                    for _ in 0..16 {
                        let [_, b1, b2] = square_to_triangle(r.uniform(), r.uniform());
                        let y = lt.tri.point(b1, b2);
                        let ray = Ray::new(o, y - o);
                        assert!(
                            accel.bvh.any_hit::<crate::geometry::WatertightIntersector>(
                                &ray,
                                SHADOW_T_MAX
                            )
                        );
                    }
                }
            }
        }
        assert!(
            lit > 1000 && shadowed > 50,
            "lit {lit} shadowed {shadowed}: the test must exercise both"
        );
    }

    #[test]
    fn volume_traversal_finds_what_testing_every_occluder_finds() {
        // The BVH node test (four boxes vs the f32 shadow volume) may only prune subtrees
        // without candidates: the candidates equal those of the triangle tests over every
        // occluder, for light triangles and the light's polygon, on the many-occluder grid scene
        // and on random points and normals (grazing ones included).
        let scene = crate::scene::procedural::grid();
        let accel = PreparedScene::new(&scene, LightMode::Area);
        let mut r = Rng::new(11);
        let (mut cand, mut nonempty) = (Vec::new(), 0);
        for k in 0..3000 {
            let p = accel.to_local(glam::DVec3::new(
                (r.uniform() as f64 - 0.5) * 3.8,
                r.uniform() as f64 * 0.8,
                (r.uniform() as f64 - 0.5) * 5.8,
            ));
            let up = if k % 3 == 0 {
                Vec3::Y
            } else {
                Vec3::new(r.uniform() - 0.5, 0.05 * r.uniform(), r.uniform() - 0.5)
            };
            let sp = ShadingPoint {
                p,
                err: Vec3::splat(1e-6),
                n: up.normalize(),
            };
            for lt in &accel.lights.area_tris {
                let occ = &accel.area_occluders[lt.light as usize];
                let poly = accel.area_polygons[lt.light as usize].as_ref().unwrap();
                for (verts, ln) in [(&lt.tri.v[..], lt.tri.n), (&poly.verts[..], poly.n)] {
                    let outline = Outline::new(verts);
                    gather(
                        &accel.bvh,
                        occ,
                        &sp,
                        u32::MAX,
                        &outline,
                        ln,
                        usize::MAX,
                        &mut cand,
                    );
                    let fv = FastVolume::new(&sp, &outline, ln);
                    let sv = ShadowVolume::polygon(&sp, u32::MAX, verts, ln);
                    let mut brute: Vec<u32> = occ
                        .prims(&accel.bvh)
                        .filter(|&c| {
                            let tri = accel.bvh.triangle(c);
                            fv.may_block(tri) && sv.may_block(c, tri)
                        })
                        .collect();
                    cand.sort_unstable();
                    brute.sort_unstable();
                    assert_eq!(cand, brute, "point {p:?} normal {:?}", sp.n);
                    nonempty += (!cand.is_empty()) as usize;
                }
            }
        }
        assert!(nonempty > 2000, "only {nonempty} volumes held occluders");
    }

    /// The seed scene moved `offset` away from the camera, so that local coordinates are large.
    fn far_seed(offset: glam::DVec3) -> crate::scene::Scene {
        let mut scene = seed_scene();
        for t in &mut scene.triangles {
            t.v = t.v.map(|v| v + offset);
        }
        for l in &mut scene.area_lights {
            for t in &mut l.triangles {
                *t = t.map(|v| v + offset);
            }
        }
        scene
    }

    /// Random points on random surfaces of `accel`'s scene (grazing spots next to the
    /// hexahedron's faces included), with the scene index of their triangle.
    fn surface_points(accel: &PreparedScene, r: &mut Rng, n: usize) -> Vec<(u32, ShadingPoint)> {
        let surfaces = accel
            .prims
            .iter()
            .filter(|p| matches!(p, crate::prepared::Prim::Surface(_)))
            .count() as u32;
        (0..n)
            .map(|_| {
                let prim = (r.uniform() * surfaces as f32) as u32 % surfaces;
                let tri = *accel.bvh.triangle(prim);
                let [_, b1, b2] = square_to_triangle(r.uniform(), r.uniform());
                (prim, ShadingPoint::on(&tri, b1, b2, -tri.n))
            })
            .collect()
    }

    /// The polygon path (one classification for the light's polygon, its candidates for every
    /// triangle in penumbra) against brute-force shadow rays: never lit where a ray is blocked,
    /// never umbra where one gets through, and in penumbra with every triangle that blocks a
    /// ray among its candidates; on the seed scene and on it 1e5 from the origin. Per-triangle
    /// [`classify`] runs alongside so that the tally shows both agreeing on every class.
    #[test]
    fn polygon_classification_is_conservative() {
        for (offset, npts) in [
            (glam::DVec3::ZERO, 6000),
            (glam::DVec3::new(1e5, -3e4, 7e4), 3000),
        ] {
            let scene = far_seed(offset);
            let accel = PreparedScene::new(&scene, LightMode::Area);
            let poly = accel.area_polygons[0]
                .as_ref()
                .expect("the seed light is a square");
            assert_eq!(poly.verts.len(), 4);
            let occ = &accel.area_occluders[0];
            let mut r = Rng::new(5);
            let (mut pc, mut c1) = (Vec::new(), Vec::new());
            let mut tally = [[0usize; 3]; 3];
            for (prim, sp) in surface_points(&accel, &mut r, npts) {
                let pclass = classify_polygon(&accel.bvh, occ, &sp, prim, poly, &mut pc);
                for lt in &accel.lights.area_tris {
                    if lt.tri.n.dot(sp.p - lt.tri.v[0]) <= 0.0
                        || lt.tri.v.iter().all(|v| sp.n.dot(*v - sp.p) <= 0.0)
                    {
                        continue;
                    }
                    let per_tri = classify(&accel.bvh, occ, &sp, prim, &lt.tri, &mut c1);
                    let class = pclass;
                    if class == ShadowClass::Penumbra {
                        // Whatever blocks a segment to this triangle is among the polygon's
                        // candidates (brute force against every triangle of the scene).
                        let o = sp.spawn(sp.n);
                        for _ in 0..8 {
                            let [b0, b1, b2] = square_to_triangle(r.uniform(), r.uniform());
                            let y = lt.tri.point(b1, b2);
                            let err = point_error(&lt.tri.v, b0, b1, b2);
                            let Some((ray, t_max)) = spawn_ray_to(o, sp.n, y, err, lt.tri.n) else {
                                continue;
                            };
                            let hits = |i: u32| {
                                IntersectorKind::Watertight
                                    .intersect(accel.bvh.triangle(i), &ray, t_max)
                                    .is_some()
                            };
                            let by_scene = (0..accel.prims.len() as u32).any(hits);
                            let by_candidates = pc.iter().any(|&c| hits(c));
                            assert_eq!(by_candidates, by_scene, "at {:?}: {pc:?}", sp.p);
                        }
                    }
                    tally[per_tri as usize][class as usize] += 1;
                    if class == ShadowClass::Lit {
                        assert!(
                            !brute_blocked(&accel, &sp, &lt.tri, &mut r, 48),
                            "lit but a shadow ray is blocked at {:?} (offset {offset})",
                            sp.p
                        );
                    }
                    if class == ShadowClass::Umbra {
                        assert!(
                            brute_all_blocked(&accel, &sp, &lt.tri, &mut r, 16),
                            "umbra but a shadow ray gets through at {:?}",
                            sp.p
                        );
                    }
                }
            }
            // Exercise every class (rows: per triangle, columns: polygon path).
            assert!(
                tally[0][0] > 1000 && tally[1][1] > 20 && tally[2][2] > 5,
                "offset {offset}: {tally:?}"
            );
        }
    }

    /// Brute force: are all of `n` shadow rays from `sp` to `light` blocked?
    fn brute_all_blocked(
        accel: &PreparedScene,
        sp: &ShadingPoint,
        light: &Triangle,
        r: &mut Rng,
        n: usize,
    ) -> bool {
        let o = sp.spawn(sp.n);
        (0..n).all(|_| {
            let [_, b1, b2] = square_to_triangle(r.uniform(), r.uniform());
            let y = light.point(b1, b2);
            let ray = Ray::new(o, y - o);
            accel
                .bvh
                .any_hit::<crate::geometry::WatertightIntersector>(&ray, SHADOW_T_MAX)
        })
    }
}
