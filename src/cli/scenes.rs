//! `penumbra scenes`: writes the scenes built in code (`penumbra_core::scene::procedural`) as
//! scene files.

use super::outln;
use anyhow::{Context, Result, anyhow, bail};
use clap::Args;
use penumbra_core::image_io;
use penumbra_core::scene::{procedural, scene_to_toml};
use std::path::PathBuf;

/// `penumbra scenes` options.
#[derive(Args, Debug)]
pub struct ScenesArgs {
    /// Output folder (created if missing); `scenes/` of the source tree holds the committed ones.
    #[arg(long, default_value = "scenes")]
    pub out: PathBuf,
}

/// `penumbra scenes`.
pub fn scenes(a: &ScenesArgs) -> Result<()> {
    if a.out.exists() && !a.out.is_dir() {
        bail!("{}: exists and is not a folder", a.out.display());
    }
    std::fs::create_dir_all(&a.out)
        .with_context(|| format!("{}: cannot create the folder", a.out.display()))?;
    for (stem, scene, comment) in procedural::generated() {
        let text = scene_to_toml(&scene, comment).map_err(|e| anyhow!("{stem}: {e}"))?;
        let path = a.out.join(format!("{stem}.toml"));
        image_io::write_atomically(&path, |f| std::io::Write::write_all(f, text.as_bytes()))?;
        outln!(
            "wrote {} ({} triangles)",
            path.display(),
            scene.triangles.len()
        );
    }
    Ok(())
}
