//! tsm-testbed: Galicki's finite-time task-space terminal-sliding-mode
//! controller (Automatica 67 (2016) 165–170) against a plant it does not know
//! exactly — a URDF robot in the Rapier physics engine.
//!
//! Data flow (DESIGN §7): robot description → [`model`] → [`plant`] and
//! controller → the loop → report.

#![warn(missing_docs)]

pub mod commands;
pub mod compare;
pub mod control;
pub mod disturbance;
pub mod error;
pub mod geometry;
pub mod model;
pub mod plant;
pub mod report;
pub mod rng;
pub mod scenario;
pub mod sim;
pub mod sweep;
pub mod trajectory;
pub mod workspace;

pub use error::{Error, Result};
