//! The metrics of a closed-loop run (DESIGN §5), computed **online**: each
//! logged control instant is folded into a [`MetricsMeter`] as the loop runs,
//! so a run of any duration holds a fixed, small state (no rows are kept).
//! [`Metrics::of_rows`] folds a recorded log the same way (tests, hand-made logs).

use super::closed_loop::LogRow;
use serde::Serialize;

/// Error levels of the convergence times T(ε) (m).
pub const EPSILONS: [f64; 3] = [1e-3, 1e-4, 1e-5];
/// Start of the steady-state window for the error floor (s).
pub const STEADY_FROM: f64 = 2.0;
/// Start of the window for torque steps (s): after the initial transient.
pub const DTAU_FROM: f64 = 0.5;

/// T(ε) for each ε of [`EPSILONS`]: the first time after which ‖e‖ stays
/// below ε (s); `None` if it never does, or if the loop stopped early.
/// In JSON: `{"1e-3": …, "1e-4": …, "1e-5": …}`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ConvergenceTimes {
    /// T(1e-3 m) (s).
    #[serde(rename = "1e-3")]
    pub below_1e_3: Option<f64>,
    /// T(1e-4 m) (s).
    #[serde(rename = "1e-4")]
    pub below_1e_4: Option<f64>,
    /// T(1e-5 m) (s).
    #[serde(rename = "1e-5")]
    pub below_1e_5: Option<f64>,
}

impl ConvergenceTimes {
    /// (ε, T(ε)) in the order of [`EPSILONS`].
    pub fn all(&self) -> [(f64, Option<f64>); 3] {
        [
            (EPSILONS[0], self.below_1e_3),
            (EPSILONS[1], self.below_1e_4),
            (EPSILONS[2], self.below_1e_5),
        ]
    }

    fn from_array(t: [Option<f64>; 3]) -> ConvergenceTimes {
        ConvergenceTimes {
            below_1e_3: t[0],
            below_1e_4: t[1],
            below_1e_5: t[2],
        }
    }
}

/// ε as text for labels: "1e-3".
pub fn eps_label(eps: f64) -> String {
    format!("{eps:e}")
}

/// The share of a run that ‖e‖ must stay below ε, to its end, for T(ε) to
/// count: a run only witnesses "stays below" up to its last instant, so an
/// error that dips below ε in the last few periods (a 5 s run's T(1e-5) =
/// 4.999 s on an error hovering at 1e-5) has not been seen to settle there.
/// T(ε) is reported only if it leaves at least this fraction of the run's
/// length after it; else "never". Of the shipped tables this changed one
/// robustness row (`everything`: T(1e-5) = 3.86 s of a 4 s run whose floor,
/// 1.9e-5 m, is above 1e-5) and six `compare` rows (docs/comparison.md).
pub const MIN_HOLD: f64 = 0.1;

/// The online form of T(ε): fed ‖e‖ instant by instant, it remembers the
/// first instant after the last one at which ‖e‖ ≥ ε (or was NaN).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConvergenceClock {
    /// The level ε (m).
    pub level: f64,
    since: Option<f64>,
}

impl ConvergenceClock {
    /// A clock for level ε = `level` (m) that has seen nothing yet.
    pub fn new(level: f64) -> ConvergenceClock {
        ConvergenceClock { level, since: None }
    }

    /// Take ‖e‖ = `norm` (m) at time `t` (s); times must increase.
    pub fn push(&mut self, t: f64, norm: f64) {
        if norm >= self.level || norm.is_nan() {
            self.since = None;
        } else if self.since.is_none() {
            self.since = Some(t);
        }
    }

    /// The first instant after the last one at which ‖e‖ was at or above
    /// the level (s), however short the time since; None while ‖e‖ is at or
    /// above it. Not T(level): that also needs the hold ([`Self::settled_by`]).
    pub fn since(&self) -> Option<f64> {
        self.since
    }

