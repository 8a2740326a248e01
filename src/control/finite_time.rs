//! Galicki's finite-time task-space law (paper eq. 8; DESIGN §2–§4).
//!
//! ```text
//!   e = f(q) − p_d,  ė = J q̇ − ṗ_d,  ë = J q̈ + J̇ q̇ − p̈_d                 (eq. 2)
//!   w = −k1 sig(e)^a1 − k2 sig(ė)^a2 − k3 sig(ë)^a3                        [R] §4
//!   s = ë − ë(0) − ∫₀ᵗ w dτ                 (s(0) = 0: no reaching phase)  [R] §4
//!   γ = (ρ ‖p⃛_d + w‖ + W + η) / (1 − ρ),  W of eq. (9)                     [R] §4
//!   u = p⃛_d + w − γ s/‖s‖        (s/(‖s‖ + δ) with the boundary layer)     [R] §4
//!   v̇ = Jᵀ M̂ u + F̂,   v = v(0) + ∫ v̇                                      (eq. 8)
//! ```
//! No inverse of J or of J M⁻¹ Jᵀ on the default path (M̂ = μ I, eq. 10); the
//! damped task-space M̂ is an explicit option.

use super::bounds::{BoundEstimate, MHatKind};
use super::gains::FiniteTimeGains;
use super::{ControlOutput, Controller, Measurement, sig};
use crate::model::Model;
use crate::trajectory::TaskReference;
use nalgebra::{DMatrix, DVector};
use serde::Serialize;

/// F̂ of eq. (8).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum FHatMode {
    /// F̂ = F_model(q, q̇, q̈) = ∂ID/∂q·q̇ + ∂ID/∂q̇·q̈ (DESIGN §2).
    ModelBased,
    /// F̂ = 0.
    ModelFree,
}

/// M̂ of eq. (8) (eq. 10).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub enum MHatChoice {
    /// M̂ = μ I with μ from the bound estimate (the paper's choice, default).
    ScaledIdentity,
    /// [R] M̂(q) = (J M_model⁻¹ Jᵀ + ε_d I)⁻¹.
    DampedTaskInertia { eps_d: f64 },
}

impl MHatChoice {
    pub fn kind(&self) -> MHatKind {
        match *self {
            MHatChoice::ScaledIdentity => MHatKind::ScaledIdentity,
            MHatChoice::DampedTaskInertia { eps_d } => MHatKind::DampedTaskInertia { eps_d },
        }
    }
}

/// Everything that configures the law; the bounds come separately.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FiniteTimeConfig {
    pub gains: FiniteTimeGains,
    /// η > 0 of γ (m/s³): the rate at which ‖s‖ is driven to 0.
    pub eta: f64,
    /// Controller period h (s).
    pub period: f64,
    pub f_hat: FHatMode,
    pub m_hat: MHatChoice,
    /// [R] subtract the known kinematic jerk 2 J̇ q̈ + J̈ q̇ inside u and drop its share of W.
    pub compensate_kinematics: bool,
    /// [R] boundary layer δ (m/s²): s/(‖s‖ + δ) instead of s/‖s‖.
    pub boundary_layer: Option<f64>,
}

/// A bound α1(t) ≥ ‖Ḋ‖ on the rate of the disturbance (DESIGN §1); the
/// controller receives only this bound, never the disturbance.
pub type RateBound = Box<dyn Fn(f64, &Measurement) -> f64 + Send>;

/// The finite-time controller with its state (v, ∫w, ë(0)).
pub struct FiniteTimeController {
    model: Model,
    config: FiniteTimeConfig,
    bounds: BoundEstimate,
    alpha1: RateBound,
    /// v (N·m | N), the integrated torque.
    v: DVector<f64>,
    /// ∫₀ᵗ w dτ (m/s²).
    w_integral: DVector<f64>,
    /// ë(0) (m/s²).
    edd0: Option<DVector<f64>>,
    /// Why the law could not produce a torque, once it could not.
    fault: Option<String>,
}

/// The task-space error (e, ė, ë) (m, m/s, m/s²).
#[derive(Debug, Clone, PartialEq)]
pub struct TaskError {
    pub e: DVector<f64>,
    pub ed: DVector<f64>,
    pub edd: DVector<f64>,
}

