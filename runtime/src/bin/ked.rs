//! `ked`: kineto-elastodynamics of planar mechanisms with flexible links.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand, ValueEnum};

use ked_codegen::report::{render, Format};
use ked_codegen::ElementSpec;

#[derive(Parser)]
#[command(name = "ked", version, about = "Kineto-elastodynamics of planar mechanisms with flexible links")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Simulate a mechanism from a scene file until a periodic steady state, and write
    /// strains, joint positions, DOFs, crank angles, deformed lengths, plots, summary.json
    /// and report.md into the output directory (written atomically: a failed run leaves
    /// nothing there).
    Run {
        /// The scene file (TOML), e.g. runtime/scenes/hossne-fourbar.toml.
        scene: PathBuf,
        /// The output directory; replaced as a whole when the run succeeds.
        #[arg(long, default_value = "out")]
        out: PathBuf,
        /// Override the scene's integrator: newmark, generalized-alpha, runge-kutta.
        #[arg(long)]
        integrator: Option<String>,
        /// Override the scene's step, degrees of crank rotation.
        #[arg(long)]
        step_deg: Option<f64>,
        /// Override the scene's maximum number of revolutions.
        #[arg(long)]
        max_revolutions: Option<usize>,
        /// No progress bar.
        #[arg(long)]
        quiet: bool,
    },
    /// Rank each effect's contribution for a scene: every link's peak midspan bending strain
    /// with each effect alone switched (off if the scene has it on, on if off), and the
    /// assembly time the effect costs. Prints a Markdown table.
    Effects {
        /// The scene file (TOML).
        scene: PathBuf,
    },
    /// Time the assembly with every effect on, then with the effects switched off one after
    /// another (median over a revolution of configurations). Prints a Markdown table.
    BenchEffects {
        /// The scene file (TOML).
        scene: PathBuf,
        /// Timed passes over the configurations for each set; the median is reported.
        #[arg(long, default_value_t = 201)]
        batches: usize,
    },
    /// The mechanism's instantaneous natural frequencies and mode shapes against crank
    /// angle, with the elastic stiffness alone and with the whole dynamic stiffness:
    /// modes.csv, shapes.csv, modes.svg and summary.md in the output directory.
    Modes {
        /// The scene file (TOML).
        scene: PathBuf,
        #[arg(long, default_value = "modes")]
        out: PathBuf,
        /// Crank-angle spacing, degrees.
        #[arg(long, default_value_t = 2.0)]
        step_deg: f64,
        /// Number of modes (the lowest).
        #[arg(long, default_value_t = 6)]
        count: usize,
    },
    /// What accuracy costs in time: sweep element order, elements per link, axial DOFs and
    /// integrator settings; strain and frequency errors against a converged reference, median
    /// wall times; study.csv, study.md, study.svg and study.json in the output directory.
    Study {
        /// The scene file (TOML).
        scene: PathBuf,
        #[arg(long, default_value = "study")]
        out: PathBuf,
        /// The reduced sweep (under 30 s on two cores).
        #[arg(long)]
        quick: bool,
        /// Runs per setting whose wall times give the median (at least 3).
        #[arg(long, default_value_t = 3)]
        repeats: usize,
        /// Worker threads (default: one per core).
        #[arg(long)]
        threads: Option<usize>,
        /// Elements per link to sweep, overriding the plan's (e.g. 1,2,4); the reference
        /// then uses the largest.
        #[arg(long, value_delimiter = ',')]
        elements: Option<Vec<usize>>,
    },
    /// Print every derived object of an element exactly (shape functions, integrals,
    /// equations of motion, global blocks).
    Derive {
        /// The element: cubic (6 DOFs), quintic (the thesis element, 8 DOFs), septic (10 DOFs).
        #[arg(long, value_enum, default_value = "quintic")]
        element: ElementName,
        /// Transverse Hermite continuity k, overriding --element (any k from 1 to 8).
        #[arg(long)]
        continuity: Option<u32>,
        /// Axial continuity (0: linear, as the thesis).
        #[arg(long, default_value_t = 0)]
        axial_continuity: u32,
        #[arg(long, value_enum, default_value = "markdown")]
        format: OutputFormat,
    },
    /// Regenerate the checked-in kernels in generated/ (or check that they are fresh).
    Generate {
        /// Write nothing; exit non-zero with a diff when any file differs.
        #[arg(long)]
        check: bool,
        /// The kernel crate's folder.
        #[arg(long, default_value = concat!(env!("CARGO_MANIFEST_DIR"), "/../generated"))]
        dir: PathBuf,
        /// Also print the operation count of every kernel.
        #[arg(long)]
        costs: bool,
    },
    /// Dimensional synthesis of a crank-rocker (thesis Ch. III): Case Study I (--oscillation,
    /// --phi4, --mu1) or II (--oscillation, --theta1, --theta3); angles in degrees. Prints the
    /// design(s), checks them by the kinematics and writes a scene file for `ked run`; with
    /// --chart-dir, computes the design charts (Figs 2 and 3) instead.
    Synth {
        /// Case study: 1 or 2.
        #[arg(long)]
        case: Option<u8>,
        /// Oscillation angle of the rocker Δφ, degrees.
        #[arg(long)]
        oscillation: Option<f64>,
        /// Case I: folded limit position of the rocker φ₄ (interior angle at Q), degrees.
        #[arg(long)]
        phi4: Option<f64>,
        /// Case I: minimum transmission angle μ₁, degrees (the start value with --optimise).
        #[arg(long)]
        mu1: Option<f64>,
        /// Case II: crank limit position θ₁ (extended), degrees (the start with --optimise).
        #[arg(long)]
        theta1: Option<f64>,
        /// Case II: crank limit position θ₃ (folded interior angle at M), degrees.
        #[arg(long)]
        theta3: Option<f64>,
        /// The fixed link d, with a unit ("11 in") or in metres.
        #[arg(long, default_value = "11 in")]
        ground: String,
        /// Bounds on the dead-centre transmission angles, degrees: MIN,MAX (thesis: 30,90;
        /// 0,180 solves without them).
        #[arg(long, default_value = "30,90")]
        mu_bounds: String,
        /// Release μ₁ (Case I) or θ₁ (Case II, θ₃ − θ₁ held) and optimise the transmission angle.
        #[arg(long)]
        optimise: bool,
        /// Write the best design as a scene file here.
        #[arg(long)]
        scene_out: Option<PathBuf>,
        /// The scene whose material, section, drive and model the written scene takes
        /// (default: the thesis' runtime/scenes/hossne-fourbar.toml).
        #[arg(long)]
        template: Option<PathBuf>,
        /// Compute the design charts (fig2.svg, fig3.svg and their CSV) into this directory.
        #[arg(long)]
        chart_dir: Option<PathBuf>,
    },
    /// Rigid-link dynamics by finite elements (thesis Ch. IV): joint forces, the internal
    /// forces and moments along each link and the input torque through one turn at the
    /// scene's speed, as CSV and SVG in the output directory (written atomically).
    Forces {
        /// The scene file (a four-bar).
        scene: PathBuf,
        /// Rigid elements per link (1 to 32).
        #[arg(long, default_value_t = 2)]
        elements_per_link: usize,
        /// Crank-angle step, degrees.
        #[arg(long, default_value_t = 1.0)]
        step_deg: f64,
        /// The output directory; replaced as a whole when the run succeeds.
        #[arg(long, default_value = "forces")]
        out: PathBuf,
    },
    /// Rigid kinematics and inverse dynamics of any linkage (a `[[link]]`/`[[joint]]`/`[[drive]]`
    /// scene, see docs/linkages.md, or a shorthand scene) over one turn of its first drive:
    /// motion.csv, loads.csv and axial.csv in the output directory (written atomically).
    Kinematics {
        /// The scene file (TOML).
        scene: PathBuf,
        /// Steps per turn.
        #[arg(long, default_value_t = 360)]
        steps: usize,
        /// The output directory; replaced as a whole when the run succeeds.
        #[arg(long, default_value = "kinematics")]
        out: PathBuf,
    },
    /// Integrate a scene from rest over a span of time, for drives that do not settle into a
    /// periodic steady state (a spin-up without damping): transient.csv and tip.svg in the
    /// output directory (written atomically).
    Transient {
        /// The scene file (TOML).
        scene: PathBuf,
        /// Seconds to integrate.
        #[arg(long)]
        duration: f64,
        /// The output directory; replaced as a whole when the run succeeds.
        #[arg(long, default_value = "transient")]
        out: PathBuf,
    },
    /// Evaluate one generated kernel block for given values and print it as JSON.
    Kernel {
        #[arg(long, value_enum)]
        element: ElementName,
        #[arg(long, value_enum)]
        block: BlockName,
        #[arg(long, value_enum, default_value = "local")]
        frame: Frame,
        /// Comma-separated NAME=VALUE: L, m, EA, EI, thetadot, thetaddot, theta (radians),
        /// x1dot, y1dot, x1ddot, y1ddot, gX, gY; missing ones are 0.
        #[arg(long, default_value = "")]
        set: String,
    },
}

