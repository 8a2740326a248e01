//! The commands of the `tsm-testbed` binary, as library functions: `main.rs`
//! parses arguments and calls these.

use crate::error::{Error, Result};
use crate::model::Model;
use crate::plant::JointState;
use crate::report::ModelReport;
use crate::sim::open_loop::{self, OpenLoopSpec, TorqueProgram};
use nalgebra::DVector;
use std::path::{Path, PathBuf};

/// Check a user-given joint vector: length n, finite. `flag` names it in errors.
pub fn joint_vector(flag: &str, values: Option<&[f64]>, n: usize) -> Result<Vec<f64>> {
    let Some(v) = values else { return Ok(vec![0.0; n]) };
    if v.len() != n {
        return Err(Error::new(
            flag,
            format!("{} values given, the robot has {n} joints", v.len()),
            format!(
                "give {n} comma-separated numbers, e.g. {flag} {}",
                vec!["0.1"; n].join(",")
            ),
        ));
    }
    if let Some(bad) = v.iter().find(|x| !x.is_finite()) {
        return Err(Error::new(
            flag,
            format!("{bad} is not a finite number"),
            "give finite numbers",
        ));
    }
    Ok(v.to_vec())
}

/// `tsm-testbed model`: print p, J, M, h, τ, F at one state.
pub fn model(
    urdf: &Path,
    tool: Option<&str>,
    q: Option<&[f64]>,
    qd: Option<&[f64]>,
    qdd: Option<&[f64]>,
    json: bool,
) -> Result<String> {
    let model = Model::from_urdf(urdf, tool)?;
    let n = model.dof();
    let q = joint_vector("--q", q, n)?;
    let qd = joint_vector("--qd", qd, n)?;
    let qdd = joint_vector("--qdd", qdd, n)?;
    let r = ModelReport::at(&model, &q, &qd, &qdd);
    Ok(if json { r.to_json() } else { r.to_text(&model) })
}

/// Positive finite number check for flags.
pub fn positive(flag: &str, v: f64, unit: &str) -> Result<f64> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(Error::new(
            flag,
            format!("{v} is not a positive number of {unit}"),
            format!("give a positive {flag} in {unit}"),
        ))
    }
}

/// Options of `compare --open-loop` and `compare --free-motion`.
#[derive(Debug, Clone)]
pub struct OpenLoopOptions {
    pub urdf: PathBuf,
    pub torque_csv: Option<PathBuf>,
    pub dt: f64,
    pub substeps: Vec<usize>,
    pub duration: f64,
    pub out: PathBuf,
    pub q0: Option<Vec<f64>>,
    pub qd0: Option<Vec<f64>>,
}

fn validate_open_loop(o: &OpenLoopOptions) -> Result<(Model, JointState)> {
    positive("--dt", o.dt, "seconds")?;
    positive("--duration", o.duration, "seconds")?;
    if o.duration / o.dt > 1e8 {
        return Err(Error::new(
            "--duration",
            "more than 10⁸ steps",
            "shorten --duration or raise --dt",
        ));
    }
    if o.substeps.is_empty() || o.substeps.contains(&0) {
        return Err(Error::new(
            "--substeps",
            "every substep count must be ≥ 1",
            "e.g. --substeps 1,2,4,8,16",
        ));
    }
    let model = Model::from_urdf(&o.urdf, None)?;
    let n = model.dof();
    // Default start: half way to each joint's upper limit (0 for a continuous
    // joint) — away from the SCARA's stretched singularity at q = 0.
    let default_q0: Vec<f64> = model
        .chain
        .links
        .iter()
        .map(|l| {
            if l.joint.upper.is_finite() {
                0.5 * l.joint.upper
            } else {
                0.0
            }
        })
        .collect();
    let initial = JointState {
        q: DVector::from_vec(match &o.q0 {
            Some(_) => joint_vector("--q0", o.q0.as_deref(), n)?,
            None => default_q0,
        }),
        qd: DVector::from_vec(joint_vector("--qd0", o.qd0.as_deref(), n)?),
    };
    Ok((model, initial))
}

