//! Joint stops: the engine plant enforces the URDF `<limit>` as a rigid,
//! inelastic stop; the analytic plant has none and its run ends at a crossing;
//! the status reports every contact.

use nalgebra::DVector;
use std::path::Path;
use tsm_testbed::model::Model;
use tsm_testbed::plant::{AnalyticPlant, EnginePlant, JointState, Plant};
use tsm_testbed::scenario::{PlantKind, Scenario};
use tsm_testbed::sim::closed_loop;
use tsm_testbed::sim::status::{Failure, RunStatus};
use tsm_testbed::sim::stops::StopSide;

fn scara() -> Model {
    Model::from_urdf(Path::new("robots/scara.urdf"), None).unwrap()
}

fn start(q: [f64; 2], qd: [f64; 2]) -> JointState {
    JointState {
        q: DVector::from_column_slice(&q),
        qd: DVector::from_column_slice(&qd),
    }
}

/// A torque held against the elbow's upper stop (2.6 rad) for 1 s: the arm
/// arrives at ≈ 4 rad/s, and from then on q2 stays within 1e-6 rad of the
/// limit (the stop's stated tolerance `AT_STOP`; measured: 2.1e-12 rad), and
/// never beyond the one-substep overshoot ω h of an inelastic stop (4 rad/s ×
/// 0.25 ms = 1e-3 rad). The
/// same torque on the analytic plant (no stops) drives q2 far past it, so the
/// stop is what holds the arm.
#[test]
fn held_torque_stays_at_the_stop() {
    let m = scara();
    let (dt, substeps) = (1e-3, 4);
    let tau = DVector::from_column_slice(&[0.0, 5.0]);
    let mut engine = EnginePlant::new(&m, dt, substeps).unwrap();
    let mut ana = AnalyticPlant::new(m.clone(), dt, substeps);
    engine.set_state(&start([0.0, 2.5], [0.0, 0.0]));
    ana.set_state(&start([0.0, 2.5], [0.0, 0.0]));
    let mut worst_beyond: f64 = 0.0;
    let mut reached = None;
    let mut arrival_speed: f64 = 0.0;
    for k in 0..1000 {
        let before = engine.state();
        engine.step(&tau, &[]);
        ana.step(&tau, &[]);
        let q2 = engine.state().q[1];
        worst_beyond = worst_beyond.max(q2 - 2.6);
        if reached.is_none() && q2 >= 2.6 - 1e-6 {
            reached = Some(k);
            arrival_speed = before.qd[1];
        }
        if let Some(r) = reached
            && k > r + 5
        {
            assert!((q2 - 2.6).abs() < 1e-6, "step {k}: q2 = {q2} left the stop");
            assert!(
                engine.state().qd[1].abs() < 1e-3,
                "no bounce: {}",
                engine.state().qd[1]
            );
        }
    }
    assert!(reached.is_some(), "the torque must bring the elbow to its stop");
    let h = dt / substeps as f64;
    assert!(
        worst_beyond <= arrival_speed * h,
        "overshoot {worst_beyond:e} rad beyond one substep's travel {:e}",
        arrival_speed * h
    );
    assert!(
        ana.state().q[1] > 3.0,
        "the analytic arm passes through: {}",
        ana.state().q[1]
    );
}

/// QA: both joints held against their lower stops at once (−60 and −30
/// N·m, the SCARA's effort limits) read a q̇1 of −0.04 rad/s for a second
/// while q1 did not move: the two engaged stops are coupled through M, and
/// one PGS sweep left the shoulder a residual velocity into its stop that
/// the position bias cancelled. Held there, each joint stays within 1e-6
/// rad of its limit and its q̇ is the derivative of its q: the change of q
/// over each step, divided by the step, agrees with q̇ to 1e-5 rad/s, and
/// both are that small.
#[test]
fn two_stops_held_at_once_read_a_velocity_that_is_the_derivative_of_q() {
    let m = scara();
    let dt = 1e-3;
    let tau = DVector::from_column_slice(&[-60.0, -30.0]);
    let mut engine = EnginePlant::new(&m, dt, 4).unwrap();
    engine.set_state(&start([-2.7, -2.5], [-1.0, -1.0]));
    for _ in 0..300 {
        engine.step(&tau, &[]);
    }
    let limits = [-2.8, -2.6];
    for k in 0..700 {
        let before = engine.state();
        engine.step(&tau, &[]);
        let after = engine.state();
        for (j, limit) in limits.iter().enumerate() {
            assert!(
                (after.q[j] - limit).abs() < 1e-6,
                "step {k}: q{} = {} off its stop {limit}",
                j + 1,
                after.q[j]
            );
            let rate = (after.q[j] - before.q[j]) / dt;
            assert!(
                (after.qd[j] - rate).abs() < 1e-5 && after.qd[j].abs() < 1e-5,
                "step {k}: q̇{} = {:e} rad/s, Δq/dt = {rate:e}",
                j + 1,
                after.qd[j]
            );
        }
    }
}

