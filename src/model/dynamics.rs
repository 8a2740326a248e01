//! Rigid-body dynamics of the chain, eq. (1): M(q) q̈ + H(q, q̇) + G(q) = τ.
//!
//! * [`Model::inverse_dynamics`] — recursive Newton–Euler (RNEA), world frame, O(n).
//! * [`Model::mass_matrix`] — composite-rigid-body algorithm (CRBA), world frame.
//!   The two are independent algorithms; the tests cross-check them.
//! * Derivatives by forward-mode duals over those algorithms: F_model (DESIGN §2),
//!   ∂M/∂q, the Christoffel symbols and the paper's B, C (DESIGN §1).
//!
//! All generic over [`Real`]. The `_into` forms write into a preallocated
//! [`DynamicsData`] (Pinocchio's Model/Data split: the [`Model`] is immutable,
//! the workspace holds every intermediate) and allocate nothing; the plain
//! forms allocate one and return its result, with the same arithmetic.

use super::Model;
use super::chain::JointKind;
use super::kinematics::{
    BodyPoses, TaskMotion, body_poses, body_poses_into, const_times, lift3, lift33, times_const,
};
use super::scalar::{Dual, Real};
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

/// The workspace of RNEA and CRBA for one chain of n joints (Pinocchio's
/// `Data`): sized once by [`DynamicsData::new`], overwritten by every call.
/// Vectors indexed by [`BodyId`](super::BodyId) have n + 1 entries (0 = base).
#[derive(Debug, Clone)]
pub struct DynamicsData<T: Real> {
    /// Body poses at the last q (world frame), n + 1.
    pub poses: BodyPoses<T>,
    /// Angular velocity ω_k of body k (rad/s, world), n + 1.
    omega: Vec<Vector3<T>>,
    /// Angular acceleration ω̇_k (rad/s², world), n + 1.
    omega_dot: Vec<Vector3<T>>,
    /// Linear acceleration of body k's origin, gravity included as a_0 = −g (m/s², world), n + 1.
    accel: Vec<Vector3<T>>,
    /// m_k a_{c,k}: the force on body k alone (N, world), n + 1.
    force: Vec<Vector3<T>>,
    /// I_k ω̇_k + ω_k × I_k ω_k: body k's moment about its centre of mass (N·m, world), n + 1.
    moment_com: Vec<Vector3<T>>,
    /// c_k − o_k: body k's centre of mass from its origin (m, world), n + 1.
    com_arm: Vec<Vector3<T>>,
    /// z_k: joint k's axis (world), n + 1 (entry 0 unused): the forward
    /// pass's, for the backward pass.
    axis: Vec<Vector3<T>>,
    /// S_k = (ω, v) of joint k's unit motion about the world origin (CRBA), n + 1 (entry 0 unused).
    motion: Vec<(Vector3<T>, Vector3<T>)>,
    /// n zeros: the q̈ (or q̇) of [`Model::bias_into`].
    zeros: Vec<T>,
    /// Output of [`Model::rnea_into`] / [`Model::bias_into`]: τ (N·m | N), n.
    pub tau: DVector<T>,
    /// Output of [`Model::crba_into`]: M(q) (n × n).
    pub mass: DMatrix<T>,
}

impl<T: Real> DynamicsData<T> {
    /// A workspace for a chain of `n` joints.
    pub fn new(n: usize) -> Self {
        let v = vec![Vector3::<T>::zeros(); n + 1];
        DynamicsData {
            poses: BodyPoses {
                rot: vec![Matrix3::identity(); n + 1],
                pos: v.clone(),
            },
            omega: v.clone(),
            omega_dot: v.clone(),
            accel: v.clone(),
            force: v.clone(),
            moment_com: v.clone(),
            com_arm: v.clone(),
            axis: v.clone(),
            motion: vec![(Vector3::zeros(), Vector3::zeros()); n + 1],
            zeros: vec![T::zero(); n],
            tau: DVector::zeros(n),
            mass: DMatrix::zeros(n, n),
        }
    }
}

/// The workspace of [`Model::f_model_into`]: the dual-number RNEA and its
/// seeded inputs (n each), and the result F_model (n).
#[derive(Debug, Clone)]
pub struct FModelData {
    rnea: DynamicsData<Dual<f64>>,
    q: Vec<Dual<f64>>,
    qd: Vec<Dual<f64>>,
    qdd: Vec<Dual<f64>>,
    /// Output: F_model(q, q̇, q̈) (N·m/s | N/s), n.
    pub f: DVector<f64>,
}

