//! The deep framebuffer: per pixel, the material-free terms its samples' radiance is made of
//! ([`crate::integrator::Recorder`]), summed per chain of materials, so that new albedos,
//! `ks`, ambient and light colors re-shade the image without tracing a ray
//! ([`DeepFilm::reshade`], [`shade`]); [`file`] writes and reads it (`.pdeep`).
//!
//! A pixel keeps one entry per distinct chain its samples met (a camera ray's first surface,
//! then each mirror bounce's): the chain's index into the film's chain table and
//! [`DeepLayout::slots`] sums (ambient weight, each light's direct term, each light's emission
//! reached by the chain's last mirror). An image of mostly single-surface pixels at depth 4
//! keeps a few entries per pixel, whatever the sample count.

pub mod file;
pub mod shade;

pub use shade::{Exactness, Reshade};

use super::tile::{TILE_SIZE, Tile, TileResult};
use crate::integrator::DeepLayout;
use rustc_hash::FxHashMap;

/// One tile's terms, per pixel (row-major in the tile): its entries
/// `offsets[k]..offsets[k + 1]` of `keys` (chain keys) and of `vals` (`slots` each).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct DeepTile {
    /// Chain key per entry.
    pub keys: Vec<u64>,
    /// Values, [`DeepLayout::slots`] per entry.
    pub vals: Vec<f32>,
    /// Per pixel the first entry, and the end.
    pub offsets: Vec<u32>,
}

/// The terms of one pixel being sampled: entries by chain key, found by a linear search (a
/// pixel meets few chains).
#[derive(Clone, Debug, Default)]
pub(crate) struct PixelTerms {
    keys: Vec<u64>,
    vals: Vec<f32>,
}

impl PixelTerms {
    /// Adds `value` to slot `slot` of chain `key`'s entry.
    #[inline]
    pub(crate) fn add(&mut self, slots: usize, key: u64, slot: usize, value: f32) {
        let e = match self.keys.iter().rposition(|&k| k == key) {
            Some(e) => e,
            None => {
                self.keys.push(key);
                self.vals.resize(self.vals.len() + slots, 0.0);
                self.keys.len() - 1
            }
        };
        self.vals[e * slots + slot] += value;
    }

    /// Moves the pixel's entries to the end of `out`.
    pub(crate) fn drain_into(&mut self, out: &mut DeepTile) {
        out.keys.append(&mut self.keys);
        out.vals.append(&mut self.vals);
        out.offsets.push(out.keys.len() as u32);
    }
}

/// One grid block's entries (as [`DeepTile`], chain keys replaced by chain indices).
#[derive(Clone, Debug, Default, PartialEq)]
pub(crate) struct DeepBlock {
    pub(crate) offsets: Vec<u32>,
    pub(crate) chains: Vec<u32>,
    pub(crate) vals: Vec<f32>,
}

impl DeepBlock {
    fn heap_bytes(&self) -> usize {
        self.offsets.capacity() * 4 + self.chains.capacity() * 4 + self.vals.capacity() * 4
    }
}

/// The deep framebuffer of a render: [`DeepTile`]s merged block by block (the film's grid).
#[derive(Clone, Debug, PartialEq)]
pub struct DeepFilm {
    /// The terms' layout.
    pub layout: DeepLayout,
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// The render's maximum reflection depth (which chains could have gone on).
    pub max_depth: u32,
    /// Chain keys by index.
    pub(crate) chains: Vec<u64>,
    index: FxHashMap<u64, u32>,
    /// Row-major over the grid; None: no tile yet.
    pub(crate) blocks: Vec<Option<DeepBlock>>,
    /// Why the terms stopped being complete (a tile without terms or off the grid arrived).
    pub(crate) broken: Option<String>,
}

impl DeepFilm {
    /// An empty deep framebuffer.
    pub fn new(width: u32, height: u32, layout: DeepLayout, max_depth: u32) -> DeepFilm {
        let cols = width.div_ceil(TILE_SIZE);
        let rows = height.div_ceil(TILE_SIZE);
        DeepFilm {
            layout,
            width,
            height,
            max_depth,
            chains: Vec::new(),
            index: FxHashMap::default(),
            blocks: vec![None; (cols * rows) as usize],
            broken: None,
        }
    }

    fn cols(&self) -> u32 {
        self.width.div_ceil(TILE_SIZE)
    }

