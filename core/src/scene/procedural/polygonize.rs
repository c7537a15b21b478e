//! Marching tetrahedra: a closed triangle mesh of the zero set of a field sampled on a grid.
//! Each grid cube is cut into six tetrahedra around its main diagonal (so neighbouring cubes
//! cut their shared faces the same way and the surface has no cracks); a tetrahedron the
//! surface crosses gives one or two triangles with vertices on its edges, shared between the
//! cells that share an edge. The triangles are as irregular as a scanner's: slivers, fans,
//! near-degenerate ones.

use crate::scene::TriangleMesh;
use glam::DVec3;
use std::collections::HashMap;

/// The six tetrahedra of a cube around its diagonal from corner 0 to corner 7 (corner `k` has
/// offsets `(k & 1, k >> 1 & 1, k >> 2 & 1)`).
const TETS: [[usize; 4]; 6] = [
    [0, 1, 3, 7],
    [0, 3, 2, 7],
    [0, 2, 6, 7],
    [0, 6, 4, 7],
    [0, 4, 5, 7],
    [0, 5, 1, 7],
];

/// The mesh of `{ p : field(p) = 0 }` inside the box `[lo, hi]`, sampled on `n` cells per
/// axis; `field` is negative inside. The surface must not touch the box. Triangles face
/// outward (from the inside corners of their tetrahedron to its outside ones).
pub fn polygonize(
    lo: DVec3,
    hi: DVec3,
    n: [usize; 3],
    field: impl Fn(DVec3) -> f64,
) -> TriangleMesh {
    let step = (hi - lo) / DVec3::new(n[0] as f64, n[1] as f64, n[2] as f64);
    let (nx, ny) = (n[0] + 1, n[1] + 1);
    let id = |i: usize, j: usize, k: usize| (k * ny + j) * nx + i;
    let at = |g: usize| {
        let (i, j, k) = (g % nx, g / nx % ny, g / (nx * ny));
        lo + step * DVec3::new(i as f64, j as f64, k as f64)
    };
    let values: Vec<f64> = (0..nx * ny * (n[2] + 1)).map(|g| field(at(g))).collect();
    let mut mesh = TriangleMesh::default();
    // One vertex per crossed grid edge (keyed by its two grid points, smaller first).
    let mut on_edge: HashMap<(usize, usize), u32> = HashMap::new();
    let mut vertex = |a: usize, b: usize, mesh: &mut TriangleMesh| -> u32 {
        let key = if a < b { (a, b) } else { (b, a) };
        *on_edge.entry(key).or_insert_with(|| {
            let (fa, fb) = (values[key.0], values[key.1]);
            let t = fa / (fa - fb);
            mesh.positions.push(at(key.0).lerp(at(key.1), t));
            (mesh.positions.len() - 1) as u32
        })
    };
    for k in 0..n[2] {
        for j in 0..n[1] {
            for i in 0..n[0] {
                let corner = |c: usize| id(i + (c & 1), j + (c >> 1 & 1), k + (c >> 2 & 1));
                for tet in TETS {
                    let g = tet.map(corner);
                    let inside: Vec<usize> = (0..4).filter(|&q| values[g[q]] < 0.0).collect();
                    let outside: Vec<usize> = (0..4).filter(|&q| values[g[q]] >= 0.0).collect();
                    let mut tris: Vec<[u32; 3]> = Vec::new();
                    match inside.len() {
                        1 | 3 => {
                            // One corner apart: a triangle across its three edges.
                            let (lone, rest) = if inside.len() == 1 {
                                (inside[0], &outside[..])
                            } else {
                                (outside[0], &inside[..])
                            };
                            let v = [0, 1, 2].map(|e| vertex(g[lone], g[rest[e]], &mut mesh));
                            tris.push(v);
                        }
                        2 => {
                            // Two and two: a quadrilateral across four edges.
                            let (a, b) = (inside[0], inside[1]);
                            let (c, d) = (outside[0], outside[1]);
                            let ac = vertex(g[a], g[c], &mut mesh);
                            let ad = vertex(g[a], g[d], &mut mesh);
                            let bc = vertex(g[b], g[c], &mut mesh);
                            let bd = vertex(g[b], g[d], &mut mesh);
                            tris.push([ac, ad, bd]);
                            tris.push([ac, bd, bc]);
                        }
                        _ => {}
                    }
                    // Face outward: from the tetrahedron's inside corners to its outside ones.
                    let mean = |qs: &[usize]| {
                        qs.iter().map(|&q| at(g[q])).sum::<DVec3>() / qs.len().max(1) as f64
                    };
                    let out_dir = mean(&outside) - mean(&inside);
                    for mut t in tris {
                        let p = t.map(|v| mesh.positions[v as usize]);
                        if (p[1] - p[0]).cross(p[2] - p[0]).dot(out_dir) < 0.0 {
                            t.swap(1, 2);
                        }
                        mesh.indices.push(t);
                    }
                }
            }
        }
    }
    mesh
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A sphere comes out closed (every edge in exactly two triangles, in opposite
    /// directions), facing outward, with its vertices on the sphere and its volume close to
    /// the sphere's.
    #[test]
    fn a_sphere_polygonizes_closed_and_outward() {
        let r = 0.8;
        let m = polygonize(DVec3::splat(-1.0), DVec3::splat(1.0), [14, 15, 16], |p| {
            p.length() - r
        });
        assert!(m.indices.len() > 500, "{}", m.indices.len());
        let mut edges = HashMap::new();
        for t in &m.indices {
            for e in 0..3 {
                *edges.entry((t[e], t[(e + 1) % 3])).or_insert(0) += 1;
            }
        }
        for (&(a, b), &c) in &edges {
            assert_eq!(c, 1, "edge {a}-{b} used twice the same way");
            assert_eq!(edges.get(&(b, a)), Some(&1), "edge {a}-{b} is a border");
        }
        for p in &m.positions {
            assert!((p.length() - r).abs() < 0.05, "{p}");
        }
        // Divergence theorem: the volume is the sum of the signed tetrahedra to the origin.
        let vol: f64 = m
            .triangles()
            .map(|t| t[0].dot(t[1].cross(t[2])) / 6.0)
            .sum();
        let sphere = 4.0 / 3.0 * std::f64::consts::PI * r * r * r;
        assert!((vol - sphere).abs() < 0.05 * sphere, "{vol} vs {sphere}");
    }
}
