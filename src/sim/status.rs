//! Did the run do what the theory promises? A run's status is "ok", or the
//! ways it failed — each stated plainly, so that a failed run is never read
//! as an error floor (DESIGN §4–§5):
//!
//! * the loop itself stopped (non-finite state or torque, divergence);
//! * **sliding lost** — the disturbance exceeded its stated bound (see
//!   [`sliding_lost`] for the exact detector);
//! * **effort** — the commanded torque exceeded a joint's URDF effort limit:
//!   the switching gain the stated bounds demand is more than the actuators give;
//! * **joint stop** — a joint reached its URDF stop (every contact, with
//!   its time and duration; `sim::stops`);
//! * **contact** — two watched shapes touched (`geometry`);
//! * **no convergence** — ‖e‖ never stayed below 1e-3 m although sliding held:
//!   the band of s (of order γh) is too wide for the gains, i.e. a disturbance
//!   bound too large for the gains at this period.
//!
//! ρ ≥ 1 (eq. 10) never gets this far: `Setup::new` refuses it.

use super::closed_loop::{RunLog, Setup};
use super::stops::{StopContact, StopSide};
use crate::geometry::Contact;
use crate::report::plant_limits::VelocityExceeded;
use crate::report::run_report::{EPSILONS, convergence_time};
use serde::Serialize;
use std::fmt;

/// Sliding is only watched from this time on (s): the first step kicks s
/// off 0, because q̈ is unknown at t = 0 (measured as 0) and a disturbance
/// present at t = 0 is a step the initial torque v(0) does not contain; the
/// measured reaching phases of the robustness scenarios end within 0.05 s.
pub const T_REACH: f64 = 0.1;
/// How long ‖s‖ must stay outside its band to count as lost (s): 20 periods
/// at 1 kHz; measurement noise beyond 4 σ never lasts that long.
pub const T_PERSIST: f64 = 0.02;
/// The error level below which a run must settle to count as converged (m).
pub const CONVERGED: f64 = EPSILONS[0];

/// One way a run failed.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Failure {
    /// The loop stopped (its own message).
    Loop { message: String },
    /// ‖s‖ left its band at `t` (s) and stayed out for `T_PERSIST` (see
    /// [`sliding_lost`]); when that was established, ‖s‖ = `s_norm` (m/s²)
    /// against the band `band` (m/s²).
    SlidingLost { t: f64, s_norm: f64, band: f64 },
    /// |τ_k| of `joint` reached `tau` (N·m | N) at `t`, above its `limit`,
    /// with the switching gain `gamma` (m/s³) at that instant.
    Effort {
        t: f64,
        joint: String,
        tau: f64,
        limit: f64,
        gamma: f64,
    },
    /// ‖e‖ never stayed below [`CONVERGED`]; `final_error` (m) at the end,
    /// `gamma_max` (m/s³) the largest switching gain, `band_max` (m/s²) the
    /// widest band of s.
    NoConvergence {
        final_error: f64,
        gamma_max: f64,
        band_max: f64,
    },
    /// A joint reached one of its URDF stops (see [`joint_stops`]).
    JointStop(StopContact),
    /// Two watched shapes touched (see [`contacts`]).
    Contact(Contact),
}

impl fmt::Display for Failure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Failure::Loop { message } => write!(f, "{message}"),
            Failure::SlidingLost { t, s_norm, band } => write!(
                f,
                "sliding lost at t = {t:.3} s: ‖s‖ left its band and stayed out for over {:.0} ms (‖s‖ = {s_norm:.3e} m/s² against a band of {band:.3e} m/s² when detected): the disturbance exceeded its stated bound α1?",
                T_PERSIST * 1e3
            ),
            Failure::Effort {
                t,
                joint,
                tau,
                limit,
                gamma,
            } => write!(
                f,
                "torque beyond the actuator at t = {t:.3} s: |τ| = {tau:.3e} on joint \"{joint}\" exceeds its URDF effort limit {limit} (switching gain γ = {gamma:.4e} m/s³ then): the bounds demand more than the robot gives"
            ),
            Failure::JointStop(c) => {
                let side = match c.side {
                    StopSide::Lower => "lower",
                    StopSide::Upper => "upper",
                };
                write!(
                    f,
                    "joint {} reached its stop at t = {:.3} s ({side} limit {})",
                    c.joint, c.t, c.limit
                )?;
                if c.run_stopped {
                    write!(
                        f,
                        ": this plant has no stops, so the run ended there ({:.2e} beyond)",
                        c.overshoot
                    )
                } else {
                    write!(
                        f,
                        " and stayed there {:.3} s (at most {:.2e} beyond)",
                        c.duration, c.overshoot
                    )
                }
            }
            Failure::Contact(c) => write!(
                f,
                "contact at t = {:.3} s ({}) for {:.3} s",
                c.t, c.pair, c.duration
            ),
            Failure::NoConvergence {
                final_error,
                gamma_max,
                band_max,
            } => write!(
                f,
                "no convergence: ‖e‖ never stayed below {CONVERGED:e} m (‖e‖ = {final_error:.3e} m at the end) although s held its band; the switching gain reached γ = {gamma_max:.4} m/s³ (band up to {band_max:.3e} m/s²) — a disturbance bound too large for the gains at this period?"
            ),
        }
    }
}

