//! Adaptive supersampling: per-pixel running statistics, what the first samples saw, and,
//! between passes, which pixels still need samples.

use super::RenderSettings;
use super::tile::{PixelTake, TILE_SIZE, Tile};
use crate::integrator::{GEO_VERTICES, GeoPoint, Path};
use rayon::prelude::*;
use std::sync::Mutex;

/// Samples after which a pixel that lies inside one smooth surface with one shadow class and
/// no sampling noise, in a neighbourhood of the same, stops in a progressive plan (a final
/// render's probe pass stops it at its centre sample instead, [`super::PassPlan::probe`]):
/// its first sample and that sample's reflection through the pixel's centre
/// ([`PixelTake::Pair`]), whose mean is exact for an integrand linear over the pixel. Every
/// other pixel's samples are the plain render's, so an edge pixel keeps the sequence's strata
/// whole.
pub const SMOOTH_SPP: u32 = 2;

/// How far from its pixel's mean a kept probe may be, relative to it (floored at 1e-3): the
/// midpoint rule's error over a smooth integrand is its curvature over the pixel, about a
/// 24th of the second differences of the neighbours' probes, at most an 8th where the
/// integrand has a kink (a visibility event in a penumbra); a pixel whose second differences
/// allow more takes the sequence's samples instead.
const PROBE_TOLERANCE: f64 = 1e-4;

/// Normals closer than this (cosine, about 8 degrees) belong to one smooth surface: a fine
/// mesh's neighbouring facets do, a crease or a coarse facet's edge does not.
const SMOOTH_COS: f32 = 0.99;

/// A point farther than this from the other's plane, relative to the path length, is a depth
/// jump (a silhouette, or a mirror image's).
const DEPTH_JUMP: f32 = 0.01;

/// What a pixel's samples saw: the first sample's surface vertices and signature, and whether
/// any later sample saw something discontinuous with them, or any carried sampling noise.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PixelGeo {
    /// The first sample's signature ([`Path::surfaces`]; materials and shadow classes); 0:
    /// no sample yet.
    pub surfaces: u64,
    /// The first sample's vertices ([`Path::geo`]).
    pub geo: [GeoPoint; GEO_VERTICES],
    /// Some sample was discontinuous with the first ([`PixelGeo::continuous`]).
    pub mixed: bool,
    /// Some sample's light came from random samples ([`Path::noisy`]).
    pub noisy: bool,
}

/// Whether two vertices lie on one smooth surface: both absent, or normals within
/// [`SMOOTH_COS`] and each point within [`DEPTH_JUMP`] of the other's tangent plane.
fn same_surface(a: &GeoPoint, b: &GeoPoint) -> bool {
    if a.dist == 0.0 || b.dist == 0.0 {
        return a.dist == b.dist;
    }
    let tol = DEPTH_JUMP * a.dist.max(b.dist);
    let d = b.p - a.p;
    a.n.dot(b.n) >= SMOOTH_COS && a.n.dot(d).abs() <= tol && b.n.dot(d).abs() <= tol
}

impl PixelGeo {
    /// Of one sample.
    pub fn of(path: &Path) -> Self {
        PixelGeo {
            surfaces: path.surfaces.max(1),
            geo: path.geo,
            mixed: false,
            noisy: path.noisy,
        }
    }

    /// Whether the two saw one smooth surface (the same materials and shadow classes, their
    /// vertices on one smooth surface each): no edge between them.
    pub fn continuous(&self, other: &PixelGeo) -> bool {
        self.surfaces == other.surfaces
            && self
                .geo
                .iter()
                .zip(&other.geo)
                .all(|(a, b)| same_surface(a, b))
    }

