//! The two light-transport models of SPEC §3: how a hit's local terms combine.

use crate::geometry::lanes::{Lane, V3, zip};
use crate::lights::{AreaSource, LightTriangle, PointSource};
use crate::scene::{Scene, ShadingModel};
use glam::Vec3;
use std::f32::consts::FRAC_1_PI;

/// A material as the integrator uses it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MaterialParams {
    /// Albedo.
    pub albedo: Vec3,
    /// Mirror coefficient.
    pub ks: f32,
}

/// Everything about shading that can change without rebuilding the acceleration structure.
#[derive(Clone, Debug, PartialEq)]
pub struct ShadeParams {
    /// Shading model.
    pub model: ShadingModel,
    /// Ambient term.
    pub ambient: f32,
    /// Materials by index.
    pub materials: Vec<MaterialParams>,
}

impl ShadeParams {
    /// The scene's materials and ambient under `model`.
    pub fn from_scene(scene: &Scene, model: ShadingModel) -> Self {
        ShadeParams {
            model,
            ambient: scene.ambient,
            materials: scene
                .materials
                .iter()
                .map(|m| MaterialParams {
                    albedo: m.albedo,
                    ks: m.ks,
                })
                .collect(),
        }
    }
}

impl ShadeParams {
    /// The local (non-reflected) radiance of a hit, given the summed light term `direct`
    /// (classic: sum of D_l; physical: sum of irradiances E_l).
    #[inline]
    pub fn local(&self, m: &MaterialParams, direct: Vec3) -> Vec3 {
        Vec3::from(self.local_lanes(&m.albedo.to_array(), m.ks, &direct.to_array()))
    }

    /// [`Self::local`] over [`Lane`]s (one hit, or eight in vector lanes): the material's
    /// `albedo` and `ks` per lane.
    #[inline(always)]
    pub fn local_lanes<L: Lane>(&self, albedo: &V3<L>, ks: L, direct: &V3<L>) -> V3<L> {
        let amb = L::splat(self.ambient);
        match self.model {
            ShadingModel::Classic => zip(albedo, direct, |a, d| a * (amb + d)),
            ShadingModel::Physical => {
                let s = (L::splat(1.0) - ks) * L::splat(FRAC_1_PI);
                zip(albedo, direct, |a, d| s * a * d + a * amb)
            }
        }
    }

    /// What a ray that hits an area light's emitting side returns.
    #[inline]
    pub fn emitted(&self, light: &AreaSource) -> Vec3 {
        match self.model {
            ShadingModel::Classic => light.color,
            ShadingModel::Physical => light.radiance,
        }
    }

    /// The light term of an unoccluded point light at distance^2 `dist2` and cosine `cos`.
    #[inline]
    pub fn point_term(&self, l: &PointSource, cos: f32, dist2: f32) -> Vec3 {
        Vec3::from(self.point_term_lanes(l, cos, dist2))
    }

    /// [`Self::point_term`] over [`Lane`]s.
    #[inline(always)]
    pub fn point_term_lanes<L: Lane>(&self, l: &PointSource, cos: L, dist2: L) -> V3<L> {
        match self.model {
            ShadingModel::Classic => l.color.to_array().map(|c| L::splat(c) * cos),
            ShadingModel::Physical => {
                let s = cos / dist2;
                l.intensity.to_array().map(|c| L::splat(c) * s)
            }
        }
    }

    /// The scalar integrand of one area-light sample (before the light's scale).
    #[inline]
    pub fn area_integrand(&self, cos_x: f32, cos_y: f32, dist2: f32) -> f32 {
        match self.model {
            ShadingModel::Classic => cos_x,
            ShadingModel::Physical => cos_x * cos_y / dist2,
        }
    }

    /// What the mean of [`Self::area_integrand`] over a light triangle is multiplied by: the
    /// triangle's share of its light's area times the color (classic: an area average), or its
    /// area times the radiance (physical: an integral over the area).
    #[inline]
    pub fn area_scale(&self, lt: &LightTriangle, light: &AreaSource) -> Vec3 {
        match self.model {
            ShadingModel::Classic => light.color * lt.weight,
            ShadingModel::Physical => light.radiance * lt.area,
        }
    }
}
