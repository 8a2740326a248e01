//! The run status (src/sim/status.rs) on hand-made logs, so that each rule of
//! its definition is checked exactly: the band B = 2γ(h + τ_d) + δ + 4 c3 σ_q̈,
//! the persistence T_PERSIST, the reaching window T_REACH, the effort limit,
//! and the summary.json / table wording of a failed run.

use nalgebra::DVector;
use tsm_testbed::report::mismatch::Mismatch;
use tsm_testbed::report::run_report;
use tsm_testbed::scenario::Scenario;
use tsm_testbed::sim::closed_loop::{LogRow, RunLog, Setup};
use tsm_testbed::sim::status::{
    Band, Divergence, Failure, RunStatus, SlidingLoss, T_PERSIST, T_REACH, sliding_lost,
};

/// The default scenario with a constant boundary layer δ = 0.005 m/s² (the
/// band's δ term is then exercised; the recommended switching has none).
fn setup(extra: &str) -> Setup {
    let text = std::fs::read_to_string("scenarios/default.toml")
        .unwrap()
        .replacen(
            "poles = 8 ",
            "switching = { boundary_layer = 0.005 }\npoles = 8 ",
            1,
        );
    assert!(
        text.contains("boundary_layer"),
        "default.toml has no `poles = 8 ` line"
    );
    Setup::new(&Scenario::parse(&format!("{text}\n{extra}\n")).unwrap()).unwrap()
}

/// A converged log (‖e‖ = 1e-6 m) of `steps` rows at h = 1 ms with γ = 10 m/s³
/// and ‖s‖ = `s(t)` along s1.
fn log(steps: usize, s: impl Fn(f64) -> f64) -> RunLog {
    let z = || DVector::zeros(2);
    let rows = (0..steps)
        .map(|k| {
            let t = k as f64 * 1e-3;
            LogRow {
                t,
                q: DVector::from_column_slice(&[0.3, 1.0]),
                qd: z(),
                qdd: z(),
                q_meas: DVector::from_column_slice(&[0.3, 1.0]),
                qd_meas: z(),
                qdd_meas: z(),
                alpha0: 0.0,
                alpha1: 0.0,
                d_norm: 0.0,
                p: z(),
                pd: z(),
                e: DVector::from_column_slice(&[1e-6, 0.0]),
                s: DVector::from_column_slice(&[s(t), 0.0]),
                tau: DVector::from_column_slice(&[1.0, -1.0]),
                tau_cmd: DVector::from_column_slice(&[1.0, -1.0]),
                gamma: 10.0,
                clearance: f64::INFINITY,
            }
        })
        .collect();
    RunLog {
        rows,
        stop: None,
        stops: Vec::new(),
        contacts: Vec::new(),
        min_clearance: None,
    }
}

/// The band of the default scenario with δ = 0.005: h = 1 ms, ideal sensor:
/// B = 2 · 10 · 1e-3 + 0.005 = 0.025 m/s² at γ = 10 m/s³. With a 50 Hz low
/// pass on noisy q̇ it gains the filter's delay and the noise term.
#[test]
fn band_is_as_defined() {
    let b = Band::of(&setup("")).expect("the finite-time law has a band");
    assert!((b.at(10.0) - 0.025).abs() < 1e-15, "{b:?}");
    let noisy = setup("[sensor]\nqd_noise = 1e-3\nqdd_filter = \"low_pass\"\nqdd_cutoff = 50");
    let b = Band::of(&noisy).expect("finite-time");
    let tau_d = 1.0 / (2.0 * std::f64::consts::PI * 50.0);
    let beta = 1e-3 / (1e-3 + tau_d);
    let sigma = beta * 1e-3 / 1e-3 * (2.0 / (2.0 - beta)).sqrt();
    let want = 2.0 * 10.0 * (1e-3 + tau_d) + 0.005 + 4.0 * noisy.bounds.as_ref().unwrap().c3 * sigma;
    assert!((b.at(10.0) - want).abs() < 1e-12, "{} vs {want}", b.at(10.0));
}

