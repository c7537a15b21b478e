//! The bridge between the UI and the render job: it owns the [`Renderer`] and the channel its
//! tiles arrive on, keeps the generation of the job on screen, drops tiles of any older
//! generation on arrival (MandelbRust's scheme), and turns tiles into a display buffer.
//!
//! Besides the linear image it keeps, per display pixel, the samples taken and the shadow
//! classes seen (for the view's false-color modes); all three are painted from the same tiles.
//!
//! The display buffer always has the full image size. A job may render at a reduced resolution
//! (while the camera moves); its pixels are painted as blocks. Nothing is cleared when a job
//! starts, so the old image stays on screen until new tiles cover it.

use crossbeam_channel::{Receiver, Sender};
use glam::Vec3;
use penumbra_core::integrator::RayCounts;
use penumbra_core::render::{
    Exactness, Film, PassPlan, RenderContext, RenderEvent, Renderer, Reshade, Tile, TileResult,
};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// A rectangle of display pixels.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PixelRect {
    /// Left column.
    pub x0: u32,
    /// Top row.
    pub y0: u32,
    /// Width.
    pub w: u32,
    /// Height.
    pub h: u32,
}

/// Progress of the job on screen.
#[derive(Clone, Debug, Default)]
pub struct JobStats {
    /// Index of the pass being rendered (into the plan).
    pub pass: u32,
    /// Number of passes in the plan.
    pub passes: u32,
    /// Samples per pixel of the estimate done (finished real passes).
    pub spp_done: u32,
    /// Samples per pixel the job aims for.
    pub spp_target: u32,
    /// Rays traced so far by this job (`counts.total()`).
    pub rays: u64,
    /// Rays traced and work skipped so far by this job, by kind (summed over its tiles,
    /// the preview's included).
    pub counts: RayCounts,
    /// Tiles received for this job.
    pub tiles: u64,
    /// When the job started.
    pub started: Option<Instant>,
    /// When its first tile arrived.
    pub first_tile: Option<Instant>,
    /// When its first pass (the preview, or the first real pass) was complete.
    pub first_pass: Option<Instant>,
    /// When its first full-resolution pass was complete.
    pub first_full_res_pass: Option<Instant>,
    /// Whether the job ended and, if so, whether it ran to completion, and when.
    pub finished: Option<(bool, Instant)>,
    /// Latest noise figure of the estimate ([`Film::noise`]).
    pub noise: Option<f64>,
    /// The noise figure against seconds since the start, one point per finished pass.
    pub noise_history: Vec<[f64; 2]>,
    /// Resolution divisor (1 = full resolution).
    pub scale: u32,
    /// The last re-shade of this job's image (new materials without new rays), if any.
    pub reshade: Option<Reshaded>,
    /// Why the last change could not be re-shaded and is being retraced.
    pub retrace: Option<String>,
}

/// A re-shade of the image on screen.
#[derive(Clone, Copy, Debug)]
pub struct Reshaded {
    /// When it was made.
    pub at: Instant,
    /// How long it took (terms to display buffer).
    pub took: Duration,
    /// Exact, or equal in expectation (Russian roulette).
    pub exactness: Exactness,
    /// Re-shades of this job so far.
    pub count: u32,
}

impl JobStats {
    /// Seconds since the job started (frozen when it ended).
    pub fn elapsed(&self) -> Duration {
        match (self.started, self.finished) {
            (Some(s), Some((_, f))) => f.duration_since(s),
            (Some(s), None) => s.elapsed(),
            _ => Duration::ZERO,
        }
    }

    /// Whether the full-resolution estimate reached its target.
    pub fn converged(&self) -> bool {
        matches!(self.finished, Some((true, _)))
            && self.scale == 1
            && self.spp_done >= self.spp_target
    }
}

struct Job {
    generation: u64,
    settings: penumbra_core::render::RenderSettings,
    plan: Vec<PassPlan>,
    scale: u32,
    film: Film,
    /// What the deep framebuffer's terms were recorded with (None: the job keeps none).
    recorded: Option<Reshade>,
}

