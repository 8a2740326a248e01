//! Bound estimation (DESIGN §3 and eq. 10): λ, Λ, μ, ρ, Λmax and c3…c6,
//! sampled from the controller's model over a joint region, widened by a
//! stated safety factor because the true plant differs from the model.

use crate::error::{Error, Result};
use crate::model::{Dual, Model};
use crate::rng::Rng;
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

/// A box of joint values (rad | m) the run is expected to stay in.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct JointRegion {
    /// Lower corner, one value per joint (rad | m).
    pub lower: Vec<f64>,
    /// Upper corner, one value per joint (rad | m).
    pub upper: Vec<f64>,
}

impl JointRegion {
    /// The smallest box holding `points`, widened by `margin` on every side.
    pub fn around(points: &[DVector<f64>], margin: f64) -> JointRegion {
        let n = points[0].len();
        let mut lower = vec![f64::INFINITY; n];
        let mut upper = vec![f64::NEG_INFINITY; n];
        for p in points {
            for i in 0..n {
                lower[i] = lower[i].min(p[i] - margin);
                upper[i] = upper[i].max(p[i] + margin);
            }
        }
        JointRegion { lower, upper }
    }

    /// `count` points: the 2ⁿ corners, the centre, and seeded uniform samples.
    pub fn samples(&self, count: usize, seed: u64) -> Vec<Vec<f64>> {
        let n = self.lower.len();
        let mut out: Vec<Vec<f64>> = (0..(1usize << n))
            .map(|mask| {
                (0..n)
                    .map(|i| {
                        if mask >> i & 1 == 1 {
                            self.upper[i]
                        } else {
                            self.lower[i]
                        }
                    })
                    .collect()
            })
            .collect();
        out.push((0..n).map(|i| 0.5 * (self.lower[i] + self.upper[i])).collect());
        let mut rng = Rng::new(seed);
        while out.len() < count {
            out.push((0..n).map(|i| rng.range(self.lower[i], self.upper[i])).collect());
        }
        out
    }
}

/// The model quantities of DESIGN §3 at one state q.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PointBounds {
    /// Least and greatest eigenvalue of J M⁻¹ Jᵀ.
    pub eig_min: f64,
    /// Greatest eigenvalue of J M⁻¹ Jᵀ (1/kg).
    pub eig_max: f64,
    /// ‖J‖_F.
    pub c3: f64,
    /// ‖M⁻¹‖_F.
    pub lambda_max: f64,
    /// ‖J M⁻¹‖_F (‖∂M/∂q‖_F + ‖B‖_F + ‖C‖_F).
    pub c4_dyn: f64,
    /// 3 ‖∂J/∂q‖_F.
    pub c4_kin: f64,
    /// ‖J M⁻¹‖_F (‖∂B/∂q‖_F + ‖∂C/∂q‖_F).
    pub c5_dyn: f64,
    /// ‖∂²J/∂q²‖_F.
    pub c5_kin: f64,
    /// ‖J M⁻¹‖_F ‖∂G/∂q‖_F.
    pub c6: f64,
}

fn frob(ms: &[DMatrix<f64>]) -> f64 {
    ms.iter().map(|m| m.norm_squared()).sum::<f64>().sqrt()
}

