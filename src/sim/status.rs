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
//!   bound too large for the gains at this period (or, for a run shorter than
//!   2 s, a run too short to judge);
//! * **off the path** — a baseline, which promises no convergence (its floor
//!   is its result), stayed farther from the path after 2 s than half the
//!   path's own span (a circle's radius) and than it started (over the
//!   first T_REACH): it did not track at all.
//!
//! The status is computed once, online, by the [`Monitor`] the loop feeds
//! with every control instant; summary.json, the tables, comparison.csv, the
//! sweep CSV and the exit code all read that one [`RunStatus`] (issue 8).
//! ρ ≥ 1 (eq. 10) never gets this far: `Setup::new` refuses it.

use super::closed_loop::{LogRow, RunLog, Setup};
use super::metrics::{EPSILONS, Metrics, MetricsMeter, STEADY_FROM};
use super::stops::{StopContact, StopSide};
use crate::geometry::Contact;
use serde::{Serialize, Serializer};
use std::fmt;

/// Sliding is only watched from this time on (s): the first step kicks s
/// off 0, because q̈ is unknown at t = 0 (measured as 0) and a disturbance
/// present at t = 0 is a step the initial torque v(0) does not contain; the
/// measured reaching phases of the robustness scenarios end within 0.05 s.
/// A kick can take longer to bring back (a joint carrying its weight under a
/// model that gets the mass wrong: v(0) is off by the mismatch of the
/// gravity torque); until ‖s‖ is back in its band, the detector asks only
/// that it falls at the rate η the law guarantees there ([`sliding_lost`],
/// "Reaching").
pub const T_REACH: f64 = 0.1;
/// How long ‖s‖ must stay outside its band to count as lost (s): 20 periods
/// at 1 kHz; measurement noise beyond 4 σ never lasts that long.
pub const T_PERSIST: f64 = 0.02;
/// The error level below which a run must settle to count as converged (m).
pub const CONVERGED: f64 = EPSILONS[0];

/// How sliding was lost ([`sliding_lost`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SlidingLoss {
    /// ‖s‖ was in its band, then out of it for `T_PERSIST`.
    LeftBand,
    /// Still reaching (not yet back in its band since the start), ‖s‖ fell
    /// slower than the rate η the law guarantees (or rose), by more than the
    /// band, for `T_PERSIST`: the switching term no longer brought it down.
    SlowReaching,
    /// ‖s‖ never came back into its band after the start, to the end of the run.
    NeverReached,
}

/// Why the loop itself stopped before the end: the loop detects a
/// non-finite state or torque, or a diverged error, and stops with the time
/// and the cause.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "cause", rename_all = "snake_case")]
pub enum Divergence {
    /// q or q̇ of the plant became NaN or infinite.
    NonFiniteState,
    /// The controller's torque became non-finite; `fault` is the controller's
    /// own explanation, when it has one.
    NonFiniteTorque {
        /// The controller's explanation ([`crate::control::Controller::fault`]), if any.
        fault: Option<String>,
    },
    /// ‖e‖ reached `error` (m), at or beyond [`super::closed_loop::DIVERGED_ERROR`].
    ErrorBeyond {
        /// ‖e‖ when the loop stopped (m).
        error: f64,
    },
}

