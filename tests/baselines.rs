//! The baselines (DESIGN §5) against computations made independently in the
//! test (the SCARA closed form of DESIGN §1), and the comparison's claims
//! measured: the error-floor ordering at the tuned gains on the comparison
//! scenario, and what each law does on the singular paths.

mod common;

use common::scara;
use nalgebra::{DVector, Vector2};
use std::path::Path;
use tsm_testbed::commands::{CompareOptions, compare_controllers};
use tsm_testbed::compare::{self, BUDGET_FACTOR, Run};
use tsm_testbed::control::{BaselineController, BaselineGains, Controller, Measurement};
use tsm_testbed::model::Model;
use tsm_testbed::scenario::{ControllerSpec, PlantKind, Scenario};
use tsm_testbed::trajectory::TaskReference;

fn scara() -> Model {
    Model::from_urdf(Path::new("robots/scara.urdf"), None).unwrap()
}

fn load(name: &str) -> Scenario {
    Scenario::load(Path::new(&format!("scenarios/{name}.toml"))).unwrap()
}

/// A spread of states and references away from the singularity, seeded.
fn cases() -> Vec<(Measurement, TaskReference)> {
    let mut rng = tsm_testbed::rng::Rng::new(7);
    (0..25)
        .map(|_| {
            let q = [rng.range(-1.5, 1.5), rng.range(0.4, 2.4)];
            let qd = [rng.range(-2.0, 2.0), rng.range(-2.0, 2.0)];
            let p = scara::position(&q);
            let off = Vector2::new(rng.range(-0.03, 0.03), rng.range(-0.03, 0.03));
            let m = Measurement {
                q: DVector::from_row_slice(&q),
                qd: DVector::from_row_slice(&qd),
                qdd: DVector::from_row_slice(&[rng.range(-5.0, 5.0), rng.range(-5.0, 5.0)]),
            };
            let r = TaskReference {
                p: DVector::from_row_slice((p - off).as_slice()),
                v: DVector::from_row_slice(&[rng.range(-0.3, 0.3), rng.range(-0.3, 0.3)]),
                a: DVector::from_row_slice(&[rng.range(-2.0, 2.0), rng.range(-2.0, 2.0)]),
                j: DVector::zeros(2),
            };
            (m, r)
        })
        .collect()
}

/// `compare --controllers CONTROLLERS --scenario SCENARIO --no-plots -q
/// --out OUT` (no --plants, --tune, --urdf, --tool or --duration).
fn compare_options(scenario: &str, controllers: &[&str], out: &Path) -> CompareOptions {
    CompareOptions {
        scenario: Some(scenario.into()),
        urdf: None,
        tool: None,
        controllers: Some(controllers.iter().map(|c| c.to_string()).collect()),
        plants: false,
        tune: false,
        out: Some(out.to_path_buf()),
        duration: None,
        no_plots: true,
        quiet: true,
    }
}

/// Computed torque with a perfect model makes the closed-form plant obey
/// ë + K_d ė + K_p e = 0 exactly, at every state (the law's defining property).
#[test]
fn computed_torque_with_a_perfect_model_gives_linear_error_dynamics() {
    let (kp, kd) = (400.0, 40.0);
    let mut c = BaselineController::new(scara(), BaselineGains::ComputedTorque { kp, kd });
    for (m, r) in cases() {
        let out = c.update(0.0, &m, &r);
        let (e, ed, edd) = scara::errors(m.q.as_slice(), m.qd.as_slice(), &out.tau, &r);
        let residual = edd + ed * kd + e * kp;
        let scale = (e * kp).norm() + (ed * kd).norm() + 1.0;
        assert!(
            residual.norm() < 1e-10 * scale,
            "residual {residual} at q = {}",
            m.q
        );
        assert!((DVector::from_row_slice(e.as_slice()) - &out.e).norm() < 1e-14);
    }
}

/// Boundary-layer sliding mode with a perfect model: ṡ = −K sat(s/φ) with
/// s = ė + Λ e, element-wise, inside and outside the layer.
#[test]
fn sliding_mode_with_a_perfect_model_gives_the_reaching_law() {
    let (lambda, k, phi) = (5.0, 2.0, 0.4);
    let mut c = BaselineController::new(scara(), BaselineGains::SlidingMode { lambda, k, phi });
    let (mut inside, mut outside) = (0, 0);
    for (m, r) in cases() {
        let out = c.update(0.0, &m, &r);
        let (e, ed, edd) = scara::errors(m.q.as_slice(), m.qd.as_slice(), &out.tau, &r);
        let s = ed + e * lambda;
        assert!((DVector::from_row_slice(s.as_slice()) - &out.s).norm() < 1e-13);
        let s_dot = edd + ed * lambda;
        for i in 0..2 {
            let sat = (s[i] / phi).clamp(-1.0, 1.0);
            if sat.abs() < 1.0 {
                inside += 1;
            } else {
                outside += 1;
            }
            assert!(
                (s_dot[i] + k * sat).abs() < 1e-10 * (1.0 + s_dot.norm()),
                "ṡ = {s_dot}, s = {s}"
            );
        }
    }
    assert!(
        inside > 3 && outside > 3,
        "cases cover both sides of the layer: {inside}, {outside}"
    );
}

