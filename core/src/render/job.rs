//! The progressive render job: passes of tiles rendered in parallel on a dedicated rayon pool,
//! results sent over a channel, cancellation by a generation counter (MandelbRust's scheme):
//! starting or cancelling bumps the counter; a worker whose generation is stale stops within one
//! tile row, and receivers drop results tagged with an old generation.

use super::RenderSettings;
use super::tile::{
    MIXED, RenderContext, TILE_SIZE, Tile, TileResult, luminance, merge_surfaces, render_tile,
    tiles,
};
use crate::integrator::RayCounts;
use crossbeam_channel::Sender;
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// One pass over the image.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PassPlan {
    /// Pixel sample indices rendered in this pass.
    pub samples: std::ops::Range<u32>,
    /// Shadow samples per light triangle in this pass.
    pub light_samples: u32,
    /// Whether the pass is a throw-away preview (its samples are not part of the estimate).
    pub preview: bool,
    /// Resolution divisor: 1 traces every pixel; `s > 1` traces one sample per `s` x `s` block
    /// of pixels (previews only, so a change shows over the whole image at once).
    pub scale: u32,
}

impl PassPlan {
    /// All of `settings`' samples in one pass.
    pub fn full(settings: &RenderSettings) -> PassPlan {
        PassPlan::of(settings, 0..settings.spp)
    }

    /// Pixel samples `samples` at full resolution with `settings`' light samples.
    fn of(settings: &RenderSettings, samples: std::ops::Range<u32>) -> PassPlan {
        PassPlan {
            samples,
            light_samples: settings.light_samples,
            preview: false,
            scale: 1,
        }
    }
}

/// Passes from no samples to `spp`, each ending where `next(done)` says (at least one sample
/// on, at most `spp`).
fn passes(settings: &RenderSettings, next: impl Fn(u32) -> u32) -> Vec<PassPlan> {
    let mut out = Vec::new();
    let mut done = 0;
    while done < settings.spp {
        let end = next(done).clamp(done + 1, settings.spp);
        out.push(PassPlan::of(settings, done..end));
        done = end;
    }
    out
}

/// Resolution divisor of the first, blocky preview of [`pass_plan`].
pub const PREVIEW_SCALE: u32 = 4;

/// The progressive schedule: on an image of more than a few tiles, a blocky preview (one sample
/// per [`PREVIEW_SCALE`]-square block, at most 4 light samples: a sixteenth of a pass, so a
/// color change shows over the whole image almost at once); a full-resolution preview (1
/// sample, 4 light samples) when it is much cheaper than the first real pass; then the passes
/// of [`final_plan`].
pub fn pass_plan(settings: &RenderSettings) -> Vec<PassPlan> {
    let mut out = Vec::new();
    let big = settings.width as u64 * settings.height as u64 > 4 * (TILE_SIZE as u64).pow(2);
    if big {
        out.push(PassPlan {
            samples: 0..1,
            light_samples: settings.light_samples.min(4),
            preview: true,
            scale: PREVIEW_SCALE,
        });
    }
    if settings.light_samples > 8 {
        out.push(PassPlan {
            samples: 0..1,
            light_samples: 4,
            preview: true,
            scale: 1,
        });
    }
    out.extend(progressive_passes(settings));
    out
}

/// Passes of 1, 1, 2, 4, ... samples up to `spp`, so that every pass about doubles the samples
/// done; with adaptive supersampling one pass also ends at exactly `min_spp`, where the first
/// pixels may stop.
fn progressive_passes(settings: &RenderSettings) -> Vec<PassPlan> {
    passes(settings, |done| {
        let end = done + if done >= 2 { done } else { 1 };
        if settings.adaptive() && done < settings.min_spp && end > settings.min_spp {
            settings.min_spp
        } else {
            end
        }
    })
}

/// Adaptive passes of a final render, where nobody watches them: every pixel's first
/// `min_spp` samples in one pass (no pixel can stop before), then passes that grow the samples
/// by about half each, so that a pixel stops within about a third of its samples of where its
/// error crossed the threshold (doubling overshoots by up to half).
fn adaptive_passes(settings: &RenderSettings) -> Vec<PassPlan> {
    passes(settings, |done| {
        if done == 0 {
            settings.min_spp
        } else {
            done + (done / 2).max(1)
        }
    })
}

/// The passes of a final (non-interactive) render: all samples in one pass, or with adaptive
/// supersampling the progressive passes, between which converged pixels stop.
pub fn final_plan(settings: &RenderSettings) -> Vec<PassPlan> {
    if settings.adaptive() {
        adaptive_passes(settings)
    } else {
        vec![PassPlan::full(settings)]
    }
}

