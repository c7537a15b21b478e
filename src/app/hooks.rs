//! Environment-variable hooks, for the screenshot script and measurements (the README lists
//! them): read once, at start.

use super::{PenumbraApp, view};
use penumbra_core::scene::LightMode;
use std::time::Instant;

pub(super) fn env_flag(name: &str) -> bool {
    std::env::var_os(name).is_some_and(|v| !v.is_empty() && v != "0")
}

pub(super) fn env_u32(name: &str) -> Option<u32> {
    std::env::var(name).ok().and_then(|v| v.trim().parse().ok())
}

pub(super) fn env_f32(name: &str) -> Option<f32> {
    std::env::var(name)
        .ok()
        .and_then(|v| v.trim().parse::<f32>().ok())
        .filter(|v| v.is_finite())
}

/// Tracing threads: one per core, at normal priority. The UI thread shares the cores: it draws
/// at the display's pace only while the user interacts and every 50 ms while tiles merely
/// arrive, so a software-rendered window leaves the tracer most of the machine (a lower
/// priority would let the window's frames starve the orbit previews).
pub fn default_threads() -> usize {
    if let Some(n) = env_u32("PENUMBRA_THREADS") {
        return n.max(1) as usize;
    }
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

impl PenumbraApp {
    pub(super) fn apply_env_hooks(&mut self) {
        if let Ok(name) = std::env::var("PENUMBRA_SCHEME") {
            if self.model.scene.apply_scheme(&name) {
                self.model.scheme = Some(name);
            } else {
                self.error = Some(format!("PENUMBRA_SCHEME: no scheme named \"{name}\""));
            }
        }
        match std::env::var("PENUMBRA_LIGHT").as_deref() {
            Ok("point") => self.model.settings.light = LightMode::Point,
            Ok("area") => self.model.settings.light = LightMode::Area,
            _ => {}
        }
        if let Some(n) = env_u32("PENUMBRA_SPP") {
            self.model.settings.spp = n.clamp(1, 256);
        }
        if let Some(n) = env_u32("PENUMBRA_LIGHT_SAMPLES") {
            self.model.settings.light_samples = n.clamp(1, 256);
        }
        if let Some(t) = env_f32("PENUMBRA_NOISE_THRESHOLD") {
            self.model.settings.noise_threshold = t.clamp(0.0, 0.1);
        }
        match std::env::var("PENUMBRA_VIEW").as_deref() {
            Ok("image") => self.view.mode = view::ViewMode::Image,
            Ok("samples") => self.view.mode = view::ViewMode::Samples,
            Ok("class") => self.view.mode = view::ViewMode::Class,
            Ok(other) => {
                self.error = Some(format!(
                    "PENUMBRA_VIEW: \"{other}\" is not one of image, samples, class"
                ))
            }
            Err(_) => {}
        }
        if let Ok(name) = std::env::var("PENUMBRA_GI") {
            use penumbra_core::names::Named;
            match penumbra_core::scene::GiMode::from_name(&name) {
                Some(g) => {
                    // GI is the physical model's, without ambient.
                    self.model.settings.model = penumbra_core::scene::ShadingModel::Physical;
                    self.model.scene.ambient = 0.0;
                    self.model.settings.gi = g;
                }
                None => self.error = Some(format!("PENUMBRA_GI: no mode \"{name}\"")),
            }
        }
        if let Ok(name) = std::env::var("PENUMBRA_TONE") {
            match penumbra_core::image_io::ToneCurve::parse(&name) {
                Some(t) => self.model.tone = t,
                None => self.error = Some(format!("PENUMBRA_TONE: no tone curve \"{name}\"")),
            }
        }
        if let Ok(names) = std::env::var("PENUMBRA_VIEWS") {
            // Bookmarks of the current camera, the Camera section open (for screenshots).
            for n in names.split(',').map(str::trim).filter(|n| !n.is_empty()) {
                self.do_action(super::Action::AddView(n.to_string()));
            }
            self.controls.camera_open = true;
        }
        if let Ok(r) = std::env::var("PENUMBRA_REGION") {
            let v: Vec<u32> = r.split(',').filter_map(|x| x.trim().parse().ok()).collect();
            match v[..] {
                [x0, y0, w, h] if w > 0 && h > 0 => {
                    self.model.region = Some(penumbra_core::render::Tile { x0, y0, w, h })
                }
                _ => self.error = Some(format!("PENUMBRA_REGION: \"{r}\" is not X,Y,W,H")),
            }
        }
        self.max_passes = env_u32("PENUMBRA_MAX_PASSES");
        self.timing.enabled = env_flag("PENUMBRA_TRACE_TIMING");
        if env_flag("PENUMBRA_TIMING_SCRIPT") {
            self.timing.enabled = true;
            self.timing.script_start = Some(Instant::now());
        }
    }
}
