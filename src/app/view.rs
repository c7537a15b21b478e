//! The progressive view: the display buffer as a texture, updated per finished tile with
//! `set_partial`, fit to the window (keeping the aspect) or shown 1:1, with the tiles being
//! traced outlined; and the camera controls (orbit, pan, dolly) on the image.
//!
//! Three view modes show the same tiles differently: the image, a false-color heatmap of the
//! samples each pixel took, and the shadow class of each pixel's first hits. They are display
//! only (the bridge keeps all three per pixel), so switching never restarts the render.

use super::Model;
use super::bridge::{Bridge, PixelRect};
use super::orbit;
use egui::{Color32, ColorImage, TextureOptions};
use penumbra_core::image_io::{ToneCurve, to_srgb8_toned_into};
use penumbra_core::integrator::class_bits;

/// How the image texture is filtered when shown `scale` screen pixels per image pixel: smooth
/// (linear; mipmapped when shown smaller) at Fit's odd factors, where nearest sampling repeats some
/// rows and columns and edges look stair-stepped; nearest from 2x up, so big pixels stay crisp.
pub fn texture_options(scale: f32) -> TextureOptions {
    TextureOptions {
        magnification: if scale >= 2.0 {
            egui::TextureFilter::Nearest
        } else {
            egui::TextureFilter::Linear
        },
        minification: egui::TextureFilter::Linear,
        // Mipmaps only where the image is shown smaller: rebuilding them after every upload
        // costs the software renderer CPU time that a re-shade's next frame then lacks.
        mipmap_mode: (scale < 1.0).then_some(egui::TextureFilter::Linear),
        ..TextureOptions::LINEAR
    }
}

/// What the view did this frame.
#[derive(Clone, Copy, Debug, Default)]
pub struct ViewResponse {
    /// The user is moving the camera (drag or wheel this frame).
    pub moving: bool,
    /// Tile rectangles uploaded to the texture this frame.
    pub uploaded: usize,
}

/// What the central panel shows.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum ViewMode {
    /// The running mean, exposed and sRGB-encoded.
    #[default]
    Image,
    /// Samples taken per pixel, as a heatmap from 0 to the job's target spp.
    Samples,
    /// The shadow class of each pixel's first hits: lit, penumbra, umbra or none.
    Class,
}

/// The heatmap of [`ViewMode::Samples`]: viridis (dark blue-violet at 0, yellow at 1),
/// perceptually even, so that twice the samples looks about twice as far along.
pub fn heat(t: f32) -> [u8; 3] {
    const STOPS: [[f32; 3]; 9] = [
        [68.0, 1.0, 84.0],
        [72.0, 40.0, 120.0],
        [62.0, 74.0, 137.0],
        [49.0, 104.0, 142.0],
        [38.0, 130.0, 142.0],
        [31.0, 158.0, 137.0],
        [53.0, 183.0, 121.0],
        [110.0, 206.0, 88.0],
        [253.0, 231.0, 37.0],
    ];
    // NaN (a 0/0 scale) shows as the bottom of the scale.
    let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) };
    let x = t * (STOPS.len() - 1) as f32;
    let i = (x as usize).min(STOPS.len() - 2);
    let f = x - i as f32;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    std::array::from_fn(|c| (a[c] + (b[c] - a[c]) * f + 0.5) as u8)
}

/// The classes [`ViewMode::Class`] tells apart, with their legend names and colors.
pub const CLASSES: [(&str, [u8; 3]); 4] = [
    ("lit", [245, 210, 70]),
    ("penumbra", [225, 60, 150]),
    ("umbra", [40, 80, 210]),
    ("none", [55, 55, 55]),
];

/// Index into [`CLASSES`] of a pixel's or-ed [`class_bits`]: a pixel whose samples saw a light
/// partly hidden, or saw it fully visible and wholly hidden (a shadow edge crossing the pixel,
/// or one light triangle lit and another not), is in the penumbra.
pub fn class_index(bits: u8) -> usize {
    let lit = bits & class_bits::LIT != 0;
    let umbra = bits & class_bits::UMBRA != 0;
    if bits & class_bits::PENUMBRA != 0 || (lit && umbra) {
        1
    } else if lit {
        0
    } else if umbra {
        2
    } else {
        3
    }
}

/// The color [`ViewMode::Class`] shows for a pixel's or-ed [`class_bits`].
pub fn class_color(bits: u8) -> [u8; 3] {
    CLASSES[class_index(bits)].1
}