/// `compare --open-loop`: both plants under one torque sequence, for each
/// substep count; writes `OUT/open_loop.csv` for the last one and returns the
/// printed table.
pub fn compare_open_loop(o: &OpenLoopOptions) -> Result<String> {
    let (model, initial) = validate_open_loop(o)?;
    let program = match &o.torque_csv {
        Some(p) => TorqueProgram::from_csv(p, model.dof())?,
        None => TorqueProgram::multi_sine(&model, initial.q.as_slice()),
    };
    let source = match &o.torque_csv {
        Some(p) => format!("torque table {}", p.display()),
        None => "built-in multi-sine torque".to_string(),
    };
    let mut s = format!(
        "open loop: engine (Rapier multibody) vs analytic (RK4 × {}) plant, robot \"{}\", {source}, dt = {} s, {} s\n\n",
        open_loop::ANALYTIC_SUBSTEPS,
        model.chain.name,
        o.dt,
        o.duration
    );
    let quarter = |k: f64| format!("t≤{:.3}s", o.duration * k);
    s += &format!(
        "{:>9} {:>14} {:>10} | max |Δq| over [0, t] (rad | m): {:>10} {:>10} {:>10} {:>10}\n",
        "substeps",
        "max |Δq|",
        "× substeps",
        quarter(0.125),
        quarter(0.25),
        quarter(0.5),
        quarter(1.0)
    );
    let mut last = None;
    for &sub in &o.substeps {
        let spec = OpenLoopSpec {
            dt: o.dt,
            substeps: sub,
            duration: o.duration,
            initial: initial.clone(),
        };
        let r = open_loop::run(&model, &program, &spec)?;
        s += &format!(
            "{:>9} {:>14.4e} {:>10.4e} |                                 {}\n",
            sub,
            r.max_q_diff,
            r.max_q_diff * sub as f64,
            r.growth
                .iter()
                .map(|(_, d)| format!("{d:>10.3e}"))
                .collect::<Vec<_>>()
                .join(" ")
        );
        last = Some(r);
    }
    let r = last.expect("at least one substep count");
    let path = o.out.join("open_loop.csv");
    open_loop::write_csv(&r, model.dof(), &path)?;
    s += &format!("\nwrote {} (substeps = {})\n", path.display(), r.substeps);
    Ok(s)
}

/// `compare --free-motion`: energy drift of τ = 0 motion on both plants.
pub fn compare_free_motion(o: &OpenLoopOptions) -> Result<String> {
    let (model, mut initial) = validate_open_loop(o)?;
    if o.qd0.is_none() {
        // Default: a brisk free motion, 1.5 rad/s (or m/s) on every joint, alternating sign.
        initial.qd = DVector::from_fn(model.dof(), |i, _| if i % 2 == 0 { 1.5 } else { -1.5 });
    }
    let mut s = format!(
        "free motion (τ = 0) of robot \"{}\" from q0 = {:?}, q̇0 = {:?}, dt = {} s, {} s; energy = kinetic + potential\n\n{:>9} {:>9} {:>14} {:>16} {:>16}\n",
        model.chain.name,
        initial.q.as_slice(),
        initial.qd.as_slice(),
        o.dt,
        o.duration,
        "plant",
        "substeps",
        "K(0) (J)",
        "(E(T)−E0)/K0",
        "max |ΔE|/K0"
    );
    for &sub in &o.substeps {
        for d in open_loop::free_motion_drift(&model, &initial, o.dt, sub, o.duration)? {
            if d.plant == "analytic" && sub != o.substeps[0] {
                continue; // the analytic plant does not depend on the engine's substeps
            }
            s += &format!(
                "{:>9} {:>9} {:>14.6} {:>16.4e} {:>16.4e}\n",
                d.plant, d.substeps, d.initial_kinetic, d.final_relative, d.max_relative
            );
        }
    }
    Ok(s)
}

