//! `cargo bench --bench frontier`: the plants' accuracy for their cost.
//!
//! Error: max over joints and 2 s of |q − q_ref| under the multi-sine torque
//! of `compare --open-loop` (SCARA, 1 ms steps, from half way to the joint
//! limits, at rest), q_ref the RK4 reference of that command (the analytic
//! plant at 4 substeps) for the engine rows, and the analytic plant at 64
//! substeps for the analytic rows (whose errors are far below 4 substeps').
//! Cost: median time of one 1 ms plant step over 21 interleaved rounds of
//! ≈ 0.1 s batches (each round steps every plant in turn,
//! `common::interleaved`), printed also as the median of the rounds' ratios
//! to the default engine step (4 substeps, 1 iteration): so the table can be
//! quoted without the machine's absolute speed, and a burst of another
//! tenant's load, which spoils a few rounds, drops out of the medians.

use nalgebra::DVector;
use std::hint::black_box;
use tsm_testbed::model::Model;
use tsm_testbed::plant::{AnalyticPlant, EnginePlant, JointState, Plant};
use tsm_testbed::sim::open_loop::{self, OpenLoopSpec, TorqueProgram};

const DT: f64 = 1e-3;
const DURATION: f64 = 2.0;

mod common;

/// Interleaved rounds of the cost timing (`common::interleaved`).
const ROUNDS: usize = 21;

/// max |q_a − q_b| over joints and the run, both plants driven by `program`.
fn max_q_error(a: &mut dyn Plant, b: &mut dyn Plant, program: &TorqueProgram, initial: &JointState) -> f64 {
    a.set_state(initial);
    b.set_state(initial);
    let steps = (DURATION / DT).round() as usize;
    let mut worst: f64 = 0.0;
    for k in 0..steps {
        let tau = program.at(k as f64 * DT);
        a.step(&tau, &[]);
        b.step(&tau, &[]);
        worst = worst.max((&a.state().q - &b.state().q).amax());
    }
    worst
}

fn main() {
    let model = Model::from_urdf(std::path::Path::new("robots/scara.urdf"), None).expect("SCARA");
    let n = model.dof();
    // The start of `compare --open-loop`.
    let q0 = open_loop::default_start(&model);
    let initial = JointState {
        q: DVector::from_vec(q0.clone()),
        qd: DVector::zeros(n),
    };
    let program = TorqueProgram::multi_sine(&model, &q0);
    let tau = program.at(0.0);
    println!(
        "plant accuracy for its cost: SCARA, multi-sine torque, {DURATION} s of {} ms steps",
        DT * 1e3
    );

    // (name, error, the plant whose step is timed, set at the start).
    let mut rows: Vec<(String, f64, Box<dyn Plant>)> = Vec::new();
    for (substeps, iterations) in [(1, 1), (2, 1), (4, 1), (8, 1), (16, 1), (1, 4), (1, 16), (4, 4)] {
        let error = if iterations == 1 {
            // The same comparison as `compare --open-loop --substeps S`.
            let spec = OpenLoopSpec {
                dt: DT,
                substeps,
                duration: DURATION,
                initial: initial.clone(),
            };
            open_loop::run(&model, &program, &spec).expect("runs").max_q_diff
        } else {
            let mut engine = EnginePlant::without_stops(&model, DT, substeps).expect("engine");
            engine.set_solver_iterations(iterations);
            let mut reference = AnalyticPlant::new(model.clone(), DT, open_loop::ANALYTIC_SUBSTEPS);
            max_q_error(&mut engine, &mut reference, &program, &initial)
        };
        let mut engine = EnginePlant::new(&model, DT, substeps).expect("engine");
        engine.set_solver_iterations(iterations);
        engine.set_state(&initial);
        rows.push((
            format!("Rapier, {substeps} substep(s) × {iterations} solver iteration(s)"),
            error,
            Box::new(engine),
        ));
    }
    for substeps in 1..=4 {
        let mut plant = AnalyticPlant::new(model.clone(), DT, substeps);
        let mut reference = AnalyticPlant::new(model.clone(), DT, 64);
        let error = max_q_error(&mut plant, &mut reference, &program, &initial);
        plant.set_state(&initial);
        rows.push((
            format!("analytic RK4, {substeps} substep(s)"),
            error,
            Box::new(plant),
        ));
    }
    // Every plant's step under the held torque, in interleaved rounds.
    let mut cases: Vec<Box<dyn FnMut() + '_>> = rows
        .iter_mut()
        .map(|(_, _, plant)| -> Box<dyn FnMut() + '_> { Box::new(|| plant.step(black_box(&tau), &[])) })
        .collect();
    let samples = common::interleaved(&mut cases, ROUNDS, 0.1);
    drop(cases);
    let default = &samples[2];
    println!("\n| plant setting | max error (rad) | cost per 1 ms step | cost / default engine step |");
    println!("|---|---|---|---|");
    for ((name, error, _), v) in rows.iter().zip(&samples) {
        let ratios: Vec<f64> = v.iter().zip(default).map(|(a, b)| a / b).collect();
        println!(
            "| {name} | {error:.2e} | {:.2} µs | {:.2} |",
            common::spread(v).0 * 1e6,
            common::spread(&ratios).0
        );
    }
}
