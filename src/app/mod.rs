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
//! `PENUMBRA_VIEW=image|samples|class` picks the view mode, `PENUMBRA_TONE=clip|aces` the tone
//! curve, `PENUMBRA_VIEWS=A,B` adds camera bookmarks of the start camera (Camera section open),
//! `PENUMBRA_REGION=X,Y,W,H` sets a render region, `PENUMBRA_GI=path|radiosity`
//! global illumination, `PENUMBRA_MAX_PASSES=N` stops after
//! N passes (a mid-convergence state), `PENUMBRA_FRESH=1` ignores and does not write the saved
//! state, `PENUMBRA_THREADS=N` sets the tracing threads,
//! `PENUMBRA_TRACE_TIMING=1` logs frame times and latencies to stderr, `PENUMBRA_TIMING_SCRIPT=1`
//! makes a few timed changes and quits (for measurements), `PENUMBRA_NO_DIALOG=1` always uses
//! the in-window path field instead of the system file dialog.

pub mod bridge;
pub mod controls;
mod export;
pub mod files;
pub mod final_render;
pub mod history;
mod hooks;
pub mod loader;
pub mod model;
pub mod orbit;
mod persist;
pub mod status;
mod timing;
mod toolbar;
pub mod view;

pub use hooks::default_threads;
pub use model::{Action, Model, PREVIEW_NOISE_THRESHOLD};

use bridge::Bridge;
use files::{Files, Purpose};
use hooks::{env_flag, env_u32};
use penumbra_core::prepared::PreparedScene;
use penumbra_core::render::{PassPlan, RenderContext, RenderSettings, Reshade, pass_plan};
use penumbra_core::scene::{self, LightMode, Material, Scene};
use persist::{Persisted, STORAGE_KEY};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};
use timing::Timing;

/// Scenes of at most this many triangles build their acceleration structure on the UI thread
/// (well under a frame); larger ones in the background.
const SYNC_BUILD_MAX: usize = 2048;

/// Everything the running job was started from; a difference means "restart".
#[derive(Clone, Debug, PartialEq)]
struct JobKey {
    settings: RenderSettings,
    materials: Vec<Material>,
    ambient: f32,
    camera: scene::Camera,
    scale: u32,
    scene_version: u64,
    region: Option<penumbra_core::render::Tile>,
}

