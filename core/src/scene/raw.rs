//! The scene file's TOML structure, read by [`super::load`] (with spans for line and column
//! errors) and written by [`super::write`]: one definition of every key.

use super::{GiMode, LightMode, SamplerKind, Scene, ShadingModel};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use toml::Spanned;

impl<T: Serialize, const N: usize> Serialize for Exact<T, N> {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeSeq;
        let mut seq = s.serialize_seq(Some(N))?;
        for x in &self.0 {
            seq.serialize_element(x)?;
        }
        seq.end()
    }
}

/// An `f32` in the file. Read as any number; written as the shortest decimal that reads back
/// to the same `f32` (`0.8`, not the `f64` widening `0.800000011920929`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct F32(pub(super) f32);

impl<'de> Deserialize<'de> for F32 {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        f32::deserialize(d).map(F32)
    }
}

impl Serialize for F32 {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        // Rust prints the shortest decimal that parses back to the same f32; as an f64 it is
        // the nearest f64 to that decimal, which rounds back to the same f32.
        let shortest: f64 = self
            .0
            .to_string()
            .parse()
            .map_err(serde::ser::Error::custom)?;
        s.serialize_f64(shortest)
    }
}

/// A TOML array of exactly `N` values. serde's `[T; N]` takes the first `N` elements and toml
/// never checks for more, so `[1, 2, 3, 4]` would load as `[1, 2, 3]`; this refuses it (with
/// the array's span, like any other type error).
#[derive(Clone, Copy, Debug)]
pub(super) struct Exact<T, const N: usize>(pub(super) [T; N]);

impl<'de, T: Deserialize<'de>, const N: usize> Deserialize<'de> for Exact<T, N> {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V<T, const N: usize>(std::marker::PhantomData<T>);
        impl<'de, T: Deserialize<'de>, const N: usize> serde::de::Visitor<'de> for V<T, N> {
            type Value = Exact<T, N>;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                write!(f, "an array of length {N}")
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(
                self,
                mut a: A,
            ) -> Result<Self::Value, A::Error> {
                use serde::de::{Error, IgnoredAny};
                let mut out = Vec::with_capacity(N);
                while out.len() < N {
                    match a.next_element()? {
                        Some(x) => out.push(x),
                        None => return Err(A::Error::invalid_length(out.len(), &self)),
                    }
                }
                let mut len = N;
                while a.next_element::<IgnoredAny>()?.is_some() {
                    len += 1;
                }
                if len != N {
                    return Err(A::Error::invalid_length(len, &self));
                }
                Ok(Exact(out.try_into().unwrap_or_else(|_| unreachable!())))
            }
        }
        d.deserialize_seq(V::<T, N>(std::marker::PhantomData))
    }
}

/// A 3-vector in the file.
pub(super) type V3<T> = Exact<T, 3>;
/// A triangle in the file: three 3-vectors.
pub(super) type Tri3 = Exact<V3<f64>, 3>;

#[derive(Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawScene {
    #[serde(default)]
    pub(super) name: String,
    pub(super) camera: Spanned<RawCamera>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub(super) ambient: Option<Spanned<F32>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub(super) render: Option<RawRender>,
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub(super) materials: BTreeMap<String, Spanned<RawMaterial>>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub(super) meshes: Vec<Spanned<RawMesh>>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub(super) triangles: Vec<Spanned<RawTriangle>>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub(super) point_lights: Vec<Spanned<RawPointLight>>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub(super) area_lights: Vec<Spanned<RawAreaLight>>,
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub(super) schemes: BTreeMap<String, BTreeMap<Spanned<String>, Spanned<RawMaterial>>>,
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub(super) views: BTreeMap<String, Spanned<RawView>>,
}

/// A camera bookmark: `[views.NAME]` with a camera's eye, look-at, up and field of view.
#[derive(Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawView {
    pub(super) eye: Spanned<V3<f64>>,
    pub(super) look_at: Spanned<V3<f64>>,
    #[serde(default = "default_up")]
    pub(super) up: Spanned<V3<f64>>,
    pub(super) vfov_deg: Spanned<f64>,
}

#[derive(Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawCamera {
    pub(super) eye: Spanned<V3<f64>>,
    pub(super) look_at: Spanned<V3<f64>>,
    #[serde(default = "default_up")]
    pub(super) up: Spanned<V3<f64>>,
    pub(super) vfov_deg: Spanned<f64>,
    pub(super) width: Spanned<i64>,
    pub(super) height: Spanned<i64>,
}

fn default_up() -> Spanned<V3<f64>> {
    Spanned::new(0..0, Exact([0.0, 1.0, 0.0]))
}

#[derive(Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawRender {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) light: Option<LightMode>,
    pub(super) light_samples: Option<Spanned<i64>>,
    pub(super) spp: Option<Spanned<i64>>,
    pub(super) max_depth: Option<Spanned<i64>>,
    pub(super) model: Option<ShadingModel>,
    pub(super) sampler: Option<SamplerKind>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub(super) gi: Option<Spanned<GiMode>>,
}

#[derive(Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawMaterial {
    pub(super) albedo: Spanned<V3<F32>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub(super) ks: Option<Spanned<F32>>,
}

#[derive(Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawTriangle {
    pub(super) v: Spanned<Tri3>,
    pub(super) material: Spanned<String>,
}

