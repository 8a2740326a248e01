//! Collision geometry (parry3d-f64, the geometry library under Rapier):
//! the links' URDF `<collision>` shapes and a scenario's `[[obstacles]]`,
//! used for **detection only** — no contact forces, so the plant's dynamics
//! and the disturbance model stay contact-free, and "contact-free" becomes a
//! checked fact: at set-up the desired path is refused if its poses collide
//! ([`Scene::check_path`]), and during the run the loop records the minimum
//! clearance of every pair and each contact ([`ClearanceMonitor`]).
//!
//! The link shapes ride on the chain's bodies at the plant's true q, placed
//! by the model's forward kinematics (the engine's link bodies sit there to
//! 1e-12, `plant::engine` tests), not as Rapier colliders: the same check then
//! serves both plants, and no collider can add contact forces to the engine.
//!
//! Pairs watched: every link shape against every obstacle, and link shapes
//! of non-adjacent bodies (bodies k and j with |k − j| ≥ 2; the base is body
//! 0): adjacent links touch at their joint by design. Shapes of URDF links
//! fixed to the same body are one body. A pair is in contact when parry's
//! distance is 0 (touching or overlapping).
//!
//! Skipping far pairs: when a run keeps no rows (sweeps, comparisons, the
//! benches), nothing needs each instant's clearance, only each pair's
//! minimum and its contacts. A pair's distance is Lipschitz in q,
//! |d(q) − d(q′)| ≤ Σ_j L_j |q_j − q′_j|, with L_j the sum over its two
//! shapes of how fast a point of the shape can move per unit q̇_j in any
//! configuration (`Scene::lipschitz`: for a revolute joint, the shape's
//! bounding sphere's reach from the joint's origin, the joint offsets out to
//! its body summed and prismatic travel included; 1 for a prismatic joint;
//! 0 for the joints up to the nearer body of two links, which carry both).
//! So from any exact distance d(q_e), d(q) ≥ d(q_e) − Σ L_j |q_j − q_e,j|
//! (less a 1 µm margin for parry's tolerance): a lower bound, and the best
//! one over every exact distance computed so far is kept
//! ([`ClearanceMonitor::observe_limits`]):
//! * an instant whose bound is ≤ 0, or a pair in contact, is computed at
//!   once, so every contact starts and ends at the instants it would with
//!   every distance computed;
//! * an instant whose bound is at or above the pair's minimum so far can set
//!   no new minimum and is dropped;
//! * any other instant might be the minimum: its q is kept, not computed.
//!   Every 16th such instant in a row is computed, and each exact distance
//!   raises the bounds of the kept ones (at most 32) and drops those it
//!   lifts above the minimum. On a steady approach the minimum falls, so the
//!   kept instants behind are dropped without being computed. Near the
//!   minimum, where the bound cannot separate them, they stay: when 32 are
//!   kept, one moves to the pair's spill (at most 1024, not rescanned), and
//!   only when that is full too is an instant computed at once. Both are
//!   computed at the end of the run ([`ClearanceMonitor::finish`]), lowest
//!   bound first, until no bound lies below the minimum: out of the loop,
//!   where a query runs parry's code warm instead of cold between two
//!   Rapier steps.
//!
//! The minimum, its time (the first instant at it) and every contact are
//! then exactly those with the exact distance at every instant
//! ([`ClearanceMonitor::observe`]; `tests/geometry.rs` checks both, on runs
//! and on random walks with contacts).

use crate::error::{Error, Result};
use crate::model::kinematics::{BodyPoses, body_poses, body_poses_into};
use crate::model::{BodyId, Model};
use nalgebra::{Isometry3, Rotation3, Translation3, UnitQuaternion, Vector3};
use parry3d_f64::math::{Pose, Rotation, Vector};
use parry3d_f64::query;
use parry3d_f64::shape::SharedShape;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// A collision shape, in its own frame (URDF conventions: a box centred on
/// the origin, a cylinder along z centred on the origin).
#[derive(Debug, Clone, PartialEq)]
pub enum Geometry {
    /// Full edge lengths (m).
    Box {
        /// Edge lengths along x, y, z (m).
        size: [f64; 3],
    },
    /// Radius and length along z (m).
    Cylinder {
        /// Radius (m).
        radius: f64,
        /// Length along z (m).
        length: f64,
    },
    /// A sphere centred on the origin.
    Sphere {
        /// Radius (m).
        radius: f64,
    },
    /// The convex hull of a mesh's vertices (m, after the URDF scale).
    ConvexHull {
        /// Vertices in the shape's frame (m).
        points: Vec<[f64; 3]>,
    },
}

impl Geometry {
    /// The parry shape, and the rotation from the URDF frame to parry's
    /// (parry's cylinder runs along y).
    fn shape(&self) -> Option<(SharedShape, UnitQuaternion<f64>)> {
        let id = UnitQuaternion::identity();
        Some(match self {
            Geometry::Box { size } => (
                SharedShape::cuboid(size[0] / 2.0, size[1] / 2.0, size[2] / 2.0),
                id,
            ),
            Geometry::Sphere { radius } => (SharedShape::ball(*radius), id),
            Geometry::Cylinder { radius, length } => (
                SharedShape::cylinder(length / 2.0, *radius),
                // Parry's y axis onto the URDF's z axis.
                UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2),
            ),
            Geometry::ConvexHull { points } => {
                let pts: Vec<Vector> = points.iter().map(|p| Vector::new(p[0], p[1], p[2])).collect();
                (SharedShape::convex_hull(&pts)?, id)
            }
        })
    }
}