/// What a new job must trace again for, said in the status bar (None: nothing to say, e.g.
/// the camera came to rest).
fn what_changed(old: &JobKey, new: &JobKey) -> Option<String> {
    let (a, b) = (&old.settings, &new.settings);
    let what = if old.scene_version != new.scene_version {
        "a new scene"
    } else if old.scale != new.scale {
        return None;
    } else if old.camera != new.camera {
        "the camera moved"
    } else if old.region != new.region {
        "the render region changed"
    } else if a.light != b.light {
        "the lights switched"
    } else if a.model != b.model {
        "the shading model changed"
    } else if a.light_samples != b.light_samples {
        "the light samples changed"
    } else if a.spp != b.spp || a.noise_threshold != b.noise_threshold || a.min_spp != b.min_spp {
        "the pixel samples changed"
    } else if a.sampler != b.sampler {
        "the sampler changed"
    } else if a.light_integrator != b.light_integrator {
        "the light integrator changed"
    } else if a.gi != b.gi {
        "global illumination was switched"
    } else if a.max_depth != b.max_depth {
        "the reflection depth changed"
    } else if a.russian_roulette != b.russian_roulette {
        "Russian roulette was switched"
    } else if a != b {
        "the render settings changed"
    } else {
        return None;
    };
    Some(what.to_string())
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
    accel: Option<((LightMode, u64), Arc<PreparedScene>)>,
    scene_version: u64,
    last_motion: Option<Instant>,
    max_passes: Option<u32>,
    fresh: bool,
    timing: Timing,
    /// Opening files and building acceleration structures, off the UI thread.
    pub loader: loader::Loader,
    /// Saved state waiting for the scene it belongs to (the start-up file still loading).
    pending_restore: Option<Persisted>,
    /// The environment hooks are applied again once the start-up file has loaded (they set
    /// the loaded scene's settings, not the placeholder's).
    hooks_after_load: bool,
    /// Undo and redo of material and scheme edits.
    pub history: history::History,
    history_version: u64,
    /// An export just written from an unconverged image, offered again for when it converges.
    pub export_offer: Option<(Purpose, PathBuf)>,
    /// An export to write once the image on screen has converged.
    pub export_pending: Option<(Purpose, PathBuf)>,
    /// The keyboard shortcuts window is open (F1 or ?).
    pub show_help: bool,
    /// The "Render final" window is open.
    pub show_final: bool,
    /// Samples per pixel of the final render.
    pub final_spp: u32,
    /// The final render under way, if any.
    pub final_render: Option<final_render::FinalRender>,
    /// Said when most camera rays hit surfaces from behind (the eye inside a wall or outside a
    /// closed room), for the camera it was computed for.
    pub camera_hint: Option<String>,
    hint_camera: Option<scene::Camera>,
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
            loader: loader::Loader::default(),
            pending_restore: None,
            hooks_after_load: false,
            history: history::History::default(),
            history_version: 0,
            export_offer: None,
            export_pending: None,
            show_help: false,
            show_final: false,
            final_spp: 256,
            final_render: None,
            camera_hint: None,
            hint_camera: None,
        }
    }

    /// The app as the binary starts it: `path` (loaded in the background) or the seed scene,
    /// saved state and the environment hooks applied.
    pub fn from_env(path: Option<PathBuf>, storage: Option<&dyn eframe::Storage>) -> PenumbraApp {
        let mut app = PenumbraApp::new(scene::seed_scene(), None, default_threads());
        app.fresh = env_flag("PENUMBRA_FRESH");
        let saved = storage
            .filter(|_| !app.fresh)
            .and_then(|s| eframe::get_value::<Persisted>(s, STORAGE_KEY));
        match path {
            Some(p) => {
                app.pending_restore = saved;
                app.hooks_after_load = true;
                app.loader.open(p);
            }
            None => {
                if let Some(p) = saved {
                    app.restore(p);
                }
            }
        }
        app.apply_env_hooks();
        if let Some(r) = app.recent.clone() {
            app.files.remember(&r);
        }
        app
    }

    /// Starts opening a scene or model file in the background; the current scene stays
    /// until it has loaded (on failure the error is shown and it stays for good).
    pub fn open(&mut self, path: &Path) {
        self.loader.open(path.to_path_buf());
        self.error = None;
        self.notice = None;
    }

    /// [`PenumbraApp::open`], waiting for the result (tests).
    pub fn open_and_wait(&mut self, path: &Path) {
        self.open(path);
        if let Some(l) = self.loader.wait(Duration::from_secs(300)) {
            self.apply_loaded(l);
        }
    }

    /// Takes what the loader finished.
    fn apply_loaded(&mut self, l: loader::Loaded) {
        match l {
            loader::Loaded::Scene {
                scene,
                path,
                light,
                accel,
            } => {
                let warnings = scene.warnings.clone();
                let triangles = scene.surface_count();
                self.model = Model {
                    exposure: self.model.exposure,
                    tone: self.model.tone,
                    ..Model::new(*scene, Some(path.clone()))
                };
                self.scene_version += 1;
                self.accel = Some(((light, self.scene_version), accel));
                self.files.remember(&path);
                self.error = None;
                let mut notice = format!("opened {} ({triangles} triangles)", path.display());
                for w in &warnings {
                    notice.push_str(&format!("\nwarning: {w}"));
                }
                self.notice = Some(notice);
                if let Some(p) = self.pending_restore.take() {
                    self.restore(p);
                }
                if std::mem::take(&mut self.hooks_after_load) {
                    self.apply_env_hooks();
                }
            }
            loader::Loaded::Accel {
                version,
                light,
                accel,
            } => {
                if version == self.scene_version {
                    self.accel = Some(((light, version), accel));
                }
            }
            loader::Loaded::Failed(e) => {
                self.pending_restore = None;
                self.hooks_after_load = false;
                self.error = Some(e);
            }
        }
    }

    fn do_action(&mut self, a: Action) {
        match a {
            Action::Reset => {
                self.model = Model::new(self.model.original.clone(), self.model.path.clone());
            }
            Action::ResetCamera => self.model.scene.camera = self.model.original.camera.clone(),
            Action::FrameScene => {
                let scene = &self.model.scene;
                let points = scene.surfaces().flat_map(|(v, _)| v).chain(
                    scene
                        .area_lights
                        .iter()
                        .flat_map(|l| l.triangles.iter().flatten().copied()),
                );
                let mut cam = scene.camera.clone();
                if orbit::frame(&mut cam, points) {
                    self.model.scene.camera = cam;
                }
            }
            Action::AddView(name) => {
                let v = scene::NamedView::of(&name, &self.model.scene.camera);
                for s in [&mut self.model.scene, &mut self.model.original] {
                    s.views.retain(|x| x.name != name);
                    s.views.push(v.clone());
                    s.views.sort_by(|a, b| a.name.cmp(&b.name));
                }
            }
            Action::SaveViews => {
                let p = self.scheme_copy_name("views");
                self.files.request(Purpose::SaveViews, p);
            }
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
            Purpose::SaveViews => self.save_copy(&path, self.model.original.clone()),
            Purpose::RenderFinal => {
                self.start_final(path);
                return;
            }
        };
        self.export_offer = None;
        match res {
            Ok(()) if purpose.is_export() && !self.bridge.stats.converged() => {
                let s = &self.bridge.stats;
                self.notice = Some(format!(
                    "saved {}: not converged ({}/{} spp{}); the render is still running",
                    path.display(),
                    s.spp_done,
                    s.spp_target,
                    if s.spp_done == 0 { ", a preview" } else { "" }
                ));
                self.export_offer = Some((purpose, path));
            }
            Ok(()) => self.notice = Some(format!("saved {}", path.display())),
            Err(e) => self.error = Some(e),
        }
    }

    /// Writes the export waiting for convergence once the image on screen has converged.
    fn finish_pending_export(&mut self) {
        if !self.bridge.stats.converged() {
            return;
        }
        let Some((purpose, path)) = self.export_pending.take() else {
            return;
        };
        let res = match purpose {
            Purpose::ExportPng => self.export_png(&path),
            Purpose::ExportExr => self.export_exr(&path),
            _ => return,
        };
        match res {
            Ok(()) => {
                self.notice = Some(format!(
                    "saved {} (converged, {} spp)",
                    path.display(),
                    self.bridge.stats.spp_done
                ))
            }
            Err(e) => self.error = Some(e.to_string()),
        }
    }

    fn handle_input(&mut self, ctx: &egui::Context) {
        // Read outside `ctx.input`: calling back into the context while it is locked deadlocks.
        let typing = ctx.egui_wants_keyboard_input();
        let (save, open, home, dropped, undo, redo, settled) = ctx.input(|i| {
            let z = i.modifiers.command && i.key_pressed(egui::Key::Z) && !typing;
            (
                i.modifiers.command && i.key_pressed(egui::Key::S),
                i.modifiers.command && i.key_pressed(egui::Key::O),
                i.key_pressed(egui::Key::Home) && !typing,
                i.raw.dropped_files.first().map(|f| f.path().to_path_buf()),
                z && !i.modifiers.shift,
                (z && i.modifiers.shift)
                    || (i.modifiers.command && i.key_pressed(egui::Key::Y) && !typing),
                !i.pointer.any_down() && !typing,
            )
        });
        // Single keys act only when no text field has the keyboard and no modifier is held.
        let plain = |i: &egui::InputState, k| !typing && i.modifiers.is_none() && i.key_pressed(k);
        let (export_exr, frame, help, escape, mode) = ctx.input(|i| {
            (
                i.modifiers.command && i.key_pressed(egui::Key::E),
                plain(i, egui::Key::F),
                plain(i, egui::Key::F1)
                    || (!typing
                        && i.events
                            .iter()
                            .any(|e| matches!(e, egui::Event::Text(t) if t == "?"))),
                i.key_pressed(egui::Key::Escape),
                [
                    (egui::Key::Num1, view::ViewMode::Image),
                    (egui::Key::Num2, view::ViewMode::Samples),
                    (egui::Key::Num3, view::ViewMode::Class),
                ]
                .into_iter()
                .find(|(k, _)| plain(i, *k))
                .map(|(_, m)| m),
            )
        });
        if help {
            self.show_help = !self.show_help;
        } else if escape {
            self.show_help = false;
        }
        if export_exr {
            let p = self.default_name("exr");
            self.files.request(Purpose::ExportExr, p);
        }
        if frame {
            self.do_action(Action::FrameScene);
        }
        if let Some(m) = mode {
            self.view.mode = m;
        }
        if self.history_version != self.scene_version {
            self.history.clear();
            self.history_version = self.scene_version;
        }
        let looks = (&self.model.scene.materials[..], self.model.scene.ambient);
        self.history.observe(looks, settled);
        let step = if undo {
            self.history.undo(looks)
        } else if redo {
            self.history.redo(looks)
        } else {
            None
        };
        if let Some((materials, ambient)) = step {
            self.model.scene.materials = materials;
            self.model.scene.ambient = ambient;
        }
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
        if self.loader.opening() {
            return; // the scene is about to be replaced
        }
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
            region: self.model.region,
        };
        if self.running.as_ref() == Some(&key) {
            return;
        }
        // Only materials or ambient changed: re-shade the image on screen from the deep
        // framebuffer (no ray) when it can; else retrace, showing it re-shaded meanwhile.
        let mut retrace_reason = None;
        if let Some(run) = &self.running
            && run.scale == 1
            && scale == 1
            && run.settings == key.settings
            && run.camera == key.camera
            && run.scene_version == key.scene_version
            && run.region == key.region
        {
            let r = self.reshade_params();
            match self.bridge.reshade(&r) {
                Ok(_) => {
                    self.timing.reshaded = Some(now);
                    self.running = Some(key);
                    return;
                }
                Err(why) => {
                    self.bridge.reshade_approximately(&r, &why);
                    retrace_reason = Some(why);
                }
            }
        } else if let Some(run) = &self.running
            && scale == 1
        {
            retrace_reason = what_changed(run, &key);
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
            // Right after the camera stops the screen already shows a quarter-resolution
            // image of this view (the last motion preview): the blocky preview would only
            // repeat it, so the full-resolution passes start at once.
            // (A region's previews would paint blocks around it: its full passes come quickly.)
            if self.running.as_ref().is_some_and(|r| r.scale > 1) || self.model.region.is_some() {
                p.retain(|pass| pass.scale <= 1);
            }
            if let Some(n) = self.max_passes {
                p.truncate(n.max(1) as usize);
            }
            p
        };
        let akey = (s.light, self.scene_version);
        let accel = match &self.accel {
            Some((k, a)) if *k == akey => a.clone(),
            _ => {
                // Only a new light set or scene needs a new BVH; the camera, colors, samples
                // and the model reuse it (its local origin stays where the eye first was).
                // A big one is built in the background (the old image stays meanwhile); a
                // small one takes less than a frame.
                if self.model.scene.surface_count() <= SYNC_BUILD_MAX {
                    let a = Arc::new(PreparedScene::new(&self.model.scene, s.light));
                    self.accel = Some((akey, a.clone()));
                    a
                } else {
                    if !self.loader.busy() {
                        self.loader
                            .build(self.model.scene.clone(), self.scene_version, s.light);
                    }
                    return;
                }
            }
        };
        self.update_camera_hint(&accel);
        let mut ctx = RenderContext::with_accel(&self.model.scene, &s, accel);
        ctx.region = self.model.region;
        if scale == 1 {
            // Full-resolution jobs keep the deep framebuffer, so color edits re-shade.
            // (Not under global illumination: a color change then retraces.)
            ctx.deep = ctx.deep_layout().ok();
        }
        let generation = self.bridge.start(Arc::new(ctx), plan, scale, full);
        self.bridge.stats.retrace = retrace_reason;
        self.timing.change = Some((generation, now, false, false));
        self.running = Some(key);
    }

    /// Checks, once per camera, whether most of the view sees surfaces from behind.
    fn update_camera_hint(&mut self, accel: &PreparedScene) {
        let cam = &self.model.scene.camera;
        if self.hint_camera.as_ref() == Some(cam) {
            return;
        }
        let (back, hit) = penumbra_core::render::back_face_share(accel, cam, 12);
        // Of the rays that hit anything: a model seen from outside its bounds hits little but
        // front faces; a closed room seen from outside hits only back faces.
        let share = if hit > 0.0 { back / hit } else { 0.0 };
        self.camera_hint = (share > 0.5).then(|| {
            format!(
                "{:.0} % of what the camera sees, it sees from behind: the eye is inside a wall \
                 or outside a closed room (Home: the scene's camera, F: frame the scene)",
                share * 100.0
            )
        });
        self.hint_camera = Some(cam.clone());
    }

    /// The re-shade parameters of the model's scene and settings.
    fn reshade_params(&self) -> Reshade {
        Reshade::from_scene(&self.model.scene, &self.model.settings)
    }

    /// Draws the whole window (also what the kittest tests drive).
    pub fn ui(&mut self, ui: &mut egui::Ui) {
        let t0 = Instant::now();
        let ctx = ui.ctx().clone();
        // The color pickers' numbers as the materials hold them: linear RGB in [0, 1].
        if ctx.global_style().visuals.numeric_color_space != egui::style::NumericColorSpace::Linear
        {
            ctx.all_styles_mut(|s| {
                s.visuals.numeric_color_space = egui::style::NumericColorSpace::Linear
            });
        }
        self.handle_input(&ctx);
        if let Some(l) = self.loader.poll() {
            self.apply_loaded(l);
        }
        self.run_timing_script(&ctx);
        let poll = self.bridge.poll(Duration::from_millis(6));
        self.finish_pending_export();
        let uploaded =
            self.view
                .upload(&ctx, &mut self.bridge, self.model.exposure, self.model.tone);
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
        self.loading_ui(&ctx);
        self.help_ui(&ctx);
        self.final_ui(&ctx);
        self.sync_job(moving);
        if let Some(at) = self.timing.reshaded.take() {
            // The re-shaded image goes up in this frame (egui applies texture changes at its
            // end), not the next one.
            self.view
                .upload(&ctx, &mut self.bridge, self.model.exposure, self.model.tone);
            if self.timing.enabled {
                eprintln!(
                    "penumbra-timing: reshade frame_start->image_uploaded={:.2}ms change->image_uploaded={:.2}ms reshade={:.2}ms",
                    t0.elapsed().as_secs_f64() * 1e3,
                    at.elapsed().as_secs_f64() * 1e3,
                    self.bridge
                        .stats
                        .reshade
                        .map_or(0.0, |r| r.took.as_secs_f64() * 1e3)
                );
            }
        }

        // Keep frames coming while tiles or a loaded scene can arrive; idle otherwise. At the
        // display's pace while the user interacts; every 50 ms while only tiles arrive (a frame
        // drawn by a software renderer takes CPU from the tracer).
        let interacting = self
            .last_motion
            .is_some_and(|t| t.elapsed() < Duration::from_millis(300));
        if interacting || self.loader.busy() {
            ctx.request_repaint_after(Duration::from_millis(15));
        } else if self.bridge.stats.finished.is_none() {
            ctx.request_repaint_after(Duration::from_millis(50));
        }
        self.frame_timing(t0);
    }
}

