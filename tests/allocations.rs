//! Heap allocations per step in steady state (issue 9), counted by a global
//! allocator that tallies the allocations of the calling thread.
//!
//! Asserted zero: RNEA, the bias and CRBA into a preallocated
//! [`DynamicsData`] (Pinocchio's Model/Data split), the generalized force of
//! link forces into a preallocated vector, and the analytic plant's step (RK4
//! of eq. 1, with and without link forces), each also equal bit for bit to
//! the allocating form; and the closed loop itself without logging (sensor,
//! reference, drives, friction, monitors, the row) on the analytic plant,
//! with a fixed-gain controller that allocates nothing so that only the loop
//! is measured, and with the finite-time law, also under every kind of
//! link-force disturbance (the forces' point Jacobians and stated bounds,
//! which the law's α1 reads too); the finite-time law's update under every
//! option. Printed, not asserted (it still allocates): the engine plant's
//! step (inside Rapier's pipeline) and the engine loop around it.
//! Counts, not times: no timing here.

use nalgebra::{DVector, Vector3};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::path::Path;
use tsm_testbed::control::{ControlOutput, Controller, Measurement};
use tsm_testbed::model::LinkForce;
use tsm_testbed::model::dynamics::DynamicsData;
use tsm_testbed::model::kinematics::BodyPoses;
use tsm_testbed::plant::{AnalyticPlant, Plant};
use tsm_testbed::scenario::{PlantKind, Scenario};
use tsm_testbed::sim::closed_loop::{self, Setup};
use tsm_testbed::trajectory::TaskReference;

struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.with(|c| c.set(c.get() + 1));
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.with(|c| c.set(c.get() + 1));
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Allocations made by this thread during `f`, per call, over `calls` calls
/// after one warm-up call (steady state: scratch already sized).
fn per_call(calls: u64, mut f: impl FnMut()) -> f64 {
    f();
    let before = ALLOCATIONS.with(Cell::get);
    for _ in 0..calls {
        f();
    }
    (ALLOCATIONS.with(Cell::get) - before) as f64 / calls as f64
}

fn setup() -> Setup {
    let sc = Scenario::load(Path::new("scenarios/default.toml")).expect("default scenario");
    Setup::new(&sc).expect("sets up")
}

/// A force on the last link, off its axis, so every joint sees it.
fn link_forces(n: usize) -> Vec<LinkForce> {
    vec![LinkForce {
        body: n,
        point: Vector3::new(0.05, 0.02, 0.0),
        force: Vector3::new(1.5, -2.0, 0.5),
    }]
}

#[test]
fn dynamics_and_the_analytic_plant_step_allocate_nothing() {
    let s = setup();
    let model = &s.plant_model;
    let n = model.dof();
    let q = s.initial.q.as_slice().to_vec();
    let (qd, qdd) = (vec![0.3; n], vec![-0.4; n]);
    let mut data = DynamicsData::<f64>::new(n);

    let rnea = per_call(100, || model.rnea_into(&mut data, &q, &qd, &qdd));
    let bias = per_call(100, || model.bias_into(&mut data, &q, &qd));
    let crba = per_call(100, || model.crba_into(&mut data, &q));
    let forces = link_forces(n);
    let mut poses = BodyPoses::<f64> {
        rot: vec![nalgebra::Matrix3::identity(); n + 1],
        pos: vec![Vector3::zeros(); n + 1],
    };
    let mut gf = DVector::zeros(n);
    let generalized = per_call(100, || {
        model.generalized_force_into(&mut poses, &q, &forces, &mut gf)
    });
    // The preallocated forms compute what the allocating ones do, bit for bit.
    model.rnea_into(&mut data, &q, &qd, &qdd);
    assert_eq!(data.tau, model.inverse_dynamics(&q, &qd, &qdd));
    model.crba_into(&mut data, &q);
    assert_eq!(data.mass, model.mass_matrix(&q));
    assert_eq!(gf, model.generalized_force(&q, &forces));

    let tau = DVector::from_element(n, 0.05);
    let mut plant = AnalyticPlant::new(model.clone(), s.scenario.plant.dt, s.scenario.plant.substeps);
    plant.set_state(&s.initial);
    let analytic = per_call(200, || plant.step(&tau, &[]));
    let analytic_forces = per_call(200, || plant.step(&tau, &forces));

    println!("allocations per call (steady state):");
    for (name, count) in [
        ("rnea_into", rnea),
        ("bias_into", bias),
        ("crba_into", crba),
        ("generalized_force_into (one link force)", generalized),
        ("AnalyticPlant::step (no forces)", analytic),
        ("AnalyticPlant::step (one link force)", analytic_forces),
    ] {
        println!("  {name:<44} {count}");
        assert_eq!(count, 0.0, "{name} allocates {count} times per call");
    }
    print_what_still_allocates(&s);
}

