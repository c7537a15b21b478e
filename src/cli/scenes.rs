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
    /// Write the large scenes instead (about 10^6 triangles each, models of 20-60 MB; not
    /// committed): the subdivided bunny as PLY, GLB and OBJ, and a displaced sphere.
    #[arg(long)]
    pub large: bool,
}

/// `penumbra scenes`.
pub fn scenes(a: &ScenesArgs) -> Result<()> {
    if a.out.exists() && !a.out.is_dir() {
        bail!("{}: exists and is not a folder", a.out.display());
    }
    std::fs::create_dir_all(&a.out)
        .with_context(|| format!("{}: cannot create the folder", a.out.display()))?;
    let list = if a.large {
        procedural::large()
    } else {
        procedural::generated()
    };
    for g in list {
        for (name, bytes) in &g.models {
            let path = a.out.join(name);
            image_io::write_atomically(&path, |f| std::io::Write::write_all(f, bytes))?;
            outln!("wrote {} ({} bytes)", path.display(), bytes.len());
        }
        let text = scene_to_toml(&g.scene, g.comment).map_err(|e| anyhow!("{}: {e}", g.stem))?;
        let path = a.out.join(format!("{}.toml", g.stem));
        image_io::write_atomically(&path, |f| std::io::Write::write_all(f, text.as_bytes()))?;
        // The large scenes' meshes are only in their model files (not loaded here).
        let loaded = g.scene.meshes.iter().all(|m| !m.mesh.indices.is_empty());
        if loaded {
            outln!(
                "wrote {} ({} triangles)",
                path.display(),
                g.scene.surface_count()
            );
        } else {
            outln!("wrote {} (its mesh is in the model file)", path.display());
        }
    }
    Ok(())
}
