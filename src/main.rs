//! The `penumbra` binary: the previewer with no arguments, subcommands for headless work.

mod cli;

use clap::Parser;

fn main() {
    let args = cli::Cli::parse();
    let result = match &args.command {
        Some(cli::Command::Render(a)) => cli::render(a),
        Some(cli::Command::Compare(a)) => cli::compare(a),
        Some(cli::Command::Bench(a)) => cli::bench(a),
        Some(cli::Command::Stress(a)) => cli::stress(a),
        Some(cli::Command::View { scene }) => open_viewer(Some(scene.clone())),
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
