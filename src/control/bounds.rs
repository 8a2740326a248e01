//! Bound estimation (DESIGN §3 and eq. 10): λ, Λ, μ, ρ, Λmax and c3…c6,
//! sampled from the controller's model over a joint region, widened by a
//! stated safety factor because the true plant differs from the model.

use crate::model::{Dual, Model};
use crate::rng::Rng;
use nalgebra::{DMatrix, DVector};
use serde::Serialize;

/// A box of joint values (rad | m) the run is expected to stay in.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct JointRegion {
    pub lower: Vec<f64>,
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
/// for every derivative, nested for the second ones).
pub fn at_point(model: &Model, q: &[f64]) -> PointBounds {
    let n = q.len();
    let m = model.mass_matrix(q);
    let minv = m.clone().cholesky().expect("M > 0").inverse();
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
    PointBounds {
        eig_min: eig.min(),
        eig_max: eig.max(),
        c3: j.norm(),
        lambda_max: minv.norm(),
        c4_dyn: jm * (frob(&dm) + b.norm() + c.norm()),
        c4_kin: 3.0 * frob(&dj),
        c5_dyn: jm * (frob(&db) + frob(&dc)),
        c5_kin: frob(&ddj),
        c6: jm * frob(&dg_mat),
    }
}

/// How M̂ is chosen (DESIGN §2, eq. 10); decides how ρ is estimated.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub enum MHatKind {
    /// M̂ = μ I, μ = 2/(λ + Λ) (the paper's Jacobian-transpose choice).
    ScaledIdentity,
    /// M̂ = (J M_model⁻¹ Jᵀ + ε_d I)⁻¹ (the [R] option).
    DampedTaskInertia { eps_d: f64 },
}

/// The bounds used by a run, each possibly overridden by the scenario.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BoundEstimate {
    /// Factor s ≥ 1 by which the true plant's inertia may differ from the
    /// model's: eigenvalues of J M⁻¹ Jᵀ are widened to [λ_model/s, s Λ_model]
    /// and c3…c6, Λmax multiplied by s.
    pub safety: f64,
    pub samples: usize,
    pub region: JointRegion,
    /// Eigenvalue bounds of J M⁻¹ Jᵀ over the region (eq. 7), widened.
    pub lambda: f64,
    pub lambda_cap: f64,
    /// M̂ = μ I (eq. 10; unused with the damped task inertia).
    pub mu: f64,
    /// ‖R − I‖ ≤ ρ < 1 (eq. 10).
    pub rho: f64,
    /// Λmax ≥ ‖M⁻¹‖_F (eq. 5).
    pub lambda_max: f64,
    pub c3: f64,
    pub c4_dyn: f64,
    pub c4_kin: f64,
    pub c5_dyn: f64,
    pub c5_kin: f64,
    pub c6: f64,
}

impl BoundEstimate {
    /// c4 of eq. (9) (with the kinematic share unless it is compensated).
    pub fn c4(&self, compensated: bool) -> f64 {
        self.c4_dyn + if compensated { 0.0 } else { self.c4_kin }
    }
    pub fn c5(&self, compensated: bool) -> f64 {
        self.c5_dyn + if compensated { 0.0 } else { self.c5_kin }
    }
}

/// Sample `model` over `region` (`count` points, seeded) and build the bounds.
pub fn estimate(
    model: &Model,
    region: &JointRegion,
    count: usize,
    safety: f64,
    mhat: MHatKind,
) -> BoundEstimate {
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
    for q in &pts {
        let b = at_point(model, q);
        agg.eig_min = agg.eig_min.min(b.eig_min);
        agg.eig_max = agg.eig_max.max(b.eig_max);
        agg.c3 = agg.c3.max(b.c3);
        agg.lambda_max = agg.lambda_max.max(b.lambda_max);
        agg.c4_dyn = agg.c4_dyn.max(b.c4_dyn);
        agg.c4_kin = agg.c4_kin.max(b.c4_kin);
        agg.c5_dyn = agg.c5_dyn.max(b.c5_dyn);
        agg.c5_kin = agg.c5_kin.max(b.c5_kin);
        agg.c6 = agg.c6.max(b.c6);
        if let MHatKind::DampedTaskInertia { eps_d } = mhat {
            damped_rho = damped_rho.max(damped_rho_at(model, q, eps_d, safety));
        }
    }
    let lambda = agg.eig_min / safety;
    let lambda_cap = agg.eig_max * safety;
    let mu = 2.0 / (lambda + lambda_cap);
    let rho = match mhat {
        MHatKind::ScaledIdentity => (lambda_cap - lambda) / (lambda_cap + lambda),
        MHatKind::DampedTaskInertia { .. } => damped_rho,
    };
    BoundEstimate {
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
    }
}

/// ρ for the damped task inertia at q (an estimate, [R]): with
/// A = J M_model⁻¹ Jᵀ and M̂ = (A + ε_d I)⁻¹, a plant whose inertia is the
/// model's divided by a scalar c ∈ [1/s, s] gives R = c A (A + ε_d I)⁻¹, whose
/// eigenvalues are c a/(a + ε_d) over the eigenvalues a of A; so
/// ‖R − I‖ = max over a and the two extreme c of |c a/(a + ε_d) − 1|. Exact
/// for a scalar mismatch within s; for a mismatch that is not a scalar
/// multiple it is an estimate, which is why `safety` should carry a margin.
pub fn damped_rho_at(model: &Model, q: &[f64], eps_d: f64, safety: f64) -> f64 {
    let m = model.mass_matrix(q);
    let minv = m.cholesky().expect("M > 0").inverse();
    let j = model.task_jacobian(q);
    let a = &j * minv * j.transpose();
    a.symmetric_eigen()
        .eigenvalues
        .iter()
        .map(|&ev| {
            let r = ev / (ev + eps_d);
            (safety * r - 1.0).abs().max((r / safety - 1.0).abs())
        })
        .fold(0.0, f64::max)
}
