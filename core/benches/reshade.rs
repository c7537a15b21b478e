//! Re-shading the deep framebuffer: the seed scene at 640 x 480, 16 spp, mirrors to depth 4
//! (the deep framebuffer issue's case), to a new color scheme (`dusk`), on a 2-thread pool as
//! the 2-core target is stated. `reshade` is the film's colors only; `reshade_and_mean` adds
//! the row-major image a front end displays or writes.

use criterion::{Criterion, criterion_group, criterion_main};
use penumbra_core::render::{RenderContext, RenderSettings, Reshade, final_plan, run_to_film};
use penumbra_core::scene::{LightMode, seed_scene};
use std::sync::Arc;

fn bench(c: &mut Criterion) {
    let scene = seed_scene();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .expect("pool");
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("pool");
    for light in [LightMode::Area, LightMode::Point] {
        let mut s = RenderSettings::from_scene(&scene);
        (s.width, s.height, s.spp, s.max_depth, s.light) = (640, 480, 16, 4, light);
        s.light_samples = 4;
        let ctx = RenderContext::new(&scene, &s).with_deep().expect("deep");
        let (mut film, _) = run_to_film(Arc::new(ctx), final_plan(&s), 2, |_| {});
        let mut dusk = scene.clone();
        assert!(dusk.apply_scheme("dusk"));
        let new = Reshade::from_scene(&dusk, &s);
        let name = format!("{light:?}").to_lowercase();
        c.bench_function(&format!("reshade_seed_640x480_16spp/{name}"), |b| {
            b.iter(|| pool.install(|| film.reshade(&new).expect("reshade")))
        });
        c.bench_function(&format!("reshade_seed_640x480_16spp_1thread/{name}"), |b| {
            b.iter(|| one.install(|| film.reshade(&new).expect("reshade")))
        });
        c.bench_function(
            &format!("reshade_and_mean_seed_640x480_16spp/{name}"),
            |b| {
                b.iter(|| {
                    pool.install(|| {
                        film.reshade(&new).expect("reshade");
                        std::hint::black_box(film.mean())
                    })
                })
            },
        );
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30);
    targets = bench
}
criterion_main!(benches);