impl TaskError {
    /// From the measurement and the reference through the model's kinematics (eq. 2).
    pub fn measure(
        model: &Model,
        m: &Measurement,
        r: &TaskReference,
    ) -> (TaskError, DVector<f64>, DMatrix<f64>) {
        let (q, qd) = (m.q.as_slice(), m.qd.as_slice());
        let p = model.task_position(q);
        let j = model.task_jacobian(q);
        let pd = &j * &m.qd;
        let pdd = &j * &m.qdd + model.task_jdot_qdot(q, qd);
        (
            TaskError {
                e: &p - &r.p,
                ed: pd - &r.v,
                edd: pdd - &r.a,
            },
            p,
            j,
        )
    }
}

impl FiniteTimeController {
    pub fn new(model: Model, config: FiniteTimeConfig, bounds: BoundEstimate, alpha1: RateBound) -> Self {
        let n = model.dof();
        let m = model.task_dim();
        FiniteTimeController {
            model,
            config,
            bounds,
            alpha1,
            v: DVector::zeros(n),
            w_integral: DVector::zeros(m),
            edd0: None,
            fault: None,
        }
    }

    pub fn bounds(&self) -> &BoundEstimate {
        &self.bounds
    }

    pub fn config(&self) -> &FiniteTimeConfig {
        &self.config
    }

    /// w(e, ė, ë) of DESIGN §4.
    pub fn nominal(&self, err: &TaskError) -> DVector<f64> {
        let g = &self.config.gains;
        let (a1, a2, a3) = g.exponents();
        -(sig(&err.e, a1) * g.k1 + sig(&err.ed, a2) * g.k2 + sig(&err.edd, a3) * g.k3)
    }

    /// W of eq. (9) at the measurement, for F̂ and the disturbance-rate bound α1.
    pub fn q_bound(&self, m: &Measurement, f_hat: &DVector<f64>, alpha1: f64) -> f64 {
        let b = &self.bounds;
        let comp = self.config.compensate_kinematics;
        let (vq, aq) = (m.qd.norm(), m.qdd.norm());
        b.c3 * b.lambda_max * f_hat.norm()
            + b.c4(comp) * vq * aq
            + b.c5(comp) * vq.powi(3)
            + b.c6 * vq
            + b.c3 * b.lambda_max * alpha1
    }

    /// M̂ at q (m × m); NaN where it does not exist (see [`Self::try_m_hat`]).
    pub fn m_hat(&self, q: &[f64], j: &DMatrix<f64>) -> DMatrix<f64> {
        let m = self.model.task_dim();
        self.try_m_hat(q, j)
            .unwrap_or_else(|_| DMatrix::from_element(m, m, f64::NAN))
    }

    /// M̂ at q (m × m), or why it does not exist: the damped task inertia
    /// needs M(q) and J M⁻¹ Jᵀ + ε_d I positive definite, which fails at a
    /// singular J with ε_d = 0, or at a measured q where the model's M is not
    /// finite (a diverging or absurdly noisy measurement).
    pub fn try_m_hat(&self, q: &[f64], j: &DMatrix<f64>) -> Result<DMatrix<f64>, String> {
        let m = self.model.task_dim();
        match self.config.m_hat {
            MHatChoice::ScaledIdentity => Ok(DMatrix::identity(m, m) * self.bounds.mu),
            MHatChoice::DampedTaskInertia { eps_d } => {
                let minv = self
                    .model
                    .mass_matrix(q)
                    .cholesky()
                    .ok_or_else(|| format!("the model's M is not positive definite at q = {q:?}"))?
                    .inverse();
                let a = j * minv * j.transpose() + DMatrix::identity(m, m) * eps_d;
                Ok(a.cholesky()
                    .ok_or_else(|| {
                        format!("J M⁻¹ Jᵀ + ε_d I (ε_d = {eps_d}) is not positive definite at q = {q:?}: M̂ does not exist")
                    })?
                    .inverse())
            }
        }
    }
}

impl Controller for FiniteTimeController {
    fn name(&self) -> String {
        if self.config.gains.alpha == 1.0 {
            "finite-time law, α = 1 (exponential)".into()
        } else {
            "finite-time law".into()
        }
    }

