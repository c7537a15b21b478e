//! Exact (noise-free) direct light from triangular area lights, occlusion included.
//!
//! From a shading point `p`, the visible part of a light triangle is the triangle, clipped to
//! the upper half-space of `p`'s normal, minus the union of the central projections (from `p`
//! onto the light's plane) of every occluder's part that lies inside the shadow volume (the cone
//! from `p` through the light, cut off at the light's plane). The occluders come from the BVH
//! ([`crate::visibility::classify`]), less the near faces of closed meshes (whose far faces
//! cast the same shadow, [`crate::prepared::ClosedShells`]); where the projections left do not
//! overlap (a convex mesh's far faces) they are holes of the light as they are, else the
//! polygon boolean is `i_overlay`'s. Then
//! - physical model: Lambert's closed form on each ring of the visible region, holes subtracting
//!   ([`crate::radiometry::lambert`]);
//! - classic model: the area average of `n.w` over the visible region, in closed form per ring
//!   ([`crate::radiometry::classic_ring_integral`]).

use crate::geometry::{ShadingPoint, Triangle};
use crate::prepared::PreparedScene;
use crate::radiometry::{
    classic_ring_integral, clip_to_half_space, clip_to_half_space_into, lambert,
};
use crate::scene::ShadingModel;
use crate::visibility::{Occluders, ShadowClass, class_of, occluder_candidates};
use glam::DVec3;
use i_overlay::core::fill_rule::FillRule;
use i_overlay::core::overlay_rule::OverlayRule;
use i_overlay::float::single::SingleFloatOverlay;

/// At most this many occluder rings are tested for pairwise overlap ([`pairwise_disjoint`]).
const DISJOINT_TEST_RINGS: usize = 16;

/// Reusable buffers of the exact integrator (one per thread).
#[derive(Default, Debug)]
pub struct ExactScratch {
    candidates: Vec<u32>,
    occluders: Vec<Vec<[f64; 2]>>,
    clip_a: Vec<DVec3>,
    clip_b: Vec<DVec3>,
    /// The shadow class [`visible`] found last (`None` where the light faces away or lies
    /// below the horizon, so no class applies).
    pub class: Option<ShadowClass>,
}

/// The part of a light triangle that a shading point sees, as rings relative to the point.
#[derive(Clone, Debug, PartialEq)]
pub enum Visible {
    /// Nothing (behind the light, below the horizon, or in umbra).
    None,
    /// The whole light above the horizon: one convex ring.
    Full(Vec<DVec3>),
    /// A region with holes: each shape is an outer ring followed by its holes.
    Partial(Vec<Vec<Vec<DVec3>>>),
}

/// The light triangle relative to `p` in f64, its unit normal (emitting side), and `p`'s height
/// above its plane; `None` when `p` is on or behind the emitting side.
fn light_frame(p: DVec3, light: &Triangle) -> Option<([DVec3; 3], DVec3, f64)> {
    let l = light.v.map(|v| v.as_dvec3() - p);
    let ln = (l[1] - l[0]).cross(l[2] - l[0]).normalize();
    let hp = -ln.dot(l[0]);
    (hp > 0.0 && hp.is_finite()).then_some((l, ln, hp))
}

/// What is already known of a light triangle's occluders at a shading point.
#[derive(Clone, Copy, Debug)]
pub enum Known<'a> {
    /// Nothing: gather the candidates from the BVH.
    Nothing,
    /// Nothing blocks it (e.g. [`PreparedScene::unblocked`], or a whole flat light found lit).
    Lit,
    /// Every occluder is among these (e.g. a flat light's candidates, found once for all its
    /// triangles).
    Among(&'a [u32]),
}

/// The visible region of `light` from `sp` (which lies on triangle `self_prim`), with the
/// occluders `occ` (those of the light, or every triangle of the scene).
pub fn visible(
    accel: &PreparedScene,
    occ: &Occluders,
    sp: &ShadingPoint,
    self_prim: u32,
    light: &Triangle,
    scratch: &mut ExactScratch,
) -> Visible {
    visible_known(accel, occ, sp, self_prim, light, Known::Nothing, scratch)
}

