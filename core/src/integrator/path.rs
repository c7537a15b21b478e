//! A camera path advanced one hit at a time: the radiance it gathers at each hit (direct light,
//! emission), its mirror continuation weighted by `ks` up to the maximum depth, Russian
//! roulette, and the surface signature adaptive sampling reads.

use super::{Integrator, RR_WEIGHT, RayCounts, Scratch};
use crate::bvh::Hit;
use crate::geometry::lanes::reflect;
use crate::geometry::{Intersector, Ray, ShadingPoint, Triangle};
use crate::prepared::Prim;
use crate::sampling::{PointSetKey, hash};
use glam::Vec3;

/// The highest path weight from which the surfaces met count in [`Scratch::surfaces`]: the
/// first hit and mirror images that still contribute 1 % of it count; adaptive sampling
/// lowers it to its noise threshold ([`surface_weight`]).
pub const SURFACE_WEIGHT: f32 = 0.01;

/// The path weight from which surfaces count in an adaptive render's signatures at noise
/// threshold `tau`: an edge in a mirror image weighted `w` moves a pixel's mean by about `w`
/// times the edge's contrast, so images weighted below the threshold cannot move it by more
/// than the threshold asks (for contrasts up to the pixel's own level; a light seen in a
/// mirror counts by its radiance).
pub fn surface_weight(tau: f32) -> f32 {
    tau.clamp(1e-6, SURFACE_WEIGHT)
}

/// Folds surface `key` into a path signature.
#[inline]
pub(super) fn fold_surface(sig: u64, key: u64) -> u64 {
    (sig ^ key)
        .wrapping_mul(0x9E37_79B9_7F4A_7C15)
        .rotate_left(29)
}

/// A key per surface: coplanar triangles of one material (the two halves of a wall) share it.
#[inline]
pub(super) fn surface_key(tri: &Triangle, id: u64) -> u64 {
    let n = tri.n + Vec3::ZERO; // -0.0 as 0.0
    (id << 48)
        ^ (n.x.to_bits() as u64)
        ^ ((n.y.to_bits() as u64) << 13)
        ^ ((n.z.to_bits() as u64) << 26)
        ^ (((tri.plane_d + 0.0).to_bits() as u64) << 31)
}

/// A surface vertex of a camera path, for the continuity tests of adaptive sampling
/// (`render::adaptive`): where it lies, its facing normal and the path's length to it.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct GeoPoint {
    /// The point (the scene's camera-relative frame).
    pub p: Vec3,
    /// Its normal, facing the incoming ray.
    pub n: Vec3,
    /// Length of the path from the camera to it; 0: no such vertex.
    pub dist: f32,
}

/// Vertices of a path whose position [`Path::geo`] keeps (the first hit and its mirror image);
/// deeper vertices count by their plane in [`Path::surfaces`].
pub const GEO_VERTICES: usize = 2;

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
    /// Once done: a hash of the surfaces met while the weight was at least
    /// [`super::SampleSettings::signatures`] (never 0), as [`Scratch::surfaces`]; 1 without
    /// signatures.
    pub surfaces: u64,
    /// Once done, with signatures: the first [`GEO_VERTICES`] surface vertices met while the
    /// weight was at least [`super::SampleSettings::signatures`] (where [`Path::surfaces`]
    /// holds only their materials, so that a curved mesh's triangles are one surface).
    pub geo: [GeoPoint; GEO_VERTICES],
    /// Once done: whether some light term along the path came from random samples (so its
    /// pixel's mean carries sampling noise besides the pixel footprint's).
    pub noisy: bool,
    /// Whether the path has ended.
    pub done: bool,
    pub(super) weight: f32,
    pub(super) depth: u32,
    pub(super) pixel: u64,
    pub(super) sample: u64,
    /// Index of the path in its batch: the [`super::record::Term::path`] of its terms.
    pub slot: u32,
    /// Key of the materials met so far ([`super::DeepLayout::push`]), when recording.
    chain: u64,
    /// Russian roulette's factor `1 / q` so far: the weight is the product of the `ks` met
    /// times this.
    rr: f32,
}

impl Path {
    #[inline]
    pub(super) fn end(&mut self) {
        self.surfaces = self.surfaces.max(1);
        self.done = true;
    }
}

