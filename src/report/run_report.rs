//! The report of a closed-loop run: metrics (summary.json), the log
//! (log.csv), plots, and the terminal table.

use super::mismatch::Mismatch;
use super::output::{CsvOut, OutputSet};
use super::plant_limits::{PlantLimits, PlantLimitsMeter};
use super::readable;
use super::run_plots::{PLOT_FILES, RunTraces, write_plots};
use crate::control::bounds::BoundEstimate;
use crate::error::{Error, Result};
use crate::model::numbered;
use crate::scenario::sensor::QddFilter;
use crate::scenario::{PlantKind, Scenario};
use crate::sim::closed_loop::{self, LogRow, RowSink, Run, RunLog, Setup};
use crate::sim::metrics::{DTAU_FROM, DisturbanceBounds, Metrics, STEADY_FROM, eps_label};
use crate::sim::status::RunStatus;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// summary.json.
#[derive(Debug, Clone, Serialize)]
pub struct Summary<'a> {
    /// The scenario's name.
    pub scenario: &'a str,
    /// The scenario's description.
    pub description: &'a str,
    /// `status`: "ok" or "failed"; `reason`: every way the run failed (then
    /// the metrics describe the run, they are not an error floor; see
    /// `sim::status`); `failures`: the same, typed.
    #[serde(flatten)]
    pub status: &'a RunStatus,
    /// Conditions that do not fail the run but make its guarantee thin (ρ near 1).
    pub warnings: Vec<String>,
    /// max ‖e‖ over [2 s, end] (m) if the status is ok, else null.
    pub error_floor: Option<f64>,
    /// The plant the run ran on (DESIGN §6).
    pub plant: PlantKind,
    /// The plant's URDF path, as the scenario gives it.
    pub plant_urdf: String,
    /// The link whose origin is the tool point (`plant.tool`, `--tool`, or
    /// the chain's last link).
    pub tool_link: String,
    /// Plant step = controller period h (s).
    pub dt: f64,
    /// Plant substeps per step.
    pub substeps: usize,
    /// The scenario's simulated time (s); `metrics.final_time` is where the run ended.
    pub duration: f64,
    /// The seed of the run's random quantities.
    pub seed: u64,
    /// The controller's name.
    pub controller: String,
    /// The controller's configuration and options, as printed.
    pub options: BTreeMap<String, String>,
    /// The DESIGN §3 bounds (finite-time law only).
    pub bounds: Option<&'a BoundEstimate>,
    /// Everything the controller's model lacks or gets wrong.
    pub mismatch: Mismatch,
    /// The scenario's `[[disturbances]]` entries, as given.
    pub disturbances: serde_json::Value,
    /// The scenario's `[[obstacles]]` (world frame, m), as given.
    pub obstacles: &'a [crate::geometry::ObstacleSpec],
    /// The largest stated bounds and true ‖D‖ over the run (N·m, N·m/s).
    pub disturbance_bounds: DisturbanceBounds,
    /// Actuator saturation, velocity limits, joint stops (`report::plant_limits`).
    pub plant_limits: PlantLimits,
    /// The run's metrics (DESIGN §5).
    pub metrics: &'a Metrics,
}

/// How many values a log column group has.
#[derive(Debug, Clone, Copy)]
enum Width {
    One,
    Joints,
    Task,
}

