//! The prepared scene: geometry re-centred on a local origin and converted to `f32` (so a scene
//! 10^6 m from the origin keeps full precision), a BVH over it, the lights that are on, and
//! what the visibility analysis found per light. Built once per scene geometry and light mode;
//! materials are not baked in, so recoloring a scene reuses it. Like Mitsuba's `Scene`, it is
//! the query API the integrators use.

use crate::bvh::Bvh;
use crate::geometry::{Bounds3, Triangle};
use crate::lights::{LightPolygon, Lights, flat};
use crate::scene::{LightMode, Scene};
use crate::visibility::{Occluders, Unblocked, unblocked_surfaces};
use glam::{DVec3, Vec3};

/// What a primitive of the BVH is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Prim {
    /// A surface with this material index.
    Surface(u32),
    /// A triangle of an area light: index into [`Lights::area_tris`].
    Emitter(u32),
}

/// The acceleration structure and lights of a scene for one light mode.
#[derive(Debug)]
pub struct PreparedScene {
    /// World position of the local origin (the camera eye).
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
    /// Per area light, per surface triangle (BVH input index): where no occluder of the light
    /// meets the convex hull of the triangle (or a cell of it) and the light, so that the
    /// points there see the whole light (above their horizon) and need no shadow
    /// classification. See [`unblocked_surfaces`].
    pub area_unblocked: Vec<Vec<Unblocked>>,
    /// The same per point light: where a shadow ray could only arrive.
    pub point_unblocked: Vec<Vec<Unblocked>>,
    /// Every triangle, as an occluder set (for triangles that belong to no light); built on
    /// first use, since renders never need it.
    all_occluders: std::sync::OnceLock<Occluders>,
}

impl PreparedScene {
    /// Prepares `scene` with the lights of `mode` switched on.
    pub fn new(scene: &Scene, mode: LightMode) -> PreparedScene {
        let origin = scene.camera.eye;
        let local = |p: DVec3| (p - origin).as_vec3();
        let mut tris = Vec::with_capacity(scene.triangles.len());
        let mut prims = Vec::with_capacity(scene.triangles.len());
        for t in &scene.triangles {
            tris.push(Triangle::new(local(t.v[0]), local(t.v[1]), local(t.v[2])));
            prims.push(Prim::Surface(t.material));
        }
        let lights = Lights::new(scene, mode, origin);
        for (i, lt) in lights.area_tris.iter().enumerate() {
            tris.push(lt.tri);
            prims.push(Prim::Emitter(i as u32));
        }
        let scene_box = tris.iter().fold(Bounds3::EMPTY, |b, t| b.union(t.bounds()));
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
        let area_occluders: Vec<Occluders> = (0..lights.areas.len())
            .map(|li| {
                let pts: Vec<Vec3> = light_tris(li).iter().flat_map(|t| t.v).collect();
                let own = if flat(&light_tris(li)) {
                    let first = scene.triangles.len();
                    first + area_ranges[li].start..first + area_ranges[li].end
                } else {
                    0..0
                };
                Occluders::new(&tris, &scene_box, &pts, own)
            })
            .collect();
        let area_polygons = (0..lights.areas.len())
            .map(|li| LightPolygon::new(&light_tris(li)))
            .collect();
        let area_unblocked = (0..lights.areas.len())
            .map(|li| {
                let pts: Vec<Vec3> = light_tris(li).iter().flat_map(|t| t.v).collect();
                unblocked_surfaces(
                    &tris[..scene.triangles.len()],
                    &tris,
                    &pts,
                    &area_occluders[li],
                )
            })
            .collect();
        let point_occluders: Vec<Occluders> = lights
            .points
            .iter()
            .map(|l| Occluders::new(&tris, &scene_box, &[l.p], 0..0))
            .collect();
        let point_unblocked = lights
            .points
            .iter()
            .zip(&point_occluders)
            .map(|(l, occ)| unblocked_surfaces(&tris[..scene.triangles.len()], &tris, &[l.p], occ))
            .collect();
        PreparedScene {
            origin,
            all_occluders: std::sync::OnceLock::new(),
            bvh: Bvh::new(tris),
            prims,
            lights,
            mode,
            area_occluders,
            point_occluders,
            area_ranges,
            area_polygons,
            area_unblocked,
            point_unblocked,
        }
    }

    /// Whether the point of surface triangle `prim` at barycentrics `bary` (none: any point)
    /// sees area light `light` unblocked, whatever its position ([`PreparedScene::area_unblocked`]).
    #[inline]
    pub fn unblocked(&self, light: usize, prim: u32, bary: Option<(f32, f32)>) -> bool {
        self.area_unblocked[light]
            .get(prim as usize)
            .is_some_and(|u| u.at(bary))
    }

    /// [`PreparedScene::unblocked`] for point light `light`: its shadow ray could only arrive.
    #[inline]
    pub fn point_unblocked(&self, light: usize, prim: u32, bary: Option<(f32, f32)>) -> bool {
        self.point_unblocked[light]
            .get(prim as usize)
            .is_some_and(|u| u.at(bary))
    }

    /// Every triangle of the scene as one occluder set, for a light that is not part of the
    /// scene (tests of the exact integrator); built on first use, since renders never need it.
    pub fn all_occluders(&self) -> &Occluders {
        self.all_occluders.get_or_init(|| {
            let n = self.prims.len() as u32;
            Occluders {
                bvh: Bvh::new((0..n).map(|i| *self.bvh.triangle(i)).collect()),
                prims: (0..n).collect(),
                isolated: false,
            }
        })
    }

    /// A world position in local coordinates.
    pub fn to_local(&self, p: DVec3) -> Vec3 {
        (p - self.origin).as_vec3()
    }
}
