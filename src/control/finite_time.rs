//! Galicki's finite-time task-space law (paper eq. 8; DESIGN §2–§4) and its
//! discrete-time implementation (DESIGN §8).
//!
//! ```text
//!   e = f(q) − p_d,  ė = J q̇ − ṗ_d,  ë = J q̈ + J̇ q̇ − p̈_d                 (eq. 2)
//!   w = −k1 sig(e)^a1 − k2 sig(ė)^a2 − k3 sig(ë)^a3                        [R] §4
//!   s = ë − ë(0) − ∫₀ᵗ w dτ                 (s(0) = 0: no reaching phase)  [R] §4
//!   K = 2 J̇ q̈ + J̈ q̇ if compensated, else 0                               [R] §4
//!   γ = (ρ ‖p⃛_d + w − K‖ + W + η) / (1 − ρ),  W of eq. (9)                 [R] §4
//!   u = p⃛_d + w − K + u_s,   u_s → −γ s/‖s‖ as h → 0                       [R] §4, §8
//!   v̇ = Jᵀ M̂ u + F̂,   v = v(0) + ∫ v̇                                      (eq. 8)
//! ```
//!
//! At period h the switching term u_s is one of [`Switching`] (the paper's
//! s/‖s‖, a layer, or the implicit projection −γ proj(s̃/(γh))), the law is
//! evaluated at the sample or at mid-period ([`Timing`]), and the torque held
//! over the period is the ramp's mean or end ([`TorqueHold`]). No inverse of J
//! or of J M⁻¹ Jᵀ with M̂ = μ I (eq. 10); the damped task-space M̂ is an option.

use super::bounds::{BoundEstimate, MHat};
use super::gains::FiniteTimeGains;
use super::{ControlOutput, Controller, Measurement, sig_scalar};
use crate::model::Model;
use crate::model::dynamics::{DynamicsData, FModelData};
use crate::model::kinematics::{BodyPoses, KinematicsData, TaskMotion};
use crate::trajectory::TaskReference;
use nalgebra::{Cholesky, DMatrix, DVector, Dyn};
use serde::{Deserialize, Serialize};

/// The label of the anti-windup option in [`Controller::describe`] (and so
/// in summary.json's `options`): the tracking time T_t, or "off". The run's
/// report.html reads it back by this label for its controller row.
pub const ANTI_WINDUP_OPTION: &str = "anti-windup tracking time T_t (s)";

/// F̂ of eq. (8).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FHat {
    /// F̂ = F_model(q, q̇, q̈) = ∂ID/∂q·q̇ + ∂ID/∂q̇·q̈ (DESIGN §2).
    ModelBased,
    /// F̂ = 0.
    ModelFree,
}

impl FHat {
    /// The scenario's name.
    pub fn name(self) -> &'static str {
        match self {
            FHat::ModelBased => "model_based",
            FHat::ModelFree => "model_free",
        }
    }
}

/// How the switching term u_s of u = p⃛_d + w + u_s is discretized at the
/// period h (DESIGN §8). Every choice has the paper's
/// u_s = −γ s/‖s‖ as its continuous-time limit h → 0 (δ → 0 for the constant layer).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum Switching {
    /// Explicit: u_s = −γ s/‖s‖ (the paper's law sampled; ‖s‖ chatters in a band ~γh).
    Unit,
    /// \[R\] constant boundary layer δ (m/s²): u_s = −γ s/(‖s‖ + δ).
    BoundaryLayer(f64),
    /// \[R\] layer derived from the period: u_s = −γ s/(‖s‖ + γh).
    GammaHLayer,
    /// \[R\] implicit (backward-Euler) switching with Δ̂ = 0 (DESIGN §8):
    /// u_s = −γ proj_unit-ball(s/(γh)): −s/h inside the ball ‖s‖ ≤ γh, the
    /// paper's switch outside.
    Implicit,
    /// \[R\] implicit switching with the one-step estimate of the sliding drift,
    /// s̃ = s + h Δ̂, Δ̂_k = (s_k − s_k−1)/h − u_s,k−1 (R̂ = I). Used as given:
    /// the loop of s is stable only for ‖R‖ < 4/3 (see [`drift_periods`]).
    ImplicitOneStep,
    /// \[R\] implicit switching with the one-step estimate averaged over at
    /// least N periods (first-order filter, β = 1/N_eff):
    /// Δ̂_k = Δ̂_k−1 + (raw_k − Δ̂_k−1)/N_eff, N_eff = [`drift_periods`]`(N, ρ)`,
    /// so measurement noise in s is not passed on undiminished and the loop of
    /// s stays stable for every R the bound ρ allows.
    ImplicitAveraged(f64),
}

