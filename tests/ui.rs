//! Headless tests of the real previewer UI through egui_kittest (no display, no GPU): the
//! panels are driven through their accessibility nodes, as a user would click them.
#![cfg(feature = "gui")]

use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use penumbra::app::PenumbraApp;
use penumbra::app::files::DialogMode;
use penumbra::app::status::{StatusBar, count};
use penumbra::app::view::{CLASSES, ViewMode, class_color, heat};
use penumbra_core::render::{PassPlan, RenderContext};
use penumbra_core::scene::{LightMode, Scene, seed_scene};
use std::path::{Path, PathBuf};
use std::time::Duration;

/// The seed scene at a size and sample count that a debug build renders in moments.
fn small_seed() -> Scene {
    let mut s = seed_scene();
    s.camera.width = 64;
    s.camera.height = 48;
    s.defaults.spp = 2;
    s.defaults.light_samples = 4;
    s
}

/// The small seed written as `room.toml` in `dir` and opened from there (so that default
/// file names land in `dir`); the file's path and the app.
fn opened_small_seed(dir: &Path) -> (PathBuf, PenumbraApp) {
    let scene_path = dir.join("room.toml");
    std::fs::write(
        &scene_path,
        penumbra_core::scene::scene_to_toml(&small_seed(), "test").expect("writes"),
    )
    .unwrap();
    let mut app = PenumbraApp::new(seed_scene(), None, 1);
    app.open_and_wait(&scene_path);
    (scene_path, app)
}

fn harness(app: PenumbraApp) -> Harness<'static, PenumbraApp> {
    let mut app = app;
    app.files.mode = DialogMode::PathField;
    Harness::builder()
        .with_size([1100.0, 760.0])
        .with_accessibility_check(false)
        .build_ui_state(|ui, app: &mut PenumbraApp| app.ui(ui), app)
}

/// A harness on the small seed, opened from a file (since deleted) and rendered.
fn settled_small_seed() -> Harness<'static, PenumbraApp> {
    let dir = tempfile::tempdir().unwrap();
    let (_, app) = opened_small_seed(dir.path());
    let mut h = harness(app);
    settle(&mut h);
    h
}