    /// Why the terms cannot re-shade the image, if they cannot.
    pub fn broken(&self) -> Option<&str> {
        self.broken.as_deref()
    }

    /// The grid block `t` covers exactly.
    fn block_of(&self, t: &Tile) -> Option<usize> {
        let aligned = t.x0.is_multiple_of(TILE_SIZE) && t.y0.is_multiple_of(TILE_SIZE);
        let bw = TILE_SIZE.min(self.width.saturating_sub(t.x0));
        let bh = TILE_SIZE.min(self.height.saturating_sub(t.y0));
        (aligned && t.x0 < self.width && t.y0 < self.height && t.w == bw && t.h == bh)
            .then(|| ((t.y0 / TILE_SIZE) * self.cols() + t.x0 / TILE_SIZE) as usize)
    }

    fn intern(&mut self, key: u64) -> u32 {
        if let Some(&c) = self.index.get(&key) {
            return c;
        }
        let c = self.chains.len() as u32;
        self.chains.push(key);
        self.index.insert(key, c);
        c
    }

    /// Adds a tile's terms (a reduced-resolution tile, a preview, is not part of the estimate
    /// and is ignored, as [`super::Film::merge`] ignores it).
    pub fn merge(&mut self, t: &TileResult) {
        if t.scale > 1 || self.broken.is_some() {
            return;
        }
        let (Some(d), Some(b)) = (t.deep.as_deref(), self.block_of(&t.tile)) else {
            self.broken = Some(format!(
                "a tile at ({}, {}) came without deep terms or off the film's grid",
                t.tile.x0, t.tile.y0
            ));
            return;
        };
        let npx = (t.tile.w * t.tile.h) as usize;
        let s = self.layout.slots();
        if d.offsets.len() != npx + 1 || d.vals.len() != d.keys.len() * s {
            self.broken = Some("a tile's deep terms do not match its size".into());
            return;
        }
        let ids: Vec<u32> = d.keys.iter().map(|&k| self.intern(k)).collect();
        match self.blocks[b].take() {
            None => {
                self.blocks[b] = Some(DeepBlock {
                    offsets: d.offsets.clone(),
                    chains: ids,
                    vals: d.vals.clone(),
                })
            }
            Some(old) => {
                let mut out = DeepBlock {
                    offsets: Vec::with_capacity(npx + 1),
                    chains: Vec::with_capacity(old.chains.len()),
                    vals: Vec::with_capacity(old.vals.len()),
                };
                out.offsets.push(0);
                for k in 0..npx {
                    let start = out.chains.len();
                    let (a0, a1) = (old.offsets[k] as usize, old.offsets[k + 1] as usize);
                    out.chains.extend_from_slice(&old.chains[a0..a1]);
                    out.vals.extend_from_slice(&old.vals[a0 * s..a1 * s]);
                    let (e0, e1) = (d.offsets[k] as usize, d.offsets[k + 1] as usize);
                    for (&c, v) in ids[e0..e1]
                        .iter()
                        .zip(d.vals[e0 * s..e1 * s].chunks_exact(s))
                    {
                        match out.chains[start..].iter().position(|&x| x == c) {
                            Some(j) => {
                                let o = (start + j) * s;
                                for (a, b) in out.vals[o..o + s].iter_mut().zip(v) {
                                    *a += b;
                                }
                            }
                            None => {
                                out.chains.push(c);
                                out.vals.extend_from_slice(v);
                            }
                        }
                    }
                    out.offsets.push(out.chains.len() as u32);
                }
                self.blocks[b] = Some(out);
            }
        }
    }

    /// Entries held (pixel, chain pairs).
    pub fn entries(&self) -> usize {
        self.blocks.iter().flatten().map(|b| b.chains.len()).sum()
    }

    /// Distinct chains met.
    pub fn chain_count(&self) -> usize {
        self.chains.len()
    }

    /// Bytes held on the heap.
    pub fn heap_bytes(&self) -> usize {
        self.blocks
            .iter()
            .flatten()
            .map(DeepBlock::heap_bytes)
            .sum::<usize>()
            + self.blocks.capacity() * std::mem::size_of::<Option<DeepBlock>>()
            + self.chains.capacity() * 8
            + self.index.capacity() * 16
    }
}

#[cfg(test)]
mod tests;
