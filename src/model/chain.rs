//! The validated serial chain a URDF describes: the data every algorithm reads.
//!
//! Frames (all right-handed, SI units):
//! * **world** = the base link's frame; the base is fixed there.
//! * **body k** (k = 1…n) = the frame of the k-th moving link, i.e. joint k's
//!   frame displaced by q_k. Body 0 is the fixed base. URDF links attached by
//!   fixed joints are merged into the body they hang from: their inertia is
//!   added to it and their frames are kept in [`Chain::frames`].

use nalgebra::{Isometry3, Matrix3, Unit, Vector3};

/// Index of a rigid body of the chain: 0 is the fixed base, k ≥ 1 the body
/// moved by joint k (stored at `Chain::links[k - 1]`).
pub type BodyId = usize;

/// Kind of a one-DoF joint.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointKind {
    /// Rotation by q (rad) about the axis; URDF `revolute` and `continuous`.
    Revolute,
    /// Translation by q (m) along the axis; URDF `prismatic`.
    Prismatic,
}

/// Rigid-body inertia, expressed in the frame of the body it belongs to.
#[derive(Debug, Clone, PartialEq)]
pub struct Inertia {
    /// Mass (kg).
    pub mass: f64,
    /// Centre of mass in the body frame (m).
    pub com: Vector3<f64>,
    /// Rotational inertia about the centre of mass, body-frame axes (kg·m²), symmetric.
    pub inertia: Matrix3<f64>,
}

impl Inertia {
    /// No mass and no inertia (a massless body, e.g. before fixed children are merged).
    pub fn zero() -> Self {
        Inertia {
            mass: 0.0,
            com: Vector3::zeros(),
            inertia: Matrix3::zeros(),
        }
    }

    /// This inertia expressed in a frame in which its own frame has pose `x`
    /// (`x` maps its coordinates into the new frame).
    pub fn transformed(&self, x: &Isometry3<f64>) -> Inertia {
        let r = x.rotation.to_rotation_matrix();
        Inertia {
            mass: self.mass,
            com: x.transform_point(&nalgebra::Point3::from(self.com)).coords,
            inertia: r.matrix() * self.inertia * r.matrix().transpose(),
        }
    }

    /// The combined inertia of two bodies expressed in the same frame
    /// (parallel-axis theorem about the common centre of mass).
    pub fn combined(&self, other: &Inertia) -> Inertia {
        let mass = self.mass + other.mass;
        if mass <= 0.0 {
            return Inertia::zero();
        }
        let com = (self.com * self.mass + other.com * other.mass) / mass;
        let shift = |i: &Inertia| {
            let d = i.com - com;
            i.inertia + (Matrix3::identity() * d.norm_squared() - d * d.transpose()) * i.mass
        };
        Inertia {
            mass,
            com,
            inertia: shift(self) + shift(other),
        }
    }
}