/// Steps until the job on screen has finished (bounded; not a timing assertion).
fn settle(h: &mut Harness<'_, PenumbraApp>) {
    for _ in 0..60_000 {
        h.step();
        let b = &h.state().bridge;
        if b.generation() > 0 && b.stats.finished.is_some() {
            h.step();
            return;
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    panic!("the render never finished");
}

/// Steps until the background loader has finished (bounded; not a timing assertion).
fn until_loaded(h: &mut Harness<'_, PenumbraApp>) {
    for _ in 0..60_000 {
        h.step();
        if !h.state().loader.busy() {
            h.step();
            return;
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    panic!("the file never loaded");
}

/// A model file dropped on the window opens in the background, in a default scene around it
/// (floor, light, framing camera), and renders; its warnings reach the window.
#[test]
fn a_dropped_model_opens_in_a_default_scene_and_renders() {
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("tetra.obj");
    std::fs::write(
        &model,
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nvn 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\nf 1 1 2\n",
    )
    .unwrap();
    let mut h = harness(PenumbraApp::new(small_seed(), None, 1));
    settle(&mut h);
    let g0 = h.state().bridge.generation();
    h.input_mut()
        .dropped_files
        .push(std::sync::Arc::new(Dropped(model.clone())));
    h.step();
    assert!(h.state().loader.busy() || h.state().model.scene.meshes.len() == 1);
    until_loaded(&mut h);
    {
        let app = h.state();
        assert!(app.error.is_none(), "{:?}", app.error);
        assert_eq!(app.model.scene.meshes.len(), 1);
        assert_eq!(app.model.scene.meshes[0].mesh.indices.len(), 4);
        assert!(app.model.scene.material_index("floor").is_some());
        let notice = app.notice.clone().unwrap_or_default();
        assert!(
            notice.contains("tetra.obj") && notice.contains("degenerate"),
            "{notice}"
        );
        assert!(notice.contains("vertex normals"), "{notice}");
    }
    // The first pass arrives (no need to wait for convergence at 640 x 480).
    for _ in 0..60_000 {
        h.step();
        let app = h.state();
        if app.bridge.generation() > g0
            && app.bridge.display().iter().any(|p| p.max_element() > 0.0)
        {
            return;
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    panic!("the model never rendered");
}

#[test]
fn light_samples_slider_starts_a_new_generation_with_that_value() {
    let mut h = harness(PenumbraApp::new(small_seed(), None, 1));
    settle(&mut h);
    let g0 = h.state().bridge.generation();
    assert!(g0 > 0);
    h.get_by_role_and_label(egui::Role::Slider, "Light samples")
        .set_value_accesskit(7.0);
    h.step();
    h.step();
    let app = h.state();
    assert_eq!(app.model.settings.light_samples, 7);
    assert!(app.bridge.generation() > g0, "a new generation started");
    assert_eq!(app.bridge.job_settings().map(|s| s.light_samples), Some(7));
    // The status bar says why it traces again.
    let status = StatusBar::text(&app.bridge.stats);
    assert!(
        status.contains("retracing: the light samples changed"),
        "{status}"
    );
    // Nothing else changed: the new job differs only in its light samples.
    settle(&mut h);
    let g1 = h.state().bridge.generation();
    h.step();
    assert_eq!(
        h.state().bridge.generation(),
        g1,
        "no restart without a change"
    );
}

#[test]
fn point_area_toggle_switches_the_lights() {
    let mut h = harness(PenumbraApp::new(small_seed(), None, 1));
    settle(&mut h);
    assert_eq!(h.state().model.settings.light, LightMode::Area);
    let area_image = h.state().view.shown.clone();
    let g0 = h.state().bridge.generation();
    h.get_by_label("Point").click();
    h.step();
    h.step();
    assert_eq!(h.state().model.settings.light, LightMode::Point);
    assert_eq!(
        h.state().bridge.job_settings().map(|s| s.light),
        Some(LightMode::Point)
    );
    assert!(h.state().bridge.generation() > g0);
    settle(&mut h);
    assert_ne!(
        h.state().view.shown,
        area_image,
        "hard shadows look different"
    );
    h.get_by_label("Area").click();
    h.step();
    h.step();
    assert_eq!(
        h.state().bridge.job_settings().map(|s| s.light),
        Some(LightMode::Area)
    );
}

/// A color change re-shades the converged image in the same frame, from the deep
/// framebuffer: no new render generation, no rays, and the image a fresh render with the new
/// color gives.
#[test]
fn changing_a_material_color_reshades_the_image_without_a_new_render() {
    let mut h = harness(PenumbraApp::new(small_seed(), None, 1));
    settle(&mut h);
    let before = h.state().view.shown.clone();
    assert_eq!(before.len(), 64 * 48 * 3);
    // The hexahedron turns pure green (as the color picker would set it).
    let g0 = h.state().bridge.generation();
    let rays = h.state().bridge.stats.rays;
    let i = h.state().model.scene.material_index("hexahedron").unwrap();
    h.state_mut().model.scene.materials[i].albedo = glam::Vec3::new(0.0, 1.0, 0.0);
    h.step();
    let app = h.state();
    assert_eq!(app.bridge.generation(), g0, "no new render generation");
    assert_eq!(app.bridge.stats.rays, rays, "no new rays");
    assert!(app.bridge.stats.converged());
    let status = StatusBar::text(&app.bridge.stats);
    assert!(
        status.contains("re-shaded in") && status.contains("(no rays)"),
        "{status}"
    );
    assert!(status.contains("noise unknown (re-shaded)"), "{status}");
    let after = app.view.shown.clone();
    let changed = before
        .chunks(3)
        .zip(after.chunks(3))
        .filter(|(a, b)| a != b)
        .count();
    assert!(changed > 100, "only {changed} pixels changed");
    // The centre of the image shows the hexahedron: it must be green now.
    let px = |img: &[u8], x: usize, y: usize| {
        let k = (y * 64 + x) * 3;
        [img[k], img[k + 1], img[k + 2]]
    };
    let c = px(&after, 32, 26);
    assert!(c[1] > c[0] && c[1] > c[2], "centre pixel {c:?}");
    // The linear image equals a fresh render of the new colors.
    let fresh =
        penumbra_core::render::render_image(&app.model.scene, &app.model.settings, 1).mean();
    for (k, (a, b)) in app.bridge.display().iter().zip(&fresh).enumerate() {
        let d = (*a - *b).abs().max_element();
        assert!(
            d <= 1e-5 * b.max_element().max(1e-3),
            "pixel {k}: {a} vs {b}"
        );
    }
}

/// Raising a ks from 0 cannot be re-shaded (its reflection rays were never traced): the image
/// is re-shaded approximately at once, and a new render traces them, saying why.
#[test]
fn raising_a_ks_from_zero_retraces_and_says_why() {
    let mut scene = small_seed();
    let w = scene.material_index("walls").unwrap();
    scene.materials[w].ks = 0.0;
    let mut h = harness(PenumbraApp::new(scene, None, 1));
    settle(&mut h);
    let g0 = h.state().bridge.generation();
    h.state_mut().model.scene.materials[w].ks = 0.5;
    h.step();
    let app = h.state();
    assert!(app.bridge.generation() > g0, "a new render");
    let status = StatusBar::text(&app.bridge.stats);
    assert!(
        status.contains("retracing:") && status.contains("ks was 0"),
        "{status}"
    );
    settle(&mut h);
}

#[test]
fn scheme_button_applies_the_scheme_by_reshading_and_undo_redo_walk_back() {
    let mut h = harness(PenumbraApp::new(small_seed(), None, 1));
    settle(&mut h);
    let g0 = h.state().bridge.generation();
    let seed_look = h.state().view.shown.clone();
    let seed_materials = h.state().model.scene.materials.clone();
    h.get_by_label("clay").click();
    h.step();
    h.step();
    let app = h.state();
    let m = &app.model.scene.materials[app.model.scene.material_index("walls").unwrap()];
    assert_eq!(m.albedo, glam::Vec3::splat(0.6));
    assert_eq!(m.ks, 0.0);
    assert_eq!(app.bridge.generation(), g0, "re-shaded, not re-rendered");
    let clay_look = app.view.shown.clone();
    assert_ne!(clay_look, seed_look);
    // Ctrl+Z: back to the seed's colors (still no render); Ctrl+Shift+Z: clay again.
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Z);
    h.step();
    h.step();
    assert_eq!(h.state().model.scene.materials, seed_materials);
    assert_eq!(h.state().view.shown, seed_look);
    h.key_press_modifiers(
        egui::Modifiers::COMMAND | egui::Modifiers::SHIFT,
        egui::Key::Z,
    );
    h.step();
    h.step();
    assert_eq!(h.state().view.shown, clay_look);
    assert_eq!(h.state().bridge.generation(), g0);
}

fn pngs_in(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "png"))
        .collect();
    v.sort();
    v
}

#[test]
fn ctrl_s_exports_a_valid_png_of_the_image_size() {
    let dir = tempfile::tempdir().unwrap();
    // A scene file in the temp folder, so that the default export name lands there.
    let (_, app) = opened_small_seed(dir.path());
    assert!(app.error.is_none(), "{:?}", app.error);
    let mut h = harness(app);
    settle(&mut h);
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::S);
    h.step();
    h.step();
    // The path field proposes scene name + timestamp in the scene's folder.
    let field = h.get_by_label("Path:");
    let proposed = field.value().unwrap_or_default();
    assert!(proposed.contains("seed-20"), "{proposed}");
    assert!(proposed.ends_with(".png"), "{proposed}");
    h.get_by_label("Save").click();
    h.step();
    h.step();
    assert!(h.state().error.is_none(), "{:?}", h.state().error);
    let files = pngs_in(dir.path());
    assert_eq!(files.len(), 1, "{files:?}");
    let dec = png::Decoder::new(std::io::BufReader::new(
        std::fs::File::open(&files[0]).unwrap(),
    ));
    let mut reader = dec.read_info().unwrap();
    let info = reader.info();
    assert_eq!((info.width, info.height), (64, 48));
    assert!(
        info.uncompressed_latin1_text
            .iter()
            .any(|t| t.keyword == "penumbra:settings" && t.text.contains("light_samples=4"))
    );
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let frame = reader.next_frame(&mut buf).unwrap();
    // The file holds what is on screen.
    assert_eq!(&buf[..frame.buffer_size()], &h.state().view.shown[..]);

    // Saving again over the same file asks before replacing it.
    let target = files[0].clone();
    let before = std::fs::metadata(&target).unwrap().modified().unwrap();
    h.state_mut()
        .files
        .request(penumbra::app::files::Purpose::ExportPng, target.clone());
    h.step();
    h.get_by_label("Save").click();
    h.step();
    h.step();
    assert!(
        h.query_by_label("Replace").is_some(),
        "overwrite is confirmed"
    );
    h.get_by_label("Cancel").click();
    h.step();
    assert_eq!(
        std::fs::metadata(&target).unwrap().modified().unwrap(),
        before
    );
}

#[derive(Debug)]
struct Dropped(PathBuf);

impl egui::DroppedFile for Dropped {
    fn path(&self) -> &Path {
        &self.0
    }
    fn bytes(&self) -> Result<Vec<u8>, String> {
        std::fs::read(&self.0).map_err(|e| e.to_string())
    }
}

#[test]
fn a_broken_scene_file_shows_the_error_and_keeps_the_old_scene() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("broken.toml");
    std::fs::write(&bad, "name = \"x\"\n[camera]\neye = [0.0, 1.0\n").unwrap();
    let mut h = harness(PenumbraApp::new(small_seed(), None, 1));
    settle(&mut h);
    let g0 = h.state().bridge.generation();
    let shown = h.state().view.shown.clone();
    // Dropped on the window, as a user would.
    h.input_mut()
        .dropped_files
        .push(std::sync::Arc::new(Dropped(bad.clone())));
    h.step();
    until_loaded(&mut h);
    let app = h.state();
    let err = app.error.clone().expect("an error is shown");
    assert!(err.contains("broken.toml:"), "{err}");
    // file:line:col
    let loc: Vec<&str> = err.splitn(4, ':').collect();
    assert!(
        loc[1].parse::<u32>().is_ok() && loc[2].parse::<u32>().is_ok(),
        "{err}"
    );
    assert!(
        h.query_by_label_contains("broken.toml:").is_some(),
        "shown in the window"
    );
    assert_eq!(app.model.scene.name, "seed");
    assert_eq!(app.model.path, None);
    assert_eq!(
        app.bridge.generation(),
        g0,
        "the old render was not disturbed"
    );
    assert_eq!(app.view.shown, shown);
}

#[test]
fn save_scheme_writes_a_copy_that_loads_back_and_never_the_original() {
    let dir = tempfile::tempdir().unwrap();
    let scene_path = dir.path().join("room.toml");
    let original_text = penumbra_core::scene::scene_to_toml(&small_seed(), "test").expect("writes");
    std::fs::write(&scene_path, &original_text).unwrap();
    let mut app = PenumbraApp::new(seed_scene(), None, 1);
    app.open_and_wait(&scene_path);
    app.model.scene.materials[0].albedo = glam::Vec3::new(0.1, 0.2, 0.3);
    // The original is refused.
    assert!(app.save_scheme("mine", &scene_path).is_err());
    let copy = dir.path().join("room-mine.toml");
    app.save_scheme("mine", &copy).unwrap();
    assert_eq!(std::fs::read_to_string(&scene_path).unwrap(), original_text);
    let back = penumbra_core::scene::load_scene_file(&copy).unwrap();
    let mut s = back.clone();
    assert!(s.apply_scheme("mine"));
    assert_eq!(s.materials[0].albedo, glam::Vec3::new(0.1, 0.2, 0.3));
    assert!(app.model.scene.schemes.iter().any(|s| s.name == "mine"));
}

#[test]
fn exact_soft_shadows_toggle_renders_the_exact_image() {
    let mut h = harness(PenumbraApp::new(small_seed(), None, 1));
    settle(&mut h);
    let g0 = h.state().bridge.generation();
    let sampled = h.state().bridge.stats.counts;
    h.get_by_label("Exact soft shadows").click();
    h.step();
    h.step();
    assert!(
        h.state().bridge.generation() > g0,
        "a new generation started"
    );
    assert_eq!(
        h.state().bridge.job_settings().map(|s| s.light_integrator),
        Some(penumbra_core::integrator::LightIntegrator::Exact)
    );
    settle(&mut h);
    // The exact integrator traces no shadow ray in the passes that count; only its previews
    // (thrown away) sample them, at 4 light samples and one sample per pixel at most.
    let exact = &h.state().bridge.stats.counts;
    assert!(
        exact.total() > 0 && exact.shadow < sampled.shadow,
        "{exact:?} vs {sampled:?}"
    );
}

/// The small seed with adaptive supersampling able to act: 8 samples at most, 4 at least, at
/// the previewer's default noise threshold.
fn adaptive_seed() -> Scene {
    let mut s = small_seed();
    s.defaults.spp = 8;
    s
}

#[test]
fn noise_threshold_slider_starts_a_new_generation_whose_job_carries_it() {
    let mut h = harness(PenumbraApp::new(small_seed(), None, 1));
    settle(&mut h);
    assert_eq!(
        h.state().bridge.job_settings().map(|s| s.noise_threshold),
        Some(penumbra::app::PREVIEW_NOISE_THRESHOLD),
        "the previewer starts adaptive"
    );
    let g0 = h.state().bridge.generation();
    h.get_by_role_and_label(egui::Role::Slider, "Noise threshold")
        .set_value_accesskit(0.05);
    h.step();
    h.step();
    let app = h.state();
    assert!((app.model.settings.noise_threshold - 0.05).abs() < 1e-6);
    assert!(app.bridge.generation() > g0, "a new generation started");
    let job = app.bridge.job_settings().expect("a job runs");
    assert!((job.noise_threshold - 0.05).abs() < 1e-6, "{job:?}");
    // Off again: the slider's far left.
    h.get_by_role_and_label(egui::Role::Slider, "Noise threshold")
        .set_value_accesskit(0.0);
    h.step();
    h.step();
    assert_eq!(
        h.state().bridge.job_settings().map(|s| s.noise_threshold),
        Some(0.0)
    );
}

#[test]
fn russian_roulette_checkbox_reaches_the_job() {
    let mut h = harness(PenumbraApp::new(small_seed(), None, 1));
    settle(&mut h);
    let g0 = h.state().bridge.generation();
    assert_eq!(
        h.state().bridge.job_settings().map(|s| s.russian_roulette),
        Some(false),
        "off by default"
    );
    h.get_by_label("Russian roulette").click();
    h.step();
    h.step();
    assert!(h.state().bridge.generation() > g0);
    assert_eq!(
        h.state().bridge.job_settings().map(|s| s.russian_roulette),
        Some(true)
    );
}

/// The view-mode button `label` (a button, not the slider of the same name).
fn view_mode(h: &mut Harness<'_, PenumbraApp>, label: &str) {
    h.get_by_role_and_label(egui::Role::Button, label).click();
    h.step();
    h.step();
}

#[test]
fn samples_per_pixel_view_shows_the_heatmap_without_a_new_generation() {
    let mut h = harness(PenumbraApp::new(adaptive_seed(), None, 1));
    settle(&mut h);
    let g0 = h.state().bridge.generation();
    let image = h.state().view.shown.clone();
    view_mode(&mut h, "Samples per pixel");
    let app = h.state();
    assert_eq!(app.bridge.generation(), g0, "display only: no restart");
    assert_eq!(app.view.mode, ViewMode::Samples);
    assert_ne!(app.view.shown, image, "the displayed pixels changed");
    // Every pixel shows its own sample count on the 0..target scale.
    let spp = app.bridge.stats.spp_target;
    assert_eq!(spp, 8);
    for (i, &n) in app.bridge.samples().iter().enumerate() {
        assert_eq!(
            app.view.shown[i * 3..i * 3 + 3],
            heat(n as f32 / spp as f32),
            "{i}"
        );
    }
    // Adaptive supersampling stopped smooth pixels after their pair, others went on to the
    // target.
    let l = &app.view.legend;
    assert_eq!(
        (l.min_samples, l.max_samples),
        (penumbra_core::render::SMOOTH_SPP, 8),
        "{l:?}"
    );
    assert!(l.mean_samples > 2.0 && l.mean_samples < 8.0, "{l:?}");
    assert!(
        h.query_by_label_contains("taken 2–8").is_some(),
        "the legend shows the range"
    );
    // And back: the image as it was, still no restart.
    view_mode(&mut h, "Image");
    assert_eq!(h.state().view.shown, image);
    assert_eq!(h.state().bridge.generation(), g0);
}

#[test]
fn shadow_class_view_of_the_seed_shows_lit_penumbra_and_umbra() {
    // Twice the small size, 1 sample: the seed's umbra is only a few pixels at 64x48.
    let mut scene = small_seed();
    scene.camera.width = 128;
    scene.camera.height = 96;
    scene.defaults.spp = 1;
    let mut h = harness(PenumbraApp::new(scene, None, 1));
    settle(&mut h);
    let g0 = h.state().bridge.generation();
    view_mode(&mut h, "Shadow class");
    let app = h.state();
    assert_eq!(app.bridge.generation(), g0, "display only: no restart");
    let count = |name: &str| {
        let (_, c) = CLASSES.iter().find(|(n, _)| *n == name).unwrap();
        app.view.shown.chunks(3).filter(|p| p == c).count()
    };
    let (lit, pen, umbra) = (count("lit"), count("penumbra"), count("umbra"));
    assert!(lit > 0 && pen > 0 && umbra > 0, "{lit} {pen} {umbra}");
    assert_eq!(
        lit + pen + umbra + count("none"),
        128 * 96,
        "every pixel has a class color"
    );
    // The colors are those of the film's class bits.
    for (i, &c) in app.bridge.classes().iter().enumerate() {
        assert_eq!(app.view.shown[i * 3..i * 3 + 3], class_color(c), "{i}");
    }
    assert!(h.query_by_label_contains("penumbra ").is_some(), "legend");
}

#[test]
fn reduced_resolution_jobs_paint_false_color_blocks() {
    let mut h = harness(PenumbraApp::new(small_seed(), None, 1));
    settle(&mut h);
    view_mode(&mut h, "Shadow class");
    // What camera motion starts: one pass at 1 sample, a quarter of the resolution, shown as
    // 4x4 blocks (started here directly, as sync_job would, so that no timing is involved).
    let app = h.state_mut();
    let mut s = app.model.settings.clone();
    s.width = 16;
    s.height = 12;
    s.spp = 1;
    let ctx = std::sync::Arc::new(RenderContext::new(&app.model.scene, &s));
    app.bridge.start(ctx, vec![PassPlan::full(&s)], 4, (64, 48));
    settle(&mut h);
    let app = h.state();
    assert_eq!(app.bridge.stats.scale, 4);
    assert!(app.bridge.samples().iter().all(|&n| n == 1));
    let px = |x: usize, y: usize| &app.view.shown[(y * 64 + x) * 3..(y * 64 + x) * 3 + 3];
    for y in 0..48 {
        for x in 0..64 {
            assert_eq!(px(x, y), px(x / 4 * 4, y / 4 * 4), "({x}, {y})");
        }
    }
    view_mode(&mut h, "Samples per pixel");
    let top = heat(1.0);
    assert!(
        h.state().view.shown.chunks(3).all(|p| p == top),
        "1 of 1 samples everywhere"
    );
}

#[test]
fn status_bar_shows_rays_spent_and_skipped() {
    let mut h = harness(PenumbraApp::new(adaptive_seed(), None, 1));
    settle(&mut h);
    let stats = h.state().bridge.stats.clone();
    let c = stats.counts;
    assert!(
        c.shadow_skipped > 0,
        "lit and umbra points skip shadow rays"
    );
    assert!(c.samples_skipped > 0, "converged pixels skip samples");
    assert_eq!(stats.rays, c.total());
    let text = StatusBar::text(&stats);
    let rays = format!("{} rays", count(stats.rays));
    let shadow = format!("skipped {} shadow", count(c.shadow_skipped));
    let samples = format!("{} samples", count(c.samples_skipped));
    for part in [&rays, &shadow, &samples] {
        assert!(text.contains(part.as_str()), "{part:?} not in {text:?}");
    }
    assert!(
        h.query_by_label_contains(&shadow).is_some(),
        "shown in the window"
    );
}

#[test]
fn dragging_the_camera_in_a_false_color_mode_renders_reduced_then_full() {
    let mut h = harness(PenumbraApp::new(adaptive_seed(), None, 1));
    settle(&mut h);
    view_mode(&mut h, "Samples per pixel");
    let eye = h.state().model.scene.camera.eye;
    // A primary-button drag across the middle of the image.
    let at = egui::pos2(700.0, 380.0);
    h.input_mut().events.push(egui::Event::PointerMoved(at));
    h.step();
    h.input_mut().events.push(egui::Event::PointerButton {
        pos: at,
        button: egui::PointerButton::Primary,
        pressed: true,
        modifiers: egui::Modifiers::NONE,
    });
    h.step();
    let mut reduced = false;
    for k in 1..=6 {
        let p = at + egui::vec2(10.0 * k as f32, 0.0);
        h.input_mut().events.push(egui::Event::PointerMoved(p));
        h.step();
        let b = &h.state().bridge;
        reduced |= b.stats.scale == 4 && b.job_settings().is_some_and(|s| s.width == 16);
    }
    h.input_mut().events.push(egui::Event::PointerButton {
        pos: at + egui::vec2(60.0, 0.0),
        button: egui::PointerButton::Primary,
        pressed: false,
        modifiers: egui::Modifiers::NONE,
    });
    h.step();
    assert_ne!(h.state().model.scene.camera.eye, eye, "the camera orbited");
    assert!(reduced, "moving renders at a quarter of the resolution");
    // After the motion: a full-resolution render of the new view (bounded wait).
    for _ in 0..60_000 {
        h.step();
        let b = &h.state().bridge;
        if b.stats.scale == 1 && b.stats.finished.is_some() {
            break;
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    h.step();
    let app = h.state();
    assert!(app.bridge.stats.converged(), "{:?}", app.bridge.stats);
    assert_eq!(app.view.mode, ViewMode::Samples, "the mode stays");
    for (i, &n) in app.bridge.samples().iter().enumerate() {
        assert_eq!(
            app.view.shown[i * 3..i * 3 + 3],
            heat(n as f32 / 8.0),
            "{i}"
        );
    }
}

/// The light-samples slider is disabled where it does nothing: with the point light and with
/// exact soft shadows.
#[test]
fn light_samples_slider_is_disabled_where_it_does_not_apply() {
    use egui_kittest::kittest::NodeT;
    let mut h = harness(PenumbraApp::new(small_seed(), None, 1));
    h.step();
    let disabled = |h: &Harness<'_, PenumbraApp>| {
        h.get_by_role_and_label(egui::Role::Slider, "Light samples")
            .accesskit_node()
            .is_disabled()
    };
    assert!(!disabled(&h), "area light, sampled: it applies");
    h.state_mut().model.settings.light = LightMode::Point;
    h.step();
    h.step();
    assert!(disabled(&h), "point light");
    h.state_mut().model.settings.light = LightMode::Area;
    h.state_mut().model.settings.light_integrator =
        penumbra_core::integrator::LightIntegrator::Exact;
    h.step();
    h.step();
    assert!(disabled(&h), "exact soft shadows");
    settle(&mut h);
}

/// Escape closes the in-window path prompt and the "Replace file?" question, saving nothing.
#[test]
fn escape_closes_the_file_prompts() {
    let dir = tempfile::tempdir().unwrap();
    let mut h = harness(PenumbraApp::new(small_seed(), None, 1));
    settle(&mut h);
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::S);
    h.step();
    h.step();
    assert!(h.query_by_label("Path:").is_some(), "the prompt is open");
    h.key_press(egui::Key::Escape);
    h.step();
    h.step();
    assert!(h.query_by_label("Path:").is_none(), "Escape closed it");
    assert!(!h.state().files.busy());

    // An existing file: Save asks to replace it, and Escape answers no.
    let existing = dir.path().join("taken.png");
    std::fs::write(&existing, b"keep me").unwrap();
    h.state_mut()
        .files
        .request(penumbra::app::files::Purpose::ExportPng, existing.clone());
    h.step();
    h.get_by_label("Save").click();
    h.step();
    h.step();
    assert!(
        h.query_by_label("Replace").is_some(),
        "asks before replacing"
    );
    h.key_press(egui::Key::Escape);
    h.step();
    h.step();
    assert!(h.query_by_label("Replace").is_none());
    assert!(!h.state().files.busy());
    assert_eq!(std::fs::read(&existing).unwrap(), b"keep me");
}

/// The window follows the command line's rule for the physical model's ambient (`render
/// --model physical` sets it to 0 unless `--ambient` is given): picking Physical sets 0,
/// Classic brings the scene's ambient back; Reset also resets the exposure.
#[test]
fn physical_model_ambient_and_reset_match_the_command_line() {
    let scene = small_seed();
    let scene_ambient = scene.ambient;
    assert!(scene_ambient > 0.0, "the seed has an ambient term");
    let mut h = harness(PenumbraApp::new(scene, None, 1));
    h.step();
    h.get_by_label("Physical").click();
    h.step();
    h.step();
    assert_eq!(h.state().model.scene.ambient, 0.0);
    h.get_by_label("Classic").click();
    h.step();
    h.step();
    assert_eq!(h.state().model.scene.ambient, scene_ambient);

    h.state_mut().model.exposure = 4.0;
    h.step();
    h.get_by_label("Reset").click();
    h.step();
    h.step();
    assert_eq!(h.state().model.exposure, 1.0);
    settle(&mut h);
}

/// Exporting before the render has converged says so and offers to export again when it has;
/// that second file holds the converged image.
#[test]
fn an_export_mid_render_says_so_and_can_wait_for_convergence() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("early.png");
    let mut scene = small_seed();
    scene.defaults.spp = 64; // long enough that the first frames are mid-render
    let mut h = harness(PenumbraApp::new(scene, None, 1));
    h.step();
    assert!(!h.state().bridge.stats.converged());
    h.state_mut()
        .files
        .request(penumbra::app::files::Purpose::ExportPng, path.clone());
    h.step();
    h.step();
    h.get_by_label("Save").click();
    h.step();
    h.step();
    let notice = h.state().notice.clone().unwrap_or_default();
    assert!(notice.contains("not converged"), "{notice}");
    let early = std::fs::read(&path).unwrap();
    h.get_by_label("Export again when converged").click();
    h.step();
    assert!(h.state().export_pending.is_some());
    settle(&mut h);
    h.step();
    let notice = h.state().notice.clone().unwrap_or_default();
    assert!(notice.contains("converged, "), "{notice}");
    assert!(h.state().export_pending.is_none());
    let late = std::fs::read(&path).unwrap();
    assert_ne!(early, late, "the converged image replaced the preview");
    // The file holds what is on screen now.
    let dec = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&path).unwrap()));
    let mut reader = dec.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let frame = reader.next_frame(&mut buf).unwrap();
    assert_eq!(&buf[..frame.buffer_size()], &h.state().view.shown[..]);
}

