//! What the previewer keeps between runs (eframe storage): the last scene, and for the same
//! scene its controls and colors.

use super::{PREVIEW_NOISE_THRESHOLD, PenumbraApp, view};
use penumbra_core::render::RenderSettings;
use std::path::PathBuf;

/// Saved across runs (eframe persistence). Fields added later carry `#[serde(default)]` so that
/// the state an older build saved still loads.
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
pub(super) struct Persisted {
    /// [`PERSISTED_VERSION`] of the build that saved it (0: saved before versions existed).
    #[serde(default)]
    version: u32,
    last_scene: Option<PathBuf>,
    /// Which scene the controls below belong to (a path, or "<seed>").
    scene_key: String,
    settings: Option<RenderSettings>,
    materials: Vec<(String, [f32; 3], f32)>,
    ambient: f32,
    exposure: f32,
    show_plot: bool,
    one_to_one: bool,
    outline_tiles: bool,
    #[serde(default)]
    view_mode: view::ViewMode,
}

/// 1: the settings hold the noise threshold, minimum samples and Russian roulette. Settings
/// saved before (version 0) read the core's defaults for them, noise threshold off; they get
/// the previewer's default instead, since the user never chose "off".
const PERSISTED_VERSION: u32 = 1;

pub(super) const STORAGE_KEY: &str = "penumbra";

impl PenumbraApp {
    pub(super) fn scene_key(&self) -> String {
        match &self.model.path {
            Some(p) => p.display().to_string(),
            None => "<seed>".into(),
        }
    }

    pub(super) fn restore(&mut self, p: Persisted) {
        self.recent = p
            .last_scene
            .clone()
            .filter(|r| Some(r) != self.model.path.as_ref());
        self.model.exposure = if p.exposure > 0.0 { p.exposure } else { 1.0 };
        self.status.show_plot = p.show_plot;
        self.view.one_to_one = p.one_to_one;
        self.view.outline_tiles = p.outline_tiles;
        self.view.mode = p.view_mode;
        if p.scene_key != self.scene_key() {
            return; // the controls belong to another scene
        }
        if let Some(mut s) = p.settings {
            s.width = self.model.settings.width;
            s.height = self.model.settings.height;
            if !self.model.scene.has_lights(s.light) {
                s.light = self.model.settings.light;
            }
            if p.version < 1 {
                s.noise_threshold = PREVIEW_NOISE_THRESHOLD;
            }
            // Whatever was saved, keep it within what the controls offer.
            s.noise_threshold = if s.noise_threshold.is_finite() {
                s.noise_threshold.clamp(0.0, 0.1)
            } else {
                PREVIEW_NOISE_THRESHOLD
            };
            self.model.settings = s;
        }
        for (name, albedo, ks) in p.materials {
            if let Some(i) = self.model.scene.material_index(&name) {
                let m = &mut self.model.scene.materials[i];
                m.albedo = glam::Vec3::from(albedo).clamp(glam::Vec3::ZERO, glam::Vec3::ONE);
                m.ks = ks.clamp(0.0, 1.0);
            }
        }
        if p.ambient.is_finite() && p.ambient >= 0.0 {
            self.model.scene.ambient = p.ambient;
        }
    }

