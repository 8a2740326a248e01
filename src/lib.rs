//! tsm-testbed: Galicki's finite-time task-space terminal-sliding-mode
//! controller (Automatica 67 (2016) 165–170) against a plant it does not know
//! exactly — a URDF robot in the Rapier physics engine.
//!
//! DESIGN §N below is a section of `docs/design.md`; eq. (N) is an equation
//! of the paper.
//!
//! # Data flow (DESIGN §7)
//!
//! ```text
//!   URDF ──▶ model ──┬──▶ plant (engine | analytic) ◀── disturbance
//!                    └──▶ control (finite-time law, bounds, baselines)
//!   scenario (TOML) + trajectory ──▶ sim (sensor, loop, status) ──▶ report
//! ```
//!
//! * [`model`]: URDF → validated serial chain; kinematics, RNEA, CRBA and their
//!   exact derivatives over any scalar (DESIGN §1, §2).
//! * [`plant`]: the "true" robot, eq. (1): the Rapier multibody or the
//!   model integrated by RK4, with its actuators (DESIGN §6).
//! * [`control`]: the finite-time law, eq. (8) with the \[R\] sliding
//!   variable (DESIGN §2, §4, §8), the bound estimation of eqs. (7), (9),
//!   (10) (DESIGN §3), and the baselines (DESIGN §5).
//! * [`trajectory`], [`disturbance`], [`scenario`], [`geometry`],
//!   [`workspace`]: what a run is asked to do and what it meets.
//! * [`sim`]: the sensor, the closed and open loops, the metrics and the
//!   run's one status (DESIGN §5).
//! * [`report`], [`compare`], [`sweep`]: what runs show and write.
//! * [`commands`]: the binary's commands as functions; [`error`], [`rng`]:
//!   one error type and one seeded generator for all of the above.
//!
//! # Notation and units
//!
//! SI throughout. q, q̇, q̈ (`q`, `qd`, `qdd`) are joint positions,
//! velocities and accelerations, in rad or m by joint kind; τ (`tau`) joint
//! torques in N·m or N. p = f(q) is the tool point in the world frame (m),
//! J = ∂f/∂q its task Jacobian (m × n), e = f(q) − p_d(t) the task error
//! (m), s the sliding variable (m/s²), γ the switching gain (m/s³), h the
//! controller period (s). Body 0 is the fixed base (world), body k the body
//! moved by joint k. `examples/` shows the library used from code.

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