/// Evaluate the DESIGN §3 quantities of `model` at q, exactly (dual numbers
/// for every derivative, nested for the second ones); `None` if the model's
/// mass matrix is not positive definite there.
pub fn at_point(model: &Model, q: &[f64]) -> Option<PointBounds> {
    let n = q.len();
    let m = model.mass_matrix(q);
    let minv = m.clone().cholesky()?.inverse();
    let j = model.task_jacobian(q);
    let jminv = &j * &minv;
    let a = &jminv * j.transpose();
    let eig = a.symmetric_eigen().eigenvalues;
    let seed = |k: usize| -> Vec<Dual<f64>> {
        (0..n)
            .map(|i| Dual::var(q[i], if i == k { 1.0 } else { 0.0 }))
            .collect()
    };
    let seed2 = |k: usize, l: usize| -> Vec<Dual<Dual<f64>>> {
        (0..n)
            .map(|i| {
                Dual::var(
                    Dual::var(q[i], if i == l { 1.0 } else { 0.0 }),
                    Dual::var(if i == k { 1.0 } else { 0.0 }, 0.0),
                )
            })
            .collect()
    };
    let dm = model.mass_matrix_derivatives(q);
    let (b, c) = model.coriolis_centrifugal(q);
    let mut db = Vec::new();
    let mut dc = Vec::new();
    let mut dj = Vec::new();
    let mut dg = Vec::new();
    for k in 0..n {
        let (bk, ck) = model.coriolis_centrifugal(&seed(k));
        db.push(bk.map(|d| d.eps));
        dc.push(ck.map(|d| d.eps));
        dj.push(model.task_jacobian(&seed(k)).map(|d| d.eps));
        dg.push(model.gravity_torque(&seed(k)).map(|d| d.eps));
    }
    let mut ddj = Vec::new();
    for k in 0..n {
        for l in 0..n {
            ddj.push(model.task_jacobian(&seed2(k, l)).map(|d| d.eps.eps));
        }
    }
    let jm = jminv.norm();
    let dg_mat: Vec<DMatrix<f64>> = dg
        .iter()
        .map(|v| DMatrix::from_column_slice(v.len(), 1, v.as_slice()))
        .collect();
    Some(PointBounds {
        eig_min: eig.min(),
        eig_max: eig.max(),
        c3: j.norm(),
        lambda_max: minv.norm(),
        c4_dyn: jm * (frob(&dm) + b.norm() + c.norm()),
        c4_kin: 3.0 * frob(&dj),
        c5_dyn: jm * (frob(&db) + frob(&dc)),
        c5_kin: frob(&ddj),
        c6: jm * frob(&dg_mat),
    })
}

/// M̂ of eq. (8), chosen by eq. (10) (DESIGN §2); decides how ρ is estimated.
/// In a scenario: `m_hat = "scaled_identity"` or
/// `m_hat = { damped_task_inertia = { eps_d = 0.01 } }`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum MHat {
    /// M̂ = μ I, μ = 2/(λ + Λ) (the paper's Jacobian-transpose choice).
    ScaledIdentity,
    /// \[R\] M̂(q) = (J M_model⁻¹ Jᵀ + ε_d I)⁻¹, ε_d ≥ 0 (1/kg).
    DampedTaskInertia {
        /// Damping ε_d ≥ 0 added to J M_model⁻¹ Jᵀ (1/kg); 0 is refused
        /// where J can be singular (DESIGN §2).
        eps_d: f64,
    },
}

/// The bounds used by a run, each possibly overridden by the scenario.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BoundEstimate {
    /// Factor s ≥ 1 by which the true plant's inertia may differ from the
    /// model's: eigenvalues of J M⁻¹ Jᵀ are widened to \[λ_model/s, s Λ_model\]
    /// and Λmax and the dynamic shares `c4_dyn`, `c5_dyn`, `c6` multiplied by
    /// s (DESIGN §3 step 3); c3 and the kinematic shares are the model's
    /// kinematics and are not widened.
    pub safety: f64,
    /// Number of joint-space samples evaluated (DESIGN §3 step 2).
    pub samples: usize,
    /// The joint box sampled (DESIGN §3 step 1).
    pub region: JointRegion,
    /// Eigenvalue bounds of J M⁻¹ Jᵀ over the region (eq. 7), widened.
    pub lambda: f64,
    /// Λ: the greatest eigenvalue, widened to s Λ_model (1/kg).
    pub lambda_cap: f64,
    /// M̂ = μ I (eq. 10; unused with the damped task inertia).
    pub mu: f64,
    /// ‖R − I‖ ≤ ρ < 1 (eq. 10).
    pub rho: f64,
    /// Λmax ≥ ‖M⁻¹‖_F (eq. 5).
    pub lambda_max: f64,
    /// c3 ≥ ‖J‖_F of eq. (9), the model's maximum (not widened).
    pub c3: f64,
    /// Dynamic share of c4 of eq. (9): ‖J M⁻¹‖_F (‖∂M/∂q‖_F + ‖B‖_F + ‖C‖_F), × s.
    pub c4_dyn: f64,
    /// Kinematic share of c4: 3 ‖∂J/∂q‖_F, dropped when K is compensated (DESIGN §4).
    pub c4_kin: f64,
    /// Dynamic share of c5 of eq. (9): ‖J M⁻¹‖_F (‖∂B/∂q‖_F + ‖∂C/∂q‖_F), × s.
    pub c5_dyn: f64,
    /// Kinematic share of c5: ‖∂²J/∂q²‖_F, dropped when K is compensated (DESIGN §4).
    pub c5_kin: f64,
    /// c6 ≥ ‖J M⁻¹‖_F ‖∂G/∂q‖_F of eq. (9), × s.
    pub c6: f64,
}