/// [`visible`], given what is `known` of the occluders.
pub fn visible_known(
    accel: &PreparedScene,
    occ: &Occluders,
    sp: &ShadingPoint,
    self_prim: u32,
    light: &Triangle,
    known: Known,
    scratch: &mut ExactScratch,
) -> Visible {
    let p = sp.p.as_dvec3();
    let n = sp.n.as_dvec3();
    scratch.class = None;
    let Some((l, ln, hp)) = light_frame(p, light) else {
        return Visible::None;
    };
    let base = clip_to_half_space(&l, n);
    if base.len() < 3 {
        return Visible::None;
    }
    match known {
        Known::Lit => {
            scratch.class = Some(ShadowClass::Lit);
            return Visible::Full(base);
        }
        Known::Among(c) => {
            scratch.candidates.clear();
            scratch.candidates.extend_from_slice(c);
        }
        // Every possible occluder (no gather cap): each is clipped below.
        Known::Nothing => occluder_candidates(
            &accel.bvh,
            occ,
            sp,
            self_prim,
            light,
            &mut scratch.candidates,
        ),
    }
    let class = class_of(&accel.bvh, sp.p, &light.v, &scratch.candidates);
    scratch.class = Some(class);
    match class {
        ShadowClass::Lit => return Visible::Full(base),
        ShadowClass::Umbra => return Visible::None,
        ShadowClass::Penumbra => {}
    }
    // The shadow volume's side planes (through p, normals pointing inward).
    let mut sides = [DVec3::ZERO; 3];
    for (k, m) in sides.iter_mut().enumerate() {
        let c = l[k].cross(l[(k + 1) % 3]);
        *m = if c.dot(l[(k + 2) % 3]) < 0.0 { -c } else { c };
    }
    // A frame on the light's plane for the 2D boolean.
    let e1 = (l[1] - l[0]).normalize();
    let e2 = ln.cross(e1);
    let to2 = |y: DVec3| [(y - l[0]).dot(e1), (y - l[0]).dot(e2)];
    // Two buffers the clips alternate between, and the rings kept in `occluders[..rings]`
    // (their allocations reused from point to point).
    let (mut a, mut b) = (
        std::mem::take(&mut scratch.clip_a),
        std::mem::take(&mut scratch.clip_b),
    );
    let mut rings = 0;
    // A closed mesh's near faces cast no shadow its far faces do not cast
    // ([`crate::prepared::ClosedShells`]).
    let light_bounds = crate::geometry::Bounds3::of_points(light.v);
    for &c in &scratch.candidates {
        let tri = accel.bvh.triangle(c);
        if accel.shells.redundant(c, tri, p, &light_bounds) {
            continue;
        }
        a.clear();
        a.extend(tri.v.iter().map(|v| v.as_dvec3() - p));
        for m in &sides {
            clip_to_half_space_into(&a, *m, &mut b);
            std::mem::swap(&mut a, &mut b);
        }
        clip_to_half_space_into(&a, n, &mut b);
        // In front of the light's plane: ln . (x - l0) >= 0, i.e. clip the translated polygon.
        a.clear();
        a.extend(b.iter().map(|x| *x - l[0]));
        clip_to_half_space_into(&a, ln, &mut b);
        for x in b.iter_mut() {
            *x += l[0];
        }
        if b.len() < 3 {
            continue;
        }
        if scratch.occluders.len() == rings {
            scratch.occluders.push(Vec::new());
        }
        // Central projection onto the light's plane: t x with ln . (t x - l0) = 0. Inside the
        // cone every point has ln . x < 0; a vertex at p itself has no direction and is dropped.
        let ring = &mut scratch.occluders[rings];
        ring.clear();
        ring.extend(b.iter().filter_map(|x| {
            let d = ln.dot(*x);
            (d < 0.0).then(|| to2(*x * (-hp / d)))
        }));
        if ring.len() < 3 {
            continue;
        }
        let area = signed_area(ring);
        if area == 0.0 || !area.is_finite() {
            continue;
        }
        // One orientation for all, so the non-zero fill rule makes their union.
        if area < 0.0 {
            ring.reverse();
        }
        rings += 1;
    }
    (scratch.clip_a, scratch.clip_b) = (a, b);
    let occluders = &scratch.occluders[..rings];
    if occluders.is_empty() {
        return Visible::Full(base);
    }
    let to3 = |q: &[f64; 2]| l[0] + e1 * q[0] + e2 * q[1];
    // Every projection lies inside `base` (clipped to the cone over the light and the horizon),
    // so where no two overlap the visible region is `base` with each one as a hole: no boolean.
    // The pairwise test is quadratic, so only a few rings (a convex mesh's far faces in one
    // shadow volume) take it; more go to the boolean, whose cost grows as n log n.
    let size = (l[1] - l[0]).length().max((l[2] - l[0]).length());
    if occluders.len() <= DISJOINT_TEST_RINGS && pairwise_disjoint(occluders, 1e-9 * size) {
        let mut shape = Vec::with_capacity(occluders.len() + 1);
        shape.push(base);
        shape.extend(occluders.iter().map(|r| r.iter().map(to3).collect()));
        return Visible::Partial(vec![shape]);
    }
    let mut subj: Vec<[f64; 2]> = base.iter().map(|y| to2(*y)).collect();
    if signed_area(&subj) < 0.0 {
        subj.reverse();
    }
    let shapes = subj.overlay(&occluders, OverlayRule::Difference, FillRule::NonZero);
    if shapes.is_empty() {
        return Visible::None;
    }
    Visible::Partial(
        shapes
            .iter()
            .map(|shape| {
                shape
                    .iter()
                    .map(|ring| ring.iter().map(to3).collect())
                    .collect()
            })
            .collect(),
    )
}