/// The averaging length N_eff (periods) of `implicit_averaged` with at least
/// `n` periods under the bound ρ (eq. 10).
///
/// Inside the ball the averaged estimate is an integral of s,
/// h Δ̂_k = h Δ̂_k−1 + s_k/N, and with ṡ = Δ + R u_s (a scalar r for one
/// direction of R, r ∈ [1 − ρ, 1 + ρ]) the loop of s in discrete time is
///
/// ```text
///   z² − (2 − r (1 + 1/N)) z + (1 − r) = 0,
/// ```
///
/// stable (Jury) iff r < 4/(2 + 1/N), i.e. N > r/(4 − 2r). For every r ≤ 1 + ρ
/// that needs N > (1 + ρ)/(2(1 − ρ)); N_eff is `n` or twice that limit,
/// whichever is longer (N = 1, the raw estimate, is stable only for r < 4/3).
pub fn drift_periods(n: f64, rho: f64) -> f64 {
    n.max((1.0 + rho) / (1.0 - rho))
}

/// Where the law's error, reference and kinematics are evaluated (DESIGN §8, "Timing of q̈").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Timing {
    /// At the sample t_k: q_k, q̇_k, p_d(t_k), with q̈ the finite difference
    /// (q̇_k − q̇_k−1)/h, which is q̈ at t_k − h/2 (the paper's law sampled).
    Sample,
    /// \[R\] everything at t_k − h/2: q, q̇ and the reference averaged over the
    /// last period, q̈ = the finite difference (exactly the period's mean).
    MidPeriod,
    /// \[R\] as `mid_period`, but q̇ at t_k − h/2 taken as (q_k − q_k−1)/h, the
    /// mean rate of the measured q over the period: consistent with q for any
    /// plant integrator, at the price of differentiating q (encoder steps and
    /// q noise pass into ė as Δq/h).
    MidPeriodPositionDifference,
}

/// What torque is held over [t_k, t_k + h) from the integrated torque rate (eq. 8).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TorqueHold {
    /// The mean of the ramp v_k + (t − t_k) v̇_k over the period: v_k + h v̇_k/2.
    RampMean,
    /// \[R\] The ramp's end v_k+1 = v_k + h v̇_k: with v accumulated by the left
    /// Riemann sum, v_k+1 is v at the period's midpoint to O(h²), and one
    /// period's v̇_k shows in the next q̈ measurement at once (no extra delay).
    RampEnd,
}

/// Everything that configures the law; the bounds come separately.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FiniteTimeConfig {
    /// The chain gains k1, k2, k3 and the exponent α (DESIGN §4).
    pub gains: FiniteTimeGains,
    /// η > 0 of γ (m/s³): the rate at which ‖s‖ is driven to 0.
    pub eta: f64,
    /// Controller period h (s).
    pub period: f64,
    /// F̂ of eq. (8): model-based or model-free (DESIGN §2).
    pub f_hat: FHat,
    /// M̂ of eqs. (8), (10): the paper's μ I or the damped task inertia (DESIGN §2).
    pub m_hat: MHat,
    /// \[R\] subtract the known kinematic jerk 2 J̇ q̈ + J̈ q̇ inside u and drop its share of W.
    pub compensate_kinematics: bool,
    /// How u_s is discretized at the period (DESIGN §8).
    pub switching: Switching,
    /// Where e, the reference and the kinematics are evaluated (DESIGN §8).
    pub timing: Timing,
    /// Which torque of the integrated ramp is held over the period (DESIGN §8).
    pub torque_hold: TorqueHold,
}

impl FiniteTimeConfig {
    /// The constant boundary layer δ (m/s²), if the switching has one.
    pub fn boundary_layer(&self) -> Option<f64> {
        match self.switching {
            Switching::BoundaryLayer(d) => Some(d),
            _ => None,
        }
    }
}

/// A bound α1(t) ≥ ‖Ḋ‖ on the rate of the disturbance (DESIGN §1); the
/// controller receives only this bound, never the disturbance.
pub type RateBound = Box<dyn Fn(f64, &Measurement) -> f64 + Send>;