/// The transpose PD is τ = Jᵀ(−K_p e − K_d ė) + H (G = 0 on this SCARA),
/// with J and H from the closed form.
#[test]
fn transpose_pd_is_a_task_space_spring_damper_plus_bias() {
    let (kp, kd) = (300.0, 20.0);
    let mut c = BaselineController::new(scara(), BaselineGains::TransposePd { kp, kd });
    for (m, r) in cases() {
        let out = c.update(0.0, &m, &r);
        let (q, qd) = (m.q.as_slice(), m.qd.as_slice());
        let e = scara::position(q) - Vector2::new(r.p[0], r.p[1]);
        let ed = scara::jacobian(q) * Vector2::new(qd[0], qd[1]) - Vector2::new(r.v[0], r.v[1]);
        let tau = scara::jacobian(q).transpose() * (-e * kp - ed * kd) + scara::coriolis(q, qd);
        assert!((Vector2::new(out.tau[0], out.tau[1]) - tau).norm() < 1e-11 * (1.0 + tau.norm()));
    }
}

/// Exactly at full stretch (q2 = 0, det J = 0) the inverse-J laws return NaN
/// and say why; the transpose PD returns a finite torque.
#[test]
fn inverse_j_laws_refuse_an_exactly_singular_jacobian() {
    let m = Measurement {
        q: DVector::from_row_slice(&[0.3, 0.0]),
        qd: DVector::from_row_slice(&[0.1, 0.0]),
        qdd: DVector::zeros(2),
    };
    // det J = l1 l2 sin q2 = 0 — up to rounding (≈ 7e-18 here), which the laws
    // must treat as singular rather than invert.
    assert!(scara().task_jacobian(&[0.3, 0.0]).determinant().abs() < 1e-16);
    let r = TaskReference::at_rest(DVector::from_row_slice(&[0.6, 0.2]));
    for gains in [
        BaselineGains::ComputedTorque { kp: 36.0, kd: 12.0 },
        BaselineGains::SlidingMode {
            lambda: 5.0,
            k: 2.0,
            phi: 0.002,
        },
    ] {
        let mut c = BaselineController::new(scara(), gains);
        assert!(c.fault().is_none());
        let out = c.update(0.0, &m, &r);
        assert!(out.tau.iter().all(|v| v.is_nan()), "{gains:?}: {}", out.tau);
        let why = c.fault().expect("fault reported");
        assert!(why.contains("J is singular"), "{why}");
    }
    let mut pd = BaselineController::new(scara(), BaselineGains::TransposePd { kp: 200.0, kd: 15.0 });
    assert!(pd.update(0.0, &m, &r).tau.iter().all(|v| v.is_finite()));
}

/// In closed loop on the analytic plant with a perfect model and no
/// disturbance, computed torque's task error follows the critically damped
/// solution of ë + 2ω ė + ω² e = 0, e(t) = (e0 + (ė0 + ω e0) t) e^(−ωt), from
/// e0 = the 3.6 cm offset and ė0 = −ṗ_d(0) (the arm starts at rest). The only
/// difference is the 1 ms zero-order hold, a delay of h/2 — deviations of
/// order ω h/2 = 0.5 % of the transient (measured 0.3 % of e0): within 1 % of e0.
#[test]
fn computed_torque_closed_loop_follows_the_linear_solution() {
    let mut sc = load("default");
    sc.plant.kind = PlantKind::Analytic;
    sc.model.scale = Default::default();
    sc.disturbances.clear();
    sc.duration = 1.0;
    let w = 10.0;
    let spec = ControllerSpec::baseline(BaselineGains::ComputedTorque {
        kp: w * w,
        kd: 2.0 * w,
    });
    sc.controller = spec;
    let (_, run, log) = tsm_testbed::sim::closed_loop::record(&sc).unwrap();
    assert!(run.status.is_ok(), "{}", run.status.text());
    let e0 = &log.rows[0].e;
    let ed0 = -sc.trajectory.at(0.0).v;
    let mut worst: f64 = 0.0;
    for row in &log.rows {
        let t = row.t;
        let exact = (e0 + (&ed0 + e0 * w) * t) * (-w * t).exp();
        worst = worst.max((&row.e - exact).norm());
    }
    assert!(
        worst < 0.01 * e0.norm(),
        "max deviation {worst:e} m from the linear solution"
    );
}

fn peak(run: &Run) -> f64 {
    run.metrics.max_abs_tau
}

