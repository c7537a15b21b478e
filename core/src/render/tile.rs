//! Tiles: the rectangles of the image that workers render, what one tile's pass returns, and
//! the rendering of one tile (its rows' samples traced together as packets).

use super::adaptive::PixelGeo;
use super::deep::{DeepTile, PixelTerms};
use super::{PinholeCamera, RenderSettings};
use crate::geometry::{Intersector, IntersectorKind, ProjectedIntersector, WatertightIntersector};
use crate::integrator::LightIntegrator;
use crate::integrator::{
    DeepLayout, Integrator, Path, RayCounts, Recorder, SampleSettings, Scratch,
};
use crate::prepared::PreparedScene;
use crate::sampling::{hash, pixel_samples4};
use crate::scene::Scene;
use crate::shading::ShadeParams;
use glam::Vec3;
use std::sync::Arc;

use crate::color::luminance;

/// Tile side in pixels (Mitsuba's block size).
pub const TILE_SIZE: u32 = 32;

/// A rectangle of the image.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Tile {
    /// Left column.
    pub x0: u32,
    /// Top row.
    pub y0: u32,
    /// Width.
    pub w: u32,
    /// Height.
    pub h: u32,
}

impl Tile {
    /// Whether the two rectangles share a pixel.
    pub fn meets(&self, o: &Tile) -> bool {
        self.x0 < o.x0 + o.w
            && o.x0 < self.x0 + self.w
            && self.y0 < o.y0 + o.h
            && o.y0 < self.y0 + self.h
    }
}

/// The tiles of a `width` x `height` image, centre first (the interesting part shows up first).
pub fn tiles(width: u32, height: u32) -> Vec<Tile> {
    let mut out = Vec::new();
    for y0 in (0..height).step_by(TILE_SIZE as usize) {
        for x0 in (0..width).step_by(TILE_SIZE as usize) {
            out.push(Tile {
                x0,
                y0,
                w: TILE_SIZE.min(width - x0),
                h: TILE_SIZE.min(height - y0),
            });
        }
    }
    let (cx, cy) = (width as f32 / 2.0, height as f32 / 2.0);
    let d = |t: &Tile| {
        let (x, y) = (
            t.x0 as f32 + t.w as f32 / 2.0 - cx,
            t.y0 as f32 + t.h as f32 / 2.0 - cy,
        );
        x * x + y * y
    };
    out.sort_by(|a, b| d(a).total_cmp(&d(b)));
    out
}

/// What a render needs, shared by every tile.
pub struct RenderContext {
    /// Geometry and lights.
    pub accel: Arc<PreparedScene>,
    /// Materials and model.
    pub shade: ShadeParams,
    /// The settings.
    pub settings: RenderSettings,
    /// The camera.
    pub camera: PinholeCamera,
    /// Record the deep framebuffer's terms ([`super::DeepFilm`]) in this layout (None: off).
    pub deep: Option<DeepLayout>,
    /// A render region (image pixels): only the tiles that meet it are traced, each exactly as
    /// in a full render, so the region's pixels equal a full render's (None: the whole image).
    pub region: Option<Tile>,
}

impl RenderContext {
    /// Builds the acceleration structure and everything else for `scene` and `settings`.
    pub fn new(scene: &Scene, settings: &RenderSettings) -> Self {
        Self::with_accel(
            scene,
            settings,
            Arc::new(PreparedScene::new(scene, settings.light)),
        )
    }

    /// Like [`RenderContext::new`] but reusing an acceleration structure built for this scene's
    /// geometry and `settings.light` (with any camera: rays start at the eye in the structure's
    /// local coordinates).
    pub fn with_accel(scene: &Scene, settings: &RenderSettings, accel: Arc<PreparedScene>) -> Self {
        let camera = PinholeCamera::with_origin(
            &scene.camera,
            settings.width,
            settings.height,
            accel.origin,
        );
        let mut shade = ShadeParams::from_scene(scene, settings.model);
        if settings.gi != crate::scene::GiMode::Off
            && settings.model == crate::scene::ShadingModel::Physical
        {
            shade.ambient = 0.0; // global illumination replaces the ambient term
        }
        RenderContext {
            accel,
            shade,
            settings: settings.clone(),
            camera,
            deep: None,
            region: None,
        }
    }

