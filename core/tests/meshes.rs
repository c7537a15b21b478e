//! `[[meshes]]` in scene files: the three formats give the same scene, transforms place the
//! mesh, file materials join the scene's, emissive triangles light it, degenerate triangles are
//! dropped and counted, subdividing a mesh changes no image, and every bad input is an error
//! that names the scene file and the mesh.

use glam::{DVec3, Vec3};
use penumbra_core::render::{RenderSettings, render_image};
use penumbra_core::scene::import::write::{GlbMaterial, glb, obj, ply, ply_ascii, ply_with};
use penumbra_core::scene::procedural::{bunny, subdivide};
use penumbra_core::scene::{
    LightMode, Scene, ShadingModel, TriangleMesh, load_scene_file, scene_to_toml_in,
};
use std::path::Path;

/// The seed room's floor and a point light, and `extra` (a `[[meshes]]` entry, say).
fn scene_text(extra: &str) -> String {
    format!(
        r#"
[camera]
eye = [0.0, 1.0, 3.0]
look_at = [0.0, 0.3, 0.0]
vfov_deg = 50.0
width = 48
height = 36
[materials.floor]
albedo = [0.5, 0.5, 0.5]
[materials.given]
albedo = [0.2, 0.4, 0.6]
ks = 0.25
[[triangles]]
material = "floor"
v = [[-5.0, 0.0, -5.0], [-5.0, 0.0, 5.0], [5.0, 0.0, 5.0]]
[[triangles]]
material = "floor"
v = [[-5.0, 0.0, -5.0], [5.0, 0.0, 5.0], [5.0, 0.0, -5.0]]
[[point_lights]]
position = [0.5, 2.5, 1.0]
intensity = 4.0
{extra}
"#
    )
}

fn write(dir: &Path, name: &str, bytes: &[u8]) {
    std::fs::write(dir.join(name), bytes).expect("writes the test file");
}

fn load(dir: &Path, extra: &str) -> Result<Scene, String> {
    write(dir, "scene.toml", scene_text(extra).as_bytes());
    load_scene_file(&dir.join("scene.toml")).map_err(|e| e.to_string())
}

fn mesh_entry(file: &str, more: &str) -> String {
    format!("[[meshes]]\nfile = \"{file}\"\n{more}\n")
}

/// The bunny with its vertices already at `f32` precision (what every format stores).
fn bunny32() -> TriangleMesh {
    bunny().mapped(|p| p.as_vec3().as_dvec3())
}

#[test]
fn obj_ply_and_glb_of_one_mesh_give_the_same_scene() {
    let dir = tempfile::tempdir().expect("temp dir");
    let m = bunny32();
    write(dir.path(), "b.obj", obj(&m, None).as_bytes());
    write(dir.path(), "b.ply", &ply(&m));
    write(dir.path(), "be.ply", &ply_with(&m, true));
    write(dir.path(), "a.ply", ply_ascii(&m).as_bytes());
    write(dir.path(), "b.glb", &glb(&m, None));
    let place = "material = \"given\"\nscale = 1.5\nrotate_deg = [10.0, 20.0, 30.0]\ntranslate = [0.1, 0.0, -0.2]";
    let surfaces = |file: &str| -> Vec<([DVec3; 3], u32)> {
        let s = load(dir.path(), &mesh_entry(file, place)).expect(file);
        assert_eq!(s.meshes.len(), 1);
        s.surfaces().collect()
    };
    let want = surfaces("b.obj");
    assert!(want.len() > 3000);
    for f in ["b.ply", "be.ply", "a.ply", "b.glb"] {
        assert!(surfaces(f) == want, "{f} differs from the OBJ");
    }
}

