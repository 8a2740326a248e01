//! The robustness matrix (DESIGN §5; scenarios/robustness/): every scenario on
//! the engine plant, each with asserted bounds on the error floor (max ‖e‖ over
//! [2 s, end]), the convergence time T(1e-4) and the largest torque step
//! (max |Δτ| per step after 0.5 s, relative to max |τ|); the two scenarios
//! that fail on purpose must say so in their status instead of a floor.
//!
//! Where the bounds come from:
//! * **targets** — floor ≤ 2e-5 m, T(1e-4) ≤ 1.5 s, |Δτ| ≤ 2 % of max |τ|:
//!   the DESIGN/issue acceptance numbers, asserted wherever they hold. They
//!   hold for model mismatch, payloads, friction, every force and the
//!   near-singular path, with the period and boundary layer each scenario
//!   states (its comments say why: the stated bound sets γ, and the
//!   discrete-time band of s, of order γh, sets the floor).
//! * **noise floor** — with sensor noise the floor is the noise's, not the
//!   law's ([`noise_floor`]).
//! * **regression bounds** — measured value × a stated margin, only where no
//!   single physical quantity gives a sharper statement; each says so.
//!
//! Measured values (engine plant, rapier3d-f64 0.36.1) are in
//! docs/robustness.md, produced by `tsm-testbed robustness`.

use std::path::Path;
use tsm_testbed::scenario::{PlantKind, Scenario};
use tsm_testbed::sim::closed_loop::{self, RunLog, Setup};
use tsm_testbed::sim::metrics::Metrics;
use tsm_testbed::sim::status::{Failure, RunStatus};

/// The DESIGN/issue targets.
const FLOOR: f64 = 2e-5;
const T_1E4: f64 = 1.5;
const DTAU: f64 = 0.02;

struct Run {
    setup: Setup,
    log: RunLog,
    m: Metrics,
    status: RunStatus,
}

fn run(name: &str) -> Run {
    let sc = Scenario::load(Path::new(&format!("scenarios/robustness/{name}.toml"))).unwrap();
    assert_eq!(
        sc.plant.kind,
        PlantKind::Engine,
        "{name}: the matrix runs on the engine plant"
    );
    let (setup, run, log) = closed_loop::record(&sc).unwrap();
    // The verdict computed online equals the one computed again from the rows.
    assert_eq!(RunStatus::of(&setup, &log), run.status, "{name}");
    let (m, status) = (run.metrics, run.status);
    Run {
        setup,
        log,
        m,
        status,
    }
}

impl Run {
    fn t(&self, eps: f64) -> Option<f64> {
        let all = self.m.convergence_time.all();
        all.iter().find(|(e, _)| *e == eps).expect("an ε of EPSILONS").1
    }

    /// Status ok and the three bounds.
    fn assert_within(&self, name: &str, floor: f64, t4: f64, dtau: f64) {
        assert!(self.status.is_ok(), "{name}: {}", self.status.text());
        let t = self.t(1e-4).unwrap_or(f64::INFINITY);
        assert!(
            self.m.max_error_after_2s <= floor,
            "{name}: floor {:.3e} m > {floor:.3e} m",
            self.m.max_error_after_2s
        );
        assert!(t <= t4, "{name}: T(1e-4) = {t} s > {t4} s");
        assert!(
            self.m.dtau_ratio <= dtau,
            "{name}: max |Δτ| = {:.2} % of max |τ| > {:.2} %",
            100.0 * self.m.dtau_ratio,
            100.0 * dtau
        );
    }

    fn assert_targets(&self, name: &str) {
        self.assert_within(name, FLOOR, T_1E4, DTAU);
    }
}

