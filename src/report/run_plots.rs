//! Plots of a closed-loop run, as SVG (text rendered by the viewer: no fonts
//! needed where they are made): the path against the desired path, log ‖e‖,
//! the torques, and ‖s‖; each alone and together in `dashboard.svg`.
//!
//! The data comes from [`RunTraces`], a row sink that keeps a bounded,
//! decimated copy of each plotted series while the run goes (see [`Trace`]),
//! so a long run's plots cost no more memory than a short one's.

use super::output::OutputSet;
use super::plot::{Figure, Series, VLine, grid};
use crate::error::Result;
use crate::sim::closed_loop::{LogRow, RowSink, Setup};
use crate::sim::status::RunStatus;
use std::path::Path;

/// Buckets per trace: 4096 consecutive groups of rows, each keeping ≤ 4
/// points, is over six per pixel column of the widest panel (640 px).
pub const TRACE_BUCKETS: usize = 4096;

/// One plotted series, decimated online: the rows are grouped in buckets of
/// `bucket` consecutive instants (chosen from the expected number of rows so
/// there are at most [`TRACE_BUCKETS`]), and of each bucket the first, the
/// last, the lowest and the highest point (by y) are kept in their original
/// order — the rule of the plot engine's per-pixel decimation, applied to
/// buckets finer than a pixel, so the drawn envelope keeps its spikes and
/// chattering. With `bucket` = 1 (runs up to 4096 rows) every point is kept.
#[derive(Debug, Clone, PartialEq)]
pub struct Trace {
    bucket: usize,
    /// Points of the closed buckets.
    points: Vec<(f64, f64)>,
    /// The open bucket: (index in bucket, point) of its first, lowest, highest, last.
    open: Vec<(usize, (f64, f64))>,
    filled: usize,
}

impl Trace {
    /// A trace for a run of about `rows` instants.
    pub fn new(rows: usize) -> Trace {
        Trace {
            bucket: rows.div_ceil(TRACE_BUCKETS).max(1),
            points: Vec::new(),
            open: Vec::with_capacity(4),
            filled: 0,
        }
    }

    /// Add the point (x, y); the trace keeps the first, lowest, highest and
    /// last point of each bucket, so its size does not grow with the run.
    pub fn push(&mut self, x: f64, y: f64) {
        let k = self.filled;
        if k == 0 {
            self.open.clear();
            self.open.extend([(0, (x, y)); 4]);
        } else {
            // [first, lowest, highest, last]; NaN never replaces a kept point.
            if y < self.open[1].1.1 {
                self.open[1] = (k, (x, y));
            }
            if y > self.open[2].1.1 {
                self.open[2] = (k, (x, y));
            }
            self.open[3] = (k, (x, y));
        }
        self.filled += 1;
        if self.filled == self.bucket {
            self.close();
        }
    }

    fn close(&mut self) {
        if self.filled == 0 {
            return;
        }
        let mut keep = self.open.clone();
        keep.sort_by_key(|(k, _)| *k);
        keep.dedup_by_key(|(k, _)| *k);
        self.points.extend(keep.into_iter().map(|(_, p)| p));
        self.filled = 0;
    }

    /// The kept points, in order.
    pub fn points(&self) -> Vec<(f64, f64)> {
        let mut t = self.clone();
        t.close();
        t.points
    }

    /// A plot series of the kept points.
    pub fn series(&self, label: impl Into<String>) -> Series {
        let (x, y) = self.points().into_iter().unzip();
        Series::new(label, x, y)
    }
}

/// The plotted series of a run, kept online (a [`RowSink`]).
#[derive(Debug, Clone, PartialEq)]
pub struct RunTraces {
    /// Desired and actual path, first two task coordinates (m).
    pub desired: Trace,
    /// Actual path f(q), same coordinates (m).
    pub actual: Trace,
    /// ‖e‖(t) (m).
    pub error: Trace,
    /// τ_i(t) per joint (N·m | N).
    pub torques: Vec<Trace>,
    /// ‖s‖(t) (m/s²).
    pub sliding: Trace,
}

