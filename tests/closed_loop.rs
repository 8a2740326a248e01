//! The finite-time law in closed loop: the default scenario's acceptance
//! numbers on both plants, the paper-pure and 3-DOF scenarios, and finite-time
//! convergence shown against the α = 1 (exponential) baseline.

use std::path::Path;
use tsm_testbed::report::convergence::{Decade, decade_times};
use tsm_testbed::scenario::{PlantKind, Scenario};
use tsm_testbed::sim::closed_loop::{self, Run, RunLog};
use tsm_testbed::sim::metrics::Metrics;

fn run(mut sc: Scenario, kind: PlantKind) -> Run {
    sc.plant.kind = kind;
    closed_loop::simulate(&sc).expect("scenario sets up").1
}

fn record(mut sc: Scenario, kind: PlantKind) -> RunLog {
    sc.plant.kind = kind;
    closed_loop::record(&sc).expect("scenario sets up").2
}

fn load(name: &str) -> Scenario {
    Scenario::load(Path::new(&format!("scenarios/{name}.toml"))).unwrap()
}

/// DESIGN/issue targets: ‖e‖ < 1e-4 m from t = 1.5 s on, max ‖e‖ ≤ 2e-5 m over
/// [2 s, end], max |Δτ| per step after 0.5 s ≤ 2 % of max |τ|.
fn assert_targets(name: &str, run: &Run) -> Metrics {
    assert!(run.status.is_ok(), "{name}: {}", run.status.text());
    let m = run.metrics.clone();
    let t4 = m.convergence_time.below_1e_4.expect("converges below 1e-4");
    assert!(t4 <= 1.5, "{name}: ‖e‖ < 1e-4 only from {t4} s");
    assert!(
        m.max_error_after_2s <= 2e-5,
        "{name}: max ‖e‖ after 2 s = {:e}",
        m.max_error_after_2s
    );
    assert!(
        m.dtau_ratio <= 0.02,
        "{name}: max |Δτ| = {} % of max |τ|",
        100.0 * m.dtau_ratio
    );
    m
}

#[test]
fn default_scenario_meets_targets_on_the_engine_plant() {
    assert_targets("default/engine", &run(load("default"), PlantKind::Engine));
}

#[test]
fn default_scenario_meets_targets_on_the_analytic_plant() {
    assert_targets("default/analytic", &run(load("default"), PlantKind::Analytic));
}

/// The same law, unchanged, on the 3-DOF RRP arm (task x, y, z; gravity on the quill).
#[test]
fn rrp_scenario_meets_targets_on_the_engine_plant() {
    assert_targets("rrp/engine", &run(load("rrp"), PlantKind::Engine));
}

/// The paper-pure configuration (M̂ = μI, no [R] option) runs and tracks;
/// its switching gain is larger (ρ ≈ 0.85), so its floor is higher than the
/// default's, but it must still be far below the 3.6 cm start.
#[test]
fn paper_scenario_runs_and_tracks() {
    let r = run(load("paper"), PlantKind::Engine);
    assert!(r.status.divergence().is_none(), "{}", r.status.text());
    let m = &r.metrics;
    assert!(m.max_error_after_2s < 1e-4, "{m:?}");
}

/// The decades below `top`, without those ending within 10× of the run's
/// floor (max ‖e‖ over its last quarter): there the envelope is held up by
/// the floor, not by the law's convergence, for α = 1 as for α < 1.
fn decades_from(log: &RunLog, top: f64) -> Vec<Decade> {
    let t: Vec<f64> = log.rows.iter().map(|r| r.t).collect();
    let e: Vec<f64> = log.rows.iter().map(|r| r.e.norm()).collect();
    let floor = e[3 * e.len() / 4..].iter().copied().fold(0.0, f64::max);
    decade_times(&t, &e, top)
        .into_iter()
        .filter(|d| d.to >= 10.0 * floor)
        .collect()
}