/// The floor a noisy sensor allows: the law's own (the 2e-5 m target) plus
/// what the controller cannot see through the sensor, mapped to the task by
/// ‖J‖ ≤ c3 (the bound estimate's):
/// * q̇ noise σ_q̇: a velocity error below the noise is invisible, and the
///   closed loop integrates it over its time constant 1/p (p = 8 1/s, the
///   triple pole): c3 σ_q̇ / p;
/// * q: half an encoder count Δ/2 and 3σ_q of noise per joint, √n joints:
///   c3 √n (Δ/2 + 3σ_q).
///
/// With the scenarios' sensor (σ_q̇ = 1e-3 rad/s, 17 bits, σ_q = 1e-5 rad) and
/// c3 = 0.63 m: 2e-5 + 7.9e-5 + 4.8e-5 = 1.5e-4 m.
fn noise_floor(r: &Run) -> f64 {
    let sp = &r.setup.scenario.sensor;
    let c3 = r.setup.bounds.as_ref().expect("finite-time").c3;
    let p = 8.0;
    let n = r.setup.plant_model.dof() as f64;
    let count = sp
        .counts_per_revolution
        .map_or(0.0, |c| std::f64::consts::TAU / c);
    FLOOR + c3 * (sp.qd_noise / p + n.sqrt() * (0.5 * count + 3.0 * sp.q_noise))
}

// --- Model mismatch: targets -------------------------------------------------

#[test]
fn payload_unknown_meets_targets() {
    run("payload_unknown").assert_targets("payload_unknown");
}

#[test]
fn model_minus30_meets_targets() {
    run("model_minus30").assert_targets("model_minus30");
}

#[test]
fn model_plus30_meets_targets() {
    run("model_plus30").assert_targets("model_plus30");
}

/// The payload ramp reaches the plant (the tool body ends 0.5 kg heavier)
/// and the targets hold through it.
#[test]
fn payload_change_meets_targets() {
    let r = run("payload_change");
    r.assert_targets("payload_change");
    let added = r.setup.disturbances.payload_inertias(r.setup.scenario.duration)[0]
        .1
        .mass
        - r.setup.plant_model.chain.links[1].inertia.mass;
    assert!((added - 0.5).abs() < 1e-12);
}

// --- Friction and forces: targets --------------------------------------------

#[test]
fn viscous_friction_meets_targets() {
    run("viscous_friction").assert_targets("viscous_friction");
}

#[test]
fn coulomb_friction_meets_targets() {
    run("coulomb_friction").assert_targets("coulomb_friction");
}

#[test]
fn tool_sinusoid_meets_targets() {
    run("tool_sinusoid").assert_targets("tool_sinusoid");
}

/// The force grows without bound (8 N at 4 s) and so does its stated bound;
/// the law keeps up (the targets hold), with α0 growing as |F(t)| does.
#[test]
fn growing_force_meets_targets() {
    let r = run("growing_force");
    r.assert_targets("growing_force");
    let a0 = |t: f64| {
        let k = (t / r.setup.scenario.plant.dt).round() as usize;
        r.log.rows[k].alpha0
    };
    assert!(a0(3.5) > 3.0 * a0(1.0), "α0 {} → {}", a0(1.0), a0(3.5));
}

#[test]
fn drag_meets_targets() {
    run("drag").assert_targets("drag");
}

#[test]
fn pulse_meets_targets() {
    run("pulse").assert_targets("pulse");
}

#[test]
fn random_force_meets_targets() {
    run("random_force").assert_targets("random_force");
}

// --- The near-singular stretched arm: targets --------------------------------

/// Near q2 = 0 (down to 0.153 rad, det J at 15 % of its maximum) the law,
/// which inverts no Jacobian, stays finite and meets the targets, with the
/// joint region stated in the scenario (ρ = 0.66); a region through q2 = 0
/// is refused before the run.
#[test]
fn near_singular_meets_targets() {
    let r = run("near_singular");
    r.assert_targets("near_singular");
    let q2_min = r.log.rows.iter().map(|x| x.q[1]).fold(f64::INFINITY, f64::min);
    assert!(
        (0.13..0.17).contains(&q2_min),
        "q2 down to {q2_min} rad: not near the singularity"
    );
    assert!(
        r.setup.bounds.as_ref().expect("finite-time").rho < 0.75,
        "ρ = {}",
        r.setup.bounds.as_ref().expect("finite-time").rho
    );
    // Through the singularity is refused: a region reaching q2 = 0 has λ = 0, ρ = 1.
    let mut through = r.setup.scenario.clone();
    through.bounds.region_lower = Some(vec![-0.25, 0.0]);
    let e = closed_loop::Setup::new(&through)
        .err()
        .expect("ρ = 1 must be refused");
    assert_eq!(e.field, "bounds.rho", "{e}");
}

