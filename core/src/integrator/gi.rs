//! Global illumination by unidirectional path tracing (`--gi path`, physical model).
//!
//! At each surface vertex: the direct light by the project's own estimators (next-event
//! estimation: closed form where lit, shadow rays in penumbra, or exactly; `--light-samples`
//! shadow rays a light triangle at the camera's vertices, one after a diffuse bounce), then the two lobes
//! of the BSDF `(1-ks)·diffuse + ks·perfect mirror`. Along the camera's mirror chain both lobes
//! are followed (the mirror deterministically with weight `ks`, as without GI; the diffuse lobe
//! by one cosine-weighted direction); after the first diffuse bounce one lobe is chosen with
//! probability `ks` (mirror) or `1-ks` (diffuse), so a path stays a chain.
//!
//! Each path is counted once: emission that a sampled diffuse direction reaches is weighted
//! against next-event estimation by the power heuristic where NEE sampled that light triangle
//! (multi-sample weights for its `N` samples), and by 0 where NEE evaluated it in closed form,
//! exactly, or through a light BVH; emission reached through a mirror counts fully (NEE cannot
//! sample it).
//!
//! Depth: a vertex `D` bounces after the first hit is still shaded, and emission reached by the
//! rays leaving it counts; these are the paths of Mitsuba 3's `path` with `max_depth = D + 2`.
//! A ray leaving that last vertex by its diffuse lobe is traced only where NEE there sampled a
//! light triangle (elsewhere the emission it reaches weighs 0), and Russian roulette decides
//! before a ray is traced.
//!
//! A batch's paths advance together, one bounce a round ([`Integrator::trace_gi`]): the
//! round's rays trace as 8-ray packets of one dominant axis, then its vertices are shaded, then
//! the closed forms of the lit quad lights they see run two per 8-lane pass and the diffuse
//! directions they chose are drawn, each in one loop.

use super::packets::PACKET_MIN;
use super::path::{Path, fold_surface, surface_key};
use super::{Integrator, RayCounts, Scratch};
use crate::bvh::Hit;
use crate::geometry::lanes::reflect;
use crate::geometry::ray8::LANES;
use crate::geometry::simd::F8;
use crate::geometry::{Intersector, Ray, ShadingPoint};
use crate::lights::MAX_POLYGON;
use crate::prepared::Prim;
use crate::radiometry::lambert_quads_f32;
use crate::sampling::{PointSetKey, concentric_disk, concentric_disk8, hash, sobol2, sobol2x4};
use crate::shading::MaterialParams;
use glam::{Vec2, Vec3};
use std::f32::consts::FRAC_1_PI;

/// Bounces after which Russian roulette may end a path (on its throughput).
pub const GI_RR_DEPTH: u32 = 3;

/// What next-event estimation at the current vertex sampled, for the weight of the emission its
/// sampled diffuse direction reaches.
#[derive(Default)]
pub(super) struct MisScratch {
    /// Probability that the vertex samples its diffuse lobe; 0: no weights (not path
    /// tracing, or no diffuse lobe), NEE stays unweighted.
    pub pd: f32,
    /// The sampling triangles (`area_triangle`'s `li`) that NEE sampled with shadow rays.
    pub sampled: Vec<u32>,
}

/// The power heuristic's weight of a strategy with density `a` against one with density `b`
/// (each already multiplied by its sample count).
#[inline]
pub(super) fn power_heuristic(a: f32, b: f32) -> f32 {
    let (a2, b2) = (a * a, b * b);
    if a2 + b2 > 0.0 { a2 / (a2 + b2) } else { 0.0 }
}

/// A direction about `n` with density `cos θ / π`, from `u` in [0, 1)^2 by Shirley's concentric
/// map (which keeps the Sobol points' stratification).
pub fn cosine_hemisphere(u: Vec2, n: Vec3) -> Vec3 {
    let Vec2 { x, y } = concentric_disk(u);
    lift_to_hemisphere(x, y, n)
}