/// The verdict on one run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunStatus {
    pub failures: Vec<Failure>,
    /// What the run did that does not fail it: URDF velocity limits exceeded
    /// (reported, not enforced; see [`velocity_exceeded`]).
    pub warnings: Vec<VelocityExceeded>,
}

impl RunStatus {
    /// Examine a finished run.
    pub fn of(setup: &Setup, log: &RunLog) -> RunStatus {
        let mut failures = Vec::new();
        if let Some(m) = &log.failure {
            failures.push(Failure::Loop { message: m.clone() });
        }
        failures.extend(sliding_lost(setup, log));
        failures.extend(effort_exceeded(setup, log));
        failures.extend(joint_stops(log));
        failures.extend(contacts(log));
        // Non-convergence is a failure of the finite-time law (it promises
        // convergence); an asymptotic baseline's floor is just its result.
        if let (true, Some(band)) = (failures.is_empty(), Band::of(setup)) {
            let t: Vec<f64> = log.rows.iter().map(|r| r.t).collect();
            let e: Vec<f64> = log.rows.iter().map(|r| r.e.norm()).collect();
            if !t.is_empty() && convergence_time(&t, &e, CONVERGED).is_none() {
                failures.push(Failure::NoConvergence {
                    final_error: *e.last().expect("rows"),
                    gamma_max: log.rows.iter().map(|r| r.gamma).fold(0.0, f64::max),
                    band_max: log.rows.iter().map(|r| band.at(r.gamma)).fold(0.0, f64::max),
                });
            }
        }
        RunStatus {
            failures,
            warnings: velocity_exceeded(setup, log),
        }
    }

    pub fn is_ok(&self) -> bool {
        self.failures.is_empty()
    }

    /// "ok", or "failed: …" with every failure, for summary.json and tables;
    /// then each warning, "(warning: …)".
    pub fn text(&self) -> String {
        let mut text = if self.is_ok() {
            "ok".to_string()
        } else {
            let parts: Vec<String> = self.failures.iter().map(|f| f.to_string()).collect();
            format!("failed: {}", parts.join("; "))
        };
        for w in &self.warnings {
            text += &format!(" (warning: {w})");
        }
        text
    }

    /// A one-word label for tables: ok, failed, sliding lost, effort, no convergence.
    pub fn label(&self) -> &'static str {
        match self.failures.first() {
            None => "ok",
            Some(Failure::Loop { .. }) => "failed",
            Some(Failure::SlidingLost { .. }) => "sliding lost",
            Some(Failure::Effort { .. }) => "effort limit",
            Some(Failure::NoConvergence { .. }) => "no convergence",
            Some(Failure::JointStop(_)) => "joint stop",
            Some(Failure::Contact(_)) => "contact",
        }
    }
}

/// The band of ‖s‖ that sliding keeps in discrete time (see [`sliding_lost`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Band {
    /// h + τ_d (s).
    pub lag: f64,
    /// δ (m/s²), 0 without the boundary layer.
    pub delta: f64,
    /// 4 c3 σ_q̈ (m/s²).
    pub noise: f64,
}

impl Band {
    /// The band of the finite-time law's run; `None` for a baseline (no s).
    pub fn of(setup: &Setup) -> Option<Band> {
        let sc = &setup.scenario;
        let h = sc.plant.dt;
        let bounds = setup.bounds.as_ref()?;
        Some(Band {
            lag: h + sc.sensor.qdd_delay(h),
            delta: sc.controller.boundary_layer.unwrap_or(0.0),
            noise: 4.0 * bounds.c3 * sc.sensor.qdd_noise_std(h),
        })
    }

    /// B = 2 γ (h + τ_d) + δ + 4 c3 σ_q̈ at switching gain γ.
    pub fn at(&self, gamma: f64) -> f64 {
        2.0 * gamma * self.lag + self.delta + self.noise
    }
}