// --- Sensor noise: the noise's floor ------------------------------------------

/// Floor: [`noise_floor`] (1.5e-4 m; measured 2.6e-5 m). T(1e-4) and |Δτ|:
/// the targets, which hold (the noise is far below 1e-4 m in the task).
#[test]
fn sensor_noise_is_within_its_noise_floor() {
    let r = run("sensor_noise");
    r.assert_within("sensor_noise", noise_floor(&r), T_1E4, DTAU);
    // The true error is what is measured, not the controller's noisy view.
    let row = r.log.rows.last().unwrap();
    assert_ne!(row.q_meas, row.q);
}

// --- Everything at once -------------------------------------------------------

/// Floor: the noise floor (the same sensor; the disturbances are rejected —
/// the status is ok, so sliding held). T(1e-4): the target. |Δτ|: a
/// regression bound, 11 % = the measured 7.3 % × 1.5. The torque steps here
/// are the q̈ noise passed through the boundary layer's gain γ/δ (γ up to
/// ≈ 4000 m/s³): of order h (γ/δ) 4 c3 σ_q̈ ‖Jᵀ M̂‖ ≈ 1 N·m, i.e. up to ≈ 15 %
/// of max |τ| — an estimate, not a bound, hence the regression margin.
#[test]
fn everything_at_once_is_within_its_noise_floor() {
    let r = run("everything");
    r.assert_within("everything", noise_floor(&r), T_1E4, 0.11);
}

// --- Deliberate failures: the status says so ---------------------------------

/// The sinusoid's bound understated 50×: sliding is lost right away (the
/// force rises from t = 0), the status says so, and no floor is reported.
/// For contrast, the same force with its true bound (tool_sinusoid) is ok.
#[test]
fn understated_bound_reports_sliding_lost() {
    let r = run("understated_bound");
    let f = r.status.failures.first().expect("must fail");
    match f {
        Failure::SlidingLost { t, .. } => assert!(*t < 0.5, "lost only at {t} s"),
        other => panic!("expected sliding lost, got {other}"),
    }
    let text = r.status.text();
    assert!(
        text.contains("sliding lost at t = ") && text.contains("exceeded its stated bound α1"),
        "{text}"
    );
    assert_eq!(r.status.label(), "sliding lost");
    // Physically: the error is far above any floor.
    assert!(r.m.max_error_after_2s > 1e-3, "{}", r.m.max_error_after_2s);
}

/// The bound overstated 10×: γ ≈ 5300 m/s³ at 1 kHz, the band of s is too
/// wide for the gains, ‖e‖ never settles below 1e-3 m — "no convergence",
/// with torque steps of the order of the torque itself (chattering).
#[test]
fn overstated_bound_reports_no_convergence() {
    let r = run("overstated_bound");
    assert!(
        matches!(r.status.failures.as_slice(), [Failure::NoConvergence { .. }]),
        "{}",
        r.status.text()
    );
    assert!(r.t(1e-3).is_none());
    assert!(r.m.dtau_ratio > 0.2, "Δτ {}", r.m.dtau_ratio);
}

/// Every scenario in the directory has its test above.
#[test]
fn every_scenario_has_a_test() {
    let tested = [
        "coulomb_friction",
        "drag",
        "everything",
        "growing_force",
        "model_minus30",
        "model_plus30",
        "near_singular",
        "overstated_bound",
        "payload_change",
        "payload_unknown",
        "pulse",
        "random_force",
        "sensor_noise",
        "tool_sinusoid",
        "understated_bound",
        "viscous_friction",
    ];
    let files = tsm_testbed::report::robustness::scenario_files(Path::new("scenarios/robustness")).unwrap();
    let names: Vec<String> = files
        .iter()
        .map(|f| f.file_stem().unwrap().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names, tested);
}
