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

use super::{JointRange, JointState, LinkForce, Plant};
use crate::model::dynamics::DynamicsData;
use crate::model::{BodyId, Inertia, Model};
use nalgebra::{DMatrix, DVector};

/// Projected Gauss–Seidel sweeps of the dry-friction impulse per substep
/// (the engine plant's PGS passes too, for a robot with friction). The
/// joints' friction impulses are coupled through the mass matrix, and the
/// sweeps converge linearly: 8 left a joint held by stiction on the SCARA
/// creeping at 6e-6 rad/s (the engine, with one pass, at 7e-4); 32 bring
/// both to the rounding (`tests/joint_dynamics.rs`).
pub const FRICTION_SWEEPS: usize = 32;

/// Eq. (1) of a [`Model`] integrated by RK4.
#[derive(Debug, Clone)]
pub struct AnalyticPlant {
    model: Model,
    dt: f64,
    substeps: usize,
    q: DVector<f64>,
    qd: DVector<f64>,
    qdd_measured: DVector<f64>,
    /// The range of q over the last step's substeps ([`Plant::joint_range_into`]).
    range: JointRange,
    /// Preallocated scratch of [`Plant::step`]: a step allocates nothing
    /// (without dry friction; `tests/allocations.rs`).
    ws: Rk4Workspace,
}

/// The scratch of one RK4 step: the dynamics workspace and the stage
/// vectors, each n long.
#[derive(Debug, Clone)]
struct Rk4Workspace {
    data: DynamicsData<f64>,
    /// Σ Jₚᵀ F of the external forces at the stage's q.
    generalized_force: DVector<f64>,
    k1v: DVector<f64>,
    k2v: DVector<f64>,
    k3v: DVector<f64>,
    k4v: DVector<f64>,
    q2: DVector<f64>,
    v2: DVector<f64>,
    q3: DVector<f64>,
    v3: DVector<f64>,
    q4: DVector<f64>,
    v4: DVector<f64>,
    qd_before: DVector<f64>,
}

impl Rk4Workspace {
    fn new(n: usize) -> Self {
        let z = DVector::zeros(n);
        Rk4Workspace {
            data: DynamicsData::new(n),
            generalized_force: z.clone(),
            k1v: z.clone(),
            k2v: z.clone(),
            k3v: z.clone(),
            k4v: z.clone(),
            q2: z.clone(),
            v2: z.clone(),
            q3: z.clone(),
            v3: z.clone(),
            q4: z.clone(),
            v4: z.clone(),
            qd_before: z,
        }
    }
}

/// q̈ of eq. (1) with damping and external forces, into `qdd`:
/// (M + A) q̈ = τ + Σ Jₚᵀ F − d q̇ − h, solved by Cholesky in place.
#[allow(clippy::too_many_arguments)]
fn acceleration(
    model: &Model,
    data: &mut DynamicsData<f64>,
    generalized_force: &mut DVector<f64>,
    q: &DVector<f64>,
    qd: &DVector<f64>,
    tau: &DVector<f64>,
    forces: &[LinkForce],
    qdd: &mut DVector<f64>,
) {
    let n = model.dof();
    model.generalized_force_into(&mut data.poses, q.as_slice(), forces, generalized_force);
    model.bias_into(data, q.as_slice(), qd.as_slice());
    for (i, l) in model.chain.links.iter().enumerate() {
        qdd[i] = tau[i] + generalized_force[i] - l.joint.damping * qd[i] - data.tau[i];
    }
    model.crba_into(data, q.as_slice());
    for (i, l) in model.chain.links.iter().enumerate() {
        data.mass[(i, i)] += l.joint.armature;
    }
    // Cholesky factorises the matrix in place; it is handed back afterwards.
    let m = std::mem::replace(&mut data.mass, DMatrix::zeros(0, 0));
    match m.cholesky() {
        Some(c) => {
            c.solve_mut(qdd);
            data.mass = c.unpack_dirty();
        }
        None => {
            qdd.fill(f64::NAN);
            data.mass = DMatrix::zeros(n, n);
        }
    }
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
            range: JointRange::at(&vec![0.0; n]),
            ws: Rk4Workspace::new(n),
        }
    }

    /// The plant's own model: the M, H, G of eq. (1) it integrates.
    pub fn model(&self) -> &Model {
        &self.model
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
        self.range = JointRange::at(state.q.as_slice());
    }

    fn state(&self) -> JointState {
        JointState {
            q: self.q.clone(),
            qd: self.qd.clone(),
        }
    }

    fn state_into(&self, out: &mut JointState) {
        out.q.copy_from(&self.q);
        out.qd.copy_from(&self.qd);
    }

    fn step(&mut self, tau: &DVector<f64>, forces: &[LinkForce]) {
        let h = self.dt / self.substeps as f64;
        let n = self.model.dof();
        self.ws.qd_before.copy_from(&self.qd);
        for substep in 0..self.substeps {
            let ws = &mut self.ws;
            let (model, q, v) = (&self.model, &self.q, &self.qd);
            let (data, gf) = (&mut ws.data, &mut ws.generalized_force);
            // Classical RK4 on (q, q̇); k1q = q̇, k2q = v2, k3q = v3, k4q = v4.
            acceleration(model, data, gf, q, v, tau, forces, &mut ws.k1v);
            for i in 0..n {
                ws.q2[i] = q[i] + v[i] * (h / 2.0);
                ws.v2[i] = v[i] + ws.k1v[i] * (h / 2.0);
            }
            acceleration(model, data, gf, &ws.q2, &ws.v2, tau, forces, &mut ws.k2v);
            for i in 0..n {
                ws.q3[i] = q[i] + ws.v2[i] * (h / 2.0);
                ws.v3[i] = v[i] + ws.k2v[i] * (h / 2.0);
            }
            acceleration(model, data, gf, &ws.q3, &ws.v3, tau, forces, &mut ws.k3v);
            for i in 0..n {
                ws.q4[i] = q[i] + ws.v3[i] * h;
                ws.v4[i] = v[i] + ws.k3v[i] * h;
            }
            acceleration(model, data, gf, &ws.q4, &ws.v4, tau, forces, &mut ws.k4v);
            for i in 0..n {
                self.q[i] += (self.qd[i] + ws.v2[i] * 2.0 + ws.v3[i] * 2.0 + ws.v4[i]) * (h / 6.0);
            }
            for i in 0..n {
                self.qd[i] += (ws.k1v[i] + ws.k2v[i] * 2.0 + ws.k3v[i] * 2.0 + ws.k4v[i]) * (h / 6.0);
            }
            self.dry_friction(h);
            for i in 0..n {
                self.range.record(substep, i, self.q[i]);
            }
        }
        for i in 0..n {
            self.qdd_measured[i] = (self.qd[i] - self.ws.qd_before[i]) / self.dt;
        }
    }

    fn dt(&self) -> f64 {
        self.dt
    }

    fn measured_qdd(&self) -> DVector<f64> {
        self.qdd_measured.clone()
    }

    fn measured_qdd_into(&self, out: &mut DVector<f64>) {
        out.copy_from(&self.qdd_measured);
    }

    fn joint_range_into(&self, out: &mut JointRange) {
        self.range.copy_into(out);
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
