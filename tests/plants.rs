//! Engine plant (Rapier) against analytic plant (RK4 of eq. 1), open loop:
//! the same robot, state and torques; only the engine's numerics differ.

use nalgebra::DVector;
use std::path::Path;
use tsm_testbed::model::Model;
use tsm_testbed::plant::JointState;
use tsm_testbed::sim::open_loop::{self, OpenLoopSpec, TorqueProgram};

fn scara() -> Model {
    Model::from_urdf(Path::new("robots/scara.urdf"), None).unwrap()
}

/// Rapier's integrator is first order in dt/substeps (DESIGN §6), so the
/// engine-vs-analytic difference must halve with each doubling of substeps
/// (ratio 2 ± 15 %), and be below 2e-3 rad at 8 substeps, over 2 s of
/// multi-sine torque at dt = 1 ms.
#[test]
fn open_loop_difference_falls_as_one_over_substeps() {
    let model = scara();
    let q0 = vec![1.4, 1.3]; // the compare command's default start: half the upper limits
    let program = TorqueProgram::multi_sine(&model, &q0);
    let mut diffs = Vec::new();
    for substeps in [1, 2, 4, 8, 16] {
        let spec = OpenLoopSpec {
            dt: 1e-3,
            substeps,
            duration: 2.0,
            initial: JointState {
                q: DVector::from_vec(q0.clone()),
                qd: DVector::zeros(2),
            },
        };
        let r = open_loop::run(&model, &program, &spec).unwrap();
        // The motion must be a real one, not a near-rest that makes any integrator look good.
        let travel = r
            .analytic
            .iter()
            .map(|s| (&s.q - &r.analytic[0].q).amax())
            .fold(0.0, f64::max);
        assert!(travel > 0.3, "the multi-sine moves the arm by {travel} rad only");
        diffs.push((substeps, r.max_q_diff));
    }
    for w in diffs.windows(2) {
        let ratio = w[0].1 / w[1].1;
        assert!(
            (1.7..2.3).contains(&ratio),
            "{diffs:?}: ratio {ratio} between {} and {} substeps",
            w[0].0,
            w[1].0
        );
    }
    let at8 = diffs.iter().find(|d| d.0 == 8).unwrap().1;
    assert!(at8 < 2e-3, "max |Δq| at 8 substeps = {at8}");
}

/// Free motion: the analytic plant conserves energy to < 1e-9 of the kinetic
/// energy over 10 s; the engine's drift is first order in dt/substeps (about
/// halving per doubling) — a property of the true plant, reported, not hidden.
#[test]
fn free_motion_energy_drift() {
    let model = scara();
    let initial = JointState {
        q: DVector::from_vec(vec![1.4, 1.3]),
        qd: DVector::from_vec(vec![1.5, -1.5]),
    };
    let d4 = open_loop::free_motion_drift(&model, &initial, 1e-3, 4, 10.0).unwrap();
    let d8 = open_loop::free_motion_drift(&model, &initial, 1e-3, 8, 10.0).unwrap();
    let analytic = d4.iter().find(|d| d.plant == "analytic").unwrap();
    assert!(analytic.max_relative < 1e-9, "{analytic:?}");
    let (e4, e8) = (d4[0].max_relative, d8[0].max_relative);
    assert_eq!(d4[0].plant, "engine");
    assert!(
        e4 > 1e-5,
        "an engine without any drift would mean the comparison is not running Rapier: {e4}"
    );
    assert!((1.7..2.3).contains(&(e4 / e8)), "{e4} vs {e8}");
}

