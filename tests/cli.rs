//! The `penumbra render` command line against the real binary: outputs, and a clear one-line
//! error with a non-zero exit for every kind of bad input.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn penumbra(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_penumbra"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("running penumbra")
}

fn seed_copy(dir: &Path) -> PathBuf {
    let p = dir.join("seed.toml");
    std::fs::write(&p, penumbra_core::scene::SEED_SCENE_TOML).unwrap();
    p
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).to_string()
}

#[test]
fn render_writes_png_and_exr_and_reports_rays() {
    let dir = tempfile::tempdir().unwrap();
    seed_copy(dir.path());
    let o = penumbra(
        &[
            "render",
            "seed.toml",
            "-o",
            "out.png",
            "--exr",
            "out.exr",
            "--width",
            "64",
            "--height",
            "48",
            "--spp",
            "1",
            "--light-samples",
            "4",
        ],
        dir.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        out.contains("rays traced:") && out.contains("rays/s") && out.contains("wall time"),
        "{out}"
    );
    let png = image::open(dir.path().join("out.png")).unwrap();
    assert_eq!((png.width(), png.height()), (64, 48));
    let (w, h, px) = penumbra_core::image_io::read_exr(&dir.path().join("out.exr")).unwrap();
    assert_eq!((w, h), (64, 48));
    assert!(px.iter().all(|p| p.is_finite()));
    // No temporary files are left behind.
    let names: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
        .collect();
    assert!(names.iter().all(|n| !n.ends_with(".tmp")), "{names:?}");
}

/// `-o /dev/stdout` pipes the PNG: stdout holds exactly the image (the report goes to stderr),
/// and a full device is a clear error with a non-zero exit that leaves the device as it was.
#[cfg(target_os = "linux")]
#[test]
fn render_to_stdout_pipes_the_image_and_a_full_device_is_an_error() {
    use std::os::unix::fs::FileTypeExt;
    let dir = tempfile::tempdir().unwrap();
    seed_copy(dir.path());
    let args = |out: &'static str| {
        [
            "render",
            "seed.toml",
            "-o",
            out,
            "--width",
            "32",
            "--height",
            "24",
            "--spp",
            "1",
        ]
    };
    let o = penumbra(&args("/dev/stdout"), dir.path());
    assert!(o.status.success(), "{}", stderr(&o));
    let png = image::load_from_memory(&o.stdout).expect("stdout is one PNG");
    assert_eq!((png.width(), png.height()), (32, 24));
    assert!(stderr(&o).contains("wall time"), "{}", stderr(&o));
    let is_dev = |p: &str| std::fs::metadata(p).is_ok_and(|m| m.file_type().is_char_device());
    if is_dev("/dev/full") {
        let o = penumbra(&args("/dev/full"), dir.path());
        assert!(!o.status.success());
        let e = stderr(&o);
        assert!(e.contains("/dev/full") && e.contains("write failed"), "{e}");
        assert!(is_dev("/dev/full"));
    }
}

fn expect_error(args: &[&str], dir: &Path, needle: &str) {
    let o = penumbra(args, dir);
    assert!(!o.status.success(), "{args:?} should fail");
    let e = stderr(&o);
    assert!(e.contains(needle), "{args:?}: expected {needle:?} in {e:?}");
    assert!(!e.contains("panicked"), "{args:?} panicked: {e}");
}

#[test]
fn bad_flags_and_files_give_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    seed_copy(d);
    let small = [
        "--width",
        "8",
        "--height",
        "8",
        "--spp",
        "1",
        "--light-samples",
        "1",
    ];
    let with = |extra: &[&'static str]| -> Vec<&'static str> {
        let mut v = vec!["render", "seed.toml", "-o", "o.png"];
        v.extend_from_slice(&small);
        v.extend_from_slice(extra);
        v
    };
    expect_error(
        &["render", "missing.toml", "-o", "o.png"],
        d,
        "missing.toml: cannot read",
    );
    expect_error(
        &["render", "seed.toml", "-o", "seed.toml"],
        d,
        "refusing to write over the input",
    );
    expect_error(
        &["render", "seed.toml", "-o", "nodir/o.png"],
        d,
        "does not exist",
    );
    expect_error(&with(&["--ks", "nosuch=0.5"]), d, "no material \"nosuch\"");
    expect_error(&with(&["--ks", "floor=2"]), d, "--ks must lie in [0, 1]");
    expect_error(&with(&["--ks", "floor"]), d, "expected MATERIAL=K");
    expect_error(&with(&["--ks-all=-1"]), d, "--ks-all must lie in [0, 1]");
    expect_error(&with(&["--scheme", "nope"]), d, "no color scheme \"nope\"");
    expect_error(&with(&["--ambient=-1"]), d, "--ambient must be");
    expect_error(&with(&["--exposure", "nan"]), d, "--exposure must be");
    expect_error(
        &with(&["--max-depth", "1000"]),
        d,
        "--max-depth must be at most 64",
    );
    expect_error(
        &["render", "seed.toml", "-o", "o.png", "--spp", "0"],
        d,
        "--spp must be between 1",
    );
    expect_error(
        &["render", "seed.toml", "-o", "o.png", "--light-samples", "0"],
        d,
        "--light-samples must be between 1",
    );
    expect_error(
        &["render", "seed.toml", "-o", "o.png", "--width", "0"],
        d,
        "must be at least 1",
    );
    expect_error(
        &[
            "render",
            "seed.toml",
            "-o",
            "o.png",
            "--width",
            "100000",
            "--height",
            "100000",
        ],
        d,
        "too large",
    );
    expect_error(&with(&["--sampler", "magic"]), d, "invalid value 'magic'");
    // Nothing was written by any failing run.
    assert!(!d.join("o.png").exists());
}

