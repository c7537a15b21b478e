//! Closed convex meshes among a scene's triangles, for the exact integrator: seen from a point,
//! such a mesh's shadow is the union of the projections of the faces the point lies behind (its
//! far side), and those projections do not overlap, so the other faces can be left out and the
//! visible region needs no polygon boolean.
//!
//! Why: a segment from `p` to a light point `y` outside a convex mesh that it crosses leaves the
//! mesh last through a face whose outward side holds `y`; the segment before that crossing is
//! inside, so `p` is behind that face's plane. From `p` every ray leaves a convex mesh at most
//! once, so the far faces' projections are disjoint.

use crate::geometry::Bounds3;
use crate::geometry::Triangle;
use glam::{DVec3, Vec3};
use std::collections::HashMap;

/// Scenes with more triangles get no shells: finding them costs a hash map of every edge,
/// which the scale targets' memory and load time cannot afford (a count, not a timing).
pub const SHELL_SCENE_LIMIT: usize = 1 << 16;

/// Meshes with more triangles are not tested for convexity (the test is faces × vertices).
pub const SHELL_TRIANGLE_LIMIT: usize = 1024;

const NONE: u32 = u32::MAX;

/// One closed convex mesh.
#[derive(Clone, Debug)]
pub struct Shell {
    /// Its bounding box (a light outside it is outside the mesh).
    pub bounds: Bounds3,
    /// +1 where its triangles' normals point out, -1 where they point in.
    pub outward: f64,
}

/// The closed convex meshes of a scene's triangles (by BVH input index).
#[derive(Clone, Debug, Default)]
pub struct ConvexShells {
    of: Vec<u32>,
    shells: Vec<Shell>,
}

impl ConvexShells {
    /// Finds them among `tris`: connected components (by shared edges, vertices equal bit for
    /// bit) in which every directed edge has exactly one reverse twin and no duplicate, with a
    /// nonzero enclosed volume, and every vertex on or behind every face's plane.
    pub fn new(tris: &[Triangle]) -> ConvexShells {
        if tris.len() > SHELL_SCENE_LIMIT {
            return ConvexShells::default();
        }
        let key = |v: Vec3| v.to_array().map(f32::to_bits);
        let mut edges: HashMap<([u32; 3], [u32; 3]), u32> = HashMap::with_capacity(3 * tris.len());
        let mut bad = vec![false; tris.len()];
        for (t, tri) in tris.iter().enumerate() {
            for k in 0..3 {
                let e = (key(tri.v[k]), key(tri.v[(k + 1) % 3]));
                if edges.insert(e, t as u32).is_some() {
                    bad[t] = true;
                }
            }
        }
        let mut parent: Vec<u32> = (0..tris.len() as u32).collect();
        fn root(parent: &mut [u32], mut i: u32) -> u32 {
            while parent[i as usize] != i {
                parent[i as usize] = parent[parent[i as usize] as usize];
                i = parent[i as usize];
            }
            i
        }
        for (t, tri) in tris.iter().enumerate() {
            for k in 0..3 {
                let twin = (key(tri.v[(k + 1) % 3]), key(tri.v[k]));
                match edges.get(&twin) {
                    Some(&u) => {
                        let (a, b) = (root(&mut parent, t as u32), root(&mut parent, u));
                        parent[a as usize] = b;
                    }
                    None => bad[t] = true,
                }
            }
        }
        let mut members: HashMap<u32, Vec<u32>> = HashMap::new();
        for t in 0..tris.len() as u32 {
            let r = root(&mut parent, t);
            members.entry(r).or_default().push(t);
        }
        let mut of = vec![NONE; tris.len()];
        let mut shells = Vec::new();
        let mut comps: Vec<Vec<u32>> = members.into_values().collect();
        comps.sort_by_key(|c| c[0]);
        for comp in comps {
            if comp.len() < 4 || comp.len() > SHELL_TRIANGLE_LIMIT {
                continue;
            }
            if comp.iter().any(|&t| bad[t as usize]) {
                continue;
            }
            let Some(outward) =
                convex_orientation(&comp.iter().map(|&t| tris[t as usize]).collect::<Vec<_>>())
            else {
                continue;
            };
            let bounds = Bounds3::of_points(comp.iter().flat_map(|&t| tris[t as usize].v));
            for &t in &comp {
                of[t as usize] = shells.len() as u32;
            }
            shells.push(Shell { bounds, outward });
        }
        if shells.is_empty() {
            return ConvexShells::default();
        }
        ConvexShells { of, shells }
    }

