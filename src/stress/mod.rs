//! `penumbra stress`: the numerical-stability suite. It measures, for each intersector, how
//! often rays leak through closed meshes, how often spawned rays hit the surface they leave
//! (acne) or miss a wall at 1e-4 x scene scale, whether grazing, degenerate and non-finite rays
//! ever produce NaN or panic, whether light samples stay on extreme triangles at huge sequence
//! indices, whether whole images survive scaling and translation, and whether the framebuffer
//! drops non-finite samples. See the README's "Numerical robustness" section.
//!
//! Everything is deterministic for a given [`StressConfig`] (every chunk of work has its own
//! seeded random stream), whatever the thread count.

mod images;
mod meshes;
mod rays;
mod samplers;

use meshes::{Placed, meshes, placements};
use penumbra_core::geometry::{
    Intersector, IntersectorKind, ProjectedIntersector, WatertightIntersector,
};
use penumbra_core::sampling::hash;
use rayon::prelude::*;
pub use rays::AcneCase;
use serde::Serialize;
use std::collections::BTreeMap;

/// A count of failures out of a number of trials.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct Tally {
    /// Failures.
    pub count: u64,
    /// Trials (rays or samples).
    pub of: u64,
}

impl Tally {
    /// Adds another tally.
    pub fn add(&mut self, o: &Tally) {
        self.count += o.count;
        self.of += o.of;
    }
    /// `count / of` (0 for no trials).
    pub fn rate(&self) -> f64 {
        if self.of == 0 {
            0.0
        } else {
            self.count as f64 / self.of as f64
        }
    }
}

/// Sizes of a stress run.
#[derive(Clone, Debug)]
pub struct StressConfig {
    /// Watertightness rays per intersector (the other tests are sized from it).
    pub rays: u64,
    /// Seed of every random choice.
    pub seed: u64,
    /// Threads for the image renders (0: one per core).
    pub threads: usize,
}

impl StressConfig {
    /// The documented full size: 10^7 watertightness rays per intersector.
    pub const FULL_RAYS: u64 = 10_000_000;
    fn acne_samples(&self) -> u64 {
        (self.rays / 4).max(1000)
    }
    fn near_samples(&self) -> u64 {
        (self.rays / 10).max(1000)
    }
    fn degenerate_rays(&self) -> u64 {
        (self.rays / 10).max(1000)
    }
    fn light_samples(&self) -> u64 {
        (self.rays / 10).max(1000)
    }
    fn image_width(&self) -> u32 {
        if self.rays >= 1_000_000 { 160 } else { 64 }
    }
}

impl Default for StressConfig {
    fn default() -> Self {
        StressConfig {
            rays: Self::FULL_RAYS,
            seed: 0,
            threads: 0,
        }
    }
}

/// The figures measured for one intersector. Every count comes with the number of rays or
/// samples it is out of.
#[derive(Clone, Debug, Default, Serialize)]
pub struct Figures {
    /// Watertightness rays (from inside closed meshes, aimed at shared edges and vertices) that
    /// escaped.
    pub leaks: u64,
    /// Watertightness rays traced.
    pub leak_rays: u64,
    /// Leaks by mesh.
    pub leaks_by_mesh: BTreeMap<String, Tally>,
    /// Leaks by placement (scale, translation, camera).
    pub leaks_by_placement: BTreeMap<String, Tally>,
    /// The same aims (a sixteenth as many) through the shared-origin fan that penumbra shadow
    /// rays use with this intersector (watertight only): segments that escaped.
    pub fan_leaks: u64,
    /// Fan segments traced.
    pub fan_segments: u64,
    /// False self-hits of spawned reflection and shadow rays.
    pub acne: u64,
    /// Spawned rays checked for self-hits.
    pub acne_rays: u64,
    /// Shadow segments to a point on another triangle not traced (and not in `acne_rays`):
    /// they run within the error band of an end's plane, so the integrator counts the sample
    /// as below the horizon.
    pub acne_grazing: u64,
    /// Rays toward a parallel surface at 1e-4 x scale that missed it (camera near the geometry,
    /// as when rendering).
    pub missed_near_hits: u64,
    /// Rays toward a near parallel surface, camera near the geometry.
    pub near_hit_rays: u64,
    /// The same with the camera left at the world origin while the geometry is 10^6 away:
    /// informational, since `f32` cannot resolve 1e-4 x scale there (see the README).
    pub missed_near_hits_far: u64,
    /// Rays toward a near parallel surface, camera far away.
    pub near_hit_rays_far: u64,
    /// Grazing, degenerate and non-finite rays whose hit (or spawned origin) held NaN or inf.
    pub nan: u64,
    /// Hits with `t` outside (0, t_max] or barycentrics outside [0, 1].
    pub bad_hits: u64,
    /// Grazing, degenerate and non-finite rays traced.
    pub degenerate_rays: u64,
    /// Panics caught anywhere in the suite.
    pub panics: u64,
    /// Light samples off their triangle.
    pub samples_off_triangle: u64,
    /// Light samples checked.
    pub light_samples: u64,
    /// Largest relative RMSE of a transformed seed-scene render against the original.
    pub image_max_rel_rmse: f64,
    /// Relative RMSE by model and transformation.
    pub image_rel_rmse: BTreeMap<String, f64>,
    /// Framebuffer guard: pixel samples rendered with injected NaN/inf.
    pub guard_samples: u64,
    /// Framebuffer guard: non-finite samples counted and dropped.
    pub nonfinite_dropped: u64,
    /// Framebuffer guard: pixels whose mean is non-finite (must be 0).
    pub nonfinite_averaged: u64,
    /// Framebuffer guard: samples neither accumulated nor counted, plus poisoned pixels that kept
    /// a sample (must be 0).
    pub guard_errors: u64,
}

