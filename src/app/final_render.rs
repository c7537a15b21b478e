//! "Render final": the current scene and settings at a chosen sample count, rendered to a file
//! in the background as `penumbra render` renders them (its own acceleration structure and the
//! command line's pass plan, so the file equals the command line's bit for bit), while the
//! preview stays as it is.

use penumbra_core::image_io::{self, ToneCurve};
use penumbra_core::render::{
    PassPlan, RenderContext, RenderEvent, RenderSettings, final_plan, tiles,
};
use penumbra_core::scene::Scene;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::thread::JoinHandle;
use std::time::Instant;

/// A final render under way.
pub struct FinalRender {
    /// The file being written.
    pub path: PathBuf,
    /// Samples per pixel asked for.
    pub spp: u32,
    /// When it started.
    pub started: Instant,
    done: Arc<AtomicU64>,
    total: u64,
    stop: Arc<AtomicBool>,
    handle: Option<JoinHandle<Result<String, String>>>,
}

impl FinalRender {
    /// Starts rendering `scene` with `settings` (their `spp` the final count) on `threads`
    /// threads into `path`: a PNG (with `exposure` and `tone`, settings in its text chunk) or,
    /// for a `.exr` name, the linear image.
    pub fn start(
        scene: Scene,
        settings: RenderSettings,
        threads: usize,
        path: PathBuf,
        exposure: f32,
        tone: ToneCurve,
    ) -> FinalRender {
        let plan = final_plan(&settings);
        let weights = pass_weights(&plan);
        let pixels = image_pixels(settings.width, settings.height);
        let total = pixels * weights.iter().sum::<u64>();
        let done = Arc::new(AtomicU64::new(0));
        let stop = Arc::new(AtomicBool::new(false));
        let (d, st, p) = (done.clone(), stop.clone(), path.clone());
        let spp = settings.spp;
        let handle = std::thread::Builder::new()
            .name("penumbra-final".into())
            .spawn(move || {
                let ctx = Arc::new(RenderContext::new(&scene, &settings));
                let t0 = Instant::now();
                let (film, _) = penumbra_core::render::run_to_film_until(
                    ctx,
                    plan,
                    threads,
                    |ev| {
                        match ev {
                            RenderEvent::Tile(t) => {
                                let w = weights.get(t.pass as usize).copied().unwrap_or(0);
                                d.fetch_add(w * (t.tile.w * t.tile.h) as u64, Ordering::Relaxed);
                            }
                            // Tiles whose pixels have all stopped send nothing: a finished
                            // pass counts in full.
                            RenderEvent::PassDone { pass, .. } => {
                                let upto =
                                    pixels * weights.iter().take(*pass as usize + 1).sum::<u64>();
                                d.fetch_max(upto, Ordering::Relaxed);
                            }
                            RenderEvent::Finished { .. } => {}
                        }
                    },
                    &st,
                )
                .ok_or("cancelled")?;
                let secs = t0.elapsed().as_secs_f64();
                write(&p, &scene, &settings, &film.mean(), exposure, tone)?;
                Ok(format!(
                    "rendered {} ({} spp, {:.1} s)",
                    p.display(),
                    settings.spp,
                    secs
                ))
            })
            .ok();
        FinalRender {
            path,
            spp,
            started: Instant::now(),
            done,
            total,
            stop,
            handle,
        }
    }

    /// The share of its planned pixel samples done, in [0, 1]: each tile of a pass counts its
    /// pixels times the pass's samples, so passes of 1 and of 8 samples weigh what they cost.
    /// Under adaptive sampling the plan is the cap, and pixels that stop early leave the bar
    /// to jump to the end.
    pub fn progress(&self) -> f32 {
        (self.done.load(Ordering::Relaxed) as f64 / self.total.max(1) as f64).min(1.0) as f32
    }

    /// Asks it to stop (nothing is written).
    pub fn cancel(&self) {
        self.stop.store(true, Ordering::Relaxed);
    }

    /// Its outcome once it has ended (the notice, or the error); None while it runs.
    pub fn finished(&mut self) -> Option<Result<String, String>> {
        if self.handle.as_ref().is_some_and(|h| !h.is_finished()) {
            return None;
        }
        Some(match self.handle.take().map(JoinHandle::join) {
            Some(Ok(r)) => r,
            Some(Err(_)) => Err("the final render failed (a panic; see the log)".into()),
            None => Err("the final render could not start a thread".into()),
        })
    }

    /// Waits for the outcome (tests).
    pub fn wait(&mut self) -> Result<String, String> {
        while self.handle.as_ref().is_some_and(|h| !h.is_finished()) {
            std::thread::sleep(std::time::Duration::from_millis(5));
        }
        self.finished()
            .unwrap_or_else(|| Err("no final render".into()))
    }
}

impl Drop for FinalRender {
    fn drop(&mut self) {
        self.cancel();
    }
}

/// Samples per pixel of each pass of `plan`.
fn pass_weights(plan: &[PassPlan]) -> Vec<u64> {
    plan.iter().map(|p| p.samples.len() as u64).collect()
}

/// Pixels of the tiles of a `width` x `height` image.
fn image_pixels(width: u32, height: u32) -> u64 {
    tiles(width, height)
        .iter()
        .map(|t| (t.w * t.h) as u64)
        .sum()
}

/// Writes the final image: EXR for a `.exr` name, else PNG as `penumbra render` writes it.
fn write(
    path: &Path,
    scene: &Scene,
    s: &RenderSettings,
    mean: &[glam::Vec3],
    exposure: f32,
    tone: ToneCurve,
) -> Result<(), String> {
    let exr = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("exr"));
    if exr {
        return image_io::write_exr(path, s.width, s.height, mean).map_err(|e| e.to_string());
    }
    let text = [
        (
            "Software",
            format!("penumbra {}", env!("CARGO_PKG_VERSION")),
        ),
        ("penumbra:scene", scene.name.clone()),
        (
            "penumbra:settings",
            format!(
                "{} exposure={} tone={}",
                s.describe(),
                exposure,
                tone.name()
            ),
        ),
    ];
    image_io::write_png_toned(path, s.width, s.height, mean, exposure, tone, &text)
        .map_err(|e| e.to_string())
}