/// One way a run failed. A new way (a joint stop hit, a contact) is a new
/// variant here with its [`Failure::label`], [`Failure::headline`] and
/// `Display`, detected in [`Monitor::push`] from the [`LogRow`] fields (or
/// by the loop, like [`Failure::Diverged`]) and pushed in [`Monitor::finish`];
/// every report reads it from there.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Failure {
    /// The loop stopped at `t` (s) because it diverged.
    Diverged {
        /// Time of the last control instant (s).
        t: f64,
        /// What went non-finite or too large.
        #[serde(flatten)]
        cause: Divergence,
    },
    /// ‖s‖ left its band at `t` (s) and stayed out for `T_PERSIST` (see
    /// [`sliding_lost`]); when that was established, ‖s‖ = `s_norm` (m/s²)
    /// against the band `band` (m/s²).
    SlidingLost {
        /// When ‖s‖ left its band (s).
        t: f64,
        /// ‖s‖ when the loss was established (m/s²).
        s_norm: f64,
        /// The band ‖s‖ was held against (m/s²).
        band: f64,
        /// How: it left the band after being in it, or — before it was
        /// back in its band after the start's kick — it fell slower than
        /// the rate η, or it never came back by the end of the run.
        how: SlidingLoss,
    },
    /// |τ_k| of `joint` reached `tau` (N·m | N) at `t`, above its `limit`,
    /// with the switching gain `gamma` (m/s³) at that instant.
    Effort {
        /// Time of the control instant (s).
        t: f64,
        /// URDF name of the joint.
        joint: String,
        /// The commanded |τ| (N·m | N).
        tau: f64,
        /// The joint's URDF effort limit (N·m | N).
        limit: f64,
        /// Switching gain γ at that instant (m/s³).
        gamma: f64,
    },
    /// ‖e‖ never stayed below [`CONVERGED`]; `final_error` (m) at the end
    /// `t_end` (s), `gamma_max` (m/s³) the largest switching gain, `band_max`
    /// (m/s²) the widest band of s.
    NoConvergence {
        /// End time of the run (s).
        t_end: f64,
        /// ‖e‖ at the end (m).
        final_error: f64,
        /// Largest switching gain γ of the run (m/s³).
        gamma_max: f64,
        /// Widest band of ‖s‖ of the run (m/s²).
        band_max: f64,
        /// When ‖e‖ ended below 1e-3 m but came there too late to count
        /// (less than `metrics::MIN_HOLD` of the run before its end): the
        /// time since which it was (s). None when it ended above.
        below_since: Option<f64>,
    },
    /// A controller without the finite-time promise (a baseline: its floor
    /// is its result, so [`Failure::NoConvergence`] does not apply) whose
    /// error after [`STEADY_FROM`] reached `error` (m) at `t`, beyond
    /// `allowed` (m): the largest of half the path's own span (how far it
    /// moves from its start: a circle's radius), the error it started with
    /// (the largest over the first [`T_REACH`], a kick from the start's
    /// velocity included), and [`CONVERGED`]. An arm farther from the path
    /// than that is not following it at all (a 3R arm sagging 0.5 m under its
    /// weight beside a 7 cm circle, a PD too weak to move the arm round a
    /// 10 cm one, an arm that never moves while the path goes 0.25 m away
    /// and comes back).
    OffPath {
        /// When ‖e‖ reached `error` (s).
        t: f64,
        /// The largest ‖e‖ over [2 s, end] (m).
        error: f64,
        /// The largest distance of the desired path from its start p_d(0) (m).
        path_span: f64,
        /// The largest ‖e‖ over [0, T_REACH] (m).
        initial_error: f64,
        /// max(path_span / 2, initial_error, CONVERGED) (m).
        allowed: f64,
    },
    /// A joint reached one of its URDF stops: the law's promise is about an
    /// arm moving freely, and an arm held by a stop is not tracking what was
    /// asked (the URDF range is the robot's, so a path that needs more is not
    /// the law's to fix). On the analytic plant the run ended at the first.
    JointStop(StopContact),
    /// Two watched shapes touched: the plant has no contact forces, so a run
    /// that touched an obstacle (or itself) simulated an arm passing through it.
    Contact(Contact),
}