/// The comparison scenario (default + viscous friction 2 N·m·s/rad in the
/// plant): at the tuned gains every asymptotic baseline respects the torque
/// budget of the search (peak ≤ 1.5 × the finite-time law's), and the
/// finite-time law's error floor is below each baseline's — by ≥ 50× against
/// computed torque, the issue's claim (measured: ≈ 10⁴×, docs/comparison.md);
/// against the tuned super-twisting by 20× (measured), a margin the budget
/// decides: docs/comparison.md shows gains 0.6 % over it at 1.4×.
#[test]
fn finite_time_floor_is_below_every_tuned_baseline_on_the_comparison_scenario() {
    let sc = load("comparison");
    let ft = compare::run_spec(&sc, &compare::preset("default", &sc).unwrap().spec, sc.plant.kind).unwrap();
    assert!(ft.status.is_ok(), "{}", ft.status.text());
    let ft_floor = ft.metrics.max_error_after_2s;
    for name in [
        "alpha1",
        "computed_torque",
        "transpose_pd",
        "sliding_mode",
        "pid_computed_torque",
        "super_twisting",
    ] {
        let p = compare::preset(name, &sc).unwrap();
        let run = compare::run_spec(&sc, &p.spec, sc.plant.kind).unwrap();
        assert!(run.status.is_ok(), "{name}: {}", run.status.text());
        let floor = run.metrics.max_error_after_2s;
        assert!(
            ft_floor < floor,
            "{name}: floor {floor:e} vs finite-time {ft_floor:e}"
        );
        if name != "alpha1" {
            assert!(
                peak(&run) <= BUDGET_FACTOR * peak(&ft),
                "{name}: tuned gains exceed the budget: {} > 1.5 × {}",
                peak(&run),
                peak(&ft)
            );
        }
        if name == "computed_torque" {
            assert!(
                floor >= 50.0 * ft_floor,
                "computed torque floor {floor:e} vs {ft_floor:e}"
            );
        }
    }
}

fn run_preset(sc: &Scenario, name: &str) -> Run {
    compare::run_spec(sc, &compare::preset(name, sc).unwrap().spec, sc.plant.kind).unwrap()
}

/// max |τ| propagates NaN and keeps ∞: finite iff every torque was.
fn all_torques_finite(run: &Run) -> bool {
    run.metrics.max_abs_tau.is_finite()
}

/// Near and through the stretched singularity (the desired path reaches
/// 0.698 m and exactly 0.7 m, rest to rest): the finite-time law, paper-pure
/// (the scenarios' own) and default, keeps finite torques inside the effort
/// limits for the whole run — outside its guarantee (eq. 10 holds only on
/// q2 ≥ 0.8 rad there) and with no inverse of J.
#[test]
fn finite_time_torques_stay_finite_near_and_through_the_singularity() {
    for scenario in ["singular_near", "singular_through"] {
        let sc = load(scenario);
        for name in ["scenario", "default"] {
            let run = run_preset(&sc, name);
            assert!(
                run.status.divergence().is_none(),
                "{scenario}/{name}: {}",
                run.status.text()
            );
            assert!(all_torques_finite(&run), "{scenario}/{name}");
            assert_eq!(run.metrics.final_time, sc.duration);
        }
    }
}

/// What the inverse-J baselines do on the singular paths, as measured:
/// * parked exactly at full stretch (the state is singular at t = 0), both
///   inverse-J laws fail at once, J⁻¹ not existing; the finite-time law (a
///   Jacobian-transpose law) stays finite but stalls: the radial error lies in
///   the null space of Jᵀ, it commands zero torque, the error grows to the
///   full 0.25 m stroke;
/// * on the path through the stretch (rest to rest, smooth in joint space),
///   sliding mode with a high switching gain (K = 8 m/s², in the search's
///   grid) blows up as the arm nears q2 = 0; computed torque at the tuned
///   gains does NOT — the lagging arm never reaches the stretch.
#[test]
fn inverse_j_baselines_fail_at_the_singularity_and_transpose_laws_stall() {
    let sc = load("singular_parked");
    for name in ["computed_torque", "sliding_mode"] {
        let run = run_preset(&sc, name);
        let f = run
            .status
            .divergence()
            .expect("fails at the singular start")
            .to_string();
        assert!(
            f.contains("t = 0.0000 s") && f.contains("J is singular"),
            "{name}: {f}"
        );
    }
    let ft = run_preset(&sc, "scenario");
    assert!(ft.status.divergence().is_none() && all_torques_finite(&ft));
    assert!(
        ft.metrics.max_abs_tau < 1e-9,
        "stalled: {}",
        ft.metrics.max_abs_tau
    );
    assert!(
        ft.metrics.max_error_after_2s > 0.2,
        "{}",
        ft.metrics.max_error_after_2s
    );

    // High-gain sliding mode demands torque beyond the drives near the
    // stretch. With ideal drives and no joint stops its state used to go
    // non-finite at t ≈ 1.95 s; the saturating drives keep it finite (no
    // stop is reached) and the run fails on effort. (With ideal drives,
    // `actuator_limits = false`, the command grows without bound, pushes the
    // joints through their stops from t = 2.054 s and the run diverges at
    // t = 2.058 s: docs/comparison.md.)
    let sc = load("singular_through");
    let smc = ControllerSpec::baseline(BaselineGains::SlidingMode {
        lambda: 10.0,
        k: 8.0,
        phi: 0.002,
    });
    // With the URDF's saturating drives (the default) the inverse-J command
    // runs past the shoulder's effort near the stretch: a failed run.
    let run = compare::run_spec(&sc, &smc, sc.plant.kind).unwrap();
    match run.status.failures.first() {
        Some(tsm_testbed::sim::status::Failure::Effort { t, .. }) => assert!(
            (1.5..2.5).contains(t),
            "beyond the actuator near the stretch at t = 2 s, not at {t}"
        ),
        _ => panic!("expected torque beyond the actuator: {}", run.status.text()),
    }
    let ct = run_preset(&sc, "computed_torque");
    assert!(
        ct.status.is_ok() && all_torques_finite(&ct),
        "{}",
        ct.status.text()
    );
}

