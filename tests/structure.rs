//! The module structure of DESIGN §7 that issue 8 §6 asks to hold: imports
//! flow one way. Read from the sources, so a backward import fails here.

use std::path::Path;

/// Every `use` line of the Rust files at `paths` (files or directories).
fn use_lines(paths: &[&str]) -> Vec<(String, String)> {
    let mut out = Vec::new();
    for p in paths {
        let p = Path::new(p);
        let files: Vec<_> = if p.is_dir() {
            std::fs::read_dir(p).unwrap().map(|e| e.unwrap().path()).collect()
        } else {
            vec![p.to_path_buf()]
        };
        for f in files
            .into_iter()
            .filter(|f| f.extension().is_some_and(|e| e == "rs"))
        {
            for l in std::fs::read_to_string(&f).unwrap().lines() {
                let t = l.trim_start();
                if t.starts_with("use ") || t.starts_with("pub use ") {
                    out.push((f.display().to_string(), t.to_string()));
                }
            }
        }
    }
    out
}

/// The scenario describes a run; the simulation reads it. The scenario
/// (and its `[sensor]` table) imports nothing of `sim`.
#[test]
fn scenario_does_not_import_the_simulation() {
    for (file, line) in use_lines(&["src/scenario.rs", "src/scenario"]) {
        assert!(!line.contains("sim::"), "{file}: `{line}`");
    }
}

/// External forces map to joint space in the model, so the disturbances
/// need no plant implementation to compute them.
#[test]
fn disturbances_do_not_import_a_plant_implementation() {
    for (file, line) in use_lines(&["src/disturbance"]) {
        assert!(
            !line.contains("AnalyticPlant") && !line.contains("EnginePlant"),
            "{file}: `{line}`"
        );
    }
}