/// The columns of log.csv, in order: name (numbered 1…k unless `One`), width,
/// and the values of a row. A new column is one line here, appended so the
/// columns before it keep their places.
type ColumnValues = fn(&LogRow, &mut Vec<f64>);
const LOG_COLUMNS: &[(&str, Width, ColumnValues)] = &[
    ("t", Width::One, |r, o| o.push(r.t)),
    ("q", Width::Joints, |r, o| o.extend(r.q.iter())),
    ("qd", Width::Joints, |r, o| o.extend(r.qd.iter())),
    ("qdd", Width::Joints, |r, o| o.extend(r.qdd.iter())),
    ("p", Width::Task, |r, o| o.extend(r.p.iter())),
    ("pd", Width::Task, |r, o| o.extend(r.pd.iter())),
    ("e", Width::Task, |r, o| o.extend(r.e.iter())),
    ("s", Width::Task, |r, o| o.extend(r.s.iter())),
    ("tau", Width::Joints, |r, o| o.extend(r.tau.iter())),
    ("gamma", Width::One, |r, o| o.push(r.gamma)),
    // The sensor's output beside the true values, and the disturbance bounds.
    ("q_meas", Width::Joints, |r, o| o.extend(r.q_meas.iter())),
    ("qd_meas", Width::Joints, |r, o| o.extend(r.qd_meas.iter())),
    ("qdd_meas", Width::Joints, |r, o| o.extend(r.qdd_meas.iter())),
    ("alpha0", Width::One, |r, o| o.push(r.alpha0)),
    ("alpha1", Width::One, |r, o| o.push(r.alpha1)),
    ("d_norm", Width::One, |r, o| o.push(r.d_norm)),
    // The controller's command before the drives (`tau` is the applied torque).
    ("tau_cmd", Width::Joints, |r, o| o.extend(r.tau_cmd.iter())),
    // Smallest distance between watched shapes (m; inf when none are watched).
    ("clearance", Width::One, |r, o| o.push(r.clearance)),
];

/// The header of log.csv for `n` joints and an `m`-dimensional task.
pub fn log_header(n: usize, m: usize) -> Vec<String> {
    let mut header = Vec::new();
    for (name, width, _) in LOG_COLUMNS {
        match width {
            Width::One => header.push(name.to_string()),
            Width::Joints => header.extend(numbered(name, n)),
            Width::Task => header.extend(numbered(name, m)),
        }
    }
    header
}

/// log.csv, streamed: every `every`-th row and the last one are written as
/// the run goes, to the hidden partial file that [`LogWriter::finish_into`]
/// hands to the run's [`OutputSet`].
pub struct LogWriter {
    csv: CsvOut,
    every: usize,
    seen: usize,
    values: Vec<f64>,
    /// The last row seen was not written (it is, at the end).
    pending: bool,
}

impl LogWriter {
    /// Start log.csv at `path` (as a hidden partial file) for `n` joints and
    /// an `m`-dimensional task, keeping every `every`-th row (≥ 1) and the last.
    pub fn create(path: &Path, n: usize, m: usize, every: usize) -> Result<LogWriter> {
        let header = log_header(n, m);
        Ok(LogWriter {
            csv: CsvOut::create(path, &header)?,
            every: every.max(1),
            seen: 0,
            values: Vec::with_capacity(header.len()),
            pending: false,
        })
    }

    /// Write the last row if it was skipped and keep the finished file in
    /// `set`, renamed into place with the rest of the run's files; until
    /// then no log.csv exists (a failed write leaves no half file).
    pub fn finish_into(mut self, set: &mut OutputSet) -> Result<()> {
        if self.pending {
            self.csv.row(&self.values)?;
        }
        self.csv.finish_into(set)
    }
}

impl RowSink for LogWriter {
    fn row(&mut self, r: &LogRow) -> Result<()> {
        self.values.clear();
        for (_, _, values) in LOG_COLUMNS {
            values(r, &mut self.values);
        }
        let write = self.seen.is_multiple_of(self.every);
        self.seen += 1;
        self.pending = !write;
        if write {
            self.csv.row(&self.values)?;
        }
        Ok(())
    }
}

/// Whether `name` is a file a run writes into its directory: its report
/// (summary.json, log.csv), its page and its plots.
pub fn is_run_file(name: &str) -> bool {
    ["summary.json", "log.csv", "report.html"].contains(&name) || PLOT_FILES.contains(&name)
}

/// The report of one run, written while it runs: log.csv streamed, plot
/// traces kept bounded; [`RunReport::finish`] adds summary.json, the plots
/// and report.html, and moves them all into place together (an
/// [`OutputSet`]: the directory holds this run's files or the earlier ones,
/// never a mix). Created before the run, so an unwritable directory is
/// refused before any time is spent.
pub struct RunReport {
    dir: PathBuf,
    log: LogWriter,
    outputs: OutputSet,
    traces: Option<RunTraces>,
    limits: PlantLimitsMeter,
}

