//! `penumbra bench`: run time against error. Every sampler and intersector climbs a ladder of
//! light-sample counts; each image is compared with the exact image ([`penumbra_core::integrator::exact`]) rendered
//! with the same pixel sample positions, so only the light-sampling error is measured.
//!
//! Pixel positions are kept identical by rendering every image through the pixel centres
//! (`pixel_center`), one camera ray per pixel: the exact image is then the exact value of the very
//! same primary (and mirror) rays.

use glam::Vec3;
use penumbra_core::geometry::ShadingPoint;
use penumbra_core::geometry::{IntersectorKind, WatertightIntersector};
use penumbra_core::integrator::LightIntegrator;
use penumbra_core::integrator::RayCounts;
use penumbra_core::integrator::exact::{ExactScratch, light_mean};
use penumbra_core::metrics::{Metrics, compare_masked};
use penumbra_core::prepared::PreparedScene;
use penumbra_core::radiometry::unoccluded_irradiance;
use penumbra_core::render::{
    Film, RenderContext, RenderEvent, RenderSettings, final_plan, run_to_film, tiles,
};
use penumbra_core::scene::{SamplerKind, Scene};
use std::path::Path;
use std::sync::Arc;
use std::time::Instant;

/// The font of the plot's text, shipped in the crate tree (Hack, MIT/Bitstream Vera licence,
/// `assets/Hack-LICENSE.txt`) so no system font is needed.
pub const FONT: &[u8] = include_bytes!("../assets/Hack-Regular.ttf");

/// One measured image.
#[derive(Clone, Debug, PartialEq)]
pub struct BenchRow {
    /// Scene name.
    pub scene: String,
    /// `classic` or `physical`.
    pub model: String,
    /// Light sampler.
    pub sampler: SamplerKind,
    /// Ray/triangle intersector.
    pub intersector: IntersectorKind,
    /// Samples per pixel.
    pub spp: u32,
    /// Shadow samples per light triangle.
    pub light_samples: u32,
    /// Render wall time, the median of up to [`REPEATS`] renders for a short rung (the
    /// acceleration structure is built once, outside the timing).
    pub seconds: f64,
    /// Rays traced.
    pub rays: u64,
    /// Relative RMSE of the whole image against exact.
    pub rel_rmse: f64,
    /// Relative RMSE over the penumbra pixels (NaN when the image has none).
    pub penumbra_rel_rmse: f64,
    /// Rendered without skipping (every shadow ray through the BVH; `--naive`).
    pub naive: bool,
}

/// What the bench does.
#[derive(Clone, Debug)]
pub struct BenchConfig {
    /// Samplers to measure.
    pub samplers: Vec<SamplerKind>,
    /// Intersectors to measure.
    pub intersectors: Vec<IntersectorKind>,
    /// `(spp, light_samples)` rungs, cheapest first.
    pub ladder: Vec<(u32, u32)>,
    /// Wall-time budget of the sampled renders, in seconds, shared evenly by the lines; a line
    /// stops climbing once it has used its share (after at least two rungs, for a slope).
    pub budget: f64,
    /// Worker threads (0: one per core).
    pub threads: usize,
    /// Also measure every line without skipping (naive), for the naive-vs-skipping report.
    pub naive_too: bool,
}

impl BenchConfig {
    /// All samplers and intersectors, light samples 1, 2, 4, ... 256 at 1 spp.
    pub fn default_ladder() -> Vec<(u32, u32)> {
        (0..=8).map(|k| (1, 1u32 << k)).collect()
    }
}

/// Progress of a bench run.
#[derive(Clone, Debug)]
pub enum BenchEvent {
    /// A render starts: a label and its number of tiles.
    Start(String, u64),
    /// One tile done.
    Tile,
    /// A render finished.
    Done(BenchRow),
}

/// Result of a bench run.
#[derive(Clone, Debug)]
pub struct BenchResult {
    /// Wall time of the exact image.
    pub exact_seconds: f64,
    /// Pixels in the penumbra mask.
    pub penumbra_pixels: usize,
    /// The measured rows.
    pub rows: Vec<BenchRow>,
    /// The exact image (linear RGB, row-major from the top).
    pub exact: Vec<Vec3>,
}