/// A controller that allocates nothing, so that a loop test measures the
/// loop alone: joint-space PD towards the set-up's IK samples of the path,
/// τ = K_p (q_path(t) − q) − K_d q̇, with fixed gains. Not a law under test.
struct JointPathPd {
    /// The path in joint space, sampled evenly over [0, duration].
    path: Vec<DVector<f64>>,
    duration: f64,
}

impl JointPathPd {
    /// Fixed gains (N·m/rad, N·m·s/rad); [`loop_allocations_per_step`]
    /// checks that each run reaches its end (no divergence, no stop crossed).
    const KP: f64 = 400.0;
    const KD: f64 = 40.0;

    fn of(setup: &Setup) -> Box<dyn Controller> {
        Box::new(JointPathPd {
            path: setup.path_joints.clone(),
            duration: setup.scenario.duration,
        })
    }
}

impl Controller for JointPathPd {
    fn name(&self) -> String {
        "joint-space PD on the IK path (allocation test)".into()
    }

    fn update_into(&mut self, t: f64, m: &Measurement, r: &TaskReference, out: &mut ControlOutput) {
        let last = self.path.len() - 1;
        let i = ((t / self.duration).clamp(0.0, 1.0) * last as f64).round() as usize;
        let q_path = &self.path[i];
        for k in 0..out.tau.len() {
            out.tau[k] = Self::KP * (q_path[k] - m.q[k]) - Self::KD * m.qd[k];
        }
        out.s.fill(0.0);
        out.gamma = 0.0;
        out.p.copy_from(&r.p);
        out.e.fill(0.0);
    }

    fn describe(&self) -> Vec<(String, String)> {
        Vec::new()
    }
}

/// Allocations per step of the closed loop of `sc` on `kind` with the
/// controller `make` builds, in steady state: the allocations of a 2 s run
/// minus those of a 1 s run, over the 1000 extra steps, so that the set-up
/// inside `run` and any one-off growth cancel. Both runs must run to the end.
fn loop_allocations_per_step(
    sc: &Scenario,
    kind: PlantKind,
    make: &dyn Fn(&Setup) -> Box<dyn Controller>,
) -> f64 {
    let count = |duration: f64| {
        let mut sc = sc.clone();
        sc.duration = duration;
        let setup = Setup::new(&sc).expect("sets up");
        let mut plant = setup.plant(kind).expect("plant");
        let mut controller = make(&setup);
        let before = ALLOCATIONS.with(Cell::get);
        let run = closed_loop::run(
            &setup,
            plant.as_mut(),
            controller.as_mut(),
            kind,
            &mut closed_loop::Discard,
            &mut |_| {},
        )
        .expect("runs");
        let allocations = ALLOCATIONS.with(Cell::get) - before;
        assert_eq!(
            run.rows,
            closed_loop::instants(&sc),
            "the {duration} s run stopped early: {:?}",
            run.status
        );
        (allocations, run.rows)
    };
    let (short, short_rows) = count(1.0);
    let (long, long_rows) = count(2.0);
    (long as f64 - short as f64) / (long_rows - short_rows) as f64
}

