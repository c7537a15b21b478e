//! The scene loader and validator under generated input (proptest): valid scenes must load and
//! render; a scene with exactly one broken field (bad value, wrong type, out of range, non-finite,
//! missing, unknown key) must be rejected with `file:line:col:` pointing at that field's line, or
//! a message naming the field; and arbitrary byte edits and truncations must never panic.
//!
//! 10^4 files by default (a few seconds); set `PENUMBRA_FUZZ_CASES=100000` for the 10^5.

use glam::Vec3;
use penumbra_core::geometry::IntersectorKind;
use penumbra_core::render::{RenderSettings, render_image};
use penumbra_core::sampling::Rng;
use penumbra_core::scene::parse_scene;
use proptest::prelude::*;

/// One line of a generated scene file.
#[derive(Clone, Debug)]
struct Line {
    text: String,
    /// The key the line sets (empty for headers).
    key: &'static str,
    /// Replacements that make the file invalid.
    bad: Vec<String>,
    /// Whether leaving the line out makes the file invalid.
    required: bool,
}

fn header(h: &str) -> Line {
    Line {
        text: h.to_string(),
        key: "",
        bad: Vec::new(),
        required: false,
    }
}

fn kv(key: &'static str, val: String, bad: &[String], required: bool) -> Line {
    Line {
        text: format!("{key} = {val}"),
        key,
        bad: bad.iter().map(|b| format!("{key} = {b}")).collect(),
        required,
    }
}

fn f(r: &mut Rng, lo: f64, hi: f64) -> f64 {
    lo + (hi - lo) * r.uniform() as f64
}

fn v3(r: &mut Rng, lo: f64, hi: f64) -> [f64; 3] {
    [f(r, lo, hi), f(r, lo, hi), f(r, lo, hi)]
}

fn fmt3(v: [f64; 3]) -> String {
    format!("[{:?}, {:?}, {:?}]", v[0], v[1], v[2])
}

fn tri(r: &mut Rng) -> String {
    let a = v3(r, -5.0, 5.0);
    let b = v3(r, -5.0, 5.0);
    let c = v3(r, -5.0, 5.0);
    format!("[{}, {}, {}]", fmt3(a), fmt3(b), fmt3(c))
}

fn s(v: &[&str]) -> Vec<String> {
    v.iter().map(|x| x.to_string()).collect()
}

/// Values that are wrong for any number.
const NOT_A_NUMBER: [&str; 5] = ["\"x\"", "true", "[1.0]", "{ a = 1 }", "nan"];

fn bad_num(extra: &[&str]) -> Vec<String> {
    let mut v = s(&NOT_A_NUMBER);
    v.extend(s(extra));
    v
}

fn bad_vec3(extra: &[&str]) -> Vec<String> {
    let mut v = s(&[
        "[1.0, 2.0]",
        "[1.0, 2.0, 3.0, 4.0]",
        "[nan, 0.0, 0.0]",
        "[0.0, inf, 0.0]",
        "[0.0, 0.0, -inf]",
        "\"up\"",
        "1.0",
        "[\"a\", 1.0, 2.0]",
    ]);
    v.extend(s(extra));
    v
}

fn bad_tri() -> Vec<String> {
    s(&[
        "[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]]",
        "[[1.0, 1.0, 1.0], [1.0, 1.0, 1.0], [0.0, 2.0, 0.0]]",
        "[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]]",
        "[[0.0, 0.0, nan], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]",
        "[[0.0, 0.0, 0.0], [1e308, 0.0, 0.0], [0.0, inf, 0.0]]",
        "[[0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]",
        "[[0.0, 0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]",
        "[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]",
        "[0.0, 1.0, 2.0]",
    ])
}