/// One actuated joint and what it moves.
#[derive(Debug, Clone, PartialEq)]
pub struct Joint {
    /// URDF joint name.
    pub name: String,
    /// Revolute or prismatic: whether q is an angle (rad) or a distance (m).
    pub kind: JointKind,
    /// Pose of the joint frame (at q = 0) in the parent body's frame; fixed
    /// joints between the two moving links are folded into it
    /// ([`Joint::origin`]).
    pub(crate) origin: Isometry3<f64>,
    /// `origin`'s rotation as a matrix, converted once by the loader: the
    /// forward kinematics compose it at every call, several times a control
    /// period ([`Joint::origin_rotation`]).
    pub(crate) origin_rotation: Matrix3<f64>,
    /// `Some(i)` for a revolute joint whose origin rotation is exactly the
    /// identity and whose axis is exactly the i-th coordinate axis (the
    /// common URDF case, Pinocchio's `JointModelRX/RY/RZ`): its rotation then
    /// turns two columns of the parent's, and the forward kinematics takes
    /// that path ([`Joint::coordinate_axis`]). Set by the loader.
    pub(crate) coordinate_axis: Option<usize>,
    /// Unit joint axis, in the joint frame (= the body frame).
    pub axis: Unit<Vector3<f64>>,
    /// Lower position limit (rad or m); −∞ for a continuous joint.
    pub lower: f64,
    /// Upper position limit (rad or m); +∞ for a continuous joint.
    pub upper: f64,
    /// Effort limit (N·m or N), if the URDF gives one (> 0).
    pub effort: Option<f64>,
    /// Velocity limit (rad/s or m/s), if the URDF gives one (> 0): reported
    /// when exceeded, never enforced.
    pub velocity: Option<f64>,
    /// Viscous damping (N·m·s/rad or N·s/m), URDF `<dynamics damping>`, 0 when absent.
    pub damping: f64,
    /// Dry (Coulomb) friction (N·m or N), URDF `<dynamics friction>`, 0 when
    /// absent: the plants' per-joint friction, unknown to the controller.
    pub friction: f64,
    /// Armature: rotor inertia reflected through the gear (kg·m² | kg), added
    /// to M's diagonal by the plants. Not in URDF (0 from the loader); a
    /// scenario's `[plant] armature` sets it on the plant's model only.
    pub armature: f64,
}

impl Joint {
    /// Pose of the joint frame (at q = 0) in the parent body's frame; fixed
    /// joints between the two moving links are folded into it.
    pub fn origin(&self) -> &Isometry3<f64> {
        &self.origin
    }

    /// The rotation of [`Joint::origin`] as a matrix (parent ← joint frame).
    pub fn origin_rotation(&self) -> &Matrix3<f64> {
        &self.origin_rotation
    }

    /// The coordinate axis i (0 = x, 1 = y, 2 = z) a revolute joint turns
    /// about, when its origin rotation is exactly the identity and its axis
    /// exactly e_i; `None` otherwise (prismatic joints too).
    pub fn coordinate_axis(&self) -> Option<usize> {
        self.coordinate_axis
    }

    /// [`Joint::coordinate_axis`] from the joint's kind, origin rotation
    /// and axis: what the loader stores.
    pub(crate) fn find_coordinate_axis(
        kind: JointKind,
        origin_rotation: &Matrix3<f64>,
        axis: &Vector3<f64>,
    ) -> Option<usize> {
        if kind != JointKind::Revolute || *origin_rotation != Matrix3::identity() {
            return None;
        }
        (0..3).find(|&i| *axis == Vector3::ith(i, 1.0))
    }

    /// The joint's mechanical stops [lower, upper] (rad | m): the URDF
    /// `<limit>` when both ends are finite; `None` for a `continuous` joint.
    pub fn stop(&self) -> Option<[f64; 2]> {
        (self.lower.is_finite() && self.upper.is_finite()).then_some([self.lower, self.upper])
    }
}

/// A moving body of the chain: its joint, and its inertia with every fixed
/// child merged in.
#[derive(Debug, Clone, PartialEq)]
pub struct Link {
    /// URDF name of the link the joint moves.
    pub name: String,
    /// The joint that moves this body relative to its parent.
    pub joint: Joint,
    /// In this body's frame.
    pub inertia: Inertia,
}

/// Where a URDF link's frame sits: on which body, at which pose in its frame.
#[derive(Debug, Clone, PartialEq)]
pub struct LinkFrame {
    /// URDF link name.
    pub name: String,
    /// The chain body the frame is fixed to (0 the base, k the body of joint k).
    pub body: BodyId,
    /// Pose of the URDF link frame in the body frame.
    pub pose: Isometry3<f64>,
    /// No joint of the URDF has this link as its parent: an end of the tree.
    pub leaf: bool,
}