impl RunReport {
    /// Start the report of `setup`'s run in `dir`: create it (or check it is
    /// writable), open log.csv, and mark the plots of an earlier run for
    /// removal when this one writes none (at the commit, so the directory
    /// describes this run only, or the earlier one if this one fails).
    pub fn start(dir: &Path, setup: &Setup, plots: bool) -> Result<RunReport> {
        if dir.is_file() {
            return Err(Error::new(
                "output directory",
                format!("{} is a file", dir.display()),
                "give a directory path with --out (or output.dir)",
            ));
        }
        let n = setup.plant_model.dof();
        let m = setup.plant_model.task_dim();
        let log = LogWriter::create(&dir.join("log.csv"), n, m, setup.scenario.output.log_every)?;
        let mut outputs = OutputSet::new();
        outputs.refuse_others_at_commit(dir, "run");
        // An earlier run's plots (beside its summary.json and log.csv):
        // a user's path.svg in a directory of no run is not ours to remove.
        if !plots && super::output::holds_run_report(dir) {
            for f in PLOT_FILES {
                outputs.remove_on_commit(&dir.join(f));
            }
        }
        let rows = closed_loop::instants(&setup.scenario);
        Ok(RunReport {
            dir: dir.to_path_buf(),
            log,
            outputs,
            traces: plots.then(|| RunTraces::new(rows, n)),
            limits: PlantLimitsMeter::new(setup),
        })
    }

    /// Finish log.csv, write summary.json, the plots and report.html, and
    /// move them into place together; return the terminal table and the
    /// plot traces (if plots were asked for). On an error nothing of this
    /// run is in place: the directory is as it was before.
    pub fn finish(self, setup: &Setup, run: &Run) -> Result<Finished> {
        let mut outputs = OutputSet::new();
        let finished = self.finish_into(setup, run, &mut outputs)?;
        outputs.commit()?;
        Ok(finished)
    }

    /// [`RunReport::finish`], with the run's files kept in `outputs` rather
    /// than committed: a command of several runs (compare, robustness)
    /// commits them all at once, with its own files, or none.
    pub fn finish_into(self, setup: &Setup, run: &Run, outputs: &mut OutputSet) -> Result<Finished> {
        let sc: &Scenario = &setup.scenario;
        outputs.absorb(self.outputs);
        self.log.finish_into(outputs)?;
        let mismatch = Mismatch::of(setup);
        let limits = self.limits.finish(run);
        let chatter = chatter_warning(setup, run);
        let warnings: Vec<String> = rho_warning(setup)
            .into_iter()
            .chain(chatter.clone())
            .chain(limits.warnings())
            .chain(setup.setup_warnings.iter().cloned())
            .collect();
        let summary = Summary {
            scenario: &sc.name,
            description: &sc.description,
            status: &run.status,
            warnings: warnings.clone(),
            error_floor: run.error_floor(),
            plant: run.plant,
            plant_urdf: sc.plant.urdf.display().to_string(),
            tool_link: setup.plant_model.tool.link.clone(),
            dt: sc.plant.dt,
            substeps: sc.plant.substeps,
            duration: sc.duration,
            seed: sc.seed,
            controller: run.controller.clone(),
            options: run.description.iter().cloned().collect(),
            bounds: setup.bounds.as_ref(),
            mismatch: mismatch.clone(),
            disturbances: serde_json::to_value(&sc.disturbances).expect("plain data"),
            obstacles: &sc.obstacles,
            disturbance_bounds: run.disturbance_bounds,
            plant_limits: limits.clone(),
            metrics: &run.metrics,
        };
        outputs.write(
            &self.dir.join("summary.json"),
            serde_json::to_string_pretty(&summary)
                .expect("plain data")
                .as_bytes(),
        )?;
        if let Some(t) = &self.traces {
            write_plots(outputs, &self.dir, setup, t, &run.status)?;
        }
        // The page a person opens, built from the files just written.
        super::html::write_run_html(outputs, &self.dir, &setup.plant_model)?;
        let mut text = table(setup, run, &mismatch);
        for (k, v) in limits.lines() {
            text += &line(&k, &v);
        }
        for w in chatter
            .iter()
            .chain(&limits.warnings())
            .chain(&setup.setup_warnings)
        {
            text += &format!("  WARNING: {w}\n");
        }
        Ok(Finished {
            table: text,
            traces: self.traces,
            warnings,
        })
    }
}

