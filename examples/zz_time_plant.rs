use nalgebra::DVector;
use std::path::Path;
use std::time::Instant;
use tsm_testbed::model::{BodyId, Inertia};
use tsm_testbed::plant::{JointState, LinkForce, Plant};
use tsm_testbed::scenario::{PlantKind, Scenario};
use tsm_testbed::sim::closed_loop::{self, Setup};

struct Timed<'a> {
    inner: &'a mut dyn Plant,
    ns: u128,
    n: u64,
    taus: Vec<DVector<f64>>,
}
impl Plant for Timed<'_> {
    fn dof(&self) -> usize {
        self.inner.dof()
    }
    fn set_state(&mut self, s: &JointState) {
        self.inner.set_state(s)
    }
    fn state(&self) -> JointState {
        self.inner.state()
    }
    fn step(&mut self, tau: &DVector<f64>, f: &[LinkForce]) {
        let t0 = Instant::now();
        self.inner.step(tau, f);
        self.ns += t0.elapsed().as_nanos();
        self.n += 1;
        if self.taus.len() < 6000 {
            self.taus.push(tau.clone());
        }
    }
    fn dt(&self) -> f64 {
        self.inner.dt()
    }
    fn measured_qdd(&self) -> DVector<f64> {
        self.inner.measured_qdd()
    }
    fn state_into(&self, o: &mut JointState) {
        self.inner.state_into(o)
    }
    fn measured_qdd_into(&self, o: &mut DVector<f64>) {
        self.inner.measured_qdd_into(o)
    }
    fn set_body_inertia(&mut self, b: BodyId, i: &Inertia) {
        self.inner.set_body_inertia(b, i)
    }
    fn body_inertia(&self, b: BodyId) -> Inertia {
        self.inner.body_inertia(b)
    }
    fn has_joint_stops(&self) -> bool {
        self.inner.has_joint_stops()
    }
}

fn main() {
    let sc = Scenario::load(Path::new("scenarios/default.toml")).unwrap();
    let mut s = Setup::new(&sc).unwrap();
    if std::env::var("NOSCENE").is_ok() {
        s.scene = tsm_testbed::geometry::Scene::new(&s.plant_model, &[], &[]).unwrap();
        println!("pairs {}", s.scene.pair_count());
    }
    for _ in 0..30 {
        let mut plant = s.plant(PlantKind::Engine).unwrap();
        let mut ctrl = s.controller().unwrap();
        let mut tp = Timed {
            inner: plant.as_mut(),
            ns: 0,
            n: 0,
            taus: vec![],
        };
        let t0 = Instant::now();
        closed_loop::run(
            &s,
            &mut tp,
            ctrl.as_mut(),
            PlantKind::Engine,
            &mut closed_loop::Discard,
            &mut |_| {},
        )
        .unwrap();
        let tot = t0.elapsed().as_nanos();
        let taus = std::mem::take(&mut tp.taus);
        println!(
            "loop total {:.2} us/step, plant in loop {:.2} us/step",
            tot as f64 / tp.n as f64 / 1e3,
            tp.ns as f64 / tp.n as f64 / 1e3
        );
        // replay
        let mut p2 = s.plant(PlantKind::Engine).unwrap();
        p2.set_state(&s.initial);
        let t0 = Instant::now();
        for tau in &taus {
            p2.step(tau, &[]);
        }
        println!(
            "  replay plant {:.2} us/step",
            t0.elapsed().as_nanos() as f64 / taus.len() as f64 / 1e3
        );
    }
}
#[allow(dead_code)]
fn unused() {}
