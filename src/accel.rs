//! The scene prepared for tracing: geometry re-centred on the camera and converted to `f32`
//! (so a scene 10^6 m from the origin keeps full precision), a BVH over it, and the lights.
//! Built once per scene geometry and light mode; materials are not baked in, so recoloring a
//! scene reuses it.

use crate::bvh::Bvh;
use crate::geometry::Triangle;
use crate::lights::Lights;
use crate::scene::{LightMode, Scene};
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
pub struct Accel {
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
}

impl Accel {
    /// Prepares `scene` with the lights of `mode` switched on.
    pub fn new(scene: &Scene, mode: LightMode) -> Accel {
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
        Accel {
            origin,
            bvh: Bvh::new(tris),
            prims,
            lights,
            mode,
        }
    }

    /// A world position in local coordinates.
    pub fn to_local(&self, p: DVec3) -> Vec3 {
        (p - self.origin).as_vec3()
    }
}
