//! The commands of the `tsm-testbed` binary, as library functions: `main.rs`
//! parses arguments and calls these.

use crate::error::{Error, Result};
use crate::model::Model;
use crate::plant::JointState;
use crate::report::ModelReport;
use crate::sim::open_loop::{self, OpenLoopSpec, TorqueProgram};
use nalgebra::DVector;
use std::path::{Path, PathBuf};

/// What a command prints, and whether it ran a run whose status is failed
/// (the binary then exits with [`EXIT_FAILED_RUN`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    /// The text the command prints to stdout.
    pub text: String,
    /// True when a run the command judged has a failed status (DESIGN §5): the
    /// binary then exits with [`EXIT_FAILED_RUN`].
    pub failed: bool,
}

impl Outcome {
    /// A command that judges no run (model, open loop, …), or one whose
    /// tables carry each run's status (compare, robustness, sweep).
    pub fn report(text: String) -> Outcome {
        Outcome { text, failed: false }
    }
}

/// Exit code: the command did what was asked and every run it judged is ok.
pub const EXIT_OK: u8 = 0;
/// Exit code: bad input or usage (a named error on stderr).
pub const EXIT_BAD_INPUT: u8 = 2;
/// Exit code: the run finished, its outputs are written, and its status is failed.
pub const EXIT_FAILED_RUN: u8 = 3;

/// Check a user-given joint vector: length n, finite. `flag` names it in errors.
pub fn joint_vector(flag: &str, values: Option<&[f64]>, n: usize) -> Result<Vec<f64>> {
    let Some(v) = values else { return Ok(vec![0.0; n]) };
    if v.len() != n {
        return Err(Error::new(
            flag,
            format!(
                "{} given, the robot has {}",
                crate::error::count(v.len(), "value"),
                crate::error::count(n, "joint")
            ),
            format!(
                "give {n} comma-separated numbers, e.g. {flag} {}",
                vec!["0.1"; n].join(",")
            ),
        ));
    }
    if let Some(bad) = v.iter().find(|x| !x.is_finite()) {
        return Err(Error::new(
            flag,
            format!("{} is not a finite number", crate::report::number(bad)),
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
    refuse_non_finite(&r, &model, &q, &qd)?;
    Ok(if json {
        r.to_json()
    } else {
        // The model prints at any state; say when no closed loop can run on it.
        let mut text = r.to_text(&model);
        text += &beyond_limits_notes(&model, &q, "--q", "the model is evaluated there anyway");
        if let Err(e) = model.check_task_rank() {
            text += &format!(
                "note: no closed loop runs on this robot: {}\n  fix: {}\n",
                e.problem, e.fix
            );
        }
        text
    })
}

/// Finite inputs can still overflow the model's f64 arithmetic (the bias
/// grows as q̇², eq. 1): a non-finite quantity is an error naming the flag
/// that produced it, never a NaN in the text or a null in the JSON. The
/// flag is found by evaluating again with the later inputs at zero: p, J, M
/// depend on q alone, h on q and q̇, τ and F on all three.
fn refuse_non_finite(r: &ModelReport, model: &Model, q: &[f64], qd: &[f64]) -> Result<()> {
    let non_finite = |r: &ModelReport| -> Vec<&'static str> {
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        [
            ("p", finite(&r.p)),
            ("J", r.j.iter().all(|row| finite(row))),
            ("M", r.m.iter().all(|row| finite(row))),
            ("h", finite(&r.h)),
            ("tau", finite(&r.tau)),
            ("F", finite(&r.f)),
        ]
        .into_iter()
        .filter_map(|(name, ok)| (!ok).then_some(name))
        .collect()
    };
    let bad = non_finite(r);
    if bad.is_empty() {
        return Ok(());
    }
    let zeros = vec![0.0; q.len()];
    let flag = if !non_finite(&ModelReport::at(model, q, &zeros, &zeros)).is_empty() {
        "--q"
    } else if !non_finite(&ModelReport::at(model, q, qd, &zeros)).is_empty() {
        "--qd"
    } else {
        "--qdd"
    };
    Err(Error::new(
        flag,
        format!(
            "its values are too large for the model's arithmetic: the result is not finite (in {}: beyond the range of 64-bit floats)",
            bad.join(", ")
        ),
        format!(
            "give {flag} values of a physical size, e.g. {flag} {}",
            vec!["0.1"; q.len()].join(",")
        ),
    ))
}

/// Positive finite number check for flags.
pub fn positive(flag: &str, v: f64, unit: &str) -> Result<f64> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(Error::new(
            flag,
            format!("{} is not a positive number of {unit}", crate::report::number(v)),
            format!("give a positive {flag} in {unit}"),
        ))
    }
}

/// Refuse a run into `dir` when it is one of the run directories a
/// comparison's or a suite's table beside it lists: that table would go on
/// describing a run that is no longer there (the comparison and its runs
/// are one set, README "Output directories"). Rerunning the comparison
/// (suite) replaces its runs together.
fn refuse_a_tables_run_directory(dir: &Path) -> Result<()> {
    // Through any symlink to the directory it names (a link to a listed
    // run directory wrote into it), and with a parent to name ("out", not "").
    let real = std::fs::canonicalize(dir).unwrap_or_else(|_| dir.to_path_buf());
    let (Some(parent), Some(name)) = (real.parent(), real.file_name().and_then(|n| n.to_str())) else {
        return Ok(());
    };
    let parent = if parent.as_os_str().is_empty() {
        Path::new(".")
    } else {
        parent
    };
    let tables = [
        (
            "comparison",
            "comparison.csv",
            crate::report::comparison::earlier_rows(&parent.join("comparison.csv")),
        ),
        (
            "robustness suite",
            "robustness.md",
            crate::report::robustness::earlier_rows(&parent.join("robustness.md")),
        ),
    ];
    for (what, file, rows) in tables {
        if rows.iter().any(|r| r == name) {
            return Err(Error::new(
                "output directory",
                format!(
                    "is the run directory \"{name}\" of the {what} in {} (its {file} lists it): a run of its own there would leave that table describing a run that is no longer there",
                    parent.display()
                ),
                format!("give the run a directory of its own (--out), or rerun the {what}, which replaces its runs together"),
            )
            .in_file(dir));
        }
    }
    Ok(())
}

