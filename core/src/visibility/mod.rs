//! Visibility between shading points and lights, decided without tracing where geometry
//! allows: per light the triangles that may ever block it ([`Occluders`]), the surfaces no
//! occluder can shadow ([`unblocked_surfaces`]), and per shading point the shadow class (lit,
//! penumbra, umbra) from the shadow volume, in two stages ([`FastVolume`] in `f32` SIMD, then
//! [`ShadowVolume`] in `f64`).

mod classify;
mod fast_volume;
mod occluders;
mod separating_axis;
mod unblocked;
mod volume;

pub use classify::{
    GATHER_CAP, ShadowClass, class_of, classify, classify_polygon, covers, covers_polygon,
    occluder_candidates, polygon_occluder_candidates,
};
pub use fast_volume::FastVolume;
pub use occluders::{Occluders, SHARE_MIN};
pub use separating_axis::hull_may_meet;
pub use unblocked::{
    CELLS, CellMask, UNBLOCKED_MAX_SURFACES, UNBLOCKED_TEST_BUDGET, Unblocked, UnblockedMap,
    unblocked_surfaces,
};
pub use volume::ShadowVolume;
