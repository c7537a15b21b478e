//! Rendering an image: settings, the camera's rays, pass plans, tiles, adaptive sampling, the
//! film, and the progressive job that the command line and the previewer both drive.

mod adaptive;
mod camera;
pub mod deep;
mod film;
mod job;
mod plan;
mod settings;
mod tile;

pub use adaptive::{PixelGeo, PixelStats, SMOOTH_SPP};
pub use camera::{PinholeCamera, back_face_share};
pub use deep::{DeepFilm, DeepTile, Exactness, Reshade};
pub use film::Film;
pub use job::{RenderEvent, Renderer, Waker, run_to_film, run_to_film_until};
pub use plan::{PREVIEW_SCALE, PassPlan, final_plan, pass_plan};
pub use settings::{DEFAULT_MIN_SPP, RenderSettings};
pub use tile::{PixelTake, RenderContext, TILE_SIZE, Tile, TileResult, render_tile, tiles};

use crate::scene::Scene;

/// Renders a whole image synchronously (used by tests and tools); returns the film.
pub fn render_image(scene: &Scene, settings: &RenderSettings, threads: usize) -> Film {
    let ctx = std::sync::Arc::new(RenderContext::new(scene, settings));
    run_to_film(ctx, final_plan(settings), threads, |_| {}).0
}

#[cfg(test)]
mod tests;
