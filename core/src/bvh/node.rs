//! The wide nodes of the [`super::Bvh`] and the references between them.

use super::build::Node;
use crate::geometry::simd::F4;

/// Traversal stack entries (a child and its entry distance); 4-wide nodes push at most three
/// per level.
pub(super) const STACK: usize = 192;

/// 4-lane halves per node.
pub(super) const HALVES: usize = 2;
/// Children per node.
pub(super) const WIDTH: usize = 4 * HALVES;

/// A wide node: the boxes of up to [`WIDTH`] children in structure-of-arrays form, so one ray is
/// slab-tested against all of them with SIMD, as independent 4-wide halves (instruction-level
/// parallelism, no branch per child). Eight children let a room's six walls, its light and its
/// contents all sit under the root, so most rays take a single node test.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(64))]
pub(super) struct WideNode {
    /// `b[h][a]` = the minimum on axis `a` of children `4h..4h + 4`, `b[h][3 + a]` their maximum.
    /// An unused slot has an empty box (+inf, -inf), which no ray meets.
    pub(super) b: [[F4; 6]; HALVES],
    /// Per child a child reference (see [`LEAF`]).
    pub(super) child: [u32; WIDTH],
}

/// A child reference: a [`WideNode`] index, or (top bit set) a leaf of `1..=16` consecutive
/// triangle packets: bits 4..31 the first packet, bits 0..4 the count minus one.
pub(super) const LEAF: u32 = 1 << 31;
pub(super) const EMPTY: u32 = u32::MAX;
pub(super) const MAX_PACKETS: usize = 16;

#[inline(always)]
pub(super) fn leaf_ref(first: usize, count: usize) -> u32 {
    debug_assert!((1..=MAX_PACKETS).contains(&count) && first < 1 << 27);
    LEAF | (first as u32) << 4 | (count as u32 - 1)
}

pub(super) fn empty_node() -> WideNode {
    let (lo, hi) = (F4::splat(f32::INFINITY), F4::splat(f32::NEG_INFINITY));
    WideNode {
        b: [[lo, lo, lo, hi, hi, hi]; HALVES],
        child: [EMPTY; WIDTH],
    }
}

/// Puts the box of binary node `bn` and the reference `r` into lane `lane` of `n`.
pub(super) fn set_child(n: &mut WideNode, lane: usize, bn: &Node, r: u32) {
    let (b, l) = (&mut n.b[lane / 4], lane % 4);
    for a in 0..3 {
        let mut lo = b[a].to_array();
        let mut hi = b[3 + a].to_array();
        lo[l] = bn.bounds.min[a];
        hi[l] = bn.bounds.max[a];
        b[a] = F4::from_array(lo);
        b[3 + a] = F4::from_array(hi);
    }
    n.child[lane] = r;
}