/// One URDF `<collision>` element, placed on its chain body.
#[derive(Debug, Clone, PartialEq)]
pub struct LinkCollision {
    /// URDF link name.
    pub link: String,
    /// The chain body the shape moves with (0 the base, k the body of joint k).
    pub body: BodyId,
    /// Pose of the shape's frame in the body frame.
    pub pose: Isometry3<f64>,
    /// The shape, in the frame `pose` places.
    pub geometry: Geometry,
}

/// The values an obstacle's `shape` takes.
pub const SHAPES: [&str; 3] = ["box", "sphere", "cylinder"];

/// The error for an obstacle's `shape = "other"` at `field`, `at` the
/// place it stands (", at line …" or ""), with the nearest valid shape.
pub(crate) fn unknown_shape(other: &str, field: &str, at: &str) -> Error {
    match crate::error::suggestion(other, &SHAPES) {
        Some(m) => Error::new(
            field,
            format!("unknown shape \"{other}\"{at}, did you mean \"{m}\"?"),
            format!("write shape = \"{m}\" (the shapes are \"box\", \"sphere\" and \"cylinder\")"),
        ),
        None => Error::new(
            field,
            format!("unknown shape \"{other}\"{at}"),
            "use shape = \"box\", \"sphere\" or \"cylinder\"",
        ),
    }
}

/// `[[obstacles]]`: a fixed shape in the world.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObstacleSpec {
    /// "box" (`size`), "sphere" (`radius`) or "cylinder" (`radius`, `length`, along its z).
    pub shape: String,
    /// Box edge lengths (m).
    #[serde(default)]
    pub size: Option<[f64; 3]>,
    /// Sphere or cylinder radius (m).
    #[serde(default)]
    pub radius: Option<f64>,
    /// Cylinder length (m).
    #[serde(default)]
    pub length: Option<f64>,
    /// Centre, world frame (m).
    pub position: [f64; 3],
    /// Orientation, URDF roll-pitch-yaw (rad); default none.
    #[serde(default)]
    pub rpy: Option<[f64; 3]>,
}

impl ObstacleSpec {
    /// The checked geometry of obstacle `i` (0-based; reported 1-based).
    pub fn geometry(&self, i: usize) -> Result<Geometry> {
        // 0-based, as disturbances[i] and the sweep's paths count.
        let field = |f: &str| format!("obstacles[{i}].{f}");
        let positive = |name: &str, v: Option<f64>| -> Result<f64> {
            match v {
                Some(v) if v.is_finite() && v > 0.0 => Ok(v),
                Some(v) => Err(Error::new(
                    field(name),
                    format!("{} is not a positive length", crate::report::number(v)),
                    "give a length > 0 in m",
                )),
                None => Err(Error::new(
                    field(name),
                    format!("a {} needs {name}", self.shape),
                    format!("add {name} = … (m)"),
                )),
            }
        };
        let extra = |names: &[(&str, bool)]| -> Result<()> {
            for (n, given) in names {
                if *given {
                    return Err(Error::new(
                        field(n),
                        format!("a {} has no {n}", self.shape),
                        "remove it (box: size; sphere: radius; cylinder: radius, length)",
                    ));
                }
            }
            Ok(())
        };
        if !self
            .position
            .iter()
            .chain(self.rpy.iter().flatten())
            .all(|v| v.is_finite())
        {
            return Err(Error::new(
                field("position"),
                "position or rpy is not finite",
                "write finite numbers",
            ));
        }
        match self.shape.as_str() {
            "box" => {
                extra(&[
                    ("radius", self.radius.is_some()),
                    ("length", self.length.is_some()),
                ])?;
                let size = self.size.ok_or_else(|| {
                    Error::new(field("size"), "a box needs size", "add size = [x, y, z] (m)")
                })?;
                for s in size {
                    positive("size", Some(s))?;
                }
                Ok(Geometry::Box { size })
            }
            "sphere" => {
                extra(&[("size", self.size.is_some()), ("length", self.length.is_some())])?;
                Ok(Geometry::Sphere {
                    radius: positive("radius", self.radius)?,
                })
            }
            "cylinder" => {
                extra(&[("size", self.size.is_some())])?;
                Ok(Geometry::Cylinder {
                    radius: positive("radius", self.radius)?,
                    length: positive("length", self.length)?,
                })
            }
            other => Err(unknown_shape(other, &field("shape"), "")),
        }
    }

    fn pose(&self) -> Isometry3<f64> {
        let [r, p, y] = self.rpy.unwrap_or([0.0; 3]);
        Isometry3::from_parts(
            Translation3::new(self.position[0], self.position[1], self.position[2]),
            UnitQuaternion::from_euler_angles(r, p, y),
        )
    }
}

/// What a shape belongs to.
#[derive(Debug, Clone, PartialEq)]
enum Owner {
    Link { name: String, body: BodyId },
    Obstacle { name: String },
}

impl Owner {
    fn name(&self) -> &str {
        match self {
            Owner::Link { name, .. } | Owner::Obstacle { name } => name,
        }
    }
}

#[derive(Clone)]
struct Placed {
    owner: Owner,
    shape: SharedShape,
    /// Body frame (links) or world frame (obstacles) to the shape's parry frame.
    pose: Isometry3<f64>,
}

/// The link and obstacle shapes of a run and the pairs that are watched.
#[derive(Clone)]
pub struct Scene {
    shapes: Vec<Placed>,
    /// Indices into `shapes`, with the pair's name "a vs b".
    pairs: Vec<(usize, usize, String)>,
    /// Per pair, per joint: L_j of the module docs (m/rad | m/m; +∞ where a
    /// prismatic joint without limits lies between).
    lipschitz: Vec<Vec<f64>>,
}

