//! A disturbance of your own: a state-dependent force the scenario format
//! does not have — a spring pulling the tool towards a fixed point in the
//! world (say, a cable) — injected by wrapping the plant. The wrapper adds
//! the force at the tool on every step, so it stays in the plant only: the
//! finite-time law is told nothing about it (it is inside the margin its
//! bounds leave), and the run's verdict says whether it coped.
//!
//!     cargo run --example custom_disturbance

use nalgebra::{DVector, Vector3};
use std::path::Path;
use tsm_testbed::model::{BodyId, Inertia, LinkForce, Model};
use tsm_testbed::plant::{JointState, Plant};
use tsm_testbed::scenario::{PlantKind, Scenario};
use tsm_testbed::sim::closed_loop::{self, Discard, Setup};

/// The plant with a spring of stiffness `k` (N/m) from the tool to `anchor`.
struct WithCable {
    inner: Box<dyn Plant>,
    model: Model,
    anchor: Vector3<f64>,
    k: f64,
}

impl Plant for WithCable {
    fn dof(&self) -> usize {
        self.inner.dof()
    }
    fn set_state(&mut self, state: &JointState) {
        self.inner.set_state(state)
    }
    fn state(&self) -> JointState {
        self.inner.state()
    }
    fn step(&mut self, tau: &DVector<f64>, forces: &[LinkForce]) {
        let q = self.inner.state().q;
        let poses = tsm_testbed::model::kinematics::body_poses(&self.model.chain, q.as_slice());
        let tool = self.model.tool_world(&poses);
        let mut all = forces.to_vec();
        all.push(LinkForce {
            body: self.model.tool.body,
            point: self.model.tool.offset,
            force: (self.anchor - tool) * self.k,
        });
        self.inner.step(tau, &all)
    }
    fn dt(&self) -> f64 {
        self.inner.dt()
    }
    fn measured_qdd(&self) -> DVector<f64> {
        self.inner.measured_qdd()
    }
    fn set_body_inertia(&mut self, body: BodyId, inertia: &Inertia) {
        self.inner.set_body_inertia(body, inertia)
    }
    fn body_inertia(&self, body: BodyId) -> Inertia {
        self.inner.body_inertia(body)
    }
    fn has_joint_stops(&self) -> bool {
        self.inner.has_joint_stops()
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let scenario = Scenario::load(Path::new("scenarios/default.toml"))?;
    let setup = Setup::new(&scenario)?;
    for k in [0.0, 2.0, 20.0] {
        let mut plant = WithCable {
            inner: setup.plant(PlantKind::Engine)?,
            model: setup.plant_model.clone(),
            anchor: Vector3::new(0.6, 0.5, 0.5),
            k,
        };
        let mut controller = setup.controller()?;
        let run = closed_loop::run(
            &setup,
            &mut plant,
            controller.as_mut(),
            PlantKind::Engine,
            &mut Discard,
            &mut |_| {},
        )?;
        println!(
            "cable k = {k:>4} N/m: status {}; max ‖e‖ over [2 s, end] = {:.3e} m",
            run.status.text(),
            run.metrics.max_error_after_2s
        );
    }
    Ok(())
}