impl Failure {
    /// A one-word label for tables: diverged, sliding lost, effort limit, no convergence.
    pub fn label(&self) -> &'static str {
        match self {
            Failure::Diverged { .. } => "diverged",
            Failure::SlidingLost { .. } => "sliding lost",
            Failure::Effort { .. } => "effort limit",
            Failure::NoConvergence { .. } => "no convergence",
            Failure::OffPath { .. } => "off the path",
            Failure::JointStop(_) => "joint stop",
            Failure::Contact(_) => "contact",
        }
    }

    /// When it happened (s); +∞ for no convergence, a verdict on the whole run.
    pub fn time(&self) -> f64 {
        match self {
            Failure::Diverged { t, .. }
            | Failure::SlidingLost { t, .. }
            | Failure::Effort { t, .. }
            | Failure::OffPath { t, .. } => *t,
            Failure::JointStop(c) => c.t,
            Failure::Contact(c) => c.t,
            Failure::NoConvergence { .. } => f64::INFINITY,
        }
    }

    /// What happened, and what follows the time in its headline (" (…)" or
    /// nothing): the words [`Failure::headline`] and [`Failure::marker`]
    /// share.
    fn words(&self) -> (String, String) {
        match self {
            Failure::Diverged { cause, .. } => {
                let why = match cause {
                    Divergence::NonFiniteState => "non-finite plant state".to_string(),
                    Divergence::NonFiniteTorque { .. } => "non-finite torque".to_string(),
                    Divergence::ErrorBeyond { error } => format!("‖e‖ = {error:.3e} m"),
                };
                ("diverged".into(), format!(" ({why})"))
            }
            Failure::SlidingLost { .. } => ("sliding lost".into(), String::new()),
            Failure::Effort { .. } => ("torque beyond the actuator".into(), String::new()),
            Failure::NoConvergence { .. } => ("no convergence".into(), String::new()),
            Failure::OffPath { .. } => ("off the path".into(), String::new()),
            Failure::JointStop(c) => (format!("joint {} reached its stop", c.joint), String::new()),
            Failure::Contact(c) => ("contact".into(), format!(" ({})", c.pair)),
        }
    }

    /// The label of its marker on a plot's time axis: when, then what
    /// (`t = 0.023 s: torque beyond the actuator`), so that a legend which
    /// cuts a long label short (with "…") keeps the time; `None` for a
    /// verdict on the whole run (no instant to mark).
    pub fn marker(&self) -> Option<String> {
        let t = self.time();
        if !t.is_finite() {
            return None;
        }
        let (what, detail) = self.words();
        Some(format!("t = {t:.3} s: {what}{detail}"))
    }

    /// What happened and when, in a few words (the robustness table's status).
    pub fn headline(&self) -> String {
        let (what, detail) = self.words();
        let t = self.time();
        match self {
            // Verdicts on the run (or a whole stretch of it) say no time.
            Failure::NoConvergence { .. } | Failure::OffPath { .. } => what,
            Failure::Diverged { .. } => format!("{what} at t = {t:.4} s{detail}"),
            _ => format!("{what} at t = {t:.3} s{detail}"),
        }
    }
}

