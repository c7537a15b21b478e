use super::*;
use crate::lights::convex_outward;
use crate::radiometry::{lambert_edges, unoccluded_irradiance};
use crate::sampling::Rng;
use crate::scene::TriangleMesh;
use crate::scene::procedural::{subdivide, uv_sphere};
use crate::test_support::box_triangles;

fn tris(mesh: &[[DVec3; 3]], at: DVec3) -> Vec<Triangle> {
    mesh.iter()
        .map(|t| {
            let v = t.map(|v| (v + at).as_vec3());
            Triangle::new(v[0], v[1], v[2])
        })
        .collect()
}

/// A uv sphere of radius `r` (normals out).
fn ball(rings: usize, segments: usize, r: f64) -> Vec<[DVec3; 3]> {
    let m = uv_sphere(rings, segments, |_| r);
    m.indices
        .iter()
        .map(|f| f.map(|i| m.positions[i as usize]))
        .collect()
}

fn unit(r: &mut Rng) -> Vec3 {
    loop {
        let v = Vec3::new(r.uniform(), r.uniform(), r.uniform()) * 2.0 - 1.0;
        let l = v.length();
        if l > 0.1 && l <= 1.0 {
            return v / l;
        }
    }
}

/// Lambert's formula summed over every triangle that faces `p`, each clipped to the horizon
/// (f64): what the silhouette's edge sum must equal.
fn brute_force(light: &[Triangle], p: Vec3, n: Vec3) -> f64 {
    light
        .iter()
        .filter(|t| t.n.dot(p - t.v[0]) > 0.0)
        .map(|t| unoccluded_irradiance(p, n, t))
        .sum()
}

fn sorted(mut e: Vec<[u32; 2]>) -> Vec<[u32; 2]> {
    e.sort_unstable();
    e
}

#[test]
fn the_edge_bvh_finds_every_silhouette_edge() {
    let c = DVec3::new(0.4, 1.3, -0.7);
    let light = tris(&ball(24, 48, 0.3), c);
    let s = Silhouette::new(&light).expect("a closed sphere");
    let mut r = Rng::new(3);
    let (mut ids, mut pairs) = (Vec::new(), Vec::new());
    for it in 0..3000 {
        // From just outside the surface to far away, and inside.
        let dist = [0.0, 0.29, 0.301, 0.35, 0.6, 2.0, 20.0][it % 7];
        let p = (c.as_vec3()) + unit(&mut r) * dist as f32;
        s.edges_from(p, &mut ids, &mut pairs);
        assert_eq!(
            sorted(pairs.clone()),
            sorted(s.edges_from_naive(p)),
            "from {p}"
        );
        if dist < 0.3 {
            assert!(pairs.is_empty(), "inside, every triangle faces away");
        } else {
            assert!(!pairs.is_empty());
        }
    }
}

#[test]
fn the_silhouette_gives_lambert_over_the_triangles_facing_the_point() {
    let c = DVec3::new(-0.2, 1.1, 0.3);
    let mut r = Rng::new(11);
    for (name, mesh) in [
        ("uv sphere", ball(32, 64, 0.25)),
        ("coarse sphere", ball(4, 6, 0.4)),
        (
            "box",
            box_triangles(DVec3::new(-0.3, -0.1, -0.2), DVec3::new(0.2, 0.15, 0.4)),
        ),
    ] {
        let light = tris(&mesh, c);
        assert!(convex_outward(&light), "{name}");
        let s = Silhouette::new(&light).expect("closed and oriented");
        let (mut ids, mut pairs, mut e64) = (Vec::new(), Vec::new(), Vec::new());
        let (mut declined, mut worst) = (0, 0.0f64);
        let k = 4000;
        for it in 0..k {
            let dist = [0.45f32, 0.7, 1.5, 6.0][it % 4];
            let p = c.as_vec3() + unit(&mut r) * dist;
            // Receivers facing the light, across it (it straddles the horizon) and away.
            let n = (-(p - c.as_vec3()).normalize() + unit(&mut r) * [0.2, 1.0, 3.0][it % 3])
                .normalize();
            let want = brute_force(&light, p, n);
            if !s.horizon_edges(p, n, &mut ids, &mut pairs, &mut e64) {
                declined += 1;
                continue;
            }
            let got = lambert_edges(&e64, n.as_dvec3());
            // Relative, plus a little of what the light gives a receiver facing it, so that a
            // sliver of light above the horizon is judged by what it could change.
            let full = brute_force(&light, p, (c.as_vec3() - p).normalize());
            let err = (got - want).abs();
            assert!(
                err <= 1e-9 * want + 1e-12 * full,
                "{name} {p} {n}: {got} vs {want}"
            );
            worst = worst.max(err / want.max(1e-2 * full));
        }
        println!("{name}: worst relative error {worst:e}, declined {declined} of {k}");
        assert!(declined * 200 <= k, "{name}: declined {declined} of {k}");
    }
}

