//! The exact stage of the shadow classification: the shadow volume of a shading point and a
//! light (their convex hull, a pyramid with apex at the point) as planes in `f64`, with
//! margins that follow `f32` rounding, so that it never drops a triangle that can block.

use crate::geometry::{Bounds3, ShadingPoint, Triangle, gamma};
use crate::lights::MAX_POLYGON;
use glam::{DVec3, Vec3};

/// Margins of the volume of a point and a light, shared by both stages. `mag` bounds the
/// coordinates involved.
pub(super) struct Margins {
    pub(super) mag: f32,
    pub(super) tangent_tol: f64,
    pub(super) light_tol: f64,
    pub(super) side_tol: f64,
}

impl Margins {
    pub(super) fn new(sp: &ShadingPoint, verts: &[Vec3]) -> Margins {
        let mag = verts.iter().fold(sp.p.abs().max_element(), |m, v| {
            m.max(v.abs().max_element())
        });
        Margins {
            mag,
            // The shadow rays start beyond p's error bound and end just in front of the light:
            // triangles within these distances of the two planes cannot be hit.
            tangent_tol: sp.n.abs().dot(sp.err) as f64,
            light_tol: gamma(8) as f64 * mag as f64,
            // The side faces only cull; a generous margin keeps them conservative.
            side_tol: 1e-5 * mag as f64,
        }
    }
}

/// The shadow volume of a shading point and a light (a triangle or a convex polygon): their
/// convex hull, tested in f64 with margins that follow f32 rounding, so that it is conservative.
#[derive(Clone, Debug)]
pub struct ShadowVolume {
    p: DVec3,
    n: DVec3,
    tangent_tol: f64,
    ln: DVec3,
    light_d: f64,
    light_tol: f64,
    sides: [(DVec3, f64); MAX_POLYGON],
    nsides: usize,
    side_tol: f64,
    self_prim: u32,
    min: Vec3,
    max: Vec3,
}

impl ShadowVolume {
    /// The volume between `sp` (on scene triangle `self_prim`) and `light`.
    pub fn new(sp: &ShadingPoint, self_prim: u32, light: &Triangle) -> ShadowVolume {
        ShadowVolume::polygon(sp, self_prim, &light.v, light.n)
    }

    /// The volume between `sp` (on scene triangle `self_prim`) and the convex polygon `verts`
    /// (3 to [`MAX_POLYGON`] vertices in order around it, emitting toward `ln`).
    pub fn polygon(sp: &ShadingPoint, self_prim: u32, verts: &[Vec3], ln: Vec3) -> ShadowVolume {
        assert!((3..=MAX_POLYGON).contains(&verts.len()));
        let tol = Margins::new(sp, verts);
        let p = sp.p.as_dvec3();
        let lv: [DVec3; MAX_POLYGON] =
            std::array::from_fn(|k| verts.get(k).map_or(DVec3::ZERO, |v| v.as_dvec3()));
        let lv = &lv[..verts.len()];
        let ln = ln.as_dvec3();
        // Side faces of the pyramid (p, v0, v1, ...), with outward normals.
        let centroid = lv.iter().fold(p, |c, v| c + *v) / (lv.len() + 1) as f64;
        let mut sides = [(DVec3::ZERO, 0.0f64); MAX_POLYGON];
        for (k, side) in sides.iter_mut().take(lv.len()).enumerate() {
            let (a, b) = (lv[k], lv[(k + 1) % lv.len()]);
            let m = (a - p).cross(b - p);
            let len = m.length();
            if len == 0.0 {
                continue;
            }
            let m = if m.dot(centroid - p) > 0.0 {
                -m / len
            } else {
                m / len
            };
            *side = (m, m.dot(p));
        }
        let Bounds3 { min, max } = Bounds3::of_points(verts.iter().copied()).with(sp.p);
        let pad = Vec3::splat(1e-6 * tol.mag);
        ShadowVolume {
            p,
            n: sp.n.as_dvec3(),
            tangent_tol: tol.tangent_tol,
            ln,
            // The plane through the lowest vertex (a flat light's vertices agree to rounding).
            light_d: lv.iter().map(|v| ln.dot(*v)).fold(f64::INFINITY, f64::min),
            light_tol: tol.light_tol,
            sides,
            nsides: lv.len(),
            side_tol: tol.side_tol,
            self_prim,
            min: min - pad,
            max: max + pad,
        }
    }

    /// Whether scene triangle `prim` may block some segment from the point to the light.
    #[inline]
    pub fn may_block(&self, prim: u32, tri: &Triangle) -> bool {
        // Other emitters do block light; a flat light's own triangles are no occluders of it
        // (see `Occluders`), a light triangle's coplanar neighbours fall to the light-plane test.
        if prim == self.self_prim {
            return false;
        }
        let crate::geometry::Bounds3 { min: lo, max: hi } = tri.bounds();
        if lo.cmpgt(self.max).any() || hi.cmplt(self.min).any() {
            return false;
        }
        let v = tri.v.map(|v| v.as_dvec3());
        // Wholly on or below the tangent plane at p.
        if v.iter()
            .all(|v| self.n.dot(*v - self.p) <= self.tangent_tol)
        {
            return false;
        }
        // Wholly on or behind the light's plane (the side the shadow segments never reach).
        if v.iter()
            .all(|v| self.ln.dot(*v) - self.light_d <= self.light_tol)
        {
            return false;
        }
        // Wholly outside one side face of the pyramid.
        !self.sides[..self.nsides]
            .iter()
            .any(|(m, d)| *m != DVec3::ZERO && v.iter().all(|v| m.dot(*v) - d > self.side_tol))
    }
}