/// Options of `compare --open-loop` and `compare --free-motion`.
#[derive(Debug, Clone)]
pub struct OpenLoopOptions {
    /// The robot's URDF file; both plants are built from it.
    pub urdf: PathBuf,
    /// Torque table (CSV with header `t,tau1,…,taun`, zero-order hold, first row
    /// at t = 0, torques in N·m or N); `None` uses the built-in multi-sine
    /// ([`TorqueProgram::multi_sine`]). Open loop only.
    pub torque_csv: Option<PathBuf>,
    /// Step of both plants (s).
    pub dt: f64,
    /// Engine substep counts per step; one table row each, the CSV is written
    /// for the last. Each must be ≥ 1.
    pub substeps: Vec<usize>,
    /// Simulated time (s).
    pub duration: f64,
    /// Output directory of `open_loop.csv`.
    pub out: PathBuf,
    /// Initial joint positions (rad or m, one per joint); `None` starts at half
    /// of each joint's upper limit (0 where it has none).
    pub q0: Option<Vec<f64>>,
    /// Initial joint velocities (rad/s or m/s); `None` is 0 in open loop and
    /// ±1.5 alternating by joint in free motion.
    pub qd0: Option<Vec<f64>>,
}

/// A note for each joint that `flag` (a joint vector `q`) puts beyond its
/// URDF limits, where the arm cannot go (its stops), saying what is done
/// there anyway (`then`); empty when every joint is within its limits.
fn beyond_limits_notes(model: &Model, q: &[f64], flag: &str, then: &str) -> String {
    let mut text = String::new();
    for (link, &qi) in model.chain.links.iter().zip(q) {
        let j = &link.joint;
        if !(j.lower..=j.upper).contains(&qi) {
            text += &format!(
                "note: {flag} puts joint \"{}\" at {}, beyond its URDF limits [{}, {}], where the arm cannot go (its stops); {then}\n",
                j.name,
                crate::report::number(qi),
                j.lower,
                j.upper
            );
        }
    }
    text
}

/// The notes of a plant comparison whose `--q0` starts beyond the limits:
/// both plants run there (the engine without its stops, as the analytic
/// plant has none), but no arm does.
fn start_beyond_limits(model: &Model, initial: &JointState) -> String {
    beyond_limits_notes(
        model,
        initial.q.as_slice(),
        "--q0",
        "both plants are compared there anyway (the engine without its stops, as the analytic plant has none)",
    )
}

fn validate_open_loop(o: &OpenLoopOptions) -> Result<(Model, JointState)> {
    positive("--dt", o.dt, "seconds")?;
    positive("--duration", o.duration, "seconds")?;
    crate::scenario::check_duration(("--duration", o.duration), ("--dt", o.dt))?;
    if o.substeps.is_empty() {
        return Err(Error::new(
            "--substeps",
            "no substep count given",
            "e.g. --substeps 1,2,4,8,16",
        ));
    }
    for &sub in &o.substeps {
        crate::scenario::check_substeps("--substeps", sub, "e.g. --substeps 1,2,4,8,16")?;
    }
    // Each count is one engine run and one row: a repeated one would print
    // the same row twice (as --alphas and --controllers refuse a repeat).
    if let Some((_, sub)) = o
        .substeps
        .iter()
        .enumerate()
        .find(|(k, s)| o.substeps[..*k].contains(s))
    {
        return Err(Error::new(
            "--substeps",
            format!(
                "{sub} is listed more than once: each substep count is one engine run and one row of the table"
            ),
            "give each count once, e.g. --substeps 1,2,4,8,16",
        ));
    }
    // Joint space only: the plants are compared on any number of joints
    // (the task-space law needs 2 or 3).
    let model = Model::joint_space(crate::model::urdf::load_chain(&o.urdf)?);
    let n = model.dof();
    let default_q0 = crate::sim::open_loop::default_start(&model);
    let initial = JointState {
        q: DVector::from_vec(match &o.q0 {
            Some(_) => joint_vector("--q0", o.q0.as_deref(), n)?,
            None => default_q0,
        }),
        qd: DVector::from_vec(joint_vector("--qd0", o.qd0.as_deref(), n)?),
    };
    Ok((model, initial))
}

/// The closing lines of `compare --open-loop` / `--free-motion` when a plant
/// diverged: the comparison failed, as a failed run does (exit code
/// [`EXIT_FAILED_RUN`]).
fn diverged_note(count: usize) -> String {
    format!(
        "\n{} diverged (above): nothing is measured on a plant whose state is not finite; the comparison failed (exit code {EXIT_FAILED_RUN})\n",
        crate::error::count(count, "plant run")
    )
}

