//! Bad input gets a short error naming the problem, a non-zero exit and nothing on disk;
//! and the scene loader cannot be made to panic.
//!
//! The CLI cases run the `ked` binary on the bundled thesis scene with one line changed. The
//! fuzz case mutates that scene at random (lines deleted, duplicated or cut, values replaced
//! by hostile ones, bytes inserted) and requires that loading it, building the system and
//! checking its stiffness either succeed or return an error that names the file — never
//! panic. Inputs that once failed are kept in `tests/corpus/` and must each be refused with
//! the field and problem their file's first line names.

use std::path::{Path, PathBuf};
use std::process::Command;

use ked_runtime::scene::Scene;
use ked_runtime::simulate::{check_stiffness, System};
use proptest::prelude::*;

const THESIS: &str = include_str!("../scenes/hossne-fourbar.toml");

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("ked-bad-input-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The thesis scene with the first line starting with `key` replaced by `line`.
fn edited(key: &str, line: &str) -> String {
    let mut found = false;
    let out: Vec<String> = THESIS
        .lines()
        .map(|l| {
            if !found && l.starts_with(key) {
                found = true;
                line.to_string()
            } else {
                l.to_string()
            }
        })
        .collect();
    assert!(found, "no line starts with {key}");
    out.join("\n") + "\n"
}

/// Runs `ked run` on the text; returns (exit success, stderr) and checks nothing was written.
fn run_ked(name: &str, text: &str, out: Option<&Path>) -> (bool, String) {
    let dir = temp_dir(name);
    let scene = dir.join("scene.toml");
    std::fs::write(&scene, text).unwrap();
    let out = out.map(Path::to_path_buf).unwrap_or_else(|| dir.join("out"));
    let o = Command::new(env!("CARGO_BIN_EXE_ked"))
        .arg("run")
        .arg(&scene)
        .arg("--out")
        .arg(&out)
        .arg("--quiet")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr).to_string();
    if !o.status.success() {
        assert!(!out.exists(), "{name}: a failed run left {} behind", out.display());
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1, "{name}: a failed run left files beside the scene");
    }
    let _ = std::fs::remove_dir_all(&dir);
    (o.status.success(), stderr)
}

/// Each bad scene: (case, key of the line to replace, its replacement, what the error must say).
const CASES: &[(&str, &str, &str, &[&str])] = &[
    ("malformed", "crank =", "crank = \"7 in", &["scene.toml:", ":", "string"]),
    ("unknown key", "crank =", "crank = \"7 in\"\ncrnk = \"7 in\"", &["unknown field `crnk`"]),
    ("missing field", "crank =", "", &["missing field `crank`"]),
    ("negative length", "crank =", "crank = \"-7 in\"", &["mechanism.crank", "must be positive"]),
    ("zero width", "width =", "width = \"0 in\"", &["section.width", "must be positive"]),
    (
        "zero modulus",
        "youngs_modulus =",
        "youngs_modulus = \"0 psi\"",
        &["material.youngs_modulus", "must be positive"],
    ),
    ("nan", "youngs_modulus =", "youngs_modulus = nan", &["material.youngs_modulus", "NaN", "finite"]),
    ("infinite", "density =", "density = inf", &["material.density", "finite"]),
    ("unknown unit", "crank =", "crank = \"7 furlongs\"", &["scene.toml:", "unknown unit 'furlongs'"]),
    ("cannot assemble", "crank =", "crank = \"40 in\"", &["four-bar", "cannot be assembled"]),
    ("does not turn", "crank =", "crank = \"12 in\"", &["four-bar"]),
    ("step larger than the run", "step_deg =", "step_deg = 720", &["integrator.step_deg", "720"]),
    ("unknown element", "element =", "element = \"nonic\"", &["model.element", "nonic"]),
];

#[test]
fn each_bad_scene_gets_a_named_error_a_nonzero_exit_and_nothing_on_disk() {
    for (case, key, line, says) in CASES {
        let (ok, stderr) = run_ked(&case.replace(' ', "-"), &edited(key, line), None);
        assert!(!ok, "{case}: accepted");
        let message = stderr
            .lines()
            .find(|l| l.starts_with("ked: error:"))
            .unwrap_or_else(|| panic!("{case}: no error line in {stderr:?}"));
        for s in *says {
            assert!(message.contains(s), "{case}: {message:?} does not say {s:?}");
        }
        assert!(!message.contains("panicked"), "{case}: {message}");
        assert!(stderr.lines().count() <= 3, "{case}: not short: {stderr}");
    }
}

