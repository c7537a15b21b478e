//! Paths traced together: the next rays of up to eight live paths as one packet, and where
//! only point lights shine, their hits shaded together in vector lanes.

use super::path::Path;
use super::{Integrator, RayCounts, Scratch, class_bits};
use crate::bvh::Hit;
use crate::geometry::lanes::{dot, reflect};
use crate::geometry::ray8::LANES;
use crate::geometry::simd::{F8, M8};
use crate::geometry::{Intersector, Ray, offset_ray_origin_lanes, shading_frame};
use crate::prepared::Prim;
use glam::Vec3;

/// Up to this many paths trace their next rays one by one instead of as a packet.
pub(super) const PACKET_MIN: usize = 3;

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
        if self.settings.gi == super::GiMode::Path {
            // One bounce a round for all paths (the GI paths' own packets).
            return self.trace_gi::<I>(paths, counts, scratch);
        }
        let bvh = &self.accel.bvh;
        let mut live = std::mem::take(&mut scratch.live);
        live.clear();
        live.extend((0..paths.len() as u32).filter(|&i| !paths[i as usize].done));
        let mut rays = [Ray::new(Vec3::ZERO, Vec3::ONE); LANES];
        // Shading in vector lanes covers scenes lit by point lights only, and no per-path
        // extras (signatures, roulette, deep records; shadow classification on).
        let lanes_ok = self.accel.lights.area_tris.is_empty()
            && self.settings.classify_shadows
            && self.settings.signatures.is_none()
            && !self.settings.russian_roulette
            && self.settings.gi == super::GiMode::Off
            && scratch.record.is_none();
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
        // What `ShadingPoint::on` and `spawn(n)` compute, in lanes (the same kernels).
        let (p, err, n) = shading_frame(&[v0, v1, v2], &tn, &d, b1, b2);
        let up = offset_ray_origin_lanes(&p, &err, &n, &n);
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
            let term = self
                .shade
                .point_term_lanes(l, cos_raw / dist2.sqrt(), dist2);
            let sel = M8::from_bits(on);
            total = std::array::from_fn(|a| sel.select(total[a] + term[a], total[a]));
            lit |= on;
            counts.shadow_skipped += on.count_ones() as u64;
        }
        // `ShadeParams::local` and the mirror direction, the kernels `step` uses.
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
        let local = self.shade.local_lanes(&alb, ks_lanes, &total);
        let r = reflect(&d, &n);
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
