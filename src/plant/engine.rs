//! The engine plant (DESIGN §6): the robot's chain built as a Rapier
//! multibody — reduced coordinates, fixed base, f64 (`rapier3d-f64` 0.36.1) —
//! stepped by the engine's own integrator.
//!
//! Construction, body k = 1…n of the [`Chain`](crate::model::chain::Chain):
//! * a dynamic rigid body with no collider whose mass properties are
//!   `chain.links[k-1].inertia` (mass, centre of mass and full 3 × 3 tensor in
//!   the body frame; the tensor is diagonalised here with nalgebra and handed
//!   to Rapier as principal moments + principal-frame rotation);
//! * a multibody joint from body k−1 to body k whose frame in the parent is
//!   `joint.origin · R_a` and in the child `R_a`, where R_a is a rotation taking
//!   Rapier's joint x axis onto `joint.axis`. The parent-to-child transform is then
//!   `origin · R_a · X(q) · R_aᵀ`, i.e. rotation by q about +axis (revolute) or
//!   translation by q along +axis (prismatic) — the model's convention, and body
//!   k's Rapier frame is the model's body-k frame.
//!
//! Rapier defaults that would make the engine differ from eq. (1), and what is
//! done about each (the tests check the ones that can be observed):
//! * per-DoF multibody damping: Rapier gives every free *angular* DoF 0.1
//!   (`MultibodyJoint::default_damping`), prismatic DoFs 0; it is overwritten
//!   with the URDF `<dynamics damping>` (0 when absent) through `damping_mut()`.
//!   Rapier integrates it implicitly (d·h on the mass-matrix diagonal).
//! * per-DoF armature and dry friction (`armature_mut()`, `frictions_mut()`):
//!   Rapier's default 0 is replaced by the joint's `armature` (scenario
//!   `[plant] armature`, added to the mass matrix's diagonal) and its URDF
//!   `<dynamics friction>` (a velocity constraint per DoF whose impulse is
//!   bounded by friction × h, i.e. Coulomb friction with stiction: a joint
//!   whose other loads stay below the friction stops and stays stopped; the
//!   constraints are coupled through the mass matrix, so a robot with
//!   friction gets `FRICTION_SWEEPS` PGS passes per substep, not one). The
//!   controller's model knows neither. No joint springs are set (default 0).
//! * joint motors: none (`motor_axes` empty). Joint limits: see "Joint stops".
//! * sleeping: disabled on every body (`can_sleep(false)`).
//! * rigid-body linear/angular damping: 0 (Rapier's multibody dynamics ignores
//!   them anyway); gravity scale 1. The multibody always includes the links'
//!   gyroscopic terms ω × Iω (they belong to eq. 1); the per-body flag is left on.
//! * speed caps: `normalized_max_linear_velocity` (400 m/s) is lifted to
//!   `f64::MAX` and every body may rotate fast (`allow_fast_rotation`), so
//!   Rapier's per-step ~45° rotation clamp can never act.
//! * collisions: no colliders, joint contacts disabled, CCD off world-wide
//!   (`max_ccd_substeps = 0`).
//! * the root becomes a fixed (0-DoF) root only at the first
//!   `forward_kinematics` (DESIGN §6), so that is called right after the
//!   joints are inserted, before any DoF index is read or displacement applied.
//!
//! Joint stops: a joint whose URDF `<limit lower upper>` is finite
//! ([`Joint::stop`](crate::model::chain::Joint::stop); `continuous` joints have
//! none) gets the multibody joint limit on its free axis. How Rapier 0.36.1
//! enforces it, and why that is the stop we want: the limit is a unilateral
//! velocity constraint that exists only while the coordinate is *beyond* the
//! limit (checked at the start of each substep), with zero restitution — the
//! velocity into the stop is removed, the stop never bounces the arm back —
//! and a position bias that removes the penetration: ERP/CFM from the joint's
//! softness, Rapier's joint default (natural frequency 10⁶ Hz, damping ratio
//! 1), which at h = 0.25 ms pulls back all but ≈ 1.3·10⁻³ of the penetration
//! in one substep. So the stop is rigid and perfectly inelastic: an arm
//! arriving at speed ω overshoots by at most ≈ ω·h (0.75 mrad at 3 rad/s) for
//! one substep, and a torque held against it keeps q at the limit (measured:
//! within 2.1·10⁻¹² rad under 5 N·m on the SCARA's elbow,
//! `tests/stops.rs::held_torque_stays_at_the_stop`). Two stops engaged at
//! once are coupled through the mass matrix, as dry friction couples the
//! joints: those substeps take the friction's PGS sweeps, without which the
//! first joint kept a residual velocity into its stop that the position
//! bias cancelled, a q̇ that was not q's derivative (`tests/stops.rs`, two
//! stops held at once; substeps with one stop or none are as before). A softer,
//! bouncing stop would need a spring model of the real end stop, which the
//! URDF does not describe; the plant stays rigid and the loop reports every
//! contact (`sim::stops`).
//!
//! Stepping: one plant step of `dt` = `substeps` calls of the Rapier pipeline,
//! each of length h = dt / substeps with one internal solver iteration
//! (`num_solver_iterations = 1`; Rapier's default 4 would silently split every
//! call into 4 internal substeps). Before each call the joint torques and
//! external forces are applied afresh at the current link poses, so τ is held
//! in joint space and each external force keeps its body-fixed application
//! point over the step — the same hold as the analytic plant's (a body whose
//! recomputed load differs from the one it holds by rounding only, 8 ε of
//! its parts, keeps it: writing a body makes Rapier rebuild its solver
//! caches). Each Rapier call is semi-implicit Euler on the multibody (first order in h), with the
//! Coriolis/gyroscopic and damping terms linearly implicit. For unloaded motion
//! this is bit-identical to one call with `num_solver_iterations = substeps`
//! (Rapier's internal substeps), which is cheaper (2-link SCARA, `cargo bench
//! --bench frontier`: 0.61× the cost of this way at ×4; one substep 0.25×)
//! but would freeze the loads' world directions and application points at
//! the step's start.
//!
//! State: q and q̇ are read from the multibody itself (joint coordinates and
//! `generalized_velocity()`), never from the link bodies, whose velocities lag
//! one substep behind (DESIGN §6).

use super::{JointRange, JointState, LinkForce, Plant};
use crate::error::{Error, Result};
use crate::model::kinematics::body_poses;
use crate::model::{BodyId, Inertia, JointKind, Model};
use nalgebra::{
    DVector, Isometry3, Matrix3, Quaternion, Rotation3, SymmetricEigen, Translation3, UnitQuaternion, Vector3,
};
use rapier3d_f64::prelude::{
    GenericJointBuilder, JointAxesMask, JointAxis, MassProperties, MultibodyIndex, PhysicsWorld, Pose,
    RigidBody, RigidBodyBuilder, RigidBodyHandle, Rotation, Vector,
};

/// Index of Rapier's free joint coordinate in `MultibodyJoint::coords()`:
/// linear x for a prismatic joint, angular x for a revolute one.
const PRISMATIC_COORD: usize = 0;
const REVOLUTE_COORD: usize = 3;