/// The keyboard shortcuts, as the help window lists them.
pub const SHORTCUTS: &[(&str, &str)] = &[
    ("Ctrl+O", "open a scene or model file"),
    ("Ctrl+S", "export the image as PNG"),
    ("Ctrl+E", "save the linear image as EXR"),
    (
        "Ctrl+Z / Ctrl+Shift+Z, Ctrl+Y",
        "undo / redo color, ks and scheme edits",
    ),
    ("F", "frame the scene (keep the view direction)"),
    ("Home", "back to the scene file's camera"),
    (
        "1 / 2 / 3",
        "view the image / samples per pixel / shadow classes",
    ),
    (
        "drag / right or middle drag / wheel",
        "orbit / pan / dolly the camera",
    ),
    ("Escape", "close a dialog or this window; cancel a load"),
    ("F1 or ?", "show or hide this list"),
];

impl PenumbraApp {
    /// Starts the final render of the current scene and settings at `final_spp` into `path`
    /// (the preview is left as it is).
    pub fn start_final(&mut self, path: PathBuf) {
        let mut s = self.model.settings.clone();
        s.spp = self.final_spp.max(1);
        self.final_render = Some(final_render::FinalRender::start(
            self.model.scene.clone(),
            s,
            default_threads(),
            path,
            self.model.exposure,
            self.model.tone,
        ));
        self.show_final = true;
    }

