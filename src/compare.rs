//! Comparisons on one scenario (DESIGN §5): named controller presets run on
//! the same plant, path, mismatch and disturbances, and the gain search that
//! tunes the baselines at equal actuator budget.
//!
//! ```text
//!   scenario ──┬── preset a ──▶ run ──▶ Metrics ─┐
//!              ├── preset b ──▶ run ──▶ Metrics ─┼──▶ report::comparison (table, plots)
//!              └── …                             ┘
//!   tune: for each baseline kind, grid of gains ──▶ runs ──▶ least error floor
//!         subject to peak |τ| ≤ 1.5 × the finite-time law's peak and no failure
//! ```

use crate::control::BaselineGains;
use crate::error::{Error, Result};
use crate::report::output::OutputSet;
use crate::report::progress::Progress;
use crate::report::run_plots::RunTraces;
use crate::report::run_report::RunReport;
use crate::scenario::{ControllerKind, ControllerSpec, FiniteTimeSpec, LawPreset, PlantKind, Scenario};
use crate::sim::closed_loop::{self, Setup};
use crate::sim::metrics::Metrics;
use crate::sim::status::RunStatus;
use std::path::Path;

/// A named controller configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct Preset {
    /// The name `compare --controllers` takes (see [`PRESET_NAMES`]).
    pub name: String,
    /// One line: what it is.
    pub about: String,
    /// The controller configuration the preset runs.
    pub spec: ControllerSpec,
}

/// The finite-time law's built-in configuration with the default scenario's
/// poles: `preset` recommended (= scenarios/default.toml) or paper (= scenarios/paper.toml).
fn finite_time(preset: LawPreset) -> ControllerSpec {
    ControllerSpec::FiniteTime(FiniteTimeSpec::preset(preset, 8.0))
}

/// The baselines' gains: the winners of
/// `compare --controllers default,paper,alpha1,computed_torque,transpose_pd,sliding_mode
/// --scenario scenarios/comparison.toml --tune` (the default scenario with
/// viscous friction 2 N·m·s/rad in the plant; least max ‖e‖ after 2 s at peak
/// |τ| ≤ 1.5 × the `default` law's peak); the search is in docs/comparison.md.
pub const TUNED_COMPUTED_TORQUE: BaselineGains = BaselineGains::ComputedTorque { kp: 36.0, kd: 12.0 };
/// Winner of the same search for `transpose_pd` (kp N/m, kd N·s/m).
pub const TUNED_TRANSPOSE_PD: BaselineGains = BaselineGains::TransposePd { kp: 200.0, kd: 15.0 };
/// Winner of the same search for `sliding_mode` (Λ 1/s, k m/s², φ m/s).
pub const TUNED_SLIDING_MODE: BaselineGains = BaselineGains::SlidingMode {
    lambda: 5.0,
    k: 2.0,
    phi: 0.002,
};
/// Winner of the same search for `pid_computed_torque` (the error polynomial
/// (s + 4)³, a_I = 0.5 m/s²), with that kind added to the command's list.
pub const TUNED_PID_COMPUTED_TORQUE: BaselineGains = BaselineGains::PidComputedTorque {
    kp: 48.0,
    kd: 12.0,
    ki: 64.0,
    i_max: 0.5,
};
/// Levant's gains for L = 10 m/s³: k1 = 1.5 √10, k2 = 1.1 × 10.
pub const TUNED_SUPER_TWISTING: BaselineGains = BaselineGains::SuperTwisting {
    lambda: 3.0,
    k1: 4.743416490252569,
    k2: 11.0,
};

/// The preset names `--controllers` accepts.
pub const PRESET_NAMES: [&str; 9] = [
    "scenario",
    "default",
    "paper",
    "alpha1",
    "computed_torque",
    "transpose_pd",
    "sliding_mode",
    "pid_computed_torque",
    "super_twisting",
];

