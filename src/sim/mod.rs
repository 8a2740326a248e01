//! Simulation loops: [`closed_loop`] (a scenario: plant, sensor, controller),
//! [`open_loop`] (both plants under one torque sequence), the [`sensor`], and
//! what a finished run measured: its [`metrics`], its joint-stop contacts
//! ([`stops`]) and its one [`status`].

pub mod closed_loop;
pub mod metrics;
pub mod open_loop;
pub mod sensor;
pub mod status;
pub mod stops;
