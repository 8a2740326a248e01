//! One case of a sweep: build its scenario, run the closed loop silently
//! (no files), and keep only its summary metrics.

use super::spec::{Case, SweepSpec, cell};
use crate::error::Error;
use crate::report::run_report::{EPSILONS, Metrics, eps_key};
use crate::scenario::Scenario;
use crate::sim::closed_loop;

/// The metric columns of the CSV, in order.
pub fn metric_columns() -> Vec<String> {
    EPSILONS
        .iter()
        .map(|&e| format!("convergence_time_{}", eps_key(e)))
        .chain(
            [
                "max_error_after_2s",
                "rms_error_after_2s",
                "max_abs_tau",
                "dtau_ratio",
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

/// The result of one run.
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    /// One value per [`metric_columns`] entry; None = never (times) or undefined.
    pub metrics: Vec<Option<f64>>,
    /// None = ok; otherwise why the case failed (set-up refused, or the run stopped).
    pub failure: Option<String>,
}

impl Outcome {
    pub fn ok(&self) -> bool {
        self.failure.is_none()
    }

    fn failed(reason: String) -> Outcome {
        Outcome {
            metrics: vec![None; metric_columns().len()],
            failure: Some(reason),
        }
    }

    fn of(m: &Metrics, failure: Option<String>) -> Outcome {
        let finite = |v: f64| v.is_finite().then_some(v);
        let mut metrics: Vec<Option<f64>> = EPSILONS
            .iter()
            .map(|&e| m.convergence_time.get(&eps_key(e)).copied().flatten())
            .collect();
        metrics.extend([
            finite(m.max_error_after_2s),
            finite(m.rms_error_after_2s),
            finite(m.max_abs_tau),
            finite(m.dtau_ratio),
        ]);
        Outcome { metrics, failure }
    }

    /// The value of a metric column by name.
    pub fn metric(&self, name: &str) -> Option<f64> {
        let k = metric_columns().iter().position(|c| c == name)?;
        self.metrics[k]
    }
}

/// An error as one line of text (for the CSV's reason column).
pub fn one_line(e: &Error) -> String {
    let mut s = format!("{}: {}", e.field, e.problem);
    if !e.fix.is_empty() {
        s += &format!(" (fix: {})", e.fix);
    }
    s.replace(['\n', '\r'], " ")
}

/// Run a scenario and summarise it; never panics (a panic becomes a failure).
pub fn run_scenario(sc: Result<Scenario, Error>) -> Outcome {
    let sc = match sc {
        Ok(sc) => sc,
        Err(e) => return Outcome::failed(one_line(&e)),
    };
    let run = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| closed_loop::simulate(&sc)));
    match run {
        Err(p) => {
            let msg = p
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| p.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown".into());
            Outcome::failed(format!("internal error (panic): {msg}").replace(['\n', '\r'], " "))
        }
        Ok(Err(e)) => Outcome::failed(one_line(&e)),
        Ok(Ok((_, log))) => Outcome::of(
            &Metrics::of(&log, sc.plant.dt),
            log.failure.clone().or_else(|| log.limit_failure()),
        ),
    }
}

/// Run case `index` of the spec and return its CSV cells.
pub fn run_case(spec: &SweepSpec, index: u64) -> Vec<String> {
    let case = spec.case(index);
    let outcome = run_scenario(spec.scenario(&case));
    row_cells(&case, &outcome)
}

/// The CSV cells of a case: index, scenario seed, inputs, metrics, status, reason.
pub fn row_cells(case: &Case, o: &Outcome) -> Vec<String> {
    let mut cells = vec![case.index.to_string(), case.scenario_seed.to_string()];
    cells.extend(case.values.iter().map(cell));
    cells.extend(
        o.metrics
            .iter()
            .map(|m| m.map_or(String::new(), |v| v.to_string())),
    );
    match &o.failure {
        None => cells.extend(["ok".to_string(), String::new()]),
        Some(r) => cells.extend(["failed".to_string(), r.clone()]),
    }
    cells
}
