//! The pinhole camera in the prepared scene's local coordinates (whose origin is where the eye
//! was when the scene was prepared, so that moving the camera needs no new BVH).

use crate::geometry::Ray;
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