    /// How many shells were found.
    pub fn len(&self) -> usize {
        self.shells.len()
    }

    /// Whether none were found.
    pub fn is_empty(&self) -> bool {
        self.shells.is_empty()
    }

    /// The shell triangle `t` belongs to.
    pub fn shell_of(&self, t: u32) -> Option<&Shell> {
        let s = *self.of.get(t as usize)?;
        self.shells.get(s as usize)
    }

    /// Whether triangle `t` (`tri`) can be left out of the occluders of a light inside
    /// `light_bounds`, seen from `p`: it belongs to a shell the light is outside of, and `p` is
    /// strictly in front of it (a near face; the far faces cast the same shadow).
    pub fn redundant(&self, t: u32, tri: &Triangle, p: DVec3, light_bounds: &Bounds3) -> bool {
        let Some(s) = self.shell_of(t) else {
            return false;
        };
        if s.bounds.overlaps(light_bounds) {
            return false;
        }
        let v0 = tri.v[0].as_dvec3();
        let n = (tri.v[1].as_dvec3() - v0).cross(tri.v[2].as_dvec3() - v0);
        s.outward * n.dot(p - v0) > 0.0
    }
}

/// +1 if `tris` (a closed mesh) bound a convex solid with their normals out, -1 with them in,
/// `None` if not convex or of no volume.
fn convex_orientation(tris: &[Triangle]) -> Option<f64> {
    let vol: f64 = tris
        .iter()
        .map(|t| {
            let [a, b, c] = t.v.map(|v| v.as_dvec3());
            a.dot(b.cross(c))
        })
        .sum();
    let pts: Vec<DVec3> = tris
        .iter()
        .flat_map(|t| t.v.map(|v| v.as_dvec3()))
        .collect();
    let (lo, hi) = pts.iter().fold(
        (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
        |(lo, hi), p| (lo.min(*p), hi.max(*p)),
    );
    let size = (hi - lo).max_element();
    // Also catches NaN.
    if vol.abs() <= 1e-9 * size * size * size || !vol.is_finite() {
        return None;
    }
    let s = vol.signum();
    // Every vertex on or behind every face (outward normals), to rounding.
    for t in tris {
        let v0 = t.v[0].as_dvec3();
        let n = (t.v[1].as_dvec3() - v0).cross(t.v[2].as_dvec3() - v0);
        let len = n.length();
        if len == 0.0 {
            return None;
        }
        let n = n * (s / len);
        if pts.iter().any(|p| n.dot(*p - v0) > 1e-6 * size) {
            return None;
        }
    }
    Some(s)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The 12 triangles of the box `[lo, hi]`, normals out (or in, `flip`).
    fn cube(lo: Vec3, hi: Vec3, flip: bool) -> Vec<Triangle> {
        let c = |i: usize| {
            Vec3::new(
                if i & 1 == 0 { lo.x } else { hi.x },
                if i & 2 == 0 { lo.y } else { hi.y },
                if i & 4 == 0 { lo.z } else { hi.z },
            )
        };
        // Quads counter-clockwise seen from outside.
        let quads = [
            [0, 2, 3, 1],
            [4, 5, 7, 6],
            [0, 1, 5, 4],
            [2, 6, 7, 3],
            [0, 4, 6, 2],
            [1, 3, 7, 5],
        ];
        let mut out = Vec::new();
        for q in quads {
            for [a, b, d] in [[q[0], q[1], q[2]], [q[0], q[2], q[3]]] {
                out.push(if flip {
                    Triangle::new(c(a), c(d), c(b))
                } else {
                    Triangle::new(c(a), c(b), c(d))
                });
            }
        }
        out
    }

    #[test]
    fn a_closed_box_is_a_shell_with_its_orientation_and_far_faces_kept() {
        for flip in [false, true] {
            let mut tris = cube(Vec3::ZERO, Vec3::ONE, flip);
            tris.push(Triangle::new(Vec3::X * 5.0, Vec3::Y * 5.0, Vec3::Z * 5.0));
            let shells = ConvexShells::new(&tris);
            assert_eq!(shells.len(), 1);
            assert_eq!(
                shells.shell_of(0).map(|s| s.outward),
                Some(if flip { -1.0 } else { 1.0 })
            );
            assert!(shells.shell_of(12).is_none());
            // Seen from above, with a light far above: only the top's two triangles are near.
            let light = Bounds3::of_points([Vec3::new(0.0, 9.0, 0.0), Vec3::new(1.0, 9.0, 1.0)]);
            let p = DVec3::new(0.5, 3.0, 0.5);
            let near: Vec<usize> = (0..12)
                .filter(|&t| shells.redundant(t as u32, &tris[t], p, &light))
                .collect();
            assert_eq!(near.len(), 2, "{near:?}");
            assert!(near.iter().all(|&t| tris[t].v.iter().all(|v| v.y == 1.0)));
            // A light overlapping the box's bounds: nothing is left out.
            let inside = Bounds3::of_points([Vec3::splat(0.5), Vec3::splat(2.0)]);
            assert!((0..12).all(|t| !shells.redundant(t as u32, &tris[t], p, &inside)));
        }
    }

    #[test]
    fn open_non_convex_or_inconsistent_meshes_are_not_shells() {
        // A box missing one triangle.
        let mut open = cube(Vec3::ZERO, Vec3::ONE, false);
        open.pop();
        assert!(ConvexShells::new(&open).is_empty());
        // One triangle turned over: its edges have no reverse twins.
        let mut turned = cube(Vec3::ZERO, Vec3::ONE, false);
        let t = turned[3];
        turned[3] = Triangle::new(t.v[0], t.v[2], t.v[1]);
        assert!(ConvexShells::new(&turned).is_empty());
        // A box with its top pushed in (a closed, non-convex mesh): the top's centre vertex.
        let mut dented = cube(Vec3::ZERO, Vec3::ONE, false);
        let top: Vec<usize> = (0..12)
            .filter(|&t| dented[t].v.iter().all(|v| v.y == 1.0))
            .collect();
        let m = Vec3::new(0.5, 0.6, 0.5);
        let mut fan = Vec::new();
        for &t in &top {
            let v = dented[t].v;
            for k in 0..3 {
                let (a, b) = (v[k], v[(k + 1) % 3]);
                // The quad's outline edges only (not its diagonal).
                if (a.x == b.x || a.z == b.z) && (a.x - b.x).abs() + (a.z - b.z).abs() == 1.0 {
                    fan.push(Triangle::new(a, b, m));
                }
            }
        }
        let mut rest: Vec<Triangle> = (0..12)
            .filter(|t| !top.contains(t))
            .map(|t| dented[t])
            .collect();
        assert_eq!(fan.len(), 4);
        rest.extend(fan);
        dented = rest;
        assert!(ConvexShells::new(&dented).is_empty());
        // The same with the centre raised is convex.
        let raised: Vec<Triangle> = dented
            .iter()
            .map(|t| {
                Triangle::new(
                    t.v[0],
                    t.v[1],
                    if t.v[2] == m {
                        Vec3::new(0.5, 1.4, 0.5)
                    } else {
                        t.v[2]
                    },
                )
            })
            .collect();
        assert_eq!(ConvexShells::new(&raised).len(), 1);
    }
}
