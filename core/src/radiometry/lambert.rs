//! Irradiance from polygons in closed form: Lambert's formula (Baum, Rushmeier & Winget 1989;
//! Arvo 1995), in `f64` and, for the renderer's lit points, in `f32` vector lanes.

use super::atan2::atan2_upper;
use super::clip::clip_to_half_space;
use crate::geometry::Triangle;
use crate::lights::MAX_POLYGON;
use glam::{DVec3, Vec3};

/// Irradiance at `p` (unit normal `n`) from a unit-radiance triangle, occlusion ignored, by
/// Lambert's polygon formula after clipping the triangle to the upper half-space of `n`
/// (Baum, Rushmeier & Winget 1989; Arvo 1995). Evaluated in f64.
pub fn unoccluded_irradiance(p: Vec3, n: Vec3, light: &Triangle) -> f64 {
    let p = p.as_dvec3();
    let n = n.as_dvec3();
    let poly = clip_to_half_space(&light.v.map(|v| v.as_dvec3() - p), n);
    lambert(&poly, n)
}

/// [`unoccluded_irradiance`] in f32, for the renderer's hot path (relative error ~1e-6).
#[inline]
pub fn unoccluded_irradiance_f32(p: Vec3, n: Vec3, light: &Triangle) -> f32 {
    let r = light.v.map(|v| v - p);
    let h = r.map(|v| n.dot(v));
    if h.iter().all(|&x| x >= 0.0) {
        return lambert_f32(&r, n);
    }
    let poly = clip_to_half_space(&r.map(|v| v.as_dvec3()), n.as_dvec3());
    lambert(&poly, n.as_dvec3()) as f32
}

#[inline]
fn lambert_f32(poly: &[Vec3; 3], n: Vec3) -> f32 {
    lambert_polygon_f32(poly, n)
}

/// Lambert's formula in f32 for a convex polygon (relative to the shading point) wholly above
/// the horizon of `n`: [`unoccluded_irradiance_f32`] for flat lights.
///
/// It runs once per lit shading point, so it is written for the vector unit: the polygon's
/// (at most [`MAX_POLYGON`]) edges sit in 4 or 8 lanes, padding lanes have a zero edge and add
/// nothing, and every step, [`atan2_upper`] included, is branch-free, so the compiler turns the
/// edge loop into vector square roots and divisions.
#[inline]
pub fn lambert_polygon_f32(poly: &[Vec3], n: Vec3) -> f32 {
    const _: () = assert!(MAX_POLYGON <= 8);
    debug_assert!(poly.len() <= MAX_POLYGON);
    // The seed's square light is a quad: 4 lanes then, 8 for larger polygons.
    if poly.len() <= 4 {
        lambert_lanes::<4>(poly, n)
    } else {
        lambert_lanes::<8>(poly, n)
    }
}

/// [`lambert_polygon_f32`] with the edges in `L` lanes (`poly.len() <= L`).
#[inline(always)]
fn lambert_lanes<const L: usize>(poly: &[Vec3], n: Vec3) -> f32 {
    let k = poly.len().min(L);
    let mut a = [[0.0f32; L]; 3];
    for (i, v) in poly.iter().take(k).enumerate() {
        a[0][i] = v.x;
        a[1][i] = v.y;
        a[2][i] = v.z;
    }
    // Unit vertex directions (a padding lane stays zero).
    for i in 0..L {
        let l2 = a[0][i] * a[0][i] + a[1][i] * a[1][i] + a[2][i] * a[2][i];
        let inv = if l2 > 0.0 { l2.sqrt().recip() } else { 0.0 };
        for c in &mut a {
            c[i] *= inv;
        }
    }
    // Each edge's end (the next vertex) in the lane of its start.
    let mut b = [[0.0f32; L]; 3];
    for c in 0..3 {
        if k > 0 {
            b[c][..k - 1].copy_from_slice(&a[c][1..k]);
            b[c][k - 1] = a[c][0];
        }
    }
    let n = n.to_array().map(|x| [x; L]);
    let term = edge_terms(&a, &b, &n);
    (0.5 * term.iter().sum::<f32>()).abs()
}