/// Running luminance statistics of one pixel, for adaptive supersampling.
#[derive(Clone, Copy, Debug, Default)]
pub struct PixelStats {
    /// Samples.
    pub n: u32,
    /// Sum of the samples' luminance.
    pub sum: f64,
    /// Sum of their squares.
    pub sum2: f64,
    /// The surface signature its samples share ([`super::tile::TileResult::surfaces`]).
    pub surfaces: u64,
}

impl PixelStats {
    /// Estimated relative standard error of the mean (infinite below 2 samples). The mean is
    /// floored at 1e-3 so that near-black pixels, whose relative error is meaningless, stop
    /// on their absolute error instead.
    pub fn relative_error(&self) -> f64 {
        if self.n < 2 {
            return f64::INFINITY;
        }
        let n = self.n as f64;
        let mean = self.sum / n;
        let var = ((self.sum2 - n * mean * mean) / (n - 1.0)).max(0.0);
        (var / n).sqrt() / mean.abs().max(1e-3)
    }

    /// Whether the pixel still needs samples.
    pub fn active(&self, min_spp: u32, threshold: f32) -> bool {
        self.n < min_spp || self.relative_error() > threshold as f64
    }
}

/// What a job reports.
#[derive(Debug)]
pub enum RenderEvent {
    /// A finished tile.
    Tile(Box<TileResult>),
    /// Every tile of a pass is done.
    PassDone {
        /// Generation.
        generation: u64,
        /// Index into the plan.
        pass: u32,
    },
    /// The job ended (all passes done, or cancelled).
    Finished {
        /// Generation.
        generation: u64,
        /// Whether it ran to the end.
        completed: bool,
        /// Rays traced.
        rays: RayCounts,
        /// Wall time.
        elapsed: Duration,
    },
}

/// Called by a job when a receiver should look at the channel soon (a viewer's "repaint").
pub type Waker = Arc<dyn Fn() + Send + Sync>;

/// Starts and cancels render jobs on its own thread pool.
pub struct Renderer {
    pool: Arc<rayon::ThreadPool>,
    current: Arc<AtomicU64>,
    // Tiles being traced right now, with their generation, so that a viewer can outline them.
    in_flight: Arc<Mutex<Vec<(u64, Tile)>>>,
    waker: Option<Waker>,
}

impl Renderer {
    /// A renderer with `threads` worker threads (0: one per core).
    pub fn new(threads: usize) -> Renderer {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .thread_name(|i| format!("penumbra-trace-{i}"))
            .build()
            .expect("creating a thread pool");
        Renderer {
            pool: Arc::new(pool),
            current: Arc::new(AtomicU64::new(0)),
            in_flight: Arc::new(Mutex::new(Vec::new())),
            waker: None,
        }
    }

    /// Sets what jobs started from now on call when the first tile of a pass, a pass end or the
    /// job's end is sent (not per tile: a viewer that repaints on every tile would steal the
    /// tracer's cores). A viewer that polls on a timer then shows a change's first tiles
    /// without waiting for its next frame.
    pub fn set_waker(&mut self, waker: Waker) {
        self.waker = Some(waker);
    }

    /// The generation of the newest job.
    pub fn generation(&self) -> u64 {
        self.current.load(Ordering::Acquire)
    }

    /// The tiles of the newest generation that workers are tracing right now, in the job's
    /// image pixels (a reduced-resolution pass's tiles scaled up), for display only: the list
    /// may be a moment out of date.
    pub fn tiles_in_flight(&self) -> Vec<Tile> {
        let generation = self.generation();
        match self.in_flight.lock() {
            Ok(v) => v
                .iter()
                .filter(|(g, _)| *g == generation)
                .map(|(_, t)| *t)
                .collect(),
            Err(_) => Vec::new(),
        }
    }

    /// Cancels whatever is running.
    pub fn cancel(&self) {
        self.current.fetch_add(1, Ordering::AcqRel);
    }

    /// Starts a job (cancelling any other) and returns its generation. Events go to `tx`; the
    /// job ends with [`RenderEvent::Finished`] unless the receiver is gone.
    pub fn start(
        &self,
        ctx: Arc<RenderContext>,
        plan: Vec<PassPlan>,
        tx: Sender<RenderEvent>,
    ) -> u64 {
        let generation = self.current.fetch_add(1, Ordering::AcqRel) + 1;
        let current = self.current.clone();
        let pool = self.pool.clone();
        let in_flight = self.in_flight.clone();
        let waker = self.waker.clone();
        std::thread::Builder::new()
            .name("penumbra-render-driver".into())
            .spawn(move || {
                let shared = Shared {
                    pool,
                    current,
                    in_flight,
                    waker,
                };
                run(ctx, plan, tx, shared, generation)
            })
            .expect("spawning the render driver thread");
        generation
    }
}

