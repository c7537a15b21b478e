//! The silhouette of a convex emitter seen from a point: where a light of many curved triangles
//! is seen unblocked, Lambert's formula over its silhouette is its closed form.
//!
//! From a point `p`, the triangles of a light that bound a convex region and face out of it
//! ([`crate::lights::convex_outward`]) and face `p` are the ones `p` sees, none hiding another.
//! Lambert's formula is a sum over the boundary edges of the region they cover (an edge shared
//! by two of them appears twice, opposite ways, and cancels), so the light's irradiance is one
//! term per silhouette edge: an edge between a triangle facing `p` and one facing away, or an
//! open edge of one facing `p`. For any set of triangles of a mesh whose every edge joins two
//! oppositely wound triangles (or is open), the boundary is the edges with exactly one triangle
//! in the set, so the sum stays consistent whatever rounding decides for triangles seen edge-on
//! (they cover no solid angle).
//!
//! Seen from outside, a convex region covers a convex cap of the sphere of directions: clipped
//! to the receiver's horizon, its boundary leaves the upper half once and comes back once, and
//! one edge along the horizon (the shorter arc, as the cap lies in a hemisphere) closes it. Any
//! other count of crossings (rounding at a grazing edge, a light that is not convex) makes the
//! query decline, and the caller samples the light instead.
//!
//! The edges sit in a BVH whose nodes bound their triangles' positions (a sphere) and normals
//! (a cone): a node whose triangles all face `p`, or all face away, by a margin rounding cannot
//! cross, holds no silhouette edge and is not opened. A ball of `n` triangles shows `O(√n)`
//! silhouette edges, and the search opens `O(√n)` nodes.
//!
//! The silhouette is a function of the point alone, never derived from a neighbouring point's:
//! one tracked from a neighbour can miss a triangle seen edge-on (rounding decides its facing),
//! and images would then depend on the order threads meet points in.

use crate::geometry::Triangle;
use glam::{DVec3, Vec3};
use std::collections::HashMap;

/// Marks an open edge's missing second triangle.
const OPEN: u32 = u32::MAX;
/// Edges per BVH leaf.
const LEAF_EDGES: usize = 8;
/// Depth of the traversal stack: a median split of `2^32` edges is 30 levels deep.
const STACK: usize = 64;

/// A mesh edge: its vertices in the winding of its first triangle, and its two triangles.
#[derive(Clone, Copy, Debug)]
struct Edge {
    v: [u32; 2],
    /// The second is [`OPEN`] for an edge of one triangle.
    f: [u32; 2],
}

/// A node of the edge BVH: bounds of the triangles of its edges, and either a leaf's edges or
/// its children (the left one next in the array).
#[derive(Clone, Copy, Debug)]
struct Node {
    centre: Vec3,
    radius: f32,
    /// The normal cone: every triangle's normal within the angle `acos(cos_a)` of `axis`
    /// (`cos_a = -1`: no bound).
    axis: Vec3,
    cos_a: f32,
    sin_a: f32,
    /// Whether an open edge lies below (then triangles that all face `p` can still have
    /// silhouette edges).
    open: bool,
    /// A leaf: its edges `first..first + count`; an inner node (`count == 0`): its right child.
    first: u32,
    count: u32,
}

/// How a node's triangles face a point.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Facing {
    Front,
    Back,
    Mixed,
}

/// A convex emitter's edges, for its silhouette from any point (see the module docs).
#[derive(Clone, Debug)]
pub struct Silhouette {
    verts: Vec<Vec3>,
    /// Per triangle: unit normal and first vertex (facing `p`: `n . (p - v0) > 0`, as the
    /// samplers decide it).
    faces: Vec<(Vec3, Vec3)>,
    edges: Vec<Edge>,
    nodes: Vec<Node>,
}

