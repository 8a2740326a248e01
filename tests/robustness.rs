//! The robustness matrix (DESIGN §5; scenarios/robustness/): every scenario on
//! the engine plant, each with asserted bounds on the error floor (max ‖e‖ over
//! [2 s, end]), the convergence time T(1e-4) and the largest torque step
//! (max |Δτ| per step after 0.5 s, relative to max |τ|); the two scenarios
//! that fail on purpose must say so in their status instead of a floor.
//!
//! Where the bounds come from:
//! * **targets** — floor ≤ 2e-5 m, T(1e-4) ≤ 1.5 s, |Δτ| ≤ 2 % of max |τ|:
//!   the DESIGN/issue acceptance numbers, asserted wherever they hold. They
//!   hold for model mismatch, payloads, friction, every force, the
//!   near-singular path and an overstated bound, every scenario with the
//!   bare controller table (`kind` and `poles`) at 1 kHz: the implicit
//!   switching term (DESIGN §8) is the one-step equivalent control inside
//!   the ball ‖s̃‖ ≤ γh, so a large γ no longer widens the band of s.
//! * **noise floor** — with sensor noise the floor is the noise's, not the
//!   law's ([`noise_floor`]).
//! * **regression bounds** — measured value × a stated margin, only where no
//!   single physical quantity gives a sharper statement; each says so.
//!
//! Measured values (engine plant, rapier3d-f64 0.36.1) are in
//! docs/robustness.md, produced by `tsm-testbed robustness`.

mod common;

use std::path::Path;
use tsm_testbed::control::Switching;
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