impl FModelData {
    /// Into `out`: the body poses at the q of the last [`Model::f_model_into`],
    /// as the real parts of its dual poses. A dual's real part is computed
    /// by the very f64 operations the f64 algorithm performs (ε never feeds
    /// back into it), so these are, to the bit, the poses
    /// [`body_poses_into`] gives at that q, without computing them again.
    pub fn poses_into(&self, out: &mut BodyPoses<f64>) {
        let dual = &self.rnea.poses;
        for (r, d) in out.rot.iter_mut().zip(&dual.rot) {
            *r = d.map(|x| x.re);
        }
        for (p, d) in out.pos.iter_mut().zip(&dual.pos) {
            *p = d.map(|x| x.re);
        }
    }

    /// Into `motion`: the tool point's [`TaskMotion`] at the q, q̇, q̈ of the
    /// last [`Model::f_model_into`], from its dual forward pass rather than
    /// a kinematics pass of its own. Its seeds (q + ε q̇, q̇ + ε q̈, q̈ + ε 0)
    /// make every ε part the time derivative along the motion with q⃛ = 0,
    /// so the tool point p (a dual) has ṗ = J q̇ as its ε part, and its
    /// acceleration a_tool = a_b + ω̇_b × d + ω_b × (ω_b × d) (d = p − o_b;
    /// a_b carries gravity as a_0 = −g) has p̈ − g as its real part and the
    /// known jerk 2 J̇ q̈ + J̈ q̇ as its ε part. The same quantities as
    /// [`Model::task_motion_into`] (Taylor mode) to rounding; the tests hold
    /// the two together.
    pub fn task_motion_into(&self, model: &Model, motion: &mut TaskMotion) {
        let b = model.tool.body;
        let r = &self.rnea;
        let p = r.poses.point(b, &model.tool.offset);
        let d = p - r.poses.pos[b];
        let (w, wd) = (&r.omega[b], &r.omega_dot[b]);
        let a = r.accel[b] + wd.cross(&d) + w.cross(&w.cross(&d));
        let TaskMotion {
            p: pos,
            v,
            a: acc,
            known_jerk,
        } = motion;
        for (i, &axis) in model.task_axes.iter().enumerate() {
            pos[i] = p[axis].re;
            v[i] = p[axis].eps;
            acc[i] = a[axis].re + model.gravity[axis];
            known_jerk[i] = a[axis].eps;
        }
    }

    /// A workspace for a chain of `n` joints.
    pub fn new(n: usize) -> Self {
        let z = vec![Dual::cst(0.0); n];
        FModelData {
            rnea: DynamicsData::new(n),
            q: z.clone(),
            qd: z.clone(),
            qdd: z,
            f: DVector::zeros(n),
        }
    }
}

impl Model {
    /// τ = ID(q, q̇, q̈) = M q̈ + H + G (RNEA, world frame).
    ///
    /// Forward pass (body k, joint axis z_k at o_k):
    ///   ω_k = ω_{k−1} + z_k q̇_k,  ω̇_k = ω̇_{k−1} + ω_{k−1} × z_k q̇_k + z_k q̈_k   (revolute)
    ///   a_{o,k} = a_{o,k−1} + ω̇_{k−1} × r + ω_{k−1} × (ω_{k−1} × r) [+ 2 ω_{k−1} × z_k q̇_k + z_k q̈_k]
    ///   with r = o_k − o_{k−1}, the bracket for prismatic joints, and a_{o,0} = −g.
    /// Backward pass: F_k = m_k a_{c,k} + F_{k+1},
    ///   N_k = I_k ω̇_k + ω_k × I_k ω_k + (c_k − o_k) × m_k a_{c,k} + N_{k+1} + (o_{k+1} − o_k) × F_{k+1},
    ///   τ_k = z_k · N_k (revolute) or z_k · F_k (prismatic).
    pub fn inverse_dynamics<T: Real>(&self, q: &[T], qd: &[T], qdd: &[T]) -> DVector<T> {
        let mut data = DynamicsData::new(self.dof());
        self.rnea_into(&mut data, q, qd, qdd);
        data.tau
    }

