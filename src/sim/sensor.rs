//! The one place where the plant's state becomes the controller's
//! measurement (DESIGN §4, "Measurements"). Ideal for now: q and q̇ as the
//! plant reports them, q̈ as the plant's own finite difference over the last
//! step. Sensor models (noise, quantization, differentiators) belong here.

use crate::control::Measurement;
use crate::plant::{JointState, Plant};

/// Turns plant state into measurements.
#[derive(Debug, Clone, Default)]
pub struct Sensor;

impl Sensor {
    pub fn measure(&mut self, plant: &dyn Plant, state: &JointState) -> Measurement {
        Measurement {
            q: state.q.clone(),
            qd: state.qd.clone(),
            qdd: plant.measured_qdd(),
        }
    }
}