impl BoundEstimate {
    /// c4 of eq. (9) (with the kinematic share unless it is compensated).
    pub fn c4(&self, compensated: bool) -> f64 {
        self.c4_dyn + if compensated { 0.0 } else { self.c4_kin }
    }
    /// c5 of eq. (9) (with the kinematic share unless it is compensated).
    pub fn c5(&self, compensated: bool) -> f64 {
        self.c5_dyn + if compensated { 0.0 } else { self.c5_kin }
    }
}

/// ρ for messages and tables: four decimals, or "1 − 8.0e-7" where four
/// decimals would print an accepted ρ < 1 as 1.0000.
pub fn rho_text(rho: f64) -> String {
    let four = format!("{rho:.4}");
    if rho < 1.0 && four == "1.0000" {
        format!("1 − {:.1e}", 1.0 - rho)
    } else {
        four
    }
}

/// Sample `model` over `region` (`count` points, seeded) and build the bounds.
/// A sample where any quantity is not finite (a singular J with the undamped
/// task inertia, a mass matrix that is not positive definite) is an error
/// naming the sample: `f64::max` would silently drop a NaN.
pub fn estimate(
    model: &Model,
    region: &JointRegion,
    count: usize,
    safety: f64,
    mhat: MHat,
) -> Result<BoundEstimate> {
    let pts = region.samples(count, 0x5EED_B0B5);
    let mut agg = PointBounds {
        eig_min: f64::INFINITY,
        eig_max: 0.0,
        c3: 0.0,
        lambda_max: 0.0,
        c4_dyn: 0.0,
        c4_kin: 0.0,
        c5_dyn: 0.0,
        c5_kin: 0.0,
        c6: 0.0,
    };
    let mut damped_rho: f64 = 0.0;
    // The sign of det J over the samples: if it changes, J is singular
    // somewhere in the region even when no sample lands on that point.
    let square = model.task_dim() == model.dof();
    let mut det_signs = (false, false);
    for q in &pts {
        let b = at_point(model, q).ok_or_else(|| not_positive_definite(q))?;
        if square {
            let det = model.task_jacobian(q).determinant();
            det_signs.0 |= det > 0.0;
            det_signs.1 |= det < 0.0;
        }
        let damped = match mhat {
            MHat::DampedTaskInertia { eps_d } => damped_rho_at(model, q, eps_d, safety),
            MHat::ScaledIdentity => 0.0,
        };
        let values = [
            ("eigenvalue of J M⁻¹ Jᵀ", b.eig_min),
            ("eigenvalue of J M⁻¹ Jᵀ", b.eig_max),
            ("c3", b.c3),
            ("Λmax", b.lambda_max),
            ("c4", b.c4_dyn),
            ("c4", b.c4_kin),
            ("c5", b.c5_dyn),
            ("c5", b.c5_kin),
            ("c6", b.c6),
            ("ρ of the damped task inertia", damped),
        ];
        if let Some((name, v)) = values.iter().find(|(_, v)| !v.is_finite()) {
            return Err(Error::new(
                "bounds",
                format!("{name} is {v} at the bound sample q = {q:?}"),
                "keep the joint region (bounds.region_lower/upper, or the path plus bounds.margin) away from det J = 0, or give m_hat = { damped_task_inertia = { eps_d = 0.01 } } with ε_d > 0",
            ));
        }
        agg.eig_min = agg.eig_min.min(b.eig_min);
        agg.eig_max = agg.eig_max.max(b.eig_max);
        agg.c3 = agg.c3.max(b.c3);
        agg.lambda_max = agg.lambda_max.max(b.lambda_max);
        agg.c4_dyn = agg.c4_dyn.max(b.c4_dyn);
        agg.c4_kin = agg.c4_kin.max(b.c4_kin);
        agg.c5_dyn = agg.c5_dyn.max(b.c5_dyn);
        agg.c5_kin = agg.c5_kin.max(b.c5_kin);
        agg.c6 = agg.c6.max(b.c6);
        damped_rho = damped_rho.max(damped);
    }
    if det_signs.0 && det_signs.1 {
        // λ = 0 inside the region: μ I gets ρ = 1 (refused by the caller);
        // the undamped task inertia does not exist there, and the damped one
        // gets ρ = 1 too: at a = 0, R = c a/(a + ε_d) = 0 and ‖R − I‖ = 1,
        // however close to 1 the samples that miss the singular point came.
        agg.eig_min = 0.0;
        damped_rho = damped_rho.max(1.0);
        if let MHat::DampedTaskInertia { eps_d } = mhat
            && eps_d <= 0.0
        {
            return Err(Error::new(
                "controller.m_hat.damped_task_inertia.eps_d",
                "ε_d = 0, but det J changes sign inside the bound region: J is singular there and (J M⁻¹ Jᵀ)⁻¹ does not exist",
                "give eps_d > 0 (e.g. 0.01), or keep the region away from det J = 0",
            ));
        }
    }
    let lambda = agg.eig_min / safety;
    let lambda_cap = agg.eig_max * safety;
    let mu = 2.0 / (lambda + lambda_cap);
    let rho = match mhat {
        MHat::ScaledIdentity => (lambda_cap - lambda) / (lambda_cap + lambda),
        MHat::DampedTaskInertia { .. } => damped_rho,
    };
    Ok(BoundEstimate {
        safety,
        samples: pts.len(),
        region: region.clone(),
        lambda,
        lambda_cap,
        mu,
        rho,
        lambda_max: agg.lambda_max * safety,
        c3: agg.c3,
        c4_dyn: agg.c4_dyn * safety,
        c4_kin: agg.c4_kin,
        c5_dyn: agg.c5_dyn * safety,
        c5_kin: agg.c5_kin,
        c6: agg.c6 * safety,
    })
}