/// How often [`run_to_film`] looks at the queue between the job's own wake-ups.
const DRAIN_INTERVAL: std::time::Duration = std::time::Duration::from_millis(25);

/// Runs a whole job on a fresh `threads`-thread renderer, merging its tiles into a new film of
/// the job's size, and returns the film and the job's ray counts; `on_event` sees each event
/// just before its tile (if any) goes into the film, which takes the tile's buffers over
/// ([`super::Film::merge_owned`]).
///
/// The calling thread sleeps until the job's waker (first tile of a pass, a pass's end, the
/// job's end) or [`DRAIN_INTERVAL`] and then merges what has arrived, instead of waking for
/// every tile: on a 2-core machine each such wake-up preempts a tracer.
pub fn run_to_film(
    ctx: Arc<RenderContext>,
    plan: Vec<PassPlan>,
    threads: usize,
    mut on_event: impl FnMut(&RenderEvent),
) -> (super::Film, RayCounts) {
    let (width, height) = (ctx.settings.width, ctx.settings.height);
    let mut renderer = Renderer::new(threads);
    let me = std::thread::current();
    renderer.set_waker(Arc::new(move || me.unpark()));
    let (tx, rx) = crossbeam_channel::unbounded();
    renderer.start(ctx, plan, tx);
    let mut film = super::Film::new(width, height);
    let mut rays = RayCounts::default();
    loop {
        std::thread::park_timeout(DRAIN_INTERVAL);
        loop {
            match rx.try_recv() {
                Ok(ev) => {
                    on_event(&ev);
                    match ev {
                        RenderEvent::Tile(t) => film.merge_owned(t),
                        RenderEvent::Finished { rays: r, .. } => rays = r,
                        RenderEvent::PassDone { .. } => {}
                    }
                }
                Err(crossbeam_channel::TryRecvError::Empty) => break,
                // The job sends `Finished` last, then drops its sender.
                Err(crossbeam_channel::TryRecvError::Disconnected) => return (film, rays),
            }
        }
    }
}

impl Drop for Renderer {
    fn drop(&mut self) {
        self.cancel();
    }
}

/// What a job shares with its [`Renderer`].
struct Shared {
    pool: Arc<rayon::ThreadPool>,
    current: Arc<AtomicU64>,
    in_flight: Arc<Mutex<Vec<(u64, Tile)>>>,
    waker: Option<Waker>,
}