    /// T(level) of a run from t = 0 whose last instant was `t_end` (s): the
    /// time since which ‖e‖ has stayed below the level, if that leaves at
    /// least [`MIN_HOLD`] of the run after it; None otherwise, or while ‖e‖
    /// was at or above the level at the last instant.
    pub fn settled_by(&self, t_end: f64) -> Option<f64> {
        self.since.filter(|&t| t_end - t >= MIN_HOLD * t_end)
    }
}

/// First time after which `norms` (sampled at `t`, from t = 0) stays below
/// `eps` for the rest of the series, held for at least [`MIN_HOLD`] of it.
pub fn convergence_time(t: &[f64], norms: &[f64], eps: f64) -> Option<f64> {
    let mut c = ConvergenceClock::new(eps);
    for (&t, &v) in t.iter().zip(norms) {
        c.push(t, v);
    }
    c.settled_by(t.last().copied().unwrap_or(0.0))
}

/// The first instant at which some |τ_i| exceeded its joint's effort limit.
#[derive(Debug, Clone, PartialEq)]
pub struct EffortExcess {
    /// Time of the instant (s).
    pub t: f64,
    /// Index of the joint.
    pub joint: usize,
    /// |τ_i| then (N·m | N); NaN counts as beyond any limit.
    pub tau: f64,
    /// The joint's URDF effort limit (N·m | N).
    pub limit: f64,
    /// The switching gain then (m/s³).
    pub gamma: f64,
}

/// The metrics of one run.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Metrics {
    /// T(ε) for each ε of [`EPSILONS`] (DESIGN §5).
    pub convergence_time: ConvergenceTimes,
    /// max ‖e‖ over [2 s, end] (m); NaN when the run ended before 2 s.
    pub max_error_after_2s: f64,
    /// RMS ‖e‖ over [2 s, end] (m).
    pub rms_error_after_2s: f64,
    /// max over joints and time of |τ| (N·m | N).
    pub max_abs_tau: f64,
    /// max over joints and steps after 0.5 s of |τ_{k+1} − τ_k| (N·m | N).
    pub max_abs_dtau_after_0_5s: f64,
    /// max |Δτ| / max |τ|.
    pub dtau_ratio: f64,
    /// The largest torque step taken back at the next step, after 0.5 s:
    /// max over joints and steps of min(|Δτ_k|, |Δτ_{k+1}|) where Δτ_k and
    /// Δτ_{k+1} have opposite signs (N·m | N). Chattering: a torque that
    /// jumps back and forth. A fast but smooth response (one sign for many
    /// steps) turns only where its step is small, so this stays small.
    pub max_dtau_reversal_after_0_5s: f64,
    /// Σ_k ‖τ_{k+1} − τ_k‖₁ (N·m | N): total variation of the torque.
    pub torque_total_variation: f64,
    /// ∫ ‖τ‖² dt over the run (N²·m²·s): each instant's applied torque held
    /// over its period, so the last instant's, which is never applied, is
    /// not counted (Σ_{k < K} ‖τ_k‖² h).
    pub control_effort: f64,
    /// RMS torque √(mean over time of ‖τ‖²) (N·m | N).
    pub rms_tau: f64,
    /// max over joints and time of |τ_i| / effort_i, the URDF effort limits
    /// (joints without one are skipped); None when no limit is known.
    pub max_effort_ratio: Option<f64>,
    /// The first time some |τ_i| exceeded its joint's effort limit (s).
    pub effort_exceeded_at: Option<f64>,
    /// The run's final time (s) — less than the duration if it failed.
    pub final_time: f64,
}

/// max over the run of α0, α1 (the stated bounds) and of the true ‖D‖.
#[derive(Debug, Clone, Copy, Serialize, PartialEq)]
pub struct DisturbanceBounds {
    /// Largest stated bound α0 ≥ ‖D‖ over the run (N·m).
    pub alpha0_max: f64,
    /// Largest stated bound α1 ≥ ‖Ḋ‖ over the run (N·m/s).
    pub alpha1_max: f64,
    /// Largest true ‖D‖ over the run (N·m).
    pub d_norm_max: f64,
}

