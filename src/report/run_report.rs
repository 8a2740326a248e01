//! The report of a closed-loop run: metrics (summary.json), the log
//! (log.csv), plots, and the terminal table.

use super::mismatch::Mismatch;
use super::output::{CsvOut, numbered, write_file};
use super::plant_limits::PlantLimits;
use crate::control::bounds::BoundEstimate;
use crate::error::Result;
use crate::scenario::{PlantKind, Scenario};
use crate::sim::closed_loop::{RunLog, Setup};
use crate::sim::status::{Failure, RunStatus};
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::Path;

/// Error levels of the convergence times T(ε) (m).
pub const EPSILONS: [f64; 3] = [1e-3, 1e-4, 1e-5];
/// Start of the steady-state window for the error floor (s).
pub const STEADY_FROM: f64 = 2.0;
/// Start of the window for torque steps (s): after the initial transient.
pub const DTAU_FROM: f64 = 0.5;

/// The metrics of one run.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Metrics {
    /// T(ε): the first time after which ‖e‖ stays below ε (s); None if never.
    pub convergence_time: BTreeMap<String, Option<f64>>,
    /// max ‖e‖ over [2 s, end] (m).
    pub max_error_after_2s: f64,
    /// RMS ‖e‖ over [2 s, end] (m).
    pub rms_error_after_2s: f64,
    /// max over joints and time of |τ| (N·m | N).
    pub max_abs_tau: f64,
    /// max over joints and steps after 0.5 s of |τ_{k+1} − τ_k| (N·m | N).
    pub max_abs_dtau_after_0_5s: f64,
    /// max |Δτ| / max |τ|.
    pub dtau_ratio: f64,
    /// Σ_k ‖τ_{k+1} − τ_k‖₁ (N·m | N): total variation of the torque.
    pub torque_total_variation: f64,
    /// ∫ ‖τ‖² dt (N²·m²·s).
    pub control_effort: f64,
    /// RMS torque √(mean over time of ‖τ‖²) (N·m | N).
    pub rms_tau: f64,
    /// max over joints and time of |τ_cmd,i| / effort_i — the controller's
    /// command against the URDF effort limits (joints without one are
    /// skipped); None when no limit is known.
    pub max_effort_ratio: Option<f64>,
    /// The first time some commanded |τ_cmd,i| exceeded its joint's effort limit (s).
    pub effort_exceeded_at: Option<f64>,
    /// The run's final time (s) — less than the duration if it failed.
    pub final_time: f64,
}

/// ε as a JSON key: "1e-3".
pub fn eps_key(eps: f64) -> String {
    format!("{eps:e}")
}

/// First time after which `norms` (sampled at `t`) stays below `eps`.
pub fn convergence_time(t: &[f64], norms: &[f64], eps: f64) -> Option<f64> {
    match norms.iter().rposition(|&v| v >= eps || v.is_nan()) {
        None => Some(t[0]),
        Some(k) if k + 1 < t.len() => Some(t[k + 1]),
        Some(_) => None,
    }
}

impl Metrics {
    /// The metrics of `log` without effort limits (`max_effort_ratio` = None).
    pub fn of(log: &RunLog, dt: f64) -> Metrics {
        Metrics::with_effort_limits(log, dt, &[])
    }

    /// The metrics of a run of `setup`, checked against the plant's URDF
    /// effort limits.
    pub fn of_run(setup: &Setup, log: &RunLog) -> Metrics {
        let limits: Vec<Option<f64>> = setup
            .plant_model
            .chain
            .links
            .iter()
            .map(|l| l.joint.effort)
            .collect();
        Metrics::with_effort_limits(log, setup.scenario.plant.dt, &limits)
    }