    /// [`Model::inverse_dynamics`] into `data.tau`, allocation-free.
    pub fn rnea_into<T: Real>(&self, data: &mut DynamicsData<T>, q: &[T], qd: &[T], qdd: &[T]) {
        let chain = &self.chain;
        let n = chain.dof();
        chain.assert_joint_vector("q̇", qd.len());
        chain.assert_joint_vector("q̈", qdd.len());
        body_poses_into(chain, q, &mut data.poses);
        let DynamicsData {
            poses,
            omega: w,
            omega_dot: wd,
            accel: a,
            force: f,
            moment_com: nc,
            com_arm: c,
            axis,
            tau,
            ..
        } = data;
        w[0] = Vector3::zeros();
        wd[0] = Vector3::zeros();
        a[0] = -lift3::<T>(&self.gravity);
        for k in 1..=n {
            let link = &chain.links[k - 1];
            let z = poses.axis(chain, k);
            axis[k] = z;
            if k == 1 {
                // The fixed base: ω_0 = ω̇_0 = 0, so every term in ω_0, ω̇_0 vanishes.
                (w[1], wd[1], a[1]) = match link.joint.kind {
                    JointKind::Revolute => (z * qd[0], z * qdd[0], a[0]),
                    JointKind::Prismatic => (Vector3::zeros(), Vector3::zeros(), a[0] + z * qdd[0]),
                };
            } else {
                let r = poses.pos[k] - poses.pos[k - 1];
                a[k] = a[k - 1] + wd[k - 1].cross(&r) + w[k - 1].cross(&w[k - 1].cross(&r));
            }
            match link.joint.kind {
                _ if k == 1 => {}
                JointKind::Revolute => {
                    w[k] = w[k - 1] + z * qd[k - 1];
                    wd[k] = wd[k - 1] + w[k - 1].cross(&(z * qd[k - 1])) + z * qdd[k - 1];
                }
                JointKind::Prismatic => {
                    w[k] = w[k - 1];
                    wd[k] = wd[k - 1];
                    let two = T::cst(2.0);
                    a[k] += w[k - 1].cross(&(z * qd[k - 1])) * two + z * qdd[k - 1];
                }
            }
            let rc = times_const(&poses.rot[k], &link.inertia.com);
            c[k] = rc;
            let ac = a[k] + wd[k].cross(&rc) + w[k].cross(&w[k].cross(&rc));
            f[k] = ac.map(|x| x.scale(link.inertia.mass));
            // I_k ω̇ + ω × I_k ω with I_k = R I Rᵀ: formed in the body frame,
            // R (I ω̇_b + ω_b × I ω_b) with ω_b = Rᵀ ω, ω̇_b = Rᵀ ω̇ (the cross
            // product turns with the frame), rather than I_k as a matrix.
            let rot = &poses.rot[k];
            let inertia = &link.inertia.inertia;
            let (w_b, wd_b) = (rot.tr_mul(&w[k]), rot.tr_mul(&wd[k]));
            nc[k] = rot * (const_times(inertia, &wd_b) + w_b.cross(&const_times(inertia, &w_b)));
        }
        let mut force = Vector3::<T>::zeros(); // F_{k+1}
        let mut moment = Vector3::<T>::zeros(); // N_{k+1}, about o_{k+1}
        for k in (1..=n).rev() {
            let arm_next = if k < n {
                poses.pos[k + 1] - poses.pos[k]
            } else {
                Vector3::zeros()
            };
            moment = nc[k] + c[k].cross(&f[k]) + moment + arm_next.cross(&force);
            force = f[k] + force;
            let z = axis[k];
            tau[k - 1] = match chain.links[k - 1].joint.kind {
                JointKind::Revolute => z.dot(&moment),
                JointKind::Prismatic => z.dot(&force),
            };
        }
    }

    /// Joint-space inertia M(q) (n × n) by the composite-rigid-body algorithm.
    ///
    /// Spatial inertias about the world origin, (m, h = m c, Ī = I_c + m(|c|²1 − c cᵀ)),
    /// are summed from the tip inwards into composites I^c_k; then
    /// M_jk = S_jᵀ I^c_k S_k for j ≤ k, with S = (z, o × z) revolute, (0, z) prismatic,
    /// and a spatial inertia maps (ω, v) to (Ī ω + h × v, m v + ω × h).
    pub fn mass_matrix<T: Real>(&self, q: &[T]) -> DMatrix<T> {
        let mut data = DynamicsData::new(self.dof());
        self.crba_into(&mut data, q);
        data.mass
    }

    /// [`Model::mass_matrix`] into `data.mass`, allocation-free.
    pub fn crba_into<T: Real>(&self, data: &mut DynamicsData<T>, q: &[T]) {
        body_poses_into(&self.chain, q, &mut data.poses);
        self.crba_at_poses_into(data);
    }