/// Renders `settings` with a prepared acceleration structure; returns the film, rays, seconds.
pub fn render_timed(
    scene: &Scene,
    settings: &RenderSettings,
    accel: &Arc<PreparedScene>,
    threads: usize,
    progress: &mut dyn FnMut(BenchEvent),
) -> (Film, RayCounts, f64) {
    let t0 = Instant::now();
    let ctx = Arc::new(RenderContext::with_accel(scene, settings, accel.clone()));
    let (film, rays) = run_to_film(ctx, final_plan(settings), threads, |ev| {
        if let RenderEvent::Tile(_) = ev {
            progress(BenchEvent::Tile);
        }
    });
    (film, rays, t0.elapsed().as_secs_f64())
}

/// The pixels whose camera ray (through the pixel centre) hits a surface point in penumbra:
/// between 2 % and 98 % of the area lights' unoccluded irradiance reaches it.
pub fn penumbra_mask(scene: &Scene, settings: &RenderSettings, accel: &PreparedScene) -> Vec<bool> {
    let cam = penumbra_core::camera::Camera::new(&scene.camera, settings.width, settings.height);
    let mut scratch = ExactScratch::default();
    let mut out = Vec::with_capacity((settings.width * settings.height) as usize);
    for j in 0..settings.height {
        for i in 0..settings.width {
            let ray = cam.pixel_center_ray(i, j);
            let mut pen = false;
            if let Some(hit) = accel
                .bvh
                .closest::<WatertightIntersector>(&ray, f32::INFINITY)
                && matches!(
                    accel.prims[hit.prim as usize],
                    penumbra_core::prepared::Prim::Surface(_)
                )
            {
                let tri = accel.bvh.triangle(hit.prim);
                let sp = ShadingPoint::on(tri, hit.tri.b1, hit.tri.b2, ray.d);
                let (mut e, mut open) = (0.0, 0.0);
                for lt in &accel.lights.area_tris {
                    let m = light_mean(
                        accel,
                        &accel.area_occluders[lt.light as usize],
                        &sp,
                        hit.prim,
                        &lt.tri,
                        penumbra_core::scene::ShadingModel::Physical,
                        &mut scratch,
                    );
                    e += m * lt.area as f64;
                    open += unoccluded_irradiance(sp.p, sp.n, &lt.tri);
                }
                pen = open > 0.0 && e > 0.02 * open && e < 0.98 * open;
            }
            out.push(pen);
        }
    }
    out
}

/// Runs the bench on `scene` with `base` settings (size, model, light; `pixel_center` is forced).
pub fn run(
    scene: &Scene,
    base: &RenderSettings,
    cfg: &BenchConfig,
    progress: &mut dyn FnMut(BenchEvent),
) -> BenchResult {
    let mut base = base.clone();
    base.pixel_center = true;
    let accel = Arc::new(PreparedScene::new(scene, base.light));
    let ntiles = tiles(base.width, base.height).len() as u64;
    let mut exact_s = base.clone();
    exact_s.light_integrator = LightIntegrator::Exact;
    exact_s.spp = 1;
    progress(BenchEvent::Start("exact".into(), ntiles));
    let (film, _, exact_seconds) = render_timed(scene, &exact_s, &accel, cfg.threads, progress);
    let exact = film.mean();
    let mask = penumbra_mask(scene, &base, &accel);
    let penumbra_pixels = mask.iter().filter(|m| **m).count();
    let model = format!("{:?}", base.model).to_lowercase();
    let lines = (cfg.samplers.len() * cfg.intersectors.len()).max(1);
    let share = cfg.budget / lines as f64;
    let mut rows = Vec::new();
    let modes: &[bool] = if cfg.naive_too {
        &[false, true]
    } else {
        &[false]
    };
    for &sampler in &cfg.samplers {
        for &intersector in &cfg.intersectors {
            for &naive in modes {
                let mut used = 0.0;
                for (k, &(spp, ls)) in cfg.ladder.iter().enumerate() {
                    if k >= 2 && used >= share {
                        break;
                    }
                    let mut s = base.clone();
                    s.light_integrator = LightIntegrator::Sampled;
                    s.sampler = sampler;
                    s.intersector = intersector;
                    s.spp = spp;
                    s.light_samples = ls;
                    s.classify_shadows = !naive;
                    progress(BenchEvent::Start(
                        format!(
                            "{} {}{} spp={spp} light={ls}",
                            sampler_name(sampler),
                            intersector.name(),
                            if naive { " naive" } else { "" }
                        ),
                        ntiles,
                    ));
                    let (film, rays, first) =
                        render_timed(scene, &s, &accel, cfg.threads, progress);
                    // A short render's time is at the mercy of the machine's noise (±20 % on a
                    // shared VM): repeat it (the image is deterministic) and keep the median.
                    let mut times = vec![first];
                    while times.len() < REPEATS && times.iter().sum::<f64>() < REPEAT_WINDOW {
                        let quiet = &mut |_: BenchEvent| {};
                        times.push(render_timed(scene, &s, &accel, cfg.threads, quiet).2);
                    }
                    let seconds = median(&mut times);
                    used += seconds;
                    let img = film.mean();
                    let all = metric(&img, &exact, None).map_or(f64::NAN, |m| m.rel_rmse);
                    let pen = if penumbra_pixels > 0 {
                        metric(&img, &exact, Some(&mask)).map_or(f64::NAN, |m| m.rel_rmse)
                    } else {
                        f64::NAN
                    };
                    let row = BenchRow {
                        scene: scene.name.clone(),
                        model: model.clone(),
                        sampler,
                        intersector,
                        spp,
                        light_samples: ls,
                        seconds,
                        rays: rays.total(),
                        rel_rmse: all,
                        penumbra_rel_rmse: pen,
                        naive,
                    };
                    progress(BenchEvent::Done(row.clone()));
                    rows.push(row);
                }
            }
        }
    }
    BenchResult {
        exact_seconds,
        penumbra_pixels,
        rows,
        exact,
    }
}

