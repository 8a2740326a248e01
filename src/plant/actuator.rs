//! The actuators between the controller's command and the joints: what a
//! real drive does to a torque command, per joint, once per control period
//! (the torque is held over the period, DESIGN §8, "Torque"):
//!
//! ```text
//!   τ_cmd ──▶ first-order lag (bandwidth f) ──▶ rate limit (r) ──▶ saturation (effort) ──▶ τ applied
//! ```
//!
//! * **lag**: τ_lag ← τ_lag + (1 − e^{−2π f h}) (τ_cmd − τ_lag), the exact
//!   zero-order-hold discretisation of a first-order lag of bandwidth f (Hz).
//!   τ_lag is the torque the drive produces, so it saturates too: it never
//!   leaves ±effort, and a command that swings back is followed from the
//!   limit at once (a lag state wound up to −27 N·m on a 1.5 N·m drive held
//!   the joint at −1.5 N·m for 29 periods after the command turned positive);
//! * **rate limit**: the applied torque changes by at most r·h per period
//!   (r in N·m/s | N/s);
//! * **saturation** at the URDF `effort` of the joint (`[plant]
//!   actuator_limits = true`, the default; joints without an effort are not
//!   limited).
//!
//! All three are off for an ideal actuator (`actuator_limits = false` and no
//! `[plant.actuator]`): then τ applied = τ_cmd bit for bit. At the first
//! period the drive is taken to be already producing the command (the lag
//! and the rate limit start from τ_cmd(0), saturated): a run starts from a
//! steady state, not from a drive switched on at t = 0.

use crate::error::{Error, Result};
use crate::model::Model;
use nalgebra::DVector;
use serde::{Deserialize, Serialize};

/// `[plant.actuator]`: optional per-joint drive dynamics (one value per joint).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActuatorSpec {
    /// Torque rate limit per joint (N·m/s | N/s), > 0.
    #[serde(default)]
    pub rate_limit: Option<Vec<f64>>,
    /// First-order lag bandwidth per joint (Hz), > 0.
    #[serde(default)]
    pub bandwidth: Option<Vec<f64>>,
    /// Back-calculation anti-windup for the finite-time law (s): the drive
    /// reports its applied torque and the law moves its integrated torque v
    /// towards it with this tracking time (`Controller::applied_torque`).
    /// Absent: off (the law never learns of the saturation).
    #[serde(default)]
    pub anti_windup_time: Option<f64>,
}

impl ActuatorSpec {
    /// Check the values against the robot's joint count `n`.
    pub fn validate(&self, n: usize) -> Result<()> {
        for (name, v, unit) in [
            (
                "plant.actuator.rate_limit",
                &self.rate_limit,
                "N·m/s (N/s for a prismatic joint)",
            ),
            ("plant.actuator.bandwidth", &self.bandwidth, "Hz"),
        ] {
            if let Some(v) = v {
                if v.len() != n {
                    return Err(Error::new(
                        name,
                        format!("{} values for a robot with {n} joints", v.len()),
                        format!("give one value per joint ({n}), in {unit}"),
                    ));
                }
                if let Some(bad) = v.iter().find(|x| !(x.is_finite() && **x > 0.0)) {
                    return Err(Error::new(
                        name,
                        format!("{} is not a positive number", crate::report::number(bad)),
                        format!("give positive values in {unit}, or remove the field"),
                    ));
                }
            }
        }
        if let Some(t) = self.anti_windup_time
            && !(t.is_finite() && t > 0.0)
        {
            return Err(Error::new(
                "plant.actuator.anti_windup_time",
                format!("{t} is not a positive time"),
                "give the tracking time in s (e.g. 0.01), or remove the field",
            ));
        }
        Ok(())
    }
}

/// The drives of one run (see the module docs).
#[derive(Debug, Clone)]
pub struct Actuators {
    /// Saturation per joint (N·m | N), `None` = unlimited.
    effort: Vec<Option<f64>>,
    /// Largest change per period r·h, `None` = unlimited.
    max_step: Vec<Option<f64>>,
    /// Lag gain 1 − e^{−2π f h} per joint, `None` = no lag.
    lag_gain: Vec<Option<f64>>,
    /// The lag's state τ_lag.
    lagged: DVector<f64>,
    /// The torque applied over the previous period.
    applied: DVector<f64>,
    started: bool,
}