/// What [`RunReport::finish`] gives back once the files are in place.
pub struct Finished {
    /// The terminal table, its warnings under it.
    pub table: String,
    /// The plotted series, when the report had plots.
    pub traces: Option<RunTraces>,
    /// Every warning of summary.json, in its order.
    pub warnings: Vec<String>,
}

impl RowSink for RunReport {
    fn row(&mut self, r: &LogRow) -> Result<()> {
        self.log.row(r)?;
        self.limits.push(r);
        if let Some(t) = &mut self.traces {
            t.row(r)?;
        }
        Ok(())
    }
}

/// Write the report of a recorded run (hand-made logs in tests, replays)
/// with the same writers a live run uses; return the run and the table.
pub fn write_recorded(dir: &Path, setup: &Setup, log: &RunLog, plots: bool) -> Result<(Run, String)> {
    let mut report = RunReport::start(dir, setup, plots)?;
    for r in &log.rows {
        report.row(r)?;
    }
    let run = Run::replay(setup, log)?;
    let table = report.finish(setup, &run)?.table;
    Ok((run, table))
}

/// Run `setup` on its plant, writing its report into `dir` as it goes;
/// return the run and the terminal table.
pub fn run_into(
    dir: &Path,
    setup: &Setup,
    plots: bool,
    progress: &mut dyn FnMut(f64),
) -> Result<(Run, String, Option<RunTraces>)> {
    let mut outputs = OutputSet::new();
    let done = run_into_set(dir, setup, plots, progress, &mut outputs)?;
    outputs.commit()?;
    Ok(done)
}

/// [`run_into`], with the report's files kept in `outputs` (committed by the
/// caller, with the other runs of its command) rather than moved into place.
pub fn run_into_set(
    dir: &Path,
    setup: &Setup,
    plots: bool,
    progress: &mut dyn FnMut(f64),
    outputs: &mut OutputSet,
) -> Result<(Run, String, Option<RunTraces>)> {
    let mut report = RunReport::start(dir, setup, plots)?;
    let run = closed_loop::run_setup(setup, &mut report, progress)?;
    let Finished { table, traces, .. } = report.finish_into(setup, &run, outputs)?;
    Ok((run, table, traces))
}

fn fmt_time(t: &Option<f64>) -> String {
    t.map_or("never".into(), |t| format!("{t:.3} s"))
}

/// The largest torque step taken back at the next step (after
/// [`DTAU_FROM`], `Metrics::max_dtau_reversal_after_0_5s`) over max |τ|
/// above which a run is warned about: a torque that jumps back and forth by
/// more than 5 % of its largest value is no longer the continuous torque the
/// law is meant to give (the default run's max |Δτ| is 0.25 % of it; the
/// generalization targets ask ≤ 2 %). Reversals, not |Δτ| itself: a fast
/// smooth answer to a sharp disturbance may step by more, in one direction.
pub const CHATTER_WARNING: f64 = 0.05;

/// A warning when the torque chatters (see [`CHATTER_WARNING`]), with the
/// usual cause when the scenario has it: a noisy q̇ differenced into q̈ with
/// no filter.
pub fn chatter_warning(setup: &Setup, run: &Run) -> Option<String> {
    let ratio = run.metrics.max_dtau_reversal_after_0_5s / run.metrics.max_abs_tau;
    // NaN (a run whose torque went non-finite) has no ratio to warn about.
    if ratio.is_nan() || ratio <= CHATTER_WARNING {
        return None;
    }
    let sensor = &setup.scenario.sensor;
    let cause = if sensor.qd_noise > 0.0 && sensor.qdd_filter == QddFilter::None {
        format!(
            "; the sensor differences its noisy q̇ (σ = {}) into q̈ unfiltered (σ ≈ {:.3} rad/s² | m/s² on q̈): set qdd_filter = \"low_pass\" or \"regression\" in [sensor]",
            sensor.qd_noise,
            sensor.qdd_noise_std(setup.scenario.plant.dt)
        )
    } else if sensor.qd_noise > 0.0 || sensor.q_noise > 0.0 {
        "; the sensor's noise reaches the torque through q, q̇ and q̈: a lower qdd_cutoff (low_pass) or a longer qdd_window (regression) smooths q̈, at the cost of delay".to_string()
    } else {
        String::new()
    };
    Some(format!(
        "the torque chatters: after {DTAU_FROM} s it steps back and forth by up to {:.1} % of max |τ| from one period to the next (above {} %){cause}",
        100.0 * ratio,
        100.0 * CHATTER_WARNING
    ))
}