/// Most renders of one rung (see [`REPEAT_WINDOW`]).
pub const REPEATS: usize = 5;
/// A rung is rendered again while its renders so far took less than this many seconds in all.
pub const REPEAT_WINDOW: f64 = 1.0;

/// The median of `v` (the mean of the middle two for an even count); NaN when empty.
pub fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let m = v.len() / 2;
    if v.len() % 2 == 1 {
        v[m]
    } else {
        0.5 * (v[m - 1] + v[m])
    }
}

fn metric(img: &[Vec3], exact: &[Vec3], mask: Option<&[bool]>) -> Option<Metrics> {
    compare_masked(img, exact, mask).ok()
}

/// Lower-case name of a sampler.
pub fn sampler_name(s: SamplerKind) -> &'static str {
    match s {
        SamplerKind::Halton => "halton",
        SamplerKind::Random => "random",
        SamplerKind::Stratified => "stratified",
        SamplerKind::Sobol => "sobol",
    }
}

/// Least-squares slope of `log y` against `log x` over the finite, positive pairs (NaN with
/// fewer than two).
pub fn loglog_slope(points: &[(f64, f64)]) -> f64 {
    let p: Vec<(f64, f64)> = points
        .iter()
        .filter(|(x, y)| *x > 0.0 && *y > 0.0 && x.is_finite() && y.is_finite())
        .map(|(x, y)| (x.ln(), y.ln()))
        .collect();
    if p.len() < 2 {
        return f64::NAN;
    }
    let n = p.len() as f64;
    let (mx, my) = (
        p.iter().map(|q| q.0).sum::<f64>() / n,
        p.iter().map(|q| q.1).sum::<f64>() / n,
    );
    let sxy: f64 = p.iter().map(|q| (q.0 - mx) * (q.1 - my)).sum();
    let sxx: f64 = p.iter().map(|q| (q.0 - mx).powi(2)).sum();
    if sxx == 0.0 { f64::NAN } else { sxy / sxx }
}

/// Rows of one line: a sampler with one intersector, with skipping.
fn line(rows: &[BenchRow], s: SamplerKind, i: IntersectorKind) -> Vec<&BenchRow> {
    rows.iter()
        .filter(|r| r.sampler == s && r.intersector == i && !r.naive)
        .collect()
}

