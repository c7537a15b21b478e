//! Scenes and meshes built in code: the stress scenes `grid` and `bigtable` (written to
//! `scenes/` by `penumbra scenes`), and the pieces they are made of.
//!
//! Coordinates are rounded to six significant digits, as the scene files store them, so that
//! a scene built here equals the file written from it.

use super::{
    AreaLight, Camera, LightMode, Material, PointLight, RenderDefaults, SamplerKind, Scene,
    SceneTriangle, ShadingModel, TriangleMesh,
};
use glam::{DVec3, Vec3};

/// `x` rounded to six significant digits.
fn g6(x: f64) -> f64 {
    format!("{x:.5e}").parse().unwrap_or(x)
}

fn p(x: f64, y: f64, z: f64) -> DVec3 {
    DVec3::new(g6(x), g6(y), g6(z))
}

/// A scene under construction: materials by name, triangles.
struct Builder {
    scene: Scene,
}

impl Builder {
    fn new(name: &str, ambient: f32, eye: DVec3, look_at: DVec3) -> Builder {
        Builder {
            scene: Scene {
                name: name.into(),
                camera: Camera {
                    eye,
                    look_at,
                    up: DVec3::Y,
                    vfov_deg: 55.0,
                    width: 640,
                    height: 480,
                },
                materials: Vec::new(),
                ambient,
                triangles: Vec::new(),
                point_lights: Vec::new(),
                area_lights: Vec::new(),
                schemes: Vec::new(),
                defaults: RenderDefaults {
                    light: LightMode::Area,
                    light_samples: 40,
                    spp: 16,
                    max_depth: 4,
                    model: ShadingModel::Physical,
                    sampler: SamplerKind::Halton,
                },
            },
        }
    }

    fn material(&mut self, name: &str, albedo: [f32; 3], ks: f32) {
        self.scene.materials.push(Material {
            name: name.into(),
            albedo: Vec3::from_array(albedo),
            ks,
        });
        // The loader keeps materials in name order.
        self.scene.materials.sort_by(|a, b| a.name.cmp(&b.name));
    }

    fn tri(&mut self, material: &str, v: [DVec3; 3]) {
        let material = self
            .scene
            .material_index(material)
            .expect("materials are added before their triangles") as u32;
        self.scene.triangles.push(SceneTriangle { v, material });
    }

    /// A quadrilateral as two triangles `(a, b, c)` and `(a, c, d)`.
    fn quad(&mut self, material: &str, [a, b, c, d]: [DVec3; 4]) {
        self.tri(material, [a, b, c]);
        self.tri(material, [a, c, d]);
    }

    /// The seed's closed room, `x` in `[-2, 2]`, `y` in `[0, 3]`, `z` in `[-3, 3]`, normals
    /// facing in: materials `floor`, `ceiling` and `walls`.
    fn room(&mut self) {
        let (x, y, z) = (2.0, 3.0, 3.0);
        let quads = [
            (
                "floor",
                [p(-x, 0.0, -z), p(-x, 0.0, z), p(x, 0.0, z), p(x, 0.0, -z)],
            ),
            (
                "ceiling",
                [p(-x, y, -z), p(x, y, -z), p(x, y, z), p(-x, y, z)],
            ),
            (
                "walls",
                [p(-x, 0.0, -z), p(x, 0.0, -z), p(x, y, -z), p(-x, y, -z)],
            ),
            (
                "walls",
                [p(-x, 0.0, z), p(-x, y, z), p(x, y, z), p(x, 0.0, z)],
            ),
            (
                "walls",
                [p(-x, 0.0, -z), p(-x, y, -z), p(-x, y, z), p(-x, 0.0, z)],
            ),
            (
                "walls",
                [p(x, 0.0, -z), p(x, 0.0, z), p(x, y, z), p(x, y, -z)],
            ),
        ];
        for (m, q) in quads {
            self.quad(m, q);
        }
    }

    /// A triangular bipyramid (the seed's hexahedron shape): equator radius `r` at height `c.y`,
    /// half-height `h`, turned by `turn` radians about the vertical; faces counter-clockwise
    /// seen from outside.
    fn bipyramid(&mut self, material: &str, c: [f64; 3], r: f64, h: f64, turn: f64) {
        let [cx, cy, cz] = c;
        let eq: Vec<DVec3> = (0..3)
            .map(|k| {
                let a = turn + k as f64 * 2.0 * std::f64::consts::PI / 3.0;
                p(cx + r * a.cos(), cy, cz + r * a.sin())
            })
            .collect();
        let (top, bot) = (p(cx, cy + h, cz), p(cx, cy - h, cz));
        for k in 0..3 {
            let (a, b) = (eq[k], eq[(k + 1) % 3]);
            self.tri(material, [b, a, top]);
            self.tri(material, [a, b, bot]);
        }
    }

