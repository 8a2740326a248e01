//! Unit-level checks of the finite-time law (DESIGN §2–§4) against
//! computations made independently in the test.

mod common;

use common::scara;
use nalgebra::{DMatrix, DVector};
use std::path::Path;
use tsm_testbed::control::bounds::{self, BoundEstimate, JointRegion, MHat};
use tsm_testbed::control::finite_time::{FHat, FiniteTimeConfig, Switching, Timing, TorqueHold};
use tsm_testbed::control::{Controller, FiniteTimeController, FiniteTimeGains, Measurement, sig};
use tsm_testbed::model::Model;
use tsm_testbed::trajectory::TaskReference;

fn scara() -> Model {
    Model::from_urdf(Path::new("robots/scara.urdf"), None).unwrap()
}

fn plain_bounds(mu: f64, rho: f64) -> BoundEstimate {
    BoundEstimate {
        safety: 1.0,
        samples: 0,
        region: JointRegion {
            lower: vec![0.0; 2],
            upper: vec![0.0; 2],
        },
        lambda: 0.0,
        lambda_cap: 0.0,
        mu,
        rho,
        lambda_max: 0.0,
        c3: 0.0,
        c4_dyn: 0.0,
        c4_kin: 0.0,
        c5_dyn: 0.0,
        c5_kin: 0.0,
        c6: 0.0,
    }
}

fn config(mhat: MHat) -> FiniteTimeConfig {
    FiniteTimeConfig {
        gains: FiniteTimeGains::triple_pole(8.0, 0.9),
        eta: 0.05,
        period: 1e-3,
        f_hat: FHat::ModelFree,
        m_hat: mhat,
        compensate_kinematics: false,
        switching: Switching::Unit,
        timing: Timing::Sample,
        torque_hold: TorqueHold::RampMean,
    }
}

fn meas(q: [f64; 2], qd: [f64; 2], qdd: [f64; 2]) -> Measurement {
    Measurement {
        q: DVector::from_row_slice(&q),
        qd: DVector::from_row_slice(&qd),
        qdd: DVector::from_row_slice(&qdd),
    }
}

#[test]
fn sig_is_signed_power() {
    let x = DVector::from_row_slice(&[-8.0, 0.0, 0.25]);
    let y = sig(&x, 1.0 / 3.0);
    assert!((y[0] + 2.0).abs() < 1e-12 && y[1] == 0.0 && (y[2] - 0.25f64.powf(1.0 / 3.0)).abs() < 1e-15);
}