/// Out of the band for T_PERSIST (21 instants at 1 kHz) is lost; one instant
/// less is not; an excursion that ends before T_REACH is the reaching phase;
/// the loss is reported where the excursion began.
#[test]
fn persistence_and_reach_are_as_defined() {
    let su = setup("");
    let out = 0.05; // m/s², twice the band
    let n = (T_PERSIST / 1e-3).round() as usize; // 20 periods
    let from = 1.0;
    let short = log(2000, |t| {
        if t >= from && t < from + (n as f64 - 0.5) * 1e-3 {
            out
        } else {
            0.0
        }
    });
    assert_eq!(
        sliding_lost(&su, &short.rows),
        None,
        "{n} instants out is not yet lost"
    );
    let long = log(2000, |t| {
        if t >= from && t < from + (n as f64 + 0.5) * 1e-3 {
            out
        } else {
            0.0
        }
    });
    match sliding_lost(&su, &long.rows) {
        Some(Failure::SlidingLost { t, .. }) => assert!((t - from).abs() < 1e-9, "at {t}"),
        other => panic!("{other:?}"),
    }
    // Inside the reaching window only: ignored, however large.
    let reach = log(2000, |t| if t < T_REACH - 0.01 { 100.0 } else { 0.0 });
    assert_eq!(sliding_lost(&su, &reach.rows), None);
    // Out since the start, falling faster than η but never back in the band
    // by the end of the run: lost at the start.
    let never = log(2000, |t| 1.0 - 0.1 * t);
    match sliding_lost(&su, &never.rows) {
        Some(Failure::SlidingLost { t, how, .. }) => {
            assert_eq!((t, how), (0.0, SlidingLoss::NeverReached))
        }
        other => panic!("{other:?}"),
    }
    // A kick the law takes 0.8 s to bring back (a joint carrying its weight
    // under a wrong mass): ‖s‖ falls all the way, then stays in the band —
    // reaching, not a loss (a stranger's RP arm did this, and failed).
    let slow = log(2000, |t| {
        if t > 0.0 && t < 0.8 {
            2.0 * (1.0 - t / 0.8) + 0.03
        } else {
            0.0
        }
    });
    assert_eq!(sliding_lost(&su, &slow.rows), None);
    // Reaching, but ‖s‖ rises from 0.2 s by more than the band (0.025 m/s²)
    // above its lowest value since T_REACH, and stays up: lost where it rose.
    let grows = log(2000, |t| {
        if t <= 0.0 {
            0.0
        } else if t < 0.2 - 1e-9 {
            1.0
        } else {
            1.1
        }
    });
    match sliding_lost(&su, &grows.rows) {
        Some(Failure::SlidingLost { t, how, .. }) => {
            assert!((t - 0.2).abs() < 1e-9, "at {t}");
            assert_eq!(how, SlidingLoss::SlowReaching);
        }
        other => panic!("{other:?}"),
    }
    // A wobble of less than the band (0.02 of 0.025 m/s², peak to trough)
    // on a fall faster than η is noise, not a loss...
    let wobble = log(2000, |t| {
        if t > 0.0 && t < 1.0 {
            1.0 - 0.9 * t + 0.01 * (60.0 * t).sin()
        } else {
            0.0
        }
    });
    assert_eq!(sliding_lost(&su, &wobble.rows), None);
    // ...but ‖s‖ held flat while reaching falls short of η (0.05 m/s³ here):
    // lost once it lags the η line from T_REACH by more than the band, i.e.
    // from T_REACH + 0.025/0.05 = 0.6 s, established 20 ms later.
    let flat = log(2000, |t| if t > 0.0 && t < 1.5 { 1.0 } else { 0.0 });
    match sliding_lost(&su, &flat.rows) {
        Some(Failure::SlidingLost { t, how, .. }) => {
            assert!((t - 0.6).abs() < 1.5e-3, "at {t}");
            assert_eq!(how, SlidingLoss::SlowReaching);
        }
        other => panic!("{other:?}"),
    }
    // Back in the band, then out for T_PERSIST: left the band.
    match sliding_lost(&su, &long.rows) {
        Some(Failure::SlidingLost { how, .. }) => assert_eq!(how, SlidingLoss::LeftBand),
        other => panic!("{other:?}"),
    }
    // Just inside the band, all the time: fine.
    let inside = log(2000, |_| 0.0249);
    assert!(RunStatus::of(&su, &inside).is_ok());
}

