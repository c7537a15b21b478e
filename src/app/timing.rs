//! Frame and latency timing (`PENUMBRA_TRACE_TIMING`) and the timed-change script
//! (`PENUMBRA_TIMING_SCRIPT`), logged to stderr.

use super::{PenumbraApp, status};
use penumbra_core::scene::LightMode;
use std::time::{Duration, Instant};

#[derive(Default)]
pub(super) struct Timing {
    pub(super) enabled: bool,
    pub(super) frames: u32,
    pub(super) cpu_sum: Duration,
    pub(super) cpu_max: Duration,
    pub(super) interval_sum: Duration,
    pub(super) interval_max: Duration,
    /// eframe's whole-frame CPU time of the previous frame (UI code, tessellation and
    /// painting; without waiting for vsync), summed and maximum, in seconds.
    pub(super) frame_cpu_sum: f64,
    pub(super) frame_cpu_max: f64,
    pub(super) frame_cpu_n: u32,
    pub(super) last_frame: Option<Instant>,
    pub(super) last_report: Option<Instant>,
    /// The last change: its generation, when, and whether its first tiles, resp. its first
    /// pass, were logged.
    pub(super) change: Option<(u64, Instant, bool, bool)>,
    /// When a change was re-shaded (its image shown this frame, uploaded at its end).
    pub(super) reshaded: Option<Instant>,
    pub(super) script_start: Option<Instant>,
    pub(super) script_step: u32,
}

impl PenumbraApp {
    pub(super) fn frame_timing(&mut self, t0: Instant) {
        if !self.timing.enabled {
            return;
        }
        let now = Instant::now();
        let t = &mut self.timing;
        let cpu = now - t0;
        t.frames += 1;
        t.cpu_sum += cpu;
        t.cpu_max = t.cpu_max.max(cpu);
        if let Some(l) = t.last_frame {
            let iv = t0 - l;
            t.interval_sum += iv;
            t.interval_max = t.interval_max.max(iv);
        }
        t.last_frame = Some(t0);
        let last = *t.last_report.get_or_insert(now);
        if now - last >= Duration::from_secs(2) && t.frames > 1 {
            eprintln!(
                "penumbra-timing: frames={} ui_cpu_mean={:.2}ms ui_cpu_max={:.2}ms frame_cpu_mean={:.2}ms frame_cpu_max={:.2}ms frame_interval_mean={:.2}ms frame_interval_max={:.2}ms tracing={}",
                t.frames,
                t.cpu_sum.as_secs_f64() * 1e3 / t.frames as f64,
                t.cpu_max.as_secs_f64() * 1e3,
                t.frame_cpu_sum * 1e3 / t.frame_cpu_n.max(1) as f64,
                t.frame_cpu_max * 1e3,
                t.interval_sum.as_secs_f64() * 1e3 / (t.frames - 1) as f64,
                t.interval_max.as_secs_f64() * 1e3,
                self.bridge.stats.finished.is_none()
            );
            *t = Timing {
                enabled: true,
                last_report: Some(now),
                last_frame: t.last_frame,
                change: t.change,
                script_start: t.script_start,
                script_step: t.script_step,
                ..Timing::default()
            };
        }
    }

    pub(super) fn log_latency(&mut self, uploaded: usize, finished: bool) {
        let generation = self.bridge.generation();
        let stats = &self.bridge.stats;
        if let Some((g, at, first_seen, pass_seen)) = &mut self.timing.change
            && *g == generation
        {
            if self.timing.enabled && !*first_seen && uploaded > 0 && stats.first_tile.is_some() {
                *first_seen = true;
                eprintln!(
                    "penumbra-timing: gen={g} change->first_tiles_on_screen={:.1}ms",
                    at.elapsed().as_secs_f64() * 1e3
                );
            }
            // A pass's tiles are uploaded in the frame that polled its end.
            if self.timing.enabled && stats.first_pass.is_some() && *first_seen && !*pass_seen {
                *pass_seen = true;
                eprintln!(
                    "penumbra-timing: gen={g} change->full_first_pass_on_screen={:.1}ms",
                    at.elapsed().as_secs_f64() * 1e3
                );
            }
            if self.timing.enabled && stats.first_full_res_pass.is_some() && *pass_seen {
                eprintln!(
                    "penumbra-timing: gen={g} change->first_full_resolution_pass_on_screen={:.1}ms",
                    at.elapsed().as_secs_f64() * 1e3
                );
                self.timing.change = None;
            }
        }
        if finished {
            let converged = self.bridge.stats.converged();
            // Always logged: the screenshot script waits for this line.
            eprintln!(
                "penumbra: render finished gen={generation} converged={converged} | {}",
                status::StatusBar::text(&self.bridge.stats)
            );
        }
    }

    pub(super) fn run_timing_script(&mut self, ctx: &egui::Context) {
        let Some(t0) = self.timing.script_start else {
            return;
        };
        let t = t0.elapsed().as_secs_f64();
        let step = self.timing.script_step;
        let at = [3.0, 6.0, 9.0, 12.0, 15.0];
        if step as usize >= at.len() {
            return;
        }
        // Keep frames coming until the last step, also when a render has finished and the
        // window would otherwise sleep.
        ctx.request_repaint_after(Duration::from_millis(100));
        if t < at[step as usize] {
            return;
        }
        self.timing.script_step += 1;
        match step {
            0 => {
                eprintln!("penumbra-timing: script: light_samples -> 20");
                self.model.settings.light_samples = 20;
            }
            1 => {
                eprintln!("penumbra-timing: script: hexahedron albedo -> gold");
                if let Some(m) = self.model.scene.materials.first_mut() {
                    m.albedo = glam::Vec3::new(0.85, 0.62, 0.2);
                }
            }
            2 => {
                eprintln!("penumbra-timing: script: light -> point");
                self.model.settings.light = LightMode::Point;
            }
            3 => {
                eprintln!("penumbra-timing: script: light -> area");
                self.model.settings.light = LightMode::Area;
            }
            _ => ctx.send_viewport_cmd(egui::ViewportCommand::Close),
        }
    }
}
