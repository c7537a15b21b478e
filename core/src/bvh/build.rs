//! The binned SAH build (pbrt-v4's `BVHAggregate` style) of the binary tree that
//! [`super::collapse`] turns into wide nodes.

use crate::geometry::Bounds3;
use glam::Vec3;

/// Bins of the SAH split search.
const BINS: usize = 12;
/// Most triangles in a leaf of the binary tree.
const MAX_LEAF: usize = 4;
/// Subtrees of at least this many triangles build their two halves in parallel (only the top
/// levels of a big tree: each parallel half is built into a list of its own, then copied).
const PARALLEL_MIN: usize = 1 << 17;

/// A triangle as the builder sees it.
struct BuildPrim {
    bounds: Bounds3,
    /// Input index of the triangle.
    index: u32,
}

impl BuildPrim {
    #[inline]
    fn centroid(&self) -> Vec3 {
        (self.bounds.min + self.bounds.max) * 0.5
    }
}

/// A node of the binary SAH tree the builder makes first (then collapsed into [`super::node::WideNode`]s):
/// bounds plus either the right child (interior) or a triangle range (leaf).
#[derive(Clone, Copy, Debug)]
pub(super) struct Node {
    pub(super) bounds: Bounds3,
    /// Interior: index of the second child. Leaf: first triangle.
    pub(super) offset: u32,
    /// Number of triangles; 0 for an interior node.
    pub(super) count: u16,
}

/// Builds the subtree over `prims` (which it reorders) and returns its node index.
fn build(prims: &mut [BuildPrim], first: u32, nodes: &mut Vec<Node>) -> u32 {
    let mut bounds = Bounds3::EMPTY;
    let mut cbounds = Bounds3::EMPTY;
    for p in prims.iter() {
        bounds = bounds.union(p.bounds);
        cbounds = cbounds.with(p.centroid());
    }
    let index = nodes.len() as u32;
    nodes.push(Node {
        bounds,
        offset: first,
        count: prims.len() as u16,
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
    // Leaves of up to four fill the four-triangle packets (one SIMD test for the four);
    // smaller leaves would leave packet lanes empty and multiply the memory per triangle.
    if n <= MAX_LEAF {
        return index;
    }

    // Binned SAH along the widest centroid axis.
    let mid = if extent[axis] > 0.0 {
        let mut bins = [(Bounds3::EMPTY, 0usize); BINS];
        let scale = BINS as f32 / extent[axis];
        let bin_of = |c: Vec3| (((c[axis] - cbounds.min[axis]) * scale) as usize).min(BINS - 1);
        for p in prims.iter() {
            let b = &mut bins[bin_of(p.centroid())];
            b.0 = b.0.union(p.bounds);
            b.1 += 1;
        }
        // The boxes and counts left and right of every split, by one sweep each way (min and
        // max are exact, so these equal the boxes of the bins unioned in any order).
        let mut right = [(Bounds3::EMPTY, 0usize); BINS];
        let mut acc = (Bounds3::EMPTY, 0usize);
        for split in (1..BINS).rev() {
            acc = (acc.0.union(bins[split].0), acc.1 + bins[split].1);
            right[split] = acc;
        }
        let mut best = (f32::INFINITY, 0usize);
        let (mut lb, mut lc) = (Bounds3::EMPTY, 0usize);
        for split in 1..BINS {
            lb = lb.union(bins[split - 1].0);
            lc += bins[split - 1].1;
            let (rb, rc) = right[split];
            if lc == 0 || rc == 0 {
                continue;
            }
            let cost = lc as f32 * lb.surface_area() + rc as f32 * rb.surface_area();
            if cost < best.0 {
                best = (cost, split);
            }
        }
        if best.0.is_finite() {
            let split = best.1;
            let mut i = 0;
            for j in 0..n {
                if bin_of(prims[j].centroid()) < split {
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
    let r = if n >= PARALLEL_MIN {
        // The two subtrees in parallel: the left one straight into `nodes` (where the
        // sequential build puts it), the right one into a list of its own (node indices
        // relative to it), then appended: the same nodes in the same order as the sequential
        // build, with only the right half's nodes held twice for a moment.
        let mut b = Vec::with_capacity(right.len().div_ceil(2));
        rayon::join(
            || build(left, first, nodes),
            || build(right, first + mid as u32, &mut b),
        );
        let base_b = nodes.len() as u32;
        nodes.extend(b.into_iter().map(|mut m| {
            if m.count == 0 {
                m.offset += base_b;
            }
            m
        }));
        base_b
    } else {
        build(left, first, nodes);
        build(right, first + mid as u32, nodes)
    };
    let node = &mut nodes[index as usize];
    node.offset = r;
    node.count = 0;
    index
}

/// The binary tree over `tris`, as nodes in depth-first order (a node's first child follows
/// it), and the input indices of the triangles in the order its leaves reference them.
pub(super) fn build_tree(tris: &[crate::geometry::Triangle]) -> (Vec<Node>, Vec<u32>) {
    use rayon::prelude::*;
    let mut prims: Vec<BuildPrim> = tris
        .par_iter()
        .enumerate()
        .map(|(i, t)| {
            let bounds = t.bounds();
            BuildPrim {
                bounds,
                index: i as u32,
            }
        })
        .collect();
    // Leaves of up to four: about n / 2 nodes (it grows if need be).
    let mut nodes = Vec::with_capacity(tris.len().div_ceil(2));
    if !prims.is_empty() {
        build(&mut prims, 0, &mut nodes);
    }
    (nodes, prims.iter().map(|p| p.index).collect())
}
