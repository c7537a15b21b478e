//! penumbra-core: a triangle-only ray tracer with area-light soft shadows.
//!
//! Data flows one way: [`scene`] (description, loading) → [`accel`] (BVH and lights) →
//! [`integrator`] (radiance of one ray) → [`render`] (tiles, progressive job, film) →
//! [`image_io`] or a front end.

pub mod bvh;
pub mod color;
pub mod geometry;
pub mod image_io;
pub mod integrator;
pub mod lights;
pub mod metrics;
pub mod names;
pub mod prepared;
pub mod radiometry;
pub mod render;
pub mod sampling;
pub mod scene;
pub mod shading;
pub mod visibility;

#[cfg(test)]
pub(crate) mod test_support;
