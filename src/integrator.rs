//! Radiance along one camera ray: closest hit, direct light from every light that is on (with
//! shadow rays), mirror reflections weighted by `ks` up to the maximum depth.

use crate::accel::{Accel, Prim};
use crate::exact::{ExactScratch, LightIntegrator};
use crate::geometry::{
    Intersector, Ray, SHADOW_T_MAX, Triangle, offset_ray_origin, point_error, spawn_ray_to,
};
use crate::sampling::{PointSetKey, light_points, square_to_triangle};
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
}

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
    #[inline]
    pub fn spawn(&self, w: Vec3) -> Vec3 {
        offset_ray_origin(self.p, self.err, self.n, w)
    }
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

/// Reusable per-thread buffers.
#[derive(Default)]
pub struct Scratch {
    points: Vec<Vec2>,
    candidates: Vec<u32>,
    pool: Vec<u32>,
    exact: ExactScratch,
}

impl Integrator<'_> {
    /// Radiance along `ray` for pixel-sample `sample` of the pixel with hash `pixel`.
    pub fn radiance<I: Intersector>(
        &self,
        mut ray: Ray,
        pixel: u64,
        sample: u64,
        counts: &mut RayCounts,
        scratch: &mut Scratch,
    ) -> Vec3 {
        let bvh = &self.accel.bvh;
        let mut acc = Vec3::ZERO;
        let mut weight = 1.0f32;
        counts.primary += 1;
        for depth in 0..=self.settings.max_depth {
            let Some(hit) = bvh.closest::<I>(&ray, f32::INFINITY) else {
                break;
            };
            let tri = *bvh.triangle(hit.prim);
            match self.accel.prims[hit.prim as usize] {
                Prim::Emitter(i) => {
                    let lt = &self.accel.lights.area_tris[i as usize];
                    if lt.tri.n.dot(ray.d) < 0.0 {
                        acc += weight
                            * self
                                .shade
                                .emitted(&self.accel.lights.areas[lt.light as usize]);
                    }
                    break;
                }
                Prim::Surface(m) => {
                    let mat = &self.shade.materials[m as usize];
                    let sp = ShadingPoint::on(&tri, hit.tri.b1, hit.tri.b2, ray.d);
                    let direct = self.direct::<I>(
                        &sp,
                        hit.prim,
                        PointSetKey {
                            pixel,
                            sample,
                            stream: depth as u64,
                        },
                        counts,
                        scratch,
                    );
                    acc += weight * self.shade.local(mat, direct);
                    // Skip reflection rays that cannot contribute.
                    if mat.ks <= 0.0 || depth == self.settings.max_depth {
                        break;
                    }
                    weight *= mat.ks;
                    let r = ray.d - 2.0 * ray.d.dot(sp.n) * sp.n;
                    ray = Ray::new(sp.spawn(r), r);
                    counts.reflection += 1;
                }
            }
        }
        acc
    }

    /// The summed light term at a shading point (classic D or physical E, per SPEC §3).
    pub fn direct<I: Intersector>(
        &self,
        sp: &ShadingPoint,
        self_prim: u32,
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
            let o = sp.spawn(w);
            counts.shadow += 1;
            let ray = Ray::new(o, l.p - o);
            let blocked = if self.settings.classify_shadows {
                // Only the triangles that can ever block this light need testing.
                self.accel.point_occluders[li]
                    .bvh
                    .any_hit::<I>(&ray, SHADOW_T_MAX)
            } else {
                bvh.any_hit::<I>(&ray, SHADOW_T_MAX)
            };
            if !blocked {
                total += self.shade.point_term(l, cos_raw / dist2.sqrt(), dist2);
            }
        }
        let n = self.settings.light_samples as usize;
        if lights.area_tris.is_empty() || n == 0 {
            return total;
        }
        scratch.points.resize(n, Vec2::ZERO);
        let light_bounds = &self.accel.area_light_bounds;
        let mut pool_light = None;
        for (li, lt) in lights.area_tris.iter().enumerate() {
            let tri = &lt.tri;
            // Behind the emitting side, or the whole light below the horizon: nothing arrives.
            if tri.n.dot(sp.p - tri.v[0]) <= 0.0 || tri.v.iter().all(|v| sp.n.dot(*v - sp.p) <= 0.0)
            {
                continue;
            }
            // Exact hook: the visible polygons replace the shadow rays (SPEC §3's integral itself).
            if self.settings.light_integrator == LightIntegrator::Exact {
                let m = crate::exact::light_mean(
                    self.accel,
                    sp,
                    self_prim,
                    tri,
                    self.shade.model,
                    &mut scratch.exact,
                );
                total += self.shade.area_scale(lt, &lights.areas[lt.light as usize]) * m as f32;
                continue;
            }
            // Only samples above the horizon are traced, so every shadow ray leaves on the side
            // of the normal: one origin serves them all.
            let o = sp.spawn(sp.n);
            let light = &lights.areas[lt.light as usize];
            let class = if self.settings.classify_shadows {
                // One box query per light and shading point, shared by the light's triangles.
                if pool_light != Some(lt.light) {
                    pool_light = Some(lt.light);
                    let occ = &self.accel.area_occluders[lt.light as usize];
                    let (lo, hi) = light_bounds[lt.light as usize];
                    scratch.pool.clear();
                    occ.bvh
                        .query_box(sp.p.min(lo), sp.p.max(hi), |_, _| true, &mut scratch.pool);
                    for c in scratch.pool.iter_mut() {
                        *c = occ.prims[*c as usize];
                    }
                }
                shadow::classify_among(
                    self.accel,
                    &scratch.pool,
                    sp,
                    self_prim,
                    tri,
                    &mut scratch.candidates,
                )
            } else {
                ShadowClass::Penumbra
            };
            match class {
                ShadowClass::Umbra => {
                    counts.shadow_skipped += n as u64;
                    continue;
                }
                ShadowClass::Lit => {
                    // Noise-free: Lambert's formula (physical) or a quadrature of the smooth
                    // integrand max(0, n.w) (classic) over the horizon-clipped triangle.
                    counts.shadow_skipped += n as u64;
                    total += match self.shade.model {
                        ShadingModel::Physical => {
                            light.radiance * shadow::unoccluded_irradiance_f32(sp.p, sp.n, tri)
                        }
                        ShadingModel::Classic => {
                            self.shade.area_scale(lt, light) * unoccluded_classic_fast(sp, tri)
                        }
                    };
                    continue;
                }
                _ => {}
            }
            let key = PointSetKey {
                stream: key.stream * 1024 + li as u64,
                ..key
            };
            light_points(self.settings.sampler, key, &mut scratch.points);
            let candidates = &scratch.candidates;
            let mut sum = 0.0f32;
            for u in &scratch.points {
                let [b0, b1, b2] = square_to_triangle(u.x, u.y);
                let y = tri.point(b1, b2);
                let w = y - sp.p;
                let dist2 = w.length_squared();
                let inv_len = dist2.sqrt().recip();
                let cos_x = sp.n.dot(w) * inv_len;
                if cos_x <= 0.0 {
                    continue;
                }
                let cos_y = -tri.n.dot(w) * inv_len;
                let err = point_error(&tri.v, b0, b1, b2);
                let Some((ray, t_max)) = spawn_ray_to(o, sp.n, y, err, tri.n) else {
                    continue;
                };
                counts.shadow += 1;
                let visible = if self.settings.classify_shadows {
                    // Only the possible occluders can block this segment.
                    let pre = I::prepare(&ray);
                    !candidates
                        .iter()
                        .any(|&c| I::intersect(bvh.triangle(c), &ray, &pre, t_max).is_some())
                } else {
                    !bvh.any_hit::<I>(&ray, t_max)
                };
                if visible {
                    sum += self.shade.area_integrand(cos_x, cos_y, dist2);
                }
            }
            total += self.shade.area_scale(lt, light) * (sum / n as f32);
        }
        total
    }
}

