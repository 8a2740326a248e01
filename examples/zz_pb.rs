use nalgebra::DVector;
use std::path::Path;
use std::time::Instant;
use tsm_testbed::plant::{EnginePlant, JointState, Plant};
use tsm_testbed::scenario::Scenario;
use tsm_testbed::sim::closed_loop::Setup;
fn main() {
    let sc = Scenario::load(Path::new("scenarios/default.toml")).unwrap();
    let mode = std::env::args().nth(1).unwrap();
    let n: usize = std::env::args()
        .nth(2)
        .map(|a| a.parse().unwrap())
        .unwrap_or(100000);
    let s = Setup::new(&sc).unwrap();
    let mut plant = EnginePlant::new(&s.plant_model, sc.plant.dt, sc.plant.substeps).unwrap();
    let start = JointState {
        q: s.initial.q.clone(),
        qd: DVector::from_vec(vec![0.3, -0.2]),
    };
    let taus = match mode.as_str() {
        "zero" => [DVector::zeros(2), DVector::zeros(2)],
        _ => [
            DVector::from_vec(vec![0.01, -0.01]),
            DVector::from_vec(vec![0.011, -0.009]),
        ],
    };
    let t0 = Instant::now();
    for i in 0..n {
        if i % 1000 == 0 {
            plant.set_state(&start);
        }
        if mode == "bare" {
            plant.step_world_only();
        } else {
            plant.step(&taus[i % 2], &[]);
        }
    }
    println!(
        "{mode}: {:.3} us/step {:?}",
        t0.elapsed().as_secs_f64() / n as f64 * 1e6,
        plant.state().q
    );
}