/// Where a baseline's fixed gains come from, and how to tune them instead:
/// `--tune` goes with `compare --controllers` only (`--plants` compares one
/// law's plants, with the gains as given), so the hint names that command.
const TUNED_ON: &str =
    "gains tuned on scenarios/comparison.toml (`compare --controllers … --tune` tunes them on this scenario)";

/// The preset called `name`; `scenario` is the scenario's own `[controller]`.
pub fn preset(name: &str, sc: &Scenario) -> Result<Preset> {
    let (about, spec) = match name {
        "scenario" => (
            format!("the scenario's own [controller] ({})", sc.controller.kind().name()),
            sc.controller.clone(),
        ),
        "default" => (
            "finite-time law, recommended configuration (damped task inertia, kinematic compensation, implicit switching, mid-period timing)"
                .to_string(),
            finite_time(LawPreset::Recommended),
        ),
        "paper" => (
            "finite-time law, paper-pure (M̂ = μ I, no [R] option)".to_string(),
            finite_time(LawPreset::Paper),
        ),
        "alpha1" => {
            let mut spec = FiniteTimeSpec::preset(LawPreset::Recommended, 8.0);
            spec.alpha = 1.0;
            let spec = ControllerSpec::FiniteTime(spec);
            (
                "finite-time law's exponential limit α = 1, default configuration otherwise".to_string(),
                spec,
            )
        }
        "computed_torque" => (
            format!("task-space computed torque (inverse J), {TUNED_ON}"),
            ControllerSpec::baseline(TUNED_COMPUTED_TORQUE),
        ),
        "transpose_pd" => (
            format!("Jacobian-transpose PD + ĥ, {TUNED_ON}"),
            ControllerSpec::baseline(TUNED_TRANSPOSE_PD),
        ),
        "sliding_mode" => (
            format!("boundary-layer sliding mode (inverse J), {TUNED_ON}"),
            ControllerSpec::baseline(TUNED_SLIDING_MODE),
        ),
        "pid_computed_torque" => (
            format!("task-space PID computed torque with anti-windup (inverse J), {TUNED_ON}"),
            ControllerSpec::baseline(TUNED_PID_COMPUTED_TORQUE),
        ),
        "super_twisting" => (
            format!("super-twisting second-order sliding mode (inverse J), {TUNED_ON}"),
            ControllerSpec::baseline(TUNED_SUPER_TWISTING),
        ),
        other => {
            return Err(Error::new(
                "--controllers",
                format!("unknown controller preset \"{other}\""),
                format!("use a comma-separated list of {}", PRESET_NAMES.join(", ")),
            ));
        }
    };
    Ok(Preset {
        name: name.to_string(),
        about,
        spec,
    })
}

/// The presets of a `--controllers` list, each named once.
pub fn presets(names: &[String], sc: &Scenario) -> Result<Vec<Preset>> {
    if names.is_empty() {
        return Err(Error::new(
            "--controllers",
            "no controller named",
            format!(
                "e.g. --controllers default,computed_torque (presets: {})",
                PRESET_NAMES.join(", ")
            ),
        ));
    }
    let mut out: Vec<Preset> = Vec::new();
    for name in names {
        let name = name.trim();
        if out.iter().any(|p| p.name == name) {
            return Err(Error::new(
                "--controllers",
                format!("\"{name}\" is named twice"),
                "name each preset once",
            ));
        }
        out.push(preset(name, sc)?);
    }
    Ok(out)
}

/// One run of a comparison: a preset on a plant, or why it did not run.
pub struct Entry {
    /// Row label and output subdirectory: the preset name, with `_<plant>`
    /// when plants are compared.
    pub label: String,
    /// The controller configuration run.
    pub preset: Preset,
    /// The plant it ran on (DESIGN §6).
    pub plant: PlantKind,
    /// The finished run, or the error that refused its set-up.
    pub outcome: std::result::Result<Run, Error>,
}

