//! The three readers: one mesh written as OBJ, PLY (three encodings) and GLB reads back as the
//! same vertices and triangles; materials map as documented; every malformed file is an error
//! naming the file, and where it can the line or element.

use super::write::{GlbMaterial, glb, obj, ply_ascii, ply_with};
use super::*;
use crate::scene::TriangleMesh;
use crate::scene::procedural::bunny;

fn read(bytes: &[u8], format: ModelFormat) -> Result<Imported, ImportError> {
    import_bytes(bytes, format, "m", None)
}

/// The bunny with its positions rounded to `f32`, as every format stores them.
fn mesh() -> TriangleMesh {
    bunny().mapped(|p| p.as_vec3().as_dvec3())
}

#[test]
fn every_format_reads_back_the_same_vertices_and_triangles() {
    let m = mesh();
    let versions: Vec<(&str, Imported)> = vec![
        (
            "obj",
            read(obj(&m, None).as_bytes(), ModelFormat::Obj).expect("obj"),
        ),
        (
            "ply le",
            read(&ply_with(&m, false), ModelFormat::Ply).expect("ply le"),
        ),
        (
            "ply be",
            read(&ply_with(&m, true), ModelFormat::Ply).expect("ply be"),
        ),
        (
            "ply ascii",
            read(ply_ascii(&m).as_bytes(), ModelFormat::Ply).expect("ply ascii"),
        ),
        ("glb", read(&glb(&m, None), ModelFormat::Glb).expect("glb")),
    ];
    // The triangles' vertices, in order (tobj numbers an OBJ's vertices by first use, so the
    // index arrays may differ; the triangles may not).
    let tris = |positions: &[glam::DVec3], faces: &[[u32; 3]]| -> Vec<[glam::DVec3; 3]> {
        faces
            .iter()
            .map(|f| f.map(|i| positions[i as usize]))
            .collect()
    };
    let want = tris(&m.positions, &m.indices);
    for (name, v) in &versions {
        assert_eq!(tris(&v.positions, &v.faces), want, "{name}: triangles");
        assert_eq!(v.faces.len(), v.face_material.len(), "{name}");
    }
    assert_eq!(
        versions[1].1.positions, m.positions,
        "PLY keeps the vertex order"
    );
}

#[test]
fn polygons_are_fan_triangulated() {
    let text = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0.5 1.5 0\nv 0 1 0\nf 1 2 3 4 5\n";
    let m = read(text.as_bytes(), ModelFormat::Obj).expect("pentagon");
    assert_eq!(m.faces, vec![[0, 1, 2], [0, 2, 3], [0, 3, 4]]);
    let ply = "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n\
               property float z\nelement face 1\nproperty list uchar int vertex_indices\n\
               end_header\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n";
    let m = read(ply.as_bytes(), ModelFormat::Ply).expect("quad");
    assert_eq!(m.faces, vec![[0, 1, 2], [0, 2, 3]]);
}

#[test]
fn obj_materials_map_kd_ks_illum_and_ke() {
    let dir = tempfile::tempdir().expect("temp dir");
    std::fs::write(
        dir.path().join("m.mtl"),
        "newmtl shiny\nKd 0.5 0.25 2\nKs 0.3 0.6 0.9\nillum 3\n\
         newmtl highlight\nKd 0.1 0.2 0.3\nKs 0.5 0.5 0.5\nillum 2\n\
         newmtl lamp\nKd 0 0 0\nKe 4 3 2\n",
    )
    .expect("mtl");
    let text = "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl shiny\nf 1 2 3\n\
                o b\nusemtl highlight\nf 1 2 3\no c\nusemtl lamp\nf 1 2 3\n";
    let m =
        import_bytes(text.as_bytes(), ModelFormat::Obj, "m.obj", Some(dir.path())).expect("obj");
    let by_name = |n: &str| m.materials.iter().find(|x| x.name == n).expect(n);
    let shiny = by_name("shiny");
    assert_eq!(
        shiny.albedo,
        Vec3::new(0.5, 0.25, 1.0),
        "Kd clamped to [0, 1]"
    );
    assert!((shiny.ks - 0.6).abs() < 1e-6, "mean of Ks with illum 3");
    assert_eq!(
        by_name("highlight").ks,
        0.0,
        "illum 2 is a highlight, not a mirror"
    );
    assert_eq!(by_name("lamp").emission, Vec3::new(4.0, 3.0, 2.0));
    assert_eq!(m.faces.len(), 3);
    assert!(m.face_material.iter().all(Option::is_some));
}