impl fmt::Display for Failure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let head = self.headline();
        match self {
            Failure::Diverged { cause, .. } => match cause {
                Divergence::NonFiniteState => {
                    write!(f, "{head}: the plant state became non-finite, the loop diverged")
                }
                Divergence::NonFiniteTorque { fault: Some(why) } => {
                    write!(f, "{head}: the controller failed: {why}")
                }
                Divergence::NonFiniteTorque { fault: None } => {
                    write!(f, "{head}: the controller's torque became non-finite")
                }
                Divergence::ErrorBeyond { .. } => write!(
                    f,
                    "{head}: the task error reached {} m, the loop diverged",
                    super::closed_loop::DIVERGED_ERROR
                ),
            },
            Failure::SlidingLost {
                s_norm, band, how, ..
            } => {
                let what = match how {
                    SlidingLoss::LeftBand => format!(
                        "‖s‖ left its band and stayed out for over {:.0} ms (‖s‖ = {s_norm:.3e} m/s² against a band of {band:.3e} m/s² when detected)",
                        T_PERSIST * 1e3
                    ),
                    SlidingLoss::SlowReaching => format!(
                        "before ‖s‖ was back in its band after the start, it stopped falling at the rate η the law guarantees, for over {:.0} ms (‖s‖ = {s_norm:.3e} m/s² against a band of {band:.3e} m/s² when detected)",
                        T_PERSIST * 1e3
                    ),
                    SlidingLoss::NeverReached => format!(
                        "‖s‖ never came back into its band after the start (‖s‖ = {s_norm:.3e} m/s² against a band of {band:.3e} m/s² at the end)"
                    ),
                };
                write!(
                    f,
                    "{head}: {what}: the disturbance exceeded its stated bound α1, or the model mismatch what ρ covers (bounds.safety), or the plant has effects the controller is not told of (the mismatch line: joint friction, armature, drive lag), or the period is too coarse for the gains?"
                )
            }
            // At t = 0 the torque is the law's v(0) — its model's inverse
            // dynamics for the measured motion, eq. 8's initial value — plus
            // one period of v̇: what the model believes the arm needs.
            Failure::Effort {
                t,
                joint,
                tau,
                limit,
                gamma,
            } if *gamma > 0.0 && *t == 0.0 => write!(
                f,
                "{head}: the command |τ| = {tau:.3e} on joint \"{joint}\" exceeds its URDF effort limit {limit} by {:.2e} at the first instant, where the torque is the controller model's own inverse dynamics for the measured state (v(0) of eq. 8, plus one period of v̇): the model believes the arm needs more than its drive gives (a joint carrying weight, under [model.scale] or a model URDF heavier than the plant?)",
                tau - limit
            ),
            Failure::Effort {
                joint,
                tau,
                limit,
                gamma,
                ..
            } if *gamma > 0.0 => write!(
                f,
                "{head}: the command |τ| = {tau:.3e} on joint \"{joint}\" exceeds its URDF effort limit {limit} by {:.2e} (switching gain γ = {gamma:.4e} m/s³ then): the bounds demand more than the robot gives",
                tau - limit
            ),
            // A law without a switching gain (a baseline): its own command.
            Failure::Effort {
                joint, tau, limit, ..
            } => write!(
                f,
                "{head}: the command |τ| = {tau:.3e} on joint \"{joint}\" exceeds its URDF effort limit {limit} by {:.2e}: the controller demands more than the robot gives",
                tau - limit
            ),
            Failure::NoConvergence {
                t_end,
                final_error,
                below_since,
                ..
            } if *t_end < STEADY_FROM => {
                // Below the level at the end, but too late to count as settled.
                let settled = match below_since {
                    Some(t0) => format!(
                        "below {CONVERGED:e} m only since t = {t0:.3} s, less than the last {:.0} % of the run that settling takes",
                        100.0 * super::metrics::MIN_HOLD
                    ),
                    None => format!("before the error settled below {CONVERGED:e} m"),
                };
                write!(
                    f,
                    "{head}: the run ended at t = {t_end} s with ‖e‖ = {final_error:.3e} m, {settled}: the run is too short to judge; lengthen duration (error floors are measured from {STEADY_FROM} s on)"
                )
            }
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
            Failure::OffPath {
                t,
                error,
                path_span,
                initial_error,
                allowed,
            } => write!(
                f,
                "{head}: after {STEADY_FROM} s ‖e‖ reached {error:.3e} m (t = {t:.3} s), beyond the {allowed:.3e} m allowed — the largest of half the path's span ({path_span:.3e} m from its start at the farthest), the error it started with ({initial_error:.3e} m, the most over the first {T_REACH} s) and {CONVERGED:e} m: the controller is not following the path (gains too weak for the load or the speed, or a model too far off?)"
            ),
            Failure::NoConvergence {
                t_end,
                final_error,
                gamma_max,
                band_max,
                below_since,
            } => {
                let hold = 100.0 * super::metrics::MIN_HOLD;
                let when = match below_since {
                    Some(t0) => format!(
                        "below it only from t = {t0:.3} s, the last {:.3} s of the run",
                        t_end - t0
                    ),
                    None => format!("‖e‖ = {final_error:.3e} m at the end"),
                };
                write!(
                    f,
                    "{head}: ‖e‖ never stayed below {CONVERGED:e} m for the last {hold} % of the run or longer ({when}) although s held its band; the switching gain reached γ = {gamma_max:.4} m/s³ (band up to {band_max:.3e} m/s²): a band of s too wide for the gains at this period — from a stated disturbance bound, the model mismatch ρ covers, or the measurement noise — or an error s does not see (the controller's model kinematics, [model.scale] length, off the plant's)?"
                )
            }
        }
    }
}

