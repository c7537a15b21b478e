//! Bounding volume hierarchy over triangles: binned SAH build (pbrt-v4 `BVHAggregate` style,
//! flattened depth-first so the left child follows its parent), closest-hit and any-hit queries.

use crate::geometry::{Intersector, Ray, TriHit, Triangle, gamma};
use glam::Vec3;

const BINS: usize = 12;
const MAX_LEAF: usize = 4;
const STACK: usize = 64;

/// A flattened BVH node: bounds plus either the right child (interior) or a triangle range (leaf).
#[derive(Clone, Copy, Debug)]
#[repr(C, align(32))]
struct Node {
    bounds: [[f32; 3]; 2],
    /// Interior: index of the second child. Leaf: first triangle.
    offset: u32,
    /// Number of triangles; 0 for an interior node.
    count: u16,
    /// Split axis of an interior node.
    axis: u16,
}

/// A BVH. It owns the triangles, reordered for locality; `prim_ids[i]` is the index the
/// `i`-th stored triangle had in the input.
#[derive(Clone, Debug)]
pub struct Bvh {
    nodes: Vec<Node>,
    tris: Vec<Triangle>,
    prim_ids: Vec<u32>,
    /// Inverse of `prim_ids`: where input triangle `i` is stored.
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
        let mut nodes = Vec::with_capacity(2 * tris.len().max(1));
        if !prims.is_empty() {
            build(&mut prims, 0, &mut nodes);
        }
        let prim_ids: Vec<u32> = prims.iter().map(|p| p.index).collect();
        let mut slots = vec![0u32; prim_ids.len()];
        for (slot, &p) in prim_ids.iter().enumerate() {
            slots[p as usize] = slot as u32;
        }
        let tris = prim_ids.iter().map(|&i| tris[i as usize]).collect();
        Bvh {
            nodes,
            tris,
            prim_ids,
            slots,
        }
    }

    /// Number of triangles.
    pub fn len(&self) -> usize {
        self.tris.len()
    }

    /// Whether the BVH holds no triangle.
    pub fn is_empty(&self) -> bool {
        self.tris.is_empty()
    }

    /// Number of nodes.
    pub fn node_count(&self) -> usize {
        self.nodes.len()
    }

    /// The triangle with this input index.
    #[inline]
    pub fn triangle(&self, prim: u32) -> &Triangle {
        &self.tris[self.slots[prim as usize] as usize]
    }

    /// Closest hit with `t` in (0, `t_max`).
    #[inline]
    pub fn closest<I: Intersector>(&self, ray: &Ray, t_max: f32) -> Option<Hit> {
        let mut best: Option<(u32, TriHit)> = None;
        let mut t_max = t_max;
        self.traverse::<I, _>(ray, &mut t_max, |i, h, t_max| {
            *t_max = h.t;
            best = Some((i, h));
            false
        });
        best.map(|(i, tri)| Hit {
            prim: self.prim_ids[i as usize],
            tri,
        })
    }

    /// Whether anything is hit with `t` in (0, `t_max`); stops at the first hit.
    #[inline]
    pub fn any_hit<I: Intersector>(&self, ray: &Ray, t_max: f32) -> bool {
        let mut found = false;
        let mut t_max = t_max;
        self.traverse::<I, _>(ray, &mut t_max, |_, _, _| {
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
        let mut t_max = t_max;
        let ids = &self.prim_ids;
        self.traverse_filtered::<I, _>(
            ray,
            &mut t_max,
            |i| skip(ids[i as usize]),
            |_, _, _| {
                found = true;
                true
            },
        );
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
        let mut stack = [0u32; STACK];
        let mut sp = 0;
        let mut cur = 0u32;
        loop {
            let n = &self.nodes[cur as usize];
            let overlap = (0..3).all(|a| n.bounds[0][a] <= max[a] && n.bounds[1][a] >= min[a]);
            if overlap {
                if n.count > 0 {
                    for i in n.offset..n.offset + n.count as u32 {
                        let t = &self.tris[i as usize];
                        let (tmin, tmax) = t.bounds();
                        if tmin.cmple(max).all()
                            && tmax.cmpge(min).all()
                            && keep(self.prim_ids[i as usize], t)
                        {
                            out.push(self.prim_ids[i as usize]);
                        }
                    }
                } else {
                    stack[sp] = n.offset;
                    sp += 1;
                    cur += 1;
                    continue;
                }
            }
            if sp == 0 {
                break;
            }
            sp -= 1;
            cur = stack[sp];
        }
    }

    #[inline(always)]
    fn traverse<I: Intersector, F: FnMut(u32, TriHit, &mut f32) -> bool>(
        &self,
        ray: &Ray,
        t_max: &mut f32,
        on_hit: F,
    ) {
        self.traverse_filtered::<I, F>(ray, t_max, |_| false, on_hit)
    }

    /// Front-to-back traversal; `on_hit` returns true to stop.
    #[inline(always)]
    fn traverse_filtered<I: Intersector, F: FnMut(u32, TriHit, &mut f32) -> bool>(
        &self,
        ray: &Ray,
        t_max: &mut f32,
        skip: impl Fn(u32) -> bool,
        mut on_hit: F,
    ) {
        if self.nodes.is_empty() {
            return;
        }
        let pre = I::prepare(ray);
        let inv = (Vec3::ONE / ray.d).to_array();
        let o = ray.o.to_array();
        // Per axis, which of the node's two bounds the ray meets first.
        let near = [
            (inv[0] < 0.0) as usize,
            (inv[1] < 0.0) as usize,
            (inv[2] < 0.0) as usize,
        ];
        // Box slabs are widened by 2 gamma(3) so that rounding never culls a box the exact ray
        // meets (pbrt-v4 Bounds3::IntersectP); this keeps the watertight test watertight.
        let widen = 1.0 + 2.0 * gamma(3);
        let mut stack = [0u32; STACK];
        let mut sp = 0usize;
        let mut cur = 0u32;
        loop {
            let n = unsafe_get(&self.nodes, cur as usize);
            let b = &n.bounds;
            // Branch-free slab test. `fmax`/`fmin` compile to single maxss/minss and return the
            // accumulator when the slab value is the NaN of 0 * inf, so NaNs never narrow it.
            let tx0 = (b[near[0]][0] - o[0]) * inv[0];
            let ty0 = (b[near[1]][1] - o[1]) * inv[1];
            let tz0 = (b[near[2]][2] - o[2]) * inv[2];
            let tx1 = (b[1 - near[0]][0] - o[0]) * inv[0];
            let ty1 = (b[1 - near[1]][1] - o[1]) * inv[1];
            let tz1 = (b[1 - near[2]][2] - o[2]) * inv[2];
            let t0 = fmax(fmax(tx0, 0.0), fmax(ty0, tz0));
            let t1 = fmin(fmin(tx1 * widen, *t_max), fmin(ty1, tz1) * widen);
            let hit = t0 <= t1;
            if hit {
                if n.count > 0 {
                    for i in n.offset..n.offset + n.count as u32 {
                        if skip(i) {
                            continue;
                        }
                        let tri = unsafe_get(&self.tris, i as usize);
                        if let Some(h) = I::intersect(tri, ray, &pre, *t_max)
                            && on_hit(i, h, t_max)
                        {
                            return;
                        }
                    }
                } else {
                    // Visit the child nearer along the split axis first.
                    if near[n.axis as usize] == 1 {
                        stack[sp] = cur + 1;
                        cur = n.offset;
                    } else {
                        stack[sp] = n.offset;
                        cur += 1;
                    }
                    sp += 1;
                    continue;
                }
            }
            if sp == 0 {
                return;
            }
            sp -= 1;
            cur = stack[sp];
        }
    }
}

/// `max(a, b)` that returns `b` when `a` is NaN (maxss semantics).
#[inline(always)]
fn fmax(a: f32, b: f32) -> f32 {
    if a > b { a } else { b }
}

/// `min(a, b)` that returns `b` when `a` is NaN (minss semantics).
#[inline(always)]
fn fmin(a: f32, b: f32) -> f32 {
    if a < b { a } else { b }
}

#[inline(always)]
fn unsafe_get<T>(v: &[T], i: usize) -> &T {
    // Indices come from the builder, which only writes valid ones; keep the bounds check in
    // debug builds.
    debug_assert!(i < v.len());
    &v[i]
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