/// The closest watched pair at one configuration.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Clearance {
    /// Distance (m); 0 = in contact.
    pub distance: f64,
    /// "link2 vs obstacle 1".
    pub pair: String,
}

impl Scene {
    /// The scene of `model`'s collision shapes and `obstacles`. A shape parry
    /// cannot build (a degenerate mesh hull) is an error naming the link.
    pub fn new(model: &Model, links: &[LinkCollision], obstacles: &[ObstacleSpec]) -> Result<Scene> {
        // Obstacles beside a robot whose moving links have no shape would be
        // watched by nothing: refused, not silently unchecked.
        if !obstacles.is_empty() && !links.iter().any(|c| c.body >= 1) {
            return Err(Error::new(
                "obstacles",
                format!(
                    "robot \"{}\" has no <collision> shape on a moving link, so nothing of it can touch the {}: clearance and contacts would go unchecked",
                    model.chain.name,
                    crate::error::count(obstacles.len(), "obstacle")
                ),
                "add <collision> elements (box, cylinder, sphere or mesh) to the moving links of its URDF, or remove [[obstacles]]",
            ));
        }
        let mut shapes = Vec::new();
        for c in links {
            let (shape, r) = c.geometry.shape().ok_or_else(|| {
                Error::new(
                    format!("link \"{}\" <collision>", c.link),
                    "parry builds no convex hull from the mesh's vertices (after its scale): they coincide or lie on one line",
                    "use a mesh that spans an area or a volume, or a box/cylinder/sphere",
                )
            })?;
            shapes.push(Placed {
                owner: Owner::Link {
                    name: c.link.clone(),
                    body: c.body,
                },
                shape,
                pose: c.pose * r,
            });
        }
        for (i, o) in obstacles.iter().enumerate() {
            let (shape, r) = o.geometry(i)?.shape().expect("primitive shapes always build");
            shapes.push(Placed {
                owner: Owner::Obstacle {
                    name: format!("obstacle {}", i + 1),
                },
                shape,
                pose: o.pose() * r,
            });
        }
        let mut pairs = Vec::new();
        for a in 0..shapes.len() {
            for b in a + 1..shapes.len() {
                // Pairs that can change: non-adjacent links, and a moving
                // link against an obstacle. Neither the base (body 0, with
                // the links fixed to it) nor an obstacle moves, so their
                // distance is the same all run: a table the robot stands on,
                // touching its base, is neither a collision of the path nor
                // the run's closest approach.
                let watched = match (&shapes[a].owner, &shapes[b].owner) {
                    (Owner::Link { body: ba, .. }, Owner::Link { body: bb, .. }) => ba.abs_diff(*bb) >= 2,
                    (Owner::Obstacle { .. }, Owner::Obstacle { .. }) => false,
                    (Owner::Link { body, .. }, Owner::Obstacle { .. })
                    | (Owner::Obstacle { .. }, Owner::Link { body, .. }) => *body >= 1,
                };
                if watched {
                    let name = format!("{} vs {}", shapes[a].owner.name(), shapes[b].owner.name());
                    pairs.push((a, b, name));
                }
            }
        }
        let lipschitz = pairs
            .iter()
            .map(|&(a, b, _)| {
                let (ra, rb) = (joint_reach(model, &shapes[a]), joint_reach(model, &shapes[b]));
                // Joints up to the nearer body of two links carry both
                // rigidly: the pair's relative pose, so its distance, does
                // not depend on them (L_j = 0).
                let common = match (&shapes[a].owner, &shapes[b].owner) {
                    (Owner::Link { body: ba, .. }, Owner::Link { body: bb, .. }) => (*ba).min(*bb),
                    _ => 0,
                };
                ra.iter()
                    .zip(&rb)
                    .enumerate()
                    .map(|(i, (x, y))| if i < common { 0.0 } else { x + y })
                    .collect()
            })
            .collect();
        Ok(Scene {
            shapes,
            pairs,
            lipschitz,
        })
    }

    /// Per watched pair, per joint j: L_j, a bound on |∂d/∂q_j| over every
    /// configuration (module docs, "Skipping far pairs").
    pub fn lipschitz(&self) -> &[Vec<f64>] {
        &self.lipschitz
    }

    /// Number of watched pairs (0: nothing to check).
    pub fn pair_count(&self) -> usize {
        self.pairs.len()
    }

    /// The distance of every watched pair at joint values `q` (m), in pair order.
    pub fn distances(&self, model: &Model, q: &[f64]) -> Vec<f64> {
        let mut scratch = DistanceScratch::new(model);
        self.distances_into(model, q, &mut scratch);
        scratch.distances
    }

    /// [`Scene::distances`] into `scratch.distances`, reusing its buffers: no
    /// allocation once they are sized (from the second call on).
    fn distances_into(&self, model: &Model, q: &[f64], scratch: &mut DistanceScratch) {
        self.distances_of_into(model, q, scratch, None);
    }