/// The usual single-key shortcuts: 1 / 2 / 3 switch the view mode, F frames the scene, F1 and
/// ? toggle the shortcuts window and Escape closes it, Ctrl+E asks for an EXR path.
#[test]
fn keyboard_shortcuts_switch_views_frame_the_scene_and_list_themselves() {
    let mut h = harness(PenumbraApp::new(small_seed(), None, 1));
    h.step();
    for (key, mode) in [
        (egui::Key::Num2, ViewMode::Samples),
        (egui::Key::Num3, ViewMode::Class),
        (egui::Key::Num1, ViewMode::Image),
    ] {
        h.key_press(key);
        h.step();
        assert_eq!(h.state().view.mode, mode);
    }
    let before = h.state().model.scene.camera.clone();
    h.key_press(egui::Key::F);
    h.step();
    let after = h.state().model.scene.camera.clone();
    assert_ne!(after.eye, before.eye, "framed");
    let d0 = (before.eye - before.look_at).normalize();
    let d1 = (after.eye - after.look_at).normalize();
    assert!((d0 - d1).length() < 1e-9, "the view direction is kept");
    h.key_press(egui::Key::Home);
    h.step();
    assert_eq!(h.state().model.scene.camera, before);

    h.key_press(egui::Key::F1);
    h.step();
    h.step();
    assert!(h.query_by_label("Keyboard shortcuts").is_some());
    assert!(h.query_by_label_contains("frame the scene").is_some());
    h.key_press(egui::Key::Escape);
    h.step();
    h.step();
    assert!(h.query_by_label("Keyboard shortcuts").is_none());
    h.event(egui::Event::Text("?".into()));
    h.step();
    assert!(h.state().show_help);

    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::E);
    h.step();
    h.step();
    let field = h.get_by_label("Path:");
    assert!(field.value().unwrap_or_default().ends_with(".exr"));
    settle(&mut h);
}

