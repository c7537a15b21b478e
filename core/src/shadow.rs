//! Shadow classification of a shading point against a light (one triangle, or the convex polygon
//! a flat area light's triangles tile): the "shadow volume" of the point and the light is their
//! convex hull (a pyramid with apex at the point). The BVH gathers the triangles whose boxes may
//! meet the volume, and plane tests discard those that cannot block any segment from the point to
//! the light. No candidate left means the point is fully lit (no shadow ray is needed); one
//! candidate covering the whole light from the point means umbra.
//!
//! Two stages keep this cheap and conservative. [`FastVolume`] tests boxes (four BVH children at
//! once) and triangles in f32 SIMD against the volume's planes, with rounding bounds that only
//! ever make it keep more. The few triangles it keeps then face [`ShadowVolume`], the same
//! planes in f64 with margins that follow f32 rounding (tangent_tol, light_tol, side_tol), which
//! decides.

use crate::accel::{Accel, LightPolygon, MAX_POLYGON, Occluders};
use crate::geometry::simd::{F4, M4};
use crate::geometry::{Triangle, gamma};
use crate::integrator::ShadingPoint;
use glam::{DVec3, Vec3};

/// What a light (triangle or polygon) looks like from a shading point.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ShadowClass {
    /// Nothing can block it: every shadow ray would reach the light.
    Lit,
    /// Some triangles may block part of it (they are in the candidate list).
    Penumbra,
    /// It is wholly hidden behind one triangle.
    Umbra,
}

/// Margins of the volume of a point and a light, shared by both stages. `mag` bounds the
/// coordinates involved.
struct Margins {
    mag: f32,
    tangent_tol: f64,
    light_tol: f64,
    side_tol: f64,
}

impl Margins {
    fn new(sp: &ShadingPoint, verts: &[Vec3]) -> Margins {
        let mag = verts.iter().fold(sp.p.abs().max_element(), |m, v| {
            m.max(v.abs().max_element())
        });
        Margins {
            mag,
            // The shadow rays start beyond p's error bound and end just in front of the light:
            // triangles within these distances of the two planes cannot be hit.
            tangent_tol: sp.n.abs().dot(sp.err) as f64,
            light_tol: gamma(8) as f64 * mag as f64,
            // The side faces only cull; a generous margin keeps them conservative.
            side_tol: 1e-5 * mag as f64,
        }
    }
}

/// The shadow volume of a shading point and a light (a triangle or a convex polygon): their
/// convex hull, tested in f64 with margins that follow f32 rounding, so that it is conservative.
#[derive(Clone, Debug)]
pub struct ShadowVolume {
    p: DVec3,
    n: DVec3,
    tangent_tol: f64,
    ln: DVec3,
    light_d: f64,
    light_tol: f64,
    sides: [(DVec3, f64); MAX_POLYGON],
    nsides: usize,
    side_tol: f64,
    self_prim: u32,
    min: Vec3,
    max: Vec3,
}

impl ShadowVolume {
    /// The volume between `sp` (on scene triangle `self_prim`) and `light`.
    pub fn new(sp: &ShadingPoint, self_prim: u32, light: &Triangle) -> ShadowVolume {
        ShadowVolume::polygon(sp, self_prim, &light.v, light.n)
    }

    /// The volume between `sp` (on scene triangle `self_prim`) and the convex polygon `verts`
    /// (3 to [`MAX_POLYGON`] vertices in order around it, emitting toward `ln`).
    pub fn polygon(sp: &ShadingPoint, self_prim: u32, verts: &[Vec3], ln: Vec3) -> ShadowVolume {
        assert!((3..=MAX_POLYGON).contains(&verts.len()));
        let tol = Margins::new(sp, verts);
        let p = sp.p.as_dvec3();
        let lv: [DVec3; MAX_POLYGON] =
            std::array::from_fn(|k| verts.get(k).map_or(DVec3::ZERO, |v| v.as_dvec3()));
        let lv = &lv[..verts.len()];
        let ln = ln.as_dvec3();
        // Side faces of the pyramid (p, v0, v1, ...), with outward normals.
        let centroid = lv.iter().fold(p, |c, v| c + *v) / (lv.len() + 1) as f64;
        let mut sides = [(DVec3::ZERO, 0.0f64); MAX_POLYGON];
        for (k, side) in sides.iter_mut().take(lv.len()).enumerate() {
            let (a, b) = (lv[k], lv[(k + 1) % lv.len()]);
            let m = (a - p).cross(b - p);
            let len = m.length();
            if len == 0.0 {
                continue;
            }
            let m = if m.dot(centroid - p) > 0.0 {
                -m / len
            } else {
                m / len
            };
            *side = (m, m.dot(p));
        }
        let (min, max) = verts
            .iter()
            .fold((sp.p, sp.p), |(lo, hi), v| (lo.min(*v), hi.max(*v)));
        let pad = Vec3::splat(1e-6 * tol.mag);
        ShadowVolume {
            p,
            n: sp.n.as_dvec3(),
            tangent_tol: tol.tangent_tol,
            ln,
            // The plane through the lowest vertex (a flat light's vertices agree to rounding).
            light_d: lv.iter().map(|v| ln.dot(*v)).fold(f64::INFINITY, f64::min),
            light_tol: tol.light_tol,
            sides,
            nsides: lv.len(),
            side_tol: tol.side_tol,
            self_prim,
            min: min - pad,
            max: max + pad,
        }
    }

    /// A box around the volume.
    pub fn bounds(&self) -> (Vec3, Vec3) {
        (self.min, self.max)
    }

    /// Whether the box `[lo, hi]` may hold part of the volume (false only when it is wholly
    /// outside the volume's box, below the tangent plane, behind the light's plane or outside
    /// a side face, with the same margins as [`ShadowVolume::may_block`]).
    #[inline]
    pub fn may_touch_box(&self, lo: Vec3, hi: Vec3) -> bool {
        if lo.cmpgt(self.max).any() || hi.cmplt(self.min).any() {
            return false;
        }
        let c = ((lo + hi) * 0.5).as_dvec3();
        let e = ((hi - lo) * 0.5).as_dvec3();
        // The box's extreme values of m.x are m.c +- |m|.e.
        if self.n.dot(c - self.p) + self.n.abs().dot(e) <= self.tangent_tol {
            return false;
        }
        if self.ln.dot(c) + self.ln.abs().dot(e) - self.light_d <= self.light_tol {
            return false;
        }
        !self.sides[..self.nsides]
            .iter()
            .any(|(m, d)| *m != DVec3::ZERO && m.dot(c) - m.abs().dot(e) - d > self.side_tol)
    }

    /// Whether scene triangle `prim` may block some segment from the point to the light.
    #[inline]
    pub fn may_block(&self, prim: u32, tri: &Triangle) -> bool {
        // Other emitters do block light; a flat light's own triangles are no occluders of it
        // (see `Occluders`), a light triangle's coplanar neighbours fall to the light-plane test.
        if prim == self.self_prim {
            return false;
        }
        let (lo, hi) = tri.bounds();
        if lo.cmpgt(self.max).any() || hi.cmplt(self.min).any() {
            return false;
        }
        let v = tri.v.map(|v| v.as_dvec3());
        // Wholly on or below the tangent plane at p.
        if v.iter()
            .all(|v| self.n.dot(*v - self.p) <= self.tangent_tol)
        {
            return false;
        }
        // Wholly on or behind the light's plane (the side the shadow segments never reach).
        if v.iter()
            .all(|v| self.ln.dot(*v) - self.light_d <= self.light_tol)
        {
            return false;
        }
        // Wholly outside one side face of the pyramid.
        !self.sides[..self.nsides]
            .iter()
            .any(|(m, d)| *m != DVec3::ZERO && v.iter().all(|v| m.dot(*v) - d > self.side_tol))
    }
}