/// The running state of [`Metrics`]: O(joints) numbers, whatever the duration.
#[derive(Debug, Clone)]
pub struct MetricsMeter {
    dt: f64,
    /// Effort limit of each joint (N·m | N), if the URDF gives one.
    effort: Vec<Option<f64>>,
    clocks: [ConvergenceClock; 3],
    steady_max: f64,
    steady_sq: f64,
    steady_n: usize,
    max_abs_tau: f64,
    prev_tau: Vec<f64>,
    max_dtau: f64,
    /// Torque steps taken at or after 0.5 s.
    dtau_steps: usize,
    /// Signed Δτ of the previous step, per joint (once there is one).
    prev_dtau: Vec<f64>,
    max_reversal: f64,
    tv: f64,
    control_effort: f64,
    /// ‖τ‖² h of the latest instant: counted once a later instant shows
    /// its torque was held over a period.
    effort_pending: f64,
    tau_sq: f64,
    rows: usize,
    max_effort_ratio: Option<f64>,
    excess: Option<EffortExcess>,
    final_time: f64,
    disturbance: DisturbanceBounds,
}

impl MetricsMeter {
    /// `dt` the control period (s); `effort[i]` joint i's effort limit, if any.
    pub fn new(dt: f64, effort: Vec<Option<f64>>) -> MetricsMeter {
        MetricsMeter {
            dt,
            effort,
            clocks: EPSILONS.map(ConvergenceClock::new),
            steady_max: f64::NAN,
            steady_sq: 0.0,
            steady_n: 0,
            max_abs_tau: 0.0,
            prev_tau: Vec::new(),
            max_dtau: 0.0,
            dtau_steps: 0,
            prev_dtau: Vec::new(),
            max_reversal: 0.0,
            tv: 0.0,
            control_effort: 0.0,
            effort_pending: 0.0,
            tau_sq: 0.0,
            rows: 0,
            max_effort_ratio: None,
            excess: None,
            final_time: 0.0,
            disturbance: DisturbanceBounds {
                alpha0_max: 0.0,
                alpha1_max: 0.0,
                d_norm_max: 0.0,
            },
        }
    }

    /// Fold in one control instant.
    pub fn push(&mut self, r: &LogRow) {
        let e = r.e.norm();
        for c in &mut self.clocks {
            c.push(r.t, e);
        }
        if r.t >= STEADY_FROM - 1e-12 {
            // f64::max skips NaN, as the floor always has.
            self.steady_max = self.steady_max.max(e);
            self.steady_sq += e * e;
            self.steady_n += 1;
        }
        // NaN-propagating: a run whose torque went non-finite has no max |τ|.
        for v in r.tau.iter() {
            self.max_abs_tau = if self.max_abs_tau.is_nan() || v.is_nan() {
                f64::NAN
            } else {
                self.max_abs_tau.max(v.abs())
            };
        }
        if self.rows > 0 {
            let (mut l1, mut amax) = (0.0, 0.0f64);
            let first_step = self.prev_dtau.is_empty();
            if first_step {
                self.prev_dtau.resize(r.tau.len(), 0.0);
            }
            for ((a, b), prev) in r.tau.iter().zip(&self.prev_tau).zip(&mut self.prev_dtau) {
                let signed = a - b;
                let d = signed.abs();
                l1 += d;
                amax = amax.max(d);
                if !first_step && r.t >= DTAU_FROM && signed * *prev < 0.0 {
                    self.max_reversal = self.max_reversal.max(d.min(prev.abs()));
                }
                *prev = signed;
            }
            self.tv += l1;
            if r.t >= DTAU_FROM {
                self.max_dtau = self.max_dtau.max(amax);
                self.dtau_steps += 1;
            }
        }
        self.prev_tau.clear();
        self.prev_tau.extend(r.tau.iter());
        let sq = r.tau.norm_squared();
        self.control_effort += self.effort_pending;
        self.effort_pending = sq * self.dt;
        self.tau_sq += sq;
        // The effort ratio is the controller's demand against the actuator:
        // the command (a saturating drive never applies more than its limit).
        for (i, (tau, limit)) in r.tau_cmd.iter().zip(&self.effort).enumerate() {
            if let Some(limit) = *limit {
                // A non-finite command (NaN or ±∞) is the run's divergence
                // (the status says so), not a torque beyond the limit: it is
                // not counted.
                let ratio = tau.abs() / limit;
                if !ratio.is_finite() {
                    continue;
                }
                self.max_effort_ratio = Some(self.max_effort_ratio.map_or(ratio, |m| m.max(ratio)));
                if ratio > 1.0 && self.excess.is_none() {
                    self.excess = Some(EffortExcess {
                        t: r.t,
                        joint: i,
                        tau: tau.abs(),
                        limit,
                        gamma: r.gamma,
                    });
                }
            }
        }
        let d = &mut self.disturbance;
        d.alpha0_max = d.alpha0_max.max(r.alpha0);
        d.alpha1_max = d.alpha1_max.max(r.alpha1);
        d.d_norm_max = d.d_norm_max.max(r.d_norm);
        self.rows += 1;
        self.final_time = r.t;
    }