fn not_positive_definite(q: &[f64]) -> Error {
    Error::new(
        "bounds",
        format!("the controller model's mass matrix is not positive definite at the bound sample q = {q:?}"),
        "check the URDF's inertias (every link needs mass > 0 and a positive definite inertia)",
    )
}

/// ρ for the damped task inertia at q (an estimate, \[R\]): with
/// A = J M_model⁻¹ Jᵀ and M̂ = (A + ε_d I)⁻¹, a plant whose inertia is the
/// model's divided by a scalar c ∈ [1/s, s] gives R = c A (A + ε_d I)⁻¹, whose
/// eigenvalues are c a/(a + ε_d) over the eigenvalues a of A; so
/// ‖R − I‖ = max over a and the two extreme c of |c a/(a + ε_d) − 1|. Exact
/// for a scalar mismatch within s; for a mismatch that is not a scalar
/// multiple it is an estimate, which is why `safety` should carry a margin.
pub fn damped_rho_at(model: &Model, q: &[f64], eps_d: f64, safety: f64) -> f64 {
    let m = model.mass_matrix(q);
    let Some(chol) = m.cholesky() else {
        return f64::NAN;
    };
    let j = model.task_jacobian(q);
    let a = &j * chol.inverse() * j.transpose();
    // A NaN (ev/(ev + 0) at a singular J) must survive the max: f64::max drops it.
    a.symmetric_eigen()
        .eigenvalues
        .iter()
        .map(|&ev| {
            let r = ev / (ev + eps_d);
            (safety * r - 1.0).abs().max((r / safety - 1.0).abs())
        })
        .fold(0.0, |acc: f64, x| {
            if x.is_nan() || acc.is_nan() {
                f64::NAN
            } else {
                acc.max(x)
            }
        })
}

/// Refuse the damped task inertia with ε_d = 0 where J M⁻¹ Jᵀ is singular
/// (relative least eigenvalue ≤ 1e-12) at any of `points` (the run's start
/// and path): M̂ = (J M⁻¹ Jᵀ)⁻¹ does not exist there.
pub fn check_task_inertia_invertible(model: &Model, points: &[DVector<f64>], eps_d: f64) -> Result<()> {
    if eps_d > 0.0 {
        return Ok(());
    }
    for q in points {
        let q = q.as_slice();
        let b = at_point(model, q).ok_or_else(|| not_positive_definite(q))?;
        if b.eig_min.is_nan() || b.eig_min <= 1e-12 * b.eig_max {
            return Err(Error::new(
                "controller.m_hat.damped_task_inertia.eps_d",
                format!(
                    "ε_d = 0 at a singular J: J M⁻¹ Jᵀ has eigenvalues {:.3e}, {:.3e} at q = {q:?}, so (J M⁻¹ Jᵀ)⁻¹ does not exist",
                    b.eig_min, b.eig_max
                ),
                "give eps_d > 0 (e.g. 0.01), or keep the start and the path away from det J = 0",
            ));
        }
    }
    Ok(())
}
