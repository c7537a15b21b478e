//! Bad input against the real binary: every case exits with status 1 (clap's usage errors with
//! 2), prints one clear `penumbra: error: ...` line naming what is wrong, never panics, and
//! leaves no partial output file.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn penumbra(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_penumbra"))
        .args(args)
        .output()
        .expect("the binary runs")
}

fn seed_scene() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/seed.toml")
}

/// Asserts a clean failure whose stderr contains every one of `needles`.
fn fails_with(out: &Output, code: i32, needles: &[&str]) {
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(code), "stderr: {err}");
    assert!(!err.contains("panicked"), "panic: {err}");
    for n in needles {
        assert!(err.contains(n), "{n:?} not in stderr: {err}");
    }
}

fn files_in(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
        .collect();
    v.sort();
    v
}

#[test]
fn huge_sizes_are_refused_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    let out_png = dir.path().join("o.png");
    let scene = seed_scene();
    let (scene, png) = (scene.to_str().unwrap(), out_png.to_str().unwrap());
    let cases: [(&[&str], &str); 6] = [
        (&["--width", "100000", "--height", "100000"], "too large"),
        (&["--width", "0"], "at least 1"),
        (&["--spp", "4000000000"], "--spp must be between 1 and"),
        (&["--light-samples", "100000000"], "--light-samples must be"),
        (&["--max-depth", "1000"], "--max-depth must be at most"),
        (&["--ks-all", "nan"], "--ks-all must lie in [0, 1]"),
    ];
    for (extra, needle) in cases {
        let mut args = vec!["render", scene, "-o", png];
        args.extend_from_slice(extra);
        fails_with(&penumbra(&args), 1, &[needle]);
    }
    // Values that do not fit the option's type are clap usage errors.
    let out = penumbra(&["render", scene, "-o", png, "--width", "99999999999"]);
    fails_with(&out, 2, &["--width"]);
    assert!(files_in(dir.path()).is_empty());
}

#[test]
fn huge_sizes_in_the_scene_file_are_refused_with_their_line() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(seed_scene()).unwrap();
    let (line, _) = text
        .lines()
        .enumerate()
        .find(|(_, l)| l.trim_start().starts_with("width"))
        .expect("the seed scene sets a width");
    let lines: Vec<String> = text
        .lines()
        .enumerate()
        .map(|(i, l)| {
            if i == line {
                "width = 1000000000".to_string()
            } else {
                l.to_string()
            }
        })
        .collect();
    let p = dir.path().join("big.toml");
    std::fs::write(&p, lines.join("\n")).unwrap();
    let out = penumbra(&["render", p.to_str().unwrap(), "-o", "x.png"]);
    let at = format!("big.toml:{}:", line + 1);
    fails_with(
        &out,
        1,
        &[
            &at,
            "camera.width must be between 1 and 16384, got 1000000000",
        ],
    );
}

#[test]
fn unreadable_and_non_utf8_files_are_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("o.png");
    let png = png.to_str().unwrap();
    // Missing file.
    let missing = dir.path().join("missing.toml");
    fails_with(
        &penumbra(&["render", missing.to_str().unwrap(), "-o", png]),
        1,
        &["missing.toml: cannot read"],
    );
    // A folder.
    fails_with(
        &penumbra(&["render", dir.path().to_str().unwrap(), "-o", png]),
        1,
        &["is a directory"],
    );
    // Not UTF-8: the position of the first bad byte is given.
    let bin = dir.path().join("bin.toml");
    std::fs::write(&bin, b"name = \"ok\"\n\xff\xfe garbage\n").unwrap();
    fails_with(
        &penumbra(&["render", bin.to_str().unwrap(), "-o", png]),
        1,
        &["bin.toml:2:1: not a scene or model file: the file is not UTF-8 text"],
    );
    // An image opened as a scene is named for what it is.
    let images = tempfile::tempdir().unwrap();
    let img = images.path().join("snapshot.png");
    penumbra_core::image_io::write_png(&img, 2, 2, &[glam::Vec3::ONE; 4], 1.0, &[]).unwrap();
    fails_with(
        &penumbra(&["render", img.to_str().unwrap(), "-o", png]),
        1,
        &[
            "snapshot.png",
            "this is a PNG image, not a scene or model file",
        ],
    );
    // No read permission (meaningless as root, who reads anyway).
    let locked = dir.path().join("locked.toml");
    std::fs::copy(seed_scene(), &locked).unwrap();
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(&locked, std::fs::Permissions::from_mode(0o000)).unwrap();
    if std::fs::read(&locked).is_err() {
        fails_with(
            &penumbra(&["render", locked.to_str().unwrap(), "-o", png]),
            1,
            &["locked.toml: cannot read", "ermission denied"],
        );
    }
    std::fs::set_permissions(&locked, std::fs::Permissions::from_mode(0o644)).unwrap();
    let mut left = files_in(dir.path());
    left.retain(|f| !f.ends_with(".toml"));
    assert!(left.is_empty(), "{left:?}");
}

