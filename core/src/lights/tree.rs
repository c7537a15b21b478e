//! A light BVH over area-light triangles, after pbrt-v4's `BVHLightSampler`: every node bounds
//! its triangles' positions, emitting area and normal directions, so that a shading point picks
//! one triangle with a probability roughly proportional to what it receives from it, in
//! O(log n) steps, and can evaluate that probability for any triangle.
//!
//! The node "power" is geometric (the emitting area, or for the classic model the triangles'
//! shares of their lights' areas), not the lights' colors: recoloring a light keeps the tree,
//! and any positive probability wherever light can arrive keeps the estimator unbiased.

use crate::geometry::{Bounds3, Triangle};
use glam::{Quat, Vec3};
use std::f32::consts::{FRAC_PI_2, PI};

/// A cone of directions around unit axis `w`, of half-angle `acos(cos_theta)`
/// (`cos_theta = -1`: every direction).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cone {
    /// Axis (unit).
    pub w: Vec3,
    /// Cosine of the half-angle.
    pub cos_theta: f32,
}

impl Cone {
    /// The cone of all directions.
    pub const SPHERE: Cone = Cone {
        w: Vec3::Z,
        cos_theta: -1.0,
    };

    /// The smallest cone (of pbrt's construction) holding both (pbrt-v4's `Union`).
    pub fn union(self, o: Cone) -> Cone {
        let theta_a = self.cos_theta.clamp(-1.0, 1.0).acos();
        let theta_b = o.cos_theta.clamp(-1.0, 1.0).acos();
        let theta_d = self.w.angle_between(o.w);
        if (theta_d + theta_b).min(PI) <= theta_a {
            return self;
        }
        if (theta_d + theta_a).min(PI) <= theta_b {
            return o;
        }
        let theta_o = (theta_a + theta_d + theta_b) / 2.0;
        if theta_o >= PI {
            return Cone::SPHERE;
        }
        let axis = self.w.cross(o.w);
        if axis.length_squared() < 1e-12 {
            return Cone::SPHERE;
        }
        let w = Quat::from_axis_angle(axis.normalize(), theta_o - theta_a) * self.w;
        // Rounding must not leave a member direction just outside: widen by a few ulps' worth.
        Cone {
            w: w.normalize(),
            cos_theta: (theta_o + 1e-5).min(PI).cos(),
        }
    }

    /// pbrt's orientation measure of an emitting cone (emission up to pi/2 beyond it): the
    /// solid angle a node's emission can reach, for the build's cost.
    fn measure(&self) -> f32 {
        let theta_o = self.cos_theta.clamp(-1.0, 1.0).acos();
        let theta_w = (theta_o + FRAC_PI_2).min(PI);
        let (sin_o, cos_o) = theta_o.sin_cos();
        2.0 * PI * (1.0 - cos_o)
            + FRAC_PI_2
                * (2.0 * theta_w * sin_o - (theta_o - 2.0 * theta_w).cos() - 2.0 * theta_o * sin_o
                    + cos_o)
    }
}

/// What a node bounds: positions, emitting power per model, and normals.
#[derive(Clone, Copy, Debug)]
pub struct LightBounds {
    /// The triangles' box.
    pub bounds: Bounds3,
    /// Emitting area (physical power up to the radiance).
    pub area: f32,
    /// Sum of the triangles' shares of their lights' areas (classic power up to the color).
    pub share: f32,
    /// The emitting normals (each triangle emits into the hemisphere of its normal).
    pub cone: Cone,
}

/// `cos(max(0, a - b))` from the sines and cosines of `a` and `b`.
#[inline]
fn cos_sub_clamped(sin_a: f32, cos_a: f32, sin_b: f32, cos_b: f32) -> f32 {
    if cos_a > cos_b {
        1.0
    } else {
        cos_a * cos_b + sin_a * sin_b
    }
}

/// `sin(max(0, a - b))` from the sines and cosines of `a` and `b`.
#[inline]
fn sin_sub_clamped(sin_a: f32, cos_a: f32, sin_b: f32, cos_b: f32) -> f32 {
    if cos_a > cos_b {
        0.0
    } else {
        sin_a * cos_b - cos_a * sin_b
    }
}

#[inline]
fn safe_sqrt(x: f32) -> f32 {
    x.max(0.0).sqrt()
}

