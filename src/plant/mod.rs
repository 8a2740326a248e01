//! Plants: what is "true" in a simulation. One [`Plant`] trait; two
//! implementations, the analytic model integrated by RK4 ([`AnalyticPlant`])
//! and the Rapier multibody engine ([`EnginePlant`]).

pub mod actuator;
pub mod analytic;
pub mod engine;

pub use analytic::AnalyticPlant;
pub use engine::EnginePlant;

use nalgebra::DVector;

use crate::model::{BodyId, Inertia};

/// Joint state of a plant (n-vectors).
#[derive(Debug, Clone, PartialEq)]
pub struct JointState {
    /// Positions q (rad | m).
    pub q: DVector<f64>,
    /// Velocities q̇ (rad/s | m/s).
    pub qd: DVector<f64>,
}

/// External link forces are the model's concept (its `generalized_force`
/// maps them to joint space); plants apply them afresh every step.
pub use crate::model::LinkForce;

/// A simulated robot: set its state, step it under joint torques and external
/// link forces held constant over the step, read its state.
pub trait Plant {
    /// Number of joints.
    fn dof(&self) -> usize;
    /// Reset the joint state (and clear any internal history).
    fn set_state(&mut self, state: &JointState);
    /// The current joint state.
    fn state(&self) -> JointState;
    /// Advance by one step of `dt` seconds with joint torques `tau` (N·m | N)
    /// and external forces `forces`, both held over the step.
    fn step(&mut self, tau: &DVector<f64>, forces: &[LinkForce]);
    /// The step length (s).
    fn dt(&self) -> f64;
    /// q̈ measured as the change of q̇ over the last step divided by dt (zeros before the first step).
    fn measured_qdd(&self) -> DVector<f64>;
    /// The current joint state into `out` (sized n), allocation-free.
    fn state_into(&self, out: &mut JointState) {
        *out = self.state();
    }
    /// measured_qdd into `out` (sized n), allocation-free.
    fn measured_qdd_into(&self, out: &mut DVector<f64>) {
        out.copy_from(&self.measured_qdd());
    }
    /// Replace the mass properties of moving body `body` (1…n) — mass, centre of
    /// mass and tensor about it, in the body's frame — from the next step on: a
    /// payload picked up, dropped or changing during the run. q and q̇ are kept
    /// (the added mass moves with the body), and the plant's own model follows.
    /// Panics (a programming error) on body 0, a body > n, or an inertia that is
    /// not physical (mass ≤ 0, tensor not positive definite).
    fn set_body_inertia(&mut self, body: BodyId, inertia: &Inertia);
    /// The current mass properties of body `body` (1…n), body frame.
    fn body_inertia(&self, body: BodyId) -> Inertia;
    /// Whether the plant enforces the joints' URDF stops (the engine does;
    /// the analytic plant, the ideal reference, does not: the loop ends its
    /// run at a crossing, `sim::stops`).
    fn has_joint_stops(&self) -> bool {
        false
    }
}
