//! `ked transient` on Kane's spin-up beam: with geometric stiffening it writes a finite,
//! bounded history; without it the run is refused before integrating and nothing is written.

use std::process::Command;

fn ked(args: &[&str]) -> (bool, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_ked")).args(args).output().unwrap();
    (o.status.success(), String::from_utf8_lossy(&o.stderr).to_string())
}

fn scene(rel: &str) -> String {
    format!("{}/{rel}", env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn the_spin_up_beam_stays_bounded_with_geometric_stiffening() {
    let dir = std::env::temp_dir().join(format!("ked-transient-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("out");
    let (ok, stderr) = ked(&[
        "transient",
        &scene("scenes/kane-spin-up.toml"),
        "--duration",
        "30",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(ok, "{stderr}");
    let csv = std::fs::read_to_string(out.join("transient.csv")).unwrap();
    let rows: Vec<Vec<f64>> = csv.lines().skip(1).map(|l| l.split(',').map(|v| v.parse().unwrap()).collect()).collect();
    assert!(rows.len() > 1000 && rows.iter().flatten().all(|v| v.is_finite()));
    // It ends at the whole number of steps nearest 30 s: 3.6° at 6 rad/s is 0.0105 s a step.
    let dt = 3.6f64.to_radians() / 6.0;
    assert!(
        (rows.last().unwrap()[0] - 30.0).abs() <= dt / 2.0,
        "the run ends at {} s",
        rows.last().unwrap()[0]
    );
    // Bounded: the tip swings far less than the beam's 10 m length, and less after the ramp
    // (15 s) than during it.
    let peak = |from: f64| rows.iter().filter(|r| r[0] >= from).map(|r| r[2].abs()).fold(0.0, f64::max);
    assert!(peak(0.0) < 1.0 && peak(15.5) < peak(0.0), "{} {}", peak(0.0), peak(15.5));
    assert!(std::fs::read_to_string(out.join("tip.svg")).unwrap().starts_with("<svg"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn without_geometric_stiffening_or_with_a_bad_duration_nothing_is_written() {
    let dir = std::env::temp_dir().join(format!("ked-transient-bad-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("out");
    let (ok, stderr) = ked(&[
        "transient",
        &scene("../tests/scenes/spin-up-beam.toml"),
        "--duration",
        "30",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!ok && stderr.contains("negative mode") && stderr.contains("geometric_stiffness"), "{stderr}");
    assert!(!out.exists());
    let (ok, stderr) = ked(&[
        "transient",
        &scene("scenes/kane-spin-up.toml"),
        "--duration",
        "-1",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!ok && stderr.contains("--duration"), "{stderr}");
    assert!(!out.exists());
}
