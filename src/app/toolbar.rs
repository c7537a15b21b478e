//! The toolbar: open, reopen, export, the scene's name, and the error or notice line.

use super::PenumbraApp;
use super::files::Purpose;

impl PenumbraApp {
    pub(super) fn toolbar(&mut self, ui: &mut egui::Ui) {
        ui.horizontal(|ui| {
            if ui
                .button("Open…")
                .on_hover_text("Open a scene file (Ctrl+O); you can also drop one on the window")
                .clicked()
            {
                self.files.request(Purpose::Open, self.default_open_dir());
            }
            if let Some(r) = self.recent.clone()
                && ui
                    .button(format!(
                        "Reopen {}",
                        r.file_name().map_or("".into(), |n| n.to_string_lossy())
                    ))
                    .on_hover_text(format!("Open {} (the last scene)", r.display()))
                    .clicked()
            {
                self.open(&r);
            }
            if ui
                .button("Export PNG…")
                .on_hover_text("Save the image as 8-bit sRGB PNG with the settings (Ctrl+S)")
                .clicked()
            {
                self.request_export_png();
            }
            if ui
                .button("Save EXR…")
                .on_hover_text("Save the linear image as OpenEXR (f32, no tone mapping; Ctrl+E)")
                .clicked()
            {
                let p = self.default_name("exr");
                self.files.request(Purpose::ExportExr, p);
            }
            if ui
                .button("Render final…")
                .on_hover_text("Render the current view at a chosen sample count into a file, in the background")
                .clicked()
            {
                self.show_final = true;
            }
            if ui
                .button("?")
                .on_hover_text("Keyboard shortcuts (F1)")
                .clicked()
            {
                self.show_help = !self.show_help;
            }
            ui.separator();
            let name = match &self.model.path {
                Some(p) => p.display().to_string(),
                None => "seed scene (embedded)".into(),
            };
            ui.label(name);
        });
        if let Some(h) = &self.camera_hint {
            ui.colored_label(egui::Color32::from_rgb(240, 200, 90), h);
        }
        if let Some(e) = self.error.clone() {
            ui.horizontal(|ui| {
                ui.colored_label(
                    egui::Color32::from_rgb(255, 110, 100),
                    format!("Error: {e}"),
                );
                if ui.small_button("x").on_hover_text("Dismiss").clicked() {
                    self.error = None;
                }
            });
        } else if let Some(n) = self.notice.clone() {
            ui.horizontal(|ui| {
                ui.label(n);
                if self.export_offer.is_some()
                    && ui
                        .button("Export again when converged")
                        .on_hover_text(
                            "Write the same file again once the render has taken all its \
                             samples (changes meanwhile restart the wait)",
                        )
                        .clicked()
                {
                    self.export_pending = self.export_offer.take();
                    if let Some((_, p)) = &self.export_pending {
                        self.notice = Some(format!(
                            "will save {} when the render converges",
                            p.display()
                        ));
                    }
                }
                if ui.small_button("x").on_hover_text("Dismiss").clicked() {
                    self.notice = None;
                    self.export_offer = None;
                }
            });
        }
    }
}