/// Planes of a [`FastVolume`], four to a group: the tangent plane and the light's plane in
/// group 0 (lanes 0 and 1), the side faces from lane 4 on.
const MAX_PLANES: usize = 4 + 4 * MAX_POLYGON.div_ceil(4);
const SIDE_GROUPS: usize = MAX_POLYGON.div_ceil(4);

/// A convex polygon (a light) in SIMD form: its vertices `v` and their successors `w` around
/// it, four to a group by axis.
#[derive(Clone, Copy, Debug)]
pub struct Outline {
    v: [[F4; 3]; SIDE_GROUPS],
    w: [[F4; 3]; SIDE_GROUPS],
    verts: [Vec3; MAX_POLYGON],
    k: usize,
}

impl Outline {
    /// The outline of the convex polygon `verts` (3 to [`MAX_POLYGON`] vertices in order).
    pub fn new(verts: &[Vec3]) -> Outline {
        let k = verts.len();
        assert!((3..=MAX_POLYGON).contains(&k));
        let mut out = Outline {
            v: [[F4::splat(0.0); 3]; SIDE_GROUPS],
            w: [[F4::splat(0.0); 3]; SIDE_GROUPS],
            verts: [Vec3::ZERO; MAX_POLYGON],
            k,
        };
        out.verts[..k].copy_from_slice(verts);
        for g in 0..SIDE_GROUPS {
            let at = |i: usize| verts.get(i).copied().unwrap_or(Vec3::ZERO);
            let next = |i: usize| {
                if i < k {
                    verts[(i + 1) % k]
                } else {
                    Vec3::ZERO
                }
            };
            for a in 0..3 {
                out.v[g][a] = F4::from_array([0, 1, 2, 3].map(|l| at(4 * g + l)[a]));
                out.w[g][a] = F4::from_array([0, 1, 2, 3].map(|l| next(4 * g + l)[a]));
            }
        }
        out
    }

    /// The vertices.
    pub fn verts(&self) -> &[Vec3] {
        &self.verts[..self.k]
    }
}

/// The first, cheap stage of the classification: the volume of [`ShadowVolume`] as f32
/// half-spaces `m . x <= thr` (a box, or a triangle, wholly on the far side of one of them holds
/// no part of the volume), built and tested with SIMD, four planes (or four boxes) at a time.
///
/// Lane 0 is the tangent plane (`m = -n`, threshold `-n . p - tangent_tol`), lane 1 the light's
/// plane (`m = -ln`, threshold the largest `-ln . v` over the light's vertices minus
/// light_tol), lanes from 4 on the side faces (threshold the largest `m . v` over the point and
/// the light's vertices plus side_tol: any direction `m`, however rounded, then gives a
/// half-space that holds the whole volume). So the planes are those of [`ShadowVolume`], and
/// conservative by construction: every f32 dot product `fl(m . x)` is within `gamma(3) |m|.|x|`
/// of the exact one (three terms, no fused multiply-adds), and each comparison allows for that
/// plus the rounding of the threshold itself with `gamma(8)` bounds. A box is first clipped to
/// the volume's box, so its corners are no larger than the volume's.
#[derive(Clone, Debug)]
pub struct FastVolume {
    lo: Vec3,
    hi: Vec3,
    lo4: [F4; 3],
    hi4: [F4; 3],
    /// Per plane: `m` by axis.
    m: [[f32; MAX_PLANES]; 3],
    /// Per plane: the box threshold (see [`FastVolume::touch_mask`]).
    bthr: [f32; MAX_PLANES],
    /// Per plane: the vertex threshold as `base + slope * max |coordinate|`.
    tbase: [f32; MAX_PLANES],
    tslope: [f32; MAX_PLANES],
    /// Per axis: bit `j` set when plane `j` has `m[a] < 0` (the corner nearest the inside then
    /// takes the maximum on axis `a`).
    neg: [u32; 3],
    /// Bit `j` set for the planes in use (the others never reject).
    live: u32,
    /// Groups in use.
    groups: usize,
}

/// Four consecutive entries of a plane array.
#[inline(always)]
fn quad(a: &[f32; MAX_PLANES], g: usize) -> &[f32; 4] {
    a[4 * g..4 * g + 4].try_into().unwrap()
}

/// [`quad`], to write.
#[inline(always)]
fn quad_mut(a: &mut [f32; MAX_PLANES], g: usize) -> &mut [f32; 4] {
    (&mut a[4 * g..4 * g + 4]).try_into().unwrap()
}

