//! Bounding volume hierarchy over triangles: binned SAH build (pbrt-v4 `BVHAggregate` style,
//! flattened depth-first so the left child follows its parent), closest-hit and any-hit queries.

use crate::geometry::ray8::LANES;
use crate::geometry::simd::{F4, F8, M8};
use crate::geometry::{Hit4, Hit8, Intersector, Ray, Ray8, Tri4, TriHit, Triangle, gamma};
use glam::Vec3;
use std::mem::MaybeUninit;

const BINS: usize = 12;
const MAX_LEAF: usize = 4;
/// Traversal stack entries (a child and its entry distance); 4-wide nodes push at most three
/// per level.
const STACK: usize = 192;

/// A node of the binary SAH tree the builder makes first (then collapsed into [`WideNode`]s):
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

/// 4-lane halves per node.
const HALVES: usize = 2;
/// Children per node.
const WIDTH: usize = 4 * HALVES;

/// A wide node: the boxes of up to [`WIDTH`] children in structure-of-arrays form, so one ray is
/// slab-tested against all of them with SIMD, as independent 4-wide halves (instruction-level
/// parallelism, no branch per child). Eight children let a room's six walls, its light and its
/// contents all sit under the root, so most rays take a single node test.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(64))]
struct WideNode {
    /// `b[h][a]` = the minimum on axis `a` of children `4h..4h + 4`, `b[h][3 + a]` their maximum.
    /// An unused slot has an empty box (+inf, -inf), which no ray meets.
    b: [[F4; 6]; HALVES],
    /// Per child a child reference (see [`LEAF`]).
    child: [u32; WIDTH],
}

/// A child reference: a [`WideNode`] index, or (top bit set) a leaf of `1..=16` consecutive
/// triangle packets: bits 4..31 the first packet, bits 0..4 the count minus one.
const LEAF: u32 = 1 << 31;
const EMPTY: u32 = u32::MAX;
const MAX_PACKETS: usize = 16;
/// Whether any-hit visits hit children nearest first (closest-hit always does).
const ANY_SORT: bool = false;

#[inline(always)]
fn leaf_ref(first: usize, count: usize) -> u32 {
    debug_assert!((1..=MAX_PACKETS).contains(&count) && first < 1 << 27);
    LEAF | (first as u32) << 4 | (count as u32 - 1)
}