    /// [`Scene::distances_into`] for the pairs `needed` marks (all when
    /// None); the others are left NaN, not computed.
    fn distances_of_into(
        &self,
        model: &Model,
        q: &[f64],
        scratch: &mut DistanceScratch,
        needed: Option<&[bool]>,
    ) {
        let DistanceScratch {
            poses,
            world,
            distances,
        } = scratch;
        body_poses_into(&model.chain, q, poses);
        world.clear();
        world.extend(self.shapes.iter().map(|s| {
            let x = match s.owner {
                Owner::Link { body, .. } => {
                    // body_poses' rotations are orthonormal to round-off: the
                    // direct conversion, not the iterative re-orthonormalising
                    // `from_matrix` (9 % of a closed-loop step when it was used).
                    let rot = Rotation3::from_matrix_unchecked(poses.rot[body]);
                    let r = UnitQuaternion::from_rotation_matrix(&rot);
                    Isometry3::from_parts(Translation3::from(poses.pos[body]), r) * s.pose
                }
                Owner::Obstacle { .. } => s.pose,
            };
            to_pose(&x)
        }));
        distances.clear();
        distances.extend(self.pairs.iter().enumerate().map(|(k, (a, b, _))| {
            if needed.is_some_and(|n| !n[k]) {
                return f64::NAN;
            }
            query::distance(
                &world[*a],
                &*self.shapes[*a].shape,
                &world[*b],
                &*self.shapes[*b].shape,
            )
            .map(|d| d.distance)
            .unwrap_or(f64::NAN)
        }));
    }

    /// The closest pair at `q`, if any pair is watched.
    pub fn clearance(&self, model: &Model, q: &[f64]) -> Option<Clearance> {
        let d = self.distances(model, q);
        let (k, &distance) = d.iter().enumerate().min_by(|a, b| a.1.total_cmp(b.1))?;
        Some(Clearance {
            distance,
            pair: self.pairs[k].2.clone(),
        })
    }

    /// The closest pair at `q` when it touches or overlaps (distance ≤ 0),
    /// and whether both its shapes are the robot's own links' (a
    /// self-collision: the URDF's `<collision>` geometry, not an obstacle).
    pub fn collision(&self, model: &Model, q: &[f64]) -> Option<(Clearance, bool)> {
        let d = self.distances(model, q);
        let (k, &distance) = d.iter().enumerate().min_by(|a, b| a.1.total_cmp(b.1))?;
        let (a, b, name) = &self.pairs[k];
        let own = |i: usize| matches!(self.shapes[i].owner, Owner::Link { .. });
        (distance <= 0.0).then(|| {
            (
                Clearance {
                    distance,
                    pair: name.clone(),
                },
                own(*a) && own(*b),
            )
        })
    }

    /// Refuse a desired path whose poses collide: `path[i]` are the joint
    /// values at `times[i]`; the error names the first time and pair. Two of
    /// the robot's own links are the URDF's `<collision>` shapes meeting
    /// (field [`SELF_COLLISION`], for the caller to name the URDF); a link
    /// and an obstacle are the scenario's `obstacles`.
    pub fn check_path(&self, model: &Model, times: &[f64], path: &[nalgebra::DVector<f64>]) -> Result<()> {
        for (t, q) in times.iter().zip(path) {
            if let Some((c, own)) = self.collision(model, q.as_slice()) {
                let at = format!("the desired path collides at t = {t:.3} s: {}", c.pair);
                return Err(if own {
                    self_collision(
                        format!("{at}: two of the arm's own links meet at its pose along the path (by IK)"),
                        "move the path (trajectory) where these links clear each other",
                    )
                } else {
                    Error::new(
                        "obstacles",
                        format!("{at} (the arm's pose along the path, by IK)"),
                        "move the obstacle or the path so the arm clears it",
                    )
                });
            }
        }
        Ok(())
    }

    fn pair_name(&self, k: usize) -> &str {
        &self.pairs[k].2
    }
}

/// The field of a self-collision error ([`Scene::check_path`],
/// [`self_collision`]): the URDF's collision geometry, which the caller
/// names by its file.
pub const SELF_COLLISION: &str = "<collision> shapes";

/// A self-collision refused: `problem`, and `fix` for a path that merely
/// passes through it, or else the URDF's shapes to correct (links that
/// overlap at every pose: a shape that encloses a link two joints away).
pub fn self_collision(problem: String, fix: &str) -> Error {
    Error::new(
        SELF_COLLISION,
        problem,
        format!(
            "{fix}; if they overlap at every pose, their <collision> shapes in the URDF overlap by construction: shrink or move them"
        ),
    )
}

/// The buffers of [`Scene::distances_into`]: the bodies' poses, the shapes'
/// world poses and the pair distances.
struct DistanceScratch {
    poses: BodyPoses<f64>,
    world: Vec<Pose>,
    distances: Vec<f64>,
}

impl DistanceScratch {
    fn new(model: &Model) -> DistanceScratch {
        DistanceScratch {
            poses: body_poses(&model.chain, &vec![0.0; model.dof()]),
            world: Vec::new(),
            distances: Vec::new(),
        }
    }
}

/// Per joint j: the most a point of `shape` moves per unit q̇_j in any
/// configuration (m/rad | m/m): 0 for joints downstream of its body and for
/// obstacles; 1 for a prismatic joint; for a revolute joint the distance
/// from the joint's origin o_j to the shape's farthest point, bounded by the
/// joint offsets |t_i| (and the prismatic travels max |q_i|) from body j out
/// to the shape's body, plus the reach of its bounding sphere from that
/// body's origin.
fn joint_reach(model: &Model, shape: &Placed) -> Vec<f64> {
    let n = model.dof();
    let Owner::Link { body, .. } = shape.owner else {
        return vec![0.0; n];
    };
    let sphere = shape.shape.compute_local_bounding_sphere();
    let c = sphere.center();
    let centre = shape.pose * nalgebra::Point3::new(c.x, c.y, c.z);
    let reach = centre.coords.norm() + sphere.radius();
    let links = &model.chain.links;
    (1..=n)
        .map(|j| {
            if j > body {
                return 0.0;
            }
            if links[j - 1].joint.kind == crate::model::JointKind::Prismatic {
                return 1.0;
            }
            // Body j's origin is joint j's; bodies j + 1 … body follow.
            let offsets: f64 = links[j..body]
                .iter()
                .map(|l| {
                    let travel = match l.joint.kind {
                        crate::model::JointKind::Prismatic => l.joint.lower.abs().max(l.joint.upper.abs()),
                        crate::model::JointKind::Revolute => 0.0,
                    };
                    l.joint.origin.translation.vector.norm() + travel
                })
                .sum();
            offsets + reach
        })
        .collect()
}