    fn update(&mut self, t: f64, m: &Measurement, r: &TaskReference) -> ControlOutput {
        let h = self.config.period;
        let (err, p, j) = TaskError::measure(&self.model, m, r);
        let (q, qd, qdd) = (m.q.as_slice(), m.qd.as_slice(), m.qdd.as_slice());
        if self.edd0.is_none() {
            // t = 0: s(0) = 0 by construction; v(0) = the model's torque for the
            // measured motion, so the torque starts where the model says it must.
            self.edd0 = Some(err.edd.clone());
            self.v = self.model.inverse_dynamics(q, qd, qdd);
        }
        let w = self.nominal(&err);
        // s = ë − ë(0) − ∫ w (left Riemann sum of the previous periods).
        let s = &err.edd - self.edd0.as_ref().expect("set above") - &self.w_integral;
        let s_norm = s.norm();
        let unit = match self.config.boundary_layer {
            Some(delta) => &s / (s_norm + delta),
            None if s_norm > 0.0 => &s / s_norm,
            None => DVector::zeros(s.len()),
        };
        let f_hat = match self.config.f_hat {
            FHatMode::ModelBased => self.model.f_model(q, qd, qdd),
            FHatMode::ModelFree => DVector::zeros(self.model.dof()),
        };
        let feed = &r.j + &w;
        let big_w = self.q_bound(m, &f_hat, (self.alpha1)(t, m));
        let rho = self.bounds.rho;
        let gamma = (rho * feed.norm() + big_w + self.config.eta) / (1.0 - rho);
        let mut u = feed - unit * gamma;
        if self.config.compensate_kinematics {
            u -= self.model.task_known_jerk(q, qd, qdd);
        }
        // Eq. (8): v̇ = Jᵀ M̂ u + F̂; the torque held over the period is the mean
        // of the linear ramp v(t) + (τ − t) v̇ over [t, t + h].
        let m_hat = self.try_m_hat(q, &j).unwrap_or_else(|why| {
            // The loop stops at the non-finite torque and reports why.
            self.fault.get_or_insert(why);
            DMatrix::from_element(j.nrows(), j.nrows(), f64::NAN)
        });
        let v_dot = j.transpose() * m_hat * u + f_hat;
        let tau = &self.v + &v_dot * (0.5 * h);
        self.v += v_dot * h;
        self.w_integral += w * h;
        ControlOutput {
            tau,
            s,
            gamma,
            e: err.e,
            p,
        }
    }

    fn fault(&self) -> Option<String> {
        self.fault.clone()
    }

    fn describe(&self) -> Vec<(String, String)> {
        let c = &self.config;
        let b = &self.bounds;
        let (a1, a2, a3) = c.gains.exponents();
        vec![
            ("controller".into(), self.name()),
            (
                "gains k1, k2, k3".into(),
                format!("{}, {}, {}", c.gains.k1, c.gains.k2, c.gains.k3),
            ),
            (
                "alpha; exponents a1, a2, a3".into(),
                format!("{}; {a1:.4}, {a2:.4}, {a3:.4}", c.gains.alpha),
            ),
            ("eta (m/s³)".into(), format!("{}", c.eta)),
            ("period h (s)".into(), format!("{}", c.period)),
            ("F̂".into(), format!("{:?}", c.f_hat)),
            (
                "M̂".into(),
                match c.m_hat {
                    MHatChoice::ScaledIdentity => format!("μ I, μ = {:.6}", b.mu),
                    MHatChoice::DampedTaskInertia { eps_d } => {
                        format!("(J M⁻¹ Jᵀ + ε_d I)⁻¹, ε_d = {eps_d} [R option]")
                    }
                },
            ),
            (
                "compensate known kinematic terms".into(),
                format!("{}", c.compensate_kinematics),
            ),
            (
                "boundary layer δ".into(),
                c.boundary_layer
                    .map_or("off".into(), |d| format!("{d} [R option]")),
            ),
            (
                "λ, Λ of J M⁻¹ Jᵀ".into(),
                format!("{:.6}, {:.6}", b.lambda, b.lambda_cap),
            ),
            ("ρ".into(), format!("{:.4}", b.rho)),
            ("Λmax".into(), format!("{:.4}", b.lambda_max)),
            (
                "c3, c4, c5, c6".into(),
                format!(
                    "{:.4}, {:.4}, {:.4}, {:.4}",
                    b.c3,
                    b.c4(c.compensate_kinematics),
                    b.c5(c.compensate_kinematics),
                    b.c6
                ),
            ),
            (
                "bound samples, safety factor".into(),
                format!("{}, {}", b.samples, b.safety),
            ),
        ]
    }
}