    /// This context with the deep framebuffer's terms recorded, if the scene allows (the error
    /// says why not).
    pub fn with_deep(mut self) -> Result<Self, String> {
        self.deep = Some(self.deep_layout()?);
        Ok(self)
    }

    /// The deep framebuffer's layout for this context, if the scene and settings allow one
    /// (the error says why not).
    pub fn deep_layout(&self) -> Result<DeepLayout, String> {
        if self.settings.gi != crate::scene::GiMode::Off
            && self.settings.model == crate::scene::ShadingModel::Physical
        {
            return Err(
                "global illumination's bounced light is not kept per term (a color change retraces)"
                    .into(),
            );
        }
        DeepLayout::new(
            &self.accel.lights,
            self.shade.materials.len(),
            self.settings.max_depth,
        )
    }

    /// An empty film for this context's renders (with a deep framebuffer when it records one).
    pub fn film(&self) -> super::Film {
        let (w, h) = (self.settings.width, self.settings.height);
        match self.deep {
            Some(l) => {
                super::Film::with_deep(w, h, super::DeepFilm::new(w, h, l, self.settings.max_depth))
            }
            None => super::Film::new(w, h),
        }
    }
}

/// The samples one tile received in one pass.
#[derive(Clone, Debug)]
pub struct TileResult {
    /// Render generation this belongs to.
    pub generation: u64,
    /// Pass index.
    pub pass: u32,
    /// Where, in the pass's pixels.
    pub tile: Tile,
    /// The pass's resolution divisor ([`crate::render::PassPlan::scale`]): each pixel of the
    /// tile stands for a `scale` x `scale` block of the image.
    pub scale: u32,
    /// Per pixel (row-major in the tile): sum of the samples' RGB.
    pub sum: Vec<Vec3>,
    /// Per pixel: sum of the squared luminance of the samples (for the running variance).
    pub sum_lum2: Vec<f32>,
    /// Per pixel: number of samples added.
    pub n: Vec<u32>,
    /// Per pixel: the [`crate::integrator::class_bits`] of its samples' first hits, or-ed.
    pub class: Vec<u8>,
    /// Per pixel: what its samples saw, for adaptive sampling's smoothness test; empty unless
    /// the render is adaptive.
    pub geo: Vec<PixelGeo>,
    /// Rays traced.
    pub rays: RayCounts,
    /// Samples dropped because they were not finite (the framebuffer guard).
    pub nonfinite: u64,
    /// The samples' deep framebuffer terms, when recorded (those of dropped samples left out).
    pub deep: Option<Box<DeepTile>>,
}

/// What a pixel takes in one pass of an adaptive render ([`render_tile`]'s `takes`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PixelTake {
    /// Nothing.
    Skip,
    /// Every sample of the pass.
    All,
    /// Only sample 1 (if the pass holds it), placed at sample 0's reflection through the
    /// pixel's centre: it ends a smooth pixel's antithetic pair (see
    /// [`super::adaptive::SMOOTH_SPP`]). Each of the two is uniform over the pixel, so the
    /// pair is unbiased, and its mean is exact for an integrand linear over the pixel.
    Pair,
    /// One sample through the pixel's centre (a probe pass's, [`super::PassPlan::probe`]),
    /// with sample 0's light samples.
    Centre,
    /// Nothing traced: the pixel is smooth and its probe sample stands for its sample 0 (the
    /// job adds it to the tile, [`TileResult::keep_probe`]).
    Kept,
}

/// Where a pixel sample goes in its pixel.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Place {
    /// The sequence's point for its index.
    Sequence,
    /// Sample 0's point reflected through the centre ([`PixelTake::Pair`]).
    Reflected,
    /// The centre ([`PixelTake::Centre`]).
    Centre,
}