    /// An axis-aligned box, faces outward.
    fn cuboid(&mut self, material: &str, lo: [f64; 3], hi: [f64; 3]) {
        let ([x0, y0, z0], [x1, y1, z1]) = (lo, hi);
        let faces = [
            [p(x0, y1, z0), p(x0, y1, z1), p(x1, y1, z1), p(x1, y1, z0)],
            [p(x0, y0, z0), p(x1, y0, z0), p(x1, y0, z1), p(x0, y0, z1)],
            [p(x0, y0, z1), p(x1, y0, z1), p(x1, y1, z1), p(x0, y1, z1)],
            [p(x0, y0, z0), p(x0, y1, z0), p(x1, y1, z0), p(x1, y0, z0)],
            [p(x0, y0, z0), p(x0, y0, z1), p(x0, y1, z1), p(x0, y1, z0)],
            [p(x1, y0, z0), p(x1, y1, z0), p(x1, y1, z1), p(x1, y0, z1)],
        ];
        for q in faces {
            self.quad(material, q);
        }
    }

    /// A horizontal square light at height `y` (two triangles emitting downward) over
    /// `x` in `[x0, x1]`, `z` in `[z0, z1]`.
    fn ceiling_light(
        &mut self,
        [x0, x1]: [f64; 2],
        y: f64,
        [z0, z1]: [f64; 2],
        color: [f32; 3],
        radiance: f32,
    ) {
        self.scene.area_lights.push(AreaLight {
            triangles: vec![
                [p(x0, y, z0), p(x1, y, z0), p(x1, y, z1)],
                [p(x0, y, z0), p(x1, y, z1), p(x0, y, z1)],
            ],
            color: Vec3::from_array(color),
            radiance,
        });
    }

    fn point_light(&mut self, position: DVec3, intensity: f32) {
        self.scene.point_lights.push(PointLight {
            position,
            color: Vec3::ONE,
            intensity,
        });
    }
}

/// Many small occluders: a 16 x 16 grid of small bipyramids (1536 triangles) under the seed's
/// square light, in the seed's room. Most floor points see a few occluders' shadow volumes: the
/// classification must find them among hundreds.
pub fn grid() -> Scene {
    let mut b = Builder::new("grid", 0.02, p(0.0, 1.9, 2.7), p(0.0, 0.4, -0.6));
    b.material("floor", [0.15, 0.25, 0.75], 0.3);
    b.material("ceiling", [0.15, 0.25, 0.75], 0.3);
    b.material("walls", [0.20, 0.65, 0.25], 0.05);
    b.material("pyramids", [0.80, 0.22, 0.18], 0.0);
    b.room();
    let n = 16;
    for i in 0..n {
        for j in 0..n {
            let x = -1.5 + 3.0 * i as f64 / (n - 1) as f64;
            let z = -2.4 + 3.0 * j as f64 / (n - 1) as f64;
            let y = 0.35 + 0.1 * ((i + j) % 3) as f64;
            let turn = 0.3 * i as f64 + 0.7 * j as f64;
            b.bipyramid("pyramids", [x, y, z], 0.07, 0.09, turn);
        }
    }
    b.ceiling_light([-0.35, 0.35], 2.9, [-1.25, -0.55], [1.0, 1.0, 1.0], 12.0);
    b.point_light(p(0.0, 2.85, -0.9), 5.88);
    b.scene
}

/// A large light close to geometry: a 2.4 m x 2.4 m light 0.49 m above a table top, with a
/// bipyramid and a thin slab on the table and a chair-like block beside it. Penumbrae are wide
/// and cover most of the table and floor: little is fully lit or fully hidden.
pub fn bigtable() -> Scene {
    let mut b = Builder::new("bigtable", 0.02, p(0.0, 1.05, 2.7), p(0.0, 0.75, -0.8));
    b.material("floor", [0.55, 0.50, 0.45], 0.1);
    b.material("ceiling", [0.7, 0.7, 0.7], 0.0);
    b.material("walls", [0.35, 0.45, 0.60], 0.05);
    b.material("table", [0.60, 0.40, 0.25], 0.15);
    b.material("objects", [0.80, 0.22, 0.18], 0.05);
    b.room();
    b.cuboid("table", [-1.0, 0.70, -1.6], [1.0, 0.76, -0.2]);
    for lx in [-0.95, 0.89] {
        for lz in [-1.55, -0.31] {
            b.cuboid("table", [lx, 0.0, lz], [lx + 0.06, 0.70, lz + 0.06]);
        }
    }
    b.bipyramid("objects", [-0.3, 0.95, -0.9], 0.22, 0.18, 0.0);
    b.cuboid("objects", [0.25, 0.76, -1.3], [0.75, 0.80, -0.5]);
    b.cuboid("objects", [1.2, 0.0, -0.9], [1.6, 0.45, -0.5]);
    b.ceiling_light([-1.2, 1.2], 1.25, [-2.1, 0.3], [1.0, 0.95, 0.9], 3.0);
    b.point_light(p(0.0, 1.2, -0.9), 5.0);
    b.scene
}

