//! The robot model: URDF → validated serial [`Chain`] → [`Model`] (chain + tool
//! point + task axes + gravity), and the algorithms over it (kinematics,
//! RNEA, CRBA and their exact derivatives), all generic over the scalar.
//!
//! Notation (SI units throughout): q (rad | m) joint positions, `qd` = q̇,
//! `qdd` = q̈; p = f(q) ∈ ℝᵐ the task coordinates of the tool point (m);
//! J = ∂f/∂q (m × n); τ joint torques/forces (N·m | N). Vectors are in the
//! world frame unless a name or comment says otherwise.
//!
//! Every algorithm takes its joint-space vectors (q, q̇, q̈, τ) with one entry
//! per joint and panics, naming the vector and both lengths, when one has
//! another length ([`Chain::assert_joint_vector`]): a caller's bug, not input
//! to recover from (the CLI validates every file it reads before a model
//! algorithm sees it).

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
    /// coordinates; m = n (paper §2): x, y, z for 3 joints, the plane the
    /// tool moves in for 2 (see [`Model::new`]).
    pub task_axes: Vec<usize>,
    /// Gravity in the world frame (m/s²).
    pub gravity: Vector3<f64>,
}

impl Model {
    /// Build the model of `chain` with the tool point at the origin of link
    /// `tool_link` (default: the chain's last link), task axes chosen for
    /// m = n, and standard gravity. n = 3: x, y, z. n = 2: the two world
    /// axes of the plane the tool moves in — x, y for a SCARA (joint axes
    /// vertical, DESIGN §1), x, z for an arm whose joints turn about y (see
    /// `task_axes`). Whether the joints can move the tool in m independent
    /// directions at all is [`Model::check_task_rank`].
    pub fn new(chain: Chain, tool_link: Option<&str>) -> Result<Model> {
        let name = match tool_link {
            Some(t) => t.to_string(),
            None => chain.default_tool_link()?.to_string(),
        };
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
        if !(2..=3).contains(&chain.dof()) {
            return Err(Error::new(
                "robot",
                format!(
                    "the robot has {}, but the task space (tool x, y[, z]) has only 2 or 3 coordinates and the paper's law needs m = n",
                    crate::error::count(chain.dof(), "joint")
                ),
                "use a robot with 2 joints (planar task) or 3 joints (task x, y, z); for an arm with more (e.g. a 4-axis SCARA's tool roll), make the joints the task does not need type=\"fixed\" in a copy of its URDF",
            ));
        }
        if tool.body == 0 {
            return Err(Error::new(
                "tool link",
                format!("link \"{name}\" is fixed to the base, so it cannot move"),
                "choose a link on the moving chain as the tool",
            ));
        }
        let task_axes = task_axes(&chain, &tool);
        Ok(Model {
            chain,
            tool,
            task_axes,
            gravity: GRAVITY,
        })
    }

    /// The model of `chain` for joint-space use only (the open-loop and
    /// free-motion comparisons of the plants): any number of joints, no task
    /// (m = 0), the tool point at the last moving link's origin. The
    /// task-space law needs [`Model::new`].
    pub fn joint_space(chain: Chain) -> Model {
        let n = chain.dof();
        let tool = ToolPoint {
            link: chain.links[n - 1].name.clone(),
            body: n,
            offset: Vector3::zeros(),
        };
        Model {
            chain,
            tool,
            task_axes: Vec::new(),
            gravity: GRAVITY,
        }
    }

