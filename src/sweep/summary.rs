//! The end of a sweep: percentiles of each metric (table on stdout and in
//! `<csv stem>_summary.md`), a histogram per metric
//! (`<csv stem>_histograms.svg`) and each metric against each input
//! (`<csv stem>_scatter.svg`), all computed from the finished CSV's rows.

use super::outcome::{is_time_column, metric_columns};
use super::spec::{Distribution, INDEX_COLUMNS, SweepSpec, cell};
use crate::error::Result;
use crate::report::output::write_file;
use crate::report::plot::{Figure, Series, grid};
use std::path::{Path, PathBuf};

/// The percentiles shown, as fractions.
pub const PERCENTILES: [f64; 3] = [0.05, 0.5, 0.95];

/// Percentile `p` ∈ [0, 1] of sorted values by linear interpolation between
/// order statistics (Hyndman & Fan type 7, numpy's default); +∞ entries
/// (a convergence time never reached) make the result +∞ wherever they enter.
pub fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let h = (sorted.len() - 1) as f64 * p.clamp(0.0, 1.0);
    let lo = h.floor() as usize;
    let frac = h - lo as f64;
    if frac == 0.0 || lo + 1 >= sorted.len() {
        return sorted[lo];
    }
    let (a, b) = (sorted[lo], sorted[lo + 1]);
    if b.is_infinite() {
        return b;
    }
    a + frac * (b - a)
}

fn unit(metric: &str) -> &'static str {
    match metric {
        m if is_time_column(m) => "s",
        "max_error_after_2s" | "rms_error_after_2s" => "m",
        "max_abs_tau" => "N·m",
        _ => "–",
    }
}

fn fmt_value(v: f64, metric: &str) -> String {
    if v.is_infinite() {
        "never".into()
    } else if v.is_nan() {
        "–".into()
    } else if is_time_column(metric) {
        format!("{v:.3}")
    } else if (1e-2..1e4).contains(&v.abs()) {
        // Four significant digits.
        let decimals = (3 - v.abs().log10().floor() as i32).max(0) as usize;
        format!("{v:.decimals$}")
    } else {
        format!("{v:.3e}")
    }
}

/// The rows of one metric over the ok cases: values (times never reached = +∞)
/// and, per value, the row it came from.
struct Column {
    name: String,
    values: Vec<(usize, f64)>,
}

/// Where things are in a row.
struct Layout {
    inputs: usize,
    metrics: Vec<String>,
}

impl Layout {
    fn metric_col(&self, k: usize) -> usize {
        INDEX_COLUMNS.len() + self.inputs + k
    }
    fn status_col(&self) -> usize {
        INDEX_COLUMNS.len() + self.inputs + self.metrics.len()
    }
}

fn columns(layout: &Layout, rows: &[Vec<String>]) -> Vec<Column> {
    layout
        .metrics
        .iter()
        .enumerate()
        .map(|(k, name)| {
            let c = layout.metric_col(k);
            let values = rows
                .iter()
                .enumerate()
                .filter(|(_, r)| r[layout.status_col()] == "ok")
                .filter_map(|(i, r)| match r[c].parse::<f64>() {
                    Ok(v) => Some((i, v)),
                    Err(_) if is_time_column(name) => Some((i, f64::INFINITY)),
                    Err(_) => None,
                })
                .collect();
            Column {
                name: name.clone(),
                values,
            }
        })
        .collect()
}

/// The files written next to the CSV.
#[derive(Debug, Clone)]
pub struct SummaryFiles {
    /// `<csv stem>_summary.md`: the percentiles of each metric.
    pub markdown: PathBuf,
    /// `<csv stem>_histograms.svg`: one histogram per metric.
    pub histograms: PathBuf,
    /// `<csv stem>_scatter.svg`: each metric against each input; `None` without inputs.
    pub scatter: Option<PathBuf>,
}

fn sibling(csv: &Path, suffix: &str) -> PathBuf {
    let stem = csv
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "sweep".into());
    csv.with_file_name(format!("{stem}{suffix}"))
}

