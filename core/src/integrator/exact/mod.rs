//! Exact (noise-free) direct light from triangular area lights, occlusion included.
//!
//! From a shading point `p`, the visible part of a light triangle is the triangle, clipped to
//! the upper half-space of `p`'s normal, minus the union of the central projections (from `p`
//! onto the light's plane) of every occluder's part that lies inside the shadow volume (the cone
//! from `p` through the light, cut off at the light's plane). The occluders come from the BVH
//! ([`crate::visibility::classify`]), less the near faces of closed meshes (whose far faces
//! cast the same shadow, [`crate::prepared::ClosedShells`]); where the projections left do not
//! overlap (a convex mesh's far faces) they are holes of the light as they are, else the
//! polygon boolean is `i_overlay`'s, given their union's boundary (neighbouring faces' shared
//! edges cancelled, [`boundary_loops`]). Then
//! - physical model: Lambert's closed form on each ring of the visible region, holes subtracting
//!   ([`crate::radiometry::lambert`]);
//! - classic model: the area average of `n.w` over the visible region, in closed form per ring
//!   ([`crate::radiometry::classic_ring_integral`]).

use crate::geometry::{ShadingPoint, Triangle};
use crate::lights::{LightPolygon, MAX_POLYGON};
use crate::prepared::PreparedScene;
use crate::radiometry::{
    classic_ring_integral, clip_to_half_space, clip_to_half_space_into, lambert,
};
use crate::scene::ShadingModel;
use crate::visibility::{
    Occluders, ShadowClass, class_of, occluder_candidates, polygon_occluder_candidates,
};
use glam::{DVec3, Vec3};
use i_overlay::core::fill_rule::FillRule;
use i_overlay::core::overlay_rule::OverlayRule;
use i_overlay::float::single::SingleFloatOverlay;
use rustc_hash::FxHashMap;

/// A 2D point by its coordinates' bits.
type Key = (u64, u64);

/// At most this many occluder rings are tested for pairwise overlap ([`pairwise_disjoint`]).
const DISJOINT_TEST_RINGS: usize = 16;

/// How much wider than the light the cone that occluders are cut to is ([`visible_known`]).
const CONE_MARGIN: f64 = 3.0;

