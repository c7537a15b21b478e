//! Instant radiosity (Keller 1997; `--gi radiosity`, physical model): light paths traced from
//! the lights leave a virtual point light (VPL) at every surface they reach; camera paths take
//! the direct light from the usual estimators and the indirect light from the VPLs, one shadow
//! ray each, as from point lights with a cosine lobe.
//!
//! Pixel sample `k` of every pixel gathers from the same set of [`VPL_PATHS`] light paths (set
//! `k`, a function of the seed and `k` only), so a pass's VPLs are shared by the whole image and
//! each pass brings a fresh set. A VPL reached after `j` surface hits stands for paths with `j`
//! bounces between the light and the gathering point, so a camera vertex `k` mirror bounces
//! deep gathers the VPLs with `j <= max_depth - k`: the paths of `--gi path` at the same depth,
//! except those that reach a light through a mirror after a diffuse vertex (a VPL cannot
//! reflect specularly).
//!
//! A VPL's `1/d²` makes the estimator's variance unbounded near surfaces; with the clamp on, the
//! geometric term `cos·cos/d²` is bounded by `1 / (VPL_CLAMP · r)²` (`r` the scene's bounding
//! radius), which removes energy near corners (bias, reported by the bench against `path`).

use super::gi::cosine_hemisphere;
use super::{Integrator, RayCounts, Scratch};
use crate::geometry::lanes::reflect;
use crate::geometry::{Intersector, Ray, SHADOW_T_MAX, ShadingPoint, gamma};
use crate::prepared::{PreparedScene, Prim};
use crate::sampling::{hash, sobol2, square_to_triangle};
use crate::shading::ShadeParams;
use glam::{Vec2, Vec3};
use std::f32::consts::PI;

/// Light paths per VPL set (per pixel sample).
pub const VPL_PATHS: u32 = 64;

/// The clamp's distance as a fraction of the scene's bounding radius.
pub const VPL_CLAMP: f32 = 0.1;

/// A virtual point light.
#[derive(Clone, Copy, Debug)]
pub struct Vpl {
    /// Position.
    pub p: Vec3,
    /// `p` pushed off its surface past its rounding error, to the side of `n`: the far end of
    /// every shadow segment to it (the side every receiver lies on).
    pub p_off: Vec3,
    /// Unit normal on the side the light arrived from (the VPL shines into that side).
    pub n: Vec3,
    /// Flux times the surface's diffuse BRDF `(1-ks)·albedo/π`, over the set's path count:
    /// the irradiance it gives a point at distance `d` is `weight · cos_y · cos_x / d²`.
    pub weight: Vec3,
    /// Surface hits of its light path up to it (1: the first surface the light reached).
    pub bounces: u32,
    /// It lies on one of the scene's interior occluders ([`PreparedScene::interior_occluders`]).
    pub on_occluder: bool,
}