impl LightBounds {
    /// The bounds of one triangle with its share of its light's area.
    pub fn of_triangle(tri: &Triangle, share: f32) -> LightBounds {
        LightBounds {
            bounds: Bounds3::of_points(tri.v),
            area: tri.area(),
            share,
            cone: Cone {
                w: tri.n,
                cos_theta: 1.0,
            },
        }
    }

    /// Both nodes' bounds.
    pub fn union(&self, o: &LightBounds) -> LightBounds {
        LightBounds {
            bounds: self.bounds.union(o.bounds),
            area: self.area + o.area,
            share: self.share + o.share,
            cone: self.cone.union(o.cone),
        }
    }

    /// An estimate, never 0 where some triangle of the node can light the point, of what a
    /// point `p` with normal `n` receives from the node (pbrt-v4's `LightBounds::Importance`):
    /// physical, power × the emitter's cosine bound × the receiver's cosine bound / distance²;
    /// classic (whose integrand is the receiver's cosine alone, averaged over each light),
    /// the classic power × the receiver's cosine bound where the emitter can face the point.
    pub fn importance(&self, p: Vec3, n: Vec3, physical: bool) -> f32 {
        let pc = self.bounds.centroid();
        let diag = (self.bounds.max - self.bounds.min).length();
        let to_p = p - pc;
        let d2 = to_p.length_squared().max(diag / 2.0);
        let wi = to_p.normalize_or_zero();
        // The directions of the box as seen from p: its bounding sphere's.
        let r2 = (diag / 2.0) * (diag / 2.0);
        let (sin_b, cos_b) = if to_p.length_squared() <= r2 || wi == Vec3::ZERO {
            (0.0, -1.0)
        } else {
            let sin2 = r2 / to_p.length_squared();
            (sin2.sqrt(), safe_sqrt(1.0 - sin2))
        };
        // Emitter side: the smallest angle between an emitting normal and a direction from the
        // box toward p.
        let cos_w = self.cone.w.dot(wi);
        let sin_w = safe_sqrt(1.0 - cos_w * cos_w);
        let cos_o = self.cone.cos_theta;
        let sin_o = safe_sqrt(1.0 - cos_o * cos_o);
        let cos_x = cos_sub_clamped(sin_w, cos_w, sin_o, cos_o);
        let sin_x = sin_sub_clamped(sin_w, cos_w, sin_o, cos_o);
        let cos_emit = if cos_b <= -1.0 {
            1.0
        } else {
            cos_sub_clamped(sin_x, cos_x, sin_b, cos_b)
        };
        if cos_emit <= 0.0 {
            return 0.0; // every triangle faces away from p
        }
        // Receiver side: the smallest angle between n and a direction from p into the box.
        let cos_i = n.dot(-wi);
        let sin_i = safe_sqrt(1.0 - cos_i * cos_i);
        let cos_recv = if cos_b <= -1.0 {
            1.0
        } else {
            cos_sub_clamped(sin_i, cos_i, sin_b, cos_b)
        };
        if cos_recv <= 0.0 {
            return 0.0; // the whole box is below p's horizon
        }
        if physical {
            self.area * cos_emit * cos_recv / d2
        } else {
            self.share * cos_recv
        }
    }
}

/// A node's bounds as [`NodeBounds::importance`] reads them: the box's bounding sphere, the
/// normal cone's cosine and sine, the powers.
#[derive(Clone, Copy, Debug)]
struct NodeBounds {
    centre: Vec3,
    radius: f32,
    w: Vec3,
    cos_o: f32,
    sin_o: f32,
    area: f32,
    share: f32,
}

impl NodeBounds {
    fn of(lb: &LightBounds) -> NodeBounds {
        let cos_o = lb.cone.cos_theta;
        NodeBounds {
            centre: lb.bounds.centroid(),
            radius: (lb.bounds.max - lb.bounds.min).length() / 2.0,
            w: lb.cone.w,
            cos_o,
            sin_o: safe_sqrt(1.0 - cos_o * cos_o),
            area: lb.area,
            share: lb.share,
        }
    }

