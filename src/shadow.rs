//! Shadow classification of a shading point against one light triangle (the "shadow volume" of
//! the point and the light, i.e. their convex hull, a tetrahedron): the BVH gathers the triangles
//! whose boxes meet the hull's box, and exact plane tests discard those that cannot block any
//! segment from the point to the light. No candidate left means the point is fully lit (no shadow
//! ray is needed); one candidate covering the whole light from the point means umbra.

use crate::accel::{Accel, Occluders};
use crate::geometry::{Triangle, gamma};
use crate::integrator::ShadingPoint;
use glam::{DVec3, Vec3};

/// What a light triangle looks like from a shading point.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ShadowClass {
    /// Nothing can block it: every shadow ray would reach the light.
    Lit,
    /// Some triangles may block part of it (they are in the candidate list).
    Penumbra,
    /// It is wholly hidden behind one triangle.
    Umbra,
}

/// The shadow volume of a shading point and a light triangle: their convex hull (a tetrahedron),
/// tested in f64 with margins that follow f32 rounding, so that it is conservative.
#[derive(Clone, Debug)]
pub struct ShadowVolume {
    p: DVec3,
    n: DVec3,
    tangent_tol: f64,
    ln: DVec3,
    light_d: f64,
    light_tol: f64,
    sides: [(DVec3, f64); 3],
    side_tol: f64,
    self_prim: u32,
    min: Vec3,
    max: Vec3,
}

impl ShadowVolume {
    /// The volume between `sp` (on scene triangle `self_prim`) and `light`.
    pub fn new(sp: &ShadingPoint, self_prim: u32, light: &Triangle) -> ShadowVolume {
        let p = sp.p.as_dvec3();
        let lv = light.v.map(|v| v.as_dvec3());
        let ln = light.n.as_dvec3();
        // Scale of the coordinates involved, for margins that follow f32 rounding.
        let mag = lv
            .iter()
            .fold(p.abs().max_element(), |m, v| m.max(v.abs().max_element()));
        // Side faces of the tetrahedron (p, v0, v1, v2), with outward normals.
        let centroid = (p + lv[0] + lv[1] + lv[2]) * 0.25;
        let mut sides = [(DVec3::ZERO, 0.0f64); 3];
        for (k, side) in sides.iter_mut().enumerate() {
            let (a, b) = (lv[k], lv[(k + 1) % 3]);
            let m = (a - p).cross(b - p);
            let len = m.length();
            if len == 0.0 {
                continue;
            }
            let m = if m.dot(centroid - p) > 0.0 {
                -m / len
            } else {
                m / len
            };
            *side = (m, m.dot(p));
        }
        let (min, max) = lv.iter().fold((sp.p, sp.p), |(lo, hi), v| {
            (lo.min(v.as_vec3()), hi.max(v.as_vec3()))
        });
        let pad = Vec3::splat((1e-6 * mag) as f32);
        ShadowVolume {
            p,
            n: sp.n.as_dvec3(),
            // The shadow rays start beyond p's error bound and end just in front of the light:
            // triangles within these distances of the two planes cannot be hit.
            tangent_tol: sp.n.abs().dot(sp.err) as f64,
            ln,
            light_d: ln.dot(lv[0]),
            light_tol: gamma(8) as f64 * mag,
            sides,
            // The side faces only cull; a generous margin keeps them conservative.
            side_tol: 1e-5 * mag,
            self_prim,
            min: min - pad,
            max: max + pad,
        }
    }

    /// A box around the volume.
    pub fn bounds(&self) -> (Vec3, Vec3) {
        (self.min, self.max)
    }

    /// Whether the box `[lo, hi]` may hold part of the volume (false only when it is wholly
    /// outside the volume's box, below the tangent plane, behind the light's plane or outside
    /// a side face, with the same margins as [`ShadowVolume::may_block`]): the BVH node test.
    #[inline]
    pub fn may_touch_box(&self, lo: Vec3, hi: Vec3) -> bool {
        if lo.cmpgt(self.max).any() || hi.cmplt(self.min).any() {
            return false;
        }
        let c = ((lo + hi) * 0.5).as_dvec3();
        let e = ((hi - lo) * 0.5).as_dvec3();
        // The box's extreme values of m.x are m.c +- |m|.e.
        if self.n.dot(c - self.p) + self.n.abs().dot(e) <= self.tangent_tol {
            return false;
        }
        if self.ln.dot(c) + self.ln.abs().dot(e) - self.light_d <= self.light_tol {
            return false;
        }
        !self
            .sides
            .iter()
            .any(|(m, d)| *m != DVec3::ZERO && m.dot(c) - m.abs().dot(e) - d > self.side_tol)
    }