    /// [`Model::crba_into`] at the body poses already in `data.poses` (the
    /// caller computed them for the same q, e.g. for the Jacobian).
    pub fn crba_at_poses_into<T: Real>(&self, data: &mut DynamicsData<T>) {
        let chain = &self.chain;
        let n = chain.dof();
        let DynamicsData {
            poses,
            mass: mm,
            motion,
            ..
        } = data;
        // S_k once per joint: the inner loop below reads every S_j, j ≤ k.
        for (k, s) in motion.iter_mut().enumerate().skip(1) {
            let z = poses.axis(chain, k);
            *s = match chain.links[k - 1].joint.kind {
                JointKind::Revolute => (z, poses.pos[k].cross(&z)),
                JointKind::Prismatic => (Vector3::zeros(), z),
            };
        }
        // Composite spatial inertia accumulated from the tip.
        let mut m_c = T::zero();
        let mut h_c = Vector3::<T>::zeros();
        let mut i_c = nalgebra::Matrix3::<T>::zeros();
        for k in (1..=n).rev() {
            let link = &chain.links[k - 1];
            let m = T::cst(link.inertia.mass);
            let c = poses.point(k, &link.inertia.com);
            let ic = poses.rot[k] * lift33::<T>(&link.inertia.inertia) * poses.rot[k].transpose();
            let cc = c.dot(&c);
            m_c += m;
            h_c += c * m;
            i_c += ic + (nalgebra::Matrix3::identity() * cc - c * c.transpose()) * m;
            // Spatial force of the composite when moving along S_k.
            let (wk, vk) = motion[k];
            let fw = i_c * wk + h_c.cross(&vk);
            let fv = vk * m_c + wk.cross(&h_c);
            for (j, (wj, vj)) in motion.iter().enumerate().take(k + 1).skip(1) {
                let val = wj.dot(&fw) + vj.dot(&fv);
                mm[(j - 1, k - 1)] = val;
                mm[(k - 1, j - 1)] = val;
            }
        }
    }

    /// Bias h(q, q̇) = H(q, q̇) + G(q) = ID(q, q̇, 0).
    pub fn bias<T: Real>(&self, q: &[T], qd: &[T]) -> DVector<T> {
        let zero = vec![T::zero(); q.len()];
        self.inverse_dynamics(q, qd, &zero)
    }

    /// [`Model::bias`] into `data.tau`, allocation-free.
    pub fn bias_into<T: Real>(&self, data: &mut DynamicsData<T>, q: &[T], qd: &[T]) {
        let zeros = std::mem::take(&mut data.zeros);
        self.rnea_into(data, q, qd, &zeros);
        data.zeros = zeros;
    }

    /// Gravity G(q) = ID(q, 0, 0).
    pub fn gravity_torque<T: Real>(&self, q: &[T]) -> DVector<T> {
        let zero = vec![T::zero(); q.len()];
        self.inverse_dynamics(q, &zero, &zero)
    }

    /// F_model(q, q̇, q̈) = ∂ID/∂q · q̇ + ∂ID/∂q̇ · q̈ with q̈ held fixed (DESIGN §2):
    /// the time derivative of the model's torque along the motion, exactly, as the
    /// dual part of ID(q + ε q̇, q̇ + ε q̈, q̈).
    pub fn f_model(&self, q: &[f64], qd: &[f64], qdd: &[f64]) -> DVector<f64> {
        let mut data = FModelData::new(self.dof());
        self.f_model_into(&mut data, q, qd, qdd);
        data.f
    }

    /// [`Model::f_model`] into `data.f`, allocation-free.
    pub fn f_model_into(&self, data: &mut FModelData, q: &[f64], qd: &[f64], qdd: &[f64]) {
        for (what, x) in [("q", q), ("q̇", qd), ("q̈", qdd)] {
            self.chain.assert_joint_vector(what, x.len());
        }
        for i in 0..q.len() {
            data.q[i] = Dual::var(q[i], qd[i]);
            data.qd[i] = Dual::var(qd[i], qdd[i]);
            data.qdd[i] = Dual::cst(qdd[i]);
        }
        let FModelData { rnea, q, qd, qdd, f } = data;
        self.rnea_into(rnea, q, qd, qdd);
        for (fi, d) in f.iter_mut().zip(rnea.tau.iter()) {
            *fi = d.eps;
        }
    }