#[test]
fn transforms_scale_then_rotate_x_y_z_then_translate() {
    let dir = tempfile::tempdir().expect("temp dir");
    write(dir.path(), "t.obj", b"v 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\n");
    let s = load(
        dir.path(),
        &mesh_entry(
            "t.obj",
            "scale = 2.0\nrotate_deg = [0.0, 90.0, 0.0]\ntranslate = [10.0, 20.0, 30.0]",
        ),
    )
    .expect("loads");
    let t = s.meshes[0].mesh.triangle(0);
    // x -> 2x -> (about y by 90 degrees: x -> -z) -> + translation.
    let want = [
        DVec3::new(10.0, 20.0, 28.0),
        DVec3::new(10.0, 22.0, 30.0),
        DVec3::new(12.0, 20.0, 30.0),
    ];
    for (a, b) in t.iter().zip(want) {
        assert!((*a - b).length() < 1e-12, "{a} vs {b}");
    }
    // Rotations compose x first: (0, 1, 0) about x by 90 -> (0, 0, 1), then about z: stays.
    let s = load(
        dir.path(),
        &mesh_entry("t.obj", "rotate_deg = [90.0, 0.0, 90.0]"),
    )
    .expect("loads");
    let t = s.meshes[0].mesh.triangle(0);
    assert!(
        (t[1] - DVec3::new(0.0, 0.0, 1.0)).length() < 1e-12,
        "{}",
        t[1]
    );
    assert!(
        (t[0] - DVec3::new(0.0, 1.0, 0.0)).length() < 1e-12,
        "{}",
        t[0]
    );
}

#[test]
fn file_materials_join_the_scene_and_a_scene_material_of_that_name_sets_them() {
    let dir = tempfile::tempdir().expect("temp dir");
    write(
        dir.path(),
        "m.mtl",
        b"newmtl fur\nKd 0.9 0.8 0.7\nnewmtl glass\nKd 0.1 0.1 0.1\nKs 1 1 1\nillum 3\n",
    );
    write(
        dir.path(),
        "m.obj",
        b"mtllib m.mtl\nv 0 0.5 0\nv 1 0.5 0\nv 0 1.5 0\nv 1 1.5 0\nusemtl fur\nf 1 2 3\nusemtl glass\nf 2 4 3\n",
    );
    let s = load(dir.path(), &mesh_entry("m.obj", "")).expect("loads");
    let fur = s.material_index("m.obj:fur").expect("fur joins the scene");
    let glass = s
        .material_index("m.obj:glass")
        .expect("glass joins the scene");
    assert_eq!(s.materials[fur].albedo, Vec3::new(0.9, 0.8, 0.7));
    assert_eq!(s.materials[glass].ks, 1.0);
    assert_eq!(s.meshes[0].materials, vec![fur as u32, glass as u32]);
    // A scene material of the same name sets the file material's values.
    let text = scene_text(&mesh_entry("m.obj", "")).replace(
        "[materials.given]",
        "[materials.\"m.obj:fur\"]\nalbedo = [0.1, 0.2, 0.3]\n[materials.given]",
    );
    write(dir.path(), "scene.toml", text.as_bytes());
    let s = load_scene_file(&dir.path().join("scene.toml")).expect("loads");
    let fur = s.material_index("m.obj:fur").expect("fur");
    assert_eq!(s.materials[fur].albedo, Vec3::new(0.1, 0.2, 0.3));
    // Schemes may name file materials.
    let text = format!(
        "{}\n[schemes.s]\n\"m.obj:glass\" = {{ albedo = [1.0, 0.0, 0.0], ks = 0.0 }}\n",
        scene_text(&mesh_entry("m.obj", ""))
    );
    write(dir.path(), "scene.toml", text.as_bytes());
    let mut s = load_scene_file(&dir.path().join("scene.toml")).expect("loads");
    assert!(s.apply_scheme("s"));
    let glass = s.material_index("m.obj:glass").expect("glass");
    assert_eq!(s.materials[glass].albedo, Vec3::X);
}