/// Flags of a run that override scenario fields.
#[derive(Debug, Clone, Default)]
pub struct RunOverrides {
    pub urdf: Option<PathBuf>,
    pub plant: Option<crate::scenario::PlantKind>,
    pub duration: Option<f64>,
    pub out: Option<PathBuf>,
    pub seed: Option<u64>,
    pub substeps: Option<usize>,
    pub no_plots: bool,
}

/// The scenario a run without `--scenario` starts from.
pub const DEFAULT_SCENARIO: &str = "scenarios/default.toml";

/// The scenario of a run before the other flags: `scenario` if given;
/// without it [`DEFAULT_SCENARIO`], which with `--urdf` of another robot than
/// its own becomes its conditions on that robot's default circle
/// ([`crate::workspace`]). Also returns the line saying which path was chosen.
pub fn run_scenario(
    scenario: Option<&Path>,
    urdf: Option<&Path>,
) -> Result<(crate::scenario::Scenario, String)> {
    use crate::scenario::Scenario;
    let path = scenario.unwrap_or(Path::new(DEFAULT_SCENARIO));
    let mut sc = Scenario::load(path)?;
    let same = |a: &Path, b: &Path| match (a.canonicalize(), b.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => a == b,
    };
    let choice = match (scenario, urdf) {
        (None, Some(u)) if !same(u, &sc.plant.urdf) => crate::workspace::adapt_default(&mut sc, u)
            .map_err(|e| if e.file.is_none() { e.in_file(u) } else { e })?,
        _ => format!("scenario {}: its own path", path.display()),
    };
    if let Some(u) = urdf {
        sc.plant.urdf = u.to_path_buf();
    }
    Ok((sc, choice))
}

/// `tsm-testbed [run]`: load the scenario, apply the flags, run, write the report.
pub fn run(scenario: Option<&Path>, o: &RunOverrides, quiet: bool) -> Result<String> {
    use crate::sim::closed_loop;
    let (mut sc, choice) = run_scenario(scenario, o.urdf.as_deref())?;
    let scenario_path = scenario.unwrap_or(Path::new(DEFAULT_SCENARIO));
    println!("{choice}");
    if let Some(p) = o.plant {
        sc.plant.kind = p;
    }
    if let Some(d) = o.duration {
        sc.duration = d;
    }
    if let Some(s) = o.seed {
        sc.seed = s;
    }
    if let Some(s) = o.substeps {
        sc.plant.substeps = s;
    }
    if let Some(out) = &o.out {
        sc.output.dir = Some(out.clone());
    }
    if o.no_plots {
        sc.output.plots = false;
    }
    sc.validate().map_err(|e| e.in_file(scenario_path))?;
    let mut bar =
        crate::report::progress::Progress::new(&format!("{} ({:?} plant)", sc.name, sc.plant.kind), quiet);
    let (setup, log) = closed_loop::simulate_with(&sc, &mut |f| bar.update(f)).map_err(|e| {
        if e.file.is_none() {
            e.in_file(scenario_path)
        } else {
            e
        }
    })?;
    bar.finish();
    let dir = sc.output_dir();
    let (_, table) = crate::report::run_report::write_run(&dir, &setup, &log, sc.output.plots)?;
    if let Some(f) = &log.failure {
        // The outputs are written (whole, with status "failed" in summary.json);
        // the command still fails so scripts notice.
        print!("{table}");
        return Err(Error::new(
            "run",
            format!("{f} (outputs up to the failure are in {}/)", dir.display()),
            "lower the gains or the disturbance, raise plant.substeps, or check the bounds in summary.json",
        )
        .in_file(scenario_path));
    }
    Ok(format!("{table}  outputs in {}/\n", dir.display()))
}