impl TileResult {
    /// Moves the pixels of `probe` (the same tile's probe pass) for which `kept` holds into
    /// this result, whose own samples of them must be none: their colors, counts, classes and
    /// deep terms (`slots` values per entry), what the film takes. (What they saw is the job's,
    /// which took it from the probe pass. A kept pixel's probe was finite: a pixel without
    /// samples is never kept.)
    pub fn keep_probe(&mut self, probe: &TileResult, slots: usize, kept: impl Fn(usize) -> bool) {
        debug_assert_eq!(self.tile, probe.tile);
        for k in (0..self.n.len()).filter(|&k| kept(k)) {
            debug_assert_eq!(self.n[k], 0);
            self.sum[k] += probe.sum[k];
            self.sum_lum2[k] += probe.sum_lum2[k];
            self.n[k] += probe.n[k];
            self.class[k] |= probe.class[k];
        }
        if let (Some(d), Some(p)) = (self.deep.as_deref_mut(), probe.deep.as_deref()) {
            let mut out = DeepTile::default();
            out.offsets.push(0);
            for k in 0..self.n.len() {
                let src = if kept(k) { p } else { &*d };
                let (a, b) = (src.offsets[k] as usize, src.offsets[k + 1] as usize);
                out.keys.extend_from_slice(&src.keys[a..b]);
                out.vals.extend_from_slice(&src.vals[a * slots..b * slots]);
                out.offsets.push(out.keys.len() as u32);
            }
            *d = out;
        }
    }
}

/// Renders pixel samples `samples` of `tile` with `light_samples` shadow samples per light
/// triangle and area lights integrated by `light_integrator` (a pass's, [`super::PassPlan`]);
/// with `takes` (one per pixel of the tile, row-major) only what each pixel takes.
/// At `scale` > 1 the tile is one of the image reduced by `scale` (rounded up): each of its
/// pixels is one `scale`-square block of the image, sampled over the block.
/// `cancelled` is polled once per row; a cancelled tile returns `None`. With `record` (and
/// [`RenderContext::deep`], at scale 1) the tile also carries its deep framebuffer terms.
#[allow(clippy::too_many_arguments)]
pub fn render_tile(
    ctx: &RenderContext,
    tile: Tile,
    samples: std::ops::Range<u32>,
    light_samples: u32,
    light_integrator: LightIntegrator,
    scale: u32,
    takes: Option<&[PixelTake]>,
    record: bool,
    cancelled: &dyn Fn() -> bool,
) -> Option<TileResult> {
    let scale = scale.max(1);
    let record = ctx.deep.filter(|_| record && scale == 1);
    let args = (
        tile,
        samples,
        light_samples,
        light_integrator,
        scale,
        takes,
        record,
    );
    match ctx.settings.intersector {
        IntersectorKind::Projected => {
            render_tile_with::<ProjectedIntersector>(ctx, args, cancelled)
        }
        IntersectorKind::Watertight => {
            render_tile_with::<WatertightIntersector>(ctx, args, cancelled)
        }
    }
}

/// `n` copies of `v`, written. The film keeps a tile's buffers ([`super::Film::merge_owned`]),
/// so they are often fresh memory; `vec![0; n]` leaves that mapped to the shared zero page, and
/// the first `+=` then takes a copy-on-write fault, whose TLB flush reaches every core.
/// `black_box` keeps the fill from being turned back into a lazily mapped `calloc`.
fn written<T: Copy>(n: usize, v: T) -> Vec<T> {
    let mut x = Vec::with_capacity(n);
    x.resize(n, std::hint::black_box(v));
    x
}

type TileArgs<'a> = (
    Tile,
    std::ops::Range<u32>,
    u32,
    LightIntegrator,
    u32,
    Option<&'a [PixelTake]>,
    Option<DeepLayout>,
);