/// Where a line (sampler, intersector, naive or not) first reaches `target` relative RMSE:
/// `(seconds, rays)` interpolated log-log between the two rungs around it. `None` when no rung
/// reaches it; the first rung's figures when it already does (an upper bound).
pub fn time_to(
    rows: &[BenchRow],
    target: f64,
    s: SamplerKind,
    i: IntersectorKind,
    naive: bool,
) -> Option<(f64, f64)> {
    let l: Vec<&BenchRow> = rows
        .iter()
        .filter(|r| r.sampler == s && r.intersector == i && r.naive == naive)
        .collect();
    let k = l.iter().position(|r| r.rel_rmse <= target)?;
    if k == 0 {
        return Some((l[0].seconds, l[0].rays as f64));
    }
    let (a, b) = (l[k - 1], l[k]);
    // Error falls as a power of the cost between two rungs: interpolate in log-log.
    let f = (target.ln() - a.rel_rmse.ln()) / (b.rel_rmse.ln() - a.rel_rmse.ln());
    let lerp = |x: f64, y: f64| (x.ln() + f * (y.ln() - x.ln())).exp();
    Some((
        lerp(a.seconds, b.seconds),
        lerp(a.rays as f64, b.rays as f64),
    ))
}

/// Fitted slopes of one line: (rel_rmse vs seconds, rel_rmse vs samples, penumbra vs samples).
pub fn slopes(rows: &[BenchRow], s: SamplerKind, i: IntersectorKind) -> (f64, f64, f64) {
    let l = line(rows, s, i);
    let n = |r: &BenchRow| (r.spp as f64) * (r.light_samples as f64);
    (
        loglog_slope(
            &l.iter()
                .map(|r| (r.seconds, r.rel_rmse))
                .collect::<Vec<_>>(),
        ),
        loglog_slope(&l.iter().map(|r| (n(r), r.rel_rmse)).collect::<Vec<_>>()),
        loglog_slope(
            &l.iter()
                .map(|r| (n(r), r.penumbra_rel_rmse))
                .collect::<Vec<_>>(),
        ),
    )
}

/// The CSV text (header `scene,model,sampler,intersector,spp,light_samples,seconds,rays,rel_rmse`
/// plus the penumbra column).
pub fn csv(rows: &[BenchRow]) -> String {
    let mut s = String::from(
        "scene,model,sampler,intersector,spp,light_samples,seconds,rays,rel_rmse,penumbra_rel_rmse,mode\n",
    );
    for r in rows {
        // Scene names are free text: quote them the CSV way.
        let name = format!("\"{}\"", r.scene.replace('"', "\"\""));
        s += &format!(
            "{name},{},{},{},{},{},{:.6},{},{:.6e},{:.6e},{}\n",
            r.model,
            sampler_name(r.sampler),
            r.intersector.name(),
            r.spp,
            r.light_samples,
            r.seconds,
            r.rays,
            r.rel_rmse,
            r.penumbra_rel_rmse,
            if r.naive { "naive" } else { "skipping" }
        );
    }
    s
}

/// Parses a CSV written by [`csv`] back into rows (to redraw a plot).
pub fn parse_csv(text: &str) -> Result<Vec<BenchRow>, String> {
    let mut rows = Vec::new();
    for (k, line) in text.lines().enumerate().skip(1) {
        if line.trim().is_empty() {
            continue;
        }
        let err = |what: &str| format!("line {}: {what}", k + 1);
        // The scene name is the only quoted field and comes first.
        let (scene, rest) = if let Some(r) = line.strip_prefix('"') {
            let end = r
                .rfind("\",")
                .ok_or_else(|| err("unterminated scene name"))?;
            (r[..end].replace("\"\"", "\""), &r[end + 2..])
        } else {
            let (a, b) = line.split_once(',').ok_or_else(|| err("too few fields"))?;
            (a.to_string(), b)
        };
        let f: Vec<&str> = rest.split(',').collect();
        if f.len() < 8 {
            return Err(err("too few fields"));
        }
        let num = |i: usize| -> Result<f64, String> {
            f[i].trim()
                .parse::<f64>()
                .map_err(|_| err(&format!("bad number {:?}", f[i])))
        };
        let sampler = match f[1] {
            "halton" => SamplerKind::Halton,
            "random" => SamplerKind::Random,
            "stratified" => SamplerKind::Stratified,
            "sobol" => SamplerKind::Sobol,
            x => return Err(err(&format!("unknown sampler {x:?}"))),
        };
        let intersector = *IntersectorKind::ALL
            .into_iter()
            .find(|i| i.name() == f[2])
            .ok_or_else(|| err(&format!("unknown intersector {:?}", f[2])))?;
        rows.push(BenchRow {
            scene,
            model: f[0].to_string(),
            sampler,
            intersector,
            spp: num(3)? as u32,
            light_samples: num(4)? as u32,
            seconds: num(5)?,
            rays: num(6)? as u64,
            rel_rmse: num(7)?,
            penumbra_rel_rmse: if f.len() > 8 { num(8)? } else { f64::NAN },
            naive: f.get(9).is_some_and(|m| m.trim() == "naive"),
        });
    }
    Ok(rows)
}

