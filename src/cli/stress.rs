//! `penumbra stress`: the numerical-stability suite.

use super::outln;
use anyhow::{Context, Result, bail};
use clap::Args;
use std::time::Instant;

#[derive(Args, Debug)]
pub struct StressArgs {
    /// Watertightness rays per intersector; the other tests are sized from it.
    #[arg(long, default_value_t = penumbra::stress::StressConfig::FULL_RAYS)]
    pub rays: u64,
    /// Print one JSON object keyed by intersector name instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Seed of every random choice.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Worker threads (0: one per core).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
}

/// `penumbra stress`.
pub fn stress(a: &StressArgs) -> Result<()> {
    if a.rays == 0 || a.rays > 1 << 40 {
        bail!(
            "--rays must be between 1 and {}, got {}",
            1u64 << 40,
            a.rays
        );
    }
    let cfg = penumbra::stress::StressConfig {
        rays: a.rays,
        seed: a.seed,
        threads: a.threads,
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(a.threads)
        .build()
        .context("cannot start the worker threads")?;
    // Panics are caught and counted by the suite; keep their messages to one line each.
    let default_hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|info| {
        eprintln!("penumbra stress: caught panic: {info}");
    }));
    let t0 = Instant::now();
    let report = pool.install(|| penumbra::stress::run(&cfg));
    let secs = t0.elapsed().as_secs_f64();
    std::panic::set_hook(default_hook);
    if a.json {
        outln!("{}", report.to_json());
    } else {
        outln!(
            "penumbra stress: --rays {} --seed {} ({:.1} s)\n",
            a.rays,
            a.seed,
            secs
        );
        print!("{}", report.table());
    }
    let failures = report.failures();
    if failures.is_empty() {
        if !a.json {
            outln!("\nstress: PASS");
        }
        Ok(())
    } else {
        bail!("stress: FAIL: {}", failures.join("; "))
    }
}