/// ρ above which a run is warned about: γ ∝ 1/(1 − ρ) is then at least 20×
/// its ρ = 0 value, and the discrete-time band of ‖s‖ (of order γh) with it.
pub const RHO_WARNING: f64 = 0.95;

/// A percentage with two decimals, or in e-notation below 0.005 % (which
/// two decimals would print as "0.00", a light robot's torque steps).
fn percent(p: f64) -> String {
    if p != 0.0 && p.abs() < 0.005 {
        format!("{p:.1e}")
    } else {
        format!("{p:.2}")
    }
}

/// A warning when ρ (eq. 10) is close to 1; a ρ as the bound estimate has
/// it. `damped`: M̂ is the damped task inertia, with the least eigenvalue
/// of the model's J M⁻¹ Jᵀ over the region (1/kg) and its ε_d (1/kg): where
/// that eigenvalue is small against ε_d, R = J M⁻¹ Jᵀ M̂ loses that
/// direction (a/(a + ε_d) → 0) and ρ nears 1 — near det J = 0, or on an
/// arm so heavy that every eigenvalue is small; otherwise it is the
/// mismatch `bounds.safety` allows.
pub fn rho_warning_for(rho: f64, damped: Option<(f64, f64)>) -> Option<String> {
    (rho > RHO_WARNING).then(|| {
        let rho_text = if rho < 1.0 && round4(rho) == 1.0 {
            crate::control::bounds::rho_text(rho)
        } else {
            round4(rho).to_string()
        };
        let advice = match damped {
            None => "keep the joint region away from det J = 0, or use m_hat = \"damped_task_inertia\"".to_string(),
            Some((least, eps_d)) if least < eps_d => format!(
                "the least eigenvalue of J M⁻¹ Jᵀ over the joint region is {least:.3e} 1/kg against ε_d = {eps_d} 1/kg, so M̂ damps that direction away: near det J = 0 keep the joint region away from it; on an arm this heavy (M large everywhere) give controller.m_hat = {{ damped_task_inertia = {{ eps_d = {:.1e} }} }}, well below that eigenvalue",
                least / 10.0
            ),
            Some(_) => "lower bounds.safety if the model is closer to the plant than it allows".to_string(),
        };
        format!(
            "ρ = {rho_text} is close to 1: the switching gain γ ∝ 1/(1 − ρ) is {}× its ρ = 0 value, so expect chattering or divergence; {advice}",
            super::number((1.0 / (1.0 - rho)).round()),
        )
    })
}

/// The run's ρ warning (finite-time law only; baselines have no ρ).
pub fn rho_warning(setup: &Setup) -> Option<String> {
    let bounds = setup.bounds.as_ref()?;
    let damped = match setup.scenario.finite_time_config().map(|c| c.m_hat) {
        Ok(crate::control::bounds::MHat::DampedTaskInertia { eps_d }) => {
            Some((bounds.lambda * bounds.safety, eps_d))
        }
        _ => None,
    };
    rho_warning_for(bounds.rho, damped)
}

/// `v` rounded to 4 decimals, for messages (0.45, not 0.44999999999999996).
fn round4(v: f64) -> f64 {
    (v * 1e4).round() / 1e4
}

/// Width of the label column of the terminal table, in terminal columns.
const LABEL: usize = 36;

/// Terminal columns of `text`: its characters, less the combining marks
/// (U+0300–U+036F) that sit on the one before (the hat of F̂ and M̂).
fn columns(text: &str) -> usize {
    text.chars()
        .filter(|c| !('\u{300}'..='\u{36f}').contains(c))
        .count()
}