/// Scenario errors name the field and the fix.
#[test]
fn controller_fields_must_belong_to_their_kind() {
    let base = std::fs::read_to_string("scenarios/default.toml").unwrap();
    let head = &base[..base.find("[controller]").unwrap()];
    let with = |ctrl: &str| format!("{head}[controller]\n{ctrl}\n");
    let err = |ctrl: &str| Scenario::parse(&with(ctrl)).unwrap_err();
    let e = err("kind = \"computed_torque\"\nkp = 36\nkd = 12\nalpha = 0.9");
    assert_eq!(e.field, "controller.alpha", "{e}");
    assert!(e.problem.contains("`kp`") && e.problem.contains("`kd`"), "{e}");
    let e = err("kind = \"finite_time\"\npoles = 8\nkp = 36");
    assert_eq!(e.field, "controller.kp", "{e}");
    let e = err("kind = \"computed_torque\"\nkp = 36");
    assert_eq!(e.field, "controller.kd", "{e}");
    assert!(e.problem.contains("missing field `kd`"), "{e}");
    assert!(e.fix.contains("add kd"), "{e}");
    let e = err("kind = \"sliding_mode\"\nlambda = 5\nk = 2\nphi = -0.1");
    assert_eq!(e.field, "controller.phi", "{e}");
    let e = err("kind = \"transpose_pd\"\nkp = 200\nkd = 15\nlambda = 3");
    assert_eq!(e.field, "controller.lambda", "{e}");
    assert!(Scenario::parse(&with("kind = \"pid\"")).is_err());
    let ok = Scenario::parse(&with("kind = \"sliding_mode\"\nlambda = 5\nk = 2\nphi = 0.002")).unwrap();
    assert_eq!(
        ok.controller.baseline_gains(),
        Some(BaselineGains::SlidingMode {
            lambda: 5.0,
            k: 2.0,
            phi: 0.002
        })
    );
    let e = err("kind = \"pid_computed_torque\"\nkp = 48\nkd = 12\nki = 64");
    assert_eq!(e.field, "controller.i_max", "{e}");
    assert!(e.fix.contains("add i_max"), "{e}");
    let e = err("kind = \"super_twisting\"\nlambda = 3\nk1 = 4\nk2 = 11\nk3 = 1");
    assert_eq!(e.field, "controller.k3", "{e}");
    let e = err("kind = \"super_twisting\"\nlambda = 3\nk1 = 4\nk2 = 11\nki = 1");
    assert_eq!(e.field, "controller.ki", "{e}");
    let ok = Scenario::parse(&with("kind = \"super_twisting\"\nlambda = 3\nk1 = 4\nk2 = 11")).unwrap();
    assert_eq!(
        ok.controller.baseline_gains(),
        Some(BaselineGains::SuperTwisting {
            lambda: 3.0,
            k1: 4.0,
            k2: 11.0
        })
    );
    // A programmatic spec is checked too.
    let spec = ControllerSpec::baseline(BaselineGains::TransposePd { kp: -1.0, kd: 1.0 });
    assert_eq!(spec.validate().unwrap_err().field, "controller.kp");
}

/// The finite-time presets are the checked-in scenarios' controllers; unknown
/// preset names are refused with the list.
#[test]
fn presets_match_the_scenario_files() {
    let sc = load("default");
    assert_eq!(
        compare::preset("default", &sc).unwrap().spec,
        load("default").controller
    );
    assert_eq!(
        compare::preset("paper", &sc).unwrap().spec,
        load("paper").controller
    );
    let a1 = compare::preset("alpha1", &sc).unwrap().spec;
    assert_eq!(a1.finite_time().expect("finite-time preset").alpha, 1.0);
    let e = compare::presets(&["default".into(), "pid".into()], &sc).unwrap_err();
    assert_eq!(e.field, "--controllers");
    assert!(e.fix.contains("computed_torque"), "{e}");
}

/// `compare --plants` writes each run, the table and the overlays; the
/// baselines run on both plants from the same scenario.
#[test]
fn compare_plants_writes_the_comparison() {
    let out = std::env::temp_dir().join(format!("tsm-compare-{}", std::process::id()));
    let text = compare_controllers(&CompareOptions {
        scenario: Some("scenarios/default.toml".into()),
        urdf: None,
        tool: None,
        controllers: Some(vec!["scenario".into(), "computed_torque".into()]),
        plants: true,
        tune: false,
        out: Some(out.clone()),
        duration: Some(2.2),
        no_plots: false,
        quiet: true,
    })
    .unwrap();
    let csv = std::fs::read_to_string(out.join("comparison.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 5, "{csv}");
    assert!(lines[0].starts_with("controller,plant,status,reason,max_error_after_2s"));
    for (line, label) in lines[1..].iter().zip([
        "scenario_analytic",
        "scenario_engine",
        "computed_torque_analytic",
        "computed_torque_engine",
    ]) {
        assert!(line.starts_with(&format!("{label},")), "{line}");
        // The status column is each run's own summary.json status.
        let summary: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join(label).join("summary.json")).unwrap())
                .unwrap();
        assert_eq!(line.split(',').nth(2), summary["status"].as_str(), "{line}");
        assert!(out.join(label).join("summary.json").exists());
        assert!(out.join(label).join("log.csv").exists());
    }
    for f in [
        "comparison.md",
        "error.svg",
        "torques_1.svg",
        "torques_2.svg",
        "dashboard.svg",
    ] {
        assert!(out.join(f).exists(), "{f}");
    }
    assert!(text.contains("| scenario_engine | engine |"), "{text}");
    // A baseline has no switching gain: its page says so instead of "γ range 0 … 0".
    let page = std::fs::read_to_string(out.join("computed_torque_engine").join("report.html")).unwrap();
    assert!(page.contains("no switching gain"), "the baseline's γ line");
    let law = std::fs::read_to_string(out.join("scenario_engine").join("report.html")).unwrap();
    assert!(
        !law.contains("no switching gain") && law.contains("m/s³"),
        "the law's γ range"
    );
    std::fs::remove_dir_all(&out).unwrap();
}

