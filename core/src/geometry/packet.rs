//! Four triangles in structure-of-arrays form, so one ray is tested against all four with 4-wide
//! SIMD (the BVH's leaves are made of these). The packet stores exact copies of the values the
//! scalar intersectors read or compute per triangle, so the packet kernels return bit-for-bit the
//! scalar results.

use super::Triangle;
use super::simd::{F4, M4};

/// Four triangles' vertices, lane `i` holding triangle `i` (what the watertight test reads). A
/// packet of fewer than four triangles repeats its first triangle in the unused lanes, which
/// changes no closest or any hit.
#[derive(Clone, Copy, Debug)]
pub struct Tri4 {
    /// Vertex `j`, axis `a` at `v[j][a]`.
    pub v: [[F4; 3]; 3],
    /// Geometric normal per axis.
    pub n: [F4; 3],
    /// |normal| per axis.
    pub n_abs: [F4; 3],
}

/// What the projected test reads of four triangles (lanes as in [`Tri4`]). Kept apart from
/// [`Tri4`], and built only when a projected traversal first needs it: it is about the size of the
/// vertices and normals, and the default intersector never reads it.
#[derive(Clone, Copy, Debug)]
pub struct Tri4Plane {
    /// Plane offset `n . v0`.
    pub plane_d: F4,
    /// Bound on the vertices' distance from the stored plane.
    pub plane_err: F4,
    /// Lanes whose dropped (dominant-normal) axis is x, resp. y; the others drop z.
    pub drop_x: M4,
    /// See `drop_x`.
    pub drop_y: M4,
    /// Vertices projected to the two kept axes: `pv[j] = (v_j[a], v_j[b])`.
    pub pv: [[F4; 2]; 3],
    /// Projected edges `pe[j] = pv[(j + 1) % 3] - pv[j]`, as the projected test computes them.
    pub pe: [[F4; 2]; 3],
}

/// The value of `g` per lane of up to four triangles (unused lanes repeat the first).
fn lanes(tris: &[Triangle], g: impl Fn(&Triangle) -> f32) -> F4 {
    let lane = |i: usize| &tris[if i < tris.len() { i } else { 0 }];
    F4::from_array([0, 1, 2, 3].map(|i| g(lane(i))))
}

impl Tri4 {
    /// Packs one to four triangles.
    pub fn new(tris: &[Triangle]) -> Tri4 {
        assert!(
            !tris.is_empty() && tris.len() <= 4,
            "a packet holds 1 to 4 triangles"
        );
        Tri4 {
            v: [0, 1, 2].map(|j| [0, 1, 2].map(|a| lanes(tris, |t| t.v[j].to_array()[a]))),
            n: [0, 1, 2].map(|a| lanes(tris, |t| t.n.to_array()[a])),
            n_abs: [0, 1, 2].map(|a| lanes(tris, |t| t.n.abs().to_array()[a])),
        }
    }
}

impl Tri4Plane {
    /// Packs one to four triangles.
    pub fn new(tris: &[Triangle]) -> Tri4Plane {
        assert!(
            !tris.is_empty() && tris.len() <= 4,
            "a packet holds 1 to 4 triangles"
        );
        let lane = |i: usize| &tris[if i < tris.len() { i } else { 0 }];
        let f = |g: &dyn Fn(&Triangle) -> f32| F4::from_array([0, 1, 2, 3].map(|i| g(lane(i))));
        let m = |g: &dyn Fn(&Triangle) -> bool| {
            M4::from_bits((0..4).map(|i| (g(lane(i)) as u32) << i).sum())
        };
        let proj = |t: &Triangle, j: usize, k: usize| t.v[j].to_array()[t.proj[k] as usize];
        Tri4Plane {
            plane_d: f(&|t| t.plane_d),
            plane_err: f(&|t| t.plane_err),
            // proj = [1, 2] drops x, [2, 0] drops y, [0, 1] drops z.
            drop_x: m(&|t| t.proj[0] == 1),
            drop_y: m(&|t| t.proj[0] == 2),
            pv: [0, 1, 2].map(|j| [0, 1].map(|k| f(&|t| proj(t, j, k)))),
            pe: [0, 1, 2].map(|j| [0, 1].map(|k| f(&|t| proj(t, (j + 1) % 3, k) - proj(t, j, k)))),
        }
    }
}

/// The results of one ray against a [`Tri4`]: which lanes hit, and per lane the parameter and
/// barycentrics (meaningful only in hit lanes).
#[derive(Clone, Copy, Debug)]
pub struct Hit4 {
    /// One bit per hit lane.
    pub mask: u32,
    /// Ray parameter.
    pub t: F4,
    /// Barycentric weight of vertex 1.
    pub b1: F4,
    /// Barycentric weight of vertex 2.
    pub b2: F4,
}
