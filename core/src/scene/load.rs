//! TOML loading and validation. Every error names the file and, where it can, the line and
//! column of the offending value (or the triangle's index).

use super::raw::*;
use super::*;
use std::ops::Range;
use std::path::Path;
use toml::Spanned;

/// Largest image side accepted from a scene file or the command line.
pub const MAX_IMAGE_SIDE: u32 = 16384;
/// Largest scene file read, in bytes (a scene is text; anything larger is a mistake).
pub const MAX_SCENE_BYTES: u64 = 256 << 20;

/// A scene that could not be read or is invalid.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}", self.render())]
pub struct SceneError {
    /// The file name as given.
    pub file: String,
    /// 1-based line and column, when the error points at a place in the file.
    pub location: Option<(usize, usize)>,
    /// What is wrong.
    pub message: String,
}

impl SceneError {
    fn render(&self) -> String {
        match self.location {
            Some((l, c)) => format!("{}:{}:{}: {}", self.file, l, c, self.message),
            None => format!("{}: {}", self.file, self.message),
        }
    }
}

/// Reads and validates a scene file.
pub fn load_scene_file(path: &Path) -> Result<Scene, SceneError> {
    let file = path.display().to_string();
    let err = |message: String| SceneError {
        file: file.clone(),
        location: None,
        message,
    };
    let meta = std::fs::metadata(path).map_err(|e| err(format!("cannot read: {e}")))?;
    if meta.is_dir() {
        return Err(err("is a directory, not a scene file".into()));
    }
    if meta.len() > MAX_SCENE_BYTES {
        return Err(err(format!(
            "file is {} bytes; scene files are limited to {MAX_SCENE_BYTES}",
            meta.len()
        )));
    }
    let bytes = std::fs::read(path).map_err(|e| err(format!("cannot read: {e}")))?;
    let text = String::from_utf8(bytes).map_err(|e| {
        let (l, c) = line_col_bytes(e.as_bytes(), e.utf8_error().valid_up_to());
        SceneError {
            file: file.clone(),
            location: Some((l, c)),
            message: not_text_message(e.as_bytes()),
        }
    })?;
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().to_string())
        .unwrap_or_else(|| file.clone());
    parse_scene_in(&text, &file, path.parent()).map(|mut s| {
        if s.name.is_empty() {
            s.name = name.trim_end_matches(".toml").to_string();
        }
        s
    })
}

/// Why a file that is not UTF-8 text cannot be a scene: an image or a binary model named by
/// its signature, else plain "not text".
fn not_text_message(bytes: &[u8]) -> String {
    let kind = if bytes.starts_with(b"\x89PNG") {
        Some("a PNG image")
    } else if bytes.starts_with(&[0x76, 0x2f, 0x31, 0x01]) {
        Some("an OpenEXR image")
    } else if bytes.starts_with(&[0xff, 0xd8, 0xff]) {
        Some("a JPEG image")
    } else if bytes.starts_with(b"PDEEP") {
        Some("a deep framebuffer (open it with `penumbra recolor`)")
    } else {
        None
    };
    match kind {
        Some(k) => format!(
            "this is {k}, not a scene or model file (scenes are TOML; models .obj, .gltf, .glb, .ply)"
        ),
        None => "not a scene or model file: the file is not UTF-8 text (scenes are TOML; \
                 models .obj, .gltf, .glb, .ply)"
            .into(),
    }
}

fn line_col_bytes(bytes: &[u8], offset: usize) -> (usize, usize) {
    let before = &bytes[..offset.min(bytes.len())];
    let line = before.iter().filter(|&&b| b == b'\n').count() + 1;
    let col = before.iter().rev().take_while(|&&b| b != b'\n').count() + 1;
    (line, col)
}

pub(super) struct Ctx<'a> {
    text: &'a str,
    file: &'a str,
}

impl Ctx<'_> {
    pub(super) fn at(&self, span: Range<usize>, message: impl Into<String>) -> SceneError {
        let location = (span.end > 0).then(|| line_col_bytes(self.text.as_bytes(), span.start));
        SceneError {
            file: self.file.to_string(),
            location,
            message: message.into(),
        }
    }
}

/// Parses and validates a scene from TOML text; `file` names it in error messages. Model files
/// of `[[meshes]]` are looked up relative to the current folder.
pub fn parse_scene(text: &str, file: &str) -> Result<Scene, SceneError> {
    parse_scene_in(text, file, None)
}