fn to_pose(x: &Isometry3<f64>) -> Pose {
    let q = x.rotation;
    let t = x.translation.vector;
    Pose::from_parts(
        Vector::new(t.x, t.y, t.z),
        Rotation::from_xyzw(q.i, q.j, q.k, q.w),
    )
}

/// One contact of a watched pair: from its first control instant at distance
/// 0 for `duration` (control instants in contact × the period).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Contact {
    /// The pair, e.g. "link2 vs obstacle 1".
    pub pair: String,
    /// Start of the contact (s).
    pub t: f64,
    /// How long it lasted (s): control instants in contact × the period.
    pub duration: f64,
}

/// The minimum clearance over a run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MinClearance {
    /// m.
    pub distance: f64,
    /// The pair, e.g. "link2 vs obstacle 1".
    pub pair: String,
    /// When (s).
    pub t: f64,
}

/// Watches the scene at every control instant (see the module docs).
pub struct ClearanceMonitor {
    scene: Scene,
    period: f64,
    /// Per pair: the minimum distance and its time.
    min: Vec<(f64, f64)>,
    /// Per pair: the contact in progress.
    open: Vec<Option<Contact>>,
    done: Vec<Contact>,
    /// The buffers of each observation (built at the first).
    scratch: Option<DistanceScratch>,
    /// Per pair: the last exact distance and the q it was computed at
    /// ([`ClearanceMonitor::observe_limits`]).
    last_exact: Vec<Option<(f64, Vec<f64>)>>,
    /// Per pair: the instants that might still hold its minimum, not computed.
    deferred: Vec<Deferred>,
    /// Per pair: whether this instant needs its exact distance.
    needed: Vec<bool>,
    /// Pair distances computed so far.
    computed: usize,
}

/// Parry's distance is exact only to its GJK tolerance: a skipped pair's
/// lower bound must clear the minimum by this much (m).
const SKIP_MARGIN: f64 = 1e-6;
/// A pair's distance is computed at every this many deferred instants in a
/// row (module docs): the spacing of the exact distances that bound the
/// deferred ones. It changes how many distances are computed, not the result.
const DEFER_RUN: usize = 16;
/// At most this many instants are kept per pair and tightened by every exact
/// distance (each exact distance scans them all).
const DEFER_CAP: usize = 32;
/// When those are full, one of them moves to the pair's spill, which holds at
/// most this many (constant memory, (2 + n) · 8 bytes each), is never scanned
/// during the run, and is resolved at its end, lowest bound first. The kept
/// instants that survive many exact distances are the ones nearest the
/// minimum, which no bound separates; with nowhere to go they filled the
/// kept set and made every later candidate instant compute its distance in
/// the loop (over the default run's path, 1174 distances computed during
/// the run against 303 with the spill: the first line of `cargo bench
/// --bench step`).
const SPILL_CAP: usize = 1024;

/// The instants of one pair that might hold its minimum, not computed yet:
/// their times, lower bounds (m) and q (n values each, in order).
struct Deferred {
    t: Vec<f64>,
    lower: Vec<f64>,
    q: Vec<f64>,
    /// Instants deferred since the pair's last exact distance.
    run: usize,
    /// The spill ([`SPILL_CAP`]): times, bounds, q (n each), and the visiting
    /// order of [`ClearanceMonitor::settle`].
    spill_t: Vec<f64>,
    spill_lower: Vec<f64>,
    spill_q: Vec<f64>,
    spill_order: Vec<usize>,
}

impl Deferred {
    fn new(n: usize) -> Deferred {
        Deferred {
            t: Vec::with_capacity(DEFER_CAP),
            lower: Vec::with_capacity(DEFER_CAP),
            q: Vec::with_capacity(DEFER_CAP * n),
            run: 0,
            spill_t: Vec::with_capacity(SPILL_CAP),
            spill_lower: Vec::with_capacity(SPILL_CAP),
            spill_q: Vec::with_capacity(SPILL_CAP * n),
            spill_order: Vec::with_capacity(SPILL_CAP),
        }
    }

    /// Keep the instant at `t` with bound `lower` and joint values `q`; when
    /// the kept set is full, the one in slot 0 moves to the spill first (not
    /// the oldest after the swaps of [`Deferred::remove`]: any kept instant
    /// may go, the spill is resolved as exactly). False (nothing kept) when
    /// both are full.
    fn keep(&mut self, t: f64, lower: f64, q: &[f64]) -> bool {
        if self.len() == DEFER_CAP {
            if self.spill_t.len() == SPILL_CAP {
                return false;
            }
            let n = q.len();
            self.spill_q.extend_from_slice(&self.q[..n]);
            let (t0, lower0) = self.remove(0, n);
            self.spill_t.push(t0);
            self.spill_lower.push(lower0);
        }
        self.t.push(t);
        self.lower.push(lower);
        self.q.extend_from_slice(q);
        true
    }

    fn len(&self) -> usize {
        self.t.len()
    }