#[test]
fn gltf_materials_map_base_color_metallic_roughness_and_emission() {
    let m = mesh();
    let mat = GlbMaterial {
        name: "metal".into(),
        base_color: [0.9, 0.5, 0.1],
        metallic: 0.8,
        roughness: 0.25,
        emissive: [0.0, 0.0, 0.0],
    };
    let got = read(&glb(&m, Some(&mat)), ModelFormat::Glb).expect("glb");
    assert_eq!(got.materials.len(), 1);
    let g = &got.materials[0];
    assert_eq!(g.name, "metal");
    assert_eq!(g.albedo, Vec3::new(0.9, 0.5, 0.1));
    assert!((g.ks - 0.8 * 0.75).abs() < 1e-6);
    // No material: glTF's default (metallic 1, roughness 1) is diffuse.
    let plain = read(&glb(&m, None), ModelFormat::Glb).expect("glb");
    assert_eq!(plain.materials[0].ks, 0.0);
    assert_eq!(plain.materials[0].albedo, Vec3::ONE);
}

fn err(bytes: &[u8], format: ModelFormat) -> ImportError {
    match read(bytes, format) {
        Ok(_) => panic!(
            "{format:?} accepted {:?}",
            String::from_utf8_lossy(&bytes[..bytes.len().min(80)])
        ),
        Err(e) => e,
    }
}

#[test]
fn malformed_files_are_errors_that_say_where() {
    // OBJ: a bad number, an index past the vertices, a non-finite vertex: each names its line.
    let e = err(b"v 0 0 0\nv 1 x 0\nv 0 1 0\nf 1 2 3\n", ModelFormat::Obj);
    assert_eq!(e.location.as_deref(), Some("2"), "{e}");
    let e = err(b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n", ModelFormat::Obj);
    assert_eq!(e.location.as_deref(), Some("4"), "{e}");
    assert!(e.to_string().contains("vertex 7"), "{e}");
    let e = err(b"v 0 0 0\nv 1 0 0\nv 0 inf 0\nf 1 2 3\n", ModelFormat::Obj);
    assert_eq!(e.location.as_deref(), Some("3"), "{e}");
    assert!(e.to_string().contains("non-finite"), "{e}");
    // Not text at all.
    let e = err(&[0x89, b'P', b'N', b'G', 0, 0xff, 0xfe], ModelFormat::Obj);
    assert!(e.to_string().starts_with("m:"), "{e}");
    // PLY: wrong magic, a truncated binary payload, an index past the vertices, NaN.
    err(b"solid ascii stl\n", ModelFormat::Ply);
    let m = mesh();
    let bin = ply_with(&m, false);
    let e = err(&bin[..bin.len() - 7], ModelFormat::Ply);
    assert!(
        e.location.as_deref().is_some_and(|l| l.contains("face")),
        "{e}"
    );
    let bad_index = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n\
                     property float z\nelement face 1\nproperty list uchar int vertex_indices\n\
                     end_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 9\n";
    let e = err(bad_index.as_bytes(), ModelFormat::Ply);
    assert!(e.to_string().contains("face #1"), "{e}");
    // A NaN coordinate in a binary file (the second vertex's y).
    let mut nan = ply_with(&m, false);
    let data = nan
        .windows(11)
        .position(|w| w == b"end_header\n")
        .expect("header")
        + 11;
    nan[data + 16..data + 20].copy_from_slice(&f32::NAN.to_le_bytes());
    let e = err(&nan, ModelFormat::Ply);
    assert!(e.to_string().contains("vertex #2"), "{e}");
    // In ASCII the reader itself refuses it, naming the element.
    let text = bad_index.replace("1 0 0\n0 1 0\n3 0 1 9", "nan 0 0\n0 1 0\n3 0 1 2");
    let e = err(text.as_bytes(), ModelFormat::Ply);
    assert!(e.to_string().contains("vertex"), "{e}");
    // GLB: no header, a truncated binary chunk, JSON garbage.
    err(b"not a glb at all", ModelFormat::Glb);
    let g = glb(&m, None);
    err(&g[..g.len() / 2], ModelFormat::Glb);
    err(b"{\"asset\": 7}", ModelFormat::Gltf);
}

#[test]
fn ignored_data_is_reported_once() {
    let text =
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nvt 0 0\nf 1/1/1 2/1/1 3/1/1\nf 1/1/1 3/1/1 2/1/1\n";
    let m = read(text.as_bytes(), ModelFormat::Obj).expect("obj");
    assert_eq!(m.ignored, vec!["vertex normals", "texture coordinates"]);
}
