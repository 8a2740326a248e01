//! The analytic plant: eq. (1) of the model with the joints' own dynamics,
//! (M + A) q̈ + h + d q̇ = τ + Σ Jₚᵀ F − τ_f, integrated by classical RK4 with
//! `substeps` fixed sub-steps per step. Joint damping d is the URDF's
//! `<dynamics damping>`, A = diag(armature) the scenario's `[plant] armature`
//! (the engine plant gets the same), and external link forces enter as
//! generalized forces through the point Jacobians.
//!
//! Dry friction τ_f (URDF `<dynamics friction>`, F_i per joint) is not
//! smooth, so RK4 does not integrate it. After each RK4 substep of length h
//! it acts as the engine's does (`plant::engine`): a joint-space impulse λ
//! with |λ_i| ≤ F_i h that drives q̇_i towards 0, Δq̇ = (M + A)⁻¹ λ, solved by
//! projected Gauss–Seidel over the joints ([`FRICTION_SWEEPS`] sweeps; exact
//! for one frictional joint), and q moves by Δq̇ h/2 (the impulse is a force
//! spread over the substep). A joint slides with deceleration F_i/(M + A)_ii
//! and sticks once the friction can hold it. This splitting is first order
//! in h, like the engine, so the two plants still agree to first order in
//! the substeps (`compare --open-loop`); without friction the plant is RK4.

use super::{JointState, LinkForce, Plant};
use crate::model::{BodyId, Inertia, Model};
use nalgebra::{DMatrix, DVector};

/// Projected Gauss–Seidel sweeps of the dry-friction impulse per substep.
pub const FRICTION_SWEEPS: usize = 8;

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

    /// The plant's own model: the M, H, G of eq. (1) it integrates.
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
        let rhs = total - self.model.bias(q.as_slice(), qd.as_slice());
        match self.joint_space_inertia(q).cholesky() {
            Some(c) => c.solve(&rhs),
            None => DVector::from_element(q.len(), f64::NAN),
        }
    }

    /// M(q) + diag(armature).
    fn joint_space_inertia(&self, q: &DVector<f64>) -> DMatrix<f64> {
        let mut m = self.model.mass_matrix(q.as_slice());
        for (i, l) in self.model.chain.links.iter().enumerate() {
            m[(i, i)] += l.joint.armature;
        }
        m
    }

    /// The dry-friction impulse over a substep of `h` s (module docs).
    fn dry_friction(&mut self, h: f64) {
        let links = &self.model.chain.links;
        if links.iter().all(|l| l.joint.friction == 0.0) {
            return;
        }
        let Some(minv) = self.joint_space_inertia(&self.q).try_inverse() else {
            return; // a singular inertia already made q̈ NaN; the loop reports it
        };
        let mut lambda = DVector::<f64>::zeros(self.q.len());
        let qd_before = self.qd.clone();
        for _ in 0..FRICTION_SWEEPS {
            for (i, l) in links.iter().enumerate() {
                let bound = l.joint.friction * h;
                if bound == 0.0 {
                    continue;
                }
                let new = (lambda[i] - self.qd[i] / minv[(i, i)]).clamp(-bound, bound);
                let delta = new - lambda[i];
                if delta != 0.0 {
                    self.qd += minv.column(i) * delta;
                    lambda[i] = new;
                }
            }
        }
        // The impulse stands for a force spread over the substep: its velocity
        // change Δq̇ moves q by Δq̇ h/2 within it (exact for a constant force),
        // so a stuck joint does not creep by the RK4 step's q̈ h²/2.
        self.q += (&self.qd - qd_before) * (0.5 * h);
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
            self.dry_friction(h);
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