/// [`cosine_hemisphere`] of eight points about eight normals, lane by lane the same bits
/// (tested): the disk map in vector lanes, without the scalar map's branch on the axis a point
/// is nearer, a coin toss for every direction.
fn cosine_hemisphere8(u: [Vec2; 8], n: [Vec3; 8]) -> [Vec3; 8] {
    let (x, y) = concentric_disk8(
        F8::from_array(u.map(|u| u.x)),
        F8::from_array(u.map(|u| u.y)),
    );
    let (x, y) = (x.to_array(), y.to_array());
    std::array::from_fn(|l| lift_to_hemisphere(x[l], y[l], n[l]))
}

/// The unit-disk point `(x, y)` lifted to the hemisphere about `n` (Malley's method).
#[inline(always)]
fn lift_to_hemisphere(x: f32, y: f32, n: Vec3) -> Vec3 {
    let z = (1.0 - x * x - y * y).max(0.0).sqrt();
    // `t`, `s` and `n` are orthonormal, so the direction is a unit vector (to rounding).
    let (t, s) = n.any_orthonormal_pair();
    t * x + s * y + n * z
}

/// The axis of `d`'s largest component (ties to the later axis, as the watertight test's).
#[inline]
fn dominant_axis(d: Vec3) -> u8 {
    // Branch-free: for diffuse directions the axis is a coin toss.
    let a = d.abs();
    let x = (a.x > a.y) & (a.x > a.z);
    let y = !x & (a.y > a.z);
    2 - 2 * x as u8 - y as u8
}

/// Where a vertex lies in the path tree.
#[derive(Clone, Copy)]
struct Vertex {
    /// Bounces since the first hit.
    depth: u32,
    /// Diffuse bounces among them.
    diffuse: u32,
    /// Still on the camera's mirror chain (no diffuse bounce yet).
    chain: bool,
    /// The mirror weight along the chain (for surface signatures).
    chain_weight: f32,
}

impl Vertex {
    /// The vertex's own sample stream: distinct for every vertex of one path (the camera
    /// chain's vertices differ in depth; a chain after a diffuse bounce is one vertex per
    /// depth), and above the streams of paths without GI (their depth, at most 64).
    fn stream(&self) -> u64 {
        65 + self.depth as u64 * 66 + self.diffuse as u64
    }
}

/// What the emission a GI ray reaches is weighted by (its MIS weight).
#[derive(Clone, Copy)]
enum EmitWeight {
    /// A fixed weight: 1 for camera and mirror rays.
    Fixed(f32),
    /// A diffuse direction from `p` (normal `n`), whose lobe its vertex followed with
    /// probability `pd`, against that vertex's NEE: `samples` shadow rays on each sampling
    /// triangle of `sampled` (a range of its round's [`Round::sampled`]).
    Bsdf {
        p: Vec3,
        n: Vec3,
        pd: f32,
        samples: u32,
        sampled: (u32, u32),
    },
}

/// A ray of a GI path in flight: the path it belongs to, the throughput to the vertex it will
/// hit, and where that vertex lies in the path tree.
#[derive(Clone, Copy)]
struct Segment {
    path: u32,
    ray: Ray,
    beta: Vec3,
    v: Vertex,
    emit: EmitWeight,
    /// The dominant axis of `ray.d` (packets hold rays of one).
    axis: u8,
}

impl Segment {
    /// A segment along `ray`; a diffuse ray's direction (and axis) is drawn later
    /// ([`Round::draw_directions`]), so `axis` is then a placeholder.
    fn new(path: u32, ray: Ray, beta: Vec3, v: Vertex, emit: EmitWeight, axis: u8) -> Segment {
        Segment {
            path,
            ray,
            beta,
            v,
            emit,
            axis,
        }
    }
}

/// A diffuse ray of the next round still without a direction: its segment, the normal about
/// which it is drawn, and the Sobol index and seed that draw it.
#[derive(Clone, Copy)]
struct Pending {
    segment: u32,
    n: Vec3,
    index: u64,
    seed: u64,
}

/// A lit flat quad light's closed form left for the end of the round
/// ([`Scratch::defer_lit`]): the path, the factor its irradiance is taken by (throughput,
/// diffuse BSDF, radiance), the shading point and normal, and the light.
#[derive(Clone, Copy)]
struct LitJob {
    path: u32,
    w: Vec3,
    p: Vec3,
    n: Vec3,
    light: u32,
}

