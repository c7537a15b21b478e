//! Bounding volume hierarchy over triangles: binned SAH build (pbrt-v4 `BVHAggregate` style,
//! flattened depth-first so the left child follows its parent), closest-hit and any-hit queries.

use crate::geometry::simd::F4;
use crate::geometry::{Hit4, Intersector, Ray, Tri4, TriHit, Triangle, gamma};
use glam::Vec3;
use std::mem::MaybeUninit;

const BINS: usize = 12;
const MAX_LEAF: usize = 4;
/// Traversal stack entries (a child and its entry distance); 4-wide nodes push at most three
/// per level.
const STACK: usize = 192;

/// A node of the binary SAH tree the builder makes first (then collapsed into [`Node4`]s):
/// bounds plus either the right child (interior) or a triangle range (leaf).
#[derive(Clone, Copy, Debug)]
struct Node {
    bounds: [[f32; 3]; 2],
    /// Interior: index of the second child. Leaf: first triangle.
    offset: u32,
    /// Number of triangles; 0 for an interior node.
    count: u16,
    /// Split axis of an interior node.
    axis: u16,
}

/// A 4-wide node: the boxes of up to four children in structure-of-arrays form, so one ray is
/// slab-tested against all four with SIMD (independent tests, no branch per child).
#[derive(Clone, Copy, Debug)]
#[repr(C, align(64))]
struct Node4 {
    /// `b[a]` = the children's minimum on axis `a`, `b[3 + a]` their maximum; lane = child.
    /// An unused slot has an empty box (+inf, -inf), which no ray meets.
    b: [F4; 6],
    /// Per lane a [`ChildRef`].
    child: [u32; 4],
}

/// A child reference: a [`Node4`] index, or (top bit set) a leaf of `1..=16` consecutive
/// triangle packets: bits 4..31 the first packet, bits 0..4 the count minus one.
const LEAF: u32 = 1 << 31;
const EMPTY: u32 = u32::MAX;
const MAX_PACKETS: usize = 16;

#[inline(always)]
fn leaf_ref(first: usize, count: usize) -> u32 {
    debug_assert!((1..=MAX_PACKETS).contains(&count) && first < 1 << 27);
    LEAF | (first as u32) << 4 | (count as u32 - 1)
}

/// A BVH over triangles: a binned-SAH binary tree collapsed into a 4-wide tree whose leaves hold
/// packets of four triangles. It owns the triangles, reordered for locality.
#[derive(Clone, Debug)]
pub struct Bvh {
    nodes: Vec<Node4>,
    packets: Vec<Tri4>,
    /// The scalar triangles of each packet (unused lanes repeat lane 0), for the exact fallback
    /// of the packet kernels and for [`Bvh::triangle`].
    tris: Vec<[Triangle; 4]>,
    /// Input index of each lane of each packet.
    prim_ids: Vec<[u32; 4]>,
    /// Where input triangle `i` is stored: packet * 4 + lane.
    slots: Vec<u32>,
}

/// A closest hit: which input triangle and where.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    /// Index of the triangle in the input order.
    pub prim: u32,
    /// Parameter and barycentrics.
    pub tri: TriHit,
}

#[derive(Clone, Copy)]
struct Aabb {
    min: Vec3,
    max: Vec3,
}

impl Aabb {
    const EMPTY: Aabb = Aabb {
        min: Vec3::splat(f32::INFINITY),
        max: Vec3::splat(f32::NEG_INFINITY),
    };
    fn grow(&mut self, o: &Aabb) {
        self.min = self.min.min(o.min);
        self.max = self.max.max(o.max);
    }
    fn grow_point(&mut self, p: Vec3) {
        self.min = self.min.min(p);
        self.max = self.max.max(p);
    }
    fn area(&self) -> f32 {
        let d = (self.max - self.min).max(Vec3::ZERO);
        2.0 * (d.x * d.y + d.y * d.z + d.z * d.x)
    }
}

struct BuildPrim {
    bounds: Aabb,
    centroid: Vec3,
    index: u32,
}