/// Writes `text` as a scene and asserts `render` rejects it naming `file:line:col` and `needle`.
fn expect_scene_error(text: &str, location: &str, needle: &str) {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("bad.toml"), text).unwrap();
    let o = penumbra(&["render", "bad.toml", "-o", "o.png"], dir.path());
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(
        e.contains(&format!("bad.toml:{location}")),
        "expected location {location} in {e:?}"
    );
    assert!(e.contains(needle), "expected {needle:?} in {e:?}");
    assert_eq!(e.trim().lines().count(), 1, "one line: {e:?}");
}

const CAMERA: &str = "[camera]\neye = [0.0, 0.0, 3.0]\nlook_at = [0.0, 0.0, 0.0]\nvfov_deg = 40.0\nwidth = 8\nheight = 8\n";

#[test]
fn bad_scene_files_name_file_line_and_column() {
    let m = "[materials.m]\nalbedo = [0.5, 0.5, 0.5]\n";
    // Unknown key (line 7 is `colour = ...`).
    expect_scene_error(
        &format!("{CAMERA}{m}colour = 1\n"),
        "9:1",
        "unknown field `colour`",
    );
    // Missing material.
    expect_scene_error(
        &format!(
            "{CAMERA}{m}[[triangles]]\nmaterial = \"nope\"\nv = [[0.0,0.0,0.0],[1.0,0.0,0.0],[0.0,1.0,0.0]]\n"
        ),
        "10:12",
        "unknown material \"nope\"",
    );
    // Degenerate triangle (collinear vertices).
    expect_scene_error(
        &format!(
            "{CAMERA}{m}[[triangles]]\nmaterial = \"m\"\nv = [[0.0,0.0,0.0],[1.0,1.0,1.0],[2.0,2.0,2.0]]\n"
        ),
        "11:5",
        "triangle #1 is degenerate",
    );
    // Non-finite coordinate.
    expect_scene_error(
        &format!(
            "{CAMERA}{m}[[triangles]]\nmaterial = \"m\"\nv = [[0.0,0.0,0.0],[1.0,nan,0.0],[0.0,1.0,0.0]]\n"
        ),
        "11:5",
        "non-finite",
    );
    // Albedo and ks outside [0, 1].
    expect_scene_error(
        &format!("{CAMERA}[materials.m]\nalbedo = [1.5, 0.5, 0.5]\n"),
        "8:10",
        "albedo must lie in [0, 1]",
    );
    expect_scene_error(
        &format!("{CAMERA}[materials.m]\nalbedo = [0.5, 0.5, 0.5]\nks = -0.1\n"),
        "9:6",
        "ks must lie in [0, 1]",
    );
    // Zero-size image.
    expect_scene_error(
        &CAMERA.replace("width = 8", "width = 0"),
        "5:9",
        "camera.width must be between 1 and 16384",
    );
    // Syntax error.
    expect_scene_error(&format!("{CAMERA}ambient = = 1\n"), "7:", "");
}

#[test]
fn unreadable_and_non_utf8_files_are_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("bin.toml"),
        [0x61u8, 0x3d, 0xff, 0xfe, 0x0a],
    )
    .unwrap();
    expect_error(
        &["render", "bin.toml", "-o", "o.png"],
        dir.path(),
        "not UTF-8 text",
    );
    std::fs::create_dir(dir.path().join("folder.toml")).unwrap();
    expect_error(
        &["render", "folder.toml", "-o", "o.png"],
        dir.path(),
        "is a directory",
    );
}
