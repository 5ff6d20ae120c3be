//! Regression: every bundled scene in `runtime/scenes/` gives the results it gave before the
//! elastic model was built from the general topology (issue 12 item 4).
//!
//! The expected values are measured, not derived: the `ked` binary built from main at commit
//! 8b707f6ffc7d1a3bdbe007b7168f1111bd88633d, before any change of branch issue-12e, was run
//! on each bundled scene, and its outputs recorded here: the `summary.json` peaks and
//! revolutions of `ked run` with the default steady state (shooting) and with
//! `--steady-state integrate` (revolution after revolution: the count the steady-state
//! criterion decides); the tip deflection of `ked transient` for the spin-up beam (which
//! `ked run` refuses as diverged); `ked modes` and `ked forces`. The shorthand scenes now go
//! through `topology::shorthand::expand` and `Model::from_linkage`; the measured difference is
//! at most 2.4e-13 of a link's peak (`modes.csv` and `forces.csv` are byte for byte the same).
//! The test allows 0.01 % of each value (issue 12's bound) plus 1e-9 microstrain for the zeros
//! of rigid links, and the revolutions exactly. A scene added to `runtime/scenes/` must add its
//! baseline here (a test fails naming it). `ked forces` on the slider-crank and the spin-up
//! beam, refused at that commit, was measured later (see `FORCES`).

use std::path::{Path, PathBuf};
use std::process::Command;

fn scene(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes").join(name)
}

fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("ked-regression-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

struct Baseline {
    scene: &'static str,
    steady_state: &'static str,
    revolutions_to_steady_state: u64,
    /// Per link: bending max, bending min, axial max, axial min, microstrain.
    peaks: &'static [(&'static str, [f64; 4])],
}