#[derive(Clone, Copy, ValueEnum)]
enum ElementName {
    Cubic,
    Quintic,
    Septic,
}

impl ElementName {
    fn spec(self) -> ElementSpec {
        match self {
            ElementName::Cubic => ElementSpec::CUBIC,
            ElementName::Quintic => ElementSpec::QUINTIC,
            ElementName::Septic => ElementSpec::SEPTIC,
        }
    }
}

#[derive(Clone, Copy, ValueEnum)]
enum OutputFormat {
    Markdown,
    Latex,
    Json,
}

#[derive(Clone, Copy, ValueEnum)]
enum Frame {
    Local,
    Global,
}

#[derive(Clone, Copy, ValueEnum)]
#[value(rename_all = "snake_case")]
enum BlockName {
    Mass,
    Gyroscopic,
    Stiffness,
    Centrifugal,
    Tangential,
    DynamicStiffness,
    Load,
    LoadAccel,
    GravityLoad,
}

impl BlockName {
    fn function(self, frame: Frame) -> String {
        let base = match self {
            BlockName::Mass => "mass",
            BlockName::Gyroscopic => "gyroscopic",
            BlockName::Stiffness => "stiffness",
            BlockName::Centrifugal => "centrifugal",
            BlockName::Tangential => "tangential",
            BlockName::DynamicStiffness => "dynamic_stiffness",
            BlockName::Load => "load",
            BlockName::LoadAccel => "load_accel",
            BlockName::GravityLoad => "gravity_load",
        };
        match frame {
            Frame::Local => base.to_string(),
            Frame::Global => format!("{base}_global"),
        }
    }

