//! Inverse kinematics of the tool point, for set-up only: the initial state
//! from a task-space offset, and the joint region a path sweeps. It uses a
//! damped least-squares step (never inside a control loop: the controller has
//! no inverse of J).

use super::Model;
use nalgebra::{DMatrix, DVector};

/// Solve f(q) = target from `seed` (Levenberg–Marquardt with step halving),
/// within joint limits. Returns q, or the residual ‖f(q) − target‖ (m) if the
/// target cannot be reached to `tol`.
pub fn solve(model: &Model, target: &DVector<f64>, seed: &[f64], tol: f64) -> Result<DVector<f64>, f64> {
    let m = model.task_dim();
    let mut q = DVector::from_column_slice(seed);
    let clamp = |q: &mut DVector<f64>| {
        for (i, l) in model.chain.links.iter().enumerate() {
            q[i] = q[i].clamp(l.joint.lower, l.joint.upper);
        }
    };
    clamp(&mut q);
    let residual = |q: &DVector<f64>| model.task_position(q.as_slice()) - target;
    let mut r = residual(&q);
    let mut damping = 1e-3;
    for _ in 0..200 {
        if r.norm() <= tol {
            return Ok(q);
        }
        let j = model.task_jacobian(q.as_slice());
        let a = &j * j.transpose() + DMatrix::identity(m, m) * damping;
        let Some(chol) = a.cholesky() else { break };
        let step = j.transpose() * chol.solve(&r);
        let mut accepted = false;
        let mut scale = 1.0;
        for _ in 0..20 {
            let mut trial = &q - &step * scale;
            clamp(&mut trial);
            let rt = residual(&trial);
            if rt.norm() < r.norm() {
                q = trial;
                r = rt;
                accepted = true;
                break;
            }
            scale *= 0.5;
        }
        if accepted {
            damping = (damping * 0.5).max(1e-9);
        } else {
            damping *= 10.0;
            if damping > 1e6 {
                break;
            }
        }
    }
    if r.norm() <= tol { Ok(q) } else { Err(r.norm()) }
}