/// Lambert's edge terms lane by lane: `angle(a, b) * n . unit(a x b)` for the unit edge ends
/// `a`, `b` and the normal `n` of each lane (0 for a zero edge).
#[inline(always)]
fn edge_terms<const L: usize>(a: &[[f32; L]; 3], b: &[[f32; L]; 3], n: &[[f32; L]; 3]) -> [f32; L] {
    let ([ax, ay, az], [bx, by, bz], [nx, ny, nz]) = (a, b, n);
    let mut term = [0.0f32; L];
    for i in 0..L {
        let cx = ay[i] * bz[i] - az[i] * by[i];
        let cy = az[i] * bx[i] - ax[i] * bz[i];
        let cz = ax[i] * by[i] - ay[i] * bx[i];
        let len = (cx * cx + cy * cy + cz * cz).sqrt();
        let dot = ax[i] * bx[i] + ay[i] * by[i] + az[i] * bz[i];
        let nc = nx[i] * cx + ny[i] * cy + nz[i] * cz;
        let t = atan2_upper(len, dot) * nc / len;
        term[i] = if len > 0.0 { t } else { 0.0 };
    }
    term
}

/// [`lambert_polygon_f32`] of two quads at once, each relative to its own shading point and
/// above the horizon of its own unit normal: their eight edges in one 8-lane pass. Lane by lane
/// the operations are [`lambert_polygon_f32`]'s, and each quad's four terms are summed in the
/// same order, so each result has the bits that function gives the quad alone (tested).
#[inline]
pub fn lambert_quads_f32(quads: [[Vec3; 4]; 2], n: [Vec3; 2]) -> [f32; 2] {
    const L: usize = 8;
    let (mut a, mut b) = ([[0.0f32; L]; 3], [[0.0f32; L]; 3]);
    let mut nl = [[0.0f32; L]; 3];
    for (q, (quad, nq)) in quads.iter().zip(n).enumerate() {
        for (j, v) in quad.iter().enumerate() {
            // The edge from vertex `j` to the next, in lane `4q + j`.
            let w = quad[(j + 1) % 4];
            for c in 0..3 {
                a[c][4 * q + j] = v[c];
                b[c][4 * q + j] = w[c];
                nl[c][4 * q + j] = nq[c];
            }
        }
    }
    // Unit vertex directions, as `lambert_lanes` computes them (each vertex once as a start,
    // once as an end: the same operations on the same value).
    for v in [&mut a, &mut b] {
        for i in 0..L {
            let l2 = v[0][i] * v[0][i] + v[1][i] * v[1][i] + v[2][i] * v[2][i];
            let inv = if l2 > 0.0 { l2.sqrt().recip() } else { 0.0 };
            for c in v.iter_mut() {
                c[i] *= inv;
            }
        }
    }
    let term = edge_terms(&a, &b, &nl);
    [0, 1].map(|q| (0.5 * term[4 * q..4 * q + 4].iter().sum::<f32>()).abs())
}

/// Lambert's formula over a region's oriented boundary given as edges `[start, edge]` (the
/// start relative to the shading point, the edge vector from it to the end), above the horizon
/// of `n`: `|sum of angle x n . unit(start x end)| / 2`. Both factors are scale-free, so no
/// vertex is normalised, and `start x edge` (not `start x end`) keeps a short far edge's
/// normal free of cancellation.
pub fn lambert_edges(edges: &[[DVec3; 2]], n: DVec3) -> f64 {
    let mut s = 0.0;
    for &[a, e] in edges {
        let c = a.cross(e);
        let len = c.length();
        if len > 0.0 {
            s += len.atan2(a.dot(a + e)) * n.dot(c) / len;
        }
    }
    (0.5 * s).abs()
}

