//! The progressive render job: passes of tiles rendered in parallel on a dedicated rayon pool,
//! results sent over a channel, cancellation by a generation counter (MandelbRust's scheme):
//! starting or cancelling bumps the counter; a worker whose generation is stale stops within one
//! tile row, and receivers drop results tagged with an old generation.

use super::adaptive::{EdgeCache, PixelStats, active_mask};
use super::plan::PassPlan;
use super::tile::{PixelTake, RenderContext, Tile, TileResult, render_tile, tiles};
use crate::color::luminance;
use crate::integrator::RayCounts;
use crossbeam_channel::Sender;
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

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
    on_event: impl FnMut(&RenderEvent),
) -> (super::Film, RayCounts) {
    run_to_film_until(ctx, plan, threads, on_event, &AtomicBool::new(false))
        .unwrap_or_else(|| unreachable!("never stopped"))
}

/// [`run_to_film`], cancelled when `stop` is set (checked at each wake-up): None then.
pub fn run_to_film_until(
    ctx: Arc<RenderContext>,
    plan: Vec<PassPlan>,
    threads: usize,
    mut on_event: impl FnMut(&RenderEvent),
    stop: &AtomicBool,
) -> Option<(super::Film, RayCounts)> {
    let mut film = ctx.film();
    let mut renderer = Renderer::new(threads);
    let me = std::thread::current();
    renderer.set_waker(Arc::new(move || me.unpark()));
    let (tx, rx) = crossbeam_channel::unbounded();
    renderer.start(ctx, plan, tx);
    let mut rays = RayCounts::default();
    loop {
        std::thread::park_timeout(DRAIN_INTERVAL);
        if stop.load(Ordering::Relaxed) {
            renderer.cancel();
            return None;
        }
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
                Err(crossbeam_channel::TryRecvError::Disconnected) => return Some((film, rays)),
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
        // Filled by each tile's first task (in parallel: 30 MB for 640 x 480).
        all.iter().map(|_| Mutex::new(Vec::new())).collect()
    } else {
        Vec::new()
    };
    let mut edges = EdgeCache::default();
    // Per tile, the probe pass's result until the next pass keeps or drops it per pixel.
    let probes: Vec<Mutex<Option<TileResult>>> = if plan.iter().any(|p| p.probe) {
        all.iter().map(|_| Mutex::new(None)).collect()
    } else {
        Vec::new()
    };
    let slots = ctx.deep.map_or(0, |l| l.slots());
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
        let after_probe = pi > 0 && plan[pi - 1].probe && !probes.is_empty();
        // Which pixels still need samples, decided from every pass before this one.
        // (Every pixel takes the first sample, or the probe.)
        let mask = (adaptive && (pass.samples.start >= 1 || after_probe))
            .then(|| pool.install(|| active_mask(&all, &stats, s, &mut edges, after_probe)));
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
                    let shown = scaled_tile(tile, scale, s.width, s.height);
                    if ctx.region.is_some_and(|r| !r.meets(&shown)) {
                        return RayCounts::default();
                    }
                    let mut tile_stats = adaptive.then(|| lock(&stats[ti]));
                    let mut takes: Option<Vec<PixelTake>> = mask.as_ref().map(|m| {
                        let w = s.width as usize;
                        (0..tile.h as usize)
                            .flat_map(|ty| {
                                let row = (tile.y0 as usize + ty) * w + tile.x0 as usize;
                                m[row..row + tile.w as usize].iter().copied()
                            })
                            .collect()
                    });
                    if pass.probe && adaptive {
                        takes = Some(vec![PixelTake::Centre; (tile.w * tile.h) as usize]);
                    }
                    // A dropped probe leaves no statistics (what it saw stays: the edges
                    // found from it are kept); a kept one is the pixel's last word.
                    if let (true, Some(st), Some(t)) = (after_probe, tile_stats.as_mut(), &takes) {
                        for (p, take) in st.iter_mut().zip(t) {
                            if *take == PixelTake::Kept {
                                p.kept = true;
                            } else {
                                *p = PixelStats {
                                    geo: p.geo,
                                    ..Default::default()
                                };
                            }
                        }
                    }
                    // A tile all of whose pixels have stopped takes nothing: no result to
                    // send (the film and the statistics would not change).
                    if let (false, Some(t)) = (after_probe, &takes)
                        && t.iter().all(|&k| k == PixelTake::Skip)
                    {
                        return RayCounts {
                            samples_skipped: t.len() as u64 * pass.samples.len() as u64,
                            ..Default::default()
                        };
                    }
                    mark(&in_flight, generation, shown, true);
                    let result = render_tile(
                        &ctx,
                        tile,
                        pass.samples.clone(),
                        pass.light_samples,
                        pass.light_integrator,
                        scale,
                        takes.as_deref(),
                        !pass.preview,
                        &cancelled,
                    );
                    mark(&in_flight, generation, shown, false);
                    if let (Some(st), Some(r)) = (tile_stats.as_mut(), result.as_ref()) {
                        st.resize(r.n.len(), PixelStats::default());
                        for (k, p) in st.iter_mut().enumerate() {
                            p.n += r.n[k];
                            p.sum += luminance(r.sum[k]) as f64;
                            p.sum2 += r.sum_lum2[k] as f64;
                            p.geo.merge(&r.geo[k]);
                        }
                    }
                    let result = match result {
                        Some(r) if pass.probe && adaptive => {
                            // Kept for the next pass, not sent: only a kept probe is part of
                            // the estimate.
                            let counts = r.rays;
                            *lock(&probes[ti]) = Some(r);
                            return counts;
                        }
                        Some(mut r) if after_probe => {
                            if let (Some(p), Some(t)) = (lock(&probes[ti]).take(), &takes) {
                                r.keep_probe(&p, slots, |k| t[k] == PixelTake::Kept);
                                r.rays.probes_dropped += (0..t.len())
                                    .filter(|&k| t[k] != PixelTake::Kept && p.n[k] > 0)
                                    .count()
                                    as u64;
                            }
                            Some(r)
                        }
                        r => r,
                    };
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

/// A lock whose holder never panics while holding it; if one did, its data is still whole.
fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    match m.lock() {
        Ok(g) => g,
        Err(p) => p.into_inner(),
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