/// Finite time, shown: on the analytic plant (no disturbance), the error
/// envelope's time per decade falls from decade to decade for α = 0.9 and
/// stays constant for α = 1.
///
/// Thresholds: on s ≡ 0 the error obeys e⃛ = w, homogeneous of negative
/// degree for α < 1, whose trajectories from 10× smaller errors are the same
/// curves run 10^((a1 − 1)/3) times faster: with a1 = 0.75 (α = 0.9) each
/// decade takes ≈ 0.83 of the previous one; for α = 1 the system is linear
/// and every decade takes the same ln 10 / (decay rate). We assert ratios
/// ≤ 0.9 and a total fall ≥ 25 % for α = 0.9, and ratios within 15 % of 1
/// for α = 1. The first decade below the 3.6 cm start (1e-2 → 1e-3) holds the
/// reaching transient and is not compared. The controller runs at 4 kHz here,
/// where the floor is ≈ 1e-9 m (README, "Finite time").
#[test]
fn finite_time_decades_shrink_for_alpha_below_one_and_not_for_alpha_one() {
    let mut durations = Vec::new();
    for alpha in [0.9, 1.0] {
        let mut sc = load("default");
        sc.controller
            .finite_time_mut()
            .expect("finite-time scenario")
            .alpha = alpha;
        sc.plant.dt = 2.5e-4;
        let d = decades_from(&record(sc, PlantKind::Analytic), 1e-3);
        durations.push(d.iter().map(|d| d.duration).collect::<Vec<_>>());
    }
    let (fast, lin) = (&durations[0], &durations[1]);
    assert!(
        fast.len() >= 3,
        "α = 0.9 reaches only {} decades below 1e-3 m: {fast:?}",
        fast.len()
    );
    for w in fast.windows(2) {
        assert!(w[1] <= 0.9 * w[0], "α = 0.9 decades {fast:?}");
    }
    assert!(
        fast.last().unwrap() <= &(0.75 * fast[0]),
        "α = 0.9 decades {fast:?}"
    );
    assert!(lin.len() >= 2, "α = 1 decades {lin:?}");
    for w in lin.windows(2) {
        assert!((w[1] / w[0] - 1.0).abs() <= 0.15, "α = 1 decades {lin:?}");
    }
}

/// A 3-D elbow arm (yaw about z, shoulder and elbow about y, tool 0.3 m out).
const ELBOW3: &str = r#"<?xml version="1.0"?>
<robot name="elbow3">
  <link name="base"/>
  <joint name="yaw" type="revolute"><parent link="base"/><child link="turret"/>
    <origin xyz="0 0 0.3"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="60" velocity="3"/></joint>
  <link name="turret"><inertial><origin xyz="0 0 0.05"/><mass value="2"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="shoulder" type="revolute"><parent link="turret"/><child link="upper"/>
    <origin xyz="0 0 0.1"/><axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="60" velocity="3"/></joint>
  <link name="upper"><inertial><origin xyz="0.2 0 0"/><mass value="1.5"/><inertia ixx="0.002" iyy="0.02" izz="0.02" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="elbow" type="revolute"><parent link="upper"/><child link="fore"/>
    <origin xyz="0.4 0 0"/><axis xyz="0 1 0"/><limit lower="-2.5" upper="2.5" effort="30" velocity="4"/></joint>
  <link name="fore"><inertial><origin xyz="0.15 0 0"/><mass value="0.8"/><inertia ixx="0.001" iyy="0.008" izz="0.008" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="tool_fix" type="fixed"><parent link="fore"/><child link="tool"/><origin xyz="0.3 0 0"/></joint>
  <link name="tool"/>
</robot>"#;

