//! The runtime's layers (docs/architecture.md): every module of `ked-runtime` belongs to one
//! layer, and its library code names (`crate::…`) only modules of its own layer or of layers
//! below it, with no cycle inside a layer. Read from the source text, so a new upward import
//! fails here with the file, the module it names and both layers.
//!
//! Test code (`#[cfg(test)]` modules) is exempt: a test of a lower layer may build the whole
//! system to exercise it.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// Bottom to top. `crate` is the crate root (`lib.rs`: `short_number`).
const LAYERS: &[(&str, &[&str])] = &[
    ("foundation: no mechanism knowledge", &["crate", "units", "output_dir", "plot", "progress"]),
    ("numerics: integrators and factorisations, generic over `Dynamics`", &["integrators"]),
    ("input: scenes", &["scene"]),
    ("rigid kinematics, closed forms and drives", &["kinematics"]),
    ("rigid-body inverse dynamics, closed forms", &["inverse_dynamics"]),
    ("the linkage as data (and the shorthands expanded into it)", &["topology"]),
    ("rigid kinematics of any linkage", &["linkage_kinematics"]),
    ("rigid-body inverse dynamics of any linkage", &["linkage_dynamics"]),
    (
        "elastic model: assembly, geometric stiffness, constraints, the spin of a link",
        &["assembly", "axial_force", "constraints", "spin", "motion"],
    ),
    ("the run: integration to the steady state", &["simulate"]),
    ("checks before a run (the turn itself is checked by the run)", &["checks"]),
    ("the error of the analyses and writers", &["error"]),
    ("results of a run", &["link_field", "buckling"]),
    ("outputs of a run", &["report", "outputs", "mechanism_svg", "vtk"]),
    (
        "analyses: each computes with the layers below and writes its own files",
        &[
            "modes",
            "periodic",
            "conditioning",
            "steady_state",
            "effects",
            "study",
            "transient",
            "rigid_fe",
            "synthesis",
            "linkage_outputs",
            "thesis_errata",
        ],
    ),
];

fn src() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("src")
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let p = entry.unwrap().path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|e| e == "rs") {
            out.push(p);
        }
    }
}

/// The top-level module a file belongs to (`assembly.rs` → `assembly`, `topology/scene.rs`
/// → `topology`, `lib.rs` → `crate`), or None for the binary.
fn module_of(rel: &Path) -> Option<String> {
    let first = rel.components().next()?.as_os_str().to_str()?.to_string();
    match first.as_str() {
        "bin" => None,
        "lib.rs" => Some("crate".into()),
        f => Some(f.strip_suffix(".rs").unwrap_or(f).to_string()),
    }
}

/// The text without comments, string and character literals (kept as blanks, so that a
/// `crate::` inside a message or a doc link is not an import).
fn code_only(text: &str) -> String {
    let b = text.as_bytes();
    let mut out = String::with_capacity(text.len());
    let mut i = 0;
    while i < b.len() {
        if b[i..].starts_with(b"//") {
            while i < b.len() && b[i] != b'\n' {
                i += 1;
            }
        } else if b[i..].starts_with(b"/*") {
            let mut depth = 0;
            while i < b.len() {
                if b[i..].starts_with(b"/*") {
                    depth += 1;
                    i += 2;
                } else if b[i..].starts_with(b"*/") {
                    depth -= 1;
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    i += 1;
                }
            }
        } else if b[i] == b'r' && (b.get(i + 1) == Some(&b'"') || b.get(i + 1) == Some(&b'#')) && (i == 0 || !is_ident(b[i - 1])) {
            // A raw string r"…" or r#"…"#.
            let mut j = i + 1;
            let mut hashes = 0;
            while b.get(j) == Some(&b'#') {
                hashes += 1;
                j += 1;
            }
            if b.get(j) != Some(&b'"') {
                out.push('r');
                i += 1;
                continue;
            }
            let close: Vec<u8> = std::iter::once(b'"').chain(std::iter::repeat_n(b'#', hashes)).collect();
            j += 1;
            while j < b.len() && !b[j..].starts_with(&close) {
                j += 1;
            }
            i = j + close.len();
            out.push_str("\"\"");
        } else if b[i] == b'"' {
            i += 1;
            while i < b.len() && b[i] != b'"' {
                i += if b[i] == b'\\' { 2 } else { 1 };
            }
            i += 1;
            out.push_str("\"\"");
        } else if b[i] == b'\'' && (b.get(i + 2) == Some(&b'\'') || b.get(i + 1) == Some(&b'\\')) {
            // A character literal ('x', '\n', '\u{..}'); a lifetime has no closing quote.
            i += 1;
            while i < b.len() && b[i] != b'\'' {
                i += if b[i] == b'\\' { 2 } else { 1 };
            }
            i += 1;
            out.push_str("' '");
        } else {
            let c = text[i..].chars().next().unwrap();
            out.push(c);
            i += c.len_utf8();
        }
    }
    out
}