/// What one [`Bridge::poll`] did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Poll {
    /// Tiles of the current generation applied.
    pub tiles: u32,
    /// Tiles of older generations dropped.
    pub stale: u32,
    /// A pass of the current generation finished.
    pub pass_done: bool,
    /// The current job ended.
    pub finished: bool,
}

/// Owns the renderer and the image on screen.
pub struct Bridge {
    renderer: Renderer,
    tx: Sender<RenderEvent>,
    rx: Receiver<RenderEvent>,
    job: Option<Job>,
    width: u32,
    height: u32,
    display: Vec<Vec3>,
    samples: Vec<u32>,
    classes: Vec<u8>,
    dirty: Vec<PixelRect>,
    /// Progress of the current job.
    pub stats: JobStats,
    /// Tiles of stale generations dropped since the bridge was made.
    pub dropped_stale: u64,
}

impl Bridge {
    /// A bridge with `threads` tracing threads (0: one per core).
    pub fn new(threads: usize) -> Bridge {
        let (tx, rx) = crossbeam_channel::unbounded();
        Bridge {
            renderer: Renderer::new(threads),
            tx,
            rx,
            job: None,
            width: 0,
            height: 0,
            display: Vec::new(),
            samples: Vec::new(),
            classes: Vec::new(),
            dirty: Vec::new(),
            stats: JobStats::default(),
            dropped_stale: 0,
        }
    }

    /// The generation on screen (0 before the first job).
    pub fn generation(&self) -> u64 {
        self.job.as_ref().map_or(0, |j| j.generation)
    }

    /// The settings of the job on screen (its size may be reduced while the camera moves).
    pub fn job_settings(&self) -> Option<&penumbra_core::render::RenderSettings> {
        self.job.as_ref().map(|j| &j.settings)
    }

    /// Samples the running job's estimate holds at pixel `(x, y)` (0 without a job or outside
    /// its film; previews do not count).
    pub fn job_samples(&self, x: u32, y: u32) -> u32 {
        self.job
            .as_ref()
            .filter(|j| x < j.film.width && y < j.film.height)
            .map_or(0, |j| j.film.samples(x, y))
    }

    /// Display size (the full image size).
    pub fn size(&self) -> (u32, u32) {
        (self.width, self.height)
    }

    /// The linear image on screen, row-major from the top, `size()` pixels.
    pub fn display(&self) -> &[Vec3] {
        &self.display
    }

    /// Samples taken per display pixel (of the estimate on screen; a preview pixel shows the
    /// preview's own), row-major from the top, `size()` pixels.
    pub fn samples(&self) -> &[u32] {
        &self.samples
    }

    /// The [`penumbra_core::integrator::class_bits`] seen by each display pixel's samples (or-ed),
    /// row-major from the top, `size()` pixels.
    pub fn classes(&self) -> &[u8] {
        &self.classes
    }

    /// Starts a job (cancelling the one running). `ctx.settings` has the job's (possibly
    /// reduced) size, `full` the display size, a multiple of it by `scale` (rounded up).
    pub fn start(
        &mut self,
        ctx: Arc<RenderContext>,
        plan: Vec<PassPlan>,
        scale: u32,
        full: (u32, u32),
    ) -> u64 {
        if full != (self.width, self.height) {
            // A new image size: nothing of the old image can stay.
            self.width = full.0;
            self.height = full.1;
            let n = (full.0 * full.1) as usize;
            self.display = vec![Vec3::ZERO; n];
            self.samples = vec![0; n];
            self.classes = vec![0; n];
            self.dirty.push(PixelRect {
                x0: 0,
                y0: 0,
                w: full.0,
                h: full.1,
            });
        }
        let s = ctx.settings.clone();
        let film = ctx.film();
        let recorded = ctx.deep.map(|_| Reshade {
            shade: ctx.shade.clone(),
            lights: penumbra_core::integrator::light_factors(&ctx.accel.lights, s.model),
        });
        self.stats = JobStats {
            passes: plan.len() as u32,
            spp_target: s.spp,
            started: Some(Instant::now()),
            scale,
            ..JobStats::default()
        };
        let generation = self.renderer.start(ctx, plan.clone(), self.tx.clone());
        self.job = Some(Job {
            generation,
            settings: s,
            plan,
            scale,
            film,
            recorded,
        });
        generation
    }