/// The verdict on one run, computed once (by [`Monitor::finish`]) and read
/// by every report, table, CSV and the exit code: ok when `failures` is
/// empty. In JSON: `{"status": "ok" | "failed", "reason": "…", "failures": […]}`.
#[derive(Debug, Clone, PartialEq)]
pub struct RunStatus {
    /// Every way the run failed, in the order it happened.
    pub failures: Vec<Failure>,
}

impl Serialize for RunStatus {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeStruct;
        let mut st = s.serialize_struct("RunStatus", 3)?;
        st.serialize_field("status", self.word())?;
        st.serialize_field("reason", &self.reason())?;
        st.serialize_field("failures", &self.failures)?;
        st.end()
    }
}

impl RunStatus {
    /// Examine a recorded run (the same [`Monitor`] the loop runs online).
    pub fn of(setup: &Setup, log: &RunLog) -> RunStatus {
        let mut m = Monitor::new(setup);
        for r in &log.rows {
            m.push(r);
        }
        m.finish(log.stop.clone(), &log.stops, &log.contacts).1
    }

    /// The error floor of a run with this status and `metrics`: max ‖e‖
    /// over [2 s, end] (m), for an ok run that reaches 2 s; None for a failed
    /// run (its error describes the failure) or a shorter one. The one rule
    /// behind summary.json `error_floor` and the floor columns of the
    /// robustness and comparison tables.
    pub fn error_floor(&self, metrics: &Metrics) -> Option<f64> {
        let e = metrics.max_error_after_2s;
        (self.is_ok() && e.is_finite()).then_some(e)
    }

    /// True when the run has no failure: the one "ok" every report prints.
    pub fn is_ok(&self) -> bool {
        self.failures.is_empty()
    }

    /// The loop's own failure (divergence), if it stopped early.
    pub fn divergence(&self) -> Option<&Failure> {
        self.failures
            .iter()
            .find(|f| matches!(f, Failure::Diverged { .. }))
    }

    /// "ok" or "failed".
    pub fn word(&self) -> &'static str {
        if self.is_ok() { "ok" } else { "failed" }
    }

    /// Every failure, "; "-separated ("" when ok).
    pub fn reason(&self) -> String {
        let parts: Vec<String> = self.failures.iter().map(|f| f.to_string()).collect();
        parts.join("; ")
    }

    /// "ok", or "failed: …" with every failure, for the terminal.
    pub fn text(&self) -> String {
        if self.is_ok() {
            "ok".to_string()
        } else {
            format!("failed: {}", self.reason())
        }
    }

    /// A one-word label for tables: ok, or the first failure's label.
    pub fn label(&self) -> &'static str {
        self.failures.first().map_or("ok", Failure::label)
    }
}

/// A condition that has held since `since` (s), at `counted` of the
/// instants that count: how long ‖s‖ has been out of its band, or falling
/// too slowly ([`Monitor::push`]).
#[derive(Debug, Clone, Copy, Default)]
struct Persisting {
    since: Option<f64>,
    counted: usize,
}

impl Persisting {
    /// The condition holds at `t`; the instant counts if `count`. Returns the
    /// start when the `need`-th counted instant is reached.
    fn hold(&mut self, t: f64, count: bool, need: usize) -> Option<f64> {
        let since = *self.since.get_or_insert(t);
        if count {
            self.counted += 1;
            if self.counted == need {
                return Some(since);
            }
        }
        None
    }
}