impl Actuators {
    /// The drives of `model`'s joints at control period `period` (s):
    /// saturation at the URDF effort when `limits`, and the `spec`'s dynamics.
    /// `spec` must have been validated for this robot.
    pub fn new(model: &Model, limits: bool, spec: &ActuatorSpec, period: f64) -> Actuators {
        let n = model.dof();
        let per_joint = |v: &Option<Vec<f64>>, f: &dyn Fn(f64) -> f64| -> Vec<Option<f64>> {
            match v {
                Some(v) => v.iter().map(|&x| Some(f(x))).collect(),
                None => vec![None; n],
            }
        };
        Actuators {
            effort: model
                .chain
                .links
                .iter()
                .map(|l| if limits { l.joint.effort } else { None })
                .collect(),
            max_step: per_joint(&spec.rate_limit, &|r| r * period),
            lag_gain: per_joint(&spec.bandwidth, &|f| {
                -(-std::f64::consts::TAU * f * period).exp_m1()
            }),
            lagged: DVector::zeros(n),
            applied: DVector::zeros(n),
            started: false,
        }
    }

    /// The torque the joints receive over the next period for command `cmd`.
    pub fn apply(&mut self, cmd: &DVector<f64>) -> DVector<f64> {
        let mut out = DVector::zeros(cmd.len());
        self.apply_into(cmd, &mut out);
        out
    }

    /// [`Actuators::apply`] into `out` (n), allocation-free: the drives' state
    /// is updated in place and the applied torque copied out.
    pub fn apply_into(&mut self, cmd: &DVector<f64>, out: &mut DVector<f64>) {
        if !self.started {
            self.lagged.copy_from(cmd);
            self.applied.copy_from(cmd);
            saturate(&mut self.lagged, &self.effort);
            self.started = true;
        } else {
            for k in 0..cmd.len() {
                let mut tau = cmd[k];
                if let Some(g) = self.lag_gain[k] {
                    let lagged = self.lagged[k] + g * (cmd[k] - self.lagged[k]);
                    self.lagged[k] = match self.effort[k] {
                        Some(e) => lagged.clamp(-e, e),
                        None => lagged,
                    };
                    tau = self.lagged[k];
                }
                if let Some(d) = self.max_step[k] {
                    // The previous period's torque: entry k is not yet overwritten.
                    let prev = self.applied[k];
                    tau = tau.clamp(prev - d, prev + d);
                }
                self.applied[k] = tau;
            }
        }
        saturate(&mut self.applied, &self.effort);
        out.copy_from(&self.applied);
    }

    /// Whether joint k's torque is being clipped at its effort limit.
    pub fn saturated(&self, k: usize) -> bool {
        self.effort[k].is_some_and(|e| self.applied[k].abs() >= e)
    }
}