fn is_ident(c: u8) -> bool {
    c.is_ascii_alphanumeric() || c == b'_'
}

/// The code without its `#[cfg(test)]` items (a `mod tests { … }` block or a `fn`), and
/// the names of the test modules declared as files (`#[cfg(test)] mod tests;`).
fn without_tests(code: &str) -> (String, Vec<String>) {
    let mut out = String::new();
    let mut test_files = Vec::new();
    let mut rest = code;
    while let Some(at) = rest.find("#[cfg(test)]") {
        out.push_str(&rest[..at]);
        let after = &rest[at + "#[cfg(test)]".len()..];
        let item_end = match (after.find('{'), after.find(';')) {
            (Some(brace), semi) if semi.is_none_or(|s| brace < s) => {
                let mut depth = 0;
                let mut end = after.len();
                for (k, c) in after[brace..].char_indices() {
                    match c {
                        '{' => depth += 1,
                        '}' => {
                            depth -= 1;
                            if depth == 0 {
                                end = brace + k + 1;
                                break;
                            }
                        }
                        _ => {}
                    }
                }
                end
            }
            (_, Some(semi)) => {
                let decl = after[..semi].trim();
                if let Some(name) = decl.strip_prefix("mod ").or_else(|| decl.strip_prefix("pub mod ")) {
                    test_files.push(name.trim().to_string());
                }
                semi + 1
            }
            _ => after.len(),
        };
        rest = &after[item_end..];
    }
    out.push_str(rest);
    (out, test_files)
}

/// The top-level modules a piece of code names through `crate::`: `crate::a::b`, `crate::{a,
/// b::c}`.
fn named_modules(code: &str) -> BTreeSet<String> {
    let mut found = BTreeSet::new();
    let b = code.as_bytes();
    let mut from = 0;
    while let Some(k) = code[from..].find("crate::") {
        let at = from + k;
        from = at + "crate::".len();
        if at > 0 && (is_ident(b[at - 1]) || b[at - 1] == b'$') {
            continue; // `ked_runtime::crate`-like names, `$crate::`
        }
        let rest = &code[from..];
        if let Some(group) = rest.strip_prefix('{') {
            // Top-level names of the group: those at brace depth 0 after `{` or `,`.
            let mut depth = 0;
            let mut expect_name = true;
            let mut name = String::new();
            for c in group.chars() {
                match c {
                    '{' => depth += 1,
                    '}' if depth == 0 => break,
                    '}' => depth -= 1,
                    ',' if depth == 0 => expect_name = true,
                    c if expect_name && depth == 0 && (c.is_alphanumeric() || c == '_') => name.push(c),
                    _ => {
                        if !name.is_empty() {
                            found.insert(std::mem::take(&mut name));
                            expect_name = false;
                        }
                    }
                }
            }
            if !name.is_empty() {
                found.insert(name);
            }
        } else {
            let name: String = rest.chars().take_while(|c| c.is_alphanumeric() || *c == '_').collect();
            if !name.is_empty() {
                found.insert(name);
            }
        }
    }
    found
}

/// Which top-level modules each module's library code names, with a file for each.
fn imports() -> BTreeMap<String, BTreeMap<String, String>> {
    let root = src();
    let mut files = Vec::new();
    rust_files(&root, &mut files);
    files.sort();
    let mut test_files: BTreeSet<PathBuf> = BTreeSet::new();
    let mut parsed = Vec::new();
    for f in &files {
        let rel = f.strip_prefix(&root).unwrap().to_path_buf();
        let Some(module) = module_of(&rel) else { continue };
        let (code, tests) = without_tests(&code_only(&std::fs::read_to_string(f).unwrap()));
        let dir = if rel.file_name().is_some_and(|n| n == "mod.rs" || n == "lib.rs") {
            f.parent().unwrap().to_path_buf()
        } else {
            f.with_extension("")
        };
        for t in tests {
            test_files.insert(dir.join(format!("{t}.rs")));
            test_files.insert(dir.join(&t).join("mod.rs"));
        }
        parsed.push((f.clone(), rel, module, code));
    }
    let mut graph: BTreeMap<String, BTreeMap<String, String>> = BTreeMap::new();
    for (f, rel, module, code) in parsed {
        if test_files.contains(&f) {
            continue;
        }
        let entry = graph.entry(module.clone()).or_default();
        for named in named_modules(&code) {
            if named != module {
                entry.entry(named).or_insert_with(|| rel.display().to_string());
            }
        }
    }
    graph
}

