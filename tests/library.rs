//! The library used as a library (issue 10): a robot given as URDF text in
//! memory sets up exactly as the same file does, and a controller of the
//! user's own is judged by what it promises, not by the finite-time law's
//! promises. (The three programs in examples/ are compiled by `cargo test`.)

use nalgebra::DVector;
use std::path::Path;
use tsm_testbed::control::{ControlOutput, Controller, Measurement};
use tsm_testbed::scenario::{PlantKind, Scenario};
use tsm_testbed::sim::closed_loop::{self, Discard, Setup};
use tsm_testbed::trajectory::TaskReference;

fn short_default() -> Scenario {
    let mut sc = Scenario::load(Path::new("scenarios/default.toml")).unwrap();
    sc.duration = 2.5;
    sc
}

/// The same robot from text and from its file: the same models, bounds and
/// scene, and a bit-identical run.
#[test]
fn setup_from_urdf_text_equals_setup_from_its_file() {
    let sc = short_default();
    let text = std::fs::read_to_string(&sc.plant.urdf).unwrap();
    let (from_file, from_text) = (
        Setup::new(&sc).unwrap(),
        Setup::from_urdf_text(&sc, &text).unwrap(),
    );
    assert_eq!(from_file.plant_model, from_text.plant_model);
    assert_eq!(from_file.controller_model, from_text.controller_model);
    assert_eq!(from_file.bounds, from_text.bounds);
    let run = |s: &Setup| closed_loop::run_setup(s, &mut Discard, &mut |_| {}).unwrap();
    let (a, b) = (run(&from_file), run(&from_text));
    assert_eq!(a.status, b.status);
    assert_eq!(a.metrics, b.metrics);
    // Bad text is a named error, not a panic.
    let e = Setup::from_urdf_text(&sc, "<robot name=\"x\">")
        .err()
        .expect("refused");
    assert!(!e.field.is_empty() && !e.fix.is_empty(), "{e}");
}

/// A controller that commands no torque at all.
struct Limp(usize, usize);

impl Controller for Limp {
    fn name(&self) -> String {
        "limp".into()
    }
    fn update_into(&mut self, _: f64, _: &Measurement, r: &TaskReference, out: &mut ControlOutput) {
        *out = ControlOutput {
            tau: DVector::zeros(self.0),
            s: DVector::zeros(self.1),
            gamma: 0.0,
            e: r.p.clone() * 0.0,
            p: r.p.clone(),
        };
    }
    fn describe(&self) -> Vec<(String, String)> {
        Vec::new()
    }
}

/// Found by examples/custom_controller.rs: a controller of the user's own,
/// run in a finite-time scenario, was failed with "no convergence … γ = 0",
/// a promise only the finite-time law makes. A limp arm on the engine plant
/// (SCARA, vertical axes: gravity does nothing) stays where it starts, 3.6 cm
/// off the path: it is judged as a baseline is, and a baseline that stays
/// behind while the path moves 0.2 m away is off the path — that failure
/// alone, none of the law's.
#[test]
fn a_controller_of_ones_own_is_judged_by_its_own_promises() {
    let sc = short_default();
    let setup = Setup::new(&sc).unwrap();
    let mut plant = setup.plant(PlantKind::Engine).unwrap();
    let (n, m) = (setup.plant_model.dof(), setup.plant_model.task_dim());
    let run = closed_loop::run(
        &setup,
        plant.as_mut(),
        &mut Limp(n, m),
        PlantKind::Engine,
        &mut Discard,
        &mut |_| {},
    )
    .unwrap();
    assert_eq!(run.status.failures.len(), 1, "{}", run.status.text());
    assert_eq!(run.status.label(), "off the path", "{}", run.status.text());
    assert!(
        run.metrics.max_error_after_2s > 0.01,
        "{}",
        run.metrics.max_error_after_2s
    );
    // The scenario's own law is still judged by its promises.
    let (_, own) = closed_loop::simulate(&sc).unwrap();
    assert!(own.status.is_ok(), "{}", own.status.text());
}

/// A scenario changed in code is checked as its file was: `Setup::new`
/// refuses `duration = -1` naming the field (it ran one instant and failed
/// "too short"), and a set-up whose plant fields are changed afterwards
/// gets an error from `plant()`, not the analytic plant's assertion.
#[test]
fn a_scenario_changed_in_code_is_checked_by_the_setup() {
    let mut sc = short_default();
    sc.duration = -1.0;
    let e = Setup::new(&sc).err().expect("refused");
    assert_eq!(e.field, "duration", "{e}");
    let mut sc = short_default();
    sc.model.scale.mass = -1.0;
    let e = Setup::new(&sc).err().expect("refused");
    assert!(e.field.starts_with("model.scale"), "{e}");
    let mut setup = Setup::new(&short_default()).unwrap();
    setup.scenario.plant.substeps = 0;
    for kind in [PlantKind::Analytic, PlantKind::Engine] {
        let e = setup.plant(kind).err().expect("refused, not a panic");
        assert!(e.field.contains("plant.substeps"), "{e}");
    }
}

/// A controller of one's own that replaces `out.tau` by a vector of the
/// wrong length: the run is refused with an error naming the controller
/// and both sizes (it panicked inside the drives with nalgebra's message).
#[test]
fn a_torque_of_the_wrong_length_is_an_error_naming_the_controller() {
    struct ThreeTorques;
    impl Controller for ThreeTorques {
        fn name(&self) -> String {
            "three torques".into()
        }
        fn update_into(&mut self, _: f64, _: &Measurement, _: &TaskReference, out: &mut ControlOutput) {
            out.tau = DVector::zeros(3);
        }
        fn describe(&self) -> Vec<(String, String)> {
            Vec::new()
        }
    }
    let setup = Setup::new(&short_default()).unwrap();
    let mut plant = setup.plant(PlantKind::Engine).unwrap();
    let Err(e) = closed_loop::run(
        &setup,
        plant.as_mut(),
        &mut ThreeTorques,
        PlantKind::Engine,
        &mut Discard,
        &mut |_| {},
    ) else {
        panic!("a τ of 3 entries on a 2-joint arm must be refused");
    };
    assert_eq!(e.field, "controller");
    assert!(
        e.problem.contains("three torques")
            && e.problem.contains("3 entries")
            && e.problem.contains("2 joints"),
        "{e}"
    );
}
