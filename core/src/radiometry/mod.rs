//! Radiometry as pure math: closed forms and quadratures of the light integrals, on polygons
//! given relative to the shading point. Nothing here traces a ray or decides visibility.

mod atan2;
mod classic;
mod clip;
mod lambert;
pub mod quadrature;

pub use atan2::atan2_upper;
pub use classic::{
    KAPPA, classic_mean_parallelogram, classic_ring_integral, unoccluded_classic,
    unoccluded_classic_fast,
};
pub use clip::{clip_to_half_space, clip_to_half_space_into};
pub use lambert::{
    lambert, lambert_edges, lambert_polygon_f32, lambert_quads_f32, unoccluded_irradiance,
    unoccluded_irradiance_f32,
};