    /// Raise every kept bound with the exact distance `d` at `qe`, and drop
    /// the instants that cannot beat `min` (distance, time).
    fn tighten(&mut self, lipschitz: &[f64], d: f64, qe: &[f64], min: (f64, f64)) {
        let n = qe.len();
        let mut kept = 0;
        for i in 0..self.len() {
            let q = &self.q[i * n..(i + 1) * n];
            let lower = self.lower[i].max(lower_bound(lipschitz, d, qe, q));
            if cannot_beat(lower, self.t[i], min) {
                continue;
            }
            self.lower[kept] = lower;
            if kept != i {
                self.t[kept] = self.t[i];
                self.q.copy_within(i * n..(i + 1) * n, kept * n);
            }
            kept += 1;
        }
        self.t.truncate(kept);
        self.lower.truncate(kept);
        self.q.truncate(kept * n);
    }

    /// Remove the instant with the lowest bound; returns its time, its q
    /// into `q` (sized n).
    fn pop_lowest(&mut self, q: &mut [f64]) -> f64 {
        let n = q.len();
        let i = (0..self.len())
            .min_by(|&a, &b| self.lower[a].total_cmp(&self.lower[b]))
            .expect("called when not empty");
        q.copy_from_slice(&self.q[i * n..(i + 1) * n]);
        self.remove(i, n).0
    }

    /// Remove instant `i` (its q has `n` values), the last taking its slot;
    /// returns its time and bound.
    fn remove(&mut self, i: usize, n: usize) -> (f64, f64) {
        let t = self.t.swap_remove(i);
        let lower = self.lower.swap_remove(i);
        let last = self.len();
        self.q.copy_within(last * n..(last + 1) * n, i * n);
        self.q.truncate(last * n);
        (t, lower)
    }
}

/// The Lipschitz lower bound at `q` from the exact distance `d` at `qe`
/// (module docs), less the margin for parry's tolerance.
fn lower_bound(lipschitz: &[f64], d: f64, qe: &[f64], q: &[f64]) -> f64 {
    let moved: f64 = lipschitz
        .iter()
        .zip(q.iter().zip(qe))
        // L_j = 0 (a joint that cannot move the pair) times an unbounded |Δq| is 0.
        .map(|(l, (a, b))| if *l == 0.0 { 0.0 } else { l * (a - b).abs() })
        .sum();
    d - moved - SKIP_MARGIN
}

/// Whether an instant at `t` whose distance is at least `lower` cannot be
/// the minimum `min` (distance, time): the first instant at the minimum is it.
fn cannot_beat(lower: f64, t: f64, min: (f64, f64)) -> bool {
    lower > min.0 || (lower == min.0 && t > min.1)
}

impl ClearanceMonitor {
    /// A monitor of `scene` sampled every `period` (s), with nothing seen yet.
    /// `dof` is the model's joint count (the deferred instants' q are kept
    /// in buffers sized once, here).
    pub fn new(scene: Scene, period: f64, dof: usize) -> ClearanceMonitor {
        let n = scene.pair_count();
        ClearanceMonitor {
            scene,
            period,
            min: vec![(f64::INFINITY, 0.0); n],
            open: vec![None; n],
            done: Vec::new(),
            scratch: None,
            last_exact: vec![None; n],
            deferred: (0..n).map(|_| Deferred::new(dof)).collect(),
            needed: vec![true; n],
            computed: 0,
        }
    }

    /// Record the true q at `t`; returns the smallest clearance now (m;
    /// +∞ when no pair is watched).
    pub fn observe(&mut self, model: &Model, t: f64, q: &[f64]) -> f64 {
        if self.scene.pair_count() == 0 {
            return f64::INFINITY;
        }
        let scratch = self.scratch.get_or_insert_with(|| DistanceScratch::new(model));
        self.scene.distances_into(model, q, scratch);
        self.computed += self.scene.pair_count();
        self.record(t, None);
        let d = &self.scratch.as_ref().expect("built above").distances;
        d.iter().copied().fold(f64::INFINITY, f64::min)
    }

    /// Record the true q at `t` for the run's minimum clearance and contacts
    /// only: with [`ClearanceMonitor::finish`], the same minimum, time and
    /// contacts as [`ClearanceMonitor::observe`] at every instant, computing
    /// only the distances the Lipschitz bounds cannot rule out (module docs,
    /// "Skipping far pairs"). Do not mix the two on one monitor.
    pub fn observe_limits(&mut self, model: &Model, t: f64, q: &[f64]) {
        if self.scene.pair_count() == 0 {
            return;
        }
        let mut any = false;
        for k in 0..self.needed.len() {
            let lower = match (&self.open[k], &self.last_exact[k]) {
                (None, Some((d, qe))) => lower_bound(&self.scene.lipschitz[k], *d, qe, q),
                _ => f64::NEG_INFINITY,
            };
            let deferred = &mut self.deferred[k];
            let needed = if lower <= 0.0 {
                true // a contact may start (or one is open): computed now
            } else if cannot_beat(lower, t, self.min[k]) {
                false
            } else if deferred.run + 1 < DEFER_RUN && deferred.keep(t, lower, q) {
                deferred.run += 1;
                false
            } else {
                true
            };
            self.needed[k] = needed;
            any |= needed;
        }
        if !any {
            return;
        }
        let scratch = self.scratch.get_or_insert_with(|| DistanceScratch::new(model));
        self.scene
            .distances_of_into(model, q, scratch, Some(&self.needed));
        self.computed += self.needed.iter().filter(|&&x| x).count();
        let needed = std::mem::take(&mut self.needed);
        self.record(t, Some(&needed));
        self.needed = needed;
        for k in 0..self.needed.len() {
            if self.needed[k] {
                let d = self.scratch.as_ref().expect("built above").distances[k];
                self.exact(k, d, q);
            }
        }
    }