    /// T(ε) of the instants so far, for each ε of [`EPSILONS`], as if the
    /// run ended at the last one ([`ConvergenceClock::settled_by`]).
    pub fn convergence_times(&self) -> [Option<f64>; 3] {
        self.clocks.map(|c| c.settled_by(self.final_time))
    }

    /// The clocks of T(ε), for each ε of [`EPSILONS`].
    pub fn clocks(&self) -> &[ConvergenceClock; 3] {
        &self.clocks
    }

    /// The first torque beyond an effort limit, if any.
    pub fn effort_excess(&self) -> Option<&EffortExcess> {
        self.excess.as_ref()
    }

    /// The largest stated bounds and true ‖D‖ so far.
    pub fn disturbance_bounds(&self) -> DisturbanceBounds {
        self.disturbance
    }

    /// `v`, or NaN when no torque step was taken at or after 0.5 s.
    fn after_dtau_from(&self, v: f64) -> f64 {
        if self.dtau_steps > 0 { v } else { f64::NAN }
    }

    /// The metrics; `stopped` = the loop ended early (then no T(ε): the error
    /// did not stay anywhere, the run ended).
    pub fn finish(&self, stopped: bool) -> Metrics {
        let times = if stopped {
            [None; 3]
        } else {
            self.convergence_times()
        };
        Metrics {
            convergence_time: ConvergenceTimes::from_array(times),
            max_error_after_2s: self.steady_max,
            rms_error_after_2s: (self.steady_sq / self.steady_n as f64).sqrt(),
            max_abs_tau: self.max_abs_tau,
            // A run with no step from 0.5 s on has no |Δτ| there (NaN, null in
            // summary.json), not a perfectly smooth 0.
            max_abs_dtau_after_0_5s: self.after_dtau_from(self.max_dtau),
            dtau_ratio: self.after_dtau_from(self.max_dtau / self.max_abs_tau),
            max_dtau_reversal_after_0_5s: self.after_dtau_from(self.max_reversal),
            torque_total_variation: self.tv,
            control_effort: self.control_effort,
            rms_tau: (self.tau_sq / self.rows as f64).sqrt(),
            max_effort_ratio: self.max_effort_ratio,
            effort_exceeded_at: self.excess.as_ref().map(|x| x.t),
            final_time: self.final_time,
        }
    }
}

