use super::Bounds3;
use glam::Vec3;

/// A triangle with the data both intersectors need, computed once at creation (as the original
/// program did).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Triangle {
    /// Vertices.
    pub v: [Vec3; 3],
    /// Unit geometric normal `normalize((v1 - v0) x (v2 - v0))`, computed in `f64` from the
    /// `f32` vertices and rounded: each component is within about half an ulp of the exact one.
    pub n: Vec3,
    /// Plane offset `n . v0` (projected intersector).
    pub plane_d: f32,
    /// Axes kept by the projected intersector's 2D projection: the dominant normal axis is dropped.
    pub proj: [u8; 2],
    /// How far the vertices lie from the stored (rounded) plane `n . x = plane_d`: the projected
    /// intersector widens its self-hit bound by this.
    pub plane_err: f32,
}

impl Triangle {
    /// Builds a triangle; the caller guarantees a non-degenerate triangle.
    pub fn new(v0: Vec3, v1: Vec3, v2: Vec3) -> Self {
        // In f32 the cross product of a sliver's two long, nearly parallel edges loses about
        // log2(aspect) bits: its direction would be off by ~eps x aspect, and the intersectors'
        // plane-distance bounds (which include the vertices' distance from the stored plane)
        // would grow with the aspect ratio. In f64 (where products of f32 values are exact) it
        // is exact to f32 precision.
        let (p0, p1, p2) = (v0.as_dvec3(), v1.as_dvec3(), v2.as_dvec3());
        let n = (p1 - p0).cross(p2 - p0).normalize_or_zero().as_vec3();
        let a = n.abs();
        let drop = if a.x >= a.y && a.x >= a.z {
            0
        } else if a.y >= a.z {
            1
        } else {
            2
        };
        let proj = match drop {
            0 => [1, 2],
            1 => [2, 0],
            _ => [0, 1],
        };
        let plane_d = n.dot(v0);
        let dev = |v: Vec3| (n.as_dvec3().dot(v.as_dvec3()) - plane_d as f64).abs();
        let plane_err = (dev(v0).max(dev(v1)).max(dev(v2)) * (1.0 + 1e-6)) as f32;
        Triangle {
            v: [v0, v1, v2],
            n,
            plane_d,
            proj,
            plane_err,
        }
    }

    /// Area of the triangle.
    pub fn area(&self) -> f32 {
        0.5 * (self.v[1] - self.v[0])
            .cross(self.v[2] - self.v[0])
            .length()
    }

    /// The point with barycentric weights `(1 - b1 - b2, b1, b2)`.
    pub fn point(&self, b1: f32, b2: f32) -> Vec3 {
        let b0 = 1.0 - b1 - b2;
        self.v[0] * b0 + self.v[1] * b1 + self.v[2] * b2
    }

    /// Axis-aligned bounds.
    #[inline]
    pub fn bounds(&self) -> Bounds3 {
        Bounds3::new(
            self.v[0].min(self.v[1]).min(self.v[2]),
            self.v[0].max(self.v[1]).max(self.v[2]),
        )
    }
}