/// `tsm-testbed finite-time`: the scenario once per α on one plant; prints
/// the time the error envelope spends in each decade and writes an overlay
/// of log ‖e‖ (DESIGN §5: finite time shown, not claimed).
pub fn finite_time(
    scenario_path: &Path,
    alphas: &[f64],
    plant: crate::scenario::PlantKind,
    dt: Option<f64>,
    out: &Path,
) -> Result<String> {
    use crate::report::convergence::decade_times;
    use crate::report::output::write_file;
    use crate::report::plot::{Figure, Series};
    use crate::scenario::Scenario;
    let base = Scenario::load(scenario_path)?;
    let mut fig = Figure::new(
        format!("{}: finite time (α < 1) against exponential (α = 1)", base.name),
        "t (s)",
        "‖e‖ (m)",
    )
    .with_log_y();
    let mut s = String::new();
    let mut md = String::from("| α | decade (m) | time in decade (s) |\n|---|---|---|\n");
    for &alpha in alphas {
        let mut sc = base.clone();
        sc.controller.alpha = alpha;
        sc.plant.kind = plant;
        if let Some(dt) = dt {
            sc.plant.dt = dt;
        }
        sc.validate().map_err(|e| e.in_file(scenario_path))?;
        let (_, log) = crate::sim::closed_loop::simulate(&sc).map_err(|e| e.in_file(scenario_path))?;
        let t: Vec<f64> = log.rows.iter().map(|r| r.t).collect();
        let e: Vec<f64> = log.rows.iter().map(|r| r.e.norm()).collect();
        let decades = decade_times(&t, &e, 1e-2);
        s += &format!(
            "α = {alpha}{}\n",
            log.failure
                .as_ref()
                .map_or(String::new(), |f| format!(" (FAILED: {f})"))
        );
        for d in &decades {
            s += &format!("  {:.0e} → {:.0e} m: {:.3} s\n", d.from, d.to, d.duration);
            md += &format!(
                "| {alpha} | {:.0e} → {:.0e} | {:.3} |\n",
                d.from, d.to, d.duration
            );
        }
        let floor = e.iter().rev().take(e.len() / 4).copied().fold(0.0, f64::max);
        s += &format!("  floor (max ‖e‖ over the last quarter): {floor:.2e} m\n");
        fig.push(Series::new(format!("α = {alpha}"), t, e));
    }
    let path = out.join("finite_time.svg");
    write_file(&path, fig.to_svg().as_bytes())?;
    write_file(&out.join("decades.md"), md.as_bytes())?;
    s += &format!(
        "wrote {} and {}\n",
        path.display(),
        out.join("decades.md").display()
    );
    Ok(s)
}

/// Options of `compare --controllers` and `compare --plants`.
#[derive(Debug, Clone)]
pub struct CompareOptions {
    pub scenario: PathBuf,
    /// Preset names ([`crate::compare::PRESET_NAMES`]); `--plants` defaults to `scenario`.
    pub controllers: Option<Vec<String>>,
    /// Each controller on the analytic and on the engine plant.
    pub plants: bool,
    /// Grid-search the baselines' gains first (see [`crate::compare::tune`]).
    pub tune: bool,
    pub out: Option<PathBuf>,
    pub duration: Option<f64>,
    pub no_plots: bool,
}

