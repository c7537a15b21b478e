//! The prepared scene: geometry re-centred on a local origin and converted to `f32` (so a scene
//! 10^6 m from the origin keeps full precision), a BVH over it, the lights that are on, and
//! what the visibility analysis found per light. Built once per scene geometry and light mode;
//! materials are not baked in, so recoloring a scene reuses it. Like Mitsuba's `Scene`, it is
//! the query API the integrators use.

use crate::bvh::Bvh;
use crate::geometry::{Bounds3, Triangle};
use crate::lights::{LightPolygon, LightSphere, Lights, convex_outward, flat};
use crate::scene::{LightMode, Scene};
use crate::visibility::{Occluders, UnblockedMap, unblocked_surfaces};
use glam::{DVec3, Vec3};

mod shells;
mod silhouette;
pub use shells::{ClosedShells, SHELL_SCENE_LIMIT, Shell};
pub use silhouette::Silhouette;

/// What a primitive of the BVH is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Prim {
    /// A surface with this material index.
    Surface(u32),
    /// A triangle of an area light: index into [`Lights::area_tris`].
    Emitter(u32),
}

/// A closed convex area light that fills its bounding sphere, sampled through the cone of
/// directions the sphere subtends.
#[derive(Debug)]
pub struct ConeLight {
    /// Holds every point of the light.
    pub sphere: LightSphere,
    /// The light's own triangles (BVH input indices): from a point that sees the light
    /// unblocked, a direction of the cone brings light if and only if it meets them (closed and
    /// convex, the light is entered through a face that faces the point).
    pub own: std::ops::Range<u32>,
    /// A radius about the sphere's centre within which the light is solid (the distance to
    /// its nearest face plane, less a margin for rounding; 0: none): a direction whose line
    /// passes closer meets the light without a search.
    pub inner: f32,
    /// Whether no occluder of the light reaches into its sphere: then a ray meets an occluder
    /// before the light if and only if it meets one before the sphere's centre.
    pub clear: bool,
}

impl ConeLight {
    fn new(
        tris: &[Triangle],
        own: std::ops::Range<u32>,
        sphere: LightSphere,
        bvh: &Bvh,
        occ: &Occluders,
    ) -> ConeLight {
        let c = sphere.centre;
        // Faces point out of the convex region, so the centre is inside where every plane has it
        // behind.
        let inner = tris
            .iter()
            .map(|t| t.n.dot(t.v[0] - c))
            .fold(f32::INFINITY, f32::min);
        let inner = if inner > 0.0 {
            (inner * (1.0 - 1e-4) - 1e-6 * c.abs().max_element()).max(0.0)
        } else {
            0.0
        };
        let r = sphere.radius;
        let sphere_box = Bounds3::new(c - Vec3::splat(r), c + Vec3::splat(r));
        let mut near = Vec::new();
        bvh.query_box(
            &sphere_box,
            |k, t| occ.contains(k) && t.n.dot(c - t.v[0]).abs() < r * (1.0 + 1e-4),
            &mut near,
        );
        ConeLight {
            sphere,
            own,
            inner,
            clear: near.is_empty(),
        }
    }
}

/// The acceleration structure and lights of a scene for one light mode.
#[derive(Debug)]
pub struct PreparedScene {
    /// World position of the local origin: the camera eye when the scene was prepared (moving
    /// the camera later keeps it).
    pub origin: DVec3,
    /// BVH over surfaces and (in area mode) emitters.
    pub bvh: Bvh,
    /// Primitive kinds by BVH input index.
    pub prims: Vec<Prim>,
    /// The lights switched on.
    pub lights: Lights,
    /// Which lights are on.
    pub mode: LightMode,
    /// Per area light (same order as `lights.areas`): the triangles that can ever block it.
    pub area_occluders: Vec<Occluders>,
    /// Per point light: the triangles that can ever block it.
    pub point_occluders: Vec<Occluders>,
    /// Per area light: its triangles, as a range of [`Lights::area_tris`].
    pub area_ranges: Vec<std::ops::Range<usize>>,
    /// Per area light: its outline when its triangles are coplanar and tile a convex polygon of
    /// at most [`MAX_POLYGON`] vertices, so that one shadow volume serves them all.
    pub area_polygons: Vec<Option<LightPolygon>>,
    /// Per area light: the silhouette search of a light sampled through its own light BVH
    /// whose triangles bound a convex region and face out of it, for its closed form where it
    /// is seen unblocked (`prepared::silhouette`).
    pub area_silhouettes: Vec<Option<Silhouette>>,
    /// Per area light with a closed silhouette that fills its bounding sphere
    /// ([`LightSphere::filled_by`]): what the sampled integrator needs to sample the sphere's
    /// cone of directions in place of the light BVH (physical model, `integrator::cone`).
    pub area_cones: Vec<Option<ConeLight>>,
    /// Per area light, per surface triangle (BVH input index): where no occluder of the light
    /// meets the convex hull of the triangle (or a cell of it) and the light, so that the
    /// points there see the whole light (above their horizon) and need no shadow
    /// classification. See [`unblocked_surfaces`].
    pub area_unblocked: Vec<UnblockedMap>,
    /// The same per point light: where a shadow ray could only arrive.
    pub point_unblocked: Vec<UnblockedMap>,
    /// The closed meshes among the surfaces (the exact integrator leaves their near
    /// faces out of a light's occluders).
    pub shells: ClosedShells,
    /// Every triangle, as an occluder set (for triangles that belong to no light); built on
    /// first use, since renders never need it.
    all_occluders: std::sync::OnceLock<Occluders>,
    /// The triangles that can stand between two points of the scene ([`Occluders::interior`]),
    /// for instant radiosity's shadow rays; built on first use.
    interior_occluders: std::sync::OnceLock<Occluders>,
}

