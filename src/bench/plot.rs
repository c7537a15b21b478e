//! The bench plot: relative RMSE against seconds, log-log, one line per sampler.

use super::{BenchRow, csv, loglog_slope};
use penumbra_core::geometry::IntersectorKind;
use penumbra_core::scene::SamplerKind;
use std::path::Path;

/// The font of the plot's text, shipped in the crate tree (Hack, MIT/Bitstream Vera licence,
/// `assets/Hack-LICENSE.txt`) so no system font is needed.
pub const FONT: &[u8] = include_bytes!("../../assets/Hack-Regular.ttf");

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
            .y_desc(if good.iter().any(|r| r.gi != "off") {
                "relative RMSE vs reference"
            } else {
                "relative RMSE vs exact"
            })
            .label_style(("sans-serif", 15))
            .axis_desc_style(("sans-serif", 17))
            .draw()
            .map_err(e)?;
        let colors = [
            RGBColor(31, 119, 180),
            RGBColor(214, 39, 40),
            RGBColor(44, 160, 44),
            RGBColor(148, 103, 189),
            RGBColor(255, 127, 14),
            RGBColor(23, 190, 207),
        ];
        let mut samplers: Vec<SamplerKind> = Vec::new();
        for r in &good {
            if !samplers.contains(&r.sampler) {
                samplers.push(r.sampler);
            }
        }
        // One line per sampler and mode (skipping, and naive when it was measured).
        let mut series: Vec<(SamplerKind, bool, &str)> = Vec::new();
        for r in &good {
            if !series.contains(&(r.sampler, r.naive, r.gi.as_str())) {
                series.push((r.sampler, r.naive, r.gi.as_str()));
            }
        }
        for (k, &(s, naive, gi)) in series.iter().enumerate() {
            let c = colors[k % colors.len()];
            let of = |r: &&&BenchRow| r.sampler == s && r.naive == naive && r.gi == gi;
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
                    "{}{} ({}{}): slope {:.2}",
                    if gi == "off" {
                        String::new()
                    } else {
                        format!("{gi}, ")
                    },
                    s.name(),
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
        f.write_all(csv(rows).map_err(std::io::Error::other)?.as_bytes())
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
