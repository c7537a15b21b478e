//! What the user edits: the scene, the render settings, the display exposure; and the
//! actions panels ask the shell to carry out.

use penumbra_core::render::RenderSettings;
use penumbra_core::scene::Scene;
use std::path::PathBuf;

/// What the user edits: the scene (materials, ambient, camera), the render settings, and the
/// display exposure.
pub struct Model {
    /// The scene being previewed, with the user's edits.
    pub scene: Scene,
    /// The scene as loaded (for reset and for "save scheme").
    pub original: Scene,
    /// Where it was loaded from (None: the embedded seed scene).
    pub path: Option<PathBuf>,
    /// Render settings.
    pub settings: RenderSettings,
    /// Display exposure (display and PNG only; no retrace).
    pub exposure: f32,
    /// Display and PNG tone curve (no retrace; the EXR stays linear).
    pub tone: penumbra_core::image_io::ToneCurve,
    /// The scheme last applied.
    pub scheme: Option<String>,
    /// The render region (image pixels), if the user drew one: only its tiles are traced.
    pub region: Option<penumbra_core::render::Tile>,
}

/// The previewer's noise threshold on first run, on reset and for a newly opened scene. The
/// core's default is off (every pixel takes every sample, as the command line's final renders
/// do); the previewer is for converging fast, and at 1 % relative error per pixel the image is
/// visually converged while flat lit and umbra regions stop at the minimum samples.
pub const PREVIEW_NOISE_THRESHOLD: f32 = 0.01;

impl Model {
    pub fn new(scene: Scene, path: Option<PathBuf>) -> Model {
        Model {
            settings: RenderSettings {
                noise_threshold: PREVIEW_NOISE_THRESHOLD,
                ..RenderSettings::from_scene(&scene)
            },
            original: scene.clone(),
            scene,
            path,
            exposure: 1.0,
            tone: Default::default(),
            scheme: None,
            region: None,
        }
    }
}

/// An action a panel asks the shell to carry out.
#[derive(Clone, Debug, PartialEq)]
pub enum Action {
    /// Back to the scene's settings, colors and camera.
    Reset,
    /// Back to the scene's camera.
    ResetCamera,
    /// The camera framing the scene's bounds along its current view direction.
    FrameScene,
    /// Save the current colors as a scheme into a copy of the scene file.
    SaveScheme(String),
    /// Add the camera's view as a bookmark with this name (replacing one of the same name).
    AddView(String),
    /// Write a copy of the scene file with the camera bookmarks.
    SaveViews,
}