/// A path over the top of the elbow arm, through its yaw axis (x = y = 0,
/// where the yaw column of J vanishes). From the default start branch the
/// IK continuation stalls at a joint limit before the axis: the set-up
/// refuses the path saying it is out of reach *on that branch* and names a
/// start configuration from which all of it is reachable. With that
/// `initial.q_seed` the whole path is reached, and the set-up goes on to the
/// bounds, which checks the suggestion, not just its wording: the joint
/// region around a path through the singular point holds det J = 0, where
/// ρ = 1 (eq. 10 cannot hold), and is refused with the fixes; a bound box
/// that leaves the singular point out runs, ok, through it (the law never
/// inverts J), with the warning that the path leaves the box. A path out of
/// every branch's reach keeps "leaves the workspace".
#[test]
fn a_path_out_of_reach_on_its_start_branch_names_a_start_that_reaches_it() {
    let text = r#"
name = "elbow3_over_the_top"
duration = 4.0
[plant]
urdf = "unused.urdf"
[trajectory]
kind = "point_to_point"
p0 = [0.3, 0.0, 0.75]
p1 = [-0.3, 0.0, 0.75]
duration = 3.0
[initial]
task_offset = [0.02, 0.0, -0.01]
[controller]
kind = "finite_time"
poles = 8
"#;
    let mut sc = Scenario::parse(text).unwrap();
    let err = closed_loop::Setup::from_urdf_text(&sc, ELBOW3)
        .err()
        .expect("refused");
    assert_eq!(err.field, "trajectory");
    assert!(
        err.problem.contains("out of reach on that branch"),
        "{}",
        err.problem
    );
    let at = err.fix.find("initial.q_seed = [").expect("a q_seed in the fix") + "initial.q_seed = [".len();
    let end = at + err.fix[at..].find(']').unwrap();
    let q_seed: Vec<f64> = err.fix[at..end].split(", ").map(|v| v.parse().unwrap()).collect();
    assert_eq!(q_seed.len(), 3);
    sc.initial.q_seed = Some(q_seed);
    let err = closed_loop::Setup::from_urdf_text(&sc, ELBOW3)
        .err()
        .expect("the region holds the singular point");
    assert_eq!(err.field, "bounds.rho", "{err}");
    assert!(err.problem.contains("ρ = 1.0000 ≥ 1"), "{}", err.problem);
    assert!(err.fix.contains("bounds.region_lower"), "{}", err.fix);
    // A box around the start, clear of the axis: the path leaves it (a
    // warning), the bounds hold inside it, and the run is ok through x = y = 0.
    let mut probe = sc.clone();
    probe.bounds.rho = Some(0.5); // an override skips the estimate: only for the start's q
    let q0 = closed_loop::Setup::from_urdf_text(&probe, ELBOW3)
        .unwrap()
        .initial
        .q;
    sc.bounds.region_lower = Some(q0.iter().map(|q| q - 0.2).collect());
    sc.bounds.region_upper = Some(q0.iter().map(|q| q + 0.2).collect());
    let setup = closed_loop::Setup::from_urdf_text(&sc, ELBOW3).expect("the box sets up");
    assert!(setup.setup_warnings.iter().any(|w| w.contains("bounds.region")));
    let run = closed_loop::run_setup(&setup, &mut closed_loop::Discard, &mut |_| {}).unwrap();
    assert!(run.status.is_ok(), "{}", run.status.text());

    let far = text.replace("p1 = [-0.3, 0.0, 0.75]", "p1 = [-3.0, 0.0, 0.75]");
    let err = closed_loop::Setup::from_urdf_text(&Scenario::parse(&far).unwrap(), ELBOW3)
        .err()
        .expect("refused");
    assert!(err.problem.contains("leaves the workspace"), "{}", err.problem);
}

/// With `initial.q` given and no `q_seed`, the path's IK starts from that q
/// (the arm's branch), not from the default seed 0.3 rad on the other
/// elbow branch: a scenario that starts on the path with the elbow bent the
/// other way was refused as "cannot follow the path from the configuration
/// it starts in", and its bound region was the other branch's.
#[test]
fn the_path_is_followed_on_the_branch_of_the_given_initial_q() {
    use nalgebra::DVector;
    use tsm_testbed::model::{Model, ik};
    let mut sc = load("default");
    let model = Model::from_urdf(&sc.plant.urdf, None).unwrap();
    let start = sc.trajectory.at(0.0).p;
    // The elbow-down solution (q2 < 0) of the path's first point.
    let q0 = ik::solve(&model, &start, &[1.0, -1.5], 1e-12).unwrap();
    assert!(q0[1] < -0.1, "{q0}");
    sc.initial.q = Some(q0.as_slice().to_vec());
    sc.initial.task_offset = None;
    sc.initial.q_seed = None;
    sc.duration = 0.5;
    let setup = closed_loop::Setup::new(&sc).expect("the path is reachable on the arm's branch");
    let first: &DVector<f64> = &setup.path_joints[0];
    assert!(
        (first - &q0).norm() < 1e-9,
        "path starts at {first}, the arm at {q0}"
    );
    assert!(
        setup.path_joints.iter().all(|q| q[1] < 0.0),
        "the path stays elbow-down"
    );
}