/// The VPLs of one set: [`VPL_PATHS`] light paths of at most `max_bounces` surface hits,
/// quasi-random (Owen-scrambled Sobol per dimension pair) under `seed` and `set`.
pub fn trace_vpls<I: Intersector>(
    accel: &PreparedScene,
    shade: &ShadeParams,
    max_bounces: u32,
    seed: u64,
    set: u64,
    counts: &mut RayCounts,
) -> Vec<Vpl> {
    let lights = &accel.lights;
    let mut out = Vec::new();
    // Light selection by power: area triangles (pi * area * radiance) and point lights
    // (4 pi * intensity), by luminance.
    let lum = |c: Vec3| c.dot(Vec3::new(0.2126, 0.7152, 0.0722));
    let mut cdf: Vec<f32> = Vec::with_capacity(lights.area_tris.len() + lights.points.len());
    let mut total = 0.0f32;
    for lt in &lights.area_tris {
        total += PI * lt.area * lum(lights.areas[lt.light as usize].radiance);
        cdf.push(total);
    }
    for p in &lights.points {
        total += 4.0 * PI * lum(p.intensity);
        cdf.push(total);
    }
    if max_bounces == 0 || total.is_nan() || total <= 0.0 {
        return out;
    }
    let m = VPL_PATHS as u64;
    let bvh = &accel.bvh;
    for i in 0..m {
        let index = set * m + i;
        let dim = |d: u64| sobol2(index, hash(&[seed, d, 0x5650]));
        // Pick a light, a point on it and a direction.
        let u0 = dim(0);
        let pick = u0.x * total;
        let k = cdf.partition_point(|c| *c <= pick).min(cdf.len() - 1);
        let p_sel = (cdf[k] - if k == 0 { 0.0 } else { cdf[k - 1] }) / total;
        if p_sel.is_nan() || p_sel <= 0.0 {
            continue;
        }
        let (mut ray, mut beta) = if k < lights.area_tris.len() {
            let lt = &lights.area_tris[k];
            let b = square_to_triangle(u0.y, dim(1).x);
            let y = lt.tri.point(b[1], b[2]);
            let err = crate::geometry::point_error(&lt.tri.v, b[0], b[1], b[2]);
            let n = lt.tri.n;
            let d = cosine_hemisphere(dim(2), n);
            let o = crate::geometry::offset_ray_origin(y, err, n, d);
            // Le cos / (p_sel / A * cos / pi).
            let le = lights.areas[lt.light as usize].radiance;
            (Ray::new(o, d), le * (PI * lt.area / p_sel))
        } else {
            let pl = &lights.points[k - lights.area_tris.len()];
            let u = dim(2);
            let z = 1.0 - 2.0 * u.x;
            let r = (1.0 - z * z).max(0.0).sqrt();
            let phi = 2.0 * PI * u.y;
            let d = Vec3::new(r * phi.cos(), r * phi.sin(), z);
            // I / (p_sel / (4 pi)).
            (Ray::new(pl.p, d), pl.intensity * (4.0 * PI / p_sel))
        };
        let beta0 = beta.max_element();
        for bounce in 1..=max_bounces {
            counts.indirect += 1;
            let Some(hit) = bvh.closest::<I>(&ray, f32::INFINITY) else {
                break;
            };
            let Prim::Surface(mi) = accel.prims[hit.prim as usize] else {
                break; // lights are black
            };
            let mat = &shade.materials[mi as usize];
            let tri = bvh.triangle(hit.prim);
            let sp = ShadingPoint::on(tri, hit.tri.b1, hit.tri.b2, ray.d);
            let kd = 1.0 - mat.ks;
            if kd > 0.0 && mat.albedo != Vec3::ZERO {
                out.push(Vpl {
                    p: sp.p,
                    p_off: crate::geometry::offset_ray_origin(sp.p, sp.err, sp.n, sp.n),
                    n: sp.n,
                    weight: beta * mat.albedo * (kd / (PI * m as f32)),
                    bounces: bounce,
                    on_occluder: accel.interior_occluders().contains(hit.prim),
                });
            }
            if bounce == max_bounces {
                break;
            }
            // Continue by one lobe: mirror with probability ks (weight 1), else diffuse
            // (weight albedo), then Russian roulette past a few bounces.
            // Three dimension pairs a bounce, each its own (no two decisions of a path share
            // one, at any depth).
            let b = 3 * bounce as u64;
            let u = dim(b);
            let up = sp.spawn(sp.n);
            let d = if u.x < mat.ks {
                Vec3::from(reflect(&ray.d.to_array(), &sp.n.to_array()))
            } else {
                beta *= mat.albedo;
                cosine_hemisphere(Vec2::new(u.y, dim(b + 1).x), sp.n)
            };
            if bounce >= super::GI_RR_DEPTH {
                // Russian roulette on the throughput relative to the light's.
                let q = (beta.max_element() / beta0).min(1.0);
                if dim(b + 2).y >= q {
                    break;
                }
                beta /= q;
            }
            ray = Ray::new(up, d);
        }
    }
    out
}

/// One VPL set as a structure of arrays, so that the gather's loop over it runs in vector lanes.
#[derive(Clone, Debug, Default)]
pub struct VplSet {
    /// The VPLs.
    pub vpls: Vec<Vpl>,
    /// Per VPL: position, normal and offset far end, by component.
    p: [Vec<f32>; 3],
    n: [Vec<f32>; 3],
    off: [Vec<f32>; 3],
    /// Per VPL: its bounces.
    bounces: Vec<u32>,
    /// Per VPL: its weight, by component, padded with zeros to a multiple of 8 entries (the
    /// gather sums them in eight lanes).
    w: [Vec<f32>; 3],
    /// The VPLs that lie on an interior occluder ([`Vpl::on_occluder`]), ascending.
    on_occluder: Vec<u32>,
}

impl VplSet {
    /// The set of `vpls`.
    pub fn new(vpls: Vec<Vpl>) -> VplSet {
        let col = |f: &dyn Fn(&Vpl) -> f32| vpls.iter().map(f).collect::<Vec<f32>>();
        VplSet {
            p: [col(&|v| v.p.x), col(&|v| v.p.y), col(&|v| v.p.z)],
            n: [col(&|v| v.n.x), col(&|v| v.n.y), col(&|v| v.n.z)],
            off: [
                col(&|v| v.p_off.x),
                col(&|v| v.p_off.y),
                col(&|v| v.p_off.z),
            ],
            bounces: vpls.iter().map(|v| v.bounces).collect(),
            w: [
                padded(col(&|v| v.weight.x)),
                padded(col(&|v| v.weight.y)),
                padded(col(&|v| v.weight.z)),
            ],
            on_occluder: (0..vpls.len() as u32)
                .filter(|&j| vpls[j as usize].on_occluder)
                .collect(),
            vpls,
        }
    }
}

