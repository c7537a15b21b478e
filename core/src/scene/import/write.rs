//! Writing meshes as OBJ, binary PLY and GLB (the generated scenes' models, and the tests that
//! check the three readers agree). Positions are written as `f32`, the precision all three
//! formats read back, as their shortest decimal in OBJ.

use crate::scene::TriangleMesh;
use std::io::Write;

/// The mesh as OBJ text (`o`, `v` and `f` statements; `usemtl` with `mtl = (library, name)`).
pub fn obj(mesh: &TriangleMesh, mtl: Option<(&str, &str)>) -> String {
    let mut s = String::with_capacity(mesh.positions.len() * 32 + mesh.indices.len() * 24);
    s.push_str("# Written by penumbra.\n");
    if let Some((lib, _)) = mtl {
        s.push_str(&format!("mtllib {lib}\n"));
    }
    s.push_str("o mesh\n");
    for p in &mesh.positions {
        let q = p.as_vec3();
        s.push_str(&format!("v {} {} {}\n", q.x, q.y, q.z));
    }
    if let Some((_, name)) = mtl {
        s.push_str(&format!("usemtl {name}\n"));
    }
    for t in &mesh.indices {
        s.push_str(&format!("f {} {} {}\n", t[0] + 1, t[1] + 1, t[2] + 1));
    }
    s
}

/// The mesh as binary little-endian PLY (`float` coordinates, `uchar`-counted `int` lists).
pub fn ply(mesh: &TriangleMesh) -> Vec<u8> {
    ply_with(mesh, false)
}

/// The mesh as binary PLY, big-endian if `big`.
pub fn ply_with(mesh: &TriangleMesh, big: bool) -> Vec<u8> {
    let mut out = Vec::with_capacity(64 + mesh.positions.len() * 12 + mesh.indices.len() * 13);
    let enc = if big {
        "binary_big_endian"
    } else {
        "binary_little_endian"
    };
    let _ = write!(
        out,
        "ply\nformat {enc} 1.0\ncomment Written by penumbra.\nelement vertex {}\n\
         property float x\nproperty float y\nproperty float z\nelement face {}\n\
         property list uchar int vertex_indices\nend_header\n",
        mesh.positions.len(),
        mesh.indices.len()
    );
    let f = |x: f32| {
        if big {
            x.to_be_bytes()
        } else {
            x.to_le_bytes()
        }
    };
    let i = |x: i32| {
        if big {
            x.to_be_bytes()
        } else {
            x.to_le_bytes()
        }
    };
    for p in &mesh.positions {
        for c in p.as_vec3().to_array() {
            out.extend_from_slice(&f(c));
        }
    }
    for t in &mesh.indices {
        out.push(3);
        for &k in t {
            out.extend_from_slice(&i(k as i32));
        }
    }
    out
}

/// The mesh as ASCII PLY.
pub fn ply_ascii(mesh: &TriangleMesh) -> String {
    let mut s = format!(
        "ply\nformat ascii 1.0\nelement vertex {}\nproperty float x\nproperty float y\n\
         property float z\nelement face {}\nproperty list uchar int vertex_indices\nend_header\n",
        mesh.positions.len(),
        mesh.indices.len()
    );
    for p in &mesh.positions {
        let q = p.as_vec3();
        s.push_str(&format!("{} {} {}\n", q.x, q.y, q.z));
    }
    for t in &mesh.indices {
        s.push_str(&format!("3 {} {} {}\n", t[0], t[1], t[2]));
    }
    s
}

/// A glTF material for [`glb`]: base color, metallic, roughness, emission.
#[derive(Clone, Debug, PartialEq)]
pub struct GlbMaterial {
    /// Name.
    pub name: String,
    /// Base color factor (RGB; alpha 1).
    pub base_color: [f32; 3],
    /// Metallic factor.
    pub metallic: f32,
    /// Roughness factor.
    pub roughness: f32,
    /// Emissive factor.
    pub emissive: [f32; 3],
}

/// The mesh as GLB: one node, one mesh, one triangle primitive (`u32` indices), and the
/// material if given.
pub fn glb(mesh: &TriangleMesh, material: Option<&GlbMaterial>) -> Vec<u8> {
    let mut bin = Vec::with_capacity(mesh.positions.len() * 12 + mesh.indices.len() * 12);
    let (mut lo, mut hi) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
    for p in &mesh.positions {
        for (a, c) in p.as_vec3().to_array().into_iter().enumerate() {
            bin.extend_from_slice(&c.to_le_bytes());
            lo[a] = lo[a].min(c);
            hi[a] = hi[a].max(c);
        }
    }
    let pos_len = bin.len();
    for t in &mesh.indices {
        for &k in t {
            bin.extend_from_slice(&k.to_le_bytes());
        }
    }
    let idx_len = bin.len() - pos_len;
    let mat = material.map(|m| {
        format!(
            r#","materials":[{{"name":{},"pbrMetallicRoughness":{{"baseColorFactor":[{},{},{},1.0],"metallicFactor":{},"roughnessFactor":{}}},"emissiveFactor":[{},{},{}]}}]"#,
            json_string(&m.name),
            m.base_color[0],
            m.base_color[1],
            m.base_color[2],
            m.metallic,
            m.roughness,
            m.emissive[0],
            m.emissive[1],
            m.emissive[2]
        )
    });
    let json = format!(
        r#"{{"asset":{{"version":"2.0","generator":"penumbra"}},"scene":0,"scenes":[{{"nodes":[0]}}],"nodes":[{{"mesh":0}}],"meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}},"indices":1{}}}]}}],"buffers":[{{"byteLength":{}}}],"bufferViews":[{{"buffer":0,"byteOffset":0,"byteLength":{pos_len}}},{{"buffer":0,"byteOffset":{pos_len},"byteLength":{idx_len}}}],"accessors":[{{"bufferView":0,"componentType":5126,"count":{},"type":"VEC3","min":[{},{},{}],"max":[{},{},{}]}},{{"bufferView":1,"componentType":5125,"count":{},"type":"SCALAR"}}]{}}}"#,
        if material.is_some() {
            r#","material":0"#
        } else {
            ""
        },
        bin.len(),
        mesh.positions.len(),
        lo[0],
        lo[1],
        lo[2],
        hi[0],
        hi[1],
        hi[2],
        mesh.indices.len() * 3,
        mat.unwrap_or_default()
    );
    let mut json = json.into_bytes();
    while json.len() % 4 != 0 {
        json.push(b' ');
    }
    while bin.len() % 4 != 0 {
        bin.push(0);
    }
    let total = 12 + 8 + json.len() + 8 + bin.len();
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(json.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&json);
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(&bin);
    out
}

/// A JSON string literal.
fn json_string(s: &str) -> String {
    let mut out = String::from("\"");
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            c if (c as u32) < 0x20 => out.push_str(&format!("\\u{:04x}", c as u32)),
            c => out.push(c),
        }
    }
    out.push('"');
    out
}