impl FastVolume {
    /// The volume between `sp` and the convex polygon `poly`, emitting toward `ln`.
    #[inline]
    pub fn new(sp: &ShadingPoint, poly: &Outline, ln: Vec3) -> FastVolume {
        let (k, verts) = (poly.k, poly.verts());
        let p = sp.p;
        let (mut lo, mut hi) = (p, p);
        let mut centroid = p;
        for v in verts {
            lo = lo.min(*v);
            hi = hi.max(*v);
            centroid += *v;
        }
        let mag = lo.abs().max(hi.abs()).max_element();
        let pad = Vec3::splat(1e-6 * mag);
        lo -= pad;
        hi += pad;
        let centroid = centroid * (1.0 / (k + 1) as f32) - p;
        let (zero, inf, ninf) = (
            F4::splat(0.0),
            F4::splat(f32::INFINITY),
            F4::splat(f32::NEG_INFINITY),
        );
        let groups = 1 + k.div_ceil(4);
        // The planes' m by group; margins added to the largest m . g; lanes in use.
        let mut m = [[zero; 3]; 1 + SIDE_GROUPS];
        let mut tol = [zero; 1 + SIDE_GROUPS];
        let (n, l) = (-sp.n, -ln);
        m[0] = [
            F4::from_array([n.x, l.x, 0.0, 0.0]),
            F4::from_array([n.y, l.y, 0.0, 0.0]),
            F4::from_array([n.z, l.z, 0.0, 0.0]),
        ];
        tol[0] = F4::from_array([-sp.n.abs().dot(sp.err), -gamma(8) * mag, 0.0, 0.0]);
        let mut live = 3u32;
        let ps = [p.x, p.y, p.z].map(F4::splat);
        let cs = [centroid.x, centroid.y, centroid.z].map(F4::splat);
        for g in 0..k.div_ceil(4) {
            // Side face i through p, v_i and v_i+1: m = (v_i - p) x (v_i+1 - p), outward.
            let a = [0, 1, 2].map(|x| poly.v[g][x] - ps[x]);
            let b = [0, 1, 2].map(|x| poly.w[g][x] - ps[x]);
            let c = [
                a[1] * b[2] - a[2] * b[1],
                a[2] * b[0] - a[0] * b[2],
                a[0] * b[1] - a[1] * b[0],
            ];
            let len = (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt();
            let inward = (c[0] * cs[0] + c[1] * cs[1] + c[2] * cs[2]).gt(zero);
            // A degenerate face is left out (a looser volume).
            let lanes = (1u32 << (k - 4 * g).min(4)) - 1;
            let ok = (len.gt(zero) & len.lt(inf)).bits() & lanes;
            let okm = M4::from_bits(ok);
            m[1 + g] = c.map(|c| okm.select(inward.select(zero - c, c) / len, zero));
            tol[1 + g] = okm.select(F4::splat(1e-5 * mag), zero);
            live |= ok << (4 + 4 * g);
        }
        let mut out = FastVolume {
            lo,
            hi,
            lo4: [lo.x, lo.y, lo.z].map(F4::splat),
            hi4: [hi.x, hi.y, hi.z].map(F4::splat),
            m: [[0.0; MAX_PLANES]; 3],
            bthr: [f32::INFINITY; MAX_PLANES],
            tbase: [f32::INFINITY; MAX_PLANES],
            tslope: [0.0; MAX_PLANES],
            neg: [0; 3],
            live,
            groups,
        };
        let ax = lo.abs().max(hi.abs());
        let g8 = F4::splat(gamma(8));
        for g in 0..groups {
            let mm = m[g];
            let dot =
                |x: Vec3| mm[0] * F4::splat(x.x) + mm[1] * F4::splat(x.y) + mm[2] * F4::splat(x.z);
            // Largest m . g: the tangent plane over p only, the light's plane over the light's
            // vertices only, the side faces over both.
            let (not_p, not_v) = if g == 0 {
                (M4::from_bits(2), M4::from_bits(1))
            } else {
                (M4::from_bits(0), M4::from_bits(0))
            };
            let mut top = not_p.select(ninf, dot(p));
            for v in verts {
                top = top.max(not_v.select(ninf, dot(*v)));
            }
            let am = [mm[0].abs(), mm[1].abs(), mm[2].abs()];
            let ma = am[0] * F4::splat(ax.x) + am[1] * F4::splat(ax.y) + am[2] * F4::splat(ax.z);
            let t = tol[g];
            let lv = M4::from_bits(live >> (4 * g) & 15);
            let thr = lv.select(top + t + g8 * (ma + t.abs() + top.abs()), inf);
            (thr + g8 * (ma + thr.abs())).store(quad_mut(&mut out.bthr, g));
            (thr + g8 * thr.abs()).store(quad_mut(&mut out.tbase, g));
            lv.select(g8 * (am[0] + am[1] + am[2]), zero)
                .store(quad_mut(&mut out.tslope, g));
            for (a, mv) in mm.iter().enumerate() {
                mv.store(quad_mut(&mut out.m[a], g));
                out.neg[a] |= mv.lt(zero).bits() << (4 * g);
            }
        }
        out
    }

    /// A box around the volume.
    pub fn bounds(&self) -> (Vec3, Vec3) {
        (self.lo, self.hi)
    }

    /// For four boxes in structure-of-arrays form (see [`crate::bvh::Bvh::query_wide`]): a bit
    /// per box that may hold part of the volume.
    #[inline]
    pub fn touch_mask(&self, b: &[F4; 6]) -> u32 {
        // Clip to the volume's box: the part outside holds none of the volume.
        let lx = b[0].max(self.lo4[0]);
        let ly = b[1].max(self.lo4[1]);
        let lz = b[2].max(self.lo4[2]);
        let hx = b[3].min(self.hi4[0]);
        let hy = b[4].min(self.hi4[1]);
        let hz = b[5].min(self.hi4[2]);
        let mut out = lx.gt(hx) | ly.gt(hy) | lz.gt(hz);
        let mut live = self.live;
        while live != 0 {
            let j = live.trailing_zeros() as usize;
            live &= live - 1;
            // The corner nearest the inside (smallest m . x).
            let cx = if self.neg[0] >> j & 1 != 0 { hx } else { lx };
            let cy = if self.neg[1] >> j & 1 != 0 { hy } else { ly };
            let cz = if self.neg[2] >> j & 1 != 0 { hz } else { lz };
            let v = F4::splat(self.m[0][j]) * cx
                + F4::splat(self.m[1][j]) * cy
                + F4::splat(self.m[2][j]) * cz;
            out = out | v.gt(F4::splat(self.bthr[j]));
        }
        !out.bits() & 15
    }

    /// Whether `tri` may hold part of the volume: false only when it is wholly outside the
    /// volume's box or wholly beyond one plane, or when its box fails [`FastVolume::touch_mask`]
    /// (so that a node test never drops what this keeps: that test is monotone, as rounding
    /// is, and a node's box holds its triangles' boxes).
    #[inline]
    pub fn may_block(&self, tri: &Triangle) -> bool {
        let (lo, hi) = tri.bounds();
        if lo.cmpgt(self.hi).any() || hi.cmplt(self.lo).any() {
            return false;
        }
        // The box, clipped to the volume's, as touch_mask sees it; its corner nearest the
        // inside of each plane.
        let (cl, ch) = (lo.max(self.lo), hi.min(self.hi));
        let vmax = F4::splat(lo.abs().max(hi.abs()).max_element());
        for g in 0..self.groups {
            let m = [0, 1, 2].map(|a| F4::load(quad(&self.m[a], g)));
            let corner = |a: usize| {
                let neg = M4::from_bits(self.neg[a] >> (4 * g) & 15);
                neg.select(F4::splat(ch[a]), F4::splat(cl[a]))
            };
            let beyond_box = (m[0] * corner(0) + m[1] * corner(1) + m[2] * corner(2))
                .gt(F4::load(quad(&self.bthr, g)));
            let thr = F4::load(quad(&self.tbase, g)) + F4::load(quad(&self.tslope, g)) * vmax;
            let beyond = |v: Vec3| -> M4 {
                (m[0] * F4::splat(v.x) + m[1] * F4::splat(v.y) + m[2] * F4::splat(v.z)).gt(thr)
            };
            if (beyond_box | (beyond(tri.v[0]) & beyond(tri.v[1]) & beyond(tri.v[2]))).any() {
                return false;
            }
        }
        true
    }
}

/// Collects into `out` (cleared first) the scene indices of the occluders that may block some
/// segment from `sp` to a point of the convex polygon `verts` (emitting toward `ln`), skipping
/// `self_prim` (the triangle `sp` lies on).
/// Conservative: a triangle that blocks any such segment is always listed.
fn gather(
    occ: &Occluders,
    sp: &ShadingPoint,
    self_prim: u32,
    outline: &Outline,
    ln: Vec3,
    out: &mut Vec<u32>,
) {
    out.clear();
    let verts = outline.verts();
    // Cheap first: the volume lies in the box of the point and the light (padded as
    // ShadowVolume pads it); no occluder in reach, no volume to build.
    let (lo, hi) = occ.bvh.bounds();
    let (vlo, vhi) = verts
        .iter()
        .fold((sp.p, sp.p), |(a, b), v| (a.min(*v), b.max(*v)));
    let pad = Vec3::splat(1e-5 * vlo.abs().max(vhi.abs()).max_element());
    if lo.cmpgt(vhi + pad).any() || hi.cmplt(vlo - pad).any() {
        return;
    }
    let fv = FastVolume::new(sp, outline, ln);
    // The f64 volume only if some triangle passes the f32 tests.
    let mut exact: Option<ShadowVolume> = None;
    occ.bvh.query_wide(
        |b| fv.touch_mask(b),
        |k, tri| {
            let prim = occ.prims[k as usize];
            prim != self_prim
                && fv.may_block(tri)
                && exact
                    .get_or_insert_with(|| ShadowVolume::polygon(sp, self_prim, verts, ln))
                    .may_block(prim, tri)
        },
        out,
    );
    // Local occluder indices to scene primitives.
    for c in out.iter_mut() {
        *c = occ.prims[*c as usize];
    }
}

/// Collects into `out` (cleared first) the scene indices of the triangles that may block some
/// segment from `sp` to a point of `light`, skipping `self_prim` (the triangle `sp` lies on).
/// Conservative: a triangle that blocks any such segment is always listed.
pub fn occluder_candidates(
    occ: &Occluders,
    sp: &ShadingPoint,
    self_prim: u32,
    light: &Triangle,
    out: &mut Vec<u32>,
) {
    gather(occ, sp, self_prim, &Outline::new(&light.v), light.n, out);
}

/// Whether `occluder` hides the whole of `light` from `p`: the rays from `p` to the light's three
/// vertices all cross the occluder's interior before the light (the occluder's central projection
/// is convex, so it then covers the whole light triangle).
pub fn covers(p: Vec3, light: &Triangle, occluder: &Triangle) -> bool {
    covers_polygon(p, &light.v, occluder)
}

/// [`covers`] for a convex polygon (or any set of points: the occluder then hides their convex
/// hull).
pub fn covers_polygon(p: Vec3, verts: &[Vec3], occluder: &Triangle) -> bool {
    let p = p.as_dvec3();
    let o = occluder.v.map(|v| v.as_dvec3());
    let e1 = o[1] - o[0];
    let e2 = o[2] - o[0];
    verts.iter().all(|y| {
        let d = y.as_dvec3() - p;
        let q = d.cross(e2);
        let det = e1.dot(q);
        if det.abs() < 1e-300 {
            return false;
        }
        let s = p - o[0];
        let b1 = s.dot(q) / det;
        let r = s.cross(e1);
        let b2 = d.dot(r) / det;
        let t = e2.dot(r) / det;
        // A clear margin inside: the test is in f64 while the rays are traced in f32.
        let m = 1e-4;
        b1 > m && b2 > m && b1 + b2 < 1.0 - m && t > m && t < 1.0 - m
    })
}

/// Classifies `light` as seen from `sp`, filling `candidates` with the possible occluders.
pub fn classify(
    accel: &Accel,
    occ: &Occluders,
    sp: &ShadingPoint,
    self_prim: u32,
    light: &Triangle,
    candidates: &mut Vec<u32>,
) -> ShadowClass {
    occluder_candidates(occ, sp, self_prim, light, candidates);
    class_of(accel, sp.p, &light.v, candidates)
}

/// Classifies a flat light's polygon `poly` as seen from `sp`, filling `candidates` with the
/// possible occluders of the whole polygon (every triangle that can block a segment to any of
/// its points, so to any of its triangles). Lit
/// and Umbra hold for every triangle of the light; Penumbra says nothing about a single triangle
/// (its shadow rays are then tested against all of `candidates`).
pub fn classify_polygon(
    accel: &Accel,
    occ: &Occluders,
    sp: &ShadingPoint,
    self_prim: u32,
    poly: &LightPolygon,
    candidates: &mut Vec<u32>,
) -> ShadowClass {
    gather(occ, sp, self_prim, &poly.outline, poly.n, candidates);
    class_of(accel, sp.p, &poly.verts, candidates)
}

/// The class given the possible occluders of the light with vertices `verts` seen from `p`.
fn class_of(accel: &Accel, p: Vec3, verts: &[Vec3], candidates: &[u32]) -> ShadowClass {
    if candidates.is_empty() {
        ShadowClass::Lit
    } else if candidates
        .iter()
        .any(|&c| covers_polygon(p, verts, accel.bvh.triangle(c)))
    {
        ShadowClass::Umbra
    } else {
        ShadowClass::Penumbra
    }
}

/// Irradiance at `p` (unit normal `n`) from a unit-radiance triangle, occlusion ignored, by
/// Lambert's polygon formula after clipping the triangle to the upper half-space of `n`
/// (Baum, Rushmeier & Winget 1989; Arvo 1995). Evaluated in f64.
pub fn unoccluded_irradiance(p: Vec3, n: Vec3, light: &Triangle) -> f64 {
    let p = p.as_dvec3();
    let n = n.as_dvec3();
    let poly = clip_to_half_space(&light.v.map(|v| v.as_dvec3() - p), n);
    lambert(&poly, n)
}

/// [`unoccluded_irradiance`] in f32, for the renderer's hot path (relative error ~1e-6).
#[inline]
pub fn unoccluded_irradiance_f32(p: Vec3, n: Vec3, light: &Triangle) -> f32 {
    let r = light.v.map(|v| v - p);
    let h = r.map(|v| n.dot(v));
    if h.iter().all(|&x| x >= 0.0) {
        return lambert_f32(&r, n);
    }
    let poly = clip_to_half_space(&r.map(|v| v.as_dvec3()), n.as_dvec3());
    lambert(&poly, n.as_dvec3()) as f32
}

#[inline]
fn lambert_f32(poly: &[Vec3; 3], n: Vec3) -> f32 {
    lambert_polygon_f32(poly, n)
}

/// Whether the convex hull of `points` may meet the triangle `tri` (false only when a
/// separating plane leaves a gap of more than `tol` between them). The separating axis test,
/// with a superset of the axes it needs: the normal of every triple of points (among them the
/// hull's faces), the triangle's normal, and every pair of points' direction crossed with every
/// edge of the triangle (among them the hull's edges). Any axis with a gap proves the two
/// disjoint; if none of the superset has one, neither has any of the hull's own, so they meet.
/// Brute force (`O(points^3)`), meant for a few points.
pub fn hull_may_meet(points: &[DVec3], tri: &[DVec3; 3], tol: f64) -> bool {
    let separates = |axis: DVec3| {
        let len = axis.length();
        if !(len > 0.0 && len.is_finite()) {
            return false;
        }
        let a = axis / len;
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for p in points {
            let d = a.dot(*p);
            lo = lo.min(d);
            hi = hi.max(d);
        }
        let (mut tlo, mut thi) = (f64::INFINITY, f64::NEG_INFINITY);
        for v in tri {
            let d = a.dot(*v);
            tlo = tlo.min(d);
            thi = thi.max(d);
        }
        tlo > hi + tol || lo > thi + tol
    };
    if separates((tri[1] - tri[0]).cross(tri[2] - tri[0])) {
        return false;
    }
    let edges = [tri[1] - tri[0], tri[2] - tri[1], tri[0] - tri[2]];
    let k = points.len();
    for i in 0..k {
        for j in i + 1..k {
            let d = points[j] - points[i];
            if edges.iter().any(|e| separates(d.cross(*e))) {
                return false;
            }
            for l in j + 1..k {
                if separates(d.cross(points[l] - points[i])) {
                    return false;
                }
            }
        }
    }
    true
}

/// Lambert's formula in f32 for a convex polygon (relative to the shading point) wholly above
/// the horizon of `n`: [`unoccluded_irradiance_f32`] for flat lights.
///
/// It runs once per lit shading point, so it is written for the vector unit: the polygon's
/// (at most [`MAX_POLYGON`]) edges sit in 4 or 8 lanes, padding lanes have a zero edge and add
/// nothing, and every step, [`atan2_upper`] included, is branch-free, so the compiler turns the
/// edge loop into vector square roots and divisions.
#[inline]
pub fn lambert_polygon_f32(poly: &[Vec3], n: Vec3) -> f32 {
    const _: () = assert!(MAX_POLYGON <= 8);
    debug_assert!(poly.len() <= MAX_POLYGON);
    // The seed's square light is a quad: 4 lanes then, 8 for larger polygons.
    if poly.len() <= 4 {
        lambert_lanes::<4>(poly, n)
    } else {
        lambert_lanes::<8>(poly, n)
    }
}

/// [`lambert_polygon_f32`] with the edges in `L` lanes (`poly.len() <= L`).
#[inline(always)]
fn lambert_lanes<const L: usize>(poly: &[Vec3], n: Vec3) -> f32 {
    let k = poly.len().min(L);
    let mut a = [[0.0f32; L]; 3];
    for (i, v) in poly.iter().take(k).enumerate() {
        a[0][i] = v.x;
        a[1][i] = v.y;
        a[2][i] = v.z;
    }
    // Unit vertex directions (a padding lane stays zero).
    for i in 0..L {
        let l2 = a[0][i] * a[0][i] + a[1][i] * a[1][i] + a[2][i] * a[2][i];
        let inv = if l2 > 0.0 { l2.sqrt().recip() } else { 0.0 };
        for c in &mut a {
            c[i] *= inv;
        }
    }
    // Each edge's end (the next vertex) in the lane of its start.
    let mut b = [[0.0f32; L]; 3];
    for c in 0..3 {
        if k > 0 {
            b[c][..k - 1].copy_from_slice(&a[c][1..k]);
            b[c][k - 1] = a[c][0];
        }
    }
    let [ax, ay, az] = a;
    let [bx, by, bz] = b;
    let mut term = [0.0f32; L];
    for i in 0..L {
        let cx = ay[i] * bz[i] - az[i] * by[i];
        let cy = az[i] * bx[i] - ax[i] * bz[i];
        let cz = ax[i] * by[i] - ay[i] * bx[i];
        let len = (cx * cx + cy * cy + cz * cz).sqrt();
        let dot = ax[i] * bx[i] + ay[i] * by[i] + az[i] * bz[i];
        let nc = n.x * cx + n.y * cy + n.z * cz;
        let t = atan2_upper(len, dot) * nc / len;
        term[i] = if len > 0.0 { t } else { 0.0 };
    }
    (0.5 * term.iter().sum::<f32>()).abs()
}

/// `atan2(y, x)` for `y >= 0` (an angle in [0, pi]) without a libm call: the lit closed forms
/// take one per light edge per shading point, and libm's atan2f was a fifth of a render's time.
/// Cephes' `atanf` (reduction to [0, tan(pi/8)], degree-9 odd polynomial; relative error below
/// 2e-7) of min/max of |x| and y, then the octant's reflections. Error below 3e-7 (tested).
/// Selects only, no branches, so that loops over it vectorise.
#[inline(always)]
pub fn atan2_upper(y: f32, x: f32) -> f32 {
    use std::f32::consts::{FRAC_PI_2, FRAC_PI_4, PI};
    let ax = x.abs();
    let steep = y > ax;
    let lo = if steep { ax } else { y };
    let hi = if steep { y } else { ax };
    // `hi == 0` (x = y = 0): angle 0, or pi for a negative x.
    let a = if hi > 0.0 { lo / hi } else { 0.0 }; // in [0, 1]
    // tan(pi/8): above it, atan(a) = pi/4 + atan((a - 1) / (a + 1)).
    let big = a > 0.414_213_57;
    let t = if big { (a - 1.0) / (a + 1.0) } else { a };
    let z = t * t;
    let p =
        (((8.053_744_5e-2 * z - 1.387_768_6e-1) * z + 1.997_771_1e-1) * z - 3.333_295e-1) * z * t
            + t;
    let r = if big { FRAC_PI_4 + p } else { p };
    let r = if steep { FRAC_PI_2 - r } else { r };
    if x < 0.0 { PI - r } else { r }
}

/// Lambert's formula for a polygon given relative to the shading point.
pub fn lambert(poly: &[DVec3], n: DVec3) -> f64 {
    if poly.len() < 3 {
        return 0.0;
    }
    let mut s = 0.0;
    for i in 0..poly.len() {
        let a = poly[i].normalize();
        let b = poly[(i + 1) % poly.len()].normalize();
        let c = a.cross(b);
        let len = c.length();
        if len == 0.0 {
            continue;
        }
        // atan2 is accurate for both tiny and near-pi angles, unlike acos of the dot product.
        let theta = len.atan2(a.dot(b));
        s += theta * n.dot(c / len);
    }
    (0.5 * s).abs()
}

/// Clips a polygon (relative coordinates) to `n . x >= 0` (Sutherland–Hodgman, one plane).
pub fn clip_to_half_space(poly: &[DVec3], n: DVec3) -> Vec<DVec3> {
    let mut out = Vec::with_capacity(poly.len() + 1);
    for i in 0..poly.len() {
        let a = poly[i];
        let b = poly[(i + 1) % poly.len()];
        let (da, db) = (n.dot(a), n.dot(b));
        if da >= 0.0 {
            out.push(a);
        }
        if (da >= 0.0) != (db >= 0.0) {
            let t = da / (da - db);
            out.push(a + (b - a) * t);
        }
    }
    out
}

/// Brute-force check for tests: does the segment `a`-`b` meet triangle `t` (f64
/// Moller-Trumbore, independent of the renderer's intersectors)?
#[cfg(test)]
pub(crate) fn segment_hits(a: DVec3, b: DVec3, t: &[DVec3; 3]) -> bool {
    let d = b - a;
    let (e1, e2) = (t[1] - t[0], t[2] - t[0]);
    let p = d.cross(e2);
    let det = e1.dot(p);
    if det.abs() < 1e-300 {
        return false;
    }
    let s = a - t[0];
    let u = s.dot(p) / det;
    let q = s.cross(e1);
    let v = d.dot(q) / det;
    let w = e2.dot(q) / det;
    u >= 0.0 && v >= 0.0 && u + v <= 1.0 && (0.0..=1.0).contains(&w)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{IntersectorKind, Ray, SHADOW_T_MAX, point_error, spawn_ray_to};
    use crate::sampling::{Rng, square_to_triangle};
    use crate::scene::{LightMode, seed_scene};

    /// `hull_may_meet` against independent facts on random configurations: a triangle moved
    /// past the hull's support along a random direction (disjoint by construction) is always
    /// found disjoint; where it answers "disjoint", no segment between random points of the
    /// hull crosses the triangle (what skipping relies on); a triangle through the hull's
    /// centroid always meets it.
    #[test]
    fn hull_may_meet_is_exact_on_random_configurations() {
        let mut r = Rng::new(77);
        let u3 = |r: &mut Rng| {
            DVec3::new(r.uniform() as f64, r.uniform() as f64, r.uniform() as f64) * 2.0 - 1.0
        };
        let (mut disjoint_seen, mut meet_seen) = (0, 0);
        for it in 0..3000 {
            let k = 4 + it % 6;
            let pts: Vec<DVec3> = (0..k).map(|_| u3(&mut r)).collect();
            let c = pts.iter().copied().sum::<DVec3>() / k as f64;
            // Through the centroid: meets.
            let (e1, e2) = (u3(&mut r), u3(&mut r));
            let through = [c - e1 - e2, c + 2.0 * e1 - e2, c - e1 + 2.0 * e2];
            assert!(hull_may_meet(&pts, &through, 1e-9), "centroid case {it}");
            // Beyond the support along `a` by a real gap: disjoint.
            let a = u3(&mut r).normalize();
            let top = pts.iter().map(|p| a.dot(*p)).fold(f64::MIN, f64::max);
            let gap = 1e-3 + r.uniform() as f64;
            let base = c + a * (top - a.dot(c) + gap);
            let (f1, f2) = (u3(&mut r), u3(&mut r));
            let (f1, f2) = (f1 - a * a.dot(f1), f2 - a * a.dot(f2));
            let beyond = [base, base + f1 * 3.0, base + f2 * 3.0];
            assert!(!hull_may_meet(&pts, &beyond, 1e-9), "separated case {it}");
            // Random triangles: "disjoint" answers survive brute force.
            let t = [u3(&mut r), u3(&mut r), u3(&mut r)];
            if hull_may_meet(&pts, &t, 1e-9) {
                meet_seen += 1;
                continue;
            }
            disjoint_seen += 1;
            for _ in 0..200 {
                let mut seg = [DVec3::ZERO; 2];
                for q in &mut seg {
                    let w: Vec<f64> = (0..k).map(|_| r.uniform() as f64 + 1e-6).collect();
                    let sum: f64 = w.iter().sum();
                    *q = pts.iter().zip(&w).map(|(p, w)| *p * *w).sum::<DVec3>() / sum;
                }
                assert!(
                    !segment_hits(seg[0], seg[1], &t),
                    "case {it}: a segment hits"
                );
            }
        }
        assert!(
            disjoint_seen > 300 && meet_seen > 300,
            "{disjoint_seen} / {meet_seen}"
        );
    }

    /// The libm-free atan2 agrees with f64's over the upper half-plane: dense angles, both
    /// tiny and near-pi ones, at magnitudes from 1e-20 to 1e20, and the axes.
    #[test]
    fn atan2_upper_matches_f64_atan2() {
        let mut worst = 0.0f64;
        for k in 0..=200_000 {
            let theta = std::f64::consts::PI * k as f64 / 200_000.0;
            for scale in [1e-20, 1e-3, 1.0, 7.5, 1e20] {
                let (y, x) = ((theta.sin() * scale) as f32, (theta.cos() * scale) as f32);
                let y = y.max(0.0);
                let want = (y as f64).atan2(x as f64);
                let got = atan2_upper(y, x) as f64;
                if want == 0.0 {
                    assert_eq!(got, 0.0, "atan2({y}, {x})");
                    continue;
                }
                let err = (got - want).abs() / want;
                assert!(err <= 3e-7, "atan2({y}, {x}): {got} vs {want}");
                worst = worst.max(err);
            }
        }
        for (y, x, want) in [
            (0.0f32, 1.0f32, 0.0f32),
            (1.0, 0.0, 1.570_796_4),
            (0.0, -1.0, std::f32::consts::PI),
            (0.0, 0.0, 0.0),
        ] {
            assert_eq!(atan2_upper(y, x), want, "atan2({y}, {x})");
        }
        println!("worst relative error {worst:e}");
    }

    /// Lambert's formula in f32 (with that atan2) against f64 on random polygons above the
    /// horizon, near and far.
    #[test]
    fn lambert_f32_matches_f64() {
        let mut r = Rng::new(21);
        let mut n_checked = 0;
        let mut per_size = [0usize; MAX_POLYGON + 1];
        for it in 0..40_000 {
            let mut u = || Vec3::new(r.uniform(), r.uniform(), r.uniform()) * 2.0 - 1.0;
            let dist = [0.05f32, 0.5, 3.0, 30.0][n_checked % 4];
            let c = Vec3::new(0.0, dist, 0.0) + u() * 0.2 * dist;
            let (e1, e2) = (u() * 0.3, u() * 0.3);
            let n = (Vec3::Y + 0.5 * u()).normalize();
            // Parallelograms, and convex polygons of 3 to MAX_POLYGON vertices (an affine
            // image of a regular one), in both orientations.
            let k = 3 + (it / 4) % (MAX_POLYGON - 2);
            let mut poly: Vec<Vec3> = if k == 4 {
                vec![c, c + e1, c + e1 + e2, c + e2]
            } else {
                (0..k)
                    .map(|j| {
                        let a = std::f32::consts::TAU * j as f32 / k as f32;
                        c + e1 * a.cos() + e2 * a.sin()
                    })
                    .collect()
            };
            if it % 2 == 1 {
                poly.reverse();
            }
            if poly.iter().any(|v| n.dot(*v) <= 0.0) {
                continue;
            }
            n_checked += 1;
            per_size[k] += 1;
            let pd: Vec<DVec3> = poly.iter().map(|v| v.as_dvec3()).collect();
            let want = lambert(&pd, n.as_dvec3());
            let got = lambert_polygon_f32(&poly, n) as f64;
            // Each edge term is at most pi and rounds to a few 1e-7; far lights cancel them.
            assert!(
                (got - want).abs() <= 2e-6 * want + 2e-6,
                "{got} vs {want} for {poly:?}, n {n}"
            );
        }
        assert!(per_size[3..].iter().all(|&c| c > 500), "{per_size:?}");
    }

    /// Brute force: does any of `n` shadow rays from `sp` to `light` hit any triangle?
    fn brute_blocked(
        accel: &Accel,
        sp: &ShadingPoint,
        light: &Triangle,
        r: &mut Rng,
        n: usize,
    ) -> bool {
        let o = sp.spawn(sp.n);
        (0..n).any(|_| {
            let [b0, b1, b2] = square_to_triangle(r.uniform(), r.uniform());
            let y = light.point(b1, b2);
            if sp.n.dot(y - sp.p) <= 0.0 {
                return false;
            }
            let err = point_error(&light.v, b0, b1, b2);
            let Some((ray, t_max)) = spawn_ray_to(o, sp.n, y, err, light.n) else {
                return false;
            };
            (0..accel.prims.len() as u32).any(|i| {
                IntersectorKind::Watertight
                    .intersect(accel.bvh.triangle(i), &ray, t_max)
                    .is_some()
            })
        })
    }

    #[test]
    fn fully_lit_never_fires_for_a_shadowed_point() {
        let scene = seed_scene();
        let accel = Accel::new(&scene, LightMode::Area);
        let mut r = Rng::new(3);
        let mut cand = Vec::new();
        let (mut lit, mut shadowed) = (0, 0);
        for _ in 0..4000 {
            // Random points on random surfaces, including grazing spots near walls and the
            // hexahedron's faces.
            let prim =
                (r.uniform() * scene.triangles.len() as f32) as u32 % scene.triangles.len() as u32;
            let tri = *accel.bvh.triangle(prim);
            let [_, b1, b2] = square_to_triangle(r.uniform(), r.uniform());
            let sp = ShadingPoint::on(&tri, b1, b2, -tri.n);
            for lt in &accel.lights.area_tris {
                if lt.tri.n.dot(sp.p - lt.tri.v[0]) <= 0.0 {
                    continue;
                }
                let occ = &accel.area_occluders[lt.light as usize];
                let class = classify(&accel, occ, &sp, prim, &lt.tri, &mut cand);
                let blocked = brute_blocked(&accel, &sp, &lt.tri, &mut r, 64);
                if class == ShadowClass::Lit {
                    lit += 1;
                    assert!(
                        !blocked,
                        "classified lit but a shadow ray is blocked at {:?}",
                        sp.p
                    );
                }
                if blocked {
                    shadowed += 1;
                }
                if class == ShadowClass::Umbra {
                    // No ray may get through.
                    let o = sp.spawn(sp.n);
                    for _ in 0..16 {
                        let [_, b1, b2] = square_to_triangle(r.uniform(), r.uniform());
                        let y = lt.tri.point(b1, b2);
                        let ray = Ray::new(o, y - o);
                        assert!(
                            accel.bvh.any_hit::<crate::geometry::WatertightIntersector>(
                                &ray,
                                SHADOW_T_MAX
                            )
                        );
                    }
                }
            }
        }
        assert!(
            lit > 1000 && shadowed > 50,
            "lit {lit} shadowed {shadowed}: the test must exercise both"
        );
    }

    #[test]
    fn volume_traversal_finds_what_testing_every_occluder_finds() {
        // The BVH node test (four boxes vs the f32 shadow volume) may only prune subtrees
        // without candidates: the candidates equal those of the triangle tests over every
        // occluder, for light triangles and the light's polygon, on the many-occluder grid scene
        // and on random points and normals (grazing ones included).
        let text =
            std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../scenes/grid.toml"))
                .expect("scenes/grid.toml");
        let scene = crate::scene::parse_scene(&text, "grid.toml").expect("grid scene");
        let accel = Accel::new(&scene, LightMode::Area);
        let mut r = Rng::new(11);
        let (mut cand, mut nonempty) = (Vec::new(), 0);
        for k in 0..3000 {
            let p = accel.to_local(glam::DVec3::new(
                (r.uniform() as f64 - 0.5) * 3.8,
                r.uniform() as f64 * 0.8,
                (r.uniform() as f64 - 0.5) * 5.8,
            ));
            let up = if k % 3 == 0 {
                Vec3::Y
            } else {
                Vec3::new(r.uniform() - 0.5, 0.05 * r.uniform(), r.uniform() - 0.5)
            };
            let sp = ShadingPoint {
                p,
                err: Vec3::splat(1e-6),
                n: up.normalize(),
            };
            for lt in &accel.lights.area_tris {
                let occ = accel.occluders_for(&lt.tri);
                let poly = accel.area_polygons[lt.light as usize].as_ref().unwrap();
                for (verts, ln) in [(&lt.tri.v[..], lt.tri.n), (&poly.verts[..], poly.n)] {
                    let outline = Outline::new(verts);
                    gather(occ, &sp, u32::MAX, &outline, ln, &mut cand);
                    let fv = FastVolume::new(&sp, &outline, ln);
                    let sv = ShadowVolume::polygon(&sp, u32::MAX, verts, ln);
                    let mut brute: Vec<u32> = (0..occ.prims.len())
                        .filter(|&k| {
                            let (c, tri) = (occ.prims[k], accel.bvh.triangle(occ.prims[k]));
                            fv.may_block(tri) && sv.may_block(c, tri)
                        })
                        .map(|k| occ.prims[k])
                        .collect();
                    cand.sort_unstable();
                    brute.sort_unstable();
                    assert_eq!(cand, brute, "point {p:?} normal {:?}", sp.n);
                    nonempty += (!cand.is_empty()) as usize;
                }
            }
        }
        assert!(nonempty > 2000, "only {nonempty} volumes held occluders");
    }

    /// The seed scene moved `offset` away from the camera, so that local coordinates are large.
    fn far_seed(offset: glam::DVec3) -> crate::scene::Scene {
        let mut scene = seed_scene();
        for t in &mut scene.triangles {
            t.v = t.v.map(|v| v + offset);
        }
        for l in &mut scene.area_lights {
            for t in &mut l.triangles {
                *t = t.map(|v| v + offset);
            }
        }
        scene
    }

    /// Random points on random surfaces of `accel`'s scene (grazing spots next to the
    /// hexahedron's faces included), with the scene index of their triangle.
    fn surface_points(accel: &Accel, r: &mut Rng, n: usize) -> Vec<(u32, ShadingPoint)> {
        let surfaces = accel
            .prims
            .iter()
            .filter(|p| matches!(p, crate::accel::Prim::Surface(_)))
            .count() as u32;
        (0..n)
            .map(|_| {
                let prim = (r.uniform() * surfaces as f32) as u32 % surfaces;
                let tri = *accel.bvh.triangle(prim);
                let [_, b1, b2] = square_to_triangle(r.uniform(), r.uniform());
                (prim, ShadingPoint::on(&tri, b1, b2, -tri.n))
            })
            .collect()
    }

    /// The polygon path (one classification for the light's polygon, its candidates for every
    /// triangle in penumbra) against brute-force shadow rays: never lit where a ray is blocked,
    /// never umbra where one gets through, and in penumbra with every triangle that blocks a
    /// ray among its candidates; on the seed scene and on it 1e5 from the origin. Per-triangle
    /// [`classify`] runs alongside so that the tally shows both agreeing on every class.
    #[test]
    fn polygon_classification_is_conservative() {
        for (offset, npts) in [
            (glam::DVec3::ZERO, 6000),
            (glam::DVec3::new(1e5, -3e4, 7e4), 3000),
        ] {
            let scene = far_seed(offset);
            let accel = Accel::new(&scene, LightMode::Area);
            let poly = accel.area_polygons[0]
                .as_ref()
                .expect("the seed light is a square");
            assert_eq!(poly.verts.len(), 4);
            let occ = &accel.area_occluders[0];
            let mut r = Rng::new(5);
            let (mut pc, mut c1) = (Vec::new(), Vec::new());
            let mut tally = [[0usize; 3]; 3];
            for (prim, sp) in surface_points(&accel, &mut r, npts) {
                let pclass = classify_polygon(&accel, occ, &sp, prim, poly, &mut pc);
                for lt in &accel.lights.area_tris {
                    if lt.tri.n.dot(sp.p - lt.tri.v[0]) <= 0.0
                        || lt.tri.v.iter().all(|v| sp.n.dot(*v - sp.p) <= 0.0)
                    {
                        continue;
                    }
                    let per_tri = classify(&accel, occ, &sp, prim, &lt.tri, &mut c1);
                    let class = pclass;
                    if class == ShadowClass::Penumbra {
                        // Whatever blocks a segment to this triangle is among the polygon's
                        // candidates (brute force against every triangle of the scene).
                        let o = sp.spawn(sp.n);
                        for _ in 0..8 {
                            let [b0, b1, b2] = square_to_triangle(r.uniform(), r.uniform());
                            let y = lt.tri.point(b1, b2);
                            let err = point_error(&lt.tri.v, b0, b1, b2);
                            let Some((ray, t_max)) = spawn_ray_to(o, sp.n, y, err, lt.tri.n) else {
                                continue;
                            };
                            let hits = |i: u32| {
                                IntersectorKind::Watertight
                                    .intersect(accel.bvh.triangle(i), &ray, t_max)
                                    .is_some()
                            };
                            let by_scene = (0..accel.prims.len() as u32).any(hits);
                            let by_candidates = pc.iter().any(|&c| hits(c));
                            assert_eq!(by_candidates, by_scene, "at {:?}: {pc:?}", sp.p);
                        }
                    }
                    tally[per_tri as usize][class as usize] += 1;
                    if class == ShadowClass::Lit {
                        assert!(
                            !brute_blocked(&accel, &sp, &lt.tri, &mut r, 48),
                            "lit but a shadow ray is blocked at {:?} (offset {offset})",
                            sp.p
                        );
                    }
                    if class == ShadowClass::Umbra {
                        assert!(
                            brute_all_blocked(&accel, &sp, &lt.tri, &mut r, 16),
                            "umbra but a shadow ray gets through at {:?}",
                            sp.p
                        );
                    }
                }
            }
            // Exercise every class (rows: per triangle, columns: polygon path).
            assert!(
                tally[0][0] > 1000 && tally[1][1] > 20 && tally[2][2] > 5,
                "offset {offset}: {tally:?}"
            );
        }
    }

    /// Brute force: are all of `n` shadow rays from `sp` to `light` blocked?
    fn brute_all_blocked(
        accel: &Accel,
        sp: &ShadingPoint,
        light: &Triangle,
        r: &mut Rng,
        n: usize,
    ) -> bool {
        let o = sp.spawn(sp.n);
        (0..n).all(|_| {
            let [_, b1, b2] = square_to_triangle(r.uniform(), r.uniform());
            let y = light.point(b1, b2);
            let ray = Ray::new(o, y - o);
            accel
                .bvh
                .any_hit::<crate::geometry::WatertightIntersector>(&ray, SHADOW_T_MAX)
        })
    }

    /// Exact (f64) test: where (as a fraction of the way) the segment `a..b` crosses the
    /// triangle, if it does.
    fn segment_hit(a: DVec3, b: DVec3, tri: &Triangle) -> Option<f64> {
        let o = tri.v.map(|v| v.as_dvec3());
        let (e1, e2, d) = (o[1] - o[0], o[2] - o[0], b - a);
        let q = d.cross(e2);
        let det = e1.dot(q);
        if det == 0.0 {
            return None;
        }
        let s = a - o[0];
        let (b1, r) = (s.dot(q) / det, s.cross(e1));
        let (b2, t) = (d.dot(r) / det, e2.dot(r) / det);
        (b1 >= 0.0 && b2 >= 0.0 && b1 + b2 <= 1.0 && t > 0.0 && t < 1.0).then_some(t)
    }

    /// The f32 stage never drops a triangle (nor the box around it) that some segment from the
    /// point to the light crosses: random lights (triangles and quadrilaterals) and points, far
    /// from the origin too, and small occluders placed right at the segments (so that many sit
    /// on the volume's planes), judged by exact segment tests.
    #[test]
    fn fast_volume_is_conservative_against_exact_segments() {
        fn ud(r: &mut Rng) -> DVec3 {
            DVec3::new(r.uniform() as f64, r.uniform() as f64, r.uniform() as f64) * 2.0 - 1.0
        }
        let mut r = Rng::new(21);
        let (mut hits, mut kept_misses) = (0usize, 0usize);
        for case in 0..6000 {
            let scale = [1.0f64, 1e3, 1e5][case % 3];
            let centre = ud(&mut r) * scale;
            let size = 0.3 + ud(&mut r).x.abs();
            // A flat light: a parallelogram (or a triangle), at height 2 above the point.
            let (ea, eb) = (
                glam::DVec3::new(size, 0.0, 0.1),
                glam::DVec3::new(0.2, 0.0, size),
            );
            let l0 = centre + glam::DVec3::new(0.0, 2.0, 0.0) + ud(&mut r) * 0.5;
            let quad = case % 2 == 0;
            let mut verts: Vec<Vec3> = if quad {
                vec![l0, l0 + ea, l0 + ea + eb, l0 + eb]
            } else {
                vec![l0, l0 + ea, l0 + eb]
            }
            .into_iter()
            .map(|v| v.as_vec3())
            .collect();
            // Emitting downward (toward the point): order the vertices clockwise seen from above.
            let ln = (verts[1] - verts[0]).cross(verts[2] - verts[0]).normalize();
            let ln = if ln.y > 0.0 {
                verts.reverse();
                -ln
            } else {
                ln
            };
            let n = (Vec3::Y + 0.9 * ud(&mut r).as_vec3()).normalize();
            let sp = ShadingPoint {
                p: centre.as_vec3(),
                err: centre.abs().as_vec3() * gamma(7),
                n,
            };
            let fv = FastVolume::new(&sp, &Outline::new(&verts), ln);
            // A small occluder around a point of a random segment, or near a vertex of the
            // volume, in random orientation.
            let p = sp.p.as_dvec3();
            let mut w = [r.uniform(), r.uniform(), r.uniform(), r.uniform()];
            // Often on the light's boundary: the occluder then sits on a side face.
            for x in w.iter_mut().take(2) {
                if r.uniform() < 0.3 {
                    *x = (*x > 0.5) as u32 as f32;
                }
            }
            let y = if quad {
                let [a, b, c, d] = [0, 1, 2, 3].map(|k| verts[k].as_dvec3());
                let (s, t) = (w[0] as f64, w[1] as f64);
                (a * (1.0 - s) + b * s) * (1.0 - t) + (d * (1.0 - s) + c * s) * t
            } else {
                let (b1, b2) = if w[0] + w[1] > 1.0 {
                    (1.0 - w[0], 1.0 - w[1])
                } else {
                    (w[0], w[1])
                };
                let v = verts.iter().map(|v| v.as_dvec3()).collect::<Vec<_>>();
                v[0] + (v[1] - v[0]) * b1 as f64 + (v[2] - v[0]) * b2 as f64
            };
            if n.as_dvec3().dot(y - p) <= 0.0 {
                continue;
            }
            let along = [0.05, 0.5, 0.97, w[2] as f64][case % 4];
            let c = p + (y - p) * along;
            // A triangle with centroid c (so the segment crosses it), in random orientation,
            // from 1e-1 to 1e-4 of the light's size, but well above f32 spacing.
            let ext = (0.1 * size * 10f64.powf(-3.0 * w[3] as f64)).max(3e-6 * scale);
            let (d1, d2) = (ud(&mut r), ud(&mut r));
            let tri = Triangle::new(
                (c + d1 * ext).as_vec3(),
                (c + d2 * ext).as_vec3(),
                (c - (d1 + d2) * ext).as_vec3(),
            );
            if tri.n == Vec3::ZERO {
                continue;
            }
            // Blocking where the shadow rays run: beyond the bands at the tangent plane and
            // the light's plane that the classification leaves out.
            let tol = Margins::new(&sp, &verts);
            let light_d = verts
                .iter()
                .map(|v| ln.as_dvec3().dot(v.as_dvec3()))
                .fold(f64::INFINITY, f64::min);
            let blocked = segment_hit(p, y, &tri).is_some_and(|t| {
                let x = p + (y - p) * t;
                n.as_dvec3().dot(x - p) > 2.0 * tol.tangent_tol
                    && ln.as_dvec3().dot(x) - light_d > 2.0 * tol.light_tol
            });
            let (lo, hi) = tri.bounds();
            let b = [lo.x, lo.y, lo.z, hi.x, hi.y, hi.z].map(|x| F4::from_array([x; 4]));
            let kept = fv.may_block(&tri) && fv.touch_mask(&b) == 15;
            if blocked {
                hits += 1;
                assert!(kept, "case {case}: dropped a blocking triangle {tri:?}");
            } else if kept {
                kept_misses += 1;
            }
        }
        assert!(hits > 3000, "only {hits} blocking occluders tested");
        // Not absurdly loose either.
        assert!(kept_misses < 1000, "{kept_misses} kept, {hits} blocking");
    }

    #[test]
    fn lambert_matches_a_fine_quadrature() {
        let light = Triangle::new(
            Vec3::new(-0.3, 1.0, -0.2),
            Vec3::new(0.5, 1.3, 0.1),
            Vec3::new(0.1, 0.9, 0.7),
        );
        // Two normals: fully above, and tilted so the light straddles the horizon.
        for n in [Vec3::Y, Vec3::new(1.0, 0.35, 0.0).normalize()] {
            let p = Vec3::ZERO;
            let exact = unoccluded_irradiance(p, n, &light);
            // Midpoint rule on a fine subdivision, in f64.
            let m = 800;
            let v = light.v.map(|v| v.as_dvec3());
            let area = 0.5 * (v[1] - v[0]).cross(v[2] - v[0]).length();
            let ln = light.n.as_dvec3();
            let mut s = 0.0;
            let mut count = 0usize;
            for i in 0..m {
                for j in 0..m - i {
                    for (a, b) in [
                        (i as f64 + 1.0 / 3.0, j as f64 + 1.0 / 3.0),
                        (i as f64 + 2.0 / 3.0, j as f64 + 2.0 / 3.0),
                    ] {
                        if a + b > m as f64 {
                            continue;
                        }
                        let y =
                            v[0] + (v[1] - v[0]) * (a / m as f64) + (v[2] - v[0]) * (b / m as f64);
                        let w = y;
                        let d2 = w.length_squared();
                        let cx = (n.as_dvec3().dot(w) / d2.sqrt()).max(0.0);
                        let cy = (-ln.dot(w) / d2.sqrt()).abs();
                        s += cx * cy / d2;
                        count += 1;
                    }
                }
            }
            let quad = s * area / count as f64;
            assert!(
                (exact - quad).abs() / quad < 1e-4,
                "n={n}: lambert {exact} quadrature {quad}"
            );
        }
    }
}