/// A fixed-base serial chain with n one-DoF joints.
#[derive(Debug, Clone, PartialEq)]
pub struct Chain {
    /// URDF robot name.
    pub name: String,
    /// URDF name of the base link.
    pub base_name: String,
    /// Inertia of the fixed base (irrelevant to the dynamics; kept for the engine).
    pub base_inertia: Inertia,
    /// The moving bodies, from the base outwards; `links[k - 1]` is body k.
    pub links: Vec<Link>,
    /// Every URDF link's frame, so tool points and force points can be named by link.
    pub frames: Vec<LinkFrame>,
}

impl Chain {
    /// Number of joints (degrees of freedom).
    pub fn dof(&self) -> usize {
        self.links.len()
    }

    /// Panics unless a joint-space vector (`what`: q, q̇, q̈, τ) of `len`
    /// entries has one per joint. The algorithms index these by joint: a
    /// shorter slice would panic deep inside with a bare index message, a
    /// longer one would be read short without a word.
    #[track_caller]
    pub fn assert_joint_vector(&self, what: &str, len: usize) {
        assert!(
            len == self.dof(),
            "{what} has {len} {}, but the chain has {} joints: give one entry per joint, in the model's joint order",
            if len == 1 { "entry" } else { "entries" },
            self.dof()
        );
    }

    /// The frame of the URDF link called `name`.
    pub fn frame(&self, name: &str) -> Option<&LinkFrame> {
        self.frames.iter().find(|f| f.name == name)
    }

    /// The inertia of body `b` (base included).
    pub fn inertia(&self, b: BodyId) -> &Inertia {
        if b == 0 {
            &self.base_inertia
        } else {
            &self.links[b - 1].inertia
        }
    }

    /// Each joint's range shrunk by `margin` of it at both ends: its limits,
    /// or ±π where the URDF gives none (a continuous joint). A revolute
    /// joint whose limits span more than a turn gets one turn of them,
    /// [−π, π] where the limits allow (else the turn nearest it): every
    /// angle is in it once, where limits standing for "unlimited" (±1e16,
    /// SDF's default, written by some exporters) would put the samples at
    /// angles whose doubles lie ~1 rad apart, and no IK could converge from
    /// them. The box that workspace samples and the task-axis choice draw
    /// configurations from.
    pub fn joint_box(&self, margin: f64) -> Vec<(f64, f64)> {
        use std::f64::consts::{PI, TAU};
        self.links
            .iter()
            .map(|l| {
                let (lo, hi) = if l.joint.lower.is_finite()
                    && l.joint.upper.is_finite()
                    && l.joint.upper > l.joint.lower
                {
                    (l.joint.lower, l.joint.upper)
                } else {
                    (-PI, PI)
                };
                let (lo, hi) = if l.joint.kind == JointKind::Revolute && hi - lo > TAU {
                    let lo = (-PI).clamp(lo, hi - TAU);
                    (lo, lo + TAU)
                } else {
                    (lo, hi)
                };
                let m = margin * (hi - lo);
                (lo + m, hi - m)
            })
            .collect()
    }