impl RunTraces {
    /// Traces for a run of about `rows` instants of a robot with `joints` joints.
    pub fn new(rows: usize, joints: usize) -> RunTraces {
        RunTraces {
            desired: Trace::new(rows),
            actual: Trace::new(rows),
            error: Trace::new(rows),
            torques: vec![Trace::new(rows); joints],
            sliding: Trace::new(rows),
        }
    }
}

impl RowSink for RunTraces {
    fn row(&mut self, r: &LogRow) -> Result<()> {
        self.desired.push(r.pd[0], r.pd[1]);
        self.actual.push(r.p[0], r.p[1]);
        self.error.push(r.t, r.e.norm());
        for (tr, tau) in self.torques.iter_mut().zip(r.tau.iter()) {
            tr.push(r.t, *tau);
        }
        self.sliding.push(r.t, r.s.norm());
        Ok(())
    }
}

/// The four figures of a run, each title ending in the run's status, and a
/// failed run's failures marked on the time plots ([`mark_status`]).
pub fn figures(setup: &Setup, traces: &RunTraces, status: &RunStatus) -> Vec<Figure> {
    let name = &setup.scenario.name;
    let names = setup.plant_model.task_axis_names();
    let axis = |k: usize| names[k];
    let mut path = Figure::new(
        format!("{name}: tool path"),
        format!("{} (m)", axis(0)),
        format!("{} (m)", axis(1)),
    )
    .with_equal_aspect();
    // The actual path first and the desired one dashed over it: at a µm
    // error they coincide, and the dashes keep both visible. The starts are
    // marked (the arm starts off the path).
    let actual = traces.actual.series("actual p");
    let desired = traces.desired.series("desired p_d (dashed)").with_dash();
    let starts = Series::new(
        "start of p and of p_d",
        [actual.x.first(), desired.x.first()]
            .into_iter()
            .flatten()
            .copied()
            .collect(),
        [actual.y.first(), desired.y.first()]
            .into_iter()
            .flatten()
            .copied()
            .collect(),
    )
    .with_markers();
    path.push(actual);
    path.push(desired);
    path.push(starts);
    let error = Figure::new(format!("{name}: task error"), "t (s)", "‖e‖ (m)")
        .with_log_y()
        .with_series(traces.error.series("‖e‖"));
    let mut torque = Figure::new(
        format!("{name}: joint torques"),
        "t (s)",
        format!("τ ({})", super::torque_unit(&setup.plant_model)),
    );
    for (i, (l, tr)) in setup
        .plant_model
        .chain
        .links
        .iter()
        .zip(&traces.torques)
        .enumerate()
    {
        torque.push(tr.series(format!("τ{} ({})", i + 1, l.joint.name)));
    }
    let sliding = Figure::new(format!("{name}: sliding variable"), "t (s)", "‖s‖ (m/s²)")
        .with_log_y()
        .with_series(traces.sliding.series("‖s‖"));
    let mut figs = vec![path, error, torque, sliding];
    mark_status(&mut figs, status);
    figs
}

/// Say the run's status in every title ("ok", or "FAILED" with the first failure's label)
/// and, on every figure with a time axis (all but the first, the path), draw
/// each failure that has an instant as a vertical line at that time,
/// labelled with its time and what happened (`Failure::marker`): a diverged run's dashboard says it failed and
/// where. (No convergence is a verdict on the whole run: title only.)
pub fn mark_status(figs: &mut [Figure], status: &RunStatus) {
    let word = if status.is_ok() {
        "ok".to_string()
    } else {
        format!("FAILED ({})", status.label())
    };
    for (k, f) in figs.iter_mut().enumerate() {
        f.title = format!("{} — {word}", f.title);
        if k == 0 {
            continue;
        }
        for failure in &status.failures {
            if let Some(label) = failure.marker() {
                f.v_lines.push(VLine {
                    x: failure.time(),
                    label,
                });
            }
        }
    }
}

/// The plot files of a run, in the order of [`figures`], then the dashboard.
pub const PLOT_FILES: [&str; 5] = [
    "path.svg",
    "error.svg",
    "torques.svg",
    "sliding.svg",
    "dashboard.svg",
];