/// One round of a batch's GI rays.
#[derive(Default)]
struct Round {
    segments: Vec<Segment>,
    /// NEE's sampled triangles at the vertices the diffuse segments leave (each segment's
    /// [`EmitWeight::Bsdf::sampled`] range).
    sampled: Vec<u32>,
    pending: Vec<Pending>,
    /// The lit closed forms of the vertices that leave these segments.
    lit: Vec<LitJob>,
}

impl Round {
    /// The pending diffuse directions in one tight loop, eight at a time (`sobol2x4` gives
    /// `sobol2`'s points and `cosine_hemisphere8` `cosine_hemisphere`'s directions lane by
    /// lane; a short chunk's spare lanes repeat its last direction).
    fn draw_directions(&mut self) {
        for chunk in self.pending.chunks(8) {
            let p = |k: usize| &chunk[k.min(chunk.len() - 1)];
            let quad = |at: usize| {
                sobol2x4(
                    std::array::from_fn(|k| p(at + k).index),
                    std::array::from_fn(|k| p(at + k).seed),
                )
            };
            let (lo, hi) = (quad(0), quad(4));
            let u = std::array::from_fn(|k| if k < 4 { lo[k] } else { hi[k - 4] });
            let d = cosine_hemisphere8(u, std::array::from_fn(|k| p(k).n));
            for (p, d) in chunk.iter().zip(d) {
                let s = &mut self.segments[p.segment as usize];
                s.ray.d = d;
                s.axis = dominant_axis(d);
            }
        }
    }

    fn clear(&mut self) {
        self.segments.clear();
        self.sampled.clear();
        self.pending.clear();
        self.lit.clear();
    }
}

/// The rays of a batch's GI paths, traced one round (one bounce) at a time.
#[derive(Default)]
pub(super) struct GiQueues {
    cur: Round,
    next: Round,
    hits: Vec<Option<Hit>>,
    /// `cur`'s segments in the order they trace.
    order: Vec<u32>,
}

impl GiQueues {
    /// The closest hits of the current round's rays into `hits`, as packets of rays with one
    /// dominant axis (the watertight test's shear takes the packet kernel only then): the
    /// round's rays bucketed by it (a counting sort).
    fn trace_round<I: Intersector>(&mut self, bvh: &crate::bvh::Bvh) {
        let mut rays = [Ray::new(Vec3::ZERO, Vec3::ONE); LANES];
        let mut ends = [0usize; 3];
        for s in &self.cur.segments {
            ends[s.axis as usize] += 1;
        }
        ends = [ends[0], ends[0] + ends[1], self.cur.segments.len()];
        let mut at = [0, ends[0], ends[1]];
        self.order.clear();
        self.order.resize(self.cur.segments.len(), 0);
        for (i, s) in self.cur.segments.iter().enumerate() {
            let a = &mut at[s.axis as usize];
            self.order[*a] = i as u32;
            *a += 1;
        }
        self.hits.clear();
        self.hits.resize(self.cur.segments.len(), None);
        let buckets = [0..ends[0], ends[0]..ends[1], ends[1]..ends[2]];
        for group in buckets
            .into_iter()
            .flat_map(|b| self.order[b].chunks(LANES))
        {
            if group.len() < PACKET_MIN {
                for &i in group {
                    self.hits[i as usize] =
                        bvh.closest::<I>(&self.cur.segments[i as usize].ray, f32::INFINITY);
                }
                continue;
            }
            for (r, &i) in rays.iter_mut().zip(group) {
                *r = self.cur.segments[i as usize].ray;
            }
            let h = bvh.closest8::<I>(&rays[..group.len()], f32::INFINITY);
            for (&i, h) in group.iter().zip(h) {
                self.hits[i as usize] = h;
            }
        }
    }
}