    /// ∂M/∂q_k for k = 0…n−1 (each n × n), exact (duals over CRBA).
    pub fn mass_matrix_derivatives<T: Real>(&self, q: &[T]) -> Vec<DMatrix<T>> {
        let n = q.len();
        (0..n)
            .map(|k| {
                let qq: Vec<Dual<T>> = (0..n)
                    .map(|i| Dual::var(q[i], if i == k { T::one() } else { T::zero() }))
                    .collect();
                self.mass_matrix(&qq).map(|d| d.eps)
            })
            .collect()
    }

    /// Christoffel symbols of the first kind, `Γ[i][j][k]` =
    /// ½(∂M_ij/∂q_k + ∂M_ik/∂q_j − ∂M_jk/∂q_i), so that H_i = Σ_jk Γ_ijk q̇_j q̇_k (DESIGN §1).
    pub fn christoffel<T: Real>(&self, q: &[T]) -> Vec<Vec<Vec<T>>> {
        let dm = self.mass_matrix_derivatives(q);
        let n = q.len();
        let half = T::cst(0.5);
        (0..n)
            .map(|i| {
                (0..n)
                    .map(|j| {
                        (0..n)
                            .map(|k| (dm[k][(i, j)] + dm[j][(i, k)] - dm[i][(j, k)]) * half)
                            .collect()
                    })
                    .collect()
            })
            .collect()
    }

    /// Coriolis matrix N(q, q̇), N_ij = Σ_k Γ_ijk q̇_k, so that H = N q̇ and
    /// Ṁ − 2N is skew-symmetric.
    pub fn coriolis_matrix(&self, q: &[f64], qd: &[f64]) -> DMatrix<f64> {
        let g = self.christoffel(q);
        let n = q.len();
        DMatrix::from_fn(n, n, |i, j| (0..n).map(|k| g[i][j][k] * qd[k]).sum())
    }

    /// The paper's coefficient matrices (eq. 1): H = B (q̇·q̇) + C (q̇²) with
    /// (q̇·q̇) = (q̇₁q̇₂, q̇₁q̇₃, …, q̇ₙ₋₁q̇ₙ) and (q̇²) = (q̇₁², …, q̇ₙ²):
    /// B_{i,(jk)} = 2Γ_ijk (j < k), C_ij = Γ_ijj. Returns (B: n × n(n−1)/2, C: n × n).
    pub fn coriolis_centrifugal<T: Real>(&self, q: &[T]) -> (DMatrix<T>, DMatrix<T>) {
        let g = self.christoffel(q);
        let n = q.len();
        let pairs: Vec<(usize, usize)> = (0..n).flat_map(|j| (j + 1..n).map(move |k| (j, k))).collect();
        let two = T::cst(2.0);
        let b = DMatrix::from_fn(n, pairs.len(), |i, p| g[i][pairs[p].0][pairs[p].1] * two);
        let c = DMatrix::from_fn(n, n, |i, j| g[i][j][j]);
        (b, c)
    }

    /// Forward dynamics q̈ = M⁻¹ (τ − h) (Cholesky; M is positive definite).
    /// Non-finite inputs (a diverged simulation) give a NaN q̈, which the loop
    /// reports with its time, rather than a panic.
    pub fn forward_dynamics(&self, q: &[f64], qd: &[f64], tau: &DVector<f64>) -> DVector<f64> {
        self.chain.assert_joint_vector("τ", tau.len());
        let m = self.mass_matrix(q);
        let rhs = tau - self.bias(q, qd);
        match m.cholesky() {
            Some(c) => c.solve(&rhs),
            None => DVector::from_element(q.len(), f64::NAN),
        }
    }

    /// Kinetic energy ½ q̇ᵀ M q̇ (J).
    pub fn kinetic_energy(&self, q: &[f64], qd: &[f64]) -> f64 {
        self.chain.assert_joint_vector("q̇", qd.len());
        let v = DVector::from_column_slice(qd);
        0.5 * (v.transpose() * self.mass_matrix(q) * &v)[(0, 0)]
    }

    /// Potential energy −Σ m_k g · c_k (J), zero at the world origin.
    pub fn potential_energy(&self, q: &[f64]) -> f64 {
        let poses = body_poses::<f64>(&self.chain, q);
        self.chain
            .links
            .iter()
            .enumerate()
            .map(|(k, l)| -l.inertia.mass * self.gravity.dot(&poses.point(k + 1, &l.inertia.com)))
            .sum()
    }
}
