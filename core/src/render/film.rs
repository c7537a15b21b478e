use super::deep::{DeepFilm, Reshade};
use super::tile::{TILE_SIZE, Tile, TileResult};
use crate::color::luminance;
use glam::Vec3;
use rayon::prelude::*;

/// The accumulated image: per pixel the running sum and sum of squared luminance of its samples,
/// so that it holds the running mean and an estimate of its variance.
///
/// It is kept block by block, one block per tile of the image's grid ([`super::tiles`]). A
/// block that has received one tile *is* that tile's buffers, taken over by
/// [`Film::merge_owned`] without a copy; only a second merge gives it sums in `f64`. A
/// one-pass render (the command line's usual job) thus never writes a second image, whose
/// page faults and merges would cost the thread that competes with the tracers.
#[derive(Clone, Debug)]
pub struct Film {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Blocks per row of the grid.
    cols: u32,
    /// Row-major over the grid.
    blocks: Vec<Block>,
    /// Non-finite samples dropped so far.
    pub nonfinite: u64,
    /// The deep framebuffer, when the render records one: it takes every tile's terms.
    pub deep: Option<DeepFilm>,
    /// After [`Film::reshade`]: the parameters and their chain coefficients, with which the
    /// blocks' colors are recomputed from the terms as later tiles arrive.
    reshaded: Option<(Reshade, Vec<Vec3>)>,
}

/// One tile of the grid.
#[derive(Clone, Debug)]
enum Block {
    /// No samples yet.
    Empty,
    /// Exactly one tile's samples, in the tile's own buffers. Its `f32` sums are exactly what
    /// `f64` sums hold after adding them once, so nothing is lost until a second merge.
    One(Single),
    /// Two or more merges.
    Sum(Accum),
}

/// A tile's per-pixel buffers ([`TileResult`]'s), row-major in the block.
#[derive(Clone, Debug)]
struct Single {
    sum: Vec<Vec3>,
    sum_lum2: Vec<f32>,
    n: Vec<u32>,
    class: Vec<u8>,
}

/// Running per-pixel sums in `f64` (a long progressive render adds millions of samples).
#[derive(Clone, Debug)]
struct Accum {
    sum: Vec<[f64; 3]>,
    sum_lum2: Vec<f64>,
    n: Vec<u32>,
    class: Vec<u8>,
}

/// One pixel's sums.
#[derive(Clone, Copy, Default)]
struct Px {
    sum: [f64; 3],
    sum_lum2: f64,
    n: u32,
    class: u8,
}

impl Block {
    #[inline]
    fn px(&self, k: usize) -> Px {
        match self {
            Block::Empty => Px::default(),
            Block::One(s) => Px {
                sum: s.sum[k].to_array().map(f64::from),
                sum_lum2: s.sum_lum2[k] as f64,
                n: s.n[k],
                class: s.class[k],
            },
            Block::Sum(a) => Px {
                sum: a.sum[k],
                sum_lum2: a.sum_lum2[k],
                n: a.n[k],
                class: a.class[k],
            },
        }
    }

    /// The block as `f64` sums (of `len` pixels), converting it if need be.
    fn accum(&mut self, len: usize) -> &mut Accum {
        if !matches!(self, Block::Sum(_)) {
            let a = match self {
                Block::One(s) => Accum {
                    sum: s.sum.iter().map(|v| v.to_array().map(f64::from)).collect(),
                    sum_lum2: s.sum_lum2.iter().map(|&x| x as f64).collect(),
                    n: s.n.clone(),
                    class: s.class.clone(),
                },
                _ => Accum {
                    sum: vec![[0.0; 3]; len],
                    sum_lum2: vec![0.0; len],
                    n: vec![0; len],
                    class: vec![0; len],
                },
            };
            *self = Block::Sum(a);
        }
        match self {
            Block::Sum(a) => a,
            _ => unreachable!("converted above"),
        }
    }
}

impl Film {
    /// An empty film.
    pub fn new(width: u32, height: u32) -> Film {
        let cols = width.div_ceil(TILE_SIZE);
        let rows = height.div_ceil(TILE_SIZE);
        Film {
            width,
            height,
            cols,
            blocks: vec![Block::Empty; (cols * rows) as usize],
            nonfinite: 0,
            deep: None,
            reshaded: None,
        }
    }