/// An explicit bound region that the desired path leaves is warned about
/// (the bounds are estimated inside it only), naming where the path leaves
/// it; the swept region (no explicit box) always holds the path.
#[test]
fn an_explicit_bound_region_the_path_leaves_is_warned_about() {
    let mut sc = load("default");
    sc.duration = 0.5;
    let quiet = closed_loop::Setup::new(&sc).unwrap();
    assert!(!quiet.setup_warnings.iter().any(|w| w.contains("bounds.region")));
    // A box around the start only: the circle leaves it within 0.5 s.
    let q0 = quiet.initial.q.clone();
    sc.bounds.region_lower = Some(q0.iter().map(|q| q - 0.01).collect());
    sc.bounds.region_upper = Some(q0.iter().map(|q| q + 0.01).collect());
    let setup = closed_loop::Setup::new(&sc).unwrap();
    let w: Vec<&String> = setup
        .setup_warnings
        .iter()
        .filter(|w| w.contains("bounds.region"))
        .collect();
    assert_eq!(w.len(), 1, "{:?}", setup.setup_warnings);
    assert!(w[0].contains("the desired path (first at t = "), "{}", w[0]);
    assert!(!w[0].contains("start"), "the start is inside: {}", w[0]);
    // A box beside both the start and the path names both (it named only
    // the start).
    sc.bounds.region_lower = Some(q0.iter().map(|q| q + 1.0).collect());
    sc.bounds.region_upper = Some(q0.iter().map(|q| q + 1.1).collect());
    let w = closed_loop::Setup::new(&sc).unwrap().setup_warnings;
    let w: Vec<&String> = w.iter().filter(|w| w.contains("bounds.region")).collect();
    assert_eq!(w.len(), 1);
    assert!(
        w[0].contains("the start configuration and the desired path (first at t = 0.000 s")
            && w[0].contains(" lie outside"),
        "{}",
        w[0]
    );
}

/// A `bounds.mu` of the user's (M̂ = μ I) sets ρ = ‖μ J M⁻¹ Jᵀ − I‖ =
/// max(|1 − μλ|, |μΛ − 1|) over the estimate's [λ, Λ] (eq. 10), computed
/// here from the printed λ, Λ: the override kept the estimate's ρ (0.79 at
/// every μ), so γ and the ρ < 1 check were another μ's, and μ = 100 (ρ ≈ 190)
/// ran. A μ that puts ρ over 1 is refused naming `bounds.mu`, and both fixes
/// it offers work; a ρ given beside μ is the one used.
#[test]
fn a_given_mu_sets_rho_and_a_mu_beyond_two_over_lambda_is_refused() {
    let mut sc = load("paper");
    sc.duration = 0.5;
    let est = closed_loop::Setup::new(&sc)
        .unwrap()
        .bounds
        .expect("the finite-time law's");
    let (lambda, cap) = (est.lambda, est.lambda_cap);
    let expected = |mu: f64| (1.0 - mu * lambda).abs().max((mu * cap - 1.0).abs());
    assert!(
        (expected(est.mu) - est.rho).abs() < 1e-12,
        "the estimate's own μ gives its ρ"
    );

    let mut half = sc.clone();
    half.bounds.mu = Some(0.5 * est.mu);
    let b = closed_loop::Setup::new(&half).unwrap().bounds.unwrap();
    assert_eq!(b.mu, 0.5 * est.mu);
    assert_eq!(b.rho, expected(0.5 * est.mu));
    assert!(
        b.rho > est.rho + 0.05,
        "a μ off the optimum widens ρ: {} vs {}",
        b.rho,
        est.rho
    );

    let mut big = sc.clone();
    big.bounds.mu = Some(100.0);
    let err = closed_loop::Setup::new(&big).err().expect("ρ ≥ 1 is refused");
    assert_eq!(err.field, "bounds.mu", "{err}");
    assert!(err.problem.contains("μ = 100"), "{}", err.problem);
    assert!(err.fix.contains("remove bounds.mu"), "{}", err.fix);
    // Both fixes: without the override, and with a μ under 2/Λ.
    big.bounds.mu = None;
    assert!(closed_loop::Setup::new(&big).is_ok());
    big.bounds.mu = Some(1.9 / cap);
    let b = closed_loop::Setup::new(&big)
        .expect("μ < 2/Λ sets up")
        .bounds
        .unwrap();
    assert!(b.rho < 1.0, "{}", b.rho);

    let mut both = sc.clone();
    both.bounds.mu = Some(0.5 * est.mu);
    both.bounds.rho = Some(0.3);
    assert_eq!(closed_loop::Setup::new(&both).unwrap().bounds.unwrap().rho, 0.3);
}

