//! The baselines of DESIGN §5, same [`Controller`] trait as the finite-time law,
//! all asymptotic, all fed the same measurement and the same model:
//!
//! ```text
//!   computed torque   v = M̂ J⁻¹ (p̈_d − K_d ė − K_p e − J̇ q̇) + ĥ         (inverse J)
//!   transpose PD      v = Jᵀ (−K_p e − K_d ė) + ĥ                        (no inverse)
//!   sliding mode      s = ė + Λ e                                       (inverse J)
//!                     v = M̂ J⁻¹ (p̈_d − Λ ė − J̇ q̇ − K sat(s/φ)) + ĥ
//!   PID computed      z = ∫ e dt, clamped to |K_i z_i| ≤ a_I               (inverse J)
//!     torque          v = M̂ J⁻¹ (p̈_d − K_d ė − K_p e − K_i z − J̇ q̇) + ĥ
//!   super-twisting    σ = ė + Λ e,  ν̇ = −k2 sign(σ)                        (inverse J)
//!                     v = M̂ J⁻¹ (p̈_d − Λ ė − k1 sig(σ)^½ + ν − J̇ q̇) + ĥ
//! ```
//!
//! M̂ = M_model(q), ĥ = h_model(q, q̇) = H + G of the controller's model; e, ė
//! from [`TaskError::measure`] (eq. 2). With a perfect model, computed torque
//! gives ë + K_d ė + K_p e = 0 and sliding mode ṡ = −K sat(s/φ) (element-wise
//! sat(x) = clamp(x, −1, 1)); the transpose PD is a task-space spring–damper.
//!
//! The two laws with memory are the fair competitors of issue 12: PID
//! computed torque is the industrial default, whose integral removes the
//! offset a constant unknown force leaves (with a perfect model
//! ë + K_d ė + K_p e + K_i z = 0, ż = e); its anti-windup clamps the
//! integral's share of the commanded acceleration to ±a_I per axis
//! (`i_max`, m/s²) so the large initial error cannot wind it up. The
//! super-twisting algorithm (Levant 1993; Moreno & Osorio, CDC 2008) is the
//! usual continuous second-order sliding mode: with a perfect model
//! σ̇ = −k1 sig(σ)^½ + ν + δ, ν̇ = −k2 sign(σ), which brings σ and σ̇ to 0 in
//! finite time for any perturbation with |δ̇| ≤ L when k1 = 1.5 √L,
//! k2 = 1.1 L; its control is continuous (the sign is integrated). Both
//! integrate with the time between calls (left Riemann sum), so their state
//! at a call depends on the measurements before it only.
//!
//! Singularities: the inverse-J laws solve J x = a by LU. When J is singular
//! to working precision (|det J| ≤ 10⁻¹² ‖J‖_Fᵐ, or a zero pivot) they return
//! NaN torques and report the fault ([`Controller::fault`]), which the loop turns into the run's failure;
//! near a singularity J⁻¹ is huge and so are their torques — nothing is clipped
//! or damped, so the comparison shows what the law itself does.

use super::finite_time::TaskError;
use super::{ControlOutput, Controller, Measurement};
use crate::model::Model;
use crate::trajectory::TaskReference;
use nalgebra::{DMatrix, DVector};
use serde::Serialize;

/// Gains of a baseline, as the scenario gives them.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub enum BaselineGains {
    /// K_p (1/s²), K_d (1/s): ë + K_d ė + K_p e = 0 with a perfect model.
    ComputedTorque {
        /// Proportional gain K_p (1/s²).
        kp: f64,
        /// Derivative gain K_d (1/s).
        kd: f64,
    },
    /// K_p (N/m), K_d (N·s/m): a task-space spring and damper at the tool.
    TransposePd {
        /// Task-space stiffness K_p (N/m).
        kp: f64,
        /// Task-space damping K_d (N·s/m).
        kd: f64,
    },
    /// Λ (1/s), K (m/s²), boundary layer φ (m/s).
    SlidingMode {
        /// Slope Λ of the surface s = ė + Λ e (1/s).
        lambda: f64,
        /// Switching gain K (m/s²).
        k: f64,
        /// Boundary-layer width φ on s (m/s).
        phi: f64,
    },
    /// K_p (1/s²), K_d (1/s), K_i (1/s³), anti-windup limit a_I (m/s²) of |K_i z_i|.
    PidComputedTorque {
        /// Proportional gain K_p (1/s²).
        kp: f64,
        /// Derivative gain K_d (1/s).
        kd: f64,
        /// Integral gain K_i (1/s³).
        ki: f64,
        /// Anti-windup limit a_I of |K_i z_i| (m/s²).
        i_max: f64,
    },
    /// Λ (1/s) of σ = ė + Λ e, k1 (m^½/s^(3/2)), k2 (m/s³).
    SuperTwisting {
        /// Slope Λ of σ = ė + Λ e (1/s).
        lambda: f64,
        /// Gain k1 of the sig(σ)^½ term (m^½/s^(3/2)).
        k1: f64,
        /// Gain k2 of the integrated sign, ν̇ = −k2 sign(σ) (m/s³).
        k2: f64,
    },
}