    /// The metrics of `log`; `effort[i]` is joint i's effort limit (N·m | N), if any.
    pub fn with_effort_limits(log: &RunLog, dt: f64, effort: &[Option<f64>]) -> Metrics {
        let t: Vec<f64> = log.rows.iter().map(|r| r.t).collect();
        let en: Vec<f64> = log.rows.iter().map(|r| r.e.norm()).collect();
        let convergence_time = EPSILONS
            .iter()
            .map(|&eps| {
                (
                    eps_key(eps),
                    if log.failure.is_some() {
                        None
                    } else {
                        convergence_time(&t, &en, eps)
                    },
                )
            })
            .collect();
        let steady: Vec<f64> = t
            .iter()
            .zip(&en)
            .filter(|(t, _)| **t >= STEADY_FROM - 1e-12)
            .map(|(_, e)| *e)
            .collect();
        let max_error_after_2s = steady.iter().copied().fold(f64::NAN, f64::max);
        let rms_error_after_2s = (steady.iter().map(|e| e * e).sum::<f64>() / steady.len() as f64).sqrt();
        // NaN-propagating: a run whose torque went non-finite has no max |τ|.
        let max_abs_tau = log.rows.iter().flat_map(|r| r.tau.iter()).fold(0.0, |m: f64, v| {
            if m.is_nan() || v.is_nan() {
                f64::NAN
            } else {
                m.max(v.abs())
            }
        });
        let mut max_dtau: f64 = 0.0;
        let mut tv = 0.0;
        for w in log.rows.windows(2) {
            let d = &w[1].tau - &w[0].tau;
            tv += d.lp_norm(1);
            if w[1].t >= DTAU_FROM {
                max_dtau = max_dtau.max(d.amax());
            }
        }
        let control_effort: f64 = log.rows.iter().map(|r| r.tau.norm_squared() * dt).sum();
        let rms_tau =
            (log.rows.iter().map(|r| r.tau.norm_squared()).sum::<f64>() / log.rows.len() as f64).sqrt();
        let mut max_effort_ratio: Option<f64> = None;
        let mut effort_exceeded_at = None;
        // The effort ratio is the controller's demand against the actuator:
        // the command (the applied torque never exceeds a saturating drive).
        for r in &log.rows {
            for (tau, limit) in r.tau_cmd.iter().zip(effort) {
                if let Some(limit) = limit {
                    let ratio = tau.abs() / limit;
                    // NaN torques count as beyond the limit.
                    let ratio = if ratio.is_nan() { f64::INFINITY } else { ratio };
                    max_effort_ratio = Some(max_effort_ratio.map_or(ratio, |m| m.max(ratio)));
                    if ratio > 1.0 {
                        effort_exceeded_at.get_or_insert(r.t);
                    }
                }
            }
        }
        Metrics {
            convergence_time,
            max_error_after_2s,
            rms_error_after_2s,
            max_abs_tau,
            max_abs_dtau_after_0_5s: max_dtau,
            dtau_ratio: max_dtau / max_abs_tau,
            torque_total_variation: tv,
            control_effort,
            rms_tau,
            max_effort_ratio,
            effort_exceeded_at,
            final_time: t.last().copied().unwrap_or(0.0),
        }
    }
}

/// summary.json.
#[derive(Debug, Clone, Serialize)]
pub struct Summary<'a> {
    pub scenario: &'a str,
    pub description: &'a str,
    /// "ok", or "failed: …" with every way the run failed (then the metrics
    /// describe the run, they are not an error floor; see `sim::status`).
    pub status: String,
    pub failures: Vec<Failure>,
    /// Conditions that do not fail the run but make its guarantee thin (ρ near 1).
    pub warnings: Vec<String>,
    /// max ‖e‖ over [2 s, end] (m) if the status is ok, else null.
    pub error_floor: Option<f64>,
    pub plant: PlantKind,
    pub plant_urdf: String,
    pub dt: f64,
    pub substeps: usize,
    pub duration: f64,
    pub seed: u64,
    pub controller: String,
    /// The controller's configuration and options, as printed.
    pub options: BTreeMap<String, String>,
    /// The DESIGN §3 bounds (finite-time law only).
    pub bounds: Option<&'a BoundEstimate>,
    /// Everything the controller's model lacks or gets wrong.
    pub mismatch: Mismatch,
    pub disturbances: serde_json::Value,
    /// The largest stated bounds and true ‖D‖ over the run (N·m, N·m/s).
    pub disturbance_bounds: DisturbanceBounds,
    /// Actuator saturation, velocity limits, joint stops (`report::plant_limits`).
    pub plant_limits: PlantLimits,
    pub metrics: Metrics,
}

