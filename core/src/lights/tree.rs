//! A light BVH over area-light triangles, built as pbrt-v4's `BVHLightSampler` builds its tree
//! and used as a cut of at most [`MAX_CLUSTERS`] clusters: every cluster bounds its triangles'
//! positions, emitting area and normal directions, so that a shading point weighs the clusters
//! once and picks triangles with a probability roughly proportional to what it receives from
//! them, and can evaluate that probability for any triangle.
//!
//! The cluster "power" is geometric (the emitting area, or for the classic model the triangles'
//! shares of their lights' areas), not the lights' colors: recoloring a light keeps the tree,
//! and any positive probability wherever light can arrive keeps the estimator unbiased.

use crate::geometry::simd::F8;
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

/// A cluster's bounds as [`importance8`] reads them: the box's bounding sphere, the normal
/// cone's cosine and sine, the powers.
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
}

/// Eight clusters' [`NodeBounds`], field by field (unused lanes have no power).
#[derive(Clone, Copy, Debug, Default)]
struct ClusterLanes {
    cx: [f32; 8],
    cy: [f32; 8],
    cz: [f32; 8],
    radius: [f32; 8],
    inv_radius: [f32; 8],
    wx: [f32; 8],
    wy: [f32; 8],
    wz: [f32; 8],
    cos_o: [f32; 8],
    sin_o: [f32; 8],
    area: [f32; 8],
    share: [f32; 8],
}

impl ClusterLanes {
    fn set(&mut self, i: usize, nb: &NodeBounds) {
        (self.cx[i], self.cy[i], self.cz[i]) = (nb.centre.x, nb.centre.y, nb.centre.z);
        self.radius[i] = nb.radius;
        self.inv_radius[i] = nb.radius.recip();
        (self.wx[i], self.wy[i], self.wz[i]) = (nb.w.x, nb.w.y, nb.w.z);
        (self.cos_o[i], self.sin_o[i]) = (nb.cos_o, nb.sin_o);
        (self.area[i], self.share[i]) = (nb.area, nb.share);
    }
}

/// No cluster's importance exceeds this, so that the sum over a cut stays finite (a point at
/// the centre of a zero-radius cluster would divide by zero).
const MAX_IMPORTANCE: f32 = 1e30;

/// [`LightBounds::importance`] of eight clusters at once, from their precomputed spheres and
/// cones; 0 where no triangle of a cluster can light `p`.
#[inline]
fn importance8(c: &ClusterLanes, p: Vec3, n: Vec3, physical: bool) -> F8 {
    let ld = |a: &[f32; 8]| F8::from_array(*a);
    let s = F8::splat;
    let (zero, one) = (s(0.0), s(1.0));
    let (tx, ty, tz) = (s(p.x) - ld(&c.cx), s(p.y) - ld(&c.cy), s(p.z) - ld(&c.cz));
    let l2 = tx * tx + ty * ty + tz * tz;
    let r = ld(&c.radius);
    let inside = l2.le(r * r);
    let inv_l = one / l2.sqrt();
    let (wx, wy, wz) = (tx * inv_l, ty * inv_l, tz * inv_l);
    let sin_b = r * inv_l;
    let cos_b = (one - sin_b * sin_b).max(zero).sqrt();
    // Receiver side: the smallest angle between n and a direction from p into the sphere.
    let cos_i = -(s(n.x) * wx + s(n.y) * wy + s(n.z) * wz);
    let sin_i = (one - cos_i * cos_i).max(zero).sqrt();
    let cos_recv = (inside | cos_i.gt(cos_b)).select(one, cos_i * cos_b + sin_i * sin_b);
    // Emitter side: the smallest angle between an emitting normal and a direction toward p.
    let cos_w = ld(&c.wx) * wx + ld(&c.wy) * wy + ld(&c.wz) * wz;
    let sin_w = (one - cos_w * cos_w).max(zero).sqrt();
    let (cos_o, sin_o) = (ld(&c.cos_o), ld(&c.sin_o));
    let in_cone = cos_w.gt(cos_o);
    let cos_x = in_cone.select(one, cos_w * cos_o + sin_w * sin_o);
    let sin_x = in_cone.select(zero, sin_w * cos_o - cos_w * sin_o);
    let cos_emit = (inside | cos_x.gt(cos_b)).select(one, cos_x * cos_b + sin_x * sin_b);
    let imp = if physical {
        // / max(l2, r), without a division.
        let inv_d2 = l2.ge(r).select(inv_l * inv_l, ld(&c.inv_radius));
        ld(&c.area) * cos_emit * cos_recv * inv_d2
    } else {
        ld(&c.share) * cos_recv
    };
    // NaN (a zero-area cluster at p) compares false.
    let ok = cos_recv.gt(zero) & cos_emit.gt(zero) & imp.gt(zero);
    ok.select(imp.min(s(MAX_IMPORTANCE)), zero)
}