    /// Re-shades the image on screen with `r` (no ray traced) when the job's deep framebuffer
    /// allows it: the job renders at full resolution, a real pass is done, and
    /// [`penumbra_core::render::DeepFilm::check`] accepts the change. Tiles that arrive later
    /// are re-shaded as they come. The error says why not (the caller retraces).
    pub fn reshade(&mut self, r: &Reshade) -> Result<Exactness, String> {
        let t0 = Instant::now();
        let job = self.job.as_mut().ok_or("no render to re-shade")?;
        if job.scale != 1 {
            return Err("the image is a reduced-resolution preview".into());
        }
        if self.stats.spp_done == 0 {
            return Err("no full-resolution pass has finished yet".into());
        }
        let (Some(recorded), Some(deep)) = (&job.recorded, &job.film.deep) else {
            return Err("this render keeps no deep framebuffer".into());
        };
        let exactness = deep.check(recorded, r, job.settings.russian_roulette)?;
        self.show_reshaded(r)?;
        let took = t0.elapsed();
        let count = self.stats.reshade.map_or(1, |x| x.count + 1);
        self.stats.reshade = Some(Reshaded {
            at: Instant::now(),
            took,
            exactness,
            count,
        });
        self.stats.retrace = None;
        self.stats.noise = None;
        Ok(exactness)
    }

    /// Shows the image re-shaded with `r` even though the change needs a retrace (`why`), so
    /// that the old image in the new colors stays on screen until the new job's tiles cover it.
    pub fn reshade_approximately(&mut self, r: &Reshade, why: &str) {
        if self.job.as_ref().is_some_and(|j| j.scale == 1) && self.stats.spp_done > 0 {
            let _ = self.show_reshaded(r);
        }
        self.stats.retrace = Some(why.to_string());
    }

    fn show_reshaded(&mut self, r: &Reshade) -> Result<(), String> {
        let job = self.job.as_mut().ok_or("no render to re-shade")?;
        job.film.reshade(r)?;
        let (w, h) = (job.film.width, job.film.height);
        if (w, h) != (self.width, self.height) {
            return Err("the film is not the display's size".into());
        }
        // Only pixels with samples: the rest still shows the preview.
        job.film.means_where_sampled(&mut self.display);
        self.dirty.push(PixelRect { x0: 0, y0: 0, w, h });
        Ok(())
    }

    /// What the pixel inspector shows of display pixel `(x, y)`: its value on screen, samples,
    /// shadow classes, and its noise where the estimate knows it (None after a re-shade).
    pub fn pixel_info(&self, x: u32, y: u32) -> Option<crate::app::view::PixelInfo> {
        if x >= self.width || y >= self.height {
            return None;
        }
        let i = (y * self.width + x) as usize;
        let noise = self
            .job
            .as_ref()
            .filter(|j| j.scale == 1 && j.film.reshaded().is_none())
            .filter(|j| (j.film.width, j.film.height) == (self.width, self.height))
            .and_then(|j| j.film.relative_error(x, y));
        Some(crate::app::view::PixelInfo {
            x,
            y,
            radiance: self.display[i],
            samples: self.samples[i],
            noise,
            class: self.classes[i],
        })
    }

    /// Sets what the render jobs call when new results are worth a look (the window's repaint
    /// request), so that a change's first tiles show without waiting for the next timed frame.
    pub fn set_waker(&mut self, waker: penumbra_core::render::Waker) {
        self.renderer.set_waker(waker);
    }

    /// Cancels the running job (its tiles will be dropped).
    pub fn cancel(&mut self) {
        self.renderer.cancel();
        self.job = None;
    }

