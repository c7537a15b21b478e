//! Bounding volume hierarchy over triangles, by stage: [`build`] (binned SAH, binary tree),
//! [`collapse`] (into 8-wide nodes, [`node`], with leaves of four-triangle packets), one-ray
//! [`traverse`], packet [`traverse8`], and region [`query`]. The facade exposes what pbrt-v4's
//! `aggregates.h` does: build, bounds, closest hit and any hit (for one ray and for packets),
//! plus the region queries the shadow classification needs.

mod build;
mod collapse;
mod node;
mod query;
mod traverse;
mod traverse8;

use crate::geometry::ray8::LANES;
use crate::geometry::simd::{F8, M8};
use crate::geometry::{Bounds3, Intersector, Ray, Ray8, Tri4, Tri4Plane, TriHit, Triangle};
use build::build_tree;
use collapse::Collapse;
use node::{WideNode, empty_node, set_child};

/// A BVH over triangles: a binned-SAH binary tree collapsed into an 8-wide tree whose leaves hold
/// packets of four triangles. It owns the triangles, reordered for locality.
#[derive(Clone, Debug)]
pub struct Bvh {
    nodes: Vec<WideNode>,
    packets: Vec<Tri4>,
    /// The projected intersector's data per packet, built on its first traversal.
    planes: std::sync::OnceLock<Vec<Tri4Plane>>,
    /// The triangles, in input order (for [`Bvh::triangle`], the packet kernels' exact
    /// fallback and the region queries).
    tris: Vec<Triangle>,
    /// Input index of each lane of each packet.
    prim_ids: Vec<[u32; 4]>,
    /// Bounds of all triangles (empty box when there are none).
    bounds: Bounds3,
}

/// A closest hit: which input triangle and where.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    /// Index of the triangle in the input order.
    pub prim: u32,
    /// Parameter and barycentrics.
    pub tri: TriHit,
}

impl Bvh {
    /// Builds a BVH over `tris`.
    pub fn new(tris: Vec<Triangle>) -> Bvh {
        let (bin, order) = build_tree(&tris);
        let bounds = tris.iter().fold(Bounds3::EMPTY, |b, t| b.union(t.bounds()));
        // Exactly the packets the leaves need (ceil(count / 4) each), so nothing is reserved
        // twice over.
        let npackets: usize = bin.iter().map(|n| (n.count as usize).div_ceil(4)).sum();
        let mut out = Bvh {
            nodes: Vec::new(),
            packets: Vec::with_capacity(npackets),
            planes: std::sync::OnceLock::new(),
            tris: Vec::new(),
            prim_ids: Vec::with_capacity(npackets),
            bounds,
        };
        if !bin.is_empty() {
            let c = Collapse {
                bin: &bin,
                order: &order,
                tris: &tris,
            };
            if bin[0].count > 0 {
                // A single leaf: give it a root so traversal always starts at a node.
                out.nodes.push(empty_node());
                let r = c.leaf(&bin[0], &mut out);
                set_child(&mut out.nodes[0], 0, &bin[0], r);
            } else {
                c.node(0, &mut out);
            }
        }
        out.nodes.shrink_to_fit();
        out.tris = tris;
        out
    }

    /// The projected intersector's packets (built on first use).
    pub(crate) fn planes(&self) -> &[Tri4Plane] {
        self.planes.get_or_init(|| {
            let tri = |i: u32| self.tris[i as usize];
            self.prim_ids
                .iter()
                .map(|ids| Tri4Plane::new(&ids.map(tri)))
                .collect()
        })
    }

    /// Number of triangles.
    pub fn len(&self) -> usize {
        self.tris.len()
    }

    /// Whether the BVH holds no triangle.
    pub fn is_empty(&self) -> bool {
        self.tris.is_empty()
    }

    /// Bytes the BVH holds on the heap (nodes, packets, triangles, indices).
    pub fn heap_bytes(&self) -> usize {
        use std::mem::size_of;
        self.nodes.capacity() * size_of::<WideNode>()
            + self.packets.capacity() * size_of::<Tri4>()
            + self
                .planes
                .get()
                .map_or(0, |p| p.capacity() * size_of::<Tri4Plane>())
            + self.tris.capacity() * size_of::<Triangle>()
            + self.prim_ids.capacity() * size_of::<[u32; 4]>()
    }

    /// Bounds of all the triangles (an empty box, min > max, when there are none).
    pub fn bounds(&self) -> Bounds3 {
        self.bounds
    }

    /// The triangle with this input index.
    #[inline]
    pub fn triangle(&self, prim: u32) -> &Triangle {
        &self.tris[prim as usize]
    }

