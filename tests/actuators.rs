//! Actuators between the law and the plant: saturation at the URDF effort,
//! rate limit and lag, the law's windup and back-calculation anti-windup, and
//! URDF velocity limits (reported, not enforced). Each on the engine plant
//! and, where the plant makes no difference to the property, the analytic one.

use std::path::Path;
use tsm_testbed::report::plant_limits::PlantLimits;
use tsm_testbed::scenario::{PlantKind, Scenario};
use tsm_testbed::sim::closed_loop::{self, LogRow, RunLog, Setup};
use tsm_testbed::sim::status::{Failure, RunStatus};

fn load(name: &str) -> Scenario {
    Scenario::load(Path::new(&format!("scenarios/{name}.toml"))).unwrap()
}

fn run(mut sc: Scenario, kind: PlantKind, duration: f64) -> (Setup, RunLog) {
    sc.plant.kind = kind;
    sc.duration = duration;
    let (setup, _, log) = closed_loop::record(&sc).unwrap();
    (setup, log)
}

const EFFORT: [f64; 2] = [1.5, 0.6]; // robots/scara_small_drives.urdf

/// Saturating drives apply exactly clamp(τ_cmd, ±effort); the saturated
/// fraction is the share of periods with |τ_cmd| ≥ effort (counted here from
/// the log); the law's excess demand is the Effort failure.
#[test]
fn saturating_drives_apply_the_clipped_command() {
    for kind in [PlantKind::Engine, PlantKind::Analytic] {
        let (setup, log) = run(load("saturation"), kind, 0.5);
        for r in &log.rows {
            for (k, e) in EFFORT.iter().enumerate() {
                let clipped = r.tau_cmd[k].clamp(-e, *e);
                assert_eq!(r.tau[k], clipped, "{kind:?} t = {}", r.t);
            }
        }
        let limits = PlantLimits::of(&setup, &log);
        for (k, e) in EFFORT.iter().enumerate() {
            let n = log.rows.iter().filter(|r| r.tau_cmd[k].abs() >= *e).count();
            let frac = n as f64 / log.rows.len() as f64;
            assert_eq!(limits.drives[k].saturated_fraction, frac, "{kind:?} joint {k}");
        }
        assert!(
            limits.drives[0].saturated_fraction > 0.5,
            "{kind:?}: the shoulder saturates"
        );
        let status = RunStatus::of(&setup, &log);
        assert!(
            status
                .failures
                .iter()
                .any(|f| matches!(f, Failure::Effort { .. })),
            "{kind:?}: {}",
            status.text()
        );
    }
}

/// `actuator_limits = false` is the ideal actuator: τ applied = τ_cmd, bit for bit.
#[test]
fn ideal_actuator_passes_the_command() {
    let mut sc = load("saturation");
    sc.plant.actuator_limits = false;
    let (setup, log) = run(sc, PlantKind::Engine, 0.3);
    assert!(log.rows.iter().any(|r| r.tau_cmd[0].abs() > EFFORT[0]));
    for r in &log.rows {
        assert!(
            r.tau
                .iter()
                .zip(r.tau_cmd.iter())
                .all(|(a, c)| a.to_bits() == c.to_bits())
        );
    }
    let limits = PlantLimits::of(&setup, &log);
    assert!(limits.drives.iter().all(|d| d.saturated_fraction == 0.0));
}