/// Clip `torque` at the joints' effort limits, in place.
fn saturate(torque: &mut DVector<f64>, effort: &[Option<f64>]) {
    for (t, e) in torque.iter_mut().zip(effort) {
        if let Some(e) = e {
            // NaN stays NaN: the loop reports a non-finite torque itself.
            *t = t.clamp(-e, *e);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scara() -> Model {
        crate::model::shipped_scara()
    }

    fn v(x: &[f64]) -> DVector<f64> {
        DVector::from_column_slice(x)
    }

    /// Ideal drives pass the command through unchanged, also beyond the effort.
    #[test]
    fn ideal_actuator_is_the_identity() {
        let mut a = Actuators::new(&scara(), false, &ActuatorSpec::default(), 1e-3);
        for cmd in [[100.0, -3.0], [1.0, -300.0], [f64::NAN, 0.0]] {
            let out = a.apply(&v(&cmd));
            assert!(out.iter().zip(&cmd).all(|(o, c)| o.to_bits() == c.to_bits()));
        }
    }

    /// Saturation at the URDF effort (60, 30 N·m), sign kept.
    #[test]
    fn saturation_clips_at_the_urdf_effort() {
        let mut a = Actuators::new(&scara(), true, &ActuatorSpec::default(), 1e-3);
        assert_eq!(a.apply(&v(&[100.0, -31.0])).as_slice(), &[60.0, -30.0]);
        assert!(a.saturated(0) && a.saturated(1));
        assert_eq!(a.apply(&v(&[59.0, 2.0])).as_slice(), &[59.0, 2.0]);
        assert!(!a.saturated(0) && !a.saturated(1));
    }

    /// A step through the lag follows 1 − e^{−2π f t} at the control instants
    /// (closed form of the first-order step response), and the rate limit
    /// turns a step into a ramp of slope r.
    #[test]
    fn lag_and_rate_limit_match_their_closed_forms() {
        let h = 1e-3;
        let spec = ActuatorSpec {
            bandwidth: Some(vec![20.0, 5.0]),
            ..Default::default()
        };
        let mut a = Actuators::new(&scara(), false, &spec, h);
        a.apply(&v(&[0.0, 0.0]));
        for k in 1..=200 {
            let out = a.apply(&v(&[1.0, 1.0]));
            for (j, f) in [20.0, 5.0].iter().enumerate() {
                let exact = 1.0 - (-std::f64::consts::TAU * f * k as f64 * h).exp();
                assert!((out[j] - exact).abs() < 1e-12, "k = {k}: {} vs {exact}", out[j]);
            }
        }
        let spec = ActuatorSpec {
            rate_limit: Some(vec![1000.0, 200.0]),
            ..Default::default()
        };
        let mut a = Actuators::new(&scara(), true, &spec, h);
        a.apply(&v(&[0.0, 0.0]));
        for k in 1..=300 {
            let out = a.apply(&v(&[10.0, 100.0]));
            // Joint 1: 1 N·m per period up to the command 10; joint 2: 0.2 per
            // period up to its 30 N·m effort (k = 150), never the command 100.
            assert!((out[0] - (k as f64).min(10.0)).abs() < 1e-9, "{out}");
            assert!((out[1] - (0.2 * k as f64).min(30.0)).abs() < 1e-9, "{out}");
        }
    }

    /// The lag's state is the drive's torque, so it saturates too: after a
    /// long command far beyond the effort, a command that turns back is
    /// followed from the limit at once, exactly as a lag started there —
    /// not after unwinding a state that ran on past the limit.
    #[test]
    fn the_lag_state_saturates_at_the_effort() {
        let h = 1e-3;
        let spec = ActuatorSpec {
            bandwidth: Some(vec![5.0, 5.0]),
            ..Default::default()
        };
        let g = -(-std::f64::consts::TAU * 5.0 * h).exp_m1();
        let mut a = Actuators::new(&scara(), true, &spec, h);
        a.apply(&v(&[0.0, 0.0]));
        for _ in 0..2000 {
            // Elbow: 300 N·m against its 30 N·m effort for 2 s.
            a.apply(&v(&[0.0, -300.0]));
        }
        assert!(a.saturated(1));
        // The command turns to +10 N·m: the closed form of a lag from −30.
        let mut expected = -30.0;
        for k in 1..=50 {
            let out = a.apply(&v(&[0.0, 10.0]));
            expected += g * (10.0 - expected);
            assert!(
                (out[1] - expected).abs() < 1e-12,
                "k = {k}: {} vs {expected}",
                out[1]
            );
        }
        // The first period already moves off the limit (the wound-up state of
        // −300 would have held −30 for about 40 ms).
        let mut b = Actuators::new(&scara(), true, &spec, h);
        b.apply(&v(&[0.0, -300.0]));
        assert!(b.apply(&v(&[0.0, 10.0]))[1] > -30.0);
    }

    #[test]
    fn bad_specs_are_errors() {
        let bad = ActuatorSpec {
            bandwidth: Some(vec![10.0]),
            ..Default::default()
        };
        assert!(
            bad.validate(2)
                .unwrap_err()
                .to_string()
                .contains("plant.actuator.bandwidth")
        );
        let bad = ActuatorSpec {
            rate_limit: Some(vec![10.0, -1.0]),
            ..Default::default()
        };
        assert!(bad.validate(2).unwrap_err().to_string().contains("rate_limit"));
        let bad = ActuatorSpec {
            anti_windup_time: Some(0.0),
            ..Default::default()
        };
        assert!(bad.validate(2).is_err());
    }
}