/// `compare --open-loop`: both plants under one torque sequence, for each
/// substep count; writes `OUT/open_loop.csv` for the last one and returns the
/// printed table. A substep count at which a plant's state became
/// non-finite shows that divergence instead of numbers, and the outcome is
/// failed.
pub fn compare_open_loop(o: &OpenLoopOptions) -> Result<Outcome> {
    let (model, initial) = validate_open_loop(o)?;
    // Before the work: open_loop.csv beside a run's report (or a table)
    // would leave that directory describing two commands.
    crate::report::output::refuse_other_commands_outputs(&o.out, "compare --open-loop")?;
    let program = match &o.torque_csv {
        Some(p) => TorqueProgram::from_csv(p, model.dof())?,
        None => TorqueProgram::multi_sine(&model, initial.q.as_slice()),
    };
    let source = match &o.torque_csv {
        Some(p) => format!("torque table {}", p.display()),
        None => "built-in multi-sine torque".to_string(),
    };
    let mut s = start_beyond_limits(&model, &initial);
    s += &format!(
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
    let mut diverged = 0;
    for &sub in &o.substeps {
        let spec = OpenLoopSpec {
            dt: o.dt,
            substeps: sub,
            duration: o.duration,
            initial: initial.clone(),
        };
        let r = open_loop::run(&model, &program, &spec)?;
        s += &match &r.diverged {
            Some(d) => {
                diverged += 1;
                format!("{sub:>9} {d}\n")
            }
            None => format!(
                "{:>9} {:>14.4e} {:>10.4e} |                                 {}\n",
                sub,
                r.max_q_diff,
                r.max_q_diff * sub as f64,
                r.growth
                    .iter()
                    .map(|(_, d)| format!("{d:>10.3e}"))
                    .collect::<Vec<_>>()
                    .join(" ")
            ),
        };
        last = Some(r);
    }
    let r = last.expect("at least one substep count");
    let path = o.out.join("open_loop.csv");
    crate::report::open_loop_csv::write_csv(&r, model.dof(), &path)?;
    s += &format!("\nwrote {} (substeps = {}", path.display(), r.substeps);
    s += &match &r.diverged {
        Some(d) => format!(
            "; its rows end at t = {:.4} s, the last sample before it: the {d})\n",
            r.t.last().copied().unwrap_or(0.0)
        ),
        None => ")\n".to_string(),
    };
    if diverged > 0 {
        s += &diverged_note(diverged);
    }
    Ok(Outcome {
        text: s,
        failed: diverged > 0,
    })
}

/// `compare --free-motion`: energy drift of τ = 0 motion on both plants. A
/// plant whose state became non-finite shows that divergence instead of a
/// drift, and the outcome is failed.
pub fn compare_free_motion(o: &OpenLoopOptions) -> Result<Outcome> {
    let (model, mut initial) = validate_open_loop(o)?;
    if o.qd0.is_none() {
        // Default: a brisk free motion, 1.5 rad/s (or m/s) on every joint, alternating sign.
        initial.qd = DVector::from_fn(model.dof(), |i, _| if i % 2 == 0 { 1.5 } else { -1.5 });
    }
    // The drift is relative to K(0) (see EnergyDrift): at rest, or where
    // K(0) overflows, it is undefined.
    let k0 = model.kinetic_energy(initial.q.as_slice(), initial.qd.as_slice());
    if !(k0.is_finite() && k0 > 0.0) {
        let problem = if k0 == 0.0 {
            "the arm starts at rest".to_string()
        } else {
            format!("the initial kinetic energy K(0) = {k0} J is not a finite positive number")
        };
        return Err(Error::new(
            "--qd0",
            format!("{problem}: the energy drift is relative to K(0), so it is undefined"),
            "give a moderate nonzero --qd0, e.g. --qd0 1.5,-1.5 (the default)",
        ));
    }
    let mut s = start_beyond_limits(&model, &initial);
    s += &format!(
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
    let mut diverged = 0;
    for &sub in &o.substeps {
        for d in open_loop::free_motion_drift(&model, &initial, o.dt, sub, o.duration)? {
            if d.plant == "analytic" && sub != o.substeps[0] {
                continue; // the analytic plant does not depend on the engine's substeps
            }
            s += &format!("{:>9} {:>9} {:>14.6} ", d.plant, d.substeps, d.initial_kinetic);
            s += &match &d.diverged {
                Some(why) => {
                    diverged += 1;
                    format!("{}\n", why.failure.headline())
                }
                None => format!("{:>16.4e} {:>16.4e}\n", d.final_relative, d.max_relative),
            };
        }
    }
    if diverged > 0 {
        s += &diverged_note(diverged);
    }
    Ok(Outcome {
        text: s,
        failed: diverged > 0,
    })
}

/// Flags of a run that override scenario fields.
#[derive(Debug, Clone, Default)]
pub struct RunOverrides {
    /// `--urdf`: another robot than the scenario's, on its default circle
    /// (see [`run_scenario`]).
    pub urdf: Option<PathBuf>,
    /// `--tool`: the link whose origin is the tool point (replaces plant.tool,
    /// before the default circle of `--urdf` is chosen).
    pub tool: Option<String>,
    /// `--plant`: replaces the scenario's plant kind (DESIGN §6).
    pub plant: Option<crate::scenario::PlantKind>,
    /// `--duration`: simulated time (s).
    pub duration: Option<f64>,
    /// `--out`: the run's output directory.
    pub out: Option<PathBuf>,
    /// `--seed`: replaces the scenario's seed of every random quantity of the
    /// run (sensor noise, random forces).
    pub seed: Option<u64>,
    /// `--substeps`: plant substeps per control period (≥ 1).
    pub substeps: Option<usize>,
    /// `--no-plots`: write no SVG plots.
    pub no_plots: bool,
}

/// The scenario a run without `--scenario` starts from.
pub const DEFAULT_SCENARIO: &str = "scenarios/default.toml";

/// [`DEFAULT_SCENARIO`]'s text, built in: a run with `--urdf` of the user's
/// own robot outside the project's root (no `scenarios/` there) starts from
/// it, as from the project's root.
const DEFAULT_SCENARIO_TEXT: &str = include_str!("../scenarios/default.toml");

/// The scenario of a run before the other flags: `scenario` if given;
/// without it [`DEFAULT_SCENARIO`], which with `--urdf` of another robot than
/// its own becomes its conditions on that robot's default circle
/// ([`crate::workspace`]). Also returns the line saying which path was chosen.
/// The scenario's values are not yet validated: the caller sets its flags'
/// fields, then calls [`crate::scenario::Scenario::validate`] (a flag
/// overrides a field, even one the file got wrong).
pub fn run_scenario(
    scenario: Option<&Path>,
    urdf: Option<&Path>,
) -> Result<(crate::scenario::Scenario, String)> {
    run_scenario_with_tool(scenario, urdf, None)
}

/// [`run_scenario`] with `tool` (`--tool`) as the scenario's `plant.tool`,
/// set before `--urdf`'s default circle is chosen on that tool point.
pub fn run_scenario_with_tool(
    scenario: Option<&Path>,
    urdf: Option<&Path>,
    tool: Option<&str>,
) -> Result<(crate::scenario::Scenario, String)> {
    use crate::scenario::Scenario;
    let path = scenario.unwrap_or(Path::new(DEFAULT_SCENARIO));
    // Another robot's default conditions need only the default's text.
    let built_in = scenario.is_none() && urdf.is_some() && !path.exists();
    let mut sc = if built_in {
        Scenario::parse_unvalidated(DEFAULT_SCENARIO_TEXT)?
    } else {
        Scenario::load_unvalidated(path)?
    };
    if let Some(t) = tool {
        sc.plant.tool = Some(t.to_string());
    }
    let same = |a: &Path, b: &Path| match (a.canonicalize(), b.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => a == b,
    };
    let choice = match (scenario, urdf) {
        // The built-in text's robots/scara.urdf names no file here: any
        // URDF given gets its own circle (a file of that name may be any robot).
        (None, Some(u)) if built_in || !same(u, &sc.plant.urdf) => {
            crate::workspace::adapt_default(&mut sc, u).map_err(|e| {
                if tool.is_some() {
                    tool_flag_error(e, u)
                } else {
                    e.in_file(u)
                }
            })?
        }
        _ => format!("scenario {}: the path and conditions it defines", path.display()),
    };
    if let Some(u) = urdf {
        sc.plant.urdf = u.to_path_buf();
    }
    Ok((sc, choice))
}

/// A URDF's error about the tool link `--tool` named, as the flag's error
/// (with a fix that names the flag); any other error is the URDF's.
fn tool_flag_error(e: Error, urdf: &Path) -> Error {
    if e.field == "tool link" {
        Error::new("--tool", e.problem, e.fix.replace("[plant] tool", "--tool"))
    } else {
        e.in_file(urdf)
    }
}

/// `tsm-testbed [run]`: load the scenario (or the default conditions on
/// `--urdf`'s own workspace), apply the flags, run, write the report as the
/// run goes; `failed` when the run's status is failed.
pub fn run(scenario: Option<&Path>, o: &RunOverrides, quiet: bool) -> Result<Outcome> {
    use crate::sim::closed_loop::Setup;
    let (mut sc, choice) = run_scenario_with_tool(scenario, o.urdf.as_deref(), o.tool.as_deref())?;
    let scenario_path = scenario.unwrap_or(Path::new(DEFAULT_SCENARIO));
    if let Some(p) = o.plant {
        sc.plant.kind = p;
    }
    if let Some(d) = o.duration {
        sc.duration = positive("--duration", d, "seconds")?;
    }
    if let Some(s) = o.seed {
        sc.seed = s;
    }
    if let Some(s) = o.substeps {
        crate::scenario::check_substeps("--substeps", s, "e.g. --substeps 4")?;
        sc.plant.substeps = s;
    }
    if let Some(out) = &o.out {
        sc.output.dir = Some(out.clone());
    }
    if o.no_plots {
        sc.output.plots = false;
    }
    let given = [
        ("duration", "--duration", o.duration.is_some()),
        ("output.dir", "--out", o.out.is_some()),
    ];
    sc.validate()
        .map_err(|e| flag_or_file(e, &given, scenario_path))?;
    println!("{choice}");
    for note in sc.notes() {
        println!("note: {note}");
    }
    let dir = sc.output_dir();
    crate::report::output::refuse_other_commands_outputs(&dir, "run")?;
    refuse_a_tables_run_directory(&dir)?;
    let flags = [
        ("plant.tool", "--tool", o.tool.is_some()),
        ("plant.urdf", "--urdf", o.urdf.is_some()),
    ];
    let setup =
        Setup::new(&sc).map_err(|e| earlier_outputs_noted(flag_or_file(e, &flags, scenario_path), &dir))?;
    let mut bar =
        crate::report::progress::Progress::new(&format!("{} ({:?} plant)", sc.name, sc.plant.kind), quiet);
    // The report and the bar both watch the rows as the loop goes.
    // Whatever fails from here on (a full disk, an unwritable file), the
    // report's files move into place together or not at all.
    let kept = |e: Error| earlier_outputs_noted(e, &dir);
    let report = crate::report::run_report::RunReport::start(&dir, &setup, sc.output.plots).map_err(kept)?;
    let progress = crate::report::progress::RunProgress {
        bar: &mut bar,
        duration: sc.duration,
    };
    let mut sinks = (report, progress);
    let run = crate::sim::closed_loop::run_setup(&setup, &mut sinks, &mut |_| {}).map_err(kept)?;
    let (report, _) = sinks;
    let table = report.finish(&setup, &run).map_err(kept)?.table;
    bar.finish();
    let mut text = format!("{table}  outputs in {}/\n", dir.display());
    if !run.status.is_ok() {
        text += &format!(
            "  the run failed (exit code {EXIT_FAILED_RUN}); its outputs are whole, with status \"failed\" in summary.json\n"
        );
    }
    Ok(Outcome {
        text,
        failed: !run.status.is_ok(),
    })
}

/// A scenario's error at a field that a flag set is the flag's error, not
/// the file's: `given` pairs each field with its flag and whether it was given.
fn flag_or_file(e: Error, given: &[(&str, &str, bool)], file: &Path) -> Error {
    match given.iter().find(|(field, _, set)| *set && e.field == *field) {
        // The fix names the flag too ("name a link … as --tool", not "as
        // [plant] tool": the flag overrides whatever the file says).
        Some((field, flag, _)) => {
            let in_file = format!(
                "[{}] {}",
                field.split('.').next().unwrap_or(field),
                field.rsplit('.').next().unwrap_or(field)
            );
            Error::new(*flag, e.problem, e.fix.replace(&in_file, flag))
        }
        None => e.in_file(file),
    }
}

/// `e`, with a note when the output directory `dir` still holds an earlier
/// run's outputs: a run refused at set-up, or whose outputs could not all
/// be written, leaves nothing of its own (`report::output::OutputSet`), and
/// the files left there — a summary.json with its status among them — are
/// not this run's.
fn earlier_outputs_noted(e: Error, dir: &Path) -> Error {
    crate::report::output::earlier_outputs_noted(
        e,
        dir,
        "run",
        &["summary.json"],
        "its summary.json and status",
    )
}

/// The online data of one α run of `finite-time`: the decades of the error
/// envelope, ‖e‖ for the overlay, and max ‖e‖ over the last quarter.
struct FiniteTimeTrace {
    decades: crate::report::convergence::DecadeClocks,
    error: crate::report::run_plots::Trace,
    /// First row of the last quarter of a full run, and the row count so far.
    quarter_from: usize,
    seen: usize,
    floor: f64,
    /// The plant's limits as `run` watches them, for the same warnings.
    limits: crate::report::plant_limits::PlantLimitsMeter,
}

impl crate::sim::closed_loop::RowSink for FiniteTimeTrace {
    fn row(&mut self, r: &crate::sim::closed_loop::LogRow) -> Result<()> {
        let e = r.e.norm();
        self.limits.push(r);
        self.decades.push(r.t, e);
        self.error.push(r.t, e);
        if self.seen >= self.quarter_from {
            self.floor = self.floor.max(e);
        }
        self.seen += 1;
        Ok(())
    }
}

/// Which scenario a command runs: `scenario`, or without it the default
/// scenario — on `urdf`'s own default conditions when that names another
/// robot — with `tool` as its tool link ([`run_scenario_with_tool`]).
#[derive(Debug, Clone, Copy)]
pub struct ScenarioChoice<'a> {
    /// `--scenario`.
    pub scenario: Option<&'a Path>,
    /// `--urdf`.
    pub urdf: Option<&'a Path>,
    /// `--tool`.
    pub tool: Option<&'a str>,
}

/// `tsm-testbed finite-time`: the scenario (chosen as [`run_scenario`]
/// chooses it) once per α on one plant; prints the time the error envelope
/// spends in each decade and writes an overlay of log ‖e‖ (DESIGN §5: finite
/// time shown, not claimed). A failed run shows its failure, no floor, and
/// the decades its envelope crossed, held to the end or not; `failed` if any
/// run failed.
pub fn finite_time(
    choice: ScenarioChoice<'_>,
    alphas: &[f64],
    plant: crate::scenario::PlantKind,
    dt: Option<f64>,
    out: &Path,
    quiet: bool,
) -> Result<Outcome> {
    use crate::report::output::OutputSet;
    use crate::report::plot::Figure;
    use crate::sim::closed_loop;
    let ScenarioChoice { scenario, urdf, tool } = choice;
    let scenario_path = scenario.unwrap_or(Path::new(DEFAULT_SCENARIO));
    let (base, choice) = run_scenario_with_tool(scenario, urdf, tool)?;
    if let Some(dt) = dt {
        positive("--dt", dt, "seconds")?;
    }
    // A NaN α would fail the gains' check as "controller.alpha", a field of
    // the scenario file: it is the flag's.
    if let Some(a) = alphas.iter().find(|a| !a.is_finite()) {
        return Err(Error::new(
            "--alphas",
            format!("α = {a} is not a number in (0, 1]"),
            "give exponents in (0, 1], e.g. --alphas 0.9,1",
        ));
    }
    // Each α is one run, one curve and one row of the tables: a repeated α
    // would run the same law twice (as `compare` refuses a repeated name).
    if let Some((_, a)) = alphas.iter().enumerate().find(|(k, a)| alphas[..*k].contains(a)) {
        return Err(Error::new(
            "--alphas",
            format!("α = {a} is given more than once: each α is one run and one row of the tables"),
            "give each α once, e.g. --alphas 0.9,1",
        ));
    }
    crate::report::output::refuse_other_commands_outputs(out, "finite-time")?;
    check_writable(out)?;
    let mut fig = Figure::new(
        format!("{}: finite time (α < 1) against exponential (α = 1)", base.name),
        "t (s)",
        "E(t) = max over τ ≥ t of ‖e(τ)‖ (m)",
    )
    .with_log_y();
    let mut s = format!("{choice}\n");
    let mut failed = false;
    // Two markdown tables: each α's verdict (the run status, computed once
    // by the loop) and floor, then the decades.
    let mut status_md =
        String::from("| α | status | floor: max ‖e‖ over the last quarter (m) |\n|---|---|---|\n");
    let mut md = String::from("| α | decade (m) | time in decade (s) |\n|---|---|---|\n");
    let mut warnings_md = String::new();
    // Every α's scenario and set-up first, so a bad α or --dt is refused
    // before any run spends time.
    let mut setups = Vec::new();
    for &alpha in alphas {
        let mut sc = base.clone();
        sc.controller
            .finite_time_mut()
            .ok_or_else(|| {
                crate::error::Error::new(
                    "controller.kind",
                    "finite-time compares α of the finite-time law",
                    "pass a scenario with kind = \"finite_time\"",
                )
                .in_file(scenario_path)
            })?
            .alpha = alpha;
        sc.plant.kind = plant;
        if let Some(dt) = dt {
            sc.plant.dt = dt;
        }
        // A value that came from a flag is the flag's error, not the file's.
        let attribute = |mut e: Error| {
            if e.field.starts_with("controller.alpha") {
                let problem = if e.problem.contains(&format!("α = {alpha}")) {
                    e.problem
                } else {
                    format!("α = {alpha}: {}", e.problem)
                };
                return Error::new("--alphas", problem, e.fix);
            }
            if let Some(dt) = dt {
                if e.field == "plant.dt" {
                    return Error::new("--dt", e.problem, e.fix);
                }
                // A duration that is no whole number of --dt steps: the
                // flag's to change (the scenario's own dt it replaces, and a
                // duration edited for --dt would no longer fit that dt).
                if e.field == "duration" {
                    // At most the 10⁸ steps a run may take.
                    let steps = (sc.duration / dt).round().clamp(1.0, 1e8);
                    return Error::new(
                        "--dt",
                        format!("{} (at --dt {})", e.problem, crate::report::number(dt)),
                        format!(
                            "give a --dt that divides duration = {} s, e.g. --dt {}",
                            sc.duration,
                            crate::scenario::twelve_digits(sc.duration / steps)
                        ),
                    );
                }
                e.problem += &format!(" (at --dt {})", crate::report::number(dt));
            }
            flag_or_file(e, &[("plant.tool", "--tool", tool.is_some())], scenario_path)
        };
        sc.validate().map_err(attribute)?;
        setups.push((alpha, closed_loop::Setup::new(&sc).map_err(attribute)?));
    }
    for (alpha, setup) in &setups {
        let (alpha, sc) = (*alpha, &setup.scenario);
        let rows = closed_loop::instants(sc);
        let trace = FiniteTimeTrace {
            decades: crate::report::convergence::DecadeClocks::new(1e-2),
            error: crate::report::run_plots::Trace::new(rows),
            quarter_from: rows - rows / 4,
            seen: 0,
            floor: 0.0,
            limits: crate::report::plant_limits::PlantLimitsMeter::new(setup),
        };
        let mut bar = crate::report::progress::Progress::new(&format!("α = {alpha}"), quiet);
        let progress = crate::report::progress::RunProgress {
            bar: &mut bar,
            duration: sc.duration,
        };
        let mut sinks = (trace, progress);
        let run =
            closed_loop::run_setup(setup, &mut sinks, &mut |_| {}).map_err(|e| e.in_file(scenario_path))?;
        let (trace, _) = sinks;
        bar.finish();
        let ok = run.status.is_ok();
        failed |= !ok;
        s += &format!(
            "α = {alpha}{}\n",
            if ok {
                String::new()
            } else {
                format!(" (FAILED: {})", run.status.reason())
            }
        );
        let tag = if ok { "" } else { " (failed run)" };
        // An ok run's decades stop at the last level it was seen to settle
        // below (its floor); a failed run has no floor, and its decades are
        // those its envelope crossed, as its status line says (the α = 1 run
        // that failed below 1e-3 m "only since t = 0.978 s" was "none
        // crossed", its 1e-2 → 1e-3 decade dropped for want of the hold).
        let decades = if ok {
            trace.decades.decades()
        } else {
            trace.decades.crossed()
        };
        for d in &decades {
            s += &format!("  {:.0e} → {:.0e} m: {:.3} s\n", d.from, d.to, d.duration);
            md += &format!(
                "| {alpha}{tag} | {:.0e} → {:.0e} | {:.3} |\n",
                d.from, d.to, d.duration
            );
        }
        if decades.is_empty() {
            md += &format!("| {alpha}{tag} | none crossed | — |\n");
        }
        // The run's warnings, as `run` prints them under its table.
        let run_warnings: Vec<String> = crate::report::run_report::rho_warning(setup)
            .into_iter()
            .chain(crate::report::run_report::chatter_warning(setup, &run))
            .chain(trace.limits.finish(&run).warnings())
            .chain(setup.setup_warnings.iter().cloned())
            .collect();
        for w in &run_warnings {
            s += &format!("  WARNING: {w}\n");
            warnings_md += &format!("* α = {alpha}: {w}\n");
        }
        let status = run.status.text().replace('|', "\\|");
        if ok {
            s += &format!("  floor (max ‖e‖ over the last quarter): {:.2e} m\n", trace.floor);
            status_md += &format!("| {alpha} | {status} | {:.2e} |\n", trace.floor);
        } else {
            s += "  floor: none (a failed run has no error floor)\n";
            status_md += &format!("| {alpha} | {status} | none (a failed run has no floor) |\n");
        }
        // The envelope E(t), the quantity the decade argument rests on (the
        // trace keeps each column's maximum, so its envelope is exact there),
        // with the decade times in its legend entry.
        let times: Vec<String> = decades.iter().map(|d| format!("{:.3}", d.duration)).collect();
        let mut envelope = trace.error.series(format!(
            "E(t), α = {alpha}{}: decades {} s",
            if ok { "" } else { " (FAILED)" },
            times.join(", ")
        ));
        envelope.y = crate::report::convergence::envelope(&envelope.y);
        fig.push(envelope);
    }
    // The plot, the table and their page move into place together.
    let path = out.join("finite_time.svg");
    let mut set = OutputSet::new();
    set.refuse_others_at_commit(out, "finite-time");
    set.write(&path, fig.to_svg().as_bytes())?;
    if !warnings_md.is_empty() {
        warnings_md = format!("\nWarnings:\n\n{warnings_md}");
    }
    set.write(
        &out.join("decades.md"),
        format!("{status_md}\n{md}{warnings_md}").as_bytes(),
    )?;
    crate::report::html::write_files_page(
        &mut set,
        out,
        "finite time",
        &["decades.md"],
        &["finite_time.svg"],
    )?;
    set.commit()?;
    s += &format!(
        "wrote {}, {} and {}\n",
        path.display(),
        out.join("decades.md").display(),
        out.join("report.html").display()
    );
    Ok(Outcome { text: s, failed })
}

/// Check a file can be created in `dir` (created for the check if needed),
/// before any run spends time on outputs it could not keep.
pub fn check_writable(dir: &Path) -> Result<()> {
    // A partial file created and dropped, `.write-check.PID.partial`:
    // nothing is committed, so the directory is left as it was (one this
    // check created is removed again), and a later error or interrupt of
    // the command still leaves nothing of it behind. Named by the process,
    // as every partial is: two runs checking one directory at once do not
    // remove each other's probe.
    crate::report::output::AtomicFile::create(&dir.join("write-check")).map(drop)
}

/// Options of `compare --controllers` and `compare --plants`.
#[derive(Debug, Clone)]
pub struct CompareOptions {
    /// The scenario every preset runs on (TOML); None: as `run` chooses it
    /// ([`run_scenario`]: the default scenario, or with `urdf` of another
    /// robot its conditions on that robot's default circle).
    pub scenario: Option<PathBuf>,
    /// The plant's URDF, as `run --urdf` (overrides the scenario's plant.urdf).
    pub urdf: Option<PathBuf>,
    /// The tool link, as `run --tool` (overrides the scenario's plant.tool).
    pub tool: Option<String>,
    /// Preset names ([`crate::compare::PRESET_NAMES`]); `--plants` defaults to `scenario`.
    pub controllers: Option<Vec<String>>,
    /// Each controller on the analytic and on the engine plant.
    pub plants: bool,
    /// Grid-search the baselines' gains first (see [`crate::compare::tune`]).
    pub tune: bool,
    /// Output directory; default `out/compare-<scenario name>`, or
    /// `out/compare-plants-<scenario name>` with [`plants`](Self::plants).
    pub out: Option<PathBuf>,
    /// Simulated time (s); replaces the scenario's.
    pub duration: Option<f64>,
    /// Write no SVG plots.
    pub no_plots: bool,
    /// No progress bar.
    pub quiet: bool,
}

/// `compare --controllers` / `compare --plants`: run the presets on one
/// scenario, write each run and the comparison, return the printed report.
pub fn compare_controllers(o: &CompareOptions) -> Result<String> {
    use crate::compare;
    use crate::report::comparison;
    use crate::scenario::ControllerKind;
    let start = std::time::Instant::now();
    // `run`'s choice of scenario; its line is not printed: an adapted
    // default's description, in the heading below, already says the same.
    let (mut sc, _) = run_scenario_with_tool(o.scenario.as_deref(), o.urdf.as_deref(), o.tool.as_deref())?;
    // A --tool the robot refuses would refuse every row (exit 0, no fix):
    // it is the flag's error, before anything runs.
    if o.tool.is_some() {
        crate::model::Model::from_urdf(&sc.plant.urdf, sc.plant.tool.as_deref())
            .and_then(|m| m.check_task_rank())
            .map_err(|e| tool_flag_error(e, &sc.plant.urdf))?;
    }
    let scenario_path = o.scenario.as_deref().unwrap_or(Path::new(DEFAULT_SCENARIO));
    if let Some(d) = o.duration {
        sc.duration = positive("--duration", d, "seconds")?;
    }
    let given = [("duration", "--duration", o.duration.is_some())];
    sc.validate()
        .map_err(|e| flag_or_file(e, &given, scenario_path))?;
    // The gain search ranks by the error floor after STEADY_FROM: a run
    // that ends by then has none, and every grid row would tie.
    let steady_from = crate::sim::metrics::STEADY_FROM;
    if o.tune && sc.duration <= steady_from {
        let problem = format!(
            "{} s is too short to tune: the gain search ranks gains by max ‖e‖ after {steady_from} s",
            sc.duration
        );
        let fix = format!("run longer than {steady_from} s with --tune, e.g. --duration 4");
        return Err(match o.duration {
            Some(_) => Error::new("--duration", problem, fix),
            None => Error::new("duration", problem, fix).in_file(scenario_path),
        });
    }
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
    let dir = o.out.clone().unwrap_or_else(|| {
        PathBuf::from("out").join(if o.plants {
            format!("compare-plants-{}", sc.name)
        } else {
            format!("compare-{}", sc.name)
        })
    });
    crate::report::output::refuse_other_commands_outputs(&dir, "compare")?;
    check_writable(&dir)?;
    // The scenario's own notes (`run` prints them too), then the tuning's.
    let mut notes: String = sc.notes().iter().map(|n| format!("note: {n}\n")).collect();
    let mut runs = 0;
    if o.tune {
        // The torque budget: the first finite-time preset's peak on this scenario.
        let reference = presets
            .iter()
            .find(|p| p.spec.kind() == ControllerKind::FiniteTime)
            .ok_or_else(|| {
                Error::new(
                    "--tune",
                    "no finite-time preset to set the torque budget",
                    "add one to --controllers, e.g. --controllers default,computed_torque --tune",
                )
            })?;
        let run =
            compare::run_spec(&sc, &reference.spec, sc.plant.kind).map_err(|e| e.in_file(scenario_path))?;
        runs += 1;
        if !run.status.is_ok() {
            return Err(Error::new(
                "--tune",
                format!(
                    "the reference \"{}\" failed: {}",
                    reference.name,
                    run.status.reason()
                ),
                "tune on a scenario the finite-time law runs",
            ));
        }
        let budget = compare::BUDGET_FACTOR * run.metrics.max_abs_tau;
        notes += &format!(
            "## Gain search\n\nEach baseline's grid is run on this scenario; the winner is the least max ‖e‖ after 2 s among runs that did not fail (no NaN, no divergence, no torque beyond the URDF effort limits, not off the path) and whose peak |τ| ≤ {} × the peak of `{}` ({:.3} N·m) = {budget:.3} N·m.\n\n",
            compare::BUDGET_FACTOR,
            reference.name,
            run.metrics.max_abs_tau
        );
        for p in presets.iter_mut() {
            if p.spec.kind() == ControllerKind::FiniteTime {
                continue;
            }
            let search = compare::tune(&sc, p.spec.kind(), budget, o.quiet);
            runs += search.candidates.len();
            notes += &comparison::search_table(&search);
            notes += "\n";
            if let Some(g) = search.winner_gains() {
                p.spec = crate::scenario::ControllerSpec::baseline(g);
                p.about = format!("{}, gains from this search", p.spec.kind().name());
            } else {
                p.about += " (search found no admissible gains: preset gains kept)";
            }
        }
    }
    let plots = !o.no_plots && sc.output.plots;
    // Every run's report and the comparison's own files are one set: on an
    // error or an interrupt none is in place, so `dir` never holds this
    // comparison's runs beside an earlier one's table.
    let noted = |e| {
        crate::report::output::earlier_outputs_noted(
            e,
            &dir,
            "comparison",
            &["comparison.md", "comparison.csv"],
            "its comparison.md, comparison.csv and per-run directories",
        )
    };
    let mut outputs = crate::report::output::OutputSet::new();
    outputs.refuse_others_at_commit(&dir, "compare");
    let entries =
        compare::run_all(&sc, &presets, o.plants, &dir, plots, o.quiet, &mut outputs).map_err(noted)?;
    // A refused row writes no run: its directory is not kept.
    let kept: Vec<PathBuf> = entries
        .iter()
        .filter(|e| e.outcome.is_ok())
        .map(|e| dir.join(&e.label))
        .collect();
    let earlier = comparison::earlier_rows(&dir.join("comparison.csv"));
    outputs.remove_earlier_runs_on_commit(&dir, &earlier, &kept, &crate::report::run_report::is_run_file);
    // A scenario whose set-up refuses every row is bad input, as for `run`
    // (exit 2, the error naming the file and field), not a table of
    // refusals; a row refused alone (an inverse-J law at a singular start)
    // stays a row.
    if let Some(Err(first)) = entries.first().map(|e| &e.outcome)
        && entries.iter().all(|e| e.outcome.is_err())
    {
        let given = [("duration", "--duration", o.duration.is_some())];
        return Err(noted(flag_or_file(first.clone(), &given, scenario_path)));
    }
    runs += entries.len();
    let command = format!(
        "tsm-testbed compare {}--controllers {}{}{}{}{}{}",
        if o.plants { "--plants " } else { "" },
        names.join(","),
        o.scenario
            .as_ref()
            .map_or(String::new(), |p| format!(" --scenario {}", p.display())),
        o.urdf
            .as_ref()
            .map_or(String::new(), |u| format!(" --urdf {}", u.display())),
        o.tool.as_ref().map_or(String::new(), |t| format!(" --tool {t}")),
        o.duration.map_or(String::new(), |d| format!(" --duration {d}")),
        if o.tune { " --tune" } else { "" }
    );
    let heading = format!(
        "# {} on scenario \"{}\"\n\n{}`{command}` — plant: {}, {} s at dt = {} s × {} substeps; disturbances: {}.",
        if o.plants {
            "Plants compared"
        } else {
            "Controllers compared"
        },
        sc.name,
        // A scenario without a description gets no empty paragraph.
        if sc.description.is_empty() {
            String::new()
        } else {
            format!("{}\n\n", sc.description)
        },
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
    let table = comparison::write(&mut outputs, &dir, &heading, &entries, &notes, plots).map_err(noted)?;
    outputs.commit().map_err(noted)?;
    Ok(format!(
        "{heading}\n\n{}\n{table}\n{notes}{runs} runs in {:.1} s; outputs in {}/ (comparison.md, comparison.csv, per-run directories)\n",
        comparison::preset_lines(&entries),
        start.elapsed().as_secs_f64(),
        dir.display()
    ))
}

/// On Ctrl-C (SIGINT), SIGTERM or SIGHUP (a job scheduler's or `timeout`'s
/// stop): remove the output files still being written (they would be
/// half-written: `report::output`), say what is left — or, with `then`, how
/// to continue — and end the process with exit code 130 (128 + SIGINT, as
/// shells expect; the handler cannot tell the three signals apart). For sweeps: every finished case is
/// already flushed to the CSV, and `--resume` cuts a torn last line, so
/// stopping mid-row loses only the cases still running.
pub fn on_interrupt(then: Option<String>) {
    // Without a handler (it cannot be installed twice) Ctrl-C still stops
    // the process; only the clean-up and the hint are lost.
    let _ = ctrlc::set_handler(move || {
        use std::io::Write;
        let removed = crate::report::output::remove_partials();
        // Read after the removal, which stops every later commit: whether
        // any file of this command is in place, now and for good.
        let written = crate::report::output::anything_committed();
        // Not eprintln!: it panics when stderr is gone (a closed pipe, a
        // parent that died), and a panic here would end this handler's
        // thread before the exit below: the process would ignore the signal.
        let _ = match &then {
            Some(then) => writeln!(std::io::stderr(), "\ninterrupted; to continue: {then}"),
            // Run, compare and robustness commit their outputs once, at the
            // end: interrupted before it, they wrote nothing.
            None if !written => writeln!(
                std::io::stderr(),
                "\ninterrupted: {} removed; note: nothing of this command was written: its output directory is as it was before it",
                crate::error::count(removed, "unfinished output file")
            ),
            None => writeln!(
                std::io::stderr(),
                "\ninterrupted: {} removed; every output file in place is whole (files this command had not finished are absent, or still those of an earlier run)",
                crate::error::count(removed, "unfinished output file")
            ),
        };
        std::process::exit(130);
    });
}
