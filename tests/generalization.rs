//! The generalization suite (issue 12; scenarios/generalization/): every
//! scenario has the bare controller table (`kind`, `poles`) and the default
//! period 1 ms, on the engine plant. Each row must meet the targets — status
//! ok, floor (max ‖e‖ over [2 s, end]) ≤ 2e-5 m, or the noise floor
//! [`common::noise_floor`] for a noisy sensor, T(1e-4) ≤ 1.5 s from a start
//! 3–4 cm off the path, torque steps ≤ 2 % of max |τ| after 0.5 s — except
//! the rows in [`MISSES`], which stay in the suite with the measured reason
//! and a regression bound (measured × 1.5) on the target they miss.

mod common;

use std::path::Path;
use tsm_testbed::scenario::{ControllerSpec, Scenario};
use tsm_testbed::sim::closed_loop;

const FLOOR: f64 = 2e-5;
const T_1E4: f64 = 1.5;
const DTAU: f64 = 0.02;

/// Which target a marked row misses.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Target {
    Floor,
    Convergence,
    TorqueStep,
}

/// The rows that miss a target: (scenario, target, regression bound, reason).
/// The floors of the fast paths are the engine's, not the law's: the same
/// rows on the analytic plant (RK4) have floors of 1e-7…1.4e-6 m, and on the
/// engine at 16 substeps instead of 4 the floor falls ≈ 4× (first order in
/// dt/substeps: the engine's q and q̇ disagree by O(h/substeps), DESIGN §6).
/// The torque-step miss is sensor noise: inside the ball the implicit term
/// is −s̃/h, so each step is Jᵀ M̂ s̃, the noise of s times the task inertia.
const MISSES: &[(&str, Target, f64, &str)] = &[
    (
        "scara_circle_4x",
        Target::Floor,
        1.3e-4,
        "engine: 8.5e-5 m; analytic 5.6e-7 m, 16 substeps 1.9e-5 m",
    ),
    (
        "scara_lemniscate_2x",
        Target::Floor,
        5.0e-5,
        "engine: 3.3e-5 m; analytic 1.3e-7 m, 16 substeps 7.4e-6 m",
    ),
    (
        "scara_lemniscate_4x",
        Target::Floor,
        1.8e-4,
        "engine: 1.2e-4 m; analytic 1.4e-6 m, 16 substeps 2.6e-5 m",
    ),
    (
        "scara_lemniscate_4x",
        Target::Convergence,
        f64::INFINITY,
        "never below 1e-4 m on the engine (its floor is 1.2e-4 m)",
    ),
    (
        "scara_p2p_4x",
        Target::Floor,
        8.2e-5,
        "engine: 5.5e-5 m; analytic 8.1e-7 m, 16 substeps 1.2e-5 m",
    ),
    (
        "scara_payload_lemniscate_2x",
        Target::Floor,
        5.0e-5,
        "engine: 3.3e-5 m; analytic 1.4e-7 m",
    ),
    (
        "vendor_lemniscate_2x",
        Target::Floor,
        4.9e-5,
        "engine: 3.3e-5 m; analytic 1.4e-7 m, 16 substeps 7.3e-6 m",
    ),
    (
        "vendor_p2p_model_free",
        Target::Floor,
        3.1e-5,
        "engine: 2.06e-5 m, just over; analytic 1.3e-5 m",
    ),
    (
        "vendor_encoder_drag_random",
        Target::TorqueStep,
        0.095,
        "6.3 %: encoder and q̇ noise through the implicit term's −s̃/h",
    ),
];

fn bound(name: &str, target: Target, met: f64) -> f64 {
    MISSES
        .iter()
        .find(|(n, t, _, _)| *n == name && *t == target)
        .map_or(met, |(_, _, b, _)| *b)
}

#[test]
fn every_row_meets_its_targets_or_is_marked_with_its_reason() {
    let files =
        tsm_testbed::report::robustness::scenario_files(Path::new("scenarios/generalization")).unwrap();
    assert!(files.len() >= 24, "{} scenarios", files.len());
    let mut robots = Vec::new();
    let mut failures = Vec::new();
    for f in &files {
        let sc = Scenario::load(f).unwrap();
        let name = sc.name.clone();
        // The suite's premise: the bare controller table at the default period.
        match &sc.controller {
            ControllerSpec::FiniteTime(ft) => {
                let bare = tsm_testbed::scenario::FiniteTimeSpec {
                    f_hat: ft.f_hat,
                    ..tsm_testbed::scenario::FiniteTimeSpec::preset(Default::default(), 8.0)
                };
                assert_eq!(*ft, bare, "{name}: not the bare controller table");
            }
            other => panic!("{name}: {other:?}"),
        }
        assert_eq!(sc.plant.dt, 1e-3, "{name}");
        robots.push(sc.plant.urdf.clone());
        let (setup, run) = closed_loop::simulate(&sc).unwrap();
        let (status, m) = (run.status, run.metrics);
        let floor_target = if sc.sensor.is_ideal() {
            FLOOR
        } else {
            common::noise_floor(&setup, FLOOR)
        };
        let t4 = m.convergence_time.below_1e_4.unwrap_or(f64::INFINITY);
        let checks = [
            (status.is_ok(), format!("status {}", status.text())),
            (
                m.max_error_after_2s <= bound(&name, Target::Floor, floor_target),
                format!("floor {:.3e} m", m.max_error_after_2s),
            ),
            (
                t4 <= bound(&name, Target::Convergence, T_1E4),
                format!("T(1e-4) = {t4} s"),
            ),
            (
                m.dtau_ratio <= bound(&name, Target::TorqueStep, DTAU),
                format!("Δτ {:.2} %", 100.0 * m.dtau_ratio),
            ),
        ];
        for (ok, what) in checks {
            if !ok {
                failures.push(format!("{name}: {what}"));
            }
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
    for robot in ["scara.urdf", "scara_payload.urdf", "rrp.urdf", "vendor_arm.urdf"] {
        assert!(robots.iter().any(|r| r.ends_with(robot)), "no row on {robot}");
    }
    for (name, ..) in MISSES {
        assert!(
            files.iter().any(|f| f.file_stem().unwrap() == *name),
            "marked row {name} is not in the suite"
        );
    }
}
