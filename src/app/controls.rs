//! The side panel: light, sampling and shading controls, materials, schemes, reset.
//! It only edits the [`Model`]; the shell notices the change and restarts the render.

use super::{Action, Model};
use egui::Rgba;
use penumbra_core::integrator::LightIntegrator;
use penumbra_core::integrator::RR_WEIGHT;
use penumbra_core::scene::{GiMode, LightMode, SamplerKind, ShadingModel};

/// Side-panel state that is not part of the model.
#[derive(Default)]
pub struct ControlsPanel {
    /// Name typed for "save scheme".
    pub scheme_name: String,
    /// Name typed for "add view".
    pub view_name: String,
    /// Open the Camera section in the next frame (a hook for screenshots).
    pub camera_open: bool,
}

impl ControlsPanel {
    /// The camera bookmarks: one button per view (recalls it), a name and "Add view", and
    /// "Save views…" (a copy of the scene file with them, as schemes are saved).
    fn views_ui(&mut self, ui: &mut egui::Ui, m: &mut Model) -> Option<Action> {
        let mut action = None;
        ui.label("Views:").on_hover_text(
            "Camera bookmarks: the scene file's [views.NAME] and the ones added here.",
        );
        ui.horizontal_wrapped(|ui| {
            if m.scene.views.is_empty() {
                ui.weak("none yet");
            }
            for v in &m.scene.views {
                if ui
                    .button(&v.name)
                    .on_hover_text(format!(
                        "Look as the view \"{}\" does (eye {:.2} {:.2} {:.2})",
                        v.name, v.eye.x, v.eye.y, v.eye.z
                    ))
                    .clicked()
                {
                    v.apply(&mut m.scene.camera);
                }
            }
        });
        ui.horizontal(|ui| {
            ui.add(
                egui::TextEdit::singleline(&mut self.view_name)
                    .hint_text("new view name")
                    .desired_width(110.0),
            )
            .on_hover_text("Name for the camera's current view.");
            let ok = !self.view_name.trim().is_empty();
            if ui
                .add_enabled(ok, egui::Button::new("Add view"))
                .on_hover_text(
                    "Bookmark the current view under this name (replacing one of the same name).",
                )
                .clicked()
            {
                action = Some(Action::AddView(self.view_name.trim().to_string()));
            }
            if ui
                .add_enabled(!m.scene.views.is_empty(), egui::Button::new("Save views…"))
                .on_hover_text(
                    "Write a copy of the scene file with these views (as [views.NAME]). The \
                     original file is never overwritten.",
                )
                .clicked()
            {
                action = Some(Action::SaveViews);
            }
        });
        action
    }