    fn name(self) -> &'static str {
        match self {
            BlockName::Mass => "mass",
            BlockName::Gyroscopic => "gyroscopic",
            BlockName::Stiffness => "stiffness",
            BlockName::Centrifugal => "centrifugal",
            BlockName::Tangential => "tangential",
            BlockName::DynamicStiffness => "dynamic_stiffness",
            BlockName::Load => "load",
            BlockName::LoadAccel => "load_accel",
            BlockName::GravityLoad => "gravity_load",
        }
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(code) => code,
        Err(message) => {
            eprintln!("ked: error: {message}");
            ExitCode::FAILURE
        }
    }
}

fn run(cli: Cli) -> Result<ExitCode, String> {
    match cli.command {
        Command::Derive {
            element,
            continuity,
            axial_continuity,
            format,
        } => {
            let spec = match continuity {
                Some(k) => ElementSpec::new(k, axial_continuity)?,
                None => ElementSpec::new(element.spec().continuity, axial_continuity)?,
            };
            let derived = ked_codegen::derive(spec)?;
            let format = match format {
                OutputFormat::Markdown => Format::Markdown,
                OutputFormat::Latex => Format::Latex,
                OutputFormat::Json => Format::Json,
            };
            print!("{}", render(&derived, format));
            Ok(ExitCode::SUCCESS)
        }
        Command::Generate { check, dir, costs } => generate(check, &dir, costs),
        Command::Run {
            scene,
            out,
            integrator,
            step_deg,
            max_revolutions,
            quiet,
        } => run_scene(&scene, &out, integrator, step_deg, max_revolutions, quiet),
        Command::Kernel { element, block, frame, set } => kernel(element, block, frame, &set),
        Command::Effects { scene } => effects(&scene),
        Command::BenchEffects { scene, batches } => bench_effects(&scene, batches),
        Command::Synth {
            case,
            oscillation,
            phi4,
            mu1,
            theta1,
            theta3,
            ground,
            mu_bounds,
            optimise,
            scene_out,
            template,
            chart_dir,
        } => {
            let args = ked_runtime::synthesis::cli::SynthArgs {
                case,
                oscillation,
                phi4,
                mu1,
                theta1,
                theta3,
                ground,
                mu_bounds,
                optimise,
                scene_out,
                template,
                chart_dir,
            };
            ked_runtime::synthesis::cli::run(&args).map(|report| {
                print!("{report}");
                ExitCode::SUCCESS
            })
        }
        Command::Transient { scene, duration, out } => {
            let file = scene.display().to_string();
            let scene = ked_runtime::scene::Scene::load(&scene).map_err(|e| e.to_string())?;
            let s = ked_runtime::transient::write_transient(&scene, duration, &out).map_err(|e| format!("{file}: {e}"))?;
            println!(
                "{file}: {} steps over {duration} s; largest |tip deflection| per link, m (over the run / at full speed):",
                s.steps
            );
            for ((name, p), q) in s.links.iter().zip(&s.peak).zip(&s.peak_at_speed) {
                println!("{name:>8}: {p:.4e} / {q:.4e}");
            }
            println!("results in {}", out.display());
            Ok(ExitCode::SUCCESS)
        }
        Command::Forces {
            scene,
            elements_per_link,
            step_deg,
            out,
        } => {
            let file = scene.display().to_string();
            let scene = ked_runtime::scene::Scene::load(&scene).map_err(|e| e.to_string())?;
            let peak = ked_runtime::rigid_fe::write_forces(&scene, elements_per_link, step_deg, &out).map_err(|e| format!("{file}: {e}"))?;
            println!(
                "{file}: {elements_per_link} rigid element(s) per link, peak input torque {peak:.4} N·m; results in {}",
                out.display()
            );
            Ok(ExitCode::SUCCESS)
        }
        Command::Kinematics { scene, steps, out } => {
            let s = ked_runtime::linkage_outputs::write_kinematics(&scene, &out, steps)?;
            println!(
                "{}: {} steps; loop closure within {:.1e} m; smallest singular value of the Jacobian {:.4} at {:.2}° (loop through {}); power balance within {:.1e} of the peak drive power",
                scene.display(),
                s.steps,
                s.closure,
                s.scan.sigma_min,
                s.scan.drive_deg,
                s.scan.joints,
                s.power_balance
            );
            for (name, t) in &s.peak_torque {
                println!("peak torque of drive '{name}': {t:.4} N·m");
            }
            println!("results in {}", out.display());
            Ok(ExitCode::SUCCESS)
        }
        Command::Modes { scene, out, step_deg, count } => modes(&scene, &out, step_deg, count),
        Command::Study {
            scene,
            out,
            quick,
            repeats,
            threads,
            elements,
        } => study(&scene, &out, quick, repeats, threads, elements),
    }
}