fn render_tile_with<I: Intersector>(
    ctx: &RenderContext,
    (tile, samples, light_samples, light_integrator, scale, takes, record): TileArgs,
    cancelled: &dyn Fn() -> bool,
) -> Option<TileResult> {
    let s = &ctx.settings;
    let integrator = Integrator {
        accel: &ctx.accel,
        shade: &ctx.shade,
        settings: SampleSettings {
            light_samples,
            sampler: s.sampler,
            max_depth: s.max_depth,
            classify_shadows: s.classify_shadows,
            light_integrator,
            russian_roulette: s.russian_roulette && light_integrator == LightIntegrator::Sampled,
            signatures: s
                .adaptive()
                .then(|| crate::integrator::surface_weight(s.noise_threshold)),
            // GI is defined for the physical model only (the classic model stays the seed's).
            gi: if s.model == crate::scene::ShadingModel::Physical {
                s.gi
            } else {
                crate::scene::GiMode::Off
            },
        },
    };
    let npx = (tile.w * tile.h) as usize;
    let mut out = TileResult {
        generation: 0,
        pass: 0,
        tile,
        scale,
        sum: written(npx, Vec3::ZERO),
        sum_lum2: written(npx, 0.0),
        n: written(npx, 0),
        class: written(npx, 0),
        // Only adaptive sampling reads signatures (and only then are they computed).
        geo: if s.adaptive() {
            vec![PixelGeo::default(); npx]
        } else {
            Vec::new()
        },
        rays: RayCounts::default(),
        nonfinite: 0,
        deep: None,
    };
    let mut scratch = Scratch::default();
    if integrator.settings.gi == crate::scene::GiMode::Radiosity {
        // The VPL sets of this pass's pixel samples (each a function of the seed and the
        // sample only, so every tile traces the same ones).
        scratch.vpls = crate::integrator::VplSets::trace::<I>(
            &ctx.accel,
            &ctx.shade,
            s.max_depth,
            s.seed,
            samples.start as u64..samples.end as u64,
            s.vpl_clamp,
            &mut out.rays,
        );
    }
    // Deep terms: per pixel of the current row, then the tile's.
    let slots = record.map_or(0, |l| l.slots());
    // (Shared by the flush closure and the row loop.)
    let row_terms: std::cell::RefCell<Vec<PixelTerms>> = Default::default();
    let mut deep = DeepTile::default();
    if let Some(layout) = record {
        scratch.record = Some(Recorder::new(layout, &ctx.accel.lights, ctx.shade.model));
        row_terms
            .borrow_mut()
            .resize(tile.w as usize, PixelTerms::default());
        deep.offsets.reserve(npx + 1);
        deep.offsets.push(0);
    }
    let (fw, fh) = (ctx.camera.width, ctx.camera.height);
    let (w, h) = (fw as f32, fh as f32);
    // A row's samples trace together (as ray packets, see `Integrator::radiance_packets`), at
    // most `BATCH` at a time, so memory stays small at any sample count.
    const BATCH: usize = 1024;
    let mut paths: Vec<Path> = Vec::with_capacity(BATCH.min(tile.w as usize * samples.len()));
    let mut owner: Vec<u32> = Vec::with_capacity(paths.capacity());
    let mut flush = |paths: &mut Vec<Path>, owner: &mut Vec<u32>, out: &mut TileResult| {
        integrator.radiance_packets::<I>(paths, &mut out.rays, &mut scratch);
        if let Some(rec) = scratch.record.as_mut() {
            // A dropped (non-finite) sample's terms are dropped with it.
            let mut row_terms = row_terms.borrow_mut();
            for t in rec.terms.drain(..) {
                let p = t.path as usize;
                if paths[p].radiance.is_finite() {
                    let tx = owner[p] as usize % tile.w as usize;
                    row_terms[tx].add(slots, t.key, t.slot as usize, t.value);
                }
            }
        }
        for (p, &k) in paths.iter().zip(owner.iter()) {
            let (c, k) = (p.radiance, k as usize);
            if !c.is_finite() {
                out.nonfinite += 1; // never averaged in
                continue;
            }
            out.sum[k] += c;
            let l = luminance(c);
            out.sum_lum2[k] += l * l;
            out.n[k] += 1;
            out.class[k] |= p.primary_class;
            if let Some(g) = out.geo.get_mut(k) {
                g.merge(&PixelGeo::of(p));
            }
        }
        paths.clear();
        owner.clear();
    };
    // Pixel samples wait here in fours for their positions, which are computed four at a time
    // (`pixel_samples4`); paths are pushed in the same order as one at a time.
    let mut pending: Vec<(u32, u64, u64, [f32; 4], Place)> = Vec::with_capacity(4);
    type Flush<'f> = dyn FnMut(&mut Vec<Path>, &mut Vec<u32>, &mut TileResult) + 'f;
    let push_pending = |pending: &mut Vec<(u32, u64, u64, [f32; 4], Place)>,
                        paths: &mut Vec<Path>,
                        owner: &mut Vec<u32>,
                        out: &mut TileResult,
                        flush: &mut Flush| {
        if pending.is_empty() {
            return;
        }
        let offs = if s.pixel_center {
            [glam::Vec2::splat(0.5); 4]
        } else if s.random_pixels {
            std::array::from_fn(|l| {
                let (pixel, sample) = pending.get(l).map_or((0, 0), |p| (p.1, p.2));
                let h = hash(&[pixel, sample, 0x5049_5845_4c53]);
                // 24 random bits each: exactly representable, in [0, 1).
                glam::Vec2::new(
                    (h >> 40) as f32 * (1.0 / 16_777_216.0),
                    ((h >> 8) & 0xFF_FFFF) as f32 * (1.0 / 16_777_216.0),
                )
            })
        } else {
            // A pair's second sample is the reflection of sample 0.
            let lane = |l: usize| {
                pending.get(l).map_or((0, 0), |p| {
                    (p.1, if p.4 == Place::Reflected { 0 } else { p.2 })
                })
            };
            let mut offs = pixel_samples4(
                std::array::from_fn(|l| lane(l).0),
                std::array::from_fn(|l| lane(l).1),
            );
            for (o, p) in offs.iter_mut().zip(pending.iter()) {
                match p.4 {
                    Place::Sequence => {}
                    Place::Reflected => *o = glam::Vec2::ONE - *o,
                    Place::Centre => *o = glam::Vec2::splat(0.5),
                }
            }
            offs
        };
        for (&(k, pixel, sample, [bx, by, bw, bh], _), off) in pending.iter().zip(offs) {
            let ray = ctx.camera.ray((bx + off.x * bw) / w, (by + off.y * bh) / h);
            let mut path = integrator.start(ray, pixel, sample, &mut out.rays);
            path.slot = paths.len() as u32;
            paths.push(path);
            owner.push(k);
            if paths.len() == BATCH {
                flush(paths, owner, out);
            }
        }
        pending.clear();
    };
    for ty in 0..tile.h {
        if cancelled() {
            return None;
        }
        for tx in 0..tile.w {
            let (px, py) = (tile.x0 + tx, tile.y0 + ty);
            // A block of a reduced pass: its first image pixel and its size (clipped at the
            // image's edge). At scale 1 this is the pixel itself, bit for bit.
            let (bx, by) = (px * scale, py * scale);
            let bw = scale.min(fw.saturating_sub(bx)).max(1) as f32;
            let bh = scale.min(fh.saturating_sub(by)).max(1) as f32;
            let pixel = if scale == 1 {
                hash(&[s.seed, px as u64, py as u64])
            } else {
                hash(&[s.seed, px as u64, py as u64, scale as u64])
            };
            let k = (ty * tile.w + tx) as usize;
            let take = takes.map_or(PixelTake::All, |a| a[k]);
            let mine = match take {
                PixelTake::Skip | PixelTake::Kept => 0..0,
                PixelTake::All => samples.clone(),
                PixelTake::Pair => samples.start.max(1)..samples.end.min(2),
                PixelTake::Centre => 0..1,
            };
            // A probe is not a sample of the sequence; a kept probe is the pixel's sample 0.
            if take != PixelTake::Centre {
                let probed = take == PixelTake::Kept && samples.contains(&0);
                out.rays.samples_skipped += (samples.len() - mine.len() - probed as usize) as u64;
            }
            let place = match take {
                _ if s.pixel_center || s.random_pixels => Place::Sequence,
                PixelTake::Pair => Place::Reflected,
                PixelTake::Centre => Place::Centre,
                _ => Place::Sequence,
            };
            for sample in mine {
                let block = [bx as f32, by as f32, bw, bh];
                pending.push((k as u32, pixel, sample as u64, block, place));
                if pending.len() == 4 {
                    push_pending(&mut pending, &mut paths, &mut owner, &mut out, &mut flush);
                }
            }
        }
        push_pending(&mut pending, &mut paths, &mut owner, &mut out, &mut flush);
        flush(&mut paths, &mut owner, &mut out);
        if record.is_some() {
            for t in row_terms.borrow_mut().iter_mut() {
                t.drain_into(&mut deep);
            }
        }
    }
    if record.is_some() {
        out.deep = Some(Box::new(deep));
    }
    Some(out)
}