/// The camera's numbers are editable, and an eye moved outside the closed seed room is told
/// that it sees the walls from behind; back inside, the hint goes.
#[test]
fn camera_fields_edit_the_view_and_an_eye_outside_the_room_is_told() {
    let mut h = harness(PenumbraApp::new(small_seed(), None, 1));
    settle(&mut h);
    assert!(h.state().camera_hint.is_none(), "inside the room");
    h.get_by_label("Camera").click();
    h.step();
    h.get_by_role_and_label(egui::Role::Slider, "Field of view");
    let cam = h.state().model.scene.camera.clone();
    let dir = (cam.eye - cam.look_at).normalize();
    // Just behind the wall at the camera's back (the room spans z in [-3, 3]).
    h.state_mut().model.scene.camera.eye = cam.eye + dir * 1.5;
    settle(&mut h);
    let hint = h.state().camera_hint.clone().expect("a hint");
    assert!(hint.contains("from behind"), "{hint}");
    assert!(h.query_by_label_contains("from behind").is_some(), "shown");
    h.key_press(egui::Key::Home);
    settle(&mut h);
    assert!(h.state().camera_hint.is_none());
}

/// Hovering the image shows the pixel under the pointer: its radiance on screen, samples,
/// noise and shadow class, as the film holds them.
#[test]
fn the_pixel_inspector_shows_the_pixel_under_the_pointer() {
    let mut h = harness(PenumbraApp::new(small_seed(), None, 1));
    settle(&mut h);
    let at = h.state().view.image_rect.expect("drawn").center();
    h.event(egui::Event::PointerMoved(at));
    h.step();
    h.step();
    let info = h.state().view.inspected.clone().expect("over the image");
    let (w, hh) = h.state().bridge.size();
    assert!(info.x < w && info.y < hh);
    // The centre of the shown image is the image's centre pixel (to a pixel).
    assert!((info.x as i64 - w as i64 / 2).abs() <= 1, "{info:?}");
    assert!((info.y as i64 - hh as i64 / 2).abs() <= 1, "{info:?}");
    let i = (info.y * w + info.x) as usize;
    let b = &h.state().bridge;
    assert_eq!(info.radiance, b.display()[i]);
    assert_eq!(info.samples, b.samples()[i]);
    assert_eq!(info.class, b.classes()[i]);
    assert!(info.samples > 0);
    assert!(info.text().contains(&format!("{} samples", info.samples)));
    // Off the image: nothing.
    h.event(egui::Event::PointerMoved(egui::pos2(2.0, 2.0)));
    h.step();
    assert!(h.state().view.inspected.is_none());
}