fn effects(path: &std::path::Path) -> Result<ExitCode, String> {
    let file = path.display().to_string();
    let scene = ked_runtime::scene::Scene::load(path).map_err(|e| e.to_string())?;
    let study = ked_runtime::effects::contributions(&scene).map_err(|e| format!("{file}: {e}"))?;
    let title = if scene.title.is_empty() { file.clone() } else { scene.title.clone() };
    print!("{}", ked_runtime::effects::contributions_markdown(&title, &study));
    Ok(ExitCode::SUCCESS)
}

fn bench_effects(path: &std::path::Path, batches: usize) -> Result<ExitCode, String> {
    let file = path.display().to_string();
    let scene = ked_runtime::scene::Scene::load(path).map_err(|e| e.to_string())?;
    let rows = ked_runtime::effects::bench(&scene, 72, batches.max(1)).map_err(|e| format!("{file}: {e}"))?;
    println!("Median time of one assembly over 72 configurations of a revolution, {batches} passes: `{file}`\n");
    println!("| switched off | effects on | median µs/assembly |\n|---|---|---|");
    for r in rows {
        let off = r.off.last().map_or("(none: all on)".to_string(), |e| format!("+ `{}`", e.name()));
        let on: Vec<&str> = r.on.iter().map(|e| e.name()).collect();
        println!(
            "| {off} | {} | {:.2} |",
            if on.is_empty() {
                "(none: M and elastic K only)".to_string()
            } else {
                on.join(", ")
            },
            1e6 * r.seconds
        );
    }
    Ok(ExitCode::SUCCESS)
}