/// Measured with the `ked` of main at 8b707f6ffc7d1a3bdbe007b7168f1111bd88633d (see the module doc).
const BASELINE: &[Baseline] = &[
    Baseline {
        scene: "hossne-fourbar-241rpm.toml",
        steady_state: "shooting",
        revolutions_to_steady_state: 2,
        peaks: &[
            ("coupler", [170.3569978969217, -255.75584545627143, 24.04690794733123, -25.1271169602359]),
            ("input", [0.0, 0.0, 0.0, 0.0]),
            ("output", [457.3391291845971, -225.84976030641118, 28.520853022012325, -18.079661143954716]),
        ],
    },
    Baseline {
        scene: "hossne-fourbar-95rpm.toml",
        steady_state: "shooting",
        revolutions_to_steady_state: 2,
        peaks: &[
            ("coupler", [28.05267590436257, -30.904620586966868, 3.5469152756458566, -3.8142869379028057]),
            ("input", [0.0, 0.0, 0.0, 0.0]),
            ("output", [48.073815816421806, -41.94383848155934, 4.328049536127868, -2.6266260887442123]),
        ],
    },
    Baseline {
        scene: "hossne-fourbar-condensed.toml",
        steady_state: "shooting",
        revolutions_to_steady_state: 2,
        peaks: &[
            ("coupler", [777.7410878993426, -1140.0981081663642, 0.0, 0.0]),
            ("input", [0.0, 0.0, 0.0, 0.0]),
            ("output", [2109.9138055050576, -872.4000069650428, 0.0, 0.0]),
        ],
    },
    Baseline {
        scene: "hossne-fourbar-flexible-crank.toml",
        steady_state: "shooting",
        revolutions_to_steady_state: 2,
        peaks: &[
            ("coupler", [3610.6143583604044, -3147.589847398203, 277.13552904284205, -420.85703646727035]),
            ("input", [6589.628571955375, -5909.8815737311625, 335.7742506176012, -239.54954838127912]),
            ("output", [7239.805451030054, -7740.915739027197, 64.08791248006514, -249.0337714769823]),
        ],
    },
    Baseline {
        scene: "hossne-fourbar.toml",
        steady_state: "shooting",
        revolutions_to_steady_state: 2,
        peaks: &[
            ("coupler", [791.0039733452693, -1154.1258325532167, 58.704155937376164, -68.836795502216]),
            ("input", [0.0, 0.0, 0.0, 0.0]),
            ("output", [2107.55803270149, -869.2433789301848, 75.60615008883656, -49.74939723462803]),
        ],
    },
    Baseline {
        scene: "hossne-fourbar-241rpm.toml",
        steady_state: "integrate",
        revolutions_to_steady_state: 5,
        peaks: &[
            ("coupler", [170.35751244460943, -255.75585094067526, 24.0469592144175, -25.12712731387571]),
            ("input", [0.0, 0.0, 0.0, 0.0]),
            ("output", [457.34119355021517, -225.85022086594321, 28.52086194883927, -18.079704096753396]),
        ],
    },
    Baseline {
        scene: "hossne-fourbar-95rpm.toml",
        steady_state: "integrate",
        revolutions_to_steady_state: 3,
        peaks: &[
            ("coupler", [28.052674820671115, -30.904620586513936, 3.5469152093232656, -3.814286936806995]),
            ("input", [0.0, 0.0, 0.0, 0.0]),
            ("output", [48.07379825100294, -41.94383848749128, 4.328049534719342, -2.626625798237458]),
        ],
    },
    Baseline {
        scene: "hossne-fourbar-condensed.toml",
        steady_state: "integrate",
        revolutions_to_steady_state: 6,
        peaks: &[
            ("coupler", [777.7524543281514, -1140.108306320619, 0.0, 0.0]),
            ("input", [0.0, 0.0, 0.0, 0.0]),
            ("output", [2109.992863926095, -872.4306453676816, 0.0, 0.0]),
        ],
    },
    Baseline {
        scene: "hossne-fourbar-flexible-crank.toml",
        steady_state: "integrate",
        revolutions_to_steady_state: 7,
        peaks: &[
            ("coupler", [3610.889695321135, -3147.5725286520324, 277.14237257978056, -420.8655421058527]),
            ("input", [6589.880881395102, -5910.082080609891, 335.77949608756063, -239.55714983160138]),
            ("output", [7239.634473134145, -7740.81089523078, 64.09080301084867, -249.0435214774849]),
        ],
    },
    Baseline {
        scene: "hossne-fourbar.toml",
        steady_state: "integrate",
        revolutions_to_steady_state: 6,
        peaks: &[
            ("coupler", [790.9986440025615, -1154.1329725094433, 58.704720367151914, -68.83681500549422]),
            ("input", [0.0, 0.0, 0.0, 0.0]),
            ("output", [2107.6574071464634, -869.2954893246033, 75.60601587703624, -49.749971815184274]),
        ],
    },
    Baseline {
        scene: "slider-crank.toml",
        steady_state: "integrate",
        revolutions_to_steady_state: 5,
        peaks: &[
            ("coupler", [111.5781248920281, -111.57153402715662, 5.586530023284436, -4.534749576933494]),
            ("input", [0.0, 0.0, 0.0, 0.0]),
        ],
    },
    Baseline {
        scene: "slider-crank.toml",
        steady_state: "shooting",
        revolutions_to_steady_state: 2,
        peaks: &[
            ("coupler", [111.57666027815472, -111.57627770236653, 5.586528682532691, -4.534716377987247]),
            ("input", [0.0, 0.0, 0.0, 0.0]),
        ],
    },
];

/// 0.01 % of the value, and 1e-9 microstrain for exact zeros.
fn close(got: f64, want: f64) -> bool {
    (got - want).abs() <= 1e-4 * want.abs() + 1e-9
}

