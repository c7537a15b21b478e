//! File dialogs for Open, Export PNG, Save EXR and Save scheme: the system dialog (rfd) on a
//! background thread so the UI keeps running, or, where no dialog can be shown (no portal and no
//! zenity, as on a bare X server), an in-window path field. Saving over an existing file asks
//! first.

use crossbeam_channel::{Receiver, bounded};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// What a chosen path is for.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Purpose {
    /// Open a scene file.
    Open,
    /// Export the image as PNG.
    ExportPng,
    /// Save the linear image as EXR.
    ExportExr,
    /// Write a copy of the scene with this scheme added.
    SaveScheme(String),
    /// Write a copy of the scene with the camera bookmarks.
    SaveViews,
    /// Render the final image into this file (PNG, or EXR by its name).
    RenderFinal,
}

impl Purpose {
    /// Whether it writes the image (PNG or EXR).
    pub fn is_export(&self) -> bool {
        matches!(self, Purpose::ExportPng | Purpose::ExportExr)
    }

    fn saves(&self) -> bool {
        !matches!(self, Purpose::Open)
    }

    fn title(&self) -> &'static str {
        match self {
            Purpose::Open => "Open scene or model",
            Purpose::ExportPng => "Export PNG",
            Purpose::ExportExr => "Save EXR",
            Purpose::SaveScheme(_) => "Save scheme into a copy of the scene",
            Purpose::SaveViews => "Save the camera views into a copy of the scene",
            Purpose::RenderFinal => "Render final image",
        }
    }

    fn filter(&self) -> (&'static str, &'static [&'static str]) {
        match self {
            Purpose::Open => ("Scene or model", &["toml", "obj", "gltf", "glb", "ply"]),
            Purpose::SaveScheme(_) | Purpose::SaveViews => ("Scene", &["toml"]),
            Purpose::ExportPng => ("PNG image", &["png"]),
            Purpose::ExportExr => ("OpenEXR image", &["exr"]),
            Purpose::RenderFinal => ("PNG or OpenEXR image", &["png", "exr"]),
        }
    }
}

/// How paths are asked for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DialogMode {
    /// The system dialog when one seems available, else the path field.
    Auto,
    /// Always the in-window path field (tests, bare X servers).
    PathField,
}

struct Prompt {
    purpose: Purpose,
    text: String,
    /// The folder listed below the path field, and its entries (or why it cannot be read).
    listing: Option<(PathBuf, Result<Vec<Entry>, String>)>,
}

/// An entry of the in-window file browser.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Entry {
    /// The file or folder name.
    pub name: String,
    /// A folder (listed first, opened by a click).
    pub is_dir: bool,
}

/// Most entries the browser lists of one folder.
const MAX_ENTRIES: usize = 2000;

/// The folder the browser shows for the path typed: the path itself if it is a folder, else
/// its parent if that exists, else the working folder.
pub fn browse_dir(text: &str) -> PathBuf {
    let p = expand(text.trim());
    if p.is_dir() {
        return p;
    }
    match p.parent() {
        Some(d) if d.as_os_str().is_empty() => PathBuf::from("."),
        Some(d) if d.is_dir() => d.to_path_buf(),
        _ => std::env::current_dir().unwrap_or_else(|_| PathBuf::from(".")),
    }
}