    /// Adds what `other` (more samples of the same pixel) saw.
    pub fn merge(&mut self, other: &PixelGeo) {
        if other.surfaces == 0 {
            return;
        }
        if self.surfaces == 0 {
            *self = *other;
            return;
        }
        // (Once mixed, always mixed: no need to compare again.)
        if !self.mixed {
            self.mixed = other.mixed || !self.continuous(other);
        }
        self.noisy |= other.noisy;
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
    /// What the samples saw ([`super::tile::TileResult::geo`]).
    pub geo: PixelGeo,
    /// The pixel kept its probe ([`super::PixelTake::Kept`]) and is done: its one sample is
    /// the midpoint rule over a smooth pixel, not a draw whose variance `n` could tell.
    pub kept: bool,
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
}

/// The 8 neighbours of `(x, y)` in ring order (each next to the one before), those inside
/// the `w` x `h` image.
fn ring(x: usize, y: usize, w: usize, h: usize) -> impl Iterator<Item = Option<usize>> {
    const RING: [(i64, i64); 8] = [
        (-1, -1),
        (0, -1),
        (1, -1),
        (1, 0),
        (1, 1),
        (0, 1),
        (-1, 1),
        (-1, 0),
    ];
    RING.iter().map(move |&(dx, dy)| {
        let (xx, yy) = (x as i64 + dx, y as i64 + dy);
        (xx >= 0 && yy >= 0 && xx < w as i64 && yy < h as i64)
            .then(|| yy as usize * w + xx as usize)
    })
}

/// Per pixel of the image (row-major), whether it is discontinuous with its right and lower
/// neighbours, kept between one job's passes by [`active_mask`]: that depends only on the two
/// pixels' first samples ([`PixelGeo::merge`] never changes them), so once both have one the
/// answer is final and is not searched for again in later passes.
#[derive(Debug, Default)]
pub(super) struct EdgeCache(Vec<u8>);

impl EdgeCache {
    const RIGHT: u8 = 1;
    const DOWN: u8 = 2;
    /// Both neighbours (those inside the image) and the pixel had samples: final.
    const KNOWN: u8 = 4;
}

/// Per pixel of the image (row-major), what it takes in the next pass.
///
/// The first pass gives every pixel one sample. After it, a pixel's own samples never decide
/// its own count: only its 8 neighbours' do, whose samples are independent of its own, so
/// stopping does not bias its mean toward what its first samples happened to show. (What
/// remains is second order: a neighbour's count depends on this pixel's samples.) Then a
/// pixel is
/// - **smooth** if no neighbour's samples saw a discontinuity among themselves, no two
///   neighbours next to each other are discontinuous ([`PixelGeo::continuous`]: depth or
///   normal jumps, other materials or shadow classes, also in the mirror image), and no
///   neighbour's light was sampled. It completes its antithetic pair ([`PixelTake::Pair`])
///   and stops (after a probe pass, see below): its integrand is smooth over the pixel. An
///   edge through the pixel, or next to it, splits its ring of neighbours into two arcs, so
///   it is never smooth.
/// - otherwise it gets at least `min_spp` samples, and goes on while some neighbour's
///   estimated relative error ([`PixelStats::relative_error`]) exceeds the threshold
///   (Cycles' filtered convergence without the pixel itself: the neighbours' errors pool
///   eight estimates of what is, on a smooth noise field or along an edge, the same), or
///   while a sliver of an edge between two neighbours that its samples might have missed
///   could cost more than the threshold.
///
/// After a probe pass (`after_probe`, every pixel's one sample at its centre), a smooth pixel
/// whose neighbours' probes bound the midpoint rule's error within [`PROBE_TOLERANCE`] keeps
/// its probe ([`PixelTake::Kept`]) and is done; every other pixel drops it and takes the
/// pass's samples (the caller forgets its probe's statistics but not what it saw).
///
/// With `pixel_center` (no antialiasing) and under global illumination (every sample noisy)
/// the smooth rule is off and only the variance rule decides.
pub(super) fn active_mask(
    tiles: &[Tile],
    stats: &[Mutex<Vec<PixelStats>>],
    s: &RenderSettings,
    edges: &mut EdgeCache,
    after_probe: bool,
) -> Vec<PixelTake> {
    let (w, h) = (s.width as usize, s.height as usize);
    // Each pixel's statistics where they are, in its tile's (no copy of the whole image:
    // that cost a 30 MB allocation and its page faults every pass).
    let ts = TILE_SIZE as usize;
    let ntx = w.div_ceil(ts);
    let mut grid = vec![0usize; ntx * h.div_ceil(ts)];
    for (k, t) in tiles.iter().enumerate() {
        grid[(t.y0 as usize / ts) * ntx + t.x0 as usize / ts] = k;
    }
    let guards: Vec<_> = stats
        .iter()
        .map(|st| match st.lock() {
            Ok(g) => g,
            Err(p) => p.into_inner(),
        })
        .collect();
    // (A tile not rendered yet has no statistics: its pixels have no samples.)
    let empty = PixelStats::default();
    let at = |x: usize, y: usize| -> &PixelStats {
        let k = grid[(y / ts) * ntx + x / ts];
        let t = &tiles[k];
        guards[k]
            .get((y - t.y0 as usize) * t.w as usize + x - t.x0 as usize)
            .unwrap_or(&empty)
    };
    let tau = s.noise_threshold as f64;
    let smooth_rule = !s.pixel_center && s.gi == crate::scene::GiMode::Off;
    // First, per pixel: what its ring's tests read, and whether it is discontinuous with its
    // right and lower neighbours (a ring's consecutive neighbours are always side by side or
    // one above the other), with the difference of the means across.
    // (Kept small: one per pixel, written every mask. The steps across are NaN where no edge
    // lies between; f32 holds means and steps to 1e-7, far below any threshold.)
    #[derive(Clone, Copy)]
    struct Px {
        n: u32,
        mean: f32,
        right: f32,
        down: f32,
        kept: bool,
        unconverged: bool,
        uneven: bool,
    }
    let mut px = vec![
        Px {
            n: 0,
            mean: 0.0,
            right: f32::NAN,
            down: f32::NAN,
            kept: false,
            unconverged: false,
            uneven: false,
        };
        w * h
    ];
    if edges.0.len() != w * h {
        edges.0 = vec![0; w * h];
    }
    px.par_chunks_mut(w)
        .zip(edges.0.par_chunks_mut(w))
        .enumerate()
        .for_each(|(y, (row, known))| {
            for (x, (o, e)) in row.iter_mut().zip(known.iter_mut()).enumerate() {
                let p = at(x, y);
                let mean = |q: &PixelStats| q.sum / q.n.max(1) as f64;
                let right = (x + 1 < w).then(|| at(x + 1, y));
                let down = (y + 1 < h).then(|| at(x, y + 1));
                if *e & EdgeCache::KNOWN == 0 {
                    let breaks =
                        |q: Option<&PixelStats>| q.is_some_and(|q| !p.geo.continuous(&q.geo));
                    let sampled = |q: Option<&PixelStats>| q.is_none_or(|q| q.n > 0);
                    *e = if breaks(right) { EdgeCache::RIGHT } else { 0 }
                        | if breaks(down) { EdgeCache::DOWN } else { 0 };
                    if p.n > 0 && sampled(right) && sampled(down) {
                        *e |= EdgeCache::KNOWN;
                    }
                }
                let across = |q: Option<&PixelStats>, bit: u8| {
                    q.filter(|_| *e & bit != 0)
                        .map_or(f32::NAN, |q| (mean(p) - mean(q)).abs() as f32)
                };
                *o = Px {
                    n: p.n,
                    kept: p.kept,
                    mean: mean(p) as f32,
                    unconverged: !p.kept && p.relative_error() > tau,
                    uneven: p.geo.mixed || p.geo.noisy,
                    right: across(right, EdgeCache::RIGHT),
                    down: across(down, EdgeCache::DOWN),
                };
            }
        });
    drop(guards);
    // The step between consecutive ring neighbours `a` and `b` (side by side or one above
    // the other): the difference of means if they are discontinuous.
    let step = |a: usize, b: usize| -> Option<f64> {
        let (lo, hi) = (a.min(b), a.max(b));
        let d = if hi == lo + 1 {
            px[lo].right
        } else {
            px[lo].down
        };
        (!d.is_nan()).then_some(d as f64)
    };
    let mut out = vec![PixelTake::Skip; w * h];
    out.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        for (x, o) in row.iter_mut().enumerate() {
            let i = y * w + x;
            let n = px[i].n;
            if px[i].kept {
                *o = PixelTake::Skip;
                continue;
            }
            if n == 0 {
                *o = PixelTake::All;
                continue;
            }
            let mut smooth = true;
            let mut prev: Option<usize> = None;
            let mut first: Option<usize> = None;
            let mut needs = false;
            // The largest difference of means across an edge between two neighbours, and
            // the neighbours' mean luminance.
            let (mut delta, mut level, mut count) = (0.0f64, 0.0f64, 0u32);
            for j in ring(x, y, w, h) {
                let Some(j) = j else {
                    prev = None;
                    continue;
                };
                needs |= px[j].unconverged;
                smooth &= !px[j].uneven;
                if let Some(k) = prev
                    && let Some(d) = step(k, j)
                {
                    smooth = false;
                    delta = delta.max(d);
                }
                level += px[j].mean as f64;
                count += 1;
                first.get_or_insert(j);
                prev = Some(j);
            }
            // The ring closes: its last neighbour is next to its first (both inside).
            if let (Some(a), Some(b)) = (first, prev)
                && x > 0
                && y > 0
                && let Some(d) = step(b, a)
            {
                smooth = false;
                delta = delta.max(d);
            }
            let smooth = smooth && smooth_rule;
            // An edge between neighbours whose samples all fell on one side of it each (an
            // edge along a row or column) shows no variance anywhere; a sliver of the other
            // side that this pixel's `n` samples missed (coverage about 1 / n) could still
            // cost `delta / n`.
            let level = (level / count.max(1) as f64).abs().max(1e-3);
            let sliver = !s.pixel_center && delta / (n as f64 * level) > tau;
            *o = if after_probe {
                // (Pixels on the image's border have no second differences: never kept.)
                let flat = smooth && x > 0 && y > 0 && x + 1 < w && y + 1 < h && {
                    let m = |k: usize| px[k].mean as f64;
                    let c = m(i);
                    let d2x = m(i - 1) + m(i + 1) - 2.0 * c;
                    let d2y = m(i - w) + m(i + w) - 2.0 * c;
                    (d2x.abs() + d2y.abs()) / 8.0 <= PROBE_TOLERANCE * c.abs().max(1e-3)
                };
                if flat {
                    PixelTake::Kept
                } else {
                    PixelTake::All
                }
            } else if smooth {
                if n < SMOOTH_SPP {
                    PixelTake::Pair
                } else {
                    PixelTake::Skip
                }
            } else if n < s.min_spp || needs || sliver {
                PixelTake::All
            } else {
                PixelTake::Skip
            };
        }
    });
    out
}
