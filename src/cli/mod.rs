//! The command line (SPEC §5). Front end only: it parses, calls the library and reports.

pub mod bench;
pub mod compare;
pub mod named;
pub mod options;
pub mod recolor;
pub mod render;
pub mod scenes;
pub mod stress;

use clap::{Parser, Subcommand};
use std::path::PathBuf;

/// `println!` that ignores a closed stdout (`penumbra render ... | head -1` must not panic),
/// and goes to stderr once [`log_to_stderr_if_stdout`] found an output file on stdout.
macro_rules! outln {
    ($($t:tt)*) => {{
        use std::io::Write;
        if $crate::cli::LOG_TO_STDERR.load(std::sync::atomic::Ordering::Relaxed) {
            let _ = writeln!(std::io::stderr(), $($t)*);
        } else {
            let _ = writeln!(std::io::stdout(), $($t)*);
        }
    }};
}

pub(crate) use outln;

/// Whether [`outln!`] writes to stderr: an image is being written to stdout.
pub static LOG_TO_STDERR: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// Sends [`outln!`]'s report to stderr if one of `outputs` is this process's stdout
/// (`-o /dev/stdout | viewer`), so that the report does not end up inside the image.
pub fn log_to_stderr_if_stdout<'a>(outputs: impl IntoIterator<Item = Option<&'a PathBuf>>) {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        let id = |p: &std::path::Path| std::fs::metadata(p).ok().map(|m| (m.dev(), m.ino()));
        let Some(stdout) = id(std::path::Path::new("/dev/stdout")) else {
            return;
        };
        if outputs.into_iter().flatten().any(|p| id(p) == Some(stdout)) {
            LOG_TO_STDERR.store(true, std::sync::atomic::Ordering::Relaxed);
        }
    }
    #[cfg(not(unix))]
    let _ = outputs;
}

#[derive(Parser, Debug)]
#[command(
    name = "penumbra",
    version,
    about = "A triangle-only ray tracer with area-light soft shadows.\n\nWith no command, opens the previewer on the embedded seed scene."
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Option<Command>,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Render a scene to PNG (and optionally EXR) without a display.
    Render(render::RenderArgs),
    /// Re-shade a deep framebuffer (`render --deep`) with new materials, ambient or exposure,
    /// without tracing a ray.
    Recolor(recolor::RecolorArgs),
    /// Compare an image with a reference (EXR files): RMSE, relative RMSE, max and 99th-percentile
    /// relative error.
    Compare(compare::CompareArgs),
    /// Run time against error: every sampler and intersector against the exact image.
    Bench(bench::BenchArgs),
    /// Run the numerical-stability suite and print its table (exit status 1 on any failure).
    Stress(stress::StressArgs),
    /// Write the generated scenes (grid, bigtable) into a folder.
    Scenes(scenes::ScenesArgs),
    /// Open the previewer on a scene file.
    View {
        /// Scene file (TOML).
        scene: PathBuf,
    },
}
