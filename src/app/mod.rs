//! The egui previewer (feature `gui`). The shell ([`PenumbraApp`]) lays out one struct per
//! panel ([`controls`], [`view`], [`status`]) and owns the [`bridge`] to the render job. Panels
//! only edit the [`Model`]; after drawing, the shell compares the model with what the running
//! job was started from and restarts the job when they differ, so every control is "live"
//! without panels knowing about rendering.
//!
//! Hooks (environment variables, for the screenshot script and measurements):
//! `PENUMBRA_SCHEME=NAME` applies a color scheme at start, `PENUMBRA_LIGHT=point|area` picks the
//! lights, `PENUMBRA_SPP=N` and `PENUMBRA_LIGHT_SAMPLES=N` override those settings,
//! `PENUMBRA_NOISE_THRESHOLD=T` sets the noise threshold (0: off),
//! `PENUMBRA_VIEW=image|samples|class` picks the view mode, `PENUMBRA_MAX_PASSES=N` stops after
//! N passes (a mid-convergence state), `PENUMBRA_FRESH=1` ignores and does not write the saved
//! state, `PENUMBRA_THREADS=N` sets the tracing threads,
//! `PENUMBRA_TRACE_TIMING=1` logs frame times and latencies to stderr, `PENUMBRA_TIMING_SCRIPT=1`
//! makes a few timed changes and quits (for measurements), `PENUMBRA_NO_DIALOG=1` always uses
//! the in-window path field instead of the system file dialog.

pub mod bridge;
pub mod camera;
pub mod controls;
pub mod files;
pub mod status;
pub mod view;

use bridge::Bridge;
use files::{Files, Purpose};
use glam::DVec3;
use penumbra_core::image_io;
use penumbra_core::prepared::PreparedScene;
use penumbra_core::render::{PassPlan, RenderContext, RenderSettings, pass_plan};
use penumbra_core::scene::{self, LightMode, Material, Scene};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};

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
    /// The scheme last applied.
    pub scheme: Option<String>,
}

/// The previewer's noise threshold on first run, on reset and for a newly opened scene. The
/// core's default is off (every pixel takes every sample, as the command line's final renders
/// do); the previewer is for converging fast, and at 1 % relative error per pixel the image is
/// visually converged while flat lit and umbra regions stop at the minimum samples.
pub const PREVIEW_NOISE_THRESHOLD: f32 = 0.01;