#[test]
fn emissive_file_triangles_light_the_scene() {
    let dir = tempfile::tempdir().expect("temp dir");
    // A downward-facing emissive square above the floor, and no other light.
    let lamp = TriangleMesh {
        positions: vec![
            DVec3::new(-0.5, 2.0, -0.5),
            DVec3::new(0.5, 2.0, -0.5),
            DVec3::new(0.5, 2.0, 0.5),
            DVec3::new(-0.5, 2.0, 0.5),
        ],
        indices: vec![[0, 1, 2], [0, 2, 3]],
    };
    let mat = GlbMaterial {
        name: "lamp".into(),
        base_color: [0.0; 3],
        metallic: 0.0,
        roughness: 1.0,
        emissive: [5.0, 5.0, 5.0],
    };
    write(dir.path(), "lamp.glb", &glb(&lamp, Some(&mat)));
    let text = scene_text(&mesh_entry("lamp.glb", "")).replace(
        "[[point_lights]]\nposition = [0.5, 2.5, 1.0]\nintensity = 4.0\n",
        "",
    );
    write(dir.path(), "scene.toml", text.as_bytes());
    let s = load_scene_file(&dir.path().join("scene.toml")).expect("loads");
    assert_eq!(
        s.area_lights.len(),
        1,
        "the emissive triangles are an area light"
    );
    assert_eq!(s.area_lights[0].triangles.len(), 2);
    assert_eq!(s.area_lights[0].from_mesh, Some(0));
    assert_eq!(s.meshes[0].mesh.indices.len(), 0, "and no surface");
    assert_eq!(s.defaults.light, LightMode::Area);
    let mut st = RenderSettings::from_scene(&s);
    st.model = ShadingModel::Physical;
    st.spp = 1;
    st.light_samples = 4;
    let img = render_image(&s, &st, 1).mean();
    let centre = img[(st.height as usize * 3 / 4) * st.width as usize + st.width as usize / 2];
    assert!(centre.x > 0.01, "the floor below the lamp is lit: {centre}");
    // The written scene keeps the mesh, not its light as an [[area_lights]] entry.
    let text = scene_to_toml_in(&s, "copy", dir.path()).expect("writes");
    assert!(!text.contains("[[area_lights]]"), "{text}");
    assert!(text.contains("file = \"lamp.glb\""), "{text}");
}

#[test]
fn degenerate_triangles_are_dropped_and_counted() {
    let dir = tempfile::tempdir().expect("temp dir");
    write(
        dir.path(),
        "d.obj",
        b"v 0 0 0\nv 1 0 0\nv 0 1 0\nv 2 0 0\nf 1 2 3\nf 1 2 4\nf 1 1 2\n",
    );
    let s = load(dir.path(), &mesh_entry("d.obj", "")).expect("loads");
    assert_eq!(s.meshes[0].mesh.indices.len(), 1);
    assert!(
        s.warnings
            .iter()
            .any(|w| w.contains("2 degenerate (zero-area) triangles dropped")),
        "{:?}",
        s.warnings
    );
}

/// Every surface triangle with its material's name and values.
fn named_surfaces(s: &Scene) -> Vec<([DVec3; 3], String, Vec3, f32)> {
    s.surfaces()
        .map(|(v, m)| {
            let m = &s.materials[m as usize];
            (v, m.name.clone(), m.albedo, m.ks)
        })
        .collect()
}