/// A scenario that gives `initial.q` (no `q_seed`) and whose path cannot be
/// followed from it is told the start to give as `initial.q`, and that
/// start runs: the fix named `initial.q_seed`, which the path's IK then
/// followed while the arm still started at the old q, far off that branch
/// (refused again, for ρ ≥ 1 over a region holding both).
#[test]
fn a_path_unreachable_from_the_given_initial_q_is_told_the_initial_q_that_reaches_it() {
    let text = r#"
name = "given_q_off_branch"
duration = 1.5
[plant]
urdf = "robots/scara.urdf"
[trajectory]
kind = "point_to_point"
p0 = [-0.6158887586548536, -0.018803998801770416]
p1 = [-0.5920900848992617, -0.17059274536843155]
duration = 1.0
[initial]
q = [2.75, 1.0]
[controller]
kind = "finite_time"
poles = 8
"#;
    let mut sc = Scenario::parse(text).unwrap();
    let err = closed_loop::Setup::new(&sc).err().expect("refused");
    assert_eq!(err.field, "trajectory", "{err}");
    assert!(
        err.problem.contains("IK from initial.q [2.7500, 1.0000]"),
        "{}",
        err.problem
    );
    let at = err.fix.find("initial.q = [").expect("an initial.q in the fix") + "initial.q = [".len();
    let end = at + err.fix[at..].find(']').unwrap();
    let q: Vec<f64> = err.fix[at..end].split(", ").map(|v| v.parse().unwrap()).collect();
    let shown = err.fix[at - 1..=end].to_string(); // "[a, b]"
    sc.initial.q = Some(q.clone());
    let ok = run(sc.clone(), PlantKind::Analytic);
    assert!(ok.status.is_ok(), "{}", ok.status.text());
    // Given both (the IK from q_seed, the arm at q), the fix moves both.
    sc.initial.q = Some(vec![2.75, 1.0]);
    sc.initial.q_seed = Some(vec![2.75, 1.0]);
    let err = closed_loop::Setup::new(&sc).err().expect("refused");
    let both = format!("initial.q = {shown} and initial.q_seed = {shown}");
    assert!(err.fix.contains(&both), "{both:?} in {}", err.fix);
    sc.initial.q = Some(q.clone());
    sc.initial.q_seed = Some(q);
    let ok = run(sc, PlantKind::Analytic);
    assert!(ok.status.is_ok(), "{}", ok.status.text());
}

