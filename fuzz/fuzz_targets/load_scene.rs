//! Arbitrary bytes into the scene loader: it must return a scene or an error, never panic; an
//! accepted scene must prepare and render a tiny image without panicking either.
#![no_main]

use libfuzzer_sys::fuzz_target;
use penumbra_core::render::{RenderSettings, render_image};
use penumbra_core::scene::parse_scene;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    match parse_scene(text, "fuzz.toml") {
        Ok(scene) => {
            let mut st = RenderSettings::from_scene(&scene);
            st.width = 2;
            st.height = 2;
            st.spp = 1;
            st.light_samples = 1;
            st.max_depth = st.max_depth.min(1);
            let film = render_image(&scene, &st, 1);
            assert!(film.mean().iter().all(|p| p.is_finite()));
        }
        Err(e) => assert!(!e.to_string().is_empty()),
    }
});
