//! `tsm-testbed robustness`: run every scenario of a directory (each on its
//! own plant, as its file says) and tabulate what matters for robustness
//! (DESIGN §5): the error floor, the convergence times, the largest torque
//! step, and the run's status — a failed run shows its failure instead of a
//! floor. The table is markdown, ready for the README.

use super::output::OutputSet;
use super::run_report::run_into_set;
use crate::error::{Error, Result};
use crate::scenario::Scenario;
use crate::sim::closed_loop::Setup;
use crate::sim::metrics::Metrics;
use crate::sim::status::RunStatus;
use std::path::{Path, PathBuf};

/// One scenario's line of the table.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// File stem (e.g. `tool_sinusoid`).
    pub scenario: String,
    /// The scenario's description.
    pub description: String,
    /// The run's metrics (DESIGN §5).
    pub metrics: Metrics,
    /// The run's one status.
    pub status: RunStatus,
    /// Its error floor ([`crate::sim::closed_loop::Run::error_floor`]):
    /// None for a failed run, or one that ends before 2 s.
    pub floor: Option<f64>,
}

/// The `*.toml` files of `dir` (any case: `A.TOML` too), sorted by name.
pub fn scenario_files(dir: &Path) -> Result<Vec<PathBuf>> {
    let entries = std::fs::read_dir(dir).map_err(|e| {
        Error::new(
            "--dir",
            format!(
                "cannot read {}: {e}{}",
                dir.display(),
                crate::error::working_directory_note(dir, &e)
            ),
            "give a directory of scenario files, e.g. --dir scenarios/robustness",
        )
    })?;
    let mut files: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x.eq_ignore_ascii_case("toml")) && p.is_file())
        .collect();
    files.sort();
    if files.is_empty() {
        return Err(Error::new(
            "--dir",
            format!("{} holds no .toml scenario", dir.display()),
            "point --dir at a directory of scenario files, e.g. scenarios/robustness",
        ));
    }
    // Each scenario's run goes to OUT/<stem>/: two stems alike (a.toml and
    // a.TOML) would write one directory, and a stem that is one of the
    // suite's own files (report.html.toml) would stand where that file goes.
    let stem = |p: &PathBuf| {
        p.file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default()
    };
    for (k, f) in files.iter().enumerate() {
        let name = stem(f);
        if let Some(g) = files[..k].iter().find(|g| stem(g).eq_ignore_ascii_case(&name)) {
            return Err(Error::new(
                "--dir",
                format!(
                    "{} and {} would both write their run to OUT/{name}/",
                    g.display(),
                    f.display()
                ),
                "rename one of the two files",
            ));
        }
        if ["report.html", "robustness.md"]
            .iter()
            .any(|r| r.eq_ignore_ascii_case(&name))
        {
            return Err(Error::new(
                "--dir",
                format!(
                    "{}'s run would go to OUT/{name}/, where the suite writes its own {name}",
                    f.display()
                ),
                "rename the file",
            ));
        }
    }
    Ok(files)
}

/// Load and set up one scenario file (every check that needs no run).
fn set_up(path: &Path) -> Result<Setup> {
    Setup::new(&Scenario::load(path)?).map_err(|e| e.in_file(path))
}

/// Run a set-up scenario; write its report (log.csv, summary.json, no
/// plots) into `out/<stem of path>/`, kept in `outputs` for the suite's commit.
fn run_set_up(path: &Path, setup: &Setup, out: &Path, outputs: &mut OutputSet) -> Result<Row> {
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    super::output::refuse_other_commands_outputs(&out.join(&stem), "run")?;
    let (run, _, _) = run_into_set(&out.join(&stem), setup, false, &mut |_| {}, outputs)?;
    Ok(Row {
        scenario: stem,
        description: setup.scenario.description.clone(),
        floor: run.error_floor(),
        metrics: run.metrics,
        status: run.status,
    })
}