fn run(
    ctx: Arc<RenderContext>,
    plan: Vec<PassPlan>,
    tx: Sender<RenderEvent>,
    shared: Shared,
    generation: u64,
) {
    let Shared {
        pool,
        current,
        in_flight,
        waker,
    } = shared;
    let wake = || {
        if let Some(w) = &waker {
            w()
        }
    };
    let start = Instant::now();
    let cancelled = || current.load(Ordering::Acquire) != generation;
    let all = tiles(ctx.settings.width, ctx.settings.height);
    let s = &ctx.settings;
    // Per tile, per pixel: the statistics adaptive supersampling decides on. Every tile is
    // rendered by one task per pass and passes run one after another, so the locks never wait,
    // and the decisions (made between passes from deterministic samples) do not depend on the
    // thread count.
    let stats: Vec<Mutex<Vec<PixelStats>>> = if s.adaptive() {
        all.iter()
            .map(|t| Mutex::new(vec![PixelStats::default(); (t.w * t.h) as usize]))
            .collect()
    } else {
        Vec::new()
    };
    let mut rays = RayCounts::default();
    let mut completed = true;
    for (pi, pass) in plan.iter().enumerate() {
        let scale = pass.scale.max(1);
        // A reduced pass (a preview) has tiles of its own; adaptive statistics are per pixel of
        // the full image, so only full-resolution passes take part.
        let reduced;
        let pass_tiles = if scale > 1 {
            reduced = tiles(s.width.div_ceil(scale), s.height.div_ceil(scale));
            &reduced
        } else {
            &all
        };
        let adaptive = !stats.is_empty() && !pass.preview && scale == 1;
        // Which pixels still need samples, decided from every pass before this one.
        // (Before `min_spp` every pixel is active.)
        let mask = (adaptive && pass.samples.start >= s.min_spp)
            .then(|| pool.install(|| active_mask(&all, &stats, s)));
        let woken = AtomicBool::new(false);
        let pass_rays = pool.install(|| {
            pass_tiles
                .par_iter()
                // One tile per job: rayon's adaptive splitting otherwise runs a thread's last
                // range of tiles (the penumbra's, often) to its end alone while the other
                // thread idles; with whole ranges the seed's 4-spp render kept 1.7 of 2 cores
                // busy.
                .with_max_len(1)
                .enumerate()
                .map(|(ti, &tile)| {
                    if cancelled() {
                        return RayCounts::default();
                    }
                    let mut tile_stats = adaptive.then(|| match stats[ti].lock() {
                        Ok(g) => g,
                        Err(p) => p.into_inner(),
                    });
                    let active: Option<Vec<bool>> = mask.as_ref().map(|m| {
                        let w = s.width as usize;
                        (0..tile.h as usize)
                            .flat_map(|ty| {
                                let row = (tile.y0 as usize + ty) * w + tile.x0 as usize;
                                m[row..row + tile.w as usize].iter().copied()
                            })
                            .collect()
                    });
                    let shown = scaled_tile(tile, scale, s.width, s.height);
                    mark(&in_flight, generation, shown, true);
                    let result = render_tile(
                        &ctx,
                        tile,
                        pass.samples.clone(),
                        pass.light_samples,
                        scale,
                        active.as_deref(),
                        &cancelled,
                    );
                    mark(&in_flight, generation, shown, false);
                    if let (Some(st), Some(r)) = (tile_stats.as_mut(), result.as_ref()) {
                        for (k, p) in st.iter_mut().enumerate() {
                            p.n += r.n[k];
                            p.sum += luminance(r.sum[k]) as f64;
                            p.sum2 += r.sum_lum2[k] as f64;
                            p.surfaces = merge_surfaces(p.surfaces, r.surfaces[k]);
                        }
                    }
                    match result {
                        Some(mut r) => {
                            r.generation = generation;
                            r.pass = pi as u32;
                            let counts = r.rays;
                            let _ = tx.send(RenderEvent::Tile(Box::new(r)));
                            if !woken.swap(true, Ordering::AcqRel) {
                                wake();
                            }
                            counts
                        }
                        None => RayCounts::default(),
                    }
                })
                .reduce(RayCounts::default, |mut a, b| {
                    a.add(&b);
                    a
                })
        });
        rays.add(&pass_rays);
        if cancelled() {
            completed = false;
            break;
        }
        if tx
            .send(RenderEvent::PassDone {
                generation,
                pass: pi as u32,
            })
            .is_err()
        {
            completed = false;
            break;
        }
        wake();
    }
    let _ = tx.send(RenderEvent::Finished {
        generation,
        completed,
        rays,
        elapsed: start.elapsed(),
    });
    wake();
}

/// Per pixel of the image (row-major), whether it still needs samples: its own statistics say
/// so ([`PixelStats::active`]), or a neighbour's do (Cycles' filtered convergence: an edge pixel
/// whose first samples all happened to land on one side must not stop while the pixel next to
/// it, which saw both, goes on).
///
/// An edge that no pixel has seen both sides of yet (one nearly along a row or column, where
/// every sample of one row lands on one surface and every sample of the next on the other)
/// gives no pixel any variance. So a pixel whose `n` samples all saw one set of surfaces
/// ([`TileResult::surfaces`]) while a 4-neighbour's all saw another also goes on while the
/// error such an edge could still cause, a sliver its samples missed (coverage about `1 / n`)
/// of the two sides' difference `delta`, exceeds the threshold: `delta / (n mean) > T`, the
/// mean floored as in [`PixelStats::relative_error`]. It stops sooner if its own samples find
/// the edge (they then differ, and its variance decides). Neighbours of one color (a
/// uniform scene) never trigger this, and neither do pixels sampled at their centre only.
pub(super) fn active_mask(
    tiles: &[Tile],
    stats: &[Mutex<Vec<PixelStats>>],
    s: &RenderSettings,
) -> Vec<bool> {
    let (w, h) = (s.width as usize, s.height as usize);
    // Per tile in parallel (the driver runs this between passes while the tracers wait).
    let per_tile: Vec<Vec<(bool, u64, f64, u32)>> = stats
        .par_iter()
        .map(|st| {
            let st = match st.lock() {
                Ok(g) => g,
                Err(p) => p.into_inner(),
            };
            st.iter()
                .map(|p| {
                    let mean = if p.n > 0 { p.sum / p.n as f64 } else { 0.0 };
                    (
                        p.active(s.min_spp, s.noise_threshold),
                        p.surfaces,
                        mean,
                        p.n,
                    )
                })
                .collect()
        })
        .collect();
    let mut own = vec![false; w * h];
    let mut surfaces = vec![0u64; w * h];
    let mut mean = vec![0.0f64; w * h];
    let mut n = vec![0u32; w * h];
    for (t, px) in tiles.iter().zip(&per_tile) {
        for ty in 0..t.h as usize {
            let row = (t.y0 as usize + ty) * w + t.x0 as usize;
            for (tx, &(a, sig, m, k)) in px[ty * t.w as usize..][..t.w as usize].iter().enumerate()
            {
                (
                    own[row + tx],
                    surfaces[row + tx],
                    mean[row + tx],
                    n[row + tx],
                ) = (a, sig, m, k);
            }
        }
    }
    let tau = s.noise_threshold as f64;
    let edge = !s.pixel_center;
    let mut out = own.clone();
    out.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        if !edge {
            return;
        }
        for (x, o) in row.iter_mut().enumerate() {
            let i = y * w + x;
            let sig = surfaces[i];
            if *o || sig == 0 || sig == MIXED {
                continue;
            }
            let limit = tau * n[i] as f64 * mean[i].abs().max(1e-3);
            let differs = |j: usize| {
                surfaces[j] != sig
                    && surfaces[j] != MIXED
                    && surfaces[j] != 0
                    && (mean[j] - mean[i]).abs() > limit
            };
            *o = (x > 0 && differs(i - 1))
                || (x + 1 < w && differs(i + 1))
                || (y > 0 && differs(i - w))
                || (y + 1 < h && differs(i + w));
        }
    });
    dilate(&out, w, h)
}