    /// Pair `k`'s exact distance `d` at `q`: the new reference of its bound,
    /// and a tighter bound on its deferred instants.
    fn exact(&mut self, k: usize, d: f64, q: &[f64]) {
        match &mut self.last_exact[k] {
            Some((de, qe)) => {
                *de = d;
                qe.copy_from_slice(q);
            }
            slot => *slot = Some((d, q.to_vec())),
        }
        let deferred = &mut self.deferred[k];
        deferred.run = 0;
        deferred.tighten(&self.scene.lipschitz[k], d, q, self.min[k]);
    }

    /// How many pair distances have been computed so far.
    pub fn distances_computed(&self) -> usize {
        self.computed
    }

    /// Compute the deferred instants that may still hold a pair's minimum,
    /// lowest bound first, until none can (module docs; `finish` does it).
    /// Each is clear (its bound is > 0), so only the minimum can change.
    pub fn settle(&mut self, model: &Model) {
        let mut q = vec![0.0; model.dof()];
        for k in 0..self.deferred.len() {
            while self.deferred[k].len() > 0 {
                let t = self.deferred[k].pop_lowest(&mut q);
                let d = self.settle_instant(model, k, t, &q);
                self.exact(k, d, &q);
            }
            // The spill, lowest bound first, until no bound can beat the
            // minimum (each is clear, so only the minimum can change).
            let d = &mut self.deferred[k];
            let mut order = std::mem::take(&mut d.spill_order);
            order.clear();
            order.extend(0..d.spill_t.len());
            order.sort_unstable_by(|&a, &b| d.spill_lower[a].total_cmp(&d.spill_lower[b]));
            let n = q.len();
            for &i in &order {
                let (t, lower) = (self.deferred[k].spill_t[i], self.deferred[k].spill_lower[i]);
                if lower > self.min[k].0 {
                    break;
                }
                if cannot_beat(lower, t, self.min[k]) {
                    continue;
                }
                q.copy_from_slice(&self.deferred[k].spill_q[i * n..(i + 1) * n]);
                self.settle_instant(model, k, t, &q);
            }
            let d = &mut self.deferred[k];
            d.spill_order = order;
            d.spill_t.clear();
            d.spill_lower.clear();
            d.spill_q.clear();
        }
    }

    /// Pair `k`'s distance at its deferred instant (`t`, `q`), folded into
    /// its minimum: a deferred instant is clear, so only the minimum can change.
    fn settle_instant(&mut self, model: &Model, k: usize, t: f64, q: &[f64]) -> f64 {
        let scratch = self.scratch.get_or_insert_with(|| DistanceScratch::new(model));
        self.needed.iter_mut().enumerate().for_each(|(j, x)| *x = j == k);
        self.scene
            .distances_of_into(model, q, scratch, Some(&self.needed));
        let d = scratch.distances[k];
        self.computed += 1;
        if (d, t) < self.min[k] {
            self.min[k] = (d, t);
        }
        d
    }

    /// Fold this instant's distances (of the pairs `needed` marks, or all)
    /// into the minima and contacts.
    fn record(&mut self, t: f64, needed: Option<&[bool]>) {
        let d = &self.scratch.as_ref().expect("distances computed").distances;
        for (k, &dk) in d.iter().enumerate() {
            if needed.is_some_and(|n| !n[k]) {
                continue;
            }
            if dk < self.min[k].0 {
                self.min[k] = (dk, t);
            }
            if dk <= 0.0 {
                match &mut self.open[k] {
                    Some(c) => c.duration += self.period,
                    slot => {
                        *slot = Some(Contact {
                            pair: self.scene.pair_name(k).to_string(),
                            t,
                            duration: self.period,
                        })
                    }
                }
            } else if let Some(c) = self.open[k].take() {
                self.done.push(c);
            }
        }
    }

    /// The run's contacts (by start time) and its minimum clearance (None:
    /// no pairs), after computing the deferred instants that may hold it
    /// (`model`: the one observed).
    pub fn finish(mut self, model: &Model) -> (Vec<Contact>, Option<MinClearance>) {
        self.settle(model);
        self.done.extend(self.open.drain(..).flatten());
        self.done.sort_by(|a, b| a.t.total_cmp(&b.t));
        let min = self
            .min
            .iter()
            .enumerate()
            .min_by(|a, b| a.1.0.total_cmp(&b.1.0))
            .map(|(k, &(distance, t))| MinClearance {
                distance,
                pair: self.scene.pair_name(k).to_string(),
                t,
            });
        (self.done, min)
    }
}

