use std::path::Path;
use tsm_testbed::scenario::{PlantKind, Scenario};
use tsm_testbed::sim::closed_loop::{self, Setup};
fn main() {
    let sc = Scenario::load(Path::new("scenarios/default.toml")).unwrap();
    let s = Setup::new(&sc).unwrap();
    let mode = std::env::args().nth(1).unwrap_or_default();
    let mut plant = s.plant(PlantKind::Engine).unwrap();
    if mode == "loop" {
        let mut ctrl = s.controller().unwrap();
        closed_loop::run(
            &s,
            plant.as_mut(),
            ctrl.as_mut(),
            PlantKind::Engine,
            &mut closed_loop::Discard,
            &mut |_| {},
        )
        .unwrap();
    } else {
        plant.set_state(&s.initial);
        let taus = [
            nalgebra::DVector::from_vec(vec![0.01, -0.01]),
            nalgebra::DVector::from_vec(vec![0.011, -0.009]),
        ];
        for i in 0..6000 {
            plant.step(&taus[i % 2], &[]);
        }
    }
}
