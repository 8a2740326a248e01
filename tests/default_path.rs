//! `tsm-testbed --urdf ANY.urdf` without `--scenario` (issue 12 item 3): the
//! SCARA keeps the shipped default scenario exactly; any other robot gets the
//! default conditions on a circle in its own workspace, checked here against
//! the robots' geometry written out by hand, and it runs.

use std::path::Path;
use std::process::Command;
use tsm_testbed::commands::{DEFAULT_SCENARIO, run_scenario};
use tsm_testbed::model::Model;
use tsm_testbed::scenario::{PlantKind, Scenario};
use tsm_testbed::sim::closed_loop;
use tsm_testbed::trajectory::Trajectory;
use tsm_testbed::workspace::LIMIT_MARGIN;

fn circle(sc: &Scenario) -> (Vec<f64>, f64) {
    match &sc.trajectory {
        Trajectory::Circle { center, radius, .. } => (center.clone(), *radius),
        other => panic!("not a circle: {other:?}"),
    }
}

/// A short run of the scenario on `plant`: it must set up (IK of the whole
/// path inside the limits, bounds) and run without failure.
fn runs(mut sc: Scenario, plant: PlantKind) {
    sc.duration = 0.3;
    sc.plant.kind = plant;
    sc.bounds.samples = 50;
    let (_, run) = closed_loop::simulate(&sc).unwrap();
    // 0.3 s is too short to judge convergence; everything else must hold.
    assert!(
        run.status
            .failures
            .iter()
            .all(|f| matches!(f, tsm_testbed::sim::status::Failure::NoConvergence { .. })),
        "{}",
        run.status.text()
    );
}

#[test]
fn scara_without_scenario_runs_the_shipped_default_unchanged() {
    let (sc, choice) = run_scenario(None, Some(Path::new("robots/scara.urdf"))).unwrap();
    assert_eq!(sc, Scenario::load(Path::new(DEFAULT_SCENARIO)).unwrap());
    assert!(choice.contains(DEFAULT_SCENARIO), "{choice}");
    // An explicit scenario is never replaced, whatever the robot.
    let (sc, _) = run_scenario(
        Some(Path::new("scenarios/paper.toml")),
        Some(Path::new("robots/scara.urdf")),
    )
    .unwrap();
    assert_eq!(sc.name, "paper");
}

/// The RRP arm (l1 = 0.4 m, l2 = 0.3 m, elbow ±2.6 rad, quill −0.25…0.05 m
/// with the tool 0.2 m below it, joint 1 at z = 0.6 m on the z axis): every
/// point of the circle lies in the reach annulus of the elbow range kept
/// clear of its limits, r(q2) = √(l1² + l2² + 2 l1 l2 cos q2) for
/// |q2| ≤ 2.6 (1 − 2 × margin), and z is held inside the quill's stroke.
#[test]
fn rrp_gets_a_circle_at_mid_reach_inside_its_limits_with_z_held() {
    let (sc, choice) = run_scenario(None, Some(Path::new("robots/rrp.urdf"))).unwrap();
    assert!(
        choice.contains("no --scenario") && choice.contains("z held"),
        "{choice}"
    );
    assert_eq!(sc.name, "default_rrp");
    let (c, r) = circle(&sc);
    assert_eq!(c.len(), 3);
    let (l1, l2) = (0.4f64, 0.3f64);
    let q2_max = 2.6 * (1.0 - 2.0 * LIMIT_MARGIN);
    let r_min = (l1 * l1 + l2 * l2 + 2.0 * l1 * l2 * q2_max.cos()).sqrt();
    let d = c[0].hypot(c[1]);
    assert!(
        d - r >= r_min && d + r <= l1 + l2,
        "circle {d} ± {r} m outside [{r_min}, 0.7] m"
    );
    // At mid-reach: its centre within a radius of the annulus' middle.
    assert!((d - 0.5 * (r_min + l1 + l2)).abs() <= r, "centre at {d} m");
    let stroke = 0.3 * (1.0 - 2.0 * LIMIT_MARGIN);
    let (z_lo, z_hi) = (
        0.6 - 0.2 - 0.25 + 0.3 * LIMIT_MARGIN,
        0.6 - 0.2 - 0.25 + 0.3 * LIMIT_MARGIN + stroke,
    );
    assert!(
        (z_lo..=z_hi).contains(&c[2]),
        "z = {} outside the stroke [{z_lo}, {z_hi}]",
        c[2]
    );
    for k in 0..50 {
        assert_eq!(sc.trajectory.at(k as f64 * 0.1).p[2], c[2]);
    }
    assert_eq!(sc.initial.task_offset.as_ref().unwrap().len(), 3);
    runs(sc, PlantKind::Engine);
}