    /// Draws the controls; returns an action for the shell to carry out.
    pub fn ui(&mut self, ui: &mut egui::Ui, m: &mut Model) -> Option<Action> {
        let mut action = None;
        egui::ScrollArea::vertical().show(ui, |ui| {
            ui.heading("Lights");
            let has_point = m.scene.has_lights(LightMode::Point);
            let has_area = m.scene.has_lights(LightMode::Area);
            ui.horizontal(|ui| {
                ui.add_enabled_ui(has_point, |ui| {
                    ui.selectable_value(&mut m.settings.light, LightMode::Point, "Point")
                        .on_hover_text("Point lights only: hard shadows, cheap.")
                });
                ui.add_enabled_ui(has_area, |ui| {
                    ui.selectable_value(&mut m.settings.light, LightMode::Area, "Area")
                        .on_hover_text("Area lights only: soft shadows from shadow-ray samples.")
                });
            });
            // Light samples only steer sampled area lights.
            let samples_apply = m.settings.light == LightMode::Area
                && m.settings.light_integrator != LightIntegrator::Exact;
            ui.add_enabled(
                samples_apply,
                egui::Slider::new(&mut m.settings.light_samples, 1..=256)
                    .logarithmic(true)
                    .text("Light samples"),
            )
            .on_hover_text(
                "Shadow rays per light triangle and pixel sample (a light of more than 8 \
                 triangles: see the README's Mesh lights). More: smoother penumbrae, slower \
                 passes.",
            )
            .on_disabled_hover_text(if m.settings.light == LightMode::Point {
                "Point lights take one shadow ray each: light samples do not apply."
            } else {
                "Exact soft shadows integrate each light's visible part: no light samples."
            });
            let mut exact = m.settings.light_integrator == LightIntegrator::Exact;
            let toggle = ui
                .add_enabled(
                    has_area,
                    egui::Checkbox::new(&mut exact, "Exact soft shadows"),
                )
                .on_hover_text(
                    "Compute each area light's visible part exactly (occluders projected onto \
                     the light, Lambert's formula / quadrature): noise-free soft shadows, no \
                     shadow rays. Off: shadow-ray sampling.",
                );
            if toggle.changed() {
                m.settings.light_integrator = if exact {
                    LightIntegrator::Exact
                } else {
                    LightIntegrator::Sampled
                };
            }

            ui.heading("Sampling");
            ui.add(
                egui::Slider::new(&mut m.settings.spp, 1..=256)
                    .logarithmic(true)
                    .text("Samples per pixel"),
            )
            .on_hover_text(
                "Supersampling target: rays per pixel, spread over the pixel. Passes add \
                 samples until this is reached. With a noise threshold this is the maximum: \
                 converged pixels stop earlier.",
            );
            ui.add(
                egui::Slider::new(&mut m.settings.noise_threshold, 0.0..=0.1)
                    .logarithmic(true)
                    .smallest_positive(0.001)
                    .custom_formatter(|v, _| noise_label(v))
                    .custom_parser(parse_noise)
                    .text("Noise threshold"),
            )
            .on_hover_text(
                "Adaptive supersampling, driven by edges and noise. A pixel whose neighbours \
                 all lie on one smooth surface with one shadow class and no sampled light stops \
                 after two samples (a pair placed symmetrically about its centre). Every other \
                 pixel (edges, shadow boundaries, noisy penumbrae) takes at least the minimum \
                 samples and goes on while its neighbours' estimated relative error is above \
                 this threshold. Samples per pixel becomes the maximum. Far left: off, every \
                 pixel takes every sample. 0.01 = 1 % error.",
            );
            let adaptive = m.settings.noise_threshold > 0.0;
            ui.add_enabled(
                adaptive,
                egui::Slider::new(&mut m.settings.min_spp, 2..=64)
                    .logarithmic(true)
                    .text("Min samples"),
            )
            .on_hover_text(
                "Samples every pixel that is not smooth (an edge, a shadow boundary, a noisy \
                 penumbra) takes before the noise threshold may stop it (the error estimate \
                 needs a few samples to be trusted). At or above samples per pixel, adaptive \
                 supersampling is off.",
            );
            egui::ComboBox::from_label("Sampler")
                .selected_text(format!("{:?}", m.settings.sampler))
                .show_ui(ui, |ui| {
                    for (k, tip) in [
                        (
                            SamplerKind::Halton,
                            "Jittered Halton (the seed's): well spread",
                        ),
                        (SamplerKind::Sobol, "Owen-scrambled Sobol: well spread"),
                        (SamplerKind::Stratified, "Jittered grid"),
                        (SamplerKind::Random, "Independent uniform points: noisiest"),
                    ] {
                        ui.selectable_value(&mut m.settings.sampler, k, format!("{k:?}"))
                            .on_hover_text(tip);
                    }
                })
                .response
                .on_hover_text("How light samples are placed on each light triangle.");

            let exact_on = m.settings.light_integrator == LightIntegrator::Exact;
            ui.add_enabled(
                !exact_on,
                egui::Checkbox::new(&mut m.settings.russian_roulette, "Russian roulette"),
            )
            .on_hover_text(format!(
                "Mirror paths whose weight (product of the ks so far) falls below {} continue \
                 at random, with probability weight/{}, and survivors are boosted to match: \
                 unbiased (same mean), fewer reflection rays. The cost: a dim reflection of a \
                 bright light becomes rare bright pixels (fireflies) that need many samples to \
                 average out. Only with sampled soft shadows.",
                RR_WEIGHT, RR_WEIGHT
            ));

            ui.heading("Shading");
            let model_before = m.settings.model;
            ui.horizontal(|ui| {
                ui.selectable_value(&mut m.settings.model, ShadingModel::Classic, "Classic")
                    .on_hover_text("The seed's model: Lambert + ambient, no distance falloff.");
                ui.selectable_value(&mut m.settings.model, ShadingModel::Physical, "Physical")
                    .on_hover_text(
                        "Radiometric direct light: 1/r^2 falloff, energy-conserving mirror mix.",
                    );
            });
            if m.settings.model != model_before {
                m.scene.ambient = switched_model_ambient(m.settings.model, &m.original);
                if m.settings.model != ShadingModel::Physical {
                    m.settings.gi = GiMode::Off;
                }
            }
            let physical = m.settings.model == ShadingModel::Physical;
            ui.add_enabled_ui(physical, |ui| {
                ui.horizontal(|ui| {
                    ui.label("Global illumination:");
                    ui.selectable_value(&mut m.settings.gi, GiMode::Off, "Off")
                        .on_hover_text("Direct light and mirror reflections only.");
                    ui.selectable_value(&mut m.settings.gi, GiMode::Path, "Path")
                        .on_hover_text(
                            "Path tracing: light bounced between surfaces (color bleeding, a lit \
                             ceiling), up to Max depth bounces. Noisy at first, converges pass \
                             by pass.",
                        );
                    ui.selectable_value(&mut m.settings.gi, GiMode::Radiosity, "Radiosity")
                        .on_hover_text(
                            "Instant radiosity: light paths leave virtual point lights that every \
                             pixel gathers. Smooth fast, slightly darker in corners (the clamp).",
                        );
                })
            })
            .response
            .on_disabled_hover_text("Global illumination needs the Physical model.");
            let gi = physical && m.settings.gi != GiMode::Off;
            ui.add(egui::Slider::new(&mut m.settings.max_depth, 0..=16).text("Max depth"))
                .on_hover_text(if gi {
                    "Maximum number of bounces (diffuse or mirror) after the first hit."
                } else {
                    "Maximum number of mirror reflections per camera ray."
                });
            ui.add_enabled(
                !gi,
                egui::Slider::new(&mut m.scene.ambient, 0.0..=1.0).text("Ambient"),
            )
            .on_hover_text("Ambient term added to every surface (albedo x ambient).")
            .on_disabled_hover_text("Global illumination computes the light ambient stood for.");
            // In stops, as viewers show it; the model keeps the linear factor (`--exposure`).
            let mut stops = exposure_stops(m.exposure);
            if ui
                .add(
                    egui::Slider::new(&mut stops, -EXPOSURE_STOPS..=EXPOSURE_STOPS)
                        .clamping(egui::SliderClamping::Never)
                        .step_by(0.1)
                        .fixed_decimals(1)
                        .suffix(" EV")
                        .text("Exposure"),
                )
                .on_hover_text(format!(
                    "Display and PNG scale before the sRGB curve, in stops: +1 EV doubles the \
                     brightness. Now x{:.3} (the factor `--exposure` takes). No retrace.",
                    m.exposure
                ))
                .changed()
            {
                m.exposure = exposure_factor(stops);
            }
            ui.horizontal(|ui| {
                ui.label("Tone curve:");
                use penumbra_core::image_io::ToneCurve;
                ui.selectable_value(&mut m.tone, ToneCurve::Clip, "Clip")
                    .on_hover_text("Values above 1 are white (the seed's, and the default).");
                ui.selectable_value(&mut m.tone, ToneCurve::Aces, "ACES")
                    .on_hover_text(
                        "Narkowicz's fit of the ACES filmic curve: highlights roll off instead of \
                     clipping. Display and PNG only (recorded in its settings); the EXR stays \
                     linear. No retrace.",
                    );
            });

            // Opened once on request (egui's memory, which a start may restore, keeps it after).
            egui::CollapsingHeader::new("Camera")
                .open(std::mem::take(&mut self.camera_open).then_some(true))
                .show(ui, |ui| {
                    camera_fields(ui, &mut m.scene.camera);
                    if let Some(a) = self.views_ui(ui, m) {
                        action = Some(a);
                    }
                });

            ui.heading("Materials").on_hover_text(
                "Color, ks and scheme changes re-shade the finished image from its deep \
                 framebuffer (no new rays) where they can; raising a ks from 0 retraces.\n\
                 Ctrl+Z / Ctrl+Shift+Z: undo / redo these edits.",
            );
            egui::Grid::new("materials").num_columns(3).show(ui, |ui| {
                for mat in &mut m.scene.materials {
                    ui.label(&mat.name);
                    let mut c = Rgba::from_rgb(mat.albedo.x, mat.albedo.y, mat.albedo.z);
                    egui::color_picker::color_edit_button_rgba(
                        ui,
                        &mut c,
                        egui::color_picker::Alpha::Opaque,
                    )
                    .on_hover_text(format!(
                        "Albedo of {} (linear RGB); re-shades without new rays",
                        mat.name
                    ));
                    let new = glam::Vec3::new(c.r(), c.g(), c.b())
                        .clamp(glam::Vec3::ZERO, glam::Vec3::ONE);
                    // The picker round-trips through HSV; ignore sub-ulp jitter so an untouched
                    // picker never restarts the render.
                    if (new - mat.albedo).abs().max_element() > 1e-6 {
                        mat.albedo = new;
                    }
                    // Two decimals always, so the label keeps its width while dragging.
                    ui.add(
                        egui::Slider::new(&mut mat.ks, 0.0..=1.0)
                            .fixed_decimals(2)
                            .text("ks"),
                    )
                    .on_hover_text(format!("Mirror coefficient of {}", mat.name));
                    ui.end_row();
                }
            });

            ui.heading("Color schemes");
            ui.horizontal_wrapped(|ui| {
                let names: Vec<String> = m.scene.schemes.iter().map(|s| s.name.clone()).collect();
                for name in names {
                    if ui
                        .button(&name)
                        .on_hover_text(format!("Apply the scheme \"{name}\" from the scene file"))
                        .clicked()
                    {
                        m.scene.apply_scheme(&name);
                        m.scheme = Some(name);
                    }
                }
            });
            ui.horizontal(|ui| {
                ui.add(
                    egui::TextEdit::singleline(&mut self.scheme_name)
                        .hint_text("new scheme name")
                        .desired_width(110.0),
                )
                .on_hover_text("Name for the current colors as a new scheme.");
                let ok = !self.scheme_name.trim().is_empty();
                if ui
                    .add_enabled(ok, egui::Button::new("Save scheme…"))
                    .on_hover_text(
                        "Write a copy of the scene file with the current colors added as a \
                         named scheme. The original file is never overwritten.",
                    )
                    .clicked()
                {
                    action = Some(Action::SaveScheme(self.scheme_name.trim().to_string()));
                }
            });

            ui.separator();
            ui.horizontal(|ui| {
                if ui
                    .button("Reset")
                    .on_hover_text("Back to the scene file's settings, colors and camera.")
                    .clicked()
                {
                    action = Some(Action::Reset);
                }
                if ui
                    .button("Reset camera")
                    .on_hover_text("Back to the scene file's camera (also: Home key).")
                    .clicked()
                {
                    action = Some(Action::ResetCamera);
                }
                if ui
                    .button("Frame scene")
                    .on_hover_text(
                        "Look at the whole scene from the current direction (also: F key). \
                         Outside a closed room this shows its outer walls: Home goes back.",
                    )
                    .clicked()
                {
                    action = Some(Action::FrameScene);
                }
            });
        });
        action
    }
}

