//! What a sweep records of one case: the metric columns of the CSV and the
//! case's [`Outcome`] (its metrics and its one status). A leaf of the sweep
//! modules: the spec (criteria name metrics), the case runner and the
//! bisection all read it, and it reads none of them.

use crate::sim::closed_loop::Run;
use crate::sim::metrics::{EPSILONS, eps_label};

/// The metric columns of the CSV, in order.
pub fn metric_columns() -> Vec<String> {
    EPSILONS
        .iter()
        .map(|&e| format!("convergence_time_{}", eps_label(e)))
        .chain(
            [
                "max_error_after_2s",
                "rms_error_after_2s",
                "max_abs_tau",
                "dtau_ratio",
                "min_clearance",
            ]
            .map(String::from),
        )
        .collect()
}

/// Which metric columns are convergence times (an empty cell there means
/// "never", i.e. +∞; elsewhere it means "undefined").
pub fn is_time_column(name: &str) -> bool {
    name.starts_with("convergence_time_")
}

/// The result of one case.
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    /// One value per [`metric_columns`] entry; None = never (times) or undefined.
    pub metrics: Vec<Option<f64>>,
    /// None = ok; otherwise why the case failed: its setup was refused, or
    /// the run's status is failed (its reason, as summary.json gives it).
    pub failure: Option<String>,
}

impl Outcome {
    /// True when the case ran and its status is ok.
    pub fn ok(&self) -> bool {
        self.failure.is_none()
    }

    /// A case that did not run.
    pub fn failed(reason: String) -> Outcome {
        Outcome {
            metrics: vec![None; metric_columns().len()],
            failure: Some(reason),
        }
    }

    /// A finished run: its metrics, and its status (failed = not ok, whatever the metrics).
    pub fn of(run: &Run) -> Outcome {
        let m = &run.metrics;
        let finite = |v: f64| v.is_finite().then_some(v);
        let mut metrics: Vec<Option<f64>> = m.convergence_time.all().iter().map(|&(_, t)| t).collect();
        metrics.extend([
            finite(m.max_error_after_2s),
            finite(m.rms_error_after_2s),
            finite(m.max_abs_tau),
            finite(m.dtau_ratio),
            // None: the robot has no collision shapes (no pair is watched).
            run.min_clearance.as_ref().and_then(|c| finite(c.distance)),
        ]);
        Outcome {
            metrics,
            failure: (!run.status.is_ok()).then(|| run.status.reason().replace(['\n', '\r'], " ")),
        }
    }

    /// The value of a metric column by name.
    pub fn metric(&self, name: &str) -> Option<f64> {
        let k = metric_columns().iter().position(|c| c == name)?;
        self.metrics[k]
    }
}