    /// The `points`ⁿ grid over [`Chain::joint_box`]`(margin)`, both ends of
    /// each range included, joint 1 varying fastest: the configurations the
    /// task-axis choice scores and the search for another IK start of a path
    /// tries, in a fixed order.
    pub fn joint_grid(&self, points: usize, margin: f64) -> impl Iterator<Item = Vec<f64>> + '_ {
        let bx = self.joint_box(margin);
        let n = self.dof();
        (0..points.pow(n as u32)).map(move |index| {
            (0..n)
                .map(|k| {
                    let i = (index / points.pow(k as u32)) % points;
                    let (lo, hi) = bx[k];
                    lo + (hi - lo) * i as f64 / (points - 1) as f64
                })
                .collect()
        })
    }

    /// Name of the default tool link: the one end of the URDF tree (a link
    /// no joint leaves) fixed to the last body — the last moving link
    /// itself, or the fixed tool link after it. Two or more such ends (a
    /// camera and a tool, both fixed to the last link) make the default
    /// ambiguous: refused, naming them, rather than chosen by their order
    /// in the file.
    pub fn default_tool_link(&self) -> crate::error::Result<&str> {
        let n = self.dof();
        let ends: Vec<&str> = self
            .frames
            .iter()
            .filter(|f| f.body == n && f.leaf)
            .map(|f| f.name.as_str())
            .collect();
        match ends.as_slice() {
            [one] => Ok(one),
            [] => Ok(&self.links[n - 1].name),
            many => Err(crate::error::Error::new(
                "tool link",
                format!(
                    "the last moving link \"{}\" ends in {} links ({}), so the default tool point (the chain's last link) is ambiguous",
                    self.links[n - 1].name,
                    many.len(),
                    many.join(", ")
                ),
                format!(
                    "name the link that is the tool: [plant] tool = \"{}\" in the scenario, or --tool {} (run, model, compare, finite-time)",
                    many[many.len() - 1],
                    many[many.len() - 1]
                ),
            )),
        }
    }
}

/// Scale factors that turn the plant's description into the controller's
/// (model mismatch, DESIGN §6: "scenario-given parameter scales").
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParameterScales {
    /// Every link mass × this.
    #[serde(default = "one")]
    pub mass: f64,
    /// Every rotational inertia (about the COM) × this.
    #[serde(default = "one")]
    pub inertia: f64,
    /// Every COM offset (in its body frame) × this.
    #[serde(default = "one")]
    pub com: f64,
    /// Every joint-origin translation and frame offset × this (link lengths).
    #[serde(default = "one")]
    pub length: f64,
}

fn one() -> f64 {
    1.0
}

/// Largest factor (and inverse of the least) a [`ParameterScales`] field may take.
pub const MAX_SCALE: f64 = 1e6;

impl Default for ParameterScales {
    fn default() -> Self {
        ParameterScales {
            mass: 1.0,
            inertia: 1.0,
            com: 1.0,
            length: 1.0,
        }
    }
}

impl ParameterScales {
    /// True when every factor is 1: the model is the URDF's.
    pub fn is_identity(&self) -> bool {
        *self == ParameterScales::default()
    }

    /// Each factor must be a positive number within [`MAX_SCALE`]⁻¹ … [`MAX_SCALE`]:
    /// beyond that the scaled model's mass matrix under- or overflows (a scale
    /// of 5e-324 makes M = 0, one of 1e308 makes it infinite) and is no
    /// model of the robot at all.
    pub fn validate(&self, section: &str) -> crate::error::Result<()> {
        for (name, v) in [
            ("mass", self.mass),
            ("inertia", self.inertia),
            ("com", self.com),
            ("length", self.length),
        ] {
            if !(v.is_finite() && (1.0 / MAX_SCALE..=MAX_SCALE).contains(&v)) {
                return Err(crate::error::Error::new(
                    format!("{section}.{name}"),
                    format!(
                        "scale factor {} is not a number in [1e-6, 1e6]",
                        crate::report::number(v)
                    ),
                    "use a factor between 1e-6 and 1e6 (1 = as in the URDF; 1.3 = 30 % more)",
                ));
            }
        }
        Ok(())
    }
}

impl Chain {
    /// This chain with its parameters scaled (the controller's belief).
    pub fn scaled(&self, s: &ParameterScales) -> Chain {
        let mut c = self.clone();
        let scale_inertia = |i: &mut Inertia| {
            i.mass *= s.mass;
            i.com *= s.com;
            i.inertia *= s.inertia;
        };
        scale_inertia(&mut c.base_inertia);
        for l in &mut c.links {
            scale_inertia(&mut l.inertia);
            l.joint.origin.translation.vector *= s.length;
        }
        for f in &mut c.frames {
            f.pose.translation.vector *= s.length;
        }
        c
    }
}
