//! Joint-stop contacts, watched in the loop on the plant's true q: at each
//! control instant, over the range q took during the step that led to it
//! ([`JointRange`]: every substep's end), so that a stop the engine caught
//! within a substep is seen even when the law has pulled the joint off it
//! again by the next instant.
//!
//! The engine plant has rigid, inelastic stops at the URDF `<limit>` (see
//! `plant::engine`, "Joint stops"); the analytic plant is the ideal reference
//! and has none. Either way the loop records every interval during which a
//! joint sat at one of its stops, and on a plant without stops the first
//! crossing ends the run: the analytic arm has passed through a stop the real
//! arm cannot pass, so nothing after it is comparable.

use crate::model::Model;
use crate::plant::JointRange;
use serde::Serialize;

/// A joint is "at its stop" when q is within this distance of the limit or
/// beyond it (rad | m). The engine's stop pulls a penetration back to
/// ≈ 1.3·10⁻³ of itself within a substep, so an arm held against it sits within
/// ≈ 10⁻¹² of the limit (measured: 2.1·10⁻¹² rad, the elbow pushed by 5 N·m,
/// `tests/stops.rs`); 10⁻⁶ is far above that and far below any tracking
/// motion near a stop.
pub const AT_STOP: f64 = 1e-6;

/// Which end of the joint's range.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum StopSide {
    /// The stop at the joint's URDF `lower` limit.
    Lower,
    /// The stop at the joint's URDF `upper` limit.
    Upper,
}

/// One contact of a joint with one of its stops.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StopContact {
    /// URDF joint name.
    pub joint: String,
    /// Which of the two stops.
    pub side: StopSide,
    /// The limit (rad | m).
    pub limit: f64,
    /// The first control instant at the stop (s): the end of the first
    /// step during which the joint reached it.
    pub t: f64,
    /// How long the joint stayed at the stop (s): from `t` to the last
    /// control instant at it, so `t + duration` never passes the run's end
    /// (a step count × the period counted the instant of arrival as a whole
    /// period: 0.051 s in a run of 0.05 s that started at the stop); 0 for a
    /// touch seen at one instant, and when the run stopped at the contact.
    pub duration: f64,
    /// The largest excursion beyond the limit at a substep's end (rad | m).
    pub overshoot: f64,
    /// True when the plant has no stops (analytic) and the run ended here.
    pub run_stopped: bool,
}

/// Watches q over each step (see the module docs).
#[derive(Debug, Clone)]
pub struct StopMonitor {
    /// Joint name and stop [lower, upper] of each joint with one.
    joints: Vec<(usize, String, [f64; 2])>,
    /// The contact in progress, per entry of `joints`.
    open: Vec<Option<StopContact>>,
    /// Finished contacts, in the order they ended.
    done: Vec<StopContact>,
    /// Control period (s).
    period: f64,
}

impl StopMonitor {
    /// A monitor of `model`'s joints with finite stops, sampled every `period` (s).
    pub fn new(model: &Model, period: f64) -> StopMonitor {
        let joints: Vec<(usize, String, [f64; 2])> = model
            .chain
            .links
            .iter()
            .enumerate()
            .filter_map(|(k, l)| l.joint.stop().map(|s| (k, l.joint.name.clone(), s)))
            .collect();
        StopMonitor {
            open: vec![None; joints.len()],
            joints,
            done: Vec::new(),
            period,
        }
    }

    /// Record the range of the true q over the step ending at control
    /// instant `t` (at t = 0, the initial q). Returns the first joint found
    /// *beyond* one of its stops (not merely at it), for a plant without stops.
    pub fn observe(&mut self, t: f64, range: &JointRange) -> Option<String> {
        let mut crossed = None;
        for (i, (k, name, [lower, upper])) in self.joints.iter().enumerate() {
            let (low, high) = (range.low[*k], range.high[*k]);
            let at = if high >= upper - AT_STOP {
                Some((StopSide::Upper, *upper, high - upper))
            } else if low <= lower + AT_STOP {
                Some((StopSide::Lower, *lower, lower - low))
            } else {
                None
            };
            match (at, &mut self.open[i]) {
                (Some((side, _, beyond)), Some(c)) if c.side == side => {
                    c.duration += self.period;
                    c.overshoot = c.overshoot.max(beyond);
                }
                (Some((side, limit, beyond)), slot) => {
                    if let Some(c) = slot.take() {
                        self.done.push(c);
                    }
                    *slot = Some(StopContact {
                        joint: name.clone(),
                        side,
                        limit,
                        t,
                        duration: 0.0,
                        overshoot: beyond.max(0.0),
                        run_stopped: false,
                    });
                }
                (None, slot) => {
                    if let Some(c) = slot.take() {
                        self.done.push(c);
                    }
                }
            }
            if at.is_some_and(|(_, _, beyond)| beyond > 0.0) && crossed.is_none() {
                crossed = Some(name.clone());
            }
        }
        crossed
    }

    /// The run ended at the crossing of `joint` (a plant without stops): its
    /// contact is marked so and given no duration.
    pub fn stop_run_at(&mut self, joint: &str) {
        for c in self.open.iter_mut().flatten() {
            if c.joint == joint {
                c.run_stopped = true;
                c.duration = 0.0;
            }
        }
    }

    /// Every contact of the run, ordered by start time.
    pub fn finish(mut self) -> Vec<StopContact> {
        self.done.extend(self.open.drain(..).flatten());
        self.done.sort_by(|a, b| a.t.total_cmp(&b.t));
        self.done
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scara() -> Model {
        crate::model::shipped_scara()
    }

    /// Intervals, sides and durations of hand-made q sequences.
    #[test]
    fn contacts_are_intervals_at_the_stop() {
        let m = scara();
        let mut s = StopMonitor::new(&m, 0.001);
        // elbow: free, at the upper stop for 3 instants (one 1e-4 beyond), free,
        // then the shoulder at its lower stop until the end.
        let qs = [
            [0.0, 2.5],
            [0.0, 2.6 - 1e-7],
            [0.0, 2.6 + 1e-4],
            [0.0, 2.6],
            [0.0, 2.59],
            [-2.8, 0.0],
            [-2.8 - 2e-9, 0.0],
        ];
        let mut crossed = Vec::new();
        for (i, q) in qs.iter().enumerate() {
            crossed.push(s.observe(i as f64 * 0.001, &JointRange::at(q)));
        }
        assert_eq!(crossed[2].as_deref(), Some("elbow"));
        assert_eq!(crossed[1], None, "at, not beyond");
        assert_eq!(crossed[6].as_deref(), Some("shoulder"));
        let c = s.finish();
        assert_eq!(c.len(), 2, "{c:?}");
        assert_eq!(
            (c[0].joint.as_str(), c[0].side, c[0].t),
            ("elbow", StopSide::Upper, 0.001)
        );
        // From the first to the last instant at the stop: 1 ms to 3 ms.
        assert!((c[0].duration - 0.002).abs() < 1e-15);
        assert!((c[0].overshoot - 1e-4).abs() < 1e-12);
        assert_eq!(
            (c[1].joint.as_str(), c[1].side, c[1].limit),
            ("shoulder", StopSide::Lower, -2.8)
        );
        assert!((c[1].duration - 0.001).abs() < 1e-15);
        assert!(
            c.iter().all(|c| c.t + c.duration <= 0.006 + 1e-15),
            "not past the last instant"
        );
    }
}
