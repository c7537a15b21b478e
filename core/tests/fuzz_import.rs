//! The model readers under generated input (proptest): byte edits, insertions and truncations
//! of valid OBJ, ASCII and binary PLY, glTF and GLB files of a small mesh never panic; what
//! they accept has every index in range and every position finite; what they refuse is an
//! error that names the file. `cargo fuzz run import_model` (fuzz/) does the same unguided.

use glam::DVec3;
use penumbra_core::scene::TriangleMesh;
use penumbra_core::scene::import::write::{GlbMaterial, glb, obj, ply, ply_ascii, ply_with};
use penumbra_core::scene::import::{ModelFormat, import_bytes};
use proptest::prelude::*;

fn mesh() -> TriangleMesh {
    TriangleMesh {
        positions: vec![
            DVec3::new(0.0, 0.0, 0.0),
            DVec3::new(1.0, 0.0, 0.0),
            DVec3::new(1.0, 1.0, 0.0),
            DVec3::new(0.0, 1.0, 0.5),
            DVec3::new(0.5, 0.5, 1.0),
        ],
        indices: vec![[0, 1, 2], [0, 2, 3], [1, 4, 2], [2, 4, 3]],
    }
}

/// The valid files, with their formats.
fn seeds() -> Vec<(Vec<u8>, ModelFormat)> {
    let m = mesh();
    let mat = GlbMaterial {
        name: "m".into(),
        base_color: [0.5, 0.4, 0.3],
        metallic: 0.2,
        roughness: 0.5,
        emissive: [0.0; 3],
    };
    let mut text = obj(&m, None);
    text.push_str("vn 0 0 1\nvt 0.5 0.5\nf 1/1/1 2/1/1 3/1/1 4/1/1\n");
    vec![
        (text.into_bytes(), ModelFormat::Obj),
        (ply(&m), ModelFormat::Ply),
        (ply_with(&m, true), ModelFormat::Ply),
        (ply_ascii(&m).into_bytes(), ModelFormat::Ply),
        (glb(&m, Some(&mat)), ModelFormat::Glb),
    ]
}

fn check(bytes: &[u8], format: ModelFormat) {
    match import_bytes(bytes, format, "fuzz.model", None) {
        Ok(m) => {
            let n = m.positions.len() as u32;
            assert!(
                m.faces.iter().flatten().all(|&i| i < n),
                "index out of range"
            );
            assert!(
                m.positions.iter().all(|p| p.is_finite()),
                "non-finite position"
            );
            assert_eq!(m.faces.len(), m.face_material.len());
        }
        Err(e) => assert!(e.to_string().contains("fuzz.model"), "{e}"),
    }
}

#[test]
fn the_seed_files_read() {
    for (bytes, format) in seeds() {
        let m = import_bytes(&bytes, format, "seed", None).expect("a valid file reads");
        assert!(m.faces.len() >= 4, "{format:?}");
    }
}

fn cases() -> u32 {
    std::env::var("PENUMBRA_FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(2000)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(), ..ProptestConfig::default() })]

    /// Edits: up to eight bytes replaced, a run inserted, the tail cut.
    #[test]
    fn edited_model_files_never_panic(
        which in 0usize..5,
        edits in prop::collection::vec((any::<u32>(), any::<u8>()), 0..8),
        insert in prop::option::of((any::<u32>(), prop::collection::vec(any::<u8>(), 1..16))),
        cut in prop::option::of(any::<u32>()),
    ) {
        let (mut bytes, format) = seeds().swap_remove(which);
        for (at, b) in edits {
            let n = bytes.len();
            bytes[at as usize % n] = b;
        }
        if let Some((at, run)) = insert {
            let at = at as usize % (bytes.len() + 1);
            bytes.splice(at..at, run);
        }
        if let Some(c) = cut {
            bytes.truncate(c as usize % (bytes.len() + 1));
        }
        check(&bytes, format);
    }

    /// Text edits of the OBJ and ASCII PLY: numbers replaced by extreme or malformed ones.
    #[test]
    fn odd_numbers_in_text_models_never_panic(
        which in prop::sample::select(vec![0usize, 3]),
        word in 0usize..64,
        with in prop::sample::select(vec![
            "nan", "inf", "-inf", "1e39", "-0", "99999999999", "-1", "0", "4294967296", "1.5", "", "x",
        ]),
    ) {
        let (bytes, format) = seeds().swap_remove(which);
        let text = String::from_utf8(bytes).expect("text");
        let mut words: Vec<String> = text.split(' ').map(str::to_string).collect();
        let n = words.len();
        let w = &mut words[word % n];
        // Keep the line structure: replace the word's part before any newline.
        let tail = w.find('\n').map(|i| w[i..].to_string()).unwrap_or_default();
        *w = format!("{with}{tail}");
        check(words.join(" ").as_bytes(), format);
    }
}