/// The classic model's fully-lit value (area average of `max(0, n.w)` over the light triangle):
/// where the whole triangle is above the horizon the integrand is smooth and a 16-point Gauss
/// product rule is accurate to about 1e-6 unless the light is very close, in which case (and
/// for a triangle the horizon cuts) the adaptive exact quadrature takes over.
fn unoccluded_classic_fast(sp: &ShadingPoint, tri: &Triangle) -> f32 {
    use std::sync::OnceLock;
    static RULE: OnceLock<crate::exact::quadrature::TriangleRule> = OnceLock::new();
    let r = tri.v.map(|v| (v - sp.p).as_dvec3());
    let n = sp.n.as_dvec3();
    let near = r.iter().map(|v| v.length()).fold(f64::INFINITY, f64::min);
    let size = (r[1] - r[0])
        .length()
        .max((r[2] - r[0]).length())
        .max((r[2] - r[1]).length());
    if r.iter().all(|v| n.dot(*v) > 0.0) && size < near {
        let rule = RULE.get_or_init(|| crate::exact::quadrature::TriangleRule::new(4));
        rule.mean(r[0], r[1], r[2], &|y| n.dot(y) / y.length()) as f32
    } else {
        crate::exact::unoccluded_classic(sp.p, sp.n, tri) as f32
    }
}