    /// Whether scene triangle `prim` may block some segment from the point to the light.
    #[inline]
    pub fn may_block(&self, prim: u32, tri: &Triangle) -> bool {
        // Other emitters do block light; the light's own (coplanar) triangles fall to the
        // light-plane test.
        if prim == self.self_prim {
            return false;
        }
        let (lo, hi) = tri.bounds();
        if lo.cmpgt(self.max).any() || hi.cmplt(self.min).any() {
            return false;
        }
        let v = tri.v.map(|v| v.as_dvec3());
        // Wholly on or below the tangent plane at p.
        if v.iter()
            .all(|v| self.n.dot(*v - self.p) <= self.tangent_tol)
        {
            return false;
        }
        // Wholly on or behind the light's plane (the side the shadow segments never reach).
        if v.iter()
            .all(|v| self.ln.dot(*v) - self.light_d <= self.light_tol)
        {
            return false;
        }
        // Wholly outside one side face of the tetrahedron.
        !self
            .sides
            .iter()
            .any(|(m, d)| *m != DVec3::ZERO && v.iter().all(|v| m.dot(*v) - d > self.side_tol))
    }
}

/// Collects into `out` (cleared first) the scene indices of the triangles that may block some
/// segment from `sp` to a point of `light`, skipping `self_prim` (the triangle `sp` lies on).
/// Conservative: a triangle that blocks any such segment is always listed.
pub fn occluder_candidates(
    occ: &Occluders,
    sp: &ShadingPoint,
    self_prim: u32,
    light: &Triangle,
    out: &mut Vec<u32>,
) {
    out.clear();
    // Cheap first: the volume lies in the box of the point and the light (padded as
    // ShadowVolume pads it); no occluder in reach, no volume to build.
    let (lo, hi) = occ.bvh.bounds();
    let (vlo, vhi) = light
        .v
        .iter()
        .fold((sp.p, sp.p), |(a, b), v| (a.min(*v), b.max(*v)));
    let pad = Vec3::splat(1e-5 * vlo.abs().max(vhi.abs()).max_element());
    if lo.cmpgt(vhi + pad).any() || hi.cmplt(vlo - pad).any() {
        return;
    }
    let sv = ShadowVolume::new(sp, self_prim, light);
    occ.bvh.query(
        |lo, hi| sv.may_touch_box(lo, hi),
        |k, tri| sv.may_block(occ.prims[k as usize], tri),
        out,
    );
    // Local occluder indices to scene primitives.
    for c in out.iter_mut() {
        *c = occ.prims[*c as usize];
    }
}