/// The lag and the rate limit in the loop: the logged applied torque follows
/// τ_a[k] = τ_a[k−1] + g (τ_cmd[k] − τ_a[k−1]), g = 1 − e^{−2π f h}, clipped to
/// τ_a[k−1] ± r h, from τ_a[0] = τ_cmd[0] (recomputed here from the logged command).
#[test]
fn lag_and_rate_limit_in_the_loop() {
    let (f, r) = ([30.0, 50.0], [40.0, 20.0]);
    for kind in [PlantKind::Engine, PlantKind::Analytic] {
        let mut sc = load("default");
        sc.plant.actuator.bandwidth = Some(f.to_vec());
        sc.plant.actuator.rate_limit = Some(r.to_vec());
        let h = sc.plant.dt;
        let (_, log) = run(sc, kind, 0.5);
        let rows: &[LogRow] = &log.rows;
        let mut lagged = rows[0].tau_cmd.clone();
        assert_eq!(rows[0].tau, rows[0].tau_cmd);
        let mut limited = 0;
        for w in rows.windows(2) {
            for k in 0..2 {
                let g = 1.0 - (-std::f64::consts::TAU * f[k] * h).exp();
                lagged[k] += g * (w[1].tau_cmd[k] - lagged[k]);
                let prev = w[0].tau[k];
                let expect = lagged[k].clamp(prev - r[k] * h, prev + r[k] * h);
                assert!((w[1].tau[k] - expect).abs() < 1e-12, "{kind:?} t = {}", w[1].t);
                if (w[1].tau[k] - prev).abs() > r[k] * h * (1.0 - 1e-9) {
                    limited += 1;
                }
            }
        }
        assert!(limited > 0, "{kind:?}: the rate limit must act in this run");
        // The lag makes the applied torque differ from the command.
        assert!(rows.iter().any(|r| (&r.tau - &r.tau_cmd).amax() > 1e-3));
    }
}

/// Windup: with saturating drives the law's integral v runs away (the command
/// goes far beyond the drive and the arm never converges); back-calculation
/// on v (T_t = 1 ms) keeps the command within a fraction of a N·m of the
/// drive and the arm converges (‖e‖ < 1e-4 m at the end of 3 s).
#[test]
fn back_calculation_stops_the_windup() {
    let (setup, log) = run(load("saturation"), PlantKind::Engine, 3.0);
    let wound = PlantLimits::of(&setup, &log);
    let end_error = |log: &RunLog| log.rows.last().unwrap().e.norm();
    assert!(
        wound.drives[0].max_command_excess > 100.0,
        "{:?}",
        wound.drives[0]
    );
    assert!(
        end_error(&log) > 1e-2,
        "wound-up run: ‖e‖ = {:e}",
        end_error(&log)
    );
    for kind in [PlantKind::Engine, PlantKind::Analytic] {
        let (setup, log) = run(load("saturation_anti_windup"), kind, 3.0);
        let aw = PlantLimits::of(&setup, &log);
        assert!(
            aw.drives.iter().all(|d| d.max_command_excess < 1.0),
            "{kind:?}: {:?}",
            aw.drives
        );
        assert!(end_error(&log) < 1e-4, "{kind:?}: ‖e‖ = {:e}", end_error(&log));
        assert!(
            aw.drives[0].saturated_fraction > 0.0,
            "{kind:?}: it still saturates"
        );
    }
}