/// `mask` grown by one pixel in each direction (3 x 3), as a horizontal and a vertical pass
/// (rows in parallel).
fn dilate(mask: &[bool], w: usize, h: usize) -> Vec<bool> {
    let mut rows = vec![false; w * h];
    rows.par_chunks_mut(w).enumerate().for_each(|(y, r)| {
        let m = &mask[y * w..(y + 1) * w];
        for (x, v) in r.iter_mut().enumerate() {
            *v = m[x] || (x > 0 && m[x - 1]) || (x + 1 < w && m[x + 1]);
        }
    });
    let mut out = vec![false; w * h];
    out.par_chunks_mut(w).enumerate().for_each(|(y, o)| {
        for (x, v) in o.iter_mut().enumerate() {
            let i = y * w + x;
            *v = rows[i] || (y > 0 && rows[i - w]) || (y + 1 < h && rows[i + w]);
        }
    });
    out
}

/// The pixels of the `width` x `height` image that `tile` of a pass at `scale` covers.
fn scaled_tile(tile: Tile, scale: u32, width: u32, height: u32) -> Tile {
    let (x0, y0) = (tile.x0 * scale, tile.y0 * scale);
    Tile {
        x0,
        y0,
        w: (tile.w * scale).min(width.saturating_sub(x0)),
        h: (tile.h * scale).min(height.saturating_sub(y0)),
    }
}

fn mark(in_flight: &Mutex<Vec<(u64, Tile)>>, generation: u64, tile: Tile, started: bool) {
    // A poisoned lock only loses outlines; never let it stop a render.
    if let Ok(mut v) = in_flight.lock() {
        if started {
            v.push((generation, tile));
        } else if let Some(i) = v.iter().position(|e| *e == (generation, tile)) {
            v.swap_remove(i);
        }
    }
}

#[cfg(test)]
mod mask_tests {
    use super::dilate;

    /// Dilation equals the brute-force 3 x 3 neighbourhood test, edges included.
    #[test]
    fn dilation_is_the_three_by_three_neighbourhood() {
        let (w, h) = (7usize, 5usize);
        for seed in 0..200u64 {
            let mask: Vec<bool> = (0..w * h)
                .map(|i| crate::sampling::hash(&[seed, i as u64]).is_multiple_of(9))
                .collect();
            let got = dilate(&mask, w, h);
            for y in 0..h as i64 {
                for x in 0..w as i64 {
                    let want = (-1..=1).any(|dy| {
                        (-1..=1).any(|dx| {
                            let (xx, yy) = (x + dx, y + dy);
                            xx >= 0
                                && yy >= 0
                                && xx < w as i64
                                && yy < h as i64
                                && mask[(yy * w as i64 + xx) as usize]
                        })
                    });
                    assert_eq!(got[(y * w as i64 + x) as usize], want, "({x}, {y})");
                }
            }
        }
    }
}