/// The finite-time controller with its state (v, ∫w, ë(0), the last period's
/// measurement, reference and switching term) and its workspace.
pub struct FiniteTimeController {
    model: Model,
    config: FiniteTimeConfig,
    bounds: BoundEstimate,
    alpha1: RateBound,
    /// v (N·m | N), the integrated torque.
    v: DVector<f64>,
    /// ∫₀ᵗ w dτ (m/s²).
    w_integral: DVector<f64>,
    /// ë(0) (m/s²), once the first update has run (`started`).
    edd0: DVector<f64>,
    started: bool,
    /// The previous sample's measurement and reference (mid-period timing),
    /// once there is one (`has_last`).
    last: (Measurement, TaskReference),
    has_last: bool,
    /// s and u_s of the previous period (one-step estimate of Δ), once
    /// there is one (`has_last_switch`).
    last_switch: (DVector<f64>, DVector<f64>),
    has_last_switch: bool,
    /// Δ̂ of the averaged one-step estimate (m/s³), once there is one (`has_drift`).
    drift: DVector<f64>,
    has_drift: bool,
    /// Why no torque could be computed, once that happened.
    fault: Option<String>,
    /// Back-calculation tracking time T_t (s), if anti-windup is on.
    anti_windup: Option<f64>,
    /// Every intermediate of one update, overwritten each period.
    ws: LawData,
}

/// The law's workspace (Pinocchio's `Data`): every intermediate of one
/// update, sized once by [`FiniteTimeController::new`] and overwritten each
/// period, so that an update allocates nothing in steady state.
struct LawData {
    /// The measurement and reference at the instant the law is evaluated
    /// (the sample, or the last period's midpoint).
    m: Measurement,
    r: TaskReference,
    /// p, ṗ, p̈, the known jerk and J at that instant.
    kin: KinematicsData,
    err: TaskError,
    /// F̂ (N·m/s | N/s) and the dual-number RNEA behind it.
    f_model: FModelData,
    f_hat: DVector<f64>,
    /// w, s, the applied feed p⃛_d + w − K, u_s and u (m/s³ except s, m/s²).
    w: DVector<f64>,
    s: DVector<f64>,
    feed: DVector<f64>,
    u_s: DVector<f64>,
    u: DVector<f64>,
    /// s̃ = s + h Δ̂ of the implicit switching (m/s²).
    predicted: DVector<f64>,
    /// M̂ and its intermediates.
    inertia: TaskInertiaData,
    /// M̂ u (m-vector), then v̇ = Jᵀ M̂ u + F̂ (n).
    m_hat_u: DVector<f64>,
    v_dot: DVector<f64>,
}

/// M̂ of eqs. (8), (10) at q, held as what applies it to a vector: μ, or
/// the Cholesky factor of M̂⁻¹ = J M⁻¹ Jᵀ + ε_d I. The law needs only M̂ u,
/// one solve, never M̂ itself.
struct TaskInertiaData {
    /// RNEA/CRBA workspace: M(q), and ID at the first update.
    dynamics: DynamicsData<f64>,
    /// L⁻¹ Jᵀ (n × m), with M = L Lᵀ.
    l_inv_jt: DMatrix<f64>,
    /// M̂⁻¹ = (L⁻¹ Jᵀ)ᵀ (L⁻¹ Jᵀ) + ε_d I (m × m), factorised in place
    /// (Cholesky) once [`TaskInertiaData::factorise`] succeeded.
    task: Option<Cholesky<f64, Dyn>>,
}

impl TaskInertiaData {
    fn new(n: usize, m: usize) -> Self {
        TaskInertiaData {
            dynamics: DynamicsData::new(n),
            l_inv_jt: DMatrix::zeros(n, m),
            task: Some(Cholesky::new_unchecked(DMatrix::identity(m, m))),
        }
    }