/// `compare --plants --urdf` of another robot, no `--scenario`: the runs are
/// of that robot, on the default conditions `run --urdf` gives it (before,
/// the flag was the open loop's and the default SCARA scenario ran silently).
#[test]
fn compare_plants_runs_the_urdf_it_is_given() {
    let out = std::env::temp_dir().join(format!("tsm-compare-urdf-{}", std::process::id()));
    let text = compare_controllers(&CompareOptions {
        scenario: None,
        urdf: Some("robots/rrp.urdf".into()),
        tool: None,
        controllers: None,
        plants: true,
        tune: false,
        out: Some(out.clone()),
        duration: Some(0.3),
        no_plots: true,
        quiet: true,
    })
    .unwrap();
    assert!(text.contains("robot \"rrp\""), "{text}");
    // The quill's τ is a force: the table's unit says so (escaped in Markdown).
    assert!(text.contains("max \\|τ\\| (N·m \\| N)"), "{text}");
    assert!(
        text.contains("--urdf robots/rrp.urdf"),
        "the reproducing command: {text}"
    );
    for label in ["scenario_analytic", "scenario_engine"] {
        let summary: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join(label).join("summary.json")).unwrap())
                .unwrap();
        assert_eq!(summary["plant_urdf"].as_str(), Some("robots/rrp.urdf"), "{label}");
    }
    std::fs::remove_dir_all(&out).unwrap();
}

/// A failed run has no error floor in the comparison table, as in the
/// robustness table and summary.json (`RunStatus::error_floor`): on the
/// path to 2 mm short of full stretch the paper-pure law loses sliding at
/// t = 1.883 s and runs on, and its max ‖e‖ after 2 s stood in the floor
/// column; the transpose PD, ok, keeps its number. The CSV keeps both,
/// beside the status; the legend says what the columns hold.
#[test]
fn a_failed_run_shows_no_floor_in_the_comparison_table() {
    let out = std::env::temp_dir().join(format!("tsm-compare-floor-{}", std::process::id()));
    let text = compare_controllers(&CompareOptions {
        scenario: Some("scenarios/singular_near.toml".into()),
        urdf: None,
        tool: None,
        controllers: Some(vec!["paper".into(), "transpose_pd".into()]),
        plants: false,
        tune: false,
        out: Some(out.clone()),
        duration: Some(2.3),
        no_plots: true,
        quiet: true,
    })
    .unwrap();
    let row = |label: &str| {
        text.lines()
            .find(|l| l.starts_with(&format!("| {label} |")))
            .unwrap_or_else(|| panic!("no row {label}: {text}"))
            .split(" | ")
            .map(str::to_string)
            .collect::<Vec<_>>()
    };
    let (paper, pd) = (row("paper"), row("transpose_pd"));
    assert!(paper.last().unwrap().contains("sliding lost"), "{paper:?}");
    assert_eq!((paper[2].as_str(), paper[3].as_str()), ("–", "–"), "{paper:?}");
    assert!(
        pd[2].parse::<f64>().is_ok() && pd[3].parse::<f64>().is_ok(),
        "{pd:?}"
    );
    let md = std::fs::read_to_string(out.join("comparison.md")).unwrap();
    assert!(md.contains("shown for ok runs only"), "the legend");
    let csv = std::fs::read_to_string(out.join("comparison.csv")).unwrap();
    let paper_csv = csv.lines().find(|l| l.starts_with("paper,")).unwrap();
    assert!(paper_csv.contains(",failed,"), "{paper_csv}");
    std::fs::remove_dir_all(&out).unwrap();
}

/// Why the singular scenarios state their region: the whole swept box of the
/// through path contains q2 = 0, where λ = 0. No sample needs to land on it:
/// det J changes sign across the samples, so λ = 0 and ρ = 1, and the setup
/// refuses the finite-time law (before, ρ ≈ 1 − 10⁻⁵ was accepted and the
/// loop diverged within milliseconds).
#[test]
fn singular_path_without_explicit_bounds_is_refused_for_the_finite_time_law() {
    let mut sc = load("singular_through");
    sc.bounds.region_lower = None;
    sc.bounds.region_upper = None;
    sc.duration = 2.5; // the swept box holds the stretch at t = 2 s
    let e = tsm_testbed::sim::closed_loop::Setup::new(&sc)
        .err()
        .expect("refused");
    assert_eq!(e.field, "bounds.rho", "{e}");
    assert!(e.problem.contains("λ = 0"), "{e}");
    assert!(e.fix.contains("bounds.margin around it"), "{e}");
    // The baselines need no bounds: the same scenario sets up for them.
    let mut ct = sc.clone();
    ct.controller = ControllerSpec::baseline(compare::TUNED_COMPUTED_TORQUE);
    let setup = tsm_testbed::sim::closed_loop::Setup::new(&ct).unwrap();
    assert!(setup.bounds.is_none());
}

