//! The core's modules depend on each other one way only (the layers the README's Architecture
//! section draws). Rust compiles import cycles inside a crate without complaint, so this test
//! reads the sources: every `crate::module` a top-level module's non-test code names is an
//! edge, and the graph of those edges must have no cycle. Test code (`#[cfg(test)]` items and
//! `tests` modules) may reach upward and is left out.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// Rust files under `dir`, recursively.
fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let mut entries: Vec<_> = std::fs::read_dir(dir)
        .expect("source folder")
        .map(|e| e.expect("entry").path())
        .collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            // A `tests` folder holds test modules only.
            if p.file_name().is_some_and(|n| n != "tests") {
                rust_files(&p, out);
            }
        } else if p.extension().is_some_and(|e| e == "rs")
            && p.file_name().is_some_and(|n| n != "tests.rs")
        {
            out.push(p);
        }
    }
}

/// The text of `src` without its `#[cfg(test)]` items (up to the end of the braces or
/// semicolon that close each).
fn without_tests(src: &str) -> String {
    let mut out = String::new();
    let mut rest = src;
    while let Some(i) = rest.find("#[cfg(test)]") {
        out.push_str(&rest[..i]);
        let after = &rest[i..];
        let (mut depth, mut end) = (0i32, after.len());
        for (k, c) in after.char_indices() {
            match c {
                '{' => depth += 1,
                '}' => {
                    depth -= 1;
                    if depth == 0 {
                        end = k + 1;
                        break;
                    }
                }
                ';' if depth == 0 => {
                    end = k + 1;
                    break;
                }
                _ => {}
            }
        }
        rest = &after[end..];
    }
    out.push_str(rest);
    out
}

/// Top-level modules named as `crate::name` in `code`, comments left out.
fn referenced(code: &str) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    for line in code.lines() {
        let line = line.split("//").next().unwrap_or("");
        let mut s = line;
        while let Some(i) = s.find("crate::") {
            let name: String = s[i + 7..]
                .chars()
                .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
                .collect();
            // The crate's exported macros live at its root; `named_enum!` is `names`'.
            let name = if name == "named_enum" {
                "names".to_string()
            } else {
                name
            };
            if !name.is_empty() {
                out.insert(name);
            }
            s = &s[i + 7..];
        }
    }
    out
}

/// The module graph of the crate whose `src` folder is `src`: top-level module to the
/// top-level modules its non-test code references.
fn graph(src: &Path) -> BTreeMap<String, BTreeSet<String>> {
    let mut files = Vec::new();
    rust_files(src, &mut files);
    let mut g: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for f in files {
        let rel = f.strip_prefix(src).expect("under src");
        let first = rel.components().next().expect("a component");
        let module = first
            .as_os_str()
            .to_string_lossy()
            .trim_end_matches(".rs")
            .to_string();
        if module == "lib" || module == "main" || module == "test_support" {
            continue;
        }
        let text = std::fs::read_to_string(&f).expect("readable source");
        let deps = g.entry(module.clone()).or_default();
        for r in referenced(&without_tests(&text)) {
            if r != module {
                deps.insert(r);
            }
        }
    }
    g
}

/// A cycle of `g`, if it has one.
fn find_cycle(g: &BTreeMap<String, BTreeSet<String>>) -> Option<Vec<String>> {
    fn visit(
        n: &str,
        g: &BTreeMap<String, BTreeSet<String>>,
        state: &mut BTreeMap<String, u8>,
        path: &mut Vec<String>,
    ) -> Option<Vec<String>> {
        state.insert(n.to_string(), 1);
        path.push(n.to_string());
        for m in g.get(n).into_iter().flatten() {
            match state.get(m.as_str()).copied().unwrap_or(0) {
                1 => {
                    let start = path.iter().position(|x| x == m).unwrap_or(0);
                    let mut c = path[start..].to_vec();
                    c.push(m.clone());
                    return Some(c);
                }
                0 => {
                    if let Some(c) = visit(m, g, state, path) {
                        return Some(c);
                    }
                }
                _ => {}
            }
        }
        path.pop();
        state.insert(n.to_string(), 2);
        None
    }
    let mut state = BTreeMap::new();
    for n in g.keys() {
        if state.get(n.as_str()).copied().unwrap_or(0) == 0 {
            let mut path = Vec::new();
            if let Some(c) = visit(n, g, &mut state, &mut path) {
                return Some(c);
            }
        }
    }
    None
}

#[test]
fn the_front_end_modules_have_no_import_cycle() {
    // The root package: the previewer, the bench and the stress suite (its library), and the
    // command line (its binary).
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("../src");
    let g = graph(&src);
    assert!(g.contains_key("app") && g.contains_key("cli"), "{g:?}");
    if let Some(c) = find_cycle(&g) {
        panic!("import cycle: {}\ngraph: {g:#?}", c.join(" -> "));
    }
}

#[test]
fn the_core_modules_have_no_import_cycle() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let g = graph(&src);
    if std::env::var_os("PENUMBRA_PRINT_GRAPH").is_some() {
        for (m, deps) in &g {
            println!(
                "{m} -> {}",
                deps.iter().cloned().collect::<Vec<_>>().join(", ")
            );
        }
    }
    assert!(g.len() > 10, "read too few modules: {g:?}");
    if let Some(c) = find_cycle(&g) {
        panic!("import cycle: {}\ngraph: {g:#?}", c.join(" -> "));
    }
    // The data flow the README describes, as far as these layers go.
    let order = [
        "geometry",
        "bvh",
        "visibility",
        "prepared",
        "integrator",
        "render",
    ];
    for (i, lower) in order.iter().enumerate() {
        for upper in &order[i + 1..] {
            assert!(
                !g[*lower].contains(*upper),
                "{lower} depends on {upper}, which is above it"
            );
        }
    }
}

#[test]
fn the_cycle_finder_finds_a_planted_cycle() {
    let text = "use crate::b::X;\n#[cfg(test)]\nmod tests { use crate::z::Y; }\n// crate::q\n";
    assert_eq!(
        referenced(&without_tests(text)),
        BTreeSet::from(["b".to_string()])
    );
    let mut g: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    g.entry("a".into()).or_default().insert("b".into());
    g.entry("b".into()).or_default().insert("c".into());
    g.entry("c".into()).or_default();
    assert_eq!(find_cycle(&g), None);
    g.entry("c".into()).or_default().insert("a".into());
    assert_eq!(
        find_cycle(&g),
        Some(vec!["a".into(), "b".into(), "c".into(), "a".into()])
    );
}
