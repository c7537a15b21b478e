//! Direct light at a shading point: point lights by one shadow ray each (or none where the
//! surface is known unblocked), area lights per light by classification (lit: closed form;
//! umbra: nothing; penumbra: shadow rays, [`super::area`]) or exactly ([`super::exact`]).

use super::group::Visibility;
use super::{Integrator, LightIntegrator, RayCounts, Scratch, class_bits};
use crate::geometry::{Intersector, Ray, SHADOW_T_MAX, ShadingPoint, Triangle};
use crate::lights::{AreaSource, LightPolygon, MAX_POLYGON};
use crate::radiometry::{classic_mean_parallelogram, lambert_polygon_f32};
use crate::sampling::PointSetKey;
use crate::scene::ShadingModel;
use crate::visibility::{self, ShadowClass};
use glam::{Vec2, Vec3};

/// The [`class_bits`] of the shadow class the exact integrator found (none: no bits).
fn exact_class_bits(class: Option<ShadowClass>) -> u8 {
    match class {
        Some(ShadowClass::Lit) => class_bits::LIT,
        Some(ShadowClass::Penumbra) => class_bits::PENUMBRA,
        Some(ShadowClass::Umbra) => class_bits::UMBRA,
        None => 0,
    }
}

/// Whether light triangle `tri` can send light to `sp`: `sp` is on its emitting side and some
/// vertex is above `sp`'s horizon.
fn faces(sp: &ShadingPoint, tri: &Triangle) -> bool {
    tri.n.dot(sp.p - tri.v[0]) > 0.0 && tri.v.iter().any(|v| sp.n.dot(*v - sp.p) > 0.0)
}