/// The ACES tone curve re-colors the image on screen (no new render) with the curve's own
/// values, and back on Clip the image is as before.
#[test]
fn the_tone_curve_recolors_the_display_without_a_retrace() {
    use penumbra_core::image_io::{ToneCurve, to_srgb8_toned_into};
    let mut h = harness(PenumbraApp::new(small_seed(), None, 1));
    settle(&mut h);
    let clip = h.state().view.shown.clone();
    let g0 = h.state().bridge.generation();
    h.get_by_label("ACES").click();
    h.step();
    h.step();
    assert_eq!(h.state().model.tone, ToneCurve::Aces);
    assert_eq!(h.state().bridge.generation(), g0, "no retrace");
    let mut want = vec![0u8; clip.len()];
    to_srgb8_toned_into(h.state().bridge.display(), 1.0, ToneCurve::Aces, &mut want);
    assert_eq!(h.state().view.shown, want);
    assert_ne!(h.state().view.shown, clip);
    h.get_by_label("Clip").click();
    h.step();
    h.step();
    assert_eq!(h.state().view.shown, clip);
}

/// A camera bookmark added in the window brings the view back after the camera moved, and
/// "Save views…" writes a copy of the scene file that loads back with it.
#[test]
fn camera_views_are_added_recalled_and_saved_into_a_copy() {
    let dir = tempfile::tempdir().unwrap();
    let (_, app) = opened_small_seed(dir.path());
    let mut h = harness(app);
    h.step();
    h.get_by_label("Camera").click();
    h.step();
    h.state_mut().controls.view_name = "start".into();
    h.step();
    h.get_by_label("Add view").click();
    h.step();
    h.step();
    let start = h.state().model.scene.camera.clone();
    assert_eq!(h.state().model.scene.views.len(), 1);
    h.state_mut().model.scene.camera.eye.x += 0.7;
    h.step();
    h.get_by_label("start").click();
    h.step();
    assert_eq!(h.state().model.scene.camera, start);

    h.get_by_label("Save views…").click();
    h.step();
    h.step();
    let proposed = h.get_by_label("Path:").value().unwrap_or_default();
    assert!(proposed.ends_with("room-views.toml"), "{proposed}");
    h.get_by_label("Save").click();
    h.step();
    h.step();
    assert!(h.state().error.is_none(), "{:?}", h.state().error);
    let back = penumbra_core::scene::load_scene_file(&dir.path().join("room-views.toml")).unwrap();
    assert_eq!(back.views.len(), 1);
    assert_eq!(back.views[0].name, "start");
    assert_eq!(back.views[0].eye, start.eye);
    settle(&mut h);
}