    /// The "Render final" window: the sample count and a file, then progress and Cancel.
    fn final_ui(&mut self, ctx: &egui::Context) {
        if let Some(f) = &mut self.final_render
            && let Some(outcome) = f.finished()
        {
            match outcome {
                Ok(n) => self.notice = Some(n),
                Err(e) => self.error = Some(format!("final render: {e}")),
            }
            self.final_render = None;
        }
        if !self.show_final {
            return;
        }
        let mut open = true;
        let mut choose = false;
        egui::Window::new("Render final")
            .open(&mut open)
            .collapsible(false)
            .resizable(false)
            .show(ctx, |ui| match &self.final_render {
                Some(f) => {
                    ui.label(format!("{} spp into {}", f.spp, f.path.display()));
                    ui.add(egui::ProgressBar::new(f.progress()).show_percentage());
                    ui.label(format!("{:.1} s", f.started.elapsed().as_secs_f64()));
                    if ui
                        .button("Cancel")
                        .on_hover_text("Stop; nothing is written")
                        .clicked()
                    {
                        f.cancel();
                    }
                    ctx.request_repaint_after(Duration::from_millis(100));
                }
                None => {
                    ui.label(
                        "The scene and settings as they are now, at this many samples per \
                         pixel, into a file (PNG, or EXR by its name), as `penumbra render` \
                         renders them; the preview stays.",
                    );
                    ui.add(
                        egui::Slider::new(&mut self.final_spp, 1..=4096)
                            .logarithmic(true)
                            .text("Final samples per pixel"),
                    );
                    choose = ui.button("Choose file and render…").clicked();
                }
            });
        if choose {
            let p = self.default_name("png");
            self.files.request(Purpose::RenderFinal, p);
        }
        if !open {
            self.show_final = false;
        }
    }