/// The loop without logging allocates nothing per step in steady state on
/// the analytic plant: the default scenario (ideal sensor, no disturbances),
/// and with a noisy, quantizing sensor (low-pass and regression q̈ filters)
/// and viscous and Coulomb friction. The controller is [`JointPathPd`], so
/// only the loop is measured.
#[test]
fn closed_loop_without_logging_allocates_nothing_per_step() {
    let default = setup().scenario;
    let load = |name: &str| {
        Scenario::load(Path::new(&format!("scenarios/robustness/{name}.toml"))).expect("scenario")
    };
    let mut noisy = default.clone();
    noisy.sensor = load("sensor_noise").sensor;
    noisy.disturbances = load("viscous_friction").disturbances;
    noisy.disturbances.extend(load("coulomb_friction").disturbances);
    let mut regression = noisy.clone();
    regression.sensor.qdd_filter = tsm_testbed::sim::sensor::QddFilter::Regression;
    regression.sensor.qdd_cutoff = None;
    regression.sensor.qdd_window = Some(7);
    println!("allocations per closed-loop step (analytic plant, fixed-gain PD, no logging):");
    for (name, sc) in [
        ("default scenario", &default),
        ("noisy sensor (low-pass q̈), friction", &noisy),
        ("noisy sensor (regression q̈), friction", &regression),
    ] {
        assert!(sc.sensor.validate(sc.plant.dt).is_ok(), "{name}: sensor spec");
        let per_step = loop_allocations_per_step(sc, PlantKind::Analytic, &JointPathPd::of);
        println!("  {name:<44} {per_step}");
        assert_eq!(
            per_step, 0.0,
            "{name}: the loop allocates {per_step} times per step"
        );
    }
    // The whole loop with the finite-time law (default options) on the
    // analytic plant: nothing either.
    let finite_time = |kind| {
        loop_allocations_per_step(&default, kind, &|setup: &Setup| {
            setup.controller().expect("controller")
        })
    };
    let analytic = finite_time(PlantKind::Analytic);
    println!("  {:<44} {analytic}", "default scenario, finite-time law");
    assert_eq!(
        analytic, 0.0,
        "the loop with the finite-time law allocates {analytic} times per step"
    );
    // Link forces of every kind (sinusoid, pulse, ramp, random, drag, a
    // payload ramp) and their stated bounds, with both controllers: the
    // Jacobians of the force points go into buffers sized once.
    let mut forced = default.clone();
    forced.disturbances = [
        "tool_sinusoid",
        "random_force",
        "drag",
        "payload_change",
        "everything",
    ]
    .iter()
    .flat_map(|name| load(name).disturbances)
    .collect();
    let kinds: std::collections::BTreeSet<String> = forced
        .disturbances
        .iter()
        .map(|d| {
            format!("{d:?}")
                .split([' ', '{'])
                .next()
                .unwrap_or_default()
                .to_string()
        })
        .collect();
    for (label, per_step) in [
        (
            "link forces of every kind, PD",
            loop_allocations_per_step(&forced, PlantKind::Analytic, &JointPathPd::of),
        ),
        (
            "link forces of every kind, finite-time law",
            loop_allocations_per_step(&forced, PlantKind::Analytic, &|setup: &Setup| {
                setup.controller().expect("controller")
            }),
        ),
    ] {
        println!("  {label:<44} {per_step}   ({} kinds: {kinds:?})", kinds.len());
        assert_eq!(
            per_step, 0.0,
            "{label}: the loop allocates {per_step} times per step"
        );
    }
    // Printed, not asserted: the loop with what still allocates in it.
    let engine = finite_time(PlantKind::Engine);
    println!("still allocating (steady state, per step, not asserted):");
    println!(
        "  {:<44} {engine}",
        "loop, Engine plant (Rapier's step), finite-time law"
    );
}

