//! The closed test meshes and the placements (scale, translation, camera) they are tested at.

use glam::{DVec3, Vec3};
use penumbra_core::prepared::PreparedScene;
use penumbra_core::sampling::Rng;
use penumbra_core::scene::procedural::uv_sphere;
use penumbra_core::scene::{
    Camera, LightMode, Material, RenderDefaults, SamplerKind, Scene, SceneTriangle, ShadingModel,
};

/// Uniform index in `0..n` (`n > 0`).
#[inline]
pub(crate) fn index(r: &mut Rng, n: usize) -> usize {
    ((r.uniform() as f64 * n as f64) as usize).min(n - 1)
}

/// Uniform in [-1, 1)^3.
#[inline]
pub(crate) fn rand_box(r: &mut Rng) -> DVec3 {
    DVec3::new(r.uniform() as f64, r.uniform() as f64, r.uniform() as f64) * 2.0 - 1.0
}

/// Uniform in the unit ball.
pub(crate) fn rand_ball(r: &mut Rng) -> DVec3 {
    loop {
        let v = rand_box(r);
        if v.length_squared() <= 1.0 {
            return v;
        }
    }
}

/// Where ray origins strictly inside a mesh come from (mesh frame, unit scale).
#[derive(Clone, Copy, Debug)]
enum Interior {
    /// A ball of this radius around the origin.
    Ball(f64),
    /// Near the axis of the needle: `|y| <= 0.5`, radial distance `<= r (1 - |y|) / 4`.
    Needle(f64),
}

/// A closed triangle mesh in its own frame (size about 1, centred on the origin).
#[derive(Clone, Debug)]
pub(crate) struct Mesh {
    /// Name shown in the table.
    pub name: &'static str,
    /// Triangles, outward normals.
    pub tris: Vec<[DVec3; 3]>,
    interior: Interior,
}

impl Mesh {
    /// The shortest edge, in the mesh frame.
    pub fn min_edge(&self) -> f64 {
        self.tris
            .iter()
            .flat_map(|t| [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])])
            .map(|(a, b)| (a - b).length())
            .fold(f64::INFINITY, f64::min)
    }

    /// Whether `f32` local coordinates at this placement resolve the mesh's shortest edge to
    /// 1e-2 (always true with the camera near the mesh; with the camera at the origin and the
    /// mesh 10^6 away, coordinates are spaced 0.06 apart).
    pub fn resolved_at(&self, p: &Placement) -> bool {
        let far = (p.offset - p.eye).length() + 2.0 * p.scale;
        let ulp = (far as f32).next_up() as f64 - far as f32 as f64;
        ulp * 100.0 <= self.min_edge() * p.scale
    }

    /// A random point well inside the mesh.
    pub fn interior_point(&self, r: &mut Rng) -> DVec3 {
        match self.interior {
            Interior::Ball(rad) => rand_ball(r) * rad,
            Interior::Needle(rad) => {
                let y = (r.uniform() as f64 - 0.5) * 1.0;
                let q = rand_ball(r) * (rad * (1.0 - y.abs()) * 0.25);
                DVec3::new(q.x, y, q.z)
            }
        }
    }
}

/// A UV sphere with shared vertices, each pushed to a random radius in [0.8, 1.2].
fn perturbed_sphere(r: &mut Rng, rings: usize, segments: usize) -> Mesh {
    let m = uv_sphere(rings, segments, |_| 0.8 + 0.4 * r.uniform() as f64);
    Mesh {
        name: "sphere",
        tris: m.triangles().collect(),
        // The facets stay farther than 0.8 cos(pi / rings) > 0.7 from the centre.
        interior: Interior::Ball(0.3),
    }
}

/// The seed scene's hexahedron (triangular bipyramid), exactly as in `scenes/seed.toml`,
/// centred on its equator's centroid.
fn seed_hexahedron() -> Mesh {
    let s = penumbra_core::scene::seed_scene();
    let m = s
        .material_index("hexahedron")
        .expect("the seed scene has a hexahedron") as u32;
    let c = DVec3::new(0.0, 0.9, -0.6);
    Mesh {
        name: "hexahedron",
        tris: s
            .triangles
            .iter()
            .filter(|t| t.material == m)
            .map(|t| t.v.map(|v| v - c))
            .collect(),
        // The faces are at least ~0.25 from the centre.
        interior: Interior::Ball(0.1),
    }
}

/// A needle: a bipyramid of `m` long thin slivers per half (aspect ratio about 1000), its
/// equator vertices jittered in radius and height and its apexes slightly off-axis.
fn needle(r: &mut Rng, m: usize) -> Mesh {
    let rad = 0.005;
    let ring: Vec<DVec3> = (0..m)
        .map(|j| {
            let phi = std::f64::consts::TAU * j as f64 / m as f64;
            let k = rad * (0.85 + 0.3 * r.uniform() as f64);
            DVec3::new(
                k * phi.cos(),
                rad * 0.1 * (r.uniform() as f64 - 0.5),
                k * phi.sin(),
            )
        })
        .collect();
    let top = DVec3::new(rad * 0.1, 1.0, -rad * 0.05);
    let bottom = DVec3::new(-rad * 0.07, -1.0, rad * 0.1);
    let mut tris = Vec::new();
    for j in 0..m {
        let (a, b) = (ring[j], ring[(j + 1) % m]);
        tris.push([top, b, a]);
        tris.push([bottom, a, b]);
    }
    Mesh {
        name: "needle",
        tris,
        interior: Interior::Needle(rad * 0.85),
    }
}

