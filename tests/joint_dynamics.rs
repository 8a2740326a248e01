//! The joints' own dynamics that the controller's model lacks: URDF dry
//! friction and the scenario's armature, on both plants, against closed forms
//! on a one-joint arm; and the two plants' agreement with them.

use nalgebra::DVector;
use std::path::Path;
use tsm_testbed::model::Model;
use tsm_testbed::model::urdf::parse_chain;
use tsm_testbed::plant::{AnalyticPlant, EnginePlant, JointState, Plant};
use tsm_testbed::report::mismatch::Mismatch;
use tsm_testbed::scenario::Scenario;
use tsm_testbed::sim::closed_loop::Setup;
use tsm_testbed::sim::open_loop::{self, OpenLoopSpec, TorqueProgram};

/// A turntable: one link turning about the vertical z axis (2 kg at 0.2 m,
/// 0.02 kg·m² about its centre of mass) carrying, on that axis, a 1 kg slider
/// on a vertical prismatic joint (0.01 kg·m² about z). Gravity off, so
/// M = diag(0.02 + 2·0.2² + 0.01, 1) = diag(0.11 kg·m², 1 kg) is constant and
/// the joints are decoupled: closed forms per joint. Dry friction `friction`
/// N·m on the turntable.
fn turntable(friction: f64) -> Model {
    let urdf = format!(
        r#"<robot name="turntable">
  <link name="base"/>
  <joint name="turn" type="continuous">
    <parent link="base"/><child link="arm"/>
    <axis xyz="0 0 1"/>
    <dynamics friction="{friction}"/>
  </joint>
  <link name="arm">
    <inertial><origin xyz="0.2 0 0"/><mass value="2"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.02"/></inertial>
  </link>
  <joint name="lift" type="prismatic">
    <parent link="arm"/><child link="slider"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="10" velocity="1"/>
  </joint>
  <link name="slider">
    <inertial><mass value="1"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
</robot>"#
    );
    let mut m = Model::new(parse_chain(&urdf).unwrap(), None).unwrap();
    m.gravity = nalgebra::Vector3::zeros();
    m
}
const I_JOINT: f64 = 0.11;

fn plants(m: &Model) -> Vec<(&'static str, Box<dyn Plant>)> {
    vec![
        ("engine", Box::new(EnginePlant::new(m, 1e-3, 4).unwrap())),
        ("analytic", Box::new(AnalyticPlant::new(m.clone(), 1e-3, 4))),
    ]
}

fn at(q: f64, qd: f64) -> JointState {
    JointState {
        q: DVector::from_column_slice(&[q, 0.0]),
        qd: DVector::from_column_slice(&[qd, 0.0]),
    }
}

fn torque(t: f64) -> DVector<f64> {
    DVector::from_column_slice(&[t, 0.0])
}

/// Coasting down under dry friction F = 0.55 N·m from ω0 = 2 rad/s: constant
/// deceleration F/I = 5 rad/s², stop at t = ω0 I/F = 0.4 s after θ = ω0² I/(2F)
/// = 0.4 rad, then stuck: a torque below F does not move it, one above F
/// accelerates it at (τ − F)/I.
#[test]
fn joint_coasts_down_under_dry_friction() {
    let f = 0.55;
    let m = turntable(f);
    for (name, mut p) in plants(&m) {
        p.set_state(&at(0.0, 2.0));
        let zero = DVector::zeros(2);
        let mut stopped_at = None;
        for k in 1..=600 {
            p.step(&zero, &[]);
            let s = p.state();
            if k <= 300 {
                // Sliding: q̈ = −F/I exactly (constant deceleration).
                let a = p.measured_qdd()[0];
                assert!((a + f / I_JOINT).abs() < 1e-9, "{name} step {k}: q̈ = {a}");
            }
            if stopped_at.is_none() && s.qd[0].abs() < 1e-12 {
                stopped_at = Some(k as f64 * 1e-3);
            }
        }
        let t_stop = stopped_at.expect("the joint stops");
        assert!(
            (t_stop - 0.4).abs() <= 1e-3 + 1e-9,
            "{name}: stopped at {t_stop} s (within one step)"
        );
        let s = p.state();
        // First order in h = 0.25 ms: ω0 h = 5e-4 rad at most.
        assert!((s.q[0] - 0.4).abs() < 5e-4, "{name}: travel {} rad", s.q[0]);
        assert!(s.qd[0].abs() < 1e-12, "{name}: stuck after the stop: {}", s.qd[0]);
        // Stiction: 0.3 N·m < F holds.
        let q_stuck = s.q[0];
        for _ in 0..100 {
            p.step(&torque(0.3), &[]);
        }
        let moved = (p.state().q[0] - q_stuck).abs();
        assert!(moved < 1e-9, "{name}: 0.3 N·m moved it by {moved:e} rad");
        // 0.88 N·m > F: q̈ = 0.33/I = 3 rad/s².
        p.step(&torque(0.88), &[]);
        p.step(&torque(0.88), &[]);
        let a = p.measured_qdd()[0];
        assert!((a - 0.33 / I_JOINT).abs() < 1e-9, "{name}: q̈ = {a}");
    }
}