#[test]
fn every_bundled_scene_that_runs_gives_its_baseline_peaks_and_revolutions() {
    let mut failures = Vec::new();
    for b in BASELINE {
        let out = temp_dir(&format!("{}-{}", b.scene.trim_end_matches(".toml"), b.steady_state));
        let o = Command::new(env!("CARGO_BIN_EXE_ked"))
            .args(["run", "--quiet", "--steady-state", b.steady_state, "--out"])
            .arg(&out)
            .arg(scene(b.scene))
            .output()
            .unwrap();
        assert!(o.status.success(), "{} ({}): {}", b.scene, b.steady_state, String::from_utf8_lossy(&o.stderr));
        let summary: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
        let revs = summary["revolutions_to_steady_state"].as_u64().unwrap();
        if revs != b.revolutions_to_steady_state {
            failures.push(format!(
                "{} ({}): {revs} revolutions to steady state, baseline {}",
                b.scene, b.steady_state, b.revolutions_to_steady_state
            ));
        }
        let peaks = summary["peak_strains"].as_object().unwrap();
        assert_eq!(peaks.len(), b.peaks.len(), "{}: links {:?}", b.scene, peaks.keys().collect::<Vec<_>>());
        for (link, want) in b.peaks {
            let p = &peaks[*link];
            let keys = ["bending_ustrain_max", "bending_ustrain_min", "axial_ustrain_max", "axial_ustrain_min"];
            for (k, w) in keys.iter().zip(want) {
                let g = p[*k].as_f64().unwrap();
                if !close(g, *w) {
                    failures.push(format!("{} ({}): {link} {k} = {g}, baseline {w}", b.scene, b.steady_state));
                }
            }
        }
        let _ = std::fs::remove_dir_all(&out);
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// `ked run` on the bundled scenes that do not reach a steady state: scene, exit code, message.
const REFUSED_RUNS: &[(&str, i32, &str)] = &[
    (
        "hossne-fourbar-thesis.toml",
        3,
        "negative mode at crank angle 0.0 deg (eigenvalue -1.738e-2, largest 2.628e0)",
    ),
    (
        "kane-spin-up.toml",
        5,
        "diverged at crank angle 114.49 deg (t = 36.107372 s): an elastic deflection reaches 1.003 times",
    ),
];

/// The bundled scenes that do not run to a steady state fail as they did: the thesis' own
/// model (free drive) for its negative stiffness mode, the undamped spin-up beam by diverging
/// at the same crank angle (it is meant for `ked transient`).
#[test]
fn the_bundled_scenes_that_are_refused_are_refused_as_before() {
    for &(name, code, message) in REFUSED_RUNS {
        let out = temp_dir(name);
        let o = Command::new(env!("CARGO_BIN_EXE_ked"))
            .args(["run", "--quiet", "--out"])
            .arg(&out)
            .arg(scene(name))
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(code), "{name}: {err}");
        assert!(err.contains(message), "{name}: {err}");
        assert!(!out.exists(), "{name}: a refused run wrote {}", out.display());
    }
}

/// The spin-up beam through `ked transient --duration 30`: the largest |tip deflection| and
/// the last one, and the number of rows, as measured at the baseline commit.
#[test]
fn the_spin_up_beam_transient_gives_its_baseline_tip_deflection() {
    let out = temp_dir("kane-transient");
    let o = Command::new(env!("CARGO_BIN_EXE_ked"))
        .args(["transient", "--duration", "30", "--out"])
        .arg(&out)
        .arg(scene("kane-spin-up.toml"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(out.join("transient.csv")).unwrap();
    let tips: Vec<f64> = text.lines().skip(1).map(|l| l.rsplit(',').next().unwrap().parse().unwrap()).collect();
    let peak = tips.iter().fold(0.0f64, |m, t| m.max(t.abs()));
    assert_eq!(tips.len(), 2866);
    assert!(close(peak, 0.5744339840406345), "peak tip deflection {peak} m");
    assert!(
        close(*tips.last().unwrap(), 0.0037160627482624347),
        "last tip deflection {} m",
        tips.last().unwrap()
    );
    let _ = std::fs::remove_dir_all(&out);
}

/// `ked modes` on every bundled scene, as measured at the baseline commit: the rows of
/// `modes.csv` and the range over the turn of the first frequency (Hz) of the elastic and the
/// dynamic variant. Frequencies to 0.01 % plus 1e-3 Hz: the thesis scene's free drive has a
/// zero mode whose computed frequency is round-off (7e-5 Hz).
const MODES: &[(&str, usize, [f64; 2], [f64; 2])] = &[
    (
        "hossne-fourbar-241rpm.toml",
        2160,
        [79.00505410217423, 79.12720101067933],
        [71.00047745676744, 90.16752513936079],
    ),
    (
        "hossne-fourbar-95rpm.toml",
        2160,
        [79.00505410217423, 79.12720101067933],
        [77.85966566858905, 80.84970494938023],
    ),
    (
        "hossne-fourbar-condensed.toml",
        1440,
        [79.1331151939021, 79.1331151939021],
        [57.9313092846596, 97.23557230885643],
    ),
    (
        "hossne-fourbar-flexible-crank.toml",
        2160,
        [9.167540765139476, 33.48573517143502],
        [10.8781801756564, 40.81820542981483],
    ),
    (
        "hossne-fourbar-thesis.toml",
        2160,
        [-12019.713460563047, 7.341094819046236e-05],
        [-9.010062876521602, -2.288900452054721],
    ),
    (
        "hossne-fourbar.toml",
        2160,
        [79.00505410217423, 79.12720101067933],
        [57.90126532262609, 96.9429700942283],
    ),
    (
        "kane-spin-up.toml",
        2160,
        [0.6044275881653173, 0.6044275881924105],
        [0.7181940800158547, 0.718194080036643],
    ),
    (
        "slider-crank.toml",
        2160,
        [113.85631847839723, 113.8704123450043],
        [113.78723041204377, 113.85631847839723],
    ),
];

/// `ked forces` on every bundled scene: rows and the peak |input torque|, N·m. The four-bar
/// scenes (the rigid elements of `rigid_fe`) as measured at the baseline commit. The slider-crank
/// and the spin-up beam were refused there (exit 3); they now go through the generic inverse
/// dynamics of their expanded linkage (`linkage_outputs::write_forces`), and their rows were
/// measured with that code at branch issue-12f (`ked forces --out DIR SCENE`, default 1° steps;
/// the spin-up beam over its 15 s ramp in whole steps and then a turn: 5157 + 360 steps). They
/// are not a regression against an older ked but against the independent checks of
/// `linkage_outputs`' tests (the closed-form slider-crank loads, the driven link's analytic
/// reactions, to 1e-12): the spin-up beam's peak is I_O·max θ̈ = (μL³/3)(2Ω/T_s) = 320 N·m at
/// mid-ramp, sampled 1.1e-5 N·m below it on the grid. For those two the test also checks the
/// power balance in the file (drive power against d(K+V)/dt, written to 10 digits: 1e-8).
const FORCES: &[(&str, usize, f64)] = &[
    ("hossne-fourbar-241rpm.toml", 360, 21.704806527363928),
    ("hossne-fourbar-95rpm.toml", 360, 3.3726326838287806),
    ("hossne-fourbar-condensed.toml", 360, 51.992355974339596),
    ("hossne-fourbar-flexible-crank.toml", 360, 51.992355974339596),
    ("hossne-fourbar-thesis.toml", 360, 51.992355974339596),
    ("hossne-fourbar.toml", 360, 51.992355974339596),
    ("kane-spin-up.toml", 5518, 319.9999886),
    ("slider-crank.toml", 361, 4.043973705),
];

/// The bundled scenes of `runtime/scenes/` (the examples of `runtime/scenes/linkages/` have
/// their own tests in `linkage_runs.rs`).
fn bundled_scenes() -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes"))
        .unwrap()
        .filter_map(|e| e.unwrap().file_name().into_string().ok())
        .filter(|n| n.ends_with(".toml"))
        .collect();
    names.sort();
    names
}

/// A scene added to `runtime/scenes/` must bring its baseline: `ked run` (with both steady
/// states, or named among the refused runs), `ked modes` and `ked forces`.
#[test]
fn every_bundled_scene_has_a_baseline() {
    let mut missing = Vec::new();
    for name in bundled_scenes() {
        let run = |steady: &str| BASELINE.iter().any(|b| b.scene == name && b.steady_state == steady);
        let refused = REFUSED_RUNS.iter().any(|(n, _, _)| *n == name);
        let runs = refused || (run("shooting") && run("integrate"));
        if !runs {
            missing.push(format!("{name}: no ked run baseline (shooting and integrate) and not among the refused runs"));
        }
        if !MODES.iter().any(|(n, ..)| *n == name) {
            missing.push(format!("{name}: no ked modes baseline"));
        }
        if !FORCES.iter().any(|(n, ..)| *n == name) {
            missing.push(format!("{name}: no ked forces baseline"));
        }
    }
    assert!(missing.is_empty(), "bundled scenes without a baseline:\n{}", missing.join("\n"));
}

fn csv_rows(path: &Path) -> Vec<Vec<(String, String)>> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    lines.map(|l| header.iter().cloned().zip(l.split(',').map(String::from)).collect()).collect()
}

fn field(row: &[(String, String)], name: &str) -> String {
    row.iter().find(|(k, _)| k == name).unwrap_or_else(|| panic!("no column {name}")).1.clone()
}

#[test]
fn ked_modes_and_ked_forces_give_their_baselines_on_every_bundled_scene() {
    let mut failures = Vec::new();
    for (name, rows, elastic, dynamic) in MODES {
        let out = temp_dir(&format!("modes-{name}"));
        let o = Command::new(env!("CARGO_BIN_EXE_ked"))
            .args(["modes", "--out"])
            .arg(&out)
            .arg(scene(name))
            .output()
            .unwrap();
        assert!(o.status.success(), "{name}: {}", String::from_utf8_lossy(&o.stderr));
        let table = csv_rows(&out.join("modes.csv"));
        if table.len() != *rows {
            failures.push(format!("{name}: {} rows of modes.csv, baseline {rows}", table.len()));
        }
        for (variant, want) in [("elastic", elastic), ("dynamic", dynamic)] {
            let f: Vec<f64> = table
                .iter()
                .filter(|r| field(r, "variant") == variant && field(r, "mode") == "1")
                .map(|r| field(r, "frequency_hz").parse().unwrap())
                .collect();
            let got = [
                f.iter().cloned().fold(f64::INFINITY, f64::min),
                f.iter().cloned().fold(f64::NEG_INFINITY, f64::max),
            ];
            for (g, w) in got.iter().zip(want.iter()) {
                if (g - w).abs() > 1e-4 * w.abs() + 1e-3 {
                    failures.push(format!("{name}: {variant} first frequency {g} Hz, baseline {w} Hz"));
                }
            }
        }
        let _ = std::fs::remove_dir_all(&out);
    }
    for (name, rows, torque) in FORCES {
        let out = temp_dir(&format!("forces-{name}"));
        let o = Command::new(env!("CARGO_BIN_EXE_ked"))
            .args(["forces", "--out"])
            .arg(&out)
            .arg(scene(name))
            .output()
            .unwrap();
        assert!(o.status.success(), "{name}: {}", String::from_utf8_lossy(&o.stderr));
        let table = csv_rows(&out.join("forces.csv"));
        // The four-bar's column is `torque_N_m`, the generic one names the drive (`drive_torque_N_m`).
        let torque_of = |r: &[(String, String)]| {
            r.iter()
                .find(|(k, _)| k.ends_with("torque_N_m"))
                .unwrap_or_else(|| panic!("{name}: no torque column"))
                .1
                .parse::<f64>()
                .unwrap()
        };
        let peak = table.iter().map(|r| torque_of(r).abs()).fold(0.0, f64::max);
        if table.len() != *rows || !close(peak, *torque) {
            failures.push(format!(
                "{name}: forces {} rows, peak torque {peak} N m; baseline {rows}, {torque}",
                table.len()
            ));
        }
        if table[0].iter().any(|(k, _)| k == "drive_power_W") {
            let num = |r: &[(String, String)], k: &str| field(r, k).parse::<f64>().unwrap();
            let scale = table.iter().map(|r| num(r, "drive_power_W").abs()).fold(0.0, f64::max);
            let worst = table
                .iter()
                .map(|r| (num(r, "drive_power_W") - num(r, "energy_rate_W")).abs())
                .fold(0.0, f64::max);
            // NaN fails too: the comparison is false.
            if worst.is_nan() || worst > 1e-8 * scale {
                failures.push(format!("{name}: power balance {worst} W of {scale} W"));
            }
        }
        let _ = std::fs::remove_dir_all(&out);
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
