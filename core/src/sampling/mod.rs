//! Sample generation: deterministic hashing into per-pixel random streams, the four light-sample
//! point sets (Halton, random, stratified, Sobol), pixel sample positions, the square to
//! triangle map, and the square to the disk, the cosine hemisphere's disk and the cone.
//!
//! Every point set is randomized so that each point is uniformly distributed on the unit square;
//! with an area-preserving map to the triangle this makes every estimator unbiased.

mod directions;
mod hash;
mod light_points;
mod pixel;
mod radical_inverse;
mod sobol;
mod triangle_map;

pub use directions::{UniformCone, concentric_disk, concentric_disk8, cone_one_minus_cos};
pub use hash::{Rng, hash, mix64};
pub use light_points::{PointSetKey, light_points, selection_points};
pub use pixel::{pixel_sample, pixel_samples4};
pub use radical_inverse::radical_inverse;
pub use sobol::{sobol2, sobol2x4};
pub use triangle_map::square_to_triangle;

crate::named_enum! {
    /// Placement of light samples on a light triangle.
    pub enum SamplerKind: "sampler" {
        /// 2D Halton points, randomly shifted per pixel (the seed's jittered Halton).
        Halton = "halton",
        /// Independent uniform points.
        Random = "random",
        /// Jittered grid.
        Stratified = "stratified",
        /// Owen-scrambled Sobol points.
        Sobol = "sobol",
    }
}
