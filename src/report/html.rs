//! `report.html`: one self-contained page per run that a person opens in a
//! browser — the arm replayed along its path, the error decade by decade,
//! the torques against their limits, the sliding variable against its band.
//!
//! The page is built from the run's own files (`log.csv` and
//! `summary.json` in the output directory), so it shows exactly what the run
//! wrote and holds no state of its own. It needs no network: its plots are
//! inline SVG (from [`super::plot`], decimated per pixel column), its data one
//! inline JSON block, its script plain JavaScript. Its size is bounded for any
//! run length: the plots are decimated into at most [`PLOT_BUCKETS`] time
//! buckets and the replay into at most [`REPLAY_FRAMES`] frames, both chosen
//! deterministically from the row index.
//!
//! The page marks `<body data-ready="1">` once it has drawn, the replay is the
//! element `#arm` and the scrub control `<input id="scrub" type="range">`; a
//! URL fragment `#t=SECONDS` moves the scrub there on load (so a headless
//! browser can check that the pose follows the scrub).

use super::output::OutputSet;
use super::plot::{Figure, Series, grid};
use super::readable;
use crate::error::{Error, Result};
use crate::model::Model;
use crate::model::kinematics::body_poses;
use serde_json::{Value, json};
use std::fmt::Write as _;
use std::path::Path;

/// Largest number of replay frames (the replay's time resolution).
pub const REPLAY_FRAMES: usize = 1500;
/// Largest number of time buckets of each plotted series (before the plot's
/// own per-pixel decimation).
pub const PLOT_BUCKETS: usize = 1000;
/// Convergence levels drawn on the error plot (m).
const LEVELS: [f64; 3] = [1e-3, 1e-4, 1e-5];

/// Write `dir/report.html` into the run's `set` from `dir/log.csv` and
/// `dir/summary.json` as the set holds them (written, not yet in place);
/// `model` is the plant's model (it draws the arm).
pub fn write_run_html(set: &mut OutputSet, dir: &Path, model: &Model) -> Result<()> {
    let summary = read_summary(&set.current(&dir.join("summary.json")))?;
    let log = RunColumns::read(&set.current(&dir.join("log.csv")), model)?;
    let html = render(&summary, &log, model);
    set.write(&dir.join("report.html"), html.as_bytes())
}

fn read_summary(path: &Path) -> Result<Value> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, "summary.json", e))?;
    serde_json::from_str(&text).map_err(|e| {
        Error::new(
            "summary.json",
            format!("not valid JSON: {e}"),
            "rerun the scenario to rewrite its outputs",
        )
        .in_file(path)
    })
}

/// Min/max-preserving decimation of one time series into fixed time buckets:
/// each bucket keeps its first, lowest, highest and last point, so spikes
/// and chattering survive and memory does not grow with the run's length.
#[derive(Debug, Clone)]
struct Decimated {
    t_end: f64,
    buckets: Vec<Option<[(f64, f64); 4]>>,
}

impl Decimated {
    fn new(t_end: f64) -> Decimated {
        Decimated {
            t_end: t_end.max(f64::MIN_POSITIVE),
            buckets: vec![None; PLOT_BUCKETS],
        }
    }

    fn push(&mut self, t: f64, y: f64) {
        let k = ((t / self.t_end) * PLOT_BUCKETS as f64).floor();
        let k = (k.max(0.0) as usize).min(PLOT_BUCKETS - 1);
        match &mut self.buckets[k] {
            None => self.buckets[k] = Some([(t, y); 4]),
            Some([_, lo, hi, last]) => {
                if y < lo.1 {
                    *lo = (t, y);
                }
                if y > hi.1 {
                    *hi = (t, y);
                }
                *last = (t, y);
            }
        }
    }

    /// The kept points in time order.
    fn points(&self) -> (Vec<f64>, Vec<f64>) {
        let mut pts: Vec<(f64, f64)> = Vec::new();
        for b in self.buckets.iter().flatten() {
            let mut four = *b;
            four.sort_by(|a, b| a.0.total_cmp(&b.0));
            for p in four {
                if pts.last() != Some(&p) {
                    pts.push(p);
                }
            }
        }
        pts.into_iter().unzip()
    }

    fn series(&self, label: impl Into<String>) -> Series {
        let (x, y) = self.points();
        Series::new(label, x, y)
    }
}

/// The columns of log.csv the page shows: decimated series for the plots,
/// sampled frames for the replay.
struct RunColumns {
    n: usize,
    m: usize,
    t_end: f64,
    error_norm: Decimated,
    error: Vec<Decimated>,
    tau: Vec<Decimated>,
    dtau: Vec<Decimated>,
    s_norm: Decimated,
    gamma: Decimated,
    gamma_range: (f64, f64),
    frames: Frames,
}

/// The replay: one entry per frame.
#[derive(Default)]
struct Frames {
    t: Vec<f64>,
    /// World positions of the base, each joint and the tool, flattened (x, y, z, …).
    arm: Vec<Vec<f64>>,
    q: Vec<Vec<f64>>,
    p: Vec<Vec<f64>>,
    pd: Vec<Vec<f64>>,
    e: Vec<f64>,
    s: Vec<f64>,
    tau: Vec<Vec<f64>>,
}

fn column(header: &csv::StringRecord, name: &str, path: &Path) -> Result<usize> {
    header.iter().position(|h| h == name).ok_or_else(|| {
        Error::new(
            "log.csv",
            format!("no column \"{name}\""),
            "rerun the scenario to rewrite its outputs",
        )
        .in_file(path)
    })
}

