//! `ked kinematics`: one turn of any linkage, rigid — joint positions, joint reactions, drive
//! torques and axial forces as CSV, written atomically ([`crate::outputs::AtomicDir`]).
//!
//! A scene in the general format ([`crate::topology::scene`]) or a shorthand scene
//! (`[mechanism] type = "fourbar"` etc., expanded by [`crate::topology::shorthand`]) is read;
//! before anything is written the whole turn is solved, the Jacobian's smallest singular value
//! is scanned, and a dead centre, change point or lock-up is an error naming the drive angle
//! and the joints of the failing loop.

use std::fmt::Write as _;
use std::path::Path;

use crate::error::Error;
use crate::linkage_dynamics::{body_masses, drive_power, loads, Loads};
use crate::linkage_kinematics::{Configuration, SingularityScan, Solver};
use crate::output_dir::AtomicDir;
use crate::topology::{shorthand, Linkage};

/// What a `ked kinematics` run found.
#[derive(Clone, Debug, PartialEq)]
pub struct KinematicsSummary {
    pub steps: usize,
    /// The largest loop-closure residual over the turn, m.
    pub closure: f64,
    pub scan: SingularityScan,
    /// The largest |drive torque| of each drive, N·m.
    pub peak_torque: Vec<(String, f64)>,
    /// The largest |drive power − d(K+V)/dt| over the turn, by fourth-order central differences
    /// of the energies between samples, relative to the largest |drive power| (a check of the
    /// reactions, as good as the differences' O(h⁴) truncation).
    pub power_balance: f64,
}

/// Reads a linkage from either scene format.
pub fn load_linkage(path: &Path) -> Result<Linkage, Error> {
    let file = path.display().to_string();
    // The scene loader's bounds (a regular file, at most its size limit) apply here too.
    let text = crate::scene::read_text(path)?;
    let shorthand_scene = text.parse::<toml::Table>().map(|t| t.contains_key("mechanism")).unwrap_or(false);
    if shorthand_scene {
        let scene = crate::scene::Scene::parse(&text, &file)?;
        shorthand::expand(&scene).map_err(|e| Error::Input(format!("{file}: {e}")))
    } else {
        crate::topology::scene::parse(&text, &file).map_err(|e| Error::Input(e.to_string()))
    }
}

/// Solves one turn in `steps` steps and writes `motion.csv`, `loads.csv` and `axial.csv` into
/// `out` (replaced as a whole, only if everything succeeded).
pub fn write_kinematics(path: &Path, out: &Path, steps: usize) -> Result<KinematicsSummary, Error> {
    let file = path.display().to_string();
    // Eight steps at least, for the power balance's five-point differences.
    if !(8..=1_000_000).contains(&steps) {
        return Err(Error::Input(format!("--steps {steps}: must be 8 to 1000000")));
    }
    let linkage = load_linkage(path)?;
    let solver = Solver::new(&linkage);
    let turn = solver.turn(steps).map_err(|e| Error::Model(format!("{file}: {e}")))?;
    let scan = solver.scan(&turn);
    let masses = body_masses(&linkage);
    let all: Vec<Loads> = turn
        .iter()
        .map(|c| loads(&solver, &masses, c))
        .collect::<Result<_, _>>()
        .map_err(|e| Error::Model(format!("{file}: {e}")))?;
    let closure = turn.iter().map(|c| solver.closure(c)).fold(0.0, f64::max);

    let mut motion = String::from("t_s");
    for d in &linkage.drives {
        write!(motion, ",{}_deg", d.name).expect("string");
    }
    for j in &linkage.joints {
        write!(motion, ",{0}_x_m,{0}_y_m", j.name).expect("string");
    }
    for l in &linkage.links {
        write!(motion, ",{}_angle_deg", l.name).expect("string");
    }
    motion.push('\n');
    let mut forces = String::from("t_s");
    for j in &linkage.joints {
        write!(forces, ",{0}_Fx_N,{0}_Fy_N", j.name).expect("string");
        if matches!(j.kind, crate::topology::JointKind::Prismatic { .. } | crate::topology::JointKind::Weld { .. }) {
            write!(forces, ",{}_M_N_m", j.name).expect("string");
        }
    }
    for d in &linkage.drives {
        write!(forces, ",{}_torque_N_m", d.name).expect("string");
    }
    forces.push('\n');
    let beams: Vec<usize> = (0..linkage.links.len()).filter(|&k| linkage.links[k].beam().is_some()).collect();
    let mut axial = String::from("t_s");
    for &k in &beams {
        write!(axial, ",{0}_start_N,{0}_middle_N,{0}_end_N", linkage.links[k].name).expect("string");
    }
    axial.push('\n');

    let mut peak = vec![0.0f64; linkage.drives.len()];
    for (c, l) in turn.iter().zip(&all) {
        write!(motion, "{:.9e}", c.t).expect("string");
        forces.push_str(&format!("{:.9e}", c.t));
        axial.push_str(&format!("{:.9e}", c.t));
        for d in &linkage.drives {
            let a = d.law.at(c.t).map_or(f64::NAN, |a| a[0]);
            write!(motion, ",{:.9}", a.to_degrees()).expect("string");
        }
        for p in solver.joint_positions(c) {
            write!(motion, ",{:.9e},{:.9e}", p[0], p[1]).expect("string");
        }
        for k in 0..linkage.links.len() {
            write!(motion, ",{:.9}", c.q[3 * k + 2].to_degrees()).expect("string");
        }
        for (j, r) in linkage.joints.iter().zip(&l.reactions) {
            write!(forces, ",{:.9e},{:.9e}", r.force[0], r.force[1]).expect("string");
            if matches!(j.kind, crate::topology::JointKind::Prismatic { .. } | crate::topology::JointKind::Weld { .. }) {
                write!(forces, ",{:.9e}", r.moment).expect("string");
            }
        }
        for (t, p) in l.drive_torques.iter().zip(peak.iter_mut()) {
            write!(forces, ",{t:.9e}").expect("string");
            *p = p.max(t.abs());
        }
        for &k in &beams {
            let profile = l.axial[k].as_ref().expect("a beam has an axial force");
            let length = linkage.links[k].beam().expect("a beam").0;
            // Just inside the end: the end-node load is beyond the section there.
            let end = length * (1.0 - 1e-12);
            write!(axial, ",{:.9e},{:.9e},{:.9e}", profile.at(0.0), profile.at(0.5 * length), profile.at(end)).expect("string");
        }
        motion.push('\n');
        forces.push('\n');
        axial.push('\n');
    }
    let power_balance = power_balance(&linkage, &masses, &turn, &all);
    for text in [&motion, &forces, &axial] {
        // The data lines only: a name in the header may contain "inf".
        if text.lines().skip(1).any(|l| l.contains("NaN") || l.contains("inf")) {
            return Err(Error::Model(format!("{file}: a result is not finite; nothing written")));
        }
    }
    let dir = AtomicDir::new(out)?;
    dir.write("motion.csv", motion.as_bytes())?;
    dir.write("loads.csv", forces.as_bytes())?;
    dir.write("axial.csv", axial.as_bytes())?;
    dir.commit()?;
    Ok(KinematicsSummary {
        steps,
        closure,
        scan,
        peak_torque: linkage.drives.iter().map(|d| d.name.clone()).zip(peak).collect(),
        power_balance,
    })
}