impl PreparedScene {
    /// Prepares `scene` with the lights of `mode` switched on.
    pub fn new(scene: &Scene, mode: LightMode) -> PreparedScene {
        let origin = scene.camera.eye;
        let local = |p: DVec3| (p - origin).as_vec3();
        let nsurf = scene.surface_count();
        let lights = Lights::new(scene, mode, origin);
        // Exact capacities: a million-triangle scene must not reserve twice its triangles.
        let n = nsurf + lights.area_tris.len();
        let mut tris = Vec::with_capacity(n);
        let mut prims = Vec::with_capacity(n);
        for t in &scene.triangles {
            tris.push(Triangle::new(local(t.v[0]), local(t.v[1]), local(t.v[2])));
            prims.push(Prim::Surface(t.material));
        }
        // A mesh's triangles in parallel (each normal is computed in f64), in the same order
        // as [`Scene::surfaces`].
        for m in &scene.meshes {
            use rayon::prelude::*;
            let start = tris.len();
            tris.resize(start + m.mesh.indices.len(), Triangle::default());
            tris[start..]
                .par_iter_mut()
                .zip(m.mesh.indices.par_iter())
                .for_each(|(t, f)| {
                    let v = f.map(|i| local(m.mesh.positions[i as usize]));
                    *t = Triangle::new(v[0], v[1], v[2]);
                });
            prims.extend(m.materials.iter().map(|&k| Prim::Surface(k)));
        }
        for (i, lt) in lights.area_tris.iter().enumerate() {
            tris.push(lt.tri);
            prims.push(Prim::Emitter(i as u32));
        }
        let shells = ClosedShells::new(&tris[..nsurf]);
        let bvh = Bvh::new(tris);

        let scene_box = bvh.bounds();
        let area_ranges: Vec<std::ops::Range<usize>> = (0..lights.areas.len())
            .map(|li| {
                let start = lights.area_tris.partition_point(|t| t.light < li as u32);
                let end = lights.area_tris.partition_point(|t| t.light <= li as u32);
                start..end
            })
            .collect();
        let light_tris = |li: usize| -> Vec<Triangle> {
            lights.area_tris[area_ranges[li].clone()]
                .iter()
                .map(|t| t.tri)
                .collect()
        };
        // A light that cannot block its own samples (flat, or convex facing out) is left out of
        // its occluders; its surfaces may then be found unblocked.
        let self_free: Vec<bool> = (0..lights.areas.len())
            .map(|li| {
                let tris = light_tris(li);
                flat(&tris) || convex_outward(&tris)
            })
            .collect();
        // A light's own triangles as BVH input indices (emitters follow the surfaces).
        let own_prims = |li: usize| nsurf + area_ranges[li].start..nsurf + area_ranges[li].end;
        let area_occluders: Vec<Occluders> = (0..lights.areas.len())
            .map(|li| {
                let pts: Vec<Vec3> = light_tris(li).iter().flat_map(|t| t.v).collect();
                let own = if self_free[li] { own_prims(li) } else { 0..0 };
                Occluders::new(&bvh, &scene_box, &pts, own)
            })
            .collect();
        let area_polygons: Vec<Option<LightPolygon>> = (0..lights.areas.len())
            .map(|li| LightPolygon::new(&light_tris(li)))
            .collect();
        let area_silhouettes = (0..lights.areas.len())
            .map(|li| {
                let own_group = lights.group_of[li]
                    .is_some_and(|g| lights.groups[g as usize].light == Some(li as u32));
                (own_group && self_free[li] && area_polygons[li].is_none())
                    .then(|| Silhouette::new(&light_tris(li)))
                    .flatten()
            })
            .collect::<Vec<_>>();
        let area_cones = (0..lights.areas.len())
            .map(|li| {
                // Only a closed silhouette's light is convex and closed.
                area_silhouettes[li].as_ref().filter(|s| s.closed())?;
                let tris = light_tris(li);
                let sphere = LightSphere::filled_by(&tris)?;
                let own = own_prims(li);
                Some(ConeLight::new(
                    &tris,
                    own.start as u32..own.end as u32,
                    sphere,
                    &bvh,
                    &area_occluders[li],
                ))
            })
            .collect();
        let area_unblocked = (0..lights.areas.len())
            .map(|li| {
                let tris = light_tris(li);
                if !self_free[li] {
                    // Its own triangles can block it and lie in every hull of a surface and
                    // the light: nothing would be found unblocked.
                    return UnblockedMap::default();
                }
                let pts: Vec<Vec3> = tris.iter().flat_map(|t| t.v).collect();
                unblocked_surfaces(&bvh, nsurf, &pts, &area_occluders[li])
            })
            .collect();
        let point_occluders: Vec<Occluders> = lights
            .points
            .iter()
            .map(|l| Occluders::new(&bvh, &scene_box, &[l.p], 0..0))
            .collect();
        let point_unblocked = lights
            .points
            .iter()
            .zip(&point_occluders)
            .map(|(l, occ)| unblocked_surfaces(&bvh, nsurf, &[l.p], occ))
            .collect();
        PreparedScene {
            origin,
            shells,
            all_occluders: std::sync::OnceLock::new(),
            interior_occluders: std::sync::OnceLock::new(),
            bvh,
            prims,
            lights,
            mode,
            area_occluders,
            point_occluders,
            area_ranges,
            area_polygons,
            area_silhouettes,
            area_cones,
            area_unblocked,
            point_unblocked,
        }
    }