    /// Closest hit with `t` in (0, `t_max`).
    #[inline]
    pub fn closest<I: Intersector>(&self, ray: &Ray, t_max: f32) -> Option<Hit> {
        let mut best: Option<(u32, TriHit)> = None;
        self.traverse::<I, false, true>(ray, t_max, |p, h, t_max| {
            // The nearest hit lane; on a tie the first, as a triangle-by-triangle loop would.
            let ts = h.t.to_array();
            let mut m = h.mask;
            let mut lane = m.trailing_zeros() as usize;
            m &= m - 1;
            while m != 0 {
                let l = m.trailing_zeros() as usize;
                if ts[l] < ts[lane] {
                    lane = l;
                }
                m &= m - 1;
            }
            *t_max = ts[lane];
            best = Some((
                self.prim_ids[p][lane],
                TriHit {
                    t: ts[lane],
                    b1: h.b1.to_array()[lane],
                    b2: h.b2.to_array()[lane],
                },
            ));
            false
        });
        best.map(|(prim, tri)| Hit { prim, tri })
    }

    /// Whether anything is hit with `t` in (0, `t_max`); stops at the first hit.
    #[inline]
    pub fn any_hit<I: Intersector>(&self, ray: &Ray, t_max: f32) -> bool {
        let mut found = false;
        self.traverse::<I, true, false>(ray, t_max, |_, _, _| {
            found = true;
            true
        });
        found
    }

    /// Whether anything is hit with `t` in (0, `t_max`), ignoring triangles for which `skip`
    /// (given the input index) returns true.
    #[inline]
    pub fn any_hit_filtered<I: Intersector>(
        &self,
        ray: &Ray,
        t_max: f32,
        skip: impl Fn(u32) -> bool,
    ) -> bool {
        let mut found = false;
        self.traverse::<I, true, false>(ray, t_max, |p, h, _| {
            let ids = &self.prim_ids[p];
            let mut m = h.mask;
            while m != 0 {
                if !skip(ids[m.trailing_zeros() as usize]) {
                    found = true;
                    return true;
                }
                m &= m - 1;
            }
            false
        });
        found
    }

    /// Closest hits of up to [`LANES`] rays traced as one packet, each with `t` in
    /// (0, `t_max`): element `i` for `rays[i]`, as [`Bvh::closest`] finds it (on an exact tie
    /// between two triangles the packet may report the other one).
    pub fn closest8<I: Intersector>(&self, rays: &[Ray], t_max: f32) -> [Option<Hit>; LANES] {
        let packet = Ray8::new(rays);
        let pre = I::prepare8(&packet);
        let mut best = F8::splat(t_max);
        let mut prim = [u32::MAX; LANES];
        let (mut b1, mut b2) = (F8::splat(0.0), F8::splat(0.0));
        let mut found = 0u32;
        self.traverse8::<I, false>(&packet, &pre, &mut best, |p, lane, h, best, _| {
            // The packet's triangles were tested against the same `t_max`, as the one-ray
            // kernel tests them: the nearest wins, the first on a tie.
            let m = h.mask & h.t.lt(*best).bits();
            if m == 0 {
                return;
            }
            let sel = M8::from_bits(m);
            *best = sel.select(h.t, *best);
            b1 = sel.select(h.b1, b1);
            b2 = sel.select(h.b2, b2);
            let mut r = m;
            while r != 0 {
                let i = r.trailing_zeros() as usize;
                r &= r - 1;
                prim[i] = self.prim_ids[p][lane];
            }
            found |= m;
        });
        let (t, b1, b2) = (best.to_array(), b1.to_array(), b2.to_array());
        std::array::from_fn(|i| {
            (found >> i & 1 != 0).then(|| Hit {
                prim: prim[i],
                tri: TriHit {
                    t: t[i],
                    b1: b1[i],
                    b2: b2[i],
                },
            })
        })
    }

    /// Any-hit for up to [`LANES`] rays traced as one packet, ray `i` with `t` in
    /// (0, `t_max[i]`): bit `i` of the result is set if ray `i` hits anything. Stops when
    /// every ray has.
    pub fn any_hit8<I: Intersector>(&self, rays: &[Ray], t_max: &[f32]) -> u32 {
        assert_eq!(rays.len(), t_max.len(), "one t_max per ray");
        let packet = Ray8::new(rays);
        let pre = I::prepare8(&packet);
        let mut tm = F8::from_array(std::array::from_fn(|i| t_max[i.min(t_max.len() - 1)]));
        let mut blocked = 0u32;
        self.traverse8::<I, true>(&packet, &pre, &mut tm, |_, _, h, _, active| {
            blocked |= h.mask;
            *active &= !h.mask;
        });
        blocked
    }
}

#[cfg(test)]
mod tests;