/// Without a desktop dialog the path prompt is a file browser: it lists the folder's
/// subfolders and the files of the purpose's kinds, goes into a folder on a click, and puts a
/// file in the path field on a click; recent files are offered.
#[test]
fn the_in_window_file_browser_lists_folders_and_opens_a_file() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("sub")).unwrap();
    std::fs::write(dir.path().join("notes.txt"), "not a scene").unwrap();
    let scene_path = dir.path().join("sub").join("room.toml");
    std::fs::write(
        &scene_path,
        penumbra_core::scene::scene_to_toml(&small_seed(), "test").expect("writes"),
    )
    .unwrap();
    let listing = penumbra::app::files::list_dir(dir.path(), &["toml"]).unwrap();
    assert_eq!(
        listing,
        vec![penumbra::app::files::Entry {
            name: "sub".into(),
            is_dir: true
        }],
        "folders and matching files only"
    );
    let mut h = harness(PenumbraApp::new(small_seed(), None, 1));
    h.step();
    h.state_mut().files.request(
        penumbra::app::files::Purpose::Open,
        dir.path().join("missing.toml"),
    );
    h.step();
    h.step();
    assert!(h.query_by_label_contains("Folder:").is_some());
    h.get_by_label("sub/").click();
    h.step();
    h.step();
    h.get_by_label("room.toml").click();
    h.step();
    h.step();
    assert_eq!(
        h.get_by_label("Path:").value().unwrap_or_default(),
        scene_path.display().to_string(),
        "a click puts the file in the field (a double click opens it)"
    );
    h.get_by_label("Open").click();
    h.step();
    until_loaded(&mut h);
    assert!(h.state().error.is_none(), "{:?}", h.state().error);
    assert_eq!(h.state().model.path.as_deref(), Some(scene_path.as_path()));
    let recent = &h.state().files.recent;
    assert_eq!(recent.first(), Some(&scene_path.canonicalize().unwrap()));
    // The next prompt offers it.
    h.state_mut().files.request(
        penumbra::app::files::Purpose::Open,
        dir.path().to_path_buf(),
    );
    h.step();
    h.step();
    assert!(h.query_by_label_contains("Recent:").is_some());
    settle(&mut h);
}