    /// [`LightBounds::importance`] from the precomputed sphere and cone (the same bounds, with
    /// four square roots instead of eight): the receiver's test first, as it rejects most.
    #[inline]
    fn importance(&self, p: Vec3, n: Vec3, physical: bool) -> f32 {
        let to_p = p - self.centre;
        let l2 = to_p.length_squared();
        let inside = l2 <= self.radius * self.radius;
        let inv_l = l2.sqrt().recip();
        let wi = to_p * inv_l;
        let sin_b = self.radius * inv_l;
        let cos_b = safe_sqrt(1.0 - sin_b * sin_b);
        let cos_i = -n.dot(wi);
        let cos_recv = if inside || cos_i > cos_b {
            1.0
        } else {
            cos_i * cos_b + safe_sqrt(1.0 - cos_i * cos_i) * sin_b
        };
        if cos_recv <= 0.0 {
            return 0.0;
        }
        let cos_w = self.w.dot(wi);
        let sin_w = safe_sqrt(1.0 - cos_w * cos_w);
        let (cos_x, sin_x) = if cos_w > self.cos_o {
            (1.0, 0.0)
        } else {
            (
                cos_w * self.cos_o + sin_w * self.sin_o,
                sin_w * self.cos_o - cos_w * self.sin_o,
            )
        };
        let cos_emit = if inside || cos_x > cos_b {
            1.0
        } else {
            cos_x * cos_b + sin_x * sin_b
        };
        if cos_emit <= 0.0 {
            return 0.0;
        }
        if physical {
            self.area * cos_emit * cos_recv / l2.max(self.radius)
        } else {
            self.share * cos_recv
        }
    }
}

/// Marks a leaf in [`Node::child`].
const LEAF: u32 = 1 << 31;

/// A node: interior nodes have their first child next and the second at `child`; a leaf holds
/// one triangle (`child & !LEAF`, an index into the tree's triangles).
#[derive(Clone, Copy, Debug)]
struct Node {
    nb: NodeBounds,
    child: u32,
}

/// Beyond this depth a node is split at its median, so that every bit trail fits in 64 bits.
const SAH_DEPTH: u32 = 40;

/// Buckets per axis of the binned build.
const BUCKETS: usize = 12;

/// A light BVH over a contiguous range of area-light triangles.
#[derive(Clone, Debug)]
pub struct LightTree {
    nodes: Vec<Node>,
    /// Per triangle (relative to `first`): the path from the root, one bit per level (1: the
    /// second child), lowest bit first.
    trails: Vec<u64>,
    /// Index of the first triangle.
    first: u32,
}

impl LightTree {
    /// The tree over `tris` (`first` is the index of `tris[0]`), each with its share of its
    /// light's area. Deterministic.
    pub fn new(first: u32, tris: &[(Triangle, f32)]) -> LightTree {
        let mut items: Vec<(LightBounds, u32)> = tris
            .iter()
            .enumerate()
            .map(|(i, (t, share))| (LightBounds::of_triangle(t, *share), i as u32))
            .collect();
        let mut tree = LightTree {
            nodes: Vec::with_capacity(2 * tris.len()),
            trails: vec![0; tris.len()],
            first,
        };
        if !items.is_empty() {
            tree.build(&mut items, 0, 0);
        }
        tree
    }

    /// Number of triangles.
    pub fn len(&self) -> usize {
        self.trails.len()
    }

    /// Whether the tree holds no triangle.
    pub fn is_empty(&self) -> bool {
        self.trails.is_empty()
    }

    /// Bytes on the heap.
    pub fn heap_bytes(&self) -> usize {
        self.nodes.capacity() * std::mem::size_of::<Node>()
            + self.trails.capacity() * std::mem::size_of::<u64>()
    }

    fn build(&mut self, items: &mut [(LightBounds, u32)], depth: u32, trail: u64) -> LightBounds {
        if let [(lb, i)] = items {
            self.trails[*i as usize] = trail;
            self.nodes.push(Node {
                nb: NodeBounds::of(lb),
                child: LEAF | *i,
            });
            return *lb;
        }
        let mid = self.split(items, depth);
        let at = self.nodes.len();
        self.nodes.push(Node {
            nb: NodeBounds::of(&items[0].0),
            child: 0,
        });
        let (left, right) = items.split_at_mut(mid);
        let a = self.build(left, depth + 1, trail);
        self.nodes[at].child = self.nodes.len() as u32;
        let b = self.build(right, depth + 1, trail | (1u64 << depth));
        let lb = a.union(&b);
        self.nodes[at].nb = NodeBounds::of(&lb);
        lb
    }

