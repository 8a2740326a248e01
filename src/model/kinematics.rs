//! Forward kinematics, point Jacobians and the tool point's task-space
//! derivatives (DESIGN §1, eq. 2: p = f(q), ṗ = J q̇), generic over [`Real`].

use super::Model;
use super::chain::{BodyId, Chain, JointKind};
use super::scalar::{Dual, Real};
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

/// A constant f64 vector lifted into the scalar `T`.
pub fn lift3<T: Real>(v: &Vector3<f64>) -> Vector3<T> {
    v.map(T::cst)
}

/// A constant f64 matrix lifted into the scalar `T`.
pub fn lift33<T: Real>(m: &Matrix3<f64>) -> Matrix3<T> {
    m.map(T::cst)
}

/// Rotation by `angle` about the unit `axis` (Rodrigues: I + sin θ `[a]×` + (1 − cos θ)`[a]×²`).
pub fn axis_angle<T: Real>(axis: &Vector3<f64>, angle: T) -> Matrix3<T> {
    let a = lift3::<T>(axis);
    let k = Matrix3::new(T::zero(), -a.z, a.y, a.z, T::zero(), -a.x, -a.y, a.x, T::zero());
    Matrix3::identity() + k * angle.sin() + k * k * (T::one() - angle.cos())
}

/// World poses of every body at q: `rot[b]` maps body-b coordinates to world,
/// `pos[b]` is body b's origin in world (m). Index by [`BodyId`] (0 = base).
#[derive(Debug, Clone)]
pub struct BodyPoses<T: Real> {
    /// Rotation from body b's frame to the world frame.
    pub rot: Vec<Matrix3<T>>,
    /// Origin of body b in the world frame (m).
    pub pos: Vec<Vector3<T>>,
}

impl<T: Real> BodyPoses<T> {
    /// World coordinates of a point given in body `b`'s frame.
    pub fn point(&self, b: BodyId, local: &Vector3<f64>) -> Vector3<T> {
        self.rot[b] * lift3::<T>(local) + self.pos[b]
    }

    /// World direction of joint k's axis (k = 1…n): z_k.
    pub fn axis(&self, chain: &Chain, k: usize) -> Vector3<T> {
        self.rot[k] * lift3::<T>(&chain.links[k - 1].joint.axis)
    }
}

/// Forward kinematics of all bodies.
pub fn body_poses<T: Real>(chain: &Chain, q: &[T]) -> BodyPoses<T> {
    let n = chain.dof();
    let mut poses = BodyPoses {
        rot: vec![Matrix3::identity(); n + 1],
        pos: vec![Vector3::zeros(); n + 1],
    };
    body_poses_into(chain, q, &mut poses);
    poses
}

/// [`body_poses`] into preallocated `poses` (n + 1 each): no allocation.
pub fn body_poses_into<T: Real>(chain: &Chain, q: &[T], poses: &mut BodyPoses<T>) {
    let BodyPoses { rot, pos } = poses;
    rot[0] = Matrix3::identity();
    pos[0] = Vector3::zeros();
    for (k, link) in chain.links.iter().enumerate() {
        let j = &link.joint;
        let r0 = lift33::<T>(j.origin.rotation.to_rotation_matrix().matrix());
        let p0 = lift3::<T>(&j.origin.translation.vector);
        // Joint frame in the parent body: origin · motion(q).
        let (r_joint, p_joint) = match j.kind {
            JointKind::Revolute => (r0 * axis_angle(&j.axis, q[k]), p0),
            JointKind::Prismatic => (r0, p0 + r0 * lift3::<T>(&j.axis) * q[k]),
        };
        rot[k + 1] = rot[k] * r_joint;
        pos[k + 1] = rot[k] * p_joint + pos[k];
    }
}

/// Linear-velocity Jacobian (3 × n, world frame) of a point fixed to body `b`
/// at world position `point`: column k is z_k × (point − o_k) for a revolute
/// joint, z_k for a prismatic one, and zero for joints downstream of `b`.
pub fn point_jacobian<T: Real>(
    chain: &Chain,
    poses: &BodyPoses<T>,
    b: BodyId,
    point: &Vector3<T>,
) -> DMatrix<T> {
    let n = chain.dof();
    let mut jac = DMatrix::zeros(3, n);
    for k in 1..=b.min(n) {
        let z = poses.axis(chain, k);
        let col = match chain.links[k - 1].joint.kind {
            JointKind::Revolute => z.cross(&(point - poses.pos[k])),
            JointKind::Prismatic => z,
        };
        jac.fixed_view_mut::<3, 1>(0, k - 1).copy_from(&col);
    }
    jac
}

/// An external force on a link, held over a plant step (world frame).
#[derive(Debug, Clone, PartialEq)]
pub struct LinkForce {
    /// The body the force acts on.
    pub body: BodyId,
    /// Application point, in the body's frame (m).
    pub point: Vector3<f64>,
    /// Force, world frame (N).
    pub force: Vector3<f64>,
}