/// The chain as a Rapier multibody (see the module docs).
///
/// `set_state` and `step` panic (programming errors) on vectors whose length
/// is not n or on a [`LinkForce`] naming a body > n; user input is checked by `new`.
pub struct EnginePlant {
    /// The plant's own model: joint kinds and axes, inertias for the energy.
    model: Model,
    /// Plant step (s).
    dt: f64,
    /// Rapier pipeline calls per plant step.
    substeps: usize,
    /// Every Rapier set and the pipeline, kept across steps (scratch memory is reused).
    world: PhysicsWorld,
    /// Rigid body of each chain body, indexed by [`BodyId`] (0 = fixed base), n + 1.
    bodies: Vec<RigidBodyHandle>,
    /// The multibody holding the chain.
    multibody: MultibodyIndex,
    /// Multibody link id of each chain body, indexed by [`BodyId`], n + 1.
    links: Vec<usize>,
    /// Index of joint k's DoF in the multibody's generalized vectors, indexed k − 1, n.
    dofs: Vec<usize>,
    /// Joint k's axis in body k's frame (Rapier vector), indexed k − 1, n.
    axes: Vec<Vector>,
    /// Scratch: the load each body is to hold over the next substep, indexed by [`BodyId`], n + 1.
    loads: Vec<BodyLoad>,
    /// Scratch: generalized displacement for `set_state` (multibody DoF order), n.
    disp: Vec<f64>,
    /// q̇ at the start of the current step, n.
    qd_before: DVector<f64>,
    /// q̈ measured over the last step (zeros before the first), n.
    qdd_measured: DVector<f64>,
    /// The range of q over the last step's substeps ([`Plant::joint_range_into`]).
    range: JointRange,
    /// Whether the URDF joint stops are enforced (module docs, "Joint stops").
    stops: bool,
    /// Each joint's stop [lower, upper] as the engine enforces it (none
    /// without stops), n.
    stop_limits: Vec<Option<[f64; 2]>>,
    /// How many joints are beyond their stop at the start of the next
    /// substep: where Rapier enables their limit constraints.
    beyond: usize,
    /// PGS sweeps per substep with at most one stop engaged: 1, or
    /// `FRICTION_SWEEPS` with dry friction (module docs, "Joint stops").
    sweeps: usize,
}

impl EnginePlant {
    /// Build the multibody of `model.chain` at rest at q = 0. Steps of `dt` (s,
    /// finite, > 0), each made of `substeps` (≥ 1) Rapier steps of dt/substeps.
    pub fn new(model: &Model, dt: f64, substeps: usize) -> Result<EnginePlant> {
        Self::build(model, dt, substeps, true)
    }

    /// [`EnginePlant::new`] without the joint stops: the free multibody of
    /// eq. (1), for the open-loop comparisons with the analytic plant
    /// (`sim::open_loop`), which measure the engine's integrator on free
    /// motion and would otherwise compare a stopped arm with a free one.
    pub fn without_stops(model: &Model, dt: f64, substeps: usize) -> Result<EnginePlant> {
        Self::build(model, dt, substeps, false)
    }