    /// Reorders `items` into two non-empty halves and returns the first one's length: the
    /// bucket split of least cost (power × orientation measure × surface area, pbrt's), or the
    /// median along the widest axis.
    fn split(&self, items: &mut [(LightBounds, u32)], depth: u32) -> usize {
        let cbox = Bounds3::of_points(items.iter().map(|(lb, _)| lb.bounds.centroid()));
        let ext = cbox.max - cbox.min;
        let widest = if ext.x >= ext.y && ext.x >= ext.z {
            0
        } else if ext.y >= ext.z {
            1
        } else {
            2
        };
        let mut best: Option<(f32, usize, usize)> = None; // (cost, axis, first bucket above)
        if depth < SAH_DEPTH {
            let total = items
                .iter()
                .skip(1)
                .fold(items[0].0, |acc, (lb, _)| acc.union(lb));
            let cost = |lb: &LightBounds| {
                let sa = lb.bounds.surface_area().max(1e-12);
                lb.area * lb.cone.measure() * sa
            };
            for axis in 0..3 {
                if ext[axis] <= 0.0 {
                    continue;
                }
                let bucket = |c: Vec3| {
                    (((c[axis] - cbox.min[axis]) / ext[axis] * BUCKETS as f32) as usize)
                        .min(BUCKETS - 1)
                };
                let mut buckets: [Option<LightBounds>; BUCKETS] = [None; BUCKETS];
                for (lb, _) in items.iter() {
                    let b = &mut buckets[bucket(lb.bounds.centroid())];
                    *b = Some(b.map_or(*lb, |x| x.union(lb)));
                }
                // Kr: pbrt's penalty for thin boxes split across.
                let kr = ext.max_element() / ext[axis];
                let mut below: [Option<LightBounds>; BUCKETS] = [None; BUCKETS];
                let mut acc: Option<LightBounds> = None;
                for (i, b) in buckets.iter().enumerate() {
                    if let Some(b) = b {
                        acc = Some(acc.map_or(*b, |a| a.union(b)));
                    }
                    below[i] = acc;
                }
                let mut above: Option<LightBounds> = None;
                for i in (0..BUCKETS - 1).rev() {
                    if let Some(b) = &buckets[i + 1] {
                        above = Some(above.map_or(*b, |a| a.union(b)));
                    }
                    let (Some(lo), Some(hi)) = (&below[i], &above) else {
                        continue;
                    };
                    let c = kr * (cost(lo) + cost(hi)) / cost(&total).max(1e-30);
                    if best.is_none_or(|(bc, _, _)| c < bc) {
                        best = Some((c, axis, i + 1));
                    }
                }
            }
        }
        if let Some((_, axis, split_bucket)) = best {
            let bucket = |c: Vec3| {
                (((c[axis] - cbox.min[axis]) / ext[axis] * BUCKETS as f32) as usize)
                    .min(BUCKETS - 1)
            };
            // Partition by bucket index (the same arithmetic as the binning).
            let mut i = 0;
            for j in 0..items.len() {
                if bucket(items[j].0.bounds.centroid()) < split_bucket {
                    items.swap(i, j);
                    i += 1;
                }
            }
            if i > 0 && i < items.len() {
                return i;
            }
        }
        // Median along the widest axis (ties by index, so the order is deterministic).
        let mid = items.len() / 2;
        items.select_nth_unstable_by(mid, |a, b| {
            let (ca, cb) = (a.0.bounds.centroid()[widest], b.0.bounds.centroid()[widest]);
            ca.total_cmp(&cb).then(a.1.cmp(&b.1))
        });
        mid
    }

    /// The two children's importances at `p` and their first child's probability, or None
    /// when neither can light `p`.
    #[inline]
    fn child_pmf(&self, node: usize, p: Vec3, n: Vec3, physical: bool) -> Option<f32> {
        let c0 = self.nodes[node + 1].nb.importance(p, n, physical);
        let c1 = self.nodes[self.nodes[node].child as usize]
            .nb
            .importance(p, n, physical);
        let sum = c0 + c1;
        (sum > 0.0).then(|| c0 / sum)
    }

