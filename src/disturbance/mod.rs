//! Contact-free disturbances D of eq. (1), each with the bounds the
//! controller is told: α0 ≥ ‖D‖ and α1 ≥ ‖Ḋ‖ (DESIGN §1, §3). The controller
//! receives only the bounds, never the values.
//!
//! Each disturbance produces, at (t, state), joint torques (friction) and/or
//! link forces; both plants receive exactly these (the engine through Rapier
//! bodies, the analytic plant through the point Jacobians).

use crate::control::Measurement;
use crate::error::{Error, Result};
use crate::model::Model;
use crate::plant::{JointState, LinkForce};
use nalgebra::{DVector, Vector3};
use serde::{Deserialize, Serialize};

/// One entry of a scenario's `[[disturbances]]` list.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum DisturbanceSpec {
    /// Viscous joint friction τ_f = −b q̇ on every joint (N·m·s/rad | N·s/m),
    /// unknown to the controller; globally unbounded (grows with q̇).
    ViscousFriction { coefficient: f64 },
    /// Smoothed Coulomb friction τ_f = −F_c tanh(q̇ / v_s) on every joint.
    CoulombFriction { force: f64, smoothing_velocity: f64 },
    /// A force at the tool point, world frame: F(t) = amplitude · sin(2π f t + phase) · direction.
    ToolSinusoid {
        amplitude: f64,
        frequency: f64,
        #[serde(default)]
        phase: f64,
        direction: [f64; 3],
    },
}

impl DisturbanceSpec {
    pub fn validate(&self, index: usize) -> Result<()> {
        let f = |name: &str| format!("disturbances[{index}].{name}");
        let nonneg = |name: &str, v: f64| {
            if v.is_finite() && v >= 0.0 {
                Ok(())
            } else {
                Err(Error::new(
                    f(name),
                    format!("{v} is not a finite number ≥ 0"),
                    "give a non-negative value",
                ))
            }
        };
        match self {
            DisturbanceSpec::ViscousFriction { coefficient } => nonneg("coefficient", *coefficient),
            DisturbanceSpec::CoulombFriction {
                force,
                smoothing_velocity,
            } => {
                nonneg("force", *force)?;
                if !(smoothing_velocity.is_finite() && *smoothing_velocity > 0.0) {
                    return Err(Error::new(
                        f("smoothing_velocity"),
                        "must be > 0 (rad/s)",
                        "e.g. smoothing_velocity = 0.01",
                    ));
                }
                Ok(())
            }
            DisturbanceSpec::ToolSinusoid {
                amplitude,
                frequency,
                phase,
                direction,
            } => {
                nonneg("amplitude", *amplitude)?;
                nonneg("frequency", *frequency)?;
                if !phase.is_finite() {
                    return Err(Error::new(f("phase"), "not finite", "give the phase in rad"));
                }
                let d = Vector3::from(*direction);
                if !(d.iter().all(|v| v.is_finite()) && d.norm() > 0.0) {
                    return Err(Error::new(
                        f("direction"),
                        "needs a non-zero finite direction",
                        "e.g. direction = [1, 0, 0]",
                    ));
                }
                Ok(())
            }
        }
    }
}

/// The disturbances of a run, evaluated each step.
#[derive(Debug, Clone)]
pub struct Disturbances {
    specs: Vec<DisturbanceSpec>,
    tool_body: usize,
    tool_point: Vector3<f64>,
    n: usize,
}

impl Disturbances {
    pub fn new(specs: &[DisturbanceSpec], plant_model: &Model) -> Self {
        Disturbances {
            specs: specs.to_vec(),
            tool_body: plant_model.tool.body,
            tool_point: plant_model.tool.offset,
            n: plant_model.dof(),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.specs.is_empty()
    }

    /// Joint torques (added to the actuation) and link forces at (t, state).
    pub fn at(&self, t: f64, state: &JointState) -> (DVector<f64>, Vec<LinkForce>) {
        let mut tau = DVector::zeros(self.n);
        let mut forces = Vec::new();
        for d in &self.specs {
            match *d {
                DisturbanceSpec::ViscousFriction { coefficient } => tau -= &state.qd * coefficient,
                DisturbanceSpec::CoulombFriction {
                    force,
                    smoothing_velocity,
                } => tau -= state.qd.map(|v| force * (v / smoothing_velocity).tanh()),
                DisturbanceSpec::ToolSinusoid {
                    amplitude,
                    frequency,
                    phase,
                    direction,
                } => {
                    let dir = Vector3::from(direction).normalize();
                    let s = (std::f64::consts::TAU * frequency * t + phase).sin();
                    forces.push(LinkForce {
                        body: self.tool_body,
                        point: self.tool_point,
                        force: dir * (amplitude * s),
                    });
                }
            }
        }
        (tau, forces)
    }

    /// α1(t, measurement) ≥ ‖Ḋ‖ in joint space (N·m/s), from the stated
    /// bounds: friction rates through q̈; a tool force through ‖J‖_F (≤ c3 of
    /// the controller's bound estimate, passed in as `c3`) and the force rate.
    pub fn rate_bound(&self, c3: f64) -> impl Fn(f64, &Measurement) -> f64 + Send + use<> {
        let specs = self.specs.clone();
        move |_t, m| {
            specs
                .iter()
                .map(|d| match *d {
                    DisturbanceSpec::ViscousFriction { coefficient } => coefficient * m.qdd.norm(),
                    DisturbanceSpec::CoulombFriction {
                        force,
                        smoothing_velocity,
                    } => force / smoothing_velocity * m.qdd.norm(),
                    DisturbanceSpec::ToolSinusoid {
                        amplitude, frequency, ..
                    } => {
                        // ‖d/dt (Jᵀ F)‖ ≤ ‖J‖ ‖Ḟ‖ + ‖J̇‖ ‖F‖; ‖J̇‖ ≤ ‖∂J/∂q‖‖q̇‖ is folded into c3·‖q̇‖.
                        c3 * amplitude * std::f64::consts::TAU * frequency + c3 * amplitude * m.qd.norm()
                    }
                })
                .sum()
        }
    }
}
