//! One area-light triangle at a shading point, given its shadow class: the closed form where
//! lit, nothing in umbra, and in penumbra `N` shadow rays toward light samples, tested against
//! the possible occluders (the shared-origin fan, a loop, or the light's occluder BVH).

use super::gi::power_heuristic;
use super::{FAN_CANDIDATES, Integrator, PACKET_CANDIDATES, RayCounts, Scratch, class_bits};
use crate::geometry::{
    Intersector, Ray, SHADOW_T_MAX, ShadingPoint, Triangle, gamma, point_error, spawn_ray_to,
};
use crate::lights::LightTriangle;
use crate::radiometry::{unoccluded_classic_fast, unoccluded_irradiance_f32};
use crate::sampling::{PointSetKey, light_points, square_to_triangle};
use crate::scene::ShadingModel;
use crate::visibility::ShadowClass;
use glam::{Vec2, Vec3};

/// A light sample seen from a shading point.
pub(super) struct LightSample {
    /// Barycentrics on the light triangle.
    pub b: [f32; 3],
    /// The point.
    pub y: Vec3,
    /// Squared distance from the shading point.
    pub dist2: f32,
    /// Cosine at the shading point (may be <= 0: below its horizon).
    pub cos_x: f32,
    /// Cosine at the light (toward the shading point).
    pub cos_y: f32,
}

impl LightSample {
    /// The sample of square point `u` on `tri`, seen from `sp`. Inlined, so that the isolated
    /// penumbra loop still runs in vector lanes.
    #[inline(always)]
    pub(super) fn at(u: Vec2, tri: &Triangle, sp: &ShadingPoint) -> LightSample {
        let b = square_to_triangle(u.x, u.y);
        let y = tri.point(b[1], b[2]);
        let w = y - sp.p;
        let dist2 = w.length_squared();
        let inv_len = dist2.sqrt().recip();
        LightSample {
            b,
            y,
            dist2,
            cos_x: sp.n.dot(w) * inv_len,
            cos_y: -tri.n.dot(w) * inv_len,
        }
    }
}

