//! The pinhole camera in the prepared scene's local coordinates (whose origin is where the eye
//! was when the scene was prepared, so that moving the camera needs no new BVH).

use crate::geometry::{Ray, WatertightIntersector};
use crate::prepared::{PreparedScene, Prim};
use crate::scene;
use glam::{DVec3, Vec3};

/// The camera's ray generator: a pinhole at the local origin (the scene's [`scene::Camera`] describes it).
#[derive(Clone, Copy, Debug)]
pub struct PinholeCamera {
    /// The eye in local coordinates.
    eye: Vec3,
    forward: Vec3,
    right: Vec3,
    up: Vec3,
    /// Image width and height in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
}

impl PinholeCamera {
    /// A camera for `cam` rendering a `width` x `height` image, its eye the local origin.
    pub fn new(cam: &scene::Camera, width: u32, height: u32) -> PinholeCamera {
        Self::with_origin(cam, width, height, cam.eye)
    }

    /// [`PinholeCamera::new`] in coordinates whose origin is the world point `origin`.
    pub fn with_origin(
        cam: &scene::Camera,
        width: u32,
        height: u32,
        origin: DVec3,
    ) -> PinholeCamera {
        let f = (cam.look_at - cam.eye).normalize();
        let r = f.cross(cam.up).normalize();
        let u = r.cross(f);
        let th = (cam.vfov_deg.to_radians() * 0.5).tan();
        let aspect = width as f64 / height as f64;
        PinholeCamera {
            eye: (cam.eye - origin).as_vec3(),
            forward: f.as_vec3(),
            right: (r * th * aspect).as_vec3(),
            up: (u * th).as_vec3(),
            width,
            height,
        }
    }

    /// The ray through image-plane point `(x, y)` in [0, 1]^2, `y` measured from the top.
    #[inline]
    pub fn ray(&self, x: f32, y: f32) -> Ray {
        let d = self.forward + self.right * (2.0 * x - 1.0) + self.up * (1.0 - 2.0 * y);
        Ray::new(self.eye, d.normalize())
    }

    /// The ray through the centre of pixel `(i, j)` (column `i`, row `j` from the top).
    pub fn pixel_center_ray(&self, i: u32, j: u32) -> Ray {
        self.ray(
            (i as f32 + 0.5) / self.width as f32,
            (j as f32 + 0.5) / self.height as f32,
        )
    }
}

/// What `cam` sees of `accel` through an `n × n` grid of image points: the share of those rays
/// that hit a surface from behind (its geometric normal facing away from the eye) and the
/// share that hit anything. Most rays hitting back faces means the eye is inside a wall or
/// outside a closed room (a model's camera, outside its bounds, sees front faces).
pub fn back_face_share(accel: &PreparedScene, cam: &scene::Camera, n: u32) -> (f64, f64) {
    let n = n.max(1);
    let c = PinholeCamera::with_origin(cam, cam.width.max(1), cam.height.max(1), accel.origin);
    let (mut back, mut hit) = (0u32, 0u32);
    for j in 0..n {
        for i in 0..n {
            let ray = c.ray((i as f32 + 0.5) / n as f32, (j as f32 + 0.5) / n as f32);
            if let Some(h) = accel
                .bvh
                .closest::<WatertightIntersector>(&ray, f32::INFINITY)
            {
                hit += 1;
                let surface = matches!(accel.prims[h.prim as usize], Prim::Surface(_));
                if surface && accel.bvh.triangle(h.prim).n.dot(ray.d) > 0.0 {
                    back += 1;
                }
            }
        }
    }
    let all = (n * n) as f64;
    (back as f64 / all, hit as f64 / all)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{LightMode, seed_scene};

    /// Inside the seed room every ray meets a wall's front; from outside, behind the wall at
    /// the camera's back, most meet walls from behind.
    #[test]
    fn back_faces_are_seen_from_outside_a_closed_room_only() {
        let scene = seed_scene();
        let accel = PreparedScene::new(&scene, LightMode::Area);
        let (back, hit) = back_face_share(&accel, &scene.camera, 16);
        assert_eq!(back, 0.0, "inside the room");
        assert_eq!(hit, 1.0, "a closed room");
        let mut out = scene.camera.clone();
        let dir = (out.eye - out.look_at).normalize();
        out.eye += dir * 1.5; // just behind the wall at the camera's back (z = 3)
        let (back, hit) = back_face_share(&accel, &out, 16);
        assert!(back > 0.5 * hit && hit > 0.5, "{back} of {hit}");
    }
}
