//! Scenes and meshes built in code: the stress scenes `grid` and `bigtable` (written to
//! `scenes/` by `penumbra scenes`), and the pieces they are made of.
//!
//! Coordinates are rounded to six significant digits, as the scene files store them, so that
//! a scene built here equals the file written from it.

mod meshes;
mod polygonize;

pub use meshes::{box_triangles, bunny, displaced_sphere, subdivide, uv_sphere};
pub use polygonize::polygonize;

use super::{
    AreaLight, Camera, LightMode, Material, PointLight, RenderDefaults, SamplerKind, Scene,
    SceneTriangle, ShadingModel,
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
                meshes: Vec::new(),
                point_lights: Vec::new(),
                area_lights: Vec::new(),
                schemes: Vec::new(),
                views: Vec::new(),
                defaults: RenderDefaults {
                    light: LightMode::Area,
                    light_samples: 40,
                    spp: 16,
                    max_depth: 4,
                    model: ShadingModel::Physical,
                    sampler: SamplerKind::Halton,
                    gi: crate::scene::GiMode::Off,
                },
                warnings: Vec::new(),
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
            from_mesh: None,
            albedo: Vec3::ZERO,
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

/// A generated scene file: its stem, the scene, the comment it starts with, and the model
/// files it refers to (name and bytes), written beside it.
pub struct Generated {
    /// File stem (`grid` for `grid.toml`).
    pub stem: &'static str,
    /// The scene.
    pub scene: Scene,
    /// The comment at the top of its file.
    pub comment: &'static str,
    /// Model files: name (relative to the scene file) and contents.
    pub models: Vec<(String, Vec<u8>)>,
}

/// The seed room and light with the [`bunny`] on the floor where the hexahedron stands, two
/// times its size, in the bunny's own material (the seed hexahedron's color); the seed's
/// schemes with the bunny for the hexahedron. The mesh refers to `bunny.obj`.
pub fn bunny_scene() -> Scene {
    let mut scene = super::seed_scene();
    let hex = scene
        .material_index("hexahedron")
        .expect("the seed scene has a hexahedron") as u32;
    scene.triangles.retain(|t| t.material != hex);
    scene.materials[hex as usize].name = "bunny".into();
    // Materials stay in name order, as the loader keeps them.
    let order: Vec<String> = {
        let mut names: Vec<String> = scene.materials.iter().map(|m| m.name.clone()).collect();
        names.sort();
        names
    };
    let old = scene.materials.clone();
    let new_index = |i: u32| {
        order
            .iter()
            .position(|n| *n == old[i as usize].name)
            .expect("a name") as u32
    };
    for t in &mut scene.triangles {
        t.material = new_index(t.material);
    }
    for sc in &mut scene.schemes {
        for e in &mut sc.entries {
            e.material = new_index(e.material);
        }
        // As the loader orders them.
        sc.entries.sort_by_key(|e| e.material);
    }
    scene.materials.sort_by(|a, b| a.name.cmp(&b.name));
    scene.name = "bunny".into();
    let spec = super::MeshSpec {
        file: "bunny.obj".into(),
        path: "bunny.obj".into(),
        material: Some("bunny".into()),
        scale: 2.2,
        rotate_deg: [0.0, -35.0, 0.0],
        translate: [0.05, 0.0, -0.6],
    };
    let bunny_index = scene.material_index("bunny").expect("bunny") as u32;
    // Through the reader, as the scene file's loading will take it (tobj numbers an OBJ's
    // vertices by first use).
    let text = crate::scene::import::write::obj(&bunny(), None);
    let imported = crate::scene::import::import_bytes(
        text.as_bytes(),
        crate::scene::import::ModelFormat::Obj,
        "bunny.obj",
        None,
    )
    .expect("the bunny reads back");
    let mesh = super::meshes::place(
        imported,
        spec,
        Some(bunny_index),
        0,
        &mut scene.materials,
        &mut scene.area_lights,
        &mut scene.warnings,
    );
    scene.meshes.push(mesh);
    scene
}

/// The seed room with the model file `file` (in the bunny's material, placed by `spec`
/// as in [`bunny_scene`]) in place of the hexahedron; the mesh's triangles are not loaded (the
/// scene is for writing).
fn room_with(
    name: &str,
    file: &str,
    scale: f64,
    rotate_deg: [f64; 3],
    translate: [f64; 3],
) -> Scene {
    let mut scene = bunny_scene();
    scene.name = name.into();
    let m = &mut scene.meshes[0];
    m.spec.file = file.into();
    m.spec.path = file.into();
    m.spec.scale = scale;
    m.spec.rotate_deg = rotate_deg;
    m.spec.translate = translate;
    m.mesh = super::TriangleMesh::default();
    m.materials.clear();
    scene
}

/// The seed room with its square light as an emissive OBJ mesh of `k x k` cells (two
/// triangles each, the same square, radiance and orientation), for the light BVH's cost
/// against the seed's two-triangle light. The mesh's triangles are not loaded (the scene is
/// for writing); returns the scene and the OBJ and MTL files.
pub fn tessellated_light_scene(name: &str, k: usize) -> (Scene, Vec<(String, Vec<u8>)>) {
    let light = &super::seed_scene().area_lights[0];
    let corners = light.triangles.iter().flatten().copied();
    let (lo, hi) = corners.fold(
        (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
        |(lo, hi), p| (lo.min(p), hi.max(p)),
    );
    let at = |i: usize, j: usize| {
        DVec3::new(
            lo.x + (hi.x - lo.x) * i as f64 / k as f64,
            lo.y,
            lo.z + (hi.z - lo.z) * j as f64 / k as f64,
        )
    };
    let mut mesh = super::TriangleMesh::default();
    for i in 0..=k {
        for j in 0..=k {
            mesh.positions.push(at(i, j));
        }
    }
    let v = |i: usize, j: usize| (i * (k + 1) + j) as u32;
    for i in 0..k {
        for j in 0..k {
            // As the seed's triangles: emitting downward.
            mesh.indices.push([v(i, j), v(i + 1, j), v(i + 1, j + 1)]);
            mesh.indices.push([v(i, j), v(i + 1, j + 1), v(i, j + 1)]);
        }
    }
    emissive_light_scene(name, &mesh, light.color * light.radiance)
}

/// The seed room with its square light replaced by `mesh` (world coordinates) as an emissive
/// OBJ of emission `e`, rendered with the physical model by default (the classic model would
/// take the emission, 12 for the seed's radiance, as its light color); the mesh's triangles
/// are not loaded (the scene is for writing). Returns the scene and the OBJ and MTL files.
pub fn emissive_light_scene(
    name: &str,
    mesh: &super::TriangleMesh,
    e: Vec3,
) -> (Scene, Vec<(String, Vec<u8>)>) {
    let mut scene = super::seed_scene();
    scene.name = name.into();
    scene.area_lights.clear();
    scene.defaults.model = ShadingModel::Physical;
    let obj_name = format!("{name}.obj");
    let mtl_name = format!("{name}.mtl");
    let mtl = format!("newmtl light\nKd 0 0 0\nKe {} {} {}\n", e.x, e.y, e.z);
    let obj = crate::scene::import::write::obj(mesh, Some((&mtl_name, "light")));
    scene.meshes.push(super::SceneMesh {
        spec: super::MeshSpec {
            file: obj_name.clone(),
            path: obj_name.clone().into(),
            material: None,
            scale: 1.0,
            rotate_deg: [0.0; 3],
            translate: [0.0; 3],
        },
        mesh: super::TriangleMesh::default(),
        materials: Vec::new(),
    });
    (
        scene,
        vec![(obj_name, obj.into_bytes()), (mtl_name, mtl.into_bytes())],
    )
}

/// The large scenes (`penumbra scenes --large`, not committed): the seed room with the
/// [`bunny`] midpoint-subdivided four times (about 10^6 flat triangles; the same surface, so
/// the same image as `bunny.toml`) from binary PLY, GLB and OBJ, and with a finely tessellated
/// [`displaced_sphere`] (10^6 triangles, no two neighbours coplanar) from binary PLY; and the
/// seed with its light as a 10 082-triangle emissive mesh ([`tessellated_light_scene`]).
pub fn large() -> Vec<Generated> {
    use crate::scene::import::write::{glb, obj, ply};
    let b = bunny_scene();
    let spec = &b.meshes[0].spec;
    let (sc, rot, tr) = (spec.scale, spec.rotate_deg, spec.translate);
    let big = subdivide(&bunny(), 4);
    let sphere = displaced_sphere(500, 1.0);
    let bunny_comment = "The seed room with the bunny of bunny.toml midpoint-subdivided four times (about\n\
                         10^6 flat triangles, the same surface). Generated by `penumbra scenes --large`.";
    vec![
        Generated {
            stem: "bunny-1m",
            scene: room_with("bunny-1m", "bunny-1m.ply", sc, rot, tr),
            comment: bunny_comment,
            models: vec![("bunny-1m.ply".into(), ply(&big))],
        },
        Generated {
            stem: "bunny-1m-glb",
            scene: room_with("bunny-1m-glb", "bunny-1m.glb", sc, rot, tr),
            comment: bunny_comment,
            models: vec![("bunny-1m.glb".into(), glb(&big, None))],
        },
        Generated {
            stem: "bunny-1m-obj",
            scene: room_with("bunny-1m-obj", "bunny-1m.obj", sc, rot, tr),
            comment: bunny_comment,
            models: vec![("bunny-1m.obj".into(), obj(&big, None).into_bytes())],
        },
        Generated {
            stem: "sphere-1m",
            scene: room_with(
                "sphere-1m",
                "sphere-1m.ply",
                0.42,
                [0.0; 3],
                [0.0, 0.5, -0.6],
            ),
            comment: "The seed room with a displaced, finely tessellated sphere (10^6 triangles, no two\n\
                      neighbours coplanar) where the hexahedron stands. Generated by `penumbra scenes --large`.",
            models: vec![("sphere-1m.ply".into(), ply(&sphere))],
        },
        {
            // A ball of about 10^4 triangles where the square light hangs.
            let ball = uv_sphere(70, 72, |_| 0.2).mapped(|p| p + DVec3::new(0.0, 2.6, -0.6));
            let (scene, models) = emissive_light_scene("ball-light-10k", &ball, Vec3::splat(12.0));
            Generated {
                stem: "ball-light-10k",
                scene,
                comment: "The seed scene with its square light replaced by a glowing ball of 9 936\n\
                          triangles (radius 0.2 m, radiance 12): a curved light sampled through the\n\
                          light BVH. Generated by `penumbra scenes --large`.",
                models,
            }
        },
        {
            let (scene, models) = tessellated_light_scene("light-10k", 71);
            Generated {
                stem: "light-10k",
                scene,
                comment: "The seed scene with its square light as an emissive mesh of 10 082 triangles\n\
                          (the same square and radiance; Ke = 12, so the classic model's light is 12x\n\
                          brighter: physical by default), sampled on its outline's fan as the seed's\n\
                          square is. Generated by `penumbra scenes --large`.",
                models,
            }
        },
    ]
}

/// The generated scene files, with the comments they start with.
pub fn generated() -> Vec<Generated> {
    vec![
        Generated {
            stem: "grid",
            scene: grid(),
            comment: "Many small occluders: a 16 x 16 grid of small bipyramids (1536 triangles) under the\n\
                      seed's square light, in the seed's room. Most floor points see a few occluders'\n\
                      shadow volumes: the classification must find them among hundreds.\n\
                      Generated by `penumbra scenes` (penumbra_core::scene::procedural::grid).",
            models: Vec::new(),
        },
        Generated {
            stem: "bigtable",
            scene: bigtable(),
            comment: "A large light close to geometry: a 2.4 m x 2.4 m light 0.49 m above a table top,\n\
                      with a bipyramid and a thin slab on the table and a chair-like block beside it.\n\
                      Penumbrae are wide and cover most of the table and floor.\n\
                      Generated by `penumbra scenes` (penumbra_core::scene::procedural::bigtable).",
            models: Vec::new(),
        },
        Generated {
            stem: "bunny",
            scene: bunny_scene(),
            comment: "The seed room and light with a scanned-looking bunny (bunny.obj, about 3 900\n\
                      irregular triangles) on the floor where the seed's hexahedron stands.\n\
                      Generated by `penumbra scenes` (penumbra_core::scene::procedural::bunny_scene).",
            models: vec![(
                "bunny.obj".into(),
                crate::scene::import::write::obj(&bunny(), None).into_bytes(),
            )],
        },
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{parse_scene_in, scene_to_toml};

    /// The committed scene files are what the builders make (so the files cannot drift from
    /// the code that documents them), and the writer's file reads back to the same scene.
    #[test]
    fn committed_scene_files_equal_the_builders() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes");
        for g in generated() {
            for (name, bytes) in &g.models {
                let committed = std::fs::read(dir.join(name)).expect("the committed model file");
                assert!(committed == *bytes, "{name} differs from the builder");
            }
            let path = dir.join(format!("{}.toml", g.stem));
            let text = std::fs::read_to_string(&path).expect("the committed scene file");
            let mut file =
                parse_scene_in(&text, g.stem, Some(&dir)).expect("the committed file loads");
            for m in &mut file.meshes {
                m.spec.path = m.spec.file.clone().into();
            }
            assert_eq!(file, g.scene, "{} differs from the builder", path.display());
            let written = scene_to_toml(&g.scene, g.comment).expect("writes");
            let mut back =
                parse_scene_in(&written, g.stem, Some(&dir)).expect("the written file loads");
            for m in &mut back.meshes {
                m.spec.path = m.spec.file.clone().into();
            }
            assert_eq!(back, g.scene);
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