#[test]
fn saved_scenes_refer_to_the_model_file_and_load_back() {
    let dir = tempfile::tempdir().expect("temp dir");
    std::fs::create_dir(dir.path().join("models")).expect("dir");
    write(&dir.path().join("models"), "b.ply", &ply(&bunny32()));
    let s = load(dir.path(), &mesh_entry("models/b.ply", "scale = 0.5")).expect("loads");
    let text = scene_to_toml_in(&s, "copy", dir.path()).expect("writes");
    assert!(text.contains("file = \"models/b.ply\""), "{text}");
    write(dir.path(), "copy.toml", text.as_bytes());
    let back = load_scene_file(&dir.path().join("copy.toml")).expect("loads back");
    // The file's materials are written as scene materials (their values may have been
    // edited), so indices may move; the triangles and their materials' names stay.
    assert!(named_surfaces(&back) == named_surfaces(&s));
    // From another folder the file is named by its absolute path.
    let other = tempfile::tempdir().expect("temp dir");
    let text = scene_to_toml_in(&s, "copy", other.path()).expect("writes");
    write(other.path(), "copy.toml", text.as_bytes());
    let back = load_scene_file(&other.path().join("copy.toml")).expect("loads from elsewhere");
    assert!(named_surfaces(&back) == named_surfaces(&s));
}

/// Midpoint subdivision keeps the surface, so the image stays (to the rounding of the new
/// vertices and of the hit points on smaller triangles).
#[test]
fn a_mesh_and_its_subdivision_render_the_same_image() {
    let dir = tempfile::tempdir().expect("temp dir");
    let m = bunny32();
    write(dir.path(), "b.ply", &ply(&m));
    write(dir.path(), "s.ply", &ply(&subdivide(&m, 2)));
    let place = "material = \"given\"\nscale = 2.0\ntranslate = [0.0, 0.0, 0.5]";
    let image = |file: &str| {
        let s = load(dir.path(), &mesh_entry(file, place)).expect(file);
        let mut st = RenderSettings::from_scene(&s);
        st.pixel_center = true;
        st.spp = 1;
        st.model = ShadingModel::Physical;
        (s.surface_count(), render_image(&s, &st, 2).mean())
    };
    let (n1, a) = image("b.ply");
    let (n2, b) = image("s.ply");
    assert!(n2 > 15 * (n1 - 2), "{n1} -> {n2} triangles");
    let (mut num, mut den, mut differ) = (0.0f64, 0.0f64, 0usize);
    for (x, y) in a.iter().zip(&b) {
        let d = (*x - *y).abs().max_element() as f64;
        num += d * d;
        den += (y.max_element() as f64).powi(2);
        differ += (d > 1e-3 * y.max_element().max(1e-3) as f64) as usize;
    }
    let rel = (num / den).sqrt();
    assert!(rel < 1e-3, "relative difference {rel}");
    // Only the odd pixel whose centre ray lands exactly on a silhouette may differ visibly.
    assert!(
        differ <= a.len() / 200,
        "{differ} of {} pixels differ",
        a.len()
    );
}