#[derive(Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawPointLight {
    pub(super) position: Spanned<V3<f64>>,
    #[serde(default = "white")]
    pub(super) color: Spanned<V3<F32>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub(super) intensity: Option<Spanned<F32>>,
}

#[derive(Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawAreaLight {
    pub(super) triangles: Spanned<Vec<Spanned<Tri3>>>,
    #[serde(default = "white")]
    pub(super) color: Spanned<V3<F32>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub(super) radiance: Option<Spanned<F32>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub(super) albedo: Option<Spanned<V3<F32>>>,
}

/// `[[meshes]]`: a model file placed in the scene.
#[derive(Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawMesh {
    pub(super) file: Spanned<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub(super) material: Option<Spanned<String>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub(super) scale: Option<Spanned<f64>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub(super) rotate_deg: Option<Spanned<V3<f64>>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub(super) translate: Option<Spanned<V3<f64>>>,
}

fn white() -> Spanned<V3<F32>> {
    Spanned::new(0..0, Exact([F32(1.0); 3]))
}

fn sp<T>(v: T) -> Spanned<T> {
    Spanned::new(0..0, v)
}

fn v3(v: glam::DVec3) -> Spanned<V3<f64>> {
    sp(Exact(v.to_array()))
}

fn c3(v: glam::Vec3) -> Spanned<V3<F32>> {
    sp(Exact(v.to_array().map(F32)))
}

fn tri(t: &[glam::DVec3; 3]) -> Spanned<Tri3> {
    sp(Exact(t.map(|v| Exact(v.to_array()))))
}

impl RawScene {
    /// The file that [`super::parse_scene`] reads back to `scene` (schemes in name order);
    /// model files are named as `file_name` gives them.
    pub(super) fn of(scene: &Scene, file_name: &dyn Fn(&super::MeshSpec) -> String) -> RawScene {
        let c = &scene.camera;
        let d = &scene.defaults;
        let material = |albedo, ks| {
            sp(RawMaterial {
                albedo: c3(albedo),
                ks: Some(sp(F32(ks))),
            })
        };
        let name = |m: u32| scene.materials[m as usize].name.clone();
        RawScene {
            name: scene.name.clone(),
            camera: sp(RawCamera {
                eye: v3(c.eye),
                look_at: v3(c.look_at),
                up: v3(c.up),
                vfov_deg: sp(c.vfov_deg),
                width: sp(c.width as i64),
                height: sp(c.height as i64),
            }),
            ambient: Some(sp(F32(scene.ambient))),
            render: Some(RawRender {
                // Only a light set the scene has, so that the copy passes validation.
                light: scene.has_lights(d.light).then_some(d.light),
                light_samples: Some(sp(d.light_samples as i64)),
                spp: Some(sp(d.spp as i64)),
                max_depth: Some(sp(d.max_depth as i64)),
                model: Some(d.model),
                sampler: Some(d.sampler),
                gi: (d.gi != GiMode::Off).then(|| sp(d.gi)),
            }),
            materials: scene
                .materials
                .iter()
                .map(|m| (m.name.clone(), material(m.albedo, m.ks)))
                .collect(),
            meshes: scene
                .meshes
                .iter()
                .map(|m| {
                    let s = &m.spec;
                    sp(RawMesh {
                        file: sp(file_name(s)),
                        material: s.material.clone().map(sp),
                        scale: (s.scale != 1.0).then(|| sp(s.scale)),
                        rotate_deg: (s.rotate_deg != [0.0; 3]).then(|| sp(Exact(s.rotate_deg))),
                        translate: (s.translate != [0.0; 3]).then(|| sp(Exact(s.translate))),
                    })
                })
                .collect(),
            triangles: scene
                .triangles
                .iter()
                .map(|t| {
                    sp(RawTriangle {
                        v: tri(&t.v),
                        material: sp(name(t.material)),
                    })
                })
                .collect(),
            point_lights: scene
                .point_lights
                .iter()
                .map(|l| {
                    sp(RawPointLight {
                        position: v3(l.position),
                        color: c3(l.color),
                        intensity: Some(sp(F32(l.intensity))),
                    })
                })
                .collect(),
            area_lights: scene
                .area_lights
                .iter()
                // A mesh's emissive triangles come back with the mesh.
                .filter(|l| l.from_mesh.is_none())
                .map(|l| {
                    sp(RawAreaLight {
                        triangles: sp(l.triangles.iter().map(tri).collect()),
                        color: c3(l.color),
                        radiance: Some(sp(F32(l.radiance))),
                        albedo: (l.albedo != glam::Vec3::ZERO).then(|| c3(l.albedo)),
                    })
                })
                .collect(),
            schemes: scene
                .schemes
                .iter()
                .map(|s| {
                    let entries = s
                        .entries
                        .iter()
                        .map(|e| (sp(name(e.material)), material(e.albedo, e.ks)))
                        .collect();
                    (s.name.clone(), entries)
                })
                .collect(),
            views: scene
                .views
                .iter()
                .map(|v| {
                    let raw = RawView {
                        eye: v3(v.eye),
                        look_at: v3(v.look_at),
                        up: v3(v.up),
                        vfov_deg: sp(v.vfov_deg),
                    };
                    (v.name.clone(), sp(raw))
                })
                .collect(),
        }
    }
}
