//! Pass plans: which pixel samples, light samples and resolution each pass of a render
//! takes (the progressive schedule of the previewer, the final schedule of the command line).

use super::RenderSettings;
use super::tile::TILE_SIZE;
use crate::integrator::LightIntegrator;

/// One pass over the image.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PassPlan {
    /// Pixel sample indices rendered in this pass.
    pub samples: std::ops::Range<u32>,
    /// Shadow samples per light triangle in this pass.
    pub light_samples: u32,
    /// How this pass integrates area lights: the render's, except in a preview of an exact
    /// render, which samples shadow rays (a preview is thrown away and must show at once,
    /// and on a big mesh an exact pass costs many sampled ones: README, Models and large
    /// scenes).
    pub light_integrator: LightIntegrator,
    /// Whether the pass is a throw-away preview (its samples are not part of the estimate).
    pub preview: bool,
    /// Resolution divisor: 1 traces every pixel; `s > 1` traces one sample per `s` x `s` block
    /// of pixels (previews only, so a change shows over the whole image at once).
    pub scale: u32,
    /// A probe of an adaptive final render: one sample through every pixel's centre, kept by
    /// the job and not sent. The next pass decides from them which pixels are smooth: those
    /// keep their centre sample as their whole estimate (the midpoint rule, exact for an
    /// integrand linear over the pixel) and it goes to the film with that pass's tile; every
    /// other pixel's probe is dropped and it takes the sequence's samples from 0, as the plain
    /// render does.
    pub probe: bool,
}

impl PassPlan {
    /// All of `settings`' samples in one pass.
    pub fn full(settings: &RenderSettings) -> PassPlan {
        PassPlan::of(settings, 0..settings.spp)
    }

    /// Pixel samples `samples` at full resolution with `settings`' light samples.
    fn of(settings: &RenderSettings, samples: std::ops::Range<u32>) -> PassPlan {
        PassPlan {
            samples,
            light_samples: settings.light_samples,
            light_integrator: settings.light_integrator,
            preview: false,
            scale: 1,
            probe: false,
        }
    }
}

/// Passes from no samples to `spp`, each ending where `next(done)` says (at least one sample
/// on, at most `spp`).
fn passes(settings: &RenderSettings, next: impl Fn(u32) -> u32) -> Vec<PassPlan> {
    let mut out = Vec::new();
    let mut done = 0;
    while done < settings.spp {
        let end = next(done).clamp(done + 1, settings.spp);
        out.push(PassPlan::of(settings, done..end));
        done = end;
    }
    out
}

/// Resolution divisor of the first, blocky preview of [`pass_plan`].
pub const PREVIEW_SCALE: u32 = 4;

/// The progressive schedule: on an image of more than a few tiles, a blocky preview (one sample
/// per [`PREVIEW_SCALE`]-square block, at most 4 light samples: a sixteenth of a pass, so a
/// color change shows over the whole image almost at once); a full-resolution preview (1
/// sample, 4 light samples) when it is much cheaper than the first real pass (more than 8
/// light samples, or the exact integrator, whose previews sample shadow rays);
/// then the passes of [`final_plan`].
pub fn pass_plan(settings: &RenderSettings) -> Vec<PassPlan> {
    let mut out = Vec::new();
    let big = settings.width as u64 * settings.height as u64 > 4 * (TILE_SIZE as u64).pow(2);
    if big {
        out.push(PassPlan {
            samples: 0..1,
            light_samples: settings.light_samples.min(4),
            light_integrator: LightIntegrator::Sampled,
            preview: true,
            scale: PREVIEW_SCALE,
            probe: false,
        });
    }
    if settings.light_samples > 8 || settings.light_integrator == LightIntegrator::Exact {
        out.push(PassPlan {
            samples: 0..1,
            light_samples: 4,
            light_integrator: LightIntegrator::Sampled,
            preview: true,
            scale: 1,
            probe: false,
        });
    }
    out.extend(progressive_passes(settings));
    out
}

/// Passes of 1, 1, 2, 4, ... samples up to `spp`, so that every pass about doubles the samples
/// done; with adaptive supersampling one pass also ends at exactly `min_spp`, where the first
/// pixels may stop.
fn progressive_passes(settings: &RenderSettings) -> Vec<PassPlan> {
    passes(settings, |done| {
        let end = done + if done >= 2 { done } else { 1 };
        if settings.adaptive() && done < settings.min_spp && end > settings.min_spp {
            settings.min_spp
        } else {
            end
        }
    })
}

/// Adaptive passes of a final render, where nobody watches them: a probe of every pixel's
/// centre ([`PassPlan::probe`], where [`RenderSettings::probes`]; smooth pixels stop at it),
/// else every pixel's first sample (smooth pixels complete their pair in the next pass and
/// stop); then up to `min_spp` (no other pixel can stop before), then passes that grow the
/// samples by about half each, so that a pixel stops within about a third of its samples of
/// where its error crossed the threshold (doubling overshoots by up to half).
fn adaptive_passes(settings: &RenderSettings) -> Vec<PassPlan> {
    if settings.probes() {
        let mut out = vec![PassPlan {
            probe: true,
            ..PassPlan::of(settings, 0..1)
        }];
        out.extend(passes(settings, |done| {
            if done < settings.min_spp {
                settings.min_spp
            } else {
                done + (done / 2).max(1)
            }
        }));
        return out;
    }
    passes(settings, |done| {
        if done == 0 {
            1
        } else if done < settings.min_spp {
            settings.min_spp
        } else {
            done + (done / 2).max(1)
        }
    })
}

/// The passes of a final (non-interactive) render: all samples in one pass, or with adaptive
/// supersampling the progressive passes, between which converged pixels stop.
pub fn final_plan(settings: &RenderSettings) -> Vec<PassPlan> {
    if settings.adaptive() {
        adaptive_passes(settings)
    } else {
        vec![PassPlan::full(settings)]
    }
}