impl Silhouette {
    /// The edge structure of a light's triangles, which the caller knows bound a convex region
    /// and face out of it; `None` unless every edge joins at most two triangles, wound
    /// oppositely, and no triangle is degenerate.
    pub fn new(tris: &[Triangle]) -> Option<Silhouette> {
        if tris.is_empty() || tris.len() >= OPEN as usize / 2 {
            return None;
        }
        let mut index: HashMap<[u32; 3], u32> = HashMap::with_capacity(tris.len());
        let mut verts = Vec::with_capacity(tris.len() / 2 + 2);
        let mut faces = Vec::with_capacity(tris.len());
        let mut corners = Vec::with_capacity(tris.len());
        for t in tris {
            // A degenerate triangle (no normal, no area, or NaN) has no facing.
            let (n2, area) = (t.n.length_squared(), t.area());
            if n2.is_nan() || n2 <= 0.5 || area.is_nan() || area <= 0.0 {
                return None;
            }
            let c = t.v.map(|v| {
                *index
                    .entry(v.to_array().map(f32::to_bits))
                    .or_insert_with(|| {
                        verts.push(v);
                        (verts.len() - 1) as u32
                    })
            });
            if c[0] == c[1] || c[1] == c[2] || c[2] == c[0] {
                return None;
            }
            faces.push((t.n, t.v[0]));
            corners.push(c);
        }
        let mut edge_of: HashMap<(u32, u32), u32> = HashMap::with_capacity(tris.len() * 3 / 2);
        let mut edges: Vec<Edge> = Vec::with_capacity(tris.len() * 3 / 2);
        for (f, c) in corners.iter().enumerate() {
            for k in 0..3 {
                let (a, b) = (c[k], c[(k + 1) % 3]);
                match edge_of.entry((a.min(b), a.max(b))) {
                    std::collections::hash_map::Entry::Vacant(e) => {
                        e.insert(edges.len() as u32);
                        edges.push(Edge {
                            v: [a, b],
                            f: [f as u32, OPEN],
                        });
                    }
                    std::collections::hash_map::Entry::Occupied(e) => {
                        let edge = &mut edges[*e.get() as usize];
                        // The second triangle must run the other way, and be the last one.
                        if edge.f[1] != OPEN || edge.v != [b, a] {
                            return None;
                        }
                        edge.f[1] = f as u32;
                    }
                }
            }
        }
        let mut s = Silhouette {
            verts,
            faces,
            edges: Vec::with_capacity(edges.len()),
            nodes: Vec::with_capacity(2 * edges.len().div_ceil(LEAF_EDGES)),
        };
        let mut order: Vec<u32> = (0..edges.len() as u32).collect();
        let mid: Vec<Vec3> = edges
            .iter()
            .map(|e| 0.5 * (s.verts[e.v[0] as usize] + s.verts[e.v[1] as usize]))
            .collect();
        s.build(&edges, &mid, &mut order, &corners);
        Some(s)
    }