/// s(0) = 0 whatever the initial error, and the law reproduces DESIGN §4 by
/// hand on the second period: s = ë₁ − ë₀ − h w₀, γ = (ρ‖p⃛_d + w‖ + W + η)/(1 − ρ)
/// with W = 0 (F̂ = 0, every c = 0, no disturbance), u = p⃛_d + w − γ s/‖s‖,
/// v̇ = Jᵀ μ u, τ = v + (h/2) v̇.
#[test]
fn law_reproduces_a_hand_computed_case() {
    let model = scara();
    let (mu, rho) = (0.8, 0.5);
    let mut c = FiniteTimeController::new(
        model.clone(),
        config(MHat::ScaledIdentity),
        plain_bounds(mu, rho),
        Box::new(|_, _| 0.0),
    );
    let r = TaskReference {
        p: DVector::from_row_slice(&[0.45, 0.2]),
        v: DVector::from_row_slice(&[0.01, -0.02]),
        a: DVector::from_row_slice(&[0.1, 0.05]),
        j: DVector::from_row_slice(&[0.3, -0.4]),
    };
    let m0 = meas([0.2, 1.4], [0.1, -0.2], [0.5, 0.3]);
    let out0 = c.update(0.0, &m0, &r);
    assert_eq!(out0.s.norm(), 0.0, "s(0) = 0");

    // Task errors at t = 0 and h, from the closed-form SCARA kinematics (tests/common).
    let task = |m: &Measurement| {
        let (q, qd) = (m.q.as_slice(), m.qd.as_slice());
        let d = |x: nalgebra::Vector2<f64>| DVector::from_column_slice(x.as_slice());
        let j2 = scara::jacobian(q);
        let j = DMatrix::from_iterator(2, 2, j2.iter().copied());
        let pd = &j * &m.qd;
        let pdd = &j * &m.qdd + d(scara::jdot_qdot(q, qd));
        (d(scara::position(q)) - &r.p, pd - &r.v, pdd - &r.a, j)
    };
    let (a1, a2, a3) = (0.75, 0.9 / 1.1, 0.9);
    let w_of = |e: &DVector<f64>, ed: &DVector<f64>, edd: &DVector<f64>| {
        DVector::from_fn(2, |i, _| {
            let sg = |x: f64, a: f64| x.abs().powf(a) * x.signum();
            -512.0 * sg(e[i], a1) - 192.0 * sg(ed[i], a2) - 24.0 * sg(edd[i], a3)
        })
    };
    let (e0, ed0, edd0, j0) = task(&m0);
    let w0 = w_of(&e0, &ed0, &edd0);
    // First period: s = 0 → u = p⃛_d + w, v(0) = ID_model(q, q̇, q̈).
    let v0 = model.inverse_dynamics(m0.q.as_slice(), m0.qd.as_slice(), m0.qdd.as_slice());
    let vdot0 = j0.transpose() * (&r.j + &w0) * mu;
    assert!((&out0.tau - (&v0 + &vdot0 * 0.5e-3)).norm() < 1e-12);

    let m1 = meas([0.2001, 1.3998], [0.11, -0.21], [0.7, 0.1]);
    let out1 = c.update(1e-3, &m1, &r);
    let (e1, ed1, edd1, j1) = task(&m1);
    let s1 = &edd1 - &edd0 - &w0 * 1e-3;
    assert!((&out1.s - &s1).norm() < 1e-12, "{} vs {}", out1.s, s1);
    let w1 = w_of(&e1, &ed1, &edd1);
    let feed = &r.j + &w1;
    let gamma = (rho * feed.norm() + 0.05) / (1.0 - rho);
    assert!((out1.gamma - gamma).abs() < 1e-12 * gamma);
    let u = feed - &s1 / s1.norm() * gamma;
    let v1 = &v0 + &vdot0 * 1e-3;
    let vdot1 = j1.transpose() * u * mu;
    assert!(
        (&out1.tau - (&v1 + &vdot1 * 0.5e-3)).norm() < 1e-12,
        "{} vs {}",
        out1.tau,
        v1 + vdot1 * 0.5e-3
    );
}

/// The default path (M̂ = μ I) inverts neither J nor J M⁻¹ Jᵀ: at an exactly
/// singular configuration (q2 = 0, det J = 0) it returns finite torques,
/// while the damped task-space option with ε_d = 0 must invert a singular matrix.
#[test]
fn default_path_needs_no_inverse_of_j() {
    let model = scara();
    assert!(model.task_jacobian(&[0.3, 0.0]).determinant().abs() < 1e-15);
    let mut c = FiniteTimeController::new(
        model.clone(),
        config(MHat::ScaledIdentity),
        plain_bounds(0.8, 0.5),
        Box::new(|_, _| 0.0),
    );
    let r = TaskReference::at_rest(DVector::from_row_slice(&[0.65, 0.2]));
    for k in 0..3 {
        let out = c.update(k as f64 * 1e-3, &meas([0.3, 0.0], [0.0, 0.0], [0.0, 0.0]), &r);
        assert!(out.tau.iter().all(|v| v.is_finite()), "{}", out.tau);
    }
    let undamped = FiniteTimeController::new(
        model,
        config(MHat::DampedTaskInertia { eps_d: 0.0 }),
        plain_bounds(0.8, 0.5),
        Box::new(|_, _| 0.0),
    );
    let j = undamped_j();
    let result = undamped.m_hat(&[0.3, 0.0], &j);
    assert!(
        result.is_err() || result.unwrap().iter().any(|v| !v.is_finite() || v.abs() > 1e12),
        "(J M⁻¹ Jᵀ)⁻¹ at a singular J is not finite"
    );
}

fn undamped_j() -> DMatrix<f64> {
    scara().task_jacobian(&[0.3, 0.0])
}

