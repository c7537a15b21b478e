//! The status bar: pass, samples, elapsed time, rays/s, noise, rays spent and skipped, and a
//! plot of noise vs time.

use super::bridge::JobStats;
pub use crate::format::count;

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
        let noise = match (stats.noise, stats.reshade) {
            (Some(n), _) => format!("{:.2}%", n * 100.0),
            (None, Some(_)) => "unknown (re-shaded)".to_string(),
            (None, None) => "–".to_string(),
        };
        // Before the first full-resolution pass the image is a preview: no samples of the
        // estimate yet.
        let samples = if stats.spp_done == 0 && stats.finished.is_none() {
            format!("preview, {} spp to come", stats.spp_target)
        } else {
            format!("{}/{} spp", stats.spp_done, stats.spp_target)
        };
        let mut out = format!(
            "pass {}/{} · {} · {:.1} s · {:.2} Mrays/s · noise {} · {} rays · {} · {}",
            (stats.pass + 1).min(stats.passes.max(1)),
            stats.passes,
            samples,
            secs,
            rate,
            noise,
            count(stats.rays),
            Self::skipped(stats),
            state
        );
        if let Some(r) = &stats.reshade {
            out.push_str(&format!(
                " · re-shaded in {:.1} ms (no rays){}",
                r.took.as_secs_f64() * 1e3,
                match r.exactness {
                    penumbra_core::render::Exactness::Exact => "",
                    penumbra_core::render::Exactness::InExpectation =>
                        ", equal in expectation (Russian roulette)",
                }
            ));
        }
        if let Some(why) = stats.retrace.as_ref().filter(|_| stats.finished.is_none()) {
            out.push_str(&format!(" · retracing: {why}"));
        }
        out
    }

    /// The work skipped so far: "skipped 40.1 M shadow, 0.2 M samples" (kinds with none left
    /// out), or "nothing skipped".
    pub fn skipped(stats: &JobStats) -> String {
        let c = &stats.counts;
        let parts: Vec<String> = [
            (c.shadow_skipped, "shadow"),
            (c.reflection_skipped, "reflection"),
            (c.samples_skipped, "samples"),
        ]
        .iter()
        .filter(|(n, _)| *n > 0)
        .map(|(n, what)| format!("{} {what}", count(*n)))
        .collect();
        if parts.is_empty() {
            "nothing skipped".into()
        } else {
            format!("skipped {}", parts.join(", "))
        }
    }

    /// Draws the bar.
    pub fn ui(&mut self, ui: &mut egui::Ui, stats: &JobStats) {
        ui.horizontal(|ui| {
            ui.label(Self::text(stats)).on_hover_text(
                "noise: RMS over pixels of the relative standard error of each pixel's mean \
                 (from its running variance); 'converged' once the target spp is done.\n\
                 rays: camera, shadow and mirror rays traced by this render.\n\
                 skipped: shadow rays not traced because the point was classified fully lit \
                 or in umbra; reflection rays ended by Russian roulette; pixel samples not \
                 taken because adaptive supersampling had stopped the pixel.",
            );
            ui.toggle_value(&mut self.show_plot, "noise plot")
                .on_hover_text("Plot the noise figure against time");
        });
        // No plot until it has a point (an empty axis says nothing).
        if self.show_plot && !stats.noise_history.is_empty() {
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_and_skipped_work_read_as_in_the_issue() {
        assert_eq!(count(950), "950");
        assert_eq!(count(12_345), "12.3 k");
        assert_eq!(count(40_100_000), "40.1 M");
        assert_eq!(count(1_204_000_000), "1.20 G");
        let mut s = JobStats::default();
        assert_eq!(StatusBar::skipped(&s), "nothing skipped");
        s.rays = 12_300_000;
        s.counts.shadow_skipped = 40_100_000;
        s.counts.samples_skipped = 200_000;
        assert_eq!(
            StatusBar::skipped(&s),
            "skipped 40.1 M shadow, 200.0 k samples"
        );
        s.counts.reflection_skipped = 7;
        assert_eq!(
            StatusBar::skipped(&s),
            "skipped 40.1 M shadow, 7 reflection, 200.0 k samples"
        );
        assert!(StatusBar::text(&s).contains("12.3 M rays · skipped 40.1 M shadow"));
        // A preview says so instead of "0/16 spp".
        s.spp_target = 16;
        assert!(StatusBar::text(&s).contains("preview, 16 spp to come"));
        s.spp_done = 4;
        assert!(StatusBar::text(&s).contains("4/16 spp"));
    }
}