/// Run every scenario of `dir`, writing each report under `out` and the
/// table to `out/robustness.md`; `progress` gets each finished row. Every
/// file is loaded and set up first, so bad ones are reported before any
/// runs (not after the ones before them in the directory have), all of them
/// in one error: a suite is fixed in one pass, not one file per attempt.
pub fn run_dir(dir: &Path, out: &Path, progress: &mut dyn FnMut(&Row)) -> Result<(Vec<Row>, String)> {
    let mut set: Vec<(PathBuf, Setup)> = Vec::new();
    let mut refused: Vec<Error> = Vec::new();
    for f in scenario_files(dir)? {
        match set_up(&f) {
            Ok(setup) => set.push((f, setup)),
            Err(e) => refused.push(e),
        }
    }
    match refused.len() {
        0 => {}
        1 => return Err(refused.remove(0)),
        n => {
            let each: Vec<String> = refused
                .iter()
                .map(|e| format!("  {e}").replace('\n', "\n  "))
                .collect();
            return Err(Error::new(
                "--dir",
                format!(
                    "{n} of the {} scenarios of {} are refused, so none was run:\n{}",
                    n + set.len(),
                    dir.display(),
                    each.join("\n")
                ),
                "fix each file as its message says (or move it out of the directory), then run the suite again",
            ));
        }
    }
    // Every run's report, the table and its page move into place together,
    // or (an error, an interrupt) none does: `out` then describes the
    // earlier suite alone, never its table beside this suite's runs.
    let noted = |e| {
        super::output::earlier_outputs_noted(
            e,
            out,
            "robustness suite",
            &["robustness.md"],
            "its robustness.md and each scenario's directory",
        )
    };
    super::output::refuse_other_commands_outputs(out, "robustness")?;
    let mut outputs = OutputSet::new();
    outputs.refuse_others_at_commit(out, "robustness");
    let mut rows = Vec::new();
    let mut kept = Vec::new();
    for (f, setup) in &set {
        let row = run_set_up(f, setup, out, &mut outputs).map_err(noted)?;
        progress(&row);
        kept.push(out.join(&row.scenario));
        rows.push(row);
    }
    let earlier = earlier_rows(&out.join("robustness.md"));
    outputs.remove_earlier_runs_on_commit(out, &earlier, &kept, &super::run_report::is_run_file);
    let table = markdown(&rows);
    outputs
        .write(&out.join("robustness.md"), table.as_bytes())
        .map_err(noted)?;
    super::html::write_files_page(&mut outputs, out, "robustness", &["robustness.md"], &[]).map_err(noted)?;
    outputs.commit().map_err(noted)?;
    Ok((rows, table))
}

/// The scenario names (first column: each run's directory) of the
/// robustness.md at `path`; none when there is no such file.
pub fn earlier_rows(path: &Path) -> Vec<String> {
    let Ok(text) = std::fs::read_to_string(path) else {
        return Vec::new();
    };
    text.lines()
        .skip(2) // the header and its |---| line
        .filter_map(|l| first_cell(l.strip_prefix("| ")?))
        .collect()
}

/// The first cell of a table row's text after its opening "| ", as
/// [`markdown`] wrote it with `md_cell`: up to the first unescaped " | ",
/// with each "\|" read back as "|" (a scenario file `x | y.toml`).
fn first_cell(rest: &str) -> Option<String> {
    let mut cell = String::new();
    let mut chars = rest.chars().peekable();
    while let Some(c) = chars.next() {
        match c {
            '\\' if chars.peek() == Some(&'|') => {
                cell.push('|');
                chars.next();
            }
            '|' => return cell.strip_suffix(' ').map(str::to_string),
            c => cell.push(c),
        }
    }
    None
}

fn time(t: Option<f64>) -> String {
    t.map_or("never".into(), |t| format!("{t:.3} s"))
}

/// The markdown table: scenario, floor, T(ε) for each ε of `sim::metrics::EPSILONS`, max |Δτ| %, status.
pub fn markdown(rows: &[Row]) -> String {
    let mut s = String::from(
        "| scenario | floor: max ‖e‖, t ≥ 2 s | T(1e-3) | T(1e-4) | T(1e-5) | max \\|Δτ\\| per step | status |\n\
         |---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        let floor = r.floor.map_or("—".into(), |f| format!("{f:.2e} m"));
        // No torque step after 0.5 s (a run that ended before): none, not 0 %.
        let dtau = if r.metrics.dtau_ratio.is_finite() {
            format!("{:.2} %", 100.0 * r.metrics.dtau_ratio)
        } else {
            "—".into()
        };
        let status = if r.status.is_ok() {
            "ok".to_string()
        } else {
            // What happened and when, e.g. "sliding lost at t = 0.100 s".
            let heads: Vec<String> = r.status.failures.iter().map(|f| f.headline()).collect();
            super::comparison::md_cell(&heads.join("; "))
        };
        let ts: Vec<String> = r
            .metrics
            .convergence_time
            .all()
            .iter()
            .map(|&(_, t)| time(t))
            .collect();
        s += &format!(
            "| {} | {floor} | {} | {} | {} | {dtau} | {status} |\n",
            super::comparison::md_cell(&r.scenario),
            ts[0],
            ts[1],
            ts[2],
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::first_cell;

    /// A scenario's name is read back as `markdown` wrote it: "x | y"
    /// (escaped "x \\| y") is one cell, not "x" (QA: a rerun removed a
    /// user's run directory x and kept "x | y").
    #[test]
    fn a_rows_first_cell_reads_escaped_bars_back() {
        assert_eq!(first_cell("x \\| y | 1.0e-6 m | ok |").as_deref(), Some("x | y"));
        assert_eq!(first_cell("plain | ok |").as_deref(), Some("plain"));
        assert_eq!(first_cell("no end"), None);
    }
}