impl RunColumns {
    fn read(path: &Path, model: &Model) -> Result<RunColumns> {
        let open = || {
            csv::Reader::from_path(path).map_err(|e| {
                Error::new(
                    "log.csv",
                    e.to_string(),
                    "rerun the scenario to rewrite its outputs",
                )
                .in_file(path)
            })
        };
        let bad = |line: usize, what: String| {
            Error::new(
                "log.csv",
                format!("line {line}: {what}"),
                "rerun the scenario to rewrite its outputs",
            )
            .in_file(path)
        };
        let n = model.dof();
        let m = model.task_dim();
        // First pass: the number of rows and the last time (for the frame stride and buckets).
        let (mut rows, mut t_end) = (0usize, 0.0f64);
        for rec in open()?.records() {
            let rec = rec.map_err(|e| bad(rows + 2, e.to_string()))?;
            rows += 1;
            t_end = rec.get(0).and_then(|v| v.parse().ok()).unwrap_or(t_end);
        }
        let stride = rows.div_ceil(REPLAY_FRAMES).max(1);
        let mut reader = open()?;
        let header = reader.headers().map_err(|e| bad(1, e.to_string()))?.clone();
        let idx = |name: String| column(&header, &name, path);
        let t_col = idx("t".into())?;
        let q_cols = (1..=n)
            .map(|i| idx(format!("q{i}")))
            .collect::<Result<Vec<_>>>()?;
        let p_cols = (1..=m)
            .map(|i| idx(format!("p{i}")))
            .collect::<Result<Vec<_>>>()?;
        let pd_cols = (1..=m)
            .map(|i| idx(format!("pd{i}")))
            .collect::<Result<Vec<_>>>()?;
        let e_cols = (1..=m)
            .map(|i| idx(format!("e{i}")))
            .collect::<Result<Vec<_>>>()?;
        let s_cols = (1..=m)
            .map(|i| idx(format!("s{i}")))
            .collect::<Result<Vec<_>>>()?;
        let tau_cols = (1..=n)
            .map(|i| idx(format!("tau{i}")))
            .collect::<Result<Vec<_>>>()?;
        let gamma_col = idx("gamma".into())?;
        let mut out = RunColumns {
            n,
            m,
            t_end,
            error_norm: Decimated::new(t_end),
            error: vec![Decimated::new(t_end); m],
            tau: vec![Decimated::new(t_end); n],
            dtau: vec![Decimated::new(t_end); n],
            s_norm: Decimated::new(t_end),
            gamma: Decimated::new(t_end),
            gamma_range: (f64::INFINITY, f64::NEG_INFINITY),
            frames: Frames::default(),
        };
        let mut prev_tau: Option<Vec<f64>> = None;
        for (k, rec) in reader.records().enumerate() {
            let line = k + 2;
            let rec = rec.map_err(|e| bad(line, e.to_string()))?;
            let num = |c: usize| -> Result<f64> {
                let cell = rec.get(c).unwrap_or("");
                cell.parse::<f64>().map_err(|_| {
                    bad(
                        line,
                        format!("cell \"{cell}\" of column {} is not a number", &header[c]),
                    )
                })
            };
            let vec_of = |cols: &[usize]| cols.iter().map(|&c| num(c)).collect::<Result<Vec<f64>>>();
            let t = num(t_col)?;
            let q = vec_of(&q_cols)?;
            let e = vec_of(&e_cols)?;
            let s = vec_of(&s_cols)?;
            let tau = vec_of(&tau_cols)?;
            let gamma = num(gamma_col)?;
            let e_norm = norm(&e);
            let s_norm = norm(&s);
            out.error_norm.push(t, e_norm);
            for (d, v) in out.error.iter_mut().zip(&e) {
                d.push(t, *v);
            }
            for (d, v) in out.tau.iter_mut().zip(&tau) {
                d.push(t, *v);
            }
            if let Some(prev) = &prev_tau {
                for ((d, v), p) in out.dtau.iter_mut().zip(&tau).zip(prev) {
                    d.push(t, (v - p).abs());
                }
            }
            out.s_norm.push(t, s_norm);
            out.gamma.push(t, gamma);
            if gamma.is_finite() {
                out.gamma_range = (out.gamma_range.0.min(gamma), out.gamma_range.1.max(gamma));
            }
            if k % stride == 0 || k + 1 == rows {
                let f = &mut out.frames;
                f.t.push(t);
                f.arm.push(arm_points(model, &q));
                f.p.push(vec_of(&p_cols)?);
                f.pd.push(vec_of(&pd_cols)?);
                f.e.push(e_norm);
                f.s.push(s_norm);
                f.tau.push(tau.clone());
                f.q.push(q);
            }
            prev_tau = Some(tau);
        }
        Ok(out)
    }
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// World positions of the base, of every joint and of the tool point at q
/// (the arm's skeleton; non-finite q gives non-finite points, which the page
/// skips).
fn arm_points(model: &Model, q: &[f64]) -> Vec<f64> {
    let poses = body_poses(&model.chain, q);
    let mut pts: Vec<f64> = poses.pos.iter().flat_map(|p| [p.x, p.y, p.z]).collect();
    let tool = model.tool_world(&poses);
    pts.extend([tool.x, tool.y, tool.z]);
    pts
}

/// A JSON number that stays valid JSON: non-finite values become null.
fn finite(v: f64) -> Value {
    if v.is_finite() { json!(v) } else { Value::Null }
}

fn finite_vec(v: &[f64]) -> Value {
    Value::Array(v.iter().map(|&x| finite(x)).collect())
}

fn esc(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// An SVG document for inline use (without its XML declaration).
fn inline_svg(svg: String) -> String {
    match svg.find("<svg") {
        Some(i) => svg[i..].to_string(),
        None => svg,
    }
}

/// The failure's time, if the summary states one (the first failure with a
/// time field; a failure without one happened at the log's end).
fn failure_time(summary: &Value, t_end: f64) -> Option<f64> {
    let failed = summary["status"].as_str() != Some("ok")
        || summary["failures"].as_array().is_some_and(|f| !f.is_empty());
    if !failed {
        return None;
    }
    let from_fields = summary["failures"]
        .as_array()
        .into_iter()
        .flatten()
        .find_map(|f| f.get("t").and_then(Value::as_f64));
    Some(from_fields.unwrap_or(t_end))
}

/// "ok", or "failed: " and the reason, as summary.json states them.
fn status_text(summary: &Value) -> String {
    match (summary["status"].as_str(), summary["reason"].as_str()) {
        (Some("ok"), _) => "ok".into(),
        (Some(word), Some(reason)) if !reason.is_empty() => format!("{word}: {reason}"),
        (Some(word), _) => word.into(),
        (None, _) => "unknown".into(),
    }
}

/// A vertical line from `lo` to `hi` at time `t`, as a dashed series.
fn vline(label: impl Into<String>, t: f64, lo: f64, hi: f64) -> Series {
    Series::new(label, vec![t, t], vec![lo, hi]).with_dash()
}

fn hline(label: impl Into<String>, t_end: f64, y: f64) -> Series {
    Series::new(label, vec![0.0, t_end], vec![y, y]).with_dash()
}

fn figures(summary: &Value, log: &RunColumns, model: &Model) -> Vec<Figure> {
    let t_end = log.t_end;
    let fail_t = failure_time(summary, t_end);
    // Error, log scale: ε lines, T(ε) markers, the floor, the failure.
    let mut error = Figure::new("task error ‖e‖", "t (s)", "‖e‖ (m)").with_log_y();
    error.push(log.error_norm.series("‖e‖"));
    let (_, e_vals) = log.error_norm.points();
    let e_hi = e_vals
        .iter()
        .copied()
        .filter(|v| v.is_finite())
        .fold(1e-3, f64::max);
    let times = &summary["metrics"]["convergence_time"];
    let mut tx = Vec::new();
    let mut ty = Vec::new();
    for eps in LEVELS {
        error.push(hline(format!("ε = {eps:.0e} m"), t_end, eps));
        let key = format!("{eps:e}");
        if let Some(t) = times.get(&key).and_then(Value::as_f64) {
            tx.push(t);
            ty.push(eps);
        }
    }
    if !tx.is_empty() {
        error.push(Series::new("T(ε)", tx, ty).with_markers());
    }
    if let Some(floor) = summary["error_floor"].as_f64() {
        error.push(Series::new(
            format!("floor {floor:.2e} m (t ≥ 2 s)"),
            vec![2.0, t_end],
            vec![floor, floor],
        ));
    }
    if let Some(t) = fail_t {
        error.push(vline(format!("failed at t = {t:.3} s"), t, 1e-9, e_hi));
    }
    // Error components once the error is small, where the path plot cannot
    // show them: from T(1e-4) (or from the start if it never got there).
    let t_zoom = times
        .get("1e-4")
        .and_then(Value::as_f64)
        .unwrap_or(0.0)
        .min(t_end);
    let names = model.task_axis_names();
    let axis = |k: usize| names[k];
    let mut components = Figure::new(
        format!("error components from t = {t_zoom:.2} s (µm)"),
        "t (s)",
        "e (µm)",
    );
    for (k, d) in log.error.iter().enumerate() {
        let (x, y) = d.points();
        let (x, y): (Vec<f64>, Vec<f64>) = x.into_iter().zip(y).filter(|(t, _)| *t >= t_zoom).unzip();
        components.push(Series::new(
            format!("e_{}", axis(k)),
            x,
            y.into_iter().map(|v| v * 1e6).collect(),
        ));
    }
    // Torques with their effort limits; a limit far off the torque's scale
    // (below a fifth of it used) is named in the title instead of drawn.
    let tau_max = log
        .tau
        .iter()
        .flat_map(|d| d.points().1)
        .filter(|v| v.is_finite())
        .fold(0.0, |a: f64, v| a.max(v.abs()));
    let mut off_scale = Vec::new();
    let mut limit_lines = Vec::new();
    for l in &model.chain.links {
        if let Some(effort) = l.joint.effort {
            if tau_max >= 0.2 * effort {
                limit_lines.push(hline(
                    format!("+effort {} ({effort})", l.joint.name),
                    t_end,
                    effort,
                ));
                limit_lines.push(hline(
                    format!("−effort {} ({effort})", l.joint.name),
                    t_end,
                    -effort,
                ));
            } else {
                off_scale.push(format!("{} ±{effort}", l.joint.name));
            }
        }
    }
    let title = if off_scale.is_empty() {
        "joint torques".to_string()
    } else {
        format!("joint torques (effort limits {} off scale)", off_scale.join(", "))
    };
    let unit = super::torque_unit(model);
    let mut torque = Figure::new(title, "t (s)", format!("τ ({unit})"));
    for (i, d) in log.tau.iter().enumerate() {
        torque.push(d.series(format!("τ{} ({})", i + 1, model.chain.links[i].joint.name)));
    }
    for line in limit_lines {
        torque.push(line);
    }
    let mut dtau = Figure::new(
        "torque step |Δτ| per logged step (chattering)",
        "t (s)",
        format!("|Δτ| ({unit})"),
    )
    .with_log_y();
    for (i, d) in log.dtau.iter().enumerate() {
        dtau.push(d.series(format!("|Δτ{}|", i + 1)));
    }
    // Sliding variable with the γh band.
    let h = summary["dt"].as_f64().unwrap_or(1e-3);
    let mut sliding = Figure::new("sliding variable ‖s‖ and the band γh", "t (s)", "‖s‖ (m/s²)").with_log_y();
    sliding.push(log.s_norm.series("‖s‖"));
    let (gx, gy) = log.gamma.points();
    if gy.iter().any(|g| *g > 0.0) {
        sliding.push(Series::new("γh", gx, gy.into_iter().map(|g| g * h).collect()).with_dash());
    }
    if let Some(t) = fail_t {
        sliding.push(vline(format!("failed at t = {t:.3} s"), t, 1e-9, 1e3));
    }
    vec![error, components, torque, dtau, sliding]
        .into_iter()
        .map(|f| f.with_size(620, 360))
        .collect()
}

/// `[x, …]` as JSON text (non-finite values as null, which the page skips).
fn json_numbers(out: &mut String, v: &[f64]) {
    out.push('[');
    for (k, x) in v.iter().enumerate() {
        if k > 0 {
            out.push(',');
        }
        if x.is_finite() {
            let _ = write!(out, "{x}");
        } else {
            out.push_str("null");
        }
    }
    out.push(']');
}

/// `[[x, …], …]` as JSON text.
fn json_rows(out: &mut String, rows: &[Vec<f64>]) {
    out.push('[');
    for (k, r) in rows.iter().enumerate() {
        if k > 0 {
            out.push(',');
        }
        json_numbers(out, r);
    }
    out.push(']');
}

/// The replay's data as JSON text (written directly: the frames are the
/// largest part of the page, and a JSON value tree of them would be several
/// times their size in memory).
fn replay_json(log: &RunColumns, model: &Model, summary: &Value) -> String {
    let f = &log.frames;
    let links = &model.chain.links;
    // The view box of each projection over every frame (m).
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for pts in &f.arm {
        for c in pts.chunks(3) {
            for a in 0..3 {
                if c[a].is_finite() && c[a].abs() < 1e3 {
                    lo[a] = lo[a].min(c[a]);
                    hi[a] = hi[a].max(c[a]);
                }
            }
        }
    }
    let meta = json!({
        "n": log.n,
        "m": log.m,
        "task_axes": model.task_axes,
        // The main view: the task plane of a 2-D task (x, y for a SCARA,
        // x, z for an arm turning about y), the top view of a 3-D one, which
        // then gets a side view (x, z) as well.
        "view": main_view(model),
        "side_view": model.task_dim() == 3,
        "joints": links.iter().map(|l| l.joint.name.clone()).collect::<Vec<_>>(),
        "lower": finite_vec(&links.iter().map(|l| l.joint.lower).collect::<Vec<_>>()),
        "upper": finite_vec(&links.iter().map(|l| l.joint.upper).collect::<Vec<_>>()),
        "effort": links.iter().map(|l| l.joint.effort.map_or(Value::Null, finite)).collect::<Vec<_>>(),
        "lo": finite_vec(&lo),
        "hi": finite_vec(&hi),
        "obstacles": summary.get("obstacles").cloned().unwrap_or(Value::Null),
    });
    // The meta object without its closing brace, then the frame arrays.
    let mut out = meta.to_string();
    out.pop();
    for (key, rows) in [
        ("arm", &f.arm),
        ("q", &f.q),
        ("p", &f.p),
        ("pd", &f.pd),
        ("tau", &f.tau),
    ] {
        let _ = write!(out, ",\"{key}\":");
        json_rows(&mut out, rows);
    }
    for (key, v) in [("t", &f.t), ("e", &f.e), ("s", &f.s)] {
        let _ = write!(out, ",\"{key}\":");
        json_numbers(&mut out, v);
    }
    out.push('}');
    out
}

fn header_rows(summary: &Value, log: &RunColumns, model: &Model) -> Vec<(String, String)> {
    let num = |v: &Value, unit: &str| {
        v.as_f64()
            .map_or("—".to_string(), |x| format!("{} {unit}", readable(x, 4)))
    };
    let sci = |v: &Value, unit: &str| v.as_f64().map_or("—".to_string(), |x| format!("{x:.3e} {unit}"));
    let times = &summary["metrics"]["convergence_time"];
    let conv = LEVELS
        .iter()
        .map(|eps| {
            let t = times.get(format!("{eps:e}")).and_then(Value::as_f64);
            format!(
                "T({eps:.0e}) = {}",
                t.map_or("never".into(), |t| format!("{t:.3} s"))
            )
        })
        .collect::<Vec<_>>()
        .join(", ");
    // Only the finite-time law has a switching gain (and bounds): a
    // baseline's γ column is 0 throughout, which is no range.
    let gamma = if summary["bounds"].is_null() {
        "— (no switching gain: not the finite-time law)".into()
    } else if log.gamma_range.0.is_finite() {
        format!("{:.4e} … {:.4e} m/s³", log.gamma_range.0, log.gamma_range.1)
    } else {
        "—".into()
    };
    // The plant's `[[disturbances]]` by kind, as the terminal table lists
    // them (their values are in summary.json).
    let disturbances: Vec<&str> = summary["disturbances"]
        .as_array()
        .map(|a| a.iter().filter_map(|d| d["kind"].as_str()).collect())
        .unwrap_or_default();
    let mut rows = vec![("status".to_string(), status_text(summary))];
    // Every warning of summary.json, as the terminal prints them under its
    // table: ρ near 1, a velocity limit exceeded, chattering, a region the
    // path leaves, an unreadable collision mesh.
    rows.extend(
        summary["warnings"]
            .as_array()
            .into_iter()
            .flatten()
            .filter_map(Value::as_str)
            .map(|w| ("WARNING".to_string(), w.to_string())),
    );
    rows.extend([
        (
            "floor: max ‖e‖ over [2 s, end]".into(),
            sci(&summary["error_floor"], "m"),
        ),
        ("convergence".into(), conv),
        (
            "ρ (eq. 10)".into(),
            summary["bounds"]["rho"]
                .as_f64()
                .map_or("—".to_string(), crate::control::bounds::rho_text),
        ),
        ("γ range".into(), gamma),
        ("controller".into(), controller_text(summary)),
        (
            "mismatch".into(),
            summary["mismatch"]["summary"].as_str().unwrap_or("—").to_string(),
        ),
        (
            "disturbances (plant only)".into(),
            if disturbances.is_empty() {
                "none".into()
            } else {
                disturbances.join(", ")
            },
        ),
        (
            "plant".into(),
            format!(
                "{} ({}, tool link {}), dt = {} s, {} substeps",
                summary["plant"].as_str().unwrap_or("—"),
                summary["plant_urdf"].as_str().unwrap_or("—"),
                summary["tool_link"].as_str().unwrap_or("—"),
                summary["dt"],
                summary["substeps"]
            ),
        ),
        (
            "max |τ|".into(),
            num(&summary["metrics"]["max_abs_tau"], super::torque_unit(model)),
        ),
        (
            "max |Δτ| per step after 0.5 s / max |τ|".into(),
            summary["metrics"]["dtau_ratio"]
                .as_f64()
                .map_or("—".into(), |r| format!("{:.2} %", 100.0 * r)),
        ),
    ]);
    rows
}

/// The world axes of the replay's main view (see `replay_json`).
fn main_view(model: &Model) -> [usize; 2] {
    if model.task_dim() == 2 {
        [model.task_axes[0], model.task_axes[1]]
    } else {
        [0, 1]
    }
}

/// The controller's name, with its anti-windup tracking time when that is
/// on: a law that moved v onto the applied torque behaves otherwise under
/// saturation, and the page should not show its run as the plain law's.
fn controller_text(summary: &Value) -> String {
    let name = summary["controller"].as_str().unwrap_or("—");
    match summary["options"][crate::control::finite_time::ANTI_WINDUP_OPTION].as_str() {
        Some(tt) if tt != "off" => format!("{name}, anti-windup T_t = {tt} s"),
        _ => name.to_string(),
    }
}

fn render(summary: &Value, log: &RunColumns, model: &Model) -> String {
    let name = summary["scenario"].as_str().unwrap_or("run");
    let view = main_view(model);
    let view_name = if view == [0, 1] {
        "top view".to_string()
    } else {
        let names = ["x", "y", "z"];
        format!(
            "{}-{} view ({} right, {} up)",
            names[view[0]], names[view[1]], names[view[0]], names[view[1]]
        )
    };
    let ok = status_text(summary) == "ok";
    let figs = figures(summary, log, model);
    let plots = inline_svg(grid(&figs, 2));
    let data = replay_json(log, model, summary).replace("</", "<\\/");
    let mut rows = String::new();
    for (k, v) in header_rows(summary, log, model) {
        let _ = writeln!(rows, "<tr><th>{}</th><td>{}</td></tr>", esc(&k), esc(&v));
    }
    let mut html = String::new();
    let _ = write!(
        html,
        r##"<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<title>{title} — tsm-testbed report</title>
<style>
body {{ font-family: DejaVu Sans, Helvetica, Arial, sans-serif; margin: 1.2em; color: #111; }}
h1 {{ font-size: 1.3em; margin: 0 0 .4em 0; }}
.status {{ display: inline-block; padding: .15em .6em; border-radius: .3em; color: #fff; background: {badge}; }}
table.head th {{ text-align: left; padding-right: 1em; font-weight: normal; color: #444; }}
table.head td {{ font-family: DejaVu Sans Mono, monospace; }}
#replay {{ display: flex; gap: 1em; align-items: flex-start; flex-wrap: wrap; margin: 1em 0; }}
#arm, #arm-side {{ border: 1px solid #bbb; background: #fcfcfc; }}
#controls {{ margin: .5em 0; }}
#scrub {{ width: 480px; vertical-align: middle; }}
#readout {{ font-family: DejaVu Sans Mono, monospace; white-space: pre; font-size: 13px; }}
.limits rect.bar {{ fill: #e8e8e8; }}
</style></head>
<body data-ready="0">
<h1>{title}: <span class="status">{status_word}</span></h1>
<table class="head">
{rows}</table>
<section id="replay">
<div>
<svg id="arm" width="480" height="480" viewBox="0 0 480 480" role="img" aria-label="arm replay, {view_name}">
<polyline id="path-desired" fill="none" stroke="#0072B2" stroke-width="3" stroke-opacity="0.35" points=""/>
<polyline id="path-actual" fill="none" stroke="#D55E00" stroke-width="1.2" points=""/>
<g id="obstacles" fill="#999" fill-opacity="0.5"></g>
<polyline id="arm-links" fill="none" stroke="#222" stroke-width="5" stroke-linecap="round" stroke-linejoin="round" points=""/>
<g id="arm-joints"></g>
<circle id="start" r="5" fill="none" stroke="#009E73" stroke-width="2"/>
<circle id="tool" r="4" fill="#D55E00"/>
<text x="8" y="18" font-size="12">{view_name}: desired (blue), tool trace (orange), start (green)</text>
</svg>
<div id="controls"><button id="play" type="button">play</button>
<input id="scrub" type="range" min="0" max="0" step="1" value="0" aria-label="time"></div>
</div>
<div>
<svg id="arm-side" width="360" height="240" viewBox="0 0 360 240" role="img" aria-label="arm replay, side view" style="display:none">
<polyline id="side-links" fill="none" stroke="#222" stroke-width="5" stroke-linecap="round" points=""/>
<polyline id="side-desired" fill="none" stroke="#0072B2" stroke-width="3" stroke-opacity="0.35" points=""/>
<text x="8" y="18" font-size="12">side view (x right, z up)</text>
</svg>
<div id="readout"></div>
<svg id="limits" class="limits" width="360" height="10"></svg>
</div>
</section>
<section id="plots">
{plots}
</section>
<script id="data" type="application/json">{data}</script>
<script>
{script}
</script>
</body></html>
"##,
        title = esc(name),
        badge = if ok { "#009E73" } else { "#D55E00" },
        status_word = if ok { "ok" } else { "failed" },
        rows = rows,
        plots = plots,
        data = data,
        script = SCRIPT,
        view_name = esc(&view_name),
    );
    html
}

/// The page's script: draws the replay frame chosen by the scrub control,
/// plays at real time, and marks the body ready once drawn.
const SCRIPT: &str = r##"
(function () {
  "use strict";
  window.addEventListener("error", function (ev) {
    document.body.setAttribute("data-errors", String(ev.message));
  });
  var D = JSON.parse(document.getElementById("data").textContent);
  var NS = "http://www.w3.org/2000/svg";
  var N = D.t.length;
  var scrub = document.getElementById("scrub");
  scrub.max = String(Math.max(N - 1, 0));
  function ok(v) { return typeof v === "number" && isFinite(v); }
  // World (m) to view pixels, equal aspect, for axes (a, b) of a W × H view.
  function mapper(a, b, W, H) {
    var lo = D.lo, hi = D.hi, pad = 24;
    var span = Math.max(hi[a] - lo[a], hi[b] - lo[b], 1e-6);
    var sc = Math.min((W - 2 * pad) / Math.max(hi[a] - lo[a], 1e-6), (H - 2 * pad) / Math.max(hi[b] - lo[b], 1e-6));
    if (!ok(sc)) { sc = (Math.min(W, H) - 2 * pad) / span; }
    var cx = (lo[a] + hi[a]) / 2, cy = (lo[b] + hi[b]) / 2;
    return function (x, y) { return [W / 2 + (x - cx) * sc, H / 2 - (y - cy) * sc]; };
  }
  // The main view's world axes (VA right, VB up), and the side view's (x, z).
  var VA = D.view[0], VB = D.view[1];
  var top = mapper(VA, VB, 480, 480), side = mapper(0, 2, 360, 240);
  // The task coordinates' world axes, for drawing p and p_d in the views.
  function world(p) { var w = [NaN, NaN, NaN]; for (var k = 0; k < D.m; k++) { w[D.task_axes[k]] = p[k]; } return w; }
  function pts(list, map, a, b) {
    var out = [];
    for (var i = 0; i < list.length; i++) {
      var w = list[i];
      var x = w[a], y = w[b];
      if (ok(x) && ok(y)) { var s = map(x, y); out.push(s[0].toFixed(1) + "," + s[1].toFixed(1)); }
    }
    return out.join(" ");
  }
  function toolWorld(i) { var a = D.arm[i]; return [a[a.length - 3], a[a.length - 2], a[a.length - 1]]; }
  var desired = D.pd.map(world), actual = [];
  for (var i = 0; i < N; i++) { actual.push(toolWorld(i)); }
  document.getElementById("path-desired").setAttribute("points", pts(desired, top, VA, VB));
  if (D.side_view) {
    document.getElementById("arm-side").style.display = "";
    document.getElementById("side-desired").setAttribute("points", pts(desired, side, 0, 2));
  }
  if (N > 0) {
    var s0 = top(actual[0][VA], actual[0][VB]);
    if (ok(s0[0]) && ok(s0[1])) { var st = document.getElementById("start"); st.setAttribute("cx", s0[0]); st.setAttribute("cy", s0[1]); }
  }
  // Obstacles (main view), when the run has any.
  (D.obstacles || []).forEach(function (o) {
    var pos = o.position || [0, 0, 0], c = top(pos[VA], pos[VB]), el;
    if (o.radius !== undefined && o.shape !== "box") {
      var r = top(pos[VA] + o.radius, pos[VB]);
      el = document.createElementNS(NS, "circle");
      el.setAttribute("cx", c[0]); el.setAttribute("cy", c[1]); el.setAttribute("r", Math.abs(r[0] - c[0]));
    } else if (o.size) {
      var a = top(pos[VA] - o.size[VA] / 2, pos[VB] + o.size[VB] / 2), b = top(pos[VA] + o.size[VA] / 2, pos[VB] - o.size[VB] / 2);
      el = document.createElementNS(NS, "rect");
      el.setAttribute("x", a[0]); el.setAttribute("y", a[1]); el.setAttribute("width", b[0] - a[0]); el.setAttribute("height", b[1] - a[1]);
    }
    if (el) { document.getElementById("obstacles").appendChild(el); }
  });
  // Joint-limit bars.
  var lim = document.getElementById("limits");
  lim.setAttribute("height", String(22 * D.n + 4));
  var marks = [];
  for (var j = 0; j < D.n; j++) {
    var y = 4 + 22 * j;
    var bar = document.createElementNS(NS, "rect");
    bar.setAttribute("class", "bar"); bar.setAttribute("x", 120); bar.setAttribute("y", y); bar.setAttribute("width", 220); bar.setAttribute("height", 14);
    lim.appendChild(bar);
    var lab = document.createElementNS(NS, "text");
    lab.setAttribute("x", 0); lab.setAttribute("y", y + 12); lab.setAttribute("font-size", "12");
    lab.textContent = D.joints[j] + (ok(D.lower[j]) ? "" : " (continuous)");
    lim.appendChild(lab);
    var mk = document.createElementNS(NS, "rect");
    mk.setAttribute("y", y - 2); mk.setAttribute("width", 4); mk.setAttribute("height", 18);
    lim.appendChild(mk);
    marks.push(mk);
  }
  var readout = document.getElementById("readout");
  function fmt(v) { return ok(v) ? v.toExponential(3) : "–"; }
  function draw(i) {
    if (N === 0) { return; }
    i = Math.max(0, Math.min(N - 1, i | 0));
    var a = D.arm[i], joints = [];
    for (var k = 0; k < a.length; k += 3) { joints.push([a[k], a[k + 1], a[k + 2]]); }
    document.getElementById("arm-links").setAttribute("points", pts(joints, top, VA, VB));
    document.getElementById("side-links").setAttribute("points", pts(joints, side, 0, 2));
    document.getElementById("path-actual").setAttribute("points", pts(actual.slice(0, i + 1), top, VA, VB));
    var tw = top(actual[i][VA], actual[i][VB]), tool = document.getElementById("tool");
    if (ok(tw[0]) && ok(tw[1])) { tool.setAttribute("cx", tw[0]); tool.setAttribute("cy", tw[1]); }
    for (var j = 0; j < D.n; j++) {
      var q = D.q[i][j], lo = D.lower[j], hi = D.upper[j], x = 230, near = false;
      if (ok(lo) && ok(hi) && hi > lo && ok(q)) {
        var f = (q - lo) / (hi - lo);
        x = 120 + 220 * Math.max(0, Math.min(1, f)) - 2;
        near = f < 0.02 || f > 0.98;
      }
      marks[j].setAttribute("x", x);
      marks[j].setAttribute("fill", near ? "#D55E00" : "#0072B2");
    }
    var tau = D.tau[i].map(fmt).join(", ");
    readout.textContent = "t = " + (ok(D.t[i]) ? D.t[i].toFixed(3) : "–") + " s\n‖e‖ = " + fmt(D.e[i]) +
      " m\n‖s‖ = " + fmt(D.s[i]) + " m/s²\nτ = [" + tau + "]";
    scrub.value = String(i);
  }
  scrub.addEventListener("input", function () { draw(+scrub.value); });
  // Real-time playback from the scrub's position.
  var playing = false, t0 = 0, wall0 = 0, button = document.getElementById("play");
  function frameAt(t) { var lo = 0, hi = N - 1; while (lo < hi) { var mid = (lo + hi + 1) >> 1; if (D.t[mid] <= t) { lo = mid; } else { hi = mid - 1; } } return lo; }
  function tick(now) {
    if (!playing) { return; }
    var i = frameAt(t0 + (now - wall0) / 1000);
    draw(i);
    if (i >= N - 1) { playing = false; button.textContent = "play"; return; }
    requestAnimationFrame(tick);
  }
  button.addEventListener("click", function () {
    playing = !playing;
    button.textContent = playing ? "pause" : "play";
    if (playing) {
      if (+scrub.value >= N - 1) { scrub.value = "0"; }
      t0 = D.t[+scrub.value]; wall0 = performance.now();
      requestAnimationFrame(tick);
    }
  });
  var m = /t=([0-9.eE+-]+)/.exec(location.hash);
  draw(0);
  if (m && N > 0) {
    scrub.value = String(frameAt(parseFloat(m[1])));
    scrub.dispatchEvent(new Event("input"));
  }
  document.body.setAttribute("data-ready", "1");
})();
"##;

/// Write `dir/report.html` for a command that writes tables and plots
/// (`compare`, `robustness`, `sweep`, `finite-time`): the markdown files
/// `markdown` and the SVG files `svgs` of `dir`, as written, inline in one
/// page (files that are absent are skipped: e.g. plots turned off).
/// The page goes into `set`, with the files it shows read as `set` holds them.
pub fn write_files_page(
    set: &mut OutputSet,
    dir: &Path,
    title: &str,
    markdown: &[&str],
    svgs: &[&str],
) -> Result<()> {
    write_files_page_at(set, &dir.join("report.html"), title, markdown, svgs)
}

/// [`write_files_page`] to the file `page` (e.g. a sweep's
/// `<csv stem>_report.html`, so two sweeps in one directory keep their own),
/// with `markdown` and `svgs` read from `page`'s directory.
pub fn write_files_page_at(
    set: &mut OutputSet,
    page: &Path,
    title: &str,
    markdown: &[&str],
    svgs: &[&str],
) -> Result<()> {
    let dir = page
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let mut body = String::new();
    for name in markdown {
        let path = set.current(&dir.join(name));
        if let Ok(text) = std::fs::read_to_string(&path) {
            body += &markdown_to_html(&text);
        }
    }
    for name in svgs {
        let path = set.current(&dir.join(name));
        if let Ok(svg) = std::fs::read_to_string(&path) {
            let _ = writeln!(
                body,
                "<figure>{}<figcaption>{}</figcaption></figure>",
                inline_svg(svg),
                esc(name)
            );
        }
    }
    let html = format!(
        r##"<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<title>{title} — tsm-testbed report</title>
<style>
body {{ font-family: DejaVu Sans, Helvetica, Arial, sans-serif; margin: 1.2em; color: #111; }}
h1 {{ font-size: 1.3em; }} h2 {{ font-size: 1.1em; }}
table {{ border-collapse: collapse; margin: .6em 0; }}
th, td {{ border: 1px solid #ccc; padding: .2em .5em; text-align: left; }}
td {{ font-family: DejaVu Sans Mono, monospace; font-size: 13px; }}
figure {{ display: inline-block; margin: .5em; }} figcaption {{ color: #555; font-size: 12px; }}
</style></head>
<body data-ready="1">
<h1>{title}</h1>
{body}
</body></html>
"##,
        title = esc(title),
        body = body
    );
    set.write(page, html.as_bytes())
}

/// The cells of one markdown table row (`| a | b \| c |` → ["a", "b | c"]).
fn table_cells(line: &str) -> Vec<String> {
    let inner = line.trim().trim_start_matches('|');
    let inner = inner.strip_suffix('|').unwrap_or(inner);
    let mut cells = vec![String::new()];
    let mut chars = inner.chars().peekable();
    while let Some(c) = chars.next() {
        match c {
            '\\' if chars.peek() == Some(&'|') => {
                chars.next();
                cells.last_mut().expect("one cell").push('|');
            }
            '|' => cells.push(String::new()),
            _ => cells.last_mut().expect("one cell").push(c),
        }
    }
    cells.into_iter().map(|c| c.trim().to_string()).collect()
}

/// The markdown this project writes (headings, tables, paragraphs, code
/// blocks) as HTML; anything else is kept as escaped text.
fn markdown_to_html(md: &str) -> String {
    let mut out = String::new();
    let mut lines = md.lines().peekable();
    while let Some(line) = lines.next() {
        let trimmed = line.trim();
        if trimmed.is_empty() {
            continue;
        }
        if let Some(h) = trimmed.strip_prefix("## ") {
            let _ = writeln!(out, "<h2>{}</h2>", esc(h));
        } else if let Some(h) = trimmed.strip_prefix("# ") {
            let _ = writeln!(out, "<h2>{}</h2>", esc(h));
        } else if trimmed.starts_with("```") {
            out += "<pre>";
            for l in lines.by_ref() {
                if l.trim().starts_with("```") {
                    break;
                }
                out += &esc(l);
                out.push('\n');
            }
            out += "</pre>\n";
        } else if trimmed.starts_with('|') {
            out += "<table>\n";
            let header = table_cells(trimmed);
            out += "<tr>";
            for c in &header {
                let _ = write!(out, "<th>{}</th>", esc(c));
            }
            out += "</tr>\n";
            while let Some(next) = lines.peek() {
                let next = next.trim();
                if !next.starts_with('|') {
                    break;
                }
                let cells = table_cells(next);
                lines.next();
                if cells
                    .iter()
                    .all(|c| c.chars().all(|ch| matches!(ch, '-' | ':' | ' ')))
                {
                    continue; // the |---| separator
                }
                out += "<tr>";
                for c in &cells {
                    let _ = write!(out, "<td>{}</td>", inline(c));
                }
                out += "</tr>\n";
            }
            out += "</table>\n";
        } else if let Some(item) = trimmed.strip_prefix("* ").or_else(|| trimmed.strip_prefix("- ")) {
            out += "<ul>\n";
            let _ = writeln!(out, "<li>{}</li>", inline(item));
            while let Some(next) = lines.peek() {
                let next = next.trim();
                let Some(item) = next.strip_prefix("* ").or_else(|| next.strip_prefix("- ")) else {
                    break;
                };
                let _ = writeln!(out, "<li>{}</li>", inline(item));
                lines.next();
            }
            out += "</ul>\n";
        } else {
            let _ = writeln!(out, "<p>{}</p>", inline(trimmed));
        }
    }
    out
}

/// Markdown inline text as HTML: escaped, with `code` spans as `<code>`
/// (an unpaired backtick stays as it is).
fn inline(text: &str) -> String {
    let parts: Vec<&str> = text.split('`').collect();
    if parts.len().is_multiple_of(2) {
        return esc(text);
    }
    parts
        .iter()
        .enumerate()
        .map(|(k, p)| {
            if k % 2 == 1 {
                format!("<code>{}</code>", esc(p))
            } else {
                esc(p)
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_cells_keep_escaped_pipes_inside_a_cell() {
        assert_eq!(table_cells("| a | b \\| c | d |"), vec!["a", "b | c", "d"]);
    }

    /// Lists and code spans (the sweep page's "* case 1: …" and "Spec
    /// `x.toml`" showed as raw Markdown); an unpaired backtick is left alone.
    #[test]
    fn markdown_lists_and_code_spans_become_html() {
        assert_eq!(
            markdown_to_html("Spec `a<b>.toml`, rows.\n* one `x`\n- two\nafter `odd\n"),
            "<p>Spec <code>a&lt;b&gt;.toml</code>, rows.</p>\n<ul>\n<li>one <code>x</code></li>\n<li>two</li>\n</ul>\n<p>after `odd</p>\n"
        );
    }

    #[test]
    fn markdown_tables_become_html_tables_without_the_separator_row() {
        let html = markdown_to_html("# T\n\n| x | y |\n|---|---:|\n| 1 | <2> |\ntext\n");
        assert_eq!(
            html,
            "<h2>T</h2>\n<table>\n<tr><th>x</th><th>y</th></tr>\n<tr><td>1</td><td>&lt;2&gt;</td></tr>\n</table>\n<p>text</p>\n"
        );
    }

    #[test]
    fn decimation_keeps_each_buckets_extremes_and_stays_bounded() {
        let mut d = Decimated::new(1.0);
        let n = 100_000;
        for k in 0..n {
            let t = k as f64 / n as f64;
            // A spike of height 5 at one sample must survive.
            let y = if k == 31_415 { 5.0 } else { (t * 40.0).sin() };
            d.push(t, y);
        }
        let (x, y) = d.points();
        assert!(x.len() <= 4 * PLOT_BUCKETS);
        assert!(x.windows(2).all(|w| w[0] <= w[1]), "time order");
        assert_eq!(y.iter().copied().fold(f64::MIN, f64::max), 5.0);
        assert!((y.iter().copied().fold(f64::MAX, f64::min) + 1.0).abs() < 1e-6);
    }
}