/// The percentile table (Markdown) of the rows of a finished CSV.
pub fn table(spec: &SweepSpec, rows: &[Vec<String>]) -> String {
    let layout = Layout {
        inputs: spec.inputs.len(),
        metrics: metric_columns(),
    };
    let cols = columns(&layout, rows);
    let ok = rows.iter().filter(|r| r[layout.status_col()] == "ok").count();
    let mut s = format!(
        "{} cases of {} (seed {}): {ok} ok, {} failed\n\n",
        rows.len(),
        spec.scenario_file.display(),
        spec.seed,
        rows.len() - ok
    );
    s += "Percentiles over the ok cases (linear interpolation between order statistics; \
\"never\": the error level was not reached by the end):\n\n";
    s += "| metric | unit | n | p5 | p50 | p95 | max |\n|---|---|---:|---:|---:|---:|---:|\n";
    for c in &cols {
        let mut v: Vec<f64> = c.values.iter().map(|&(_, v)| v).collect();
        v.sort_by(f64::total_cmp);
        let mut cells: Vec<String> = PERCENTILES
            .iter()
            .map(|&p| fmt_value(percentile(&v, p), &c.name))
            .collect();
        cells.push(fmt_value(percentile(&v, 1.0), &c.name));
        s += &format!(
            "| {} | {} | {} | {} |\n",
            c.name,
            unit(&c.name),
            v.len(),
            cells.join(" | ")
        );
    }
    let failed: Vec<&Vec<String>> = rows.iter().filter(|r| r[layout.status_col()] != "ok").collect();
    if !failed.is_empty() {
        s += &format!("\nFailed cases ({}; the first 10):\n\n", failed.len());
        for r in failed.iter().take(10) {
            s += &format!("* case {}: {}\n", r[0], r[layout.status_col() + 1]);
        }
    }
    s
}

/// Whether a positive data set spans two decades or more (then log scales).
fn wide(v: &[f64]) -> bool {
    let (lo, hi) = v
        .iter()
        .fold((f64::INFINITY, 0.0_f64), |(a, b), &x| (a.min(x), b.max(x)));
    lo > 0.0 && hi / lo >= 100.0
}

/// A histogram as a step polyline (bars' outlines).
fn histogram(c: &Column) -> Figure {
    let finite: Vec<f64> = c
        .values
        .iter()
        .map(|&(_, v)| v)
        .filter(|v| v.is_finite())
        .collect();
    let never = c.values.len() - finite.len();
    let log = wide(&finite);
    let x: Vec<f64> = if log {
        finite.iter().map(|v| v.log10()).collect()
    } else {
        finite.clone()
    };
    let title = if never > 0 {
        format!("{} ({never} never)", c.name)
    } else {
        c.name.clone()
    };
    let x_label = if log {
        format!("log10 {} [{}]", c.name, unit(&c.name))
    } else {
        format!("{} [{}]", c.name, unit(&c.name))
    };
    let mut f = Figure::new(title, x_label, "cases").with_size(380, 260);
    if x.is_empty() {
        return f;
    }
    let (lo, hi) = x.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
        (a.min(v), b.max(v))
    });
    let bins = ((x.len() as f64).sqrt().ceil() as usize).clamp(5, 30);
    let (lo, width) = if hi > lo {
        (lo, (hi - lo) / bins as f64)
    } else {
        let pad = if lo == 0.0 { 0.5 } else { 0.05 * lo.abs() };
        (lo - pad, 2.0 * pad / bins as f64)
    };
    let mut counts = vec![0usize; bins];
    for v in &x {
        let k = (((v - lo) / width) as usize).min(bins - 1);
        counts[k] += 1;
    }
    let (mut px, mut py) = (vec![lo], vec![0.0]);
    for (k, &n) in counts.iter().enumerate() {
        let a = lo + k as f64 * width;
        px.extend([a, a + width]);
        py.extend([n as f64, n as f64]);
    }
    px.push(lo + bins as f64 * width);
    py.push(0.0);
    f.push(Series::new(c.name.clone(), px, py));
    f
}

fn all_numeric(c: &[toml::Value]) -> bool {
    c.iter()
        .all(|v| matches!(v, toml::Value::Integer(_) | toml::Value::Float(_)))
}

/// An input's value in a row as a number: the value itself, or for a list of
/// non-numeric choices the choice's position.
fn input_x(d: &Distribution, text: &str) -> Option<f64> {
    match d {
        Distribution::Choices(c) if !all_numeric(c) => {
            c.iter().position(|v| cell(v) == text).map(|k| k as f64)
        }
        _ => text.parse().ok(),
    }
}