/// A whole stress run: figures by intersector name (`seed`, `watertight`).
#[derive(Clone, Debug, Serialize)]
pub struct StressReport {
    /// Figures keyed by intersector name.
    #[serde(flatten)]
    pub by_intersector: BTreeMap<String, Figures>,
}

/// The largest image relative RMSE accepted.
pub const IMAGE_TOLERANCE: f64 = 1e-3;

fn chunked(total: u64, chunk: u64) -> impl Iterator<Item = (u64, u64)> {
    (0..total.div_ceil(chunk)).map(move |i| (i, chunk.min(total - i * chunk)))
}

/// Every mesh at every placement whose `f32` coordinates resolve it.
fn place_all(meshes: &[meshes::Mesh]) -> Vec<Placed<'_>> {
    let places = placements();
    meshes
        .iter()
        .flat_map(|m| {
            places
                .iter()
                .filter(|p| m.resolved_at(p))
                .map(move |p| Placed::new(m, p.clone()))
        })
        .collect()
}

const CHUNK: u64 = 1 << 14;

/// The watertightness test on every placed mesh, by placement index.
fn leak_stage<I: Intersector>(
    cfg: &StressConfig,
    placed: &[Placed],
) -> Vec<(usize, rays::LeakCounts)> {
    let per = cfg.rays.div_ceil(placed.len() as u64);
    let jobs: Vec<(usize, u64, u64)> = (0..placed.len())
        .flat_map(|i| chunked(per, CHUNK).map(move |(c, n)| (i, c, n)))
        .collect();
    jobs.par_iter()
        .map(|&(i, c, n)| {
            let s = hash(&[cfg.seed, 1, i as u64, c]);
            (i, rays::leaks::<I>(&placed[i], n, s))
        })
        .collect()
}

/// The rays of the watertightness test that leaked (the first of each chunk), with their
/// mesh and placement label, exactly as a run with `cfg` traces them: to reproduce a leak.
pub fn find_leaks<I: Intersector>(
    cfg: &StressConfig,
) -> Vec<(String, String, penumbra_core::geometry::Ray)> {
    let meshes = meshes(cfg.seed);
    let placed = place_all(&meshes);
    leak_stage::<I>(cfg, &placed)
        .into_iter()
        .filter_map(|(i, c)| {
            let pm = &placed[i];
            c.first_leak
                .map(|r| (pm.mesh.name.to_string(), pm.place.label(), r))
        })
        .collect()
}

/// The self-intersection test on every placed mesh, by chunk.
fn acne_stage<I: Intersector>(
    cfg: &StressConfig,
    placed: &[Placed],
) -> Vec<(usize, rays::AcneCounts)> {
    let per = cfg.acne_samples().div_ceil(placed.len() as u64);
    let jobs: Vec<(usize, u64, u64)> = (0..placed.len())
        .flat_map(|i| chunked(per, CHUNK).map(move |(c, n)| (i, c, n)))
        .collect();
    jobs.par_iter()
        .map(|&(i, c, n)| {
            let s = hash(&[cfg.seed, 2, i as u64, c]);
            (i, rays::acne::<I>(&placed[i], n, s))
        })
        .collect()
}