/// The sampled estimate agrees with a brute-force dense grid over the same
/// region (the SCARA's quantities depend on q2 only, so a 400-point grid in q2
/// is dense): within 1 % for every bound.
#[test]
fn bound_estimator_agrees_with_dense_sampling() {
    let model = scara();
    let region = JointRegion {
        lower: vec![-0.5, 0.6],
        upper: vec![0.8, 2.2],
    };
    let est = bounds::estimate(&model, &region, 400, 1.0, MHat::ScaledIdentity).unwrap();
    let (mut lo, mut hi, mut c3, mut lmax) = (f64::INFINITY, 0.0f64, 0.0f64, 0.0f64);
    let (mut c4d, mut c4k, mut c5d, mut c5k) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for i in 0..=400 {
        let q2 = 0.6 + 1.6 * i as f64 / 400.0;
        let q = [0.1, q2];
        // Independent pieces: eigenvalues of J M⁻¹ Jᵀ from the closed form's 2 × 2 algebra.
        let m = model.mass_matrix(&q);
        let minv = m.try_inverse().unwrap();
        let j = model.task_jacobian(&q);
        let a = &j * &minv * j.transpose();
        let (tr, det) = (a[(0, 0)] + a[(1, 1)], a.determinant());
        let disc = (tr * tr / 4.0 - det).sqrt();
        lo = lo.min(tr / 2.0 - disc);
        hi = hi.max(tr / 2.0 + disc);
        c3 = c3.max(j.norm());
        lmax = lmax.max(minv.norm());
        let pb = bounds::at_point(&model, &q).expect("M > 0");
        c4d = c4d.max(pb.c4_dyn);
        c4k = c4k.max(pb.c4_kin);
        c5d = c5d.max(pb.c5_dyn);
        c5k = c5k.max(pb.c5_kin);
    }
    let close = |a: f64, b: f64| (a - b).abs() <= 0.01 * b.abs();
    assert!(close(est.lambda, lo), "λ {} vs {lo}", est.lambda);
    assert!(close(est.lambda_cap, hi), "Λ {} vs {hi}", est.lambda_cap);
    assert!(close(est.c3, c3) && close(est.lambda_max, lmax));
    // Dynamic and kinematic shares are bounded separately (so either can be dropped).
    assert!(
        close(est.c4_dyn, c4d) && close(est.c4_kin, c4k),
        "c4 {} {} vs {c4d} {c4k}",
        est.c4_dyn,
        est.c4_kin
    );
    assert!(
        close(est.c5_dyn, c5d) && close(est.c5_kin, c5k),
        "c5 {} {} vs {c5d} {c5k}",
        est.c5_dyn,
        est.c5_kin
    );
    assert!((est.mu - 2.0 / (est.lambda + est.lambda_cap)).abs() < 1e-15);
    assert!((est.rho - (est.lambda_cap - est.lambda) / (est.lambda_cap + est.lambda)).abs() < 1e-15);
}

/// ‖∂J/∂q‖ and ‖∂²J/∂q²‖ inside c4, c5 against finite differences of J.
#[test]
fn jacobian_derivative_norms_match_finite_differences() {
    let model = scara();
    let q = [0.4, 1.1];
    let pb = bounds::at_point(&model, &q).expect("M > 0");
    let h = 1e-5;
    let mut dj2 = 0.0;
    let mut ddj2 = 0.0;
    for k in 0..2 {
        let mut qp = q;
        let mut qm = q;
        qp[k] += h;
        qm[k] -= h;
        let d = (model.task_jacobian(&qp) - model.task_jacobian(&qm)) / (2.0 * h);
        dj2 += d.norm_squared();
        for l in 0..2 {
            let f = |dq: [f64; 2]| model.task_jacobian(&[q[0] + dq[0], q[1] + dq[1]]);
            let mut ek = [0.0; 2];
            let mut el = [0.0; 2];
            ek[k] = h * 10.0;
            el[l] = h * 10.0;
            let pp = f([ek[0] + el[0], ek[1] + el[1]]);
            let pm = f([ek[0] - el[0], ek[1] - el[1]]);
            let mp = f([-ek[0] + el[0], -ek[1] + el[1]]);
            let mm = f([-ek[0] - el[0], -ek[1] - el[1]]);
            let dd = (pp - pm - mp + mm) / (4.0 * 1e-8);
            ddj2 += dd.norm_squared();
        }
    }
    assert!((pb.c4_kin - 3.0 * dj2.sqrt()).abs() < 1e-8);
    assert!(
        (pb.c5_kin - ddj2.sqrt()).abs() < 1e-5 * ddj2.sqrt(),
        "{} vs {}",
        pb.c5_kin,
        ddj2.sqrt()
    );
}