/// The `default` and `paper` presets are the controllers of
/// scenarios/default.toml and scenarios/paper.toml (written twice: the presets
/// must not drift from the scenarios the README reports).
#[test]
fn finite_time_presets_equal_their_scenario_files() {
    let base = load("comparison");
    for name in ["default", "paper"] {
        let preset = compare::preset(name, &base).unwrap();
        assert_eq!(preset.spec, load(name).controller, "preset {name}");
    }
}

/// PID computed torque with a perfect model: at the second call, after one
/// period h at error e0, the plant obeys ë + K_d ė + K_p e + K_i z = 0 with
/// z = h e0 (left Riemann sum; the anti-windup limit far away), at every state.
#[test]
fn pid_computed_torque_with_a_perfect_model_gives_the_integral_error_dynamics() {
    let (kp, kd, ki, h) = (300.0, 30.0, 1000.0, 1e-3);
    for ((m0, r0), (m, r)) in cases().into_iter().zip(cases().into_iter().skip(1)) {
        let gains = BaselineGains::PidComputedTorque {
            kp,
            kd,
            ki,
            i_max: 1e6,
        };
        let mut c = BaselineController::new(scara(), gains);
        let first = c.update(0.0, &m0, &r0);
        let z = Vector2::new(first.e[0], first.e[1]) * h;
        let out = c.update(h, &m, &r);
        let (e, ed, edd) = scara::errors(m.q.as_slice(), m.qd.as_slice(), &out.tau, &r);
        let residual = edd + ed * kd + e * kp + z * ki;
        let scale = (e * kp).norm() + (ed * kd).norm() + (z * ki).norm() + 1.0;
        assert!(
            residual.norm() < 1e-10 * scale,
            "residual {residual} at q = {}",
            m.q
        );
    }
}

/// The anti-windup clamp: held at a constant error, the integral's share of
/// the commanded acceleration grows as K_i e t, then stops at ±a_I per axis,
/// so the torque moves by exactly −M J⁻¹ a_I sign(e) (closed-form M and J)
/// however long the error lasts.
#[test]
fn pid_anti_windup_stops_the_integral_at_its_limit() {
    let (kp, kd, ki, i_max) = (36.0, 12.0, 64.0, 0.5);
    let (m, r) = cases().remove(3);
    let mut c = BaselineController::new(scara(), BaselineGains::PidComputedTorque { kp, kd, ki, i_max });
    let tau0 = c.update(0.0, &m, &r).tau;
    let q = m.q.as_slice();
    let (mass, j) = (scara::mass(q), scara::jacobian(q));
    let to_torque = |a: Vector2<f64>| mass * j.try_inverse().unwrap() * a;
    let e = c.update(0.0, &m, &r).e; // the same measurement: the same error
    let e = Vector2::new(e[0], e[1]);
    // A short hold, inside the limit: Δτ = −M J⁻¹ K_i e t.
    let t = 1e-3;
    let mut c2 = BaselineController::new(scara(), BaselineGains::PidComputedTorque { kp, kd, ki, i_max });
    c2.update(0.0, &m, &r);
    let d_short = c2.update(t, &m, &r).tau - &tau0;
    let exact_short = to_torque(-e * ki * t);
    assert!((Vector2::new(d_short[0], d_short[1]) - exact_short).norm() < 1e-9 * exact_short.norm());
    // After a long hold (and again later): clamped.
    let exact_long = to_torque(-e.map(f64::signum) * i_max);
    for t in [100.0, 1000.0] {
        let d = c.update(t, &m, &r).tau - &tau0;
        assert!(
            (Vector2::new(d[0], d[1]) - exact_long).norm() < 1e-9 * exact_long.norm(),
            "Δτ = {d} at t = {t}, clamp gives {exact_long}"
        );
    }
}

/// The default scenario on the analytic plant, perfect model, no
/// disturbance, `duration` s, with `spec` as its controller.
/// A run with its rows kept (short runs only).
struct Recorded {
    setup: tsm_testbed::sim::closed_loop::Setup,
    log: tsm_testbed::sim::closed_loop::RunLog,
}

fn perfect_model_run(spec: ControllerSpec, duration: f64, extra: &str) -> Recorded {
    let text = format!(
        r#"
name = "perfect"
duration = {duration}
[plant]
urdf = "robots/scara.urdf"
kind = "analytic"
{extra}
[initial]
task_offset = [0.03, -0.02]
q_seed = [0.0, 1.5]
[controller]
kind = "computed_torque"
kp = 1
kd = 1
"#
    );
    let mut sc = Scenario::parse(&text).unwrap();
    sc.controller = spec;
    let (setup, run, log) = tsm_testbed::sim::closed_loop::record(&sc).unwrap();
    assert!(run.status.is_ok(), "{}", run.status.text());
    Recorded { setup, log }
}

const CIRCLE: &str = r#"[trajectory]
kind = "circle"
center = [0.35, 0.25]
radius = 0.1
period = 4.0"#;