/// Editable numbers for the camera: eye, look-at (world coordinates) and vertical field of
/// view. Dragging moves by a fraction of the eye's distance to the look-at point.
fn camera_fields(ui: &mut egui::Ui, cam: &mut penumbra_core::scene::Camera) {
    let speed = ((cam.eye - cam.look_at).length() * 0.005).max(1e-4);
    egui::Grid::new("camera").num_columns(4).show(ui, |ui| {
        for (label, tip, v) in [
            ("eye", "Camera position (world coordinates)", &mut cam.eye),
            ("look at", "The point the camera looks at", &mut cam.look_at),
        ] {
            ui.label(label).on_hover_text(tip);
            let before = *v;
            for (axis, c) in ["x ", "y ", "z "]
                .into_iter()
                .zip([&mut v.x, &mut v.y, &mut v.z])
            {
                ui.add(
                    egui::DragValue::new(c)
                        .speed(speed)
                        .prefix(axis)
                        .max_decimals(4),
                );
            }
            if !v.is_finite() {
                *v = before;
            }
            ui.end_row();
        }
    });
    // The eye and look-at must differ, or there is no view direction.
    if (cam.eye - cam.look_at).length() < 1e-9 {
        cam.eye.z += 1e-3;
    }
    ui.add(
        egui::Slider::new(&mut cam.vfov_deg, 5.0..=150.0)
            .suffix("°")
            .fixed_decimals(1)
            .text("Field of view"),
    )
    .on_hover_text("Vertical field of view in degrees");
}