    fn build(model: &Model, dt: f64, substeps: usize, stops: bool) -> Result<EnginePlant> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(Error::new(
                "engine plant dt",
                format!("the plant step is {dt} s, but it must be a positive, finite number"),
                "give a step > 0, e.g. 0.001 s for a 1 kHz control loop",
            ));
        }
        if substeps == 0 {
            return Err(Error::new(
                "engine plant substeps",
                "0 substeps per step would never advance the engine",
                "give at least 1 substep per step (4 is a good default)",
            ));
        }
        validate(model)?;
        let chain = &model.chain;
        let n = chain.dof();

        let mut world = PhysicsWorld::new();
        world.gravity = gl(&model.gravity);
        let params = &mut world.integration_parameters;
        params.dt = dt / substeps as f64;
        params.num_solver_iterations = 1;
        // Dry friction couples the joints' velocity constraints through the
        // mass matrix: one PGS pass per substep leaves a stuck joint creeping
        // (the SCARA, 2 N·m on both joints, 1.5 N·m on the elbow: 7e-4 rad/s
        // on the shoulder; the analytic plant, `FRICTION_SWEEPS`, does the
        // same sweeps). Without friction one pass, as before.
        let dry_friction = chain.links.iter().any(|l| l.joint.friction > 0.0);
        let sweeps = if dry_friction {
            super::analytic::FRICTION_SWEEPS
        } else {
            1
        };
        params.num_internal_pgs_iterations = sweeps;
        params.max_ccd_substeps = 0;
        params.normalized_max_linear_velocity = f64::MAX;

        // Bodies at their q = 0 poses.
        let poses = body_poses::<f64>(chain, &vec![0.0; n]);
        let mut bodies = Vec::with_capacity(n + 1);
        let mut base = RigidBodyBuilder::fixed().can_sleep(false);
        if let Some(mp) = mass_properties(&chain.base_inertia) {
            // Irrelevant to the dynamics of a fixed base; kept so the engine's base is the URDF's.
            base = base.additional_mass_properties(mp);
        }
        bodies.push(world.bodies.insert(base));
        for k in 1..=n {
            let mp = mass_properties(&chain.links[k - 1].inertia)
                .expect("validate() checked every moving body's inertia");
            let rb = RigidBodyBuilder::dynamic()
                .pose(pose(&poses.rot[k], &poses.pos[k]))
                .additional_mass_properties(mp)
                .can_sleep(false)
                .linear_damping(0.0)
                .angular_damping(0.0)
                .gravity_scale(1.0)
                .ccd_enabled(false)
                .allow_fast_rotation(true)
                .gyroscopic_forces_enabled(true);
            bodies.push(world.bodies.insert(rb));
        }
        // Mass properties are otherwise only computed at the first pipeline step;
        // forward kinematics below needs the centres of mass now.
        for &h in &bodies {
            let rb = world.bodies.get_mut(h).expect("just inserted");
            rb.recompute_mass_properties_from_colliders(&world.colliders);
        }

        // Joints k = 1…n: frame origin·R_a in the parent, R_a in the child.
        for (k, link) in chain.links.iter().enumerate() {
            let j = &link.joint;
            let r_a = Isometry3::from_parts(Translation3::identity(), x_onto(&j.axis));
            let locked = match j.kind {
                JointKind::Revolute => JointAxesMask::LOCKED_REVOLUTE_AXES,
                JointKind::Prismatic => JointAxesMask::LOCKED_PRISMATIC_AXES,
            };
            let mut joint = GenericJointBuilder::new(locked)
                .local_frame1(iso_to_pose(&(j.origin * r_a)))
                .local_frame2(iso_to_pose(&r_a))
                .contacts_enabled(false);
            if let (true, Some([lower, upper])) = (stops, j.stop()) {
                // The URDF <limit> as the engine's joint stop (module docs: "Joint stops").
                let axis = match j.kind {
                    JointKind::Revolute => JointAxis::AngX,
                    JointKind::Prismatic => JointAxis::LinX,
                };
                joint = joint.limits(axis, [lower, upper]);
            }
            let joint = joint.build();
            world
                .multibody_joints
                .insert(bodies[k], bodies[k + 1], joint, true)
                .expect("a serial chain inserted base-outwards is a valid multibody");
        }

        let link_of = |h: RigidBodyHandle| {
            *world
                .multibody_joints
                .rigid_body_link(h)
                .expect("every body is a multibody link")
        };
        let multibody = link_of(bodies[0]).multibody;
        let links: Vec<usize> = bodies.iter().map(|&h| link_of(h).id).collect();

        let mb = world
            .multibody_joints
            .get_multibody_mut(multibody)
            .expect("the chain's multibody exists");
        // Fix the root (6 → 0 DoFs) before reading DoF indices (DESIGN §6).
        mb.forward_kinematics(&world.bodies, true);
        assert_eq!(mb.ndofs(), n, "fixed-base multibody has one DoF per joint");
        let dofs: Vec<usize> = (1..=n)
            .map(|k| mb.link(links[k]).expect("link exists").assembly_id())
            .collect();
        for (k, &d) in dofs.iter().enumerate() {
            let j = &chain.links[k].joint;
            mb.damping_mut()[d] = j.damping;
            mb.armature_mut()[d] = j.armature;
            mb.frictions_mut()[d] = j.friction;
        }
        mb.update_rigid_bodies(&mut world.bodies, true);

        let mut plant = EnginePlant {
            model: model.clone(),
            dt,
            substeps,
            world,
            bodies,
            multibody,
            links,
            dofs,
            axes: chain.links.iter().map(|l| gl(&l.joint.axis)).collect(),
            loads: vec![BodyLoad::ZERO; n + 1],
            disp: vec![0.0; n],
            qd_before: DVector::zeros(n),
            qdd_measured: DVector::zeros(n),
            range: JointRange::at(&vec![0.0; n]),
            stops,
            stop_limits: chain
                .links
                .iter()
                .map(|l| l.joint.stop().filter(|_| stops))
                .collect(),
            beyond: 0,
            sweeps,
        };
        plant.set_state(&JointState {
            q: DVector::zeros(n),
            qd: DVector::zeros(n),
        });
        Ok(plant)
    }

    /// The plant's model.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// Rapier pipeline steps per plant step.
    pub fn substeps(&self) -> usize {
        self.substeps
    }

    /// `substeps` calls of the Rapier pipeline and nothing else: no loads
    /// applied, no state read, no q̈ measured. The engine's own cost of one
    /// plant step on this very world, the floor `step` is measured against
    /// (`benches/step.rs`, "bare Rapier step"); not a plant step.
    pub fn step_world_only(&mut self) {
        for _ in 0..self.substeps {
            self.world.step();
        }
    }

    /// Rapier's internal substeps per pipeline call (`num_solver_iterations`,
    /// 1 as built: see the module docs, "Stepping"). Only for measuring the
    /// engine's accuracy for its cost (`cargo bench --bench frontier`).
    pub fn set_solver_iterations(&mut self, iterations: usize) {
        assert!(iterations >= 1, "at least one solver iteration");
        self.world.integration_parameters.num_solver_iterations = iterations;
    }

    /// World pose of body `b` as Rapier holds it: (rotation body → world, origin in world, m).
    pub fn body_world_pose(&self, b: BodyId) -> (Matrix3<f64>, Vector3<f64>) {
        let p = self.world.bodies[self.bodies[b]].position();
        (quat_to_matrix(&p.rotation), na(p.translation))
    }

    /// Kinetic energy ½ q̇ᵀ M(q) q̇ (J) of the multibody's own state, through the
    /// plant's model: the link bodies' velocities lag a substep (DESIGN §6), so
    /// summing ½ m v² + ½ ωᵀ I ω over them would not be the energy at this q̇.
    pub fn kinetic_energy(&self) -> f64 {
        let s = self.state();
        self.model.kinetic_energy(s.q.as_slice(), s.qd.as_slice())
    }

    fn multibody(&self) -> &rapier3d_f64::prelude::Multibody {
        &self.world.multibody_joints[self.multibody]
    }

    /// Whether joint k at `q` is beyond its stop, as Rapier 0.36.1 tests it
    /// at a substep's start to enable the limit's constraint
    /// (`unit_joint_limit_constraint`: q < lower or upper < q).
    fn is_beyond_stop(&self, k: usize, q: f64) -> bool {
        self.stop_limits[k - 1].is_some_and(|[lower, upper]| q < lower || upper < q)
    }

    /// Joint k's coordinate q_k (k = 1…n) from the multibody.
    fn joint_coord(&self, k: usize) -> f64 {
        let link = self.multibody().link(self.links[k]).expect("link exists");
        let axis = match self.model.chain.links[k - 1].joint.kind {
            JointKind::Revolute => REVOLUTE_COORD,
            JointKind::Prismatic => PRISMATIC_COORD,
        };
        link.joint().coords()[axis]
    }

    /// Write q̇ into `out` from the multibody's generalized velocity.
    fn read_qd(&self, out: &mut DVector<f64>) {
        let v = self.multibody().generalized_velocity();
        for (k, &d) in self.dofs.iter().enumerate() {
            out[k] = v[d];
        }
    }

    /// Apply τ and the external forces at the current poses (DESIGN §6), as
    /// the user force and torque each body holds over the next substep. Joint
    /// k: a couple τ_k z_k on body k and −τ_k z_k on body k−1 (revolute), or
    /// forces ±τ_k z_k at body k's origin on both bodies (prismatic), so joint
    /// k alone receives τ_k.
    ///
    /// The totals are summed here first, in the order and with the arithmetic
    /// of Rapier's `add_torque` / `add_force_at_point` onto cleared
    /// accumulators, so a written total is bit for bit what clearing the body
    /// and adding each load would leave in it (a sum started at +0 never
    /// becomes −0, so writing it back as 0 + total stores the total). A body
    /// is written only if its total changed by more than rounding
    /// ([`LOAD_ROUNDING`]): every mutable access to a body marks it modified,
    /// and Rapier answers any modified body by bumping its active-set epoch
    /// and rebuilding its solver caches at the next pipeline call, even when
    /// nothing in the body changed (callgrind, default SCARA, 4 substeps: one
    /// unchanged body fetched mutably before each substep adds ≈ 10⁴
    /// instructions to a bare step of ≈ 1.4·10⁵). The fixed base is never
    /// written: Rapier ignores loads on a fixed body.
    fn apply_loads(&mut self, tau: &DVector<f64>, forces: &[LinkForce]) {
        let set = &self.world.bodies;
        let loads = &mut self.loads;
        loads.fill(BodyLoad::ZERO);
        for (k, (link, axis)) in self.model.chain.links.iter().zip(&self.axes).enumerate() {
            let child = &set[self.bodies[k + 1]];
            let z = child.position().rotation * *axis;
            let t = tau[k];
            match link.joint.kind {
                JointKind::Revolute => {
                    loads[k + 1].add_torque(z * t);
                    loads[k].add_torque(-z * t);
                }
                JointKind::Prismatic => {
                    let (f, o) = (z * t, child.position().translation);
                    loads[k + 1].add_force_at_point(f, o, child.center_of_mass());
                    let parent_com = set[self.bodies[k]].center_of_mass();
                    loads[k].add_force_at_point(-f, o, parent_com);
                }
            }
        }
        for f in forces {
            let rb = &set[self.bodies[f.body]];
            let point = rb.position().transform_point(gl(&f.point));
            loads[f.body].add_force_at_point(gl(&f.force), point, rb.center_of_mass());
        }
        for (&h, load) in self.bodies.iter().zip(loads.iter()).skip(1) {
            let rb = &self.world.bodies[h];
            if !load.held_by(rb) {
                let rb = self.world.bodies.get_mut(h).expect("body exists");
                rb.reset_forces(false);
                rb.reset_torques(false);
                rb.add_force(load.force, false);
                rb.add_torque(load.torque, false);
            }
        }
    }
}

/// How far (relative to the sum of its parts' sizes) a body's recomputed load
/// may differ from the one it holds and still count as unchanged: 8 ε.
///
/// Recomputing a load that has not physically changed still changes its last
/// bits: a joint axis's world direction R·a comes from the link's quaternion
/// (unit to a few ε, its rotation of a vector a few roundings deep), and it
/// differs from substep to substep by a few ε while the arm moves about that
/// same axis — on the SCARA every substep, which would otherwise write every
/// moving body before every substep ([`EnginePlant::apply_loads`]). A load
/// held under this bound is the exact one to within 8 ε ≈ 1.8·10⁻¹⁵ of its
/// parts, the size of the rounding in computing it; any physical change
/// (a new τ, a turning axis, a moving application point) is written. Measured
/// (default SCARA run, 6000 steps, 2 moving bodies, 4 substeps): writes per
/// step 8 at 0 ε (bit comparison), 2.6 at 2 ε, 2.02 at 4 ε, 2.00 (once per new τ)
/// at 8 ε and up to 64 ε.
const LOAD_ROUNDING: f64 = 8.0 * f64::EPSILON;

