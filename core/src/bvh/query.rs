//! Region queries on the [`Bvh`]: the triangles in a box, or in any region whose node test
//! the caller gives (the shadow volumes of `visibility`).

use super::Bvh;
use super::node::{EMPTY, HALVES, LEAF, STACK};
use crate::geometry::simd::F4;
use crate::geometry::{Bounds3, Triangle};
use glam::Vec3;

impl Bvh {
    /// Input indices of the triangles whose bounds overlap `region` and pass `keep`.
    pub fn query_box(
        &self,
        region: &Bounds3,
        mut keep: impl FnMut(u32, &Triangle) -> bool,
        out: &mut Vec<u32>,
    ) {
        self.query(
            |b| b.overlaps(region),
            |k, t| t.bounds().overlaps(region) && keep(k, t),
            out,
        );
    }

    /// Input indices of the triangles that pass `keep`, visiting only the subtrees whose boxes
    /// pass `node_test` (which must accept every box that holds a kept triangle).
    pub fn query(
        &self,
        node_test: impl Fn(&Bounds3) -> bool,
        keep: impl FnMut(u32, &Triangle) -> bool,
        out: &mut Vec<u32>,
    ) {
        self.query_wide(
            |b| {
                let b = b.map(F4::to_array);
                (0..4)
                    .filter(|&l| {
                        node_test(&Bounds3::new(
                            Vec3::new(b[0][l], b[1][l], b[2][l]),
                            Vec3::new(b[3][l], b[4][l], b[5][l]),
                        ))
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
                        if keep(ids[lane], &self.tris[ids[lane] as usize]) {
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
}