/// The table printed by the command.
pub fn table(rows: &[BenchRow]) -> String {
    let mut s = format!(
        "{:<11} {:<11} {:<8} {:>4} {:>6} {:>9} {:>12} {:>10} {:>10}\n",
        "sampler", "intersector", "mode", "spp", "light", "seconds", "rays", "rel_rmse", "penumbra"
    );
    for r in rows {
        s += &format!(
            "{:<11} {:<11} {:<8} {:>4} {:>6} {:>9.3} {:>12} {:>10.3e} {:>10.3e}\n",
            sampler_name(r.sampler),
            r.intersector.name(),
            if r.naive { "naive" } else { "skipping" },
            r.spp,
            r.light_samples,
            r.seconds,
            r.rays,
            r.rel_rmse,
            r.penumbra_rel_rmse
        );
    }
    s
}

/// Plot size in pixels.
pub const PLOT_SIZE: (u32, u32) = (960, 640);

/// Draws the log–log plot of relative RMSE against seconds into an RGB buffer: one line per
/// sampler (the watertight intersector, or the first measured), its fitted slope in the legend;
/// the other intersector's points as hollow circles of the same color.
pub fn plot(rows: &[BenchRow], title: &str) -> Result<Vec<u8>, String> {
    use plotters::prelude::*;
    static FONT_REGISTERED: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    let ok = *FONT_REGISTERED.get_or_init(|| {
        plotters::style::register_font("sans-serif", FontStyle::Normal, FONT).is_ok()
    });
    if !ok {
        return Err("the bundled font could not be loaded".into());
    }
    let good: Vec<&BenchRow> = rows
        .iter()
        .filter(|r| r.seconds > 0.0 && r.rel_rmse > 0.0 && r.rel_rmse.is_finite())
        .collect();
    if good.is_empty() {
        return Err("nothing to plot: no row with a positive time and error".into());
    }
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for r in &good {
        x0 = x0.min(r.seconds);
        x1 = x1.max(r.seconds);
        y0 = y0.min(r.rel_rmse);
        y1 = y1.max(r.rel_rmse);
    }
    let (x0, x1, y0, y1) = (x0 / 1.3, x1 * 1.3, y0 / 1.3, y1 * 1.3);
    let (w, h) = PLOT_SIZE;
    let mut buf = vec![255u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        let e = |x: DrawingAreaErrorKind<_>| x.to_string();
        root.fill(&WHITE).map_err(e)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 22))
            .margin(16)
            .x_label_area_size(48)
            .y_label_area_size(72)
            .build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())
            .map_err(e)?;
        // Log axes label every 1..9 x 10^k; keep 1, 2 and 5 so the labels do not collide.
        let nice = |v: &f64| {
            let m = v / 10f64.powf(v.log10().floor());
            if [1.0, 2.0, 5.0].iter().any(|k| (m - k).abs() < 1e-6) {
                format!("{v}")
            } else {
                String::new()
            }
        };
        chart
            .configure_mesh()
            .x_label_formatter(&nice)
            .y_label_formatter(&nice)
            .light_line_style(RGBColor(238, 238, 238))
            .x_desc("render time (s)")
            .y_desc("relative RMSE vs exact")
            .label_style(("sans-serif", 15))
            .axis_desc_style(("sans-serif", 17))
            .draw()
            .map_err(e)?;
        let colors = [
            RGBColor(31, 119, 180),
            RGBColor(214, 39, 40),
            RGBColor(44, 160, 44),
            RGBColor(148, 103, 189),
        ];
        let mut samplers: Vec<SamplerKind> = Vec::new();
        for r in &good {
            if !samplers.contains(&r.sampler) {
                samplers.push(r.sampler);
            }
        }
        // One line per sampler and mode (skipping, and naive when it was measured).
        let mut series: Vec<(SamplerKind, bool)> = Vec::new();
        for r in &good {
            if !series.contains(&(r.sampler, r.naive)) {
                series.push((r.sampler, r.naive));
            }
        }
        for (k, &(s, naive)) in series.iter().enumerate() {
            let c = colors[k % colors.len()];
            let of = |r: &&&BenchRow| r.sampler == s && r.naive == naive;
            let main = if good
                .iter()
                .any(|r| of(&r) && r.intersector == IntersectorKind::Watertight)
            {
                IntersectorKind::Watertight
            } else {
                good.iter()
                    .find(|r| of(r))
                    .map_or(IntersectorKind::Watertight, |r| r.intersector)
            };
            let pts: Vec<(f64, f64)> = good
                .iter()
                .filter(|r| of(r) && r.intersector == main)
                .map(|r| (r.seconds, r.rel_rmse))
                .collect();
            let slope = loglog_slope(&pts);
            chart
                .draw_series(LineSeries::new(pts.clone(), c.stroke_width(2)))
                .map_err(e)?
                .label(format!(
                    "{} ({}{}): slope {:.2}",
                    sampler_name(s),
                    main.name(),
                    if naive { ", naive" } else { "" },
                    slope
                ))
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 24, y)], c.stroke_width(2))
                });
            chart
                .draw_series(pts.iter().map(|p| Circle::new(*p, 4, c.filled())))
                .map_err(e)?;
            let other: Vec<(f64, f64)> = good
                .iter()
                .filter(|r| of(r) && r.intersector != main)
                .map(|r| (r.seconds, r.rel_rmse))
                .collect();
            if !other.is_empty() {
                chart
                    .draw_series(other.iter().map(|p| Circle::new(*p, 6, c.stroke_width(1))))
                    .map_err(e)?;
            }
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .label_font(("sans-serif", 16))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(e)?;
        root.present().map_err(e)?;
    }
    Ok(buf)
}

