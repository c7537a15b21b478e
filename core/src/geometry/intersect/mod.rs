//! Ray/triangle intersection: the [`Intersector`] trait (one ray against one triangle, one ray
//! against a [`Tri4`] packet of four, eight rays of a [`Ray8`] against one triangle, all lanes
//! bit-identical to the one-ray test) and its two methods.

mod projected;
mod watertight;

pub use projected::ProjectedIntersector;
pub use watertight::{Shear, Shear8, WatertightIntersector};

use super::ray8::{self, Hit8, Ray8};
use super::simd;
use super::{Hit4, Ray, Tri4, Tri4Plane, TriHit, Triangle};

/// A ray/triangle intersection method. `Prepared` holds per-ray data computed once and reused
/// for every triangle the ray is tested against.
pub trait Intersector: Copy + Send + Sync + 'static {
    /// Per-ray precomputation.
    type Prepared: Copy;
    /// Name used on the command line.
    const NAME: &'static str;
    /// Whether no ray slips between two triangles that share an edge. Shadow segments that
    /// share an origin may then be tested with the [`fan::Fan`], which is watertight too.
    const WATERTIGHT: bool;
    /// Whether [`Intersector::intersect4`] reads the packet's [`Tri4Plane`] (the BVH then
    /// builds those on first use and passes them; otherwise it passes `None`).
    const READS_PLANE: bool = false;
    /// Precomputes per-ray data.
    fn prepare(ray: &Ray) -> Self::Prepared;
    /// Per-packet precomputation for [`Intersector::intersect8`].
    type Prepared8: Copy;
    /// Precomputes per-packet data.
    fn prepare8(rays: &Ray8) -> Self::Prepared8;
    /// Intersects the ray with a triangle for `t` in (0, `t_max`).
    fn intersect(tri: &Triangle, ray: &Ray, pre: &Self::Prepared, t_max: f32) -> Option<TriHit>;
    /// Intersects the ray with the four triangles `tris`, packed as `packet`, for `t` in
    /// (0, `t_max`): lane `i` is bit-for-bit what [`Intersector::intersect`] returns for
    /// `tris[i]`. The default tests them one at a time; the built-in intersectors use SIMD.
    #[inline(always)]
    fn intersect4(
        tris: PacketTris<'_>,
        packet: &Tri4,
        plane: Option<&Tri4Plane>,
        ray: &Ray,
        pre: &Self::Prepared,
        t_max: f32,
    ) -> Hit4 {
        let _ = (packet, plane);
        let none = Hit4 {
            mask: 0,
            t: simd::F4::splat(0.0),
            b1: simd::F4::splat(0.0),
            b2: simd::F4::splat(0.0),
        };
        scalar_lanes::<Self>(tris, ray, pre, t_max, 0b1111, none)
    }
    /// Intersects the rays of `rays` in the lanes `lanes` with `tri`, lane `i` for `t` in
    /// (0, `t_max[i]`): lane `i` is bit-for-bit what [`Intersector::intersect`] returns for
    /// ray `i`. The default tests the rays one at a time; the built-in intersectors use SIMD.
    #[inline(always)]
    fn intersect8(
        tri: &Triangle,
        rays: &Ray8,
        pre: &Self::Prepared8,
        t_max: simd::F8,
        lanes: u32,
    ) -> Hit8 {
        let _ = pre;
        ray8::scalar_lanes8::<Self>(tri, rays, t_max, lanes, Hit8::none())
    }
}

/// The four triangles of a packet: lane `i` is `all[ids[i]]` (unused lanes repeat lane 0).
#[derive(Clone, Copy, Debug)]
pub struct PacketTris<'a> {
    all: &'a [Triangle],
    ids: &'a [u32; 4],
}

impl<'a> PacketTris<'a> {
    /// Lane `i` is `all[ids[i]]`.
    #[inline(always)]
    pub fn new(all: &'a [Triangle], ids: &'a [u32; 4]) -> Self {
        PacketTris { all, ids }
    }

    /// The triangle of lane `i`.
    #[inline(always)]
    pub fn get(&self, i: usize) -> &'a Triangle {
        &self.all[self.ids[i] as usize]
    }
}

/// Replaces the lanes `lanes` of `hits` by the scalar results for those triangles (the default
/// packet test, and the packet kernels' exact fallback for rare lanes).
#[inline(never)]
#[cold]
pub fn scalar_lanes<I: Intersector>(
    tris: PacketTris<'_>,
    ray: &Ray,
    pre: &I::Prepared,
    t_max: f32,
    lanes: u32,
    hits: Hit4,
) -> Hit4 {
    let mut t = hits.t.to_array();
    let mut b1 = hits.b1.to_array();
    let mut b2 = hits.b2.to_array();
    let mut mask = hits.mask & !lanes;
    for i in 0..4 {
        if lanes >> i & 1 == 0 {
            continue;
        }
        if let Some(h) = I::intersect(tris.get(i), ray, pre, t_max) {
            mask |= 1 << i;
            t[i] = h.t;
            b1[i] = h.b1;
            b2[i] = h.b2;
        }
    }
    Hit4 {
        mask,
        t: simd::F4::from_array(t),
        b1: simd::F4::from_array(b1),
        b2: simd::F4::from_array(b2),
    }
}

crate::named_enum! {
    /// Which intersector to use (selected at run time, dispatched once per tile).
    #[derive(Default)]
    pub enum IntersectorKind: "intersector" {
        /// The original program's method: the plane, then a point-in-triangle test in the 2D
        /// projection that drops the normal's dominant axis.
        Projected = "projected",
        /// Woop, Benthin & Wald 2013.
        #[default]
        Watertight = "watertight",
    }
    aliases { "seed" => Projected }
}

impl IntersectorKind {
    /// Intersects one ray with one triangle (for tests and the stress suite; the BVH uses the
    /// statically dispatched [`Intersector`] methods).
    pub fn intersect(self, tri: &Triangle, ray: &Ray, t_max: f32) -> Option<TriHit> {
        match self {
            IntersectorKind::Projected => ProjectedIntersector::intersect(
                tri,
                ray,
                &ProjectedIntersector::prepare(ray),
                t_max,
            ),
            IntersectorKind::Watertight => WatertightIntersector::intersect(
                tri,
                ray,
                &WatertightIntersector::prepare(ray),
                t_max,
            ),
        }
    }
}

#[cfg(test)]
mod tests;