/// A `continuous` joint has no stop, in the URDF loader and in the engine.
#[test]
fn continuous_joint_has_no_stop() {
    let urdf = std::fs::read_to_string("robots/scara.urdf").unwrap().replacen(
        "name=\"elbow\" type=\"revolute\"",
        "name=\"elbow\" type=\"continuous\"",
        1,
    );
    let chain = tsm_testbed::model::urdf::parse_chain(&urdf).unwrap();
    assert_eq!(chain.links[1].joint.stop(), None);
    assert_eq!(chain.links[0].joint.stop(), Some([-2.8, 2.8]));
    let mut m = scara();
    m.chain = chain;
    let mut engine = EnginePlant::new(&m, 1e-3, 4).unwrap();
    engine.set_state(&start([0.0, 2.5], [0.0, 3.0]));
    for _ in 0..200 {
        engine.step(&DVector::zeros(2), &[]);
    }
    // Free coasting (no gravity in the plane, no damping): 0.2 s at ≈ 3 rad/s.
    assert!(engine.state().q[1] > 2.5 + 0.5, "{}", engine.state().q[1]);
}

/// The status's first joint-stop failure, if any.
fn first_stop(status: &RunStatus) -> Option<tsm_testbed::sim::stops::StopContact> {
    status.failures.iter().find_map(|f| match f {
        Failure::JointStop(c) => Some(c.clone()),
        _ => None,
    })
}

/// The repro: the hold scenario started toward the elbow stop at 3 rad/s.
/// Engine: q2 never passes 2.62 rad, and the status says the elbow reached its
/// stop (with a duration). Analytic: the run ends at the first control instant
/// beyond the stop, failed with the same joint.
#[test]
fn hold_scenario_started_toward_the_stop_is_stopped_and_says_so() {
    let sc = Scenario::load(Path::new("scenarios/stop_hold.toml")).unwrap();
    let (setup, _, log) = closed_loop::record(&sc).unwrap();
    let q2_max = log.rows.iter().map(|r| r.q[1]).fold(f64::MIN, f64::max);
    assert!(q2_max < 2.62, "q2 reached {q2_max}");
    assert!(
        q2_max > 2.6 - 1e-6,
        "the arm must actually reach the stop: {q2_max}"
    );
    let status = RunStatus::of(&setup, &log);
    let stop = first_stop(&status).expect("the stop contact is a failure");
    assert_eq!(
        (stop.joint.as_str(), stop.side, stop.limit),
        ("elbow", StopSide::Upper, 2.6)
    );
    assert!(stop.duration > 0.0 && !stop.run_stopped);
    // The contact's duration is the time q2 spent within 1e-6 of the limit
    // at the control instants, plus at most the step of arrival and the
    // step of departure: a substep inside each can be at the stop while the
    // instant that ends (or starts) it is not.
    let at = log.rows.iter().filter(|r| r.q[1] >= 2.6 - 1e-6).count() as f64 * 1e-3;
    let first = log.rows.iter().find(|r| r.q[1] >= 2.6 - 1e-6).unwrap().t;
    assert!(
        stop.duration >= at - 1e-9 && stop.duration <= at + 2e-3 + 1e-9,
        "{} vs {at}",
        stop.duration
    );
    assert!(
        stop.t <= first && stop.t >= first - 1e-3 - 1e-12,
        "{} vs {first}",
        stop.t
    );
    assert!(
        status.text().contains("joint elbow reached its stop at t = "),
        "{}",
        status.text()
    );

    let mut sc_a = sc.clone();
    sc_a.plant.kind = PlantKind::Analytic;
    let (setup_a, _, log_a) = closed_loop::record(&sc_a).unwrap();
    let last = log_a.rows.last().unwrap();
    let before = &log_a.rows[log_a.rows.len() - 2];
    assert!(last.q[1] > 2.6 && before.q[1] < 2.6, "ended at the crossing");
    assert!(last.t < sc.duration);
    let status_a = RunStatus::of(&setup_a, &log_a);
    match status_a.failures.as_slice() {
        [Failure::JointStop(c)] => {
            assert!(c.run_stopped && c.joint == "elbow" && c.t == last.t, "{c:?}")
        }
        other => panic!("{other:?}"),
    }
}