/// Vertices of an STL mesh (binary or ASCII), scaled, or why not.
pub fn read_stl(path: &Path, scale: [f64; 3]) -> std::result::Result<Vec<[f64; 3]>, String> {
    let bytes = crate::error::read_input(path, crate::error::MAX_MESH_BYTES).map_err(|e| e.to_string())?;
    let mut pts = Vec::new();
    let ascii =
        bytes.starts_with(b"solid") && std::str::from_utf8(&bytes).is_ok_and(|s| s.contains("vertex"));
    if ascii {
        let text = std::str::from_utf8(&bytes).expect("checked");
        for line in text.lines() {
            let mut w = line.split_whitespace();
            if w.next() == Some("vertex") {
                let v: Vec<f64> = w.filter_map(|x| x.parse().ok()).collect();
                if v.len() != 3 {
                    return Err(format!("bad vertex line \"{}\"", line.trim()));
                }
                pts.push([v[0] * scale[0], v[1] * scale[1], v[2] * scale[2]]);
            }
        }
    } else {
        if bytes.len() < 84 {
            return Err("too short for a binary STL".into());
        }
        let n = u32::from_le_bytes(bytes[80..84].try_into().expect("4 bytes")) as usize;
        if bytes.len() < 84 + 50 * n {
            return Err(format!(
                "binary STL announces {n} triangles but is {} bytes long",
                bytes.len()
            ));
        }
        for t in 0..n {
            let base = 84 + 50 * t + 12;
            for v in 0..3 {
                let f = |c: usize| {
                    let o = base + 12 * v + 4 * c;
                    f32::from_le_bytes(bytes[o..o + 4].try_into().expect("4 bytes")) as f64
                };
                pts.push([f(0) * scale[0], f(1) * scale[1], f(2) * scale[2]]);
            }
        }
    }
    if pts.is_empty() {
        return Err("no vertices".into());
    }
    // A vertex that is not finite or farther than any link offset the URDF
    // reader accepts would make a hull parry cannot build (reported as
    // "degenerate") or one that swallows the scene.
    let limit = crate::model::urdf::MAX_OFFSET;
    if let Some((i, p)) = pts
        .iter()
        .enumerate()
        .find(|(_, p)| !p.iter().all(|c| c.is_finite() && c.abs() <= limit))
    {
        return Err(format!(
            "vertex {i} is ({}, {}, {}) m after scaling: every coordinate must be finite and within ±{limit} m",
            p[0], p[1], p[2]
        ));
    }
    Ok(pts)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A mesh vertex that is not finite (or absurdly far) is refused by
    /// index: it used to reach parry and come back as a "degenerate" hull.
    #[test]
    fn a_non_finite_mesh_vertex_is_named() {
        let dir = std::env::temp_dir().join(format!("tsm-stl-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let tet = |bad: &str| {
            format!(
                "solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\nfacet normal 0 0 1\nouter loop\nvertex 0 0 1\nvertex {bad}\nvertex 0 1 0\nendloop\nendfacet\nendsolid t\n"
            )
        };
        for (name, bad) in [("nan", "NaN 0 0"), ("inf", "inf 0 0"), ("far", "1e300 0 0")] {
            let path = dir.join(format!("{name}.stl"));
            std::fs::write(&path, tet(bad)).unwrap();
            let why = read_stl(&path, [1.0; 3]).unwrap_err();
            assert!(
                why.contains("vertex 4") && why.contains("finite"),
                "{name}: {why}"
            );
        }
        let path = dir.join("good.stl");
        std::fs::write(&path, tet("1 1 1")).unwrap();
        assert_eq!(read_stl(&path, [1.0; 3]).unwrap().len(), 6);
    }

    /// What the "no convex hull" error says of a mesh (`Scene::new`): parry
    /// builds a hull from a flat set of vertices (one triangle), and none
    /// from vertices that coincide or lie on one line.
    #[test]
    fn hulls_exist_for_flat_vertices_and_not_for_a_point_or_a_line() {
        let hull = |pts: &[[f64; 3]]| Geometry::ConvexHull { points: pts.to_vec() }.shape().is_some();
        assert!(hull(&[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]));
        assert!(hull(&[
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 1.0]
        ]));
        assert!(!hull(&[[0.5, 0.5, 0.5]; 4]));
        assert!(!hull(&[
            [0.0, 0.0, 0.0],
            [1.0, 1.0, 1.0],
            [2.0, 2.0, 2.0],
            [3.0, 3.0, 3.0]
        ]));
    }

    /// parry's sphere–box distance against hand geometry: a unit-radius
    /// sphere at (3, 0.5, 0) and the box [−1, 1]³ are 3 − 1 − 1 = 1 m apart
    /// (the nearest box point is on its face x = 1); at (3, 3, 0) the nearest
    /// box point is the edge (1, 1, z): √8 − 1.
    #[test]
    fn sphere_box_distance_is_hand_geometry() {
        let b = SharedShape::cuboid(1.0, 1.0, 1.0);
        let s = SharedShape::ball(1.0);
        let at = |x: f64, y: f64| Pose::from_parts(Vector::new(x, y, 0.0), Rotation::IDENTITY);
        let d = |x, y| {
            query::distance(&Pose::IDENTITY, &*b, &at(x, y), &*s)
                .unwrap()
                .distance
        };
        assert!((d(3.0, 0.5) - 1.0).abs() < 1e-9);
        assert!((d(3.0, 3.0) - (8f64.sqrt() - 1.0)).abs() < 1e-9);
        assert_eq!(d(1.5, 0.0), 0.0, "overlap is distance 0");
    }

    #[test]
    fn obstacle_specs_are_checked() {
        let o = |s: &str| -> ObstacleSpec { toml::from_str(s).unwrap() };
        let ok = o("shape = \"cylinder\"\nradius = 0.1\nlength = 0.2\nposition = [0, 0, 0]");
        assert_eq!(
            ok.geometry(0).unwrap(),
            Geometry::Cylinder {
                radius: 0.1,
                length: 0.2
            }
        );
        let e = o("shape = \"box\"\nposition = [0, 0, 0]")
            .geometry(1)
            .unwrap_err();
        assert_eq!(e.field, "obstacles[1].size");
        let e = o("shape = \"sphere\"\nradius = -1\nposition = [0, 0, 0]")
            .geometry(0)
            .unwrap_err();
        assert!(e.to_string().contains("radius"), "{e}");
        let e = o("shape = \"cone\"\nposition = [0, 0, 0]")
            .geometry(0)
            .unwrap_err();
        assert!(e.to_string().contains("cone"), "{e}");
        let e = o("shape = \"sphere\"\nradius = 1\nsize = [1, 1, 1]\nposition = [0, 0, 0]")
            .geometry(0)
            .unwrap_err();
        assert!(e.field.ends_with("size"), "{e}");
    }
}