/// What `ked forces` found on a general linkage scene.
#[derive(Clone, Debug, PartialEq)]
pub struct ForcesSummary {
    /// Configurations written (one period of the run in equal steps, both ends).
    pub rows: usize,
    /// The largest |drive torque| of each drive, N·m.
    pub peak_torque: Vec<(String, f64)>,
    /// As [`KinematicsSummary::power_balance`].
    pub power_balance: f64,
    /// The largest |reaction force| of each joint, N.
    pub peak_reaction: Vec<(String, f64)>,
}

/// `ked forces` on a general linkage scene ([`crate::scene::Scene::is_linkage`]): the rigid-body
/// joint reactions and drive torques of [`crate::linkage_dynamics`] over one period of the
/// run (the common period of the drives, [`crate::scene::Scene::parse_linkage`]) at crank steps
/// of `step_deg`, written as `forces.csv` into `out` (replaced as a whole, only if everything
/// succeeded): time, crank angle, every joint's force on its second body (and a slider's moment),
/// every drive's torque, the drive power Σ T θ̇ and d(K + V)/dt (differences of the energies
/// of configurations solved near each row), whose largest difference relative to the largest
/// drive power is the power balance. The masses are the whole rigid-body masses (beams,
/// blocks, point masses).
pub fn write_forces(scene: &crate::scene::Scene, out: &Path, step_deg: f64) -> Result<ForcesSummary, Error> {
    let crate::scene::MechanismSpec::Linkage { file, .. } = &scene.mechanism else {
        return Err(Error::Input("linkage_outputs::write_forces takes a general linkage scene".into()));
    };
    let steps = (360.0 / step_deg).round() as usize;
    if !(8..=1_000_000).contains(&steps) || ((360.0 / step_deg) - steps as f64).abs() > 1e-9 * steps as f64 {
        return Err(Error::Input(format!("--step-deg {step_deg}: must divide 360 into 8 to 1000000 steps")));
    }
    let linkage = shorthand::expand(scene).map_err(|e| Error::Input(format!("{file}: {e}")))?;
    let solver = Solver::new(&linkage);
    let (speed, start) = (scene.drive.speed.0, scene.drive.start_angle.0);
    let period = std::f64::consts::TAU / speed.abs();
    let model = |e: String| Error::Model(format!("{file}: {e}"));
    let mut turn = vec![solver.assemble(0.0).map_err(|e| model(e.to_string()))?];
    for i in 1..=steps {
        let next = solver
            .advance(turn.last().expect("not empty"), period * i as f64 / steps as f64)
            .map_err(|e| model(e.to_string()))?;
        turn.push(next);
    }
    let masses = body_masses(&linkage);
    let all: Vec<Loads> = turn
        .iter()
        .map(|c| loads(&solver, &masses, c))
        .collect::<Result<_, _>>()
        .map_err(|e| model(e.to_string()))?;
    let energy = |c: &Configuration| {
        let (k, v) = crate::linkage_dynamics::energy(&linkage, &masses, c);
        k + v
    };
    // d(K + V)/dt at each row by fourth-order central differences over configurations solved
    // a thousandth of a degree-step away (h = T/(1000 · steps)): truncation about
    // (2π h/T)⁴/30 of the power, far below the round-off of the energies, ε E/h ≈ 1e-12 of it.
    let dh = period / (1000.0 * steps as f64);
    let rate: Vec<f64> = turn
        .iter()
        .map(|c| {
            let at = |k: f64| solver.advance(c, c.t + k * dh).map(|n| energy(&n));
            Ok::<f64, crate::linkage_kinematics::LinkageKinematicsError>((at(-2.0)? - 8.0 * at(-1.0)? + 8.0 * at(1.0)? - at(2.0)?) / (12.0 * dh))
        })
        .collect::<Result<_, _>>()
        .map_err(|e| model(e.to_string()))?;
    let power: Vec<f64> = turn.iter().zip(&all).map(|(c, l)| drive_power(&linkage, l, c)).collect();
    let prismatic = |j: &crate::topology::Joint| matches!(j.kind, crate::topology::JointKind::Prismatic { .. });
    let mut csv = String::from("t_s,crank_deg");
    for j in &linkage.joints {
        write!(csv, ",{0}_Fx_N,{0}_Fy_N", j.name).expect("string");
        if prismatic(j) {
            write!(csv, ",{}_M_N_m", j.name).expect("string");
        }
    }
    for d in &linkage.drives {
        write!(csv, ",{}_torque_N_m", d.name).expect("string");
    }
    csv.push_str(",drive_power_W,energy_rate_W\n");
    let mut peak = vec![0.0f64; linkage.drives.len()];
    let mut peak_reaction = vec![0.0f64; linkage.joints.len()];
    let mut worst: f64 = 0.0;
    for (i, (c, l)) in turn.iter().zip(&all).enumerate() {
        let rate = rate[i];
        worst = worst.max((power[i] - rate).abs());
        write!(csv, "{:.9e},{:.6}", c.t, (start + speed * c.t).to_degrees()).expect("string");
        for ((j, r), p) in linkage.joints.iter().zip(&l.reactions).zip(peak_reaction.iter_mut()) {
            write!(csv, ",{:.9e},{:.9e}", r.force[0], r.force[1]).expect("string");
            if prismatic(j) {
                write!(csv, ",{:.9e}", r.moment).expect("string");
            }
            *p = p.max(r.force[0].hypot(r.force[1]));
        }
        for (t, p) in l.drive_torques.iter().zip(peak.iter_mut()) {
            write!(csv, ",{t:.9e}").expect("string");
            *p = p.max(t.abs());
        }
        writeln!(csv, ",{:.9e},{:.9e}", power[i], rate).expect("string");
    }
    let scale = power.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let power_balance = if scale > 0.0 { worst / scale } else { worst };
    if csv.lines().skip(1).any(|l| l.contains("NaN") || l.contains("inf")) {
        return Err(model("a result is not finite; nothing written".into()));
    }
    let dir = AtomicDir::new(out)?;
    dir.write("forces.csv", csv.as_bytes())?;
    dir.commit()?;
    Ok(ForcesSummary {
        rows: turn.len(),
        peak_torque: linkage.drives.iter().map(|d| d.name.clone()).zip(peak).collect(),
        power_balance,
        peak_reaction: linkage.joints.iter().map(|j| j.name.clone()).zip(peak_reaction).collect(),
    })
}

/// max |P_drive − d(K+V)/dt| / max |P_drive| over the interior samples.
fn power_balance(linkage: &Linkage, masses: &[crate::linkage_dynamics::BodyMass], turn: &[Configuration], all: &[Loads]) -> f64 {
    let e: Vec<f64> = turn
        .iter()
        .map(|c| {
            let (k, v) = crate::linkage_dynamics::energy(linkage, masses, c);
            k + v
        })
        .collect();
    let p: Vec<f64> = turn.iter().zip(all).map(|(c, l)| drive_power(linkage, l, c)).collect();
    let scale = p.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let mut worst: f64 = 0.0;
    // Fourth-order central differences on the equal steps of the turn: truncation about
    // (Ωh)⁴/30 of the power, 3e-9 at 1° steps.
    for i in 2..turn.len().saturating_sub(2) {
        let h = turn[i + 1].t - turn[i].t;
        let rate = (e[i - 2] - 8.0 * e[i - 1] + 8.0 * e[i + 1] - e[i + 2]) / (12.0 * h);
        worst = worst.max((p[i] - rate).abs());
    }
    if scale > 0.0 {
        worst / scale
    } else {
        worst
    }
}