/// Writes the CSV and the plot PNG into `dir` (atomically).
pub fn write_outputs(dir: &Path, rows: &[BenchRow], title: &str) -> Result<(), String> {
    let csv_path = dir.join("bench.csv");
    penumbra_core::image_io::write_atomically(&csv_path, |f| {
        use std::io::Write;
        f.write_all(csv(rows).as_bytes())
    })
    .map_err(|e| e.to_string())?;
    let rgb = plot(rows, title)?;
    let (w, h) = PLOT_SIZE;
    let png =
        penumbra_core::image_io::encode_png(w, h, &rgb, &[("Software", "penumbra bench".into())])?;
    penumbra_core::image_io::write_atomically(&dir.join("bench.png"), |f| {
        use std::io::Write;
        f.write_all(&png)
    })
    .map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slope_of_a_power_law_is_its_exponent() {
        let pts: Vec<(f64, f64)> = (1..10)
            .map(|i| (i as f64, 3.0 * (i as f64).powf(-0.75)))
            .collect();
        assert!((loglog_slope(&pts) + 0.75).abs() < 1e-12);
        assert!(loglog_slope(&pts[..1]).is_nan());
    }

    #[test]
    fn a_small_bench_writes_a_csv_and_a_plot() {
        let scene = penumbra_core::scene::seed_scene();
        let mut s = RenderSettings::from_scene(&scene);
        s.width = 40;
        s.height = 30;
        s.model = penumbra_core::scene::ShadingModel::Physical;
        let cfg = BenchConfig {
            samplers: vec![SamplerKind::Halton, SamplerKind::Random],
            intersectors: IntersectorKind::ALL.to_vec(),
            ladder: vec![(1, 1), (1, 4), (1, 16)],
            budget: 60.0,
            threads: 2,
            naive_too: false,
        };
        let mut tiles = 0;
        let res = run(&scene, &s, &cfg, &mut |e| {
            if matches!(e, BenchEvent::Tile) {
                tiles += 1
            }
        });
        assert_eq!(res.rows.len(), 12);
        assert!(tiles > 12);
        // More samples, less error.
        for l in res.rows.chunks(3) {
            assert!(l[2].rel_rmse < l[0].rel_rmse, "{l:?}");
        }
        let dir = tempfile::tempdir().expect("temp dir");
        write_outputs(dir.path(), &res.rows, "test").expect("outputs");
        let text = std::fs::read_to_string(dir.path().join("bench.csv")).expect("csv");
        assert!(text.starts_with(
            "scene,model,sampler,intersector,spp,light_samples,seconds,rays,rel_rmse"
        ));
        assert_eq!(text.lines().count(), 13);
        assert_eq!(
            parse_csv(&text).expect("parses"),
            res.rows
                .iter()
                .map(|r| BenchRow {
                    // The CSV's own rounding: `round()` differs from the formatter's on ties
                    // (a median of two timings can end in exactly half a microsecond).
                    seconds: format!("{:.6}", r.seconds).parse().expect("number"),
                    rel_rmse: format!("{:.6e}", r.rel_rmse).parse().expect("number"),
                    penumbra_rel_rmse: format!("{:.6e}", r.penumbra_rel_rmse)
                        .parse()
                        .expect("number"),
                    ..r.clone()
                })
                .collect::<Vec<_>>()
        );
        let png = std::fs::read(dir.path().join("bench.png")).expect("png");
        assert_eq!(&png[1..4], b"PNG");
    }

    fn row(seconds: f64, rays: u64, rel_rmse: f64, naive: bool) -> BenchRow {
        BenchRow {
            scene: "t".into(),
            model: "physical".into(),
            sampler: SamplerKind::Halton,
            intersector: IntersectorKind::Watertight,
            spp: 1,
            light_samples: 1,
            seconds,
            rays,
            rel_rmse,
            penumbra_rel_rmse: f64::NAN,
            naive,
        }
    }

    #[test]
    fn median_of_odd_even_and_unsorted_counts() {
        assert_eq!(median(&mut [3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&mut [4.0, 1.0, 3.0, 2.0]), 2.5);
        assert_eq!(median(&mut [7.0]), 7.0);
        assert!(median(&mut []).is_nan());
    }

    #[test]
    fn time_to_a_target_interpolates_a_power_law() {
        // e = 0.04 t^-1.5 (and rays = 1000 t): 1 % at t = 4^(2/3).
        let rows = vec![
            row(1.0, 1000, 0.04, false),
            row(4.0, 4000, 0.04 * 4f64.powf(-1.5), false),
            row(1.0, 1000, 0.5, true),
        ];
        let (t, n) = time_to(
            &rows,
            0.01,
            SamplerKind::Halton,
            IntersectorKind::Watertight,
            false,
        )
        .expect("reached");
        assert!((t - 4f64.powf(2.0 / 3.0)).abs() < 1e-9, "{t}");
        assert!((n - 1000.0 * 4f64.powf(2.0 / 3.0)).abs() < 1e-6, "{n}");
        // The naive line never gets there; the first rung already beats a loose target.
        assert_eq!(
            time_to(
                &rows,
                0.01,
                SamplerKind::Halton,
                IntersectorKind::Watertight,
                true
            ),
            None
        );
        assert_eq!(
            time_to(
                &rows,
                0.1,
                SamplerKind::Halton,
                IntersectorKind::Watertight,
                false
            ),
            Some((1.0, 1000.0))
        );
    }

    #[test]
    fn skipping_spends_fewer_rays_for_no_more_error_than_naive() {
        let scene = penumbra_core::scene::seed_scene();
        let mut s = RenderSettings::from_scene(&scene);
        s.width = 40;
        s.height = 30;
        s.model = penumbra_core::scene::ShadingModel::Physical;
        let cfg = BenchConfig {
            samplers: vec![SamplerKind::Halton],
            intersectors: vec![IntersectorKind::Watertight],
            ladder: vec![(1, 2), (1, 8), (1, 32)],
            budget: 60.0,
            threads: 2,
            naive_too: true,
        };
        let res = run(&scene, &s, &cfg, &mut |_| {});
        assert_eq!(res.rows.len(), 6);
        let (skip, naive) = res.rows.split_at(3);
        for (a, b) in skip.iter().zip(naive) {
            assert!(!a.naive && b.naive);
            assert_eq!(a.light_samples, b.light_samples);
            assert!(
                a.rays < b.rays,
                "skipping {} rays vs naive {}",
                a.rays,
                b.rays
            );
            // Lit points are exact when skipping, so the error can only shrink (within noise).
            assert!(a.rel_rmse <= 1.1 * b.rel_rmse, "{a:?} vs {b:?}");
        }
        let csv_rows = parse_csv(&csv(&res.rows)).expect("parses");
        assert_eq!(csv_rows.iter().filter(|r| r.naive).count(), 3);
    }
}
