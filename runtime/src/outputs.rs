//! Outputs of a run: CSV tables, SVG plots, `summary.json` and `report.md`, written into a
//! temporary directory that replaces the target only when everything is written.

use std::fmt::Write as _;
use std::path::Path;

use crate::simulate::{RunResult, System};

/// The output directory: see [`crate::output_dir`] (manifest, refusal of foreign directories).
pub use crate::output_dir::AtomicDir;

/// Peak positive and negative value of a series.
pub fn peaks(values: impl Iterator<Item = f64>) -> (f64, f64) {
    values.fold((0.0f64, 0.0f64), |(hi, lo), v| (hi.max(v), lo.min(v)))
}

/// `strains.csv`: long format, every sample of the steady revolution, microstrain.
pub fn strains_csv(sys: &System, result: &RunResult) -> String {
    let mut out = String::from("crank_deg,link,bending_ustrain,axial_ustrain\n");
    for s in sorted(result) {
        for (link, (b, a)) in sys.model.links.iter().zip(&s.strains) {
            let _ = writeln!(out, "{},{},{},{}", round(s.crank_deg, 6), link.name, b * 1e6, a * 1e6);
        }
    }
    out
}

/// `joints.csv`: rigid and deformed coordinates of the moving joints (Tables III–IV), m.
pub fn joints_csv(sys: &System, result: &RunResult) -> String {
    let mut out = String::from("crank_deg,joint,rigid_x_m,rigid_y_m,deformed_x_m,deformed_y_m\n");
    for s in sorted(result) {
        for ((name, _), (rigid, d)) in sys.model.joints.iter().zip(&s.joints) {
            let _ = writeln!(
                out,
                "{},{},{},{},{},{}",
                round(s.crank_deg, 6),
                name,
                rigid[0],
                rigid[1],
                rigid[0] + d[0],
                rigid[1] + d[1]
            );
        }
    }
    out
}

/// `dofs.csv`: every global DOF (Table V): translations in m, slopes in rad, w'' in 1/m.
pub fn dofs_csv(sys: &System, result: &RunResult) -> String {
    let mut out = format!("crank_deg,{}\n", sys.model.labels.join(","));
    for s in sorted(result) {
        let vals: Vec<String> = s.dofs.iter().map(|v| v.to_string()).collect();
        let _ = writeln!(out, "{},{}", round(s.crank_deg, 6), vals.join(","));
    }
    out
}

/// `crank.csv`: rigid and actual crank angle (Table VI): the actual angle adds the crank's
/// elastic root slope when the drive leaves it free.
pub fn crank_csv(sys: &System, result: &RunResult) -> String {
    let mut out = String::from("crank_deg_rigid,crank_deg_actual\n");
    for s in sorted(result) {
        let slope = sys.model.drive_dof.map_or(0.0, |d| s.dofs[d]);
        let _ = writeln!(out, "{},{}", round(s.crank_deg, 6), s.crank_deg + slope.to_degrees());
    }
    out
}

fn sorted(result: &RunResult) -> Vec<&crate::simulate::Sample> {
    let mut v: Vec<_> = result.samples.iter().collect();
    v.sort_by(|a, b| a.crank_deg.total_cmp(&b.crank_deg));
    v
}

fn round(v: f64, digits: i32) -> f64 {
    let f = 10f64.powi(digits);
    (v * f).round() / f
}

