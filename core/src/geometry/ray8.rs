//! Eight rays traced together (a ray packet): their origins, directions and reciprocal
//! directions in structure-of-arrays form, so a BVH box or a triangle is tested against all
//! eight in vector lanes (lane `i` = ray `i`). The box or triangle is loaded once for the
//! eight, and the traversal decisions are shared. It pays for coherent rays, as camera rays
//! through neighbouring pixels, their mirror images off one plane, or shadow rays from
//! neighbouring points to one light. Each lane computes exactly what the one-ray code computes
//! for its ray, so the hits are the same (up to ties between triangles the traversal meets in a
//! different order).

use super::simd::{F8, M8};
use super::{Intersector, Ray, TriHit, Triangle};

/// Rays per packet.
pub const LANES: usize = 8;

/// Up to [`LANES`] rays in lanes; unused lanes repeat ray 0 and are not in [`Ray8::lanes`].
#[derive(Clone, Copy, Debug)]
pub struct Ray8 {
    /// The rays, lane by lane.
    pub rays: [Ray; LANES],
    /// Origin per axis.
    pub o: [F8; 3],
    /// Direction per axis.
    pub d: [F8; 3],
    /// `1 / d` per axis.
    pub inv: [F8; 3],
    /// Per axis, the lanes whose `1 / d` is negative (they meet a box's upper plane first).
    pub neg: [M8; 3],
    /// Per axis, whether every lane in use has the same sign in `neg` (then the slab test
    /// picks the near plane once for all).
    pub same_sign: [Option<bool>; 3],
    /// One bit per lane in use.
    pub lanes: u32,
}

impl Ray8 {
    /// Packs one to [`LANES`] rays.
    pub fn new(rays: &[Ray]) -> Ray8 {
        assert!(
            !rays.is_empty() && rays.len() <= LANES,
            "a packet holds 1 to {LANES} rays"
        );
        let all: [Ray; LANES] = std::array::from_fn(|i| rays[if i < rays.len() { i } else { 0 }]);
        let (mut o, mut d) = ([[0.0f32; LANES]; 3], [[0.0f32; LANES]; 3]);
        for (i, r) in all.iter().enumerate() {
            for a in 0..3 {
                o[a][i] = r.o[a];
                d[a][i] = r.d[a];
            }
        }
        let (o, d) = (o.map(F8::from_array), d.map(F8::from_array));
        let inv = d.map(|x| F8::splat(1.0) / x);
        let neg = inv.map(|v| v.lt(F8::splat(0.0)));
        let lanes = (1u32 << rays.len()) - 1;
        let same_sign = neg.map(|m| match m.bits() & lanes {
            0 => Some(false),
            b if b == lanes => Some(true),
            _ => None,
        });
        Ray8 {
            rays: all,
            o,
            d,
            inv,
            neg,
            same_sign,
            lanes,
        }
    }
}

/// One triangle against a [`Ray8`]: which lanes hit, and per lane the parameter and
/// barycentrics (meaningful only in hit lanes).
#[derive(Clone, Copy, Debug)]
pub struct Hit8 {
    /// One bit per hit lane.
    pub mask: u32,
    /// Ray parameter.
    pub t: F8,
    /// Barycentric weight of vertex 1.
    pub b1: F8,
    /// Barycentric weight of vertex 2.
    pub b2: F8,
}

impl Hit8 {
    /// No lane hit.
    #[inline(always)]
    pub fn none() -> Hit8 {
        let zero = F8::splat(0.0);
        Hit8 {
            mask: 0,
            t: zero,
            b1: zero,
            b2: zero,
        }
    }
}

/// Replaces the lanes `lanes` of `hits` by the one-ray results for their rays (the default
/// packet test, and the packet kernels' exact fallback for rare lanes).
#[inline(never)]
#[cold]
pub fn scalar_lanes8<I: Intersector>(
    tri: &Triangle,
    rays: &Ray8,
    t_max: F8,
    lanes: u32,
    mut hits: Hit8,
) -> Hit8 {
    let (mut ht, mut hb1, mut hb2) = (hits.t.to_array(), hits.b1.to_array(), hits.b2.to_array());
    hits.mask &= !lanes;
    let tm = t_max.to_array();
    let mut m = lanes;
    while m != 0 {
        let i = m.trailing_zeros() as usize;
        m &= m - 1;
        let ray = &rays.rays[i];
        if let Some(TriHit { t, b1, b2 }) = I::intersect(tri, ray, &I::prepare(ray), tm[i]) {
            hits.mask |= 1 << i;
            ht[i] = t;
            hb1[i] = b1;
            hb2[i] = b2;
        }
    }
    Hit8 {
        mask: hits.mask,
        t: F8::from_array(ht),
        b1: F8::from_array(hb1),
        b2: F8::from_array(hb2),
    }
}
