//! What the plant's physical limits did during a run, for summary.json
//! (`plant_limits`) and the terminal: actuator saturation per joint (and how
//! far the command ran beyond it: the law's windup), URDF velocity limits
//! exceeded (a warning, not enforced), and the joint-stop contacts (which
//! are also failures, `sim::status`).

use crate::geometry::{Contact, MinClearance};
use crate::sim::closed_loop::{LogRow, Run, RunLog, Setup};
use crate::sim::stops::StopContact;
use serde::Serialize;

/// One joint's drive over the run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct JointDrive {
    /// URDF name of the joint.
    pub joint: String,
    /// URDF effort (N·m | N), if the URDF gives one.
    pub effort: Option<f64>,
    /// Fraction of control periods during which the applied torque was
    /// clipped at the effort (0 with `actuator_limits = false`).
    pub saturated_fraction: f64,
    /// Longest uninterrupted saturation (s).
    pub longest_saturation: f64,
    /// Windup: max over the run of |τ_cmd| − effort, how far the law's command
    /// ran beyond what the drive gives (N·m | N; 0 if never beyond).
    pub max_command_excess: f64,
    /// max |τ_cmd − τ_applied| over the run (N·m | N): everything the drives
    /// (saturation, rate limit, lag) took from the command.
    pub max_command_minus_applied: f64,
}

/// A URDF `velocity` limit exceeded: reported, not enforced.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct VelocityExceeded {
    /// URDF name of the joint.
    pub joint: String,
    /// URDF velocity limit (rad/s | m/s).
    pub limit: f64,
    /// First control instant beyond it (s).
    pub t: f64,
    /// The largest |q̇| of the run (rad/s | m/s).
    pub max_speed: f64,
}

impl std::fmt::Display for VelocityExceeded {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "joint {} exceeded its URDF velocity limit {} at t = {:.3} s (up to {}; reported, not enforced)",
            self.joint,
            self.limit,
            self.t,
            super::readable(self.max_speed, 3)
        )
    }
}

/// summary.json `plant_limits`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PlantLimits {
    /// `[plant] actuator_limits`: the drives saturate at the URDF effort.
    pub actuator_limits: bool,
    /// One entry per joint, in chain order.
    pub drives: Vec<JointDrive>,
    /// Every joint that exceeded its URDF velocity limit, first instant only.
    pub velocity_exceeded: Vec<VelocityExceeded>,
    /// Every contact with a URDF joint stop (`sim::stops`).
    pub joint_stops: Vec<StopContact>,
    /// The smallest clearance between watched shapes (m) and its pair; None
    /// when the robot has no collision geometry and there are no obstacles.
    pub min_clearance: Option<MinClearance>,
    /// Every contact of a watched shape pair (`geometry`).
    pub contacts: Vec<Contact>,
}

/// Accumulates [`PlantLimits`] row by row while the run goes (the loop keeps
/// no rows): per joint the saturated periods and the longest saturation, the
/// largest command excess and command − applied, the first instant beyond
/// the URDF velocity limit and the largest speed.
#[derive(Debug, Clone)]
pub struct PlantLimitsMeter {
    actuator_limits: bool,
    h: f64,
    names: Vec<String>,
    effort: Vec<Option<f64>>,
    velocity: Vec<Option<f64>>,
    rows: usize,
    saturated: Vec<usize>,
    run: Vec<usize>,
    longest: Vec<usize>,
    command_excess: Vec<f64>,
    command_minus_applied: Vec<f64>,
    velocity_first: Vec<Option<f64>>,
    max_speed: Vec<f64>,
}

impl PlantLimitsMeter {
    /// A meter for a run of `setup` (its joints' limits and period), empty.
    pub fn new(setup: &Setup) -> PlantLimitsMeter {
        let links = &setup.plant_model.chain.links;
        let n = links.len();
        PlantLimitsMeter {
            actuator_limits: setup.scenario.plant.actuator_limits,
            h: setup.scenario.plant.dt,
            names: links.iter().map(|l| l.joint.name.clone()).collect(),
            effort: links.iter().map(|l| l.joint.effort).collect(),
            velocity: links.iter().map(|l| l.joint.velocity).collect(),
            rows: 0,
            saturated: vec![0; n],
            run: vec![0; n],
            longest: vec![0; n],
            command_excess: vec![0.0; n],
            command_minus_applied: vec![0.0; n],
            velocity_first: vec![None; n],
            max_speed: vec![0.0; n],
        }
    }

