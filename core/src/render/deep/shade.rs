//! Re-shading: a [`DeepFilm`]'s terms times the coefficients new materials, ambient and light
//! colors give each chain, and what a change may not re-shade.

use super::DeepFilm;
use crate::render::RenderSettings;
use crate::scene::{LightMode, Scene, ShadingModel};
use crate::shading::ShadeParams;
use glam::Vec3;
use std::f32::consts::FRAC_1_PI;

/// Everything a re-shade may change: the model's materials and ambient, and per light of the
/// render's light mode the RGB factor of its terms (classic: its color; physical: color times
/// intensity or radiance).
#[derive(Clone, Debug, PartialEq)]
pub struct Reshade {
    /// Materials, ambient, model.
    pub shade: ShadeParams,
    /// Per light (points in point mode, area lights in area mode), its RGB factor.
    pub lights: Vec<Vec3>,
}

/// How a re-shaded image relates to a fresh render with the same settings.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Exactness {
    /// Equal (up to rounding).
    Exact,
    /// Equal in expectation: Russian roulette decided with the old `ks`, and the re-shade
    /// keeps its decisions with their `1 / q` weights (unbiased).
    InExpectation,
}

impl Reshade {
    /// The parameters `scene` renders with under `settings` (its model and light mode).
    pub fn from_scene(scene: &Scene, settings: &RenderSettings) -> Reshade {
        Reshade {
            shade: ShadeParams::from_scene(scene, settings.model),
            lights: scene_light_factors(scene, settings.light, settings.model),
        }
    }
}

/// [`crate::integrator::light_factors`] from the scene's own lights (the same products, so the
/// same numbers as the prepared lights').
pub fn scene_light_factors(scene: &Scene, mode: LightMode, model: ShadingModel) -> Vec<Vec3> {
    match mode {
        LightMode::Point => scene
            .point_lights
            .iter()
            .map(|l| match model {
                ShadingModel::Classic => l.color,
                ShadingModel::Physical => l.color * l.intensity,
            })
            .collect(),
        LightMode::Area => scene
            .area_lights
            .iter()
            .map(|l| match model {
                ShadingModel::Classic => l.color,
                ShadingModel::Physical => l.color * l.radiance,
            })
            .collect(),
    }
}

impl DeepFilm {
    /// Per chain, per slot: the RGB its value is multiplied by under `r` (chain-major).
    pub(crate) fn coefficients(&self, r: &Reshade) -> Vec<Vec3> {
        let lay = &self.layout;
        let s = lay.slots();
        let ls = lay.light_slots();
        let unit = [Vec3::X, Vec3::Y, Vec3::Z];
        let mut out = vec![Vec3::ZERO; self.chains.len() * s];
        for (c, &key) in self.chains.iter().enumerate() {
            let co = &mut out[c * s..(c + 1) * s];
            let mats = lay.materials(key);
            // The weight the path carried to its last vertex, as the integrator multiplies it.
            let mut w = 1.0f32;
            let params = |m: u32| r.shade.materials.get(m as usize).copied();
            for &m in mats.iter().take(mats.len().saturating_sub(1)) {
                w *= params(m).map_or(0.0, |p| p.ks);
            }
            // Emission reached after the chain's last vertex (a camera ray's, for the empty
            // chain) carries the weight times that vertex's ks.
            let w_emit = match mats.last() {
                Some(&m) => w * params(m).map_or(0.0, |p| p.ks),
                None => 1.0,
            };
            if let Some(&m) = mats.last() {
                let p = params(m).unwrap_or(crate::shading::MaterialParams {
                    albedo: Vec3::ZERO,
                    ks: 0.0,
                });
                let a = p.albedo;
                co[0] = w * (a * r.shade.ambient);
                let dir = match r.shade.model {
                    ShadingModel::Classic => w * a,
                    ShadingModel::Physical => w * ((1.0 - p.ks) * FRAC_1_PI * a),
                };
                for j in 0..ls {
                    co[lay.direct_slot() + j] = if lay.per_light {
                        dir * r.lights.get(j).copied().unwrap_or(Vec3::ZERO)
                    } else {
                        dir * unit[j]
                    };
                }
            }
            if lay.emission {
                for j in 0..ls {
                    co[lay.emission_slot() + j] = if lay.per_light {
                        w_emit * r.lights.get(j).copied().unwrap_or(Vec3::ZERO)
                    } else {
                        w_emit * unit[j]
                    };
                }
            }
        }
        out
    }

