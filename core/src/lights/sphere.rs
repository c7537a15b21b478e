//! The bounding sphere of a compact area light, whose cone of directions from a shading point
//! holds every direction the light can arrive from: sampling that cone (as pbrt-v4 samples a
//! sphere light) puts nearly every sample on the light where the light fills its sphere.

use crate::geometry::{Bounds3, Triangle};
use glam::Vec3;

/// A light of at least this mean projected area, relative to its bounding sphere's disc, fills
/// its cone well enough to be sampled through it (a sphere: 1; a cube: 0.64; a rod ten times
/// longer than thick: about 0.2).
pub const MIN_FILL: f32 = 0.5;

/// A sphere holding every point of a light.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightSphere {
    /// Centre.
    pub centre: Vec3,
    /// Radius: every vertex is at most this far from the centre, with a margin for rounding.
    pub radius: f32,
}

impl LightSphere {
    /// The sphere about the box centre of `tris` through their farthest vertex.
    pub fn bounding(tris: &[Triangle]) -> Option<LightSphere> {
        let centre = Bounds3::of_points(tris.iter().flat_map(|t| t.v)).centroid();
        let far = tris
            .iter()
            .flat_map(|t| t.v)
            .map(|v| v.distance(centre))
            .fold(0.0f32, f32::max);
        // The triangles lie in the convex hull of their vertices, so in the sphere; the margin
        // covers the distances' rounding.
        let radius = far * (1.0 + 1e-5) + 1e-7 * centre.abs().max_element();
        (far > 0.0 && radius.is_finite() && centre.is_finite())
            .then_some(LightSphere { centre, radius })
    }

    /// The bounding sphere of a convex light (the caller knows it is convex) when the light
    /// fills it: by Cauchy's formula a convex body's projected area averaged over directions
    /// is a quarter of its surface area, here at least [`MIN_FILL`] of the sphere's disc.
    pub fn filled_by(tris: &[Triangle]) -> Option<LightSphere> {
        let s = LightSphere::bounding(tris)?;
        let area: f32 = tris.iter().map(Triangle::area).sum();
        (area / 4.0 >= MIN_FILL * std::f32::consts::PI * s.radius * s.radius).then_some(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::procedural::uv_sphere;
    use glam::DVec3;

    fn sphere_tris(r: f64, c: DVec3) -> Vec<Triangle> {
        let m = uv_sphere(16, 32, |_| r);
        m.indices
            .iter()
            .map(|f| {
                let v = f.map(|i| (c + m.positions[i as usize]).as_vec3());
                Triangle::new(v[0], v[1], v[2])
            })
            .collect()
    }

    fn box_tris(size: Vec3) -> Vec<Triangle> {
        let h = (size / 2.0).as_dvec3();
        crate::scene::procedural::box_triangles(-h, h)
            .iter()
            .map(|t| Triangle::new(t[0].as_vec3(), t[1].as_vec3(), t[2].as_vec3()))
            .collect()
    }

    #[test]
    fn every_vertex_is_inside_and_the_sphere_is_tight() {
        let c = DVec3::new(3.0, -1.0, 2.5);
        let tris = sphere_tris(0.4, c);
        let s = LightSphere::bounding(&tris).expect("a sphere");
        for t in &tris {
            for v in t.v {
                assert!(v.distance(s.centre) <= s.radius);
            }
        }
        assert!((s.centre - c.as_vec3()).length() < 1e-5);
        assert!(s.radius < 0.4 * 1.001 && s.radius > 0.4 * 0.999);
    }

    #[test]
    fn spheres_and_cubes_fill_their_spheres_and_rods_do_not() {
        assert!(LightSphere::filled_by(&sphere_tris(0.2, DVec3::ZERO)).is_some());
        assert!(LightSphere::filled_by(&box_tris(Vec3::ONE)).is_some());
        assert!(LightSphere::filled_by(&box_tris(Vec3::new(1.0, 0.1, 0.1))).is_none());
    }

    #[test]
    fn degenerate_input_has_no_sphere() {
        assert!(LightSphere::bounding(&[]).is_none());
        let p = Vec3::new(1.0, 2.0, 3.0);
        assert!(LightSphere::bounding(&[Triangle::new(p, p, p)]).is_none());
    }
}