impl Metrics {
    /// The metrics of recorded rows (`effort[i]` joint i's limit, if any).
    pub fn of_rows(rows: &[LogRow], dt: f64, effort: &[Option<f64>], stopped: bool) -> Metrics {
        let mut m = MetricsMeter::new(dt, effort.to_vec());
        for r in rows {
            m.push(r);
        }
        m.finish(stopped)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DVector;

    fn rows(taus: &[[f64; 2]]) -> Vec<LogRow> {
        let v = |x: &[f64]| DVector::from_row_slice(x);
        taus.iter()
            .enumerate()
            .map(|(k, tau)| LogRow {
                t: k as f64 * 0.5,
                q: v(&[0.0, 0.0]),
                qd: v(&[0.0, 0.0]),
                qdd: v(&[0.0, 0.0]),
                q_meas: v(&[0.0, 0.0]),
                qd_meas: v(&[0.0, 0.0]),
                qdd_meas: v(&[0.0, 0.0]),
                alpha0: 0.0,
                alpha1: 0.0,
                d_norm: 0.0,
                p: v(&[0.0, 0.0]),
                pd: v(&[0.0, 0.0]),
                e: v(&[0.0, 0.0]),
                s: v(&[0.0, 0.0]),
                tau: v(tau),
                tau_cmd: v(tau),
                gamma: 0.0,
                clearance: f64::INFINITY,
            })
            .collect()
    }

    /// The torque step taken back, by hand (rows 0.5 s apart, so every step
    /// but the first is from 0.5 s on): a ramp never reverses; a torque
    /// that alternates ±a steps 2a and reverses it at once; a reversal
    /// counts the smaller of the two steps.
    #[test]
    fn torque_reversals_by_hand() {
        let of =
            |taus: &[[f64; 2]]| Metrics::of_rows(&rows(taus), 0.5, &[], false).max_dtau_reversal_after_0_5s;
        assert_eq!(of(&[[0.0, 0.0], [1.0, -2.0], [2.0, -4.0], [3.0, -6.0]]), 0.0);
        assert_eq!(of(&[[0.0, 0.0], [1.0, 0.0], [-1.0, 0.0], [1.0, 0.0]]), 2.0);
        // Joint 2 goes up 5 then down 3: reversed by 3. Joint 1 goes up 1, then 0.
        assert_eq!(of(&[[0.0, 0.0], [1.0, 5.0], [1.0, 2.0]]), 3.0);
        // A single step has nothing to reverse.
        assert_eq!(of(&[[0.0, 0.0], [9.0, -9.0]]), 0.0);
    }

    /// A run with no torque step from 0.5 s on (it ended before) has no
    /// |Δτ| metrics there: NaN (null in summary.json, "—" in the tables),
    /// not a perfectly smooth 0; one step at 0.5 s has them.
    #[test]
    fn no_step_after_half_a_second_means_no_dtau_metrics() {
        let m = Metrics::of_rows(&rows(&[[1.0, 2.0]]), 0.5, &[], false);
        assert!(m.max_abs_dtau_after_0_5s.is_nan() && m.dtau_ratio.is_nan());
        assert!(m.max_dtau_reversal_after_0_5s.is_nan());
        let m = Metrics::of_rows(&rows(&[[1.0, 2.0], [1.0, 5.0]]), 0.5, &[], false);
        assert_eq!((m.max_abs_dtau_after_0_5s, m.dtau_ratio), (3.0, 3.0 / 5.0));
    }

    /// A NaN command is the run's divergence, not a torque beyond the
    /// effort limit: the ratio and the first excess skip it (it read "inf —
    /// BEYOND the URDF effort limit from t = 0" while the status said
    /// "diverged"); a finite excess after it is still found.
    #[test]
    fn a_nan_command_is_no_effort_excess() {
        let limits = [Some(60.0), Some(30.0)];
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let m = Metrics::of_rows(&rows(&[[bad, 3.0]]), 0.5, &limits, false);
            assert_eq!(m.max_effort_ratio, Some(0.1), "{bad}");
            assert_eq!(m.effort_exceeded_at, None, "{bad}");
        }
        let m = Metrics::of_rows(&rows(&[[f64::NAN, 3.0], [0.0, 45.0]]), 0.5, &limits, false);
        assert_eq!((m.max_effort_ratio, m.effort_exceeded_at), (Some(1.5), Some(0.5)));
    }