    /// Writes into `out`, per pixel of block `b` (row-major in the block), the sum of its
    /// samples under the coefficients `co` ([`Self::coefficients`]); false (and `out`
    /// untouched) for a block without terms.
    pub(crate) fn block_sums(&self, b: usize, co: &[Vec3], out: &mut [[f64; 3]]) -> bool {
        let Some(blk) = self.blocks[b].as_ref() else {
            return false;
        };
        // The common layouts with their slot count known to the compiler (unrolled inner
        // loop): one point light (2), one area light (3), two area lights (5).
        match self.layout.slots() {
            2 => sums::<2>(blk, co, out),
            3 => sums::<3>(blk, co, out),
            5 => sums::<5>(blk, co, out),
            s => sums_any(blk, s, co, out),
        }
        true
    }

    /// Whether going from `old` (what the terms were recorded with) to `new` can be re-shaded,
    /// and how exactly (`russian_roulette`: the render used it); the error says what must be
    /// retraced.
    pub fn check(
        &self,
        old: &Reshade,
        new: &Reshade,
        russian_roulette: bool,
    ) -> Result<Exactness, String> {
        if let Some(why) = &self.broken {
            return Err(format!("the deep framebuffer is incomplete: {why}"));
        }
        if old.shade.model != new.shade.model {
            return Err("the shading model changed".into());
        }
        if old.shade.materials.len() != new.shade.materials.len() {
            return Err("the materials changed in number".into());
        }
        if old.lights.len() != new.lights.len() {
            return Err("the lights changed in number".into());
        }
        let lay = &self.layout;
        // A material whose ks rises from 0 needs the reflection rays its vertices never traced
        // (unless no chain met it where a reflection could have followed).
        for (m, (o, n)) in old
            .shade
            .materials
            .iter()
            .zip(&new.shade.materials)
            .enumerate()
        {
            if o.ks <= 0.0 && n.ks > 0.0 {
                let met = self.chains.iter().any(|&k| {
                    let mats = lay.materials(k);
                    mats.iter()
                        .enumerate()
                        .any(|(d, &x)| x == m as u32 && (d as u32) < self.max_depth)
                });
                if met {
                    return Err(format!(
                        "material {m}'s ks was 0, so its reflection rays were never traced"
                    ));
                }
            }
        }
        for (l, (o, n)) in old.lights.iter().zip(&new.lights).enumerate() {
            if o == n {
                continue;
            }
            if !lay.per_light {
                return Err(format!(
                    "light {l}'s color changed, and the scene's many lights share one estimate"
                ));
            }
            if *o == Vec3::ZERO {
                return Err(format!(
                    "light {l} was black, so its terms were recorded as zero"
                ));
            }
        }
        let ks_changed = old
            .shade
            .materials
            .iter()
            .zip(&new.shade.materials)
            .any(|(o, n)| o.ks != n.ks);
        Ok(if russian_roulette && ks_changed {
            Exactness::InExpectation
        } else {
            Exactness::Exact
        })
    }
}

/// [`DeepFilm::block_sums`] for `S` slots per entry.
fn sums<const S: usize>(blk: &super::DeepBlock, co: &[Vec3], out: &mut [[f64; 3]]) {
    let (vals, _) = blk.vals.as_chunks::<S>();
    let (co, _) = co.as_chunks::<S>();
    let mut e = 0usize;
    for (o, w) in out.iter_mut().zip(blk.offsets.windows(2)) {
        let end = (w[1] as usize).min(vals.len()).min(blk.chains.len());
        let mut sum = Vec3::ZERO;
        while e < end {
            let v = &vals[e];
            if let Some(c) = co.get(blk.chains[e] as usize) {
                for k in 0..S {
                    sum += v[k] * c[k];
                }
            }
            e += 1;
        }
        *o = [sum.x as f64, sum.y as f64, sum.z as f64];
    }
}

/// [`DeepFilm::block_sums`] for any number of slots.
fn sums_any(blk: &super::DeepBlock, s: usize, co: &[Vec3], out: &mut [[f64; 3]]) {
    let mut vals = blk.vals.chunks_exact(s);
    let mut chains = blk.chains.iter();
    for (o, w) in out.iter_mut().zip(blk.offsets.windows(2)) {
        let mut sum = Vec3::ZERO;
        for _ in w[0]..w[1] {
            let (Some(&c), Some(v)) = (chains.next(), vals.next()) else {
                break;
            };
            let cv = &co[c as usize * s..c as usize * s + s];
            for (x, y) in v.iter().zip(cv) {
                sum += *x * *y;
            }
        }
        *o = [sum.x as f64, sum.y as f64, sum.z as f64];
    }
}