/// [`parse_scene`] for a scene file in the folder `dir`, which its `[[meshes]]` paths are
/// relative to.
pub fn parse_scene_in(text: &str, file: &str, dir: Option<&Path>) -> Result<Scene, SceneError> {
    let cx = Ctx { text, file };
    let raw: RawScene = toml::from_str(text).map_err(|e| {
        let msg = e.message().trim().to_string();
        match e.span() {
            Some(s) => cx.at(s.start..s.end.max(s.start + 1), msg),
            None => SceneError {
                file: file.to_string(),
                location: None,
                message: msg,
            },
        }
    })?;

    let cam_span = raw.camera.span();
    let c = raw.camera.into_inner();
    let (eye, look_at, up, vfov) =
        check_view(&cx, &c.eye, &c.look_at, &c.up, &c.vfov_deg, "camera")?;
    let width = image_side(&cx, &c.width, "camera.width")?;
    let height = image_side(&cx, &c.height, "camera.height")?;
    let _ = cam_span;

    let ambient = match &raw.ambient {
        Some(a) => {
            let v = a.get_ref().0;
            if !(v.is_finite() && v >= 0.0) {
                return Err(cx.at(
                    a.span(),
                    format!("ambient must be a finite number >= 0, got {v}"),
                ));
            }
            v
        }
        None => 0.0,
    };

    let mut materials = Vec::new();
    for (name, m) in &raw.materials {
        let (albedo, ks) = material_values(&cx, m.get_ref(), &format!("materials.{name}"))?;
        materials.push(Material {
            name: name.clone(),
            albedo,
            ks,
        });
    }
    let mut area_lights = Vec::new();
    let mut warnings = Vec::new();
    let meshes = super::meshes::load_meshes(
        &cx,
        &raw.meshes,
        dir,
        &mut materials,
        &mut area_lights,
        &mut warnings,
    )?;
    let find_material = |name: &Spanned<String>| -> Result<u32, SceneError> {
        materials
            .iter()
            .position(|m| &m.name == name.get_ref())
            .map(|i| i as u32)
            .ok_or_else(|| {
                let known: Vec<&str> = materials.iter().map(|m| m.name.as_str()).collect();
                cx.at(
                    name.span(),
                    format!(
                        "unknown material \"{}\" (defined: {})",
                        name.get_ref(),
                        known_list(&known)
                    ),
                )
            })
    };

    let mut triangles = Vec::with_capacity(raw.triangles.len());
    for (i, t) in raw.triangles.iter().enumerate() {
        let t = t.get_ref();
        // Numbered from 1 in messages, as a reader counts the file's entries.
        let v = triangle(&cx, &t.v, &format!("triangle #{}", i + 1))?;
        triangles.push(SceneTriangle {
            v,
            material: find_material(&t.material)?,
        });
    }

    let mut point_lights = Vec::new();
    for (i, l) in raw.point_lights.iter().enumerate() {
        let l = l.get_ref();
        let what = format!("point light #{}", i + 1);
        let position = finite_vec(&cx, &l.position, &format!("{what} position"))?;
        let color = color(&cx, &l.color, &format!("{what} color"))?;
        let intensity = match &l.intensity {
            Some(s) => nonneg(&cx, s, &format!("{what} intensity"))?,
            None => 1.0,
        };
        point_lights.push(PointLight {
            position,
            color,
            intensity,
        });
    }

    for (i, l) in raw.area_lights.iter().enumerate() {
        let l = l.get_ref();
        let what = format!("area light #{}", i + 1);
        if l.triangles.get_ref().is_empty() {
            return Err(cx.at(l.triangles.span(), format!("{what} has no triangles")));
        }
        let mut tris = Vec::new();
        for (j, t) in l.triangles.get_ref().iter().enumerate() {
            tris.push(triangle(&cx, t, &format!("{what} triangle #{}", j + 1))?);
        }
        let albedo = match &l.albedo {
            Some(a) => {
                let v = color(&cx, a, &format!("{what} albedo"))?;
                if v.max_element() > 1.0 {
                    return Err(cx.at(a.span(), format!("{what} albedo must lie in [0, 1]")));
                }
                v
            }
            None => Vec3::ZERO,
        };
        let color = color(&cx, &l.color, &format!("{what} color"))?;
        let radiance = match &l.radiance {
            Some(s) => nonneg(&cx, s, &format!("{what} radiance"))?,
            None => 1.0,
        };
        area_lights.push(AreaLight {
            triangles: tris,
            color,
            radiance,
            from_mesh: None,
            albedo,
        });
    }

    let mut schemes = Vec::new();
    for (name, entries) in &raw.schemes {
        let mut out = Vec::new();
        for (mat, m) in entries {
            let material = find_material(mat)?;
            let (albedo, ks) = material_values(
                &cx,
                m.get_ref(),
                &format!("schemes.{name}.{}", mat.get_ref()),
            )?;
            out.push(SchemeEntry {
                material,
                albedo,
                ks,
            });
        }
        schemes.push(ColorScheme {
            name: name.clone(),
            entries: out,
        });
    }

    let mut views = Vec::new();
    for (name, v) in &raw.views {
        let what = format!("views.{name}");
        let r = v.get_ref();
        let (eye, look_at, up, vfov_deg) =
            check_view(&cx, &r.eye, &r.look_at, &r.up, &r.vfov_deg, &what)?;
        views.push(NamedView {
            name: name.clone(),
            eye,
            look_at,
            up,
            vfov_deg,
        });
    }

    let default_light = if area_lights.is_empty() && !point_lights.is_empty() {
        LightMode::Point
    } else {
        LightMode::Area
    };
    let mut defaults = RenderDefaults {
        light: default_light,
        light_samples: 40,
        spp: 16,
        max_depth: 4,
        model: ShadingModel::Classic,
        sampler: SamplerKind::Halton,
        gi: GiMode::Off,
    };
    if let Some(r) = &raw.render {
        if let Some(l) = r.light {
            defaults.light = l;
        }
        if let Some(m) = r.model {
            defaults.model = m;
        }
        if let Some(s) = r.sampler {
            defaults.sampler = s;
        }
        if let Some(g) = &r.gi {
            if *g.get_ref() != GiMode::Off && defaults.model != ShadingModel::Physical {
                return Err(cx.at(
                    g.span(),
                    "render.gi applies to the physical model only: add model = \"physical\"",
                ));
            }
            defaults.gi = *g.get_ref();
        }
        if let Some(n) = &r.light_samples {
            defaults.light_samples = count(&cx, n, "render.light_samples", 1, 1 << 16)?;
        }
        if let Some(n) = &r.spp {
            defaults.spp = count(&cx, n, "render.spp", 1, 1 << 16)?;
        }
        if let Some(n) = &r.max_depth {
            defaults.max_depth = count(&cx, n, "render.max_depth", 0, 64)?;
        }
    }

    Ok(Scene {
        name: raw.name,
        camera: Camera {
            eye,
            look_at,
            up,
            vfov_deg: vfov,
            width,
            height,
        },
        materials,
        ambient,
        triangles,
        meshes,
        point_lights,
        area_lights,
        schemes,
        views,
        defaults,
        warnings,
    })
}