#[test]
fn torque_csv_is_read_with_zero_order_hold_and_checked() {
    let dir = std::env::temp_dir().join(format!("tsm-torque-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let good = dir.join("good.csv");
    std::fs::write(&good, "t,tau1,tau2\n0,1,2\n0.5,3,4\n").unwrap();
    let p = TorqueProgram::from_csv(&good, 2).unwrap();
    assert_eq!(p.at(0.0).as_slice(), &[1.0, 2.0]);
    assert_eq!(p.at(0.4999).as_slice(), &[1.0, 2.0]);
    assert_eq!(p.at(0.5).as_slice(), &[3.0, 4.0]);
    assert_eq!(p.at(7.0).as_slice(), &[3.0, 4.0]);
    for (name, text, expect) in [
        ("header.csv", "t,tau1\n0,1\n", "header"),
        ("order.csv", "t,tau1,tau2\n0,1,2\n0,3,4\n", "does not increase"),
        ("nan.csv", "t,tau1,tau2\n0,NaN,2\n", "NaN"),
        ("late.csv", "t,tau1,tau2\n0.1,1,2\n", "start the table at t = 0"),
        ("text.csv", "t,tau1,tau2\n0,one,2\n", "not a number"),
    ] {
        let path = dir.join(name);
        std::fs::write(&path, text).unwrap();
        let e = TorqueProgram::from_csv(&path, 2).unwrap_err().to_string();
        assert!(e.contains(expect) && e.contains(name), "{name}: {e}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The open-loop default start is half of each upper limit (the SCARA's
/// (1.4, 1.3) rad); a range that does not hold that point — an elbow
/// limited to [2.7, 3.6] rad, whose half-upper 1.8 rad is outside it — gets
/// the middle of its range instead of a start beyond its stop.
#[test]
fn the_open_loop_default_start_lies_inside_every_joint_range() {
    assert_eq!(open_loop::default_start(&scara()), vec![1.4, 1.3]);
    let text = std::fs::read_to_string("robots/scara.urdf").unwrap().replacen(
        "lower=\"-2.6\" upper=\"2.6\"",
        "lower=\"2.7\" upper=\"3.6\"",
        1,
    );
    assert!(text.contains("lower=\"2.7\""), "the elbow's limit is edited");
    let model = Model::from_urdf_text(&text, None).unwrap();
    let q0 = open_loop::default_start(&model);
    assert_eq!(q0[0], 1.4);
    assert!((q0[1] - 3.15).abs() < 1e-12, "{q0:?}");
}

/// The plants are compared in joint space, so on any number of joints
/// (`compare --open-loop` refused a 4R or a 1-joint arm with the task-space
/// law's "m = n" message): on a planar 4R arm in a vertical plane (gravity
/// acting), the engine's difference from the RK4 reference is first order
/// in dt/substeps, as on the SCARA.
#[test]
fn the_plants_are_compared_on_a_four_joint_arm() {
    use tsm_testbed::model::urdf::parse_chain;
    let mut text = String::from("<robot name=\"planar_4r\"><link name=\"l0\"/>");
    for k in 1..=4 {
        text += &format!(
            "<joint name=\"j{k}\" type=\"revolute\"><parent link=\"l{}\"/><child link=\"l{k}\"/><origin xyz=\"{} 0 0\"/><axis xyz=\"0 1 0\"/><limit lower=\"-3\" upper=\"3\" effort=\"50\" velocity=\"5\"/></joint>\
             <link name=\"l{k}\"><inertial><origin xyz=\"0.1 0 0\"/><mass value=\"{}\"/><inertia ixx=\"0.001\" ixy=\"0\" ixz=\"0\" iyy=\"0.005\" iyz=\"0\" izz=\"0.005\"/></inertial></link>",
            k - 1,
            if k == 1 { 0.0 } else { 0.2 },
            1.0 / k as f64
        );
    }
    text += "</robot>";
    let model = Model::joint_space(parse_chain(&text).unwrap());
    assert_eq!(model.dof(), 4);
    let q0 = open_loop::default_start(&model);
    let program = TorqueProgram::multi_sine(&model, &q0);
    let diffs: Vec<f64> = [2, 4, 8]
        .iter()
        .map(|&substeps| {
            let spec = OpenLoopSpec {
                dt: 1e-3,
                substeps,
                duration: 0.5,
                initial: JointState {
                    q: DVector::from_vec(q0.clone()),
                    qd: DVector::zeros(4),
                },
            };
            open_loop::run(&model, &program, &spec).unwrap().max_q_diff
        })
        .collect();
    assert!(diffs[0] > 1e-6, "the arm moves and the plants differ: {diffs:?}");
    for w in diffs.windows(2) {
        assert!((1.7..2.3).contains(&(w[0] / w[1])), "not first order: {diffs:?}");
    }
}

/// The open-loop comparison's default start on a SCARA whose revolute
/// limits stand for "unlimited" (±1e16) is the one its ±π twin gets (half
/// way to π), and the multi-sine then moves the arm: half the upper limit
/// started it at 5e15 rad, where its doubles lie ~1 rad apart, and every
/// difference read 0. The SCARA's own start stays [1.4, 1.3].
#[test]
fn the_default_open_loop_start_of_unlimited_revolute_joints_is_one_turn_in() {
    assert_eq!(open_loop::default_start(&scara()), vec![1.4, 1.3]);
    let text = std::fs::read_to_string("robots/scara.urdf").unwrap();
    let wide = text
        .replace(r#"lower="-2.8" upper="2.8""#, r#"lower="-1e16" upper="1e16""#)
        .replace(r#"lower="-2.6" upper="2.6""#, r#"lower="-1e16" upper="1e16""#);
    assert_ne!(wide, text);
    let model = Model::from_urdf_text(&wide, None).unwrap();
    let q0 = open_loop::default_start(&model);
    assert_eq!(q0, vec![0.5 * std::f64::consts::PI; 2]);
    let spec = OpenLoopSpec {
        dt: 1e-3,
        substeps: 4,
        duration: 0.5,
        initial: JointState {
            q: DVector::from_vec(q0.clone()),
            qd: DVector::zeros(2),
        },
    };
    let r = open_loop::run(&model, &TorqueProgram::multi_sine(&model, &q0), &spec).unwrap();
    let travel = r
        .analytic
        .iter()
        .map(|s| (&s.q - &r.analytic[0].q).amax())
        .fold(0.0, f64::max);
    assert!(
        travel > 0.01 && r.max_q_diff > 0.0,
        "travel {travel}, difference {}",
        r.max_q_diff
    );
}
