//! Paths traced together: the next rays of up to eight live paths as one packet, and where
//! only point lights shine, their hits shaded together in vector lanes.

use super::path::Path;
use super::{Integrator, RayCounts, Scratch, class_bits};
use crate::bvh::Hit;
use crate::geometry::ray8::LANES;
use crate::geometry::simd::{F8, M8};
use crate::geometry::{Intersector, Ray, gamma};
use crate::prepared::Prim;
use crate::scene::ShadingModel;
use glam::Vec3;

/// Up to this many paths trace their next rays one by one instead of as a packet.
const PACKET_MIN: usize = 3;

impl Integrator<'_> {
    /// Traces every path of `paths` to its end ([`Integrator::radiance`] for each), the next
    /// rays of up to eight paths at a time as one packet: paths from neighbouring pixels or of
    /// one pixel trace coherent rays (camera rays, then mirror rays off the same plane), which
    /// a packet traverses in about half the time. Each path's result is the one
    /// [`Integrator::radiance`] gives it (up to which of two triangles a ray meets exactly at
    /// their shared edge).
    pub fn radiance_packets<I: Intersector>(
        &self,
        paths: &mut [Path],
        counts: &mut RayCounts,
        scratch: &mut Scratch,
    ) {
        let bvh = &self.accel.bvh;
        let mut live = std::mem::take(&mut scratch.live);
        live.clear();
        live.extend((0..paths.len() as u32).filter(|&i| !paths[i as usize].done));
        let mut rays = [Ray::new(Vec3::ZERO, Vec3::ONE); LANES];
        // Shading in vector lanes covers scenes lit by point lights only, and no per-path
        // extras (signatures, roulette; shadow classification on).
        let lanes_ok = self.accel.lights.area_tris.is_empty()
            && self.settings.classify_shadows
            && !self.settings.signatures
            && !self.settings.russian_roulette;
        while !live.is_empty() {
            for group in live.chunks(LANES) {
                if group.len() < PACKET_MIN {
                    for &i in group {
                        let p = &mut paths[i as usize];
                        let hit = bvh.closest::<I>(&p.ray, f32::INFINITY);
                        self.step::<I>(p, hit, counts, scratch);
                    }
                    continue;
                }
                for (r, &i) in rays.iter_mut().zip(group) {
                    *r = paths[i as usize].ray;
                }
                let hits = bvh.closest8::<I>(&rays[..group.len()], f32::INFINITY);
                if lanes_ok {
                    self.step8::<I>(paths, group, &hits, counts, scratch);
                } else {
                    for (&i, hit) in group.iter().zip(hits) {
                        self.step::<I>(&mut paths[i as usize], hit, counts, scratch);
                    }
                }
            }
            live.retain(|&i| !paths[i as usize].done);
        }
        scratch.live = live;
    }

    /// [`Self::step`] for the paths `group` of `paths` and their hits, in vector lanes across
    /// the paths (the caller checked that only point lights shine, without signatures or
    /// roulette). A path whose hit is a light or nothing, or whose point needs a shadow ray,
    /// takes [`Self::step`]; the others get, lane by lane and operation by operation, what
    /// [`Self::step`] computes.
    fn step8<I: Intersector>(
        &self,
        paths: &mut [Path],
        group: &[u32],
        hits: &[Option<Hit>; LANES],
        counts: &mut RayCounts,
        scratch: &mut Scratch,
    ) {
        let bvh = &self.accel.bvh;
        let mut simple = 0u32;
        let mut v = [[[0.0f32; LANES]; 3]; 3];
        let mut tn = [[0.0f32; LANES]; 3];
        let mut d = [[0.0f32; LANES]; 3];
        let (mut b1, mut b2) = ([0.0f32; LANES], [0.0f32; LANES]);
        let mut mats = [0u32; LANES];
        for (l, (&i, hit)) in group.iter().zip(hits).enumerate() {
            let Some(h) = hit else { continue };
            let Prim::Surface(m) = self.accel.prims[h.prim as usize] else {
                continue;
            };
            let tri = bvh.triangle(h.prim);
            for (vj, tv) in v.iter_mut().zip(tri.v) {
                for (va, x) in vj.iter_mut().zip(tv.to_array()) {
                    va[l] = x;
                }
            }
            let ray = &paths[i as usize].ray;
            for a in 0..3 {
                tn[a][l] = tri.n[a];
                d[a][l] = ray.d[a];
            }
            (b1[l], b2[l]) = (h.tri.b1, h.tri.b2);
            mats[l] = m;
            simple |= 1 << l;
        }
        let f = F8::from_array;
        let [v0, v1, v2] = v.map(|x| x.map(f));
        let (d, tn, b1, b2) = (d.map(f), tn.map(f), f(b1), f(b2));
        let zero = F8::splat(0.0);
        let dot = |a: &[F8; 3], b: &[F8; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
        // `ShadingPoint::on`: the normal against the ray, the point and its error bound.
        let b0 = F8::splat(1.0) - b1 - b2;
        let flip = dot(&tn, &d).gt(zero);
        let n = tn.map(|x| flip.select(-x, x));
        let p: [F8; 3] = std::array::from_fn(|a| v0[a] * b0 + v1[a] * b1 + v2[a] * b2);
        let g7 = F8::splat(gamma(7));
        let err: [F8; 3] = std::array::from_fn(|a| {
            ((v0[a] * b0).abs() + (v1[a] * b1).abs() + (v2[a] * b2).abs()) * g7
        });
        // `spawn(n)`: pushed along n by the bound (toward n itself, so never flipped), then
        // rounded one float further along the offset (`round_away`).
        let off_d = dot(&n.map(F8::abs), &err);
        let offset = n.map(|x| x * off_d);
        let up: [F8; 3] = std::array::from_fn(|a| (p[a] + offset[a]).next_along(offset[a]));
        // Point lights: the cosine, distance and term, where the light is above the horizon.
        let mut total = [zero; 3];
        let mut lit = 0u32;
        for (li, l) in self.accel.lights.points.iter().enumerate() {
            let lp = l.p.to_array().map(F8::splat);
            let w: [F8; 3] = std::array::from_fn(|a| lp[a] - p[a]);
            let cos_raw = dot(&n, &w);
            let dist2 = dot(&w, &w);
            let above = (!cos_raw.le(zero)).bits() & simple;
            // Each lane above the horizon must be free of shadow rays; else the scalar path.
            let mut m = above;
            while m != 0 {
                let l = m.trailing_zeros() as usize;
                m &= m - 1;
                let free = hits[l].as_ref().is_some_and(|h| {
                    self.accel
                        .point_unblocked(li, h.prim, Some((h.tri.b1, h.tri.b2)))
                });
                if !free {
                    simple &= !(1 << l);
                }
            }
            let on = above & simple;
            let cos = cos_raw / dist2.sqrt();
            let c = match self.shade.model {
                ShadingModel::Classic => l.color,
                ShadingModel::Physical => l.intensity,
            };
            let term: [F8; 3] = match self.shade.model {
                ShadingModel::Classic => std::array::from_fn(|a| F8::splat(c[a]) * cos),
                ShadingModel::Physical => {
                    let s = cos / dist2;
                    std::array::from_fn(|a| F8::splat(c[a]) * s)
                }
            };
            let sel = M8::from_bits(on);
            total = std::array::from_fn(|a| sel.select(total[a] + term[a], total[a]));
            lit |= on;
            counts.shadow_skipped += on.count_ones() as u64;
        }
        // `ShadeParams::local` and the mirror direction.
        let mut alb = [[0.0f32; LANES]; 3];
        let mut ks = [0.0f32; LANES];
        for l in 0..LANES {
            if simple >> l & 1 != 0 {
                let m = &self.shade.materials[mats[l] as usize];
                for (al, x) in alb.iter_mut().zip(m.albedo.to_array()) {
                    al[l] = x;
                }
                ks[l] = m.ks;
            }
        }
        let (alb, ks_lanes) = (alb.map(f), f(ks));
        let amb = F8::splat(self.shade.ambient);
        let local: [F8; 3] = match self.shade.model {
            ShadingModel::Classic => std::array::from_fn(|a| alb[a] * (amb + total[a])),
            ShadingModel::Physical => {
                let s = (F8::splat(1.0) - ks_lanes) * F8::splat(std::f32::consts::FRAC_1_PI);
                std::array::from_fn(|a| s * alb[a] * total[a] + alb[a] * amb)
            }
        };
        let dn2 = F8::splat(2.0) * dot(&d, &n);
        let r: [F8; 3] = std::array::from_fn(|a| d[a] - dn2 * n[a]);
        let arr = |x: &[F8; 3]| x.map(F8::to_array);
        let (up, local, r) = (arr(&up), arr(&local), arr(&r));
        for (l, (&i, hit)) in group.iter().zip(hits).enumerate() {
            let path = &mut paths[i as usize];
            if simple >> l & 1 == 0 {
                self.step::<I>(path, *hit, counts, scratch);
                continue;
            }
            let lane = |x: &[[f32; LANES]; 3]| Vec3::new(x[0][l], x[1][l], x[2][l]);
            if path.depth == 0 {
                path.primary_class = if lit >> l & 1 != 0 {
                    class_bits::LIT
                } else {
                    0
                };
            }
            path.radiance += path.weight * lane(&local);
            if ks[l] <= 0.0 || path.depth == self.settings.max_depth {
                path.end();
                continue;
            }
            path.weight *= ks[l];
            path.ray = Ray::new(lane(&up), lane(&r));
            path.depth += 1;
            counts.reflection += 1;
        }
    }
}
