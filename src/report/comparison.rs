//! The report of a comparison (`compare --controllers`, `compare --plants`):
//! each run's own outputs in `DIR/<label>/` (log.csv, summary.json, plots),
//! one table of the same metrics for all (`comparison.csv`, `comparison.md`),
//! and plots overlaying log ‖e‖ and the torques of every run.

use super::output::OutputSet;
use super::plot::{Figure, grid};
use crate::compare::{Entry, Search, gains_text};
use crate::error::{Error, Result};
use crate::sim::metrics::Metrics;
use std::path::Path;

/// A row's status: "ok", "failed" (its [`crate::sim::status::RunStatus`]) or
/// "refused" (its setup refused it).
pub fn status_word(e: &Entry) -> &'static str {
    match &e.outcome {
        Err(_) => "refused",
        Ok(run) => run.status.word(),
    }
}

/// What a row's last column says: "no", or why the run failed or was refused.
pub fn failed_text(e: &Entry) -> String {
    match &e.outcome {
        Err(err) => format!("refused at setup: {}: {}", err.field, err.problem),
        Ok(run) if run.status.is_ok() => "no".into(),
        Ok(run) => run.status.reason(),
    }
}

/// Text as one cell of a Markdown table: `|` escaped, on one line.
pub fn md_cell(text: &str) -> String {
    text.replace('|', "\\|").replace(['\n', '\r'], " ")
}

fn sci(v: f64) -> String {
    if v.is_nan() {
        "–".into()
    } else {
        format!("{v:.2e}")
    }
}

fn fixed(v: f64, digits: usize) -> String {
    if v.is_nan() {
        "–".into()
    } else if v.abs() >= 1e5 {
        format!("{v:.2e}")
    } else {
        format!("{v:.digits$}")
    }
}

fn time(t: Option<f64>) -> String {
    t.map_or("never".into(), |t| format!("{t:.3}"))
}

/// The header of comparison.md's table.
const MD_HEADER: [&str; 15] = [
    "controller",
    "plant",
    "max ‖e‖ after 2 s (m)",
    "RMS ‖e‖ after 2 s (m)",
    "T(1e-3) (s)",
    "T(1e-4) (s)",
    "T(1e-5) (s)",
    "max \\|τ\\| (N·m)",
    "RMS ‖τ‖ (N·m)",
    "max \\|Δτ\\|/step (N·m)",
    "TV(τ) (N·m)",
    "∫‖τ‖² dt (N²·m²·s)",
    "max \\|τ_i\\|/effort",
    "failed?",
    "",
];

/// The unit of τ in the tables ([`super::torque_unit`] of the compared robot).
fn torque_unit(entries: &[Entry]) -> &'static str {
    entries
        .iter()
        .find_map(|e| e.outcome.as_ref().ok())
        .map_or("N·m", |r| super::torque_unit(&r.setup.plant_model))
}

/// What the columns hold, under the table.
const LEGEND: &str = "Columns: max and RMS ‖e‖ after 2 s are the error floor over [2 s, end], shown for ok runs only (a failed run has no floor: its error describes the failure; the CSV keeps its numbers beside its status); T(ε) the time after which ‖e‖ stays below ε (never: it does not, or the run ended); max |τ| and RMS ‖τ‖ of the applied torque; max |Δτ|/step the largest change of τ between two control periods after 0.5 s (– when the run ended before); TV(τ) = Σ |Δτ| over the run (total variation: the chattering); ∫‖τ‖² dt the control effort; max |τ_i|/effort the largest commanded torque over its URDF effort limit; failed? no, or the run's failures (its status).";

fn md_row(e: &Entry) -> Vec<String> {
    let plant = crate::compare::plant_name(e.plant).to_string();
    match &e.outcome {
        Err(_) => {
            let mut r = vec![e.label.clone(), plant];
            r.extend(std::iter::repeat_n("–".to_string(), 11));
            r.push(failed_text(e));
            r
        }
        Ok(run) => {
            let m = &run.metrics;
            let [t3, t4, t5] = m.convergence_time.all().map(|(_, t)| time(t));
            // The floor columns for an ok run only (`RunStatus::error_floor`).
            let floor = run.status.error_floor(m);
            vec![
                e.label.clone(),
                plant,
                floor.map_or("–".into(), sci),
                floor.map_or("–".into(), |_| sci(m.rms_error_after_2s)),
                t3,
                t4,
                t5,
                fixed(m.max_abs_tau, 3),
                fixed(m.rms_tau, 3),
                fixed(m.max_abs_dtau_after_0_5s, 4),
                fixed(m.torque_total_variation, 2),
                fixed(m.control_effort, 3),
                m.max_effort_ratio.map_or("–".into(), |r| fixed(r, 3)),
                failed_text(e),
            ]
        }
    }
}