/// K = 2 J̇ q̈ + J̈ q̇ from the closed-form SCARA position alone: the third
/// derivative of p(q + q̇ t + q̈ t²/2) at t = 0 by a central finite difference.
fn known_jerk_by_finite_difference(m: &Measurement) -> DVector<f64> {
    let at = |t: f64| {
        let q: Vec<f64> = (0..2)
            .map(|i| m.q[i] + m.qd[i] * t + 0.5 * m.qdd[i] * t * t)
            .collect();
        scara::position(&q)
    };
    let d = 1e-3;
    let third = (at(2.0 * d) - at(d) * 2.0 + at(-d) * 2.0 - at(-2.0 * d)) / (2.0 * d * d * d);
    DVector::from_column_slice(third.as_slice())
}

/// Issue 8 §2: with the kinematic compensation the applied feed is
/// p⃛_d + w − K, and γ must bound (R − I) times that, not ‖p⃛_d + w‖; and the
/// implicit switching term (DESIGN §8) inside the ball is −s/h, the torque
/// held the ramp's end v + h v̇. Checked by hand on the second period.
#[test]
fn gamma_uses_the_applied_feed_and_the_implicit_term_is_the_projection() {
    let model = scara();
    let (mu, rho, h) = (0.8, 0.5, 1e-3);
    let mut cfg = config(MHat::ScaledIdentity);
    cfg.compensate_kinematics = true;
    cfg.switching = Switching::Implicit;
    cfg.torque_hold = TorqueHold::RampEnd;
    let mut c = FiniteTimeController::new(model.clone(), cfg, plain_bounds(mu, rho), Box::new(|_, _| 0.0));
    let r = TaskReference {
        p: DVector::from_row_slice(&[0.45, 0.2]),
        v: DVector::from_row_slice(&[0.01, -0.02]),
        a: DVector::from_row_slice(&[0.1, 0.05]),
        j: DVector::from_row_slice(&[0.3, -0.4]),
    };
    let m0 = meas([0.2, 1.4], [1.0, -2.0], [5.0, 3.0]);
    let m1 = meas([0.201, 1.398], [1.005, -1.997], [5.2, 2.9]);
    let out0 = c.update(0.0, &m0, &r);
    let out1 = c.update(h, &m1, &r);
    let task = |m: &Measurement| {
        let (q, qd) = (m.q.as_slice(), m.qd.as_slice());
        let d = |x: nalgebra::Vector2<f64>| DVector::from_column_slice(x.as_slice());
        let j = DMatrix::from_iterator(2, 2, scara::jacobian(q).iter().copied());
        let pdd = &j * &m.qdd + d(scara::jdot_qdot(q, qd));
        (d(scara::position(q)) - &r.p, &j * &m.qd - &r.v, pdd - &r.a, j)
    };
    let w_of = |e: &DVector<f64>, ed: &DVector<f64>, edd: &DVector<f64>| {
        DVector::from_fn(2, |i, _| {
            let sg = |x: f64, a: f64| x.abs().powf(a) * x.signum();
            -512.0 * sg(e[i], 0.75) - 192.0 * sg(ed[i], 0.9 / 1.1) - 24.0 * sg(edd[i], 0.9)
        })
    };
    let (e0, ed0, edd0, j0) = task(&m0);
    let (e1, ed1, edd1, j1) = task(&m1);
    let (w0, w1) = (w_of(&e0, &ed0, &edd0), w_of(&e1, &ed1, &edd1));
    let feed1 = &r.j + &w1 - known_jerk_by_finite_difference(&m1);
    let gamma = (rho * feed1.norm() + 0.05) / (1.0 - rho);
    assert!(
        (out1.gamma - gamma).abs() <= 1e-6 * gamma,
        "γ {} vs {gamma}",
        out1.gamma
    );
    let unapplied = (rho * (&r.j + &w1).norm() + 0.05) / (1.0 - rho);
    assert!(
        (unapplied - gamma).abs() > 1e-3 * gamma,
        "the case must tell the two apart"
    );
    // Torque: v(0) = ID, v̇0 with s = 0, then v̇1 with the projection.
    let v0 = model.inverse_dynamics(m0.q.as_slice(), m0.qd.as_slice(), m0.qdd.as_slice());
    let vdot0 = j0.transpose() * (&r.j + &w0 - known_jerk_by_finite_difference(&m0)) * mu;
    assert!((&out0.tau - (&v0 + &vdot0 * h)).norm() < 1e-6);
    let s1 = &edd1 - &edd0 - &w0 * h;
    let u_s = if s1.norm() <= gamma * h {
        -&s1 / h
    } else {
        -&s1 * (gamma / s1.norm())
    };
    let vdot1 = j1.transpose() * (feed1 + u_s) * mu;
    let expected = &v0 + &vdot0 * h + vdot1 * h;
    assert!(
        (&out1.tau - &expected).norm() < 1e-6,
        "{} vs {expected}",
        out1.tau
    );
}

