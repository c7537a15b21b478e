//! Light samplers at the edges: sequence indices at and beyond 2^32 and triangles with aspect
//! ratio 10^6, at scales 1e-3 … 1e5 and 10^6 from the origin.

use super::Tally;
use super::meshes::{index, rand_box};
use glam::{DVec3, Vec2};
use penumbra_core::geometry::{Triangle, point_error};
use penumbra_core::sampling::{
    PointSetKey, Rng, light_points, radical_inverse, sobol2, square_to_triangle,
};
use penumbra_core::scene::SamplerKind;

/// The distance from `p` to the triangle `a b c`, in double precision, in a form that stays
/// accurate for slivers: the distance to the plane when `p` projects inside the triangle (edge
/// functions about the unit normal), else the distance to the nearest edge segment.
pub(crate) fn distance_to_triangle(p: DVec3, a: DVec3, b: DVec3, c: DVec3) -> f64 {
    let seg = |a: DVec3, b: DVec3| {
        let ab = b - a;
        let l2 = ab.length_squared();
        let t = if l2 > 0.0 {
            ((p - a).dot(ab) / l2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        (p - (a + ab * t)).length()
    };
    let edges = seg(a, b).min(seg(b, c)).min(seg(c, a));
    let n = (b - a).cross(c - a);
    let len = n.length();
    if len == 0.0 {
        return edges;
    }
    let n = n / len;
    let inside = n.dot((b - a).cross(p - a)) >= 0.0
        && n.dot((c - b).cross(p - b)) >= 0.0
        && n.dot((a - c).cross(p - c)) >= 0.0;
    if inside {
        n.dot(p - a).abs().min(edges)
    } else {
        edges
    }
}

/// Whether one light sample lies on its triangle: the square point is in [0, 1)^2, the
/// barycentrics are >= 0 and sum to 1 within one ulp of 1, and the `f32` point the integrator
/// computes is within its own rounding-error bound of the exact triangle.
pub(crate) fn sample_on_triangle(tri: &Triangle, u: Vec2) -> bool {
    if !((0.0..1.0).contains(&u.x) && (0.0..1.0).contains(&u.y)) {
        return false;
    }
    let [b0, b1, b2] = square_to_triangle(u.x, u.y);
    if !(b0 >= 0.0 && b1 >= 0.0 && b2 >= 0.0) || (b0 + b1 + b2 - 1.0).abs() > f32::EPSILON {
        return false;
    }
    let y = tri.point(b1, b2);
    let [a, b, c] = tri.v.map(|v| v.as_dvec3());
    let dist = distance_to_triangle(y.as_dvec3(), a, b, c);
    let b0y = 1.0 - b1 - b2; // the weight `Triangle::point` uses
    let bound = point_error(&tri.v, b0y.abs().max(b0), b1, b2).length() as f64;
    y.is_finite() && dist <= bound * (1.0 + 1e-6)
}

/// Triangles with aspect ratio 10^6 (long side `s`, height `s / 10^6`) in random orientations,
/// at scales 1e-3 … 1e5, near the origin and at 10^6 from it (local `f32` coordinates).
fn sliver_triangles(r: &mut Rng) -> Vec<Triangle> {
    let mut out = Vec::new();
    for e in -3..=5 {
        let s = 10f64.powi(e);
        for off in [0.0, 1e6] {
            for _ in 0..8 {
                let u = rand_box(r).normalize();
                let w = u.cross(rand_box(r)).normalize();
                let c = rand_box(r) * s + DVec3::new(0.6, 0.64, -0.48) * off;
                let a = r.uniform() as f64;
                let v0 = c;
                let v1 = c + u * s;
                let v2 = c + u * (s * a) + w * (s * 1e-6);
                let t = Triangle::new(v0.as_vec3(), v1.as_vec3(), v2.as_vec3());
                if t.area() > 0.0 {
                    out.push(t);
                }
            }
        }
    }
    out
}

/// Counts samples that do not lie on their triangle, out of `n` samples spread over the four
/// samplers, with Halton/Sobol sequence indices from 2^32 up to 2^64 - 1.
pub(crate) fn samples_off_triangle(n: u64, seed: u64) -> Tally {
    let mut r = Rng::new(seed);
    let tris = sliver_triangles(&mut r);
    let kinds = [
        SamplerKind::Halton,
        SamplerKind::Sobol,
        SamplerKind::Random,
        SamplerKind::Stratified,
    ];
    let mut t = Tally::default();
    let mut pts = vec![Vec2::ZERO; 40];
    let sets = n.div_ceil(pts.len() as u64 + 8);
    for set in 0..sets {
        let tri = &tris[index(&mut r, tris.len())];
        // Light-sample sets whose sequence indices `sample * 40 ..` are at or beyond 2^32,
        // up to where `sample * 40` wraps around 2^64.
        let sample = match set % 3 {
            0 => (1u64 << 32) / 40 + (r.uniform() * 1e6) as u64,
            1 => (1u64 << 58) + (r.uniform() * 1e9) as u64,
            _ => u64::MAX / 40 - (r.uniform() * 1e3) as u64,
        };
        let key = PointSetKey {
            pixel: set,
            sample,
            stream: set % 7,
        };
        light_points(kinds[(set % 4) as usize], key, &mut pts);
        for u in &pts {
            t.of += 1;
            t.count += !sample_on_triangle(tri, *u) as u64;
        }
        // The raw sequences at indices >= 2^32.
        for k in 0..4u64 {
            let idx = (1u64 << 32) + set * 4 + k + (set % 5) * (u64::MAX / 8);
            let h = Vec2::new(radical_inverse(2, idx), radical_inverse(3, idx));
            let s = sobol2(idx, set);
            for u in [h, s] {
                t.of += 1;
                t.count += !sample_on_triangle(tri, u) as u64;
            }
        }
    }
    t
}
