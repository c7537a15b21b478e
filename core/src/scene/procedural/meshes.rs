//! Meshes built in code: boxes, UV spheres, a scanned-looking bunny, midpoint subdivision (the
//! same surface, four times the triangles) and a finely tessellated displaced sphere.

use super::polygonize::polygonize;
use crate::scene::TriangleMesh;
use glam::DVec3;
use std::collections::HashMap;

/// The 12 triangles of the box `[lo, hi]`, counter-clockwise seen from outside (normals out).
pub fn box_triangles(lo: DVec3, hi: DVec3) -> Vec<[DVec3; 3]> {
    let c = |i: usize| {
        DVec3::new(
            if i & 1 == 0 { lo.x } else { hi.x },
            if i & 2 == 0 { lo.y } else { hi.y },
            if i & 4 == 0 { lo.z } else { hi.z },
        )
    };
    let quads = [
        [0, 2, 3, 1],
        [4, 5, 7, 6],
        [0, 1, 5, 4],
        [2, 6, 7, 3],
        [0, 4, 6, 2],
        [1, 3, 7, 5],
    ];
    quads
        .iter()
        .flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]])
        .map(|t| t.map(c))
        .collect()
}

/// A closed UV sphere around the origin with shared vertices: a vertex at each pole and
/// `rings - 1` rings of `segments` vertices, the vertex in unit direction `d` at distance
/// `radius(d)` (called once per vertex, north pole first, ring by ring, south pole last).
/// Normals face outward.
pub fn uv_sphere(
    rings: usize,
    segments: usize,
    mut radius: impl FnMut(DVec3) -> f64,
) -> TriangleMesh {
    assert!(
        rings >= 2 && segments >= 3,
        "a sphere needs 2 rings and 3 segments"
    );
    let mut positions = vec![DVec3::Y * radius(DVec3::Y)];
    for i in 1..rings {
        let theta = std::f64::consts::PI * i as f64 / rings as f64;
        for j in 0..segments {
            let phi = std::f64::consts::TAU * j as f64 / segments as f64;
            let d = DVec3::new(
                theta.sin() * phi.cos(),
                theta.cos(),
                theta.sin() * phi.sin(),
            );
            positions.push(d * radius(d));
        }
    }
    positions.push(-DVec3::Y * radius(-DVec3::Y));
    let last = (positions.len() - 1) as u32;
    let ring = |i: usize, j: usize| (1 + (i - 1) * segments + (j % segments)) as u32;
    let mut indices = Vec::with_capacity(2 * rings * segments);
    for j in 0..segments {
        indices.push([0, ring(1, j + 1), ring(1, j)]);
        indices.push([last, ring(rings - 1, j), ring(rings - 1, j + 1)]);
    }
    for i in 1..rings - 1 {
        for j in 0..segments {
            indices.push([ring(i, j), ring(i, j + 1), ring(i + 1, j + 1)]);
            indices.push([ring(i, j), ring(i + 1, j + 1), ring(i + 1, j)]);
        }
    }
    TriangleMesh { positions, indices }
}

/// Smooth minimum of two distances (polynomial, blend width `k`).
fn smin(a: f64, b: f64, k: f64) -> f64 {
    let h = (k - (a - b).abs()).max(0.0) / k;
    a.min(b) - h * h * k * 0.25
}

/// Approximate signed distance to an ellipsoid with centre `c` and radii `r`.
fn ellipsoid(p: DVec3, c: DVec3, r: DVec3) -> f64 {
    (((p - c) / r).length() - 1.0) * r.min_element()
}