/// One line of the terminal table: the label padded to [`LABEL`] columns.
fn line(label: &str, value: &str) -> String {
    let pad = LABEL.saturating_sub(columns(label));
    format!("  {label}{:pad$} {value}\n", "")
}

/// The kinds of the scenario's `[[disturbances]]` in order (their values are
/// in summary.json), or None without any: so the terminal says what the
/// plant was subjected to, not only what its model lacks.
fn disturbance_kinds(sc: &crate::scenario::Scenario) -> Option<String> {
    let kinds: Vec<String> = sc
        .disturbances
        .iter()
        .map(|d| {
            serde_json::to_value(d)
                .ok()
                .and_then(|v| v["kind"].as_str().map(str::to_string))
                .unwrap_or_else(|| "?".into())
        })
        .collect();
    (!kinds.is_empty()).then(|| format!("{} (values in summary.json)", kinds.join(", ")))
}

/// The short terminal table of a run.
pub fn table(setup: &Setup, run: &Run, mismatch: &Mismatch) -> String {
    let sc = &setup.scenario;
    let m = &run.metrics;
    let mut s = format!(
        "scenario \"{}\" on the {:?} plant ({}, tool link \"{}\"), {} s at dt = {} s × {} substeps\n",
        sc.name,
        run.plant,
        sc.plant.urdf.display(),
        setup.plant_model.tool.link,
        sc.duration,
        sc.plant.dt,
        sc.plant.substeps
    );
    for (k, v) in &run.description {
        s += &line(k, v);
    }
    if let Some(w) = rho_warning(setup) {
        s += &format!("  WARNING: {w}\n");
    }
    s += &line("mismatch", &mismatch.summary);
    if let Some(d) = disturbance_kinds(sc) {
        s += &line("disturbances (plant only)", &d);
    }
    s += &line("status", &run.status.text());
    if !run.status.is_ok() {
        s += "  (the numbers below describe the run; they are not an error floor)\n";
    }
    for (eps, t) in m.convergence_time.all() {
        s += &line(&format!("T(‖e‖ < {})", eps_label(eps)), &fmt_time(&t));
    }
    // A run that ends before a metric's window starts (a short scenario, or
    // a failed run stopped early) has no value there (NaN, or 0 for |Δτ|),
    // which reads better as what it is. The end in µs: the last instant's
    // time carries the sum of the periods' rounding.
    let ended = (m.final_time * 1e6).round() / 1e6;
    let ends_before = |from: f64| format!("none: the run ends at {ended} s, before {from} s");
    let steady = |v: f64| {
        if v.is_nan() && m.final_time < STEADY_FROM {
            ends_before(STEADY_FROM)
        } else {
            format!("{v:.3e} m")
        }
    };
    s += &line(
        &format!("max ‖e‖ after {STEADY_FROM} s"),
        &steady(m.max_error_after_2s),
    );
    s += &line(
        &format!("RMS ‖e‖ after {STEADY_FROM} s"),
        &steady(m.rms_error_after_2s),
    );
    let unit = super::torque_unit(&setup.plant_model);
    s += &line("max |τ|", &format!("{} {unit}", readable(m.max_abs_tau, 3)));
    s += &line(
        &format!("max |Δτ| per step after {DTAU_FROM} s"),
        &if m.final_time < DTAU_FROM {
            ends_before(DTAU_FROM)
        } else {
            format!(
                "{} {unit} ({} % of max |τ|)",
                readable(m.max_abs_dtau_after_0_5s, 4),
                percent(100.0 * m.dtau_ratio)
            )
        },
    );
    s += &line("RMS ‖τ‖", &format!("{} {unit}", readable(m.rms_tau, 3)));
    if let Some(r) = m.max_effort_ratio {
        s += &line(
            "max |τ_i| / effort limit",
            &format!(
                "{}{}",
                readable(r, 3),
                m.effort_exceeded_at.map_or(String::new(), |t| format!(
                    " — BEYOND the URDF effort limit from t = {t:.3} s"
                ))
            ),
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two decimals while they say something (0.25 %, 0.05 %), e-notation
    /// below 0.005 % (a torque step of 9e-4 % read "0.00 %").
    #[test]
    fn percentages_keep_a_digit_that_is_not_zero() {
        assert_eq!(percent(0.25), "0.25");
        assert_eq!(percent(0.04995), "0.05");
        assert_eq!(percent(0.0009124), "9.1e-4");
        assert_eq!(percent(0.0), "0.00");
    }

    #[test]
    fn rho_close_to_one_is_warned_with_a_rounded_rho() {
        assert_eq!(rho_warning_for(0.95, None), None);
        let w = rho_warning_for(0.99, None).expect("warned");
        assert!(w.contains("ρ = 0.99 ") && w.contains("100×"), "{w}");
        let w = rho_warning_for(0.96 + 1e-13, None).expect("warned");
        assert!(w.contains("ρ = 0.96 "), "{w}");
        // The damped task inertia is not advised to a run that has it: its ρ
        // nears 1 where an eigenvalue of J M⁻¹ Jᵀ is small against ε_d (a
        // heavy arm: a smaller ε_d is the fix), else it is the mismatch.
        assert!(w.contains("damped_task_inertia"), "{w}");
        let w = rho_warning_for(0.99, Some((0.5, 0.01))).expect("warned");
        assert!(
            !w.contains("damped_task_inertia") && w.contains("bounds.safety"),
            "{w}"
        );
        let w = rho_warning_for(0.99, Some((2e-6, 0.01))).expect("warned");
        assert!(w.contains("2.000e-6 1/kg") && w.contains("eps_d = 2.0e-7"), "{w}");
        // An accepted ρ that four decimals would print as 1.
        let w = rho_warning_for(1.0 - 8e-7, None).expect("warned");
        assert!(w.contains("ρ = 1 − 8.0e-7 "), "{w}");
    }

    /// log.csv streamed with log_every = 4: rows 0, 4, 8 and the last one
    /// (9), read back bit for bit; nothing visible until committed.
    #[test]
    fn streamed_log_keeps_every_kth_row_and_the_last() {
        use nalgebra::DVector;
        let dir = std::env::temp_dir().join(format!("tsm-log-{}", std::process::id()));
        let path = dir.join("log.csv");
        let mut w = LogWriter::create(&path, 2, 2, 4).unwrap();
        let v = |x: f64| DVector::from_element(2, x);
        for k in 0..10 {
            let t = k as f64 * 0.1;
            let r = LogRow {
                t,
                q: v(t),
                qd: v(0.0),
                qdd: v(0.0),
                q_meas: v(0.0),
                qd_meas: v(0.0),
                qdd_meas: v(0.0),
                alpha0: 0.0,
                alpha1: 0.0,
                d_norm: 0.0,
                p: v(0.0),
                pd: v(0.0),
                e: v(0.0),
                s: v(0.0),
                tau: v(0.0),
                tau_cmd: v(0.0),
                gamma: 0.0,
                clearance: f64::INFINITY,
            };
            w.row(&r).unwrap();
        }
        assert!(!path.exists(), "not visible before the commit");
        let mut set = OutputSet::new();
        w.finish_into(&mut set).unwrap();
        assert!(!path.exists(), "not visible before the set's commit");
        set.commit().unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines[0].split(',').count(), log_header(2, 2).len());
        let ts: Vec<f64> = lines[1..]
            .iter()
            .map(|l| l.split(',').next().unwrap().parse().unwrap())
            .collect();
        assert_eq!(ts, [0.0, 0.4, 0.8, 0.9].map(|k: f64| (k * 10.0).round() * 0.1));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// Every value of the table starts in the same terminal column.
    #[test]
    fn table_lines_align() {
        for label in [
            "T(‖e‖ < 1e-3)",
            "max |Δτ| per step after 0.5 s",
            "status",
            "F̂",
            "M̂",
        ] {
            let l = line(label, "X");
            let at = l.find('X').unwrap();
            assert_eq!(columns(&l[..at]), 2 + LABEL + 1, "{l}");
        }
        assert_eq!(columns("F̂"), 1);
    }
}