/// A finished run: its metrics and its one status (which may be failed).
pub struct Run {
    /// The set-up the run was built from (models, bounds, initial state).
    pub setup: Setup,
    /// Its error, torque and timing metrics.
    pub metrics: Metrics,
    /// Its one verdict (DESIGN §5).
    pub status: RunStatus,
    /// The plotted series, when the run wrote its report with plots.
    pub traces: Option<RunTraces>,
    /// Its summary.json warnings (ρ near 1, limits, chattering, set-up);
    /// empty for a run that wrote no report ([`run_spec`]: a gain search's).
    pub warnings: Vec<String>,
}

/// The scenario `sc` with the controller `spec` on the plant `plant`, checked.
fn scenario_for(sc: &Scenario, spec: &ControllerSpec, plant: PlantKind) -> Result<Scenario> {
    let mut sc = sc.clone();
    sc.controller = spec.clone();
    sc.plant.kind = plant;
    sc.validate()?;
    Ok(sc)
}

/// Run `spec` on `sc` with the plant `plant`, writing nothing.
pub fn run_spec(sc: &Scenario, spec: &ControllerSpec, plant: PlantKind) -> Result<Run> {
    let (setup, run) = closed_loop::simulate(&scenario_for(sc, spec, plant)?)?;
    Ok(Run {
        setup,
        metrics: run.metrics,
        status: run.status,
        traces: None,
        warnings: Vec::new(),
    })
}

/// Run `spec` on `sc` with the plant `plant`, writing its report (log.csv,
/// summary.json, plots if `plots`) into `dir` as it runs, kept in `outputs`
/// for the caller's commit. The outer error is an output that cannot be
/// written; the inner one a run its setup refuses.
pub fn run_spec_into(
    sc: &Scenario,
    spec: &ControllerSpec,
    plant: PlantKind,
    dir: &Path,
    plots: bool,
    outputs: &mut OutputSet,
) -> Result<Result<Run>> {
    // The run's directory may hold another command's outputs (a finite
    // time's, a comparison's): refused, as `--out` is.
    crate::report::output::refuse_other_commands_outputs(dir, "run")?;
    let built = scenario_for(sc, spec, plant).and_then(|sc| {
        let setup = Setup::new(&sc)?;
        let plant = setup.plant(plant)?;
        let controller = setup.controller()?;
        Ok((setup, plant, controller))
    });
    let (setup, mut plant_box, mut controller) = match built {
        Ok(b) => b,
        // A refused run has no outputs; an earlier comparison's run there
        // goes with this one's commit if that comparison's table listed it
        // (`OutputSet::remove_earlier_runs_on_commit`), and nothing else.
        Err(e) => return Ok(Err(e)),
    };
    let mut report = RunReport::start(dir, &setup, plots)?;
    let run = closed_loop::run(
        &setup,
        plant_box.as_mut(),
        controller.as_mut(),
        plant,
        &mut report,
        &mut |_| {},
    )?;
    let finished = report.finish_into(&setup, &run, outputs)?;
    Ok(Ok(Run {
        setup,
        metrics: run.metrics,
        status: run.status,
        traces: finished.traces,
        warnings: finished.warnings,
    }))
}

