//! The robot model: URDF → validated serial [`Chain`] → [`Model`] (chain + tool
//! point + task axes + gravity), and the algorithms over it (kinematics,
//! RNEA, CRBA and their exact derivatives), all generic over the scalar.
//!
//! Notation (SI units throughout): q (rad | m) joint positions, `qd` = q̇,
//! `qdd` = q̈; p = f(q) ∈ ℝᵐ the task coordinates of the tool point (m);
//! J = ∂f/∂q (m × n); τ joint torques/forces (N·m | N). Vectors are in the
//! world frame unless a name or comment says otherwise.

pub mod chain;
pub mod dynamics;
pub mod ik;
pub mod kinematics;
pub mod scalar;
pub mod urdf;

pub use chain::{BodyId, Chain, Inertia, Joint, JointKind, Link, LinkFrame};
pub use kinematics::LinkForce;
pub use scalar::{Dual, Real};

use crate::error::{Error, Result};
use nalgebra::Vector3;
use std::path::Path;

/// Standard gravity in the world frame (m/s²): −z.
pub const GRAVITY: Vector3<f64> = Vector3::new(0.0, 0.0, -9.81);

/// The point whose task coordinates are controlled.
#[derive(Debug, Clone, PartialEq)]
pub struct ToolPoint {
    /// URDF link whose frame origin is the tool point.
    pub link: String,
    /// The body it is fixed to.
    pub body: BodyId,
    /// Its position in that body's frame (m).
    pub offset: Vector3<f64>,
}

/// Everything the algorithms need, built once and never mutated (the
/// Pinocchio `Model`): chain, tool point, task axes, gravity.
#[derive(Debug, Clone, PartialEq)]
pub struct Model {
    /// The validated serial chain: joints, link inertias, frames (DESIGN §1).
    pub chain: Chain,
    /// The tool point p = f(q) of eq. (2): a point fixed to a body.
    pub tool: ToolPoint,
    /// World axes (0 = x, 1 = y, 2 = z) of the tool point that form the task
    /// coordinates; m = n (paper §2).
    pub task_axes: Vec<usize>,
    /// Gravity in the world frame (m/s²).
    pub gravity: Vector3<f64>,
}

impl Model {
    /// Build the model of `chain` with the tool point at the origin of link
    /// `tool_link` (default: the chain's last link), task axes chosen for
    /// m = n (n = 2: x, y; n = 3: x, y, z), and standard gravity.
    pub fn new(chain: Chain, tool_link: Option<&str>) -> Result<Model> {
        let name = tool_link.unwrap_or(chain.last_frame_name()).to_string();
        let frame = chain.frame(&name).ok_or_else(|| {
            let names: Vec<&str> = chain.frames.iter().map(|f| f.name.as_str()).collect();
            Error::new(
                "tool link",
                format!("robot \"{}\" has no link \"{name}\"", chain.name),
                format!("name one of its links: {}", names.join(", ")),
            )
        })?;
        let tool = ToolPoint {
            link: name.clone(),
            body: frame.body,
            offset: frame.pose.translation.vector,
        };
        let task_axes = match chain.dof() {
            2 => vec![0, 1],
            3 => vec![0, 1, 2],
            n => {
                return Err(Error::new(
                    "robot",
                    format!(
                        "the robot has {}, but the task space (tool x, y[, z]) has only 2 or 3 coordinates and the paper's law needs m = n",
                        crate::error::count(n, "joint")
                    ),
                    "use a robot with 2 joints (planar task x, y) or 3 joints (task x, y, z)",
                ));
            }
        };
        if tool.body == 0 {
            return Err(Error::new(
                "tool link",
                format!("link \"{name}\" is fixed to the base, so it cannot move"),
                "choose a link on the moving chain as the tool",
            ));
        }
        Ok(Model {
            chain,
            tool,
            task_axes,
            gravity: GRAVITY,
        })
    }

    /// Load the URDF at `path` and build its model (see [`Model::new`]).
    pub fn from_urdf(path: &Path, tool_link: Option<&str>) -> Result<Model> {
        let chain = urdf::load_chain(path)?;
        Model::new(chain, tool_link).map_err(|e| e.in_file(path))
    }

    /// Build the model of URDF text held in memory (see [`Model::new`]).
    pub fn from_urdf_text(text: &str, tool_link: Option<&str>) -> Result<Model> {
        Model::new(urdf::parse_chain(text)?, tool_link)
    }

    /// Number of joints n.
    pub fn dof(&self) -> usize {
        self.chain.dof()
    }

    /// Task dimension m (= n).
    pub fn task_dim(&self) -> usize {
        self.task_axes.len()
    }
}

/// Per-joint (or per-coordinate) names `prefix1 … prefixN`, as in CSV headers.
pub fn numbered(prefix: &str, n: usize) -> Vec<String> {
    (1..=n).map(|i| format!("{prefix}{i}")).collect()
}

/// The shipped SCARA (robots/scara.urdf), for the crate's unit tests.
#[cfg(test)]
pub(crate) fn shipped_scara() -> Model {
    Model::from_urdf(
        &std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("robots/scara.urdf"),
        None,
    )
    .expect("robots/scara.urdf loads")
}