/// A stop reached and left between two control instants is a contact: the
/// computed-torque baseline on the hold scenario brakes the elbow onto its
/// stop at ≈ 1 rad/s, the stop takes the speed within a substep and the law
/// has the elbow 3·10⁻⁶ rad short of the limit by the next instant. The
/// sampled q never reaches the stop; the range over the step's substeps
/// does. The analytic plant, with no stop, passes the limit at the same
/// time; both runs fail with the elbow's contact. (The stop monitor once
/// read q at the instants only, and the engine run passed as ok.)
#[test]
fn a_stop_touched_between_two_instants_is_a_contact() {
    let text = std::fs::read_to_string("scenarios/stop_hold.toml")
        .unwrap()
        .replace(
            "kind = \"finite_time\"\npoles = 8",
            "kind = \"computed_torque\"\nkp = 36.0\nkd = 12.0",
        )
        .replace("duration = 2.0", "duration = 0.3");
    let sc = Scenario::parse(&text).unwrap();
    let mut runs = Vec::new();
    for kind in [PlantKind::Engine, PlantKind::Analytic] {
        let mut sc = sc.clone();
        sc.plant.kind = kind;
        let (setup, _, log) = closed_loop::record(&sc).unwrap();
        let status = RunStatus::of(&setup, &log);
        let stop = first_stop(&status)
            .unwrap_or_else(|| panic!("{kind:?}: the contact is a failure: {}", status.text()));
        assert_eq!((stop.joint.as_str(), stop.side), ("elbow", StopSide::Upper));
        runs.push((log, stop));
    }
    let (engine_log, engine_stop) = &runs[0];
    // The engine's sampled q2 stays short of the stop (the case this test is for).
    let q2_max = engine_log.rows.iter().map(|r| r.q[1]).fold(f64::MIN, f64::max);
    assert!(q2_max < 2.6 - 1e-6, "sampled q2 reached {q2_max}");
    // Both plants meet the stop in the same period (±1 for the integrators' difference).
    assert!(
        (engine_stop.t - runs[1].1.t).abs() <= 1e-3 + 1e-12,
        "{} vs {}",
        engine_stop.t,
        runs[1].1.t
    );
}

/// A path that needs a joint at its stop (the RRP line down to z = 0.15 m
/// puts the quill exactly at its lower limit −0.25 m) is refused at set-up,
/// naming the joint and the time: the plant's stop would hold the arm there.
#[test]
fn path_at_a_joint_stop_is_refused_at_setup() {
    let text = std::fs::read_to_string("scenarios/rrp.toml").unwrap().replacen(
        "p1 = [0.45, 0.05, 0.16]",
        "p1 = [0.45, 0.05, 0.15]",
        1,
    );
    assert!(text.contains("0.15]"), "rrp.toml's p1 line changed");
    let sc = Scenario::parse(&text).unwrap();
    let e = tsm_testbed::sim::closed_loop::Setup::new(&sc)
        .err()
        .expect("refused");
    assert_eq!(e.field, "trajectory", "{e}");
    assert!(e.problem.contains("\"quill\" at its lower stop (-0.25)"), "{e}");
    // 1 cm above the stop it sets up.
    let sc = Scenario::load(std::path::Path::new("scenarios/rrp.toml")).unwrap();
    assert!(tsm_testbed::sim::closed_loop::Setup::new(&sc).is_ok());
}