/// The thin-wall test on every placed mesh, by chunk.
fn near_stage<I: Intersector>(
    cfg: &StressConfig,
    placed: &[Placed],
) -> Vec<(usize, rays::AcneCounts)> {
    let per = cfg.near_samples().div_ceil(placed.len() as u64);
    let jobs: Vec<(usize, u64, u64)> = (0..placed.len())
        .flat_map(|i| chunked(per, CHUNK).map(move |(c, n)| (i, c, n)))
        .collect();
    jobs.par_iter()
        .map(|&(i, c, n)| {
            let s = hash(&[cfg.seed, 3, i as u64, c]);
            (i, rays::near_hits::<I>(&placed[i], n, s))
        })
        .collect()
}

/// Acne found by a run with `cfg` (self-intersection and thin-wall tests): per chunk with acne,
/// the mesh, the placement label, the count by kind and the first case.
pub fn find_acne<I: Intersector>(cfg: &StressConfig) -> Vec<(String, String, [u64; 4], AcneCase)> {
    let meshes = meshes(cfg.seed);
    let placed = place_all(&meshes);
    let mut out = Vec::new();
    for (i, c) in acne_stage::<I>(cfg, &placed)
        .into_iter()
        .chain(near_stage::<I>(cfg, &placed))
    {
        if let Some(a) = c.first_acne {
            let pm = &placed[i];
            out.push((pm.mesh.name.to_string(), pm.place.label(), c.by_kind, a));
        }
    }
    out
}

fn run_rays<I: Intersector>(cfg: &StressConfig, f: &mut Figures) {
    let meshes = meshes(cfg.seed);
    let placed = place_all(&meshes);

    // Watertightness.
    let leak = leak_stage::<I>(cfg, &placed);
    for (i, c) in &leak {
        let pm = &placed[*i];
        f.leaks += c.leaks.count;
        f.leak_rays += c.leaks.of;
        f.nan += c.nan;
        f.panics += c.panics;
        f.leaks_by_mesh
            .entry(pm.mesh.name.to_string())
            .or_default()
            .add(&c.leaks);
        f.leaks_by_placement
            .entry(pm.place.label())
            .or_default()
            .add(&c.leaks);
    }

    if I::WATERTIGHT {
        let origins = (cfg.rays / 16 / rays::FAN_AIMS).div_ceil(placed.len() as u64);
        let jobs: Vec<(usize, u64, u64)> = (0..placed.len())
            .flat_map(|i| chunked(origins, 64).map(move |(c, n)| (i, c, n)))
            .collect();
        let t = rays::guarded(&mut f.panics, || {
            jobs.par_iter()
                .map(|&(i, c, n)| rays::fan_leaks(&placed[i], n, hash(&[cfg.seed, 7, i as u64, c])))
                .reduce(Tally::default, |mut a, b| {
                    a.add(&b);
                    a
                })
        })
        .unwrap_or_default();
        f.fan_leaks += t.count;
        f.fan_segments += t.of;
    }

    // Self-intersection on the meshes, and thin walls.
    for (_, c) in acne_stage::<I>(cfg, &placed) {
        f.acne_grazing += c.grazing;
        f.acne += c.acne.count;
        f.acne_rays += c.acne.of;
        f.nan += c.nan;
        f.panics += c.panics;
    }
    for (i, c) in &near_stage::<I>(cfg, &placed) {
        f.acne += c.acne.count;
        f.acne_rays += c.acne.of;
        f.nan += c.nan;
        f.panics += c.panics;
        if placed[*i].place.near {
            f.missed_near_hits += c.missed.count;
            f.near_hit_rays += c.missed.of;
        } else {
            f.missed_near_hits_far += c.missed.count;
            f.near_hit_rays_far += c.missed.of;
        }
    }

    // Grazing and degenerate rays.
    let tris = rays::degenerate_triangles(hash(&[cfg.seed, 4]));
    let bvh = penumbra_core::bvh::Bvh::new(tris.clone());
    let deg = chunked(cfg.degenerate_rays(), CHUNK)
        .collect::<Vec<_>>()
        .par_iter()
        .map(|&(c, n)| rays::degenerate::<I>(&tris, &bvh, n, hash(&[cfg.seed, 5, c])))
        .reduce(rays::DegenerateCounts::default, |mut a, b| {
            a.nan.add(&b.nan);
            a.bad_hits += b.bad_hits;
            a.panics += b.panics;
            a
        });
    f.nan += deg.nan.count;
    f.degenerate_rays += deg.nan.of;
    f.bad_hits += deg.bad_hits;
    f.panics += deg.panics;
}