/// QA: stiction on coupled joints. The SCARA with 2 N·m of dry friction on
/// both joints, at rest, under joint torques within ±2 N·m: at rest q̈ = 0
/// needs friction torques equal to the applied ones, which the friction can
/// give, so neither joint may move. With one PGS pass (engine) or 8 sweeps
/// (analytic) the shoulder crept at 7e-4 and 6e-6 rad/s under (0, 1.5) N·m:
/// the joints' friction impulses are coupled through M12.
#[test]
fn stiction_holds_coupled_joints_at_rest() {
    let mut model = Model::from_urdf(Path::new("robots/scara.urdf"), None).unwrap();
    for l in &mut model.chain.links {
        l.joint.friction = 2.0;
    }
    for tau in [[0.0, 1.5], [1.9, 1.9], [-1.0, -0.5], [-1.2855, -0.667]] {
        let tau = DVector::from_column_slice(&tau);
        for (name, mut p) in [
            (
                "engine",
                Box::new(EnginePlant::new(&model, 1e-3, 4).unwrap()) as Box<dyn Plant>,
            ),
            ("analytic", Box::new(AnalyticPlant::new(model.clone(), 1e-3, 4))),
        ] {
            let start = JointState {
                q: DVector::from_column_slice(&[0.3, 0.7]),
                qd: DVector::zeros(2),
            };
            p.set_state(&start);
            for _ in 0..1000 {
                p.step(&tau, &[]);
            }
            let moved = (p.state().q - &start.q).amax();
            assert!(moved < 1e-8, "{name}, τ = {tau:?}: moved {moved:e} rad in 1 s");
        }
    }
}

/// Armature a adds to the joint's inertia: τ = 1 N·m from rest gives
/// q̈ = τ/(I + a) on both plants, and the controller's model does not know it.
#[test]
fn armature_adds_to_the_effective_inertia() {
    let mut m = turntable(0.0);
    m.chain.links[0].joint.armature = 0.05;
    for (name, mut p) in plants(&m) {
        p.set_state(&at(0.3, 0.0));
        for _ in 0..50 {
            p.step(&torque(1.0), &[]);
            let a = p.measured_qdd()[0];
            assert!((a - 1.0 / (I_JOINT + 0.05)).abs() < 1e-9, "{name}: q̈ = {a}");
        }
    }
    assert!((turntable(0.0).mass_matrix(&[0.3, 0.0])[(0, 0)] - I_JOINT).abs() < 1e-15);
}

/// With friction and armature on the SCARA the plants still agree to first
/// order in the substeps: the open-loop difference halves per doubling.
#[test]
fn plants_agree_to_first_order_with_friction_and_armature() {
    let mut model = Model::from_urdf(Path::new("robots/scara.urdf"), None).unwrap();
    for (l, (f, a)) in model.chain.links.iter_mut().zip([(0.4, 0.02), (0.2, 0.01)]) {
        l.joint.friction = f;
        l.joint.armature = a;
    }
    let q0 = vec![1.4, 1.3];
    let program = TorqueProgram::multi_sine(&model, &q0);
    let mut diffs = Vec::new();
    for substeps in [2, 4, 8] {
        let spec = OpenLoopSpec {
            dt: 1e-3,
            substeps,
            duration: 1.0,
            initial: JointState {
                q: DVector::from_vec(q0.clone()),
                qd: DVector::zeros(2),
            },
        };
        let r = open_loop::run(&model, &program, &spec).unwrap();
        diffs.push(r.max_q_diff);
    }
    for w in diffs.windows(2) {
        let ratio = w[0] / w[1];
        assert!((1.6..2.4).contains(&ratio), "{diffs:?}");
    }
}

/// `[plant] armature` reaches the plant's model only, and the mismatch line
/// and summary name it and the URDF friction; a wrong length is an error.
#[test]
fn armature_and_friction_are_reported_as_mismatch() {
    let mut sc = Scenario::load(Path::new("scenarios/default.toml")).unwrap();
    sc.plant.armature = Some(vec![0.02, 0.01]);
    let setup = Setup::new(&sc).unwrap();
    assert_eq!(setup.plant_model.chain.links[1].joint.armature, 0.01);
    assert_eq!(setup.controller_model.chain.links[1].joint.armature, 0.0);
    let m = Mismatch::of(&setup);
    assert_eq!(m.plant_armature, vec![0.02, 0.01]);
    assert!(m.summary.contains("plant armature [0.02, 0.01]"), "{}", m.summary);
    sc.plant.armature = Some(vec![0.02]);
    let e = Setup::new(&sc).err().expect("one value for two joints");
    assert_eq!(e.field, "plant.armature");
    // Past a link's own inertia bound (1e12): refused before the run, where
    // 1e300 ran and failed "sliding lost" without a word of the armature.
    for huge in [1e300, 1.01e12] {
        sc.plant.armature = Some(vec![huge, 0.0]);
        let e = Setup::new(&sc).err().expect("absurd armature");
        assert_eq!(e.field, "plant.armature", "{e}");
        assert!(e.problem.contains("above the 1e12"), "{e}");
    }
    sc.plant.armature = Some(vec![1e12, 0.0]);
    assert!(Setup::new(&sc).is_ok(), "the bound itself is accepted");
}