/// max over the run of α0, α1 (the stated bounds) and of the true ‖D‖.
#[derive(Debug, Clone, Copy, Serialize, PartialEq)]
pub struct DisturbanceBounds {
    pub alpha0_max: f64,
    pub alpha1_max: f64,
    pub d_norm_max: f64,
}

impl DisturbanceBounds {
    pub fn of(log: &RunLog) -> DisturbanceBounds {
        let max =
            |f: &dyn Fn(&crate::sim::closed_loop::LogRow) -> f64| log.rows.iter().map(f).fold(0.0, f64::max);
        DisturbanceBounds {
            alpha0_max: max(&|r| r.alpha0),
            alpha1_max: max(&|r| r.alpha1),
            d_norm_max: max(&|r| r.d_norm),
        }
    }
}

/// Write log.csv and summary.json (and plots) into `dir`; return the terminal table.
pub fn write_run(dir: &Path, setup: &Setup, log: &RunLog, plots: bool) -> Result<(Metrics, String)> {
    let sc: &Scenario = &setup.scenario;
    let n = setup.plant_model.dof();
    let m = setup.plant_model.task_dim();
    let metrics = Metrics::of_run(setup, log);
    let status = RunStatus::of(setup, log);
    let mismatch = Mismatch::of(setup);
    let limits = PlantLimits::of(setup, log);
    write_log_csv(&dir.join("log.csv"), log, n, m, sc.output.log_every)?;
    let summary = Summary {
        scenario: &sc.name,
        description: &sc.description,
        status: status.text(),
        failures: status.failures.clone(),
        warnings: rho_warning(log)
            .into_iter()
            .chain(limits.warnings())
            .chain(setup.geometry_warnings.iter().cloned())
            .collect(),
        error_floor: status.is_ok().then_some(metrics.max_error_after_2s),
        plant: log.plant,
        plant_urdf: sc.plant.urdf.display().to_string(),
        dt: sc.plant.dt,
        substeps: sc.plant.substeps,
        duration: sc.duration,
        seed: sc.seed,
        controller: log.controller.clone(),
        options: log.description.iter().cloned().collect(),
        bounds: setup.bounds.as_ref(),
        mismatch: mismatch.clone(),
        disturbances: serde_json::to_value(&sc.disturbances).expect("plain data"),
        disturbance_bounds: DisturbanceBounds::of(log),
        plant_limits: limits.clone(),
        metrics: metrics.clone(),
    };
    write_file(
        &dir.join("summary.json"),
        serde_json::to_string_pretty(&summary)
            .expect("plain data")
            .as_bytes(),
    )?;
    if plots {
        super::run_plots::write_plots(dir, setup, log)?;
    }
    let mut text = table(sc, log, &metrics, &status, &mismatch);
    for (k, v) in limits.lines() {
        text += &format!("  {k:<36} {v}\n");
    }
    for w in limits.warnings().iter().chain(&setup.geometry_warnings) {
        text += &format!("  WARNING: {w}\n");
    }
    Ok((metrics.clone(), text))
}