/// A URDF velocity limit below the run's speed is reported (time of the first
/// period beyond it, the largest speed), is not enforced, and does not fail the run.
#[test]
fn velocity_limit_is_warned_not_enforced() {
    let dir = std::env::temp_dir().join(format!("tsm-vel-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let urdf = dir.join("scara_slow.urdf");
    let text = std::fs::read_to_string("robots/scara.urdf").unwrap();
    std::fs::write(&urdf, text.replacen("velocity=\"8\"", "velocity=\"0.3\"", 1)).unwrap();
    for kind in [PlantKind::Engine, PlantKind::Analytic] {
        let mut sc = load("default");
        sc.plant.urdf = urdf.clone();
        let (setup, log) = run(sc, kind, 1.0);
        let limits = PlantLimits::of(&setup, &log);
        let first = log
            .rows
            .iter()
            .find(|r| r.qd[1].abs() > 0.3)
            .expect("the elbow is faster");
        let max = log.rows.iter().map(|r| r.qd[1].abs()).fold(0.0, f64::max);
        match limits.velocity_exceeded.as_slice() {
            [v] => {
                assert_eq!((v.joint.as_str(), v.t, v.max_speed), ("elbow", first.t, max));
            }
            other => panic!("{other:?}"),
        }
        assert!(limits.warnings()[0].contains("not enforced"));
        assert!(max > 0.3 * 1.5, "not enforced: the elbow reaches {max} rad/s");
        let status = RunStatus::of(&setup, &log);
        assert!(status.is_ok(), "a warning, not a failure");
        // The warning reaches summary.json and the terminal table.
        let dir = std::env::temp_dir().join(format!("tsm-velocity-{}-{kind:?}", std::process::id()));
        let (_, table) = tsm_testbed::report::run_report::write_recorded(&dir, &setup, &log, false).unwrap();
        assert!(
            table.contains("WARNING: joint elbow exceeded its URDF velocity limit 0.3"),
            "{table}"
        );
        let summary: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
        assert!(
            summary["warnings"]
                .as_array()
                .unwrap()
                .iter()
                .any(|w| w.as_str().unwrap().contains("exceeded its URDF velocity limit")),
            "{summary}"
        );
        assert_eq!(summary["status"], "ok");
        std::fs::remove_dir_all(&dir).unwrap();
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Anti-windup belongs to the finite-time law; asking for it with a baseline
/// is an error naming the field, not a silent no-op.
#[test]
fn anti_windup_with_a_baseline_is_an_error() {
    let mut sc = load("saturation_anti_windup");
    sc.controller =
        tsm_testbed::scenario::ControllerSpec::baseline(tsm_testbed::compare::TUNED_COMPUTED_TORQUE);
    let e = Setup::new(&sc).err().expect("refused");
    assert_eq!(e.field, "plant.actuator.anti_windup_time");
}

/// Ideal drives (`actuator_limits = false`) are named on the mismatch line
/// (terminal, report.html, summary.json `mismatch.summary`): the applied
/// torque then passes the URDF effort, and a reader must see why.
#[test]
fn ideal_drives_are_named_on_the_mismatch_line() {
    let mut sc =
        tsm_testbed::scenario::Scenario::load(std::path::Path::new("scenarios/saturation.toml")).unwrap();
    sc.duration = 0.2;
    let line = |sc: &tsm_testbed::scenario::Scenario| {
        let setup = tsm_testbed::sim::closed_loop::Setup::new(sc).unwrap();
        tsm_testbed::report::mismatch::Mismatch::of(&setup).summary
    };
    assert!(!line(&sc).contains("ideal drives"), "{}", line(&sc));
    sc.plant.actuator_limits = false;
    assert!(
        line(&sc).contains("ideal drives (actuator_limits = false"),
        "{}",
        line(&sc)
    );
}

/// QA: `anti_windup_time` was recorded nowhere — not in the terminal table,
/// summary.json or report.html — so a saturated run with anti-windup and
/// one without read the same but for their numbers. The law's options now
/// carry its tracking time (the scenario's value, here changed from the
/// shipped file's, so the one read back is the one set), or "off".
#[test]
fn the_anti_windup_tracking_time_is_recorded_with_the_laws_options() {
    let label = tsm_testbed::control::finite_time::ANTI_WINDUP_OPTION;
    let mut on = load("saturation_anti_windup");
    on.plant.actuator.anti_windup_time = Some(0.004);
    let off = load("saturation");
    assert_eq!(off.plant.actuator.anti_windup_time, None);
    for (name, mut sc, want) in [("on", on, "0.004"), ("off", off, "off")] {
        sc.plant.kind = PlantKind::Analytic;
        sc.duration = 0.05;
        let setup = Setup::new(&sc).unwrap();
        let dir = std::env::temp_dir().join(format!("tsm-anti-windup-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let (_, table, _) =
            tsm_testbed::report::run_report::run_into(&dir, &setup, false, &mut |_| {}).unwrap();
        let line = table
            .lines()
            .find(|l| l.contains(label))
            .unwrap_or_else(|| panic!("{name}: no {label:?} in {table}"));
        assert_eq!(line.split_whitespace().last(), Some(want), "{name}: {line}");
        let summary: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
        assert_eq!(summary["options"][label], want, "{name}: {}", summary["options"]);
        // The page's controller row names it when it is on, and only then.
        let page = std::fs::read_to_string(dir.join("report.html")).unwrap();
        if want == "off" {
            assert!(
                !page.contains("anti-windup T_t"),
                "{name}: anti-windup on the page"
            );
        } else {
            assert!(page.contains(&format!("anti-windup T_t = {want} s")), "{name}");
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