impl Integrator<'_> {
    /// The summed light term at a shading point (classic D or physical E, per SPEC §3).
    /// `self_prim` is the triangle `sp` lies on (its BVH input index): the classification
    /// leaves it out, and trusts [`PreparedScene::unblocked`] for it.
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
    pub(super) fn direct_from<I: Intersector>(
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
        // Each light's term separately, for the deep framebuffer (per-light slots).
        let per_light = scratch.record.as_ref().is_some_and(|r| r.layout.per_light);
        scratch.light_terms.clear();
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
                    self.accel.point_occluders[li].any_hit::<I>(bvh, &ray, SHADOW_T_MAX)
                } else {
                    bvh.any_hit::<I>(&ray, SHADOW_T_MAX)
                }
            };
            if blocked {
                scratch.classes |= class_bits::UMBRA;
            } else {
                scratch.classes |= class_bits::LIT;
                let t = self.shade.point_term(l, cos_raw / dist2.sqrt(), dist2);
                total += t;
                if per_light {
                    scratch.light_terms.push((li as u32, t));
                }
            }
        }
        let n = self.settings.light_samples as usize;
        if lights.area_tris.is_empty() || n == 0 {
            return total;
        }
        scratch.points.resize(n, Vec2::ZERO);
        let exact = self.settings.light_integrator == LightIntegrator::Exact;
        let first_area = lights.points.len() as u32;
        for (light, range) in self.accel.area_ranges.iter().enumerate() {
            let t = self.area_light_term::<I>(
                sp, up, self_prim, bary, light, range, exact, key, counts, scratch,
            );
            if t != Vec3::ZERO {
                total += t;
                if per_light {
                    scratch.light_terms.push((first_area + light as u32, t));
                }
            }
        }
        if !exact && let Some(g) = lights.groups.iter().position(|g| g.light.is_none()) {
            total += self.light_group::<I>(
                sp,
                up,
                self_prim,
                bary,
                g,
                Visibility::PerLight,
                key,
                counts,
                scratch,
            );
        }
        total
    }

    /// The light term of area light `light` (triangles `range` of the light triangles) at
    /// `sp` ([`Self::direct_from`]'s arguments).
    #[allow(clippy::too_many_arguments)]
    fn area_light_term<I: Intersector>(
        &self,
        sp: &ShadingPoint,
        up: Vec3,
        self_prim: u32,
        bary: Option<(f32, f32)>,
        light: usize,
        range: &std::ops::Range<usize>,
        exact: bool,
        key: PointSetKey,
        counts: &mut RayCounts,
        scratch: &mut Scratch,
    ) -> Vec3 {
        let lights = &self.accel.lights;
        let n = self.settings.light_samples as usize;
        // Behind the emitting side, or the whole triangle below the horizon: nothing arrives.
        let faces = |tri: &Triangle| faces(sp, tri);
        let mut total = Vec3::ZERO;
        if !exact && let Some(g) = lights.group_of[light] {
            // Sampled through its light BVH (the scene-wide group after this loop).
            if lights.groups[g as usize].light.is_some() {
                total +=
                    self.large_light::<I>(sp, up, self_prim, bary, light, g, key, counts, scratch);
            }
            return total;
        }
        let occ = &self.accel.area_occluders[light];
        let (tris, first) = lights.sampling_triangles(light, range.clone());
        if exact {
            return self.exact_light_term(sp, self_prim, bary, light, tris, scratch);
        }
        let poly = self.accel.area_polygons[light]
            .as_ref()
            .filter(|_| self.settings.classify_shadows && !exact);
        let Some(poly) = poly else {
            for (k, lt) in tris.iter().enumerate() {
                if !faces(&lt.tri) {
                    continue;
                }
                let class = if self.settings.classify_shadows
                    && self.accel.unblocked(light, self_prim, bary)
                {
                    ShadowClass::Lit
                } else if self.settings.classify_shadows {
                    // BVH traversal of the light's occluders with the shadow volume itself
                    // as the node test: only boxes the volume can reach are opened.
                    visibility::classify(
                        &self.accel.bvh,
                        occ,
                        sp,
                        self_prim,
                        &lt.tri,
                        &mut scratch.candidates,
                    )
                } else {
                    ShadowClass::Penumbra
                };
                total +=
                    self.area_triangle::<I>(sp, up, lt, first + k, class, key, counts, scratch);
            }
            return total;
        };
        // A flat light: one volume (the pyramid over its polygon) classifies all its
        // triangles unless it is in penumbra; then each triangle is classified among the
        // polygon's candidates.
        if !tris.iter().any(|lt| faces(&lt.tri)) {
            return total;
        }
        // Nothing can block the light from anywhere on this triangle: no classification.
        let poly_class = self.polygon_class(sp, self_prim, bary, light, poly, scratch);
        if poly_class == ShadowClass::Lit
            && scratch.defer_lit
            && self.shade.model == ShadingModel::Physical
            && poly.verts.len() == 4
            && poly.verts.iter().all(|v| sp.n.dot(*v - sp.p) > 0.0)
        {
            // `lit_polygon`'s case, evaluated later by the caller (`Scratch::defer_lit`).
            scratch.classes |= class_bits::LIT;
            counts.shadow_skipped += (n * tris.len()) as u64;
            scratch.deferred_lit.push(light as u32);
            return Vec3::ZERO;
        }
        if poly_class == ShadowClass::Lit
            && let Some(v) = self.lit_polygon(sp, poly, &lights.areas[light])
        {
            // The closed form over the whole polygon (every triangle faces the point).
            scratch.classes |= class_bits::LIT;
            counts.shadow_skipped += (n * tris.len()) as u64;
            return v;
        }
        for (k, lt) in tris.iter().enumerate() {
            if !faces(&lt.tri) {
                continue;
            }
            // In penumbra the polygon's candidates serve each triangle: they hold every
            // occluder of every triangle, so no per-triangle classification is needed
            // (README, Skipping, says why none is made).
            let class = poly_class;
            if class == ShadowClass::Penumbra {
                scratch.candidates.clear();
                scratch
                    .candidates
                    .extend_from_slice(&scratch.poly_candidates);
            }
            total += self.area_triangle::<I>(sp, up, lt, first + k, class, key, counts, scratch);
        }
        total
    }

    /// The class of flat light `light` (outline `poly`) as a whole at `sp`: lit without a
    /// search where nothing can block it from `sp`'s triangle or cell, else by one shadow
    /// volume over the polygon (its candidates left in `scratch.poly_candidates`).
    fn polygon_class(
        &self,
        sp: &ShadingPoint,
        self_prim: u32,
        bary: Option<(f32, f32)>,
        light: usize,
        poly: &LightPolygon,
        scratch: &mut Scratch,
    ) -> ShadowClass {
        if self.accel.unblocked(light, self_prim, bary) {
            return ShadowClass::Lit;
        }
        visibility::classify_polygon(
            &self.accel.bvh,
            &self.accel.area_occluders[light],
            sp,
            self_prim,
            poly,
            &mut scratch.poly_candidates,
        )
    }

    /// The exact light term of area light `light` (its triangles `tris`) at `sp`: the
    /// visible polygons replace the shadow rays (SPEC §3's integral itself). Where the light
    /// is known unblocked from `sp`'s triangle no occluder is looked for; a flat light is
    /// classified once as a whole (lit: every triangle whole; umbra: nothing), and in
    /// penumbra its candidates serve each triangle.
    fn exact_light_term(
        &self,
        sp: &ShadingPoint,
        self_prim: u32,
        bary: Option<(f32, f32)>,
        light: usize,
        tris: &[crate::lights::LightTriangle],
        scratch: &mut Scratch,
    ) -> Vec3 {
        use super::exact::Known;
        let lights = &self.accel.lights;
        let occ = &self.accel.area_occluders[light];
        let classify = self.settings.classify_shadows;
        let faces = |tri: &Triangle| faces(sp, tri);
        if !tris.iter().any(|lt| faces(&lt.tri)) {
            return Vec3::ZERO;
        }
        let class = if !classify {
            None
        } else if let Some(poly) = self.accel.area_polygons[light].as_ref() {
            Some(self.polygon_class(sp, self_prim, bary, light, poly, scratch))
        } else if self.accel.unblocked(light, self_prim, bary) {
            Some(ShadowClass::Lit)
        } else {
            None
        };
        if class == Some(ShadowClass::Umbra) {
            scratch.classes |= class_bits::UMBRA;
            return Vec3::ZERO;
        }
        // A whole flat light seen unblocked: its closed form once over its polygon, which its
        // triangles tile, so it equals the per-triangle terms' sum (physical: Lambert's
        // formula; classic: the integral of n.w over the polygon over its area).
        if class == Some(ShadowClass::Lit)
            && let Some(poly) = self.accel.area_polygons[light].as_ref()
        {
            let l = &lights.areas[light];
            // The polygon wholly above the horizon, as the sampled integrator's lit points:
            // physical, Lambert's formula in f32 vector lanes (within 2e-6 of f64, tested in
            // `radiometry::lambert`); classic, a parallelogram farther than its size, the
            // 16-point Gauss rule in f32 (within 4e-6 of the closed form, tested in
            // `radiometry::classic`). The f64 formulas below take the rest.
            if let Some(v) = self.lit_polygon(sp, poly, l) {
                scratch.classes |= class_bits::LIT;
                return v;
            }
            let p = sp.p.as_dvec3();
            let n = sp.n.as_dvec3();
            let verts: Vec<glam::DVec3> = poly.verts.iter().map(|v| v.as_dvec3() - p).collect();
            let ring = crate::radiometry::clip_to_half_space(&verts, n);
            scratch.classes |= class_bits::LIT;
            return match self.shade.model {
                ShadingModel::Physical => l.radiance * crate::radiometry::lambert(&ring, n) as f32,
                ShadingModel::Classic => {
                    let ln = poly.n.as_dvec3();
                    let mean = crate::radiometry::classic_ring_integral(&ring, n, ln) / poly.area;
                    l.color * mean as f32
                }
            };
        }
        // A convex emitter seen unblocked: Lambert's formula over its silhouette (in f64, as
        // the per-triangle terms it equals).
        if class == Some(ShadowClass::Lit)
            && self.shade.model == ShadingModel::Physical
            && let Some(sil) = &self.accel.area_silhouettes[light]
            && sil.horizon_edges(
                sp.p,
                sp.n,
                &mut scratch.silhouette_ids,
                &mut scratch.silhouette_pairs,
                &mut scratch.silhouette_edges64,
            )
        {
            scratch.classes |= class_bits::LIT;
            let e = crate::radiometry::lambert_edges(&scratch.silhouette_edges64, sp.n.as_dvec3());
            return lights.areas[light].radiance * e as f32;
        }
        // A flat light in penumbra (or not classified): one visible region over its polygon,
        // which holds its triangles' regions (one gather and one boolean, not one per
        // triangle; the sum of their terms, as above).
        if let Some(poly) = self.accel.area_polygons[light].as_ref() {
            // The classification's candidates, unless its gather stopped at its cap: then the
            // list is not complete and the polygon gathers its own, every one.
            let known = match class {
                Some(_) if scratch.poly_candidates.len() <= visibility::GATHER_CAP => {
                    Known::Among(&scratch.poly_candidates)
                }
                _ => Known::Nothing,
            };
            let m = super::exact::light_mean_polygon(
                self.accel,
                occ,
                sp,
                self_prim,
                poly,
                self.shade.model,
                known,
                &mut scratch.exact,
            );
            scratch.classes |= exact_class_bits(scratch.exact.class);
            let l = &lights.areas[light];
            return match self.shade.model {
                ShadingModel::Physical => l.radiance * (poly.area * m) as f32,
                ShadingModel::Classic => l.color * m as f32,
            };
        }
        let mut total = Vec3::ZERO;
        for lt in tris {
            if !faces(&lt.tri) {
                continue;
            }
            // (Only a flat light is classified in penumbra, and it was served above.)
            let known = if class == Some(ShadowClass::Lit) {
                Known::Lit
            } else {
                Known::Nothing
            };
            let m = super::exact::light_mean_known(
                self.accel,
                occ,
                sp,
                self_prim,
                &lt.tri,
                self.shade.model,
                known,
                &mut scratch.exact,
            );
            total += self.shade.area_scale(lt, &lights.areas[light]) * m as f32;
            scratch.classes |= exact_class_bits(scratch.exact.class);
        }
        total
    }

    /// The light term of a light sampled through its own BVH (more than
    /// [`crate::lights::SEED_RULE_TRIANGLES`] triangles that do not tile a flat polygon): no
    /// shadow ray where nothing can block it, else each sample's ray against its occluders;
    /// or, physical, a convex light that fills its bounding sphere, seen from outside it,
    /// through the sphere's cone of directions ([`super::cone`]).
    #[allow(clippy::too_many_arguments)]
    fn large_light<I: Intersector>(
        &self,
        sp: &ShadingPoint,
        up: Vec3,
        self_prim: u32,
        bary: Option<(f32, f32)>,
        light: usize,
        g: u32,
        key: PointSetKey,
        counts: &mut RayCounts,
        scratch: &mut Scratch,
    ) -> Vec3 {
        if self.shade.model == ShadingModel::Physical
            && let Some(cone) = &self.accel.area_cones[light]
            && let Some(v) =
                self.cone_light::<I>(sp, up, self_prim, bary, light, cone, key, counts, scratch)
        {
            return v;
        }
        let vis = if self.settings.classify_shadows && self.accel.unblocked(light, self_prim, bary)
        {
            Visibility::Free
        } else {
            Visibility::PerLight
        };
        self.light_group::<I>(
            sp, up, self_prim, bary, g as usize, vis, key, counts, scratch,
        )
    }

    /// The light term of a flat light seen whole and unblocked from `sp`, when the polygon
    /// allows a closed form at least as accurate as the per-triangle ones (its triangles' terms
    /// add up to it): wholly above the horizon, Lambert's formula over the polygon (physical),
    /// or the 16-point Gauss rule over a parallelogram farther than its size (classic).
    fn lit_polygon(
        &self,
        sp: &ShadingPoint,
        poly: &LightPolygon,
        light: &AreaSource,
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
            ShadingModel::Physical => Some(light.radiance * lambert_polygon_f32(&r[..k], sp.n)),
            ShadingModel::Classic => {
                let [c, e1, e2] = poly.parallelogram?;
                let c = c - sp.p;
                // The nearest vertex's distance with one square root: a correctly rounded
                // root is monotone, so this is the least of the vertices' `length()`s, bit
                // for bit.
                let near = r[..k]
                    .iter()
                    .map(|v| v.length_squared())
                    .fold(f32::INFINITY, f32::min)
                    .sqrt();
                (poly.diagonal < near)
                    .then(|| light.color * classic_mean_parallelogram(c, e1, e2, sp.n))
            }
        }
    }
}