/// A commanded torque beyond the URDF effort limit (elbow: 30 N·m) fails the run.
#[test]
fn effort_beyond_the_urdf_limit_fails() {
    let su = setup("");
    let mut l = log(1000, |_| 0.0);
    l.rows[700].tau_cmd[1] = -31.0;
    match RunStatus::of(&su, &l).failures.as_slice() {
        [Failure::Effort { t, joint, limit, .. }] => {
            assert!((t - 0.7).abs() < 1e-12);
            assert_eq!(joint, "elbow");
            assert_eq!(*limit, 30.0);
        }
        other => panic!("{other:?}"),
    }
    // A command just past the limit reads as past it: the reason gives the
    // excess, which three significant digits of |τ| alone would round away
    // ("|τ| = 3.000e1 … exceeds its URDF effort limit 30").
    l.rows[700].tau_cmd[1] = -30.004;
    let status = RunStatus::of(&su, &l);
    let reason = status.reason();
    assert!(
        reason.contains("exceeds its URDF effort limit 30 by 4.00e-3"),
        "{reason}"
    );
}

/// A run that never settles below 1e-3 m while s holds is "no convergence";
/// a loop failure is reported with its own message.
#[test]
fn no_convergence_and_loop_failures_are_reported() {
    let su = setup("");
    let mut l = log(1000, |_| 0.0);
    for r in &mut l.rows {
        r.e[0] = 2e-3;
    }
    assert_eq!(RunStatus::of(&su, &l).label(), "no convergence");
    // Its reason names the causes beyond a disturbance bound (it named only
    // that, in runs that had no disturbance): noise, mismatch, kinematics.
    let mut long = log(3001, |_| 0.0);
    for r in &mut long.rows {
        r.e[0] = 2e-3;
    }
    let reason = RunStatus::of(&su, &long).reason();
    assert!(
        reason.contains("measurement noise") && reason.contains("[model.scale] length"),
        "{reason}"
    );
    // Below 1e-3 m only over the run's last 5 % (3 s run, from 2.85 s): not
    // seen to settle (MIN_HOLD = 10 %), so still no convergence, and T(1e-3)
    // is "never" in the metrics; from 2.69 s on (just over 10 %) it counts.
    for (from, converged) in [(2.85, false), (2.69, true)] {
        let mut l = log(3001, |_| 0.0);
        for r in &mut l.rows {
            r.e[0] = if r.t < from - 1e-9 { 2e-3 } else { 5e-4 };
        }
        let mut m = tsm_testbed::sim::status::Monitor::new(&su);
        for r in &l.rows {
            m.push(r);
        }
        let (metrics, status) = m.finish(None, &[], &[]);
        assert_eq!(status, RunStatus::of(&su, &l));
        assert_eq!(status.is_ok(), converged, "from {from} s: {}", status.text());
        let t3 = metrics.convergence_time.below_1e_3;
        assert_eq!(t3.is_some(), converged, "from {from} s: {t3:?}");
        if converged {
            assert!((t3.unwrap() - from).abs() < 1.5e-3, "{t3:?}");
        } else {
            // The verdict says when ‖e‖ came below, and how little was left.
            assert!(
                status
                    .text()
                    .contains("below it only from t = 2.850 s, the last 0.150 s of the run"),
                "{}",
                status.text()
            );
        }
    }
    let mut l = log(1000, |_| 0.0);
    l.stop = Some(Failure::Diverged {
        t: 0.5,
        cause: Divergence::NonFiniteState,
    });
    let st = RunStatus::of(&su, &l);
    assert_eq!(st.label(), "diverged");
    assert!(
        st.text()
            .starts_with("failed: diverged at t = 0.5000 s (non-finite plant state)"),
        "{}",
        st.text()
    );
}