/// `v` padded with zeros to a multiple of 8 entries.
fn padded(mut v: Vec<f32>) -> Vec<f32> {
    v.resize(v.len().div_ceil(8) * 8, 0.0);
    v
}

/// The VPL sets of a run of pixel samples (a tile's pass), with the clamp bound.
#[derive(Default)]
pub struct VplSets {
    /// Set `first + i` is `sets[i]`.
    pub sets: Vec<VplSet>,
    /// The pixel sample of `sets[0]`.
    pub first: u64,
    /// Bound of the geometric term `cos·cos/d²` (infinite: no clamp).
    pub clamp: f32,
    /// The interior occluders when few enough for the shared-origin fan.
    pub fan_candidates: Option<Vec<u32>>,
}

impl VplSets {
    /// The sets of pixel samples `samples` under `seed`, with light paths of at most
    /// `max_bounces` surface hits.
    #[allow(clippy::too_many_arguments)]
    pub fn trace<I: Intersector>(
        accel: &PreparedScene,
        shade: &ShadeParams,
        max_bounces: u32,
        seed: u64,
        samples: std::ops::Range<u64>,
        clamp: bool,
        counts: &mut RayCounts,
    ) -> VplSets {
        VplSets {
            first: samples.start,
            sets: samples
                .map(|k| VplSet::new(trace_vpls::<I>(accel, shade, max_bounces, seed, k, counts)))
                .collect(),
            clamp: if clamp {
                clamp_bound(accel)
            } else {
                f32::INFINITY
            },
            fan_candidates: {
                let occ = accel.interior_occluders();
                (occ.len() <= super::FAN_CANDIDATES).then(|| occ.prims(&accel.bvh).collect())
            },
        }
    }

    /// The set of pixel sample `sample` (empty if not traced).
    pub fn set(&self, sample: u64) -> Option<&VplSet> {
        sample
            .checked_sub(self.first)
            .and_then(|i| self.sets.get(i as usize))
    }
}

/// Clamp bound of the geometric term for `accel`'s scene (see [`VPL_CLAMP`]).
pub fn clamp_bound(accel: &PreparedScene) -> f32 {
    let b = accel.bvh.bounds();
    let r = 0.5 * (b.max - b.min).length() * VPL_CLAMP;
    if r > 0.0 {
        1.0 / (r * r)
    } else {
        f32::INFINITY
    }
}

