//! Exporting the image (PNG, EXR) and saving a color scheme into a copy of the scene file.

use super::PenumbraApp;
use super::files::{self, Purpose};
use penumbra_core::image_io;
use penumbra_core::scene;
use std::io::Write;
use std::path::{Path, PathBuf};

impl PenumbraApp {
    pub(super) fn default_name(&self, ext: &str) -> PathBuf {
        let stem = files::file_stem_safe(&self.model.scene.name);
        let dir = self
            .model
            .path
            .as_ref()
            .and_then(|p| p.parent())
            .filter(|d| !d.as_os_str().is_empty())
            .map(Path::to_path_buf)
            .or_else(|| std::env::current_dir().ok())
            .unwrap_or_default();
        dir.join(format!("{stem}-{}.{ext}", files::timestamp()))
    }

    pub(super) fn scheme_copy_name(&self, scheme: &str) -> PathBuf {
        let s = files::file_stem_safe(scheme);
        match &self.model.path {
            Some(p) => {
                let stem = p
                    .file_stem()
                    .map_or("scene".into(), |s| s.to_string_lossy());
                p.with_file_name(format!("{stem}-{s}.toml"))
            }
            None => std::env::current_dir()
                .unwrap_or_default()
                .join(format!("seed-{s}.toml")),
        }
    }

    /// Starts asking for a PNG path (what Ctrl+S does).
    pub fn request_export_png(&mut self) {
        let p = self.default_name("png");
        self.files.request(Purpose::ExportPng, p);
    }

    /// Writes the image on screen as an 8-bit sRGB PNG with the settings in text chunks.
    pub fn export_png(&self, path: &Path) -> Result<(), image_io::WriteError> {
        let (w, h) = self.bridge.size();
        let text = [
            (
                "Software",
                format!("penumbra {}", env!("CARGO_PKG_VERSION")),
            ),
            ("penumbra:scene", self.scene_key()),
            (
                "penumbra:settings",
                format!(
                    "{} exposure={} tone={} spp_done={}{}",
                    self.model.settings.describe(),
                    self.model.exposure,
                    self.model.tone.name(),
                    self.bridge.stats.spp_done,
                    if self.bridge.stats.converged() {
                        ""
                    } else {
                        " not-converged"
                    }
                ),
            ),
        ];
        image_io::write_png_toned(
            path,
            w,
            h,
            self.bridge.display(),
            self.model.exposure,
            self.model.tone,
            &text,
        )
    }

    /// Writes the linear image on screen as EXR.
    pub fn export_exr(&self, path: &Path) -> Result<(), image_io::WriteError> {
        let (w, h) = self.bridge.size();
        image_io::write_exr(path, w, h, self.bridge.display())
    }

    /// Writes a copy of the scene with the current colors added as scheme `name`.
    pub fn save_scheme(&mut self, name: &str, path: &Path) -> Result<(), String> {
        let scheme = self.model.scene.current_scheme(name);
        let mut copy = self.model.original.clone();
        copy.schemes.retain(|s| s.name != name);
        copy.schemes.push(scheme.clone());
        self.save_copy(path, copy)?;
        // Offer the new scheme at once.
        for s in [&mut self.model.scene, &mut self.model.original] {
            s.schemes.retain(|s| s.name != name);
            s.schemes.push(scheme.clone());
        }
        Ok(())
    }

    /// Writes `copy` (the loaded scene with the user's schemes or views added) to `path`,
    /// never over the scene file it came from.
    pub fn save_copy(&self, path: &Path, copy: scene::Scene) -> Result<(), String> {
        if let Some(orig) = &self.model.path {
            let same = match (orig.canonicalize(), path.canonicalize()) {
                (Ok(a), Ok(b)) => a == b,
                _ => orig == path,
            };
            if same {
                return Err(format!(
                    "{}: will not overwrite the original scene file; choose another name",
                    path.display()
                ));
            }
        }
        // Model files are named relative to the new file's folder (or absolutely).
        let dir = match path.parent() {
            Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
            _ => PathBuf::from("."),
        };
        let text = scene::scene_to_toml_in(
            &copy,
            "Written by the penumbra previewer (save scheme).",
            &dir,
        )?;
        image_io::write_atomically(path, |f| f.write_all(text.as_bytes()))
            .map_err(|e| e.to_string())
    }
}
