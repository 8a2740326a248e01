//! Forward kinematics, point Jacobians and the tool point's task-space
//! derivatives (DESIGN §1, eq. 2: p = f(q), ṗ = J q̇), generic over [`Real`].

use super::Model;
use super::chain::{BodyId, Chain, JointKind};
use super::scalar::{Real, Taylor3};
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

/// A constant f64 vector lifted into the scalar `T`.
pub fn lift3<T: Real>(v: &Vector3<f64>) -> Vector3<T> {
    v.map(T::cst)
}

/// A constant f64 matrix lifted into the scalar `T`.
pub fn lift33<T: Real>(m: &Matrix3<f64>) -> Matrix3<T> {
    m.map(T::cst)
}

/// A constant matrix times a vector of `T`: `m x`, by [`Real::scale`].
pub fn const_times<T: Real>(m: &Matrix3<f64>, x: &Vector3<T>) -> Vector3<T> {
    Vector3::from_fn(|i, _| x.x.scale(m[(i, 0)]) + x.y.scale(m[(i, 1)]) + x.z.scale(m[(i, 2)]))
}

/// A matrix of `T` times a constant vector: `m x`, by [`Real::scale`].
pub fn times_const<T: Real>(m: &Matrix3<T>, x: &Vector3<f64>) -> Vector3<T> {
    Vector3::from_fn(|i, _| m[(i, 0)].scale(x.x) + m[(i, 1)].scale(x.y) + m[(i, 2)].scale(x.z))
}

/// A constant vector crossed with a vector of `T`: `a × x`.
pub fn const_cross<T: Real>(a: &Vector3<f64>, x: &Vector3<T>) -> Vector3<T> {
    Vector3::new(
        x.z.scale(a.y) - x.y.scale(a.z),
        x.x.scale(a.z) - x.z.scale(a.x),
        x.y.scale(a.x) - x.x.scale(a.y),
    )
}

/// Rotation by `angle` about the unit `axis` (Rodrigues: I + sin θ `[a]×` +
/// (1 − cos θ)`[a]×²`, with `[a]×² = a aᵀ − I`: cos θ I + sin θ `[a]×` + (1 − cos θ) a aᵀ).
pub fn axis_angle<T: Real>(axis: &Vector3<f64>, angle: T) -> Matrix3<T> {
    let a = axis;
    let k = Matrix3::new(0.0, -a.z, a.y, a.z, 0.0, -a.x, -a.y, a.x, 0.0);
    let aat = a * a.transpose();
    let (s, c) = angle.sin_cos();
    let c1 = T::one() - c;
    Matrix3::from_fn(|i, j| {
        let r = s.scale(k[(i, j)]) + c1.scale(aat[(i, j)]);
        if i == j { r + c } else { r }
    })
}

