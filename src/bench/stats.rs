//! Statistics of bench results: medians, fitted log-log slopes, time to reach an error.

use super::BenchRow;
use penumbra_core::geometry::IntersectorKind;
use penumbra_core::scene::SamplerKind;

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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bench::tests::row;

    #[test]
    fn slope_of_a_power_law_is_its_exponent() {
        let pts: Vec<(f64, f64)> = (1..10)
            .map(|i| (i as f64, 3.0 * (i as f64).powf(-0.75)))
            .collect();
        assert!((loglog_slope(&pts) + 0.75).abs() < 1e-12);
        assert!(loglog_slope(&pts[..1]).is_nan());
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
}