impl Integrator<'_> {
    /// Traces the live paths of `paths` (just started, camera rays set) to their ends with
    /// global illumination. The paths advance together one bounce a round: a round's rays are
    /// independent, so they trace as 8-ray packets and their vertices' long dependent chains
    /// (hit, shading, light, next direction) overlap in the CPU, where one path alone waits on
    /// each step. A path's result does not depend on the batch, to the bit: its samples are
    /// keyed by pixel, sample and vertex, and its terms are summed in the same order.
    pub(super) fn trace_gi<I: Intersector>(
        &self,
        paths: &mut [Path],
        counts: &mut RayCounts,
        scratch: &mut Scratch,
    ) {
        let mut q = std::mem::take(&mut scratch.gi);
        q.cur.clear();
        let root = Vertex {
            depth: 0,
            diffuse: 0,
            chain: true,
            chain_weight: 1.0,
        };
        for (i, p) in paths.iter().enumerate().filter(|(_, p)| !p.done) {
            let emit = EmitWeight::Fixed(1.0);
            let s = Segment::new(
                i as u32,
                p.ray,
                Vec3::ONE,
                root,
                emit,
                dominant_axis(p.ray.d),
            );
            q.cur.segments.push(s);
        }
        let bvh = &self.accel.bvh;
        while !q.cur.segments.is_empty() {
            q.trace_round::<I>(bvh);
            q.next.clear();
            for (s, hit) in q.cur.segments.iter().zip(&q.hits) {
                let w = match s.emit {
                    EmitWeight::Fixed(w) => w,
                    EmitWeight::Bsdf {
                        p,
                        n,
                        pd,
                        samples,
                        sampled: (a, b),
                    } => {
                        let sampled = &q.cur.sampled[a as usize..b as usize];
                        self.bsdf_emission_weight(p, n, s.ray.d, *hit, pd, samples, sampled)
                    }
                };
                let path = &mut paths[s.path as usize];
                let l = self.gi_vertex::<I>(path, s, *hit, w, counts, scratch, &mut q.next);
                path.radiance += l;
            }
            self.add_lit(&q.next.lit, paths);
            q.next.draw_directions();
            std::mem::swap(&mut q.cur, &mut q.next);
        }
        for p in paths.iter_mut().filter(|p| !p.done) {
            p.end();
        }
        scratch.gi = q;
    }

    /// Adds the lit closed forms `jobs` to their paths, two quads per 8-lane pass (each result
    /// has the bits it has alone, so a path's radiance does not depend on its batch).
    fn add_lit(&self, jobs: &[LitJob], paths: &mut [Path]) {
        let polygons = &self.accel.area_polygons;
        let quad = |j: &LitJob| {
            let v = polygons[j.light as usize]
                .as_ref()
                .map_or(&[][..], |p| &p.verts[..]);
            std::array::from_fn(|k| v.get(k).map_or(Vec3::ZERO, |&x| x - j.p))
        };
        for pair in jobs.chunks(2) {
            let (a, b) = (&pair[0], pair.last().unwrap_or(&pair[0]));
            let e = lambert_quads_f32([quad(a), quad(b)], [a.n, b.n]);
            for (j, e) in pair.iter().zip(e) {
                paths[j.path as usize].radiance += j.w * e;
            }
        }
    }

    /// The radiance that segment `s` brings back from `hit` (its throughput included; `emit_w`
    /// weights the emission it reaches), shading the vertex there and queueing the rays that
    /// leave it in `out` (with their NEE's sampled triangles).
    #[allow(clippy::too_many_arguments)]
    fn gi_vertex<I: Intersector>(
        &self,
        p: &mut Path,
        s: &Segment,
        hit: Option<Hit>,
        emit_w: f32,
        counts: &mut RayCounts,
        scratch: &mut Scratch,
        out: &mut Round,
    ) -> Vec3 {
        let (ray, beta, v) = (&s.ray, s.beta, s.v);
        let sign = v.chain
            && self
                .settings
                .signatures
                .is_some_and(|w| v.chain_weight >= w);
        let Some(hit) = hit else {
            if sign {
                p.surfaces = fold_surface(p.surfaces, u64::MAX);
            }
            return Vec3::ZERO;
        };
        let bvh = &self.accel.bvh;
        let tri = *bvh.triangle(hit.prim);
        let prim = self.accel.prims[hit.prim as usize];
        if sign {
            let id = match prim {
                Prim::Emitter(i) => 1 << 15 | i as u64,
                Prim::Surface(m) => m as u64,
            };
            p.surfaces = fold_surface(p.surfaces, surface_key(&tri, id));
        }
        let mut l = Vec3::ZERO;
        let mat = match prim {
            Prim::Emitter(i) => {
                // One-sided: emission from the front; black (nothing reflected) unless the
                // light has an albedo.
                let lt = &self.accel.lights.area_tris[i as usize];
                if lt.tri.n.dot(ray.d) >= 0.0 {
                    return Vec3::ZERO;
                }
                let light = &self.accel.lights.areas[lt.light as usize];
                if emit_w > 0.0 {
                    l = beta * self.shade.emitted(light) * emit_w;
                }
                if light.albedo == Vec3::ZERO {
                    return l;
                }
                MaterialParams {
                    albedo: light.albedo,
                    ks: 0.0,
                }
            }
            Prim::Surface(m) => self.shade.materials[m as usize],
        };
        if v.depth > self.settings.max_depth {
            return l; // beyond the last vertex only emission counts
        }
        let (b1, b2) = (hit.tri.b1, hit.tri.b2);
        let sp = ShadingPoint::on(&tri, b1, b2, ray.d);
        let up = sp.spawn(sp.n);
        let kd = 1.0 - mat.ks;
        // Probability of following the diffuse lobe: always on the camera chain (both lobes are
        // followed there), else `1 - ks` against the mirror's `ks`.
        let pd = if v.chain { 1.0 } else { kd };
        let stream = v.stream();
        let diffuse_on = kd > 0.0 && mat.albedo != Vec3::ZERO;
        scratch.classes = 0;
        scratch.mis.pd = if diffuse_on { pd } else { 0.0 };
        scratch.mis.sampled.clear();
        // `--light-samples` at the camera's vertices; after a diffuse bounce one sample a light
        // triangle, whose noise the pixel's many paths average anyway.
        let light_samples = if v.diffuse > 0 {
            1
        } else {
            self.settings.light_samples
        };
        scratch.defer_lit = true;
        scratch.deferred_lit.clear();
        let nee = Integrator {
            accel: self.accel,
            shade: self.shade,
            settings: super::SampleSettings {
                light_samples,
                ..self.settings
            },
        };
        let direct = nee.direct_from::<I>(
            &sp,
            up,
            hit.prim,
            Some((b1, b2)),
            PointSetKey {
                pixel: p.pixel,
                sample: p.sample,
                stream,
            },
            counts,
            scratch,
        );
        scratch.mis.pd = 0.0;
        scratch.defer_lit = false;
        let w = beta * mat.albedo * (kd * FRAC_1_PI);
        for &light in &scratch.deferred_lit {
            out.lit.push(LitJob {
                path: s.path,
                w: w * self.accel.lights.areas[light as usize].radiance,
                p: sp.p,
                n: sp.n,
                light,
            });
        }
        if v.depth == 0 {
            p.primary_class = scratch.classes;
        }
        if sign {
            p.surfaces = fold_surface(p.surfaces, scratch.classes as u64);
        }
        // The physical model's diffuse term; GI replaces the ambient term (never added).
        l += w * direct;
        let (take_d, take_m) = if v.chain || mat.ks <= 0.0 {
            (diffuse_on, v.chain && mat.ks > 0.0)
        } else {
            // Stratified over the pixel's samples, as the roulette.
            let u = sobol2(p.sample, hash(&[p.pixel, stream, 0x4C42])).x;
            (u < kd && diffuse_on, u >= kd)
        };
        if take_d {
            // f cos / pdf of the diffuse lobe: (1-ks) albedo / pd.
            let next = Vertex {
                depth: v.depth + 1,
                diffuse: v.diffuse + 1,
                chain: false,
                chain_weight: 0.0,
            };
            // Where NEE sampled no triangle the emission this ray reaches weighs 0, so a ray
            // beyond the last vertex, which only gathers emission, would bring nothing.
            let useful = next.depth <= self.settings.max_depth || !scratch.mis.sampled.is_empty();
            if useful && let Some(b) = self.roulette(beta * mat.albedo * (kd / pd), next, p, 0) {
                // The direction comes after the round's vertices (`pending`).
                let seed = hash(&[p.pixel, stream, 0x4749]);
                out.pending.push(Pending {
                    segment: out.segments.len() as u32,
                    n: sp.n,
                    index: p.sample,
                    seed,
                });
                let a = out.sampled.len() as u32;
                out.sampled.extend_from_slice(&scratch.mis.sampled);
                counts.indirect += 1;
                let emit = EmitWeight::Bsdf {
                    p: sp.p,
                    n: sp.n,
                    pd,
                    samples: light_samples,
                    sampled: (a, out.sampled.len() as u32),
                };
                out.segments
                    .push(Segment::new(s.path, Ray::new(up, sp.n), b, next, emit, 0));
            }
        }
        if take_m {
            let d = Vec3::from(reflect(&ray.d.to_array(), &sp.n.to_array()));
            let pm = if v.chain { 1.0 } else { mat.ks };
            let next = Vertex {
                depth: v.depth + 1,
                chain_weight: v.chain_weight * mat.ks,
                ..v
            };
            if let Some(b) = self.roulette(beta * (mat.ks / pm), next, p, 1) {
                counts.reflection += 1;
                let emit = EmitWeight::Fixed(1.0);
                out.segments.push(Segment::new(
                    s.path,
                    Ray::new(up, d),
                    b,
                    next,
                    emit,
                    dominant_axis(d),
                ));
            }
        }
        l
    }

    /// Russian roulette before vertex `next`: past [`GI_RR_DEPTH`] bounces a throughput whose
    /// largest component `m` is below 1 survives with probability `√m` and is divided by it
    /// (unbiased for any probability). Not `m` itself: after a few bounces between differently
    /// coloured surfaces `m` is small, and a survivor scaled by `1/m` brings back about a
    /// camera vertex's direct light in one of the pixel's few samples; scaled by `1/√m` its
    /// spike is smaller, for a few more rays. The uniform is a Sobol point of the pixel's
    /// sample, so the pixel's survivors are stratified, not counted by a coin per sample.
    #[inline]
    fn roulette(&self, beta: Vec3, next: Vertex, p: &Path, branch: u64) -> Option<Vec3> {
        let m = beta.max_element();
        if m.is_nan() || m <= 0.0 {
            return None;
        }
        if next.depth <= GI_RR_DEPTH || m >= 1.0 {
            return Some(beta);
        }
        let q = m.sqrt();
        let u = sobol2(p.sample, hash(&[p.pixel, next.stream(), 0x5252, branch])).x;
        (u < q).then(|| beta / q)
    }

    /// The MIS weight of the emission that the diffuse direction `dir` from `x` (normal `nx`)
    /// reaches at `hit`, given the triangles NEE at `x` sampled (`sampled`, `n` samples each)
    /// and the probability `pd` that the vertex sampled its diffuse lobe: the power heuristic
    /// against NEE's `n` samples where NEE sampled that triangle, else 0.
    #[allow(clippy::too_many_arguments)]
    fn bsdf_emission_weight(
        &self,
        x: Vec3,
        nx: Vec3,
        dir: Vec3,
        hit: Option<Hit>,
        pd: f32,
        n: u32,
        sampled: &[u32],
    ) -> f32 {
        let Some(hit) = hit else { return 0.0 };
        let Prim::Emitter(i) = self.accel.prims[hit.prim as usize] else {
            return 0.0;
        };
        let lights = &self.accel.lights;
        let lt = &lights.area_tris[i as usize];
        let y = lt.tri.point(hit.tri.b1, hit.tri.b2);
        // The triangle NEE places samples on around `y`: the light's own, or its fan's.
        let (li, area) = match lights.fans.get(lt.light as usize) {
            Some(fan) if !fan.is_empty() => {
                let k = (0..fan.len())
                    .max_by(|&a, &b| inside(&fan[a].tri, y).total_cmp(&inside(&fan[b].tri, y)))
                    .unwrap_or(0);
                (
                    (lights.area_tris.len() + lt.light as usize * MAX_POLYGON + k) as u32,
                    fan[k].area,
                )
            }
            _ => (i, lt.area),
        };
        if !sampled.contains(&li) {
            return 0.0;
        }
        let w = y - x;
        let d2 = w.length_squared();
        let cos_y = lt.tri.n.dot(-w) / d2.sqrt();
        if !(cos_y > 0.0 && area > 0.0) {
            return 0.0;
        }
        let n = n as f32;
        let pb = pd * nx.dot(dir).max(0.0) * FRAC_1_PI;
        let pl = n * d2 / (area * cos_y);
        power_heuristic(pb, pl)
    }
}