    /// Prepare M̂ at q, or say why it does not exist: the damped task
    /// inertia (J M⁻¹ Jᵀ + ε_d I)⁻¹ needs M(q) and J M⁻¹ Jᵀ + ε_d I positive
    /// definite, which fails at a singular J with ε_d = 0, or at a measured q
    /// where the model's M is not finite (a diverging or absurdly noisy
    /// measurement). Both matrices are factorised in place (Cholesky), and
    /// J M⁻¹ Jᵀ is formed as XᵀX with X = L⁻¹ Jᵀ (one triangular solve, and
    /// symmetric by construction). `poses` are the body poses at q (those
    /// the Jacobian `j` was built on). Nothing to do for M̂ = μ I.
    fn factorise(
        &mut self,
        model: &Model,
        m_hat: MHat,
        q: &[f64],
        poses: &BodyPoses<f64>,
        j: &DMatrix<f64>,
    ) -> Result<(), String> {
        let MHat::DampedTaskInertia { eps_d } = m_hat else {
            return Ok(());
        };
        let (n, m) = (j.ncols(), j.nrows());
        self.dynamics.poses.rot.copy_from_slice(&poses.rot);
        self.dynamics.poses.pos.copy_from_slice(&poses.pos);
        model.crba_at_poses_into(&mut self.dynamics);
        let mass = std::mem::replace(&mut self.dynamics.mass, DMatrix::zeros(0, 0));
        let Some(chol) = mass.cholesky() else {
            self.dynamics.mass = DMatrix::zeros(n, n);
            return Err(format!(
                "the model's mass matrix is not positive definite at q = {q:?}"
            ));
        };
        j.transpose_to(&mut self.l_inv_jt);
        chol.l_dirty()
            .solve_lower_triangular_unchecked_mut(&mut self.l_inv_jt);
        self.dynamics.mass = chol.unpack_dirty();
        let mut task = match self.task.take() {
            Some(chol) => chol.unpack_dirty(),
            None => DMatrix::zeros(m, m),
        };
        self.l_inv_jt.tr_mul_to(&self.l_inv_jt, &mut task);
        for i in 0..m {
            task[(i, i)] += eps_d;
        }
        self.task = task.cholesky();
        if self.task.is_none() {
            return Err(format!(
                "J M⁻¹ Jᵀ + ε_d I is singular at q = {q:?} (ε_d = {eps_d}): the damped task inertia needs ε_d > 0 where J can be singular"
            ));
        }
        Ok(())
    }

    /// x ← M̂ x, at the q of the last successful [`TaskInertiaData::factorise`].
    fn apply(&self, m_hat: MHat, mu: f64, x: &mut DVector<f64>) {
        match (m_hat, &self.task) {
            (MHat::DampedTaskInertia { .. }, Some(chol)) => chol.solve_mut(x),
            (MHat::DampedTaskInertia { .. }, None) => {
                unreachable!("applied only after a successful factorise")
            }
            (MHat::ScaledIdentity, _) => *x *= mu,
        }
    }
}

/// The task-space error (e, ė, ë) (m, m/s, m/s²).
#[derive(Debug, Clone, PartialEq)]
pub struct TaskError {
    /// Task position error e = f(q) − p_d (m), eq. (2).
    pub e: DVector<f64>,
    /// Task velocity error ė = J q̇ − ṗ_d (m/s).
    pub ed: DVector<f64>,
    /// Task acceleration error ë = J q̈ + J̇ q̇ − p̈_d (m/s²).
    pub edd: DVector<f64>,
}

impl TaskError {
    /// Zeros, for a task of dimension `m`.
    pub fn zeros(m: usize) -> TaskError {
        TaskError {
            e: DVector::zeros(m),
            ed: DVector::zeros(m),
            edd: DVector::zeros(m),
        }
    }

    /// From the measurement and the reference through the model's
    /// kinematics (eq. 2), with p, ṗ, p̈ and the known jerk left in `kin`;
    /// allocation-free.
    pub fn measure_into(
        &mut self,
        model: &Model,
        kin: &mut KinematicsData,
        m: &Measurement,
        r: &TaskReference,
    ) {
        let (q, qd, qdd) = (m.q.as_slice(), m.qd.as_slice(), m.qdd.as_slice());
        model.task_motion_into(kin, q, qd, qdd);
        self.set_from(&kin.motion, r);
    }

    /// From the tool point's motion `x` (p, ṗ, p̈) and the reference (eq. 2).
    pub fn set_from(&mut self, x: &TaskMotion, r: &TaskReference) {
        elementwise(&mut self.e, &x.p, &r.p, |a, b| a - b);
        elementwise(&mut self.ed, &x.v, &r.v, |a, b| a - b);
        elementwise(&mut self.edd, &x.a, &r.a, |a, b| a - b);
    }

    /// [`TaskError::measure_into`] into new vectors: (error, p, J).
    pub fn measure(
        model: &Model,
        m: &Measurement,
        r: &TaskReference,
    ) -> (TaskError, DVector<f64>, DMatrix<f64>) {
        let mut kin = KinematicsData::new(model);
        let mut err = TaskError::zeros(model.task_dim());
        err.measure_into(model, &mut kin, m, r);
        model.task_jacobian_into(&mut kin, m.q.as_slice());
        (err, kin.motion.p, kin.jacobian)
    }
}