/// The user force and torque (world frame, N and N·m about the body's centre
/// of mass) one body holds over a substep, with the sizes of its parts.
#[derive(Clone, Copy)]
struct BodyLoad {
    force: Vector,
    torque: Vector,
    /// Σ ‖part‖∞ of the forces summed into `force` (N), and of the torques
    /// summed into `torque` (N·m): the scale of their rounding.
    force_scale: f64,
    torque_scale: f64,
}

impl BodyLoad {
    const ZERO: BodyLoad = BodyLoad {
        force: Vector::ZERO,
        torque: Vector::ZERO,
        force_scale: 0.0,
        torque_scale: 0.0,
    };

    /// Rapier's `RigidBody::add_torque` on a dynamic body.
    fn add_torque(&mut self, torque: Vector) {
        if torque != Vector::ZERO {
            self.torque += torque;
            self.torque_scale += torque.abs().max_element();
        }
    }

    /// Rapier's `RigidBody::add_force_at_point` on a dynamic body whose world
    /// centre of mass is `com`.
    fn add_force_at_point(&mut self, force: Vector, point: Vector, com: Vector) {
        if force != Vector::ZERO {
            let torque = (point - com).cross(force);
            self.force += force;
            self.torque += torque;
            self.force_scale += force.abs().max_element();
            self.torque_scale += torque.abs().max_element();
        }
    }

    /// Whether `rb` already holds this load to within rounding
    /// ([`LOAD_ROUNDING`]). False for any non-finite difference, so a NaN or
    /// infinite load is always written (and Rapier's quarantine sees it).
    fn held_by(&self, rb: &RigidBody) -> bool {
        let close =
            |held: Vector, new: Vector, scale: f64| (held - new).abs().max_element() <= LOAD_ROUNDING * scale;
        close(rb.user_force(), self.force, self.force_scale)
            && close(rb.user_torque(), self.torque, self.torque_scale)
    }
}

impl Plant for EnginePlant {
    fn dof(&self) -> usize {
        self.model.dof()
    }

    /// Set q and q̇ of the multibody (coordinates by displacement from the
    /// current ones), re-run its forward kinematics and move the link bodies
    /// there; clears the user forces and the measured q̈.
    fn set_state(&mut self, state: &JointState) {
        let n = self.dof();
        assert!(
            state.q.len() == n && state.qd.len() == n,
            "set_state: the plant has {n} joints, the state has q: {}, q̇: {}",
            state.q.len(),
            state.qd.len()
        );
        for k in 1..=n {
            self.disp[self.dofs[k - 1]] = state.q[k - 1] - self.joint_coord(k);
        }
        let mb = self
            .world
            .multibody_joints
            .get_multibody_mut(self.multibody)
            .expect("the chain's multibody exists");
        mb.apply_displacements(&self.disp);
        let mut v = mb.generalized_velocity_mut();
        for (k, &d) in self.dofs.iter().enumerate() {
            v[d] = state.qd[k];
        }
        mb.forward_kinematics(&self.world.bodies, false);
        mb.update_rigid_bodies(&mut self.world.bodies, true);
        for &h in &self.bodies {
            let rb = self.world.bodies.get_mut(h).expect("body exists");
            rb.reset_forces(false);
            rb.reset_torques(false);
        }
        self.qdd_measured.fill(0.0);
        self.range.reset_to(state.q.as_slice());
        self.beyond = (1..=n)
            .filter(|&k| self.is_beyond_stop(k, self.joint_coord(k)))
            .count();
    }

    fn state(&self) -> JointState {
        let n = self.dof();
        let mut s = JointState {
            q: DVector::zeros(n),
            qd: DVector::zeros(n),
        };
        self.state_into(&mut s);
        s
    }

    fn state_into(&self, out: &mut JointState) {
        let n = self.dof();
        assert!(
            out.q.len() == n && out.qd.len() == n,
            "state_into: the plant has {n} joints, the state has q: {}, q̇: {}",
            out.q.len(),
            out.qd.len()
        );
        for k in 1..=n {
            out.q[k - 1] = self.joint_coord(k);
        }
        self.read_qd(&mut out.qd);
    }

    /// `substeps` Rapier steps of dt/substeps, the loads re-applied before each;
    /// then q̈ = (q̇_new − q̇_old)/dt.
    fn step(&mut self, tau: &DVector<f64>, forces: &[LinkForce]) {
        let n = self.dof();
        assert_eq!(
            tau.len(),
            n,
            "step: the plant has {n} joints, τ has {}",
            tau.len()
        );
        for f in forces {
            assert!(
                f.body <= n,
                "step: force on body {}, but the chain has bodies 0…{n}",
                f.body
            );
        }
        let mut qd_before = std::mem::take(&mut self.qd_before);
        self.read_qd(&mut qd_before);
        for substep in 0..self.substeps {
            // Two stops engaged at once are coupled through M, as dry
            // friction couples the joints: one PGS sweep then leaves the
            // first a residual velocity into its stop while the position
            // bias holds its q (a q̇ that is not q's derivative: 0.04 rad/s
            // logged for a joint held still, QA). The friction's sweeps
            // then; one sweep solves a single engaged stop exactly.
            self.world.integration_parameters.num_internal_pgs_iterations = if self.beyond >= 2 {
                self.sweeps.max(super::analytic::FRICTION_SWEEPS)
            } else {
                self.sweeps
            };
            self.apply_loads(tau, forces);
            self.world.step();
            let mut beyond = 0;
            for k in 1..=n {
                let qk = self.joint_coord(k);
                self.range.record(substep, k - 1, qk);
                beyond += usize::from(self.is_beyond_stop(k, qk));
            }
            self.beyond = beyond;
        }
        let mut qd_after = std::mem::take(&mut self.qdd_measured);
        self.read_qd(&mut qd_after);
        // q̈ = (q̇_after − q̇_before)/dt, in place.
        qd_after -= &qd_before;
        qd_after /= self.dt;
        self.qdd_measured = qd_after;
        self.qd_before = qd_before;
    }

    fn dt(&self) -> f64 {
        self.dt
    }

    fn measured_qdd(&self) -> DVector<f64> {
        self.qdd_measured.clone()
    }

    fn measured_qdd_into(&self, out: &mut DVector<f64>) {
        out.copy_from(&self.qdd_measured);
    }

    /// The body's additional mass properties are replaced and Rapier's local and
    /// world mass properties recomputed at once (the body has no collider, so
    /// they are exactly the given ones); the multibody reads them when it
    /// assembles its mass matrix at the next step. The plant's model follows.
    fn set_body_inertia(&mut self, body: BodyId, inertia: &Inertia) {
        let n = self.dof();
        assert!(
            (1..=n).contains(&body),
            "set_body_inertia: body {body} is not in 1…{n}"
        );
        let mp = mass_properties(inertia)
            .unwrap_or_else(|| panic!("set_body_inertia: unphysical inertia {inertia:?}"));
        let rb = self.world.bodies.get_mut(self.bodies[body]).expect("body exists");
        rb.set_additional_mass_properties(mp, false);
        rb.recompute_mass_properties_from_colliders(&self.world.colliders);
        self.model.chain.links[body - 1].inertia = inertia.clone();
    }