/// The folders and the files with one of `exts` (any case) in `dir`, folders first, each
/// group by name; hidden entries (a leading dot) left out; at most [`MAX_ENTRIES`].
pub fn list_dir(dir: &Path, exts: &[&str]) -> Result<Vec<Entry>, String> {
    let rd = std::fs::read_dir(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let mut out: Vec<Entry> = rd
        .filter_map(Result::ok)
        .filter_map(|e| {
            let name = e.file_name().to_string_lossy().to_string();
            if name.starts_with('.') {
                return None;
            }
            let is_dir = e.path().is_dir();
            let wanted = is_dir
                || Path::new(&name)
                    .extension()
                    .is_some_and(|x| exts.iter().any(|w| x.eq_ignore_ascii_case(w)));
            wanted.then_some(Entry { name, is_dir })
        })
        .collect();
    out.sort_by(|a, b| b.is_dir.cmp(&a.is_dir).then_with(|| a.name.cmp(&b.name)));
    out.truncate(MAX_ENTRIES);
    Ok(out)
}

/// A proposed path whose folder exists: `default`, or its file name in the working folder
/// when its folder is gone.
fn existing_default(default: PathBuf) -> PathBuf {
    let dir_ok = default.is_dir()
        || default
            .parent()
            .is_some_and(|d| d.as_os_str().is_empty() || d.is_dir());
    if dir_ok {
        return default;
    }
    let cwd = std::env::current_dir().unwrap_or_else(|_| PathBuf::from("."));
    match default.file_name() {
        Some(n) if default.extension().is_some() => cwd.join(n),
        _ => cwd,
    }
}

/// Pending file requests and their small windows.
pub struct Files {
    /// How to ask for paths.
    pub mode: DialogMode,
    prompt: Option<Prompt>,
    confirm: Option<(Purpose, PathBuf)>,
    pending: Option<(Purpose, PathBuf, Instant, Receiver<Option<PathBuf>>)>,
    /// Scene and model files opened lately (newest first), offered by the path prompt.
    pub recent: Vec<PathBuf>,
}

/// Whether a system file dialog can probably be shown: rfd needs the desktop portal (over the
/// session D-Bus) or zenity.
fn system_dialog_available() -> bool {
    if std::env::var_os("PENUMBRA_NO_DIALOG").is_some() {
        return false;
    }
    let zenity = std::env::var_os("PATH")
        .is_some_and(|p| std::env::split_paths(&p).any(|d| d.join("zenity").is_file()));
    zenity || std::env::var_os("DBUS_SESSION_BUS_ADDRESS").is_some()
}

impl Default for Files {
    fn default() -> Self {
        Files {
            mode: if system_dialog_available() {
                DialogMode::Auto
            } else {
                DialogMode::PathField
            },
            prompt: None,
            confirm: None,
            pending: None,
            recent: Vec::new(),
        }
    }
}

impl Files {
    /// Whether a dialog or prompt is open.
    pub fn busy(&self) -> bool {
        self.prompt.is_some() || self.confirm.is_some() || self.pending.is_some()
    }

    /// Asks for a path for `purpose`, proposing `default`.
    pub fn request(&mut self, purpose: Purpose, default: PathBuf) {
        if self.busy() {
            return;
        }
        match self.mode {
            DialogMode::PathField => {
                self.prompt = Some(Prompt {
                    purpose,
                    text: existing_default(default).display().to_string(),
                    listing: None,
                })
            }
            DialogMode::Auto => {
                let (tx, rx) = bounded(1);
                let (p, d) = (purpose.clone(), default.clone());
                let spawned = std::thread::Builder::new()
                    .name("penumbra-file-dialog".into())
                    .spawn(move || {
                        let (fname, ext) = p.filter();
                        let mut dlg = rfd::FileDialog::new()
                            .set_title(p.title())
                            .add_filter(fname, ext);
                        if let Some(dir) = d.parent().filter(|d| d.is_dir()) {
                            dlg = dlg.set_directory(dir);
                        }
                        let res = if p.saves() {
                            if let Some(n) = d.file_name() {
                                dlg = dlg.set_file_name(n.to_string_lossy());
                            }
                            dlg.save_file()
                        } else {
                            dlg.pick_file()
                        };
                        let _ = tx.send(res);
                    });
                match spawned {
                    Ok(_) => self.pending = Some((purpose, default, Instant::now(), rx)),
                    Err(_) => {
                        self.mode = DialogMode::PathField;
                        self.request(purpose, default);
                    }
                }
            }
        }
    }

    /// Shows prompts; returns a path the user chose (and confirmed) for its purpose.
    pub fn ui(&mut self, ctx: &egui::Context) -> Option<(Purpose, PathBuf)> {
        let mut chosen = None;
        if let Some((purpose, default, t0, rx)) = &self.pending {
            match rx.try_recv() {
                Ok(Some(p)) => chosen = Some((purpose.clone(), p)),
                Ok(None) | Err(crossbeam_channel::TryRecvError::Disconnected) => {
                    // A dialog that "returns" at once never appeared (no portal, no zenity):
                    // fall back to the path field from now on.
                    if t0.elapsed() < Duration::from_millis(400) {
                        self.mode = DialogMode::PathField;
                        self.prompt = Some(Prompt {
                            purpose: purpose.clone(),
                            text: existing_default(default.clone()).display().to_string(),
                            listing: None,
                        });
                    }
                }
                Err(crossbeam_channel::TryRecvError::Empty) => {
                    ctx.request_repaint_after(Duration::from_millis(50));
                    return None;
                }
            }
            self.pending = None;
        }
        if let Some(prompt) = &mut self.prompt {
            let mut close = false;
            egui::Window::new(prompt.purpose.title())
                .collapsible(false)
                .resizable(false)
                .show(ctx, |ui| {
                    let label = ui.label("Path:");
                    let r = ui
                        .add(
                            egui::TextEdit::singleline(&mut prompt.text)
                                .desired_width(380.0)
                                .id_salt("file_path_field"),
                        )
                        .labelled_by(label.id);
                    let enter = r.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter));
                    if let Some(p) = browser_ui(ui, prompt, &self.recent) {
                        chosen = Some((prompt.purpose.clone(), p));
                        close = true;
                    }
                    ui.horizontal(|ui| {
                        let label = if prompt.purpose.saves() {
                            "Save"
                        } else {
                            "Open"
                        };
                        if ui.button(label).clicked() || enter {
                            let t = prompt.text.trim();
                            if !t.is_empty() {
                                chosen = Some((prompt.purpose.clone(), expand(t)));
                                close = true;
                            }
                        }
                        if ui.button("Cancel").on_hover_text("Escape").clicked() {
                            close = true;
                        }
                    });
                });
            if ctx.input(|i| i.key_pressed(egui::Key::Escape)) {
                close = true;
                chosen = None;
            }
            if close {
                self.prompt = None;
            }
        }
        if let Some((purpose, path)) = chosen.take() {
            if purpose.saves() && path.exists() {
                self.confirm = Some((purpose, path));
            } else {
                return Some((purpose, path));
            }
        }
        if let Some((purpose, path)) = &self.confirm {
            let mut answer = None;
            egui::Window::new("Replace file?")
                .collapsible(false)
                .resizable(false)
                .show(ctx, |ui| {
                    ui.label(format!("{} already exists. Replace it?", path.display()));
                    ui.horizontal(|ui| {
                        if ui.button("Replace").clicked() {
                            answer = Some(true);
                        }
                        if ui.button("Cancel").on_hover_text("Escape").clicked() {
                            answer = Some(false);
                        }
                    });
                });
            if ctx.input(|i| i.key_pressed(egui::Key::Escape)) {
                answer = Some(false);
            }
            match answer {
                Some(true) => {
                    let out = (purpose.clone(), path.clone());
                    self.confirm = None;
                    return Some(out);
                }
                Some(false) => self.confirm = None,
                None => {}
            }
        }
        None
    }
}

