//! Closed meshes among a scene's triangles, for the exact integrator: seen from a point `p`, a
//! closed mesh's shadow on a light outside it is the union of the projections of the faces `p`
//! lies behind (its far side), so the other faces can be left out of the occluders.
//!
//! Why: a segment from `p` to a light point `y` outside the mesh that crosses the mesh leaves
//! it last through some face `G`, from inside to outside, so `G`'s outward side holds `y`. The
//! segment crosses `G`'s plane only there, and just before that it is inside, on the inner side
//! of `G`'s plane: so is `p`. Convexity is not needed; with it, the far faces' projections do
//! not even overlap (a ray leaves a convex mesh once), and the exact integrator then needs no
//! polygon boolean. What it does assume is an inside: a mesh that passes through itself inside
//! out (a region wound negatively) can lose part of its shadow; closed scans and modelled
//! solids do not.

use crate::geometry::Bounds3;
use crate::geometry::Triangle;
use glam::{DVec3, Vec3};
use std::collections::HashMap;

/// Scenes with more triangles get no shells: finding them costs a hash map of every edge,
/// which the scale targets' memory and load time cannot afford (a count, not a timing).
pub const SHELL_SCENE_LIMIT: usize = 1 << 16;

const NONE: u32 = u32::MAX;

/// One closed mesh.
#[derive(Clone, Debug)]
pub struct Shell {
    /// Its bounding box (a light outside it is outside the mesh).
    pub bounds: Bounds3,
    /// +1 where its triangles' normals point out, -1 where they point in.
    pub outward: f64,
}

/// The closed meshes of a scene's triangles (by BVH input index).
#[derive(Clone, Debug, Default)]
pub struct ClosedShells {
    of: Vec<u32>,
    shells: Vec<Shell>,
}

impl ClosedShells {
    /// Finds them among `tris`: connected components (by shared edges, vertices equal bit for
    /// bit) in which every directed edge has exactly one reverse twin and no duplicate, with a
    /// nonzero enclosed volume (whose sign tells the orientation).
    pub fn new(tris: &[Triangle]) -> ClosedShells {
        if tris.len() > SHELL_SCENE_LIMIT {
            return ClosedShells::default();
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
            if comp.len() < 4 {
                continue;
            }
            if comp.iter().any(|&t| bad[t as usize]) {
                continue;
            }
            let Some(outward) =
                orientation(&comp.iter().map(|&t| tris[t as usize]).collect::<Vec<_>>())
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
            return ClosedShells::default();
        }
        ClosedShells { of, shells }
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

/// +1 if `tris` (a closed mesh) enclose their volume with their normals out, -1 with them in,
/// `None` if they enclose none (e.g. a two-sided sheet).
fn orientation(tris: &[Triangle]) -> Option<f64> {
    let vol: f64 = tris
        .iter()
        .map(|t| {
            let [a, b, c] = t.v.map(|v| v.as_dvec3());
            a.dot(b.cross(c))
        })
        .sum();
    let pts = tris.iter().flat_map(|t| t.v.map(|v| v.as_dvec3()));
    let (lo, hi) = pts.fold(
        (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
        |(lo, hi), p| (lo.min(p), hi.max(p)),
    );
    let size = (hi - lo).max_element();
    // Also catches NaN.
    if vol.abs() <= 1e-9 * size * size * size || !vol.is_finite() {
        return None;
    }
    Some(vol.signum())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The 12 triangles of the box `[lo, hi]`, normals out (or in, `flip`).
    fn cube(lo: Vec3, hi: Vec3, flip: bool) -> Vec<Triangle> {
        crate::test_support::box_triangles(lo.as_dvec3(), hi.as_dvec3())
            .into_iter()
            .map(|t| {
                let [a, b, c] = t.map(|v| v.as_vec3());
                if flip {
                    Triangle::new(a, c, b)
                } else {
                    Triangle::new(a, b, c)
                }
            })
            .collect()
    }

    #[test]
    fn a_closed_box_is_a_shell_with_its_orientation_and_far_faces_kept() {
        for flip in [false, true] {
            let mut tris = cube(Vec3::ZERO, Vec3::ONE, flip);
            tris.push(Triangle::new(Vec3::X * 5.0, Vec3::Y * 5.0, Vec3::Z * 5.0));
            let shells = ClosedShells::new(&tris);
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
    fn open_inconsistent_or_flat_meshes_are_not_shells_and_non_convex_closed_ones_are() {
        // A box missing one triangle.
        let mut open = cube(Vec3::ZERO, Vec3::ONE, false);
        open.pop();
        assert!(ClosedShells::new(&open).is_empty());
        // One triangle turned over: its edges have no reverse twins.
        let mut turned = cube(Vec3::ZERO, Vec3::ONE, false);
        let t = turned[3];
        turned[3] = Triangle::new(t.v[0], t.v[2], t.v[1]);
        assert!(ClosedShells::new(&turned).is_empty());
        // A box with its top pushed in (a closed, non-convex mesh) is a shell.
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
                if (a.x - b.x).abs() + (a.z - b.z).abs() == 1.0 {
                    fan.push(Triangle::new(a, b, m));
                }
            }
        }
        assert_eq!(fan.len(), 4);
        dented = (0..12)
            .filter(|t| !top.contains(t))
            .map(|t| dented[t])
            .chain(fan)
            .collect();
        assert_eq!(ClosedShells::new(&dented).len(), 1);
        // A two-sided square (each triangle and its reverse) is closed but encloses nothing.
        let (a, b, c, d) = (Vec3::ZERO, Vec3::X, Vec3::new(1.0, 0.0, 1.0), Vec3::Z);
        let sheet = [
            Triangle::new(a, b, c),
            Triangle::new(a, c, d),
            Triangle::new(a, c, b),
            Triangle::new(a, d, c),
        ];
        assert!(ClosedShells::new(&sheet).is_empty());
    }
}
