//! The `penumbra` binary: the previewer with no arguments, subcommands for headless work.

mod cli;

use clap::Parser;
use cli::Command;

fn main() {
    let args = cli::Cli::parse();
    let result = match &args.command {
        Some(Command::Render(a)) => cli::render::render(a),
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