impl Files {
    /// Remembers `path` as the newest recent file (at most eight kept).
    pub fn remember(&mut self, path: &Path) {
        let p = path.canonicalize().unwrap_or_else(|_| path.to_path_buf());
        self.recent.retain(|r| *r != p);
        self.recent.insert(0, p);
        self.recent.truncate(8);
    }
}

/// The in-window file browser under the path field: recent files (for Open), the folder of the
/// typed path with an Up button, its folders and matching files. A click on a folder goes in,
/// on a file puts it in the field; a double click on a file chooses it (returned).
fn browser_ui(ui: &mut egui::Ui, prompt: &mut Prompt, recent: &[PathBuf]) -> Option<PathBuf> {
    let mut chosen = None;
    if !prompt.purpose.saves() && !recent.is_empty() {
        ui.horizontal_wrapped(|ui| {
            ui.label("Recent:");
            for r in recent {
                let name = r
                    .file_name()
                    .map_or("".into(), |n| n.to_string_lossy().to_string());
                if ui
                    .button(name)
                    .on_hover_text(r.display().to_string())
                    .clicked()
                {
                    chosen = Some(r.clone());
                }
            }
        });
    }
    let dir = browse_dir(&prompt.text);
    if prompt.listing.as_ref().is_none_or(|(d, _)| *d != dir) {
        let (_, exts) = prompt.purpose.filter();
        prompt.listing = Some((dir.clone(), list_dir(&dir, exts)));
    }
    let file_name = Path::new(prompt.text.trim())
        .file_name()
        .filter(|_| prompt.purpose.saves() && !Path::new(prompt.text.trim()).is_dir())
        .map(|n| n.to_os_string());
    let mut go = None;
    ui.horizontal(|ui| {
        ui.label(format!("Folder: {}", dir.display()));
        if let Some(up) = dir
            .canonicalize()
            .ok()
            .and_then(|d| d.parent().map(Path::to_path_buf))
            && ui
                .small_button("Up")
                .on_hover_text("The parent folder")
                .clicked()
        {
            go = Some(up);
        }
    });
    if let Some((_, entries)) = &prompt.listing {
        egui::ScrollArea::vertical()
            .id_salt("file_browser")
            .max_height(200.0)
            .show(ui, |ui| match entries {
                Err(e) => {
                    ui.colored_label(egui::Color32::from_rgb(255, 110, 100), e);
                }
                Ok(list) if list.is_empty() => {
                    ui.weak("no folders or matching files here");
                }
                Ok(list) => {
                    for e in list {
                        let label = if e.is_dir {
                            format!("{}/", e.name)
                        } else {
                            e.name.clone()
                        };
                        let r = ui.add(egui::Label::new(label).sense(egui::Sense::click()));
                        let path = dir.join(&e.name);
                        if e.is_dir && r.clicked() {
                            go = Some(path);
                        } else if !e.is_dir && r.double_clicked() {
                            chosen = Some(path);
                        } else if !e.is_dir && r.clicked() {
                            prompt.text = path.display().to_string();
                        }
                    }
                }
            });
    }
    if let Some(d) = go {
        prompt.text = match &file_name {
            Some(n) => d.join(n),
            None => d,
        }
        .display()
        .to_string();
    }
    chosen
}