/// How the texture was last colored; a change re-colors the whole image.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Look {
    mode: ViewMode,
    /// Display exposure (image mode only, else 0).
    exposure: f32,
    /// Display tone curve (image mode only, else clip).
    tone: ToneCurve,
    /// Samples per pixel at the top of the heatmap (samples mode only, else 0).
    spp_scale: u32,
}

impl Look {
    fn new(mode: ViewMode, exposure: f32, tone: ToneCurve, spp_target: u32) -> Look {
        Look {
            mode,
            tone: if mode == ViewMode::Image {
                tone
            } else {
                ToneCurve::Clip
            },
            exposure: if mode == ViewMode::Image {
                exposure
            } else {
                0.0
            },
            spp_scale: if mode == ViewMode::Samples {
                spp_target.max(1)
            } else {
                0
            },
        }
    }

    /// sRGB bytes of display pixels `range` (row-major indices).
    fn colorize(&self, bridge: &Bridge, range: std::ops::Range<usize>) -> Vec<u8> {
        match self.mode {
            ViewMode::Image => {
                // A whole image (a re-shade, a new look) in parallel, within a frame.
                use rayon::prelude::*;
                let px = &bridge.display()[range];
                let mut out = vec![0u8; px.len() * 3];
                out.par_chunks_mut(3 * 4096)
                    .zip(px.par_chunks(4096))
                    .for_each(|(o, p)| to_srgb8_toned_into(p, self.exposure, self.tone, o));
                out
            }
            ViewMode::Samples => {
                let k = 1.0 / self.spp_scale.max(1) as f32;
                bridge.samples()[range]
                    .iter()
                    .flat_map(|&n| heat(n as f32 * k))
                    .collect()
            }
            ViewMode::Class => bridge.classes()[range]
                .iter()
                .flat_map(|&c| class_color(c))
                .collect(),
        }
    }
}

/// Figures for the legend of the false-color modes, over the whole display.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Legend {
    /// Fewest samples of any pixel.
    pub min_samples: u32,
    /// Most samples of any pixel.
    pub max_samples: u32,
    /// Mean samples per pixel.
    pub mean_samples: f64,
    /// Share of the pixels in each of [`CLASSES`].
    pub class_share: [f64; 4],
}

impl Legend {
    fn of(mode: ViewMode, bridge: &Bridge) -> Legend {
        let mut l = Legend::default();
        match mode {
            ViewMode::Image => {}
            ViewMode::Samples => {
                let s = bridge.samples();
                l.min_samples = s.iter().copied().min().unwrap_or(0);
                l.max_samples = s.iter().copied().max().unwrap_or(0);
                l.mean_samples = s.iter().map(|&n| n as f64).sum::<f64>() / (s.len().max(1) as f64);
            }
            ViewMode::Class => {
                let c = bridge.classes();
                let mut counts = [0u64; 4];
                for &b in c {
                    counts[class_index(b)] += 1;
                }
                let n = c.len().max(1) as f64;
                l.class_share = counts.map(|k| k as f64 / n);
            }
        }
        l
    }
}

/// A share as a legend percentage; a small but nonzero share never shows as 0 %.
fn percent(share: f64) -> String {
    if share > 0.0 && share < 0.01 {
        "<1%".into()
    } else {
        format!("{:.0}%", share * 100.0)
    }
}

/// The central panel.
pub struct ViewPanel {
    texture: Option<egui::TextureHandle>,
    look: Look,
    /// Show the image at one image pixel per screen pixel instead of fitting it.
    pub one_to_one: bool,
    /// Outline the tiles being traced.
    pub outline_tiles: bool,
    /// What to show: the image or one of the false-color modes.
    pub mode: ViewMode,
    /// The sRGB bytes last uploaded, for tests ("the displayed image changed").
    pub shown: Vec<u8>,
    /// The legend figures of the false-color mode shown (updated with the texture).
    pub legend: Legend,
    /// Screen pixels per image pixel in the last frame (picks the texture filter).
    pub screen_scale: f32,
    options: TextureOptions,
    /// The pixel under the pointer, if it is over the image.
    pub inspected: Option<PixelInfo>,
    /// Where the image was drawn in the last frame (points).
    pub image_rect: Option<egui::Rect>,
    /// Where a Shift+drag that draws a render region started (screen points).
    region_drag: Option<egui::Pos2>,
}

/// The render region spanned by two image points (pixels, fractional), None when it covers
/// no whole pixel.
pub fn region_of(a: (f32, f32), b: (f32, f32)) -> Option<penumbra_core::render::Tile> {
    let (x0, x1) = (a.0.min(b.0).floor() as u32, a.0.max(b.0).ceil() as u32);
    let (y0, y1) = (a.1.min(b.1).floor() as u32, a.1.max(b.1).ceil() as u32);
    (x1 > x0 + 1 && y1 > y0 + 1).then_some(penumbra_core::render::Tile {
        x0,
        y0,
        w: x1 - x0,
        h: y1 - y0,
    })
}