/// How far inside `tri` the point `y` of its plane lies: its smallest barycentric coordinate.
fn inside(tri: &crate::geometry::Triangle, y: Vec3) -> f32 {
    let [a, b, c] = tri.v;
    let n = (b - a).cross(c - a);
    let n2 = n.length_squared();
    if n2 <= 0.0 {
        return f32::NEG_INFINITY;
    }
    let w0 = (c - b).cross(y - b).dot(n) / n2;
    let w1 = (a - c).cross(y - c).dot(n) / n2;
    w0.min(w1).min(1.0 - w0 - w1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cosine_hemisphere_has_the_cosine_density() {
        // E[cos θ] under cos θ / π is 2/3; E[cos² θ] is 1/2; every direction is above.
        let n = Vec3::new(0.3, -0.5, 0.8).normalize();
        let k = 1 << 14;
        let (mut c1, mut c2) = (0.0f64, 0.0f64);
        for i in 0..k {
            let d = cosine_hemisphere(sobol2(i, 7), n);
            let c = n.dot(d) as f64;
            assert!(c >= -1e-6 && (d.length() - 1.0).abs() < 2e-6);
            c1 += c;
            c2 += c * c;
        }
        assert!(
            (c1 / k as f64 - 2.0 / 3.0).abs() < 1e-3,
            "{}",
            c1 / k as f64
        );
        assert!((c2 / k as f64 - 0.5).abs() < 1e-3, "{}", c2 / k as f64);
    }

    #[test]
    fn cosine_hemisphere8_is_cosine_hemisphere_lane_by_lane() {
        let mut rng = crate::sampling::Rng::new(3);
        for k in 0..2000u64 {
            let mut u: [Vec2; 8] = std::array::from_fn(|_| rng.uniform2());
            // The disk map's special points: the centre and both diagonals.
            u[0] = [Vec2::splat(0.5), Vec2::new(0.25, 0.25), Vec2::new(0.9, 0.1)][k as usize % 3];
            let n: [Vec3; 8] = std::array::from_fn(|_| {
                let v = Vec3::new(rng.uniform(), rng.uniform(), rng.uniform()) * 2.0 - 1.0;
                v.try_normalize().unwrap_or(Vec3::Z)
            });
            let d = cosine_hemisphere8(u, n);
            for l in 0..8 {
                let want = cosine_hemisphere(u[l], n[l]);
                assert_eq!(
                    d[l].to_array().map(f32::to_bits),
                    want.to_array().map(f32::to_bits)
                );
            }
        }
    }

    #[test]
    fn dominant_axis_is_the_largest_component_ties_to_the_later() {
        for (d, k) in [
            (Vec3::new(3.0, -1.0, 2.0), 0),
            (Vec3::new(-1.0, -4.0, 2.0), 1),
            (Vec3::new(1.0, 1.0, -5.0), 2),
            (Vec3::new(2.0, -2.0, 1.0), 1),
            (Vec3::new(2.0, 1.0, -2.0), 2),
            (Vec3::new(1.0, 2.0, 2.0), 2),
            (Vec3::ZERO, 2),
        ] {
            assert_eq!(dominant_axis(d), k, "{d}");
        }
    }

    #[test]
    fn power_heuristic_weights_add_to_one() {
        for (a, b) in [(1.0, 2.0), (0.1, 30.0), (5.0, 0.0)] {
            let s = power_heuristic(a, b) + power_heuristic(b, a);
            assert!((s - 1.0).abs() < 1e-6);
        }
        assert_eq!(power_heuristic(0.0, 0.0), 0.0);
    }
}
