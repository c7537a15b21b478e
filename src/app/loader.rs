//! Off the UI thread: reading a scene or model file and building its acceleration structure
//! (seconds for a million triangles), with the stage for the progress indicator and a cancel.
//! The UI thread only polls; it never waits.

use crossbeam_channel::{Receiver, TryRecvError, bounded};
use penumbra_core::prepared::PreparedScene;
use penumbra_core::scene::{self, LightMode, Scene};
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU8, Ordering};
use std::time::{Duration, Instant};

/// Where a load stands.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stage {
    /// Reading and checking the file (and its model files).
    Reading,
    /// Building the BVH and the shadow analysis.
    Building,
}

/// What a finished job hands back.
pub enum Loaded {
    /// A scene opened from `path`, with its structure for `light`.
    Scene {
        /// The scene.
        scene: Box<Scene>,
        /// Its file.
        path: PathBuf,
        /// Light set the structure was built for.
        light: LightMode,
        /// The structure.
        accel: Arc<PreparedScene>,
    },
    /// A structure for the current scene (`version`) and `light`.
    Accel {
        /// Scene version it was built for.
        version: u64,
        /// Light set.
        light: LightMode,
        /// The structure.
        accel: Arc<PreparedScene>,
    },
    /// The file could not be opened.
    Failed(String),
}

struct Job {
    what: String,
    started: Instant,
    stage: Arc<AtomicU8>,
    cancel: Arc<AtomicBool>,
    rx: Receiver<Loaded>,
    /// Whether this job opens a file (else it builds for the current scene).
    opens: bool,
}

/// At most one job at a time; a new request cancels the old one.
#[derive(Default)]
pub struct Loader {
    job: Option<Job>,
}

impl Loader {
    /// Starts opening `path`, building for the light set the scene's defaults pick.
    pub fn open(&mut self, path: PathBuf) {
        let what = path.file_name().map_or_else(
            || path.display().to_string(),
            |n| n.to_string_lossy().to_string(),
        );
        self.spawn(what, true, move |stage, cancel| {
            let scene = match scene::open_scene(&path) {
                Ok(s) => s,
                Err(e) => return Some(Loaded::Failed(e.to_string())),
            };
            if cancel.load(Ordering::Relaxed) {
                return None;
            }
            stage.store(Stage::Building as u8, Ordering::Relaxed);
            let light = scene.defaults.light;
            let accel = Arc::new(PreparedScene::new(&scene, light));
            Some(Loaded::Scene {
                scene: Box::new(scene),
                path,
                light,
                accel,
            })
        });
    }

    /// Starts building the structure of `scene` (version `version`) for `light`.
    pub fn build(&mut self, scene: Scene, version: u64, light: LightMode) {
        self.spawn(scene.name.clone(), false, move |stage, _| {
            stage.store(Stage::Building as u8, Ordering::Relaxed);
            let accel = Arc::new(PreparedScene::new(&scene, light));
            Some(Loaded::Accel {
                version,
                light,
                accel,
            })
        });
    }

    fn spawn(
        &mut self,
        what: String,
        opens: bool,
        work: impl FnOnce(&AtomicU8, &AtomicBool) -> Option<Loaded> + Send + 'static,
    ) {
        self.cancel();
        let (tx, rx) = bounded(1);
        let stage = Arc::new(AtomicU8::new(Stage::Reading as u8));
        let cancel = Arc::new(AtomicBool::new(false));
        let (s, c) = (stage.clone(), cancel.clone());
        let spawned = std::thread::Builder::new()
            .name("penumbra-loader".into())
            .spawn(move || {
                // A panic in the loader (a bug) becomes an error message, not a hung window.
                let out = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| work(&s, &c)))
                    .unwrap_or_else(|_| {
                        Some(Loaded::Failed("internal error while loading".into()))
                    });
                if let Some(out) = out
                    && !c.load(Ordering::Relaxed)
                {
                    let _ = tx.send(out);
                }
            });
        // Without a thread, the job is its own error.
        let rx = match spawned {
            Ok(_) => rx,
            Err(e) => {
                let (tx, rx) = bounded(1);
                let _ = tx.send(Loaded::Failed(format!(
                    "cannot start the loader thread: {e}"
                )));
                rx
            }
        };
        self.job = Some(Job {
            what,
            started: Instant::now(),
            stage,
            cancel,
            rx,
            opens,
        });
    }

    /// Drops the running job (its thread finishes on its own; its result is thrown away).
    pub fn cancel(&mut self) {
        if let Some(j) = self.job.take() {
            j.cancel.store(true, Ordering::Relaxed);
        }
    }

    /// The finished job's result, if one has finished.
    pub fn poll(&mut self) -> Option<Loaded> {
        let j = self.job.as_ref()?;
        match j.rx.try_recv() {
            Ok(l) => {
                self.job = None;
                Some(l)
            }
            Err(TryRecvError::Empty) => None,
            Err(TryRecvError::Disconnected) => {
                self.job = None;
                None
            }
        }
    }

    /// Whether a job runs.
    pub fn busy(&self) -> bool {
        self.job.is_some()
    }

    /// Whether the running job opens a file.
    pub fn opening(&self) -> bool {
        self.job.as_ref().is_some_and(|j| j.opens)
    }

    /// Waits up to `timeout` for the running job (tests and scripts; the window never does).
    pub fn wait(&mut self, timeout: Duration) -> Option<Loaded> {
        let j = self.job.as_ref()?;
        let r = j.rx.recv_timeout(timeout).ok();
        if r.is_some() {
            self.job = None;
        }
        r
    }

    /// "Reading bunny-1m.toml… 1.2 s" for the progress indicator.
    pub fn status(&self) -> Option<String> {
        let j = self.job.as_ref()?;
        let stage = if j.stage.load(Ordering::Relaxed) == Stage::Building as u8 {
            "Building the acceleration structure for"
        } else {
            "Reading"
        };
        Some(format!(
            "{stage} {}… {:.1} s",
            j.what,
            j.started.elapsed().as_secs_f64()
        ))
    }
}