/// Lambert's formula for a polygon given relative to the shading point.
pub fn lambert(poly: &[DVec3], n: DVec3) -> f64 {
    if poly.len() < 3 {
        return 0.0;
    }
    let mut s = 0.0;
    for i in 0..poly.len() {
        let a = poly[i].normalize();
        let b = poly[(i + 1) % poly.len()].normalize();
        let c = a.cross(b);
        let len = c.length();
        if len == 0.0 {
            continue;
        }
        // atan2 is accurate for both tiny and near-pi angles, unlike acos of the dot product.
        let theta = len.atan2(a.dot(b));
        s += theta * n.dot(c / len);
    }
    (0.5 * s).abs()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampling::Rng;

    /// Lambert's formula over a polygon's edges equals the polygon form, whatever the
    /// polygon's size and distance, and in both windings.
    #[test]
    fn lambert_over_edges_equals_the_polygon_formula() {
        let mut r = Rng::new(5);
        for it in 0..20_000 {
            let mut u = || Vec3::new(r.uniform(), r.uniform(), r.uniform()) * 2.0 - 1.0;
            let dist = [0.05f32, 0.7, 4.0, 50.0][it % 4];
            let size = [1.0f32, 0.1, 0.01][it / 4 % 3] * dist;
            let c = Vec3::new(0.0, dist, 0.0) + u() * 0.3 * dist;
            let n = (Vec3::Y + 0.4 * u()).normalize();
            let k = 3 + it % 6;
            let (e1, e2) = (u() * size, u() * size);
            let mut poly: Vec<Vec3> = (0..k)
                .map(|j| {
                    let a = std::f32::consts::TAU * j as f32 / k as f32;
                    c + e1 * a.cos() + e2 * a.sin()
                })
                .collect();
            if it % 2 == 1 {
                poly.reverse();
            }
            if poly.iter().any(|v| n.dot(*v) <= 0.0) {
                continue;
            }
            let dpoly: Vec<DVec3> = poly.iter().map(|v| v.as_dvec3()).collect();
            let want = lambert(&dpoly, n.as_dvec3());
            if want < 1e-12 {
                continue;
            }
            let dedges: Vec<[DVec3; 2]> = (0..k)
                .map(|j| [dpoly[j], dpoly[(j + 1) % k] - dpoly[j]])
                .collect();
            // The terms cancel for a small polygon: the sum's error is a few roundings of the
            // perimeter's angle, not of the result.
            let perimeter: f64 = dedges.iter().map(|[a, e]| a.angle_between(*a + *e)).sum();
            let got64 = lambert_edges(&dedges, n.as_dvec3());
            assert!(
                (got64 - want).abs() <= 1e-9 * want + 1e-14 * perimeter,
                "{got64} vs {want}"
            );
        }
    }

    /// Two quads in one pass give each the bits of `lambert_polygon_f32` alone, near and far,
    /// in both orientations, whichever quad they are paired with.
    #[test]
    fn lambert_quads_equal_lambert_polygon_bit_for_bit() {
        let mut r = Rng::new(5);
        let mut quads = Vec::new();
        while quads.len() < 2000 {
            let mut u = || Vec3::new(r.uniform(), r.uniform(), r.uniform()) * 2.0 - 1.0;
            let dist = [0.05f32, 0.5, 3.0, 30.0][quads.len() % 4];
            let c = Vec3::new(0.0, dist, 0.0) + u() * 0.2 * dist;
            let (e1, e2) = (u() * 0.3, u() * 0.3);
            let n = (Vec3::Y + 0.5 * u()).normalize();
            let mut q = [c, c + e1, c + e1 + e2, c + e2];
            if quads.len() % 2 == 1 {
                q.reverse();
            }
            if q.iter().all(|v| n.dot(*v) > 0.0) {
                quads.push((q, n));
            }
        }
        for (k, &(q, n)) in quads.iter().enumerate() {
            let want = lambert_polygon_f32(&q, n);
            assert!(want > 0.0);
            let (p, m) = quads[(k * 7 + 3) % quads.len()];
            let [x, y] = lambert_quads_f32([q, p], [n, m]);
            let [y2, x2] = lambert_quads_f32([p, q], [m, n]);
            assert_eq!([x, x2].map(f32::to_bits), [want.to_bits(); 2], "{q:?}");
            assert_eq!(y.to_bits(), y2.to_bits());
            assert_eq!(y.to_bits(), lambert_polygon_f32(&p, m).to_bits());
        }
    }

    /// Lambert's formula in f32 (with that atan2) against f64 on random polygons above the
    /// horizon, near and far.
    #[test]
    fn lambert_f32_matches_f64() {
        let mut r = Rng::new(21);
        let mut n_checked = 0;
        let mut per_size = [0usize; MAX_POLYGON + 1];
        for it in 0..40_000 {
            let mut u = || Vec3::new(r.uniform(), r.uniform(), r.uniform()) * 2.0 - 1.0;
            let dist = [0.05f32, 0.5, 3.0, 30.0][n_checked % 4];
            let c = Vec3::new(0.0, dist, 0.0) + u() * 0.2 * dist;
            let (e1, e2) = (u() * 0.3, u() * 0.3);
            let n = (Vec3::Y + 0.5 * u()).normalize();
            // Parallelograms, and convex polygons of 3 to MAX_POLYGON vertices (an affine
            // image of a regular one), in both orientations.
            let k = 3 + (it / 4) % (MAX_POLYGON - 2);
            let mut poly: Vec<Vec3> = if k == 4 {
                vec![c, c + e1, c + e1 + e2, c + e2]
            } else {
                (0..k)
                    .map(|j| {
                        let a = std::f32::consts::TAU * j as f32 / k as f32;
                        c + e1 * a.cos() + e2 * a.sin()
                    })
                    .collect()
            };
            if it % 2 == 1 {
                poly.reverse();
            }
            if poly.iter().any(|v| n.dot(*v) <= 0.0) {
                continue;
            }
            n_checked += 1;
            per_size[k] += 1;
            let pd: Vec<DVec3> = poly.iter().map(|v| v.as_dvec3()).collect();
            let want = lambert(&pd, n.as_dvec3());
            let got = lambert_polygon_f32(&poly, n) as f64;
            // Each edge term is at most pi and rounds to a few 1e-7; far lights cancel them.
            assert!(
                (got - want).abs() <= 2e-6 * want + 2e-6,
                "{got} vs {want} for {poly:?}, n {n}"
            );
        }
        assert!(per_size[3..].iter().all(|&c| c > 500), "{per_size:?}");
    }

    #[test]
    fn lambert_matches_a_fine_quadrature() {
        let light = Triangle::new(
            Vec3::new(-0.3, 1.0, -0.2),
            Vec3::new(0.5, 1.3, 0.1),
            Vec3::new(0.1, 0.9, 0.7),
        );
        // Two normals: fully above, and tilted so the light straddles the horizon.
        for n in [Vec3::Y, Vec3::new(1.0, 0.35, 0.0).normalize()] {
            let p = Vec3::ZERO;
            let exact = unoccluded_irradiance(p, n, &light);
            // Midpoint rule on a fine subdivision, in f64.
            let m = 800;
            let v = light.v.map(|v| v.as_dvec3());
            let area = 0.5 * (v[1] - v[0]).cross(v[2] - v[0]).length();
            let ln = light.n.as_dvec3();
            let mut s = 0.0;
            let mut count = 0usize;
            for i in 0..m {
                for j in 0..m - i {
                    for (a, b) in [
                        (i as f64 + 1.0 / 3.0, j as f64 + 1.0 / 3.0),
                        (i as f64 + 2.0 / 3.0, j as f64 + 2.0 / 3.0),
                    ] {
                        if a + b > m as f64 {
                            continue;
                        }
                        let y =
                            v[0] + (v[1] - v[0]) * (a / m as f64) + (v[2] - v[0]) * (b / m as f64);
                        let w = y;
                        let d2 = w.length_squared();
                        let cx = (n.as_dvec3().dot(w) / d2.sqrt()).max(0.0);
                        let cy = (-ln.dot(w) / d2.sqrt()).abs();
                        s += cx * cy / d2;
                        count += 1;
                    }
                }
            }
            let quad = s * area / count as f64;
            assert!(
                (exact - quad).abs() / quad < 1e-4,
                "n={n}: lambert {exact} quadrature {quad}"
            );
        }
    }

    /// Lambert's formula over a flat light's polygon is the sum over its triangles.
    #[test]
    fn polygon_lambert_is_the_sum_over_the_triangles() {
        let mut r = Rng::new(13);
        for _ in 0..2000 {
            let mut u = || Vec3::new(r.uniform(), r.uniform(), r.uniform()) * 2.0 - 1.0;
            let c = Vec3::new(0.0, 2.0, 0.0) + u();
            let (e1, e2) = (u(), u());
            let n = (Vec3::Y + 0.5 * u()).normalize();
            let p = u() * 0.3;
            let verts = [c, c + e1, c + e1 + e2, c + e2];
            let rel = verts.map(|v| v - p);
            if rel.iter().any(|v| n.dot(*v) <= 0.0) {
                continue;
            }
            let t1 = Triangle::new(verts[0], verts[1], verts[2]);
            let t2 = Triangle::new(verts[0], verts[2], verts[3]);
            let sum = unoccluded_irradiance(p, n, &t1) + unoccluded_irradiance(p, n, &t2);
            // About as accurate as the two triangles' f32 values: each edge term is O(1) and
            // rounds to ~1e-7 absolute, whatever the (here down to ~1e-3) irradiance.
            let tris = (unoccluded_irradiance_f32(p, n, &t1) + unoccluded_irradiance_f32(p, n, &t2))
                as f64;
            let poly = lambert_polygon_f32(&rel, n) as f64;
            assert!(
                (poly - sum).abs() <= 2.0 * (tris - sum).abs() + 2e-6 * sum + 1e-7,
                "polygon {poly}, triangles {tris}, f64 {sum}"
            );
        }
    }
}