fn write_log_csv(path: &Path, log: &RunLog, n: usize, m: usize, every: usize) -> Result<()> {
    let mut header = vec!["t".to_string()];
    for (p, k) in [
        ("q", n),
        ("qd", n),
        ("qdd", n),
        ("p", m),
        ("pd", m),
        ("e", m),
        ("s", m),
        ("tau", n),
    ] {
        header.extend(numbered(p, k));
    }
    header.push("gamma".into());
    // The sensor's output beside the true values, and the disturbance bounds
    // (appended, so the columns above keep their places).
    for (p, k) in [("q_meas", n), ("qd_meas", n), ("qdd_meas", n)] {
        header.extend(numbered(p, k));
    }
    header.extend(["alpha0".to_string(), "alpha1".into(), "d_norm".into()]);
    // The controller's command before the drives (`tau` is the applied torque).
    header.extend(numbered("tau_cmd", n));
    // Smallest distance between watched shapes (m; inf when none are watched).
    header.push("clearance".into());
    let mut csv = CsvOut::create(path, &header)?;
    let mut row = Vec::with_capacity(header.len());
    for (k, r) in log.rows.iter().enumerate() {
        if k % every != 0 && k + 1 != log.rows.len() {
            continue;
        }
        row.clear();
        row.push(r.t);
        for v in [&r.q, &r.qd, &r.qdd, &r.p, &r.pd, &r.e, &r.s, &r.tau] {
            row.extend(v.iter());
        }
        row.push(r.gamma);
        for v in [&r.q_meas, &r.qd_meas, &r.qdd_meas] {
            row.extend(v.iter());
        }
        row.extend([r.alpha0, r.alpha1, r.d_norm]);
        row.extend(r.tau_cmd.iter());
        row.push(r.clearance);
        csv.row(&row)?;
    }
    csv.commit()
}

fn fmt_time(t: &Option<f64>) -> String {
    t.map_or("never".into(), |t| format!("{t:.3} s"))
}

/// `v` with `digits` decimals, or in e-notation when it is huge (a run that blew up).
fn readable(v: f64, digits: usize) -> String {
    if v.abs() >= 1e5 {
        format!("{v:.3e}")
    } else {
        format!("{v:.digits$}")
    }
}

/// The short terminal table of a run.
/// ρ above which a run is warned about: γ ∝ 1/(1 − ρ) is then at least 20×
/// its ρ = 0 value, and the discrete-time band of ‖s‖ (of order γh) with it.
pub const RHO_WARNING: f64 = 0.95;

/// A warning when the run's ρ (eq. 10) is close to 1, from the controller's
/// printed configuration.
pub fn rho_warning(log: &RunLog) -> Option<String> {
    let rho: f64 = log.description.iter().find(|(k, _)| k == "ρ")?.1.parse().ok()?;
    (rho > RHO_WARNING).then(|| {
        format!(
            "ρ = {rho} is close to 1: the switching gain γ ∝ 1/(1 − ρ) is {:.0}× its ρ = 0 value, so expect chattering or divergence; keep the joint region away from det J = 0, or use m_hat = \"damped_task_inertia\"",
            1.0 / (1.0 - rho)
        )
    })
}