/// Runs the whole suite.
pub fn run(cfg: &StressConfig) -> StressReport {
    // Samplers do not depend on the intersector: measured once, reported under both.
    let mut sampler_panics = 0;
    let samples = rays::guarded(&mut sampler_panics, || {
        chunked(cfg.light_samples(), 1 << 14)
            .collect::<Vec<_>>()
            .par_iter()
            .map(|&(c, n)| samplers::samples_off_triangle(n, hash(&[cfg.seed, 6, c])))
            .reduce(Tally::default, |mut a, b| {
                a.add(&b);
                a
            })
    })
    .unwrap_or_default();

    let mut by_intersector = BTreeMap::new();
    for &kind in IntersectorKind::ALL {
        let mut f = Figures {
            samples_off_triangle: samples.count,
            light_samples: samples.of,
            panics: sampler_panics,
            ..Default::default()
        };
        let mut panics = 0;
        match kind {
            IntersectorKind::Projected => rays::guarded(&mut panics, || {
                run_rays::<ProjectedIntersector>(cfg, &mut f)
            }),
            IntersectorKind::Watertight => rays::guarded(&mut panics, || {
                run_rays::<WatertightIntersector>(cfg, &mut f)
            }),
        };
        let w = cfg.image_width();
        if let Some(rmse) = rays::guarded(&mut panics, || {
            images::scale_invariance(kind, w, cfg.threads)
        }) {
            f.image_max_rel_rmse = rmse.iter().map(|x| x.1).fold(0.0, f64::max);
            f.image_rel_rmse = rmse.into_iter().collect();
        } else {
            f.image_max_rel_rmse = f64::INFINITY;
        }
        if let Some(g) = rays::guarded(&mut panics, || {
            images::framebuffer_guard(kind, w, cfg.threads)
        }) {
            f.guard_samples = g.samples;
            f.nonfinite_dropped = g.dropped;
            f.nonfinite_averaged = g.averaged;
            f.guard_errors = g.lost + g.missed + (g.dropped == 0) as u64;
        }
        f.panics += panics;
        by_intersector.insert(kind.name().to_string(), f);
    }
    StressReport { by_intersector }
}

fn frac(count: u64, of: u64) -> String {
    if of == 0 {
        "-".into()
    } else if count == 0 {
        format!("0 / {of}")
    } else {
        format!("{count} / {of} ({:.2e})", count as f64 / of as f64)
    }
}

impl StressReport {
    /// Why the run fails, if it does: any leak (its own or the fan's), acne or missed near hit
    /// (camera near the geometry) of the watertight intersector (the default); for either
    /// intersector any NaN, bad hit, panic, sample off its triangle, image above
    /// [`IMAGE_TOLERANCE`], or framebuffer-guard error. The projected intersector's leaks, acne and missed near hits, and the
    /// far-camera near-hit misses, are reported, not failed.
    pub fn failures(&self) -> Vec<String> {
        let mut out = Vec::new();
        for (name, f) in &self.by_intersector {
            let mut fail = |what: &str, n: u64| {
                if n > 0 {
                    out.push(format!("{name}: {what} = {n}"));
                }
            };
            if name == WatertightIntersector::NAME {
                fail("leaks", f.leaks);
                fail("fan_leaks", f.fan_leaks);
                fail("acne", f.acne);
                fail("missed_near_hits", f.missed_near_hits);
            }
            fail("nan", f.nan);
            fail("bad_hits", f.bad_hits);
            fail("panics", f.panics);
            fail("samples_off_triangle", f.samples_off_triangle);
            fail("nonfinite_averaged", f.nonfinite_averaged);
            fail("guard_errors", f.guard_errors);
            if f.image_max_rel_rmse.is_nan() || f.image_max_rel_rmse > IMAGE_TOLERANCE {
                out.push(format!(
                    "{name}: image relative RMSE {:.3e} > {IMAGE_TOLERANCE:e}",
                    f.image_max_rel_rmse
                ));
            }
        }
        out
    }