    /// An empty film that also keeps a deep framebuffer.
    pub fn with_deep(width: u32, height: u32, deep: DeepFilm) -> Film {
        Film {
            deep: Some(deep),
            ..Film::new(width, height)
        }
    }

    /// A film of `n` samples and shadow classes `class` per pixel (row-major) whose colors
    /// come from `deep` alone ([`Film::reshade`] sets them; black until then).
    pub fn from_counts(width: u32, height: u32, n: &[u32], class: &[u8], deep: DeepFilm) -> Film {
        let mut film = Film::with_deep(width, height, deep);
        for b in 0..film.blocks.len() {
            let (bx, by) = (b as u32 % film.cols, b as u32 / film.cols);
            let (bw, bh) = (film.block_width(bx), film.block_height(by));
            let mut a = Accum {
                sum: vec![[0.0; 3]; (bw * bh) as usize],
                sum_lum2: vec![0.0; (bw * bh) as usize],
                n: Vec::with_capacity((bw * bh) as usize),
                class: Vec::with_capacity((bw * bh) as usize),
            };
            for ty in 0..bh {
                for tx in 0..bw {
                    let i = ((by * TILE_SIZE + ty) * width + bx * TILE_SIZE + tx) as usize;
                    a.n.push(n.get(i).copied().unwrap_or(0));
                    a.class.push(class.get(i).copied().unwrap_or(0));
                }
            }
            if a.n.iter().any(|&k| k > 0) {
                film.blocks[b] = Block::Sum(a);
            }
        }
        film
    }

    /// The parameters of the last [`Film::reshade`], if any.
    pub fn reshaded(&self) -> Option<&Reshade> {
        self.reshaded.as_ref().map(|r| &r.0)
    }

    /// Recomputes every pixel from the deep framebuffer's terms under `r` (no ray traced) and
    /// keeps doing so for tiles that arrive later. The per-pixel sample counts and shadow
    /// classes stay; the squared-luminance sums, which the terms cannot give, are dropped, so
    /// the noise figures are unknown ([`Film::noise`] is None) from here on. The caller decides
    /// whether the change may be re-shaded ([`DeepFilm::check`]).
    pub fn reshade(&mut self, r: &Reshade) -> Result<(), String> {
        let deep = self
            .deep
            .as_ref()
            .ok_or("this render kept no deep framebuffer")?;
        if let Some(why) = deep.broken() {
            return Err(format!("the deep framebuffer is incomplete: {why}"));
        }
        let co = deep.coefficients(r);
        let lens: Vec<usize> = (0..self.blocks.len()).map(|b| self.block_len(b)).collect();
        self.blocks
            .par_iter_mut()
            .enumerate()
            .for_each(|(b, block)| reshade_block(block, deep, b, lens[b], &co));
        self.reshaded = Some((r.clone(), co));
        Ok(())
    }

    /// Pixels in block `b`.
    fn block_len(&self, b: usize) -> usize {
        let (bx, by) = (b as u32 % self.cols, b as u32 / self.cols);
        (self.block_width(bx) * self.block_height(by)) as usize
    }

    /// After a re-shade, block `b`'s colors from its terms again.
    fn refresh(&mut self, b: usize) {
        if let (Some((_, co)), Some(deep)) = (&self.reshaded, &self.deep) {
            let len = self.block_len(b);
            reshade_block(&mut self.blocks[b], deep, b, len, co);
        }
    }

    /// Width of the blocks in grid column `bx` (the last column may be narrower).
    fn block_width(&self, bx: u32) -> u32 {
        TILE_SIZE.min(self.width - bx * TILE_SIZE)
    }

    /// Height of the blocks in grid row `by` (the last row may be shorter).
    fn block_height(&self, by: u32) -> u32 {
        TILE_SIZE.min(self.height - by * TILE_SIZE)
    }

    /// The block holding pixel `(x, y)` and the pixel's index in it.
    fn locate(&self, x: u32, y: u32) -> (usize, usize) {
        let (bx, by) = (x / TILE_SIZE, y / TILE_SIZE);
        let k = (y - by * TILE_SIZE) * self.block_width(bx) + (x - bx * TILE_SIZE);
        ((by * self.cols + bx) as usize, k as usize)
    }

    fn px(&self, x: u32, y: u32) -> Px {
        let (b, k) = self.locate(x, y);
        self.blocks[b].px(k)
    }

