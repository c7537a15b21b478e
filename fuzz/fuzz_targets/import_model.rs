//! Arbitrary bytes into the model readers (OBJ, PLY, glTF, GLB; the first byte picks the
//! format): each returns a mesh or an error naming the file, never panics; an accepted mesh's
//! indices are all in range.
#![no_main]

use libfuzzer_sys::fuzz_target;
use penumbra_core::scene::import::{ModelFormat, import_bytes};

fuzz_target!(|data: &[u8]| {
    let Some((&pick, bytes)) = data.split_first() else {
        return;
    };
    let format = match pick % 4 {
        0 => ModelFormat::Obj,
        1 => ModelFormat::Ply,
        2 => ModelFormat::Gltf,
        _ => ModelFormat::Glb,
    };
    match import_bytes(bytes, format, "fuzz.model", None) {
        Ok(m) => {
            let n = m.positions.len() as u32;
            assert!(m.faces.iter().flatten().all(|&i| i < n));
            assert!(m.positions.iter().all(|p| p.is_finite()));
        }
        Err(e) => assert!(e.to_string().contains("fuzz.model")),
    }
});