/// The comparison as a Markdown table (also what the terminal shows).
pub fn markdown_table(entries: &[Entry]) -> String {
    let unit = torque_unit(entries);
    let header: Vec<String> = MD_HEADER[..14]
        .iter()
        .map(|h| {
            if unit == "N·m" {
                h.to_string()
            } else {
                // `|` escaped: the header is a Markdown table row.
                let unit = unit.replace('|', "\\|");
                h.replace("N²·m²·s", &format!("({unit})²·s"))
                    .replace("(N·m)", &format!("({unit})"))
            }
        })
        .collect();
    let mut s = format!("| {} |\n", header.join(" | "));
    s += &format!("|{}\n", "---|".repeat(header.len()));
    for e in entries {
        let cells: Vec<String> = md_row(e).iter().map(|c| md_cell(c)).collect();
        s += &format!("| {} |\n", cells.join(" | "));
    }
    s
}

/// Each run's warnings under the table, as `run` prints its own under its
/// table ("" when there are none).
pub fn warning_lines(entries: &[Entry]) -> String {
    let mut s = String::new();
    for e in entries {
        for w in e.outcome.iter().flat_map(|r| &r.warnings) {
            s += &format!("\nWARNING ({}): {w}\n", e.label);
        }
    }
    s
}

/// The presets of the comparison, one line each (their gains and options are
/// in each run's summary.json).
pub fn preset_lines(entries: &[Entry]) -> String {
    let mut s = String::new();
    let mut seen: Vec<&str> = Vec::new();
    for e in entries {
        if seen.contains(&e.preset.name.as_str()) {
            continue;
        }
        seen.push(&e.preset.name);
        let gains = e
            .preset
            .spec
            .baseline_gains()
            .map_or(String::new(), |g| format!(" — {}", gains_text(&g)));
        s += &format!("* `{}`: {}{gains}\n", e.preset.name, e.preset.about);
    }
    s
}

/// The run names (first column: each run's directory) of the comparison.csv
/// at `path`; none when there is no such file or it does not read as one.
pub fn earlier_rows(path: &Path) -> Vec<String> {
    let Ok(mut r) = csv::Reader::from_path(path) else {
        return Vec::new();
    };
    if r.headers()
        .map(|h| h.get(0) != Some("controller"))
        .unwrap_or(true)
    {
        return Vec::new();
    }
    r.records()
        .flatten()
        .filter_map(|rec| rec.get(0).map(str::to_string))
        .collect()
}

/// comparison.csv: one row per run, the metrics of comparison.md as numbers
/// (shortest round-trip form; empty = none, e.g. a T(ε) never reached).
fn write_csv(set: &mut OutputSet, path: &Path, entries: &[Entry]) -> Result<()> {
    let header = [
        "controller",
        "plant",
        "status",
        "reason",
        "max_error_after_2s",
        "rms_error_after_2s",
        "t_1e-3",
        "t_1e-4",
        "t_1e-5",
        "max_abs_tau",
        "rms_tau",
        "max_abs_dtau_after_0_5s",
        "torque_total_variation",
        "control_effort",
        "max_effort_ratio",
        "final_time",
    ];
    let num = |v: f64| {
        if v.is_finite() {
            v.to_string()
        } else {
            String::new()
        }
    };
    let opt = |v: Option<f64>| v.map_or(String::new(), num);
    let io = |e: csv::Error| Error::new("comparison.csv", e.to_string(), "").in_file(path);
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(header).map_err(io)?;
    for e in entries {
        let mut row = vec![
            e.label.clone(),
            crate::compare::plant_name(e.plant).to_string(),
            status_word(e).to_string(),
            match &e.outcome {
                Ok(run) if run.status.is_ok() => String::new(),
                _ => failed_text(e),
            },
        ];
        match &e.outcome {
            Err(_) => row.extend(std::iter::repeat_n(String::new(), header.len() - 4)),
            Ok(run) => {
                let m: &Metrics = &run.metrics;
                row.extend([num(m.max_error_after_2s), num(m.rms_error_after_2s)]);
                row.extend(m.convergence_time.all().map(|(_, t)| opt(t)));
                row.extend([
                    num(m.max_abs_tau),
                    num(m.rms_tau),
                    num(m.max_abs_dtau_after_0_5s),
                    num(m.torque_total_variation),
                    num(m.control_effort),
                    opt(m.max_effort_ratio),
                    num(m.final_time),
                ]);
            }
        }
        w.write_record(&row).map_err(io)?;
    }
    let bytes = w
        .into_inner()
        .map_err(|e| Error::new("comparison.csv", e.to_string(), "").in_file(path))?;
    set.write(path, &bytes)
}

