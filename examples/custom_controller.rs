//! A controller of your own on the engine plant: a task-space PD through the
//! Jacobian transpose with feed-forward of the model's gravity and bias
//! torques (τ = Jᵀ(K_p (p_d − p) + K_d (ṗ_d − ṗ)) + h(q, q̇)), written against
//! the library's `Controller` trait and run in the same loop, with the same
//! plant, sensor, disturbances and verdict as the shipped laws.
//!
//!     cargo run --example custom_controller

use std::path::Path;
use tsm_testbed::control::{ControlOutput, Controller, Measurement};
use tsm_testbed::model::Model;
use tsm_testbed::scenario::{PlantKind, Scenario};
use tsm_testbed::sim::closed_loop::{self, Discard, Setup};
use tsm_testbed::trajectory::TaskReference;

/// Jacobian-transpose PD with bias compensation, on the controller's model.
struct TransposePdWithBias {
    model: Model,
    /// Task stiffness (N/m) and damping (N·s/m).
    kp: f64,
    kd: f64,
}

impl Controller for TransposePdWithBias {
    fn name(&self) -> String {
        "my transpose PD".into()
    }

    fn update_into(&mut self, _t: f64, m: &Measurement, r: &TaskReference, out: &mut ControlOutput) {
        let q = m.q.as_slice();
        let p = self.model.task_position(q);
        let j = self.model.task_jacobian(q);
        let e = &p - &r.p;
        let ed = &j * &m.qd - &r.v;
        let force = -(&e * self.kp) - &ed * self.kd;
        let tau = j.transpose() * force + self.model.bias(q, m.qd.as_slice());
        // In place: the loop keeps `out` sized for this robot (n torques).
        out.tau.copy_from(&tau);
        out.e.copy_from(&e);
        out.p.copy_from(&p);
    }

    fn describe(&self) -> Vec<(String, String)> {
        vec![(
            "gains kp, kd".into(),
            format!("{} N/m, {} N·s/m", self.kp, self.kd),
        )]
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let scenario = Scenario::load(Path::new("scenarios/default.toml"))?;
    let setup = Setup::new(&scenario)?;
    let mut plant = setup.plant(PlantKind::Engine)?;
    let mut controller = TransposePdWithBias {
        model: setup.controller_model.clone(),
        kp: 400.0,
        kd: 40.0,
    };
    let run = closed_loop::run(
        &setup,
        plant.as_mut(),
        &mut controller,
        PlantKind::Engine,
        &mut Discard,
        &mut |_| {},
    )?;
    println!(
        "{} on the engine plant: status {}; max ‖e‖ over [2 s, end] = {:.3e} m, max |τ| = {:.3} N·m",
        run.controller,
        run.status.text(),
        run.metrics.max_error_after_2s,
        run.metrics.max_abs_tau
    );
    Ok(())
}
