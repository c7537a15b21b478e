//! Radiance along one camera ray: closest hit, direct light from every light that is on (with
//! shadow rays), mirror reflections weighted by `ks` up to the maximum depth. A camera path is
//! advanced one hit at a time ([`Path`]), so that many paths trace their rays as packets.

use crate::accel::{Accel, LightPolygon, MAX_POLYGON, Prim};
use crate::bvh::Hit;
use crate::exact::{ExactScratch, LightIntegrator};
use crate::geometry::fan::{Fan, Segments};
use crate::geometry::ray8::LANES;
use crate::geometry::simd::{F8, M8};
use crate::geometry::{
    Intersector, Ray, SHADOW_T_MAX, Triangle, gamma, offset_ray_origin, point_error, spawn_ray_to,
};
use crate::lights::AreaLight;
use crate::sampling::{PointSetKey, hash, light_points, square_to_triangle};
use crate::scene::{SamplerKind, ShadingModel};
use crate::shading::ShadeParams;
use crate::shadow::{self, ShadowClass};
use glam::{Vec2, Vec3};

/// Sampling settings of the integrator.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SampleSettings {
    /// Shadow samples per light triangle.
    pub light_samples: u32,
    /// Light sample placement.
    pub sampler: SamplerKind,
    /// Maximum number of reflections.
    pub max_depth: u32,
    /// Classify each light triangle per shading point (lit / penumbra / umbra) and trace shadow
    /// rays only in the penumbra, against the possible occluders only.
    pub classify_shadows: bool,
    /// Area lights by shadow rays or exactly ([`crate::exact`]).
    pub light_integrator: LightIntegrator,
    /// Russian roulette on low-weight mirror paths (see [`RR_WEIGHT`]).
    pub russian_roulette: bool,
    /// Compute each path's surface signature ([`Path::surfaces`]); only adaptive sampling
    /// reads it, so other renders skip the hashing (then every signature is 1).
    pub signatures: bool,
}

/// Russian roulette threshold (opt-in, [`SampleSettings::russian_roulette`]): a mirror path whose
/// weight (product of the `ks` so far) falls below this continues with probability
/// `weight / RR_WEIGHT` and, if it does, with its weight raised to `RR_WEIGHT`, so the expected
/// contribution is unchanged (unbiased). It is not the default: mirror paths carry no noise of
/// their own, and roulette turns a dim reflection of a bright light into fireflies (measured on
/// the seed scene, physical, 1 sample through each pixel centre: 12 % relative RMSE against the
/// same render without it; 0.13 % with 16 samples in the classic model, for 45 % fewer
/// reflection rays).
pub const RR_WEIGHT: f32 = 0.01;

/// Rays traced, by kind.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RayCounts {
    /// Camera rays.
    pub primary: u64,
    /// Shadow (any-hit) rays.
    pub shadow: u64,
    /// Mirror reflection rays.
    pub reflection: u64,
    /// Shadow rays not traced because the point was classified fully lit or in umbra.
    pub shadow_skipped: u64,
    /// Reflection rays not traced because Russian roulette ended the path.
    pub reflection_skipped: u64,
    /// Pixel samples not taken because adaptive supersampling had stopped the pixel.
    pub samples_skipped: u64,
}

impl RayCounts {
    /// All rays.
    pub fn total(&self) -> u64 {
        self.primary + self.shadow + self.reflection
    }
    /// Adds another count.
    pub fn add(&mut self, o: &RayCounts) {
        self.primary += o.primary;
        self.shadow += o.shadow;
        self.reflection += o.reflection;
        self.shadow_skipped += o.shadow_skipped;
        self.reflection_skipped += o.reflection_skipped;
        self.samples_skipped += o.samples_skipped;
    }
}

/// A shading point: position with its rounding-error bound and the normal facing the ray.
#[derive(Clone, Copy, Debug)]
pub struct ShadingPoint {
    /// Position.
    pub p: Vec3,
    /// Error bound of `p`.
    pub err: Vec3,
    /// Unit geometric normal, flipped to face the incoming ray.
    pub n: Vec3,
}

