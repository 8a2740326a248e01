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

/// The smallest and largest q of each joint over a plant step: its
/// substeps' end states, the step's end included (n each; rad | m). The loop's
/// stop monitor checks these rather than q at the control instant alone
/// (`sim::stops`): the engine's stop catches a joint within a substep and a
/// law pulling back can have it off the stop again by the next instant, a
/// contact the sampled q never shows.
#[derive(Debug, Clone, PartialEq)]
pub struct JointRange {
    /// Smallest q of each joint over the step.
    pub low: DVector<f64>,
    /// Largest q of each joint over the step.
    pub high: DVector<f64>,
}

impl JointRange {
    /// The range of a plant standing at `q`: low = high = q.
    pub fn at(q: &[f64]) -> JointRange {
        let q = DVector::from_column_slice(q);
        JointRange {
            low: q.clone(),
            high: q,
        }
    }

    /// Restart at `q` (the first substep's end, or a state set).
    pub fn reset_to(&mut self, q: &[f64]) {
        self.low.copy_from_slice(q);
        self.high.copy_from_slice(q);
    }

    /// Widen joint `i`'s range (0-based) to include `q_i`.
    pub fn include(&mut self, i: usize, q_i: f64) {
        self.low[i] = self.low[i].min(q_i);
        self.high[i] = self.high[i].max(q_i);
    }

    /// Record joint `i`'s q at the end of substep `substep` of a step: the
    /// first substep restarts its range there, the later ones widen it.
    pub fn record(&mut self, substep: usize, i: usize, q_i: f64) {
        if substep == 0 {
            (self.low[i], self.high[i]) = (q_i, q_i);
        } else {
            self.include(i, q_i);
        }
    }

    /// This range into `out` (same n), allocation-free.
    pub fn copy_into(&self, out: &mut JointRange) {
        out.low.copy_from(&self.low);
        out.high.copy_from(&self.high);
    }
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
    /// [`Plant::measured_qdd`] into `out` (sized n), allocation-free.
    fn measured_qdd_into(&self, out: &mut DVector<f64>) {
        out.copy_from(&self.measured_qdd());
    }
    /// The [`JointRange`] of the last step into `out` (sized n); after a
    /// state is set and before any step, that state's q. The default, for a
    /// plant that keeps no substep states, is the current q.
    fn joint_range_into(&self, out: &mut JointRange) {
        out.reset_to(self.state().q.as_slice());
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