/// Run every preset on the scenario's plant, or (`plants`) on both plants,
/// each writing its report into `dir/<label>/` as it runs, all kept in
/// `outputs` for one commit with the comparison's own files. A preset that
/// its setup refuses is kept as an entry with the error; an output that
/// cannot be written stops the comparison.
pub fn run_all(
    sc: &Scenario,
    presets: &[Preset],
    plants: bool,
    dir: &Path,
    plots: bool,
    quiet: bool,
    outputs: &mut OutputSet,
) -> Result<Vec<Entry>> {
    let kinds: Vec<PlantKind> = if plants {
        vec![PlantKind::Analytic, PlantKind::Engine]
    } else {
        vec![sc.plant.kind]
    };
    let total = presets.len() * kinds.len();
    let mut bar = Progress::new(&format!("compare: {total} runs"), quiet);
    bar.update(0.0);
    let mut out = Vec::new();
    for p in presets {
        for &kind in &kinds {
            let label = if plants {
                format!("{}_{}", p.name, plant_name(kind))
            } else {
                p.name.clone()
            };
            let outcome = run_spec_into(sc, &p.spec, kind, &dir.join(&label), plots, outputs)?;
            out.push(Entry {
                label,
                preset: p.clone(),
                plant: kind,
                outcome,
            });
            bar.update(out.len() as f64 / total as f64);
        }
    }
    bar.finish();
    Ok(out)
}

/// The plant's name in tables and file names: `engine` or `analytic`.
pub fn plant_name(kind: PlantKind) -> &'static str {
    match kind {
        PlantKind::Engine => "engine",
        PlantKind::Analytic => "analytic",
    }
}

/// Peak torque budget of the gain search: this factor times the finite-time
/// law's max |τ| on the same scenario.
pub const BUDGET_FACTOR: f64 = 1.5;

/// The gain grid of a baseline kind (stated in the search's output).
pub fn grid(kind: ControllerKind) -> Vec<BaselineGains> {
    match kind {
        ControllerKind::FiniteTime => Vec::new(),
        // Critically damped error dynamics: kp = ω², kd = 2ω.
        ControllerKind::ComputedTorque => [2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 10.0, 14.0, 20.0, 30.0]
            .iter()
            .map(|&w: &f64| BaselineGains::ComputedTorque {
                kp: w * w,
                kd: 2.0 * w,
            })
            .collect(),
        ControllerKind::TransposePd => {
            let mut g = Vec::new();
            for kp in [50.0, 100.0, 200.0, 300.0, 400.0, 800.0, 1600.0] {
                for kd in [5.0, 15.0, 45.0] {
                    g.push(BaselineGains::TransposePd { kp, kd });
                }
            }
            g
        }
        ControllerKind::SlidingMode => {
            let mut g = Vec::new();
            for lambda in [2.0, 5.0, 10.0] {
                for k in [1.0, 2.0, 4.0, 8.0] {
                    for phi in [0.002, 0.02] {
                        g.push(BaselineGains::SlidingMode { lambda, k, phi });
                    }
                }
            }
            g
        }
        // Error polynomial (s + ω)³ (K_d = 3ω, K_p = 3ω², K_i = ω³), and three
        // anti-windup limits of the integral's share of the acceleration.
        ControllerKind::PidComputedTorque => {
            let mut g = Vec::new();
            for w in [1.0, 1.5, 2.0, 3.0, 4.0, 5.0, 6.0, 8.0, 10.0, 14.0, 20.0] {
                for i_max in [0.5, 2.0, 5.0] {
                    g.push(BaselineGains::pid_triple_pole(w, i_max));
                }
            }
            g
        }
        // Levant's gains k1 = 1.5 √L, k2 = 1.1 L over a range of the
        // perturbation-rate bound L (m/s³).
        ControllerKind::SuperTwisting => {
            let mut g = Vec::new();
            for lambda in [2.0, 3.0, 5.0, 10.0] {
                for l in [0.3, 1.0, 3.0, 5.0, 10.0, 20.0, 30.0, 100.0] {
                    g.push(BaselineGains::super_twisting_levant(lambda, l));
                }
            }
            g
        }
    }
}

/// One point of a gain search.
pub struct Candidate {
    /// The baseline gains tried.
    pub gains: BaselineGains,
    /// The run's metrics; `None` when the set-up refused the gains.
    pub metrics: Option<Metrics>,
    /// The run's status is ok: a failed run's metrics describe the run, not
    /// an error floor, which no table shows.
    pub ok: bool,
    /// Why it is not admissible: refused, failed, or over the budget.
    pub rejected: Option<String>,
}