impl ShadingPoint {
    /// The point of `tri` at barycentrics `(b1, b2)`, its normal facing against `d`.
    #[inline(always)]
    pub fn on(tri: &Triangle, b1: f32, b2: f32, d: Vec3) -> ShadingPoint {
        let b0 = 1.0 - b1 - b2;
        let n = if tri.n.dot(d) > 0.0 { -tri.n } else { tri.n };
        ShadingPoint {
            p: tri.point(b1, b2),
            err: point_error(&tri.v, b0, b1, b2),
            n,
        }
    }
    /// Origin for a ray leaving toward `w`.
    // Inlined: called right after `on`, whose scalar stores its wide loads would stall on.
    #[inline(always)]
    pub fn spawn(&self, w: Vec3) -> Vec3 {
        offset_ray_origin(self.p, self.err, self.n, w)
    }
}

/// Above this many occluder candidates, penumbra shadow rays go through the light's occluder BVH
/// instead of a loop over the candidates.
const PACKET_CANDIDATES: usize = 4;

/// Up to this many occluder candidates, penumbra shadow rays (which share their origin) go to
/// the [`Fan`]: three dot products per candidate and ray, in vector lanes across the rays.
const FAN_CANDIDATES: usize = 64;

/// Path weights from which the surfaces met count in [`Scratch::surfaces`]: the first hit and
/// mirror images that still contribute at least 4 % of it.
pub const SURFACE_WEIGHT: f32 = 0.04;

/// Folds surface `key` into a path signature.
#[inline]
fn fold_surface(sig: u64, key: u64) -> u64 {
    (sig ^ key)
        .wrapping_mul(0x9E37_79B9_7F4A_7C15)
        .rotate_left(29)
}

/// A key per surface: coplanar triangles of one material (the two halves of a wall) share it.
#[inline]
fn surface_key(tri: &Triangle, id: u64) -> u64 {
    let n = tri.n + Vec3::ZERO; // -0.0 as 0.0
    (id << 48)
        ^ (n.x.to_bits() as u64)
        ^ ((n.y.to_bits() as u64) << 13)
        ^ ((n.z.to_bits() as u64) << 26)
        ^ (((tri.plane_d + 0.0).to_bits() as u64) << 31)
}

/// Traces radiance for one scene, shading parameters and sampling settings.
pub struct Integrator<'a> {
    /// Geometry and lights.
    pub accel: &'a Accel,
    /// Materials, ambient, model.
    pub shade: &'a ShadeParams,
    /// Sample counts and placement.
    pub settings: SampleSettings,
}

/// Bits of [`Scratch::primary_class`]: what the lights looked like from the camera ray's first
/// hit. A point light counts as lit or umbra by its shadow ray; an area light triangle by its
/// classification (unclassified, e.g. `--naive`, counts as penumbra).
pub mod class_bits {
    /// Some light fully visible.
    pub const LIT: u8 = 1;
    /// Some light partly hidden (or not classified).
    pub const PENUMBRA: u8 = 2;
    /// Some light wholly hidden.
    pub const UMBRA: u8 = 4;
}

/// Reusable per-thread buffers.
#[derive(Default)]
pub struct Scratch {
    /// After [`Integrator::radiance`]: the [`class_bits`] of the first hit (0: no light
    /// reaches it, or the ray hit a light or nothing).
    pub primary_class: u8,
    /// After [`Integrator::radiance`]: a hash of the surfaces the path met while its weight
    /// was at least [`SURFACE_WEIGHT`] (never 0). Two samples with different signatures saw
    /// different surfaces, so an edge lies between them even where their colors agree.
    pub surfaces: u64,
    classes: u8,
    points: Vec<Vec2>,
    candidates: Vec<u32>,
    segments: Segments,
    weights: Vec<f32>,
    blocked: Vec<bool>,
    fan: Fan,
    poly_candidates: Vec<u32>,
    exact: ExactScratch,
    live: Vec<u32>,
}

/// A camera path in flight: the ray it traces next and what it has gathered so far. The
/// integrator advances it one hit at a time ([`Integrator::step`]), so many paths can trace
/// their rays together as packets ([`Integrator::radiance_packets`]).
#[derive(Clone, Copy, Debug)]
pub struct Path {
    /// The ray to trace next (meaningless once [`Path::done`]).
    pub ray: Ray,
    /// Radiance gathered so far.
    pub radiance: Vec3,
    /// Once done: the [`class_bits`] of the first hit (0: no light reaches it, or the ray hit a
    /// light or nothing).
    pub primary_class: u8,
    /// Once done: a hash of the surfaces met while the weight was at least [`SURFACE_WEIGHT`]
    /// (never 0), as [`Scratch::surfaces`]; 1 unless [`SampleSettings::signatures`].
    pub surfaces: u64,
    /// Whether the path has ended.
    pub done: bool,
    weight: f32,
    depth: u32,
    pixel: u64,
    sample: u64,
}

