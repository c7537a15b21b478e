//! Eight rays through the [`Bvh`] as one packet: shared traversal decisions, boxes and
//! triangles tested against all eight rays in vector lanes.

use super::Bvh;
use super::node::{EMPTY, HALVES, LEAF, STACK, WIDTH};
use crate::geometry::simd::{F4, F8};
use crate::geometry::{Hit8, Intersector, Ray8, gamma};
use std::mem::MaybeUninit;

impl Bvh {
    /// Packet traversal: every ray of `rays` still active goes down every child some active
    /// ray's slab test accepts; `on_hit(packet, lane, hits, t_max, active)` gets each triangle
    /// of a leaf that some active ray hits, the triangles of one leaf packet all tested with the
    /// `t_max` the packet started with, and updates `t_max` (closest hit) or clears `active`
    /// (any-hit). Closest-hit (`!ANY`) visits children nearest first, by their nearest ray.
    #[inline(always)]
    pub(super) fn traverse8<I: Intersector, const ANY: bool>(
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
                        let h = I::intersect8(
                            &self.tris[self.prim_ids[p][lane] as usize],
                            rays,
                            pre,
                            tm,
                            m & active,
                        );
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
}
