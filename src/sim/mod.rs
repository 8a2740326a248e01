//! Simulation loops: [`closed_loop`] (a scenario: plant, sensor, controller),
//! [`open_loop`] (both plants under one torque sequence), the [`sensor`], and
//! the [`status`] of a finished run.

pub mod closed_loop;
pub mod open_loop;
pub mod sensor;
pub mod status;
pub mod stops;