/// A closed UV sphere around the origin with shared vertices: a vertex at each pole and
/// `rings - 1` rings of `segments` vertices, the vertex in unit direction `d` at distance
/// `radius(d)` (called once per vertex, north pole first, ring by ring, south pole last).
/// Normals face outward.
pub fn uv_sphere(
    rings: usize,
    segments: usize,
    mut radius: impl FnMut(DVec3) -> f64,
) -> TriangleMesh {
    assert!(
        rings >= 2 && segments >= 3,
        "a sphere needs 2 rings and 3 segments"
    );
    let mut positions = vec![DVec3::Y * radius(DVec3::Y)];
    for i in 1..rings {
        let theta = std::f64::consts::PI * i as f64 / rings as f64;
        for j in 0..segments {
            let phi = std::f64::consts::TAU * j as f64 / segments as f64;
            let d = DVec3::new(
                theta.sin() * phi.cos(),
                theta.cos(),
                theta.sin() * phi.sin(),
            );
            positions.push(d * radius(d));
        }
    }
    positions.push(-DVec3::Y * radius(-DVec3::Y));
    let last = (positions.len() - 1) as u32;
    let ring = |i: usize, j: usize| (1 + (i - 1) * segments + (j % segments)) as u32;
    let mut indices = Vec::with_capacity(2 * rings * segments);
    for j in 0..segments {
        indices.push([0, ring(1, j + 1), ring(1, j)]);
        indices.push([last, ring(rings - 1, j), ring(rings - 1, j + 1)]);
    }
    for i in 1..rings - 1 {
        for j in 0..segments {
            indices.push([ring(i, j), ring(i, j + 1), ring(i + 1, j + 1)]);
            indices.push([ring(i, j), ring(i + 1, j + 1), ring(i + 1, j)]);
        }
    }
    TriangleMesh { positions, indices }
}

/// The generated scenes by file stem, with the comment their files start with.
pub fn generated() -> Vec<(&'static str, Scene, &'static str)> {
    vec![
        (
            "grid",
            grid(),
            "Many small occluders: a 16 x 16 grid of small bipyramids (1536 triangles) under the\n\
             seed's square light, in the seed's room. Most floor points see a few occluders'\n\
             shadow volumes: the classification must find them among hundreds.\n\
             Generated by `penumbra scenes` (penumbra_core::scene::procedural::grid).",
        ),
        (
            "bigtable",
            bigtable(),
            "A large light close to geometry: a 2.4 m x 2.4 m light 0.49 m above a table top,\n\
             with a bipyramid and a thin slab on the table and a chair-like block beside it.\n\
             Penumbrae are wide and cover most of the table and floor.\n\
             Generated by `penumbra scenes` (penumbra_core::scene::procedural::bigtable).",
        ),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{parse_scene, scene_to_toml};

    /// The committed scene files are what the builders make (so the files cannot drift from
    /// the code that documents them), and the writer's file reads back to the same scene.
    #[test]
    fn committed_scene_files_equal_the_builders() {
        for (stem, scene, comment) in generated() {
            let path = format!("{}/../scenes/{stem}.toml", env!("CARGO_MANIFEST_DIR"));
            let text = std::fs::read_to_string(&path).expect("the committed scene file");
            let file = parse_scene(&text, &path).expect("the committed file loads");
            assert_eq!(file, scene, "{path} differs from the builder");
            let written = scene_to_toml(&scene, comment).expect("writes");
            let back = parse_scene(&written, stem).expect("the written file loads");
            assert_eq!(back, scene);
        }
    }

    #[test]
    fn uv_spheres_are_closed_and_face_outward() {
        let m = uv_sphere(6, 7, |d| 1.0 + 0.1 * d.x);
        assert_eq!(m.positions.len(), 2 + 5 * 7);
        assert_eq!(m.indices.len(), 2 * 7 * 5);
        // Closed: every edge is shared by exactly two triangles, in opposite directions.
        let mut edges = std::collections::HashMap::new();
        for t in &m.indices {
            for k in 0..3 {
                *edges.entry((t[k], t[(k + 1) % 3])).or_insert(0) += 1;
            }
        }
        for (&(a, b), &n) in &edges {
            assert_eq!(n, 1, "edge {a}-{b}");
            assert_eq!(edges.get(&(b, a)), Some(&1), "edge {a}-{b} has no twin");
        }
        for t in m.triangles() {
            let n = (t[1] - t[0]).cross(t[2] - t[0]);
            assert!(n.dot(t[0] + t[1] + t[2]) > 0.0);
        }
    }

    #[test]
    fn bipyramid_faces_point_outward() {
        let mut b = Builder::new("t", 0.0, DVec3::Z, DVec3::ZERO);
        b.material("m", [0.5; 3], 0.0);
        b.bipyramid("m", [0.1, 0.2, 0.3], 0.5, 0.4, 0.7);
        let c = DVec3::new(0.1, 0.2, 0.3);
        assert_eq!(b.scene.triangles.len(), 6);
        for t in &b.scene.triangles {
            let n = (t.v[1] - t.v[0]).cross(t.v[2] - t.v[0]);
            assert!(n.dot((t.v[0] + t.v[1] + t.v[2]) / 3.0 - c) > 0.0);
        }
    }
}