/// What still allocates, printed for the report (`cargo test --test
/// allocations -- --nocapture`), not asserted: the engine plant's step
/// (inside Rapier's pipeline: its island, solver and broad-phase buffers).
fn print_what_still_allocates(s: &Setup) {
    let n = s.plant_model.dof();
    let mut engine = s.plant(PlantKind::Engine).expect("engine plant");
    let tau = DVector::from_element(n, 0.05);
    let engine_step = per_call(50, || engine.step(&tau, &[]));
    println!("allocations per call, still allocating (steady state, not asserted):");
    println!("  EnginePlant::step (Rapier pipeline inside)   {engine_step}");
}

/// A change to a scenario's finite-time options.
type SpecChange = fn(&mut tsm_testbed::scenario::FiniteTimeSpec);

/// The finite-time law's `update_into` allocates nothing in steady state,
/// under every option that changes its arithmetic (M̂, F̂, compensation, the
/// switching, the timing, the held torque) on a 2-joint and a 3-joint arm,
/// and its output equals the allocating `update`'s bit for bit.
#[test]
fn the_finite_time_update_allocates_nothing() {
    use tsm_testbed::control::finite_time::{FHat, Switching, Timing, TorqueHold};
    use tsm_testbed::control::{ControlOutput, MHat};
    use tsm_testbed::scenario::ControllerSpec;
    for file in [
        "scenarios/default.toml",
        "scenarios/paper.toml",
        "scenarios/rrp.toml",
    ] {
        let base = Scenario::load(Path::new(file)).expect("scenario");
        let variants: [(&str, SpecChange); 5] = [
            ("as written", |_| {}),
            ("scaled-identity M̂, model-free F̂, unit switching", |f| {
                f.m_hat = Some(MHat::ScaledIdentity);
                f.f_hat = Some(FHat::ModelFree);
                f.switching = Some(Switching::Unit);
            }),
            ("one-step implicit, position-difference timing, ramp mean", |f| {
                f.switching = Some(Switching::ImplicitOneStep);
                f.timing = Some(Timing::MidPeriodPositionDifference);
                f.torque_hold = Some(TorqueHold::RampMean);
            }),
            ("boundary layer at the sample, no compensation", |f| {
                f.switching = Some(Switching::BoundaryLayer(0.1));
                f.timing = Some(Timing::Sample);
                f.compensate_kinematics = Some(false);
            }),
            ("γh layer", |f| {
                f.switching = Some(Switching::GammaHLayer);
            }),
        ];
        for (name, change) in variants {
            let mut sc = base.clone();
            let ControllerSpec::FiniteTime(spec) = &mut sc.controller else {
                panic!("{file} runs the finite-time law");
            };
            change(spec);
            let s = Setup::new(&sc).expect("sets up");
            let (n, m) = (s.controller_model.dof(), s.controller_model.task_dim());
            let (mut a, mut b) = (s.controller().unwrap(), s.controller().unwrap());
            let mut out = ControlOutput::zeros(n, m);
            let meas = |k: f64| Measurement {
                q: s.initial.q.add_scalar(0.01 * k.sin()),
                qd: DVector::from_element(n, 0.3 * k.cos()),
                qdd: DVector::from_element(n, 0.1),
            };
            let mut k = 0.0;
            let count = per_call(50, || {
                k += 1.0;
                let t = k * 1e-3;
                let r = s.scenario.trajectory.at(t);
                let mm = meas(k);
                // The reference and measurement are built outside the count.
                let before = ALLOCATIONS.with(Cell::get);
                a.update_into(t, &mm, &r, &mut out);
                let made = ALLOCATIONS.with(Cell::get) - before;
                assert_eq!(made, 0, "{file}, {name}: update_into allocated {made} times");
                assert_eq!(
                    b.update(t, &mm, &r),
                    out,
                    "{file}, {name}: update and update_into differ"
                );
            });
            assert!(
                count > 0.0,
                "the count includes the reference and the allocating update"
            );
        }
    }
}