impl Path {
    #[inline]
    fn end(&mut self) {
        self.surfaces = self.surfaces.max(1);
        self.done = true;
    }
}

/// Up to this many paths trace their next rays one by one instead of as a packet.
const PACKET_MIN: usize = 3;

impl Integrator<'_> {
    /// Radiance along `ray` for pixel-sample `sample` of the pixel with hash `pixel`.
    pub fn radiance<I: Intersector>(
        &self,
        ray: Ray,
        pixel: u64,
        sample: u64,
        counts: &mut RayCounts,
        scratch: &mut Scratch,
    ) -> Vec3 {
        let mut path = self.start(ray, pixel, sample, counts);
        while !path.done {
            let hit = self.accel.bvh.closest::<I>(&path.ray, f32::INFINITY);
            self.step::<I>(&mut path, hit, counts, scratch);
        }
        scratch.primary_class = path.primary_class;
        scratch.surfaces = path.surfaces;
        path.radiance
    }

    /// A path starting with the camera ray `ray` of pixel-sample `sample` of the pixel with
    /// hash `pixel`.
    pub fn start(&self, ray: Ray, pixel: u64, sample: u64, counts: &mut RayCounts) -> Path {
        counts.primary += 1;
        Path {
            ray,
            radiance: Vec3::ZERO,
            primary_class: 0,
            surfaces: 1,
            done: false,
            weight: 1.0,
            depth: 0,
            pixel,
            sample,
        }
    }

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

    /// Advances `path` by `hit`, the closest hit of its ray: gathers the light at the hit,
    /// then either sets up the mirror ray or ends the path.
    pub fn step<I: Intersector>(
        &self,
        path: &mut Path,
        hit: Option<Hit>,
        counts: &mut RayCounts,
        scratch: &mut Scratch,
    ) {
        let p = path;
        let bvh = &self.accel.bvh;
        let sign = self.settings.signatures;
        let Some(hit) = hit else {
            if sign && p.weight >= SURFACE_WEIGHT {
                p.surfaces = fold_surface(p.surfaces, u64::MAX);
            }
            return p.end();
        };
        let depth = p.depth;
        let ray = p.ray;
        let tri = *bvh.triangle(hit.prim);
        let prim = self.accel.prims[hit.prim as usize];
        if sign && p.weight >= SURFACE_WEIGHT {
            let id = match prim {
                Prim::Emitter(i) => 1 << 15 | i as u64,
                Prim::Surface(m) => m as u64,
            };
            p.surfaces = fold_surface(p.surfaces, surface_key(&tri, id));
        }
        match prim {
            Prim::Emitter(i) => {
                let lt = &self.accel.lights.area_tris[i as usize];
                if lt.tri.n.dot(ray.d) < 0.0 {
                    p.radiance += p.weight
                        * self
                            .shade
                            .emitted(&self.accel.lights.areas[lt.light as usize]);
                }
                p.end()
            }
            Prim::Surface(m) => {
                let mat = &self.shade.materials[m as usize];
                let sp = ShadingPoint::on(&tri, hit.tri.b1, hit.tri.b2, ray.d);
                scratch.classes = 0;
                // Shadow rays (to lights above the horizon) and the mirror ray all leave on the
                // normal's side: one spawned origin serves them all.
                let up = sp.spawn(sp.n);
                let direct = self.direct_from::<I>(
                    &sp,
                    up,
                    hit.prim,
                    Some((hit.tri.b1, hit.tri.b2)),
                    PointSetKey {
                        pixel: p.pixel,
                        sample: p.sample,
                        stream: depth as u64,
                    },
                    counts,
                    scratch,
                );
                if depth == 0 {
                    p.primary_class = scratch.classes;
                }
                if sign && p.weight >= SURFACE_WEIGHT {
                    // A shadow's edge is an edge too.
                    p.surfaces = fold_surface(p.surfaces, scratch.classes as u64);
                }
                p.radiance += p.weight * self.shade.local(mat, direct);
                // Skip reflection rays that cannot contribute.
                if mat.ks <= 0.0 || depth == self.settings.max_depth {
                    return p.end();
                }
                p.weight *= mat.ks;
                if self.settings.russian_roulette && p.weight < RR_WEIGHT {
                    let q = p.weight / RR_WEIGHT;
                    // A stream of its own per depth, independent of the light samples.
                    let u = unit_f32(hash(&[p.pixel, p.sample, 0x5252, depth as u64]));
                    if u >= q {
                        counts.reflection_skipped += 1;
                        return p.end();
                    }
                    p.weight = RR_WEIGHT;
                }
                let r = ray.d - 2.0 * ray.d.dot(sp.n) * sp.n;
                p.ray = Ray::new(up, r);
                p.depth += 1;
                counts.reflection += 1;
            }
        }
    }

    /// The summed light term at a shading point (classic D or physical E, per SPEC §3).
    /// `self_prim` is the triangle `sp` lies on (its BVH input index): the classification
    /// leaves it out, and trusts [`Accel::unblocked`] for it.
    pub fn direct<I: Intersector>(
        &self,
        sp: &ShadingPoint,
        self_prim: u32,
        key: PointSetKey,
        counts: &mut RayCounts,
        scratch: &mut Scratch,
    ) -> Vec3 {
        self.direct_from::<I>(sp, sp.spawn(sp.n), self_prim, None, key, counts, scratch)
    }

    /// [`Self::direct`] with shadow rays leaving from `up`, `sp` spawned to its normal's side,
    /// and `sp`'s barycentrics on `self_prim` if known.
    #[allow(clippy::too_many_arguments)]
    fn direct_from<I: Intersector>(
        &self,
        sp: &ShadingPoint,
        up: Vec3,
        self_prim: u32,
        bary: Option<(f32, f32)>,
        key: PointSetKey,
        counts: &mut RayCounts,
        scratch: &mut Scratch,
    ) -> Vec3 {
        let lights = &self.accel.lights;
        let bvh = &self.accel.bvh;
        let mut total = Vec3::ZERO;
        for (li, l) in lights.points.iter().enumerate() {
            let w = l.p - sp.p;
            let cos_raw = sp.n.dot(w);
            if cos_raw <= 0.0 {
                continue; // below the horizon: no shadow ray
            }
            let dist2 = w.length_squared();
            // Nothing can stand between this part of the surface and the light: no ray.
            let free =
                self.settings.classify_shadows && self.accel.point_unblocked(li, self_prim, bary);
            let blocked = if free {
                counts.shadow_skipped += 1;
                false
            } else {
                counts.shadow += 1;
                // `up` is `sp.spawn(w)`: `w` is above the horizon.
                let ray = Ray::new(up, l.p - up);
                if self.settings.classify_shadows {
                    // Only the triangles that can ever block this light need testing.
                    self.accel.point_occluders[li]
                        .bvh
                        .any_hit::<I>(&ray, SHADOW_T_MAX)
                } else {
                    bvh.any_hit::<I>(&ray, SHADOW_T_MAX)
                }
            };
            if blocked {
                scratch.classes |= class_bits::UMBRA;
            } else {
                scratch.classes |= class_bits::LIT;
                total += self.shade.point_term(l, cos_raw / dist2.sqrt(), dist2);
            }
        }
        let n = self.settings.light_samples as usize;
        if lights.area_tris.is_empty() || n == 0 {
            return total;
        }
        scratch.points.resize(n, Vec2::ZERO);
        // Behind the emitting side, or the whole triangle below the horizon: nothing arrives.
        let faces = |tri: &Triangle| {
            tri.n.dot(sp.p - tri.v[0]) > 0.0 && tri.v.iter().any(|v| sp.n.dot(*v - sp.p) > 0.0)
        };
        let exact = self.settings.light_integrator == LightIntegrator::Exact;
        for (light, range) in self.accel.area_ranges.iter().enumerate() {
            let occ = &self.accel.area_occluders[light];
            let poly = self.accel.area_polygons[light]
                .as_ref()
                .filter(|_| self.settings.classify_shadows && !exact);
            let Some(poly) = poly else {
                for li in range.clone() {
                    let lt = &lights.area_tris[li];
                    if !faces(&lt.tri) {
                        continue;
                    }
                    // Exact hook: the visible polygons replace the shadow rays (SPEC §3's
                    // integral itself).
                    if exact {
                        let m = crate::exact::light_mean(
                            self.accel,
                            sp,
                            self_prim,
                            &lt.tri,
                            self.shade.model,
                            &mut scratch.exact,
                        );
                        total += self.shade.area_scale(lt, &lights.areas[light]) * m as f32;
                        continue;
                    }
                    let class = if self.settings.classify_shadows
                        && self.accel.unblocked(light, self_prim, bary)
                    {
                        ShadowClass::Lit
                    } else if self.settings.classify_shadows {
                        // BVH traversal of the light's occluders with the shadow volume itself
                        // as the node test: only boxes the volume can reach are opened.
                        shadow::classify(
                            self.accel,
                            occ,
                            sp,
                            self_prim,
                            &lt.tri,
                            &mut scratch.candidates,
                        )
                    } else {
                        ShadowClass::Penumbra
                    };
                    total += self.area_triangle::<I>(sp, up, li, class, key, counts, scratch);
                }
                continue;
            };
            // A flat light: one volume (the pyramid over its polygon) classifies all its
            // triangles unless it is in penumbra; then each triangle is classified among the
            // polygon's candidates.
            if !range.clone().any(|li| faces(&lights.area_tris[li].tri)) {
                continue;
            }
            // Nothing can block the light from anywhere on this triangle: no classification.
            let poly_class = if self.accel.unblocked(light, self_prim, bary) {
                ShadowClass::Lit
            } else {
                shadow::classify_polygon(
                    self.accel,
                    occ,
                    sp,
                    self_prim,
                    poly,
                    &mut scratch.poly_candidates,
                )
            };
            if poly_class == ShadowClass::Lit
                && let Some(v) = self.lit_polygon(sp, poly, &lights.areas[light])
            {
                // The closed form over the whole polygon (every triangle faces the point).
                scratch.classes |= class_bits::LIT;
                counts.shadow_skipped += (n * range.len()) as u64;
                total += v;
                continue;
            }
            for li in range.clone() {
                let tri = &lights.area_tris[li].tri;
                if !faces(tri) {
                    continue;
                }
                // In penumbra the polygon's candidates serve each triangle: classifying the
                // triangles again (and finding one of them lit or hidden) cost more than it
                // saved (seed: 7-14 % more time at the same error; bigtable: even).
                let class = poly_class;
                if class == ShadowClass::Penumbra {
                    scratch.candidates.clear();
                    scratch
                        .candidates
                        .extend_from_slice(&scratch.poly_candidates);
                }
                total += self.area_triangle::<I>(sp, up, li, class, key, counts, scratch);
            }
        }
        total
    }

    /// The light term of a flat light seen whole and unblocked from `sp`, when the polygon
    /// allows a closed form at least as accurate as the per-triangle ones (its triangles' terms
    /// add up to it): wholly above the horizon, Lambert's formula over the polygon (physical),
    /// or the 16-point Gauss rule over a parallelogram farther than its size (classic).
    fn lit_polygon(
        &self,
        sp: &ShadingPoint,
        poly: &LightPolygon,
        light: &AreaLight,
    ) -> Option<Vec3> {
        let k = poly.verts.len();
        let mut r = [Vec3::ZERO; MAX_POLYGON];
        for (r, v) in r.iter_mut().zip(&poly.verts) {
            *r = *v - sp.p;
            if sp.n.dot(*r) <= 0.0 {
                return None;
            }
        }
        match self.shade.model {
            ShadingModel::Physical => {
                Some(light.radiance * shadow::lambert_polygon_f32(&r[..k], sp.n))
            }
            ShadingModel::Classic => {
                let [c, e1, e2] = poly.parallelogram?;
                let c = c - sp.p;
                let near = r[..k]
                    .iter()
                    .map(|v| v.length())
                    .fold(f32::INFINITY, f32::min);
                let size = (e1 + e2).length().max((e1 - e2).length());
                (size < near).then(|| light.color * classic_mean_parallelogram(c, e1, e2, sp.n))
            }
        }
    }

    /// The light term of area light triangle `li` at `sp`, given its class (and, in penumbra,
    /// its possible occluders in `scratch.candidates` when classifying).
    #[allow(clippy::too_many_arguments)]
    fn area_triangle<I: Intersector>(
        &self,
        sp: &ShadingPoint,
        up: Vec3,
        li: usize,
        class: ShadowClass,
        key: PointSetKey,
        counts: &mut RayCounts,
        scratch: &mut Scratch,
    ) -> Vec3 {
        let lights = &self.accel.lights;
        let bvh = &self.accel.bvh;
        let lt = &lights.area_tris[li];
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
                        light.radiance * shadow::unoccluded_irradiance_f32(sp.p, sp.n, tri)
                    }
                    ShadingModel::Classic => {
                        self.shade.area_scale(lt, light) * unoccluded_classic_fast(sp, tri)
                    }
                };
            }
            ShadowClass::Penumbra => {}
        }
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
            let occ_bvh = (candidates.len() > PACKET_CANDIDATES).then_some(&occluders.bvh);
            for (j, b) in blocked.iter_mut().enumerate() {
                let d = Vec3::new(segments.x[j], segments.y[j], segments.z[j]);
                let (ray, t_max) = (Ray::new(o, d), segments.t_max[j]);
                *b = if t_max <= 0.0 {
                    false // not traced
                } else if let Some(occ) = occ_bvh {
                    occ.any_hit::<I>(&ray, t_max)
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

/// A light sample seen from a shading point.
struct LightSample {
    /// Barycentrics on the light triangle.
    b: [f32; 3],
    /// The point.
    y: Vec3,
    /// Squared distance from the shading point.
    dist2: f32,
    /// Cosine at the shading point (may be <= 0: below its horizon).
    cos_x: f32,
    /// Cosine at the light (toward the shading point).
    cos_y: f32,
}

impl LightSample {
    /// The sample of square point `u` on `tri`, seen from `sp`. Inlined, so that the isolated
    /// penumbra loop still runs in vector lanes.
    #[inline(always)]
    fn at(u: Vec2, tri: &Triangle, sp: &ShadingPoint) -> LightSample {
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

/// A uniform number in [0, 1) from the top 24 bits of a hash.
#[inline]
fn unit_f32(h: u64) -> f32 {
    (h >> 40) as f32 * (1.0 / (1u64 << 24) as f32)
}

/// The classic model's fully-lit value (area average of `max(0, n.w)` over the light triangle):
/// where the whole triangle is above the horizon the integrand is smooth and a 16-point Gauss
/// product rule is accurate to about 1e-6 unless the light is very close, in which case (and
/// for a triangle the horizon cuts) the adaptive exact quadrature takes over.
fn unoccluded_classic_fast(sp: &ShadingPoint, tri: &Triangle) -> f32 {
    let r = tri.v.map(|v| v - sp.p);
    let near = r.iter().map(|v| v.length()).fold(f32::INFINITY, f32::min);
    let size = (r[1] - r[0])
        .length()
        .max((r[2] - r[0]).length())
        .max((r[2] - r[1]).length());
    if r.iter().all(|v| sp.n.dot(*v) > 0.0) && size < near {
        classic_mean_gauss16(r, sp.n)
    } else {
        crate::exact::unoccluded_classic(sp.p, sp.n, tri) as f32
    }
}

/// The 4 x 4 collapsed Gauss product rule of [`crate::exact::quadrature::TriangleRule`] for the
/// mean of `n.y / |y|` over the triangle `r` (relative to the shading point), in f32: `n.y`
/// and `|y|^2` are expanded as polynomials in the rule's `(s, s t)` so the 16 evaluations are
/// a few multiply-adds and a square root each, which the compiler vectorises.
fn classic_mean_gauss16(r: [Vec3; 3], n: Vec3) -> f32 {
    use std::sync::OnceLock;
    static RULE: OnceLock<[[f32; 16]; 3]> = OnceLock::new();
    let [s, st, w] = RULE.get_or_init(|| {
        let rule = crate::exact::quadrature::TriangleRule::new(4);
        let mut out = [[0.0f32; 16]; 3];
        for (i, &(s, t, w)) in rule.points().iter().enumerate() {
            out[0][i] = s as f32;
            out[1][i] = (s * t) as f32;
            out[2][i] = w as f32;
        }
        out
    });
    // y = c + s ca + st ab, as TriangleRule::mean places its points.
    let (c, ca, ab) = (r[0], r[1] - r[0], r[2] - r[1]);
    weighted_sum_n_dot_y_over_len([s, st, w], c, ca, ab, n)
}

/// `sum_i w_i n.y_i / |y_i|` for the points `y_i = c + a_i e1 + b_i e2` of a 16-point rule
/// `[a, b, w]`: `n.y` and `|y|^2` expanded as polynomials in `(a, b)`, so each point is a few
/// multiply-adds and a square root, which the compiler vectorises.
#[inline]
fn weighted_sum_n_dot_y_over_len(
    [a, b, w]: [&[f32; 16]; 3],
    c: Vec3,
    e1: Vec3,
    e2: Vec3,
    n: Vec3,
) -> f32 {
    let (nc, n1, n2) = (n.dot(c), n.dot(e1), n.dot(e2));
    let (cc, c1, c2) = (c.dot(c), 2.0 * c.dot(e1), 2.0 * c.dot(e2));
    let (e11, e12, e22) = (e1.dot(e1), 2.0 * e1.dot(e2), e2.dot(e2));
    let mut acc = [0.0f32; 16];
    for i in 0..16 {
        let (a, b) = (a[i], b[i]);
        let ny = nc + a * n1 + b * n2;
        let yy = cc + a * c1 + b * c2 + a * a * e11 + a * b * e12 + b * b * e22;
        acc[i] = w[i] * ny / yy.sqrt();
    }
    acc.iter().sum()
}

/// The mean of `n.y / |y|` over the parallelogram `c + s e1 + t e2` (relative to the shading
/// point; `s, t` in [0, 1]) by the 4 x 4 Gauss-Legendre product rule, in f32, expanded as in
/// [`classic_mean_gauss16`].
fn classic_mean_parallelogram(c: Vec3, e1: Vec3, e2: Vec3, n: Vec3) -> f32 {
    use std::sync::OnceLock;
    static RULE: OnceLock<[[f32; 16]; 3]> = OnceLock::new();
    let [s, t, w] = RULE.get_or_init(|| {
        let g = crate::exact::quadrature::gauss_legendre(4);
        let mut out = [[0.0f32; 16]; 3];
        for (i, &(s, ws)) in g.iter().enumerate() {
            for (j, &(t, wt)) in g.iter().enumerate() {
                out[0][4 * i + j] = s as f32;
                out[1][4 * i + j] = t as f32;
                out[2][4 * i + j] = (ws * wt) as f32;
            }
        }
        out
    });
    weighted_sum_n_dot_y_over_len([s, t, w], c, e1, e2, n)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampling::Rng;

    /// The parallelogram rule of a fully lit flat light agrees with the adaptive f64
    /// quadrature over its two triangles wherever it is used (the whole light above the
    /// horizon, farther than its size).
    #[test]
    fn parallelogram_classic_lit_value_matches_the_exact_quadrature() {
        let mut r = Rng::new(9);
        let mut used = 0;
        let mut worst = 0.0f64;
        for _ in 0..4000 {
            let mut u = || Vec3::new(r.uniform(), r.uniform(), r.uniform()) * 2.0 - 1.0;
            let c = Vec3::new(0.0, 2.5, 0.0) + u();
            let s = 0.2 + 1.5 * u().x.abs();
            let (e1, e2) = (u() * s, u() * s);
            let n = (Vec3::Y + 0.7 * u()).normalize();
            let p = u() * 0.3;
            let verts = [c, c + e1, c + e1 + e2, c + e2];
            let (t1, t2) = (
                Triangle::new(verts[0], verts[1], verts[2]),
                Triangle::new(verts[0], verts[2], verts[3]),
            );
            let rel = verts.map(|v| v - p);
            let near = rel.iter().map(|v| v.length()).fold(f32::INFINITY, f32::min);
            let size = (e1 + e2).length().max((e1 - e2).length());
            // (The integrator never asks about a light seen from behind.)
            if rel.iter().any(|v| n.dot(*v) <= 0.0) || size >= near || t1.n.dot(rel[0]) >= 0.0 {
                continue;
            }
            used += 1;
            let fast = classic_mean_parallelogram(c - p, e1, e2, n) as f64;
            let (a1, a2) = (t1.area() as f64, t2.area() as f64);
            let exact = (crate::exact::unoccluded_classic(p, n, &t1) * a1
                + crate::exact::unoccluded_classic(p, n, &t2) * a2)
                / (a1 + a2);
            worst = worst.max((fast - exact).abs() / exact);
            assert!(
                (fast - exact).abs() <= 2e-4 * exact,
                "fast {fast} vs exact {exact} for {verts:?} seen from {p} n {n}"
            );
        }
        assert!(used > 500, "only {used} configurations took the fast path");
        println!("worst relative error {worst:e} over {used}");
    }

    /// Lambert's formula over a flat light's polygon is the sum over its triangles.
    #[test]
    fn polygon_lambert_is_the_sum_over_the_triangles() {
        let mut r = Rng::new(13);
        for _ in 0..2000 {
            let mut u = || Vec3::new(r.uniform(), r.uniform(), r.uniform()) * 2.0 - 1.0;
            let c = Vec3::new(0.0, 2.0, 0.0) + u();
            let (e1, e2) = (u(), u());
            let n = (Vec3::Y + 0.5 * u()).normalize();
            let p = u() * 0.3;
            let verts = [c, c + e1, c + e1 + e2, c + e2];
            let rel = verts.map(|v| v - p);
            if rel.iter().any(|v| n.dot(*v) <= 0.0) {
                continue;
            }
            let t1 = Triangle::new(verts[0], verts[1], verts[2]);
            let t2 = Triangle::new(verts[0], verts[2], verts[3]);
            let sum =
                shadow::unoccluded_irradiance(p, n, &t1) + shadow::unoccluded_irradiance(p, n, &t2);
            // About as accurate as the two triangles' f32 values: each edge term is O(1) and
            // rounds to ~1e-7 absolute, whatever the (here down to ~1e-3) irradiance.
            let tris = (shadow::unoccluded_irradiance_f32(p, n, &t1)
                + shadow::unoccluded_irradiance_f32(p, n, &t2)) as f64;
            let poly = shadow::lambert_polygon_f32(&rel, n) as f64;
            assert!(
                (poly - sum).abs() <= 2.0 * (tris - sum).abs() + 2e-6 * sum + 1e-7,
                "polygon {poly}, triangles {tris}, f64 {sum}"
            );
        }
    }

    /// The f32 16-point rule of the fully-lit classic case agrees with the adaptive f64
    /// quadrature wherever it is used (the whole light above the horizon, farther than its size).
    #[test]
    fn fast_classic_lit_value_matches_the_exact_quadrature() {
        let mut r = Rng::new(7);
        let mut fast_path = 0;
        for _ in 0..4000 {
            let mut u = || Vec3::new(r.uniform(), r.uniform(), r.uniform()) * 2.0 - 1.0;
            let c = Vec3::new(0.0, 2.5, 0.0) + u();
            let s = 0.2 + 1.5 * u().x.abs();
            let tri = Triangle::new(c + u() * s, c + u() * s, c + u() * s);
            let n = (Vec3::Y + 0.7 * u()).normalize();
            let sp = ShadingPoint {
                p: u() * 0.3,
                err: Vec3::ZERO,
                n,
            };
            let rel = tri.v.map(|v| v - sp.p);
            let near = rel.iter().map(|v| v.length()).fold(f32::INFINITY, f32::min);
            let size = (0..3)
                .map(|k| (tri.v[k] - tri.v[(k + 1) % 3]).length())
                .fold(0.0, f32::max);
            // (The integrator never asks about a light seen from behind.)
            if rel.iter().any(|v| n.dot(*v) <= 0.0) || size >= near || tri.n.dot(rel[0]) >= 0.0 {
                continue;
            }
            fast_path += 1;
            let fast = classic_mean_gauss16(rel, n) as f64;
            let exact = crate::exact::unoccluded_classic(sp.p, sp.n, &tri);
            assert!(
                (fast - exact).abs() <= 2e-4 * exact,
                "fast {fast} vs exact {exact} for {tri:?} seen from {sp:?}"
            );
        }
        assert!(
            fast_path > 500,
            "only {fast_path} configurations took the fast path"
        );
    }
}
