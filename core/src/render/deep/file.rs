//! `.pdeep` files: a deep framebuffer with what it was made with, versioned and checksummed.
//!
//! Layout (little-endian): the 8-byte magic [`MAGIC`], the format version (u32), the header's
//! length (u32) and the header (TOML: scene name and file, render settings, the terms' layout,
//! the materials, ambient and light factors recorded), then the chain table (count, u64 keys),
//! per grid block a presence byte and, if present, its offsets, chain indices and values, then
//! per pixel (row-major) its sample count (u32) and shadow classes (u8), and last the CRC-32
//! of everything before it. Written to a temporary file and renamed, like every output.

use super::{DeepBlock, DeepFilm, Reshade};
use crate::integrator::DeepLayout;
use crate::render::tile::TILE_SIZE;
use crate::render::{Film, RenderSettings};
use crate::shading::{MaterialParams, ShadeParams};
use glam::Vec3;
use std::path::{Path, PathBuf};

/// First bytes of every `.pdeep` file.
pub const MAGIC: [u8; 8] = *b"PDEEP\r\n\x1a";
/// The version this build writes and reads.
pub const VERSION: u32 = 1;

/// What a deep framebuffer was made with.
#[derive(Clone, Debug, PartialEq)]
pub struct DeepMeta {
    /// The scene's name.
    pub scene: String,
    /// The scene file, when the scene came from one (for `recolor --scheme`).
    pub scene_file: Option<PathBuf>,
    /// The render's settings.
    pub settings: RenderSettings,
    /// Material names, by index.
    pub materials: Vec<String>,
    /// The parameters the terms were recorded with.
    pub recorded: Reshade,
}

#[derive(serde::Serialize, serde::Deserialize)]
struct Header {
    scene: String,
    scene_file: Option<String>,
    settings: RenderSettings,
    layout: DeepLayout,
    ambient: f32,
    materials: Vec<HeaderMaterial>,
    lights: Vec<[f32; 3]>,
}

#[derive(serde::Serialize, serde::Deserialize)]
struct HeaderMaterial {
    name: String,
    albedo: [f32; 3],
    ks: f32,
}

/// Writes `film`'s deep framebuffer and counts with `meta` to `path`.
pub fn write(path: &Path, film: &Film, meta: &DeepMeta) -> Result<(), String> {
    let deep = film
        .deep
        .as_ref()
        .ok_or("this render kept no deep framebuffer")?;
    if let Some(why) = deep.broken() {
        return Err(format!("the deep framebuffer is incomplete: {why}"));
    }
    let header = Header {
        scene: meta.scene.clone(),
        scene_file: meta
            .scene_file
            .as_ref()
            .map(|p| p.to_string_lossy().into_owned()),
        settings: meta.settings.clone(),
        layout: deep.layout,
        ambient: meta.recorded.shade.ambient,
        materials: meta
            .materials
            .iter()
            .zip(&meta.recorded.shade.materials)
            .map(|(n, m)| HeaderMaterial {
                name: n.clone(),
                albedo: m.albedo.to_array(),
                ks: m.ks,
            })
            .collect(),
        lights: meta.recorded.lights.iter().map(|l| l.to_array()).collect(),
    };
    let text = toml::to_string(&header).map_err(|e| format!("encoding the header: {e}"))?;
    let mut b: Vec<u8> = Vec::with_capacity(deep.heap_bytes() + text.len() + 64);
    b.extend_from_slice(&MAGIC);
    b.extend_from_slice(&VERSION.to_le_bytes());
    b.extend_from_slice(&(text.len() as u32).to_le_bytes());
    b.extend_from_slice(text.as_bytes());
    b.extend_from_slice(&(deep.chains.len() as u32).to_le_bytes());
    for k in &deep.chains {
        b.extend_from_slice(&k.to_le_bytes());
    }
    for blk in &deep.blocks {
        match blk {
            None => b.push(0),
            Some(blk) => {
                b.push(1);
                b.extend_from_slice(&(blk.chains.len() as u32).to_le_bytes());
                blk.offsets
                    .iter()
                    .chain(&blk.chains)
                    .for_each(|x| b.extend_from_slice(&x.to_le_bytes()));
                blk.vals
                    .iter()
                    .for_each(|x| b.extend_from_slice(&x.to_le_bytes()));
            }
        }
    }
    for y in 0..film.height {
        for x in 0..film.width {
            b.extend_from_slice(&film.samples(x, y).to_le_bytes());
        }
    }
    for y in 0..film.height {
        for x in 0..film.width {
            b.push(film.class(x, y));
        }
    }
    let crc = crc32fast::hash(&b);
    b.extend_from_slice(&crc.to_le_bytes());
    crate::image_io::write_atomically(path, |f| std::io::Write::write_all(f, &b))
        .map_err(|e| e.to_string())
}

/// A cursor over the file's bytes whose reads fail as "truncated".
struct Reader<'a> {
    b: &'a [u8],
    at: usize,
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize) -> Result<&'a [u8], String> {
        let end = self.at.checked_add(n).filter(|&e| e <= self.b.len());
        let end =
            end.ok_or_else(|| format!("truncated (ends inside the data at byte {})", self.at))?;
        let s = &self.b[self.at..end];
        self.at = end;
        Ok(s)
    }
    fn u8(&mut self) -> Result<u8, String> {
        Ok(self.take(1)?[0])
    }
    fn u32(&mut self) -> Result<u32, String> {
        let s = self.take(4)?;
        Ok(u32::from_le_bytes([s[0], s[1], s[2], s[3]]))
    }
    fn u32s(&mut self, n: usize) -> Result<Vec<u32>, String> {
        let s = self.take(n.checked_mul(4).ok_or("truncated")?)?;
        Ok(s.chunks_exact(4)
            .map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect())
    }
    fn f32s(&mut self, n: usize) -> Result<Vec<f32>, String> {
        Ok(self.u32s(n)?.into_iter().map(f32::from_bits).collect())
    }
}