    /// The report as one JSON object keyed by intersector name.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("the report serializes")
    }

    /// The human-readable table: one column per intersector, and a last column saying what
    /// each row is to the verdict (fails the run, fails only for the watertight intersector,
    /// information, or faults injected on purpose); a figure that cannot fail the run for its
    /// intersector carries "(info)".
    pub fn table(&self) -> String {
        use Role::*;
        let names: Vec<&String> = self.by_intersector.keys().collect();
        let figs: Vec<&Figures> = self.by_intersector.values().collect();
        let watertight: Vec<bool> = names
            .iter()
            .map(|n| n.as_str() == WatertightIntersector::NAME)
            .collect();
        let mut rows: Vec<(String, Vec<String>, Role)> = Vec::new();
        let mut row = |label: &str, role: Role, f: &dyn Fn(&Figures) -> String| {
            let cells = figs
                .iter()
                .zip(&watertight)
                .map(|(x, &wt)| {
                    let c = f(x);
                    if role == WatertightGate && !wt {
                        format!("{c} (info)")
                    } else {
                        c
                    }
                })
                .collect();
            rows.push((label.to_string(), cells, role));
        };
        row("leaks (watertightness)", WatertightGate, &|f| {
            frac(f.leaks, f.leak_rays)
        });
        if let Some(first) = figs.first() {
            for m in first.leaks_by_mesh.keys() {
                let m2 = m.clone();
                row(&format!("  {m}"), WatertightGate, &move |f| {
                    let t = f.leaks_by_mesh.get(&m2).copied().unwrap_or_default();
                    frac(t.count, t.of)
                });
            }
            for p in first.leaks_by_placement.keys() {
                let p2 = p.clone();
                row(&format!("  {p}"), WatertightGate, &move |f| {
                    let t = f.leaks_by_placement.get(&p2).copied().unwrap_or_default();
                    frac(t.count, t.of)
                });
            }
        }
        row("fan leaks (penumbra shadow rays)", WatertightGate, &|f| {
            frac(f.fan_leaks, f.fan_segments)
        });
        row("acne (false self-hits)", WatertightGate, &|f| {
            frac(f.acne, f.acne_rays)
        });
        row("  grazing, not traced", Info, &|f| {
            f.acne_grazing.to_string()
        });
        row("missed_near_hits", WatertightGate, &|f| {
            frac(f.missed_near_hits, f.near_hit_rays)
        });
        row("  camera far", Info, &|f| {
            frac(f.missed_near_hits_far, f.near_hit_rays_far)
        });
        row("nan (degenerate rays)", Gate, &|f| {
            frac(f.nan, f.degenerate_rays)
        });
        row("bad_hits", Gate, &|f| frac(f.bad_hits, f.degenerate_rays));
        row("panics", Gate, &|f| f.panics.to_string());
        row("samples_off_triangle", Gate, &|f| {
            frac(f.samples_off_triangle, f.light_samples)
        });
        row("image rel. RMSE (max)", Gate, &|f| {
            format!("{:.2e}", f.image_max_rel_rmse)
        });
        if let Some(first) = figs.first() {
            for k in first.image_rel_rmse.keys() {
                let k2 = k.clone();
                row(&format!("  {k}"), Info, &move |f| {
                    format!(
                        "{:.2e}",
                        f.image_rel_rmse.get(&k2).copied().unwrap_or(f64::NAN)
                    )
                });
            }
        }
        row("non-finite samples dropped", Injected, &|f| {
            format!("{} / {}", f.nonfinite_dropped, f.guard_samples)
        });
        row("non-finite pixels averaged", Gate, &|f| {
            f.nonfinite_averaged.to_string()
        });
        row("guard errors", Gate, &|f| f.guard_errors.to_string());

        let w0 = rows.iter().map(|r| r.0.len()).max().unwrap_or(0).max(4);
        let mut widths: Vec<usize> = names.iter().map(|n| n.len()).collect();
        for (_, cells, _) in &rows {
            for (w, c) in widths.iter_mut().zip(cells) {
                *w = (*w).max(c.len());
            }
        }
        let mut s = format!("{:w0$}", "test");
        for (n, w) in names.iter().zip(&widths) {
            s += &format!("  {n:>w$}");
        }
        s += "  counts as\n";
        for (label, cells, role) in &rows {
            s += &format!("{label:w0$}");
            for (c, w) in cells.iter().zip(&widths) {
                s += &format!("  {c:>w$}");
            }
            s += &format!("  {}\n", role.describe());
        }
        s += &format!(
            "\ncounts as: \"fails the run\": a nonzero figure (image RMSE: above {IMAGE_TOLERANCE:e}) \
             fails it, for every intersector; \"fails for watertight\": for the default \
             intersector, and marked (info) for the others; \"injected on purpose\": the suite \
             feeds NaN and infinite samples, and the figure is the guard dropping them.\n"
        );
        s
    }
}

/// What a row of the stress table is to the verdict.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Role {
    /// Any nonzero figure fails the run, for every intersector.
    Gate,
    /// Fails the run for the watertight intersector (the default); reported for the others.
    WatertightGate,
    /// Information only.
    Info,
    /// Faults injected on purpose: the figure shows the guard catching them.
    Injected,
}

impl Role {
    fn describe(self) -> &'static str {
        match self {
            Role::Gate => "fails the run",
            Role::WatertightGate => "fails for watertight",
            Role::Info => "info",
            Role::Injected => "injected on purpose",
        }
    }
}

#[cfg(test)]
mod tests;