    /// The task coordinates' world axes by name, e.g. `["x", "z"]`.
    pub fn task_axis_names(&self) -> Vec<&'static str> {
        self.task_axes.iter().map(|&a| ["x", "y", "z"][a]).collect()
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

/// Grid points per joint over which the task axes are chosen (7ⁿ configurations).
const AXIS_GRID: usize = 7;
/// Fraction of each joint's range left out at both ends of that grid.
const AXIS_GRID_MARGIN: f64 = 0.05;
/// The rank test's floor on |det J| / Π ‖column‖ (the volume spanned by the
/// tool's unit velocity directions): below it everywhere, J is singular at
/// every q, to rounding.
const RANK_FLOOR: f64 = 1e-9;

/// The candidate task axes of a chain of n joints (n = 3: (x, y, z); n = 2:
/// (x, y), (x, z), (y, z)), each candidate's score at every configuration of
/// a grid over the joint box, and for each joint the largest length of its
/// Jacobian column seen on the grid. A candidate's score is |det| of its
/// rows of the tool's 3 × n point Jacobian over the product of the full
/// columns' lengths: the sine of the angle the tool's velocity directions
/// span in that plane, scaled by how much of them lies in it (1: the plane
/// of motion itself, 0: seen edge on).
struct AxisScores {
    candidates: Vec<Vec<usize>>,
    scores: Vec<Vec<f64>>,
    moves: Vec<f64>,
}

impl AxisScores {
    fn of(chain: &Chain, tool: &ToolPoint) -> AxisScores {
        let n = chain.dof();
        let candidates: Vec<Vec<usize>> = if n == 3 {
            vec![vec![0, 1, 2]]
        } else {
            vec![vec![0, 1], vec![0, 2], vec![1, 2]]
        };
        let mut scores: Vec<Vec<f64>> = vec![Vec::new(); candidates.len()];
        let mut moves = vec![0.0f64; n];
        for q in chain.joint_grid(AXIS_GRID, AXIS_GRID_MARGIN) {
            let poses = kinematics::body_poses(chain, &q);
            let point = poses.point(tool.body, &tool.offset);
            let jac = kinematics::point_jacobian(chain, &poses, tool.body, &point);
            let lengths: Vec<f64> = (0..n).map(|k| jac.column(k).norm()).collect();
            for (m, l) in moves.iter_mut().zip(&lengths) {
                *m = m.max(*l);
            }
            let volume: f64 = lengths.iter().product();
            // A column of rounding size (a tool point on a joint's axis: its
            // z × (p − o) is 1e-17, not 0) is no direction: the ratio of two
            // rounding errors below would score it as one.
            let longest = lengths.iter().fold(0.0f64, |a, &b| a.max(b));
            let degenerate = lengths.iter().any(|&l| l <= RANK_FLOOR * longest);
            for (c, rows) in candidates.iter().enumerate() {
                let minor = nalgebra::DMatrix::from_fn(n, n, |r, k| jac[(rows[r], k)]);
                let score = if volume > 0.0 && !degenerate {
                    minor.determinant().abs() / volume
                } else {
                    0.0
                };
                scores[c].push(score);
            }
        }
        AxisScores {
            candidates,
            scores,
            moves,
        }
    }
}

/// Whether one candidate's scores over the grid ([`AxisScores`]) exceed
/// [`RANK_FLOOR`] anywhere: the joints move the tool in m independent
/// directions of those axes somewhere inside their limits.
fn full_rank_somewhere(scores: &[f64]) -> bool {
    scores.iter().any(|&x| x > RANK_FLOOR)
}

/// The task axes of the tool point (m = n): the candidate of [`AxisScores`]
/// with the largest median score over the grid, the first listed on a tie,
/// so a SCARA (z rows exactly 0) keeps x, y.
fn task_axes(chain: &Chain, tool: &ToolPoint) -> Vec<usize> {
    let AxisScores {
        candidates,
        mut scores,
        ..
    } = AxisScores::of(chain, tool);
    let mut best = (0, f64::NEG_INFINITY);
    for (c, s) in scores.iter_mut().enumerate() {
        s.sort_by(f64::total_cmp);
        let median = s[s.len() / 2];
        if median > best.1 {
            best = (c, median);
        }
    }
    candidates[best.0].clone()
}

impl Model {
    /// Whether the joints can move the tool point in the task coordinates
    /// `axes` (world axes, as [`Model::task_axes`]) in m independent
    /// directions somewhere inside their limits: the test of
    /// [`Model::check_task_rank`] for one given choice of axes (a controller
    /// model must track in the plant's).
    pub fn moves_tool_in(&self, axes: &[usize]) -> bool {
        let AxisScores {
            candidates, scores, ..
        } = AxisScores::of(&self.chain, &self.tool);
        candidates
            .iter()
            .zip(&scores)
            .any(|(c, s)| c.as_slice() == axes && full_rank_somewhere(s))
    }

    /// Whether the joints can move the tool point in m independent
    /// directions somewhere inside their limits: some candidate task plane
    /// (or, for 3 joints, the whole space) spanned with |det| / Π ‖column‖
    /// above 10⁻⁹ at some point of the 7ⁿ grid the task axes are chosen on
    /// (`AxisScores`, `RANK_FLOOR`). If not, J is
    /// singular at every q and no task-space law can track a path: an error
    /// naming the joints that never move the tool, with the fix. The
    /// dynamics do not need it (open-loop comparisons run such a robot);
    /// the closed loop and the default path check it first.
    pub fn check_task_rank(&self) -> Result<()> {
        let AxisScores { scores, moves, .. } = AxisScores::of(&self.chain, &self.tool);
        if scores.iter().any(|s| full_rank_somewhere(s)) {
            return Ok(());
        }
        let n = self.dof();
        if self.tool.body < n {
            // Joints after the tool's body cannot move it, whatever its position.
            let after: Vec<String> = self.chain.links[self.tool.body..]
                .iter()
                .map(|l| format!("\"{}\"", l.joint.name))
                .collect();
            return Err(Error::new(
                "tool link",
                format!(
                    "robot \"{}\": the tool point (origin of link \"{}\") is on a body before joint {} in the chain, so {} cannot move it",
                    self.chain.name,
                    self.tool.link,
                    after.join(", "),
                    if after.len() == 1 {
                        "that joint"
                    } else {
                        "those joints"
                    }
                ),
                "name a link carried by the last moving joint (its flange or a fixed tool link after it) as [plant] tool",
            ));
        }
        let scale = moves.iter().fold(0.0f64, |a, &b| a.max(b)).max(1e-3);
        let still: Vec<String> = self
            .chain
            .links
            .iter()
            .zip(&moves)
            .filter(|(_, m)| **m <= RANK_FLOOR * scale)
            .map(|(l, _)| format!("\"{}\"", l.joint.name))
            .collect();
        let (why, fix) = if still.is_empty() {
            (
                format!(
                    "the joints move it in fewer than {n} independent directions at every configuration (e.g. all joint axes parallel: a planar arm)"
                ),
                if n == 3 {
                    "give the robot a joint that moves the tool out of that plane, or, for a planar task, make one joint type=\"fixed\" in a copy of the URDF (a 2-joint arm's task is the plane its tool moves in)".to_string()
                } else {
                    "give the robot joints that move the tool in two independent directions".to_string()
                },
            )
        } else {
            (
                format!(
                    "joint {} never moves it (the point lies on that joint's axis)",
                    still.join(", ")
                ),
                "put the tool point where every joint moves it: a fixed joint to a tool link at the tool's position, off the last joint's axis (as robots/scara.urdf does), or another link named by [plant] tool".to_string(),
            )
        };
        Err(Error::new(
            "tool link",
            format!(
                "robot \"{}\": its {} cannot move the tool point (origin of link \"{}\") in {n} independent directions anywhere inside the joint limits: {why}",
                self.chain.name,
                crate::error::count(n, "joint"),
                self.tool.link
            ),
            fix,
        ))
    }
}