    /// The grid block a tile covers exactly, if it does.
    fn block_of(&self, t: &TileResult) -> Option<usize> {
        let Tile { x0, y0, w, h } = t.tile;
        let aligned = x0 % TILE_SIZE == 0 && y0 % TILE_SIZE == 0;
        (aligned
            && x0 < self.width
            && y0 < self.height
            && w == self.block_width(x0 / TILE_SIZE)
            && h == self.block_height(y0 / TILE_SIZE))
        .then(|| ((y0 / TILE_SIZE) * self.cols + x0 / TILE_SIZE) as usize)
    }

    /// Adds a tile's samples. A tile of a reduced-resolution pass (a preview) is not part of
    /// the estimate and is ignored, and so are pixels outside the film.
    pub fn merge(&mut self, t: &TileResult) {
        if t.scale > 1 {
            return;
        }
        if let Some(d) = &mut self.deep {
            d.merge(t);
        }
        self.merge_colors(t);
        if self.reshaded.is_some() {
            let mut touched: Vec<usize> = Vec::new();
            let Tile { x0, y0, w, h } = t.tile;
            for y in y0..(y0 + h).min(self.height) {
                for x in x0..(x0 + w).min(self.width) {
                    let b = self.locate(x, y).0;
                    if !touched.contains(&b) {
                        touched.push(b);
                    }
                }
            }
            for b in touched {
                self.refresh(b);
            }
        }
    }

    /// [`Film::merge`]'s colors, sample counts and classes.
    fn merge_colors(&mut self, t: &TileResult) {
        self.nonfinite += t.nonfinite;
        let Tile { x0, y0, w, h } = t.tile;
        for ty in 0..h {
            for tx in 0..w {
                let (x, y) = (x0 + tx, y0 + ty);
                if x >= self.width || y >= self.height {
                    continue;
                }
                let (b, k) = self.locate(x, y);
                let len =
                    (self.block_width(x / TILE_SIZE) * self.block_height(y / TILE_SIZE)) as usize;
                let a = self.blocks[b].accum(len);
                let j = (ty * w + tx) as usize;
                let s = t.sum[j];
                let acc = &mut a.sum[k];
                acc[0] += s.x as f64;
                acc[1] += s.y as f64;
                acc[2] += s.z as f64;
                a.sum_lum2[k] += t.sum_lum2[j] as f64;
                a.n[k] += t.n[j];
                a.class[k] |= t.class[j];
            }
        }
    }

    /// [`Film::merge`], taking the tile's buffers over when it is the first tile of its block
    /// (no copy, no fresh film pages: the tracer wrote them).
    pub fn merge_owned(&mut self, t: Box<TileResult>) {
        if t.scale > 1 {
            return;
        }
        let npx = (t.tile.w * t.tile.h) as usize;
        let whole = [t.sum.len(), t.sum_lum2.len(), t.n.len(), t.class.len()] == [npx; 4];
        match self.block_of(&t) {
            Some(b) if whole && matches!(self.blocks[b], Block::Empty) => {
                if let Some(d) = &mut self.deep {
                    d.merge(&t);
                }
                self.nonfinite += t.nonfinite;
                let TileResult {
                    sum,
                    sum_lum2,
                    n,
                    class,
                    ..
                } = *t;
                self.blocks[b] = Block::One(Single {
                    sum,
                    sum_lum2,
                    n,
                    class,
                });
                self.refresh(b);
            }
            _ => self.merge(&t),
        }
    }

    /// Mean of pixel `(x, y)` (black before its first sample).
    pub fn pixel(&self, x: u32, y: u32) -> Vec3 {
        mean_of(&self.px(x, y))
    }

    /// Samples accumulated in pixel `(x, y)`.
    pub fn samples(&self, x: u32, y: u32) -> u32 {
        self.px(x, y).n
    }

    /// The shadow classes seen by pixel `(x, y)`'s samples
    /// ([`crate::integrator::class_bits`], or-ed).
    pub fn class(&self, x: u32, y: u32) -> u8 {
        self.px(x, y).class
    }

    /// The running mean, row-major from the top (rows in parallel).
    pub fn mean(&self) -> Vec<Vec3> {
        let mut out = vec![Vec3::ZERO; self.width as usize * self.height as usize];
        self.means_where_sampled(&mut out);
        out
    }