fn noise_floor(r: &Run) -> f64 {
    common::noise_floor(&r.setup, FLOOR)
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
    // QA: the error named bounds.rho, which the scenario does not set, and
    // suggested a smaller safety factor and the damped task inertia — both
    // already no help at λ = 0 (the second already chosen). It names the
    // region, and the one fix that helps.
    assert_eq!(e.field, "bounds.region_lower/region_upper", "{e}");
    assert!(
        e.fix.contains("leave out the configurations where J loses rank"),
        "{e}"
    );
    assert!(
        !e.fix.contains("safety") && !e.fix.contains("damped_task_inertia"),
        "{e}"
    );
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
/// the status is ok, so sliding held). T(1e-4): the target. |Δτ|: misses the
/// 2 % target; a regression bound, 28 % = the measured 18.75 % × 1.5. Inside
/// the ball the implicit term is −s̃/h, so each period's torque step is
/// Jᵀ M̂ s̃: the noise of s (≈ c3 σ_q̈ ≈ 0.16 m/s² with this sensor) times
/// the task inertia (up to 1/λ ≈ 8 kg) is ≈ 1 N·m, ≈ 15–25 % of max |τ| — an
/// estimate, not a bound, hence the regression margin.
#[test]
fn everything_at_once_is_within_its_noise_floor() {
    let r = run("everything");
    r.assert_within("everything", noise_floor(&r), T_1E4, 0.28);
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

/// The bound overstated 10×: γ ≈ 5300 m/s³ at 1 kHz. With the recommended
/// implicit switching the targets hold anyway (inside the ball ‖s̃‖ ≤ γh the
/// term is the equivalent control, whatever γ); the paper's explicit switch
/// −γ s/‖s‖ on the same scenario chatters in a band of order γh too wide for
/// the gains: ‖e‖ never settles below 1e-3 m — "no convergence", with torque
/// steps of the order of the torque itself.
#[test]
fn overstated_bound_meets_targets_and_the_explicit_switch_does_not() {
    run("overstated_bound").assert_targets("overstated_bound");
    let mut sc = Scenario::load(Path::new("scenarios/robustness/overstated_bound.toml")).unwrap();
    sc.controller.finite_time_mut().expect("finite-time").switching = Some(Switching::Unit);
    let (_, run) = closed_loop::simulate(&sc).unwrap();
    let (status, m) = (run.status, run.metrics);
    assert!(
        matches!(status.failures.as_slice(), [Failure::NoConvergence { .. }]),
        "{}",
        status.text()
    );
    assert!(m.convergence_time.below_1e_3.is_none());
    assert!(m.dtau_ratio > 0.2, "Δτ {}", m.dtau_ratio);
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

// --- Soundness of ρ for the damped task inertia (issue 8 §2) ------------------

/// The true ‖R − I‖₂ and least eigenvalue of sym(R), R = A_plant M̂,
/// A_plant = J M_plant⁻¹ Jᵀ, M̂ = (J M_model⁻¹ Jᵀ + ε_d I)⁻¹, over a 31 × 31
/// grid of the run's bound region — computed from the plant's own model,
/// which the controller never sees.
/// Also returns the largest factor by which the plant's task inertia differs
/// from the model's in any direction: max over the grid of λmax and 1/λmin of
/// A_model⁻¹ A_plant — what `bounds.safety` states.
fn true_r_extremes(plant: &tsm_testbed::model::Model, r: &Run) -> (f64, f64, f64) {
    let ctrl = &r.setup.controller_model;
    let eps_d = match r.setup.scenario.finite_time_config().unwrap().m_hat {
        tsm_testbed::control::MHat::DampedTaskInertia { eps_d } => eps_d,
        other => panic!("not the damped task inertia: {other:?}"),
    };
    let region = &r.setup.bounds.as_ref().unwrap().region;
    let (mut worst_norm, mut least_sym, mut factor) = (0.0f64, f64::INFINITY, 1.0f64);
    for i in 0..=30 {
        for k in 0..=30 {
            let q: Vec<f64> = [i, k]
                .iter()
                .enumerate()
                .map(|(d, &g)| region.lower[d] + (region.upper[d] - region.lower[d]) * g as f64 / 30.0)
                .collect();
            let task = |m: &tsm_testbed::model::Model| {
                let j = m.task_jacobian(&q);
                &j * m.mass_matrix(&q).try_inverse().unwrap() * j.transpose()
            };
            let a_model = task(ctrl);
            let n = a_model.nrows();
            let ratio = (a_model.clone().try_inverse().unwrap() * task(plant))
                .eigenvalues()
                .unwrap();
            factor = factor.max(ratio.max()).max(1.0 / ratio.min());
            let m_hat = (a_model + nalgebra::DMatrix::identity(n, n) * eps_d)
                .try_inverse()
                .unwrap();
            let rr = task(plant) * m_hat;
            let dev = &rr - nalgebra::DMatrix::identity(n, n);
            worst_norm = worst_norm.max(dev.singular_values().max());
            let sym = (&rr + rr.transpose()) * 0.5;
            least_sym = least_sym.min(sym.symmetric_eigen().eigenvalues.min());
        }
    }
    (worst_norm, least_sym, factor)
}

/// payload_unknown states a safety factor that covers its unknown 0.5 kg tip
/// payload: the estimate's ρ bounds the true ‖R − I‖ and 1 − ρ the true
/// least eigenvalue of sym(R) everywhere in the region (the proof's two
/// conditions, DESIGN §4). With the old factor 1.4 both failed (0.420 > 0.390).
#[test]
fn payload_unknown_rho_covers_the_true_plant() {
    let r = run("payload_unknown");
    let rho = r.setup.bounds.as_ref().unwrap().rho;
    let (norm, least, factor) = true_r_extremes(&r.setup.plant_model, &r);
    let safety = r.setup.scenario.bounds.safety;
    assert!(
        factor <= safety,
        "the task inertia differs by {factor:.4} > the stated safety {safety}"
    );
    assert!(norm <= rho, "‖R − I‖ = {norm:.4} > ρ = {rho:.4}");
    assert!(
        least >= 1.0 - rho,
        "λmin(sym R) = {least:.4} < 1 − ρ = {:.4}",
        1.0 - rho
    );
}

/// everything: the same, for the plant at its start and with the 0.3 kg
/// picked up mid-run (the plant's tool body at the end of the run).
#[test]
fn everything_rho_covers_the_true_plant_before_and_after_the_pickup() {
    let r = run("everything");
    let rho = r.setup.bounds.as_ref().unwrap().rho;
    let mut after = r.setup.plant_model.clone();
    let (body, inertia) = r.setup.disturbances.payload_inertias(r.setup.scenario.duration)[0].clone();
    let link = after
        .chain
        .links
        .iter()
        .position(|l| (l.inertia.mass - (inertia.mass - 0.3)).abs() < 1e-12)
        .unwrap_or_else(|| panic!("no link carries body {body:?}"));
    after.chain.links[link].inertia = inertia;
    for (what, plant) in [("start", &r.setup.plant_model), ("after the pickup", &after)] {
        let (norm, least, factor) = true_r_extremes(plant, &r);
        let safety = r.setup.scenario.bounds.safety;
        assert!(
            factor <= safety,
            "{what}: the task inertia differs by {factor:.4} > the stated safety {safety}"
        );
        assert!(norm <= rho, "{what}: ‖R − I‖ = {norm:.4} > ρ = {rho:.4}");
        assert!(
            least >= 1.0 - rho,
            "{what}: λmin(sym R) = {least:.4} < 1 − ρ = {:.4}",
            1.0 - rho
        );
    }
}

/// Issue 8 §2: singular_parked (start exactly at q = (0, 0)) with the
/// undamped task inertia is refused at setup, naming ε_d — no panic, no run.
#[test]
fn undamped_task_inertia_from_a_singular_start_is_refused() {
    let mut sc = Scenario::load(Path::new("scenarios/singular_parked.toml")).unwrap();
    let f = sc.controller.finite_time_mut().unwrap();
    f.m_hat = Some(tsm_testbed::control::MHat::DampedTaskInertia { eps_d: 0.0 });
    let e = closed_loop::Setup::new(&sc).err().expect("refused");
    assert_eq!(e.field, "controller.m_hat.damped_task_inertia.eps_d", "{e}");
    assert!(e.problem.contains("q = [0.0, 0.0]"), "{e}");
}

/// `robustness --dir` reads every TOML file of the directory, whatever the
/// case of its extension (`B.TOML` was skipped in silence), and nothing else.
#[test]
fn the_suite_reads_toml_files_of_any_case_and_only_files() {
    let dir = std::env::temp_dir().join(format!("tsm-suite-files-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("d.toml")).unwrap();
    for f in ["a.toml", "B.TOML", "c.txt", "e.toml.bak"] {
        std::fs::write(dir.join(f), "").unwrap();
    }
    let files = tsm_testbed::report::robustness::scenario_files(&dir).unwrap();
    let names: Vec<String> = files
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names, ["B.TOML", "a.toml"]);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A run that ends before 2 s has no floor and one that ends before 0.5 s
/// no |Δτ| after 0.5 s: the table says "—" for both (it printed "NaN m" for
/// an ok 1.5 s run, and "0.00 %"), as `run` says "none" and compare "–".
#[test]
fn the_table_says_none_where_a_short_run_has_no_metric() {
    let row = |duration: f64| {
        let mut sc =
            tsm_testbed::scenario::Scenario::load(std::path::Path::new("scenarios/default.toml")).unwrap();
        sc.duration = duration;
        let (_, run) = tsm_testbed::sim::closed_loop::simulate(&sc).unwrap();
        tsm_testbed::report::robustness::Row {
            scenario: format!("short{duration}"),
            description: String::new(),
            floor: run.error_floor(),
            metrics: run.metrics.clone(),
            status: run.status.clone(),
        }
    };
    let (ok, cut) = (row(1.5), row(0.3));
    assert!(
        ok.status.is_ok() && !cut.status.is_ok(),
        "{} / {}",
        ok.status.text(),
        cut.status.text()
    );
    let table = tsm_testbed::report::robustness::markdown(&[ok, cut]);
    assert!(!table.contains("NaN"), "{table}");
    let lines: Vec<&str> = table.lines().collect();
    assert!(
        lines[2].starts_with("| short1.5 | — |") && lines[2].ends_with("% | ok |"),
        "{}",
        lines[2]
    );
    assert!(
        lines[3].starts_with("| short0.3 | — |") && lines[3].contains("| — | no convergence"),
        "{}",
        lines[3]
    );
}

/// QA: a suite holding a.toml and a.TOML, or report.html.toml, was refused
/// halfway with a wrong cause ("no such file", "a directory stands where
/// this file goes"): their runs would share OUT/a/, or stand where the
/// suite's page goes. Refused up front, naming both files.
#[test]
fn scenario_files_whose_runs_would_share_a_directory_are_refused() {
    let dir = std::env::temp_dir().join(format!("tsm-suite-clash-{}", std::process::id()));
    let text = std::fs::read_to_string("scenarios/default.toml").unwrap();
    for (names, says) in [
        (&["a.toml", "a.TOML"][..], "would both write their run to OUT/a/"),
        (
            &["report.html.toml"][..],
            "where the suite writes its own report.html",
        ),
    ] {
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        for n in names {
            std::fs::write(dir.join(n), &text).unwrap();
        }
        let e = tsm_testbed::report::robustness::scenario_files(&dir)
            .unwrap_err()
            .to_string();
        assert!(e.contains(says) && e.contains(names[names.len() - 1]), "{e}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
