//! Test oracles shared by the integration tests (each test file that needs
//! one says `mod common;`).

#![allow(dead_code)] // each test binary uses a different part

/// The 2R SCARA of robots/scara.urdf in closed form (DESIGN §1), written out
/// by hand so that no test using it depends on the model code under test.
pub mod scara {
    use nalgebra::{DVector, Matrix2, Vector2};
    use tsm_testbed::trajectory::TaskReference;

    // DESIGN §1 parameters, as written in robots/scara.urdf.
    pub const M1: f64 = 3.0;
    pub const LC1: f64 = 0.2;
    pub const I1: f64 = 0.05;
    pub const M2: f64 = 2.0;
    pub const LC2: f64 = 0.15;
    pub const I2: f64 = 0.02;
    pub const L1: f64 = 0.4;
    pub const L2: f64 = 0.3;

    pub fn mass(q: &[f64]) -> Matrix2<f64> {
        let c2 = q[1].cos();
        let m11 = I1 + I2 + M1 * LC1 * LC1 + M2 * (L1 * L1 + LC2 * LC2 + 2.0 * L1 * LC2 * c2);
        let m12 = I2 + M2 * (LC2 * LC2 + L1 * LC2 * c2);
        let m22 = I2 + M2 * LC2 * LC2;
        Matrix2::new(m11, m12, m12, m22)
    }

    /// H = [−h (2 q̇1 q̇2 + q̇2²), h q̇1²], h = m2 l1 lc2 sin q2 (G = 0).
    pub fn coriolis(q: &[f64], qd: &[f64]) -> Vector2<f64> {
        let h = M2 * L1 * LC2 * q[1].sin();
        Vector2::new(-h * (2.0 * qd[0] * qd[1] + qd[1] * qd[1]), h * qd[0] * qd[0])
    }

    pub fn position(q: &[f64]) -> Vector2<f64> {
        let (c1, s1, c12, s12) = (q[0].cos(), q[0].sin(), (q[0] + q[1]).cos(), (q[0] + q[1]).sin());
        Vector2::new(L1 * c1 + L2 * c12, L1 * s1 + L2 * s12)
    }

    pub fn jacobian(q: &[f64]) -> Matrix2<f64> {
        let (c1, s1, c12, s12) = (q[0].cos(), q[0].sin(), (q[0] + q[1]).cos(), (q[0] + q[1]).sin());
        Matrix2::new(-L1 * s1 - L2 * s12, -L2 * s12, L1 * c1 + L2 * c12, L2 * c12)
    }

    /// J̇ q̇ = −(l1 q̇1² c1 + l2 (q̇1 + q̇2)² c12, l1 q̇1² s1 + l2 (q̇1 + q̇2)² s12).
    pub fn jdot_qdot(q: &[f64], qd: &[f64]) -> Vector2<f64> {
        let (c1, s1, c12, s12) = (q[0].cos(), q[0].sin(), (q[0] + q[1]).cos(), (q[0] + q[1]).sin());
        let w12 = qd[0] + qd[1];
        -Vector2::new(
            L1 * qd[0] * qd[0] * c1 + L2 * w12 * w12 * c12,
            L1 * qd[0] * qd[0] * s1 + L2 * w12 * w12 * s12,
        )
    }

    /// Task error, its rate, and the plant's task acceleration error under τ:
    /// q̈ = M⁻¹ (τ − H), ë = J q̈ + J̇ q̇ − p̈_d.
    pub fn errors(
        q: &[f64],
        qd: &[f64],
        tau: &DVector<f64>,
        r: &TaskReference,
    ) -> (Vector2<f64>, Vector2<f64>, Vector2<f64>) {
        let v = |d: &DVector<f64>| Vector2::new(d[0], d[1]);
        let qdv = Vector2::new(qd[0], qd[1]);
        let qdd = mass(q).try_inverse().unwrap() * (v(tau) - coriolis(q, qd));
        let j = jacobian(q);
        (
            position(q) - v(&r.p),
            j * qdv - v(&r.v),
            j * qdd + jdot_qdot(q, qd) - v(&r.a),
        )
    }
}

/// The error floor a noisy sensor allows (m): the law's own `law_floor` plus
/// what the controller cannot see through the sensor, mapped to the task by
/// ‖J‖ ≤ c3 (the run's bound estimate):
/// * q̇ noise σ_q̇: a velocity error below the noise is invisible, and the
///   closed loop integrates it over its time constant 1/p (p = 8 1/s, the
///   triple pole of every shipped scenario): c3 σ_q̇ / p;
/// * q: half an encoder count Δ/2 and 3σ_q of noise per joint, √n joints:
///   c3 √n (Δ/2 + 3σ_q).
///
/// With σ_q̇ = 1e-3 rad/s, 17 bits, σ_q = 1e-5 rad and c3 = 0.63 m:
/// 2e-5 + 7.9e-5 + 4.8e-5 = 1.5e-4 m.
pub fn noise_floor(setup: &tsm_testbed::sim::closed_loop::Setup, law_floor: f64) -> f64 {
    let sp = &setup.scenario.sensor;
    let c3 = setup.bounds.as_ref().expect("finite-time").c3;
    let p = 8.0;
    let n = setup.plant_model.dof() as f64;
    let count = sp
        .counts_per_revolution
        .map_or(0.0, |c| std::f64::consts::TAU / c);
    law_floor + c3 * (sp.qd_noise / p + n.sqrt() * (0.5 * count + 3.0 * sp.q_noise))
}