/// A failed run's summary.json gives the status and failures, no floor, and
/// the mismatch section; the terminal table prints the status and one
/// mismatch line.
#[test]
fn summary_and_table_of_a_failed_run() {
    let su = setup(
        "[model]\nurdf = \"robots/scara.urdf\"\n[sensor]\nq_noise = 1e-5\n[plant.actuator]\nbandwidth = [50.0, 60.0]\n[[disturbances]]\nkind = \"viscous_friction\"\ncoefficient = 2.0",
    );
    let l = log(3000, |_| 0.05);
    let dir = std::env::temp_dir().join(format!("tsm-status-test-{}", std::process::id()));
    let (_, table) = run_report::write_recorded(&dir, &su, &l, false).unwrap();
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(json["status"], "failed");
    assert!(
        json["reason"]
            .as_str()
            .unwrap()
            .starts_with("sliding lost at t = ")
    );
    assert_eq!(json["failures"][0]["kind"], "sliding_lost");
    assert!(json["error_floor"].is_null());
    let mm = &json["mismatch"];
    assert_eq!(mm["controller_urdf"], "robots/scara.urdf");
    assert_eq!(mm["scale"]["mass"], 1.3);
    assert_eq!(mm["friction"][0], "viscous 2 N·m·s/rad per joint");
    assert!(mm["sensor"].as_str().unwrap().contains("σ_q = 1e-5"));
    assert_eq!(mm["links"].as_array().unwrap().len(), 2);
    let summary = Mismatch::of(&su).summary;
    assert_eq!(mm["summary"], summary.as_str());
    assert!(
        summary.contains("masses ×1.3") && summary.contains("viscous") && summary.contains("substeps"),
        "{summary}"
    );
    let lines_of = |label: &str| -> Vec<&str> {
        table
            .lines()
            .filter(|l| l.trim_start().starts_with(label))
            .collect()
    };
    let mismatch_lines = lines_of("mismatch");
    assert_eq!(mismatch_lines.len(), 1, "{table}");
    // The drives' lag is a mismatch (the law does not model it); the
    // disturbances are named on a line of their own.
    assert_eq!(mm["drives"], "first-order lag [50.0, 60.0] Hz");
    assert!(
        mismatch_lines[0].contains("drives: first-order lag [50.0, 60.0] Hz"),
        "{table}"
    );
    let disturbance_lines = lines_of("disturbances (plant only)");
    assert_eq!(disturbance_lines.len(), 1, "{table}");
    assert!(disturbance_lines[0].contains("viscous_friction"), "{table}");
    // report.html's header says the same.
    let html = std::fs::read_to_string(dir.join("report.html")).unwrap();
    let at = html
        .find("disturbances (plant only)")
        .expect("a disturbances row in report.html");
    assert!(
        html[at..].find("viscous_friction").is_some_and(|k| k < 200),
        "{}",
        &html[at..at + 300]
    );
    assert!(
        table.contains("status                               failed: sliding lost"),
        "{table}"
    );
    assert!(table.contains("not an error floor"));
    // log.csv: the true and the measured columns side by side.
    let header = std::fs::read_to_string(dir.join("log.csv")).unwrap();
    let header = header.lines().next().unwrap();
    for col in [
        "q1",
        "qd2",
        "qdd1",
        "q_meas1",
        "qd_meas2",
        "qdd_meas2",
        "alpha0",
        "alpha1",
        "d_norm",
    ] {
        assert!(header.split(',').any(|c| c == col), "{col} missing from {header}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The robustness command on a small directory: one row per scenario, in
/// name order, a failed run showing its failure instead of a floor.
#[test]
fn robustness_table_of_a_directory() {
    let base = std::env::temp_dir().join(format!("tsm-robustness-test-{}", std::process::id()));
    let dir = base.join("scenarios");
    std::fs::create_dir_all(&dir).unwrap();
    for name in ["model_plus30", "understated_bound"] {
        let text = std::fs::read_to_string(format!("scenarios/robustness/{name}.toml"))
            .unwrap()
            .replace("duration = 4.0", "duration = 1.0");
        std::fs::write(dir.join(format!("{name}.toml")), text).unwrap();
    }
    let mut seen = Vec::new();
    let (rows, table) = tsm_testbed::report::robustness::run_dir(&dir, &base.join("out"), &mut |r| {
        seen.push(r.scenario.clone())
    })
    .unwrap();
    assert_eq!(seen, ["model_plus30", "understated_bound"]);
    assert_eq!(rows.len(), 2);
    let lines: Vec<&str> = table.lines().collect();
    assert_eq!(lines.len(), 4, "{table}");
    assert!(
        lines[2].starts_with("| model_plus30 |") && lines[2].ends_with("| ok |"),
        "{}",
        lines[2]
    );
    assert!(lines[3].starts_with("| understated_bound | — |"), "{}", lines[3]);
    assert!(lines[3].contains("sliding lost at t = "), "{}", lines[3]);
    assert_eq!(
        std::fs::read_to_string(base.join("out/robustness.md")).unwrap(),
        table
    );
    assert!(base.join("out/understated_bound/summary.json").exists());
    // A bad file sorted after a good one: refused before anything runs,
    // naming the file and the field; the good one leaves no outputs.
    std::fs::write(
        dir.join("zz_broken.toml"),
        std::fs::read_to_string(dir.join("model_plus30.toml"))
            .unwrap()
            .replace("[plant]\n", "[plant]\nsubstep = 4\n"),
    )
    .unwrap();
    let out = base.join("out_broken");
    let err = tsm_testbed::report::robustness::run_dir(&dir, &out, &mut |_| {}).unwrap_err();
    let msg = err.to_string();
    assert!(
        msg.contains("zz_broken.toml") && msg.contains("plant.substep"),
        "{msg}"
    );
    assert!(!out.exists(), "a run started before the bad file was refused");
    std::fs::remove_dir_all(&base).unwrap();
}

/// A baseline has no switching gain: its effort failure names its own
/// command, not "the bounds" and a γ of 0 (found re-measuring
/// `compare --controllers super_twisting --scenario scenarios/singular_through.toml`).
#[test]
fn effort_failure_of_a_law_without_gamma_blames_its_command() {
    let f = |gamma: f64| {
        Failure::Effort {
            t: 1.9,
            joint: "shoulder".into(),
            tau: 97.5,
            limit: 60.0,
            gamma,
        }
        .to_string()
    };
    let baseline = f(0.0);
    assert!(
        baseline.contains("the controller demands more") && !baseline.contains("γ"),
        "{baseline}"
    );
    let law = f(2.5e3);
    assert!(
        law.contains("γ = 2.5000e3 m/s³") && law.contains("the bounds demand"),
        "{law}"
    );
}

/// At the first instant the law's torque is its model's inverse dynamics
/// (v(0)), so an effort failure there blames the model, not the bounds: a
/// vertical arm whose controller believes it 10× heavier cannot even be held
/// by its drives in the model's opinion.
#[test]
fn effort_failure_at_the_first_instant_blames_the_model() {
    let text = std::fs::read_to_string("scenarios/generalization/vertical_circle_1x.toml").unwrap();
    let sc = Scenario::parse(&text.replace("mass = 1.3", "mass = 10.0")).unwrap();
    assert!(
        sc.model.scale.mass == 10.0,
        "vertical_circle_1x.toml has no `mass = 1.3`"
    );
    let (_, run) = tsm_testbed::sim::closed_loop::simulate(&sc).unwrap();
    let first = run.status.failures.first().expect("fails");
    match first {
        Failure::Effort { t, .. } => assert_eq!(*t, 0.0, "{first}"),
        other => panic!("expected an effort failure at t = 0, got {other}"),
    }
    let msg = first.to_string();
    assert!(
        msg.contains("the controller model's own inverse dynamics") && !msg.contains("the bounds demand"),
        "{msg}"
    );
}

/// A baseline promises no convergence, so its floor is its result however
/// large — unless it is off the path: after 2 s farther from the path than
/// half the path's span (here a 10 cm circle's radius), than it started
/// (3 cm) and than 1 mm.
#[test]
fn a_baseline_fails_only_off_the_path() {
    let text = std::fs::read_to_string("scenarios/default.toml")
        .unwrap()
        .replacen(
            "kind = \"finite_time\"",
            "kind = \"computed_torque\"\nkp = 25\nkd = 10",
            1,
        );
    let text: Vec<&str> = text.lines().filter(|l| !l.starts_with("poles")).collect();
    let su = Setup::new(&Scenario::parse(&text.join("\n")).unwrap()).unwrap();
    assert!(su.bounds.is_none(), "computed torque is a baseline");
    // Three quarters of a 10 cm circle in 4 s as p_d: 0.2 m from its start
    // at the farthest (t = 2 s).
    let with_error = |e_after_2s: f64| {
        let mut l = log(3001, |_| 0.0);
        for r in &mut l.rows {
            let th = std::f64::consts::TAU * r.t / 4.0;
            r.pd = DVector::from_column_slice(&[0.35 + 0.1 * th.cos(), 0.25 + 0.1 * th.sin()]);
            r.e[0] = if r.t >= 2.0 { e_after_2s } else { 0.03 };
        }
        RunStatus::of(&su, &l)
    };
    // 9 cm off a 10 cm circle: a poor floor, but the baseline's result.
    assert!(with_error(0.09).is_ok(), "{}", with_error(0.09).text());
    // Holding a point (no span), started 3 cm off: 2.9 cm is the
    // baseline's result, 3.1 cm is off the path.
    let hold = |e_after_2s: f64| {
        let mut l = log(3001, |_| 0.0);
        for r in &mut l.rows {
            r.e[0] = if r.t >= 2.0 { e_after_2s } else { 0.03 };
        }
        RunStatus::of(&su, &l)
    };
    assert!(hold(0.029).is_ok());
    assert_eq!(hold(0.031).label(), "off the path");
    // Started on the point with a velocity: the kick takes the error to
    // 2 cm within the first 0.1 s (T_REACH), and that is the error it
    // started with. Brought back to 1.8 mm after 2 s: ok; left at 3 cm: off.
    let kicked = |e_after: f64| {
        let mut l = log(3001, |_| 0.0);
        for r in &mut l.rows {
            r.e[0] = if r.t == 0.0 {
                0.0
            } else if r.t <= 0.1 {
                0.02
            } else if r.t < 2.0 {
                0.01
            } else {
                e_after
            };
        }
        RunStatus::of(&su, &l)
    };
    assert!(kicked(1.8e-3).is_ok(), "{}", kicked(1.8e-3).text());
    assert_eq!(kicked(0.03).label(), "off the path");
    match with_error(0.11).failures.as_slice() {
        [
            Failure::OffPath {
                t,
                error,
                path_span,
                initial_error,
                allowed,
            },
        ] => {
            assert_eq!((*error, *initial_error), (0.11, 0.03));
            // The first instant of the largest error after 2 s.
            assert!((t - 2.0).abs() < 1e-9, "{t}");
            assert!((path_span - 0.2).abs() < 1e-9, "{path_span}");
            assert!((allowed - 0.1).abs() < 1e-9, "{allowed}");
        }
        other => panic!("{other:?}"),
    }
    // The finite-time law is judged by convergence instead: 9 cm fails it.
    let mut l = log(3001, |_| 0.0);
    for r in &mut l.rows {
        r.e[0] = 0.09;
    }
    assert_eq!(RunStatus::of(&setup(""), &l).label(), "no convergence");
}

/// report.html lists every warning summary.json holds, as the terminal
/// does (it showed none: a chattering torque read as a plain "ok" there).
#[test]
fn report_html_lists_every_warning() {
    let su = setup("");
    let mut l = log(1000, |_| 0.0);
    // A torque stepping back and forth by 2 N·m every period: chattering.
    for (k, r) in l.rows.iter_mut().enumerate() {
        let x = if k % 2 == 0 { 1.0 } else { -1.0 };
        r.tau[0] = x;
        r.tau_cmd[0] = x;
    }
    let dir = std::env::temp_dir().join(format!("tsm-status-warnings-{}", std::process::id()));
    run_report::write_recorded(&dir, &su, &l, false).unwrap();
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    let warnings: Vec<&str> = json["warnings"]
        .as_array()
        .unwrap()
        .iter()
        .map(|w| w.as_str().unwrap())
        .collect();
    assert!(warnings.iter().any(|w| w.contains("chatter")), "{warnings:?}");
    let html = std::fs::read_to_string(dir.join("report.html")).unwrap();
    for w in warnings {
        let escaped = w
            .replace('&', "&amp;")
            .replace('<', "&lt;")
            .replace('>', "&gt;")
            .replace('"', "&quot;");
        assert!(html.contains(&escaped), "report.html lacks the warning {w}");
    }
    // The SCARA's joints are all revolute: its torques are in N·m, not the
    // "N·m | N" of a robot with a prismatic joint.
    assert!(html.contains("N·m") && !html.contains("N·m | N"));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A short run whose error came below 1e-3 m too late to count says so
/// (it said "before the error settled below 1e-3 m" of an error below it).
#[test]
fn a_short_run_below_the_level_too_late_says_since_when() {
    let mut l = log(601, |_| 0.0);
    for r in &mut l.rows {
        r.e[0] = if r.t < 0.57 - 1e-9 { 2e-3 } else { 6e-4 };
    }
    let status = RunStatus::of(&setup(""), &l);
    assert_eq!(status.label(), "no convergence");
    let reason = status.reason();
    assert!(
        reason.contains("below 1e-3 m only since t = 0.570 s") && reason.contains("too short to judge"),
        "{reason}"
    );
}

/// QA: with two URDFs and `[model.scale]`, the mismatch line gave the mass
/// difference against the scaled controller model ("plant +0.015 kg" for
/// a 0.45 kg heavier plant at mass ×1.3), so a reader who applied the
/// ×1.3 it also states counted the scale twice. It is the two URDFs' own
/// difference: scara_payload.urdf adds a 0.5 kg payload to scara.urdf.
#[test]
fn the_mismatch_line_gives_the_urdfs_own_mass_difference() {
    for mass in [1.0, 1.3, 2.0] {
        let text = std::fs::read_to_string("scenarios/default.toml")
            .unwrap()
            .replacen(
                "urdf = \"robots/scara.urdf\"",
                "urdf = \"robots/scara_payload.urdf\"",
                1,
            )
            .replacen("mass = 1.3", &format!("mass = {mass:?}"), 1);
        let text = format!("{text}\n[model]\nurdf = \"robots/scara.urdf\"\n");
        let su = Setup::new(&Scenario::parse(&text).unwrap()).unwrap();
        let summary = Mismatch::of(&su).summary;
        assert!(summary.contains("(plant +0.500 kg)"), "mass ×{mass}: {summary}");
    }
}