fn generate(check: bool, dir: &std::path::Path, costs: bool) -> Result<ExitCode, String> {
    use ked_codegen::generate::{kernel_crate, stale_files, write_kernel_crate};
    if costs {
        let (_, table) = kernel_crate()?;
        println!("element,block,nonzeros,distinct,multiplications,additions,divisions");
        for (element, block, c) in table {
            println!(
                "{element},{block},{},{},{},{},{}",
                c.nonzeros, c.distinct, c.multiplications, c.additions, c.divisions
            );
        }
    }
    if check {
        let stale = stale_files(dir)?;
        if stale.is_empty() {
            eprintln!("generated kernels in {} are fresh", dir.display());
            return Ok(ExitCode::SUCCESS);
        }
        for (path, diff) in &stale {
            eprintln!("stale: {}\n{diff}", path.display());
        }
        eprintln!("run `cargo run --bin ked -- generate` to regenerate");
        return Ok(ExitCode::FAILURE);
    }
    let changed = write_kernel_crate(dir)?;
    eprintln!("{} file(s) rewritten in {}", changed.len(), dir.display());
    Ok(ExitCode::SUCCESS)
}

/// Symbols `ked kernel --set` accepts.
const INPUTS: [&str; 13] = [
    "L",
    "m",
    "EA",
    "EI",
    "thetadot",
    "thetaddot",
    "theta",
    "x1dot",
    "y1dot",
    "x1ddot",
    "y1ddot",
    "gX",
    "gY",
];

fn kernel(element: ElementName, block: BlockName, frame: Frame, set: &str) -> Result<ExitCode, String> {
    let mut values = std::collections::BTreeMap::new();
    for item in set.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        let (k, v) = item.split_once('=').ok_or_else(|| format!("--set: expected NAME=VALUE, got '{item}'"))?;
        let (k, v) = (k.trim(), v.trim());
        if !INPUTS.contains(&k) {
            return Err(format!("--set: unknown name '{k}' (known: {})", INPUTS.join(", ")));
        }
        let x: f64 = v.parse().map_err(|_| format!("--set: {k} = '{v}' is not a number"))?;
        if !x.is_finite() {
            return Err(format!("--set: {k} = {v} is not finite"));
        }
        if values.insert(k.to_string(), x).is_some() {
            return Err(format!("--set: {k} given twice"));
        }
    }
    let theta = values.get("theta").copied().unwrap_or(0.0);
    let (c, s) = (theta.cos(), theta.sin());
    let acc = |name: &str| -> f64 {
        let get = |k: &str| values.get(k).copied().unwrap_or(0.0);
        match name {
            "c" => c,
            "s" => s,
            // The acceleration of node 1 in the element frame, from the rates of its
            // rotating-frame velocity components.
            "ax1" => get("x1ddot") - get("thetadot") * get("y1dot"),
            "ay1" => get("y1ddot") + get("thetadot") * get("x1dot"),
            k => get(k),
        }
    };
    let function = block.function(frame);
    let mut out = [0.0f64; 32 * 32];
    let (rows, cols) = match element {
        ElementName::Cubic => ked_kernels::cubic::evaluate(&function, &acc, &mut out),
        ElementName::Quintic => ked_kernels::quintic::evaluate(&function, &acc, &mut out),
        ElementName::Septic => ked_kernels::septic::evaluate(&function, &acc, &mut out),
    }
    .ok_or_else(|| format!("no kernel {function}"))?;
    if let Some(bad) = out[..rows * cols].iter().find(|v| !v.is_finite()) {
        return Err(format!("kernel {function} produced {bad} for these inputs (is L = 0?)"));
    }
    let values_json: serde_json::Value = if cols == 1 {
        out[..rows].iter().map(|&v| serde_json::Value::from(v + 0.0)).collect()
    } else {
        (0..rows)
            .map(|i| {
                out[i * cols..(i + 1) * cols]
                    .iter()
                    .map(|&v| serde_json::Value::from(v + 0.0))
                    .collect::<serde_json::Value>()
            })
            .collect()
    };
    let report = serde_json::json!({
        "element": element.spec().name(),
        "block": block.name(),
        "frame": match frame { Frame::Local => "local", Frame::Global => "global" },
        "values": values_json,
    });
    println!("{}", serde_json::to_string(&report).expect("finite numbers"));
    Ok(ExitCode::SUCCESS)
}