/// The three test meshes: perturbed sphere, seed hexahedron, sliver needle.
pub(crate) fn meshes(seed: u64) -> Vec<Mesh> {
    let mut r = Rng::new(penumbra_core::sampling::hash(&[seed, 0x4d45]));
    vec![
        perturbed_sphere(&mut r, 16, 23),
        seed_hexahedron(),
        needle(&mut r, 32),
    ]
}

/// Where a mesh sits in the world and where the camera (the local origin penumbra re-centres
/// on, see [`penumbra_core::accel`]) is.
#[derive(Clone, Debug)]
pub(crate) struct Placement {
    /// Mesh frame to world: scale.
    pub scale: f64,
    /// Mesh frame to world: translation.
    pub offset: DVec3,
    /// The camera eye in world coordinates.
    pub eye: DVec3,
    /// True when the camera is close to the mesh (how a translated scene renders); false when
    /// it stays at the world origin while the mesh is far away.
    pub near: bool,
}

impl Placement {
    /// A mesh-frame point in world coordinates.
    pub fn world(&self, p: DVec3) -> DVec3 {
        p * self.scale + self.offset
    }
    /// A world point in local (camera-relative, `f32`) coordinates, exactly as [`PreparedScene`] does.
    pub fn local(&self, p: DVec3) -> Vec3 {
        (p - self.eye).as_vec3()
    }
    /// A short label such as `1e3 @1e6 far`.
    pub fn label(&self) -> String {
        let off = self.offset.length();
        let cam = if self.near { "near" } else { "far" };
        if off == 0.0 {
            format!("x{:e}", self.scale)
        } else {
            format!("x{:e} +{:e} {cam}", self.scale, off)
        }
    }
}

/// Translation used for the far-from-origin placements (length 10^6).
pub(crate) const FAR_OFFSET: DVec3 = DVec3::new(6e5, 6.4e5, -4.8e5);

/// Scales 1e-3 … 1e5 at the origin; translated by 10^6 with the camera nearby; and translated
/// by 10^6 with the camera left at the origin wherever `f32` can still represent the mesh to
/// 1e-3 of its size.
pub(crate) fn placements() -> Vec<Placement> {
    let mut out = Vec::new();
    for e in -3..=5 {
        let scale = 10f64.powi(e);
        out.push(Placement {
            scale,
            offset: DVec3::ZERO,
            eye: DVec3::ZERO,
            near: true,
        });
        out.push(Placement {
            scale,
            offset: FAR_OFFSET,
            eye: FAR_OFFSET + DVec3::new(0.37, 0.21, 2.9) * scale,
            near: true,
        });
        let ulp = ((FAR_OFFSET.length() + 2.0 * scale) as f32).next_up() as f64
            - (FAR_OFFSET.length() + 2.0 * scale) as f32 as f64;
        if ulp * 1e3 <= scale {
            out.push(Placement {
                scale,
                offset: FAR_OFFSET,
                eye: DVec3::ZERO,
                near: false,
            });
        }
    }
    out
}

/// A scene holding only `tris` (world coordinates), its camera at `eye`.
pub(crate) fn scene_of(tris: &[[DVec3; 3]], eye: DVec3) -> Scene {
    Scene {
        name: "stress".into(),
        camera: Camera {
            eye,
            look_at: eye + DVec3::Z,
            up: DVec3::Y,
            vfov_deg: 45.0,
            width: 1,
            height: 1,
        },
        materials: vec![Material {
            name: "m".into(),
            albedo: Vec3::splat(0.5),
            ks: 0.0,
        }],
        ambient: 0.0,
        triangles: tris
            .iter()
            .map(|v| SceneTriangle { v: *v, material: 0 })
            .collect(),
        meshes: Vec::new(),
        point_lights: Vec::new(),
        area_lights: Vec::new(),
        schemes: Vec::new(),
        views: Vec::new(),
        defaults: RenderDefaults {
            light: LightMode::Area,
            light_samples: 1,
            spp: 1,
            max_depth: 0,
            model: ShadingModel::Classic,
            sampler: SamplerKind::Halton,
            gi: Default::default(),
        },
        warnings: Vec::new(),
    }
}

/// A mesh at a placement, prepared by penumbra's own pipeline ([`PreparedScene::new`]).
pub(crate) struct Placed<'a> {
    pub mesh: &'a Mesh,
    pub place: Placement,
    pub accel: PreparedScene,
}

impl<'a> Placed<'a> {
    pub fn new(mesh: &'a Mesh, place: Placement) -> Self {
        let world: Vec<[DVec3; 3]> = mesh
            .tris
            .iter()
            .map(|t| t.map(|v| place.world(v)))
            .collect();
        let accel = PreparedScene::new(&scene_of(&world, place.eye), LightMode::Area);
        Placed { mesh, place, accel }
    }
    /// A random point inside the mesh, in local coordinates.
    pub fn interior_local(&self, r: &mut Rng) -> Vec3 {
        self.place
            .local(self.place.world(self.mesh.interior_point(r)))
    }
}