/// A uniform number in [0, 1) from the top 24 bits of a hash.
#[inline]
fn unit_f32(h: u64) -> f32 {
    (h >> 40) as f32 * (1.0 / (1u64 << 24) as f32)
}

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
        if self.settings.gi == super::GiMode::Path {
            self.trace_gi::<I>(std::slice::from_mut(&mut path), counts, scratch);
        }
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
            geo: [GeoPoint::default(); GEO_VERTICES],
            noisy: false,
            done: false,
            weight: 1.0,
            depth: 0,
            pixel,
            sample,
            slot: 0,
            chain: 0,
            rr: 1.0,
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
        // (Without signatures nothing counts: no weight reaches infinity.)
        let min_weight = self.settings.signatures.unwrap_or(f32::INFINITY);
        let sign = self.settings.signatures.is_some();
        let Some(hit) = hit else {
            if p.weight >= min_weight {
                p.surfaces = fold_surface(p.surfaces, u64::MAX);
            }
            return p.end();
        };
        let depth = p.depth;
        let ray = p.ray;
        let tri = *bvh.triangle(hit.prim);
        let prim = self.accel.prims[hit.prim as usize];
        // An emitter seen in a dim mirror image is still a bright edge (lights outshine what
        // they light several times over): it counts by its radiance at the path's weight,
        // eight times over, surfaces by the weight alone.
        let seen = match prim {
            Prim::Emitter(i) if sign => {
                let lt = &self.accel.lights.area_tris[i as usize];
                let light = &self.accel.lights.areas[lt.light as usize];
                8.0 * p.weight * self.shade.emitted(light).max_element()
            }
            _ => p.weight,
        };
        if seen >= min_weight {
            let id = match prim {
                Prim::Emitter(i) => 1 << 15 | i as u64,
                Prim::Surface(m) => m as u64,
            };
            let d = depth as usize;
            let key = match prim {
                // Where the vertex lies is kept whole; the signature takes its material.
                Prim::Surface(_) if d < GEO_VERTICES => {
                    let before = if d == 0 { 0.0 } else { p.geo[d - 1].dist };
                    p.geo[d] = GeoPoint {
                        p: ray.at(hit.tri.t),
                        n: if tri.n.dot(ray.d) > 0.0 {
                            -tri.n
                        } else {
                            tri.n
                        },
                        dist: before + hit.tri.t * ray.d.length(),
                    };
                    id
                }
                _ => surface_key(&tri, id),
            };
            p.surfaces = fold_surface(p.surfaces, key);
        }
        match prim {
            Prim::Emitter(i) => {
                let lt = &self.accel.lights.area_tris[i as usize];
                if lt.tri.n.dot(ray.d) < 0.0 {
                    let light = &self.accel.lights.areas[lt.light as usize];
                    let e = self.shade.emitted(light);
                    p.radiance += p.weight * e;
                    if let Some(rec) = scratch.record.as_mut() {
                        let first = rec.layout.emission_slot();
                        if rec.layout.per_light {
                            let l = self.accel.lights.points.len() + lt.light as usize;
                            rec.push(p.slot, p.chain, first + l, p.rr);
                        } else {
                            for c in 0..3 {
                                rec.push(p.slot, p.chain, first + c, p.rr * e[c]);
                            }
                        }
                    }
                }
                p.end()
            }
            Prim::Surface(m) => {
                let mat = &self.shade.materials[m as usize];
                let sp = ShadingPoint::on(&tri, hit.tri.b1, hit.tri.b2, ray.d);
                scratch.classes = 0;
                scratch.noisy = false;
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
                // Instant radiosity: the indirect light from the VPLs that stand for at most
                // the bounces left.
                let direct = if self.settings.gi == super::GiMode::Radiosity {
                    let left = self.settings.max_depth - depth;
                    direct + self.vpl_irradiance::<I>(&sp, up, p.sample, left, counts, scratch)
                } else {
                    direct
                };
                if depth == 0 {
                    p.primary_class = scratch.classes;
                }
                p.noisy |= scratch.noisy;
                if p.weight >= min_weight {
                    // A shadow's edge is an edge too.
                    p.surfaces = fold_surface(p.surfaces, scratch.classes as u64);
                }
                p.radiance += p.weight * self.shade.local(mat, direct);
                if let Some(rec) = scratch.record.as_mut() {
                    p.chain = rec.layout.push(p.chain, m);
                    rec.push(p.slot, p.chain, 0, p.rr);
                    let first = rec.layout.direct_slot();
                    if rec.layout.per_light {
                        for &(l, t) in &scratch.light_terms {
                            let v = p.rr * rec.scalar(l as usize, t);
                            rec.push(p.slot, p.chain, first + l as usize, v);
                        }
                    } else {
                        for c in 0..3 {
                            rec.push(p.slot, p.chain, first + c, p.rr * direct[c]);
                        }
                    }
                }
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
                    p.rr /= q;
                }
                let r = Vec3::from(reflect(&ray.d.to_array(), &sp.n.to_array()));
                p.ray = Ray::new(up, r);
                p.depth += 1;
                counts.reflection += 1;
            }
        }
    }
}