/// "Render final" renders the scene as it is at the chosen sample count into a file in the
/// background, leaving the preview alone, and the file equals `penumbra render`'s with the
/// same settings, bit for bit.
#[test]
fn render_final_writes_what_the_command_line_renders_and_leaves_the_preview() {
    let dir = tempfile::tempdir().unwrap();
    let (scene_path, app) = opened_small_seed(dir.path());
    let mut h = harness(app);
    settle(&mut h);
    let g0 = h.state().bridge.generation();
    let shown = h.state().view.shown.clone();
    h.get_by_label("Render final…").click();
    h.step();
    h.step();
    h.state_mut().final_spp = 6;
    let out = dir.path().join("final.exr");
    h.state_mut()
        .files
        .request(penumbra::app::files::Purpose::RenderFinal, out.clone());
    h.step();
    h.step();
    h.get_by_label("Save").click();
    h.step();
    let notice = h
        .state_mut()
        .final_render
        .as_mut()
        .expect("started")
        .wait()
        .expect("rendered");
    assert!(notice.contains("6 spp"), "{notice}");
    let progress = h.state().final_render.as_ref().map(|f| f.progress());
    assert_eq!(progress, Some(1.0), "every planned sample counted once");
    h.step();
    assert_eq!(
        h.state().bridge.generation(),
        g0,
        "the preview was left alone"
    );
    assert_eq!(h.state().view.shown, shown);

    let s = &h.state().model.settings;
    let cli_exr = dir.path().join("cli.exr");
    let status = std::process::Command::new(env!("CARGO_BIN_EXE_penumbra"))
        .arg("render")
        .arg(&scene_path)
        .arg("-o")
        .arg(dir.path().join("cli.png"))
        .arg("--exr")
        .arg(&cli_exr)
        .args(["--spp", "6", "--threads", "2"])
        .args(["--noise-threshold", &s.noise_threshold.to_string()])
        .args(["--min-spp", &s.min_spp.to_string()])
        .output()
        .expect("runs");
    assert!(
        status.status.success(),
        "{}",
        String::from_utf8_lossy(&status.stderr)
    );
    let (_, _, a) = penumbra_core::image_io::read_exr(&out).unwrap();
    let (_, _, b) = penumbra_core::image_io::read_exr(&cli_exr).unwrap();
    assert_eq!(a, b, "bit for bit");
}

/// Shift+drag on the image draws a render region: the new job traces only the tiles that meet
/// it, the region's pixels equal those of a full render with the same settings, and "Clear
/// region" renders the whole image again.
#[test]
fn a_shift_drag_region_renders_only_there_and_equals_the_full_render() {
    use penumbra::app::view::region_of;
    assert_eq!(
        region_of((3.2, 9.9), (1.5, 4.0)).map(|r| (r.x0, r.y0, r.w, r.h)),
        Some((1, 4, 3, 6))
    );
    assert_eq!(
        region_of((3.0, 3.0), (3.5, 9.0)),
        None,
        "no whole pixel wide"
    );
    let mut h = harness(PenumbraApp::new(small_seed(), None, 1));
    settle(&mut h);
    let full = h.state().bridge.display().to_vec();
    let rect = h.state().view.image_rect.expect("drawn");
    let (w, hh) = h.state().bridge.size();
    let at = |fx: f32, fy: f32| rect.min + egui::vec2(rect.width() * fx, rect.height() * fy);
    let (a, b) = (at(0.05, 0.1), at(0.3, 0.4));
    h.event(egui::Event::ModifiersChanged(egui::Modifiers::SHIFT));
    h.event(egui::Event::PointerMoved(a));
    h.event(egui::Event::PointerButton {
        pos: a,
        button: egui::PointerButton::Primary,
        pressed: true,
        modifiers: egui::Modifiers::SHIFT,
    });
    h.step();
    for i in 1..=5 {
        let t = i as f32 / 5.0;
        h.event(egui::Event::PointerMoved(a + (b - a) * t));
        h.step();
    }
    h.event(egui::Event::PointerButton {
        pos: b,
        button: egui::PointerButton::Primary,
        pressed: false,
        modifiers: egui::Modifiers::SHIFT,
    });
    h.step();
    h.event(egui::Event::ModifiersChanged(egui::Modifiers::NONE));
    h.step();
    let region = h.state().model.region.expect("a region was drawn");
    assert!(
        region.x0 < w / 3 && region.w > 2 && region.h > 2,
        "{region:?}"
    );
    assert_eq!(
        h.state().model.scene.camera,
        small_seed().camera,
        "drawing a region does not orbit"
    );
    // Forget the old image, so every pixel shown comes from the region's job.
    settle(&mut h);
    let b2 = &h.state().bridge;
    let mut traced_outside_tiles = 0;
    for y in 0..hh {
        for x in 0..w {
            let i = (y * w + x) as usize;
            let p = penumbra_core::render::Tile {
                x0: x,
                y0: y,
                w: 1,
                h: 1,
            };
            if region.meets(&p) {
                assert_eq!(b2.display()[i], full[i], "({x}, {y})");
            }
            let tile = penumbra_core::render::Tile {
                x0: x / 32 * 32,
                y0: y / 32 * 32,
                w: 32,
                h: 32,
            };
            if !tile.meets(&region) && b2.job_samples(x, y) > 0 {
                traced_outside_tiles += 1;
            }
        }
    }
    assert_eq!(
        traced_outside_tiles, 0,
        "only the region's tiles were traced"
    );
    h.get_by_label("Clear region").click();
    h.step();
    assert!(h.state().model.region.is_none());
    settle(&mut h);
    assert_eq!(
        h.state().bridge.display(),
        &full[..],
        "the whole image again"
    );
}

/// What reaches the renderer: each texture's filtering as its last update set it.
#[derive(Clone, Default)]
struct FilterRecorder(
    std::sync::Arc<std::sync::Mutex<Vec<(egui::TextureId, egui::TextureOptions)>>>,
);

impl egui_kittest::TestRenderer for FilterRecorder {
    fn handle_delta(&mut self, delta: &mut egui::TexturesDelta) {
        let mut seen = self.0.lock().unwrap();
        for (id, deltas) in delta.set.drain() {
            if let Some(d) = deltas.last() {
                seen.retain(|(i, _)| *i != id);
                seen.push((id, d.options));
            }
        }
        delta.free.clear();
    }
}

/// The texture uploaded for the image is filtered as the scale it is shown at asks: linear at
/// Fit's fractional factors (nearest sampling would repeat rows and stair-step edges), with
/// mipmaps where the image is shown smaller, and nearest from 2x up, where pixels stay crisp;
/// read from the texture updates the renderer receives.
#[test]
fn the_image_texture_is_filtered_for_the_scale_it_is_shown_at() {
    use egui::TextureFilter::{Linear, Nearest};
    let dir = tempfile::tempdir().unwrap();
    let scene_path = dir.path().join("wide.toml");
    let mut scene = small_seed();
    scene.camera.width = 300;
    scene.camera.height = 200;
    scene.defaults.spp = 1;
    std::fs::write(
        &scene_path,
        penumbra_core::scene::scene_to_toml(&scene, "test").expect("writes"),
    )
    .unwrap();
    let mut app = PenumbraApp::new(seed_scene(), None, 1);
    app.open_and_wait(&scene_path);
    app.files.mode = DialogMode::PathField;
    let recorder = FilterRecorder::default();
    let mut h = Harness::builder()
        .with_size([1400.0, 900.0])
        .with_accessibility_check(false)
        .renderer(recorder.clone())
        .build_ui_state(|ui, app: &mut PenumbraApp| app.ui(ui), app);
    settle(&mut h);
    let mut seen = (false, false, false);
    for size in [
        [1400.0, 900.0],
        [760.0, 560.0],
        [560.0, 420.0],
        [450.0, 330.0],
        [1100.0, 760.0],
    ] {
        h.set_size(egui::vec2(size[0], size[1]));
        for _ in 0..3 {
            h.step();
        }
        let scale = h.state().view.screen_scale;
        let id = h.state().view.texture_id().expect("the image is a texture");
        let o = recorder
            .0
            .lock()
            .unwrap()
            .iter()
            .find(|(i, _)| *i == id)
            .map(|(_, o)| *o)
            .expect("uploaded");
        assert_eq!(o.minification, Linear, "at {scale}");
        if scale >= 2.0 {
            assert_eq!(
                (o.magnification, o.mipmap_mode),
                (Nearest, None),
                "at {scale}"
            );
            seen.0 = true;
        } else if scale >= 1.0 {
            assert_eq!(
                (o.magnification, o.mipmap_mode),
                (Linear, None),
                "at {scale}"
            );
            seen.1 = true;
        } else {
            assert_eq!(o.mipmap_mode, Some(Linear), "at {scale}");
            seen.2 = true;
        }
    }
    assert_eq!(seen, (true, true, true), "each regime shown once at least");
}