/// A valid scene, one field per line.
fn valid_scene(seed: u64) -> Vec<Line> {
    let mut r = Rng::new(seed);
    let mut l = Vec::new();
    l.push(kv(
        "name",
        format!("\"scene {seed}\""),
        &s(&["3", "[1]"]),
        false,
    ));
    l.push(kv(
        "ambient",
        format!("{:?}", f(&mut r, 0.0, 1.0)),
        &bad_num(&["-0.5", "inf"]),
        false,
    ));
    l.push(header("[camera]"));
    let eye = [
        f(&mut r, -5.0, 5.0),
        f(&mut r, -5.0, 5.0),
        f(&mut r, 1.0, 10.0),
    ];
    let look = [
        f(&mut r, -5.0, 5.0),
        f(&mut r, -5.0, 5.0),
        f(&mut r, -10.0, 0.0),
    ];
    let view = [look[0] - eye[0], look[1] - eye[1], look[2] - eye[2]];
    l.push(kv("eye", fmt3(eye), &bad_vec3(&[&fmt3(look)]), true));
    l.push(kv("look_at", fmt3(look), &bad_vec3(&[&fmt3(eye)]), true));
    l.push(kv(
        "up",
        fmt3([f(&mut r, -0.2, 0.2), 1.0, 0.0]),
        &bad_vec3(&[
            "[0.0, 0.0, 0.0]",
            &fmt3(view),
            &fmt3(view.map(|x| -3.0 * x)),
        ]),
        false,
    ));
    l.push(kv(
        "vfov_deg",
        format!("{:?}", f(&mut r, 1.0, 179.0)),
        &bad_num(&["0.0", "180.0", "-5.0", "1e9", "inf"]),
        true,
    ));
    let bad_side = bad_num(&[
        "0",
        "-1",
        "16385",
        "100000",
        "4294967296",
        "9223372036854775807",
        "-9223372036854775808",
        "1.5",
    ]);
    l.push(kv(
        "width",
        (1 + (r.uniform() * 32.0) as u32).to_string(),
        &bad_side,
        true,
    ));
    l.push(kv(
        "height",
        (1 + (r.uniform() * 32.0) as u32).to_string(),
        &bad_side,
        true,
    ));
    if r.uniform() < 0.7 {
        l.push(header("[render]"));
        let pick = |r: &mut Rng, v: &[&str]| {
            v[((r.uniform() * v.len() as f32) as usize).min(v.len() - 1)].to_string()
        };
        l.push(kv(
            "light",
            pick(&mut r, &["\"area\"", "\"point\""]),
            &s(&["\"laser\"", "1", "\"AREA\""]),
            false,
        ));
        l.push(kv(
            "light_samples",
            (1 + (r.uniform() * 8.0) as u32).to_string(),
            &bad_num(&["0", "-3", "70000", "1099511627776"]),
            false,
        ));
        l.push(kv(
            "spp",
            (1 + (r.uniform() * 4.0) as u32).to_string(),
            &bad_num(&["0", "-1", "2000000", "4294967297"]),
            false,
        ));
        l.push(kv(
            "max_depth",
            ((r.uniform() * 5.0) as u32).to_string(),
            &bad_num(&["-1", "65", "100000000000"]),
            false,
        ));
        l.push(kv(
            "model",
            pick(&mut r, &["\"classic\"", "\"physical\""]),
            &s(&["\"pbr\"", "0"]),
            false,
        ));
        l.push(kv(
            "sampler",
            pick(
                &mut r,
                &["\"halton\"", "\"random\"", "\"stratified\"", "\"sobol\""],
            ),
            &s(&["\"owen\"", "[]"]),
            false,
        ));
    }
    let bad_albedo = bad_vec3(&["[1.5, 0.0, 0.0]", "[0.0, -0.1, 0.0]"]);
    let bad_ks = bad_num(&["1.1", "-0.2", "inf"]);
    for m in ["m", "n"] {
        l.push(header(&format!("[materials.{m}]")));
        l.push(kv("albedo", fmt3(v3(&mut r, 0.0, 1.0)), &bad_albedo, true));
        l.push(kv(
            "ks",
            format!("{:?}", f(&mut r, 0.0, 1.0)),
            &bad_ks,
            false,
        ));
    }
    let ntri = 1 + (r.uniform() * 3.0) as usize;
    for _ in 0..ntri {
        l.push(header("[[triangles]]"));
        l.push(kv("v", tri(&mut r), &bad_tri(), true));
        l.push(kv(
            "material",
            if r.uniform() < 0.5 { "\"m\"" } else { "\"n\"" }.to_string(),
            &s(&["\"nope\"", "\"\"", "1", "[\"m\"]"]),
            true,
        ));
    }
    if r.uniform() < 0.6 {
        l.push(header("[[point_lights]]"));
        l.push(kv(
            "position",
            fmt3(v3(&mut r, -5.0, 5.0)),
            &bad_vec3(&[]),
            true,
        ));
        l.push(kv(
            "color",
            fmt3(v3(&mut r, 0.0, 2.0)),
            &bad_vec3(&["[-1.0, 0.0, 0.0]"]),
            false,
        ));
        l.push(kv(
            "intensity",
            format!("{:?}", f(&mut r, 0.0, 10.0)),
            &bad_num(&["-1.0", "inf"]),
            false,
        ));
    }
    if r.uniform() < 0.6 {
        l.push(header("[[area_lights]]"));
        let t = tri(&mut r);
        let mut bad: Vec<String> = bad_tri().into_iter().map(|b| format!("[{b}]")).collect();
        bad.extend(s(&["[]", "1.0", "[[1.0]]"]));
        l.push(kv("triangles", format!("[{t}]"), &bad, true));
        l.push(kv(
            "radiance",
            format!("{:?}", f(&mut r, 0.0, 20.0)),
            &bad_num(&["-2.0", "inf"]),
            false,
        ));
    }
    if r.uniform() < 0.5 {
        l.push(header("[schemes.alt]"));
        let ok = format!(
            "{{ albedo = {}, ks = {:?} }}",
            fmt3(v3(&mut r, 0.0, 1.0)),
            f(&mut r, 0.0, 1.0)
        );
        let mut line = kv(
            "m",
            ok.clone(),
            &s(&[
                "{ albedo = [2.0, 0.0, 0.0] }",
                "{ ks = 0.5 }",
                "{ albedo = [0.5, 0.5, 0.5], ks = -1.0 }",
                "{ albedo = [0.5, 0.5, 0.5], shiny = 1 }",
                "3",
            ]),
            false,
        );
        line.bad.push(format!("zz = {ok}")); // an unknown material
        l.push(line);
    }
    l
}

