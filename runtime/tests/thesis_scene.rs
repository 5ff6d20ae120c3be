//! The main job end to end: the bundled thesis scenes through the real `ked` binary.

use std::path::{Path, PathBuf};
use std::process::Command;

fn ked() -> Command {
    Command::new(env!("CARGO_BIN_EXE_ked"))
}

fn scene(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes").join(name)
}

fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("ked-test-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn the_thesis_scene_reaches_a_steady_state_and_writes_every_output() {
    let dir = temp_dir("main");
    let out = dir.join("out");
    let run = ked()
        .arg("run")
        .arg(scene("hossne-fourbar.toml"))
        .arg("--out")
        .arg(&out)
        .arg("--quiet")
        .output()
        .unwrap();
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    for f in [
        "strains.csv",
        "joints.csv",
        "dofs.csv",
        "crank.csv",
        "lengths.csv",
        "forces.csv",
        "summary.json",
        "report.md",
        "strain-coupler.svg",
        "strain-output.svg",
        "strain-input.svg",
        "strain_field.csv",
        "mechanism.svg",
    ] {
        assert!(out.join(f).metadata().map(|m| m.len() > 0).unwrap_or(false), "{f} missing or empty");
    }
    let strains = std::fs::read_to_string(out.join("strains.csv")).unwrap();
    let mut lines = strains.lines();
    assert_eq!(lines.next(), Some("crank_deg,link,bending_ustrain,axial_ustrain"));
    let rows: Vec<Vec<String>> = lines.map(|l| l.split(',').map(String::from).collect()).collect();
    // Every 0.16° of one revolution, three links.
    assert_eq!(rows.len(), 3 * 2250);
    let mut angles: Vec<f64> = rows.iter().map(|r| r[0].parse().unwrap()).collect();
    angles.dedup();
    assert!(
        angles.windows(2).all(|w| w[1] - w[0] <= 8.0 && w[1] > w[0]),
        "samples at most 8° apart, increasing"
    );
    assert!(rows
        .iter()
        .all(|r| r[2].parse::<f64>().unwrap().is_finite() && r[3].parse::<f64>().unwrap().is_finite()));
    let summary: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let revs = summary["revolutions_to_steady_state"].as_u64().unwrap();
    assert!((2..200).contains(&revs), "{revs}");
    assert!(summary["steady_change"].as_f64().unwrap() < summary["steady_tolerance"].as_f64().unwrap());
    // The coupler and output links bend; the scene declares the input link rigid.
    let peaks = &summary["peak_strains"];
    for link in ["coupler", "output"] {
        assert!(peaks[link]["bending_ustrain_max"].as_f64().unwrap() > 10.0, "{link}");
        assert!(peaks[link]["bending_ustrain_min"].as_f64().unwrap() < -10.0, "{link}");
    }
    assert_eq!(peaks["input"]["bending_ustrain_max"].as_f64().unwrap(), 0.0);
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(report.contains("Table I") && report.contains("Table II"));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_thesis_own_model_is_refused_for_its_zero_stiffness_mode_and_nothing_is_written() {
    let dir = temp_dir("thesis");
    let out = dir.join("out");
    let run = ked()
        .arg("run")
        .arg(scene("hossne-fourbar-thesis.toml"))
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(!run.status.success());
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(err.contains("mode") && err.contains("free drive"), "{err}");
    assert!(!out.exists(), "a failed run leaves no output directory");
    let leftovers: Vec<_> = std::fs::read_dir(&dir).unwrap().collect();
    assert!(leftovers.is_empty(), "no partial directory either: {leftovers:?}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_failed_run_leaves_an_existing_output_directory_as_it_was() {
    let dir = temp_dir("keep");
    let out = dir.join("out");
    std::fs::create_dir(&out).unwrap();
    std::fs::write(out.join("old.txt"), "previous results").unwrap();
    let run = ked()
        .arg("run")
        .arg(scene("hossne-fourbar-thesis.toml"))
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(!run.status.success());
    assert_eq!(std::fs::read_to_string(out.join("old.txt")).unwrap(), "previous results");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn every_bundled_scene_parses() {
    for entry in std::fs::read_dir(Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            ked_runtime::scene::Scene::load(&path).unwrap_or_else(|e| panic!("{e}"));
        }
    }
}
