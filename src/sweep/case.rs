//! One case of a sweep: build its scenario, run the closed loop silently
//! (no files), and keep only its summary metrics.

use super::outcome::Outcome;
use super::spec::{Case, SweepSpec};
use crate::error::Error;
use crate::scenario::Scenario;
use crate::sim::closed_loop;

/// An error as one line of text (for the CSV's reason column), with the
/// file it names first: a URDF's read or parse error is the file's.
pub fn one_line(e: &Error) -> String {
    let mut s = match &e.file {
        Some(file) => format!("{}: {}: {}", file.display(), e.field, e.problem),
        None => format!("{}: {}", e.field, e.problem),
    };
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
        Ok(Ok((_, run))) => Outcome::of(&run),
    }
}

/// Run case `index` of the spec and return its CSV cells.
pub fn run_case(spec: &SweepSpec, index: u64) -> Vec<String> {
    let case = spec.case(index);
    let outcome = run_scenario(spec.scenario(&case));
    row_cells(spec, &case, &outcome)
}

/// The CSV cells of a case: index, scenario seed, the fingerprints, inputs
/// ([`SweepSpec::identity_cells`]), metrics, status, reason.
pub fn row_cells(spec: &SweepSpec, case: &Case, o: &Outcome) -> Vec<String> {
    let mut cells = spec.identity_cells(case);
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