/// `compare --controllers` / `compare --plants`: run the presets on one
/// scenario, write each run and the comparison, return the printed report.
pub fn compare_controllers(o: &CompareOptions) -> Result<String> {
    use crate::compare;
    use crate::report::comparison;
    use crate::scenario::{ControllerKind, Scenario};
    let start = std::time::Instant::now();
    let mut sc = Scenario::load(&o.scenario)?;
    if let Some(d) = o.duration {
        sc.duration = positive("--duration", d, "seconds")?;
    }
    sc.validate().map_err(|e| e.in_file(&o.scenario))?;
    let names = match (&o.controllers, o.plants) {
        (Some(list), _) => list.clone(),
        (None, true) => vec!["scenario".to_string()],
        (None, false) => {
            return Err(Error::new(
                "--controllers",
                "no controller named",
                "e.g. --controllers default,computed_torque",
            ));
        }
    };
    let mut presets = compare::presets(&names, &sc)?;
    let mut notes = String::new();
    let mut runs = 0;
    if o.tune {
        // The torque budget: the first finite-time preset's peak on this scenario.
        let reference = presets
            .iter()
            .find(|p| p.spec.kind == ControllerKind::FiniteTime)
            .ok_or_else(|| {
                Error::new(
                    "--tune",
                    "no finite-time preset to set the torque budget",
                    "add one to --controllers, e.g. --controllers default,computed_torque --tune",
                )
            })?;
        let run = compare::run_spec(&sc, &reference.spec, sc.plant.kind).map_err(|e| {
            if e.file.is_none() {
                e.in_file(&o.scenario)
            } else {
                e
            }
        })?;
        runs += 1;
        if let Some(f) = run.failure() {
            return Err(Error::new(
                "--tune",
                format!("the reference \"{}\" failed: {f}", reference.name),
                "tune on a scenario the finite-time law runs",
            ));
        }
        let budget = compare::BUDGET_FACTOR * run.metrics.max_abs_tau;
        notes += &format!(
            "## Gain search\n\nEach baseline's grid is run on this scenario; the winner is the least max ‖e‖ after 2 s among runs that did not fail (no NaN, no divergence, no torque beyond the URDF effort limits) and whose peak |τ| ≤ {} × the peak of `{}` ({:.3} N·m) = {budget:.3} N·m.\n\n",
            compare::BUDGET_FACTOR,
            reference.name,
            run.metrics.max_abs_tau
        );
        for p in presets.iter_mut() {
            if p.spec.kind == ControllerKind::FiniteTime {
                continue;
            }
            let search = compare::tune(&sc, p.spec.kind, budget);
            runs += search.candidates.len();
            notes += &comparison::search_table(&search);
            notes += "\n";
            if let Some(g) = search.winner_gains() {
                p.spec = crate::scenario::ControllerSpec::baseline(g);
                p.about = format!("{}, gains from this search", p.spec.kind.name());
            } else {
                p.about += " (search found no admissible gains: preset gains kept)";
            }
        }
    }
    let entries = compare::run_all(&sc, &presets, o.plants);
    runs += entries.len();
    let dir = o.out.clone().unwrap_or_else(|| {
        PathBuf::from("out").join(if o.plants {
            format!("compare-plants-{}", sc.name)
        } else {
            format!("compare-{}", sc.name)
        })
    });
    let command = format!(
        "tsm-testbed compare {}--controllers {} --scenario {}{}{}",
        if o.plants { "--plants " } else { "" },
        names.join(","),
        o.scenario.display(),
        o.duration.map_or(String::new(), |d| format!(" --duration {d}")),
        if o.tune { " --tune" } else { "" }
    );
    let heading = format!(
        "# {} on scenario \"{}\"\n\n{}\n\n`{command}` — plant: {}, {} s at dt = {} s × {} substeps; disturbances: {}.",
        if o.plants {
            "Plants compared"
        } else {
            "Controllers compared"
        },
        sc.name,
        sc.description,
        if o.plants {
            "analytic and engine".to_string()
        } else {
            compare::plant_name(sc.plant.kind).to_string()
        },
        sc.duration,
        sc.plant.dt,
        sc.plant.substeps,
        if sc.disturbances.is_empty() {
            "none".to_string()
        } else {
            serde_json::to_string(&sc.disturbances).expect("plain data")
        }
    );
    let table = comparison::write(&dir, &heading, &entries, &notes, !o.no_plots && sc.output.plots)?;
    Ok(format!(
        "{heading}\n\n{}\n{table}\n{notes}{runs} runs in {:.1} s; outputs in {}/ (comparison.md, comparison.csv, per-run directories)\n",
        comparison::preset_lines(&entries),
        start.elapsed().as_secs_f64(),
        dir.display()
    ))
}