/// In closed loop (analytic plant, perfect model, no disturbance) the PID
/// with the error polynomial (s + ω)³ follows the closed form: with
/// z(0) = 0, e(0) = e0, ė(0) = ė0 = −ṗ_d(0), e(t) = (e0 + (ė0 + ω e0) t −
/// ω (ė0 + 2ω e0) t²/2) e^(−ωt). As for computed torque, the 1 ms hold is a
/// delay of h/2 (ω h/2 = 0.5 %): within 1 % of e0.
#[test]
fn pid_closed_loop_follows_the_cubic_solution() {
    let w = 10.0;
    let spec = ControllerSpec::baseline(BaselineGains::pid_triple_pole(w, 1e6));
    let run = perfect_model_run(spec, 1.0, CIRCLE);
    let e0 = &run.log.rows[0].e;
    let ed0 = -run.setup.scenario.trajectory.at(0.0).v;
    let mut worst: f64 = 0.0;
    for row in &run.log.rows {
        let t = row.t;
        let exact = (e0 + (&ed0 + e0 * w) * t - (&ed0 + e0 * (2.0 * w)) * (w * t * t / 2.0)) * (-w * t).exp();
        worst = worst.max((&row.e - exact).norm());
    }
    assert!(
        worst < 0.01 * e0.norm(),
        "max deviation {worst:e} m from the cubic solution"
    );
}

/// A constant 0.5 N force on the tool, holding a point: computed torque
/// keeps the closed-form offset e_ss = J M⁻¹ Jᵀ F / K_p (task-space
/// acceleration of the force over the stiffness; closed-form M, J at the
/// final q), within 2 %; the PID's integral removes it — its final error is
/// below 1e-3 of that offset.
#[test]
fn integral_action_removes_a_constant_force_offset() {
    let hold = r#"[trajectory]
kind = "hold"
point = [0.45, 0.3]
[[disturbances]]
kind = "constant_force"
force = [0.5, -0.3, 0.0]
bound_scale = 1.0"#;
    let w = 10.0;
    let ct = perfect_model_run(
        ControllerSpec::baseline(BaselineGains::ComputedTorque {
            kp: w * w,
            kd: 2.0 * w,
        }),
        2.5,
        hold,
    );
    let last = ct.log.rows.last().unwrap();
    let q = last.q.as_slice();
    let (mass, j) = (scara::mass(q), scara::jacobian(q));
    let f = Vector2::new(0.5, -0.3);
    let e_ss = j * mass.try_inverse().unwrap() * j.transpose() * f / (w * w);
    let e_ct = Vector2::new(last.e[0], last.e[1]);
    assert!(
        (e_ct - e_ss).norm() < 0.02 * e_ss.norm(),
        "CT offset {e_ct} vs closed form {e_ss}"
    );
    let pid = perfect_model_run(
        ControllerSpec::baseline(BaselineGains::pid_triple_pole(w, 5.0)),
        2.5,
        hold,
    );
    let e_pid = pid.log.rows.last().unwrap().e.norm();
    assert!(
        e_pid < 1e-3 * e_ss.norm(),
        "PID final error {e_pid:e} vs offset {:e}",
        e_ss.norm()
    );
}

/// Super-twisting with a perfect model, first call (ν = 0): σ̇ = ë + Λ ė =
/// −k1 sig(σ)^½ with σ = ė + Λ e, element-wise, at every state.
#[test]
fn super_twisting_with_a_perfect_model_gives_its_sliding_dynamics() {
    let (lambda, k1, k2) = (5.0, 3.0, 4.0);
    for (m, r) in cases() {
        let mut c = BaselineController::new(scara(), BaselineGains::SuperTwisting { lambda, k1, k2 });
        let out = c.update(0.0, &m, &r);
        let (e, ed, edd) = scara::errors(m.q.as_slice(), m.qd.as_slice(), &out.tau, &r);
        let sigma = ed + e * lambda;
        let sigma_dot = edd + ed * lambda;
        let expect = -sigma.map(|x| k1 * x.abs().sqrt() * x.signum());
        assert!(
            (sigma_dot - expect).norm() < 1e-9 * (expect.norm() + 1.0),
            "σ̇ {sigma_dot} vs {expect}"
        );
        assert!((Vector2::new(out.s[0], out.s[1]) - sigma).norm() < 1e-12);
    }
}

