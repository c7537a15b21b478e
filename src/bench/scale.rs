//! `penumbra bench --scale`: how the tracer scales with triangle count. The seed room (with
//! its light, without the hexahedron) holds a displaced, finely tessellated sphere of about N
//! triangles; per N the acceleration build time, the prepared scene's bytes per triangle,
//! closest-hit rays per second and the render times of a point-light preview and of an
//! area-light render with and without shadow skipping.

use super::FONT;
use glam::DVec3;
use penumbra_core::geometry::WatertightIntersector;
use penumbra_core::prepared::PreparedScene;
use penumbra_core::render::{
    PinholeCamera, RenderContext, RenderSettings, final_plan, run_to_film,
};
use penumbra_core::scene::procedural::{bunny_scene, displaced_sphere};
use penumbra_core::scene::{LightMode, Scene, SceneMesh, ShadingModel, TriangleMesh};
use std::sync::Arc;
use std::time::Instant;

/// The default triangle counts.
pub const DEFAULT_COUNTS: [usize; 6] = [10, 1_000, 10_000, 100_000, 300_000, 1_000_000];

/// One measured triangle count.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ScaleRow {
    /// Surface triangles of the scene (the room's 12 and the sphere's).
    pub triangles: usize,
    /// Seconds to build the prepared scene (BVH, occluder sets, unblocked analysis), area light.
    pub build_s: f64,
    /// Heap bytes of the prepared scene per triangle.
    pub bytes_per_triangle: f64,
    /// Closest-hit camera rays per second, one thread, millions.
    pub closest_mrays_s: f64,
    /// Point-light preview, 1 spp (pixel centres), seconds.
    pub point_1spp_s: f64,
    /// Area light, physical, 16 light samples, 1 spp, seconds (shadow skipping).
    pub area_s: f64,
    /// The same with `--naive`.
    pub area_naive_s: f64,
}

/// The seed room with a displaced sphere of about `n` triangles where the hexahedron stands
/// (none below 100 triangles: the room alone).
pub fn scale_scene(n: usize) -> Scene {
    let mut scene = bunny_scene();
    scene.name = format!("room + sphere, {n} triangles");
    let mut m: SceneMesh = scene.meshes.remove(0);
    if n >= 100 {
        // A UV sphere of r rings has about 4 r^2 triangles.
        let rings = ((n as f64 / 4.0).sqrt().round() as usize).max(3);
        let sphere = displaced_sphere(rings, 0.42);
        let c = DVec3::new(0.0, 0.5, -0.6);
        m.mesh = TriangleMesh {
            positions: sphere.positions.iter().map(|p| *p + c).collect(),
            indices: sphere.indices,
        };
        m.materials = vec![m.materials.first().copied().unwrap_or(0); m.mesh.indices.len()];
        scene.meshes.push(m);
    }
    scene
}

/// Measures every count of `counts` at image size `(w, h)` (640 x 480 for the figures) with
/// `threads` render threads (0: one per core).
pub fn run_scale(
    counts: &[usize],
    (w, h): (u32, u32),
    threads: usize,
    mut log: impl FnMut(&ScaleRow),
) -> Vec<ScaleRow> {
    let mut rows = Vec::new();
    for &n in counts {
        let scene = scale_scene(n);
        let mut s = RenderSettings::from_scene(&scene);
        (s.width, s.height) = (w, h);
        s.model = ShadingModel::Physical;
        s.spp = 1;
        s.light_samples = 16;
        s.noise_threshold = 0.0;
        s.pixel_center = true;
        s.light = LightMode::Area;
        let t0 = Instant::now();
        let area = Arc::new(PreparedScene::new(&scene, LightMode::Area));
        let build_s = t0.elapsed().as_secs_f64();
        let bytes_per_triangle = area.heap_bytes() as f64 / scene.surface_count() as f64;
        // Closest hits of the camera rays through the pixel centres, several times over.
        let cam = PinholeCamera::with_origin(&scene.camera, w, h, area.origin);
        let (mut rays, t1) = (0u64, Instant::now());
        let mut hits = 0u64;
        while rays < 4 * w as u64 * h as u64 || t1.elapsed().as_secs_f64() < 0.3 {
            for j in 0..h {
                for i in 0..w {
                    let r = cam.pixel_center_ray(i, j);
                    hits += area
                        .bvh
                        .closest::<WatertightIntersector>(&r, f32::INFINITY)
                        .is_some() as u64;
                }
            }
            rays += w as u64 * h as u64;
        }
        let closest_mrays_s = rays as f64 / t1.elapsed().as_secs_f64() / 1e6;
        std::hint::black_box(hits);
        let time = |settings: &RenderSettings, accel: &Arc<PreparedScene>| {
            let ctx = Arc::new(RenderContext::with_accel(&scene, settings, accel.clone()));
            let t = Instant::now();
            run_to_film(ctx, final_plan(settings), threads, |_| {});
            t.elapsed().as_secs_f64()
        };
        let area_s = time(&s, &area);
        let mut naive = s.clone();
        naive.classify_shadows = false;
        let area_naive_s = time(&naive, &area);
        drop(area);
        let point = Arc::new(PreparedScene::new(&scene, LightMode::Point));
        let mut p = s.clone();
        p.light = LightMode::Point;
        let point_1spp_s = time(&p, &point);
        let row = ScaleRow {
            triangles: scene.surface_count(),
            build_s,
            bytes_per_triangle,
            closest_mrays_s,
            point_1spp_s,
            area_s,
            area_naive_s,
        };
        log(&row);
        rows.push(row);
    }
    rows
}