/// Buckets per axis of the binned build.
const BUCKETS: usize = 12;

/// At most this many clusters form a tree's cut (a light of fewer triangles has one per triangle).
pub const MAX_CLUSTERS: usize = 512;

/// A light BVH cut into at most [`MAX_CLUSTERS`] clusters of triangles. The clusters come from
/// pbrt-v4's binned build (power × orientation measure × surface area), splitting the costliest
/// cluster first; a shading point weighs every cluster once, eight at a time in SIMD lanes, and
/// each of its samples then picks a cluster by those weights and a triangle within it by power,
/// in two binary searches. (A per-sample descent of the whole tree, as pbrt's, spends ~28
/// importance evaluations per sample, one level waiting on the one above.)
#[derive(Clone, Debug)]
pub struct LightTree {
    /// The clusters' bounds, eight to an entry.
    lanes: Vec<ClusterLanes>,
    /// Per cluster, and one past the last: its first position in [`Self::order`].
    starts: Vec<u32>,
    /// The triangles (relative to `first`), cluster by cluster.
    order: Vec<u32>,
    /// Per position of `order`: the running sums, within its cluster and up to it, of the areas
    /// (physical power) and of the shares (classic).
    cum: Vec<[f32; 2]>,
    /// Per triangle (relative to `first`): its position in `order`.
    pos: Vec<u32>,
    /// Index of the first triangle.
    first: u32,
}

/// A shading point's weights of a [`LightTree`]'s clusters, eight to an entry, and the running
/// sums of the entries' totals.
#[derive(Clone, Debug, Default)]
pub struct ClusterWeights {
    lanes: Vec<[f32; 8]>,
    cdf: Vec<f64>,
}

/// The build's cost of a cluster, which the cut splits first: pbrt's, power × orientation
/// measure × surface area.
fn cluster_cost(lb: &LightBounds) -> f32 {
    lb.area * lb.cone.measure() * lb.bounds.surface_area().max(1e-12)
}

