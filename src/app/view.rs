//! The progressive view: the display buffer as a texture, updated per finished tile with
//! `set_partial`, fit to the window (keeping the aspect) or shown 1:1, with the tiles being
//! traced outlined; and the camera controls (orbit, pan, dolly) on the image.

use super::Model;
use super::bridge::{Bridge, PixelRect};
use super::camera;
use crate::image_io::to_srgb8;
use egui::{Color32, ColorImage, TextureOptions};

// Nearest when magnified, so 1:1 and reduced-resolution blocks stay crisp.
const TEX_OPTIONS: TextureOptions = TextureOptions {
    magnification: egui::TextureFilter::Nearest,
    ..TextureOptions::LINEAR
};

/// What the view did this frame.
#[derive(Clone, Copy, Debug, Default)]
pub struct ViewResponse {
    /// The user is moving the camera (drag or wheel this frame).
    pub moving: bool,
    /// Tile rectangles uploaded to the texture this frame.
    pub uploaded: usize,
}

/// The central panel.
pub struct ViewPanel {
    texture: Option<egui::TextureHandle>,
    exposure: f32,
    /// Show the image at one image pixel per screen pixel instead of fitting it.
    pub one_to_one: bool,
    /// Outline the tiles being traced.
    pub outline_tiles: bool,
    /// The sRGB bytes last uploaded, for tests ("the displayed image changed").
    pub shown: Vec<u8>,
}

impl Default for ViewPanel {
    fn default() -> Self {
        ViewPanel {
            texture: None,
            exposure: 1.0,
            one_to_one: false,
            outline_tiles: true,
            shown: Vec::new(),
        }
    }
}

impl ViewPanel {
    /// Uploads what changed in the bridge's display buffer to the texture.
    pub fn upload(&mut self, ctx: &egui::Context, bridge: &mut Bridge, exposure: f32) -> usize {
        let (w, h) = bridge.size();
        let dirty = bridge.take_dirty();
        if w == 0 || h == 0 {
            return 0;
        }
        let size = [w as usize, h as usize];
        let full = match &self.texture {
            None => true,
            Some(t) => t.size() != size || self.exposure != exposure,
        };
        if full {
            self.exposure = exposure;
            self.shown = to_srgb8(bridge.display(), exposure);
            let img = ColorImage::from_rgb(size, &self.shown);
            match &mut self.texture {
                Some(t) if t.size() == size => t.set(img, TEX_OPTIONS),
                _ => self.texture = Some(ctx.load_texture("framebuffer", img, TEX_OPTIONS)),
            }
            return dirty.len().max(1);
        }
        let Some(tex) = &mut self.texture else {
            return 0;
        };
        let disp = bridge.display();
        for r in &dirty {
            let mut rgb = Vec::with_capacity((r.w * r.h * 3) as usize);
            for y in r.y0..r.y0 + r.h {
                let row = &disp[(y * w + r.x0) as usize..(y * w + r.x0 + r.w) as usize];
                let bytes = to_srgb8(row, exposure);
                let off = ((y * w + r.x0) * 3) as usize;
                self.shown[off..off + bytes.len()].copy_from_slice(&bytes);
                rgb.extend_from_slice(&bytes);
            }
            let img = ColorImage::from_rgb([r.w as usize, r.h as usize], &rgb);
            tex.set_partial([r.x0 as usize, r.y0 as usize], img, TEX_OPTIONS);
        }
        dirty.len()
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
            ui.label("· drag: orbit · right/middle drag: pan · wheel: dolly · Home: reset");
        });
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

        // Camera: angles and pans are relative to the shown image's height.
        let hgt = rect.height().max(1.0) as f64;
        if resp.dragged_by(egui::PointerButton::Primary) {
            let d = resp.drag_delta();
            if d != egui::Vec2::ZERO {
                camera::orbit(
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
                camera::pan(&mut m.scene.camera, d.x as f64 / hgt, d.y as f64 / hgt);
                out.moving = true;
            }
        }
        if resp.hovered() {
            let scroll = ui.input(|i| i.smooth_scroll_delta.y);
            if scroll != 0.0 {
                camera::dolly(&mut m.scene.camera, scroll as f64 / 400.0);
                out.moving = true;
            }
        }
        if resp.dragged() {
            out.moving = true;
        }
        out
    }
}
