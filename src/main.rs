//! The `penumbra` binary: the previewer with no arguments, subcommands for headless work.

mod cli;

use clap::Parser;
use cli::Command;

/// glibc's malloc raises its mmap threshold each time a large block is freed (up to 32 MB), so
/// a big scene's loading and build temporaries would afterwards be carved from the heap and
/// stay resident after they are freed: a fixed threshold keeps every large buffer an mmap of
/// its own, returned when dropped.
#[cfg(all(target_os = "linux", target_env = "gnu"))]
fn tune_allocator() {
    // SAFETY: mallopt only sets an allocator parameter; called first thing in main, before any
    // other thread exists.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, 256 << 10);
    }
}

#[cfg(not(all(target_os = "linux", target_env = "gnu")))]
fn tune_allocator() {}

fn main() {
    tune_allocator();
    let args = cli::Cli::parse();
    let result = match &args.command {
        Some(Command::Render(a)) => cli::render::render(a),
        Some(Command::Recolor(a)) => cli::recolor::recolor(a),
        Some(Command::Compare(a)) => cli::compare::compare(a),
        Some(Command::Bench(a)) => cli::bench::bench(a),
        Some(Command::Stress(a)) => cli::stress::stress(a),
        Some(Command::Scenes(a)) => cli::scenes::scenes(a),
        Some(Command::View { scene }) => open_viewer(Some(scene.clone())),
        None => open_viewer(None),
    };
    if let Err(e) = result {
        eprintln!("penumbra: error: {e:#}");
        std::process::exit(1);
    }
}

#[cfg(feature = "gui")]
fn open_viewer(scene: Option<std::path::PathBuf>) -> anyhow::Result<()> {
    penumbra::app::run(scene)
}

#[cfg(not(feature = "gui"))]
fn open_viewer(scene: Option<std::path::PathBuf>) -> anyhow::Result<()> {
    // Built without the `gui` feature: say so instead of pretending.
    let _ = scene;
    use clap::CommandFactory;
    cli::Cli::command().print_help()?;
    println!(
        "\n\nThis build has no previewer window (feature `gui` is off); use `penumbra render`."
    );
    Ok(())
}