/// Issue 8 §2: the damped task inertia with ε_d = 0 at an exactly singular J
/// is a fault with a NaN torque (the loop's failed status), not a panic.
#[test]
fn undamped_task_inertia_at_a_singular_j_is_a_fault_not_a_panic() {
    let mut c = FiniteTimeController::new(
        scara(),
        config(MHat::DampedTaskInertia { eps_d: 0.0 }),
        plain_bounds(0.8, 0.5),
        Box::new(|_, _| 0.0),
    );
    let r = TaskReference::at_rest(DVector::from_row_slice(&[0.7, 0.0]));
    let out = c.update(0.0, &meas([0.0, 0.0], [0.0, 0.0], [0.0, 0.0]), &r);
    assert!(out.tau.iter().all(|v| v.is_nan()), "{}", out.tau);
    let why = c.fault().expect("a fault");
    assert!(why.contains("singular") && why.contains("ε_d"), "{why}");
}

/// Issue 8 §2: a bound region through det J = 0 is not accepted on the
/// strength of samples that miss q2 = 0 (det J changes sign in it): μ I gets
/// λ = 0, ρ = 1; the undamped task inertia is refused naming ε_d; the
/// damped one gets ρ = 1 as well (at the singular point R = c a/(a + ε_d)
/// = 0, so ‖R − I‖ = 1), at any sample count — the samples near q2 = 0 alone
/// gave 0.9897 at 50 and 0.9999992 at 4000. And a non-finite value at a
/// sample is an error naming that sample.
#[test]
fn bound_estimate_sees_a_singular_region_and_names_a_nan_sample() {
    let model = scara();
    let through = JointRegion {
        lower: vec![-0.2, -0.3],
        upper: vec![0.2, 0.5],
    };
    let est = bounds::estimate(&model, &through, 400, 1.4, MHat::ScaledIdentity).unwrap();
    assert_eq!(est.lambda, 0.0);
    assert!(est.rho >= 1.0, "ρ = {}", est.rho);
    let e = bounds::estimate(&model, &through, 400, 1.4, MHat::DampedTaskInertia { eps_d: 0.0 }).unwrap_err();
    assert!(e.field.contains("eps_d") && e.problem.contains("det J"), "{e}");
    for samples in [50, 400, 4000] {
        let damped = bounds::estimate(
            &model,
            &through,
            samples,
            1.4,
            MHat::DampedTaskInertia { eps_d: 0.01 },
        )
        .unwrap();
        assert_eq!(damped.rho, 1.0, "{samples} samples");
    }
    // The closed form at q2 = 0 itself, with the scalar mismatch s = 1.4:
    // the eigenvalue a = 0 of J M⁻¹ Jᵀ gives |s·0 − 1| = 1.
    // (a is 0 to rounding: |a| ~ 1e-15 there.)
    let at_singular = bounds::damped_rho_at(&model, &[0.1, 0.0], 0.01, 1.4);
    assert!((at_singular - 1.0).abs() < 1e-12, "{at_singular}");
    let nan = JointRegion {
        lower: vec![0.0, f64::NAN],
        upper: vec![0.2, 1.0],
    };
    let e = bounds::estimate(&model, &nan, 20, 1.4, MHat::ScaledIdentity).unwrap_err();
    assert!(e.problem.contains("NaN") && e.problem.contains("q = ["), "{e}");
}

