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
                .on_hover_text("Save the linear image as OpenEXR (f32, no tone mapping)")
                .clicked()
            {
                let p = self.default_name("exr");
                self.files.request(Purpose::ExportExr, p);
            }
            ui.separator();
            let name = match &self.model.path {
                Some(p) => p.display().to_string(),
                None => "seed scene (embedded)".into(),
            };
            ui.label(name);
        });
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
                if ui.small_button("x").on_hover_text("Dismiss").clicked() {
                    self.notice = None;
                }
            });
        }
    }
}