/// Whether `occluder` hides the whole of `light` from `p`: the rays from `p` to the light's three
/// vertices all cross the occluder's interior before the light (the occluder's central projection
/// is convex, so it then covers the whole light triangle).
pub fn covers(p: Vec3, light: &Triangle, occluder: &Triangle) -> bool {
    let p = p.as_dvec3();
    let o = occluder.v.map(|v| v.as_dvec3());
    let e1 = o[1] - o[0];
    let e2 = o[2] - o[0];
    light.v.iter().all(|y| {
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

/// Classifies `light` as seen from `sp`, filling `candidates` with the possible occluders.
pub fn classify(
    accel: &Accel,
    occ: &Occluders,
    sp: &ShadingPoint,
    self_prim: u32,
    light: &Triangle,
    candidates: &mut Vec<u32>,
) -> ShadowClass {
    occluder_candidates(occ, sp, self_prim, light, candidates);
    class_of(accel, sp.p, light, candidates)
}

/// The class given the possible occluders of `light` seen from `p`.
fn class_of(accel: &Accel, p: Vec3, light: &Triangle, candidates: &[u32]) -> ShadowClass {
    if candidates.is_empty() {
        ShadowClass::Lit
    } else if candidates
        .iter()
        .any(|&c| covers(p, light, accel.bvh.triangle(c)))
    {
        ShadowClass::Umbra
    } else {
        ShadowClass::Penumbra
    }
}

/// Irradiance at `p` (unit normal `n`) from a unit-radiance triangle, occlusion ignored, by
/// Lambert's polygon formula after clipping the triangle to the upper half-space of `n`
/// (Baum, Rushmeier & Winget 1989; Arvo 1995). Evaluated in f64.
pub fn unoccluded_irradiance(p: Vec3, n: Vec3, light: &Triangle) -> f64 {
    let p = p.as_dvec3();
    let n = n.as_dvec3();
    let poly = clip_to_half_space(&light.v.map(|v| v.as_dvec3() - p), n);
    lambert(&poly, n)
}

/// [`unoccluded_irradiance`] in f32, for the renderer's hot path (relative error ~1e-6).
#[inline]
pub fn unoccluded_irradiance_f32(p: Vec3, n: Vec3, light: &Triangle) -> f32 {
    let r = light.v.map(|v| v - p);
    let h = r.map(|v| n.dot(v));
    if h.iter().all(|&x| x >= 0.0) {
        return lambert_f32(&r, n);
    }
    let poly = clip_to_half_space(&r.map(|v| v.as_dvec3()), n.as_dvec3());
    lambert(&poly, n.as_dvec3()) as f32
}

#[inline]
fn lambert_f32(poly: &[Vec3; 3], n: Vec3) -> f32 {
    let u = poly.map(|v| v.normalize());
    let mut s = 0.0;
    for i in 0..3 {
        let (a, b) = (u[i], u[(i + 1) % 3]);
        let c = a.cross(b);
        let len = c.length();
        if len > 0.0 {
            s += len.atan2(a.dot(b)) * n.dot(c) / len;
        }
    }
    (0.5 * s).abs()
}

/// Lambert's formula for a polygon given relative to the shading point.
pub fn lambert(poly: &[DVec3], n: DVec3) -> f64 {
    if poly.len() < 3 {
        return 0.0;
    }
    let mut s = 0.0;
    for i in 0..poly.len() {
        let a = poly[i].normalize();
        let b = poly[(i + 1) % poly.len()].normalize();
        let c = a.cross(b);
        let len = c.length();
        if len == 0.0 {
            continue;
        }
        // atan2 is accurate for both tiny and near-pi angles, unlike acos of the dot product.
        let theta = len.atan2(a.dot(b));
        s += theta * n.dot(c / len);
    }
    (0.5 * s).abs()
}

/// Clips a polygon (relative coordinates) to `n . x >= 0` (Sutherland–Hodgman, one plane).
pub fn clip_to_half_space(poly: &[DVec3], n: DVec3) -> Vec<DVec3> {
    let mut out = Vec::with_capacity(poly.len() + 1);
    for i in 0..poly.len() {
        let a = poly[i];
        let b = poly[(i + 1) % poly.len()];
        let (da, db) = (n.dot(a), n.dot(b));
        if da >= 0.0 {
            out.push(a);
        }
        if (da >= 0.0) != (db >= 0.0) {
            let t = da / (da - db);
            out.push(a + (b - a) * t);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{IntersectorKind, Ray, SHADOW_T_MAX, point_error, spawn_ray_to};
    use crate::sampling::{Rng, square_to_triangle};
    use crate::scene::{LightMode, seed_scene};

    /// Brute force: does any of `n` shadow rays from `sp` to `light` hit any triangle?
    fn brute_blocked(
        accel: &Accel,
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
        let accel = Accel::new(&scene, LightMode::Area);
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
                let class = classify(&accel, occ, &sp, prim, &lt.tri, &mut cand);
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
        // The BVH node test (box vs shadow volume) may only prune subtrees without candidates:
        // the candidates equal those of may_block over every occluder, on the many-occluder
        // grid scene and on random points and normals (grazing ones included).
        let text =
            std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/grid.toml"))
                .expect("scenes/grid.toml");
        let scene = crate::scene::parse_scene(&text, "grid.toml").expect("grid scene");
        let accel = Accel::new(&scene, LightMode::Area);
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
                let occ = accel.occluders_for(&lt.tri);
                occluder_candidates(occ, &sp, u32::MAX, &lt.tri, &mut cand);
                let sv = ShadowVolume::new(&sp, u32::MAX, &lt.tri);
                let mut brute: Vec<u32> = occ
                    .prims
                    .iter()
                    .copied()
                    .filter(|&c| sv.may_block(c, accel.bvh.triangle(c)))
                    .collect();
                cand.sort_unstable();
                brute.sort_unstable();
                assert_eq!(cand, brute, "point {p:?} normal {:?}", sp.n);
                nonempty += (!cand.is_empty()) as usize;
            }
        }
        assert!(nonempty > 1000, "only {nonempty} volumes held occluders");
    }

    #[test]
    fn lambert_matches_a_fine_quadrature() {
        let light = Triangle::new(
            Vec3::new(-0.3, 1.0, -0.2),
            Vec3::new(0.5, 1.3, 0.1),
            Vec3::new(0.1, 0.9, 0.7),
        );
        // Two normals: fully above, and tilted so the light straddles the horizon.
        for n in [Vec3::Y, Vec3::new(1.0, 0.35, 0.0).normalize()] {
            let p = Vec3::ZERO;
            let exact = unoccluded_irradiance(p, n, &light);
            // Midpoint rule on a fine subdivision, in f64.
            let m = 800;
            let v = light.v.map(|v| v.as_dvec3());
            let area = 0.5 * (v[1] - v[0]).cross(v[2] - v[0]).length();
            let ln = light.n.as_dvec3();
            let mut s = 0.0;
            let mut count = 0usize;
            for i in 0..m {
                for j in 0..m - i {
                    for (a, b) in [
                        (i as f64 + 1.0 / 3.0, j as f64 + 1.0 / 3.0),
                        (i as f64 + 2.0 / 3.0, j as f64 + 2.0 / 3.0),
                    ] {
                        if a + b > m as f64 {
                            continue;
                        }
                        let y =
                            v[0] + (v[1] - v[0]) * (a / m as f64) + (v[2] - v[0]) * (b / m as f64);
                        let w = y;
                        let d2 = w.length_squared();
                        let cx = (n.as_dvec3().dot(w) / d2.sqrt()).max(0.0);
                        let cy = (-ln.dot(w) / d2.sqrt()).abs();
                        s += cx * cy / d2;
                        count += 1;
                    }
                }
            }
            let quad = s * area / count as f64;
            assert!(
                (exact - quad).abs() / quad < 1e-4,
                "n={n}: lambert {exact} quadrature {quad}"
            );
        }
    }
}