/// A constant matrix times a matrix of `T`: `c m`, by [`Real::scale`].
fn const_times_matrix<T: Real>(c: &Matrix3<f64>, m: &Matrix3<T>) -> Matrix3<T> {
    Matrix3::from_fn(|i, j| {
        m[(0, j)].scale(c[(i, 0)]) + m[(1, j)].scale(c[(i, 1)]) + m[(2, j)].scale(c[(i, 2)])
    })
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
        times_const(&self.rot[b], local) + self.pos[b]
    }

    /// World direction of joint k's axis (k = 1…n): z_k.
    pub fn axis(&self, chain: &Chain, k: usize) -> Vector3<T> {
        times_const(&self.rot[k], &chain.links[k - 1].joint.axis)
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
///
/// # Panics
/// If `q` does not have one entry per joint ([`Chain::assert_joint_vector`]).
pub fn body_poses_into<T: Real>(chain: &Chain, q: &[T], poses: &mut BodyPoses<T>) {
    chain.assert_joint_vector("q", q.len());
    let BodyPoses { rot, pos } = poses;
    rot[0] = Matrix3::identity();
    pos[0] = Vector3::zeros();
    for (k, link) in chain.links.iter().enumerate() {
        let j = &link.joint;
        if let Some(axis) = j.coordinate_axis() {
            // R_k+1 = R_k Rot(e_axis, q): the parent's columns u, v (the
            // plane the joint turns in, in cyclic order after the axis)
            // turned by q, its axis column kept; 12 products, where the
            // general path composes two 3 × 3 products and Rodrigues.
            let (s, c) = q[k].sin_cos();
            let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
            let parent = if k == 0 { Matrix3::identity() } else { rot[k] };
            let mut r = parent;
            for i in 0..3 {
                let (a, b) = (parent[(i, u)], parent[(i, v)]);
                r[(i, u)] = a * c + b * s;
                r[(i, v)] = b * c - a * s;
            }
            let p0 = lift3::<T>(&j.origin.translation.vector);
            pos[k + 1] = if k == 0 { p0 } else { rot[k] * p0 + pos[k] };
            rot[k + 1] = r;
            continue;
        }
        let r0 = j.origin_rotation();
        let p0 = lift3::<T>(&j.origin.translation.vector);
        // Joint frame in the parent body: origin · motion(q).
        let (r_joint, p_joint) = match j.kind {
            JointKind::Revolute => (const_times_matrix(r0, &axis_angle(&j.axis, q[k])), p0),
            JointKind::Prismatic => (
                lift33::<T>(r0),
                p0 + (r0 * j.axis.into_inner()).map(|x| q[k].scale(x)),
            ),
        };
        if k == 0 {
            // The base is the world frame: nothing to compose.
            rot[1] = r_joint;
            pos[1] = p_joint;
        } else {
            rot[k + 1] = rot[k] * r_joint;
            pos[k + 1] = rot[k] * p_joint + pos[k];
        }
    }
}

/// Column k (k = 1…n) of the linear-velocity Jacobian of a point fixed to
/// body `b` at world position `point`: z_k × (point − o_k) for a revolute
/// joint, z_k for a prismatic one, and zero for joints downstream of `b`.
fn point_jacobian_column<T: Real>(
    chain: &Chain,
    poses: &BodyPoses<T>,
    b: BodyId,
    point: &Vector3<T>,
    k: usize,
) -> Vector3<T> {
    if k > b {
        return Vector3::zeros();
    }
    let z = poses.axis(chain, k);
    match chain.links[k - 1].joint.kind {
        JointKind::Revolute => z.cross(&(point - poses.pos[k])),
        JointKind::Prismatic => z,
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
    let mut jac = DMatrix::zeros(3, chain.dof());
    point_jacobian_into(chain, poses, b, point, &mut jac);
    jac
}

/// [`point_jacobian`] into `jac` (3 × n), allocation-free.
pub fn point_jacobian_into<T: Real>(
    chain: &Chain,
    poses: &BodyPoses<T>,
    b: BodyId,
    point: &Vector3<T>,
    jac: &mut DMatrix<T>,
) {
    for k in 1..=chain.dof() {
        let col = point_jacobian_column(chain, poses, b, point, k);
        jac.fixed_view_mut::<3, 1>(0, k - 1).copy_from(&col);
    }
}

/// The tool point's motion along q(t) = q + q̇ t + q̈ t²/2 at t = 0 (m-vectors
/// of the task coordinates): p = f(q), ṗ = J q̇, p̈ = J q̈ + J̇ q̇ and the known
/// part of the jerk, p⃛ − J q⃛ = 2 J̇ q̈ + J̈ q̇ (DESIGN §2).
#[derive(Debug, Clone, PartialEq)]
pub struct TaskMotion {
    /// p = f(q) (m).
    pub p: DVector<f64>,
    /// ṗ = J q̇ (m/s).
    pub v: DVector<f64>,
    /// p̈ = J q̈ + J̇ q̇ (m/s²).
    pub a: DVector<f64>,
    /// 2 J̇ q̈ + J̈ q̇ (m/s³).
    pub known_jerk: DVector<f64>,
}

/// The workspace of the task-space kinematics for one model (Pinocchio's
/// `Data`): sized once by [`KinematicsData::new`], overwritten by
/// [`Model::task_motion_into`] and [`Model::task_jacobian_into`]; no allocation.
#[derive(Debug, Clone)]
pub struct KinematicsData {
    /// q(t) as Taylor polynomials, n.
    q_curve: Vec<Taylor3<f64>>,
    /// Body poses at the last q of [`Model::task_jacobian_into`], n + 1.
    pub poses: BodyPoses<f64>,
    /// Output of [`Model::task_motion_into`].
    pub motion: TaskMotion,
    /// Output of [`Model::task_jacobian_into`]: J (m × n).
    pub jacobian: DMatrix<f64>,
}

impl KinematicsData {
    /// A workspace for `model`.
    pub fn new(model: &Model) -> Self {
        let (n, m) = (model.dof(), model.task_dim());
        let z = DVector::zeros(m);
        KinematicsData {
            q_curve: vec![Taylor3::cst(0.0); n],
            poses: BodyPoses {
                rot: vec![Matrix3::identity(); n + 1],
                pos: vec![Vector3::zeros(); n + 1],
            },
            motion: TaskMotion {
                p: z.clone(),
                v: z.clone(),
                a: z.clone(),
                known_jerk: z,
            },
            jacobian: DMatrix::zeros(m, n),
        }
    }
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

    /// The tool point in world coordinates at q (m), from the tool inwards:
    /// x ← origin_k · motion_k(q_k) · x for k = tool body … 1, with the
    /// rotation applied to the vector by Rodrigues' formula
    /// x + sin q (a × x) + (1 − cos q) a × (a × x) — matrix–vector work only,
    /// no body rotations composed (the cheap path for one point; the
    /// Jacobian and the dynamics need every body's pose, [`body_poses`]).
    pub fn tool_point<T: Real>(&self, q: &[T]) -> Vector3<T> {
        self.chain.assert_joint_vector("q", q.len());
        let mut x = lift3::<T>(&self.tool.offset);
        for k in (1..=self.tool.body).rev() {
            let j = &self.chain.links[k - 1].joint;
            let a = &j.axis;
            let local = match j.kind {
                JointKind::Revolute => {
                    let ax = const_cross(a, &x);
                    let (s, c) = q[k - 1].sin_cos();
                    x + ax * s + const_cross(a, &ax) * (T::one() - c)
                }
                JointKind::Prismatic => x + a.map(|c| q[k - 1].scale(c)),
            };
            let r0 = j.origin_rotation();
            x = const_times(r0, &local) + lift3::<T>(&j.origin.translation.vector);
        }
        x
    }

    /// Task coordinates p = f(q) (m-vector, m): the task axes of the tool point.
    pub fn task_position<T: Real>(&self, q: &[T]) -> DVector<T> {
        let w = self.tool_point(q);
        DVector::from_iterator(self.task_axes.len(), self.task_axes.iter().map(|&a| w[a]))
    }

    /// [`Model::task_position`] into `p` (m), allocation-free.
    pub fn task_position_into(&self, q: &[f64], p: &mut DVector<f64>) {
        let w = self.tool_point(q);
        for (r, &axis) in self.task_axes.iter().enumerate() {
            p[r] = w[axis];
        }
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

    /// [`Model::task_jacobian`] at q into `data.jacobian` (body poses into
    /// `data.poses`), allocation-free.
    pub fn task_jacobian_into(&self, data: &mut KinematicsData, q: &[f64]) {
        body_poses_into(&self.chain, q, &mut data.poses);
        self.task_jacobian_at_poses_into(data);
    }

    /// [`Model::task_jacobian_into`] at the body poses already in
    /// `data.poses` (the caller computed them for the same q).
    pub fn task_jacobian_at_poses_into(&self, data: &mut KinematicsData) {
        let chain = &self.chain;
        let w = self.tool_world(&data.poses);
        for k in 1..=self.dof() {
            let col = point_jacobian_column(chain, &data.poses, self.tool.body, &w, k);
            for (r, &axis) in self.task_axes.iter().enumerate() {
                data.jacobian[(r, k - 1)] = col[axis];
            }
        }
    }

    /// The tool point's [`TaskMotion`] along q(t) = q + q̇ t + q̈ t²/2 into
    /// `data.motion`: one pass of [`Model::tool_point`] in Taylor-mode
    /// arithmetic ([`Taylor3`]) gives f(q(t)) and its first three time
    /// derivatives at t = 0, exactly; with q⃛ = 0 the third is the known
    /// jerk 2 J̇ q̈ + J̈ q̇. Allocation-free.
    pub fn task_motion_into(&self, data: &mut KinematicsData, q: &[f64], qd: &[f64], qdd: &[f64]) {
        self.chain.assert_joint_vector("q̇", qd.len());
        self.chain.assert_joint_vector("q̈", qdd.len());
        for (i, x) in data.q_curve.iter_mut().enumerate() {
            *x = Taylor3::new([q[i], qd[i], 0.5 * qdd[i], 0.0]);
        }
        let w = self.tool_point(&data.q_curve);
        let TaskMotion { p, v, a, known_jerk } = &mut data.motion;
        for (r, &axis) in self.task_axes.iter().enumerate() {
            let [d0, d1, d2, d3] = w[axis].derivatives();
            (p[r], v[r], a[r], known_jerk[r]) = (d0, d1, d2, d3);
        }
    }

    /// [`TaskMotion`] along q(t) = q + q̇ t + q̈ t²/2 (allocates a workspace;
    /// the loop uses [`Model::task_motion_into`]).
    pub fn task_motion(&self, q: &[f64], qd: &[f64], qdd: &[f64]) -> TaskMotion {
        let mut data = KinematicsData::new(self);
        self.task_motion_into(&mut data, q, qd, qdd);
        data.motion
    }

    /// J̇ q̇ (m-vector): the task acceleration at q̈ = 0 ([`TaskMotion::a`] with q̈ = 0).
    pub fn task_jdot_qdot(&self, q: &[f64], qd: &[f64]) -> DVector<f64> {
        self.task_motion(q, qd, &vec![0.0; q.len()]).a
    }

    /// The known kinematic part of the task jerk, 2 J̇ q̈ + J̈ q̇ (DESIGN §2):
    /// the third time derivative of f(q(t)) along q(t) = q + q̇ t + q̈ t²/2
    /// (so q⃛ = 0), [`TaskMotion::known_jerk`].
    pub fn task_known_jerk(&self, q: &[f64], qd: &[f64], qdd: &[f64]) -> DVector<f64> {
        self.task_motion(q, qd, qdd).known_jerk
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    /// The coordinate-axis path of [`body_poses_into`] against the general
    /// one (Rodrigues composed with the origin rotation), on every shipped
    /// robot: the same chain with the fast path switched off gives the same
    /// poses to rounding, in f64 and in duals. The shipped robots turn
    /// about z, y and −z (the last takes the general path in both).
    #[test]
    fn coordinate_axis_poses_equal_the_general_path() {
        use crate::model::scalar::Dual;
        let dir = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("robots");
        let mut rng = Rng::new(29);
        let mut fast_joints = 0;
        for entry in std::fs::read_dir(dir).unwrap() {
            let path = entry.unwrap().path();
            if path.extension().is_none_or(|x| x != "urdf") {
                continue;
            }
            let model = Model::from_urdf(&path, None).unwrap();
            let fast = &model.chain;
            let mut general = fast.clone();
            for link in &mut general.links {
                fast_joints += usize::from(link.joint.coordinate_axis.is_some());
                link.joint.coordinate_axis = None;
            }
            for _ in 0..20 {
                let q: Vec<f64> = (0..fast.dof()).map(|_| rng.range(-3.0, 3.0)).collect();
                let qd: Vec<Dual<f64>> = q.iter().map(|&x| Dual::var(x, rng.range(-2.0, 2.0))).collect();
                let (a, b) = (body_poses(fast, &q), body_poses(&general, &q));
                let (ad, bd) = (body_poses(fast, &qd), body_poses(&general, &qd));
                for k in 0..a.rot.len() {
                    let close = |x: f64, y: f64| (x - y).abs() <= 1e-14;
                    for (x, y) in a.rot[k]
                        .iter()
                        .zip(b.rot[k].iter())
                        .chain(a.pos[k].iter().zip(b.pos[k].iter()))
                    {
                        assert!(close(*x, *y), "{}: body {k}: {x} vs {y}", path.display());
                    }
                    for (x, y) in ad.rot[k]
                        .iter()
                        .zip(bd.rot[k].iter())
                        .chain(ad.pos[k].iter().zip(bd.pos[k].iter()))
                    {
                        assert!(
                            close(x.re, y.re) && close(x.eps, y.eps),
                            "{}: body {k}: {x:?} vs {y:?}",
                            path.display()
                        );
                    }
                }
            }
        }
        assert!(
            fast_joints >= 4,
            "the shipped robots exercise the coordinate-axis path"
        );
    }
}
