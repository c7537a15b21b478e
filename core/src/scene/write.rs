//! Writing a [`Scene`] as TOML (what "save scheme" and "save scene" write): serde over the
//! loader's own structure ([`super::raw`]), so every key is written as it is read. Comments and
//! key order of an original file are not kept; the written file reads back to the same scene.

use super::Scene;
use super::raw::RawScene;
use std::path::Path;

/// The scene as a TOML document that [`super::parse_scene`] reads back to an equal scene
/// (schemes in name order); `header` becomes a comment at the top. Model files are named as
/// the scene file named them.
pub fn scene_to_toml(scene: &Scene, header: &str) -> Result<String, String> {
    scene_to_toml_with(scene, header, &|s| s.file.clone())
}

/// [`scene_to_toml`] for a file to be written in the folder `dir`: model files are named
/// relative to it where they lie below it, else by their absolute path.
pub fn scene_to_toml_in(scene: &Scene, header: &str, dir: &Path) -> Result<String, String> {
    let dir = dir.canonicalize().unwrap_or_else(|_| dir.to_path_buf());
    scene_to_toml_with(scene, header, &|s| {
        let path = s.path.canonicalize().unwrap_or_else(|_| s.path.clone());
        match path.strip_prefix(&dir) {
            Ok(rel) => rel.to_string_lossy().to_string(),
            Err(_) => path.to_string_lossy().to_string(),
        }
    })
}

fn scene_to_toml_with(
    scene: &Scene,
    header: &str,
    file_name: &dyn Fn(&super::MeshSpec) -> String,
) -> Result<String, String> {
    let body = toml::to_string(&RawScene::of(scene, file_name)).map_err(|e| e.to_string())?;
    let comment: String = header.lines().map(|l| format!("# {l}\n")).collect();
    Ok(format!("{comment}{body}"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{parse_scene, seed_scene};
    use glam::Vec3;

    #[test]
    fn scenes_round_trip_through_the_writer() {
        let mut scene = seed_scene();
        scene.materials[0].albedo = Vec3::new(0.123_456_79, 0.5, 1.0);
        scene.materials[1].ks = 0.1 + 0.2;
        scene.ambient = 1.0 / 3.0;
        let new = scene.current_scheme("my \"odd\" scheme\nwith a newline");
        scene.schemes.push(new);
        let text = scene_to_toml(&scene, "written by a test\nsecond line").expect("writes");
        assert!(text.starts_with("# written by a test\n# second line\n"));
        // Floats are written as their shortest decimal.
        assert!(text.contains("0.8, 0.22, 0.18"), "{text}");
        let mut back = parse_scene(&text, "copy.toml").unwrap_or_else(|e| panic!("{e}\n{text}"));
        // Schemes come back in name order (the loader keeps them in a sorted map).
        scene.schemes.sort_by(|a, b| a.name.cmp(&b.name));
        back.schemes.sort_by(|a, b| a.name.cmp(&b.name));
        assert_eq!(back, scene);
    }

    /// Camera bookmarks come back as written, and a bad one is an error at its line.
    #[test]
    fn views_round_trip_and_bad_views_are_errors_at_their_line() {
        use crate::scene::NamedView;
        let mut scene = seed_scene();
        let mut cam = scene.camera.clone();
        cam.eye = glam::DVec3::new(1.5, 2.5, 2.0);
        cam.vfov_deg = 35.5;
        scene.views.push(NamedView::of("corner", &cam));
        scene.views.push(NamedView::of("start", &scene.camera));
        let text = scene_to_toml(&scene, "views").expect("writes");
        assert!(text.contains("[views.corner]"), "{text}");
        let back = parse_scene(&text, "copy.toml").unwrap_or_else(|e| panic!("{e}\n{text}"));
        assert_eq!(back.views, scene.views);
        let mut c2 = back.camera.clone();
        back.views[0].apply(&mut c2);
        assert_eq!((c2.eye, c2.vfov_deg, c2.width), (cam.eye, 35.5, cam.width));

        let bad = text.replace("vfov_deg = 35.5", "vfov_deg = 200.0");
        let e = parse_scene(&bad, "bad.toml")
            .expect_err("refused")
            .to_string();
        assert!(
            e.contains("views.corner.vfov_deg must be in (0, 180)"),
            "{e}"
        );
        let line = bad
            .lines()
            .position(|l| l.contains("vfov_deg = 200.0"))
            .unwrap()
            + 1;
        assert!(e.starts_with(&format!("bad.toml:{line}:")), "{e}");
    }
}