/// A BVH over triangles: a binned-SAH binary tree collapsed into an 8-wide tree whose leaves hold
/// packets of four triangles. It owns the triangles, reordered for locality.
#[derive(Clone, Debug)]
pub struct Bvh {
    nodes: Vec<WideNode>,
    packets: Vec<Tri4>,
    /// The scalar triangles of each packet (unused lanes repeat lane 0), for the exact fallback
    /// of the packet kernels and for [`Bvh::triangle`].
    tris: Vec<[Triangle; 4]>,
    /// Input index of each lane of each packet.
    prim_ids: Vec<[u32; 4]>,
    /// Where input triangle `i` is stored: packet * 4 + lane.
    slots: Vec<u32>,
    /// Bounds of all triangles (empty box when there are none).
    bounds: (Vec3, Vec3),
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
            bounds: tris
                .iter()
                .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), t| {
                    let (a, b) = t.bounds();
                    (lo.min(a), hi.max(b))
                }),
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

    /// Bounds of all the triangles (an empty box, min > max, when there are none).
    pub fn bounds(&self) -> (Vec3, Vec3) {
        self.bounds
    }

    /// Number of (8-wide) nodes.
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
        let b = n.b.map(|h| h.map(F4::to_array));
        for i in 0..WIDTH {
            if n.child[i] == EMPTY {
                continue;
            }
            let (h, l) = (&b[i / 4], i % 4);
            let _ = writeln!(
                s,
                "{pad}child {i}: [{:.2} {:.2} {:.2}]..[{:.2} {:.2} {:.2}]",
                h[0][l], h[1][l], h[2][l], h[3][l], h[4][l], h[5][l]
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
        self.traverse::<I, true, ANY_SORT>(ray, t_max, |_, _, _| {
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
        self.traverse::<I, true, ANY_SORT>(ray, t_max, |p, h, _| {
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

    /// [`Bvh::any_hit`] with the other child order (nearest first if `any_hit` is unordered and
    /// vice versa), for measuring which is faster.
    #[doc(hidden)]
    pub fn any_hit_alt<I: Intersector>(&self, ray: &Ray, t_max: f32) -> bool {
        let mut found = false;
        self.traverse::<I, true, { !ANY_SORT }>(ray, t_max, |_, _, _| {
            found = true;
            true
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

    /// Packet traversal: every ray of `rays` still active goes down every child some active
    /// ray's slab test accepts; `on_hit(packet, lane, hits, t_max, active)` gets each triangle
    /// of a leaf that some active ray hits, the triangles of one leaf packet all tested with the
    /// `t_max` the packet started with, and updates `t_max` (closest hit) or clears `active`
    /// (any-hit). Closest-hit (`!ANY`) visits children nearest first, by their nearest ray.
    #[inline(always)]
    fn traverse8<I: Intersector, const ANY: bool>(
        &self,
        rays: &Ray8,
        pre: &I::Prepared8,
        t_max: &mut F8,
        mut on_hit: impl FnMut(usize, usize, &Hit8, &mut F8, &mut u32),
    ) {
        if self.nodes.is_empty() {
            return;
        }
        let mut active = rays.lanes;
        let widen = F8::splat(1.0 + 2.0 * gamma(3));
        let zero = F8::splat(0.0);
        // Per axis and child box: the plane each lane meets first (see `traverse`).
        let near_far = |a: usize, lo: f32, hi: f32| match rays.same_sign[a] {
            Some(false) => (F8::splat(lo), F8::splat(hi)),
            Some(true) => (F8::splat(hi), F8::splat(lo)),
            None => {
                let (l, h) = (F8::splat(lo), F8::splat(hi));
                (rays.neg[a].select(h, l), rays.neg[a].select(l, h))
            }
        };
        let mut stack: [MaybeUninit<(u32, u32, f32)>; STACK] = [MaybeUninit::uninit(); STACK];
        stack[0] = MaybeUninit::new((0, active, 0.0));
        let mut sp = 1usize;
        while sp > 0 {
            sp -= 1;
            // SAFETY: entries below sp were written before sp passed them.
            let (cur, m, tn) = unsafe { stack[sp].assume_init() };
            let m = m & active;
            // Every ray that went this way has a nearer hit already.
            if m == 0 || (!ANY && tn > t_max.max_of(m)) {
                continue;
            }
            if cur & LEAF != 0 {
                let first = ((cur & !LEAF) >> 4) as usize;
                for p in first..=first + (cur & 15) as usize {
                    let ids = &self.prim_ids[p];
                    let tm = *t_max;
                    for lane in 0..4 {
                        // Unused lanes repeat lane 0.
                        if lane > 0 && ids[lane] == ids[0] {
                            break;
                        }
                        let h = I::intersect8(&self.tris[p][lane], rays, pre, tm, m & active);
                        if h.mask != 0 {
                            on_hit(p, lane, &h, t_max, &mut active);
                            if active == 0 {
                                return;
                            }
                        }
                    }
                }
                continue;
            }
            let n = &self.nodes[cur as usize];
            let mut order = [(0u32, 0u32, 0.0f32); WIDTH];
            let mut k = 0;
            for h in 0..HALVES {
                if n.child[4 * h] == EMPTY {
                    break;
                }
                let b = n.b[h].map(F4::to_array);
                for (l, &c) in n.child[4 * h..4 * h + 4].iter().enumerate() {
                    if c == EMPTY {
                        break;
                    }
                    let (x0, x1) = near_far(0, b[0][l], b[3][l]);
                    let (y0, y1) = near_far(1, b[1][l], b[4][l]);
                    let (z0, z1) = near_far(2, b[2][l], b[5][l]);
                    let tx0 = (x0 - rays.o[0]) * rays.inv[0];
                    let ty0 = (y0 - rays.o[1]) * rays.inv[1];
                    let tz0 = (z0 - rays.o[2]) * rays.inv[2];
                    let tx1 = (x1 - rays.o[0]) * rays.inv[0];
                    let ty1 = (y1 - rays.o[1]) * rays.inv[1];
                    let tz1 = (z1 - rays.o[2]) * rays.inv[2];
                    let t0 = ty0.max(tz0).max(tx0.max(zero));
                    let t1 = (ty1 * widen)
                        .min(tz1 * widen)
                        .min((tx1 * widen).min(*t_max));
                    let hit = t0.le(t1).bits() & m;
                    if hit != 0 {
                        order[k] = (c, hit, if ANY { 0.0 } else { t0.min_of(hit) });
                        k += 1;
                    }
                }
            }
            if !ANY {
                // Farthest first onto the stack, so the nearest is popped next.
                for i in 1..k {
                    let mut j = i;
                    while j > 0 && order[j - 1].2 < order[j].2 {
                        order.swap(j - 1, j);
                        j -= 1;
                    }
                }
            }
            for &e in &order[..k] {
                stack[sp] = MaybeUninit::new(e);
                sp += 1;
            }
        }
    }

    /// Input indices of the triangles whose bounds overlap the box `[min, max]` and pass `keep`.
    pub fn query_box(
        &self,
        min: Vec3,
        max: Vec3,
        mut keep: impl FnMut(u32, &Triangle) -> bool,
        out: &mut Vec<u32>,
    ) {
        let overlaps = |lo: Vec3, hi: Vec3| lo.cmple(max).all() && hi.cmpge(min).all();
        self.query(
            overlaps,
            |k, t| {
                let (lo, hi) = t.bounds();
                overlaps(lo, hi) && keep(k, t)
            },
            out,
        );
    }

    /// Input indices of the triangles that pass `keep`, visiting only the subtrees whose boxes
    /// pass `node_test(min, max)` (which must accept every box that holds a kept triangle).
    pub fn query(
        &self,
        node_test: impl Fn(Vec3, Vec3) -> bool,
        keep: impl FnMut(u32, &Triangle) -> bool,
        out: &mut Vec<u32>,
    ) {
        self.query_wide(
            |b| {
                let b = b.map(F4::to_array);
                (0..4)
                    .filter(|&l| {
                        node_test(
                            Vec3::new(b[0][l], b[1][l], b[2][l]),
                            Vec3::new(b[3][l], b[4][l], b[5][l]),
                        )
                    })
                    .fold(0, |m, l| m | 1 << l)
            },
            keep,
            out,
        );
    }

    /// [`Bvh::query`] with a node test that takes four children at once: `half_test(b)` gets the
    /// structure-of-arrays boxes of four children (`b[a]` the minima on axis `a`, `b[3 + a]` the
    /// maxima; an unused slot holds the empty box `+inf..-inf`) and returns a bit per child to
    /// open (bit `i` for the `i`-th of the four). It must open every child whose box holds a kept
    /// triangle; children are opened in the same order as [`Bvh::query`] opens them.
    pub fn query_wide(
        &self,
        half_test: impl Fn(&[F4; 6]) -> u32,
        mut keep: impl FnMut(u32, &Triangle) -> bool,
        out: &mut Vec<u32>,
    ) {
        if self.nodes.is_empty() {
            return;
        }
        let mut stack = [0u32; STACK];
        let mut sp = 1;
        while sp > 0 {
            sp -= 1;
            let cur = stack[sp];
            if cur & LEAF != 0 {
                let first = ((cur & !LEAF) >> 4) as usize;
                for p in first..=first + (cur & 15) as usize {
                    let ids = &self.prim_ids[p];
                    for lane in 0..4 {
                        // Unused lanes repeat lane 0.
                        if lane > 0 && ids[lane] == ids[0] {
                            break;
                        }
                        if keep(ids[lane], &self.tris[p][lane]) {
                            out.push(ids[lane]);
                        }
                    }
                }
                continue;
            }
            let n = &self.nodes[cur as usize];
            for h in 0..HALVES {
                // Children fill the slots from the first: an empty first slot ends the node.
                if n.child[4 * h] == EMPTY {
                    break;
                }
                let mut m = half_test(&n.b[h]) & 15;
                while m != 0 {
                    let i = 4 * h + m.trailing_zeros() as usize;
                    m &= m - 1;
                    if n.child[i] != EMPTY {
                        // A wide tree of depth d needs at most 7 d + 1 entries; STACK covers d = 27.
                        stack[sp] = n.child[i];
                        sp += 1;
                    }
                }
            }
        }
    }

    /// Traversal, nearest child first; `on_leaf_hit(packet, hits, t_max)` is called for every
    /// packet with a hit lane and returns true to stop. `ANY` (any-hit) skips the re-check of
    /// postponed children against a shrunk `t_max`, since any-hit never shrinks it.
    #[inline(always)]
    fn traverse<I: Intersector, const ANY: bool, const SORT: bool>(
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
        // that plane in `WideNode::b`, far[a] of the other.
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
                let mut mask = 0u32;
                let mut tn = [0.0f32; WIDTH];
                for (h, b) in n.b.iter().enumerate() {
                    let tx0 = (b[near[0]] - o4[0]) * inv4[0];
                    let ty0 = (b[near[1]] - o4[1]) * inv4[1];
                    let tz0 = (b[near[2]] - o4[2]) * inv4[2];
                    let tx1 = (b[far[0]] - o4[0]) * inv4[0];
                    let ty1 = (b[far[1]] - o4[1]) * inv4[1];
                    let tz1 = (b[far[2]] - o4[2]) * inv4[2];
                    // Reduced as a tree for a shorter dependency chain. An inner max/min whose
                    // second operand is NaN returns NaN, which the outer one then ignores: that
                    // drops a slab constraint, which can only let more boxes through.
                    let t0 = ty0.max(tz0).max(tx0.max(zero));
                    let t1 = (ty1 * widen)
                        .min(tz1 * widen)
                        .min((tx1 * widen).min(F4::splat(t_max)));
                    mask |= t0.le(t1).bits() << (4 * h);
                    tn[4 * h..4 * h + 4].copy_from_slice(&t0.to_array());
                }
                if mask != 0 {
                    let c = &n.child;
                    let first = mask.trailing_zeros() as usize;
                    mask &= mask - 1;
                    if mask == 0 {
                        cur = c[first];
                        continue;
                    }
                    let second = mask.trailing_zeros() as usize;
                    mask &= mask - 1;
                    if !SORT {
                        // Any-hit: every hit child must be visited anyway; skip the ordering.
                        stack[sp] = MaybeUninit::new((c[second], 0.0));
                        sp += 1;
                        while mask != 0 {
                            let i = mask.trailing_zeros() as usize;
                            mask &= mask - 1;
                            stack[sp] = MaybeUninit::new((c[i], 0.0));
                            sp += 1;
                        }
                        cur = c[first];
                        continue;
                    }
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
                    // Three or more hits: push them all, sort the pushed entries so the nearest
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
                    // Descending by distance: insertion sort of 3 to 8 entries.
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

fn empty_node() -> WideNode {
    let (lo, hi) = (F4::splat(f32::INFINITY), F4::splat(f32::NEG_INFINITY));
    WideNode {
        b: [[lo, lo, lo, hi, hi, hi]; HALVES],
        child: [EMPTY; WIDTH],
    }
}

/// Puts the box of binary node `bn` and the reference `r` into lane `lane` of `n`.
fn set_child(n: &mut WideNode, lane: usize, bn: &Node, r: u32) {
    let (b, l) = (&mut n.b[lane / 4], lane % 4);
    for a in 0..3 {
        let mut lo = b[a].to_array();
        let mut hi = b[3 + a].to_array();
        lo[l] = bn.bounds[0][a];
        hi[l] = bn.bounds[1][a];
        b[a] = F4::from_array(lo);
        b[3 + a] = F4::from_array(hi);
    }
    n.child[lane] = r;
}

/// Collapses the binary tree into wide nodes (each takes its node's children, then repeatedly
/// opens the child of largest surface area until it has [`WIDTH`]), emitting nodes and packets in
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
            out.tris
                .push([0, 1, 2, 3].map(|l| tris[if l < tris.len() { l } else { 0 }]));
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
        while kids.len() < WIDTH {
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

    /// An axis-aligned closed box (two triangles per face) plus random triangles inside.
    fn room_scene(r: &mut Pcg32) -> Vec<Triangle> {
        let c = |x: f32, y: f32, z: f32| Vec3::new(x, y, z);
        let (lo, hi) = (c(-2.0, 0.0, -3.0), c(2.0, 3.0, 3.0));
        let mut tris = Vec::new();
        for a in 0..3 {
            let (b, d) = ((a + 1) % 3, (a + 2) % 3);
            for side in [lo[a], hi[a]] {
                let p = |u: f32, v: f32| {
                    let mut q = Vec3::ZERO;
                    q[a] = side;
                    q[b] = u;
                    q[d] = v;
                    q
                };
                tris.push(Triangle::new(
                    p(lo[b], lo[d]),
                    p(hi[b], lo[d]),
                    p(hi[b], hi[d]),
                ));
                tris.push(Triangle::new(
                    p(lo[b], lo[d]),
                    p(hi[b], hi[d]),
                    p(lo[b], hi[d]),
                ));
            }
        }
        tris.extend(random_scene(r, 30).into_iter().map(|t| {
            let m = |v: Vec3| lo + (v / 10.0) * (hi - lo);
            Triangle::new(m(t.v[0]), m(t.v[1]), m(t.v[2]))
        }));
        tris.retain(|t| t.area() > 1e-4);
        tris
    }

    /// Rays with zero direction components (either sign), origins exactly on box planes (a
    /// vertex coordinate) and inside boxes: the slab test's 0 * inf cases.
    fn check_axis_parallel<I: Intersector>(seed: u64) {
        let mut r = Pcg32::seed_from_u64(seed);
        for scene in 0..4 {
            let tris = if scene % 2 == 0 {
                room_scene(&mut r)
            } else {
                random_scene(&mut r, 200)
            };
            let bvh = Bvh::new(tris.clone());
            let coords: Vec<Vec3> = tris.iter().flat_map(|t| t.v).collect();
            for k in 0..4000 {
                let mut o = Vec3::new(uniform(&mut r), uniform(&mut r), uniform(&mut r)) * 12.0
                    - Vec3::new(4.0, 1.0, 5.0);
                let v = coords[(r.next_u32() as usize) % coords.len()];
                // Put one or two origin coordinates exactly on a vertex's (so a box's) plane.
                for a in 0..3 {
                    if r.next_u32() % 2 == 0 {
                        o[a] = v[a];
                    }
                }
                let mut d = (Vec3::new(uniform(&mut r), uniform(&mut r), uniform(&mut r)) - 0.5)
                    .normalize();
                let zeros = 1 + k % 2;
                for _ in 0..zeros {
                    let a = (r.next_u32() % 3) as usize;
                    d[a] = if r.next_u32() % 2 == 0 { 0.0 } else { -0.0 };
                }
                if d.length_squared() == 0.0 {
                    continue;
                }
                let ray = Ray::new(o, d);
                let brute = brute_closest::<I>(&tris, &ray);
                let got = bvh.closest::<I>(&ray, f32::INFINITY);
                match (brute, got) {
                    (None, None) => {}
                    (Some((_, tb)), Some(h)) => assert_eq!(tb, h.tri.t, "ray {ray:?}"),
                    _ => panic!("bvh {got:?} vs brute {brute:?}, ray {ray:?}"),
                }
                if let Some(h) = got {
                    // The reported triangle is one the ray really hits at that t.
                    let t = bvh.triangle(h.prim);
                    assert_eq!(
                        I::intersect(t, &ray, &I::prepare(&ray), f32::INFINITY).map(|x| x.t),
                        Some(h.tri.t)
                    );
                }
                let tmax = 2.0;
                let brute_any = tris
                    .iter()
                    .any(|t| I::intersect(t, &ray, &I::prepare(&ray), tmax).is_some());
                assert_eq!(brute_any, bvh.any_hit::<I>(&ray, tmax), "ray {ray:?}");
            }
        }
    }

    /// Packets of 1 to 8 rays: incoherent, coherent (one origin region, nearby directions), and
    /// with zero direction components of either sign and origins on box planes.
    fn packets(r: &mut Pcg32, coords: &[Vec3]) -> Vec<Vec<Ray>> {
        let mut out = Vec::new();
        for k in 0..600 {
            let n = 1 + k % LANES;
            let o0 = Vec3::new(uniform(r), uniform(r), uniform(r)) * 12.0 - 1.0;
            let d0 = (Vec3::new(uniform(r), uniform(r), uniform(r)) - 0.5).normalize();
            let rays = (0..n)
                .map(|_| {
                    let jitter = |r: &mut Pcg32, s: f32| {
                        (Vec3::new(uniform(r), uniform(r), uniform(r)) - 0.5) * s
                    };
                    match k % 3 {
                        0 => Ray::new(
                            Vec3::new(uniform(r), uniform(r), uniform(r)) * 14.0 - 2.0,
                            jitter(r, 1.0).normalize(),
                        ),
                        1 => Ray::new(o0 + jitter(r, 0.3), (d0 + jitter(r, 0.2)).normalize()),
                        _ => {
                            let mut o = o0 + jitter(r, 0.5);
                            let v = coords[(r.next_u32() as usize) % coords.len()];
                            let mut d = (d0 + jitter(r, 0.3)).normalize();
                            let a = (r.next_u32() % 3) as usize;
                            o[a] = v[a];
                            d[a] = if r.next_u32().is_multiple_of(2) {
                                0.0
                            } else {
                                -0.0
                            };
                            Ray::new(o, d)
                        }
                    }
                })
                .filter(|ray| ray.d.length_squared() > 0.0)
                .collect::<Vec<_>>();
            if !rays.is_empty() {
                out.push(rays);
            }
        }
        out
    }

    fn check_packets<I: Intersector>(seed: u64) {
        let mut r = Pcg32::seed_from_u64(seed);
        for scene in 0..6 {
            let tris = match scene {
                0 | 1 => room_scene(&mut r),
                _ => random_scene(&mut r, [1, 7, 60, 400][scene - 2]),
            };
            let bvh = Bvh::new(tris.clone());
            let coords: Vec<Vec3> = tris.iter().flat_map(|t| t.v).collect();
            for rays in packets(&mut r, &coords) {
                let got = bvh.closest8::<I>(&rays, f32::INFINITY);
                for (i, ray) in rays.iter().enumerate() {
                    let one = bvh.closest::<I>(ray, f32::INFINITY);
                    match (one, got[i]) {
                        (None, None) => {}
                        (Some(a), Some(b)) if a == b => {}
                        (Some(a), Some(b)) => {
                            // Only a tie may resolve differently: both triangles at that t.
                            assert_eq!(a.tri.t, b.tri.t, "ray {ray:?}");
                            let hit = |p| {
                                I::intersect(bvh.triangle(p), ray, &I::prepare(ray), f32::INFINITY)
                            };
                            assert_eq!(hit(b.prim), Some(b.tri), "ray {ray:?}");
                        }
                        _ => panic!("packet {:?} vs one ray {one:?}, ray {ray:?}", got[i]),
                    }
                }
                assert!(got[rays.len()..].iter().all(Option::is_none));
                let t_max: Vec<f32> = (0..rays.len())
                    .map(|_| 0.5 + uniform(&mut r) * 6.0)
                    .collect();
                let blocked = bvh.any_hit8::<I>(&rays, &t_max);
                for (i, ray) in rays.iter().enumerate() {
                    assert_eq!(
                        blocked >> i & 1 != 0,
                        bvh.any_hit::<I>(ray, t_max[i]),
                        "ray {ray:?} t_max {}",
                        t_max[i]
                    );
                }
                assert_eq!(blocked >> rays.len(), 0);
            }
        }
    }

    #[test]
    fn packets_equal_one_ray_queries() {
        check_packets::<WatertightIntersector>(11);
        check_packets::<SeedIntersector>(12);
    }

    /// Each lane of the 8-ray kernels is bit for bit the one-ray test of its ray, with one
    /// axis permutation per packet (coherent rays) and with several (the fallback).
    fn check_kernel8<I: Intersector>(seed: u64) {
        let mut r = Pcg32::seed_from_u64(seed);
        let tris = random_scene(&mut r, 300);
        let mut agree = [0usize; 2];
        for (k, tri) in tris.iter().enumerate() {
            // Rays from around the scene aimed near the triangle, so about half of them hit.
            let c = (tri.v[0] + tri.v[1] + tri.v[2]) / 3.0;
            let o0 = Vec3::new(uniform(&mut r), uniform(&mut r), uniform(&mut r)) * 12.0 - 1.0;
            let spread = if k % 2 == 0 { 0.05 } else { 3.0 };
            let on_tri = |r: &mut Pcg32| {
                let (u, v) = (uniform(r), uniform(r));
                let (u, v) = if u + v > 1.0 {
                    (1.0 - u, 1.0 - v)
                } else {
                    (u, v)
                };
                tri.point(u, v)
            };
            let rays: Vec<Ray> = (0..LANES)
                .map(|_| {
                    let mut aim = c
                        + (Vec3::new(uniform(&mut r), uniform(&mut r), uniform(&mut r)) - 0.5)
                            * (tri.v[1] - tri.v[0]).length()
                            * 0.5;
                    let mut o = o0
                        + (Vec3::new(uniform(&mut r), uniform(&mut r), uniform(&mut r)) - 0.5)
                            * spread;
                    match k % 4 {
                        // Leaving the triangle: the self-hit bound decides.
                        2 => o = on_tri(&mut r),
                        // Ending on the triangle (t_max 1): the far-end bound decides.
                        3 => aim = on_tri(&mut r),
                        _ => {}
                    }
                    Ray::new(o, aim - o)
                })
                .collect();
            let packet = Ray8::new(&rays);
            let t_max = F8::from_array(std::array::from_fn(|i| {
                if i % 3 == 0 || k % 4 == 3 {
                    1.0
                } else {
                    f32::INFINITY
                }
            }));
            let lanes = 0b1011_1111;
            let h = I::intersect8(tri, &packet, &I::prepare8(&packet), t_max, lanes);
            for (i, ray) in rays.iter().enumerate() {
                let one = I::intersect(tri, ray, &I::prepare(ray), t_max.lane(i));
                let got = (lanes >> i & 1 != 0 && h.mask >> i & 1 != 0).then(|| TriHit {
                    t: h.t.lane(i),
                    b1: h.b1.lane(i),
                    b2: h.b2.lane(i),
                });
                let one = one.filter(|_| lanes >> i & 1 != 0);
                assert_eq!(
                    one.map(|x| x.t.to_bits()),
                    got.map(|x| x.t.to_bits()),
                    "t, ray {ray:?}"
                );
                assert_eq!(one.map(|x| x.b1.to_bits()), got.map(|x| x.b1.to_bits()));
                assert_eq!(one.map(|x| x.b2.to_bits()), got.map(|x| x.b2.to_bits()));
                agree[one.is_some() as usize] += 1;
            }
        }
        // Both outcomes were exercised.
        assert!(agree[0] > 200 && agree[1] > 200, "{agree:?}");
    }

    #[test]
    fn eight_ray_kernels_equal_the_one_ray_tests() {
        check_kernel8::<WatertightIntersector>(13);
        check_kernel8::<SeedIntersector>(14);
    }

    #[test]
    fn bvh_equals_brute_force_axis_parallel_rays() {
        check_axis_parallel::<WatertightIntersector>(4);
        check_axis_parallel::<SeedIntersector>(5);
    }

    #[test]
    fn any_hit_filtered_equals_brute_force() {
        let mut r = Pcg32::seed_from_u64(6);
        let tris = room_scene(&mut r);
        let bvh = Bvh::new(tris.clone());
        for _ in 0..2000 {
            let o = Vec3::new(
                uniform(&mut r) * 4.0 - 2.0,
                uniform(&mut r) * 3.0,
                uniform(&mut r) * 6.0 - 3.0,
            );
            let d =
                (Vec3::new(uniform(&mut r), uniform(&mut r), uniform(&mut r)) - 0.5).normalize();
            let ray = Ray::new(o, d);
            let skip = |i: u32| i.is_multiple_of(3);
            let pre = WatertightIntersector::prepare(&ray);
            let want = tris.iter().enumerate().any(|(i, t)| {
                !skip(i as u32) && WatertightIntersector::intersect(t, &ray, &pre, 4.0).is_some()
            });
            assert_eq!(
                want,
                bvh.any_hit_filtered::<WatertightIntersector>(&ray, 4.0, skip)
            );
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
