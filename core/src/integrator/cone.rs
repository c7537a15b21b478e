//! A compact convex area light sampled by the cone of directions its bounding sphere subtends
//! (`lights::sphere`), as pbrt-v4 samples a sphere light: each of the N samples is a direction
//! uniform in solid angle within the cone, and it brings `radiance × cos / pdf` where the
//! light is the first thing it meets. Unbiased for any light inside the sphere; efficient
//! where the light fills its cone, as a convex light that fills its sphere does. Physical model
//! only: the classic model's area average would weigh each direction by `distance² / cos` at
//! the light, unbounded at its silhouette.
//!
//! What a direction meets is decided as cheaply as is exact: where nothing can block the light
//! (the unblocked map), a direction whose line passes through the light's solid core (the ball
//! inside all its face planes) meets it with no search, any other by an any-hit query of the
//! light's own triangles in the scene's BVH (closed and convex, the light is met if and only
//! if it is entered); elsewhere, when no occluder reaches into the sphere, by an any-hit query
//! of the occluders up to the sphere's centre first (a blocker of the light lies before the
//! sphere, so before its centre); else, and under `--naive`, by the direction's first hit in
//! the scene. The directions are made eight at a time in vector lanes.

use super::{Integrator, RayCounts, Scratch, class_bits};
use crate::geometry::ray8::LANES;
use crate::geometry::simd::F8;
use crate::geometry::{Intersector, Ray, ShadingPoint};
use crate::prepared::{ConeLight, Prim};
use crate::sampling::{PointSetKey, UniformCone, cone_one_minus_cos, hash, light_points};
use glam::{Vec2, Vec3};
use std::f32::consts::TAU;

impl Integrator<'_> {
    /// The physical light term of area light `light` (sampled through `cone`) at `sp` on
    /// surface triangle `self_prim` (rays leaving from `up`); None where `up` is not clearly
    /// outside the light's sphere (the light BVH serves it).
    #[allow(clippy::too_many_arguments)]
    pub(super) fn cone_light<I: Intersector>(
        &self,
        sp: &ShadingPoint,
        up: Vec3,
        self_prim: u32,
        bary: Option<(f32, f32)>,
        light: usize,
        cone: &ConeLight,
        key: PointSetKey,
        counts: &mut RayCounts,
        scratch: &mut Scratch,
    ) -> Option<Vec3> {
        let to_c = cone.sphere.centre - up;
        let d2 = to_c.length_squared();
        let r = cone.sphere.radius;
        // (NaN compares false: no cone.)
        if d2.partial_cmp(&((1.01 * r) * (1.01 * r))) != Some(std::cmp::Ordering::Greater) {
            return None;
        }
        let n = self.settings.light_samples as usize;
        // The whole sphere below the horizon: nothing arrives.
        if sp.n.dot(to_c) <= -r {
            counts.shadow_skipped += n as u64;
            return Some(Vec3::ZERO);
        }
        let d = d2.sqrt();
        let axis = to_c / d;
        let omc = cone_one_minus_cos(r, d2);
        let dirs = UniformCone::new(axis, omc);
        let key = PointSetKey {
            stream: hash(&[key.stream, 0x434F, light as u64]),
            ..key
        };
        scratch.noisy = true;
        let Scratch {
            points, classes, ..
        } = scratch;
        points.resize(n, Vec2::ZERO);
        light_points(self.settings.sampler, key, points);
        // Past the sphere's far side no hit can be on the light.
        let t_max = (d + r) * (1.0 + 1e-4);
        let classify = self.settings.classify_shadows;
        let free = classify && self.accel.unblocked(light, self_prim, bary);
        let lights = &self.accel.lights;
        let occ = &self.accel.area_occluders[light];
        // A direction whose line passes within this of the centre meets the light's solid core.
        let inner2 = (cone.inner - 1e-6 * d).max(0.0).powi(2);
        let s = F8::splat;
        let (mut sum, mut lit, mut blocked) = (0.0f32, false, false);
        for chunk in points.chunks(LANES) {
            let ux = F8::from_array(std::array::from_fn(|i| chunk.get(i).map_or(0.0, |u| u.x)));
            let uy = F8::from_array(std::array::from_fn(|i| chunk.get(i).map_or(0.0, |u| u.y)));
            let [wx, wy, wz] = dirs.sample8(ux, uy);
            let cos_x = s(sp.n.x) * wx + s(sp.n.y) * wy + s(sp.n.z) * wz;
            // |to_c x w|^2: the squared distance of each direction's line from the centre.
            let (cx, cy, cz) = (
                s(to_c.y) * wz - s(to_c.z) * wy,
                s(to_c.z) * wx - s(to_c.x) * wz,
                s(to_c.x) * wy - s(to_c.y) * wx,
            );
            let valid = (1u32 << chunk.len()) - 1;
            let above = cos_x.gt(s(0.0)).bits() & valid;
            let core = (cx * cx + cy * cy + cz * cz).lt(s(inner2)).bits();
            counts.shadow_skipped += (chunk.len() as u32 - above.count_ones()) as u64;
            let (cos_x, wx, wy, wz) = (
                cos_x.to_array(),
                wx.to_array(),
                wy.to_array(),
                wz.to_array(),
            );
            let mut m = above;
            if free {
                // Unblocked: the core's directions meet the light, no search.
                let sure = above & core;
                let mut k = sure;
                while k != 0 {
                    sum += cos_x[k.trailing_zeros() as usize];
                    k &= k - 1;
                }
                lit |= sure != 0;
                counts.shadow_skipped += sure.count_ones() as u64;
                m &= !core;
            }
            while m != 0 {
                let i = m.trailing_zeros() as usize;
                m &= m - 1;
                let ray = Ray::new(up, Vec3::new(wx[i], wy[i], wz[i]));
                let in_core = core >> i & 1 != 0;
                let reaches = if free || (classify && cone.clear) {
                    if !free {
                        counts.shadow += 1;
                    }
                    if !free && occ.any_hit::<I>(&self.accel.bvh, &ray, to_c.dot(ray.d)) {
                        blocked = true;
                        false
                    } else if in_core {
                        true
                    } else {
                        counts.shadow += free as u64;
                        let own = &cone.own;
                        self.accel
                            .bvh
                            .any_hit_filtered::<I>(&ray, t_max, |p| !own.contains(&p))
                    }
                } else {
                    counts.shadow += 1;
                    match self.accel.bvh.closest::<I>(&ray, t_max) {
                        Some(hit) => match self.accel.prims[hit.prim as usize] {
                            Prim::Emitter(k)
                                if lights.area_tris[k as usize].light as usize == light
                                    && lights.area_tris[k as usize].tri.n.dot(ray.d) < 0.0 =>
                            {
                                true
                            }
                            _ => {
                                blocked = true;
                                false
                            }
                        },
                        None => false, // between the light and its sphere
                    }
                };
                if reaches {
                    sum += cos_x[i];
                    lit = true;
                }
            }
        }
        *classes |= match (lit, blocked) {
            (true, true) => class_bits::PENUMBRA,
            (false, true) => class_bits::UMBRA,
            (true, false) => class_bits::LIT,
            (false, false) => 0,
        };
        // The density of each direction is 1 / (2 pi omc).
        Some(lights.areas[light].radiance * (sum * TAU * omc / n as f32))
    }
}