/// The bunny's field: blended ellipsoids (body, haunch, chest, head, snout, ears, paws,
/// tail), negative inside, with a fine bumpy "scan" texture. Metres; it sits on `y = 0`,
/// faces `+x`, and is about 0.38 m tall.
fn bunny_field(p: DVec3) -> f64 {
    let v = DVec3::new;
    let mut d = ellipsoid(p, v(-0.02, 0.12, 0.0), v(0.15, 0.115, 0.11));
    d = smin(
        d,
        ellipsoid(p, v(-0.08, 0.10, 0.0), v(0.11, 0.095, 0.12)),
        0.04,
    );
    d = smin(
        d,
        ellipsoid(p, v(0.08, 0.14, 0.0), v(0.08, 0.09, 0.075)),
        0.04,
    );
    d = smin(
        d,
        ellipsoid(p, v(0.13, 0.235, 0.0), v(0.075, 0.068, 0.062)),
        0.035,
    );
    d = smin(
        d,
        ellipsoid(p, v(0.195, 0.215, 0.0), v(0.04, 0.035, 0.035)),
        0.02,
    );
    for z in [-0.028, 0.028] {
        // Ears, leaning back.
        let q = p - v(0.095, 0.33, z);
        let (s, c) = (0.35f64.sin(), 0.35f64.cos());
        let q = v(q.x * c - q.y * s, q.x * s + q.y * c, q.z);
        d = smin(d, ellipsoid(q, DVec3::ZERO, v(0.022, 0.085, 0.016)), 0.02);
        // Front and hind paws.
        d = smin(
            d,
            ellipsoid(p, v(0.13, 0.025, z * 1.4), v(0.05, 0.026, 0.024)),
            0.02,
        );
        d = smin(
            d,
            ellipsoid(p, v(-0.1, 0.03, z * 2.6), v(0.08, 0.03, 0.035)),
            0.03,
        );
    }
    d = smin(
        d,
        ellipsoid(p, v(-0.175, 0.15, 0.0), v(0.035, 0.035, 0.035)),
        0.02,
    );
    let bumps = 0.0015 * ((p.x * 157.0).sin() * (p.y * 131.0).sin() * (p.z * 173.0).sin());
    d + bumps
}

/// A scanned-looking bunny: the zero set of [`bunny_field`] polygonized by marching
/// tetrahedra, about 3 900 irregular triangles (slivers and near-degenerate ones included, as
/// a scanner's are), closed, facing outward. A stand-in for the Stanford bunny (whose terms
/// forbid commercial use; README, Scene files).
pub fn bunny() -> TriangleMesh {
    let m = polygonize(
        DVec3::new(-0.25, -0.01, -0.14),
        DVec3::new(0.26, 0.42, 0.14),
        [18, 16, 11],
        bunny_field,
    );
    // Standing on y = 0 exactly: on a floor at 0 nothing pokes through it (which would make
    // the floor a possible occluder of everything).
    let low = m
        .positions
        .iter()
        .map(|p| p.y)
        .fold(f64::INFINITY, f64::min);
    m.mapped(|p| DVec3::new(p.x, p.y - low, p.z))
}

/// Midpoint subdivision, `levels` times: every triangle into four by its edge midpoints (shared
/// between neighbours, so a closed mesh stays closed). Flat: the surface does not change.
pub fn subdivide(mesh: &TriangleMesh, levels: u32) -> TriangleMesh {
    let mut m = mesh.clone();
    for _ in 0..levels {
        let mut mid: HashMap<(u32, u32), u32> = HashMap::with_capacity(m.indices.len() * 3 / 2);
        let mut positions = m.positions.clone();
        let mut indices = Vec::with_capacity(m.indices.len() * 4);
        for t in &m.indices {
            let mut half = |a: u32, b: u32| {
                let key = (a.min(b), a.max(b));
                *mid.entry(key).or_insert_with(|| {
                    let (pa, pb) = (m.positions[key.0 as usize], m.positions[key.1 as usize]);
                    positions.push((pa + pb) * 0.5);
                    (positions.len() - 1) as u32
                })
            };
            let [a, b, c] = *t;
            let (ab, bc, ca) = (half(a, b), half(b, c), half(c, a));
            indices.extend([[a, ab, ca], [ab, b, bc], [ca, bc, c], [ab, bc, ca]]);
        }
        m = TriangleMesh { positions, indices };
    }
    m
}