/// The sliding-loss detector. While the stated bound holds, the law keeps
/// ‖s‖ in a band (DESIGN §4): with the pure switching term, s changes by at
/// most (1 + ρ)γh < 2γh per period and is pushed back towards 0 each
/// period, so ‖s‖ ≤ 2γh; with the boundary layer s settles inside δ (the
/// drift is below the switching authority (1 − ρ)γ); q̈ measured τ_d late
/// (the sensor's differentiator) lets s run on for τ_d before the switch
/// answers, 2γτ_d more; and s is computed from the measured q̈, whose noise
/// σ_q̈ reaches s through J (‖J‖ ≤ c3). Hence the band
///
/// ```text
///   B_k = 2 γ_k (h + τ_d) + δ + 4 c3 σ_q̈        (m/s²)
/// ```
///
/// and **sliding is lost** when ‖s_i‖ > B_i for every control instant t_i of
/// an interval [t_a, t_b] with t_b ≥ T_REACH + T_PERSIST and t_b − t_a ≥
/// T_PERSIST counting only instants from T_REACH on (all of them, not on
/// average): the first such excursion is reported at its start t_a, which
/// may precede T_REACH when s never came back into its band after the start.
/// A disturbance within its bound cannot do that; one that exceeds the
/// switching authority pushes s out and keeps it out. The converse does not
/// hold: an understated bound that the conservative W of eq. (9) still
/// covers goes unnoticed, as it should — sliding then did not fail.
pub fn sliding_lost(setup: &Setup, log: &RunLog) -> Option<Failure> {
    let band = Band::of(setup)?;
    let h = setup.scenario.plant.dt;
    // Instants spanning T_PERSIST (the 1e-9 keeps 0.02/0.001 from rounding up to 21).
    let need = (T_PERSIST / h - 1e-9).ceil() as usize + 1;
    // `start`: first row of the current excursion; `watched`: its rows from T_REACH on.
    let mut start = None;
    let mut watched = 0usize;
    for (k, r) in log.rows.iter().enumerate() {
        if r.s.norm() > band.at(r.gamma) {
            let first = *start.get_or_insert(k);
            if r.t >= T_REACH - 1e-12 {
                watched += 1;
                if watched == need {
                    let f = &log.rows[first];
                    return Some(Failure::SlidingLost {
                        t: f.t,
                        s_norm: r.s.norm(),
                        band: band.at(r.gamma),
                    });
                }
            }
        } else {
            start = None;
            watched = 0;
        }
    }
    None
}

/// The first control instant at which a commanded joint torque exceeds the
/// joint's URDF effort limit (joints without a limit are not checked). The
/// command, not the applied torque: saturating drives (`plant::actuator`)
/// clip the latter, and the failure is that the law demanded more.
pub fn effort_exceeded(setup: &Setup, log: &RunLog) -> Option<Failure> {
    let links = &setup.plant_model.chain.links;
    for r in &log.rows {
        for (k, l) in links.iter().enumerate() {
            if let Some(limit) = l.joint.effort
                && r.tau_cmd[k].abs() > limit
            {
                return Some(Failure::Effort {
                    t: r.t,
                    joint: l.joint.name.clone(),
                    tau: r.tau_cmd[k].abs(),
                    limit,
                    gamma: r.gamma,
                });
            }
        }
    }
    None
}

/// Every joint-stop contact of the run is a failure: the law's promise is
/// about an arm moving freely, and an arm held by a stop is not tracking what
/// was asked (the URDF range is the robot's, so a path that needs more is
/// not the law's to fix). On the analytic plant the run ended at the first.
pub fn joint_stops(log: &RunLog) -> Vec<Failure> {
    log.stops.iter().cloned().map(Failure::JointStop).collect()
}

/// Every contact between watched shapes is a failure: the plant has no
/// contact forces, so a run that touched an obstacle (or itself) simulated an
/// arm passing through it.
pub fn contacts(log: &RunLog) -> Vec<Failure> {
    log.contacts.iter().cloned().map(Failure::Contact).collect()
}

/// Every joint whose URDF `velocity` limit |q̇| exceeded during the run: the
/// first control instant beyond it and the largest speed. A warning, not a
/// failure: the plants do not enforce velocity limits, and the law's promise
/// does not depend on them.
pub fn velocity_exceeded(setup: &Setup, log: &RunLog) -> Vec<VelocityExceeded> {
    setup
        .plant_model
        .chain
        .links
        .iter()
        .enumerate()
        .filter_map(|(k, l)| {
            let limit = l.joint.velocity?;
            let first = log.rows.iter().find(|r| r.qd[k].abs() > limit)?;
            Some(VelocityExceeded {
                joint: l.joint.name.clone(),
                limit,
                t: first.t,
                max_speed: log.rows.iter().map(|r| r.qd[k].abs()).fold(0.0, f64::max),
            })
        })
        .collect()
}