    /// Applies the events that arrived, spending at most `budget` (so a flood of tiles never
    /// stalls a UI frame; the rest waits for the next frame).
    pub fn poll(&mut self, budget: Duration) -> Poll {
        let t0 = Instant::now();
        let mut out = Poll::default();
        while let Ok(ev) = self.rx.try_recv() {
            self.handle(ev, &mut out);
            if t0.elapsed() > budget {
                break;
            }
        }
        out
    }

    fn handle(&mut self, ev: RenderEvent, out: &mut Poll) {
        let current = self.generation();
        match ev {
            RenderEvent::Tile(t) => {
                if self.job.is_none() || t.generation != current {
                    out.stale += 1;
                    self.dropped_stale += 1;
                    return;
                }
                self.apply_tile(t);
                out.tiles += 1;
            }
            RenderEvent::PassDone { generation, pass } if generation == current => {
                out.pass_done = true;
                self.stats.first_pass.get_or_insert_with(Instant::now);
                let Some(job) = &self.job else { return };
                let plan = &job.plan[pass as usize];
                if plan.scale <= 1 {
                    self.stats
                        .first_full_res_pass
                        .get_or_insert_with(Instant::now);
                }
                self.stats.pass = (pass + 1).min(self.stats.passes.saturating_sub(1));
                if !plan.preview {
                    self.stats.spp_done = plan.samples.end;
                    // The noise figure costs a pass over the film: once per pass is enough.
                    if job.scale == 1 {
                        self.stats.noise = job.film.noise();
                        if let (Some(n), Some(s)) = (self.stats.noise, self.stats.started) {
                            self.stats
                                .noise_history
                                .push([s.elapsed().as_secs_f64(), n]);
                        }
                    }
                }
            }
            RenderEvent::Finished {
                generation,
                completed,
                ..
            } if generation == current => {
                out.finished = true;
                self.stats.finished = Some((completed, Instant::now()));
            }
            _ => {} // events of older generations
        }
    }

    fn apply_tile(&mut self, t: Box<TileResult>) {
        let Some(job) = &mut self.job else { return };
        let preview = job.plan.get(t.pass as usize).is_some_and(|p| p.preview);
        self.stats.tiles += 1;
        self.stats.rays += t.rays.total();
        self.stats.counts.add(&t.rays);
        self.stats.first_tile.get_or_insert_with(Instant::now);
        // Only full-resolution real passes make the estimate (reduced passes are previews).
        let preview = preview || t.scale > 1;
        let (tile, s) = (t.tile, job.scale * t.scale.max(1));
        // A real pass's tile goes into the film (which takes its buffers over); a preview's
        // is shown as it is.
        let preview = if preview {
            Some(t)
        } else {
            job.film.merge_owned(t);
            None
        };
        let Tile { x0, y0, w, h } = tile;
        let (dw, dh) = (self.width, self.height);
        for ty in 0..h {
            for tx in 0..w {
                // A preview shows its own samples; a real pass shows the running mean.
                let (c, n, class) = if let Some(t) = &preview {
                    let k = (ty * w + tx) as usize;
                    let n = t.n[k];
                    if n == 0 {
                        continue;
                    }
                    (t.sum[k] / n as f32, n, t.class[k])
                } else {
                    let (x, y) = (x0 + tx, y0 + ty);
                    (
                        job.film.pixel(x, y),
                        job.film.samples(x, y),
                        job.film.class(x, y),
                    )
                };
                for sy in 0..s {
                    let y = (y0 + ty) * s + sy;
                    if y >= dh {
                        break;
                    }
                    for sx in 0..s {
                        let x = (x0 + tx) * s + sx;
                        if x >= dw {
                            break;
                        }
                        let i = (y * dw + x) as usize;
                        self.display[i] = c;
                        self.samples[i] = n;
                        self.classes[i] = class;
                    }
                }
            }
        }
        if let Some(r) = scaled_rect(tile, s, dw, dh) {
            self.dirty.push(r);
        }
    }

    /// The display rectangles changed since the last call.
    pub fn take_dirty(&mut self) -> Vec<PixelRect> {
        std::mem::take(&mut self.dirty)
    }