/// A camera's or a view's eye, look-at, up and field of view, checked (`what` names it:
/// `camera`, `views.NAME`).
fn check_view(
    cx: &Ctx,
    eye: &Spanned<V3<f64>>,
    look_at: &Spanned<V3<f64>>,
    up: &Spanned<V3<f64>>,
    vfov_deg: &Spanned<f64>,
    what: &str,
) -> Result<(DVec3, DVec3, DVec3, f64), SceneError> {
    let e = finite_vec(cx, eye, &format!("{what}.eye"))?;
    let l = finite_vec(cx, look_at, &format!("{what}.look_at"))?;
    let u = finite_vec(cx, up, &format!("{what}.up"))?;
    if (l - e).length() == 0.0 {
        return Err(cx.at(
            look_at.span(),
            format!("{what}.look_at equals {what}.eye; the view direction is undefined"),
        ));
    }
    if (l - e).cross(u).length() <= 1e-12 * (l - e).length() * u.length() {
        return Err(cx.at(
            up.span(),
            format!("{what}.up is zero or parallel to the view direction"),
        ));
    }
    let vfov = *vfov_deg.get_ref();
    if !(vfov.is_finite() && vfov > 0.0 && vfov < 180.0) {
        return Err(cx.at(
            vfov_deg.span(),
            format!("{what}.vfov_deg must be in (0, 180) degrees, got {vfov}"),
        ));
    }
    Ok((e, l, u, vfov))
}

fn known_list(names: &[&str]) -> String {
    if names.is_empty() {
        "none".into()
    } else {
        names.join(", ")
    }
}

pub(super) fn finite_vec(cx: &Ctx, v: &Spanned<V3<f64>>, what: &str) -> Result<DVec3, SceneError> {
    let a = v.get_ref().0;
    if a.iter().any(|x| !x.is_finite()) {
        return Err(cx.at(
            v.span(),
            format!("{what} has a non-finite coordinate {a:?}"),
        ));
    }
    Ok(DVec3::from_array(a))
}

/// Whether a triangle has zero area, or is so thin that its normal is noise once stored in
/// `f32` (the scene file refuses it; a model file's is dropped).
pub(super) fn degenerate(p: &[DVec3; 3]) -> bool {
    let e1 = p[1] - p[0];
    let e2 = p[2] - p[0];
    let n = e1.cross(e2).length();
    // Not clearly above the bound (NaN included).
    n.partial_cmp(&(1e-7 * e1.length() * e2.length())) != Some(std::cmp::Ordering::Greater)
}

