//! One ray through the [`Bvh`]: nearest child first, four child boxes at a time in SIMD.

use super::Bvh;
use super::node::{LEAF, STACK, WIDTH};
use crate::geometry::simd::F4;
use crate::geometry::{Hit4, Intersector, PacketTris, Ray, gamma};
use glam::Vec3;
use std::mem::MaybeUninit;

impl Bvh {
    /// Traversal, nearest child first; `on_leaf_hit(packet, hits, t_max)` is called for every
    /// packet with a hit lane and returns true to stop. `ANY` (any-hit) skips the re-check of
    /// postponed children against a shrunk `t_max`, since any-hit never shrinks it.
    #[inline(always)]
    pub(super) fn traverse<I: Intersector, const ANY: bool, const SORT: bool>(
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
        let planes = if I::READS_PLANE {
            Some(self.planes())
        } else {
            None
        };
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
                    let plane = planes.map(|v| &v[p]);
                    let tris = PacketTris::new(&self.tris, &self.prim_ids[p]);
                    let h = I::intersect4(tris, &self.packets[p], plane, ray, &pre, t_max);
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