#[derive(Clone, Debug)]
enum Edit {
    /// Keep the file valid.
    None,
    /// Replace line `i` (mod the eligible lines) with bad alternative `j`.
    BadValue(usize, usize),
    /// Leave out required line `i`.
    Omit(usize),
    /// Add an unknown key after line `i`.
    Unknown(usize),
    /// Arbitrary byte edits: (position, byte, kind) triples.
    Bytes(Vec<(usize, u8, u8)>),
    /// Cut the file at a fraction of its length.
    Truncate(f64),
}

fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        2 => Just(Edit::None),
        6 => (any::<usize>(), any::<usize>()).prop_map(|(i, j)| Edit::BadValue(i, j)),
        1 => any::<usize>().prop_map(Edit::Omit),
        1 => any::<usize>().prop_map(Edit::Unknown),
        2 => prop::collection::vec((any::<usize>(), any::<u8>(), 0u8..3), 1..6).prop_map(Edit::Bytes),
        1 => (0.0f64..1.0).prop_map(Edit::Truncate),
    ]
}

fn cases() -> u32 {
    std::env::var("PENUMBRA_FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(10_000)
}

/// The file, and if the edit must make it invalid, the 1-based line and key it breaks.
fn build(lines: &[Line], e: &Edit) -> (Vec<u8>, Option<(usize, String)>, bool) {
    let mut out: Vec<String> = lines.iter().map(|l| l.text.clone()).collect();
    let mut expect = None;
    let mut valid = false;
    match e {
        Edit::None => valid = true,
        Edit::BadValue(i, j) => {
            let idx: Vec<usize> = (0..lines.len())
                .filter(|&k| !lines[k].bad.is_empty())
                .collect();
            let k = idx[i % idx.len()];
            let b = &lines[k].bad;
            out[k] = b[j % b.len()].clone();
            expect = Some((k + 1, lines[k].key.to_string()));
        }
        Edit::Omit(i) => {
            let idx: Vec<usize> = (0..lines.len()).filter(|&k| lines[k].required).collect();
            let k = idx[i % idx.len()];
            out.remove(k);
            // The error points at the table the key is missing from (or names the key).
            let table = (0..k)
                .rev()
                .find(|&h| lines[h].key.is_empty())
                .map_or(0, |h| h + 1);
            expect = Some((table, lines[k].key.to_string()));
        }
        Edit::Unknown(i) => {
            let k = i % lines.len();
            out.insert(k + 1, "frobnicate = 1".into());
            expect = Some((k + 2, "frobnicate".into()));
        }
        Edit::Bytes(_) | Edit::Truncate(_) => {}
    }
    let mut bytes = out.join("\n").into_bytes();
    bytes.push(b'\n');
    match e {
        Edit::Bytes(edits) => {
            for &(p, b, kind) in edits {
                let p = p % (bytes.len() + 1);
                match kind {
                    0 if p < bytes.len() => bytes[p] = b,
                    1 => bytes.insert(p, b),
                    _ if p < bytes.len() => {
                        bytes.remove(p);
                    }
                    _ => {}
                }
            }
        }
        Edit::Truncate(x) => bytes.truncate((bytes.len() as f64 * x) as usize),
        _ => {}
    }
    (bytes, expect, valid)
}

/// A tiny render of an accepted scene: nothing downstream of the loader may panic either.
fn render_tiny(scene: &penumbra_core::scene::Scene) {
    let mut st = RenderSettings::from_scene(scene);
    st.width = 3;
    st.height = 2;
    st.spp = 1;
    st.light_samples = 2;
    st.max_depth = st.max_depth.min(2);
    st.intersector = IntersectorKind::Watertight;
    let film = render_image(scene, &st, 1);
    assert!(film.mean().iter().all(|p: &Vec3| p.is_finite()));
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(), failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn loader_never_panics_and_names_what_is_wrong(seed in any::<u64>(), e in edit(), render in 0u8..16) {
        let lines = valid_scene(seed);
        let (bytes, expect, valid) = build(&lines, &e);
        // Non-UTF-8 input goes through the file loader; text through the parser directly.
        let result = match std::str::from_utf8(&bytes) {
            Ok(text) => parse_scene(text, "fuzz.toml"),
            Err(_) => {
                let dir = tempfile::tempdir().unwrap();
                let p = dir.path().join("fuzz.toml");
                std::fs::write(&p, &bytes).unwrap();
                penumbra_core::scene::load_scene_file(&p)
            }
        };
        match result {
            Ok(scene) => {
                prop_assert!(expect.is_none(), "accepted a broken file (expected an error at {expect:?}):\n{}", String::from_utf8_lossy(&bytes));
                if render == 0 || valid {
                    render_tiny(&scene);
                }
            }
            Err(err) => {
                let text = String::from_utf8_lossy(&bytes);
                prop_assert!(!valid, "rejected a valid file: {err}\n{text}");
                let msg = err.to_string();
                prop_assert!(msg.contains("fuzz.toml") && !err.message.trim().is_empty(), "unhelpful error {msg:?}");
                if let Some((line, key)) = expect {
                    let at_line = err.location.map(|l| l.0) == Some(line);
                    prop_assert!(at_line || err.message.contains(&key),
                        "error {msg:?} neither points at line {line} nor names `{key}`:\n{text}");
                }
            }
        }
    }
}

/// Found by the fuzz above: toml's serde accepted a 4-element array for a `[f64; 3]` field and
/// silently dropped the 4th value (also for triangles with 4 vertices). The loader refuses it,
/// naming the file, line and column of the array.
#[test]
fn four_component_vectors_are_rejected() {
    let seed = penumbra_core::scene::SEED_SCENE_TOML;
    for (key, extra) in [
        ("eye = [", "9.0, "),
        ("albedo = [", "0.5, "),
        ("v = [", "[0.0, 0.0, 0.0], "),
        ("v = [[", "0.0, "),
    ] {
        let at = seed.find(key).expect("the seed scene has the key") + key.len();
        let text = format!("{}{extra}{}", &seed[..at], &seed[at..]);
        let e = parse_scene(&text, "seed.toml").expect_err(&format!("{key}{extra}... accepted"));
        // The over-long array (for a vertex, its own) opens just before the inserted value.
        let line = seed[..at].matches('\n').count() + 1;
        let col = at - seed[..at].rfind('\n').map_or(0, |i| i + 1);
        assert_eq!(e.location, Some((line, col)), "{e}");
        assert!(e.message.contains("invalid length 4"), "{e}");
        assert!(
            e.to_string()
                .starts_with(&format!("seed.toml:{line}:{col}: ")),
            "{e}"
        );
    }
}