    /// Fold in one control instant.
    pub fn push(&mut self, r: &LogRow) {
        self.rows += 1;
        for k in 0..self.names.len() {
            let effort = self.effort[k];
            if self.actuator_limits && effort.is_some_and(|e| r.tau[k].abs() >= e) {
                self.saturated[k] += 1;
                self.run[k] += 1;
                self.longest[k] = self.longest[k].max(self.run[k]);
            } else {
                self.run[k] = 0;
            }
            if let Some(e) = effort {
                self.command_excess[k] = self.command_excess[k].max((r.tau_cmd[k].abs() - e).max(0.0));
            }
            self.command_minus_applied[k] =
                self.command_minus_applied[k].max((r.tau_cmd[k] - r.tau[k]).abs());
            let speed = r.qd[k].abs();
            self.max_speed[k] = self.max_speed[k].max(speed);
            if let Some(limit) = self.velocity[k]
                && speed > limit
                && self.velocity_first[k].is_none()
            {
                self.velocity_first[k] = Some(r.t);
            }
        }
    }

    /// The limits of the finished run (its stops, contacts and clearance).
    pub fn finish(&self, run: &Run) -> PlantLimits {
        self.finish_with(&run.stops, &run.contacts, &run.min_clearance)
    }

    fn finish_with(
        &self,
        stops: &[StopContact],
        contacts: &[Contact],
        min_clearance: &Option<MinClearance>,
    ) -> PlantLimits {
        let rows = self.rows.max(1) as f64;
        let drives = (0..self.names.len())
            .map(|k| JointDrive {
                joint: self.names[k].clone(),
                effort: self.effort[k],
                saturated_fraction: self.saturated[k] as f64 / rows,
                longest_saturation: self.longest[k] as f64 * self.h,
                max_command_excess: self.command_excess[k],
                max_command_minus_applied: self.command_minus_applied[k],
            })
            .collect();
        let velocity_exceeded = (0..self.names.len())
            .filter_map(|k| {
                Some(VelocityExceeded {
                    joint: self.names[k].clone(),
                    limit: self.velocity[k]?,
                    t: self.velocity_first[k]?,
                    max_speed: self.max_speed[k],
                })
            })
            .collect();
        PlantLimits {
            actuator_limits: self.actuator_limits,
            drives,
            velocity_exceeded,
            joint_stops: stops.to_vec(),
            min_clearance: min_clearance.clone(),
            contacts: contacts.to_vec(),
        }
    }
}

impl PlantLimits {
    /// The limits of a recorded run (tests, replays): its rows through the
    /// same meter a live report uses.
    pub fn of(setup: &Setup, log: &RunLog) -> PlantLimits {
        let mut meter = PlantLimitsMeter::new(setup);
        for r in &log.rows {
            meter.push(r);
        }
        meter.finish_with(&log.stops, &log.contacts, &log.min_clearance)
    }

    /// The warnings of summary.json and the terminal: velocity limits exceeded.
    pub fn warnings(&self) -> Vec<String> {
        self.velocity_exceeded.iter().map(|v| v.to_string()).collect()
    }

    /// Terminal lines: saturation per joint, when any.
    pub fn lines(&self) -> Vec<(String, String)> {
        let mut out = Vec::new();
        if let Some(c) = &self.min_clearance {
            out.push((
                "min clearance".to_string(),
                format!("{:.4} m ({}) at t = {:.3} s", c.distance, c.pair, c.t),
            ));
        }
        if self.drives.iter().any(|d| d.saturated_fraction > 0.0) {
            let parts: Vec<String> = self
                .drives
                .iter()
                .map(|d| {
                    format!(
                        "{} {:.1} % (longest {:.3} s, command up to {:.3} beyond)",
                        d.joint,
                        100.0 * d.saturated_fraction,
                        d.longest_saturation,
                        d.max_command_excess
                    )
                })
                .collect();
            out.push(("actuator saturation".to_string(), parts.join("; ")));
        }
        out
    }
}