/// The online judge of a run: fed every control instant by the loop, it
/// holds the [`MetricsMeter`] and the sliding-loss detector, and gives the
/// run's metrics and its one [`RunStatus`] at the end.
pub struct Monitor {
    metrics: MetricsMeter,
    band: Option<Band>,
    /// Instants out of the band that make a loss (T_PERSIST at this period).
    need: usize,
    /// The current excursion of ‖s‖ out of its band: its start (s) and its
    /// instants from T_REACH on.
    excursion: Persisting,
    sliding: Option<Failure>,
    /// The first instant after t = 0 with ‖s‖ in its band: the end of the
    /// reaching phase (None while reaching).
    reached: Option<f64>,
    /// The reaching rate the law guarantees outside the band, η (m/s³;
    /// γ = (ρ‖p⃛_d + w‖ + W + η)/(1 − ρ), DESIGN §4); 0 if unknown.
    reach_rate: f64,
    /// While reaching: the lowest ‖s_j‖ + η t_j since T_REACH (m/s²), the
    /// current rise above that line by more than the band, and the last
    /// instant's time, ‖s‖ and band (for a loss declared at the end).
    reach_min: f64,
    rise: Persisting,
    last_s: (f64, f64, f64),
    joint_names: Vec<String>,
    gamma_max: f64,
    band_max: f64,
    final_error: f64,
    /// p_d(0), from the first instant, and the largest ‖e‖ over [0, T_REACH]
    /// (for [`Failure::OffPath`]).
    path_start: Option<(Vec<f64>, f64)>,
    /// The largest ‖p_d(t) − p_d(0)‖ so far (m).
    path_span: f64,
    /// The largest ‖e‖ after STEADY_FROM and its time (s).
    end_max: Option<(f64, f64)>,
}

impl Monitor {
    /// The judge of a run of the scenario's own controller: its period, the
    /// joints' effort limits and the band of s (DESIGN §8), nothing seen yet.
    pub fn new(setup: &Setup) -> Monitor {
        Monitor::for_controller(setup, setup.bounds.is_some())
    }

    /// The judge of a run of `setup` with a controller that does
    /// (`holds_band`) or does not promise a sliding band and finite-time
    /// convergence ([`crate::control::Controller::holds_sliding_band`]): only
    /// then are sliding loss and no convergence failures.
    pub fn for_controller(setup: &Setup, holds_band: bool) -> Monitor {
        let h = setup.scenario.plant.dt;
        let links = &setup.plant_model.chain.links;
        Monitor {
            metrics: MetricsMeter::new(h, links.iter().map(|l| l.joint.effort).collect()),
            band: Band::of(setup).filter(|_| holds_band),
            // Instants spanning T_PERSIST (the 1e-9 keeps 0.02/0.001 from rounding up to 21).
            need: (T_PERSIST / h - 1e-9).ceil() as usize + 1,
            excursion: Persisting::default(),
            sliding: None,
            reached: None,
            reach_rate: setup.scenario.finite_time_config().map_or(0.0, |c| c.eta),
            reach_min: f64::INFINITY,
            rise: Persisting::default(),
            last_s: (0.0, 0.0, 0.0),
            joint_names: links.iter().map(|l| l.joint.name.clone()).collect(),
            gamma_max: 0.0,
            band_max: 0.0,
            final_error: f64::NAN,
            path_start: None,
            path_span: 0.0,
            end_max: None,
        }
    }