    /// The keyboard shortcuts window (F1 or ?).
    fn help_ui(&mut self, ctx: &egui::Context) {
        let mut open = self.show_help;
        egui::Window::new("Keyboard shortcuts")
            .open(&mut open)
            .collapsible(false)
            .resizable(false)
            .anchor(egui::Align2::CENTER_CENTER, [0.0, 0.0])
            .show(ctx, |ui| {
                egui::Grid::new("shortcuts").num_columns(2).show(ui, |ui| {
                    for (keys, what) in SHORTCUTS {
                        ui.strong(*keys);
                        ui.label(*what);
                        ui.end_row();
                    }
                });
            });
        self.show_help = open;
    }

    /// The progress window while a file loads or a structure builds, with a cancel.
    fn loading_ui(&mut self, ctx: &egui::Context) {
        let Some(status) = self.loader.status() else {
            return;
        };
        let mut cancel = false;
        egui::Window::new("Loading")
            .collapsible(false)
            .resizable(false)
            .anchor(egui::Align2::CENTER_CENTER, [0.0, 0.0])
            .show(ctx, |ui| {
                ui.horizontal(|ui| {
                    ui.spinner();
                    ui.label(status);
                });
                cancel = ui
                    .button("Cancel")
                    .on_hover_text("Stop waiting and keep the current scene (Escape)")
                    .clicked()
                    || ui.input(|i| i.key_pressed(egui::Key::Escape));
            });
        if cancel {
            let opening = self.loader.opening();
            self.loader.cancel();
            self.pending_restore = None;
            self.hooks_after_load = false;
            self.notice = Some(if opening {
                "loading cancelled; the current scene stays".into()
            } else {
                // Back to the light set the current structure serves (else it would restart).
                if let Some(((light, _), _)) = &self.accel {
                    self.model.settings.light = *light;
                }
                "cancelled; the light set stays".into()
            });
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

    #[test]
    fn a_new_model_starts_adaptive_and_reset_keeps_it_so() {
        let mut app = PenumbraApp::new(scene::seed_scene(), None, 1);
        assert_eq!(app.model.settings.noise_threshold, PREVIEW_NOISE_THRESHOLD);
        app.model.settings.noise_threshold = 0.05;
        app.do_action(Action::Reset);
        assert_eq!(app.model.settings.noise_threshold, PREVIEW_NOISE_THRESHOLD);
    }
}
