//! The first, cheap stage of the shadow classification: the shadow volume as `f32`
//! half-spaces tested with SIMD, four planes or four BVH child boxes at a time, with rounding
//! bounds that only ever make it keep more.

use crate::geometry::simd::{F4, M4};
use crate::geometry::{ShadingPoint, Triangle, gamma};
use crate::lights::polygon::SIDE_GROUPS;
use crate::lights::{MAX_POLYGON, Outline};
use glam::Vec3;

/// Planes of a [`FastVolume`], four to a group: the tangent plane and the light's plane in
/// group 0 (lanes 0 and 1), the side faces from lane 4 on.
const MAX_PLANES: usize = 4 + 4 * MAX_POLYGON.div_ceil(4);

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
        let crate::geometry::Bounds3 { min: lo, max: hi } = tri.bounds();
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampling::Rng;
    use crate::visibility::volume::Margins;
    use glam::DVec3;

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
            let crate::geometry::Bounds3 { min: lo, max: hi } = tri.bounds();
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
}