    /// Fold in one control instant.
    pub fn push(&mut self, r: &LogRow) {
        self.metrics.push(r);
        self.final_error = r.e.norm();
        self.gamma_max = self.gamma_max.max(r.gamma);
        if r.t >= STEADY_FROM - 1e-12 && self.end_max.is_none_or(|(e, _)| self.final_error > e) {
            self.end_max = Some((self.final_error, r.t));
        }
        let error = self.final_error;
        match &mut self.path_start {
            None => self.path_start = Some((r.pd.iter().copied().collect(), error)),
            Some((p0, start_error)) => {
                if r.t <= T_REACH + 1e-12 {
                    *start_error = start_error.max(error);
                }
                let d2: f64 = p0.iter().zip(r.pd.iter()).map(|(a, b)| (b - a) * (b - a)).sum();
                self.path_span = self.path_span.max(d2.sqrt());
            }
        }
        let Some(band) = self.band else { return };
        self.band_max = self.band_max.max(band.at(r.gamma));
        if self.sliding.is_some() {
            return;
        }
        // The detector of [`sliding_lost`].
        let (s_norm, b) = (r.s.norm(), band.at(r.gamma));
        self.last_s = (r.t, s_norm, b);
        let watched = r.t >= T_REACH - 1e-12;
        if s_norm <= b {
            self.excursion = Persisting::default();
            if r.t > 0.0 {
                self.reached.get_or_insert(r.t);
            }
            return;
        }
        let lost = |t, how| {
            Some(Failure::SlidingLost {
                t,
                s_norm,
                band: b,
                how,
            })
        };
        if self.reached.is_some() {
            // Sliding: out of the band for T_PERSIST is lost.
            if let Some(t0) = self.excursion.hold(r.t, watched, self.need) {
                self.sliding = lost(t0, SlidingLoss::LeftBand);
            }
        } else {
            self.excursion.hold(r.t, false, self.need);
            if watched {
                // Reaching: ‖s‖ must fall at the rate η from every earlier
                // instant since T_REACH, to within the band; falling slower
                // (or rising) for T_PERSIST is lost.
                let level = s_norm + self.reach_rate * r.t;
                self.reach_min = self.reach_min.min(level);
                if level <= self.reach_min + b {
                    self.rise = Persisting::default();
                } else if let Some(t0) = self.rise.hold(r.t, true, self.need) {
                    self.sliding = lost(t0, SlidingLoss::SlowReaching);
                }
            }
        }
    }

    /// The sliding failure of the instants so far, as if the run ended at
    /// the last one: a loss found online, or, if ‖s‖ never came back into
    /// its band after the start (and was still out at T_REACH + T_PERSIST
    /// or later), a loss at the start of that excursion.
    fn sliding_failure(&self) -> Option<Failure> {
        if self.sliding.is_some() {
            return self.sliding.clone();
        }
        let first = self
            .excursion
            .since
            .filter(|_| self.reached.is_none() && self.band.is_some())?;
        // As long as the online rule would have waited: out past T_REACH + T_PERSIST.
        let (t_last, s_norm, band) = self.last_s;
        (t_last >= T_REACH + T_PERSIST - 1e-12).then_some(Failure::SlidingLost {
            t: first,
            s_norm,
            band,
            how: SlidingLoss::NeverReached,
        })
    }

