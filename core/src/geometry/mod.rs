//! Geometry: rays, triangles, bounds, the two ray/triangle intersectors (one ray, 4-triangle
//! and 8-ray packets), robust error bounds and ray offsets, shading points, and the
//! shared-origin fan that penumbra shadow rays use.

mod bounds;
pub mod fan;
mod interaction;
pub mod intersect;
pub mod lanes;
mod offset;
mod packet;
pub mod ray8;
pub mod simd;
mod triangle;

pub use bounds::Bounds3;
pub use interaction::{ShadingPoint, shading_frame};
pub use intersect::{
    Intersector, IntersectorKind, PacketTris, ProjectedIntersector, WatertightIntersector,
};
pub use offset::{
    gamma, next_float_down, next_float_up, offset_ray_origin, offset_ray_origin_lanes, point_error,
    round_away, spawn_ray_to,
};
pub use packet::{Hit4, Tri4, Tri4Plane};
pub use ray8::{Hit8, Ray8};
pub use triangle::Triangle;

use glam::Vec3;

/// Parametric end of a shadow segment `o + t (target - o)`. The target is already pushed off the
/// light past its error bound; this relative margin (a few ulps of `t`, so it scales with the
/// scene) covers the rounding of the direction `target - o` and of the intersector's `t`, so a
/// shadow ray never hits the light it is aimed at.
pub const SHADOW_T_MAX: f32 = 1.0 - 16.0 * f32::EPSILON;

/// A ray `o + t d`. `d` need not be normalized (shadow rays use `t` in (0, 1) along a segment).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ray {
    /// Origin.
    pub o: Vec3,
    /// Direction.
    pub d: Vec3,
}

impl Ray {
    /// A ray from an origin along a direction.
    pub fn new(o: Vec3, d: Vec3) -> Self {
        Ray { o, d }
    }
    /// The point at parameter `t`.
    pub fn at(&self, t: f32) -> Vec3 {
        self.o + self.d * t
    }
}

/// Where a ray meets a triangle: the parameter and the barycentric weights of `v1` and `v2`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TriHit {
    /// Ray parameter of the hit.
    pub t: f32,
    /// Barycentric weight of vertex 1.
    pub b1: f32,
    /// Barycentric weight of vertex 2.
    pub b2: f32,
}