/// Under the same constant force, super-twisting (Levant's gains for
/// L = 10 m/s³) rejects it without an offset, like a discontinuous sliding
/// mode with the same switching level (K = k2, φ → 0: sign(s)), but with a
/// continuous control: its torque moves per step after 1 s by less than a
/// tenth of the discontinuous law's, whose switching costs ≈ 2K‖M J⁻¹‖ per
/// step (measured: 0.022 against 30 N·m). Its sliding band in discrete time
/// is O(h²) against the sign law's O(h), so its floor is below a tenth of
/// the sign law's (measured 2.9e-6 against 2.1e-4 m) and below 1 % of the
/// offset computed torque (ω = 10) keeps under that force.
#[test]
fn super_twisting_rejects_a_constant_force_with_a_continuous_control() {
    let hold = r#"[trajectory]
kind = "hold"
point = [0.45, 0.3]
[[disturbances]]
kind = "constant_force"
force = [0.5, -0.3, 0.0]
bound_scale = 1.0"#;
    let st_gains = BaselineGains::super_twisting_levant(5.0, 10.0);
    let BaselineGains::SuperTwisting { k2, .. } = st_gains else {
        unreachable!()
    };
    let st = perfect_model_run(ControllerSpec::baseline(st_gains), 2.5, hold);
    let sign = perfect_model_run(
        ControllerSpec::baseline(BaselineGains::SlidingMode {
            lambda: 5.0,
            k: k2,
            phi: 1e-9,
        }),
        2.5,
        hold,
    );
    let max_step = |run: &Recorded| {
        run.log
            .rows
            .windows(2)
            .filter(|w| w[0].t >= 1.0)
            .map(|w| (&w[1].tau - &w[0].tau).amax())
            .fold(0.0, f64::max)
    };
    let (st_step, sign_step) = (max_step(&st), max_step(&sign));
    assert!(
        st_step < 0.1 * sign_step,
        "super-twisting steps {st_step:e} vs sign {sign_step:e} N·m"
    );
    let floor = |run: &Recorded| {
        run.log
            .rows
            .iter()
            .filter(|r| r.t >= 2.0)
            .map(|r| r.e.norm())
            .fold(0.0, f64::max)
    };
    let last = st.log.rows.last().unwrap();
    let q = last.q.as_slice();
    let (mass, j) = (scara::mass(q), scara::jacobian(q));
    let offset_ct =
        (j * mass.try_inverse().unwrap() * j.transpose() * Vector2::new(0.5, -0.3) / 100.0).norm();
    assert!(
        floor(&st) < 0.01 * offset_ct,
        "super-twisting floor {:e} vs CT offset {offset_ct:e}",
        floor(&st)
    );
    assert!(
        floor(&st) < 0.1 * floor(&sign),
        "super-twisting floor {:e} vs sign {:e}",
        floor(&st),
        floor(&sign)
    );
}

/// `compare` prints each run's summary.json warnings under its table, in
/// comparison.md too, as `run` does under its own (it printed none:
/// singular_near's region that its path leaves went unsaid).
#[test]
fn compare_prints_each_runs_warnings_under_the_table() {
    let out = std::env::temp_dir().join(format!("tsm-compare-warnings-{}", std::process::id()));
    let text = compare_controllers(&compare_options(
        "scenarios/singular_near.toml",
        &["scenario"],
        &out,
    ))
    .unwrap();
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("scenario/summary.json")).unwrap()).unwrap();
    let warnings = json["warnings"].as_array().unwrap();
    assert!(!warnings.is_empty(), "singular_near's region warning");
    let md = std::fs::read_to_string(out.join("comparison.md")).unwrap();
    for w in warnings {
        let line = format!("WARNING (scenario): {}", w.as_str().unwrap());
        assert!(text.contains(&line) && md.contains(&line), "{line}\n{text}");
    }
    std::fs::remove_dir_all(&out).unwrap();
}

/// A scenario whose set-up refuses every row is bad input (exit 2 from the
/// binary), as it is for `run`: the error names the file and the field
/// (compare printed a table of refusals and exited 0).
#[test]
fn compare_refuses_a_scenario_every_row_refuses() {
    let out = std::env::temp_dir().join(format!("tsm-compare-all-refused-{}", std::process::id()));
    let e = compare_controllers(&compare_options(
        "scenarios/fixture_on_path.toml",
        &["scenario", "computed_torque"],
        &out,
    ))
    .expect_err("refused");
    assert_eq!(e.field, "obstacles", "{e}");
    assert!(e.to_string().contains("fixture_on_path.toml"), "{e}");
    assert!(!out.join("comparison.md").exists());
    let _ = std::fs::remove_dir_all(&out);
}

/// QA: the gain search's table printed a "max ‖e‖ after 2 s" for failed
/// candidates, which README says no table shows (a failed run's metrics
/// describe the run, not an error floor; the comparison table has "–").
/// One run's metrics, as an ok and as a failed candidate: only the ok one
/// shows its floor; both show their peak |τ|.
#[test]
fn the_gain_search_table_shows_no_floor_for_a_failed_candidate() {
    let mut sc = load("default");
    sc.duration = 2.5;
    sc.plant.kind = PlantKind::Analytic;
    let (_, run) = tsm_testbed::sim::closed_loop::simulate(&sc).unwrap();
    let m = run.metrics;
    assert!(m.max_error_after_2s.is_finite());
    let candidate = |ok: bool| compare::Candidate {
        gains: compare::TUNED_COMPUTED_TORQUE,
        metrics: Some(m.clone()),
        ok,
        rejected: (!ok).then(|| "failed: a reason".to_string()),
    };
    let search = compare::Search {
        kind: tsm_testbed::scenario::ControllerKind::ComputedTorque,
        budget: 1e3,
        candidates: vec![candidate(true), candidate(false)],
        winner: Some(0),
    };
    let table = tsm_testbed::report::comparison::search_table(&search);
    let rows: Vec<&str> = table.lines().filter(|l| l.starts_with("| kp")).collect();
    assert_eq!(rows.len(), 2, "{table}");
    let cells = |r: &str| r.split(" | ").map(str::to_string).collect::<Vec<_>>();
    let (ok, failed) = (cells(rows[0]), cells(rows[1]));
    assert!(ok[1].contains('e'), "the ok row's floor: {table}");
    assert_eq!(failed[1], "–", "{table}");
    assert_eq!(ok[2], failed[2], "both show the run's peak |τ|: {table}");
}
