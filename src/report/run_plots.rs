//! Plots of a closed-loop run, as SVG (text rendered by the viewer: no fonts
//! needed where they are made): the path against the desired path, log ‖e‖,
//! the torques, and ‖s‖; each alone and together in `dashboard.svg`.

use super::output::write_file;
use super::plot::{Figure, Series, grid};
use crate::error::Result;
use crate::sim::closed_loop::{RunLog, Setup};
use std::path::Path;

/// The four figures of a run.
pub fn figures(setup: &Setup, log: &RunLog) -> Vec<Figure> {
    let t: Vec<f64> = log.rows.iter().map(|r| r.t).collect();
    let name = &setup.scenario.name;
    let axis = |k: usize| ["x", "y", "z"][setup.plant_model.task_axes[k]];
    let mut path = Figure::new(
        format!("{name}: tool path"),
        format!("{} (m)", axis(0)),
        format!("{} (m)", axis(1)),
    )
    .with_equal_aspect();
    path.push(
        Series::new(
            "desired p_d",
            log.rows.iter().map(|r| r.pd[0]).collect(),
            log.rows.iter().map(|r| r.pd[1]).collect(),
        )
        .with_dash(),
    );
    path.push(Series::new(
        "actual p",
        log.rows.iter().map(|r| r.p[0]).collect(),
        log.rows.iter().map(|r| r.p[1]).collect(),
    ));
    let error = Figure::new(format!("{name}: task error"), "t (s)", "‖e‖ (m)")
        .with_log_y()
        .with_series(Series::new(
            "‖e‖",
            t.clone(),
            log.rows.iter().map(|r| r.e.norm()).collect(),
        ));
    let mut torque = Figure::new(format!("{name}: joint torques"), "t (s)", "τ (N·m | N)");
    for (i, l) in setup.plant_model.chain.links.iter().enumerate() {
        torque.push(Series::new(
            format!("τ{} ({})", i + 1, l.joint.name),
            t.clone(),
            log.rows.iter().map(|r| r.tau[i]).collect(),
        ));
    }
    let sliding = Figure::new(format!("{name}: sliding variable"), "t (s)", "‖s‖ (m/s²)")
        .with_log_y()
        .with_series(Series::new(
            "‖s‖",
            t,
            log.rows.iter().map(|r| r.s.norm()).collect(),
        ));
    vec![path, error, torque, sliding]
}

/// Write path.svg, error.svg, torques.svg, sliding.svg and dashboard.svg into `dir`.
pub fn write_plots(dir: &Path, setup: &Setup, log: &RunLog) -> Result<()> {
    let figs = figures(setup, log);
    for (fig, file) in figs
        .iter()
        .zip(["path.svg", "error.svg", "torques.svg", "sliding.svg"])
    {
        write_file(&dir.join(file), fig.to_svg().as_bytes())?;
    }
    write_file(&dir.join("dashboard.svg"), grid(&figs, 2).as_bytes())
}