/// Reads a `.pdeep` file: the film (counts, classes, terms; colors as recorded) and what it
/// was made with. Every malformed file is an error naming what is wrong.
pub fn read(path: &Path) -> Result<(Film, DeepMeta), String> {
    let bytes = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
    parse(&bytes).map_err(|e| format!("{}: {e}", path.display()))
}

/// [`read`] of the file's bytes.
pub fn parse(bytes: &[u8]) -> Result<(Film, DeepMeta), String> {
    if bytes.len() < MAGIC.len() || bytes[..MAGIC.len()] != MAGIC {
        return Err("not a penumbra deep framebuffer (.pdeep) file".into());
    }
    let mut r = Reader { b: bytes, at: 8 };
    let version = r.u32()?;
    if version != VERSION {
        return Err(format!(
            "deep framebuffer format version {version}; this penumbra reads version {VERSION}"
        ));
    }
    if bytes.len() < 16 {
        return Err("truncated (no header)".into());
    }
    let (body, crc) = bytes.split_at(bytes.len() - 4);
    let crc = u32::from_le_bytes([crc[0], crc[1], crc[2], crc[3]]);
    if crc32fast::hash(body) != crc {
        return Err("checksum mismatch: the file is corrupted or truncated".into());
    }
    let mut r = Reader { b: body, at: 12 };
    let hlen = r.u32()? as usize;
    let text = std::str::from_utf8(r.take(hlen)?).map_err(|_| "header is not UTF-8")?;
    let h: Header = toml::from_str(text).map_err(|e| format!("bad header: {e}"))?;
    let (w, ht) = (h.settings.width, h.settings.height);
    if w == 0 || ht == 0 || w as u64 * ht as u64 > 1 << 28 {
        return Err(format!("bad image size {w} x {ht}"));
    }
    let expected = DeepLayout {
        lights: h.lights.len() as u32,
        ..h.layout
    };
    if h.layout != expected || h.layout.bits == 0 || h.layout.bits > 32 {
        return Err("header's layout does not match its lights".into());
    }
    let s = h.layout.slots();
    let mut deep = DeepFilm::new(w, ht, h.layout, h.settings.max_depth);
    let nchains = r.u32()? as usize;
    let keys = r.take(nchains.checked_mul(8).ok_or("truncated")?)?;
    for c in keys.chunks_exact(8) {
        let k = u64::from_le_bytes([c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7]]);
        let mats = h.layout.materials(k);
        if mats.iter().any(|&m| m as usize >= h.materials.len())
            || mats.len() as u64 > h.settings.max_depth as u64 + 1
        {
            return Err(format!("chain {k:#x} names a material the header lacks"));
        }
        deep.intern(k);
    }
    if deep.chains.len() != nchains {
        return Err("the chain table repeats a chain".into());
    }
    let cols = w.div_ceil(TILE_SIZE);
    for bi in 0..deep.blocks.len() {
        let (bx, by) = (bi as u32 % cols, bi as u32 / cols);
        let npx = (TILE_SIZE.min(w - bx * TILE_SIZE) * TILE_SIZE.min(ht - by * TILE_SIZE)) as usize;
        match r.u8()? {
            0 => {}
            1 => {
                let m = r.u32()? as usize;
                let offsets = r.u32s(npx + 1)?;
                let chains = r.u32s(m)?;
                let vals = r.f32s(m.checked_mul(s).ok_or("truncated")?)?;
                let monotone = offsets.windows(2).all(|p| p[0] <= p[1]);
                if offsets[0] != 0 || offsets[npx] as usize != m || !monotone {
                    return Err(format!("block {bi}: bad entry offsets"));
                }
                if chains.iter().any(|&c| c as usize >= nchains) {
                    return Err(format!("block {bi}: an entry names a missing chain"));
                }
                if vals.iter().any(|v| !v.is_finite()) {
                    return Err(format!("block {bi}: a non-finite term"));
                }
                deep.blocks[bi] = Some(DeepBlock {
                    offsets,
                    chains,
                    vals,
                });
            }
            x => return Err(format!("block {bi}: bad presence byte {x}")),
        }
    }
    let npx = (w * ht) as usize;
    let n = r.u32s(npx)?;
    let class = r.take(npx)?.to_vec();
    if r.at != body.len() {
        return Err(format!("{} bytes after the data", body.len() - r.at));
    }
    let model = h.settings.model;
    let recorded = Reshade {
        shade: ShadeParams {
            model,
            ambient: h.ambient,
            materials: h
                .materials
                .iter()
                .map(|m| MaterialParams {
                    albedo: Vec3::from_array(m.albedo),
                    ks: m.ks,
                })
                .collect(),
        },
        lights: h.lights.iter().map(|&l| Vec3::from_array(l)).collect(),
    };
    let mut film = Film::from_counts(w, ht, &n, &class, deep);
    film.reshade(&recorded)?;
    let meta = DeepMeta {
        scene: h.scene,
        scene_file: h.scene_file.map(PathBuf::from),
        settings: h.settings,
        materials: h.materials.into_iter().map(|m| m.name).collect(),
        recorded,
    };
    Ok((film, meta))
}