fn union_all(items: &[(LightBounds, u32)]) -> LightBounds {
    items
        .iter()
        .skip(1)
        .fold(items[0].0, |acc, (lb, _)| acc.union(lb))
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
        // Clusters as ranges of `items` with their bounds; the costliest splittable one is
        // split next (ties by position, so the cut is deterministic).
        let mut clusters: Vec<(usize, usize, LightBounds)> = Vec::new();
        let mut heap = std::collections::BinaryHeap::new();
        // Queues cluster `k` for splitting if it holds more than one triangle. Costs are finite
        // and >= 0: their bits order as the numbers do.
        let enqueue = |heap: &mut std::collections::BinaryHeap<_>,
                       (lo, hi, lb): (usize, usize, LightBounds),
                       k: usize| {
            if hi - lo > 1 {
                heap.push((cluster_cost(&lb).to_bits(), std::cmp::Reverse(lo), k));
            }
        };
        if !items.is_empty() {
            clusters.push((0, items.len(), union_all(&items)));
            enqueue(&mut heap, clusters[0], 0);
        }
        while clusters.len() < MAX_CLUSTERS {
            let Some((_, _, k)) = heap.pop() else { break };
            let (lo, hi, _) = clusters[k];
            let mid = lo + split(&mut items[lo..hi]);
            // The first half takes slot k (its heap entry is gone), the second is appended.
            clusters[k] = (lo, mid, union_all(&items[lo..mid]));
            clusters.push((mid, hi, union_all(&items[mid..hi])));
            enqueue(&mut heap, clusters[k], k);
            enqueue(&mut heap, clusters[clusters.len() - 1], clusters.len() - 1);
        }
        clusters.sort_by_key(|c| c.0);
        let mut lanes = vec![ClusterLanes::default(); clusters.len().div_ceil(8)];
        let mut starts = Vec::with_capacity(clusters.len() + 1);
        let mut cum = Vec::with_capacity(items.len());
        for (k, (lo, hi, lb)) in clusters.iter().enumerate() {
            lanes[k / 8].set(k % 8, &NodeBounds::of(lb));
            starts.push(*lo as u32);
            let (mut a, mut s) = (0.0f32, 0.0f32);
            for (t, _) in &items[*lo..*hi] {
                a += t.area;
                s += t.share;
                cum.push([a, s]);
            }
        }
        starts.push(items.len() as u32);
        let order: Vec<u32> = items.iter().map(|(_, i)| *i).collect();
        let mut pos = vec![0u32; order.len()];
        for (j, &i) in order.iter().enumerate() {
            pos[i as usize] = j as u32;
        }
        LightTree {
            lanes,
            starts,
            order,
            cum,
            pos,
            first,
        }
    }

    /// Number of triangles.
    pub fn len(&self) -> usize {
        self.order.len()
    }

    /// Whether the tree holds no triangle.
    pub fn is_empty(&self) -> bool {
        self.order.is_empty()
    }

    /// Number of clusters in the cut.
    pub fn clusters(&self) -> usize {
        self.starts.len().saturating_sub(1)
    }

    /// Bytes on the heap.
    pub fn heap_bytes(&self) -> usize {
        self.lanes.capacity() * std::mem::size_of::<ClusterLanes>()
            + (self.starts.capacity() + self.order.capacity() + self.pos.capacity()) * 4
            + self.cum.capacity() * 8
    }

    /// Weighs every cluster for the point `p` with normal `n` into `cw`. Returns the total;
    /// 0 when no triangle can light `p`.
    pub fn weigh(&self, p: Vec3, n: Vec3, physical: bool, cw: &mut ClusterWeights) -> f64 {
        cw.lanes.clear();
        cw.cdf.clear();
        let mut acc = 0.0f64;
        for l in &self.lanes {
            let w = importance8(l, p, n, physical).to_array();
            // In f64, so that no positive weight vanishes in the sum.
            acc += w.iter().map(|&x| x as f64).sum::<f64>();
            cw.lanes.push(w);
            cw.cdf.push(acc);
        }
        acc
    }

    /// Picks a triangle with `u` in [0, 1) by the cluster weights [`LightTree::weigh`] made:
    /// its index (as given to [`LightTree::new`] plus `first`) and its probability, or None
    /// when no triangle can light the point.
    pub fn pick(&self, cw: &ClusterWeights, u: f32, physical: bool) -> Option<(u32, f32)> {
        let cdf = &cw.cdf;
        let total = *cdf.last()?;
        if total <= 0.0 {
            return None;
        }
        let x = u as f64 * total;
        let below = |g: usize| if g == 0 { 0.0 } else { cdf[g - 1] };
        // The group of eight whose range holds x; rounding may leave x at the very end.
        let mut g = cdf.partition_point(|&c| c <= x).min(cdf.len() - 1);
        while cdf[g] <= below(g) {
            g -= 1; // groups of weight 0 at the end: the last one of positive weight
        }
        // Its cluster: the lane whose range holds x, else (rounding) its last positive one.
        let (mut lo, mut k) = (below(g), None);
        for (i, &w) in cw.lanes[g].iter().enumerate() {
            let w = w as f64;
            if w > 0.0 {
                k = Some((i, lo, w));
                if x < lo + w {
                    break;
                }
                lo += w;
            }
        }
        let (i, lo, wk) = k?;
        let k = g * 8 + i;
        let v = (((x - lo) / wk) as f32).clamp(0.0, 1.0f32.next_down());
        let (lo, hi) = (self.starts[k] as usize, self.starts[k + 1] as usize);
        let m = usize::from(!physical);
        let cum = &self.cum[lo..hi];
        let power = cum[cum.len() - 1][m];
        let y = v * power;
        let mut j = cum.partition_point(|c| c[m] <= y).min(cum.len() - 1);
        let weight = |j: usize| cum[j][m] - if j == 0 { 0.0 } else { cum[j - 1][m] };
        while j > 0 && weight(j) <= 0.0 {
            j -= 1;
        }
        let pmf = (wk / total) as f32 * (weight(j) / power);
        (pmf > 0.0).then(|| (self.first + self.order[lo + j], pmf))
    }

    /// Picks a triangle for the point `p` with normal `n` with `u` in [0, 1):
    /// [`LightTree::weigh`] then [`LightTree::pick`].
    pub fn sample(&self, p: Vec3, n: Vec3, u: f32, physical: bool) -> Option<(u32, f32)> {
        let mut cw = ClusterWeights::default();
        self.weigh(p, n, physical, &mut cw);
        self.pick(&cw, u, physical)
    }

    /// The probability that [`LightTree::sample`] picks triangle `index` (absolute, as it
    /// returns them) for `p` and `n`.
    pub fn pmf(&self, p: Vec3, n: Vec3, index: u32, physical: bool) -> f32 {
        let Some(&at) = self.pos.get(index.wrapping_sub(self.first) as usize) else {
            return 0.0;
        };
        let mut cw = ClusterWeights::default();
        let total = self.weigh(p, n, physical, &mut cw);
        if total <= 0.0 {
            return 0.0;
        }
        let k = self.starts.partition_point(|&s| s <= at) - 1;
        let wk = cw.lanes[k / 8][k % 8] as f64;
        let (lo, hi) = (self.starts[k] as usize, self.starts[k + 1] as usize);
        let m = usize::from(!physical);
        let j = at as usize;
        let weight = self.cum[j][m] - if j == lo { 0.0 } else { self.cum[j - 1][m] };
        let power = self.cum[hi - 1][m];
        if power <= 0.0 {
            return 0.0;
        }
        (wk / total) as f32 * (weight / power)
    }
}