    /// Picks a triangle for the point `p` with normal `n` with `u` in [0, 1): its index (as
    /// given to [`LightTree::new`] plus `first`) and its probability, or None when no
    /// triangle can light `p`.
    pub fn sample(&self, p: Vec3, n: Vec3, mut u: f32, physical: bool) -> Option<(u32, f32)> {
        let root = self.nodes.first()?;
        if root.nb.importance(p, n, physical) <= 0.0 {
            return None;
        }
        let (mut node, mut pmf) = (0usize, 1.0f32);
        loop {
            let child = self.nodes[node].child;
            if child & LEAF != 0 {
                return Some((self.first + (child & !LEAF), pmf));
            }
            let p0 = self.child_pmf(node, p, n, physical)?;
            // Take a child and rescale u to [0, 1) within its share.
            if u < p0 {
                pmf *= p0;
                u = (u / p0).min(1.0f32.next_down());
                node += 1;
            } else {
                pmf *= 1.0 - p0;
                u = ((u - p0) / (1.0 - p0)).clamp(0.0, 1.0f32.next_down());
                node = child as usize;
            }
        }
    }

    /// The probability that [`LightTree::sample`] picks triangle `index` (absolute, as it
    /// returns them) for `p` and `n`.
    pub fn pmf(&self, p: Vec3, n: Vec3, index: u32, physical: bool) -> f32 {
        let Some(root) = self.nodes.first() else {
            return 0.0;
        };
        let Some(&trail) = self.trails.get(index.wrapping_sub(self.first) as usize) else {
            return 0.0;
        };
        if root.nb.importance(p, n, physical) <= 0.0 {
            return 0.0;
        }
        let (mut node, mut pmf, mut trail) = (0usize, 1.0f32, trail);
        loop {
            let child = self.nodes[node].child;
            if child & LEAF != 0 {
                return pmf;
            }
            let Some(p0) = self.child_pmf(node, p, n, physical) else {
                return 0.0;
            };
            if trail & 1 == 0 {
                pmf *= p0;
                node += 1;
            } else {
                pmf *= 1.0 - p0;
                node = child as usize;
            }
            trail >>= 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampling::Rng;

    fn random_tris(n: usize, seed: u64) -> Vec<(Triangle, f32)> {
        let mut r = Rng::new(seed);
        let mut v = || Vec3::new(r.uniform(), r.uniform(), r.uniform()) * 4.0 - 2.0;
        (0..n)
            .map(|_| {
                let a = v();
                (
                    Triangle::new(a, a + v() * 0.1, a + v() * 0.1),
                    1.0 / n as f32,
                )
            })
            .collect()
    }

    #[test]
    fn cone_union_holds_both_cones() {
        let mut r = Rng::new(7);
        for _ in 0..2000 {
            let mut dir =
                || Vec3::new(r.uniform() - 0.5, r.uniform() - 0.5, r.uniform() - 0.5).normalize();
            let a = Cone {
                w: dir(),
                cos_theta: 1.0,
            };
            let b = Cone {
                w: dir(),
                cos_theta: 0.9,
            };
            let u = a.union(b);
            assert!(u.w.dot(a.w) >= u.cos_theta - 1e-5, "{a:?} {b:?} {u:?}");
            // b's boundary directions: the axis tilted by b's angle toward and away from u's.
            let tb = b.cos_theta.acos();
            let axis = b.w.cross(u.w);
            if axis.length_squared() > 1e-10 {
                for s in [-1.0, 1.0] {
                    let d = Quat::from_axis_angle(axis.normalize(), s * tb) * b.w;
                    assert!(d.dot(u.w) >= u.cos_theta - 1e-4, "{a:?} {b:?} {u:?}");
                }
            }
        }
    }

    #[test]
    fn the_probabilities_sum_to_one_and_sampling_returns_them() {
        let tris = random_tris(500, 3);
        let tree = LightTree::new(10, &tris);
        let mut r = Rng::new(11);
        for physical in [true, false] {
            for _ in 0..50 {
                let p = Vec3::new(r.uniform(), r.uniform(), r.uniform()) * 6.0 - 3.0;
                let n =
                    Vec3::new(r.uniform() - 0.5, r.uniform() - 0.5, r.uniform() - 0.5).normalize();
                let pmfs: Vec<f32> = (0..tris.len() as u32)
                    .map(|i| tree.pmf(p, n, 10 + i, physical))
                    .collect();
                // Below 1 where both children of a node turn out unable to light p (the
                // node's bound was looser): those draws return nothing.
                let sum: f64 = pmfs.iter().map(|&x| x as f64).sum();
                assert!(sum <= 1.0 + 1e-4, "sum {sum}");
                let k = 4096;
                let mut hits = vec![0usize; tris.len()];
                let mut none = 0;
                for j in 0..k {
                    let u = (j as f32 + 0.5) / k as f32;
                    if let Some((i, pmf)) = tree.sample(p, n, u, physical) {
                        let want = pmfs[(i - 10) as usize];
                        assert!((pmf - want).abs() <= 1e-5 * want, "{pmf} vs {want}");
                        assert!(pmf > 0.0);
                        hits[(i - 10) as usize] += 1;
                    } else {
                        none += 1;
                    }
                }
                // The draws of evenly spaced u land on each triangle in proportion to its
                // probability (the u ranges of a tree's leaves are intervals).
                let none_frac = none as f64 / k as f64;
                assert!(
                    (none_frac - (1.0 - sum)).abs() < 0.01,
                    "{none_frac} vs {sum}"
                );
                for (h, &p) in hits.iter().zip(&pmfs) {
                    assert!((*h as f64 / k as f64 - p as f64).abs() < 2.0 / k as f64 + 1e-4);
                }
            }
        }
    }

    /// Where a triangle faces the point and lies above its horizon, its probability is
    /// positive: the bounds never cut off light (else the estimator would be biased).
    #[test]
    fn every_triangle_that_can_light_a_point_can_be_picked() {
        let tris = random_tris(300, 5);
        let tree = LightTree::new(0, &tris);
        let mut r = Rng::new(13);
        let mut checked = 0;
        for _ in 0..200 {
            let p = Vec3::new(r.uniform(), r.uniform(), r.uniform()) * 8.0 - 4.0;
            let n = Vec3::new(r.uniform() - 0.5, r.uniform() - 0.5, r.uniform() - 0.5).normalize();
            for (i, (t, _)) in tris.iter().enumerate() {
                let c = (t.v[0] + t.v[1] + t.v[2]) / 3.0;
                let w = c - p;
                if t.n.dot(-w) > 1e-3 * w.length() && n.dot(w) > 1e-3 * w.length() {
                    checked += 1;
                    for physical in [true, false] {
                        assert!(tree.pmf(p, n, i as u32, physical) > 0.0, "{i} {p} {n}");
                    }
                }
            }
        }
        assert!(checked > 1000, "{checked}");
    }

    /// The nodes' fast importance is pbrt's formula, [`LightBounds::importance`].
    #[test]
    fn the_precomputed_importance_equals_the_reference_formula() {
        let tris = random_tris(64, 9);
        let mut r = Rng::new(21);
        let mut lb = LightBounds::of_triangle(&tris[0].0, tris[0].1);
        for (t, share) in &tris[1..] {
            lb = lb.union(&LightBounds::of_triangle(t, *share));
            let nb = NodeBounds::of(&lb);
            for _ in 0..50 {
                let p = Vec3::new(r.uniform(), r.uniform(), r.uniform()) * 10.0 - 5.0;
                let n =
                    Vec3::new(r.uniform() - 0.5, r.uniform() - 0.5, r.uniform() - 0.5).normalize();
                for physical in [true, false] {
                    let (a, b) = (lb.importance(p, n, physical), nb.importance(p, n, physical));
                    assert!((a - b).abs() <= 1e-4 * a.abs().max(1e-6), "{a} vs {b}");
                }
            }
        }
    }

    #[test]
    fn a_point_prefers_the_near_facing_triangles() {
        // Two clusters; the point is next to one.
        let mut tris = Vec::new();
        for k in 0..100 {
            let x = if k < 50 { 0.0 } else { 10.0 };
            let o = Vec3::new(x + (k % 7) as f32 * 0.01, 1.0, (k % 5) as f32 * 0.01);
            // Facing down (-y).
            tris.push((
                Triangle::new(
                    o,
                    o + Vec3::new(0.1, 0.0, 0.0),
                    o + Vec3::new(0.0, 0.0, 0.1),
                ),
                0.01,
            ));
        }
        assert!(tris[0].0.n.y < -0.99);
        let tree = LightTree::new(0, &tris);
        let (p, n) = (Vec3::ZERO, Vec3::Y);
        let near: f32 = (0..50).map(|i| tree.pmf(p, n, i, true)).sum();
        assert!(near > 0.95, "{near}");
        // Above the lights, facing up: nothing.
        assert!(
            tree.sample(Vec3::new(0.0, 2.0, 0.0), Vec3::Y, 0.5, true)
                .is_none()
        );
    }
}
