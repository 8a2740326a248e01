//! Rigid-body dynamics of the chain, eq. (1): M(q) q̈ + H(q, q̇) + G(q) = τ.
//!
//! * [`Model::inverse_dynamics`] — recursive Newton–Euler (RNEA), world frame, O(n).
//! * [`Model::mass_matrix`] — composite-rigid-body algorithm (CRBA), world frame.
//!   The two are independent algorithms; the tests cross-check them.
//! * Derivatives by forward-mode duals over those algorithms: F_model (DESIGN §2),
//!   ∂M/∂q, the Christoffel symbols and the paper's B, C (DESIGN §1).
//!
//! All generic over [`Real`].

use super::Model;
use super::chain::JointKind;
use super::kinematics::{body_poses, lift3, lift33};
use super::scalar::{Dual, Real};
use nalgebra::{DMatrix, DVector, Vector3};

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
        let chain = &self.chain;
        let n = chain.dof();
        let poses = body_poses(chain, q);
        let mut w = vec![Vector3::<T>::zeros(); n + 1];
        let mut wd = vec![Vector3::<T>::zeros(); n + 1];
        let mut a = vec![Vector3::<T>::zeros(); n + 1];
        a[0] = -lift3::<T>(&self.gravity);
        let mut f = vec![Vector3::<T>::zeros(); n + 1];
        let mut nc = vec![Vector3::<T>::zeros(); n + 1];
        let mut c = vec![Vector3::<T>::zeros(); n + 1];
        for k in 1..=n {
            let link = &chain.links[k - 1];
            let z = poses.axis(chain, k);
            let r = poses.pos[k] - poses.pos[k - 1];
            a[k] = a[k - 1] + wd[k - 1].cross(&r) + w[k - 1].cross(&w[k - 1].cross(&r));
            match link.joint.kind {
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
            let m = T::cst(link.inertia.mass);
            let rc = poses.rot[k] * lift3::<T>(&link.inertia.com);
            c[k] = rc;
            let ac = a[k] + wd[k].cross(&rc) + w[k].cross(&w[k].cross(&rc));
            let iw = poses.rot[k] * lift33::<T>(&link.inertia.inertia) * poses.rot[k].transpose();
            f[k] = ac * m;
            nc[k] = iw * wd[k] + w[k].cross(&(iw * w[k]));
        }
        let mut tau = DVector::zeros(n);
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
            let z = poses.axis(chain, k);
            tau[k - 1] = match chain.links[k - 1].joint.kind {
                JointKind::Revolute => z.dot(&moment),
                JointKind::Prismatic => z.dot(&force),
            };
        }
        tau
    }

    /// Joint-space inertia M(q) (n × n) by the composite-rigid-body algorithm.
    ///
    /// Spatial inertias about the world origin, (m, h = m c, Ī = I_c + m(|c|²1 − c cᵀ)),
    /// are summed from the tip inwards into composites I^c_k; then
    /// M_jk = S_jᵀ I^c_k S_k for j ≤ k, with S = (z, o × z) revolute, (0, z) prismatic,
    /// and a spatial inertia maps (ω, v) to (Ī ω + h × v, m v + ω × h).
    pub fn mass_matrix<T: Real>(&self, q: &[T]) -> DMatrix<T> {
        let chain = &self.chain;
        let n = chain.dof();
        let poses = body_poses(chain, q);
        // Composite spatial inertia accumulated from the tip.
        let mut m_c = T::zero();
        let mut h_c = Vector3::<T>::zeros();
        let mut i_c = nalgebra::Matrix3::<T>::zeros();
        let motion = |k: usize| -> (Vector3<T>, Vector3<T>) {
            let z = poses.axis(chain, k);
            match chain.links[k - 1].joint.kind {
                JointKind::Revolute => (z, poses.pos[k].cross(&z)),
                JointKind::Prismatic => (Vector3::zeros(), z),
            }
        };
        let mut mm = DMatrix::zeros(n, n);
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
            let (wk, vk) = motion(k);
            let fw = i_c * wk + h_c.cross(&vk);
            let fv = vk * m_c + wk.cross(&h_c);
            for j in 1..=k {
                let (wj, vj) = motion(j);
                let val = wj.dot(&fw) + vj.dot(&fv);
                mm[(j - 1, k - 1)] = val;
                mm[(k - 1, j - 1)] = val;
            }
        }
        mm
    }

    /// Bias h(q, q̇) = H(q, q̇) + G(q) = ID(q, q̇, 0).
    pub fn bias<T: Real>(&self, q: &[T], qd: &[T]) -> DVector<T> {
        let zero = vec![T::zero(); q.len()];
        self.inverse_dynamics(q, qd, &zero)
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
        let qq: Vec<Dual<f64>> = q.iter().zip(qd).map(|(&a, &b)| Dual::var(a, b)).collect();
        let vv: Vec<Dual<f64>> = qd.iter().zip(qdd).map(|(&a, &b)| Dual::var(a, b)).collect();
        let aa: Vec<Dual<f64>> = qdd.iter().map(|&a| Dual::cst(a)).collect();
        self.inverse_dynamics(&qq, &vv, &aa).map(|d| d.eps)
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
        let m = self.mass_matrix(q);
        let rhs = tau - self.bias(q, qd);
        match m.cholesky() {
            Some(c) => c.solve(&rhs),
            None => DVector::from_element(q.len(), f64::NAN),
        }
    }

    /// Kinetic energy ½ q̇ᵀ M q̇ (J).
    pub fn kinetic_energy(&self, q: &[f64], qd: &[f64]) -> f64 {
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