#[test]
fn an_output_directory_that_cannot_be_written_is_an_error_and_leaves_nothing() {
    let dir = temp_dir("unwritable");
    // A path below a regular file cannot be created, whatever the user's permissions.
    let blocker = dir.join("a-file");
    std::fs::write(&blocker, "x").unwrap();
    let (ok, stderr) = run_ked("unwritable-run", THESIS, Some(&blocker.join("out")));
    assert!(!ok, "accepted an output directory below a file");
    assert!(stderr.contains("a-file"), "the error does not name the path: {stderr}");
    assert_eq!(std::fs::read(&blocker).unwrap(), b"x", "the file in the way was touched");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Load, build and check a scene; an error must name the file.
fn load_and_check(text: &str) -> Result<(), String> {
    let scene = Scene::parse(text, "fuzz.toml").map_err(|e| e.to_string())?;
    // Only what a run does before integrating: the integration itself is not the loader's.
    let mut sys = System::new(&scene).map_err(|e| format!("fuzz.toml: {e}"))?;
    check_stiffness(&mut sys, 4).map_err(|e| format!("fuzz.toml: {e}"))?;
    Ok(())
}

#[test]
fn the_corpus_of_inputs_that_once_failed_is_refused() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/corpus");
    let mut n = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        let text = std::fs::read_to_string(&path).unwrap();
        // First line: `# expect: <text the error must contain>`.
        let expect = text
            .lines()
            .next()
            .and_then(|l| l.strip_prefix("# expect: "))
            .unwrap_or_else(|| panic!("{}: no expect line", path.display()));
        let err = load_and_check(&text).expect_err(&format!("{} was accepted", path.display()));
        assert!(err.contains(expect), "{}: {err:?} does not say {expect:?}", path.display());
        n += 1;
    }
    assert!(n >= 2, "the corpus is missing");
}

const HOSTILE: &[&str] = &[
    "nan",
    "inf",
    "-inf",
    "0",
    "-1",
    "1e308",
    "1e-308",
    "1e-200",
    "\"\"",
    "\"1e400 in\"",
    "\"-0 in\"",
    "\"7\"",
    "\"7 in in\"",
    "\"nan in\"",
    "\"inf psi\"",
    "\"0.0000000001 in\"",
    "\"1e9 in\"",
    "[]",
    "{}",
    "true",
    "\"rigid\"",
    "\"free\"",
    "\"compliant\"",
    "1e-9",
    "100000",
    "18446744073709551616",
    "-0",
    "\"1 rpm\"",
    "\"0 rpm\"",
    "\"1e12 rpm\"",
    "'",
    "\"\\u0000\"",
];

#[derive(Debug, Clone)]
enum Mutation {
    Delete(usize),
    Duplicate(usize),
    Value(usize, usize),
    Cut(usize),
    Insert(usize, u8),
}

fn mutate(text: &str, m: &Mutation) -> String {
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let n = lines.len();
    if n == 0 || text.is_empty() {
        return format!("{text}x");
    }
    match *m {
        Mutation::Delete(i) => {
            lines.remove(i % n);
        }
        Mutation::Duplicate(i) => {
            let l = lines[i % n].clone();
            lines.insert(i % n, l);
        }
        Mutation::Value(i, v) => {
            // Replace the value of the i-th `key = value` line.
            let keyed: Vec<usize> = (0..n).filter(|&j| !lines[j].starts_with('#') && lines[j].contains(" = ")).collect();
            if keyed.is_empty() {
                return lines.join("\n");
            }
            let j = keyed[i % keyed.len()];
            let key = lines[j].split(" = ").next().unwrap().to_string();
            lines[j] = format!("{key} = {}", HOSTILE[v % HOSTILE.len()]);
        }
        Mutation::Cut(at) => {
            let mut s = lines.join("\n");
            let mut at = at % s.len().max(1);
            while !s.is_char_boundary(at) {
                at -= 1;
            }
            s.truncate(at);
            return s;
        }
        Mutation::Insert(at, b) => {
            let mut bytes = lines.join("\n").into_bytes();
            let at = at % bytes.len();
            bytes.insert(at, b);
            return String::from_utf8_lossy(&bytes).to_string();
        }
    }
    lines.join("\n")
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        any::<usize>().prop_map(Mutation::Delete),
        any::<usize>().prop_map(Mutation::Duplicate),
        (any::<usize>(), any::<usize>()).prop_map(|(i, v)| Mutation::Value(i, v)),
        (any::<usize>(), any::<usize>()).prop_map(|(i, v)| Mutation::Value(i, v)),
        any::<usize>().prop_map(Mutation::Cut),
        (any::<usize>(), any::<u8>()).prop_map(|(i, b)| Mutation::Insert(i, b)),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, failure_persistence: None, ..ProptestConfig::default() })]
    #[test]
    fn the_scene_loader_does_not_panic(ms in proptest::collection::vec(mutation(), 1..4)) {
        let mut text = THESIS.to_string();
        for m in &ms {
            text = mutate(&text, m);
        }
        if let Err(e) = load_and_check(&text) {
            prop_assert!(e.contains("fuzz.toml"), "the error does not name the file: {e}");
            prop_assert!(!e.trim().is_empty());
        }
    }
}
