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

/// A binary PLY with extra properties around the ones read (normals, colors, a face flag
/// before and after the index list, an extra element), in both byte orders, with `short`
/// and `uint` indices.
fn rich_ply(m: &TriangleMesh, big: bool, index: &str) -> Vec<u8> {
    use std::io::Write;
    let enc = if big {
        "binary_big_endian"
    } else {
        "binary_little_endian"
    };
    let mut out = Vec::new();
    let _ = write!(
        out,
        "ply\nformat {enc} 1.0\nelement vertex {}\nproperty double x\nproperty float nx\n\
         property double y\nproperty float z\nproperty uchar red\nelement edge 2\n\
         property int a\nproperty int b\nelement face {}\nproperty uchar flag\n\
         property list uchar {index} vertex_indices\nproperty float q\nend_header\n",
        m.positions.len(),
        m.indices.len() + 1
    );
    let e = |b: &mut Vec<u8>, le: &[u8]| {
        let mut v = le.to_vec();
        if big {
            v.reverse();
        }
        b.extend_from_slice(&v);
    };
    for p in &m.positions {
        let p = p.as_vec3();
        e(&mut out, &(p.x as f64).to_le_bytes());
        e(&mut out, &0.5f32.to_le_bytes());
        e(&mut out, &(p.y as f64).to_le_bytes());
        e(&mut out, &p.z.to_le_bytes());
        out.push(200);
    }
    for k in 0..4i32 {
        e(&mut out, &k.to_le_bytes());
    }
    let idx = |b: &mut Vec<u8>, k: u32| match index {
        "short" => e(b, &(k as i16).to_le_bytes()),
        _ => e(b, &k.to_le_bytes()),
    };
    for t in &m.indices {
        out.push(1);
        out.push(3);
        for &k in t {
            idx(&mut out, k);
        }
        e(&mut out, &2.5f32.to_le_bytes());
    }
    // A quad, fanned into two triangles.
    out.push(0);
    out.push(4);
    for k in [0, 1, 2, 3] {
        idx(&mut out, k);
    }
    e(&mut out, &0f32.to_le_bytes());
    out
}

/// The direct binary reader gives what the generic one gives, on the files penumbra writes
/// and on richer layouts; on every truncation and on random corruptions both refuse or both
/// read the same (and never panic).
#[test]
fn binary_ply_fast_path_equals_the_generic_reader() {
    // A small grid (the truncations and corruptions below read it thousands of times).
    let mut m = TriangleMesh::default();
    for i in 0..5 {
        for j in 0..5 {
            m.positions.push(glam::DVec3::new(
                i as f64 * 0.3,
                (i * j) as f64 * 0.01,
                j as f64 * 0.7,
            ));
        }
    }
    for i in 0..4u32 {
        for j in 0..4u32 {
            let v = |a: u32, b: u32| a * 5 + b;
            m.indices.push([v(i, j), v(i + 1, j), v(i + 1, j + 1)]);
            m.indices.push([v(i, j), v(i + 1, j + 1), v(i, j + 1)]);
        }
    }
    let mut files = vec![
        ply_with(&m, false),
        ply_with(&m, true),
        ply_with(&mesh(), false),
    ];
    for big in [false, true] {
        for index in ["short", "uint"] {
            files.push(rich_ply(&m, big, index));
        }
    }
    for (i, f) in files.iter().enumerate() {
        let fast = super::ply::read(f, "m").expect("fast");
        let generic = super::ply::read_generic(f, "m").expect("generic");
        assert_eq!(fast, generic, "file {i}");
        assert!(!fast.faces.is_empty());
        let step = if f.len() > 10_000 { 997 } else { 3 };
        for cut in (0..f.len()).step_by(step) {
            let a = super::ply::read(&f[..cut], "m");
            let b = super::ply::read_generic(&f[..cut], "m");
            if let (Ok(a), Ok(b)) = (&a, &b) {
                assert_eq!(a, b, "file {i} cut {cut}");
            }
            assert_eq!(a.is_ok(), b.is_ok(), "file {i} cut {cut}: {a:?} / {b:?}");
        }
        let mut r = crate::sampling::Rng::new(i as u64);
        for _ in 0..60 {
            let mut g = f.clone();
            let k = (r.uniform() * g.len() as f32) as usize % g.len();
            g[k] = (r.uniform() * 256.0) as u8;
            let a = super::ply::read(&g, "m");
            let b = super::ply::read_generic(&g, "m");
            if let (Ok(a), Ok(b)) = (&a, &b) {
                assert_eq!(a, b, "file {i} byte {k}");
            }
        }
    }
}