/// out_i = f(a_i, b_i): the law's elementwise vector arithmetic, over
/// slices (one length check, not one per index).
fn elementwise(out: &mut DVector<f64>, a: &DVector<f64>, b: &DVector<f64>, f: impl Fn(f64, f64) -> f64) {
    for ((o, &x), &y) in out.as_mut_slice().iter_mut().zip(a.as_slice()).zip(b.as_slice()) {
        *o = f(x, y);
    }
}

/// out_i = f(out_i, a_i), as [`elementwise`].
fn in_place(out: &mut DVector<f64>, a: &DVector<f64>, f: impl Fn(f64, f64) -> f64) {
    for (o, &x) in out.as_mut_slice().iter_mut().zip(a.as_slice()) {
        *o = f(*o, x);
    }
}

/// Into `mid`: the mean of two measurements' q and q̇ with `now`'s q̈ (the
/// finite difference over the period is already its mean), and the mean of
/// two references: both at the period's midpoint t_k − h/2 to O(h²) (DESIGN §8).
fn midpoint_into(
    now: &Measurement,
    r_now: &TaskReference,
    before: &Measurement,
    r_before: &TaskReference,
    mid: (&mut Measurement, &mut TaskReference),
) {
    let mean = |out: &mut DVector<f64>, a: &DVector<f64>, b: &DVector<f64>| {
        elementwise(out, a, b, |x, y| (x + y) * 0.5);
    };
    let (m, r) = mid;
    mean(&mut m.q, &now.q, &before.q);
    mean(&mut m.qd, &now.qd, &before.qd);
    m.qdd.copy_from(&now.qdd);
    mean(&mut r.p, &r_now.p, &r_before.p);
    mean(&mut r.v, &r_now.v, &r_before.v);
    mean(&mut r.a, &r_now.a, &r_before.a);
    mean(&mut r.j, &r_now.j, &r_before.j);
}

impl FiniteTimeController {
    /// The law on the controller's `model` with `config`, the DESIGN §3
    /// `bounds` and the disturbance rate bound `alpha1` (the only thing it
    /// knows of D); its state (v, ∫w, ë(0)) is set at the first update.
    pub fn new(model: Model, config: FiniteTimeConfig, bounds: BoundEstimate, alpha1: RateBound) -> Self {
        let n = model.dof();
        let m = model.task_dim();
        let measurement = || Measurement {
            q: DVector::zeros(n),
            qd: DVector::zeros(n),
            qdd: DVector::zeros(n),
        };
        let reference = || TaskReference::at_rest(DVector::zeros(m));
        let ws = LawData {
            m: measurement(),
            r: reference(),
            kin: KinematicsData::new(&model),
            err: TaskError::zeros(m),
            f_model: FModelData::new(n),
            f_hat: DVector::zeros(n),
            w: DVector::zeros(m),
            s: DVector::zeros(m),
            feed: DVector::zeros(m),
            u_s: DVector::zeros(m),
            u: DVector::zeros(m),
            predicted: DVector::zeros(m),
            inertia: TaskInertiaData::new(n, m),
            m_hat_u: DVector::zeros(m),
            v_dot: DVector::zeros(n),
        };
        FiniteTimeController {
            model,
            config,
            bounds,
            alpha1,
            v: DVector::zeros(n),
            w_integral: DVector::zeros(m),
            edd0: DVector::zeros(m),
            started: false,
            last: (measurement(), reference()),
            has_last: false,
            last_switch: (DVector::zeros(m), DVector::zeros(m)),
            has_last_switch: false,
            drift: DVector::zeros(m),
            has_drift: false,
            fault: None,
            anti_windup: None,
            ws,
        }
    }

    /// Turn on back-calculation anti-windup on v with tracking time `tracking_time` (s, > 0).
    pub fn set_anti_windup(&mut self, tracking_time: f64) {
        assert!(tracking_time > 0.0, "validated by the scenario");
        self.anti_windup = Some(tracking_time);
    }

    /// The bounds the law uses (ρ, Λmax, c3…c6; DESIGN §3).
    pub fn bounds(&self) -> &BoundEstimate {
        &self.bounds
    }

    /// The law's configuration.
    pub fn config(&self) -> &FiniteTimeConfig {
        &self.config
    }