impl BaselineGains {
    /// PID computed torque with the error polynomial (s + ω)³:
    /// K_d = 3ω, K_p = 3ω², K_i = ω³.
    pub fn pid_triple_pole(omega: f64, i_max: f64) -> BaselineGains {
        BaselineGains::PidComputedTorque {
            kp: 3.0 * omega * omega,
            kd: 3.0 * omega,
            ki: omega.powi(3),
            i_max,
        }
    }

    /// Super-twisting with Levant's gains for a perturbation rate bound L
    /// (m/s³): k1 = 1.5 √L, k2 = 1.1 L.
    pub fn super_twisting_levant(lambda: f64, l: f64) -> BaselineGains {
        BaselineGains::SuperTwisting {
            lambda,
            k1: 1.5 * l.sqrt(),
            k2: 1.1 * l,
        }
    }
}

/// One of the baselines with its model.
pub struct BaselineController {
    model: Model,
    gains: BaselineGains,
    /// Why the law could not produce a torque, once it could not.
    fault: Option<String>,
    /// The integrator: z = ∫ e dt (m·s) of the PID, ν (m/s²) of the
    /// super-twisting; empty until the first call.
    integral: DVector<f64>,
    /// The previous call's time (s) and integrand (e, or sign(σ)).
    last: Option<(f64, DVector<f64>)>,
}

/// Relative determinant |det J| / ‖J‖_Fᵐ at or below which J counts as singular.
pub const SINGULAR_DET: f64 = 1e-12;

/// τ = M̂ J⁻¹ (a − J̇ q̇) + ĥ: the joint torque that gives task acceleration `a`
/// on the model ("resolved acceleration"), or why it cannot be had (J singular).
pub fn resolved_acceleration_torque(
    model: &Model,
    m: &Measurement,
    j: &DMatrix<f64>,
    a: &DVector<f64>,
) -> Result<DVector<f64>, String> {
    let (q, qd) = (m.q.as_slice(), m.qd.as_slice());
    let rhs = a - model.task_jdot_qdot(q, qd);
    let lu = j.clone().lu();
    // Singular to working precision: |det J| ≤ ε_J ‖J‖_Fᵐ — below that the LU
    // pivots are rounding noise and "J⁻¹" would be noise of size 1/ε_J.
    let det = lu.determinant();
    let singular = |det: f64| {
        format!(
            "J is singular at q = {q:?} (|det J| = {:.3e}): J⁻¹ does not exist",
            det.abs()
        )
    };
    if det.abs() <= SINGULAR_DET * j.norm().powi(j.nrows() as i32) {
        return Err(singular(det));
    }
    let qdd = lu.solve(&rhs).ok_or_else(|| singular(det))?;
    Ok(model.mass_matrix(q) * qdd + model.bias(q, qd))
}

impl BaselineController {
    /// A baseline running `gains` on the controller's `model` (M̂, ĥ, J from it).
    pub fn new(model: Model, gains: BaselineGains) -> Self {
        BaselineController {
            model,
            gains,
            fault: None,
            integral: DVector::zeros(0),
            last: None,
        }
    }

    /// Advance the integrator to time t (left Riemann sum of the previous
    /// call's integrand × `weight` over the elapsed time).
    fn integrate(&mut self, t: f64, m: usize, weight: f64) {
        if self.integral.len() != m {
            self.integral = DVector::zeros(m);
        }
        if let Some((t0, x)) = &self.last {
            self.integral += x * ((t - t0) * weight);
        }
    }

    /// The gains the controller runs.
    pub fn gains(&self) -> BaselineGains {
        self.gains
    }
}

impl Controller for BaselineController {
    fn name(&self) -> String {
        match self.gains {
            BaselineGains::ComputedTorque { .. } => "task-space computed torque (inverse J)",
            BaselineGains::TransposePd { .. } => "Jacobian-transpose PD + ĥ",
            BaselineGains::SlidingMode { .. } => "boundary-layer sliding mode (inverse J)",
            BaselineGains::PidComputedTorque { .. } => {
                "task-space PID computed torque with anti-windup (inverse J)"
            }
            BaselineGains::SuperTwisting { .. } => "super-twisting second-order sliding mode (inverse J)",
        }
        .into()
    }