/// The ambient term after the user picks `model`: the same rule as `render --model` (the
/// README's *Light-transport models*): physical starts from 0, classic from the scene's own.
pub fn switched_model_ambient(model: ShadingModel, original: &penumbra_core::scene::Scene) -> f32 {
    match model {
        ShadingModel::Physical => 0.0,
        ShadingModel::Classic => original.ambient,
    }
}

/// The exposure slider's range, in stops either side of 0 (x1/16 to x16; a typed value may
/// go beyond).
pub const EXPOSURE_STOPS: f32 = 4.0;

/// A linear exposure factor in stops (log2), as the slider shows it.
pub fn exposure_stops(factor: f32) -> f32 {
    factor.max(f32::MIN_POSITIVE).log2()
}

/// The linear factor of `stops`.
pub fn exposure_factor(stops: f32) -> f32 {
    stops.exp2()
}

/// The noise threshold as the slider shows it: "off" at 0, else the fraction.
fn noise_label(v: f64) -> String {
    // The model holds an f32: compare as one, or 0.01 (0.00999999977 as f64) reads "0.0100".
    if v <= 0.0 {
        "off".into()
    } else if (v as f32) < 0.01 {
        format!("{v:.4}")
    } else {
        format!("{v:.3}")
    }
}

/// What may be typed into the noise threshold: "off", a fraction ("0.02") or a percentage
/// ("2%"). Anything else is refused (the value stays).
fn parse_noise(s: &str) -> Option<f64> {
    let s = s.trim();
    if s.eq_ignore_ascii_case("off") {
        return Some(0.0);
    }
    let v = match s.strip_suffix('%') {
        Some(p) => p.trim().parse::<f64>().ok()? / 100.0,
        None => s.parse::<f64>().ok()?,
    };
    (v.is_finite() && v >= 0.0).then_some(v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exposure_stops_are_log2_of_the_factor() {
        assert_eq!(exposure_stops(1.0), 0.0);
        assert_eq!(exposure_stops(8.0), 3.0);
        assert_eq!(exposure_stops(0.25), -2.0);
        assert_eq!(exposure_factor(-1.0), 0.5);
        for s in [-6.0f32, -2.3, 0.1, 1.7, 6.0] {
            assert!((exposure_stops(exposure_factor(s)) - s).abs() < 1e-5, "{s}");
        }
        assert!(exposure_stops(0.0).is_finite());
    }

    #[test]
    fn noise_threshold_reads_and_parses_off_fractions_and_percentages() {
        assert_eq!(noise_label(0.0), "off");
        assert_eq!(noise_label(0.01), "0.010");
        assert_eq!(noise_label(0.01f32 as f64), "0.010");
        assert_eq!(noise_label(0.0025), "0.0025");
        assert_eq!(parse_noise(" off "), Some(0.0));
        assert_eq!(parse_noise("0.02"), Some(0.02));
        assert_eq!(parse_noise("2 %"), Some(0.02));
        assert_eq!(parse_noise("-1"), None);
        assert_eq!(parse_noise("NaN"), None);
        assert_eq!(parse_noise("lots"), None);
    }
}