fn expand(t: &str) -> PathBuf {
    match (t.strip_prefix("~/"), std::env::var_os("HOME")) {
        (Some(rest), Some(home)) => Path::new(&home).join(rest),
        _ => PathBuf::from(t),
    }
}

/// `YYYYMMDD-HHMMSS` (UTC) for default file names.
pub fn timestamp() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    let (days, rem) = ((secs / 86_400) as i64, secs % 86_400);
    // Civil date from days since 1970-01-01 (Howard Hinnant's algorithm).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!(
        "{y:04}{m:02}{d:02}-{:02}{:02}{:02}",
        rem / 3600,
        rem / 60 % 60,
        rem % 60
    )
}

/// A name safe as part of a file name.
pub fn file_stem_safe(s: &str) -> String {
    let out: String = s
        .chars()
        .map(|c| {
            if c.is_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect();
    if out.is_empty() { "scene".into() } else { out }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn timestamp_has_the_right_shape() {
        let t = timestamp();
        assert_eq!(t.len(), 15, "{t}");
        assert_eq!(&t[8..9], "-");
        assert!(t.starts_with("20"));
    }

    #[test]
    fn names_are_sanitized() {
        assert_eq!(file_stem_safe("a b/c"), "a_b_c");
        assert_eq!(file_stem_safe(""), "scene");
    }
}