    fn update_into(&mut self, t: f64, m: &Measurement, r: &TaskReference, out: &mut ControlOutput) {
        let (err, p, j) = TaskError::measure(&self.model, m, r);
        let (q, qd) = (m.q.as_slice(), m.qd.as_slice());
        let n = self.model.dof();
        let mut s = DVector::zeros(err.e.len());
        let torque = match self.gains {
            BaselineGains::ComputedTorque { kp, kd } => {
                let a = &r.a - &err.ed * kd - &err.e * kp;
                resolved_acceleration_torque(&self.model, m, &j, &a)
            }
            BaselineGains::TransposePd { kp, kd } => {
                Ok(j.transpose() * (-&err.e * kp - &err.ed * kd) + self.model.bias(q, qd))
            }
            BaselineGains::SlidingMode { lambda, k, phi } => {
                s = &err.ed + &err.e * lambda;
                let sat = s.map(|x| (x / phi).clamp(-1.0, 1.0));
                let a = &r.a - &err.ed * lambda - sat * k;
                resolved_acceleration_torque(&self.model, m, &j, &a)
            }
            BaselineGains::PidComputedTorque { kp, kd, ki, i_max } => {
                // z = ∫ e dt, then the anti-windup clamp |K_i z_i| ≤ a_I.
                self.integrate(t, err.e.len(), 1.0);
                let z_max = i_max / ki;
                self.integral.apply(|z| *z = z.clamp(-z_max, z_max));
                self.last = Some((t, err.e.clone()));
                let a = &r.a - &err.ed * kd - &err.e * kp - &self.integral * ki;
                resolved_acceleration_torque(&self.model, m, &j, &a)
            }
            BaselineGains::SuperTwisting { lambda, k1, k2 } => {
                // ν = −k2 ∫ sign(σ) dt; v = −k1 sig(σ)^½ + ν (continuous in t).
                s = &err.ed + &err.e * lambda;
                self.integrate(t, s.len(), -k2);
                self.last = Some((t, s.map(|x| if x == 0.0 { 0.0 } else { x.signum() })));
                let a = &r.a - &err.ed * lambda - super::sig(&s, 0.5) * k1 + &self.integral;
                resolved_acceleration_torque(&self.model, m, &j, &a)
            }
        };
        let tau = match torque {
            Ok(tau) => tau,
            Err(why) => {
                self.fault.get_or_insert(why);
                DVector::from_element(n, f64::NAN)
            }
        };
        *out = ControlOutput {
            tau,
            s,
            gamma: 0.0,
            e: err.e,
            p,
        };
    }

    fn describe(&self) -> Vec<(String, String)> {
        let mut d = vec![("controller".to_string(), self.name())];
        match self.gains {
            BaselineGains::ComputedTorque { kp, kd } => {
                d.push(("kp (1/s²), kd (1/s)".into(), format!("{kp}, {kd}")));
                d.push(("M̂, ĥ".into(), "M_model(q), h_model(q, q̇); J⁻¹ by LU".into()));
            }
            BaselineGains::TransposePd { kp, kd } => {
                d.push(("kp (N/m), kd (N·s/m)".into(), format!("{kp}, {kd}")));
                d.push(("ĥ".into(), "h_model(q, q̇); no inverse of J".into()));
            }
            BaselineGains::SlidingMode { lambda, k, phi } => {
                d.push((
                    "lambda (1/s), k (m/s²), phi (m/s)".into(),
                    format!("{lambda}, {k}, {phi}"),
                ));
                d.push(("M̂, ĥ".into(), "M_model(q), h_model(q, q̇); J⁻¹ by LU".into()));
            }
            BaselineGains::PidComputedTorque { kp, kd, ki, i_max } => {
                d.push((
                    "kp (1/s²), kd (1/s), ki (1/s³), i_max (m/s²)".into(),
                    format!("{kp}, {kd}, {ki}, {i_max}"),
                ));
                d.push(("M̂, ĥ".into(), "M_model(q), h_model(q, q̇); J⁻¹ by LU".into()));
            }
            BaselineGains::SuperTwisting { lambda, k1, k2 } => {
                d.push((
                    "lambda (1/s), k1 (m^½/s^(3/2)), k2 (m/s³)".into(),
                    format!("{lambda}, {k1}, {k2}"),
                ));
                d.push(("M̂, ĥ".into(), "M_model(q), h_model(q, q̇); J⁻¹ by LU".into()));
            }
        }
        d
    }

    fn fault(&self) -> Option<String> {
        self.fault.clone()
    }
}