/// A material's color picker shows the albedo as the material holds it, linear RGB floats
/// (not 0-255 bytes), and the ks label keeps its width while its value changes, so the panel
/// and the image beside it stay put.
#[test]
fn color_pickers_show_linear_floats_and_ks_labels_keep_their_width() {
    use egui_kittest::kittest::NodeT;
    let mut h = settled_small_seed();
    assert_eq!(
        h.ctx.global_style().visuals.numeric_color_space,
        egui::style::NumericColorSpace::Linear
    );
    let a = h.state().model.scene.materials[0].albedo;
    let ks_width = |h: &Harness<'_, PenumbraApp>| {
        h.get_all_by_role(egui::accesskit::Role::SpinButton)
            .chain(h.get_all_by_role(egui::accesskit::Role::Slider))
            .filter(|n| n.accesskit_node().label().is_some_and(|l| l == "ks"))
            .map(|n| n.rect().width())
            .next()
            .expect("a ks slider")
    };
    let w0 = ks_width(&h);
    h.state_mut().model.scene.materials[0].ks = 0.0;
    h.step();
    h.step();
    assert_eq!(ks_width(&h), w0, "the ks slider keeps its width at 0");
    // The picker: the first color button (the first material's) opens it.
    let buttons: Vec<_> = h
        .get_all_by_role(egui::accesskit::Role::ColorWell)
        .map(|n| n.rect().center())
        .collect();
    assert!(!buttons.is_empty(), "color buttons");
    h.event(egui::Event::PointerMoved(buttons[0]));
    h.event(egui::Event::PointerButton {
        pos: buttons[0],
        button: egui::PointerButton::Primary,
        pressed: true,
        modifiers: egui::Modifiers::NONE,
    });
    h.event(egui::Event::PointerButton {
        pos: buttons[0],
        button: egui::PointerButton::Primary,
        pressed: false,
        modifiers: egui::Modifiers::NONE,
    });
    h.step();
    h.step();
    let want = format!("R {:.2}", a.x);
    let shown: Vec<String> = h
        .get_all_by_role(egui::accesskit::Role::SpinButton)
        .filter_map(|n| n.accesskit_node().value().map(|v| v.to_string()))
        .collect();
    assert!(
        shown.iter().any(|v| v.starts_with(&want)),
        "the picker shows {want}…: {shown:?}"
    );
}

/// The side panel scrolls: in a short window its last buttons (Reset, Reset camera) lie below
/// the window at first and come into view with the mouse wheel over the panel.
#[test]
fn the_side_panel_scrolls_to_its_last_buttons_in_a_short_window() {
    let mut h = settled_small_seed();
    let height = 420.0;
    h.set_size(egui::vec2(1000.0, height));
    h.step();
    h.step();
    let reset_top = |h: &Harness<'_, PenumbraApp>| h.get_by_label("Reset camera").rect().top();
    assert!(reset_top(&h) > height, "below the window at first");
    for _ in 0..20 {
        h.event(egui::Event::PointerMoved(egui::pos2(100.0, 200.0)));
        h.event(egui::Event::MouseWheel {
            unit: egui::MouseWheelUnit::Point,
            delta: egui::vec2(0.0, -120.0),
            modifiers: egui::Modifiers::NONE,
            phase: egui::TouchPhase::Move,
            source: egui::MouseWheelSource::Wheel,
        });
        h.step();
    }
    h.step();
    assert!(reset_top(&h) < height - 40.0, "scrolled into view");
}

/// While a scene loads, a window says so with a spinner and a Cancel button; cancelling keeps
/// the current scene and says so. (The scene file is a named pipe that nobody writes yet, so
/// the load is still under way whatever the machine's speed.)
#[cfg(unix)]
#[test]
fn a_loading_scene_shows_progress_and_cancel_keeps_the_current_scene() {
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("slow.toml");
    let made = std::process::Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .expect("mkfifo runs");
    assert!(made.success());
    let mut h = settled_small_seed();
    let name = h.state().model.scene.name.clone();
    let g0 = h.state().bridge.generation();
    h.input_mut()
        .dropped_files
        .push(std::sync::Arc::new(Dropped(fifo.clone())));
    h.step();
    h.step();
    assert!(h.state().loader.busy());
    assert!(
        h.query_by_label_contains("slow.toml").is_some(),
        "names the file"
    );
    h.get_by_label("Cancel").click();
    h.step();
    h.step();
    assert!(!h.state().loader.busy());
    assert!(h.query_by_label("Cancel").is_none(), "the window closed");
    let notice = h.state().notice.clone().unwrap_or_default();
    assert!(notice.contains("loading cancelled"), "{notice}");
    assert_eq!(h.state().model.scene.name, name, "the current scene stays");
    assert_eq!(h.state().bridge.generation(), g0, "and its render");
    // Let the abandoned reader finish: the pipe's writer opens and closes it.
    drop(std::fs::OpenOptions::new().write(true).open(&fifo));
}

/// The noise plot stays hidden until it has a point (an empty axis says nothing), then shows.
#[test]
fn the_noise_plot_shows_only_once_it_has_a_point() {
    use penumbra::app::bridge::JobStats;
    let height = |history: Vec<[f64; 2]>| {
        let stats = JobStats {
            noise_history: history,
            ..JobStats::default()
        };
        let mut h = Harness::builder().with_size([800.0, 300.0]).build_ui_state(
            |ui, (bar, stats, used): &mut (StatusBar, JobStats, f32)| {
                bar.ui(ui, stats);
                *used = ui.min_rect().height();
            },
            (StatusBar { show_plot: true }, stats, 0.0),
        );
        h.step();
        h.state().2
    };
    let empty = height(Vec::new());
    let one = height(vec![[0.5, 0.02]]);
    assert!(empty < 40.0, "one line of status: {empty}");
    assert!(one > empty + 60.0, "the plot below it: {one} vs {empty}");
}