    /// Whether the point of surface triangle `prim` at barycentrics `bary` (none: any point)
    /// sees area light `light` unblocked, whatever its position ([`PreparedScene::area_unblocked`]).
    #[inline]
    pub fn unblocked(&self, light: usize, prim: u32, bary: Option<(f32, f32)>) -> bool {
        self.area_unblocked[light].at(prim, bary)
    }

    /// [`PreparedScene::unblocked`] for point light `light`: its shadow ray could only arrive.
    #[inline]
    pub fn point_unblocked(&self, light: usize, prim: u32, bary: Option<(f32, f32)>) -> bool {
        self.point_unblocked[light].at(prim, bary)
    }

    /// Every triangle of the scene as one occluder set, for a light that is not part of the
    /// scene (tests of the exact integrator); built on first use, since renders never need it.
    pub fn all_occluders(&self) -> &Occluders {
        self.all_occluders
            .get_or_init(|| Occluders::everything(&self.bvh))
    }

    /// The triangles that can block a segment between two points of the scene (the walls of
    /// a room cannot); built on first use.
    pub fn interior_occluders(&self) -> &Occluders {
        self.interior_occluders
            .get_or_init(|| Occluders::interior(&self.bvh, &self.bvh.bounds()))
    }

    /// Bytes the prepared scene holds on the heap (the BVH, primitive kinds, occluder sets,
    /// unblocked maps and silhouette searches; the lights' few bytes aside).
    pub fn heap_bytes(&self) -> usize {
        self.bvh.heap_bytes()
            + self.prims.capacity() * std::mem::size_of::<Prim>()
            + self
                .area_occluders
                .iter()
                .chain(&self.point_occluders)
                .map(Occluders::heap_bytes)
                .sum::<usize>()
            + self
                .area_unblocked
                .iter()
                .chain(&self.point_unblocked)
                .map(UnblockedMap::heap_bytes)
                .sum::<usize>()
            + self
                .area_silhouettes
                .iter()
                .flatten()
                .map(Silhouette::heap_bytes)
                .sum::<usize>()
    }

    /// A world position in local coordinates.
    pub fn to_local(&self, p: DVec3) -> Vec3 {
        (p - self.origin).as_vec3()
    }
}