impl Model {
    /// Generalized force (n-vector, N·m | N) of external link forces at q:
    /// Σ Jₚ(q)ᵀ F, with Jₚ the point Jacobian at each application point.
    pub fn generalized_force(&self, q: &[f64], forces: &[LinkForce]) -> DVector<f64> {
        let n = self.dof();
        let mut tau = DVector::zeros(n);
        if forces.is_empty() {
            return tau;
        }
        let mut poses = BodyPoses {
            rot: vec![Matrix3::identity(); n + 1],
            pos: vec![Vector3::zeros(); n + 1],
        };
        self.generalized_force_into(&mut poses, q, forces, &mut tau);
        tau
    }

    /// [`Model::generalized_force`] into `tau` (n), using `poses` (n + 1) as
    /// scratch: no allocation. Entry k of Jₚᵀ F is column k of
    /// [`point_jacobian`] (zero downstream of the body) dotted with F.
    pub fn generalized_force_into(
        &self,
        poses: &mut BodyPoses<f64>,
        q: &[f64],
        forces: &[LinkForce],
        tau: &mut DVector<f64>,
    ) {
        tau.fill(0.0);
        if forces.is_empty() {
            return;
        }
        let chain = &self.chain;
        body_poses_into(chain, q, poses);
        for f in forces {
            let p = poses.point(f.body, &f.point);
            for k in 1..=chain.dof() {
                let col = if k <= f.body {
                    let z = poses.axis(chain, k);
                    match chain.links[k - 1].joint.kind {
                        JointKind::Revolute => z.cross(&(p - poses.pos[k])),
                        JointKind::Prismatic => z,
                    }
                } else {
                    Vector3::zeros()
                };
                tau[k - 1] += col.dot(&f.force);
            }
        }
    }

    /// Tool point in world coordinates (3-vector, m).
    pub fn tool_world<T: Real>(&self, poses: &BodyPoses<T>) -> Vector3<T> {
        poses.point(self.tool.body, &self.tool.offset)
    }

    /// Task coordinates p = f(q) (m-vector, m): the task axes of the tool point.
    pub fn task_position<T: Real>(&self, q: &[T]) -> DVector<T> {
        let poses = body_poses(&self.chain, q);
        let w = self.tool_world(&poses);
        DVector::from_iterator(self.task_axes.len(), self.task_axes.iter().map(|&a| w[a]))
    }

    /// Task Jacobian J = ∂f/∂q (m × n).
    pub fn task_jacobian<T: Real>(&self, q: &[T]) -> DMatrix<T> {
        let poses = body_poses(&self.chain, q);
        let w = self.tool_world(&poses);
        let full = point_jacobian(&self.chain, &poses, self.tool.body, &w);
        DMatrix::from_fn(self.task_axes.len(), self.dof(), |r, c| {
            full[(self.task_axes[r], c)]
        })
    }

    /// J̇ q̇ (m-vector): the task acceleration at q̈ = 0. J̇ = ∂J/∂q · q̇ is the
    /// dual part of J evaluated at q + ε q̇.
    pub fn task_jdot_qdot(&self, q: &[f64], qd: &[f64]) -> DVector<f64> {
        let qq: Vec<Dual<f64>> = q.iter().zip(qd).map(|(&a, &b)| Dual::var(a, b)).collect();
        let jd = self.task_jacobian(&qq).map(|d| d.eps);
        jd * DVector::from_column_slice(qd)
    }

    /// The known kinematic part of the task jerk, 2 J̇ q̈ + J̈ q̇ (DESIGN §2):
    /// the third time derivative of f(q(t)) along q(t) = q + q̇ t + q̈ t²/2
    /// (so q⃛ = 0), computed exactly with three nested duals t = ε₁ + ε₂ + ε₃.
    pub fn task_known_jerk(&self, q: &[f64], qd: &[f64], qdd: &[f64]) -> DVector<f64> {
        type D3 = Dual<Dual<Dual<f64>>>;
        let e1: D3 = Dual::new(
            Dual::new(Dual::new(0.0, 0.0), Dual::new(0.0, 0.0)),
            Dual::new(Dual::new(1.0, 0.0), Dual::new(0.0, 0.0)),
        );
        let e2: D3 = Dual::new(
            Dual::new(Dual::new(0.0, 0.0), Dual::new(1.0, 0.0)),
            Dual::new(Dual::new(0.0, 0.0), Dual::new(0.0, 0.0)),
        );
        let e3: D3 = Dual::new(
            Dual::new(Dual::new(0.0, 1.0), Dual::new(0.0, 0.0)),
            Dual::new(Dual::new(0.0, 0.0), Dual::new(0.0, 0.0)),
        );
        let t = e1 + e2 + e3;
        let half = D3::cst(0.5);
        let qt: Vec<D3> = (0..q.len())
            .map(|i| D3::cst(q[i]) + D3::cst(qd[i]) * t + D3::cst(qdd[i]) * half * t * t)
            .collect();
        // Coefficient of ε₁ε₂ε₃ is d³/dt³ at t = 0.
        self.task_position(&qt).map(|d| d.eps.eps.eps)
    }
}