/// The averaging length of `implicit_averaged` keeps the discrete loop of s
/// stable for every eigenvalue r ≤ 1 + ρ of R that the bound allows; the raw
/// one-step estimate (N = 1) is not, beyond r = 4/3. Checked by iterating the
/// loop itself (s_k+1 = s_k + h(Δ + r u_s), u_s = −s/h − Δ̂, hΔ̂ += s/N, Δ = 0)
/// rather than its characteristic polynomial.
#[test]
fn averaged_drift_estimate_keeps_the_sliding_loop_stable_under_the_bound() {
    use tsm_testbed::control::finite_time::drift_periods;
    let settles = |r: f64, n: f64| {
        let (mut s, mut x) = (1.0f64, 0.0f64);
        for _ in 0..2000 {
            x += s / n;
            s = (1.0 - r) * s - r * x;
        }
        s.abs() < 1e-6
    };
    for rho in [0.1, 0.39, 0.6, 0.74, 0.9, 0.97] {
        let n = drift_periods(4.0, rho);
        assert!(n >= 4.0);
        for k in 0..=20 {
            let r = (1.0 - rho) + 2.0 * rho * k as f64 / 20.0;
            assert!(settles(r, n), "ρ = {rho}, r = {r}, N = {n}");
        }
    }
    assert!(
        settles(1.3, 1.0) && !settles(1.4, 1.0),
        "raw estimate: stable only for r < 4/3"
    );
}

/// The `[controller]` options are one tagged enum each: a wrong value names
/// the field and lists what is accepted; a bad number inside an option names
/// its full path.
#[test]
fn controller_option_errors_name_the_field() {
    let base = std::fs::read_to_string("scenarios/default.toml").unwrap();
    let with = |line: &str| base.replacen("poles = 8 ", &format!("{line}\npoles = 8 "), 1);
    let err = |line: &str| tsm_testbed::scenario::Scenario::parse(&with(line)).unwrap_err();
    let e = err("switching = \"magic\"");
    assert_eq!(e.field, "controller.switching", "{e}");
    assert!(
        e.problem.contains("magic")
            && e.problem.contains("implicit_averaged")
            && e.problem.contains("[controller]"),
        "{e}"
    );
    let e = err("m_hat = { damped_task_inertia = { eps_d = -1.0 } }");
    assert_eq!(e.field, "controller.m_hat.damped_task_inertia.eps_d", "{e}");
    let e = err("switching = { implicit_averaged = 0.5 }");
    assert_eq!(e.field, "controller.switching.implicit_averaged", "{e}");
    let e = err("switching = { boundary_layer = 0.0 }");
    assert_eq!(e.field, "controller.switching.boundary_layer", "{e}");
    let e = err("preset = \"fast\"");
    assert!(
        e.problem.contains("recommended") && e.problem.contains("paper"),
        "{e}"
    );
    // The bare table is the recommended preset; `preset = "paper"` the paper's law.
    let ok = |line: &str| tsm_testbed::scenario::Scenario::parse(&with(line)).unwrap();
    let rec = ok("").finite_time_config().unwrap();
    assert_eq!(rec.switching, Switching::ImplicitAveraged(4.0));
    assert_eq!(
        (rec.timing, rec.torque_hold),
        (Timing::MidPeriod, TorqueHold::RampEnd)
    );
    assert_eq!(rec.m_hat, MHat::DampedTaskInertia { eps_d: 0.01 });
    assert!(rec.compensate_kinematics);
    let paper = ok("preset = \"paper\"").finite_time_config().unwrap();
    assert_eq!(paper.switching, Switching::Unit);
    assert_eq!(
        (paper.timing, paper.torque_hold),
        (Timing::Sample, TorqueHold::RampMean)
    );
    assert_eq!(paper.m_hat, MHat::ScaledIdentity);
    assert!(!paper.compensate_kinematics);
    // An option over a preset.
    let mixed = ok("preset = \"paper\"\nswitching = \"implicit\"")
        .finite_time_config()
        .unwrap();
    assert_eq!(
        (mixed.switching, mixed.m_hat),
        (Switching::Implicit, MHat::ScaledIdentity)
    );
}