    fn body_inertia(&self, body: BodyId) -> Inertia {
        self.model.chain.links[body - 1].inertia.clone()
    }

    fn has_joint_stops(&self) -> bool {
        self.stops
    }

    fn joint_range_into(&self, out: &mut JointRange) {
        self.range.copy_into(out);
    }
}

/// Reject a model the engine cannot represent (a hand-built model can bypass
/// the URDF loader's checks): no joints, non-positive mass, a tensor that is not
/// positive definite, non-finite numbers.
fn validate(model: &Model) -> Result<()> {
    let chain = &model.chain;
    if chain.dof() == 0 {
        return Err(Error::new(
            "robot",
            format!("robot \"{}\" has no moving joint", chain.name),
            "use a URDF with at least one revolute or prismatic joint",
        ));
    }
    if !model.gravity.iter().all(|g| g.is_finite()) {
        return Err(Error::new(
            "gravity",
            format!("gravity {:?} is not finite", model.gravity.as_slice()),
            "give finite gravity components (m/s²)",
        ));
    }
    for link in &chain.links {
        if mass_properties(&link.inertia).is_none() {
            return Err(Error::new(
                format!("link \"{}\" <inertial>", link.name),
                format!(
                    "the engine needs a positive mass and a positive-definite inertia tensor, got mass {} and tensor {:?}",
                    link.inertia.mass,
                    link.inertia.inertia.as_slice()
                ),
                "give the link its real mass (kg) and inertia about its centre of mass (kg·m²)",
            ));
        }
        let j = &link.joint;
        let finite = j.axis.iter().all(|a| a.is_finite())
            && j.origin.translation.vector.iter().all(|a| a.is_finite())
            && j.origin.rotation.coords.iter().all(|a| a.is_finite())
            && j.damping.is_finite()
            && j.damping >= 0.0
            && j.friction.is_finite()
            && j.friction >= 0.0
            && j.armature.is_finite()
            && j.armature >= 0.0;
        if !finite {
            return Err(Error::new(
                format!("joint \"{}\"", j.name),
                "its origin, axis, damping, friction or armature is not finite (or one of the last three is negative)",
                "write finite numbers in <origin>, <axis> and <dynamics damping ≥ 0 friction ≥ 0>, and an armature ≥ 0",
            ));
        }
    }
    Ok(())
}

/// Rapier mass properties of a body inertia: the tensor is diagonalised here
/// (nalgebra's iterative symmetric eigensolver, accurate to rounding also for
/// repeated moments) and passed as principal moments plus the rotation whose
/// columns are the principal axes in the body frame. `None` unless the mass
/// and all three moments are positive and finite.
fn mass_properties(i: &Inertia) -> Option<MassProperties> {
    let finite =
        i.mass.is_finite() && i.com.iter().all(|c| c.is_finite()) && i.inertia.iter().all(|c| c.is_finite());
    if !finite || i.mass <= 0.0 {
        return None;
    }
    let sym = (i.inertia + i.inertia.transpose()) * 0.5;
    let eig = SymmetricEigen::new(sym);
    if eig.eigenvalues.iter().any(|&e| e <= 0.0) {
        return None;
    }
    let mut axes = eig.eigenvectors;
    if axes.determinant() < 0.0 {
        axes.column_mut(2).neg_mut();
    }
    let frame = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(axes));
    Some(MassProperties::with_principal_inertia_frame(
        gl(&i.com),
        i.mass,
        gl(&eig.eigenvalues),
        quat(&frame),
    ))
}

/// A rotation taking the x axis onto the unit vector `a` (Rapier's joint axis
/// is the joint frame's x). Any such rotation gives the same joint motion.
fn x_onto(a: &Vector3<f64>) -> UnitQuaternion<f64> {
    UnitQuaternion::rotation_between(&Vector3::x(), a)
        // a = −x: half a turn about z.
        .unwrap_or_else(|| UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::PI))
}

// nalgebra ↔ Rapier (glam) conversions at the boundary.

fn gl(v: &Vector3<f64>) -> Vector {
    Vector::new(v.x, v.y, v.z)
}

fn na(v: Vector) -> Vector3<f64> {
    Vector3::new(v.x, v.y, v.z)
}

fn quat(q: &UnitQuaternion<f64>) -> Rotation {
    Rotation::from_xyzw(q.i, q.j, q.k, q.w)
}

fn quat_to_matrix(q: &Rotation) -> Matrix3<f64> {
    UnitQuaternion::new_normalize(Quaternion::new(q.w, q.x, q.y, q.z))
        .to_rotation_matrix()
        .into_inner()
}

fn iso_to_pose(x: &Isometry3<f64>) -> Pose {
    Pose::from_parts(gl(&x.translation.vector), quat(&x.rotation))
}

fn pose(rot: &Matrix3<f64>, pos: &Vector3<f64>) -> Pose {
    let r = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(*rot));
    Pose::from_parts(gl(pos), quat(&r))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::urdf::parse_chain;
    use crate::plant::AnalyticPlant;
    use std::path::Path;

    /// A general 3-DoF chain: a vertical revolute, a revolute about a skew
    /// axis in a rotated frame (gravity loads it), and a prismatic joint along
    /// −x (Rapier's joint x antiparallel to it), every inertial frame rotated
    /// and every tensor with products of inertia.
    const TILTED: &str = r#"<?xml version="1.0"?>
<robot name="tilted">
  <link name="base_link"/>
  <joint name="yaw" type="revolute">
    <parent link="base_link"/> <child link="l1"/>
    <origin xyz="0 0 0.3" rpy="0 0 0"/> <axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="50" velocity="5"/>
  </joint>
  <link name="l1">
    <inertial>
      <origin xyz="0.02 0.01 0.1" rpy="0.3 -0.2 0.5"/> <mass value="2"/>
      <inertia ixx="0.02" ixy="0.001" ixz="-0.002" iyy="0.03" iyz="0.0015" izz="0.015"/>
    </inertial>
  </link>
  <joint name="pitch" type="revolute">
    <parent link="l1"/> <child link="l2"/>
    <origin xyz="0.1 0.05 0.2" rpy="0.2 0.1 -0.3"/> <axis xyz="0.2 1 0.1"/>
    <limit lower="-3" upper="3" effort="50" velocity="5"/>
  </joint>
  <link name="l2">
    <inertial>
      <origin xyz="0.2 0.02 -0.01" rpy="0.1 0.4 -0.2"/> <mass value="1.5"/>
      <inertia ixx="0.004" ixy="-0.0005" ixz="0.0003" iyy="0.02" iyz="0.0002" izz="0.021"/>
    </inertial>
  </link>
  <joint name="slide" type="prismatic">
    <parent link="l2"/> <child link="l3"/>
    <origin xyz="0.4 0 0" rpy="0 0.3 0"/> <axis xyz="-1 0 0"/>
    <limit lower="-0.2" upper="0.2" effort="50" velocity="1"/>
  </joint>
  <link name="l3">
    <inertial>
      <origin xyz="-0.05 0.01 0.02" rpy="0.3 0 0.2"/> <mass value="0.8"/>
      <inertia ixx="0.001" ixy="0.0001" ixz="0" iyy="0.004" iyz="-0.0002" izz="0.0045"/>
    </inertial>
  </link>
  <joint name="tool_mount" type="fixed">
    <parent link="l3"/> <child link="tool"/> <origin xyz="-0.1 0 0.03"/>
  </joint>
  <link name="tool"/>