impl Integrator<'_> {
    /// The irradiance at `sp` (shadow rays leaving from `up`) from the VPLs of pixel sample
    /// `sample`'s set (in `scratch.vpls`) with at most `max_bounces` bounces, one shadow
    /// segment each. The segments are set up for the whole set at once, branch-free in vector
    /// lanes, and tested against the scene's interior occluders together in the shared-origin
    /// [`crate::geometry::fan::Fan`] where the VPL lies on none of them (nothing can then sit
    /// at the segment's far end); the others, and every segment where the occluders are too
    /// many for the fan, ray by ray.
    pub(super) fn vpl_irradiance<I: Intersector>(
        &self,
        sp: &ShadingPoint,
        up: Vec3,
        sample: u64,
        max_bounces: u32,
        counts: &mut RayCounts,
        scratch: &mut Scratch,
    ) -> Vec3 {
        let bvh = &self.accel.bvh;
        let Scratch {
            vpls,
            fan,
            segments,
            blocked,
            weights,
            ..
        } = scratch;
        let Some(set) = vpls.set(sample) else {
            return Vec3::ZERO;
        };
        let occ = self.accel.interior_occluders();
        let m = set.vpls.len();
        weights.resize(m, 0.0);
        let (sx, sy, sz, st) = segments.lanes_mut(m);
        let (sx, sy, sz, st, ws) = (
            &mut sx[..m],
            &mut sy[..m],
            &mut sz[..m],
            &mut st[..m],
            &mut weights[..m],
        );
        let ([px, py, pz], [nx, ny, nz], [ox, oy, oz]) = (&set.p, &set.n, &set.off);
        let (px, py, pz, nx, ny, nz) = (&px[..m], &py[..m], &pz[..m], &nx[..m], &ny[..m], &nz[..m]);
        let (ox, oy, oz, bounces) = (&ox[..m], &oy[..m], &oz[..m], &set.bounces[..m]);
        let (g5, g2, clamp) = (gamma(5), gamma(2), vpls.clamp);
        for j in 0..m {
            // The geometric term between the exact points, clamped.
            let (wx, wy, wz) = (px[j] - sp.p.x, py[j] - sp.p.y, pz[j] - sp.p.z);
            let d2 = wx * wx + wy * wy + wz * wz;
            let cos_x = sp.n.x * wx + sp.n.y * wy + sp.n.z * wz;
            let cos_y = -(nx[j] * wx + ny[j] * wy + nz[j] * wz);
            let g = (cos_x * cos_y / (d2 * d2)).min(clamp);
            // `spawn_ray_to(up, sp.n, p, err, n)`, the far end's offset made once per VPL:
            // the segment must clearly leave one plane and approach the other.
            let (dx, dy, dz) = (ox[j] - up.x, oy[j] - up.y, oz[j] - up.z);
            let l1 = dx.abs() + dy.abs() + dz.abs();
            let leave = sp.n.x * dx + sp.n.y * dy + sp.n.z * dz;
            let arrive = -(nx[j] * dx + ny[j] * dy + nz[j] * dz);
            let ok = (cos_x > 0.0)
                & (cos_y > 0.0)
                & (d2 > 0.0)
                & (leave > g5 * l1)
                & (arrive > g5 * l1)
                & (bounces[j] <= max_bounces);
            let t_max = if arrive * 8.0 >= l1 {
                SHADOW_T_MAX
            } else {
                SHADOW_T_MAX - g2 * l1 / arrive
            };
            (sx[j], sy[j], sz[j]) = (dx, dy, dz);
            st[j] = if ok { t_max } else { 0.0 };
            ws[j] = if ok { g } else { 0.0 };
        }
        // Every segment is tested, those that do not count too (their weight is 0, and a
        // t_max of 0 blocks nothing): whether a VPL counts is a coin toss, and skipping the
        // others cost more in mispredicted branches than their tests in vector lanes.
        let k: usize = ws.iter().map(|&g| usize::from(g > 0.0)).sum();
        // The lanes below run over whole eights: the weights are padded with zeros (the
        // set's own weights are, too).
        let m8 = m.div_ceil(8) * 8;
        blocked.clear();
        blocked.resize(m8, false);
        if occ.is_empty() {
            // Nothing inside the scene can block: no segment is tested.
            counts.shadow_skipped += k as u64;
        } else if k > 0 {
            let fan_cands = vpls.fan_candidates.as_ref().filter(|_| I::WATERTIGHT);
            if let Some(cands) = fan_cands {
                fan.reset(up);
                for &c in cands {
                    fan.push(bvh.triangle(c));
                }
                fan.occlude(segments, &mut blocked[..m]);
            }
            counts.shadow += k as u64;
            // A VPL on an occluder (the fan could meet its own triangle at the segment's far
            // end), and every segment where the occluders are too many for the fan: ray by ray.
            let mut by_ray = |j: usize| {
                if weights[j] > 0.0 {
                    let d = Vec3::new(segments.x[j], segments.y[j], segments.z[j]);
                    blocked[j] = occ.any_hit::<I>(bvh, &Ray::new(up, d), segments.t_max[j]);
                }
            };
            if fan_cands.is_some() {
                set.on_occluder.iter().for_each(|&j| by_ray(j as usize));
            } else {
                (0..m).for_each(by_ray);
            }
        }
        weights.resize(m8, 0.0); // it held `m`: the padding is zeros
        // The unblocked segments' weights, summed in eight lanes per component (in a fixed
        // order, so the sum does not depend on the batch or the thread).
        let (b, g) = (&blocked[..m8], &weights[..m8]);
        let [wr, wg, wb] = &set.w;
        let (wr, wg, wb) = (&wr[..m8], &wg[..m8], &wb[..m8]);
        let mut acc = [[0.0f32; 8]; 3];
        for c in 0..m8 / 8 {
            // Lane `l` of six arrays at once: an index, not six zipped iterators.
            #[allow(clippy::needless_range_loop)]
            for l in 0..8 {
                let i = c * 8 + l;
                let g = if b[i] { 0.0 } else { g[i] };
                acc[0][l] += g * wr[i];
                acc[1][l] += g * wg[i];
                acc[2][l] += g * wb[i];
            }
        }
        let sum = |a: &[f32; 8]| a.iter().sum::<f32>();
        Vec3::new(sum(&acc[0]), sum(&acc[1]), sum(&acc[2]))
    }
}
