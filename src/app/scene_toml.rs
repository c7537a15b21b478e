//! Writing a [`Scene`] back as TOML, for "save scheme" (which writes a *copy* of the scene with
//! the new scheme added). The output is the same format `parse_scene` reads, so a saved copy
//! opens again; comments and key order of the original are not preserved.

use glam::{DVec3, Vec3};
use penumbra_core::scene::{LightMode, SamplerKind, Scene, ShadingModel};
use std::fmt::Write;

/// A TOML basic string (quoted, escaped), usable as a value or a key.
fn quote(s: &str) -> String {
    let mut out = String::with_capacity(s.len() + 2);
    out.push('"');
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            '\t' => out.push_str("\\t"),
            '\r' => out.push_str("\\r"),
            c if (c as u32) < 0x20 || c as u32 == 0x7f => {
                let _ = write!(out, "\\u{:04X}", c as u32);
            }
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

// `{:?}` prints the shortest representation that parses back to the same value, always with a
// decimal point or exponent, which is a valid TOML float.
fn d3(v: DVec3) -> String {
    format!("[{:?}, {:?}, {:?}]", v.x, v.y, v.z)
}

fn f3(v: Vec3) -> String {
    format!("[{:?}, {:?}, {:?}]", v.x, v.y, v.z)
}

fn tri(t: &[DVec3; 3]) -> String {
    format!("[{}, {}, {}]", d3(t[0]), d3(t[1]), d3(t[2]))
}

fn light_name(m: LightMode) -> &'static str {
    match m {
        LightMode::Point => "point",
        LightMode::Area => "area",
    }
}

fn model_name(m: ShadingModel) -> &'static str {
    match m {
        ShadingModel::Classic => "classic",
        ShadingModel::Physical => "physical",
    }
}

fn sampler_name(s: SamplerKind) -> &'static str {
    match s {
        SamplerKind::Halton => "halton",
        SamplerKind::Random => "random",
        SamplerKind::Stratified => "stratified",
        SamplerKind::Sobol => "sobol",
    }
}

/// The scene as a TOML document that `parse_scene` reads back to an equal scene.
pub fn scene_to_toml(scene: &Scene) -> String {
    let mut o = String::new();
    let _ = writeln!(o, "# Written by the penumbra previewer (save scheme).");
    let _ = writeln!(o, "name = {}", quote(&scene.name));
    let _ = writeln!(o, "ambient = {:?}", scene.ambient);
    let c = &scene.camera;
    let _ = writeln!(o, "\n[camera]");
    let _ = writeln!(o, "eye = {}", d3(c.eye));
    let _ = writeln!(o, "look_at = {}", d3(c.look_at));
    let _ = writeln!(o, "up = {}", d3(c.up));
    let _ = writeln!(o, "vfov_deg = {:?}", c.vfov_deg);
    let _ = writeln!(o, "width = {}\nheight = {}", c.width, c.height);
    let d = &scene.defaults;
    let _ = writeln!(o, "\n[render]");
    // Only name a light set the scene has, so that the copy passes validation.
    if scene.has_lights(d.light) {
        let _ = writeln!(o, "light = {}", quote(light_name(d.light)));
    }
    let _ = writeln!(o, "light_samples = {}", d.light_samples);
    let _ = writeln!(o, "spp = {}", d.spp);
    let _ = writeln!(o, "max_depth = {}", d.max_depth);
    let _ = writeln!(o, "model = {}", quote(model_name(d.model)));
    let _ = writeln!(o, "sampler = {}", quote(sampler_name(d.sampler)));
    for m in &scene.materials {
        let _ = writeln!(o, "\n[materials.{}]", quote(&m.name));
        let _ = writeln!(o, "albedo = {}\nks = {:?}", f3(m.albedo), m.ks);
    }
    for t in &scene.triangles {
        let name = &scene.materials[t.material as usize].name;
        let _ = writeln!(o, "\n[[triangles]]");
        let _ = writeln!(o, "material = {}\nv = {}", quote(name), tri(&t.v));
    }
    for l in &scene.point_lights {
        let _ = writeln!(o, "\n[[point_lights]]");
        let _ = writeln!(o, "position = {}", d3(l.position));
        let _ = writeln!(o, "color = {}\nintensity = {:?}", f3(l.color), l.intensity);
    }
    for l in &scene.area_lights {
        let _ = writeln!(o, "\n[[area_lights]]");
        let _ = writeln!(o, "color = {}\nradiance = {:?}", f3(l.color), l.radiance);
        let tris: Vec<String> = l.triangles.iter().map(tri).collect();
        let _ = writeln!(o, "triangles = [\n  {},\n]", tris.join(",\n  "));
    }
    for s in &scene.schemes {
        let _ = writeln!(o, "\n[schemes.{}]", quote(&s.name));
        for e in &s.entries {
            let name = &scene.materials[e.material as usize].name;
            let _ = writeln!(
                o,
                "{} = {{ albedo = {}, ks = {:?} }}",
                quote(name),
                f3(e.albedo),
                e.ks
            );
        }
    }
    o
}

#[cfg(test)]
mod tests {
    use super::*;
    use penumbra_core::scene::{parse_scene, seed_scene};

    #[test]
    fn seed_scene_round_trips() {
        let mut scene = seed_scene();
        scene.materials[0].albedo = Vec3::new(0.123_456_79, 0.5, 1.0);
        let new = scene.current_scheme("my \"odd\" scheme");
        scene.schemes.push(new);
        let text = scene_to_toml(&scene);
        let mut back = parse_scene(&text, "copy.toml").unwrap_or_else(|e| panic!("{e}\n{text}"));
        // Schemes come back in name order (the loader keeps them in a sorted map).
        scene.schemes.sort_by(|a, b| a.name.cmp(&b.name));
        back.schemes.sort_by(|a, b| a.name.cmp(&b.name));
        assert_eq!(back, scene);
    }

    #[test]
    fn quoting_escapes() {
        assert_eq!(quote("a\"b\\c\n"), "\"a\\\"b\\\\c\\n\"");
    }
}