fn triangle(cx: &Ctx, v: &Spanned<Tri3>, what: &str) -> Result<[DVec3; 3], SceneError> {
    let a = v.get_ref().0.map(|p| p.0);
    if a.iter().flatten().any(|x| !x.is_finite()) {
        return Err(cx.at(v.span(), format!("{what} has a non-finite coordinate")));
    }
    let p = a.map(DVec3::from_array);
    if degenerate(&p) {
        return Err(cx.at(v.span(), format!("{what} is degenerate (zero area)")));
    }
    Ok(p)
}

fn color(cx: &Ctx, v: &Spanned<V3<F32>>, what: &str) -> Result<Vec3, SceneError> {
    let a = v.get_ref().0.map(|x| x.0);
    if a.iter().any(|x| !(x.is_finite() && *x >= 0.0)) {
        return Err(cx.at(
            v.span(),
            format!("{what} must be finite and >= 0, got {a:?}"),
        ));
    }
    Ok(Vec3::from_array(a))
}

fn nonneg(cx: &Ctx, v: &Spanned<F32>, what: &str) -> Result<f32, SceneError> {
    let x = v.get_ref().0;
    if !(x.is_finite() && x >= 0.0) {
        return Err(cx.at(v.span(), format!("{what} must be finite and >= 0, got {x}")));
    }
    Ok(x)
}

fn material_values(cx: &Ctx, m: &RawMaterial, what: &str) -> Result<(Vec3, f32), SceneError> {
    let a = m.albedo.get_ref().0.map(|x| x.0);
    if a.iter()
        .any(|x| !(x.is_finite() && (0.0..=1.0).contains(x)))
    {
        return Err(cx.at(
            m.albedo.span(),
            format!("{what}.albedo must lie in [0, 1], got {a:?}"),
        ));
    }
    let ks = match &m.ks {
        Some(k) => {
            let x = k.get_ref().0;
            if !(x.is_finite() && (0.0..=1.0).contains(&x)) {
                return Err(cx.at(k.span(), format!("{what}.ks must lie in [0, 1], got {x}")));
            }
            x
        }
        None => 0.0,
    };
    Ok((Vec3::from_array(a), ks))
}

fn image_side(cx: &Ctx, v: &Spanned<i64>, what: &str) -> Result<u32, SceneError> {
    count(cx, v, what, 1, MAX_IMAGE_SIDE as i64)
}

fn count(cx: &Ctx, v: &Spanned<i64>, what: &str, min: i64, max: i64) -> Result<u32, SceneError> {
    let x = *v.get_ref();
    if x < min || x > max {
        return Err(cx.at(
            v.span(),
            format!("{what} must be between {min} and {max}, got {x}"),
        ));
    }
    Ok(x as u32)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seed_scene_matches_the_spec() {
        let s = crate::scene::seed_scene();
        assert_eq!(s.triangles.len(), 18);
        assert_eq!(s.area_lights.len(), 1);
        assert_eq!(s.area_lights[0].triangles.len(), 2);
        assert_eq!(s.point_lights.len(), 1);
        assert_eq!(s.camera.width, 640);
        assert_eq!(s.camera.height, 480);
        assert_eq!(s.ambient, 0.08);
        assert!(s.schemes.len() >= 2);
        let hex = &s.materials[s.material_index("hexahedron").unwrap()];
        assert_eq!(hex.albedo, Vec3::new(0.80, 0.22, 0.18));
        assert_eq!(s.defaults.light, LightMode::Area);
        assert_eq!(s.defaults.light_samples, 40);
        // Normals of the room face inward: toward the room's centre.
        let c = DVec3::new(0.0, 1.5, 0.0);
        for t in &s.triangles {
            let n = (t.v[1] - t.v[0]).cross(t.v[2] - t.v[0]);
            let centroid = (t.v[0] + t.v[1] + t.v[2]) / 3.0;
            if s.materials[t.material as usize].name == "hexahedron" {
                assert!(n.dot(centroid - DVec3::new(0.0, 0.9, -0.6)) > 0.0);
            } else {
                assert!(n.dot(c - centroid) > 0.0);
            }
        }
        // The light emits downward.
        for t in &s.area_lights[0].triangles {
            assert!((t[1] - t[0]).cross(t[2] - t[0]).y < 0.0);
        }
    }

    #[test]
    fn scheme_applies() {
        let mut s = crate::scene::seed_scene();
        assert!(s.apply_scheme("dusk"));
        assert!(!s.apply_scheme("nope"));
        let hex = &s.materials[s.material_index("hexahedron").unwrap()];
        assert_eq!(hex.ks, 0.20);
    }
}