    /// w(e, ė, ë) of DESIGN §4.
    pub fn nominal(&self, err: &TaskError) -> DVector<f64> {
        let mut w = DVector::zeros(err.e.len());
        nominal_into(&self.config.gains, err, &mut w);
        w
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

    /// M̂ at q (m × m), or why it does not exist (see `TaskInertiaData::factorise`).
    pub fn m_hat(&self, q: &[f64], j: &DMatrix<f64>) -> Result<DMatrix<f64>, String> {
        let m = self.model.task_dim();
        let mut data = TaskInertiaData::new(self.model.dof(), m);
        let poses = crate::model::kinematics::body_poses(&self.model.chain, q);
        data.factorise(&self.model, self.config.m_hat, q, &poses, j)?;
        let mut m_hat = DMatrix::identity(m, m);
        for mut column in m_hat.column_iter_mut() {
            let mut x = DVector::from(column.clone_owned());
            data.apply(self.config.m_hat, self.bounds.mu, &mut x);
            column.copy_from(&x);
        }
        Ok(m_hat)
    }

    /// The switching term u_s (m/s³) for the sliding variable s at gain γ
    /// (DESIGN §8), into `self.ws.u_s`; updates the drift estimate Δ̂.
    fn switching_term(&mut self, gamma: f64) {
        let h = self.config.period;
        let LawData {
            s, u_s, predicted, ..
        } = &mut self.ws;
        let s_norm = s.norm();
        let scaled = |u_s: &mut DVector<f64>, x: &DVector<f64>, k: f64| {
            for i in 0..x.len() {
                u_s[i] = -x[i] * k;
            }
        };
        match self.config.switching {
            Switching::Unit if s_norm > 0.0 => scaled(u_s, s, gamma / s_norm),
            Switching::Unit => u_s.fill(0.0),
            Switching::BoundaryLayer(delta) => scaled(u_s, s, gamma / (s_norm + delta)),
            Switching::GammaHLayer => scaled(u_s, s, gamma / (s_norm + gamma * h)),
            Switching::Implicit | Switching::ImplicitOneStep | Switching::ImplicitAveraged(_) => {
                // Δ̂: 0, the last period's drift (raw = (s − s_prev)/h − u_s,prev),
                // or its running average.
                let (s_prev, us_prev) = &self.last_switch;
                let raw = |i: usize| (s[i] - s_prev[i]) / h - us_prev[i];
                let estimated = match (self.config.switching, self.has_last_switch) {
                    (Switching::ImplicitOneStep, true) => {
                        for i in 0..s.len() {
                            self.drift[i] = raw(i);
                        }
                        true
                    }
                    (Switching::ImplicitAveraged(n), true) => {
                        let periods = drift_periods(n, self.bounds.rho);
                        for i in 0..s.len() {
                            self.drift[i] = if self.has_drift {
                                self.drift[i] + (raw(i) - self.drift[i]) / periods
                            } else {
                                raw(i) / periods
                            };
                        }
                        true
                    }
                    _ => false,
                };
                self.has_drift = estimated;
                // s̃ = s + h Δ̂; u_s = −γ proj_unit-ball(s̃/(γh)).
                for i in 0..s.len() {
                    predicted[i] = if estimated { s[i] + self.drift[i] * h } else { s[i] };
                }
                let norm = predicted.norm();
                if norm <= gamma * h {
                    for i in 0..s.len() {
                        u_s[i] = -predicted[i] / h;
                    }
                } else {
                    scaled(u_s, predicted, gamma / norm);
                }
            }
        }
    }
}

/// w(e, ė, ë) = −k1 sig(e)^a1 − k2 sig(ė)^a2 − k3 sig(ë)^a3 of DESIGN §4, into `w`.
fn nominal_into(g: &FiniteTimeGains, err: &TaskError, w: &mut DVector<f64>) {
    let (a1, a2, a3) = g.exponents();
    for i in 0..w.len() {
        w[i] = -(sig_scalar(err.e[i], a1) * g.k1
            + sig_scalar(err.ed[i], a2) * g.k2
            + sig_scalar(err.edd[i], a3) * g.k3);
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

    fn update_into(&mut self, t: f64, now: &Measurement, r_now: &TaskReference, out: &mut ControlOutput) {
        let h = self.config.period;
        // The instant the law is evaluated at (DESIGN §8): the sample, or the
        // last period's midpoint, where the finite-difference q̈ belongs.
        {
            let LawData { m, r, .. } = &mut self.ws;
            let (m0, r0) = &self.last;
            match (self.config.timing, self.has_last) {
                (Timing::MidPeriod, true) => midpoint_into(now, r_now, m0, r0, (m, r)),
                (Timing::MidPeriodPositionDifference, true) => {
                    midpoint_into(now, r_now, m0, r0, (m, r));
                    for i in 0..m.qd.len() {
                        m.qd[i] = (now.q[i] - m0.q[i]) / h;
                    }
                }
                _ => {
                    m.copy_from(now);
                    r.copy_from(r_now);
                }
            }
        }
        if self.config.timing != Timing::Sample {
            let (m0, r0) = &mut self.last;
            m0.copy_from(now);
            r0.copy_from(r_now);
            self.has_last = true;
        }
        let ws = &mut self.ws;
        let (q, qd, qdd) = (ws.m.q.as_slice(), ws.m.qd.as_slice(), ws.m.qdd.as_slice());
        // F̂, the tool point's motion (p, ṗ, p̈ and the known jerk) and J at
        // q. With F̂ model-based, the dual RNEA behind F_model gives all
        // three: the motion from its forward pass, and the body poses at q as
        // its real parts, on which J is built; no kinematics pass of its own.
        match self.config.f_hat {
            FHat::ModelBased => {
                self.model.f_model_into(&mut ws.f_model, q, qd, qdd);
                ws.f_hat.copy_from(&ws.f_model.f);
                ws.f_model.task_motion_into(&self.model, &mut ws.kin.motion);
                ws.f_model.poses_into(&mut ws.kin.poses);
                self.model.task_jacobian_at_poses_into(&mut ws.kin);
            }
            FHat::ModelFree => {
                ws.f_hat.fill(0.0);
                self.model.task_motion_into(&mut ws.kin, q, qd, qdd);
                self.model.task_jacobian_into(&mut ws.kin, q);
            }
        }
        ws.err.set_from(&ws.kin.motion, &ws.r);
        if !self.started {
            // t = 0: s(0) = 0 by construction; v(0) = the model's torque for the
            // measured motion, so the torque starts where the model says it must.
            self.edd0.copy_from(&ws.err.edd);
            self.model.rnea_into(&mut ws.inertia.dynamics, q, qd, qdd);
            self.v.copy_from(&ws.inertia.dynamics.tau);
            self.started = true;
        }
        nominal_into(&self.config.gains, &ws.err, &mut ws.w);
        // s = ë − ë(0) − ∫ w (left Riemann sum of the previous periods).
        elementwise(&mut ws.s, &ws.err.edd, &self.edd0, |a, b| a - b);
        in_place(&mut ws.s, &self.w_integral, |s, w| s - w);
        // The applied feed p⃛_d + w − K, K = 2 J̇ q̈ + J̈ q̇ when compensated
        // (DESIGN §4): γ must cover (R − I) times what is applied.
        elementwise(&mut ws.feed, &ws.r.j, &ws.w, |a, b| a + b);
        if self.config.compensate_kinematics {
            in_place(&mut ws.feed, &ws.kin.motion.known_jerk, |f, k| f - k);
        }
        let alpha1 = (self.alpha1)(t, &self.ws.m);
        let big_w = self.q_bound(&self.ws.m, &self.ws.f_hat, alpha1);
        let rho = self.bounds.rho;
        let gamma = (rho * self.ws.feed.norm() + big_w + self.config.eta) / (1.0 - rho);
        if !gamma.is_finite() {
            // The torque follows γ: say why it overflowed (the loop reports
            // this fault with the non-finite torque it causes).
            self.fault.get_or_insert_with(|| {
                format!(
                    "the switching gain γ = {gamma:e} is not finite at t = {t} s: W = {big_w:e} (eq. 9, with the disturbances' stated rate bound α1 = {alpha1:e}) and ‖p⃛_d + w‖ = {:e}; a stated disturbance bound, a measured state or a path this large overflows double precision",
                    self.ws.feed.norm()
                )
            });
        }
        self.switching_term(gamma);
        let ws = &mut self.ws;
        elementwise(&mut ws.u, &ws.feed, &ws.u_s, |a, b| a + b);
        self.last_switch.0.copy_from(&ws.s);
        self.last_switch.1.copy_from(&ws.u_s);
        self.has_last_switch = true;
        out.s.copy_from(&ws.s);
        out.gamma = gamma;
        out.e.copy_from(&ws.err.e);
        out.p.copy_from(&ws.kin.motion.p);
        let j = &ws.kin.jacobian;
        if let Err(why) = ws.inertia.factorise(
            &self.model,
            self.config.m_hat,
            ws.m.q.as_slice(),
            &ws.kin.poses,
            j,
        ) {
            // No torque exists: report NaN and the fault; the loop stops
            // with a failed status and writes its outputs.
            self.fault.get_or_insert(why);
            out.tau.fill(f64::NAN);
            return;
        }
        // Eq. (8): v̇ = Jᵀ M̂ u + F̂, v integrated by the left Riemann sum; the
        // torque held over the period is the ramp's mean or its end.
        ws.m_hat_u.copy_from(&ws.u);
        ws.inertia
            .apply(self.config.m_hat, self.bounds.mu, &mut ws.m_hat_u);
        ws.v_dot.copy_from(&ws.f_hat);
        ws.v_dot.gemv_tr(1.0, j, &ws.m_hat_u, 1.0);
        let held = match self.config.torque_hold {
            TorqueHold::RampMean => 0.5 * h,
            TorqueHold::RampEnd => h,
        };
        elementwise(&mut out.tau, &self.v, &ws.v_dot, |v, v_dot| v + v_dot * held);
        in_place(&mut self.v, &ws.v_dot, |v, v_dot| v + v_dot * h);
        in_place(&mut self.w_integral, &ws.w, |wi, w| wi + w * h);
    }

    fn holds_sliding_band(&self) -> bool {
        true
    }

    fn fault(&self) -> Option<String> {
        self.fault.clone()
    }

    /// Back-calculation anti-windup (when set, [`FiniteTimeController::set_anti_windup`]):
    /// v ← v + min(h/T_t, 1) (τ_applied − τ_cmd). Under saturation the law's
    /// integral v otherwise keeps integrating a torque the drive cannot give
    /// and has to unwind it afterwards.
    fn applied_torque(&mut self, commanded: &DVector<f64>, applied: &DVector<f64>) {
        if let Some(tt) = self.anti_windup {
            let gain = (self.config.period / tt).min(1.0);
            for i in 0..self.v.len() {
                self.v[i] += (applied[i] - commanded[i]) * gain;
            }
        }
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
            (
                "F̂".into(),
                // As the scenario writes it (controller.f_hat).
                match c.f_hat {
                    FHat::ModelBased => "model_based: F_model(q, q̇, q̈)".into(),
                    FHat::ModelFree => "model_free: 0".into(),
                },
            ),
            (
                "M̂".into(),
                match c.m_hat {
                    MHat::ScaledIdentity => format!("μ I, μ = {:.6}", b.mu),
                    MHat::DampedTaskInertia { eps_d } => {
                        format!("(J M⁻¹ Jᵀ + ε_d I)⁻¹, ε_d = {eps_d} [R option]")
                    }
                },
            ),
            (
                "compensate known kinematic terms".into(),
                format!("{}", c.compensate_kinematics),
            ),
            (
                "switching term".into(),
                match c.switching {
                    Switching::Unit => "−γ s/‖s‖ (explicit)".into(),
                    Switching::BoundaryLayer(d) => format!("−γ s/(‖s‖ + δ), δ = {d} [R option]"),
                    Switching::GammaHLayer => "−γ s/(‖s‖ + γh) [R option]".into(),
                    Switching::Implicit => "implicit: −γ proj(s/(γh)), Δ̂ = 0 [R option]".into(),
                    Switching::ImplicitOneStep => "implicit: −γ proj(s̃/(γh)), one-step Δ̂ [R option]".into(),
                    Switching::ImplicitAveraged(n) => {
                        format!(
                            "implicit: −γ proj(s̃/(γh)), one-step Δ̂ averaged over {:.2} periods (at least {n}) [R option]",
                            drift_periods(n, b.rho)
                        )
                    }
                },
            ),
            (
                "timing".into(),
                match c.timing {
                    Timing::Sample => "at the sample t_k".into(),
                    Timing::MidPeriod => "at t_k − h/2 (q, q̇, p_d averaged) [R option]".into(),
                    Timing::MidPeriodPositionDifference => {
                        "at t_k − h/2, q̇ = (q_k − q_k−1)/h [R option]".into()
                    }
                },
            ),
            (
                "torque held".into(),
                match c.torque_hold {
                    TorqueHold::RampMean => "ramp mean v_k + h v̇_k/2".into(),
                    TorqueHold::RampEnd => "ramp end v_k + h v̇_k [R option]".into(),
                },
            ),
            (
                // Set from the scenario's [plant.actuator] (it is the drive
                // that reports the applied torque), but an option of the law:
                // recorded with the others, so a run's outputs say whether v
                // was moved onto the applied torque.
                ANTI_WINDUP_OPTION.into(),
                self.anti_windup
                    .map_or_else(|| "off".into(), |tt| format!("{tt}")),
            ),
            (
                "λ, Λ of J M⁻¹ Jᵀ".into(),
                format!("{:.6}, {:.6}", b.lambda, b.lambda_cap),
            ),
            ("ρ".into(), super::bounds::rho_text(b.rho)),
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