fn run_scene(
    path: &std::path::Path,
    out: &std::path::Path,
    integrator: Option<String>,
    step_deg: Option<f64>,
    max_revolutions: Option<usize>,
    quiet: bool,
) -> Result<ExitCode, String> {
    use ked_runtime::scene::Scene;
    use ked_runtime::simulate::{check_stiffness, run, System};
    let mut text = std::fs::read_to_string(path).map_err(|e| format!("{}: cannot read: {e}", path.display()))?;
    // Command-line overrides go through the same validation as the file.
    let file = path.display().to_string();
    let mut scene = Scene::parse(&text, &file).map_err(|e| e.to_string())?;
    if let Some(m) = integrator {
        scene.integrator.method = m;
    }
    if let Some(s) = step_deg {
        scene.integrator.step_deg = s;
    }
    if let Some(n) = max_revolutions {
        scene.run.max_revolutions = n;
    }
    text = toml::to_string(&scene).map_err(|e| e.to_string())?;
    let scene = Scene::parse(&text, &format!("{file} (with command-line overrides)")).map_err(|e| e.to_string())?;
    let started = std::time::Instant::now();
    let mut sys = System::new(&scene).map_err(|e| format!("{file}: {e}"))?;
    check_stiffness(&mut sys, 72).map_err(|e| format!("{file}: {e}"))?;
    let mut integ = ked_runtime::simulate::integrator(&scene.integrator, ked_runtime::integrators::Dynamics::dofs(&sys));
    let mut bar: Option<indicatif::ProgressBar> = None;
    let max = scene.run.max_revolutions as u64;
    let result = run(&scene, &mut sys, integ.as_mut(), |rev, change| {
        if quiet {
            return;
        }
        if bar.is_none() && started.elapsed().as_secs_f64() > 1.0 {
            let b = indicatif::ProgressBar::new(max);
            b.set_style(indicatif::ProgressStyle::with_template("{elapsed_precise} revolution {pos} of at most {len}: {msg}").unwrap());
            bar = Some(b);
        }
        if let Some(b) = &bar {
            b.set_position(rev as u64);
            b.set_message(format!("change {change:.2e}"));
        }
    })
    .map_err(|e| format!("{file}: {e}"))?;
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    let wall = started.elapsed().as_secs_f64();
    let mut warnings = ked_runtime::checks::spin_warnings(&sys, scene.drive.speed.0);
    let max_defl = result.samples.iter().map(|s| s.deflection_ratio).fold(0.0, f64::max);
    if max_defl > scene.limits.deflection_fraction {
        warnings.push(format!(
            "the elastic deflection reaches {:.2} % of a link's length (limit {:.2} %): the linear theory assumes small deformations",
            100.0 * max_defl,
            100.0 * scene.limits.deflection_fraction
        ));
    }
    if let Some(yield_strain) = scene.material.yield_strain {
        let peak = result
            .samples
            .iter()
            .flat_map(|s| s.strains.iter().map(|(b, a)| b.abs() + a.abs()))
            .fold(0.0, f64::max);
        if peak > yield_strain {
            warnings.push(format!("the strain reaches {peak:.3e}, above the yield strain {yield_strain:.3e} of the scene"));
        }
    }
    let name = ked_runtime::simulate::integrator_name(&scene.integrator);
    let info = ked_runtime::outputs::RunInfo {
        scene_file: &file,
        scene: &scene,
        wall_seconds: wall,
        integrator: &name,
        warnings: warnings.clone(),
    };
    ked_runtime::outputs::write_all(out, &sys, &result, &info)?;
    for w in &warnings {
        eprintln!("ked: warning: {w}");
    }
    for (link, b, _) in ked_runtime::outputs::strain_peaks(&sys, &result) {
        println!("{link:>8}: midspan bending strain {:+9.1} / {:+9.1} microstrain", b.0, b.1);
    }
    let ran = if result.revolutions > result.steady_after {
        format!(", kept for {} (drift {:.1e})", result.revolutions, result.drift)
    } else {
        String::new()
    };
    println!(
        "steady after {} revolutions{ran} ({} steps, {:.2} s); results in {}",
        result.steady_after,
        result.steps,
        wall,
        out.display()
    );
    Ok(ExitCode::SUCCESS)
}