/// An SVG line plot of one series against crank angle.
pub fn svg_plot(title: &str, ylabel: &str, points: &[(f64, f64)]) -> String {
    let (w, h, ml, mr, mt, mb) = (720.0, 400.0, 70.0, 20.0, 40.0, 50.0);
    let (ylo, yhi) = points.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| (lo.min(p.1), hi.max(p.1)));
    let (ylo, yhi) = if ylo < yhi { (ylo, yhi) } else { (ylo - 1.0, yhi + 1.0) };
    let pad = 0.05 * (yhi - ylo);
    let (ylo, yhi) = (ylo - pad, yhi + pad);
    let px = |x: f64| ml + (w - ml - mr) * x / 360.0;
    let py = |y: f64| mt + (h - mt - mb) * (yhi - y) / (yhi - ylo);
    let mut s = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" viewBox=\"0 0 {w} {h}\" font-family=\"sans-serif\" font-size=\"12\">\n\
         <rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n\
         <text x=\"{}\" y=\"24\" text-anchor=\"middle\" font-size=\"15\">{}</text>\n",
        w / 2.0,
        escape(title)
    );
    for k in 0..=8 {
        let x = 45.0 * k as f64;
        let _ = writeln!(
            s,
            "<line x1=\"{0:.1}\" y1=\"{1:.1}\" x2=\"{0:.1}\" y2=\"{2:.1}\" stroke=\"#ddd\"/><text x=\"{0:.1}\" y=\"{3:.1}\" text-anchor=\"middle\">{4}</text>",
            px(x),
            mt,
            h - mb,
            h - mb + 16.0,
            x
        );
    }
    for k in 0..=6 {
        let y = ylo + (yhi - ylo) * k as f64 / 6.0;
        let _ = writeln!(
            s,
            "<line x1=\"{0:.1}\" y1=\"{1:.1}\" x2=\"{2:.1}\" y2=\"{1:.1}\" stroke=\"#ddd\"/><text x=\"{3:.1}\" y=\"{4:.1}\" text-anchor=\"end\">{5:.1}</text>",
            ml,
            py(y),
            w - mr,
            ml - 6.0,
            py(y) + 4.0,
            y
        );
    }
    if ylo < 0.0 && yhi > 0.0 {
        let _ = writeln!(
            s,
            "<line x1=\"{0:.1}\" y1=\"{1:.1}\" x2=\"{2:.1}\" y2=\"{1:.1}\" stroke=\"#888\"/>",
            ml,
            py(0.0),
            w - mr
        );
    }
    let _ = writeln!(
        s,
        "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">crank angle (deg)</text>",
        (ml + w - mr) / 2.0,
        h - 12.0
    );
    let _ = writeln!(
        s,
        "<text transform=\"translate(16,{}) rotate(-90)\" text-anchor=\"middle\">{}</text>",
        (mt + h - mb) / 2.0,
        escape(ylabel)
    );
    let path: Vec<String> = points.iter().map(|(x, y)| format!("{:.2},{:.2}", px(*x), py(*y))).collect();
    let _ = writeln!(
        s,
        "<polyline fill=\"none\" stroke=\"#1f5fbf\" stroke-width=\"1.5\" points=\"{}\"/>",
        path.join(" ")
    );
    s.push_str("</svg>\n");
    s
}

fn escape(t: &str) -> String {
    t.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

/// What a finished run reports besides its tables.
pub struct RunInfo<'a> {
    pub scene_file: &'a str,
    pub scene: &'a crate::scene::Scene,
    pub wall_seconds: f64,
    pub integrator: &'a str,
    pub warnings: Vec<String>,
}