    /// Appends the node over edges `order` and, below it, its subtree.
    fn build(&mut self, edges: &[Edge], mid: &[Vec3], order: &mut [u32], corners: &[[u32; 3]]) {
        let at = self.nodes.len();
        let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
        let mut nsum = DVec3::ZERO;
        let mut open = false;
        let tris_of = |e: &Edge| e.f.into_iter().filter(|&f| f != OPEN);
        for &i in order.iter() {
            let e = &edges[i as usize];
            open |= e.f[1] == OPEN;
            for f in tris_of(e) {
                for &v in &corners[f as usize] {
                    lo = lo.min(self.verts[v as usize]);
                    hi = hi.max(self.verts[v as usize]);
                }
                nsum += self.faces[f as usize].0.as_dvec3();
            }
        }
        let centre = 0.5 * (lo + hi);
        // Half the diagonal, widened by a few roundings of the centre.
        let radius = 0.5 * (hi - lo).length() * (1.0 + 1e-5) + 1e-6 * centre.abs().max_element();
        let axis = nsum.normalize_or_zero();
        let mut cos_a = 1.0f64;
        for &i in order.iter() {
            for f in tris_of(&edges[i as usize]) {
                cos_a = cos_a.min(axis.dot(self.faces[f as usize].0.as_dvec3()));
            }
        }
        // Widened by the normals' roundings; no cone where it would not be narrower than a
        // half-space.
        let cos_a = if axis == DVec3::ZERO {
            -1.0
        } else {
            (cos_a - 1e-5).max(-1.0)
        };
        self.nodes.push(Node {
            centre,
            radius,
            axis: axis.as_vec3(),
            cos_a: cos_a as f32,
            sin_a: (1.0 - cos_a * cos_a).max(0.0).sqrt() as f32,
            open,
            first: self.edges.len() as u32,
            count: 0,
        });
        if order.len() <= LEAF_EDGES {
            self.nodes[at].count = order.len() as u32;
            self.edges.extend(order.iter().map(|&i| edges[i as usize]));
            return;
        }
        let (clo, chi) = order.iter().fold(
            (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
            |(l, h), &i| (l.min(mid[i as usize]), h.max(mid[i as usize])),
        );
        let ext = chi - clo;
        let axis = if ext.x >= ext.y && ext.x >= ext.z {
            0
        } else if ext.y >= ext.z {
            1
        } else {
            2
        };
        let half = order.len() / 2;
        order.select_nth_unstable_by(half, |&a, &b| {
            mid[a as usize][axis].total_cmp(&mid[b as usize][axis])
        });
        let (left, right) = order.split_at_mut(half);
        self.build(edges, mid, left, corners);
        self.nodes[at].first = self.nodes.len() as u32;
        self.build(edges, mid, right, corners);
    }

    /// How the triangles under `node` face `p`.
    #[inline]
    fn facing(node: &Node, p: Vec3) -> Facing {
        let w = p - node.centre;
        let d = w.length();
        if node.cos_a <= -1.0 || d <= node.radius {
            return Facing::Mixed;
        }
        // The angle `t` between the cone's axis and `w`: every normal is within `a` of the
        // axis, so its angle to `w` lies in [max(0, t - a), min(pi, t + a)]; a triangle's
        // facing `n . (p - x)` with `x` within `radius` of the centre then lies in
        // [d cos(min(pi, t + a)) - radius, d cos(max(0, t - a)) + radius].
        let cos_t = (node.axis.dot(w) / d).clamp(-1.0, 1.0);
        let sin_t = (1.0 - cos_t * cos_t).max(0.0).sqrt();
        let (ca, sa) = (node.cos_a, node.sin_a);
        let min_cos = if sin_t * ca + cos_t * sa < 0.0 {
            -1.0 // t + a beyond pi
        } else {
            cos_t * ca - sin_t * sa
        };
        let max_cos = if cos_t >= ca {
            1.0 // t within a
        } else {
            cos_t * ca + sin_t * sa
        };
        // A margin no rounding of `n . (p - v0)` reaches.
        let eps = 1e-5 * (d + node.radius + p.abs().max_element());
        if d * min_cos - node.radius > eps {
            Facing::Front
        } else if d * max_cos + node.radius < -eps {
            Facing::Back
        } else {
            Facing::Mixed
        }
    }

    /// Whether triangle `f` faces `p`.
    #[inline]
    fn faces_point(&self, f: u32, p: Vec3) -> bool {
        if f == OPEN {
            return false;
        }
        let (n, v0) = self.faces[f as usize];
        n.dot(p - v0) > 0.0
    }

    /// Whether edge `e` is a silhouette edge from `p`.
    #[inline]
    fn on_silhouette(&self, e: u32, p: Vec3) -> bool {
        let e = &self.edges[e as usize];
        self.faces_point(e.f[0], p) != self.faces_point(e.f[1], p)
    }

    /// The silhouette edges from `p` into `out` (cleared first), as indices, by the BVH.
    fn search(&self, p: Vec3, out: &mut Vec<u32>) {
        out.clear();
        let mut stack = [0u32; STACK];
        let mut top = 1;
        while top > 0 {
            top -= 1;
            let at = stack[top];
            let node = &self.nodes[at as usize];
            match Self::facing(node, p) {
                Facing::Back => continue,
                Facing::Front if !node.open => continue,
                _ => {}
            }
            if node.count > 0 {
                for e in node.first..node.first + node.count {
                    if self.on_silhouette(e, p) {
                        out.push(e);
                    }
                }
            } else {
                stack[top] = node.first;
                stack[top + 1] = at + 1;
                top += 2;
            }
        }
    }

    /// Silhouette edge `e` from `p` as its two vertex indices in the winding of the triangle
    /// that faces `p`.
    #[inline]
    fn oriented(&self, e: u32, p: Vec3) -> [u32; 2] {
        let e = &self.edges[e as usize];
        if self.faces_point(e.f[0], p) {
            e.v
        } else {
            [e.v[1], e.v[0]]
        }
    }

    /// The silhouette edges from `p` into `out` (cleared first), each as its two vertex
    /// indices in the winding of the triangle that faces `p`, in the BVH's order; `ids` is
    /// scratch.
    fn edges_from(&self, p: Vec3, ids: &mut Vec<u32>, out: &mut Vec<[u32; 2]>) {
        self.search(p, ids);
        out.clear();
        out.extend(ids.iter().map(|&e| self.oriented(e, p)));
    }

    /// Every silhouette edge from `p`, oriented, by testing every edge (the reference for
    /// tests).
    #[cfg(test)]
    fn edges_from_naive(&self, p: Vec3) -> Vec<[u32; 2]> {
        (0..self.edges.len() as u32)
            .filter(|&e| self.on_silhouette(e, p))
            .map(|e| self.oriented(e, p))
            .collect()
    }

    /// Whether every edge joins two triangles (the light bounds a closed region).
    pub fn closed(&self) -> bool {
        self.edges.iter().all(|e| e.f[1] != OPEN)
    }

    /// Bytes held on the heap.
    pub fn heap_bytes(&self) -> usize {
        self.verts.capacity() * std::mem::size_of::<Vec3>()
            + self.faces.capacity() * std::mem::size_of::<(Vec3, Vec3)>()
            + self.edges.capacity() * std::mem::size_of::<Edge>()
            + self.nodes.capacity() * std::mem::size_of::<Node>()
    }

    /// The silhouette from `p` clipped to the upper half-space of `n` and closed along the
    /// horizon, as edges (start relative to `p`, edge vector; in `f64`) into `out`, ready for
    /// [`crate::radiometry::lambert_edges`]; `false` when the clipped boundary does not cross
    /// the horizon exactly zero or two times (then `out` is meaningless). `pairs` receives the
    /// oriented silhouette edges; `ids` is scratch.
    pub fn horizon_edges(
        &self,
        p: Vec3,
        n: Vec3,
        ids: &mut Vec<u32>,
        pairs: &mut Vec<[u32; 2]>,
        out: &mut Vec<[DVec3; 2]>,
    ) -> bool {
        self.edges_from(p, ids, pairs);
        let (p, n) = (p.as_dvec3(), n.as_dvec3());
        out.clear();
        let (mut exit, mut entry) = (None, None);
        let mut crossings = 0;
        for &[a, b] in pairs.iter() {
            // The edge vector from the two relative vertices (not from the vertices), so
            // that consecutive edges meet exactly: a chain whose ends miss each other by a
            // rounding adds an error per vertex.
            let ra = self.verts[a as usize].as_dvec3() - p;
            let rb = self.verts[b as usize].as_dvec3() - p;
            let e = rb - ra;
            let (ha, hb) = (n.dot(ra), n.dot(rb));
            match (ha >= 0.0, hb >= 0.0) {
                (true, true) => out.push([ra, e]),
                (false, false) => {}
                (true, false) => {
                    let c = ra + e * (ha / (ha - hb));
                    out.push([ra, c - ra]);
                    exit = Some(c);
                    crossings += 1;
                }
                (false, true) => {
                    let c = ra + e * (ha / (ha - hb));
                    out.push([c, rb - c]);
                    entry = Some(c);
                    crossings += 1;
                }
            }
        }
        match (crossings, exit, entry) {
            (0, _, _) => true,
            (2, Some(x), Some(y)) => {
                out.push([x, y - x]);
                true
            }
            _ => false,
        }
    }
}

#[cfg(test)]
mod tests;