/// What the pixel inspector shows of one pixel.
#[derive(Clone, Debug, PartialEq)]
pub struct PixelInfo {
    /// Column and row (from the top).
    pub x: u32,
    /// Row from the top.
    pub y: u32,
    /// Linear radiance (or color) on screen, before exposure.
    pub radiance: glam::Vec3,
    /// Samples the pixel has taken.
    pub samples: u32,
    /// Relative standard error of its mean, when known.
    pub noise: Option<f64>,
    /// Its shadow classes (or-ed over its samples).
    pub class: u8,
}

impl PixelInfo {
    /// The inspector's text.
    pub fn text(&self) -> String {
        format!(
            "pixel ({}, {}) · radiance {:.4} {:.4} {:.4} · {} samples · noise {} · {}",
            self.x,
            self.y,
            self.radiance.x,
            self.radiance.y,
            self.radiance.z,
            self.samples,
            self.noise
                .map_or("unknown".to_string(), |n| format!("{:.2}%", n * 100.0)),
            CLASSES[class_index(self.class)].0
        )
    }
}

impl Default for ViewPanel {
    fn default() -> Self {
        ViewPanel {
            texture: None,
            look: Look::new(ViewMode::Image, 1.0, ToneCurve::Clip, 1),
            one_to_one: false,
            outline_tiles: true,
            mode: ViewMode::Image,
            shown: Vec::new(),
            legend: Legend::default(),
            screen_scale: 1.0,
            options: texture_options(1.0),
            inspected: None,
            image_rect: None,
            region_drag: None,
        }
    }
}

impl ViewPanel {
    /// The image's texture, once uploaded.
    pub fn texture_id(&self) -> Option<egui::TextureId> {
        self.texture.as_ref().map(egui::TextureHandle::id)
    }

    /// Uploads what changed in the bridge's display buffers to the texture, colored for the
    /// view mode; a new mode, exposure or heatmap scale re-colors everything.
    pub fn upload(
        &mut self,
        ctx: &egui::Context,
        bridge: &mut Bridge,
        exposure: f32,
        tone: ToneCurve,
    ) -> usize {
        let (w, h) = bridge.size();
        let dirty = bridge.take_dirty();
        if w == 0 || h == 0 {
            return 0;
        }
        let size = [w as usize, h as usize];
        let look = Look::new(self.mode, exposure, tone, bridge.stats.spp_target);
        let options = texture_options(self.screen_scale);
        let full = match &self.texture {
            None => true,
            Some(t) => t.size() != size || self.look != look || self.options != options,
        };
        if full || !dirty.is_empty() {
            self.legend = Legend::of(self.mode, bridge);
        }
        if full {
            self.look = look;
            self.options = options;
            self.shown = look.colorize(bridge, 0..(w * h) as usize);
            let img = ColorImage::from_rgb(size, &self.shown);
            match &mut self.texture {
                Some(t) if t.size() == size => t.set(img, options),
                _ => self.texture = Some(ctx.load_texture("framebuffer", img, options)),
            }
            return dirty.len().max(1);
        }
        let Some(tex) = &mut self.texture else {
            return 0;
        };
        for r in &dirty {
            let rgb = if r.x0 == 0 && r.w == w {
                // Whole rows (a re-shade's whole image): one contiguous range, colored in
                // parallel, instead of a call per row.
                let i = (r.y0 * w) as usize;
                let bytes = look.colorize(bridge, i..i + (r.w * r.h) as usize);
                self.shown[i * 3..i * 3 + bytes.len()].copy_from_slice(&bytes);
                bytes
            } else {
                let mut rgb = Vec::with_capacity((r.w * r.h * 3) as usize);
                for y in r.y0..r.y0 + r.h {
                    let i = (y * w + r.x0) as usize;
                    let bytes = look.colorize(bridge, i..i + r.w as usize);
                    self.shown[i * 3..i * 3 + bytes.len()].copy_from_slice(&bytes);
                    rgb.extend_from_slice(&bytes);
                }
                rgb
            };
            let img = ColorImage::from_rgb([r.w as usize, r.h as usize], &rgb);
            tex.set_partial([r.x0 as usize, r.y0 as usize], img, options);
        }
        dirty.len()
    }