fn layer_of(module: &str) -> Option<usize> {
    LAYERS.iter().position(|(_, ms)| ms.contains(&module))
}

#[test]
fn every_module_has_a_layer() {
    let lib = std::fs::read_to_string(src().join("lib.rs")).unwrap();
    let declared: Vec<&str> = lib
        .lines()
        .filter_map(|l| {
            let l = l.trim();
            l.strip_prefix("pub mod ")
                .or_else(|| l.strip_prefix("pub(crate) mod "))
                .or_else(|| l.strip_prefix("mod "))
        })
        .map(|l| l.trim_end_matches(';'))
        .collect();
    assert!(declared.len() > 10, "lib.rs declares its modules as `pub mod name;` or `pub(crate) mod name;`");
    let missing: Vec<&&str> = declared.iter().filter(|m| layer_of(m).is_none()).collect();
    assert!(
        missing.is_empty(),
        "modules without a layer in tests/layers.rs (and docs/architecture.md): {missing:?}"
    );
    let named: Vec<&str> = LAYERS.iter().flat_map(|(_, ms)| ms.iter().copied()).filter(|m| *m != "crate").collect();
    let stale: Vec<&&str> = named.iter().filter(|m| !declared.contains(m)).collect();
    assert!(stale.is_empty(), "layers name modules lib.rs does not declare: {stale:?}");
}

#[test]
fn no_module_imports_one_above_it() {
    let mut upward = Vec::new();
    for (from, to) in imports() {
        let lf = layer_of(&from).unwrap_or_else(|| panic!("module {from} has no layer"));
        for (name, file) in to {
            // Names that are not modules (`crate::short_number`) belong to the crate root.
            let lt = layer_of(&name).unwrap_or(0);
            if lt > lf {
                upward.push(format!("{file}: `{from}` ({}) imports `{name}` ({})", LAYERS[lf].0, LAYERS[lt].0));
            }
        }
    }
    assert!(upward.is_empty(), "upward imports:\n{}", upward.join("\n"));
}

#[test]
fn no_cycle_within_a_layer() {
    let graph = imports();
    let edges = |m: &str| -> Vec<String> {
        graph
            .get(m)
            .map(|t| t.keys().filter(|n| layer_of(n).is_some()).cloned().collect())
            .unwrap_or_default()
    };
    // Depth-first search for a back edge; the path to it is the cycle.
    fn visit(m: &str, edges: &dyn Fn(&str) -> Vec<String>, path: &mut Vec<String>, done: &mut BTreeSet<String>) -> Option<Vec<String>> {
        if let Some(start) = path.iter().position(|p| p == m) {
            let mut cycle = path[start..].to_vec();
            cycle.push(m.to_string());
            return Some(cycle);
        }
        if done.contains(m) {
            return None;
        }
        path.push(m.to_string());
        for n in edges(m) {
            if let Some(c) = visit(&n, edges, path, done) {
                return Some(c);
            }
        }
        path.pop();
        done.insert(m.to_string());
        None
    }
    let mut done = BTreeSet::new();
    for m in graph.keys() {
        if let Some(cycle) = visit(m, &edges, &mut Vec::new(), &mut done) {
            panic!("import cycle: {}", cycle.join(" → "));
        }
    }
}

/// The scanner itself: it must see what the checks rely on.
#[test]
fn the_scanner_finds_imports_and_skips_comments_strings_and_tests() {
    let code = r##"
use crate::scene::Scene;
use crate::{assembly::Model, kinematics::{LinkState, Drive}, short_number};
// crate::commented
/// [`crate::doc_link`]
fn f() -> String { format!("crate::in_a_string {}", crate::units::parse("1 m")) }
const R: &str = r#"crate::raw"#;
#[cfg(test)]
mod tests {
    use crate::simulate::System;
}
fn g() { let _ = crate::plot::escape; }
"##;
    let (code, test_files) = without_tests(&code_only(code));
    let found: Vec<String> = named_modules(&code).into_iter().collect();
    assert_eq!(found, ["assembly", "kinematics", "plot", "scene", "short_number", "units"]);
    assert!(test_files.is_empty());
    let (_, test_files) = without_tests("#[cfg(test)]\nmod tests;\n");
    assert_eq!(test_files, ["tests"]);
}