#[test]
fn bad_mesh_entries_are_errors_naming_the_scene_and_the_problem() {
    let dir = tempfile::tempdir().expect("temp dir");
    write(
        dir.path(),
        "ok.obj",
        b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
    );
    write(
        dir.path(),
        "png.obj",
        &[0x89, b'P', b'N', b'G', 13, 10, 26, 10, 0, 0],
    );
    write(
        dir.path(),
        "nan.obj",
        b"v 0 0 0\nv 1 nan 0\nv 0 1 0\nf 1 2 3\n",
    );
    write(
        dir.path(),
        "idx.obj",
        b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n",
    );
    write(dir.path(), "x.stl", b"solid x\n");
    write(dir.path(), "bad.glb", b"glTF\x02\0\0\0garbage");
    let cases: [(&str, &[&str]); 9] = [
        (
            r#"file = "missing.obj""#,
            &["scene.toml:", "missing.obj", "cannot read"],
        ),
        (r#"file = "png.obj""#, &["png.obj", "not UTF-8"]),
        (r#"file = "nan.obj""#, &["nan.obj:2", "non-finite"]),
        (r#"file = "idx.obj""#, &["idx.obj:4", "vertex 9"]),
        (r#"file = "x.stl""#, &["x.stl", "not a model file"]),
        (r#"file = "bad.glb""#, &["bad.glb", "glTF"]),
        (
            "file = \"ok.obj\"\nmaterial = \"nope\"",
            &["scene.toml:", "unknown material \"nope\""],
        ),
        (
            "file = \"ok.obj\"\nscale = -1.0",
            &["scene.toml:", "scale must be"],
        ),
        (
            "file = \"ok.obj\"\nspin = 3",
            &["scene.toml:", "unknown field"],
        ),
    ];
    for (entry, want) in cases {
        let e = load(dir.path(), &format!("[[meshes]]\n{entry}\n")).expect_err(entry);
        for w in want {
            assert!(e.contains(w), "{entry}: {e:?} lacks {w:?}");
        }
    }
}

/// A model opened on its own gets a floor under it, a square light above it sized to it, and
/// a camera that sees all of its bounding sphere; the render shows the lit model.
#[test]
fn a_model_opened_alone_is_framed_lit_and_on_a_floor() {
    use penumbra_core::scene::{FLOOR_MATERIAL, open_scene};
    let dir = tempfile::tempdir().expect("temp dir");
    // Far from the origin and large, so nothing depends on the model's placement or size.
    let m = bunny32().mapped(|p| p * 40.0 + DVec3::new(1e4, -300.0, 50.0));
    write(dir.path(), "far.ply", &ply(&m));
    let s = open_scene(&dir.path().join("far.ply")).expect("opens");
    let (lo, hi) = m
        .positions
        .iter()
        .fold((DVec3::INFINITY, DVec3::NEG_INFINITY), |(a, b), p| {
            (a.min(p.as_vec3().as_dvec3()), b.max(p.as_vec3().as_dvec3()))
        });
    let (c, r) = ((lo + hi) * 0.5, (hi - lo).length() * 0.5);
    assert_eq!(s.meshes.len(), 1);
    let floor = s.material_index(FLOOR_MATERIAL).expect("a floor") as u32;
    for t in s.triangles.iter().filter(|t| t.material == floor) {
        assert!(t.v.iter().all(|v| (v.y - lo.y).abs() < 1e-9));
        assert!(
            (t.v[1] - t.v[0]).cross(t.v[2] - t.v[0]).y > 0.0,
            "the floor faces up"
        );
    }
    let light = &s.area_lights[0];
    for t in &light.triangles {
        assert!(t.iter().all(|v| v.y > hi.y), "the light is above the model");
        assert!((t[1] - t[0]).cross(t[2] - t[0]).y < 0.0, "and faces down");
    }
    // The bounding sphere is inside the view cone.
    let cam = &s.camera;
    let half = (cam.vfov_deg.to_radians() * 0.5).sin();
    let d = c - cam.eye;
    assert!((cam.look_at - c).length() < 1e-9 * r.max(1.0) * 1e4);
    assert!(r / d.length() < half, "{} vs {half}", r / d.length());
    // Lit: the image's centre (the model) is bright, nothing is NaN.
    let mut st = RenderSettings::from_scene(&s);
    (st.width, st.height, st.spp, st.light_samples) = (40, 30, 1, 4);
    st.pixel_center = true;
    let img = render_image(&s, &st, 2).mean();
    assert!(img.iter().all(|p| p.is_finite()));
    let centre = img[15 * 40 + 20];
    assert!(centre.max_element() > 0.05, "{centre}");
}

#[test]
fn opening_a_broken_model_names_it() {
    use penumbra_core::scene::open_scene;
    let dir = tempfile::tempdir().expect("temp dir");
    write(
        dir.path(),
        "bad.ply",
        b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nend_header\n1\n",
    );
    let e = open_scene(&dir.path().join("bad.ply"))
        .expect_err("broken")
        .to_string();
    assert!(e.contains("bad.ply"), "{e}");
    write(
        dir.path(),
        "flat.obj",
        b"v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n",
    );
    let e = open_scene(&dir.path().join("flat.obj"))
        .expect_err("degenerate only")
        .to_string();
    assert!(e.contains("flat.obj") && e.contains("no triangles"), "{e}");
}
