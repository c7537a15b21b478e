//! What a path records for the deep framebuffer ([`crate::render::DeepFilm`]): the terms its
//! radiance is made of, before any material multiplies them.
//!
//! A path's radiance is a sum over its vertices of `W_k * local_k` plus the emission it reaches,
//! where `W_k` is the product of the `ks` met before vertex `k` (with Russian roulette's `1/q`)
//! and `local_k` is the shading model's combination of the vertex's albedo and `ks` with the
//! ambient term and the lights' terms. Everything but the materials is fixed by the geometry,
//! the seed and the light samples, so each vertex contributes *terms*: a chain key (the
//! materials met so far), a slot (ambient, one light's direct term, one light's emission) and a
//! material-free value. Summed per pixel and chain they re-shade the image for any materials
//! (`render::deep`).

use crate::lights::Lights;
use crate::scene::ShadingModel;
use glam::Vec3;

/// How the terms of a render are laid out: chain keys and value slots.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct DeepLayout {
    /// Bits per material in a chain key: vertex `k`'s material index `m` is stored as `m + 1`
    /// (never 0) in bits `bits * k ..`, counted from the most recent vertex, so a key's
    /// occupied fields are its chain and 0 is the empty chain (a camera ray).
    pub bits: u32,
    /// Lights of the render's light mode.
    pub lights: u32,
    /// One direct (and emission) slot per light, so light colors re-shade too; otherwise (a
    /// scene-wide light BVH mixes many lights in one estimate) three slots, the RGB of all
    /// lights together.
    pub per_light: bool,
    /// Whether emission slots exist (area lights are on).
    pub emission: bool,
}

/// Most lights that get a slot each.
pub const MAX_SLOTTED_LIGHTS: usize = 8;

impl DeepLayout {
    /// The layout for a render with `lights` on, `materials` materials and reflections to
    /// `max_depth`; an error says why the terms cannot be recorded.
    pub fn new(lights: &Lights, materials: usize, max_depth: u32) -> Result<DeepLayout, String> {
        let bits = (usize::BITS - materials.leading_zeros()).max(1);
        let vertices = max_depth as u64 + 1;
        if vertices * bits as u64 > 64 {
            return Err(format!(
                "{materials} materials with reflections to depth {max_depth} do not fit the deep \
                 framebuffer's 64-bit material chains (at most {} vertices of {bits} bits)",
                64 / bits
            ));
        }
        let n = lights.points.len() + lights.areas.len();
        let scene_wide = lights.groups.iter().any(|g| g.light.is_none());
        Ok(DeepLayout {
            bits,
            lights: n as u32,
            per_light: n <= MAX_SLOTTED_LIGHTS && !scene_wide,
            emission: !lights.areas.is_empty(),
        })
    }

    /// Value slots per light term kind: one per light, or RGB.
    #[inline]
    pub fn light_slots(&self) -> usize {
        if self.per_light {
            self.lights as usize
        } else {
            3
        }
    }

    /// Values per (pixel, chain) entry: ambient, the direct slots, the emission slots.
    #[inline]
    pub fn slots(&self) -> usize {
        1 + self.light_slots() * if self.emission { 2 } else { 1 }
    }

    /// Slot of the first direct term.
    #[inline]
    pub fn direct_slot(&self) -> usize {
        1
    }

    /// Slot of the first emission term.
    #[inline]
    pub fn emission_slot(&self) -> usize {
        1 + self.light_slots()
    }

    /// The key of `chain` extended by a vertex of material `m`.
    #[inline]
    pub fn push(&self, chain: u64, m: u32) -> u64 {
        (chain << self.bits) | (m as u64 + 1)
    }

    /// The materials of chain `key`, first vertex first.
    pub fn materials(&self, key: u64) -> Vec<u32> {
        let mask = (1u64 << self.bits) - 1;
        let mut out = Vec::new();
        let mut k = key;
        while k != 0 {
            out.push((k & mask) as u32 - 1);
            k = k.checked_shr(self.bits).unwrap_or(0);
        }
        out.reverse();
        out
    }
}

/// One recorded term.
#[derive(Clone, Copy, Debug)]
pub struct Term {
    /// The path's slot in its batch ([`super::Path::slot`]).
    pub path: u32,
    /// Chain key ([`DeepLayout::push`]).
    pub key: u64,
    /// Value slot.
    pub slot: u32,
    /// The material-free value.
    pub value: f32,
}

/// The terms of a batch of paths, filled by [`super::Integrator::step`] when present in
/// [`super::Scratch::record`].
#[derive(Clone, Debug)]
pub struct Recorder {
    /// Layout.
    pub layout: DeepLayout,
    /// Terms of the batch, in the order the paths produced them.
    pub terms: Vec<Term>,
    /// Per light, the RGB factor its terms carry (classic color, physical radiance or
    /// intensity): a light's term divided by it is the material- and color-free scalar.
    factors: Vec<Vec3>,
}

impl Recorder {
    /// A recorder for `layout`, the lights `lights` and `model`.
    pub fn new(layout: DeepLayout, lights: &Lights, model: ShadingModel) -> Recorder {
        Recorder {
            layout,
            terms: Vec::new(),
            factors: light_factors(lights, model),
        }
    }

    #[inline]
    pub(super) fn push(&mut self, path: u32, key: u64, slot: usize, value: f32) {
        self.terms.push(Term {
            path,
            key,
            slot: slot as u32,
            value,
        });
    }

    /// The scalar of light `l`'s term `t` (its RGB factor divided out; 0 for a black light).
    #[inline]
    pub(super) fn scalar(&self, l: usize, t: Vec3) -> f32 {
        let f = self.factors[l];
        let ff = f.dot(f);
        if ff > 0.0 { t.dot(f) / ff } else { 0.0 }
    }
}

/// Per light of `lights`, the RGB factor of its terms under `model` (points first: only one
/// kind is on at a time).
pub fn light_factors(lights: &Lights, model: ShadingModel) -> Vec<Vec3> {
    let points = lights.points.iter().map(|l| match model {
        ShadingModel::Classic => l.color,
        ShadingModel::Physical => l.intensity,
    });
    let areas = lights.areas.iter().map(|l| match model {
        ShadingModel::Classic => l.color,
        ShadingModel::Physical => l.radiance,
    });
    points.chain(areas).collect()
}