    /// RMS torque, total variation, torque steps and the effort check, by
    /// hand: limits 60 and 30 N·m, rows 0.5 s apart.
    #[test]
    fn torque_metrics_and_effort_limits_by_hand() {
        let limits = [Some(60.0), Some(30.0)];
        let r = rows(&[[3.0, 4.0], [0.0, 0.0], [30.0, 31.0]]);
        let m = Metrics::of_rows(&r, 0.5, &limits, false);
        assert!((m.rms_tau - ((25.0 + 0.0 + 900.0 + 961.0) / 3.0f64).sqrt()).abs() < 1e-12);
        // Held over [0, 0.5) and [0.5, 1.0); the torque at t = 1.0 is never applied.
        assert!((m.control_effort - 0.5 * (25.0 + 0.0)).abs() < 1e-12);
        assert_eq!(m.torque_total_variation, 7.0 + 61.0);
        // Steps at t = 0.5 (|Δτ| = 4) and t = 1.0 (31) are both from 0.5 s on.
        assert_eq!(m.max_abs_dtau_after_0_5s, 31.0);
        assert_eq!(m.max_effort_ratio, Some(31.0 / 30.0));
        assert_eq!(m.effort_exceeded_at, Some(1.0));
        let ok = Metrics::of_rows(&rows(&[[59.0, -29.0]]), 0.5, &limits, false);
        assert_eq!(
            (ok.max_effort_ratio, ok.effort_exceeded_at),
            (Some(59.0 / 60.0), None)
        );
        // A NaN torque has no max |τ| (the NaN command and the effort:
        // `a_nan_command_is_no_effort_excess`); no limits known: no ratio.
        let nan = Metrics::of_rows(&rows(&[[f64::NAN, 0.0]]), 0.5, &limits, false);
        assert!(nan.max_abs_tau.is_nan());
        assert_eq!(Metrics::of_rows(&r, 0.5, &[], false).max_effort_ratio, None);
    }

    /// The online clock against the definition read off the whole series:
    /// T(ε) = t after the last sample ≥ ε, if it leaves at least
    /// [`MIN_HOLD`] of the series after it.
    #[test]
    fn convergence_clock_matches_the_definition() {
        // 0, 1, …, 10 s: the hold needs 1 s after T.
        let t: Vec<f64> = (0..11).map(|k| k as f64).collect();
        let e = [5.0, 0.5, 2.0, 0.5, 0.4, f64::NAN, 0.3, 0.2, 0.2, 0.2, 0.05];
        for (eps, want) in [
            (1.0, Some(6.0)),
            (0.25, Some(7.0)),
            // Below 0.1 only at the last instant: not seen to settle.
            (0.1, None),
            (0.01, None),
            (10.0, Some(6.0)),
        ] {
            // Definition: the sample after the last violation (NaN violates),
            // kept if the series goes on for MIN_HOLD of its length after it.
            let last_bad = e.iter().rposition(|&v| v >= eps || v.is_nan());
            let def = match last_bad {
                None => Some(t[0]),
                Some(k) => t.get(k + 1).copied(),
            }
            .filter(|&tc| t[10] - tc >= MIN_HOLD * t[10]);
            assert_eq!(convergence_time(&t, &e, eps), def, "ε = {eps}");
            assert_eq!(def, want, "ε = {eps}");
        }
        assert_eq!(convergence_time(&t, &[0.0; 11], 1.0), Some(0.0));
        // Exactly MIN_HOLD of the run after T still counts; less does not.
        let mut e = [1.0; 11];
        e[9] = 0.0;
        e[10] = 0.0;
        assert_eq!(convergence_time(&t, &e, 0.5), Some(9.0));
        e[9] = 1.0;
        assert_eq!(convergence_time(&t, &e, 0.5), None);
    }
}