/// Overlays of every run: log ‖e‖(t) and each joint's torque.
pub fn figures(title: &str, entries: &[Entry]) -> Vec<Figure> {
    let mut error = Figure::new(format!("{title}: task error"), "t (s)", "‖e‖ (m)").with_log_y();
    let runs: Vec<(&Entry, &crate::compare::Run)> = entries
        .iter()
        .filter_map(|e| e.outcome.as_ref().ok().map(|r| (e, r)))
        .collect();
    let n = runs.first().map_or(0, |(_, r)| r.setup.plant_model.dof());
    let mut torques: Vec<Figure> = (0..n)
        .map(|i| {
            let joint = &runs[0].1.setup.plant_model.chain.links[i].joint;
            // This joint's own unit: a force for a prismatic joint.
            let unit = match joint.kind {
                crate::model::chain::JointKind::Prismatic => "N",
                crate::model::chain::JointKind::Revolute => "N·m",
            };
            Figure::new(
                format!("{title}: τ{} ({})", i + 1, joint.name),
                "t (s)",
                format!("τ ({unit})"),
            )
        })
        .collect();
    // Each run keeps its palette slot (colour and pattern: distinct for up
    // to eight) in every overlay, whichever runs drew nothing.
    for (slot, (e, r)) in runs.iter().enumerate() {
        let Some(tr) = &r.traces else { continue };
        let label = if r.status.is_ok() {
            e.label.clone()
        } else {
            format!("{} ({})", e.label, r.status.word())
        };
        error.push(tr.error.series(label.clone()).with_slot(slot));
        for (fig, t) in torques.iter_mut().zip(&tr.torques) {
            fig.push(t.series(label.clone()).with_slot(slot));
        }
    }
    let mut out = vec![error];
    out.extend(torques);
    out
}

/// Write comparison.csv, comparison.md, error.svg, `torques_<i>.svg` and
/// dashboard.svg into `dir` (each run wrote its own outputs into
/// `dir/<label>/` as it ran: [`crate::compare::run_all`]); without plots,
/// the plots of an earlier comparison in `dir` are removed. `heading` opens comparison.md; `notes` (e.g. the
/// gain search) follow the table. The files are kept in `set`, whose
/// commit (the caller's, with the runs' files) moves them into place.
/// Returns the Markdown table.
pub fn write(
    set: &mut OutputSet,
    dir: &Path,
    heading: &str,
    entries: &[Entry],
    notes: &str,
    plots: bool,
) -> Result<String> {
    mark_stale_plots(set, dir, plots);
    write_csv(set, &dir.join("comparison.csv"), entries)?;
    let table = markdown_table(entries) + &warning_lines(entries);
    let md = format!(
        "{heading}\n\n{}\n{table}\n{LEGEND}\n\n{notes}",
        preset_lines(entries)
    );
    set.write(&dir.join("comparison.md"), md.as_bytes())?;
    if plots {
        let title = entries
            .iter()
            .find_map(|e| e.outcome.as_ref().ok())
            .map_or("comparison".to_string(), |r| r.setup.scenario.name.clone());
        let figs = figures(&title, entries);
        set.write(&dir.join("error.svg"), figs[0].to_svg().as_bytes())?;
        for (i, f) in figs.iter().enumerate().skip(1) {
            set.write(&dir.join(format!("torques_{i}.svg")), f.to_svg().as_bytes())?;
        }
        set.write(&dir.join("dashboard.svg"), grid(&figs, 2).as_bytes())?;
    }
    super::html::write_files_page(set, dir, "comparison", &["comparison.md"], &["dashboard.svg"])?;
    Ok(table)
}

/// Without plots, mark the overlay plots an earlier comparison left in
/// `dir` for removal with `set`'s commit (with plots they are rewritten).
fn mark_stale_plots(set: &mut OutputSet, dir: &Path, plots: bool) {
    // Only beside an earlier comparison's table are they its plots: a
    // user's error.svg elsewhere is not ours to remove.
    if !dir.join("comparison.md").is_file() {
        return;
    }
    let Ok(list) = std::fs::read_dir(dir) else {
        return;
    };
    for f in list.filter_map(|f| f.ok()) {
        let name = f.file_name().to_string_lossy().into_owned();
        let overlay = name == "error.svg"
            || name == "dashboard.svg"
            || (name.starts_with("torques_") && name.ends_with(".svg"));
        if overlay && !plots {
            set.remove_on_commit(&f.path());
        }
    }
}

/// A gain search as Markdown: every candidate, its floor, peak and verdict.
pub fn search_table(s: &Search) -> String {
    let mut out = format!(
        "Gain search for `{}` ({} runs; budget: peak |τ| ≤ {:.3} N·m):\n\n| gains | max ‖e‖ after 2 s (m) | max \\|τ\\| (N·m) | verdict |\n|---|---|---|---|\n",
        s.kind.name(),
        s.candidates.len(),
        s.budget
    );
    for (i, c) in s.candidates.iter().enumerate() {
        // A failed run has no floor (README, "The run's status"): "–".
        let (floor, peak) = c.metrics.as_ref().map_or(("–".into(), "–".into()), |m| {
            let floor = if c.ok {
                sci(m.max_error_after_2s)
            } else {
                "–".into()
            };
            (floor, fixed(m.max_abs_tau, 3))
        });
        let verdict = if s.winner == Some(i) {
            "**winner**".to_string()
        } else {
            md_cell(c.rejected.as_deref().unwrap_or("admissible"))
        };
        out += &format!("| {} | {floor} | {peak} | {verdict} |\n", gains_text(&c.gains));
    }
    match s.winner_gains() {
        Some(g) => out += &format!("\nWinner: {}\n", gains_text(&g)),
        None => out += "\nNo admissible gains: every candidate failed or exceeded the budget.\n",
    }
    out
}