/// The rows as CSV text.
pub fn scale_csv(rows: &[ScaleRow]) -> Result<String, String> {
    let mut w = ::csv::Writer::from_writer(Vec::new());
    for r in rows {
        w.serialize(r).map_err(|e| e.to_string())?;
    }
    String::from_utf8(w.into_inner().map_err(|e| e.to_string())?).map_err(|e| e.to_string())
}

/// The rows as a text table.
pub fn scale_table(rows: &[ScaleRow]) -> String {
    let mut t = String::from(
        "triangles  build s  bytes/tri  closest Mrays/s  point 1spp s  area s  area naive s\n",
    );
    for r in rows {
        t.push_str(&format!(
            "{:>9}  {:>7.3}  {:>9.0}  {:>15.2}  {:>12.3}  {:>6.3}  {:>12.3}\n",
            r.triangles,
            r.build_s,
            r.bytes_per_triangle,
            r.closest_mrays_s,
            r.point_1spp_s,
            r.area_s,
            r.area_naive_s
        ));
    }
    t
}

/// A log-log plot of the rows against triangle count: rays/s (left), build time and the
/// renders' times (right, seconds), bytes per triangle (its own panel).
pub fn scale_plot(rows: &[ScaleRow]) -> Result<Vec<u8>, String> {
    use plotters::prelude::*;
    static FONT_REGISTERED: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    let ok = *FONT_REGISTERED.get_or_init(|| {
        plotters::style::register_font("sans-serif", FontStyle::Normal, FONT).is_ok()
    });
    if !ok {
        return Err("the bundled font could not be loaded".into());
    }
    if rows.is_empty() {
        return Err("nothing to plot".into());
    }
    let (w, h) = (1200u32, 520u32);
    let mut buf = vec![255u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        let e = |x: DrawingAreaErrorKind<_>| x.to_string();
        root.fill(&WHITE).map_err(e)?;
        let panels = root.split_evenly((1, 3));
        let x0 = rows.iter().map(|r| r.triangles).min().unwrap_or(1).max(1) as f64 / 1.5;
        let x1 = rows.iter().map(|r| r.triangles).max().unwrap_or(1) as f64 * 1.5;
        type Series<'a> = (&'a str, RGBColor, Box<dyn Fn(&ScaleRow) -> f64 + 'a>);
        // A value label with about three significant digits.
        let fmt = |v: &f64| match v.abs() {
            x if x >= 100.0 => format!("{v:.0}"),
            x if x >= 1.0 => format!("{v:.1}"),
            x if x >= 0.01 => format!("{v:.2}"),
            _ => format!("{v:.3}"),
        };
        // One panel; `$y` maps the data's (low, high) to the y coordinate (log or linear).
        macro_rules! draw {
            ($area:expr, $title:expr, $ydesc:expr, $series:expr, $y:expr) => {{
                let series: Vec<Series> = $series;
                let vals: Vec<f64> = series
                    .iter()
                    .flat_map(|(_, _, f)| rows.iter().map(f))
                    .filter(|v| *v > 0.0 && v.is_finite())
                    .collect();
                let lo = vals.iter().copied().fold(f64::MAX, f64::min);
                let hi = vals.iter().copied().fold(f64::MIN, f64::max);
                let mut chart = ChartBuilder::on($area)
                    .caption($title, ("sans-serif", 18))
                    .margin(12)
                    .x_label_area_size(40)
                    .y_label_area_size(60)
                    .build_cartesian_2d((x0..x1).log_scale(), ($y)(lo, hi))
                    .map_err(e)?;
                chart
                    .configure_mesh()
                    .x_desc("triangles")
                    .y_desc($ydesc)
                    .x_label_formatter(&|v| format!("{v:.0e}"))
                    .y_label_formatter(&fmt)
                    .label_style(("sans-serif", 13))
                    .light_line_style(RGBColor(238, 238, 238))
                    .draw()
                    .map_err(e)?;
                for (name, color, f) in &series {
                    let pts: Vec<(f64, f64)> =
                        rows.iter().map(|r| (r.triangles as f64, f(r))).collect();
                    let c = *color;
                    chart
                        .draw_series(LineSeries::new(pts.clone(), c.stroke_width(2)))
                        .map_err(e)?
                        .label(*name)
                        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], c));
                    chart
                        .draw_series(pts.iter().map(|p| Circle::new(*p, 3, c.filled())))
                        .map_err(e)?;
                }
                chart
                    .configure_series_labels()
                    .position(SeriesLabelPosition::LowerRight)
                    .background_style(WHITE.mix(0.85))
                    .border_style(BLACK)
                    .label_font(("sans-serif", 13))
                    .draw()
                    .map_err(e)?;
            }};
        }
        let linear = |_lo: f64, hi: f64| 0.0..hi * 1.15;
        let log = |lo: f64, hi: f64| (lo / 1.5..hi * 1.5).log_scale();
        let blue = RGBColor(31, 119, 180);
        let red = RGBColor(214, 39, 40);
        let green = RGBColor(44, 160, 44);
        let purple = RGBColor(148, 103, 189);
        draw!(
            &panels[0],
            "closest-hit rays/s (1 thread)",
            "M rays/s",
            vec![(
                "closest hit",
                blue,
                Box::new(|r: &ScaleRow| r.closest_mrays_s),
            )],
            linear
        );
        draw!(
            &panels[1],
            "times (2 threads)",
            "seconds",
            vec![
                ("build", purple, Box::new(|r: &ScaleRow| r.build_s)),
                (
                    "point 1 spp",
                    green,
                    Box::new(|r: &ScaleRow| r.point_1spp_s),
                ),
                ("area 16 samples", blue, Box::new(|r: &ScaleRow| r.area_s)),
                ("area, naive", red, Box::new(|r: &ScaleRow| r.area_naive_s)),
            ],
            log
        );
        draw!(
            &panels[2],
            "prepared scene memory",
            "bytes per triangle",
            vec![(
                "bytes/triangle",
                blue,
                Box::new(|r: &ScaleRow| r.bytes_per_triangle),
            )],
            linear
        );
        root.present().map_err(|x| x.to_string())?;
    }
    Ok(buf)
}