impl Model {
    fn new(scene: Scene, path: Option<PathBuf>) -> Model {
        Model {
            settings: RenderSettings {
                noise_threshold: PREVIEW_NOISE_THRESHOLD,
                ..RenderSettings::from_scene(&scene)
            },
            original: scene.clone(),
            scene,
            path,
            exposure: 1.0,
            scheme: None,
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
    /// Save the current colors as a scheme into a copy of the scene file.
    SaveScheme(String),
}

/// Everything the running job was started from; a difference means "restart".
#[derive(Clone, Debug, PartialEq)]
struct JobKey {
    settings: RenderSettings,
    materials: Vec<Material>,
    ambient: f32,
    camera: scene::Camera,
    scale: u32,
    scene_version: u64,
}

/// Saved across runs (eframe persistence). Fields added later carry `#[serde(default)]` so that
/// the state an older build saved still loads.
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
struct Persisted {
    /// [`PERSISTED_VERSION`] of the build that saved it (0: saved before versions existed).
    #[serde(default)]
    version: u32,
    last_scene: Option<PathBuf>,
    /// Which scene the controls below belong to (a path, or "<seed>").
    scene_key: String,
    settings: Option<RenderSettings>,
    materials: Vec<(String, [f32; 3], f32)>,
    ambient: f32,
    exposure: f32,
    show_plot: bool,
    one_to_one: bool,
    outline_tiles: bool,
    #[serde(default)]
    view_mode: view::ViewMode,
}

/// 1: the settings hold the noise threshold, minimum samples and Russian roulette. Settings
/// saved before (version 0) read the core's defaults for them, noise threshold off; they get
/// the previewer's default instead, since the user never chose "off".
const PERSISTED_VERSION: u32 = 1;

const STORAGE_KEY: &str = "penumbra";

fn env_flag(name: &str) -> bool {
    std::env::var_os(name).is_some_and(|v| !v.is_empty() && v != "0")
}

fn env_u32(name: &str) -> Option<u32> {
    std::env::var(name).ok().and_then(|v| v.trim().parse().ok())
}

fn env_f32(name: &str) -> Option<f32> {
    std::env::var(name)
        .ok()
        .and_then(|v| v.trim().parse::<f32>().ok())
        .filter(|v| v.is_finite())
}

/// Tracing threads: one per core but one, so the UI thread always has a core (measured: with
/// every core tracing, frames on a 2-core machine stretch when the compositor competes).
pub fn default_threads() -> usize {
    if let Some(n) = env_u32("PENUMBRA_THREADS") {
        return n.max(1) as usize;
    }
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    cores.saturating_sub(1).max(1)
}

#[derive(Default)]
struct Timing {
    enabled: bool,
    frames: u32,
    cpu_sum: Duration,
    cpu_max: Duration,
    interval_sum: Duration,
    interval_max: Duration,
    /// eframe's whole-frame CPU time of the previous frame (UI code, tessellation and
    /// painting; without waiting for vsync), summed and maximum, in seconds.
    frame_cpu_sum: f64,
    frame_cpu_max: f64,
    frame_cpu_n: u32,
    last_frame: Option<Instant>,
    last_report: Option<Instant>,
    /// The last change: its generation, when, and whether its first tiles, resp. its first
    /// pass, were logged.
    change: Option<(u64, Instant, bool, bool)>,
    script_start: Option<Instant>,
    script_step: u32,
}

/// The previewer application.
pub struct PenumbraApp {
    /// What the user edits.
    pub model: Model,
    /// The render job and the image on screen.
    pub bridge: Bridge,
    /// Side panel.
    pub controls: controls::ControlsPanel,
    /// Central image view.
    pub view: view::ViewPanel,
    /// Bottom status bar.
    pub status: status::StatusBar,
    /// File dialogs and prompts.
    pub files: Files,
    /// The last error, shown in the window until dismissed.
    pub error: Option<String>,
    /// The last success message.
    pub notice: Option<String>,
    /// The last scene file opened in an earlier run.
    pub recent: Option<PathBuf>,
    running: Option<JobKey>,
    accel: Option<((DVec3, LightMode, u64), Arc<PreparedScene>)>,
    scene_version: u64,
    last_motion: Option<Instant>,
    max_passes: Option<u32>,
    fresh: bool,
    timing: Timing,
}

impl PenumbraApp {
    /// An app on `scene` (loaded from `path`, or the embedded seed when None), tracing with
    /// `threads` threads. Nothing is read from the environment or from saved state.
    pub fn new(scene: Scene, path: Option<PathBuf>, threads: usize) -> PenumbraApp {
        PenumbraApp {
            model: Model::new(scene, path),
            bridge: Bridge::new(threads),
            controls: Default::default(),
            view: view::ViewPanel::default(),
            status: status::StatusBar { show_plot: true },
            files: Files::default(),
            error: None,
            notice: None,
            recent: None,
            running: None,
            accel: None,
            scene_version: 0,
            last_motion: None,
            max_passes: None,
            fresh: false,
            timing: Timing::default(),
        }
    }

    /// The app as the binary starts it: `path` or the seed scene, saved state and the
    /// environment hooks applied.
    pub fn from_env(path: Option<PathBuf>, storage: Option<&dyn eframe::Storage>) -> PenumbraApp {
        let (scene, path, error) = match &path {
            Some(p) => match scene::load_scene_file(p) {
                Ok(s) => (s, Some(p.clone()), None),
                Err(e) => (scene::seed_scene(), None, Some(e.to_string())),
            },
            None => (scene::seed_scene(), None, None),
        };
        let mut app = PenumbraApp::new(scene, path, default_threads());
        app.error = error;
        app.fresh = env_flag("PENUMBRA_FRESH");
        if !app.fresh
            && let Some(p) = storage.and_then(|s| eframe::get_value::<Persisted>(s, STORAGE_KEY))
        {
            app.restore(p);
        }
        app.apply_env_hooks();
        app
    }

    fn scene_key(&self) -> String {
        match &self.model.path {
            Some(p) => p.display().to_string(),
            None => "<seed>".into(),
        }
    }

    fn restore(&mut self, p: Persisted) {
        self.recent = p
            .last_scene
            .clone()
            .filter(|r| Some(r) != self.model.path.as_ref());
        self.model.exposure = if p.exposure > 0.0 { p.exposure } else { 1.0 };
        self.status.show_plot = p.show_plot;
        self.view.one_to_one = p.one_to_one;
        self.view.outline_tiles = p.outline_tiles;
        self.view.mode = p.view_mode;
        if p.scene_key != self.scene_key() {
            return; // the controls belong to another scene
        }
        if let Some(mut s) = p.settings {
            s.width = self.model.settings.width;
            s.height = self.model.settings.height;
            if !self.model.scene.has_lights(s.light) {
                s.light = self.model.settings.light;
            }
            if p.version < 1 {
                s.noise_threshold = PREVIEW_NOISE_THRESHOLD;
            }
            // Whatever was saved, keep it within what the controls offer.
            s.noise_threshold = if s.noise_threshold.is_finite() {
                s.noise_threshold.clamp(0.0, 0.1)
            } else {
                PREVIEW_NOISE_THRESHOLD
            };
            self.model.settings = s;
        }
        for (name, albedo, ks) in p.materials {
            if let Some(i) = self.model.scene.material_index(&name) {
                let m = &mut self.model.scene.materials[i];
                m.albedo = glam::Vec3::from(albedo).clamp(glam::Vec3::ZERO, glam::Vec3::ONE);
                m.ks = ks.clamp(0.0, 1.0);
            }
        }
        if p.ambient.is_finite() && p.ambient >= 0.0 {
            self.model.scene.ambient = p.ambient;
        }
    }

    fn persisted(&self) -> Persisted {
        Persisted {
            version: PERSISTED_VERSION,
            last_scene: self.model.path.clone().or_else(|| self.recent.clone()),
            scene_key: self.scene_key(),
            settings: Some(self.model.settings.clone()),
            materials: self
                .model
                .scene
                .materials
                .iter()
                .map(|m| (m.name.clone(), m.albedo.to_array(), m.ks))
                .collect(),
            ambient: self.model.scene.ambient,
            exposure: self.model.exposure,
            show_plot: self.status.show_plot,
            one_to_one: self.view.one_to_one,
            outline_tiles: self.view.outline_tiles,
            view_mode: self.view.mode,
        }
    }

    fn apply_env_hooks(&mut self) {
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
        self.max_passes = env_u32("PENUMBRA_MAX_PASSES");
        self.timing.enabled = env_flag("PENUMBRA_TRACE_TIMING");
        if env_flag("PENUMBRA_TIMING_SCRIPT") {
            self.timing.enabled = true;
            self.timing.script_start = Some(Instant::now());
        }
    }

    /// Loads a scene file; on failure the error is shown and the current scene stays.
    pub fn open(&mut self, path: &Path) {
        match scene::load_scene_file(path) {
            Ok(s) => {
                self.model = Model {
                    exposure: self.model.exposure,
                    ..Model::new(s, Some(path.to_path_buf()))
                };
                self.scene_version += 1;
                self.error = None;
                self.notice = Some(format!("opened {}", path.display()));
            }
            Err(e) => self.error = Some(e.to_string()),
        }
    }

    fn default_name(&self, ext: &str) -> PathBuf {
        let stem = files::file_stem_safe(&self.model.scene.name);
        let dir = self
            .model
            .path
            .as_ref()
            .and_then(|p| p.parent())
            .filter(|d| !d.as_os_str().is_empty())
            .map(Path::to_path_buf)
            .or_else(|| std::env::current_dir().ok())
            .unwrap_or_default();
        dir.join(format!("{stem}-{}.{ext}", files::timestamp()))
    }

    fn scheme_copy_name(&self, scheme: &str) -> PathBuf {
        let s = files::file_stem_safe(scheme);
        match &self.model.path {
            Some(p) => {
                let stem = p
                    .file_stem()
                    .map_or("scene".into(), |s| s.to_string_lossy());
                p.with_file_name(format!("{stem}-{s}.toml"))
            }
            None => std::env::current_dir()
                .unwrap_or_default()
                .join(format!("seed-{s}.toml")),
        }
    }

    /// Starts asking for a PNG path (what Ctrl+S does).
    pub fn request_export_png(&mut self) {
        let p = self.default_name("png");
        self.files.request(Purpose::ExportPng, p);
    }

    /// Writes the image on screen as an 8-bit sRGB PNG with the settings in text chunks.
    pub fn export_png(&self, path: &Path) -> Result<(), image_io::WriteError> {
        let (w, h) = self.bridge.size();
        let text = [
            (
                "Software",
                format!("penumbra {}", env!("CARGO_PKG_VERSION")),
            ),
            ("penumbra:scene", self.scene_key()),
            (
                "penumbra:settings",
                format!(
                    "{} exposure={} spp_done={}",
                    self.model.settings.describe(),
                    self.model.exposure,
                    self.bridge.stats.spp_done
                ),
            ),
        ];
        image_io::write_png(
            path,
            w,
            h,
            self.bridge.display(),
            self.model.exposure,
            &text,
        )
    }

    /// Writes the linear image on screen as EXR.
    pub fn export_exr(&self, path: &Path) -> Result<(), image_io::WriteError> {
        let (w, h) = self.bridge.size();
        image_io::write_exr(path, w, h, self.bridge.display())
    }

    /// Writes a copy of the scene with the current colors added as scheme `name`.
    pub fn save_scheme(&mut self, name: &str, path: &Path) -> Result<(), String> {
        if let Some(orig) = &self.model.path {
            let same = match (orig.canonicalize(), path.canonicalize()) {
                (Ok(a), Ok(b)) => a == b,
                _ => orig == path,
            };
            if same {
                return Err(format!(
                    "{}: will not overwrite the original scene file; choose another name",
                    path.display()
                ));
            }
        }
        let scheme = self.model.scene.current_scheme(name);
        let mut copy = self.model.original.clone();
        copy.schemes.retain(|s| s.name != name);
        copy.schemes.push(scheme.clone());
        let text = scene::scene_to_toml(&copy, "Written by the penumbra previewer (save scheme).")?;
        image_io::write_atomically(path, |f| f.write_all(text.as_bytes()))
            .map_err(|e| e.to_string())?;
        // Offer the new scheme at once.
        for s in [&mut self.model.scene, &mut self.model.original] {
            s.schemes.retain(|s| s.name != name);
            s.schemes.push(scheme.clone());
        }
        Ok(())
    }

    fn do_action(&mut self, a: Action) {
        match a {
            Action::Reset => {
                let exposure = self.model.exposure;
                self.model = Model {
                    exposure,
                    ..Model::new(self.model.original.clone(), self.model.path.clone())
                };
            }
            Action::ResetCamera => self.model.scene.camera = self.model.original.camera.clone(),
            Action::SaveScheme(name) => {
                let p = self.scheme_copy_name(&name);
                self.files.request(Purpose::SaveScheme(name), p);
            }
        }
    }

    fn file_chosen(&mut self, purpose: Purpose, path: PathBuf) {
        let res = match &purpose {
            Purpose::Open => {
                self.open(&path);
                return;
            }
            Purpose::ExportPng => self.export_png(&path).map_err(|e| e.to_string()),
            Purpose::ExportExr => self.export_exr(&path).map_err(|e| e.to_string()),
            Purpose::SaveScheme(name) => self.save_scheme(name, &path),
        };
        match res {
            Ok(()) => self.notice = Some(format!("saved {}", path.display())),
            Err(e) => self.error = Some(e),
        }
    }

    fn handle_input(&mut self, ctx: &egui::Context) {
        // Read outside `ctx.input`: calling back into the context while it is locked deadlocks.
        let typing = ctx.egui_wants_keyboard_input();
        let (save, open, home, dropped) = ctx.input(|i| {
            (
                i.modifiers.command && i.key_pressed(egui::Key::S),
                i.modifiers.command && i.key_pressed(egui::Key::O),
                i.key_pressed(egui::Key::Home) && !typing,
                i.raw.dropped_files.first().map(|f| f.path().to_path_buf()),
            )
        });
        if save {
            self.request_export_png();
        }
        if open {
            self.files.request(Purpose::Open, self.default_open_dir());
        }
        if home {
            self.do_action(Action::ResetCamera);
        }
        if let Some(p) = dropped {
            self.open(&p);
        }
    }

    fn default_open_dir(&self) -> PathBuf {
        self.model
            .path
            .clone()
            .or_else(|| std::env::current_dir().ok().map(|d| d.join("scenes")))
            .unwrap_or_default()
    }

    /// Restarts the render if the model differs from what the running job was started from.
    fn sync_job(&mut self, moving: bool) {
        let now = Instant::now();
        if moving {
            self.last_motion = Some(now);
        }
        // Keep the reduced resolution a moment after the last motion event, so a wheel spin
        // or a slow drag does not bounce between full and reduced resolution.
        let in_motion = self
            .last_motion
            .is_some_and(|t| now.duration_since(t) < Duration::from_millis(150));
        let scale = if in_motion { 4 } else { 1 };
        let key = JobKey {
            settings: self.model.settings.clone(),
            materials: self.model.scene.materials.clone(),
            ambient: self.model.scene.ambient,
            camera: self.model.scene.camera.clone(),
            scale,
            scene_version: self.scene_version,
        };
        if self.running.as_ref() == Some(&key) {
            return;
        }
        let full = (self.model.settings.width, self.model.settings.height);
        let mut s = self.model.settings.clone();
        let plan = if scale > 1 {
            // While moving: a single cheap pass at a quarter of the resolution.
            s.width = full.0.div_ceil(scale);
            s.height = full.1.div_ceil(scale);
            s.spp = 1;
            s.light_samples = s.light_samples.min(4);
            vec![PassPlan::full(&s)]
        } else {
            let mut p = pass_plan(&s);
            if let Some(n) = self.max_passes {
                p.truncate(n.max(1) as usize);
            }
            p
        };
        let akey = (self.model.scene.camera.eye, s.light, self.scene_version);
        let accel = match &self.accel {
            Some((k, a)) if *k == akey => a.clone(),
            _ => {
                // Geometry is re-centred on the eye, so only a new eye, light set or scene
                // needs a new BVH; colors, samples and the model reuse it.
                let a = Arc::new(PreparedScene::new(&self.model.scene, s.light));
                self.accel = Some((akey, a.clone()));
                a
            }
        };
        let ctx = Arc::new(RenderContext::with_accel(&self.model.scene, &s, accel));
        let generation = self.bridge.start(ctx, plan, scale, full);
        self.timing.change = Some((generation, now, false, false));
        self.running = Some(key);
    }

    /// Draws the whole window (also what the kittest tests drive).
    pub fn ui(&mut self, ui: &mut egui::Ui) {
        let t0 = Instant::now();
        let ctx = ui.ctx().clone();
        self.handle_input(&ctx);
        self.run_timing_script(&ctx);
        let poll = self.bridge.poll(Duration::from_millis(6));
        let uploaded = self
            .view
            .upload(&ctx, &mut self.bridge, self.model.exposure);
        self.log_latency(uploaded, poll.finished);

        egui::Panel::top("toolbar").show(ui, |ui| self.toolbar(ui));
        egui::Panel::bottom("status").show(ui, |ui| self.status.ui(ui, &self.bridge.stats));
        let mut action = None;
        egui::Panel::left("controls")
            .resizable(true)
            .default_size(300.0)
            .show(ui, |ui| action = self.controls.ui(ui, &mut self.model));
        let mut moving = false;
        egui::CentralPanel::default().show(ui, |ui| {
            moving = self.view.ui(ui, &self.bridge, &mut self.model).moving;
        });
        if let Some(a) = action {
            self.do_action(a);
        }
        if let Some((purpose, path)) = self.files.ui(&ctx) {
            self.file_chosen(purpose, path);
        }
        self.sync_job(moving);

        // Keep frames coming while tiles can arrive; idle otherwise.
        if self.bridge.stats.finished.is_none()
            || self
                .last_motion
                .is_some_and(|t| t.elapsed() < Duration::from_millis(300))
        {
            ctx.request_repaint_after(Duration::from_millis(15));
        }
        self.frame_timing(t0);
    }

    fn toolbar(&mut self, ui: &mut egui::Ui) {
        ui.horizontal(|ui| {
            if ui
                .button("Open…")
                .on_hover_text("Open a scene file (Ctrl+O); you can also drop one on the window")
                .clicked()
            {
                self.files.request(Purpose::Open, self.default_open_dir());
            }
            if let Some(r) = self.recent.clone()
                && ui
                    .button(format!(
                        "Reopen {}",
                        r.file_name().map_or("".into(), |n| n.to_string_lossy())
                    ))
                    .on_hover_text(format!("Open {} (the last scene)", r.display()))
                    .clicked()
            {
                self.open(&r);
            }
            if ui
                .button("Export PNG…")
                .on_hover_text("Save the image as 8-bit sRGB PNG with the settings (Ctrl+S)")
                .clicked()
            {
                self.request_export_png();
            }
            if ui
                .button("Save EXR…")
                .on_hover_text("Save the linear image as OpenEXR (f32, no tone mapping)")
                .clicked()
            {
                let p = self.default_name("exr");
                self.files.request(Purpose::ExportExr, p);
            }
            ui.separator();
            let name = match &self.model.path {
                Some(p) => p.display().to_string(),
                None => "seed scene (embedded)".into(),
            };
            ui.label(name);
        });
        if let Some(e) = self.error.clone() {
            ui.horizontal(|ui| {
                ui.colored_label(
                    egui::Color32::from_rgb(255, 110, 100),
                    format!("Error: {e}"),
                );
                if ui.small_button("x").on_hover_text("Dismiss").clicked() {
                    self.error = None;
                }
            });
        } else if let Some(n) = self.notice.clone() {
            ui.horizontal(|ui| {
                ui.label(n);
                if ui.small_button("x").on_hover_text("Dismiss").clicked() {
                    self.notice = None;
                }
            });
        }
    }

    fn frame_timing(&mut self, t0: Instant) {
        if !self.timing.enabled {
            return;
        }
        let now = Instant::now();
        let t = &mut self.timing;
        let cpu = now - t0;
        t.frames += 1;
        t.cpu_sum += cpu;
        t.cpu_max = t.cpu_max.max(cpu);
        if let Some(l) = t.last_frame {
            let iv = t0 - l;
            t.interval_sum += iv;
            t.interval_max = t.interval_max.max(iv);
        }
        t.last_frame = Some(t0);
        let last = *t.last_report.get_or_insert(now);
        if now - last >= Duration::from_secs(2) && t.frames > 1 {
            eprintln!(
                "penumbra-timing: frames={} ui_cpu_mean={:.2}ms ui_cpu_max={:.2}ms frame_cpu_mean={:.2}ms frame_cpu_max={:.2}ms frame_interval_mean={:.2}ms frame_interval_max={:.2}ms tracing={}",
                t.frames,
                t.cpu_sum.as_secs_f64() * 1e3 / t.frames as f64,
                t.cpu_max.as_secs_f64() * 1e3,
                t.frame_cpu_sum * 1e3 / t.frame_cpu_n.max(1) as f64,
                t.frame_cpu_max * 1e3,
                t.interval_sum.as_secs_f64() * 1e3 / (t.frames - 1) as f64,
                t.interval_max.as_secs_f64() * 1e3,
                self.bridge.stats.finished.is_none()
            );
            *t = Timing {
                enabled: true,
                last_report: Some(now),
                last_frame: t.last_frame,
                change: t.change,
                script_start: t.script_start,
                script_step: t.script_step,
                ..Timing::default()
            };
        }
    }

    fn log_latency(&mut self, uploaded: usize, finished: bool) {
        let generation = self.bridge.generation();
        let stats = &self.bridge.stats;
        if let Some((g, at, first_seen, pass_seen)) = &mut self.timing.change
            && *g == generation
        {
            if self.timing.enabled && !*first_seen && uploaded > 0 && stats.first_tile.is_some() {
                *first_seen = true;
                eprintln!(
                    "penumbra-timing: gen={g} change->first_tiles_on_screen={:.1}ms",
                    at.elapsed().as_secs_f64() * 1e3
                );
            }
            // A pass's tiles are uploaded in the frame that polled its end.
            if self.timing.enabled && stats.first_pass.is_some() && *first_seen && !*pass_seen {
                *pass_seen = true;
                eprintln!(
                    "penumbra-timing: gen={g} change->full_first_pass_on_screen={:.1}ms",
                    at.elapsed().as_secs_f64() * 1e3
                );
            }
            if self.timing.enabled && stats.first_full_res_pass.is_some() && *pass_seen {
                eprintln!(
                    "penumbra-timing: gen={g} change->first_full_resolution_pass_on_screen={:.1}ms",
                    at.elapsed().as_secs_f64() * 1e3
                );
                self.timing.change = None;
            }
        }
        if finished {
            let converged = self.bridge.stats.converged();
            // Always logged: the screenshot script waits for this line.
            eprintln!(
                "penumbra: render finished gen={generation} converged={converged} | {}",
                status::StatusBar::text(&self.bridge.stats)
            );
        }
    }

    fn run_timing_script(&mut self, ctx: &egui::Context) {
        let Some(t0) = self.timing.script_start else {
            return;
        };
        let t = t0.elapsed().as_secs_f64();
        let step = self.timing.script_step;
        let at = [3.0, 6.0, 9.0, 12.0, 15.0];
        if step as usize >= at.len() {
            return;
        }
        // Keep frames coming until the last step, also when a render has finished and the
        // window would otherwise sleep.
        ctx.request_repaint_after(Duration::from_millis(100));
        if t < at[step as usize] {
            return;
        }
        self.timing.script_step += 1;
        match step {
            0 => {
                eprintln!("penumbra-timing: script: light_samples -> 20");
                self.model.settings.light_samples = 20;
            }
            1 => {
                eprintln!("penumbra-timing: script: hexahedron albedo -> gold");
                if let Some(m) = self.model.scene.materials.first_mut() {
                    m.albedo = glam::Vec3::new(0.85, 0.62, 0.2);
                }
            }
            2 => {
                eprintln!("penumbra-timing: script: light -> point");
                self.model.settings.light = LightMode::Point;
            }
            3 => {
                eprintln!("penumbra-timing: script: light -> area");
                self.model.settings.light = LightMode::Area;
            }
            _ => ctx.send_viewport_cmd(egui::ViewportCommand::Close),
        }
    }
}

impl eframe::App for PenumbraApp {
    fn ui(&mut self, ui: &mut egui::Ui, frame: &mut eframe::Frame) {
        if self.timing.enabled
            && let Some(c) = frame.info().cpu_usage
        {
            let t = &mut self.timing;
            t.frame_cpu_sum += c as f64;
            t.frame_cpu_max = t.frame_cpu_max.max(c as f64);
            t.frame_cpu_n += 1;
        }
        PenumbraApp::ui(self, ui);
    }

    fn save(&mut self, storage: &mut dyn eframe::Storage) {
        if !self.fresh {
            eframe::set_value(storage, STORAGE_KEY, &self.persisted());
        }
    }
}

/// Opens the previewer window on `path` (or the embedded seed scene) and runs until it closes.
pub fn run(path: Option<PathBuf>) -> anyhow::Result<()> {
    let fresh = env_flag("PENUMBRA_FRESH");
    let size = [
        env_u32("PENUMBRA_WINDOW_WIDTH").unwrap_or(1180) as f32,
        env_u32("PENUMBRA_WINDOW_HEIGHT").unwrap_or(720) as f32,
    ];
    let options = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_title("penumbra")
            .with_inner_size(size)
            .with_min_inner_size([480.0, 320.0])
            .with_drag_and_drop(true),
        // A fixed-size window for screenshots; otherwise the last window size comes back.
        persist_window: !fresh,
        ..Default::default()
    };
    eframe::run_native(
        "penumbra",
        options,
        Box::new(move |cc| {
            let mut app = PenumbraApp::from_env(path, cc.storage);
            let ctx = cc.egui_ctx.clone();
            app.bridge
                .set_waker(Arc::new(move || ctx.request_repaint()));
            Ok(Box::new(app))
        }),
    )
    .map_err(|e| anyhow::anyhow!("cannot open the previewer window: {e}"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use penumbra_core::render::DEFAULT_MIN_SPP;
    use std::collections::HashMap;

    #[derive(Default)]
    struct MemStorage(HashMap<String, String>);

    impl eframe::Storage for MemStorage {
        fn get_string(&self, key: &str) -> Option<String> {
            self.0.get(key).cloned()
        }
        fn set_string(&mut self, key: &str, value: String) {
            self.0.insert(key.to_string(), value);
        }
        fn remove_string(&mut self, key: &str) {
            self.0.remove(key);
        }
        fn flush(&mut self) {}
    }

    /// `ron` without the struct fields `names` (compact RON, as eframe writes it).
    fn without_fields(ron: &str, names: &[&str]) -> String {
        let mut s = ron.to_string();
        for name in names {
            let pat = format!("{name}:");
            let at = s
                .match_indices(&pat)
                .map(|(i, _)| i)
                .find(|&i| i > 0 && matches!(&s[i - 1..i], "(" | ","))
                .unwrap_or_else(|| panic!("no field {name} in {s}"));
            let mut depth = 0i32;
            let mut end = s.len();
            for (k, c) in s[at..].char_indices() {
                match c {
                    '(' | '[' | '{' => depth += 1,
                    ')' | ']' | '}' if depth == 0 => {
                        end = at + k;
                        break;
                    }
                    ')' | ']' | '}' => depth -= 1,
                    ',' if depth == 0 => {
                        end = at + k + 1; // the field and its comma
                        break;
                    }
                    _ => {}
                }
            }
            let mut start = at;
            if s[end - 1..end] != *"," && s[start - 1..start] == *"," {
                start -= 1; // the last field: drop the comma before it instead
            }
            s.replace_range(start..end, "");
        }
        s
    }

    #[test]
    fn state_saved_before_the_noise_threshold_existed_loads_with_the_previewer_default() {
        let mut app = PenumbraApp::new(scene::seed_scene(), None, 1);
        app.model.settings.light_samples = 9;
        app.model.settings.noise_threshold = 0.0;
        app.view.outline_tiles = false;
        let mut st = MemStorage::default();
        eframe::set_value(&mut st, STORAGE_KEY, &app.persisted());
        let new = st.0[STORAGE_KEY].clone();
        // What the build before the adaptive settings wrote: no version, no view mode, and
        // settings without the noise threshold, minimum samples and Russian roulette.
        let old = without_fields(
            &new,
            &[
                "version",
                "view_mode",
                "noise_threshold",
                "min_spp",
                "russian_roulette",
            ],
        );
        assert!(!old.contains("noise_threshold") && old.contains("light_samples:9"));
        let mut old_st = MemStorage::default();
        old_st.0.insert(STORAGE_KEY.to_string(), old.clone());
        let p = eframe::get_value::<Persisted>(&old_st, STORAGE_KEY)
            .unwrap_or_else(|| panic!("the old state does not load: {old}"));
        let mut back = PenumbraApp::new(scene::seed_scene(), None, 1);
        back.restore(p);
        let s = &back.model.settings;
        assert_eq!(s.light_samples, 9, "the old settings were restored");
        assert!(!back.view.outline_tiles);
        assert_eq!(s.noise_threshold, PREVIEW_NOISE_THRESHOLD);
        assert_eq!(s.min_spp, DEFAULT_MIN_SPP);
        assert!(!s.russian_roulette);
        assert_eq!(back.view.mode, view::ViewMode::Image);

        // The current format keeps the user's choices, "off" included.
        app.view.mode = view::ViewMode::Class;
        app.model.settings.russian_roulette = true;
        eframe::set_value(&mut st, STORAGE_KEY, &app.persisted());
        let p = eframe::get_value::<Persisted>(&st, STORAGE_KEY).expect("the state loads");
        let mut back = PenumbraApp::new(scene::seed_scene(), None, 1);
        back.restore(p);
        assert_eq!(back.model.settings.noise_threshold, 0.0);
        assert!(back.model.settings.russian_roulette);
        assert_eq!(back.view.mode, view::ViewMode::Class);
    }

    #[test]
    fn a_new_model_starts_adaptive_and_reset_keeps_it_so() {
        let mut app = PenumbraApp::new(scene::seed_scene(), None, 1);
        assert_eq!(app.model.settings.noise_threshold, PREVIEW_NOISE_THRESHOLD);
        app.model.settings.noise_threshold = 0.05;
        app.do_action(Action::Reset);
        assert_eq!(app.model.settings.noise_threshold, PREVIEW_NOISE_THRESHOLD);
    }
}