/// The vendor-style SCARA (world link, five fixed joints, rotated inertial
/// frames, mesh visuals): it loads as a 3-joint arm with its tool at
/// `tool0`, its mass matrix is symmetric positive definite at random states,
/// and its default circle (l1 = 0.325 m, l2 = 0.225 m, elbow ±2.44 rad,
/// joint 1 on the z axis) lies in its reach annulus and runs on both plants.
#[test]
fn vendor_urdf_gets_a_circle_in_its_workspace_and_runs() {
    let model = Model::from_urdf(Path::new("robots/vendor.urdf"), None).unwrap();
    assert_eq!(model.dof(), 3);
    assert_eq!(model.tool.link, "tool0");
    let mut rng = tsm_testbed::rng::Rng::new(3);
    for _ in 0..20 {
        let q = [rng.range(-2.5, 2.5), rng.range(-2.4, 2.4), rng.range(0.0, 0.18)];
        let m = model.mass_matrix(&q);
        assert!((&m - m.transpose()).amax() < 1e-12 * m.amax());
        assert!(m.cholesky().is_some(), "M not positive definite at {q:?}");
    }
    let (sc, choice) = run_scenario(None, Some(Path::new("robots/vendor.urdf"))).unwrap();
    assert!(choice.contains("vendor_scara"), "{choice}");
    let (c, r) = circle(&sc);
    let (l1, l2) = (0.325f64, 0.225f64);
    let q2_max = 2.44 * (1.0 - 2.0 * LIMIT_MARGIN);
    let r_min = (l1 * l1 + l2 * l2 + 2.0 * l1 * l2 * q2_max.cos()).sqrt();
    let d = c[0].hypot(c[1]);
    assert!(
        d - r >= r_min && d + r <= l1 + l2,
        "circle {d} ± {r} m outside [{r_min}, {}] m",
        l1 + l2
    );
    runs(sc.clone(), PlantKind::Engine);
    runs(sc, PlantKind::Analytic);
}