/// Reorders `items` (at least two) into two non-empty halves and returns the first one's
/// length: the bucket split of least cost (power × orientation measure × surface area,
/// pbrt's), or the median along the widest axis.
fn split(items: &mut [(LightBounds, u32)]) -> usize {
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
    let total = union_all(items);
    for axis in 0..3 {
        if ext[axis] <= 0.0 {
            continue;
        }
        let bucket = |c: Vec3| {
            (((c[axis] - cbox.min[axis]) / ext[axis] * BUCKETS as f32) as usize).min(BUCKETS - 1)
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
            let c = kr * (cluster_cost(lo) + cluster_cost(hi)) / cluster_cost(&total).max(1e-30);
            if best.is_none_or(|(bc, _, _)| c < bc) {
                best = Some((c, axis, i + 1));
            }
        }
    }
    if let Some((_, axis, split_bucket)) = best {
        let bucket = |c: Vec3| {
            (((c[axis] - cbox.min[axis]) / ext[axis] * BUCKETS as f32) as usize).min(BUCKETS - 1)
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
                // 1, or 0 where no cluster can light p.
                let sum: f64 = pmfs.iter().map(|&x| x as f64).sum();
                assert!((sum - 1.0).abs() <= 1e-4 || sum == 0.0, "sum {sum}");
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

    /// The clusters' importance in SIMD lanes is pbrt's formula, [`LightBounds::importance`].
    #[test]
    fn the_lanes_importance_equals_the_reference_formula() {
        let tris = random_tris(64, 9);
        let mut r = Rng::new(21);
        let mut lb = LightBounds::of_triangle(&tris[0].0, tris[0].1);
        let mut checked = 0;
        for (k, (t, share)) in tris[1..].iter().enumerate() {
            lb = lb.union(&LightBounds::of_triangle(t, *share));
            let mut lanes = ClusterLanes::default();
            lanes.set(k % 8, &NodeBounds::of(&lb));
            for _ in 0..50 {
                let p = Vec3::new(r.uniform(), r.uniform(), r.uniform()) * 10.0 - 5.0;
                let n =
                    Vec3::new(r.uniform() - 0.5, r.uniform() - 0.5, r.uniform() - 0.5).normalize();
                for physical in [true, false] {
                    let w = importance8(&lanes, p, n, physical).to_array();
                    let a = lb.importance(p, n, physical);
                    assert!(
                        (a - w[k % 8]).abs() <= 1e-4 * a.abs().max(1e-6),
                        "{a} vs {w:?}"
                    );
                    checked += usize::from(a > 0.0);
                    // The other lanes hold nothing.
                    assert!(w.iter().enumerate().all(|(i, &x)| i == k % 8 || x == 0.0));
                }
            }
        }
        assert!(checked > 1000, "{checked}");
    }

    /// A light of more triangles than clusters is cut into exactly [`MAX_CLUSTERS`] clusters
    /// that partition its triangles; a light of fewer has one cluster per triangle.
    #[test]
    fn the_cut_partitions_the_triangles() {
        for (n, want) in [(2000, MAX_CLUSTERS), (100, 100), (1, 1)] {
            let tree = LightTree::new(3, &random_tris(n, 17));
            assert_eq!(tree.clusters(), want);
            let mut seen = vec![false; n];
            for (j, &i) in tree.order.iter().enumerate() {
                assert!(!seen[i as usize]);
                seen[i as usize] = true;
                assert_eq!(tree.pos[i as usize], j as u32);
            }
            assert!(seen.iter().all(|&s| s));
            assert!(tree.starts.windows(2).all(|w| w[0] < w[1]));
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