    /// Writes each pixel's mean into `out` (row-major, `width × height`) where the pixel has
    /// samples, leaving the others as they are (a viewer keeps its preview there).
    pub fn means_where_sampled(&self, out: &mut [Vec3]) {
        let w = self.width as usize;
        assert_eq!(out.len(), w * self.height as usize, "output size");
        out.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
            let (by, ty) = (y as u32 / TILE_SIZE, y as u32 % TILE_SIZE);
            for bx in 0..self.cols {
                let block = &self.blocks[(by * self.cols + bx) as usize];
                let bw = self.block_width(bx);
                let k = (ty * bw) as usize;
                let x0 = (bx * TILE_SIZE) as usize;
                let row = &mut row[x0..x0 + bw as usize];
                match block {
                    Block::Empty => {}
                    Block::Sum(a) => {
                        let (n, sum) = (&a.n[k..k + row.len()], &a.sum[k..k + row.len()]);
                        for ((o, &n), s) in row.iter_mut().zip(n).zip(sum) {
                            if n > 0 {
                                // Divided, not multiplied by 1/n: the same bits as `mean_of`.
                                let n = n as f64;
                                *o = Vec3::new(
                                    (s[0] / n) as f32,
                                    (s[1] / n) as f32,
                                    (s[2] / n) as f32,
                                );
                            }
                        }
                    }
                    _ => {
                        for (tx, o) in row.iter_mut().enumerate() {
                            let p = block.px(k + tx);
                            if p.n > 0 {
                                *o = mean_of(&p);
                            }
                        }
                    }
                }
            }
        });
    }

    /// Estimated relative standard error of pixel `i`'s mean luminance (None below 2 samples,
    /// and after a re-shade).
    pub fn relative_error(&self, x: u32, y: u32) -> Option<f64> {
        if self.reshaded.is_some() {
            return None; // the squared sums of the re-shaded colors are not known
        }
        let p = self.px(x, y);
        let n = p.n as f64;
        if n < 2.0 {
            return None;
        }
        let s = p.sum;
        let mean = luminance(Vec3::new(s[0] as f32, s[1] as f32, s[2] as f32)) as f64 / n;
        let var = ((p.sum_lum2 - n * mean * mean) / (n - 1.0)).max(0.0);
        Some((var / n).sqrt() / mean.abs().max(1e-4))
    }

    /// An image-wide noise figure: the RMS over pixels of the relative standard error of each
    /// pixel's mean (0 when converged). None until every pixel has 2 samples.
    pub fn noise(&self) -> Option<f64> {
        let mut acc = 0.0;
        for y in 0..self.height {
            for x in 0..self.width {
                let e = self.relative_error(x, y)?;
                acc += e * e;
            }
        }
        Some((acc / (self.width as f64 * self.height as f64)).sqrt())
    }
}

/// Block `b`'s colors from the deep framebuffer's terms under the chain coefficients `co`:
/// `f64` sums, sample counts and classes kept, squared sums zero (unknown).
fn reshade_block(block: &mut Block, deep: &DeepFilm, b: usize, len: usize, co: &[Vec3]) {
    if matches!(block, Block::Empty) {
        return;
    }
    if deep.blocks[b].is_none() {
        return;
    }
    let a = block.accum(len);
    deep.block_sums(b, co, &mut a.sum);
    a.sum_lum2.fill(0.0);
}