    /// The metrics and the status; `stop` is the loop's divergence, if it
    /// stopped early; `stops` and `contacts` the plant's joint-stop contacts
    /// and the contacts of watched shapes (`sim::stops`, `geometry`).
    pub fn finish(
        &self,
        stop: Option<Failure>,
        stops: &[StopContact],
        contacts: &[Contact],
    ) -> (Metrics, RunStatus) {
        let stopped = stop.is_some() || stops.iter().any(|c| c.run_stopped);
        let metrics = self.metrics.finish(stopped);
        let mut failures: Vec<Failure> = stop.into_iter().collect();
        failures.extend(self.sliding_failure());
        // A NaN torque is beyond every limit in the metrics, but as a failure
        // it is the divergence already reported, not an actuator limit.
        if let Some(x) = self.metrics.effort_excess().filter(|x| !x.tau.is_nan()) {
            failures.push(Failure::Effort {
                t: x.t,
                joint: self.joint_names[x.joint].clone(),
                tau: x.tau,
                limit: x.limit,
                gamma: x.gamma,
            });
        }
        failures.extend(stops.iter().cloned().map(Failure::JointStop));
        failures.extend(contacts.iter().cloned().map(Failure::Contact));
        // Non-convergence is a failure of the finite-time law (it promises
        // convergence); an asymptotic baseline's floor is just its result.
        let converged = self.metrics.convergence_times()[0].is_some();
        if failures.is_empty() && self.band.is_some() && self.final_error.is_finite() && !converged {
            failures.push(Failure::NoConvergence {
                t_end: metrics.final_time,
                final_error: self.final_error,
                gamma_max: self.gamma_max,
                band_max: self.band_max,
                below_since: self.metrics.clocks()[0].since(),
            });
        }
        // A baseline's floor is its result, unless it is off the path
        // altogether: farther from it after 2 s than half of how far the path
        // moves, and than it began.
        if failures.is_empty()
            && self.band.is_none()
            && let Some((error, t)) = self.end_max
        {
            let initial_error = self.path_start.as_ref().map_or(0.0, |(_, e0)| *e0);
            let allowed = (0.5 * self.path_span).max(initial_error).max(CONVERGED);
            if error > allowed {
                failures.push(Failure::OffPath {
                    t,
                    error,
                    path_span: self.path_span,
                    initial_error,
                    allowed,
                });
            }
        }
        // In the order they happened: the first is the cause, the rest its consequences.
        failures.sort_by(|a, b| a.time().total_cmp(&b.time()));
        (metrics, RunStatus { failures })
    }

    /// The largest stated disturbance bounds and true ‖D‖ so far.
    pub fn disturbance_bounds(&self) -> super::metrics::DisturbanceBounds {
        self.metrics.disturbance_bounds()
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
            delta: sc
                .finite_time_config()
                .ok()
                .and_then(|c| c.boundary_layer())
                .unwrap_or(0.0),
            noise: 4.0 * bounds.c3 * sc.sensor.qdd_noise_std(h),
        })
    }

    /// B = 2 γ (h + τ_d) + δ + 4 c3 σ_q̈ at switching gain γ.
    pub fn at(&self, gamma: f64) -> f64 {
        2.0 * gamma * self.lag + self.delta + self.noise
    }
}

/// The sliding-loss detector. While the stated bound holds, the law keeps
/// ‖s‖ in a band (DESIGN §8, "Explicit switching and its band"): with the pure switching term, s changes by at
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
/// average), once ‖s‖ has been in its band at some instant after t = 0: the
/// first such excursion is reported at its start t_a ([`SlidingLoss::LeftBand`]).
///
/// **Reaching.** Until then — the first step's kick not yet brought back —
/// the switching term must bring ‖s‖ down at least at the rate η of γ's
/// margin (DESIGN §4): from every instant t_j since T_REACH,
/// ‖s(t)‖ ≤ ‖s(t_j)‖ − η (t − t_j) + B. Falling slower (or rising) for
/// T_PERSIST is lost where it began ([`SlidingLoss::SlowReaching`]), and a
/// run that ends with ‖s‖ never
/// back in its band is lost at the start of that excursion
/// ([`SlidingLoss::NeverReached`]). A kick that takes longer than T_REACH to
/// fall back (a joint carrying its weight under a model with the wrong mass)
/// is thus a slow reaching phase, not a loss.
///
/// A disturbance within its bound cannot do either; one that exceeds the
/// switching authority pushes s out and keeps it out. The converse does not
/// hold: an understated bound that the conservative W of eq. (9) still
/// covers goes unnoticed, as it should — sliding then did not fail.
pub fn sliding_lost(setup: &Setup, rows: &[LogRow]) -> Option<Failure> {
    let mut m = Monitor::new(setup);
    for r in rows {
        m.push(r);
    }
    m.sliding_failure()
}
