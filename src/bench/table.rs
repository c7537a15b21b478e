//! The bench results as a text table.

use super::BenchRow;

/// The table printed by the command.
pub fn table(rows: &[BenchRow]) -> String {
    let mut s = format!(
        "{:<11} {:<11} {:<8} {:>4} {:>6} {:>9} {:>12} {:>10} {:>10}\n",
        "sampler", "intersector", "mode", "spp", "light", "seconds", "rays", "rel_rmse", "penumbra"
    );
    for r in rows {
        s += &format!(
            "{:<11} {:<11} {:<8} {:>4} {:>6} {:>9.3} {:>12} {:>10.3e} {:>10.3e}\n",
            r.sampler.name(),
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
