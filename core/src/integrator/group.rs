//! Area lights sampled through a light BVH ([`crate::lights::LightGroup`]): the light's N
//! shadow samples per shading point are spread over its triangles by the tree's probabilities
//! (area, orientation, distance), each sample a uniform point on the triangle it picked, weighted
//! by 1 / probability, so the estimate is unbiased whatever the tree's bounds.

use super::area::LightSample;
use super::{Integrator, RayCounts, Scratch, class_bits};
use crate::geometry::{Intersector, ShadingPoint, point_error, spawn_ray_to};
use crate::sampling::{PointSetKey, hash, light_points, selection_points};
use crate::scene::ShadingModel;
use glam::{Vec2, Vec3};

/// What the shadow rays of a group's samples are tested against.
#[derive(Clone, Copy)]
pub(super) enum Visibility {
    /// Nothing can block the light from this point: no ray.
    Free,
    /// Each sample's light decides: no ray where its unblocked map says so, else its occluder
    /// set (or, unclassified, the whole scene).
    PerLight,
}

impl Integrator<'_> {
    /// The light term of group `g` at `sp`, shadow rays leaving from `up`.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn light_group<I: Intersector>(
        &self,
        sp: &ShadingPoint,
        up: Vec3,
        self_prim: u32,
        bary: Option<(f32, f32)>,
        g: usize,
        vis: Visibility,
        key: PointSetKey,
        counts: &mut RayCounts,
        scratch: &mut Scratch,
    ) -> Vec3 {
        let lights = &self.accel.lights;
        let group = &lights.groups[g];
        let n = self.settings.light_samples as usize;
        let physical = self.shade.model == ShadingModel::Physical;
        // Streams of their own: per-triangle streams are `stream * 1024 + triangle`.
        let key = PointSetKey {
            stream: hash(&[key.stream, 0x4C47, g as u64]),
            ..key
        };
        // Every light-BVH estimate is a sampled one, occluded or not.
        scratch.noisy = true;
        let Scratch {
            points,
            weights: select,
            classes,
            cut,
            ..
        } = scratch;
        points.resize(n, Vec2::ZERO);
        select.resize(n, 0.0);
        light_points(self.settings.sampler, key, points);
        selection_points(self.settings.sampler, key, select);
        *classes |= match vis {
            Visibility::Free => class_bits::LIT,
            _ => class_bits::PENUMBRA,
        };
        let bvh = &self.accel.bvh;
        let classify = self.settings.classify_shadows;
        let mut total = Vec3::ZERO;
        // The clusters are weighed once for all N samples.
        if group.tree.weigh(sp.p, sp.n, physical, cut) <= 0.0 {
            counts.shadow_skipped += n as u64;
            return Vec3::ZERO;
        }
        for (u, &s) in points.iter().zip(select.iter()) {
            let Some((li, pmf)) = group.tree.pick(cut, s, physical) else {
                counts.shadow_skipped += 1;
                continue;
            };
            let lt = &lights.area_tris[li as usize];
            let LightSample {
                b: [b0, b1, b2],
                y,
                dist2,
                cos_x,
                cos_y,
            } = LightSample::at(*u, &lt.tri, sp);
            // Below the horizon, or behind the emitting side: nothing arrives.
            if cos_x <= 0.0 || cos_y <= 0.0 {
                counts.shadow_skipped += 1;
                continue;
            }
            let light = lt.light as usize;
            let trace = match vis {
                Visibility::Free => false,
                Visibility::PerLight => !(classify && self.accel.unblocked(light, self_prim, bary)),
            };
            let blocked = if trace {
                let err = point_error(&lt.tri.v, b0, b1, b2);
                let Some((ray, t_max)) = spawn_ray_to(up, sp.n, y, err, lt.tri.n) else {
                    counts.shadow_skipped += 1;
                    continue;
                };
                counts.shadow += 1;
                if classify {
                    self.accel.area_occluders[light].any_hit::<I>(bvh, &ray, t_max)
                } else {
                    bvh.any_hit::<I>(&ray, t_max)
                }
            } else {
                counts.shadow_skipped += 1;
                false
            };
            if !blocked {
                let f = self.shade.area_integrand(cos_x, cos_y, dist2);
                total += self.shade.area_scale(lt, &lights.areas[light]) * (f / pmf);
            }
        }
        total / n as f32
    }
}
