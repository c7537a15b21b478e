//! Whole images: scale and translation invariance of the seed scene, and the framebuffer guard.

use glam::{DVec3, Vec3};
use penumbra_core::geometry::IntersectorKind;
use penumbra_core::render::{RenderSettings, render_image};
use penumbra_core::scene::{GiMode, LightMode, Scene, ShadingModel, seed_scene};

/// The transformations the seed scene is rendered under: (label, scale, translation).
pub(crate) const TRANSFORMS: [(&str, f64, DVec3); 4] = [
    ("x1e-3", 1e-3, DVec3::ZERO),
    ("x1e5", 1e5, DVec3::ZERO),
    ("+1e6", 1.0, DVec3::new(1e6, 1e6, 1e6)),
    ("x1e-3 +1e6", 1e-3, DVec3::new(1e6, 1e6, 1e6)),
];

/// Relative RMSE of `a` against the reference `b`: `sqrt(sum |a - b|^2 / sum |b|^2)`.
pub(crate) fn rel_rmse(a: &[Vec3], b: &[Vec3]) -> f64 {
    let (mut num, mut den) = (0.0f64, 0.0f64);
    for (x, y) in a.iter().zip(b) {
        num += (*x - *y).as_dvec3().length_squared();
        den += y.as_dvec3().length_squared();
    }
    if den == 0.0 {
        if num == 0.0 { 0.0 } else { f64::INFINITY }
    } else {
        (num / den).sqrt()
    }
}

fn settings(scene: &Scene, kind: IntersectorKind, model: ShadingModel, w: u32) -> RenderSettings {
    let mut s = RenderSettings::from_scene(scene);
    s.width = w;
    s.height = w * 3 / 4;
    s.spp = 1;
    s.pixel_center = true;
    s.light = LightMode::Area;
    s.light_samples = 16;
    s.model = model;
    s.intersector = kind;
    s.seed = 7;
    s
}

/// Renders the seed scene (area light; classic and physical models, where both are
/// scale-invariant, and the physical one with path-traced global illumination) at pixel centres with a fixed seed, and again under each of [`TRANSFORMS`];
/// returns `(label, relative RMSE)` for each model and transform.
pub(crate) fn scale_invariance(
    kind: IntersectorKind,
    width: u32,
    threads: usize,
) -> Vec<(String, f64)> {
    let mut out = Vec::new();
    for (mname, model, gi) in [
        ("classic", ShadingModel::Classic, GiMode::Off),
        ("physical", ShadingModel::Physical, GiMode::Off),
        ("physical gi", ShadingModel::Physical, GiMode::Path),
    ] {
        let mut base = seed_scene();
        if model == ShadingModel::Physical {
            base.ambient = 0.0;
        }
        let mut st = settings(&base, kind, model, width);
        st.gi = gi;
        let reference = render_image(&base, &st, threads).mean();
        for (label, scale, offset) in TRANSFORMS {
            let scene = base.transformed(scale, offset);
            let img = render_image(&scene, &st, threads).mean();
            out.push((format!("{mname} {label}"), rel_rmse(&img, &reference)));
        }
    }
    out
}

/// What the framebuffer guard did with injected non-finite samples.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(crate) struct GuardCounts {
    /// Pixel samples taken.
    pub samples: u64,
    /// Non-finite samples the film counted and dropped.
    pub dropped: u64,
    /// Pixels whose mean is not finite (non-finite samples averaged in).
    pub averaged: u64,
    /// Samples unaccounted for: taken, but neither accumulated nor counted as dropped.
    pub lost: u64,
    /// Pixels that should have lost their sample (they see the poisoned material) but did not.
    pub missed: u64,
}

/// Injects NaN into the seed scene (the hexahedron's albedo, bypassing the loader's check) and
/// an infinite light color, renders at pixel centres, and checks that every non-finite sample
/// was counted and dropped: the dropped count equals the number of pixels left without a sample,
/// every pixel mean is finite, and every pixel that sees the poisoned surface lost its sample.
pub(crate) fn framebuffer_guard(kind: IntersectorKind, width: u32, threads: usize) -> GuardCounts {
    let mut scene = seed_scene();
    let hex = scene.material_index("hexahedron").expect("seed hexahedron");
    scene.materials[hex].albedo = Vec3::new(f32::NAN, 0.5, 0.5);
    let st = settings(&scene, kind, ShadingModel::Classic, width);
    let film = render_image(&scene, &st, threads);
    let mut g = GuardCounts {
        samples: (st.width * st.height) as u64,
        dropped: film.nonfinite,
        ..Default::default()
    };
    let mut kept = 0u64;
    for y in 0..film.height {
        for x in 0..film.width {
            kept += film.samples(x, y) as u64;
            if !film.pixel(x, y).is_finite() {
                g.averaged += 1;
            }
        }
    }
    g.lost = g.samples.abs_diff(kept + g.dropped);
    // Independently: every pixel whose camera ray hits the hexahedron first must have lost its
    // sample.
    let accel = penumbra_core::prepared::PreparedScene::new(&scene, LightMode::Area);
    let cam = penumbra_core::render::PinholeCamera::new(&scene.camera, st.width, st.height);
    for y in 0..st.height {
        for x in 0..st.width {
            let ray = cam.pixel_center_ray(x, y);
            let hit = accel
                .bvh
                .closest::<penumbra_core::geometry::WatertightIntersector>(&ray, f32::INFINITY);
            if let Some(h) = hit
                && accel.prims[h.prim as usize]
                    == penumbra_core::prepared::Prim::Surface(hex as u32)
                && film.samples(x, y) != 0
            {
                g.missed += 1;
            }
        }
    }
    // Then the same with an infinite light color: inf * 0 in the shading is NaN, inf elsewhere.
    let mut scene = seed_scene();
    scene.area_lights[0].color = Vec3::new(f32::INFINITY, 1.0, 1.0);
    let film = render_image(&scene, &st, threads);
    g.samples += (st.width * st.height) as u64;
    g.dropped += film.nonfinite;
    let mut kept2 = 0u64;
    for y in 0..film.height {
        for x in 0..film.width {
            kept2 += film.samples(x, y) as u64;
            if !film.pixel(x, y).is_finite() {
                g.averaged += 1;
            }
        }
    }
    g.lost += ((st.width * st.height) as u64).abs_diff(kept2 + film.nonfinite);
    g
}