#[test]
fn a_flat_sheets_silhouette_is_its_rim_from_the_front_only() {
    // A flat light of 8 x 8 cells facing down: from below its silhouette is its rim (the
    // open edges), from above nothing; points walk up through its plane, beside it and
    // through it.
    let square = TriangleMesh {
        positions: vec![
            DVec3::new(-0.5, 1.0, -0.5),
            DVec3::new(0.5, 1.0, -0.5),
            DVec3::new(0.5, 1.0, 0.5),
            DVec3::new(-0.5, 1.0, 0.5),
        ],
        indices: vec![[0, 1, 2], [0, 2, 3]],
    };
    let sheet = subdivide(&square, 3);
    let k = 8; // cells a side
    let cells: Vec<[DVec3; 3]> = sheet
        .indices
        .iter()
        .map(|f| f.map(|i| sheet.positions[i as usize]))
        .collect();
    let light = tris(&cells, DVec3::ZERO);
    assert!(light.iter().all(|t| t.n.y < 0.0));
    let s = Silhouette::new(&light).expect("an open sheet");
    let (mut ids, mut pairs) = (Vec::new(), Vec::new());
    for x in [0.1f32, 0.7, -2.0] {
        for i in 0..80 {
            let p = Vec3::new(x, 0.2 + 0.02 * i as f32, 0.05);
            s.edges_from(p, &mut ids, &mut pairs);
            let want = sorted(s.edges_from_naive(p));
            assert_eq!(sorted(pairs.clone()), want, "from {p}");
            assert_eq!(want.len(), if p.y >= 1.0 { 0 } else { 4 * k }, "from {p}");
        }
    }
}

#[test]
fn open_convex_meshes_count_their_open_edges() {
    // The upper half of a sphere: its rim is open.
    let c = DVec3::new(0.0, 1.0, 0.0);
    let cap: Vec<[DVec3; 3]> = ball(16, 32, 0.3)
        .into_iter()
        .filter(|t| t.iter().all(|v| v.y >= -1e-12))
        .collect();
    let light = tris(&cap, c);
    assert!(convex_outward(&light));
    let s = Silhouette::new(&light).expect("an open cap is fine");
    let mut r = Rng::new(8);
    let (mut ids, mut pairs, mut e) = (Vec::new(), Vec::new(), Vec::new());
    let mut checked = 0;
    for _ in 0..2000 {
        let p = c.as_vec3() + unit(&mut r) * 1.2;
        let n = (c.as_vec3() - p).normalize();
        let ok = s.horizon_edges(p, n, &mut ids, &mut pairs, &mut e);
        assert_eq!(sorted(pairs.clone()), sorted(s.edges_from_naive(p)));
        if !ok {
            continue;
        }
        let want = brute_force(&light, p, n);
        let got = lambert_edges(&e, n.as_dvec3());
        assert!(
            (got - want).abs() <= 1e-9 * want.max(1e-6),
            "{p}: {got} vs {want}"
        );
        checked += 1;
    }
    assert!(checked > 1900);
}

#[test]
fn meshes_without_a_consistent_winding_are_refused() {
    let mesh = box_triangles(DVec3::ZERO, DVec3::ONE);
    let light = tris(&mesh, DVec3::ZERO);
    assert!(Silhouette::new(&light).is_some());
    // One triangle turned over: its edges run the same way as its neighbours'.
    let mut flipped = light.clone();
    let v = flipped[3].v;
    flipped[3] = Triangle::new(v[0], v[2], v[1]);
    assert!(Silhouette::new(&flipped).is_none());
    // A third triangle on an edge.
    let mut fin = light.clone();
    let v = light[0].v;
    fin.push(Triangle::new(v[1], v[0], Vec3::new(0.5, -1.0, 0.5)));
    assert!(Silhouette::new(&fin).is_none());
    assert!(Silhouette::new(&[]).is_none());
}
