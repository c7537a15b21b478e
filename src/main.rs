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

fn open_viewer(scene: Option<std::path::PathBuf>) -> anyhow::Result<()> {
    // The previewer window is not built yet; say so instead of pretending.
    let _ = scene;
    use clap::CommandFactory;
    cli::Cli::command().print_help()?;
    println!("\n\nThe previewer window is not available in this build; use `penumbra render`.");
    Ok(())
}