/// A finely tessellated, displaced sphere of radius about `radius`: a UV sphere of `rings` x
/// `2 rings` vertices whose radius varies by a few percent with smooth bumps, so that no two
/// neighbouring triangles are coplanar (about `4 rings^2` triangles).
pub fn displaced_sphere(rings: usize, radius: f64) -> TriangleMesh {
    uv_sphere(rings, 2 * rings, |d| {
        radius
            * (1.0
                + 0.04 * (7.0 * d.x).sin() * (5.0 * d.y).cos()
                + 0.025 * (11.0 * d.z + 3.0 * d.x).sin())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn closed(m: &TriangleMesh) -> bool {
        let mut edges = HashMap::new();
        for t in &m.indices {
            for k in 0..3 {
                *edges.entry((t[k], t[(k + 1) % 3])).or_insert(0) += 1;
            }
        }
        edges
            .iter()
            .all(|(&(a, b), &n)| n == 1 && edges.get(&(b, a)) == Some(&1))
    }

    fn volume(m: &TriangleMesh) -> f64 {
        m.triangles()
            .map(|t| t[0].dot(t[1].cross(t[2])) / 6.0)
            .sum()
    }

    #[test]
    fn uv_spheres_are_closed_and_face_outward() {
        let m = uv_sphere(6, 7, |d| 1.0 + 0.1 * d.x);
        assert_eq!(m.positions.len(), 2 + 5 * 7);
        assert_eq!(m.indices.len(), 2 * 7 * 5);
        assert!(closed(&m));
        for t in m.triangles() {
            let n = (t[1] - t[0]).cross(t[2] - t[0]);
            assert!(n.dot(t[0] + t[1] + t[2]) > 0.0);
        }
    }

    #[test]
    fn the_bunny_is_a_closed_bunny_sized_mesh() {
        let m = bunny();
        assert!(
            (3000..4500).contains(&m.indices.len()),
            "{} triangles",
            m.indices.len()
        );
        assert!(closed(&m));
        let lo = m.positions.iter().fold(DVec3::INFINITY, |a, p| a.min(*p));
        let hi = m
            .positions
            .iter()
            .fold(DVec3::NEG_INFINITY, |a, p| a.max(*p));
        assert!(lo.y == 0.0 && hi.y > 0.35 && hi.y < 0.43, "{lo} {hi}");
        assert!(volume(&m) > 0.005, "{}", volume(&m));
    }

    /// Subdivision keeps the surface: a closed mesh stays closed, the volume and the area
    /// are the same, and every new vertex lies on an old triangle.
    #[test]
    fn subdivision_keeps_the_surface() {
        let m = uv_sphere(5, 9, |d| 1.0 + 0.2 * d.y * d.y);
        let s = subdivide(&m, 2);
        assert_eq!(s.indices.len(), 16 * m.indices.len());
        assert!(closed(&s));
        assert!((volume(&s) - volume(&m)).abs() < 1e-12);
        let area = |m: &TriangleMesh| -> f64 {
            m.triangles()
                .map(|t| 0.5 * (t[1] - t[0]).cross(t[2] - t[0]).length())
                .sum()
        };
        assert!((area(&s) - area(&m)).abs() < 1e-12 * area(&m));
    }

    #[test]
    fn the_displaced_sphere_is_closed_and_bumpy() {
        let m = displaced_sphere(40, 0.5);
        assert_eq!(m.indices.len(), 2 * 80 * 39);
        assert!(closed(&m));
        let r: Vec<f64> = m.positions.iter().map(|p| p.length()).collect();
        let (lo, hi) = r
            .iter()
            .fold((f64::INFINITY, 0.0f64), |(a, b), x| (a.min(*x), b.max(*x)));
        assert!(lo < 0.48 && hi > 0.52, "{lo} {hi}");
    }
}
