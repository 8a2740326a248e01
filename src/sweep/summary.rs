//! The end of a sweep: percentiles of each metric (table on stdout and in
//! `<csv stem>_summary.md`), a histogram per metric
//! (`<csv stem>_histograms.svg`) and each metric against each input
//! (`<csv stem>_scatter.svg`), all computed from the finished CSV's rows,
//! and the three in one page (`<csv stem>_report.html`).

use super::outcome::{is_time_column, metric_columns};
use super::spec::{Distribution, INDEX_COLUMNS, SweepSpec, cell};
use crate::error::Result;
use crate::report::output::OutputSet;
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

/// The unit of a metric column; `tau` is the robot's torque unit.
fn unit(metric: &str, tau: &'static str) -> &'static str {
    match metric {
        m if is_time_column(m) => "s",
        "max_error_after_2s" | "rms_error_after_2s" | "min_clearance" => "m",
        "max_abs_tau" => tau,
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
/// and, per value, the row it came from; `failed`: the same for the failed
/// cases (plotted apart, never counted in the percentiles).
struct Column {
    name: String,
    values: Vec<(usize, f64)>,
    failed: Vec<(usize, f64)>,
}

impl Column {
    /// The [`PERCENTILES`] of the ok values: the table's and the histogram's.
    fn percentiles(&self) -> [f64; 3] {
        let mut v: Vec<f64> = self.values.iter().map(|&(_, v)| v).collect();
        v.sort_by(f64::total_cmp);
        PERCENTILES.map(|p| percentile(&v, p))
    }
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
            let of = |ok: bool| -> Vec<(usize, f64)> {
                rows.iter()
                    .enumerate()
                    .filter(|(_, r)| (r[layout.status_col()] == "ok") == ok)
                    .filter_map(|(i, r)| match r[c].parse::<f64>() {
                        Ok(v) => Some((i, v)),
                        Err(_) if is_time_column(name) => Some((i, f64::INFINITY)),
                        Err(_) => None,
                    })
                    .collect()
            };
            Column {
                name: name.clone(),
                values: of(true),
                failed: of(false),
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
    /// `<csv stem>_report.html`: the summary and the plots in one page.
    pub report: PathBuf,
}

impl SummaryFiles {
    /// The summary files of the CSV at `csv` (a scatter plot only when the
    /// sweep has inputs).
    pub fn beside(csv: &Path, has_inputs: bool) -> SummaryFiles {
        SummaryFiles {
            markdown: sibling(csv, "_summary.md"),
            histograms: sibling(csv, "_histograms.svg"),
            scatter: has_inputs.then(|| sibling(csv, "_scatter.svg")),
            report: sibling(csv, "_report.html"),
        }
    }

    /// Every file, in the order above.
    pub fn paths(&self) -> Vec<&Path> {
        let mut p = vec![self.markdown.as_path(), self.histograms.as_path()];
        p.extend(self.scatter.as_deref());
        p.push(&self.report);
        p
    }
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
    let tau = spec.torque_unit();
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
\"never\": the error did not settle below the level for the last 10 % of the run or longer):\n\n";
    s += "| metric | unit | n | p5 | p50 | p95 | max |\n|---|---|---:|---:|---:|---:|---:|\n";
    for c in &cols {
        let mut v: Vec<f64> = c.values.iter().map(|&(_, v)| v).collect();
        v.sort_by(f64::total_cmp);
        let mut cells: Vec<String> = c.percentiles().iter().map(|&p| fmt_value(p, &c.name)).collect();
        cells.push(fmt_value(percentile(&v, 1.0), &c.name));
        s += &format!(
            "| {} | {} | {} | {} |\n",
            c.name,
            // `|` escaped: "N·m | N" is one cell.
            unit(&c.name, tau).replace('|', "\\|"),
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

/// A percentile's name: "p5", "p50", "p95".
fn percentile_name(p: f64) -> String {
    format!("p{}", (p * 100.0).round())
}

/// A histogram of the ok cases as a step polyline (bars' outlines), with a
/// labelled line at each of the table's percentiles; the title counts the
/// `failed` cases of the sweep (not in the histogram).
fn histogram(c: &Column, failed: usize, tau: &'static str) -> Figure {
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
    let mut notes = vec![format!("{} ok", c.values.len()), format!("{failed} failed")];
    if never > 0 {
        notes.push(format!("{never} never"));
    }
    let title = format!("{} ({})", c.name, notes.join(", "));
    let x_label = if log {
        format!("log10 {} [{}]", c.name, unit(&c.name, tau))
    } else {
        format!("{} [{}]", c.name, unit(&c.name, tau))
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
    f.push(Series::new("ok cases", px, py));
    for (p, v) in PERCENTILES.iter().zip(c.percentiles()) {
        // A level never reached is +∞: named, not drawn.
        let x = if log { v.log10() } else { v };
        let u = if v.is_finite() {
            format!(" {}", unit(&c.name, tau))
        } else {
            String::new()
        };
        f = f.with_v_line(
            x,
            format!("{} = {}{u}", percentile_name(*p), fmt_value(v, &c.name)),
        );
    }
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

/// Each metric against each input, one row of panels per metric: ok cases
/// and failed ones as two series (palette slots 0 and 1), and every panel of
/// one input on the same x range (that input's values over all rows).
fn scatter(spec: &SweepSpec, cols: &[Column], rows: &[Vec<String>]) -> Vec<Figure> {
    let tau = spec.torque_unit();
    let x_of = |k: usize, i: usize| input_x(&spec.inputs[k].distribution, &rows[i][INDEX_COLUMNS.len() + k]);
    let spans: Vec<Option<(f64, f64)>> = (0..spec.inputs.len())
        .map(|k| {
            let xs: Vec<f64> = (0..rows.len())
                .filter_map(|i| x_of(k, i))
                .filter(|x| x.is_finite())
                .collect();
            let lo = xs.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = xs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            // 5 % each side keeps the extreme cases off the frame.
            let pad = if hi > lo {
                0.05 * (hi - lo)
            } else {
                0.5_f64.max(0.05 * lo.abs())
            };
            (lo <= hi).then_some((lo - pad, hi + pad))
        })
        .collect();
    let mut figs = Vec::new();
    for c in cols {
        let finite: Vec<f64> = c
            .values
            .iter()
            .chain(&c.failed)
            .map(|&(_, v)| v)
            .filter(|v| v.is_finite())
            .collect();
        let log = wide(&finite);
        for (k, inp) in spec.inputs.iter().enumerate() {
            // Only what can be drawn (a "never" convergence time is no
            // point): the legend counts the points it shows.
            let points = |vals: &[(usize, f64)]| -> (Vec<f64>, Vec<f64>) {
                vals.iter()
                    .filter(|&&(_, v)| v.is_finite())
                    .filter_map(|&(i, v)| x_of(k, i).map(|x| (x, v)))
                    .unzip()
            };
            let (x, y) = points(&c.values);
            let (fx, fy) = points(&c.failed);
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
            let failed_note = if c.failed.is_empty() {
                String::new()
            } else if fx.len() == c.failed.len() {
                format!(" ({} failed)", c.failed.len())
            } else {
                format!(" ({} failed, {} with a value to plot)", c.failed.len(), fx.len())
            };
            let mut f = Figure::new(
                format!("{} vs {}{failed_note}", c.name, inp.name),
                x_label,
                format!("{} [{}]", c.name, unit(&c.name, tau)),
            )
            .with_size(380, 260);
            if !x.is_empty() {
                f.push(
                    Series::new(format!("ok ({})", x.len()), x, y)
                        .with_markers()
                        .with_slot(0),
                );
            }
            if !fx.is_empty() {
                f.push(
                    Series::new(format!("failed ({})", fx.len()), fx, fy)
                        .with_markers()
                        .with_slot(1),
                );
            }
            if let Some((lo, hi)) = spans[k] {
                f = f.with_x_span(lo, hi);
            }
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
    let tau = spec.torque_unit();
    let layout = Layout {
        inputs: spec.inputs.len(),
        metrics: metric_columns(),
    };
    let text = table(spec, rows);
    let files = SummaryFiles::beside(csv, !spec.inputs.is_empty());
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
    // The summary, its plots and its page move into place together.
    let mut set = OutputSet::new();
    // Checked at the sweep's start, and again under the commit's lock: a
    // command started meanwhile into this directory may have committed there.
    set.refuse_others_at_commit(super::output_dir(csv), "sweep");
    set.write(&files.markdown, md.as_bytes())?;
    let cols = columns(&layout, rows);
    let failed = rows.iter().filter(|r| r[layout.status_col()] != "ok").count();
    let hists: Vec<Figure> = cols.iter().map(|c| histogram(c, failed, tau)).collect();
    set.write(&files.histograms, grid(&hists, 3).as_bytes())?;
    if let Some(p) = &files.scatter {
        let figs = scatter(spec, &cols, rows);
        // One row per metric, one column per input.
        set.write(p, grid(&figs, spec.inputs.len()).as_bytes())?;
    }
    {
        let md = name(&files.markdown);
        let mut svgs = vec![name(&files.histograms)];
        svgs.extend(files.scatter.as_deref().map(name));
        let svgs: Vec<&str> = svgs.iter().map(String::as_str).collect();
        crate::report::html::write_files_page_at(
            &mut set,
            &files.report,
            &format!("sweep {}", spec.name),
            &[&md],
            &svgs,
        )?;
    }
    set.commit()?;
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

    /// Rows of a sweep with the shipped default_mass spec's three inputs:
    /// 20 ok cases with max_abs_tau = 1..=20 N·m, and 3 failed ones.
    fn sample() -> (SweepSpec, Vec<Vec<String>>) {
        let spec = SweepSpec::load(Path::new("sweeps/default_mass.toml")).expect("shipped spec");
        let metrics = metric_columns();
        let rows = (0..23)
            .map(|i| {
                let ok = i < 20;
                let mut r = vec![
                    i.to_string(),
                    "7".into(),
                    "0123456789abcdef".into(),
                    "fedcba9876543210".into(),
                ];
                // Inputs: the failed cases lie beyond every ok case in the first.
                r.push(format!("{}", 0.7 + 0.02 * i as f64));
                r.push(format!("{}", 0.001 * i as f64));
                r.push("-0.02".into());
                for m in &metrics {
                    r.push(match m.as_str() {
                        "max_abs_tau" => format!("{}", i + 1),
                        _ => "0.5".into(),
                    });
                }
                r.push(if ok { "ok" } else { "failed" }.into());
                r.push(if ok { "" } else { "diverged" }.into());
                r
            })
            .collect();
        (spec, rows)
    }

    /// The histogram's percentile lines sit at the type-7 percentiles of
    /// the ok values (closed form for 1..=20: 1 + 19p) and say the table's
    /// numbers; the title counts the failed cases.
    #[test]
    fn histogram_marks_the_tables_percentiles_and_the_failed_count() {
        let (spec, rows) = sample();
        let layout = Layout {
            inputs: spec.inputs.len(),
            metrics: metric_columns(),
        };
        let cols = columns(&layout, &rows);
        let c = cols.iter().find(|c| c.name == "max_abs_tau").unwrap();
        let f = histogram(c, 3, "N·m");
        assert!(f.title.contains("20 ok, 3 failed"), "{}", f.title);
        let xs: Vec<f64> = f.v_lines.iter().map(|v| v.x).collect();
        let expected = PERCENTILES.map(|p| 1.0 + 19.0 * p);
        assert_eq!(xs.len(), 3);
        for (x, e) in xs.iter().zip(expected) {
            assert!((x - e).abs() < 1e-12, "{x} vs {e}");
        }
        let table = table(&spec, &rows);
        let row = table.lines().find(|l| l.starts_with("| max_abs_tau |")).unwrap();
        let cells: Vec<&str> = row.split('|').map(str::trim).collect();
        for (k, v) in f.v_lines.iter().enumerate() {
            // "| metric | unit | n | p5 | p50 | p95 | max |"
            let cell = cells[4 + k];
            assert!(v.label.contains(&format!("= {cell} ")), "{} vs {cell}", v.label);
        }
    }

    /// Failed cases are exactly the failed series; every panel of one input
    /// shares one x range, covering all cases.
    #[test]
    fn scatter_splits_by_status_and_shares_x_per_input() {
        let (spec, rows) = sample();
        let layout = Layout {
            inputs: spec.inputs.len(),
            metrics: metric_columns(),
        };
        let cols = columns(&layout, &rows);
        let figs = scatter(&spec, &cols, &rows);
        let n_in = spec.inputs.len();
        assert_eq!(figs.len(), cols.len() * n_in);
        for (j, f) in figs.iter().enumerate() {
            let k = j % n_in;
            let input = |i: usize| rows[i][INDEX_COLUMNS.len() + k].parse::<f64>().unwrap();
            let ok = f.series.iter().find(|s| s.label.starts_with("ok")).unwrap();
            let failed = f.series.iter().find(|s| s.label.starts_with("failed")).unwrap();
            assert_eq!(failed.slot, Some(1));
            assert_eq!(failed.x, (20..23).map(input).collect::<Vec<_>>(), "{}", f.title);
            assert_eq!(ok.x, (0..20).map(input).collect::<Vec<_>>());
            let span = f.x_span.unwrap();
            assert_eq!(Some(span), figs[k].x_span, "panel {j} shares input {k}'s range");
            assert!((0..23).all(|i| (span.0..=span.1).contains(&input(i))));
        }
    }
}
