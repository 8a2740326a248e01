//! tsm-testbed: Galicki's finite-time task-space terminal-sliding-mode
//! controller (Automatica 67 (2016) 165–170) against a plant it does not know
//! exactly — a URDF robot in the Rapier physics engine.
//!
//! Data flow (DESIGN §7): robot description → [`model`] → [`plant`] and
//! controller → the loop → report.

pub mod error;
pub mod model;
pub mod plant;
pub mod rng;

pub use error::{Error, Result};