impl Bvh {
    /// Builds a BVH over `tris`.
    pub fn new(tris: Vec<Triangle>) -> Bvh {
        let mut prims: Vec<BuildPrim> = tris
            .iter()
            .enumerate()
            .map(|(i, t)| {
                let (min, max) = t.bounds();
                BuildPrim {
                    bounds: Aabb { min, max },
                    centroid: (min + max) * 0.5,
                    index: i as u32,
                }
            })
            .collect();
        let mut bin = Vec::with_capacity(2 * tris.len().max(1));
        if !prims.is_empty() {
            build(&mut prims, 0, &mut bin);
        }
        let order: Vec<u32> = prims.iter().map(|p| p.index).collect();
        let mut out = Bvh {
            nodes: Vec::new(),
            packets: Vec::new(),
            tris: Vec::new(),
            prim_ids: Vec::new(),
            slots: vec![0; tris.len()],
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
        out
    }

    /// Number of triangles.
    pub fn len(&self) -> usize {
        self.slots.len()
    }

    /// Whether the BVH holds no triangle.
    pub fn is_empty(&self) -> bool {
        self.slots.is_empty()
    }

    /// Number of (4-wide) nodes.
    pub fn node_count(&self) -> usize {
        self.nodes.len()
    }

    /// Number of triangle packets in the leaves.
    pub fn packet_count(&self) -> usize {
        self.packets.len()
    }

    /// A human-readable outline of the tree (boxes, children, packets), for tuning the build.
    #[doc(hidden)]
    pub fn outline(&self) -> String {
        let mut s = String::new();
        self.outline_node(0, 0, &mut s);
        s
    }

    fn outline_node(&self, r: u32, depth: usize, s: &mut String) {
        use std::fmt::Write;
        let pad = "  ".repeat(depth);
        if r & LEAF != 0 {
            let first = ((r & !LEAF) >> 4) as usize;
            for p in first..=first + (r & 15) as usize {
                let _ = writeln!(s, "{pad}packet {p}: prims {:?}", self.prim_ids[p]);
            }
            return;
        }
        let n = &self.nodes[r as usize];
        let b = n.b.map(F4::to_array);
        for i in 0..4 {
            if n.child[i] == EMPTY {
                continue;
            }
            let _ = writeln!(
                s,
                "{pad}child {i}: [{:.2} {:.2} {:.2}]..[{:.2} {:.2} {:.2}]",
                b[0][i], b[1][i], b[2][i], b[3][i], b[4][i], b[5][i]
            );
            self.outline_node(n.child[i], depth + 1, s);
        }
    }

    /// The triangle with this input index.
    #[inline]
    pub fn triangle(&self, prim: u32) -> &Triangle {
        let s = self.slots[prim as usize] as usize;
        &self.tris[s / 4][s % 4]
    }

    /// Closest hit with `t` in (0, `t_max`).
    #[inline]
    pub fn closest<I: Intersector>(&self, ray: &Ray, t_max: f32) -> Option<Hit> {
        let mut best: Option<(u32, TriHit)> = None;
        self.traverse::<I, false>(ray, t_max, |p, h, t_max| {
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
        self.traverse::<I, true>(ray, t_max, |_, _, _| {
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
        self.traverse::<I, true>(ray, t_max, |p, h, _| {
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

    /// Input indices of the triangles whose bounds overlap the box `[min, max]` and pass `keep`.
    pub fn query_box(
        &self,
        min: Vec3,
        max: Vec3,
        mut keep: impl FnMut(u32, &Triangle) -> bool,
        out: &mut Vec<u32>,
    ) {
        if self.nodes.is_empty() {
            return;
        }
        let mut stack = vec![0u32];
        while let Some(cur) = stack.pop() {
            if cur & LEAF != 0 {
                let first = ((cur & !LEAF) >> 4) as usize;
                for p in first..=first + (cur & 15) as usize {
                    let ids = &self.prim_ids[p];
                    for lane in 0..4 {
                        // Unused lanes repeat lane 0.
                        if lane > 0 && ids[lane] == ids[0] {
                            break;
                        }
                        let t = &self.tris[p][lane];
                        let (tmin, tmax) = t.bounds();
                        if tmin.cmple(max).all() && tmax.cmpge(min).all() && keep(ids[lane], t) {
                            out.push(ids[lane]);
                        }
                    }
                }
                continue;
            }
            let n = &self.nodes[cur as usize];
            let b = n.b.map(F4::to_array);
            for i in 0..4 {
                let overlap = (0..3).all(|a| b[a][i] <= max[a] && b[3 + a][i] >= min[a]);
                if n.child[i] != EMPTY && overlap {
                    stack.push(n.child[i]);
                }
            }
        }
    }

    /// Traversal, nearest child first; `on_leaf_hit(packet, hits, t_max)` is called for every
    /// packet with a hit lane and returns true to stop. `ANY` (any-hit) skips the re-check of
    /// postponed children against a shrunk `t_max`, since any-hit never shrinks it.
    #[inline(always)]
    fn traverse<I: Intersector, const ANY: bool>(
        &self,
        ray: &Ray,
        t_max: f32,
        mut on_leaf_hit: impl FnMut(usize, Hit4, &mut f32) -> bool,
    ) {
        if self.nodes.is_empty() {
            return;
        }
        let mut t_max = t_max;
        let pre = I::prepare(ray);
        let inv = (Vec3::ONE / ray.d).to_array();
        let o = ray.o.to_array();
        // Per axis, which of a box's two planes the ray meets first: near[a] is the index of
        // that plane in `Node4::b`, far[a] of the other.
        let near: [usize; 3] = [0, 1, 2].map(|a| a + 3 * (inv[a] < 0.0) as usize);
        let far: [usize; 3] = [0, 1, 2].map(|a| a + 3 * (inv[a] >= 0.0) as usize);
        let o4 = o.map(F4::splat);
        let inv4 = inv.map(F4::splat);
        // The far distances are widened by 1 + 2 gamma(3) so that rounding never culls a box
        // the exact ray meets (pbrt-v4 Bounds3::IntersectP); this keeps the watertight test
        // watertight.
        let widen = F4::splat(1.0 + 2.0 * gamma(3));
        let zero = F4::splat(0.0);

        let mut stack: [MaybeUninit<(u32, f32)>; STACK] = [MaybeUninit::uninit(); STACK];
        let mut sp = 0usize;
        let mut cur = 0u32;
        loop {
            if cur & LEAF == 0 {
                let n = &self.nodes[cur as usize];
                // Slab values come first in max/min so that the NaN of 0 * inf (a ray in a slab's
                // plane) leaves the accumulator as it was instead of rejecting the box.
                let tx0 = (n.b[near[0]] - o4[0]) * inv4[0];
                let ty0 = (n.b[near[1]] - o4[1]) * inv4[1];
                let tz0 = (n.b[near[2]] - o4[2]) * inv4[2];
                let tx1 = (n.b[far[0]] - o4[0]) * inv4[0];
                let ty1 = (n.b[far[1]] - o4[1]) * inv4[1];
                let tz1 = (n.b[far[2]] - o4[2]) * inv4[2];
                let t0 = tz0.max(ty0.max(tx0.max(zero)));
                let t1 = (tz1 * widen).min((ty1 * widen).min((tx1 * widen).min(F4::splat(t_max))));
                let mut mask = t0.le(t1).bits();
                if mask != 0 {
                    let tn = t0.to_array();
                    let c = &n.child;
                    let first = mask.trailing_zeros() as usize;
                    mask &= mask - 1;
                    if mask == 0 {
                        cur = c[first];
                        continue;
                    }
                    let second = mask.trailing_zeros() as usize;
                    mask &= mask - 1;
                    if mask == 0 {
                        // Two hits: go to the nearer, keep the other.
                        let (a, b) = if tn[second] < tn[first] {
                            (second, first)
                        } else {
                            (first, second)
                        };
                        stack[sp] = MaybeUninit::new((c[b], tn[b]));
                        sp += 1;
                        cur = c[a];
                        continue;
                    }
                    // Three or four hits: push them all, sort the pushed entries so the nearest
                    // is on top, and pop it.
                    let base = sp;
                    stack[sp] = MaybeUninit::new((c[first], tn[first]));
                    stack[sp + 1] = MaybeUninit::new((c[second], tn[second]));
                    sp += 2;
                    while mask != 0 {
                        let i = mask.trailing_zeros() as usize;
                        mask &= mask - 1;
                        stack[sp] = MaybeUninit::new((c[i], tn[i]));
                        sp += 1;
                    }
                    // SAFETY: entries base..sp were just written.
                    let top = unsafe {
                        &mut *(&mut stack[base..sp] as *mut [MaybeUninit<(u32, f32)>]
                            as *mut [(u32, f32)])
                    };
                    // Descending by distance: insertion sort of 3 or 4 entries.
                    for i in 1..top.len() {
                        let mut j = i;
                        while j > 0 && top[j - 1].1 < top[j].1 {
                            top.swap(j - 1, j);
                            j -= 1;
                        }
                    }
                    sp -= 1;
                    cur = top[top.len() - 1].0;
                    continue;
                }
            } else {
                let first = ((cur & !LEAF) >> 4) as usize;
                for p in first..=first + (cur & 15) as usize {
                    let h = I::intersect4(&self.tris[p], &self.packets[p], ray, &pre, t_max);
                    if h.mask != 0 && on_leaf_hit(p, h, &mut t_max) {
                        return;
                    }
                }
            }
            // Pop the next child still in front of the nearest hit.
            loop {
                if sp == 0 {
                    return;
                }
                sp -= 1;
                // SAFETY: entries below sp were written before sp passed them.
                let (r, tn) = unsafe { stack[sp].assume_init() };
                if ANY || tn <= t_max {
                    cur = r;
                    break;
                }
            }
        }
    }
}

fn empty_node() -> Node4 {
    Node4 {
        b: [
            F4::splat(f32::INFINITY),
            F4::splat(f32::INFINITY),
            F4::splat(f32::INFINITY),
            F4::splat(f32::NEG_INFINITY),
            F4::splat(f32::NEG_INFINITY),
            F4::splat(f32::NEG_INFINITY),
        ],
        child: [EMPTY; 4],
    }
}

/// Puts the box of binary node `bn` and the reference `r` into lane `lane` of `n`.
fn set_child(n: &mut Node4, lane: usize, bn: &Node, r: u32) {
    for a in 0..3 {
        let mut lo = n.b[a].to_array();
        let mut hi = n.b[3 + a].to_array();
        lo[lane] = bn.bounds[0][a];
        hi[lane] = bn.bounds[1][a];
        n.b[a] = F4::from_array(lo);
        n.b[3 + a] = F4::from_array(hi);
    }
    n.child[lane] = r;
}

/// Collapses the binary tree into 4-wide nodes (each takes its node's children, then repeatedly
/// opens the child of largest surface area until it has four), emitting nodes and packets in
/// depth-first order.
struct Collapse<'a> {
    bin: &'a [Node],
    order: &'a [u32],
    tris: &'a [Triangle],
}

impl Collapse<'_> {
    fn leaf(&self, n: &Node, out: &mut Bvh) -> u32 {
        let first = out.packets.len();
        let ids = &self.order[n.offset as usize..n.offset as usize + n.count as usize];
        for chunk in ids.chunks(4) {
            let tris: Vec<Triangle> = chunk.iter().map(|&i| self.tris[i as usize]).collect();
            let slot = out.packets.len() as u32 * 4;
            for (lane, &i) in chunk.iter().enumerate() {
                out.slots[i as usize] = slot + lane as u32;
            }
            out.packets.push(Tri4::new(&tris));
            out.tris.push([0, 1, 2, 3].map(|l| tris[if l < tris.len() { l } else { 0 }]));
            out.prim_ids
                .push([0, 1, 2, 3].map(|l| chunk[if l < chunk.len() { l } else { 0 }]));
        }
        leaf_ref(first, out.packets.len() - first)
    }

    fn node(&self, bi: usize, out: &mut Bvh) -> u32 {
        let area = |i: usize| {
            let b = &self.bin[i].bounds;
            Aabb {
                min: Vec3::from(b[0]),
                max: Vec3::from(b[1]),
            }
            .area()
        };
        let mut kids = vec![bi + 1, self.bin[bi].offset as usize];
        while kids.len() < 4 {
            let open = kids
                .iter()
                .enumerate()
                .filter(|(_, k)| self.bin[**k].count == 0)
                .max_by(|a, b| area(*a.1).total_cmp(&area(*b.1)));
            let Some((i, &k)) = open else { break };
            kids[i] = k + 1;
            kids.insert(i + 1, self.bin[k].offset as usize);
        }
        let index = out.nodes.len();
        out.nodes.push(empty_node());
        for (lane, &k) in kids.iter().enumerate() {
            let bn = &self.bin[k];
            let r = if bn.count > 0 {
                self.leaf(bn, out)
            } else {
                self.node(k, out)
            };
            set_child(&mut out.nodes[index], lane, bn, r);
        }
        index as u32
    }
}

/// Builds the subtree over `prims` (which it reorders) and returns its node index.
fn build(prims: &mut [BuildPrim], first: u32, nodes: &mut Vec<Node>) -> u32 {
    let mut bounds = Aabb::EMPTY;
    let mut cbounds = Aabb::EMPTY;
    for p in prims.iter() {
        bounds.grow(&p.bounds);
        cbounds.grow_point(p.centroid);
    }
    let index = nodes.len() as u32;
    nodes.push(Node {
        bounds: [bounds.min.to_array(), bounds.max.to_array()],
        offset: first,
        count: prims.len() as u16,
        axis: 0,
    });
    let n = prims.len();
    let extent = cbounds.max - cbounds.min;
    let axis = if extent.x >= extent.y && extent.x >= extent.z {
        0
    } else if extent.y >= extent.z {
        1
    } else {
        2
    };
    if n == 1 || (n <= MAX_LEAF && extent[axis] <= 0.0) {
        return index;
    }

    // Binned SAH along the widest centroid axis.
    let mid = if extent[axis] > 0.0 {
        let mut bins = [(Aabb::EMPTY, 0usize); BINS];
        let scale = BINS as f32 / extent[axis];
        let bin_of = |c: Vec3| (((c[axis] - cbounds.min[axis]) * scale) as usize).min(BINS - 1);
        for p in prims.iter() {
            let b = &mut bins[bin_of(p.centroid)];
            b.0.grow(&p.bounds);
            b.1 += 1;
        }
        let mut best = (f32::INFINITY, 0usize);
        for split in 1..BINS {
            let (mut lb, mut lc, mut rb, mut rc) = (Aabb::EMPTY, 0, Aabb::EMPTY, 0);
            for b in &bins[..split] {
                lb.grow(&b.0);
                lc += b.1;
            }
            for b in &bins[split..] {
                rb.grow(&b.0);
                rc += b.1;
            }
            if lc == 0 || rc == 0 {
                continue;
            }
            let cost = lc as f32 * lb.area() + rc as f32 * rb.area();
            if cost < best.0 {
                best = (cost, split);
            }
        }
        let leaf_cost = n as f32 * bounds.area();
        // Traversal step costs about as much as one triangle test here.
        let split_cost = bounds.area() + best.0;
        if n <= MAX_LEAF && leaf_cost <= split_cost {
            return index;
        }
        if best.0.is_finite() {
            let split = best.1;
            let mut i = 0;
            for j in 0..n {
                if bin_of(prims[j].centroid) < split {
                    prims.swap(i, j);
                    i += 1;
                }
            }
            i
        } else {
            n / 2
        }
    } else {
        n / 2
    };
    let mid = if mid == 0 || mid == n { n / 2 } else { mid };
    let (left, right) = prims.split_at_mut(mid);
    build(left, first, nodes);
    let r = build(right, first + mid as u32, nodes);
    let node = &mut nodes[index as usize];
    node.offset = r;
    node.count = 0;
    node.axis = axis as u16;
    index
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{SeedIntersector, WatertightIntersector};
    use rand_core::{RngCore, SeedableRng};
    use rand_pcg::Pcg32;

    fn uniform(r: &mut Pcg32) -> f32 {
        (r.next_u32() >> 8) as f32 / (1u32 << 24) as f32
    }

    fn random_scene(r: &mut Pcg32, n: usize) -> Vec<Triangle> {
        (0..n)
            .map(|_| {
                let c = Vec3::new(uniform(r), uniform(r), uniform(r)) * 10.0;
                let s = 0.2 + uniform(r) * 1.5;
                let mut v = || c + (Vec3::new(uniform(r), uniform(r), uniform(r)) - 0.5) * s;
                Triangle::new(v(), v(), v())
            })
            .filter(|t| t.area() > 1e-4)
            .collect()
    }

    fn brute_closest<I: Intersector>(tris: &[Triangle], ray: &Ray) -> Option<(u32, f32)> {
        let pre = I::prepare(ray);
        let mut best: Option<(u32, f32)> = None;
        for (i, t) in tris.iter().enumerate() {
            let tmax = best.map_or(f32::INFINITY, |b| b.1);
            if let Some(h) = I::intersect(t, ray, &pre, tmax) {
                best = Some((i as u32, h.t));
            }
        }
        best
    }

    fn check<I: Intersector>(seed: u64) {
        let mut r = Pcg32::seed_from_u64(seed);
        for n in [1usize, 3, 7, 50, 400] {
            let tris = random_scene(&mut r, n);
            let bvh = Bvh::new(tris.clone());
            for _ in 0..2000 {
                let o = Vec3::new(uniform(&mut r), uniform(&mut r), uniform(&mut r)) * 14.0 - 2.0;
                let d = (Vec3::new(uniform(&mut r), uniform(&mut r), uniform(&mut r)) - 0.5)
                    .normalize();
                let ray = Ray::new(o, d);
                let brute = brute_closest::<I>(&tris, &ray);
                let got = bvh.closest::<I>(&ray, f32::INFINITY);
                match (brute, got) {
                    (None, None) => {}
                    (Some((_, tb)), Some(h)) => assert_eq!(tb, h.tri.t, "closest t differs"),
                    _ => panic!("bvh {got:?} vs brute {brute:?}"),
                }
                // Any-hit on a segment agrees with brute force.
                let tmax = 3.0;
                let brute_any = tris
                    .iter()
                    .any(|t| I::intersect(t, &ray, &I::prepare(&ray), tmax).is_some());
                assert_eq!(brute_any, bvh.any_hit::<I>(&ray, tmax));
            }
        }
    }

    #[test]
    fn bvh_equals_brute_force_watertight() {
        check::<WatertightIntersector>(1);
    }

    #[test]
    fn bvh_equals_brute_force_seed() {
        check::<SeedIntersector>(2);
    }

    #[test]
    fn query_box_equals_brute_force() {
        let mut r = Pcg32::seed_from_u64(3);
        let tris = random_scene(&mut r, 300);
        let bvh = Bvh::new(tris.clone());
        for _ in 0..200 {
            let a = Vec3::new(uniform(&mut r), uniform(&mut r), uniform(&mut r)) * 10.0;
            let b = a + Vec3::new(uniform(&mut r), uniform(&mut r), uniform(&mut r)) * 3.0;
            let mut got = Vec::new();
            bvh.query_box(a, b, |_, _| true, &mut got);
            got.sort();
            let want: Vec<u32> = tris
                .iter()
                .enumerate()
                .filter(|(_, t)| {
                    let (mn, mx) = t.bounds();
                    mn.cmple(b).all() && mx.cmpge(a).all()
                })
                .map(|(i, _)| i as u32)
                .collect();
            assert_eq!(got, want);
        }
    }

    #[test]
    fn degenerate_inputs_build() {
        // Many triangles with the same centroid still build and are all found.
        let t = Triangle::new(Vec3::ZERO, Vec3::X, Vec3::Y);
        let bvh = Bvh::new(vec![t; 100]);
        assert_eq!(bvh.len(), 100);
        let ray = Ray::new(Vec3::new(0.2, 0.2, 1.0), Vec3::NEG_Z);
        assert!(
            bvh.closest::<WatertightIntersector>(&ray, f32::INFINITY)
                .is_some()
        );
        assert!(
            Bvh::new(vec![])
                .closest::<WatertightIntersector>(&ray, f32::INFINITY)
                .is_none()
        );
    }
}