/// The command itself prints which path it chose, and runs.
#[test]
fn urdf_without_scenario_prints_the_chosen_path() {
    let out = std::env::temp_dir().join(format!("tsm-default-path-{}", std::process::id()));
    let o = Command::new(env!("CARGO_BIN_EXE_tsm-testbed"))
        .args([
            "--urdf",
            "robots/rrp.urdf",
            "--duration",
            "2.5",
            "--no-plots",
            "-q",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(
        stdout.contains("default conditions on a circle in robot \"rrp\""),
        "{stdout}"
    );
    let _ = std::fs::remove_dir_all(&out);
}

/// The default's start offset (0.03, −0.02) m keeps its ratio to the circle
/// on a robot whose circle is smaller than the default's 10 cm, and the
/// start lies that much off the path: on rrp (circle ≈ 6.3 cm) the offset
/// is the default's × r/0.1, and on the SCARA scaled to a tenth of its size
/// (4 cm reach, where 3.6 cm would start it outside its workspace) the run
/// sets up and converges.
#[test]
fn a_smaller_robot_starts_proportionally_closer_to_its_path() {
    let default = Scenario::load(Path::new(DEFAULT_SCENARIO)).unwrap();
    let (_, r0) = circle(&default);
    let off0 = default.initial.task_offset.clone().unwrap();
    let (sc, choice) = run_scenario(None, Some(Path::new("robots/rrp.urdf"))).unwrap();
    let (_, r) = circle(&sc);
    let off = sc.initial.task_offset.clone().unwrap();
    for (a, b) in off.iter().zip(&off0) {
        assert!(
            (a - b * r / r0).abs() < 1e-15,
            "{off:?} against {off0:?} × {r}/{r0}"
        );
    }
    assert!(choice.contains("start offset"), "{choice}");

    // The SCARA at a tenth of its size: lengths × 0.1, masses × 1e-3,
    // inertias × 1e-5, efforts × 1e-4 (every number rewritten by hand here).
    let text = std::fs::read_to_string("robots/scara.urdf").unwrap();
    let scaled = scale_numbers(&text, 0.1);
    let dir = std::env::temp_dir().join(format!("tsm-default-path-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let urdf = dir.join("micro_scara.urdf");
    std::fs::write(&urdf, scaled).unwrap();
    let (mut sc, _) = run_scenario(None, Some(&urdf)).unwrap();
    let (_, r) = circle(&sc);
    assert!(r < 0.01, "a {r} m circle on a 4 cm arm");
    sc.duration = 2.0;
    let (_, run) = closed_loop::simulate(&sc).unwrap();
    assert!(run.status.is_ok(), "{}", run.status.text());
}

/// QA: the SCARA at a hundredth of its size (a 7 mm reach) was refused with
/// "no circle fits", although a circle of a sixth of its band runs: the
/// default conditions stop at a 1 mm circle, and the error says so, with
/// the radius they would have taken.
#[test]
fn a_robot_too_small_for_the_default_conditions_is_told_why() {
    let text = std::fs::read_to_string("robots/scara.urdf").unwrap();
    let dir = std::env::temp_dir().join(format!("tsm-default-tiny-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let urdf = dir.join("tiny_scara.urdf");
    std::fs::write(&urdf, scale_numbers(&text, 0.01)).unwrap();
    let e = run_scenario(None, Some(&urdf)).unwrap_err().to_string();
    for part in ["tiny_scara.urdf", "default path", "below the 1 mm", "--scenario"] {
        assert!(e.contains(part), "no {part:?} in {e}");
    }
    assert!(!e.contains("no circle fits"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// robots/scara.urdf with lengths (xyz, size, radius, length) × `s`, masses
/// × s³, inertias × s⁵ and efforts × s⁴: the same arm at `s` times its size,
/// dynamically similar.
fn scale_numbers(text: &str, s: f64) -> String {
    let mut out = String::new();
    let mut rest = text;
    while let Some(at) = rest.find("=\"") {
        let key_start = rest[..at].rfind(|c: char| c.is_whitespace()).map_or(0, |i| i + 1);
        let key = &rest[key_start..at];
        let end = at + 2 + rest[at + 2..].find('"').unwrap();
        let value = &rest[at + 2..end];
        let k = match key {
            "xyz" | "size" | "radius" | "length" => s,
            "value" => s.powi(3),
            "ixx" | "iyy" | "izz" | "ixy" | "ixz" | "iyz" => s.powi(5),
            "effort" => s.powi(4),
            _ => 1.0,
        };
        out += &rest[..at + 2];
        let nums: Option<Vec<f64>> = value.split_whitespace().map(|v| v.parse().ok()).collect();
        match nums {
            Some(v) if k != 1.0 && !v.is_empty() => {
                let s: Vec<String> = v.iter().map(|x| format!("{}", x * k)).collect();
                out += &s.join(" ");
            }
            _ => out += value,
        }
        out += "\"";
        rest = &rest[end + 1..];
    }
    out + rest
}

/// A yaw-pitch-pitch arm: yaw about z at 0.4 m height, the shoulder (pitch
/// about y) `offset` m out from the yaw axis, an upper arm of `a` m to the
/// elbow (pitch about y) and a forearm of `b` m to the tool; link masses (kg),
/// joint limits ±`lim` (rad) and drives of `effort` N·m.
fn yaw_pitch_pitch(
    name: &str,
    offset: f64,
    a: f64,
    b: f64,
    masses: [f64; 3],
    lim: f64,
    effort: f64,
) -> String {
    let link = |link: &str, m: f64, l: f64| {
        format!(
            r#"<link name="{link}"><inertial><origin xyz="{} 0 0"/><mass value="{m}"/><inertia ixx="0.002" ixy="0" ixz="0" iyy="{i}" iyz="0" izz="{i}"/></inertial></link>"#,
            l / 2.0,
            i = m * l * l / 12.0 + 0.002
        )
    };
    let limit = format!(r#"<limit lower="-{lim}" upper="{lim}" effort="{effort}" velocity="5"/>"#);
    format!(
        r#"<robot name="{name}"><link name="base"/>
  <joint name="yaw" type="revolute"><parent link="base"/><child link="turret"/><origin xyz="0 0 0.4"/><axis xyz="0 0 1"/>{limit}</joint>{}
  <joint name="shoulder" type="revolute"><parent link="turret"/><child link="upper"/><origin xyz="{offset} 0 0"/><axis xyz="0 1 0"/>{limit}</joint>{}
  <joint name="elbow" type="revolute"><parent link="upper"/><child link="fore"/><origin xyz="{a} 0 0"/><axis xyz="0 1 0"/>{limit}</joint>{}
  <joint name="tool_fix" type="fixed"><parent link="fore"/><child link="tool"/><origin xyz="{b} 0 0"/></joint><link name="tool"/>
</robot>"#,
        link("turret", masses[0], offset),
        link("upper", masses[1], a),
        link("fore", masses[2], b)
    )
}

/// A 3R arm the way industrial arms are built — a yaw joint, then shoulder
/// and elbow pitch joints — with its shoulder 0.35 m off the yaw axis and a
/// forearm (0.45 m) longer than its upper arm (0.22 m): it reaches a band in
/// front of the shoulder and a band back over its base, with a hole between
/// them where the mid-reach of both together falls. Random arms of this
/// kind were refused ("no circle at mid-reach … is reachable") in 19 of 21
/// cases. The circle now lies in the front band, every point of it at a
/// shoulder-to-tool distance the elbow reaches inside its limits
/// (|q3| ≤ 2.8 (1 − 2 × margin)), and it runs.
#[test]
fn an_arm_with_its_shoulder_off_the_yaw_axis_gets_a_circle_in_its_front_band() {
    let (a, b, offset, lim) = (0.22f64, 0.45f64, 0.35f64, 2.8f64);
    let urdf = yaw_pitch_pitch("offset_3r", offset, a, b, [3.0, 2.0, 1.0], lim, 300.0);
    let dir = std::env::temp_dir().join(format!("tsm-offset-3r-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("offset_3r.urdf");
    std::fs::write(&path, urdf).unwrap();
    let (sc, choice) = run_scenario(None, Some(&path)).unwrap();
    assert!(choice.contains("z held"), "{choice}");
    let model = Model::from_urdf(&path, None).unwrap();
    let q3_max = lim * (1.0 - 2.0 * LIMIT_MARGIN);
    let d_min = (a * a + b * b + 2.0 * a * b * q3_max.cos()).sqrt();
    let shoulder_z = 0.4;
    for k in 0..40 {
        let p = sc.trajectory.at(k as f64 * 0.1).p;
        // Distance from the shoulder, which turns with the yaw towards p.
        let horizontal = p[0].hypot(p[1]) - offset;
        let d = horizontal.hypot(p[2] - shoulder_z);
        assert!(
            horizontal > 0.0 && d >= d_min && d <= a + b,
            "point {p:?}: {horizontal} m in front of the shoulder, {d} m from it, outside [{d_min}, {}] m",
            a + b
        );
    }
    assert_eq!(model.dof(), 3);
    runs(sc, PlantKind::Engine);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Arms nobody here wrote: seeded random yaw-pitch-pitch arms (shoulder
/// 0.15–0.6 m off the yaw axis, links 0.15–0.6 m, 0.3–5 kg each, drives
/// strong enough to hold them) all get a default path by `--urdf` alone,
/// set up (the path's IK inside the limits, ρ < 1) and run. Before the reach
/// band was split at its gaps, most of them were refused.
#[test]
fn random_yaw_pitch_pitch_arms_get_a_default_path_and_run() {
    let mut rng = tsm_testbed::rng::Rng::new(2016);
    let dir = std::env::temp_dir().join(format!("tsm-random-arms-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for arm in 0..6 {
        let mut len = || rng.range(0.15, 0.6);
        let (offset, a, b) = (len(), len(), len());
        let mut mass = || rng.range(0.3, 5.0);
        let masses = [mass(), mass(), mass()];
        let urdf = yaw_pitch_pitch(&format!("arm{arm}"), offset, a, b, masses, 2.8, 500.0);
        let path = dir.join(format!("arm{arm}.urdf"));
        std::fs::write(&path, &urdf).unwrap();
        let (sc, choice) = run_scenario(None, Some(&path))
            .unwrap_or_else(|e| panic!("arm {arm} (offset {offset:.3}, links {a:.3}, {b:.3} m): {e}"));
        assert!(choice.contains("no --scenario"), "{choice}");
        runs(sc, PlantKind::Engine);
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A URDF's `<robot name>` was written for other tools, and it became part
/// of the default output directory `out/default_<robot>/` as it was: the name
/// "x/../../victim" wrote log.csv outside out/ and removed the old plots
/// there. It is made one path component, which the scenario check accepts,
/// and the output directory stays directly under out/.
#[test]
fn a_robot_name_with_path_separators_cannot_move_the_outputs_out_of_out() {
    let text = std::fs::read_to_string("robots/scara.urdf").unwrap().replacen(
        "<robot name=\"scara\"",
        "<robot name=\"x/../../victim\"",
        1,
    );
    assert!(text.contains("x/../../victim"));
    let dir = std::env::temp_dir().join(format!("tsm-robot-name-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let urdf = dir.join("victim.urdf");
    std::fs::write(&urdf, text).unwrap();
    let (sc, _) = run_scenario(None, Some(&urdf)).unwrap();
    sc.validate().expect("the adapted name is a valid scenario name");
    let out = sc.output_dir();
    assert_eq!(out.components().count(), 2, "{}", out.display());
    assert_eq!(out.parent(), Some(Path::new("out")), "{}", out.display());
    for name in ["", ".", "..", "a\\b", "c:d", "tab\there"] {
        let safe = tsm_testbed::scenario::output_name_from(name);
        assert!(
            tsm_testbed::scenario::is_output_name(&safe),
            "{name:?} → {safe:?}"
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A wall-mounted 3R arm (its first joint's axis horizontal): the default
/// circle passed 1 mm from that axis, J nearly singular along it, ρ =
/// 0.99999917 and a floor of 2.3e-3 m, reported ok. The chooser now skips
/// circles along which σ_min(J)/σ_max(J) < workspace::MIN_CONDITIONING: the
/// bounds of the circle it takes are sound (ρ well below 1) and the run
/// sets up and runs.
#[test]
fn a_wall_mounted_arm_gets_a_circle_away_from_its_singularity() {
    let (sc, choice) = run_scenario(None, Some(Path::new("tests/data/wall_arm.urdf"))).unwrap();
    assert!(choice.contains("wall_arm"), "{choice}");
    let setup = closed_loop::Setup::new(&sc).unwrap();
    let rho = setup.bounds.as_ref().expect("the finite-time law's bounds").rho;
    assert!(rho < 0.9, "ρ = {rho}");
    runs(sc, PlantKind::Engine);
}

/// Revolute limits standing for "unlimited" (±1e9 … ±1e30; ±1e16 is SDF's
/// default, which some exporters write into URDF) hold every angle: the
/// robot gets the default path the same arm with ±π limits gets, and runs.
/// The search drew its configurations from the limits themselves, angles
/// near 1e16 rad whose doubles lie ~1 rad apart, and no IK converged
/// ("out of reach" at a residual of 2e-10 m, or no circle found).
#[test]
fn revolute_limits_wider_than_a_turn_get_a_default_path_and_run() {
    let text = std::fs::read_to_string("robots/scara.urdf").unwrap();
    let dir = std::env::temp_dir().join(format!("tsm-wide-limits-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let with_limits = |bound: &str, name: &str| {
        let urdf = dir.join(format!("{name}.urdf"));
        let t = text
            .replace(
                r#"lower="-2.8" upper="2.8""#,
                &format!(r#"lower="-{bound}" upper="{bound}""#),
            )
            .replace(
                r#"lower="-2.6" upper="2.6""#,
                &format!(r#"lower="-{bound}" upper="{bound}""#),
            )
            .replacen(r#"name="scara""#, &format!(r#"name="{name}""#), 1);
        assert_ne!(t, text, "the limits were rewritten");
        std::fs::write(&urdf, t).unwrap();
        run_scenario(None, Some(&urdf)).unwrap().0
    };
    let one_turn = with_limits("3.141592653589793", "one_turn");
    for bound in ["1e9", "1e16", "1e30"] {
        let sc = with_limits(bound, &format!("wide_{}", bound.replace('.', "_")));
        assert_eq!(sc.trajectory, one_turn.trajectory, "±{bound}");
        assert_eq!(sc.initial, one_turn.initial, "±{bound}");
        runs(sc, PlantKind::Engine);
    }
}