    /// Display rectangles of the tiles being traced now.
    pub fn in_flight(&self) -> Vec<PixelRect> {
        let Some(job) = &self.job else {
            return Vec::new();
        };
        self.renderer
            .tiles_in_flight()
            .into_iter()
            .filter_map(|t| scaled_rect(t, job.scale, self.width, self.height))
            .collect()
    }

    /// The estimate (running mean) of the current job, when it renders at full resolution.
    pub fn film(&self) -> Option<&Film> {
        self.job.as_ref().filter(|j| j.scale == 1).map(|j| &j.film)
    }

    /// The sending end of the event channel (tests inject events through it).
    #[doc(hidden)]
    pub fn sender(&self) -> Sender<RenderEvent> {
        self.tx.clone()
    }
}

fn scaled_rect(t: Tile, s: u32, dw: u32, dh: u32) -> Option<PixelRect> {
    let (x0, y0) = (t.x0 * s, t.y0 * s);
    if x0 >= dw || y0 >= dh {
        return None;
    }
    Some(PixelRect {
        x0,
        y0,
        w: (t.w * s).min(dw - x0),
        h: (t.h * s).min(dh - y0),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use penumbra_core::render::{RenderSettings, pass_plan};
    use penumbra_core::scene::seed_scene;

    fn small() -> (penumbra_core::scene::Scene, RenderSettings) {
        let scene = seed_scene();
        let mut s = RenderSettings::from_scene(&scene);
        s.width = 16;
        s.height = 12;
        s.spp = 1;
        s.light_samples = 1;
        (scene, s)
    }

    fn fake_tile(generation: u64, value: f32) -> RenderEvent {
        RenderEvent::Tile(Box::new(TileResult {
            generation,
            pass: 0,
            tile: Tile {
                x0: 0,
                y0: 0,
                w: 2,
                h: 2,
            },
            scale: 1,
            sum: vec![Vec3::splat(value); 4],
            sum_lum2: vec![value * value; 4],
            n: vec![1; 4],
            class: vec![0; 4],
            geo: Vec::new(),
            rays: Default::default(),
            nonfinite: 0,
            deep: None,
        }))
    }

    fn wait_finished(b: &mut Bridge) {
        // Bounded wait for the job to end; not a timing assertion.
        for _ in 0..20_000 {
            if b.poll(Duration::from_millis(50)).finished || b.stats.finished.is_some() {
                return;
            }
            std::thread::sleep(Duration::from_millis(1));
        }
        panic!("render did not finish");
    }

    #[test]
    fn stale_generation_tiles_are_dropped() {
        let (scene, s) = small();
        let mut b = Bridge::new(1);
        let ctx = Arc::new(RenderContext::new(&scene, &s));
        let g1 = b.start(ctx.clone(), pass_plan(&s), 1, (16, 12));
        wait_finished(&mut b);
        let g2 = b.start(ctx, pass_plan(&s), 1, (16, 12));
        assert!(g2 > g1);
        wait_finished(&mut b);
        let before = b.display()[0];
        let dropped = b.dropped_stale;
        // A late tile of the first generation must not touch the image.
        b.sender().send(fake_tile(g1, 1234.0)).unwrap();
        let p = b.poll(Duration::from_secs(1));
        assert_eq!(p.stale, 1);
        assert_eq!(p.tiles, 0);
        assert_eq!(b.dropped_stale, dropped + 1);
        assert_eq!(b.display()[0], before);
        // A tile of the current generation is applied.
        b.sender().send(fake_tile(g2, 1234.0)).unwrap();
        let p = b.poll(Duration::from_secs(1));
        assert_eq!(p.tiles, 1);
        assert_ne!(b.display()[0], before);
    }

    #[test]
    fn old_image_stays_until_covered_and_reduced_jobs_paint_blocks() {
        let (scene, mut s) = small();
        let mut b = Bridge::new(1);
        let ctx = Arc::new(RenderContext::new(&scene, &s));
        b.start(ctx, pass_plan(&s), 1, (16, 12));
        wait_finished(&mut b);
        let full = b.display().to_vec();
        assert!(full.iter().any(|p| *p != Vec3::ZERO));
        // Start a half-resolution job and look before any tile can have been applied.
        s.width = 8;
        s.height = 6;
        let ctx = Arc::new(RenderContext::new(&scene, &s));
        b.start(ctx, pass_plan(&s), 2, (16, 12));
        assert_eq!(b.display(), &full[..], "no black flash on restart");
        wait_finished(&mut b);
        let d = b.display();
        for y in (0..12).step_by(2) {
            for x in (0..16).step_by(2) {
                let i = y * 16 + x;
                assert_eq!(d[i], d[i + 1]);
                assert_eq!(d[i], d[i + 16]);
                // The false-color buffers are painted as the same blocks.
                assert_eq!(b.samples()[i], b.samples()[i + 17]);
                assert_eq!(b.classes()[i], b.classes()[i + 17]);
            }
        }
        assert!(!b.stats.converged(), "a reduced job is never 'converged'");
    }

    #[test]
    fn the_blocky_preview_covers_the_whole_image_before_any_real_sample() {
        let (scene, mut s) = small();
        s.width = 192;
        s.height = 144;
        let mut b = Bridge::new(1);
        let ctx = Arc::new(RenderContext::new(&scene, &s));
        let plan = pass_plan(&s);
        assert_eq!(plan[0].scale, penumbra_core::render::PREVIEW_SCALE);
        b.start(ctx, plan, 1, (192, 144));
        // One event per poll, until the blocky preview's end.
        for _ in 0..200_000 {
            b.poll(Duration::ZERO);
            if b.stats.first_pass.is_some() {
                break;
            }
            std::thread::sleep(Duration::from_micros(50));
        }
        assert!(b.stats.first_pass.is_some(), "the preview did not end");
        assert!(b.stats.first_full_res_pass.is_none());
        // Every pixel shows the new image (the seed's ambient term lights every surface) in
        // blocks of the preview's size, and nothing of it entered the estimate.
        let d = b.display();
        assert!(d.iter().all(|p| p.is_finite() && p.max_element() > 0.0));
        for y in 0..144 {
            for x in 0..192 {
                assert_eq!(d[y * 192 + x], d[(y & !3) * 192 + (x & !3)]);
            }
        }
        assert_eq!(b.film().map(|f| f.samples(0, 0)), Some(0));
        wait_finished(&mut b);
        assert!(b.stats.first_full_res_pass.is_some());
        assert_eq!(b.film().map(|f| f.samples(0, 0)), Some(1));
    }

    #[test]
    fn samples_classes_and_ray_counts_follow_the_tiles() {
        let (scene, s) = small();
        let mut b = Bridge::new(1);
        let ctx = Arc::new(RenderContext::new(&scene, &s));
        let g = b.start(ctx, pass_plan(&s), 1, (16, 12));
        wait_finished(&mut b);
        assert!(b.samples().iter().all(|&n| n == 1), "1 spp everywhere");
        assert!(
            b.classes().iter().any(|&c| c != 0),
            "the seed's floor sees the light"
        );
        assert_eq!(b.stats.rays, b.stats.counts.total());
        assert_eq!(b.stats.counts.primary, 16 * 12);
        let before = b.stats.counts;
        let RenderEvent::Tile(mut t) = fake_tile(g, 0.5) else {
            unreachable!("fake_tile makes a tile")
        };
        t.n = vec![3; 4];
        t.class = vec![penumbra_core::integrator::class_bits::UMBRA; 4];
        t.rays.shadow_skipped = 5;
        t.rays.samples_skipped = 2;
        b.sender().send(RenderEvent::Tile(t)).unwrap();
        assert_eq!(b.poll(Duration::from_secs(1)).tiles, 1);
        assert_eq!(b.samples()[0], 4, "the film's count: 1 + 3");
        assert_ne!(
            b.classes()[0] & penumbra_core::integrator::class_bits::UMBRA,
            0
        );
        assert_eq!(b.stats.counts.shadow_skipped, before.shadow_skipped + 5);
        assert_eq!(b.stats.counts.samples_skipped, before.samples_skipped + 2);
    }
}