</robot>"#;

    fn robot(name: &str) -> Model {
        match name {
            "tilted" => Model::new(parse_chain(TILTED).unwrap(), None).unwrap(),
            file => Model::from_urdf(Path::new(&format!("robots/{file}.urdf")), None).unwrap(),
        }
    }

    fn state(q: &[f64], qd: &[f64]) -> JointState {
        JointState {
            q: DVector::from_column_slice(q),
            qd: DVector::from_column_slice(qd),
        }
    }

    /// Configurations per robot, with prismatic coordinates of both signs.
    fn configurations(name: &str) -> Vec<Vec<f64>> {
        match name {
            "scara" => vec![vec![0.0, 0.0], vec![0.7, -1.9], vec![-2.5, 2.2]],
            "rrp" => vec![vec![0.0, 0.0, 0.0], vec![0.4, -0.7, -0.15], vec![-2.0, 2.4, 0.04]],
            _ => vec![vec![0.0, 0.0, 0.0], vec![0.8, -0.6, 0.12], vec![-2.2, 1.3, -0.17]],
        }
    }

    fn max_abs(v: impl IntoIterator<Item = f64>) -> f64 {
        v.into_iter().fold(0.0, |m, x| m.max(x.abs()))
    }

    #[test]
    fn bad_step_parameters_are_errors() {
        let m = robot("scara");
        for dt in [0.0, -1e-3, f64::NAN, f64::INFINITY] {
            let e = EnginePlant::new(&m, dt, 4).err().expect("dt must be rejected");
            assert_eq!(e.field, "engine plant dt", "{e}");
        }
        let e = EnginePlant::new(&m, 1e-3, 0).err().expect("0 substeps rejected");
        assert_eq!(e.field, "engine plant substeps");
        let mut massless = m.clone();
        massless.chain.links[1].inertia.mass = 0.0;
        let e = EnginePlant::new(&massless, 1e-3, 1)
            .err()
            .expect("zero mass rejected");
        assert!(e.field.contains("link2"), "{e}");
        let mut flat = m.clone();
        flat.chain.links[0].inertia.inertia = Matrix3::zeros();
        assert!(EnginePlant::new(&flat, 1e-3, 1).is_err());
    }

    /// Rapier's defaults that would change eq. (1) are set deliberately.
    #[test]
    fn engine_defaults_are_overridden() {
        for name in ["scara", "rrp", "tilted"] {
            let m = robot(name);
            let p = EnginePlant::new(&m, 1e-3, 4).unwrap();
            let urdf: Vec<f64> = m.chain.links.iter().map(|l| l.joint.damping).collect();
            let mb = p.multibody();
            let damping: Vec<f64> = p.dofs.iter().map(|&d| mb.damping()[d]).collect();
            assert_eq!(damping, urdf, "{name}: Rapier's default 0.1 must be replaced");
            assert_eq!(mb.damping().len(), m.dof(), "{name}: fixed root has 0 DoFs");
            let urdf_friction: Vec<f64> = m.chain.links.iter().map(|l| l.joint.friction).collect();
            let friction: Vec<f64> = p.dofs.iter().map(|&d| mb.frictions()[d]).collect();
            assert_eq!(friction, urdf_friction);
            assert!(mb.armature().iter().all(|&a| a == 0.0), "no armature in a URDF");
            for k in 1..=m.dof() {
                let data = &mb.link(p.links[k]).unwrap().joint().data;
                assert!(data.motor_axes.is_empty());
                // The URDF <limit> is the joint's stop, on its one free axis.
                let j = &m.chain.links[k - 1].joint;
                let axis = match j.kind {
                    JointKind::Revolute => JointAxis::AngX,
                    JointKind::Prismatic => JointAxis::LinX,
                };
                match j.stop() {
                    Some([lo, up]) => {
                        let l = data.limits(axis).expect("stop set");
                        assert_eq!((l.min, l.max), (lo, up));
                        assert_eq!(data.limit_axes, axis.into());
                    }
                    None => assert!(data.limit_axes.is_empty()),
                }
                assert!(!data.contacts_enabled);
            }
            for &h in &p.bodies {
                let rb = &p.world.bodies[h];
                assert_eq!(rb.linear_damping(), 0.0);
                assert_eq!(rb.angular_damping(), 0.0);
                assert!(
                    rb.activation().normalized_linear_threshold < 0.0,
                    "can_sleep(false)"
                );
                assert!(rb.colliders().is_empty());
            }
            assert_eq!(p.world.integration_parameters.num_solver_iterations, 1);
            assert_eq!(p.world.integration_parameters.max_ccd_substeps, 0);
        }
    }

    /// Mass, centre of mass and the full tensor (principal moments and axes)
    /// reach Rapier unchanged.
    #[test]
    fn mass_properties_match_the_chain() {
        for name in ["scara", "rrp", "tilted"] {
            let m = robot(name);
            let p = EnginePlant::new(&m, 1e-3, 1).unwrap();
            for k in 1..=m.dof() {
                let i = &m.chain.links[k - 1].inertia;
                let mp = p.world.bodies[p.bodies[k]].mass_properties().local_mprops;
                assert!(
                    (mp.mass() - i.mass).abs() < 1e-14 * i.mass,
                    "{name} body {k} mass"
                );
                assert!((na(mp.local_com) - i.com).norm() < 1e-15, "{name} body {k} com");
                let t = mp.reconstruct_inertia_matrix();
                let t = Matrix3::from_fn(|r, c| t.col(c)[r]);
                let err = (t - i.inertia).norm() / i.inertia.norm();
                assert!(err < 1e-13, "{name} body {k}: tensor error {err:e}");
            }
        }
    }

    /// (1) After set_state(q) every Rapier body sits at the model's forward
    /// kinematics, and the state reads back exactly.
    #[test]
    fn poses_match_forward_kinematics() {
        for name in ["scara", "rrp", "tilted"] {
            let m = robot(name);
            let mut p = EnginePlant::new(&m, 1e-3, 4).unwrap();
            let mut worst: f64 = 0.0;
            for q in configurations(name) {
                let qd: Vec<f64> = (0..q.len()).map(|i| 0.3 * i as f64 - 0.4).collect();
                p.set_state(&state(&q, &qd));
                let s = p.state();
                assert!(max_abs((&s.q - DVector::from_column_slice(&q)).iter().copied()) < 1e-15);
                assert_eq!(s.qd.as_slice(), qd.as_slice());
                let fk = body_poses::<f64>(&m.chain, &q);
                for b in 0..=m.dof() {
                    let (r, o) = p.body_world_pose(b);
                    worst = worst.max((o - fk.pos[b]).amax()).max((r - fk.rot[b]).amax());
                }
            }
            assert!(worst < 1e-12, "{name}: pose error {worst:e}");
        }
    }

    /// After stepping, the link bodies still sit at the forward kinematics of
    /// the multibody's coordinates (q is read from the multibody).
    #[test]
    fn poses_follow_the_multibody_while_stepping() {
        let m = robot("tilted");
        let mut p = EnginePlant::new(&m, 1e-3, 4).unwrap();
        p.set_state(&state(&[0.3, -0.4, 0.05], &[1.0, -2.0, 0.5]));
        let tau = DVector::from_column_slice(&[0.5, -1.0, 2.0]);
        for _ in 0..200 {
            p.step(&tau, &[]);
        }
        let q = p.state().q;
        let fk = body_poses::<f64>(&m.chain, q.as_slice());
        for b in 0..=m.dof() {
            let (r, o) = p.body_world_pose(b);
            assert!((o - fk.pos[b]).amax() < 1e-12 && (r - fk.rot[b]).amax() < 1e-12);
        }
    }

    /// Before every substep each body holds the load of τ and the external
    /// force at its current pose (computed here independently, in nalgebra),
    /// to within rounding — also when τ changes by only 10⁻¹² of itself, a
    /// change far below any physical one but 500 times the bound under which
    /// a body keeps its load ([`LOAD_ROUNDING`]): skipping unchanged bodies
    /// never leaves a stale load.
    #[test]
    fn held_loads_are_the_current_ones() {
        for name in ["scara", "tilted"] {
            let m = robot(name);
            let n = m.dof();
            let mut p = EnginePlant::new(&m, 1e-3, 4).unwrap();
            let qd: Vec<f64> = (0..n).map(|i| 1.0 - 0.7 * i as f64).collect();
            p.set_state(&state(&configurations(name)[1], &qd));
            let ext = [LinkForce {
                body: n,
                point: Vector3::new(0.1, 0.0, 0.02),
                force: Vector3::new(1.0, -2.0, 0.5),
            }];
            let mut worst: f64 = 0.0;
            for i in 0..40 {
                let tau = DVector::from_fn(n, |k, _| (1.0 + k as f64) * (1.0 + 1e-12 * (i % 3) as f64));
                p.apply_loads(&tau, &ext);
                let mut force = vec![Vector3::zeros(); n + 1];
                let mut torque = vec![Vector3::zeros(); n + 1];
                let com = |b: usize| {
                    let (r, o) = p.body_world_pose(b);
                    o + r * m.chain.links[b - 1].inertia.com
                };
                for k in 1..=n {
                    let (r, o) = p.body_world_pose(k);
                    let j = &m.chain.links[k - 1].joint;
                    let z = r * j.axis.into_inner() * tau[k - 1];
                    match j.kind {
                        JointKind::Revolute => {
                            torque[k] += z;
                            torque[k - 1] -= z;
                        }
                        JointKind::Prismatic => {
                            force[k] += z;
                            torque[k] += (o - com(k)).cross(&z);
                            force[k - 1] -= z;
                            torque[k - 1] -= (o - com(k - 1)).cross(&z);
                        }
                    }
                }
                let (r, o) = p.body_world_pose(n);
                force[n] += ext[0].force;
                torque[n] += (o + r * ext[0].point - com(n)).cross(&ext[0].force);
                for b in 1..=n {
                    let rb = &p.world.bodies[p.bodies[b]];
                    worst = worst
                        .max((na(rb.user_force()) - force[b]).amax())
                        .max((na(rb.user_torque()) - torque[b]).amax());
                }
                p.world.step();
            }
            // τ's 10⁻¹² steps are ≥ 10⁻¹² N·m here; rounding is ~10⁻¹⁵.
            assert!(worst < 1e-13, "{name}: held load off by {worst:e}");
        }
    }

    /// The allocation-free readers give what the owned ones give, into vectors
    /// holding stale values, and the measured q̈ is the change of q̇ over the
    /// step divided by dt.
    #[test]
    fn readers_into_match_the_owned_ones() {
        let m = robot("tilted");
        let dt = 1e-3;
        let mut p = EnginePlant::new(&m, dt, 4).unwrap();
        p.set_state(&state(&[0.3, -0.4, 0.05], &[1.0, -2.0, 0.5]));
        let before = p.state();
        p.step(&DVector::from_column_slice(&[0.5, -1.0, 2.0]), &[]);
        let mut s = state(&[9.0; 3], &[9.0; 3]);
        p.state_into(&mut s);
        assert_eq!(s, p.state());
        let mut qdd = DVector::from_element(3, 9.0);
        p.measured_qdd_into(&mut qdd);
        assert_eq!(qdd, p.measured_qdd());
        let expect = (&s.qd - &before.qd) / dt;
        assert!(
            (&qdd - &expect).amax() < 1e-12 * expect.amax(),
            "{qdd} vs {expect}"
        );
    }

    /// (2) RRP: the model's gravity torque holds the arm still; without it the
    /// quill falls with the model's acceleration.
    #[test]
    fn gravity_torque_holds_and_quill_falls() {
        let m = robot("rrp");
        let q0 = [0.4, -0.7, -0.1];
        let dt = 1e-3;
        let mut p = EnginePlant::new(&m, dt, 4).unwrap();
        p.set_state(&state(&q0, &[0.0; 3]));
        let g = m.gravity_torque(&q0);
        for _ in 0..500 {
            p.step(&g, &[]);
        }
        let s = p.state();
        let drift = max_abs((&s.q - DVector::from_column_slice(&q0)).iter().copied());
        assert!(drift < 1e-12, "held arm drifted {drift:e} in 0.5 s");
        assert!(max_abs(s.qd.iter().copied()) < 1e-12);

        // Zero torque: first step from rest ≈ forward dynamics (−9.81 m/s² on the quill).
        p.set_state(&state(&q0, &[0.0; 3]));
        let zero = DVector::zeros(3);
        p.step(&zero, &[]);
        let fd = m.forward_dynamics(&q0, &[0.0; 3], &zero);
        let a = p.measured_qdd();
        // Implicit quill damping d = 0.5 N·s/m on a ~1 kg quill over the step
        // costs ≈ d·dt/2/m ≈ 2.5e-4 of the acceleration.
        assert!((a[2] - fd[2]).abs() < 5e-4 * fd[2].abs(), "{a} vs {fd}");
        assert!(
            a[0].abs() < 1e-12 && a[1].abs() < 1e-12,
            "gravity leaked into the revolutes"
        );

        // 0.2 s of free fall from the quill's top (0.04 m, stops at −0.25 and
        // 0.05 m) against the RK4 analytic plant (damping included): ≈ 0.2 m,
        // clear of the lower stop.
        let top = [q0[0], q0[1], 0.04];
        let mut ana = AnalyticPlant::new(m.clone(), dt, 4);
        ana.set_state(&state(&top, &[0.0; 3]));
        p.set_state(&state(&top, &[0.0; 3]));
        for _ in 0..200 {
            p.step(&zero, &[]);
            ana.step(&zero, &[]);
        }
        let (e, r) = (p.state(), ana.state());
        let fall = r.q[2] - top[2];
        assert!(
            r.q[2] > -0.25 && fall < -0.15,
            "a real fall, clear of the stop: {}",
            r.q[2]
        );
        // Semi-implicit Euler with h = 0.25 ms: position error ≈ v·h/2 ≈ 4e-4 m here.
        assert!(
            (e.q[2] - r.q[2]).abs() < 2e-3 * fall.abs(),
            "{} vs {}",
            e.q[2],
            r.q[2]
        );
        // Falling on: the quill lands on its lower stop (−0.25 m) and gravity
        // holds it there, within the stop tolerance, without bouncing.
        for _ in 0..400 {
            p.step(&zero, &[]);
        }
        let s = p.state();
        assert!((s.q[2] + 0.25).abs() < 1e-6, "quill at {} m", s.q[2]);
        assert!(s.qd[2].abs() < 1e-6, "quill speed {}", s.qd[2]);
    }

    /// (3) One step from rest under a torque: measured q̈ ≈ M⁻¹(τ − G)
    /// (first order: q moves only O(q̈ dt²) during the step). Measured: 4–5e-6
    /// relative on the undamped robots, 4e-4 on the RRP, whose implicit quill
    /// damping (0.5 N·s/m) already acts within the step.
    #[test]
    fn first_step_acceleration_matches_forward_dynamics() {
        let cases: [(&str, &[f64], &[f64]); 3] = [
            ("scara", &[0.7, -1.9], &[3.0, -1.5]),
            ("rrp", &[0.4, -0.7, -0.15], &[2.0, 1.0, 15.0]),
            ("tilted", &[0.8, -0.6, 0.12], &[1.5, -4.0, 6.0]),
        ];
        for (name, q, tau) in cases {
            let m = robot(name);
            let n = m.dof();
            let tau = DVector::from_column_slice(tau);
            let fd = m.forward_dynamics(q, &vec![0.0; n], &tau);
            let mut p = EnginePlant::new(&m, 1e-3, 4).unwrap();
            p.set_state(&state(q, &vec![0.0; n]));
            p.step(&tau, &[]);
            let err = (p.measured_qdd() - &fd).norm() / fd.norm();
            assert!(
                err < 1e-3,
                "{name}: relative q̈ error {err:e}: {} vs {fd}",
                p.measured_qdd()
            );
        }
    }

    /// A torque on joint k alone moves only what M⁻¹ e_k moves: the reaction on
    /// the parent cancels the couple for every upstream joint, and a prismatic
    /// force pair at one point adds no moment (tilted chain: skew axes).
    #[test]
    fn single_joint_torque_acts_on_that_joint_only() {
        let m = robot("tilted");
        let q = [0.8, -0.6, 0.12];
        // Gravity off so that only the unit torque acts.
        let mut m0 = m.clone();
        m0.gravity = Vector3::zeros();
        let minv = m0.mass_matrix(&q).try_inverse().unwrap();
        let mut p = EnginePlant::new(&m0, 1e-3, 4).unwrap();
        for k in 0..3 {
            let tau = DVector::from_fn(3, |i, _| if i == k { 1.0 } else { 0.0 });
            p.set_state(&state(&q, &[0.0; 3]));
            p.step(&tau, &[]);
            let expect = minv.column(k).into_owned();
            let err = (p.measured_qdd() - &expect).norm() / expect.norm();
            assert!(
                err < 1e-3,
                "joint {}: {err:e}: {} vs {expect}",
                k + 1,
                p.measured_qdd()
            );
        }
    }

    fn energy_loss(m: &Model, seconds: f64) -> f64 {
        let mut p = EnginePlant::new(m, 1e-3, 4).unwrap();
        p.set_state(&state(&[0.3, 0.8], &[2.0, -3.0]));
        let e0 = p.kinetic_energy();
        let zero = DVector::zeros(2);
        for _ in 0..(seconds / 1e-3).round() as usize {
            p.step(&zero, &[]);
        }
        (e0 - p.kinetic_energy()) / e0
    }

    /// (4) Free SCARA motion keeps its kinetic energy (no hidden damping, no
    /// actuation leak); with damping it decays as the analytic plant's does.
    #[test]
    fn free_motion_conserves_energy_and_damping_is_urdf() {
        let m = robot("scara");
        // DESIGN §6: the engine loses 0.69 % of the kinetic energy of free
        // motion in 10 s at 1 ms × 4, i.e. ≈ 0.07 %/s on average, a first-order
        // drift (this motion: a 0.008 % gain after 1 s, a 0.42 % loss after
        // 10 s). 1 s is allowed 0.2 % (3× the average rate) — far below the
        // 44 % that Rapier's default 0.1 N·m·s/rad per joint removes (below).
        let undamped = energy_loss(&m, 1.0);
        assert!(undamped.abs() < 2e-3, "energy drift {undamped:e} in 1 s");

        let mut damped = m.clone();
        for l in &mut damped.chain.links {
            l.joint.damping = 0.1;
        }
        let loss = energy_loss(&damped, 1.0);
        assert!(
            undamped.abs() < loss / 20.0,
            "undamped {undamped:e} vs damped {loss:e}"
        );
        // The same damped motion in the RK4 analytic plant (measured: 1e-4 apart).
        let mut ana = AnalyticPlant::new(damped.clone(), 1e-3, 4);
        ana.set_state(&state(&[0.3, 0.8], &[2.0, -3.0]));
        let e0 = damped.kinetic_energy(&[0.3, 0.8], &[2.0, -3.0]);
        for _ in 0..1000 {
            ana.step(&DVector::zeros(2), &[]);
        }
        let s = ana.state();
        let ana_loss = (e0 - damped.kinetic_energy(s.q.as_slice(), s.qd.as_slice())) / e0;
        assert!(
            (loss - ana_loss).abs() < 2e-3 * ana_loss,
            "engine {loss:e} vs analytic {ana_loss:e}"
        );
    }

    /// Work–energy with actuation on the general chain: Δ(T + V) = ∫ τᵀq̇ dt.
    /// A missing or misplaced reaction would do work nobody accounts for.
    #[test]
    fn joint_torques_do_exactly_their_work() {
        let m = robot("tilted");
        let dt = 1e-3;
        let mut p = EnginePlant::new(&m, dt, 4).unwrap();
        let q0 = [0.3, -0.4, 0.05];
        p.set_state(&state(&q0, &[0.5, -0.5, 0.2]));
        let energy = |p: &EnginePlant| {
            let s = p.state();
            p.kinetic_energy() + m.potential_energy(s.q.as_slice())
        };
        let e0 = energy(&p);
        let mut work = 0.0;
        let mut work_abs = 0.0;
        for i in 0..300 {
            let t = i as f64 * dt;
            let tau = DVector::from_column_slice(&[
                2.0 * (3.0 * t).sin(),
                m.gravity_torque(&q0)[1] + 1.5 * (5.0 * t).cos(),
                m.gravity_torque(&q0)[2] + 3.0 * (4.0 * t).sin(),
            ]);
            let q_before = p.state().q;
            p.step(&tau, &[]);
            // τ is held in joint space over the step, so its work is exactly τᵀΔq.
            let dq = p.state().q - q_before;
            work += tau.dot(&dq);
            work_abs += tau.abs().dot(&dq.abs());
        }
        let mismatch = (energy(&p) - e0 - work).abs();
        // What remains is the integrator's first-order energy error: measured
        // 1.3e-4 of Σ|τ||Δq| at 1 ms × 4 (it shrinks ∝ 1/substeps).
        assert!(
            mismatch < 2e-3 * work_abs,
            "Δ(T+V) − W = {mismatch:e}, Σ|τ||Δq| = {work_abs:e}"
        );
    }

    /// (5) A force at the tool point: first-step q̈ ≈ M⁻¹(Jᵀ F − G), the analytic
    /// plant's mapping of the same force.
    #[test]
    fn tool_force_matches_generalized_force() {
        for (name, q) in [("rrp", [0.4, -0.7, -0.15]), ("tilted", [0.8, -0.6, 0.12])] {
            let m = robot(name);
            let f = [LinkForce {
                body: m.tool.body,
                point: m.tool.offset,
                force: Vector3::new(3.0, -2.0, 5.0),
            }];
            let tau_f = m.generalized_force(&q, &f);
            let fd = m.forward_dynamics(&q, &[0.0; 3], &tau_f);
            let mut p = EnginePlant::new(&m, 1e-3, 4).unwrap();
            p.set_state(&state(&q, &[0.0; 3]));
            p.step(&DVector::zeros(3), &f);
            let err = (p.measured_qdd() - &fd).norm() / fd.norm();
            assert!(err < 1e-3, "{name}: {err:e}: {} vs {fd}", p.measured_qdd());
            // And the force is not left behind for the next step.
            p.set_state(&state(&q, &[0.0; 3]));
            p.step(&DVector::zeros(3), &[]);
            let free = m.forward_dynamics(&q, &[0.0; 3], &DVector::zeros(3));
            assert!((p.measured_qdd() - &free).norm() < 1e-3 * free.norm().max(1.0));
        }
    }
}