/// A pixel's mean: its sum over its sample count, black without samples.
fn mean_of(p: &Px) -> Vec3 {
    if p.n == 0 {
        return Vec3::ZERO;
    }
    let n = p.n as f64;
    Vec3::new(
        (p.sum[0] / n) as f32,
        (p.sum[1] / n) as f32,
        (p.sum[2] / n) as f32,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::tiles;
    use crate::sampling::Rng;

    /// A plain image of `f64` sums, one entry per pixel: what the block film must equal.
    struct Flat {
        w: u32,
        sum: Vec<[f64; 3]>,
        sum_lum2: Vec<f64>,
        n: Vec<u32>,
        class: Vec<u8>,
        nonfinite: u64,
    }

    impl Flat {
        fn add(&mut self, t: &TileResult) {
            if t.scale > 1 {
                return;
            }
            self.nonfinite += t.nonfinite;
            for ty in 0..t.tile.h {
                for tx in 0..t.tile.w {
                    let (x, y) = (t.tile.x0 + tx, t.tile.y0 + ty);
                    let (i, k) = ((y * self.w + x) as usize, (ty * t.tile.w + tx) as usize);
                    for c in 0..3 {
                        self.sum[i][c] += t.sum[k][c] as f64;
                    }
                    self.sum_lum2[i] += t.sum_lum2[k] as f64;
                    self.n[i] += t.n[k];
                    self.class[i] |= t.class[k];
                }
            }
        }
    }

    fn tile_of(r: &mut Rng, tile: Tile, scale: u32) -> TileResult {
        let npx = (tile.w * tile.h) as usize;
        // Values with many significant bits, so that any rounding differs.
        let mut v = || r.uniform() * 3.0 + r.uniform() * 1e-4;
        TileResult {
            generation: 0,
            pass: 0,
            tile,
            scale,
            sum: (0..npx).map(|_| Vec3::new(v(), v(), v())).collect(),
            sum_lum2: (0..npx).map(|_| v()).collect(),
            n: (0..npx).map(|_| (r.uniform() * 3.0) as u32 + 1).collect(),
            class: (0..npx).map(|_| 1 << (r.uniform() * 8.0) as u32).collect(),
            geo: Vec::new(),
            rays: Default::default(),
            nonfinite: 2,
            deep: None,
        }
    }

    /// Whole grid tiles (taken over or copied, once or several times), partial rectangles
    /// across block edges and previews, in a random order: the block film holds exactly what a
    /// plain image of `f64` sums holds, pixel for pixel.
    #[test]
    fn block_film_equals_a_plain_image_of_sums() {
        let (w, h) = (70u32, 45u32); // edge blocks of 6 x 32, 32 x 13 and 6 x 13
        let mut r = Rng::new(7);
        let mut film = Film::new(w, h);
        let npx = (w * h) as usize;
        let mut flat = Flat {
            w,
            sum: vec![[0.0; 3]; npx],
            sum_lum2: vec![0.0; npx],
            n: vec![0; npx],
            class: vec![0; npx],
            nonfinite: 0,
        };
        let grid = tiles(w, h);
        let mut order: Vec<Tile> = grid
            .iter()
            .chain(&grid)
            .chain(&grid[..3])
            .copied()
            .collect();
        order.push(Tile {
            x0: 20,
            y0: 25,
            w: 30,
            h: 15,
        }); // spans four blocks
        order.push(Tile {
            x0: 64,
            y0: 40,
            w: 6,
            h: 5,
        }); // inside an edge block
        order.push(Tile {
            x0: 0,
            y0: 0,
            w: 2,
            h: 2,
        });
        for k in (1..order.len()).rev() {
            let j = (r.uniform() * (k + 1) as f32) as usize;
            order.swap(k, j.min(k));
        }
        let mut checked = 0;
        for (i, &tile) in order.iter().enumerate() {
            let t = tile_of(&mut r, tile, 1);
            flat.add(&t);
            if i % 2 == 0 {
                film.merge_owned(Box::new(t));
            } else {
                film.merge(&t);
            }
            // A preview tile changes nothing.
            film.merge_owned(Box::new(tile_of(&mut r, tile, 2)));
            let mean = film.mean();
            // Over a viewer's preview: pixels without samples keep what was there.
            let sentinel = Vec3::new(-1.0, 2.0, -3.0);
            let mut shown = vec![sentinel; npx];
            film.means_where_sampled(&mut shown);
            for y in 0..h {
                for x in 0..w {
                    let i = (y * w + x) as usize;
                    let n = flat.n[i];
                    let want = if n == 0 {
                        Vec3::ZERO
                    } else {
                        Vec3::from_array(flat.sum[i].map(|s| (s / n as f64) as f32))
                    };
                    assert_eq!(film.pixel(x, y).to_array(), want.to_array(), "({x}, {y})");
                    assert_eq!(mean[i], want);
                    assert_eq!(shown[i], if n == 0 { sentinel } else { want });
                    assert_eq!(film.samples(x, y), n);
                    assert_eq!(film.class(x, y), flat.class[i]);
                    let err = (n >= 2).then(|| {
                        let s = flat.sum[i].map(|s| s as f32);
                        let m = luminance(Vec3::from_array(s)) as f64 / n as f64;
                        let nf = n as f64;
                        let var = ((flat.sum_lum2[i] - nf * m * m) / (nf - 1.0)).max(0.0);
                        (var / nf).sqrt() / m.abs().max(1e-4)
                    });
                    assert_eq!(film.relative_error(x, y), err);
                    checked += 1;
                }
            }
            assert_eq!(film.nonfinite, flat.nonfinite);
        }
        assert_eq!(checked, order.len() * npx);
        assert!(film.noise().is_some());
    }
}