/// A link's name, its (peak positive, peak negative) bending and its axial microstrain.
pub type StrainPeaks = (&'static str, (f64, f64), (f64, f64));

/// Per link: (peak positive, peak negative) bending and axial microstrain.
pub fn strain_peaks(sys: &System, result: &RunResult) -> Vec<StrainPeaks> {
    sys.model
        .links
        .iter()
        .enumerate()
        .map(|(j, link)| {
            let b = peaks(result.samples.iter().map(|s| s.strains[j].0 * 1e6));
            let a = peaks(result.samples.iter().map(|s| s.strains[j].1 * 1e6));
            (link.name, b, a)
        })
        .collect()
}

/// `summary.json`.
pub fn summary_json(sys: &System, result: &RunResult, info: &RunInfo) -> serde_json::Value {
    let peaks: serde_json::Map<String, serde_json::Value> = strain_peaks(sys, result)
        .into_iter()
        .map(|(name, b, a)| {
            (
                name.to_string(),
                serde_json::json!({
                    "bending_ustrain_max": b.0, "bending_ustrain_min": b.1,
                    "axial_ustrain_max": a.0, "axial_ustrain_min": a.1,
                }),
            )
        })
        .collect();
    let buckling = crate::axial_force::buckling(sys, result).unwrap_or_default();
    let mut summary = serde_json::json!({
        "scene_file": info.scene_file,
        "title": info.scene.title,
        "integrator": info.integrator,
        "revolutions_to_steady_state": result.steady_after,
        "revolutions": result.revolutions,
        "steady_change": result.steady_change,
        "drift_since_steady": result.drift,
        "steady_tolerance": info.scene.run.steady_tolerance,
        "steps": result.steps,
        "rejected_steps": result.rejected_steps,
        "dofs": result.full_dofs,
        "independent_dofs": result.reduced_dofs,
        "reduction_repivots": result.repivots,
        "condition_number": result.condition.map(|c| serde_json::json!({
            "matrix": if info.integrator.starts_with("Runge") { "mass" } else { "effective (M + gamma h C + beta h^2 K)" },
            "equilibrated_max": c.equilibrated,
            "assembled_max": c.assembled,
            "equilibrated_max_at_crank_deg": c.at_crank_deg,
            "samples": c.samples,
        })),
        "wall_time_s": info.wall_seconds,
        "peak_strains": peaks,
        "max_deflection_over_length": result.samples.iter().map(|s| s.deflection_ratio).fold(0.0, f64::max),
        "buckling": buckling,
        "warnings": info.warnings,
        "scene": info.scene,
    });
    if let Some(periodic) = &result.periodic {
        summary["periodic"] = periodic.clone();
    }
    summary
}

/// Writes every output of a run into `dir`, atomically.
pub fn write_all(dir: &Path, sys: &System, result: &RunResult, info: &RunInfo) -> Result<(), String> {
    let out = AtomicDir::new(dir)?;
    out.write("strains.csv", strains_csv(sys, result).as_bytes())?;
    out.write("joints.csv", joints_csv(sys, result).as_bytes())?;
    out.write("dofs.csv", dofs_csv(sys, result).as_bytes())?;
    out.write("crank.csv", crank_csv(sys, result).as_bytes())?;
    out.write("lengths.csv", crate::report::lengths_csv(sys, result).as_bytes())?;
    for (j, link) in sys.model.links.iter().enumerate() {
        let pts: Vec<(f64, f64)> = sorted(result).iter().map(|s| (s.crank_deg, s.strains[j].0 * 1e6)).collect();
        let svg = svg_plot(
            &format!("Bending strain at the centre of the {} link", link.name),
            "bending strain (microstrain)",
            &pts,
        );
        out.write(&format!("strain-{}.svg", link.name), svg.as_bytes())?;
    }
    if let Some(csv) = forces_csv(sys, info.scene)? {
        out.write("forces.csv", &csv)?;
    }
    let summary = summary_json(sys, result, info);
    let text = serde_json::to_string_pretty(&summary).map_err(|e| e.to_string())?;
    out.write("summary.json", text.as_bytes())?;
    out.write("report.md", crate::report::report_md(sys, result, info).as_bytes())?;
    Ok(out.commit()?)
}

/// `forces.csv`: rigid-body joint reactions and input torque of a four-bar every degree of
/// crank rotation (Newton–Euler, thesis Ch. IV), with the scene's lumped masses and gravity.
fn forces_csv(sys: &System, scene: &crate::scene::Scene) -> Result<Option<Vec<u8>>, String> {
    use crate::inverse_dynamics::{fourbar_force_table, write_forces_csv, LinkMass};
    use crate::kinematics::{AnyMechanism, Drive};
    let AnyMechanism::FourBar(fourbar) = &sys.model.mechanism else {
        return Ok(None);
    };
    let links = &sys.model.links;
    let mut masses = [0, 1, 2].map(|j| LinkMass {
        per_length: links[j].mass_per_length,
        start_mass: 0.0,
        end_mass: 0.0,
    });
    if scene.effects.lumped_masses {
        for lm in &sys.model.lumped {
            // Joint A starts the coupler and B ends it: the coupler carries both pins.
            match lm.joint {
                "A" => masses[1].start_mass += lm.mass,
                "B" => masses[1].end_mass += lm.mass,
                _ => {}
            }
        }
    }
    let gravity = scene.effects.gravity.map_or([0.0, 0.0], |[x, y]| [x.0, y.0]);
    let period = std::f64::consts::TAU / sys.drive.speed().abs();
    let cranks = (0..360).map(|i| sys.drive.crank(period * i as f64 / 360.0));
    let rows = fourbar_force_table(fourbar, &masses, gravity, cranks).map_err(|e| e.to_string())?;
    let mut buf = Vec::new();
    write_forces_csv(&mut buf, &rows).map_err(|e| e.to_string())?;
    Ok(Some(buf))
}