/// The search over one baseline kind's grid.
pub struct Search {
    /// The baseline kind searched.
    pub kind: ControllerKind,
    /// Peak torque budget (N·m).
    pub budget: f64,
    /// Every grid point, in grid order.
    pub candidates: Vec<Candidate>,
    /// Index of the admissible candidate with the least error floor.
    pub winner: Option<usize>,
}

impl Search {
    /// The gains of the winner, if any candidate was admissible.
    pub fn winner_gains(&self) -> Option<BaselineGains> {
        self.winner.map(|i| self.candidates[i].gains)
    }
}

/// Grid-search `kind`'s gains on `sc` (its own plant): keep the least error
/// floor (max ‖e‖ after 2 s) among runs that did not fail and whose peak
/// |τ| ≤ `budget`.
pub fn tune(sc: &Scenario, kind: ControllerKind, budget: f64, quiet: bool) -> Search {
    let mut candidates = Vec::new();
    let points = grid(kind);
    let n = points.len() as f64;
    let mut bar = Progress::new(&format!("tune {}: {n} gains", kind.name()), quiet);
    bar.update(0.0);
    for gains in points {
        let spec = ControllerSpec::baseline(gains);
        let (metrics, ok, rejected) = match run_spec(sc, &spec, sc.plant.kind) {
            Err(e) => (None, false, Some(format!("refused: {}", e.problem))),
            Ok(run) => {
                let rejected = match run.status.is_ok() {
                    false => Some(run.status.text()),
                    // No floor to rank by (a run that ends before 2 s):
                    // `compare_controllers` refuses such a run up front.
                    true if !run.metrics.max_error_after_2s.is_finite() => {
                        Some("no max ‖e‖ after 2 s to rank by".to_string())
                    }
                    true if run.metrics.max_abs_tau > budget => Some(format!(
                        "peak |τ| {:.3} > budget {budget:.3} N·m",
                        run.metrics.max_abs_tau
                    )),
                    true => None,
                };
                (Some(run.metrics), run.status.is_ok(), rejected)
            }
        };
        candidates.push(Candidate {
            gains,
            metrics,
            ok,
            rejected,
        });
        bar.update(candidates.len() as f64 / n);
    }
    bar.finish();
    let winner = candidates
        .iter()
        .enumerate()
        .filter(|(_, c)| c.rejected.is_none())
        .min_by(|(_, a), (_, b)| {
            let fa = a.metrics.as_ref().map_or(f64::INFINITY, |m| m.max_error_after_2s);
            let fb = b.metrics.as_ref().map_or(f64::INFINITY, |m| m.max_error_after_2s);
            fa.total_cmp(&fb)
        })
        .map(|(i, _)| i);
    Search {
        kind,
        budget,
        candidates,
        winner,
    }
}

/// The gains of a baseline spec as a short string: "kp = 25, kd = 10".
pub fn gains_text(g: &BaselineGains) -> String {
    match *g {
        BaselineGains::ComputedTorque { kp, kd } => format!("kp = {kp} 1/s², kd = {kd} 1/s"),
        BaselineGains::TransposePd { kp, kd } => format!("kp = {kp} N/m, kd = {kd} N·s/m"),
        BaselineGains::SlidingMode { lambda, k, phi } => {
            format!("Λ = {lambda} 1/s, K = {k} m/s², φ = {phi} m/s")
        }
        BaselineGains::PidComputedTorque { kp, kd, ki, i_max } => {
            format!("kp = {kp} 1/s², kd = {kd} 1/s, ki = {ki} 1/s³, a_I = {i_max} m/s²")
        }
        BaselineGains::SuperTwisting { lambda, k1, k2 } => {
            format!("Λ = {lambda} 1/s, k1 = {k1:.4} m^½/s^(3/2), k2 = {k2:.4} m/s³")
        }
    }
}
