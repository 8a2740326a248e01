//! Run a scenario from code and read its summary.
//!
//! The scenario is the shipped default, but its robot is given as URDF text
//! held in memory (as a program that generates or downloads its robot
//! would), and two fields are changed in code before the run. The run writes
//! its report (log.csv, summary.json, report.html) into `out/example_run/`,
//! and the example reads summary.json back as a tool would.
//!
//!     cargo run --example run_scenario

use std::path::Path;
use tsm_testbed::report::run_report::run_into;
use tsm_testbed::scenario::Scenario;
use tsm_testbed::sim::closed_loop::Setup;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut scenario = Scenario::load(Path::new("scenarios/default.toml"))?;
    scenario.name = "example_run".into();
    scenario.duration = 3.0;
    scenario.model.scale.mass = 0.8; // the controller believes the arm 20 % lighter
    let urdf = std::fs::read_to_string("robots/scara.urdf")?;
    let setup = Setup::from_urdf_text(&scenario, &urdf)?;
    let dir = Path::new("out/example_run");
    let (run, table, _) = run_into(dir, &setup, false, &mut |_| {})?;
    print!("{table}");

    // What a tool reads: summary.json (status, reason, metrics, bounds, …).
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json"))?)?;
    // JSON numbers are f64 in shortest round-trip form (0.8200000000000001):
    // rounded for the reader, "none" where the field is null.
    let shown = |v: &serde_json::Value, f: fn(f64) -> String| v.as_f64().map_or("none".to_string(), f);
    println!(
        "summary.json: status {}, floor {} m, T(1e-4) = {} s, ρ = {}",
        summary["status"],
        shown(&summary["error_floor"], |x| format!("{x:.3e}")),
        shown(&summary["metrics"]["convergence_time"]["1e-4"], |x| format!(
            "{x:.3}"
        )),
        shown(&summary["bounds"]["rho"], |x| format!("{x:.4}"))
    );
    // The same verdict, typed, from the run itself.
    assert_eq!(summary["status"], run.status.word());
    std::process::exit(if run.status.is_ok() { 0 } else { 3 });
}