    /// The view-mode buttons and the legend of the false-color modes.
    fn mode_bar(&mut self, ui: &mut egui::Ui, spp_target: u32) {
        ui.horizontal(|ui| {
            ui.label("View:");
            ui.selectable_value(&mut self.mode, ViewMode::Image, "Image")
                .on_hover_text("The rendered image (running mean of the samples so far)");
            ui.selectable_value(&mut self.mode, ViewMode::Samples, "Samples per pixel")
                .on_hover_text(
                    "False color: samples each pixel has taken, from 0 (dark) to the target \
                     samples per pixel (yellow). With a noise threshold, pixels that converged \
                     early stop below the target. Display only: no retrace.",
                );
            ui.selectable_value(&mut self.mode, ViewMode::Class, "Shadow class")
                .on_hover_text(
                    "False color: what the lights look like from the surface each pixel sees \
                     (or-ed over its samples). Lit: fully visible. Umbra: wholly hidden. For \
                     area lights both are proven without shadow rays; only penumbra points, \
                     where a light is partly hidden, trace them. A pixel that a shadow edge \
                     crosses also counts as penumbra. A point light is lit or umbra by its one \
                     shadow ray. None: no light reaches the surface, or the pixel sees a light \
                     or nothing. Display only: no retrace.",
                );
            let l = &self.legend;
            match self.mode {
                ViewMode::Image => {}
                ViewMode::Samples => {
                    ui.separator();
                    ui.label("0");
                    let (rect, _) =
                        ui.allocate_exact_size(egui::vec2(120.0, 12.0), egui::Sense::hover());
                    let steps = 24;
                    for i in 0..steps {
                        let x0 = rect.left() + rect.width() * i as f32 / steps as f32;
                        let x1 = rect.left() + rect.width() * (i + 1) as f32 / steps as f32;
                        let [r, g, b] = heat((i as f32 + 0.5) / steps as f32);
                        ui.painter().rect_filled(
                            egui::Rect::from_x_y_ranges(x0..=x1, rect.y_range()),
                            0.0,
                            Color32::from_rgb(r, g, b),
                        );
                    }
                    ui.label(format!("{} spp (target)", spp_target.max(1)));
                    ui.label(format!(
                        "· taken {}–{}, mean {:.1}",
                        l.min_samples, l.max_samples, l.mean_samples
                    ));
                }
                ViewMode::Class => {
                    ui.separator();
                    for (i, (name, [r, g, b])) in CLASSES.iter().enumerate() {
                        let (rect, _) =
                            ui.allocate_exact_size(egui::vec2(12.0, 12.0), egui::Sense::hover());
                        ui.painter()
                            .rect_filled(rect, 2.0, Color32::from_rgb(*r, *g, *b));
                        ui.label(format!("{name} {}", percent(l.class_share[i])));
                    }
                }
            }
        });
    }