/// Reusable buffers of the exact integrator (one per thread).
#[derive(Default, Debug)]
pub struct ExactScratch {
    candidates: Vec<u32>,
    occluders: Vec<Vec<[f64; 2]>>,
    clip_a: Vec<DVec3>,
    clip_b: Vec<DVec3>,
    loops: Vec<Vec<[f64; 2]>>,
    open_edges: FxHashMap<(Key, Key), i32>,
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

/// The light's vertices relative to `p` in f64 (the first `verts.len()`), its unit normal
/// (emitting side: a triangle's winding, a polygon's `emit`), and `p`'s height above its
/// plane; `None` when `p` is on or behind the emitting side.
fn light_frame(p: DVec3, verts: &[Vec3], emit: Vec3) -> Option<([DVec3; MAX_POLYGON], DVec3, f64)> {
    debug_assert!((3..=MAX_POLYGON).contains(&verts.len()));
    // (A fixed array: this runs at every exact shading point.)
    let mut buf = [DVec3::ZERO; MAX_POLYGON];
    for (b, v) in buf.iter_mut().zip(verts) {
        *b = v.as_dvec3() - p;
    }
    let l = &buf[..verts.len()];
    let ln = if l.len() == 3 {
        (l[1] - l[0]).cross(l[2] - l[0]).normalize()
    } else {
        // Newell's normal of the convex polygon, toward the emitting side.
        let s = (0..l.len()).fold(DVec3::ZERO, |s, i| s + l[i].cross(l[(i + 1) % l.len()]));
        let s = s.normalize();
        if s.dot(emit.as_dvec3()) < 0.0 { -s } else { s }
    };
    let hp = -ln.dot(l[0]);
    (hp > 0.0 && hp.is_finite()).then_some((buf, ln, hp))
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
    let gather =
        |out: &mut Vec<u32>| occluder_candidates(&accel.bvh, occ, sp, self_prim, light, out);
    visible_in(accel, sp, &light.v, light.n, known, gather, scratch)
}

/// [`visible_known`] for a flat light's convex polygon `poly` (which its triangles tile): one
/// gather and one boolean for the whole light, whose region then holds every triangle's.
pub fn visible_polygon(
    accel: &PreparedScene,
    occ: &Occluders,
    sp: &ShadingPoint,
    self_prim: u32,
    poly: &LightPolygon,
    known: Known,
    scratch: &mut ExactScratch,
) -> Visible {
    let gather =
        |out: &mut Vec<u32>| polygon_occluder_candidates(&accel.bvh, occ, sp, self_prim, poly, out);
    visible_in(accel, sp, &poly.verts, poly.n, known, gather, scratch)
}

/// The visible region of the convex light `verts` (emitting toward `emit`) from `sp`, its
/// occluders `known` or else listed by `gather`.
fn visible_in(
    accel: &PreparedScene,
    sp: &ShadingPoint,
    verts: &[Vec3],
    emit: Vec3,
    known: Known,
    gather: impl FnOnce(&mut Vec<u32>),
    scratch: &mut ExactScratch,
) -> Visible {
    let p = sp.p.as_dvec3();
    let n = sp.n.as_dvec3();
    scratch.class = None;
    let Some((buf, ln, hp)) = light_frame(p, verts, emit) else {
        return Visible::None;
    };
    let l = &buf[..verts.len()];
    let base = clip_to_half_space(l, n);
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
        Known::Nothing => gather(&mut scratch.candidates),
    }
    let class = class_of(&accel.bvh, sp.p, verts, &scratch.candidates);
    scratch.class = Some(class);
    match class {
        ShadowClass::Lit => return Visible::Full(base),
        ShadowClass::Umbra => return Visible::None,
        ShadowClass::Penumbra => {}
    }
    // The side planes (through p, normals pointing inward) of a cone over the light enlarged
    // [`CONE_MARGIN`] times about its centroid. Occluders are cut only where they leave that
    // cone, so where the light's own cone crosses a fine mesh its faces stay whole (their
    // shared edges cancel, [`boundary_loops`]) and no cut runs along the light's edges: such a
    // cut, a polyline within rounding of the light's edge, leaves the boolean a sliver between
    // every cut vertex and the edge. Every point of the cone lies in front of `p` (its
    // projection is finite); parts outside the light's own cone, or below the horizon,
    // project outside the light's region, which the clip to it removes.
    let k = l.len();
    let c0 = l.iter().sum::<DVec3>() / k as f64;
    let mut wide = [DVec3::ZERO; MAX_POLYGON];
    for (w, v) in wide.iter_mut().zip(l) {
        *w = c0 + (*v - c0) * CONE_MARGIN;
    }
    let mut sides = [DVec3::ZERO; MAX_POLYGON];
    for (i, m) in sides[..k].iter_mut().enumerate() {
        let c = wide[i].cross(wide[(i + 1) % k]);
        *m = if c.dot(c0) < 0.0 { -c } else { c };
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
    let light_bounds = crate::geometry::Bounds3::of_points(verts.iter().copied());
    for &c in &scratch.candidates {
        let tri = accel.bvh.triangle(c);
        if accel.shells.redundant(c, tri, p, &light_bounds) {
            continue;
        }
        a.clear();
        a.extend(tri.v.iter().map(|v| v.as_dvec3() - p));
        for m in &sides[..k] {
            clip_to_half_space_into(&a, *m, &mut b);
            std::mem::swap(&mut a, &mut b);
        }
        // In front of the light's plane: ln . (x - l0) >= 0 (unless the whole polygon is).
        if a.iter().any(|x| ln.dot(*x - l[0]) < 0.0) {
            b.clear();
            b.extend(a.iter().map(|x| *x - l[0]));
            clip_to_half_space_into(&b, ln, &mut a);
            for x in a.iter_mut() {
                *x += l[0];
            }
        }
        if a.len() < 3 {
            continue;
        }
        if scratch.occluders.len() == rings {
            scratch.occluders.push(Vec::new());
        }
        // Central projection onto the light's plane: t x with ln . (t x - l0) = 0. Inside the
        // cone every point has ln . x < 0; a vertex at p itself has no direction and is dropped.
        let ring = &mut scratch.occluders[rings];
        ring.clear();
        ring.extend(a.iter().filter_map(|x| {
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
    let mut subj: Vec<[f64; 2]> = base.iter().map(|y| to2(*y)).collect();
    if signed_area(&subj) < 0.0 {
        subj.reverse();
    }
    // A few rings, cut to the light's region: where no two overlap (a convex mesh's far faces
    // in one shadow volume) the visible region is the region with each one as a hole, no
    // boolean. The pairwise test is quadratic, so more rings go to the boolean, whose cost
    // grows as n log n.
    if occluders.len() <= DISJOINT_TEST_RINGS {
        let mut holes: Vec<Vec<[f64; 2]>> = Vec::with_capacity(occluders.len());
        for r in occluders {
            let h = clip_to_convex(r, &subj);
            let area = signed_area(&h);
            if h.len() >= 3 && area > 0.0 && area.is_finite() {
                holes.push(h);
            }
        }
        if holes.is_empty() {
            return Visible::Full(base);
        }
        let size = (1..k).map(|i| (l[i] - l[0]).length()).fold(0.0, f64::max);
        if pairwise_disjoint(&holes, 1e-9 * size) {
            let mut shape = Vec::with_capacity(holes.len() + 1);
            shape.push(base);
            shape.extend(holes.iter().map(|r| r.iter().map(to3).collect()));
            return Visible::Partial(vec![shape]);
        }
    }
    // The boolean's input is the rings' boundary once neighbouring faces' shared edges
    // cancel: a fine mesh's silhouette and the cone's cut, not its every face.
    let mut loops = std::mem::take(&mut scratch.loops);
    let clip = if boundary_loops(occluders, &mut scratch.open_edges, &mut loops) {
        &loops[..]
    } else {
        occluders
    };
    let shapes = if clip.is_empty() {
        vec![vec![subj]]
    } else {
        subj.overlay(&clip, OverlayRule::Difference, FillRule::NonZero)
    };
    scratch.loops = loops;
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

/// Writes to `out` the closed loops left of `rings` once every edge that also appears reversed
/// (shared by two neighbouring faces' projections) is cancelled against it, and returns true;
/// false (and `out` unspecified) only if the edges did not close into loops, which exact
/// cancellation rules out. A pair of opposite edges adds nothing to any point's winding number,
/// so the loops' non-zero union is the rings': a fine mesh's silhouette and the cone's cut
/// instead of its every face. Edges match by their ends' exact bits (a shared vertex projects
/// to the same bits, and [`clip_to_half_space_into`] cuts a shared edge at the same bits from
/// either side; where bits still differ both edges stay, which is still right). Every point
/// keeps as many edges leaving as arriving, so what is left splits into closed loops. `open`
/// is scratch space. Deterministic: the map's hasher has no random state and only lookups
/// and the survivors' sorted list decide the loops.
fn boundary_loops(
    rings: &[Vec<[f64; 2]>],
    open: &mut FxHashMap<(Key, Key), i32>,
    out: &mut Vec<Vec<[f64; 2]>>,
) -> bool {
    let key = |p: &[f64; 2]| (p[0].to_bits(), p[1].to_bits());
    let point = |k: Key| [f64::from_bits(k.0), f64::from_bits(k.1)];
    open.clear();
    open.reserve(rings.iter().map(|r| r.len()).sum());
    for r in rings {
        for i in 0..r.len() {
            let (a, b) = (key(&r[i]), key(&r[(i + 1) % r.len()]));
            // Each edge by its ends in order, counted +1 running from the lower end, -1 back.
            match a.cmp(&b) {
                std::cmp::Ordering::Less => *open.entry((a, b)).or_insert(0) += 1,
                std::cmp::Ordering::Greater => *open.entry((b, a)).or_insert(0) -= 1,
                std::cmp::Ordering::Equal => {} // no length, no winding
            }
        }
    }
    // What is left, as (from, to), sorted by `from`.
    let mut left: Vec<(Key, Key)> = Vec::new();
    for (&(lo, hi), &n) in open.iter() {
        let e = if n > 0 { (lo, hi) } else { (hi, lo) };
        left.extend(std::iter::repeat_n(e, n.unsigned_abs() as usize));
    }
    left.sort_unstable();
    let mut used = vec![false; left.len()];
    let mut n = 0;
    for s in 0..left.len() {
        if used[s] {
            continue;
        }
        used[s] = true;
        let start = left[s].0;
        if out.len() == n {
            out.push(Vec::new());
        }
        let ring = &mut out[n];
        ring.clear();
        ring.push(point(start));
        let mut cur = left[s].1;
        while cur != start {
            let first = left.partition_point(|e| e.0 < cur);
            let Some(j) = (first..left.len())
                .take_while(|&j| left[j].0 == cur)
                .find(|&j| !used[j])
            else {
                return false;
            };
            used[j] = true;
            ring.push(point(cur));
            cur = left[j].1;
        }
        n += 1;
    }
    out.truncate(n);
    true
}

/// `ring` clipped to the convex counter-clockwise polygon `hull` (Sutherland–Hodgman).
fn clip_to_convex(ring: &[[f64; 2]], hull: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let mut cur = ring.to_vec();
    let mut next = Vec::with_capacity(ring.len() + hull.len());
    for i in 0..hull.len() {
        let (p, q) = (hull[i], hull[(i + 1) % hull.len()]);
        let side = |v: &[f64; 2]| (q[0] - p[0]) * (v[1] - p[1]) - (q[1] - p[1]) * (v[0] - p[0]);
        next.clear();
        for k in 0..cur.len() {
            let (a, b) = (cur[k], cur[(k + 1) % cur.len()]);
            let (da, db) = (side(&a), side(&b));
            if da >= 0.0 {
                next.push(a);
            }
            if (da >= 0.0) != (db >= 0.0) {
                let t = da / (da - db);
                next.push([a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t]);
            }
        }
        std::mem::swap(&mut cur, &mut next);
        if cur.len() < 3 {
            break;
        }
    }
    cur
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

/// [`light_mean_known`] for a flat light's convex polygon `poly` (which its triangles tile):
/// the mean over the whole polygon, from one visible region ([`visible_polygon`]). Times the
/// polygon's area it is the sum of its triangles' means times their areas.
#[allow(clippy::too_many_arguments)]
pub fn light_mean_polygon(
    accel: &PreparedScene,
    occ: &Occluders,
    sp: &ShadingPoint,
    self_prim: u32,
    poly: &LightPolygon,
    model: ShadingModel,
    known: Known,
    scratch: &mut ExactScratch,
) -> f64 {
    let vis = visible_polygon(accel, occ, sp, self_prim, poly, known, scratch);
    if vis == Visible::None {
        return 0.0;
    }
    let n = sp.n.as_dvec3();
    match model {
        ShadingModel::Physical => irradiance(&vis, n) / poly.area,
        ShadingModel::Classic => {
            let ln = light_frame(sp.p.as_dvec3(), &poly.verts, poly.n).map_or(DVec3::ZERO, |f| f.1);
            classic_integral(&vis, n, ln) / poly.area
        }
    }
}

#[cfg(test)]
mod tests;
