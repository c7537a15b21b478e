//! `penumbra render --deep` and `penumbra recolor` against the real binary: the re-shaded
//! image equals a fresh render of the new colors, and every bad input is a clear error.

use std::path::Path;
use std::process::{Command, Output};

fn penumbra(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_penumbra"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("running penumbra")
}

fn ok(o: &Output) -> String {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stdout).to_string()
}

fn fails(o: &Output, needle: &str) {
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "expected a failure with {needle}");
    assert!(e.contains(needle), "stderr: {e}");
    assert!(!e.contains("panicked"), "{e}");
}

const SMALL: [&str; 8] = [
    "--width",
    "48",
    "--height",
    "36",
    "--spp",
    "2",
    "--light-samples",
    "4",
];

#[test]
fn recolor_equals_a_fresh_render_of_the_new_colors() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("seed.toml"), penumbra_core::scene::SEED_SCENE_TOML).unwrap();
    let mut args = vec!["render", "seed.toml", "-o", "a.png", "--deep", "a.pdeep"];
    args.extend(SMALL);
    let out = ok(&penumbra(&args, d));
    assert!(
        out.contains("deep framebuffer:") && out.contains("MB"),
        "{out}"
    );
    let out = ok(&penumbra(
        &[
            "recolor",
            "a.pdeep",
            "--scheme",
            "dusk",
            "--ks",
            "floor=0.3",
            "--albedo",
            "walls=0.9,0.5,0.1",
            "--ambient",
            "0.05",
            "-o",
            "r.png",
            "--exr",
            "r.exr",
        ],
        d,
    ));
    assert!(
        out.contains("no rays traced") && out.contains(" ms"),
        "{out}"
    );
    // The fresh render of the same colors (in process: `render` has no albedo flag).
    let (_, re) = penumbra_core::image_io::read_exr(&d.join("r.exr"))
        .map(|(w, _, p)| (w, p))
        .unwrap();
    let mut scene = penumbra_core::scene::load_scene_file(&d.join("seed.toml")).unwrap();
    assert!(scene.apply_scheme("dusk"));
    let w = scene.material_index("walls").unwrap();
    scene.materials[w].albedo = glam::Vec3::new(0.9, 0.5, 0.1);
    let f = scene.material_index("floor").unwrap();
    scene.materials[f].ks = 0.3;
    scene.ambient = 0.05;
    let mut s = penumbra_core::render::RenderSettings::from_scene(&scene);
    (s.width, s.height, s.spp, s.light_samples) = (48, 36, 2, 4);
    let fresh = penumbra_core::render::render_image(&scene, &s, 2).mean();
    for (k, (a, b)) in re.iter().zip(&fresh).enumerate() {
        let e = (*a - *b).abs().max_element() / b.max_element().max(1e-3);
        assert!(e <= 1e-5, "pixel {k}: {a} vs {b}");
    }
    // The PNG carries the settings chunk, marked as recolored.
    let png = std::fs::read(d.join("r.png")).unwrap();
    let text = String::from_utf8_lossy(&png);
    assert!(text.contains("penumbra:settings") && text.contains("recolored"));
}

#[test]
fn recolor_refuses_what_it_cannot_reshade_and_bad_files() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("seed.toml"), penumbra_core::scene::SEED_SCENE_TOML).unwrap();
    let mut args = vec![
        "render",
        "seed.toml",
        "-o",
        "a.png",
        "--deep",
        "a.pdeep",
        "--ks",
        "walls=0",
    ];
    args.extend(SMALL);
    ok(&penumbra(&args, d));
    let r = |extra: &[&str]| {
        let mut a = vec!["recolor", "a.pdeep", "-o", "r.png"];
        a.extend(extra);
        penumbra(&a, d)
    };
    fails(&r(&["--ks", "walls=0.2"]), "ks was 0");
    fails(&r(&["--ks", "nothing=0.2"]), "no material \"nothing\"");
    fails(&r(&["--ks", "walls=2"]), "[0, 1]");
    fails(&r(&["--albedo", "walls=1,2"]), "three numbers");
    fails(&r(&["--scheme", "nope"]), "no color scheme \"nope\"");
    fails(&r(&["--exposure=-1"]), "--exposure");
    // Another scene for --scheme.
    std::fs::write(
        d.join("other.toml"),
        penumbra_core::scene::SEED_SCENE_TOML.replace("name = \"seed\"", "name = \"other\""),
    )
    .unwrap();
    fails(
        &r(&["--scheme", "dusk", "--scene", "other.toml"]),
        "another scene",
    );
    // Bad files.
    let good = std::fs::read(d.join("a.pdeep")).unwrap();
    std::fs::write(d.join("t.pdeep"), &good[..good.len() / 2]).unwrap();
    fails(
        &penumbra(&["recolor", "t.pdeep", "-o", "r.png"], d),
        "t.pdeep: checksum mismatch",
    );
    std::fs::write(d.join("x.pdeep"), "hello").unwrap();
    fails(
        &penumbra(&["recolor", "x.pdeep", "-o", "r.png"], d),
        "not a penumbra deep framebuffer",
    );
    fails(
        &penumbra(&["recolor", "missing.pdeep", "-o", "r.png"], d),
        "missing.pdeep",
    );
    // --deep where the chains do not fit: many materials at a large depth.
    let mut a = vec![
        "render",
        "seed.toml",
        "-o",
        "b.png",
        "--deep",
        "b.pdeep",
        "--max-depth",
        "30",
    ];
    a.extend(SMALL);
    fails(&penumbra(&a, d), "--deep:");
}