    /// Draws the image and handles camera input.
    pub fn ui(&mut self, ui: &mut egui::Ui, bridge: &Bridge, m: &mut Model) -> ViewResponse {
        let mut out = ViewResponse::default();
        ui.horizontal(|ui| {
            ui.selectable_value(&mut self.one_to_one, false, "Fit")
                .on_hover_text("Fit the image to the window, keeping its aspect ratio");
            ui.selectable_value(&mut self.one_to_one, true, "1:1")
                .on_hover_text("One image pixel per screen pixel");
            ui.checkbox(&mut self.outline_tiles, "tile outlines")
                .on_hover_text("Outline the tiles being traced right now");
            ui.label("· drag: orbit · right/middle drag: pan · wheel: dolly · Shift+drag: region");
            if m.region.is_some()
                && ui
                    .button("Clear region")
                    .on_hover_text("Render the whole image again")
                    .clicked()
            {
                m.region = None;
            }
        });
        self.mode_bar(ui, bridge.stats.spp_target);
        let (resp, painter) =
            ui.allocate_painter(ui.available_size(), egui::Sense::click_and_drag());
        let area = resp.rect;
        painter.rect_filled(area, 0.0, Color32::from_gray(20));
        let (w, h) = bridge.size();
        let Some(tex) = &self.texture else {
            return out;
        };
        if w == 0 || h == 0 {
            return out;
        }
        let ppp = ui.ctx().pixels_per_point();
        let img_size = egui::vec2(w as f32, h as f32);
        let shown = if self.one_to_one {
            img_size / ppp
        } else {
            let k = (area.width() / img_size.x).min(area.height() / img_size.y);
            img_size * k.max(0.01)
        };
        let rect = egui::Rect::from_center_size(area.center(), shown);
        self.screen_scale = shown.x * ppp / img_size.x;
        self.image_rect = Some(rect);
        let painter = painter.with_clip_rect(area);
        painter.image(
            tex.id(),
            rect,
            egui::Rect::from_min_max(egui::pos2(0.0, 0.0), egui::pos2(1.0, 1.0)),
            Color32::WHITE,
        );
        if self.outline_tiles {
            let k = shown.x / img_size.x;
            for PixelRect { x0, y0, w, h } in bridge.in_flight() {
                let r = egui::Rect::from_min_size(
                    rect.min + egui::vec2(x0 as f32, y0 as f32) * k,
                    egui::vec2(w as f32, h as f32) * k,
                );
                painter.rect_stroke(
                    r,
                    0.0,
                    egui::Stroke::new(1.0, Color32::from_rgb(255, 200, 40)),
                    egui::StrokeKind::Inside,
                );
            }
        }

        // The pixel inspector: what the pixel under the pointer holds.
        self.inspected = resp
            .hover_pos()
            .filter(|p| rect.contains(*p))
            .and_then(|p| {
                let k = shown.x / img_size.x;
                let x = (((p.x - rect.min.x) / k) as u32).min(w - 1);
                let y = (((p.y - rect.min.y) / k) as u32).min(h - 1);
                bridge.pixel_info(x, y)
            });
        if let Some(info) = &self.inspected
            && let Some(p) = resp.hover_pos()
            && !resp.dragged()
        {
            let galley = painter.layout_no_wrap(
                info.text(),
                egui::FontId::monospace(11.0),
                Color32::from_gray(230),
            );
            let at =
                (p + egui::vec2(14.0, 14.0)).min(area.max - galley.size() - egui::vec2(4.0, 4.0));
            let bg = egui::Rect::from_min_size(at, galley.size()).expand(3.0);
            painter.rect_filled(bg, 3.0, Color32::from_black_alpha(200));
            painter.galley(at, galley, Color32::from_gray(230));
        }

        // Render region: Shift + left drag draws it (in image pixels), instead of orbiting.
        let k = shown.x / img_size.x;
        let to_px = |p: egui::Pos2| {
            let q = (p - rect.min) / k;
            (q.x.clamp(0.0, w as f32), q.y.clamp(0.0, h as f32))
        };
        let shift = ui.input(|i| i.modifiers.shift);
        if shift && resp.drag_started_by(egui::PointerButton::Primary) {
            self.region_drag = resp.interact_pointer_pos();
        }
        if let Some(start) = self.region_drag {
            if let Some(now) = resp.interact_pointer_pos() {
                painter.rect_stroke(
                    egui::Rect::from_two_pos(start, now),
                    0.0,
                    egui::Stroke::new(1.0, Color32::WHITE),
                    egui::StrokeKind::Inside,
                );
            }
            if resp.drag_stopped() || !resp.dragged() {
                if let Some(end) = resp
                    .interact_pointer_pos()
                    .or(ui.input(|i| i.pointer.latest_pos()))
                {
                    m.region = region_of(to_px(start), to_px(end));
                }
                self.region_drag = None;
            }
        }
        if let Some(r) = m.region {
            let rr = egui::Rect::from_min_size(
                rect.min + egui::vec2(r.x0 as f32, r.y0 as f32) * k,
                egui::vec2(r.w as f32, r.h as f32) * k,
            );
            painter.rect_stroke(
                rr,
                0.0,
                egui::Stroke::new(1.5, Color32::from_rgb(120, 220, 255)),
                egui::StrokeKind::Outside,
            );
        }

        // Camera: angles and pans are relative to the shown image's height.
        let hgt = rect.height().max(1.0) as f64;
        if self.region_drag.is_some() {
            // Drawing a region, not moving the camera.
        } else if resp.dragged_by(egui::PointerButton::Primary) {
            let d = resp.drag_delta();
            if d != egui::Vec2::ZERO {
                orbit::orbit(
                    &mut m.scene.camera,
                    -d.x as f64 / hgt * 3.0,
                    d.y as f64 / hgt * 3.0,
                );
                out.moving = true;
            }
        } else if resp.dragged_by(egui::PointerButton::Secondary)
            || resp.dragged_by(egui::PointerButton::Middle)
        {
            let d = resp.drag_delta();
            if d != egui::Vec2::ZERO {
                orbit::pan(&mut m.scene.camera, d.x as f64 / hgt, d.y as f64 / hgt);
                out.moving = true;
            }
        }
        if resp.hovered() {
            let scroll = ui.input(|i| i.smooth_scroll_delta.y);
            if scroll != 0.0 {
                orbit::dolly(&mut m.scene.camera, scroll as f64 / 400.0);
                out.moving = true;
            }
        }
        if resp.dragged() && self.region_drag.is_none() && !shift {
            out.moving = true;
        }
        out
    }
}