/// The tester's scenario r.toml (a circle, 1 s) with `poles` and `alpha`.
fn circle_with(poles: f64, alpha: f64) -> tsm_testbed::scenario::Scenario {
    let text = format!(
        "name = \"r\"\nduration = 1.0\n[plant]\nurdf = \"robots/scara.urdf\"\n\
         [trajectory]\nkind = \"circle\"\ncenter = [0.35, 0.25]\nradius = 0.1\nperiod = 4.0\n\
         [initial]\ntask_offset = [0.03, -0.02]\nq_seed = [0.0, 1.5]\n\
         [controller]\nkind = \"finite_time\"\npoles = {poles}\nalpha = {alpha}\n"
    );
    tsm_testbed::scenario::Scenario::parse(&text).unwrap()
}

/// The refusal of α at too fast poles suggests slower ones, and entering the
/// suggestion is accepted: it printed "converges up to poles ≈ 7" at α = 0.7
/// (the 2 % edge rounded to the nearest integer), where 6.9 is refused. The
/// suggestion is also close to the edge, found here by an independent scan of
/// the bare chain down from the refused pole in steps of 1 %: no further than
/// 10 % below the largest pole the scan finds passing, and below the grid
/// point above it, which fails. At α = 0.6 the passing poles are scattered
/// (the chain settles only near the end of the check's horizon, so poles a
/// few % apart pass and fail), there is no edge to be near: only that the
/// suggestion passes, and is slower, is asserted there.
#[test]
fn the_suggested_slower_poles_pass_the_check_that_refused_the_faster_ones() {
    use tsm_testbed::sim::closed_loop::Setup;
    let passes = |p: f64, alpha: f64| {
        let g = FiniteTimeGains::triple_pole(p, alpha);
        g.check_chain(0.05, g.chain_horizon()).converged
    };
    for (alpha, refused, scattered) in [
        (0.6, 8.0, true),
        (0.65, 5.0, false),
        (0.7, 6.9, false),
        (0.7, 8.0, false),
        (0.8, 20.0, false),
        (0.9, 200.0, false),
    ] {
        let e = Setup::new(&circle_with(refused, alpha))
            .err()
            .unwrap_or_else(|| panic!("α = {alpha}, poles = {refused} is accepted"));
        assert_eq!(e.field, "controller.alpha", "{e}");
        // The number after "converges … poles", whatever the words between.
        let tail = e
            .fix
            .split_once("converges")
            .and_then(|(_, t)| t.split_once("poles"))
            .map(|(_, t)| t.trim_start_matches(|c: char| !c.is_ascii_digit()))
            .unwrap_or_else(|| panic!("α = {alpha}: no poles in the fix: {e}"));
        let text: String = tail
            .chars()
            .take_while(|c| c.is_ascii_digit() || *c == '.')
            .collect();
        let suggested: f64 = text
            .parse()
            .unwrap_or_else(|_| panic!("α = {alpha}: {text:?} in {e}"));
        assert!(suggested > 0.0 && suggested < refused, "α = {alpha}: {suggested}");
        // At most three significant digits: a number to type, not the edge's bits.
        assert!(
            text.trim_start_matches(['0', '.']).replace('.', "").len() <= 3,
            "{text}"
        );
        if let Err(e) = Setup::new(&circle_with(suggested, alpha)) {
            panic!("α = {alpha}: the suggested poles = {suggested} are refused: {e}");
        }
        assert!(passes(suggested, alpha), "α = {alpha}, poles = {suggested}");
        if scattered {
            continue;
        }
        let mut p = refused;
        while !passes(p, alpha) {
            p /= 1.01;
            assert!(p > 0.1 * refused, "α = {alpha}: nothing passes down to {p}");
        }
        let edge = p;
        assert!(
            suggested >= 0.9 * edge && suggested < edge * 1.01,
            "α = {alpha}: suggested {suggested}, the scan's largest passing pole {edge}"
        );
    }
}