    pub(super) fn persisted(&self) -> Persisted {
        Persisted {
            version: PERSISTED_VERSION,
            last_scene: self.model.path.clone().or_else(|| self.recent.clone()),
            scene_key: self.scene_key(),
            settings: Some(self.model.settings.clone()),
            materials: self
                .model
                .scene
                .materials
                .iter()
                .map(|m| (m.name.clone(), m.albedo.to_array(), m.ks))
                .collect(),
            ambient: self.model.scene.ambient,
            exposure: self.model.exposure,
            show_plot: self.status.show_plot,
            one_to_one: self.view.one_to_one,
            outline_tiles: self.view.outline_tiles,
            view_mode: self.view.mode,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use penumbra_core::render::DEFAULT_MIN_SPP;
    use penumbra_core::scene;
    use std::collections::HashMap;

    #[derive(Default)]
    struct MemStorage(HashMap<String, String>);

    impl eframe::Storage for MemStorage {
        fn get_string(&self, key: &str) -> Option<String> {
            self.0.get(key).cloned()
        }
        fn set_string(&mut self, key: &str, value: String) {
            self.0.insert(key.to_string(), value);
        }
        fn remove_string(&mut self, key: &str) {
            self.0.remove(key);
        }
        fn flush(&mut self) {}
    }

    /// `ron` without the struct fields `names` (compact RON, as eframe writes it).
    fn without_fields(ron: &str, names: &[&str]) -> String {
        let mut s = ron.to_string();
        for name in names {
            let pat = format!("{name}:");
            let at = s
                .match_indices(&pat)
                .map(|(i, _)| i)
                .find(|&i| i > 0 && matches!(&s[i - 1..i], "(" | ","))
                .unwrap_or_else(|| panic!("no field {name} in {s}"));
            let mut depth = 0i32;
            let mut end = s.len();
            for (k, c) in s[at..].char_indices() {
                match c {
                    '(' | '[' | '{' => depth += 1,
                    ')' | ']' | '}' if depth == 0 => {
                        end = at + k;
                        break;
                    }
                    ')' | ']' | '}' => depth -= 1,
                    ',' if depth == 0 => {
                        end = at + k + 1; // the field and its comma
                        break;
                    }
                    _ => {}
                }
            }
            let mut start = at;
            if s[end - 1..end] != *"," && s[start - 1..start] == *"," {
                start -= 1; // the last field: drop the comma before it instead
            }
            s.replace_range(start..end, "");
        }
        s
    }

    #[test]
    fn state_saved_before_the_noise_threshold_existed_loads_with_the_previewer_default() {
        let mut app = PenumbraApp::new(scene::seed_scene(), None, 1);
        app.model.settings.light_samples = 9;
        app.model.settings.noise_threshold = 0.0;
        app.view.outline_tiles = false;
        let mut st = MemStorage::default();
        eframe::set_value(&mut st, STORAGE_KEY, &app.persisted());
        let new = st.0[STORAGE_KEY].clone();
        // What the build before the adaptive settings wrote: no version, no view mode, and
        // settings without the noise threshold, minimum samples and Russian roulette.
        let old = without_fields(
            &new,
            &[
                "version",
                "view_mode",
                "noise_threshold",
                "min_spp",
                "russian_roulette",
            ],
        );
        assert!(!old.contains("noise_threshold") && old.contains("light_samples:9"));
        let mut old_st = MemStorage::default();
        old_st.0.insert(STORAGE_KEY.to_string(), old.clone());
        let p = eframe::get_value::<Persisted>(&old_st, STORAGE_KEY)
            .unwrap_or_else(|| panic!("the old state does not load: {old}"));
        let mut back = PenumbraApp::new(scene::seed_scene(), None, 1);
        back.restore(p);
        let s = &back.model.settings;
        assert_eq!(s.light_samples, 9, "the old settings were restored");
        assert!(!back.view.outline_tiles);
        assert_eq!(s.noise_threshold, PREVIEW_NOISE_THRESHOLD);
        assert_eq!(s.min_spp, DEFAULT_MIN_SPP);
        assert!(!s.russian_roulette);
        assert_eq!(back.view.mode, view::ViewMode::Image);

        // The current format keeps the user's choices, "off" included.
        app.view.mode = view::ViewMode::Class;
        app.model.settings.russian_roulette = true;
        eframe::set_value(&mut st, STORAGE_KEY, &app.persisted());
        let p = eframe::get_value::<Persisted>(&st, STORAGE_KEY).expect("the state loads");
        let mut back = PenumbraApp::new(scene::seed_scene(), None, 1);
        back.restore(p);
        assert_eq!(back.model.settings.noise_threshold, 0.0);
        assert!(back.model.settings.russian_roulette);
        assert_eq!(back.view.mode, view::ViewMode::Class);
    }
}