fn modes(path: &std::path::Path, out: &std::path::Path, step_deg: f64, count: usize) -> Result<ExitCode, String> {
    if !(step_deg > 0.0 && step_deg <= 360.0) || count == 0 {
        return Err(format!("--step-deg must be in (0, 360] and --count at least 1 (got {step_deg}, {count})"));
    }
    let file = path.display().to_string();
    let scene = ked_runtime::scene::Scene::load(path).map_err(|e| e.to_string())?;
    let result = ked_runtime::modes::modes(&scene, step_deg, count).map_err(|e| format!("{file}: {e}"))?;
    ked_runtime::modes::write(out, &result, &file, &scene)?;
    print!("{}", ked_runtime::modes::summary_md(&result, &file, &scene));
    println!("\nresults in {}", out.display());
    Ok(ExitCode::SUCCESS)
}

fn study(
    path: &std::path::Path,
    out: &std::path::Path,
    quick: bool,
    repeats: usize,
    threads: Option<usize>,
    elements: Option<Vec<usize>>,
) -> Result<ExitCode, String> {
    use ked_runtime::study::{Plan, TARGETS};
    if repeats < 3 {
        return Err(format!("--repeats must be at least 3 for a median (got {repeats})"));
    }
    let file = path.display().to_string();
    let scene = ked_runtime::scene::Scene::load(path).map_err(|e| e.to_string())?;
    let mut sys = ked_runtime::simulate::System::new(&scene).map_err(|e| format!("{file}: {e}"))?;
    ked_runtime::simulate::check_stiffness(&mut sys, 72).map_err(|e| format!("{file}: {e}"))?;
    let mut plan = Plan { repeats, ..Plan::new(quick) };
    if let Some(e) = elements {
        if e.is_empty() || e.iter().any(|&n| n == 0 || n > 64) {
            return Err(format!("--elements: each count must be 1 to 64 (got {e:?})"));
        }
        plan.reference_elements = *e.iter().max().expect("not empty");
        plan.elements = e;
    }
    let bar = indicatif::ProgressBar::new(0);
    bar.set_style(indicatif::ProgressStyle::with_template("{elapsed_precise} [{bar:40}] {pos}/{len} runs").unwrap());
    let result = ked_runtime::study::study(&scene, plan, threads, &bar)?;
    bar.finish_and_clear();
    result.write(out, &file, &scene)?;
    print!("{}", result.markdown(&file, &scene));
    println!();
    for t in TARGETS {
        println!("{}", result.target_line(t));
    }
    println!("results in {}", out.display());
    Ok(ExitCode::SUCCESS)
}
