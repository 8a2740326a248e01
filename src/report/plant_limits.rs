//! What the plant's physical limits did during a run, for summary.json
//! (`plant_limits`) and the terminal: actuator saturation per joint (and how
//! far the command ran beyond it: the law's windup), URDF velocity limits
//! exceeded (a warning, not enforced), and the joint-stop contacts (which
//! are also failures, `sim::status`).

use crate::geometry::{Contact, MinClearance};
use crate::sim::closed_loop::{RunLog, Setup};
use crate::sim::stops::StopContact;
use serde::Serialize;

/// One joint's drive over the run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct JointDrive {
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
            "joint {} exceeded its URDF velocity limit {} at t = {:.3} s (up to {:.3}; reported, not enforced)",
            self.joint, self.limit, self.t, self.max_speed
        )
    }
}

/// summary.json `plant_limits`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PlantLimits {
    /// `[plant] actuator_limits`: the drives saturate at the URDF effort.
    pub actuator_limits: bool,
    pub drives: Vec<JointDrive>,
    pub velocity_exceeded: Vec<VelocityExceeded>,
    pub joint_stops: Vec<StopContact>,
    /// The smallest clearance between watched shapes (m) and its pair; None
    /// when the robot has no collision geometry and there are no obstacles.
    pub min_clearance: Option<MinClearance>,
    pub contacts: Vec<Contact>,
}

impl PlantLimits {
    pub fn of(setup: &Setup, log: &RunLog) -> PlantLimits {
        let sc = &setup.scenario;
        let h = sc.plant.dt;
        let links = &setup.plant_model.chain.links;
        let rows = log.rows.len().max(1) as f64;
        let drives = links
            .iter()
            .enumerate()
            .map(|(k, l)| {
                let effort = l.joint.effort;
                let clipped = |r: &crate::sim::closed_loop::LogRow| {
                    sc.plant.actuator_limits && effort.is_some_and(|e| r.tau[k].abs() >= e)
                };
                let (mut n_sat, mut run, mut longest) = (0usize, 0usize, 0usize);
                for r in &log.rows {
                    if clipped(r) {
                        n_sat += 1;
                        run += 1;
                        longest = longest.max(run);
                    } else {
                        run = 0;
                    }
                }
                let max_of = |f: &dyn Fn(&crate::sim::closed_loop::LogRow) -> f64| {
                    log.rows.iter().map(f).fold(0.0, f64::max)
                };
                JointDrive {
                    joint: l.joint.name.clone(),
                    effort,
                    saturated_fraction: n_sat as f64 / rows,
                    longest_saturation: longest as f64 * h,
                    max_command_excess: effort
                        .map_or(0.0, |e| max_of(&|r| (r.tau_cmd[k].abs() - e).max(0.0))),
                    max_command_minus_applied: max_of(&|r| (r.tau_cmd[k] - r.tau[k]).abs()),
                }
            })
            .collect();
        let velocity_exceeded = crate::sim::status::velocity_exceeded(setup, log);
        PlantLimits {
            actuator_limits: sc.plant.actuator_limits,
            drives,
            velocity_exceeded,
            joint_stops: log.stops.clone(),
            min_clearance: log.min_clearance.clone(),
            contacts: log.contacts.clone(),
        }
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
