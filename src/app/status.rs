//! The status bar: pass, samples, elapsed time, rays/s, noise, and a plot of noise vs time.

use super::bridge::JobStats;

/// The bottom panel.
#[derive(Default)]
pub struct StatusBar {
    /// Show the noise plot.
    pub show_plot: bool,
}

impl StatusBar {
    /// One-line status text (also used by tests and the timing log).
    pub fn text(stats: &JobStats) -> String {
        let secs = stats.elapsed().as_secs_f64();
        let rate = if secs > 0.0 {
            stats.rays as f64 / secs / 1e6
        } else {
            0.0
        };
        let state = if stats.converged() {
            "converged".to_string()
        } else if stats.scale > 1 {
            format!("moving (1/{} resolution)", stats.scale)
        } else if matches!(stats.finished, Some((false, _))) {
            "cancelled".to_string()
        } else if stats.finished.is_some() {
            "stopped early".to_string()
        } else {
            "rendering".to_string()
        };
        let noise = match stats.noise {
            Some(n) => format!("{:.2}%", n * 100.0),
            None => "–".to_string(),
        };
        format!(
            "pass {}/{} · {}/{} spp · {:.1} s · {:.2} Mrays/s · noise {} · {}",
            (stats.pass + 1).min(stats.passes.max(1)),
            stats.passes,
            stats.spp_done,
            stats.spp_target,
            secs,
            rate,
            noise,
            state
        )
    }

    /// Draws the bar.
    pub fn ui(&mut self, ui: &mut egui::Ui, stats: &JobStats) {
        ui.horizontal(|ui| {
            ui.label(Self::text(stats)).on_hover_text(
                "noise: RMS over pixels of the relative standard error of each pixel's mean \
                 (from its running variance); 'converged' once the target spp is done.",
            );
            ui.toggle_value(&mut self.show_plot, "noise plot")
                .on_hover_text("Plot the noise figure against time");
        });
        if self.show_plot {
            let pts: Vec<[f64; 2]> = stats
                .noise_history
                .iter()
                .map(|[t, n]| [*t, n * 100.0])
                .collect();
            egui_plot::Plot::new("noise_plot")
                .height(90.0)
                .allow_scroll(false)
                .allow_drag(false)
                .x_axis_label("s")
                .y_axis_label("noise %")
                .show(ui, |p| {
                    p.line(egui_plot::Line::new("noise %", pts));
                });
        }
    }
}
