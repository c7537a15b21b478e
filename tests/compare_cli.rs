//! `penumbra compare` end to end: identical images give 0, different sizes and unreadable files
//! are one-line errors with exit status 1.

use glam::Vec3;
use penumbra_core::image_io::write_exr;
use std::process::Command;

fn run(args: &[&std::path::Path]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_penumbra"))
        .arg("compare")
        .args(args)
        .output()
        .expect("runs")
}

#[test]
fn compare_reports_zero_for_identical_images_and_rejects_bad_input() {
    let dir = tempfile::tempdir().expect("temp dir");
    let a = dir.path().join("a.exr");
    let b = dir.path().join("b.exr");
    let small = dir.path().join("small.exr");
    let img: Vec<Vec3> = (0..12)
        .map(|i| Vec3::splat(0.1 + i as f32 * 0.05))
        .collect();
    write_exr(&a, 4, 3, &img).expect("write");
    let brighter: Vec<Vec3> = img.iter().map(|c| *c * 1.1).collect();
    write_exr(&b, 4, 3, &brighter).expect("write");
    write_exr(&small, 2, 2, &img[..4]).expect("write");

    let out = run(&[&a, &a]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("rel_rmse     0.000000e0"), "{text}");

    // 10 % brighter everywhere: every per-pixel relative error is 0.1.
    let heat = dir.path().join("heat.png");
    let out = Command::new(env!("CARGO_BIN_EXE_penumbra"))
        .arg("compare")
        .args([&b, &a])
        .arg("--heatmap")
        .arg(&heat)
        .output()
        .expect("runs");
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("max_rel      1.0000"), "{text}");
    assert!(heat.is_file());

    let out = run(&[&a, &small]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("4x3") && err.contains("2x2"), "{err}");
    assert_eq!(err.trim().lines().count(), 1);

    let out = run(&[&a, &dir.path().join("missing.exr")]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("missing.exr"));
}

/// A linear EXR against an sRGB PNG is refused (a clipped 8-bit PNG is not radiance); two
/// PNGs compare by their sRGB values, and the output says so.
#[test]
fn compare_refuses_mixed_kinds_and_compares_pngs_in_srgb() {
    let dir = tempfile::tempdir().expect("temp dir");
    let img: Vec<Vec3> = (0..12)
        .map(|i| Vec3::splat(0.1 + i as f32 * 0.05))
        .collect();
    let exr = dir.path().join("a.exr");
    let png = dir.path().join("a.png");
    let png2 = dir.path().join("b.png");
    write_exr(&exr, 4, 3, &img).expect("write");
    penumbra_core::image_io::write_png(&png, 4, 3, &img, 1.0, &[]).expect("write");
    penumbra_core::image_io::write_png(&png2, 4, 3, &img, 1.0, &[]).expect("write");

    for (x, y) in [(&exr, &png), (&png, &exr)] {
        let out = run(&[x, y]);
        assert_eq!(out.status.code(), Some(1));
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains("cannot be turned back into radiance"), "{err}");
        assert!(
            err.contains("linear EXR") && err.contains("sRGB PNG"),
            "{err}"
        );
    }

    let out = run(&[&png, &png2]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("comparing their sRGB values"), "{text}");
    assert!(text.contains("rel_rmse     0.000000e0"), "{text}");

    // Neither kind: a clear error naming the file.
    let txt = dir.path().join("notes.exr");
    std::fs::write(&txt, "not an image").unwrap();
    let out = run(&[&txt, &exr]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("notes.exr") && err.contains("not an OpenEXR or PNG"),
        "{err}"
    );
}