#[test]
fn export_to_a_missing_or_read_only_folder_fails_cleanly() {
    let dir = tempfile::tempdir().unwrap();
    let scene = seed_scene();
    let scene = scene.to_str().unwrap();
    let small = ["--width", "8", "--height", "6", "--spp", "1"];
    // Missing folder: refused before rendering.
    let p = dir.path().join("no/such/folder/o.png");
    let mut args = vec!["render", scene, "-o", p.to_str().unwrap()];
    args.extend_from_slice(&small);
    fails_with(&penumbra(&args), 1, &["does not exist"]);
    assert!(files_in(dir.path()).is_empty());
    // A folder nobody can create files in, even root: /proc.
    let mut args = vec!["render", scene, "-o", "/proc/penumbra-stress-test.png"];
    args.extend_from_slice(&small);
    fails_with(
        &penumbra(&args),
        1,
        &["/proc/penumbra-stress-test.png: cannot create a file in /proc"],
    );
    assert!(!Path::new("/proc/penumbra-stress-test.png").exists());
    // A read-only folder (only meaningful when not root).
    let ro = dir.path().join("ro");
    std::fs::create_dir(&ro).unwrap();
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(&ro, std::fs::Permissions::from_mode(0o555)).unwrap();
    if std::fs::write(ro.join("probe"), b"x").is_err() {
        let p = ro.join("o.png");
        let mut args = vec!["render", scene, "-o", p.to_str().unwrap()];
        args.extend_from_slice(&small);
        fails_with(&penumbra(&args), 1, &["cannot create a file in"]);
        assert!(files_in(&ro).is_empty());
    }
    std::fs::set_permissions(&ro, std::fs::Permissions::from_mode(0o755)).unwrap();
    // The EXR goes to a missing folder: refused up front, so not even the PNG is written.
    let png = dir.path().join("o.png");
    let exr = dir.path().join("nope/o.exr");
    let mut args = vec![
        "render",
        scene,
        "-o",
        png.to_str().unwrap(),
        "--exr",
        exr.to_str().unwrap(),
    ];
    args.extend_from_slice(&small);
    fails_with(&penumbra(&args), 1, &["does not exist"]);
    // An EXR name for the PNG output: refused, not written as a PNG under that name.
    let exr_out = dir.path().join("o.exr");
    let mut args = vec!["render", scene, "-o", exr_out.to_str().unwrap()];
    args.extend_from_slice(&small);
    fails_with(&penumbra(&args), 1, &["writes an 8-bit PNG", "--exr"]);
    // GI: only with the physical model, and never with an ambient term.
    let mut args = vec!["render", scene, "-o", png.to_str().unwrap(), "--gi", "path"];
    args.extend_from_slice(&small);
    fails_with(&penumbra(&args), 1, &["physical model only"]);
    args.extend_from_slice(&["--model", "physical", "--ambient", "0.1"]);
    fails_with(&penumbra(&args), 1, &["--ambient 0.1 with --gi"]);
    let mut left = files_in(dir.path());
    left.retain(|f| f != "ro");
    assert!(left.is_empty(), "{left:?}");
}

#[test]
fn stress_small_run_passes_and_json_is_keyed_by_intersector() {
    let out = penumbra(&["stress", "--rays", "3000", "--json", "--threads", "2"]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_str(&stdout).expect("valid JSON");
    for name in ["projected", "watertight"] {
        let f = &v[name];
        for key in [
            "leaks",
            "leak_rays",
            "acne",
            "acne_rays",
            "missed_near_hits",
            "near_hit_rays",
            "nan",
            "degenerate_rays",
            "panics",
            "samples_off_triangle",
            "light_samples",
            "image_max_rel_rmse",
            "nonfinite_dropped",
        ] {
            assert!(f[key].is_number(), "{name}.{key} missing: {stdout}");
        }
        assert!(f["leak_rays"].as_u64().unwrap() >= 3000);
        assert_eq!(f["nan"].as_u64(), Some(0));
        assert_eq!(f["panics"].as_u64(), Some(0));
        assert!(f["nonfinite_dropped"].as_u64().unwrap() > 0);
    }
    assert_eq!(v["watertight"]["leaks"].as_u64(), Some(0));
    let bad = penumbra(&["stress", "--rays", "0"]);
    fails_with(&bad, 1, &["--rays must be between 1 and"]);
}

/// Models on the command line: `render model.obj` renders a default scene around it (with the
/// file's warnings on stderr); a broken, missing, wrong-kind or index-out-of-range model is
/// one error line naming the file (and the line), and writes nothing.
#[test]
fn models_render_directly_and_broken_models_are_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let p = |n: &str| dir.path().join(n).to_str().unwrap().to_string();
    std::fs::write(
        p("tetra.obj"),
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nvt 0 0\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n",
    )
    .unwrap();
    let out = penumbra(&[
        "render",
        &p("tetra.obj"),
        "-o",
        &p("t.png"),
        "--width",
        "40",
        "--height",
        "30",
        "--spp",
        "1",
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(
        err.contains("warning: ") && err.contains("texture coordinates"),
        "{err}"
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("scene: 6 triangles"), "{stdout}");
    assert!(Path::new(&p("t.png")).exists());
    std::fs::write(p("idx.obj"), "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n").unwrap();
    std::fs::write(p("nan.ply"), "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 nan 0\n0 1 0\n3 0 1 2\n").unwrap();
    std::fs::write(p("fake.glb"), "not a glb").unwrap();
    std::fs::write(p("inf.obj"), "v 0 0 0\nv 1 inf 0\nv 0 1 0\nf 1 2 3\n").unwrap();
    let cases: [(&str, &[&str]); 5] = [
        ("inf.obj", &["inf.obj:2", "non-finite"]),
        ("idx.obj", &["idx.obj:4", "vertex 7"]),
        ("nan.ply", &["nan.ply", "element \"vertex\""]),
        ("fake.glb", &["fake.glb", "glTF"]),
        ("missing.ply", &["missing.ply", "cannot read"]),
    ];
    for (file, needles) in cases {
        let out = penumbra(&["render", &p(file), "-o", &p("bad.png")]);
        fails_with(&out, 1, needles);
        assert!(!Path::new(&p("bad.png")).exists());
    }
}