/// The plot's size in pixels.
pub const SCALE_PLOT_SIZE: (u32, u32) = (1200, 520);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scale_scenes_have_about_the_asked_triangles() {
        assert_eq!(scale_scene(10).surface_count(), 12);
        for n in [1_000, 10_000] {
            let got = scale_scene(n).surface_count() as f64;
            assert!((got / n as f64 - 1.0).abs() < 0.1, "{n}: {got}");
        }
    }

    #[test]
    fn a_small_run_measures_every_column_and_writes_csv_and_plot() {
        let rows = run_scale(&[10, 200], (32, 24), 1, |_| {});
        assert_eq!(rows.len(), 2);
        for r in &rows {
            for v in [
                r.build_s,
                r.bytes_per_triangle,
                r.closest_mrays_s,
                r.point_1spp_s,
                r.area_s,
                r.area_naive_s,
            ] {
                assert!(v.is_finite() && v > 0.0, "{r:?}");
            }
        }
        let text = scale_csv(&rows).expect("csv");
        assert!(
            text.starts_with("triangles,build_s,bytes_per_triangle,"),
            "{text}"
        );
        assert_eq!(text.lines().count(), 3);
        let (w, h) = SCALE_PLOT_SIZE;
        assert_eq!(scale_plot(&rows).expect("plot").len(), (w * h * 3) as usize);
    }
}