fn scatter(spec: &SweepSpec, cols: &[Column], rows: &[Vec<String>]) -> Vec<Figure> {
    let mut figs = Vec::new();
    for c in cols {
        let finite: Vec<f64> = c
            .values
            .iter()
            .map(|&(_, v)| v)
            .filter(|v| v.is_finite())
            .collect();
        let log = wide(&finite);
        for (k, inp) in spec.inputs.iter().enumerate() {
            let (mut x, mut y) = (Vec::new(), Vec::new());
            for &(i, v) in &c.values {
                if let Some(xv) = input_x(&inp.distribution, &rows[i][INDEX_COLUMNS.len() + k]) {
                    x.push(xv);
                    y.push(v);
                }
            }
            let x_label = match &inp.distribution {
                Distribution::Choices(ch) if !all_numeric(ch) => {
                    let names: Vec<String> = ch
                        .iter()
                        .enumerate()
                        .map(|(j, v)| format!("{j} = {}", cell(v)))
                        .collect();
                    format!("{} ({})", inp.name, names.join(", "))
                }
                _ => inp.name.clone(),
            };
            let mut f = Figure::new(
                format!("{} vs {}", c.name, inp.name),
                x_label,
                format!("{} [{}]", c.name, unit(&c.name)),
            )
            .with_size(380, 260)
            .with_series(Series::new(c.name.clone(), x, y).with_markers());
            if log {
                f = f.with_log_y();
            }
            figs.push(f);
        }
    }
    figs
}

/// Write the summary Markdown and the plots beside `csv`; return the table.
pub fn write(spec: &SweepSpec, csv: &Path, rows: &[Vec<String>]) -> Result<(String, SummaryFiles)> {
    let layout = Layout {
        inputs: spec.inputs.len(),
        metrics: metric_columns(),
    };
    let text = table(spec, rows);
    let files = SummaryFiles {
        markdown: sibling(csv, "_summary.md"),
        histograms: sibling(csv, "_histograms.svg"),
        scatter: (!spec.inputs.is_empty()).then(|| sibling(csv, "_scatter.svg")),
    };
    let name = |p: &Path| {
        p.file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default()
    };
    let mut md = format!("# Sweep {}\n\n", spec.name);
    if !spec.description.is_empty() {
        md += &format!("{}\n\n", spec.description);
    }
    md += &format!(
        "Spec `{}`, rows in `{}`.\n\n{text}\n",
        spec.file.display(),
        name(csv)
    );
    md += &format!("Plots: `{}`", name(&files.histograms));
    if let Some(s) = &files.scatter {
        md += &format!(", `{}`", name(s));
    }
    md += ".\n";
    write_file(&files.markdown, md.as_bytes())?;
    let cols = columns(&layout, rows);
    let hists: Vec<Figure> = cols.iter().map(histogram).collect();
    write_file(&files.histograms, grid(&hists, 3).as_bytes())?;
    if let Some(p) = &files.scatter {
        let figs = scatter(spec, &cols, rows);
        // One row per metric, one column per input.
        write_file(p, grid(&figs, spec.inputs.len()).as_bytes())?;
    }
    {
        let dir = csv
            .parent()
            .filter(|d| !d.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        let md = name(&files.markdown);
        let mut svgs = vec![name(&files.histograms)];
        svgs.extend(files.scatter.as_deref().map(name));
        let svgs: Vec<&str> = svgs.iter().map(String::as_str).collect();
        crate::report::html::write_files_page(dir, &format!("sweep {}", spec.name), &[&md], &svgs)?;
    }
    Ok((text, files))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_interpolate_and_respect_never() {
        let v = [1.0, 2.0, 3.0, 4.0, 5.0];
        assert_eq!(percentile(&v, 0.5), 3.0);
        assert_eq!(percentile(&v, 0.05), 1.2);
        assert_eq!(percentile(&v, 1.0), 5.0);
        assert_eq!(percentile(&[7.0], 0.95), 7.0);
        assert!(percentile(&[], 0.5).is_nan());
        let n = [1.0, 2.0, f64::INFINITY];
        assert_eq!(percentile(&n, 0.5), 2.0);
        assert!(percentile(&n, 0.95).is_infinite());
        assert_eq!(fmt_value(f64::INFINITY, "convergence_time_1e-4"), "never");
    }
}
