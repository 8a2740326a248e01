//! The analytic plant: eq. (1) of the model, M q̈ + h + d q̇ = τ + Σ Jₚᵀ F,
//! integrated by classical RK4 with `substeps` fixed sub-steps per step.
//! Joint damping d is the URDF's `<dynamics damping>` (the engine plant gets
//! the same), and external link forces enter as generalized forces through
//! the point Jacobians.

use super::{JointState, LinkForce, Plant};
use crate::model::{BodyId, Inertia, Model};
use nalgebra::DVector;

/// Eq. (1) of a [`Model`] integrated by RK4.
#[derive(Debug, Clone)]
pub struct AnalyticPlant {
    model: Model,
    dt: f64,
    substeps: usize,
    q: DVector<f64>,
    qd: DVector<f64>,
    qdd_measured: DVector<f64>,
}

impl AnalyticPlant {
    /// A plant at rest at q = 0. `dt` > 0 (s), `substeps` ≥ 1.
    pub fn new(model: Model, dt: f64, substeps: usize) -> Self {
        assert!(dt > 0.0 && substeps >= 1, "validated by the caller");
        let n = model.dof();
        AnalyticPlant {
            model,
            dt,
            substeps,
            q: DVector::zeros(n),
            qd: DVector::zeros(n),
            qdd_measured: DVector::zeros(n),
        }
    }

    pub fn model(&self) -> &Model {
        &self.model
    }

    /// q̈ of eq. (1) with damping and external forces.
    fn acceleration(
        &self,
        q: &DVector<f64>,
        qd: &DVector<f64>,
        tau: &DVector<f64>,
        forces: &[LinkForce],
    ) -> DVector<f64> {
        let damping = DVector::from_iterator(
            self.model.dof(),
            self.model.chain.links.iter().map(|l| l.joint.damping),
        );
        let total = tau + self.model.generalized_force(q.as_slice(), forces) - damping.component_mul(qd);
        self.model.forward_dynamics(q.as_slice(), qd.as_slice(), &total)
    }
}

impl Plant for AnalyticPlant {
    fn dof(&self) -> usize {
        self.model.dof()
    }

    fn set_state(&mut self, state: &JointState) {
        self.q = state.q.clone();
        self.qd = state.qd.clone();
        self.qdd_measured = DVector::zeros(self.model.dof());
    }

    fn state(&self) -> JointState {
        JointState {
            q: self.q.clone(),
            qd: self.qd.clone(),
        }
    }

    fn step(&mut self, tau: &DVector<f64>, forces: &[LinkForce]) {
        let h = self.dt / self.substeps as f64;
        let qd_before = self.qd.clone();
        for _ in 0..self.substeps {
            let (q, v) = (&self.q, &self.qd);
            let k1v = self.acceleration(q, v, tau, forces);
            let k1q = v.clone();
            let q2 = q + &k1q * (h / 2.0);
            let v2 = v + &k1v * (h / 2.0);
            let k2v = self.acceleration(&q2, &v2, tau, forces);
            let q3 = q + &v2 * (h / 2.0);
            let v3 = v + &k2v * (h / 2.0);
            let k3v = self.acceleration(&q3, &v3, tau, forces);
            let q4 = q + &v3 * h;
            let v4 = v + &k3v * h;
            let k4v = self.acceleration(&q4, &v4, tau, forces);
            self.q += (k1q + &v2 * 2.0 + &v3 * 2.0 + &v4) * (h / 6.0);
            self.qd += (k1v + k2v * 2.0 + k3v * 2.0 + k4v) * (h / 6.0);
        }
        self.qdd_measured = (&self.qd - qd_before) / self.dt;
    }

    fn dt(&self) -> f64 {
        self.dt
    }

    fn measured_qdd(&self) -> DVector<f64> {
        self.qdd_measured.clone()
    }

    /// The model's link inertia is replaced: M, H and G follow at once.
    fn set_body_inertia(&mut self, body: BodyId, inertia: &Inertia) {
        let n = self.model.dof();
        assert!(
            (1..=n).contains(&body),
            "set_body_inertia: body {body} is not in 1…{n}"
        );
        assert!(
            inertia.mass > 0.0 && inertia.inertia.symmetric_eigenvalues().min() >= 0.0,
            "set_body_inertia: unphysical inertia {inertia:?}"
        );
        self.model.chain.links[body - 1].inertia = inertia.clone();
    }

    fn body_inertia(&self, body: BodyId) -> Inertia {
        self.model.chain.links[body - 1].inertia.clone()
    }
}