/// A failed `finite-time` run reports the decades its envelope crossed, as
/// its status line does: α = 1 over 1 s falls below 1e-2 m at 0.571 s and
/// below 1e-3 m only at 0.978 s, inside the last 10 % of the run, so it fails
/// ("below 1e-3 m only since t = 0.978 s") — and decades.md said "none
/// crossed". The decades are checked against the envelope
/// E(t_k) = max_{j ≥ k} ‖e(t_j)‖ computed here from the same run's rows
/// (`record`, with α and the plant set as `finite-time` sets them), and the
/// row still says the run failed.
#[test]
fn a_failed_finite_time_run_reports_the_decades_its_envelope_crossed() {
    let text = "name = \"r\"\nduration = 1.0\n[plant]\nurdf = \"robots/scara.urdf\"\n\
                [trajectory]\nkind = \"circle\"\ncenter = [0.35, 0.25]\nradius = 0.1\nperiod = 4.0\n\
                [initial]\ntask_offset = [0.03, -0.02]\nq_seed = [0.0, 1.5]\n\
                [controller]\nkind = \"finite_time\"\npoles = 8\n";
    let dir = std::env::temp_dir().join(format!("tsm-closed-loop-{}-ft-failed", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("r.toml");
    std::fs::write(&file, text).unwrap();
    let out = dir.join("out");
    let outcome = tsm_testbed::commands::finite_time(
        tsm_testbed::commands::ScenarioChoice {
            scenario: Some(&file),
            urdf: None,
            tool: None,
        },
        &[1.0],
        PlantKind::Analytic,
        None,
        &out,
        true,
    )
    .expect("finite-time runs");
    assert!(outcome.failed, "{}", outcome.text);
    let md = std::fs::read_to_string(out.join("decades.md")).unwrap();
    assert!(md.contains("| 1 | failed: no convergence"), "{md}");
    // decades.md's rows for α = 1: (from, to, seconds).
    let rows: Vec<(f64, f64, f64)> = md
        .lines()
        .filter_map(|l| l.strip_prefix("| 1 (failed run) | "))
        .filter(|l| !l.starts_with("none crossed"))
        .map(|l| {
            let cells: Vec<&str> = l.split('|').map(str::trim).collect();
            let (from, to) = cells[0].split_once(" → ").expect("a decade");
            (
                from.parse().unwrap(),
                to.parse().unwrap(),
                cells[1].parse().unwrap(),
            )
        })
        .collect();
    assert!(
        md.lines().any(|l| l.starts_with("| 1 (failed run) | ")),
        "the α = 1 rows are marked as a failed run: {md}"
    );
    // The same run, independently: its envelope's crossing of each level
    // 1e-2, 1e-3, …, and the decades between crossed levels.
    let mut sc = Scenario::parse(text).unwrap();
    sc.controller.finite_time_mut().unwrap().alpha = 1.0;
    let log = record(sc, PlantKind::Analytic);
    let norms: Vec<f64> = log.rows.iter().map(|r| r.e.norm()).collect();
    let mut env = norms.clone();
    for k in (0..env.len() - 1).rev() {
        env[k] = env[k].max(env[k + 1]);
    }
    let crossing = |level: f64| env.iter().position(|&e| e < level).map(|k| log.rows[k].t);
    let mut expected = Vec::new();
    let mut level = 1e-2;
    while let (Some(a), Some(b)) = (crossing(level), crossing(level / 10.0)) {
        expected.push((level, level / 10.0, b - a));
        level /= 10.0;
    }
    assert!(
        !expected.is_empty(),
        "the run crosses no decade: envelope from {:e}",
        env[0]
    );
    let t_end = log.rows.last().unwrap().t;
    let last = crossing(expected.last().unwrap().1).unwrap();
    assert!(
        t_end - last < 0.1 * t_end,
        "the last decade ends at {last} s, held over the last 10 %: not the case under test"
    );
    assert_eq!(
        rows.len(),
        expected.len(),
        "decades.md {rows:?}, the envelope's {expected:?}"
    );
    for (got, want) in rows.iter().zip(&expected) {
        assert!(
            (got.0 / want.0 - 1.0).abs() < 1e-9
                && (got.1 / want.1 - 1.0).abs() < 1e-9
                && (got.2 - want.2).abs() <= 5e-4 + 1e-9,
            "decades.md {got:?}, the envelope's {want:?}"
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
