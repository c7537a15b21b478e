//! Collapsing the binary SAH tree into the 8-wide tree with leaves of four-triangle packets.

use super::Bvh;
use super::build::Node;
use super::node::{WIDTH, empty_node, leaf_ref, set_child};
use crate::geometry::{Tri4, Triangle};

/// Collapses the binary tree into wide nodes (each takes its node's children, then repeatedly
/// opens the child of largest surface area until it has [`WIDTH`]), emitting nodes and packets in
/// depth-first order.
pub(super) struct Collapse<'a> {
    pub(super) bin: &'a [Node],
    pub(super) order: &'a [u32],
    pub(super) tris: &'a [Triangle],
}

impl Collapse<'_> {
    pub(super) fn leaf(&self, n: &Node, out: &mut Bvh) -> u32 {
        let first = out.packets.len();
        let ids = &self.order[n.offset as usize..n.offset as usize + n.count as usize];
        for chunk in ids.chunks(4) {
            let mut tris = [self.tris[chunk[0] as usize]; 4];
            for (t, &i) in tris.iter_mut().zip(chunk) {
                *t = self.tris[i as usize];
            }
            out.packets.push(Tri4::new(&tris[..chunk.len()]));
            out.prim_ids
                .push([0, 1, 2, 3].map(|l| chunk[if l < chunk.len() { l } else { 0 }]));
        }
        leaf_ref(first, out.packets.len() - first)
    }

    pub(super) fn node(&self, bi: usize, out: &mut Bvh) -> u32 {
        let area = |i: usize| self.bin[i].bounds.surface_area();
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