/// Whether no two of the counter-clockwise `rings` overlap by more than `eps` (in length): for
/// each pair, the line of some edge of one has that ring on its inner side and the other ring
/// on its outer side (the separating axis theorem for convex rings; touching along an edge
/// counts as apart). Both sides are checked, so a degenerate or non-convex ring can only make
/// the answer `false`, never a wrong `true`.
fn pairwise_disjoint(rings: &[Vec<[f64; 2]>], eps: f64) -> bool {
    let separates = |a: &[[f64; 2]], b: &[[f64; 2]]| {
        (0..a.len()).any(|i| {
            let (p, q) = (a[i], a[(i + 1) % a.len()]);
            let e = [q[0] - p[0], q[1] - p[1]];
            let len = e[0].hypot(e[1]);
            // Signed distance from the edge's line, positive inside (counter-clockwise).
            let side = |v: &[f64; 2]| (e[0] * (v[1] - p[1]) - e[1] * (v[0] - p[0])) / len;
            len > 0.0 && b.iter().all(|v| side(v) <= eps) && a.iter().all(|v| side(v) >= -eps)
        })
    };
    rings.iter().enumerate().all(|(i, a)| {
        rings[i + 1..]
            .iter()
            .all(|b| separates(a, b) || separates(b, a))
    })
}

fn signed_area(ring: &[[f64; 2]]) -> f64 {
    let mut s = 0.0;
    for i in 0..ring.len() {
        let (a, b) = (ring[i], ring[(i + 1) % ring.len()]);
        s += a[0] * b[1] - a[1] * b[0];
    }
    0.5 * s
}

/// Integrates a ring-additive measure over a visible region: outer rings add, holes subtract.
fn over_region(vis: &Visible, ring_value: impl Fn(&[DVec3]) -> f64) -> f64 {
    match vis {
        Visible::None => 0.0,
        Visible::Full(ring) => ring_value(ring),
        Visible::Partial(shapes) => shapes
            .iter()
            .map(|shape| {
                let mut rings = shape.iter();
                let outer = rings.next().map_or(0.0, |r| ring_value(r));
                outer - rings.map(|r| ring_value(r)).sum::<f64>()
            })
            .sum::<f64>()
            .max(0.0),
    }
}

/// Irradiance from a unit-radiance light over the visible region (Lambert's formula per ring).
pub fn irradiance(vis: &Visible, n: DVec3) -> f64 {
    over_region(vis, |r| lambert(r, n))
}

/// `integral of max(0, n.w) dA` over the visible region (not yet divided by the light's area).
pub fn classic_integral(vis: &Visible, n: DVec3, ln: DVec3) -> f64 {
    over_region(vis, |r| classic_ring_integral(r, n, ln))
}

/// The mean over `light` of the model's area integrand times visibility (what the sampled
/// estimator's `sum / N` estimates): classic `max(0, n.w) V` averaged over the area; physical
/// `cos cos / r^2 V` averaged over the area (irradiance from unit radiance over the area).
pub fn light_mean(
    accel: &PreparedScene,
    occ: &Occluders,
    sp: &ShadingPoint,
    self_prim: u32,
    light: &Triangle,
    model: ShadingModel,
    scratch: &mut ExactScratch,
) -> f64 {
    light_mean_known(
        accel,
        occ,
        sp,
        self_prim,
        light,
        model,
        Known::Nothing,
        scratch,
    )
}

/// [`light_mean`], given what is `known` of the occluders.
#[allow(clippy::too_many_arguments)]
pub fn light_mean_known(
    accel: &PreparedScene,
    occ: &Occluders,
    sp: &ShadingPoint,
    self_prim: u32,
    light: &Triangle,
    model: ShadingModel,
    known: Known,
    scratch: &mut ExactScratch,
) -> f64 {
    let vis = visible_known(accel, occ, sp, self_prim, light, known, scratch);
    if vis == Visible::None {
        return 0.0;
    }
    let v = light.v.map(|v| v.as_dvec3());
    let c = (v[1] - v[0]).cross(v[2] - v[0]);
    let area = 0.5 * c.length();
    let n = sp.n.as_dvec3();
    match model {
        ShadingModel::Physical => irradiance(&vis, n) / area,
        ShadingModel::Classic => classic_integral(&vis, n, c.normalize()) / area,
    }
}

#[cfg(test)]
mod tests;