/// Write path.svg, error.svg, torques.svg, sliding.svg and dashboard.svg into
/// `dir` as members of the run's `set`, marked with the run's `status` ([`mark_status`]).
pub fn write_plots(
    set: &mut OutputSet,
    dir: &Path,
    setup: &Setup,
    traces: &RunTraces,
    status: &RunStatus,
) -> Result<()> {
    let figs = figures(setup, traces, status);
    for (fig, file) in figs.iter().zip(PLOT_FILES) {
        set.write(&dir.join(file), fig.to_svg().as_bytes())?;
    }
    set.write(&dir.join(PLOT_FILES[4]), grid(&figs, 2).as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Up to TRACE_BUCKETS rows every point is kept; beyond, each bucket
    /// keeps its first, last, lowest and highest point, so a one-sample spike
    /// survives and the size stays bounded.
    #[test]
    fn trace_keeps_all_short_series_and_the_envelope_of_long_ones() {
        let mut short = Trace::new(100);
        for k in 0..100 {
            short.push(k as f64, (k as f64).sin());
        }
        let pts = short.points();
        assert_eq!(pts.len(), 100);
        assert!(
            pts.iter()
                .enumerate()
                .all(|(k, p)| *p == (k as f64, (k as f64).sin()))
        );

        let n = 1_000_003;
        let mut long = Trace::new(n);
        for k in 0..n {
            let y = if k == 777_777 {
                50.0
            } else {
                (k as f64 * 1e-3).sin()
            };
            long.push(k as f64, y);
        }
        let pts = long.points();
        assert!(pts.len() <= 4 * TRACE_BUCKETS, "{}", pts.len());
        assert!(pts.contains(&(777_777.0, 50.0)), "the spike survives");
        assert_eq!(pts.first(), Some(&(0.0, 0.0)));
        assert_eq!(pts.last().map(|p| p.0), Some((n - 1) as f64));
        assert!(pts.windows(2).all(|w| w[0].0 < w[1].0), "in order");
        // The envelope: the true min and max of sin over the run are kept.
        let ymin = pts.iter().map(|p| p.1).fold(f64::INFINITY, f64::min);
        assert!(ymin < -0.999_999, "{ymin}");
    }

    /// A failed run's time plots carry a line at each failure instant,
    /// labelled with its time and what happened, and every title says the status; an ok
    /// run's titles say ok and carry no line.
    #[test]
    fn status_marks_titles_and_failure_instants() {
        use crate::sim::status::{Divergence, Failure};
        let figs = || -> Vec<Figure> {
            ["path", "error", "torque", "sliding"]
                .iter()
                .map(|n| {
                    Figure::new(*n, "t (s)", "y").with_series(Series::new(
                        "y",
                        vec![0.0, 1.0],
                        vec![1.0, 2.0],
                    ))
                })
                .collect()
        };
        let diverged = Failure::Diverged {
            t: 0.625,
            cause: Divergence::NonFiniteState,
        };
        let never = Failure::NoConvergence {
            t_end: 1.0,
            final_error: 1.0,
            gamma_max: 1.0,
            band_max: 1.0,
            below_since: None,
        };
        let failed = RunStatus {
            failures: vec![diverged.clone(), never],
        };
        let mut f = figs();
        mark_status(&mut f, &failed);
        assert!(f.iter().all(|f| f.title.ends_with("FAILED (diverged)")));
        assert!(f[0].v_lines.is_empty(), "the path has no time axis");
        for fig in &f[1..] {
            assert_eq!(
                fig.v_lines,
                vec![VLine {
                    x: 0.625,
                    label: diverged.marker().unwrap()
                }]
            );
            // QA: the legend cut a long headline ("torque beyond the
            // actuator at t = …") before its time; the marker's label
            // starts with it, and the drawn legend keeps it.
            assert!(diverged.marker().unwrap().starts_with("t = 0.625 s: diverged"));
            assert!(fig.to_svg().contains("t = 0.625 s"), "{}", fig.title);
        }
        let mut ok = figs();
        mark_status(&mut ok, &RunStatus { failures: vec![] });
        assert!(
            ok.iter()
                .all(|f| f.title.ends_with("— ok") && f.v_lines.is_empty())
        );
    }
}