pub fn table(sc: &Scenario, log: &RunLog, m: &Metrics, status: &RunStatus, mismatch: &Mismatch) -> String {
    let mut s = String::new();
    s += &format!(
        "scenario \"{}\" on the {:?} plant ({}), {} s at dt = {} s × {} substeps\n",
        sc.name,
        log.plant,
        sc.plant.urdf.display(),
        sc.duration,
        sc.plant.dt,
        sc.plant.substeps
    );
    for (k, v) in &log.description {
        s += &format!("  {k:<36} {v}\n");
    }
    if let Some(w) = rho_warning(log) {
        s += &format!("  WARNING: {w}\n");
    }
    s += &format!("  {:<36} {}\n", "mismatch", mismatch.summary);
    if status.is_ok() {
        s += &format!("  {:<36} ok\n", "status");
    } else {
        s += &format!(
            "  status                               {}\n  (the numbers below describe the run; they are not an error floor)\n",
            status.text()
        );
    }
    for eps in EPSILONS {
        s += &format!(
            "  T(‖e‖ < {:<5})                       {}\n",
            eps_key(eps),
            fmt_time(&m.convergence_time[&eps_key(eps)])
        );
    }
    s += &format!(
        "  max ‖e‖ after {STEADY_FROM} s                     {:.3e} m\n",
        m.max_error_after_2s
    );
    s += &format!(
        "  RMS ‖e‖ after {STEADY_FROM} s                     {:.3e} m\n",
        m.rms_error_after_2s
    );
    s += &format!(
        "  max |τ|                              {} N·m\n",
        readable(m.max_abs_tau, 3)
    );
    s += &format!(
        "  max |Δτ| per step after {DTAU_FROM} s         {} N·m ({:.2} % of max |τ|)\n",
        readable(m.max_abs_dtau_after_0_5s, 4),
        100.0 * m.dtau_ratio
    );
    s += &format!(
        "  RMS ‖τ‖                              {} N·m\n",
        readable(m.rms_tau, 3)
    );
    if let Some(r) = m.max_effort_ratio {
        s += &format!(
            "  max |τ_i| / effort limit             {:.3}{}\n",
            r,
            m.effort_exceeded_at.map_or(String::new(), |t| format!(
                " — BEYOND the URDF effort limit from t = {t:.3} s"
            ))
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::closed_loop::LogRow;
    use nalgebra::DVector;

    fn log(taus: &[[f64; 2]]) -> RunLog {
        let v = |x: &[f64]| DVector::from_row_slice(x);
        RunLog {
            rows: taus
                .iter()
                .enumerate()
                .map(|(k, tau)| LogRow {
                    t: k as f64 * 0.5,
                    q: v(&[0.0, 0.0]),
                    qd: v(&[0.0, 0.0]),
                    qdd: v(&[0.0, 0.0]),
                    q_meas: v(&[0.0, 0.0]),
                    qd_meas: v(&[0.0, 0.0]),
                    qdd_meas: v(&[0.0, 0.0]),
                    alpha0: 0.0,
                    alpha1: 0.0,
                    d_norm: 0.0,
                    p: v(&[0.0, 0.0]),
                    pd: v(&[0.0, 0.0]),
                    e: v(&[0.0, 0.0]),
                    s: v(&[0.0, 0.0]),
                    tau: v(tau),
                    tau_cmd: v(tau),
                    gamma: 0.0,
                    clearance: f64::INFINITY,
                })
                .collect(),
            failure: None,
            stops: Vec::new(),
            contacts: Vec::new(),
            min_clearance: None,
            plant: PlantKind::Analytic,
            controller: "test".into(),
            description: Vec::new(),
        }
    }

    #[test]
    fn rho_close_to_one_is_warned() {
        let mut l = log(&[[0.0, 0.0]]);
        l.description = vec![("ρ".into(), "0.9500".into())];
        assert_eq!(rho_warning(&l), None);
        l.description = vec![("ρ".into(), "0.9900".into())];
        let w = rho_warning(&l).expect("warned");
        assert!(w.contains("0.99") && w.contains("100×"), "{w}");
        l.description.clear();
        assert_eq!(rho_warning(&l), None, "baselines have no ρ");
    }

    /// RMS torque and the effort check, by hand: limits 60 and 30 N·m.
    #[test]
    fn rms_torque_and_effort_limits() {
        let limits = [Some(60.0), Some(30.0)];
        let l = log(&[[3.0, 4.0], [0.0, 0.0], [30.0, 31.0]]);
        let m = Metrics::with_effort_limits(&l, 0.5, &limits);
        assert!((m.rms_tau - ((25.0 + 0.0 + 900.0 + 961.0) / 3.0f64).sqrt()).abs() < 1e-12);
        assert!((m.control_effort - 0.5 * (25.0 + 1861.0)).abs() < 1e-12);
        assert_eq!(m.max_effort_ratio, Some(31.0 / 30.0));
        assert_eq!(m.effort_exceeded_at, Some(1.0));
        let ok = Metrics::with_effort_limits(&log(&[[59.0, -29.0]]), 0.5, &limits);
        assert_eq!(
            (ok.max_effort_ratio, ok.effort_exceeded_at),
            (Some(59.0 / 60.0), None)
        );
        // A NaN torque is beyond any limit; no limits known: no ratio.
        let nan = Metrics::with_effort_limits(&log(&[[f64::NAN, 0.0]]), 0.5, &limits);
        assert_eq!(nan.effort_exceeded_at, Some(0.0));
        assert_eq!(Metrics::of(&l, 0.5).max_effort_ratio, None);
    }
}