impl Integrator<'_> {
    /// The light term of area light triangle `lt` at `sp` (`li` numbers its sample stream),
    /// given its class (and, in penumbra, its possible occluders in `scratch.candidates` when
    /// classifying).
    #[allow(clippy::too_many_arguments)]
    pub(super) fn area_triangle<I: Intersector>(
        &self,
        sp: &ShadingPoint,
        up: Vec3,
        lt: &LightTriangle,
        li: usize,
        class: ShadowClass,
        key: PointSetKey,
        counts: &mut RayCounts,
        scratch: &mut Scratch,
    ) -> Vec3 {
        let lights = &self.accel.lights;
        let bvh = &self.accel.bvh;
        let tri = &lt.tri;
        let n = self.settings.light_samples as usize;
        let light = &lights.areas[lt.light as usize];
        scratch.classes |= match class {
            ShadowClass::Lit => class_bits::LIT,
            ShadowClass::Penumbra => class_bits::PENUMBRA,
            ShadowClass::Umbra => class_bits::UMBRA,
        };
        match class {
            ShadowClass::Umbra => {
                counts.shadow_skipped += n as u64;
                return Vec3::ZERO;
            }
            ShadowClass::Lit => {
                // Noise-free: Lambert's formula (physical) or a quadrature of the smooth
                // integrand max(0, n.w) (classic) over the horizon-clipped triangle.
                counts.shadow_skipped += n as u64;
                return match self.shade.model {
                    ShadingModel::Physical => {
                        light.radiance * unoccluded_irradiance_f32(sp.p, sp.n, tri)
                    }
                    ShadingModel::Classic => {
                        self.shade.area_scale(lt, light) * unoccluded_classic_fast(sp, tri)
                    }
                };
            }
            ShadowClass::Penumbra => {}
        }
        scratch.noisy = true;
        // Only samples above the horizon are traced, so every shadow ray leaves on the side
        // of the normal: one origin (`up`) serves them all.
        let o = up;
        let key = PointSetKey {
            stream: key.stream * 1024 + li as u64,
            ..key
        };
        light_points(self.settings.sampler, key, &mut scratch.points);
        // Unclassified (`--naive`) rays test the whole scene, the light included.
        let occluders = &self.accel.area_occluders[lt.light as usize];
        let isolated = occluders.isolated && self.settings.classify_shadows;
        let scratch_mis_pd = scratch.mis.pd;
        if scratch_mis_pd > 0.0 {
            scratch.mis.sampled.push(li as u32);
        }
        let Scratch {
            points,
            candidates,
            segments,
            weights,
            blocked,
            fan,
            ..
        } = scratch;
        // One segment per sample; one that is not traced (below the horizon, or not clearly
        // leaving the surface) gets t_max 0, which nothing blocks, and weight 0.
        let m = points.len();
        weights.resize(m, 0.0);
        let (sx, sy, sz, st) = segments.lanes_mut(m);
        if isolated {
            // Nothing to hit near `y`; only the start must clearly leave `sp`'s plane (as
            // `spawn_ray_to` checks). Branch-free over equal-length slices, so that it runs in
            // vector lanes.
            let physical = self.shade.model == ShadingModel::Physical;
            let (pts, ws) = (&points[..m], &mut weights[..m]);
            let (sx, sy, sz, st) = (&mut sx[..m], &mut sy[..m], &mut sz[..m], &mut st[..m]);
            for j in 0..m {
                let LightSample {
                    y,
                    dist2,
                    cos_x,
                    cos_y,
                    ..
                } = LightSample::at(pts[j], tri, sp);
                let d = y - o;
                let l1 = d.abs().element_sum();
                let ok = (cos_x > 0.0) & (sp.n.dot(d) > gamma(5) * l1);
                (sx[j], sy[j], sz[j]) = (d.x, d.y, d.z);
                st[j] = if ok { SHADOW_T_MAX } else { 0.0 };
                // As `area_integrand`.
                let wt = if physical {
                    cos_x * cos_y / dist2
                } else {
                    cos_x
                };
                ws[j] = if ok { wt } else { 0.0 };
            }
        } else {
            for (j, &u) in points.iter().enumerate() {
                let LightSample {
                    b: [b0, b1, b2],
                    y,
                    dist2,
                    cos_x,
                    cos_y,
                } = LightSample::at(u, tri, sp);
                let err = point_error(&tri.v, b0, b1, b2);
                let seg = (cos_x > 0.0)
                    .then(|| spawn_ray_to(o, sp.n, y, err, tri.n))
                    .flatten();
                let (d, t_max, wt) = match seg {
                    Some((ray, t_max)) => {
                        (ray.d, t_max, self.shade.area_integrand(cos_x, cos_y, dist2))
                    }
                    None => (Vec3::ZERO, 0.0, 0.0),
                };
                (sx[j], sy[j], sz[j], st[j]) = (d.x, d.y, d.z, t_max);
                weights[j] = wt;
            }
        }
        if scratch_mis_pd > 0.0 {
            // Path tracing samples this triangle's emission from the cosine lobe too: each
            // light sample gets its power-heuristic weight against that ([`super::gi`]).
            let pl_scale = n as f32 / lt.area;
            for (j, w) in weights.iter_mut().enumerate() {
                if *w > 0.0 {
                    let s = LightSample::at(points[j], tri, sp);
                    let pl = pl_scale * s.dist2 / s.cos_y;
                    let pb = scratch_mis_pd * s.cos_x * std::f32::consts::FRAC_1_PI;
                    *w *= power_heuristic(pl, pb);
                }
            }
        }
        counts.shadow += segments.t_max.iter().filter(|t| **t > 0.0).count() as u64;
        blocked.clear();
        blocked.resize(segments.len(), false);
        if I::WATERTIGHT && isolated && candidates.len() <= FAN_CANDIDATES {
            // All segments leave `o`: the candidates' edge planes through it, once.
            fan.reset(o);
            for &c in candidates.iter() {
                fan.push(bvh.triangle(c));
            }
            fan.occlude(segments, blocked);
        } else {
            // Many candidates: the light's occluder BVH (a superset, in SIMD packets) beats
            // testing them one by one.
            let use_set = candidates.len() > PACKET_CANDIDATES;
            for (j, b) in blocked.iter_mut().enumerate() {
                let d = Vec3::new(segments.x[j], segments.y[j], segments.z[j]);
                let (ray, t_max) = (Ray::new(o, d), segments.t_max[j]);
                *b = if t_max <= 0.0 {
                    false // not traced
                } else if use_set {
                    occluders.any_hit::<I>(bvh, &ray, t_max)
                } else if self.settings.classify_shadows {
                    // Only the possible occluders can block this segment.
                    let pre = I::prepare(&ray);
                    candidates
                        .iter()
                        .any(|&c| I::intersect(bvh.triangle(c), &ray, &pre, t_max).is_some())
                } else {
                    bvh.any_hit::<I>(&ray, t_max)
                };
            }
        }
        // In sample order, as the estimate always summed.
        let sum = weights
            .iter()
            .zip(blocked.iter())
            .fold(0.0f32, |s, (w, b)| if *b { s } else { s + w });
        self.shade.area_scale(lt, light) * (sum / n as f32)
    }
}
