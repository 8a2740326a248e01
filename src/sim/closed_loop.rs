//! The closed loop (DESIGN §4–§5): at each controller period read the plant,
//! measure, compute the torque, hold it over the period, step the plant.
//!
//! ```text
//!   ┌────────────┐  q, q̇, q̈_meas  ┌────────┐  Measurement  ┌────────────┐
//!   │   Plant    │ ─────────────▶ │ Sensor │ ────────────▶ │ Controller │ ◀── p_d(t) … p⃛_d(t)
//!   │ (engine or │                └────────┘               └────────────┘
//!   │  analytic) │ ◀──────── τ held over [t, t + h) ──────────────┘
//!   └────────────┘ ◀──────── disturbances D(t, q, q̇) (plant only)
//! ```

use super::metrics::{DisturbanceBounds, Metrics};
use super::sensor::Sensor;
use super::status::{Divergence, Failure, Monitor, RunStatus};
use super::stops::{StopContact, StopMonitor};
use crate::control::bounds::{self, BoundEstimate, JointRegion, MHat};
use crate::control::{BaselineController, Controller, FiniteTimeController};
use crate::disturbance::Disturbances;
use crate::error::{Error, Result};
use crate::geometry::{ClearanceMonitor, Contact, MinClearance, Scene};
use crate::model::{Model, ik};
use crate::plant::actuator::Actuators;
use crate::plant::{AnalyticPlant, EnginePlant, JointState, Plant};
use crate::scenario::{ControllerKind, PlantKind, Scenario};
use crate::trajectory::Trajectory;
use nalgebra::DVector;

/// Everything a run needs, built and checked from a scenario.
pub struct Setup {
    /// The scenario the set-up was built from (after command-line overrides).
    pub scenario: Scenario,
    /// The plant's own model (true parameters).
    pub plant_model: Model,
    /// The controller's model (scaled, possibly another URDF).
    pub controller_model: Model,
    /// The plant's state at t = 0 (given, or solved by IK from the task offset).
    pub initial: JointState,
    /// The DESIGN §3 bounds of the finite-time law; `None` for the baselines,
    /// which use none.
    pub bounds: Option<BoundEstimate>,
    /// Joint values along the path (IK of the path samples), for the report.
    pub path_joints: Vec<DVector<f64>>,
    /// The scenario's disturbances, resolved on the plant's model.
    pub disturbances: Disturbances,
    /// The plant's collision shapes and the obstacles (`geometry`).
    pub scene: Scene,
    /// Set-up warnings about the geometry (meshes that cannot be read).
    pub geometry_warnings: Vec<String>,
}

/// Sample the path densely enough for IK continuation and the bound region.
const PATH_SAMPLES: usize = 400;

impl Setup {
    /// Build and check everything a run needs from `scenario`: the plant's
    /// model (with its armature), the controller's (with its scales), the initial state, the
    /// disturbances, the geometry scene and, for the finite-time law, the
    /// DESIGN §3 bound estimate. Every refusal is a named [`Error`].
    pub fn new(scenario: &Scenario) -> Result<Setup> {
        let sc = scenario.clone();
        let mut plant_model = Model::from_urdf(&sc.plant.urdf, sc.plant.tool.as_deref())?;
        set_armature(&mut plant_model, &sc.plant.armature)?;
        let disturbances = Disturbances::new(&sc.disturbances, &plant_model, sc.seed)?;
        let ctrl_urdf = sc.model.urdf.clone().unwrap_or_else(|| sc.plant.urdf.clone());
        let base = Model::from_urdf(&ctrl_urdf, sc.plant.tool.as_deref())?;
        let mut controller_model = base.clone();
        controller_model.chain = base.chain.scaled(&sc.model.scale);
        controller_model.tool.offset *= sc.model.scale.length;
        let n = plant_model.dof();
        if controller_model.dof() != n {
            return Err(Error::new(
                "model.urdf",
                format!(
                    "the controller's robot has {}, the plant's {n}",
                    crate::error::count(controller_model.dof(), "joint")
                ),
                "use a controller URDF of the same robot",
            ));
        }
        sc.plant.actuator.validate(n)?;
        if sc.plant.actuator.anti_windup_time.is_some() && sc.controller.kind() != ControllerKind::FiniteTime
        {
            return Err(Error::new(
                "plant.actuator.anti_windup_time",
                format!(
                    "anti-windup acts on the finite-time law's integrated torque v, but the controller is {}",
                    sc.controller.kind().name()
                ),
                "remove anti_windup_time (the baselines integrate nothing), or use kind = \"finite_time\"",
            ));
        }
        let m = plant_model.task_dim();
        if sc.trajectory.dim() != m {
            return Err(Error::new(
                "trajectory",
                format!(
                    "the path has {} coordinates, the robot's task space {m}",
                    sc.trajectory.dim()
                ),
                format!(
                    "give {m}-dimensional points ({})",
                    if m == 2 { "x, y" } else { "x, y, z" }
                ),
            ));
        }
        let joint_vec = |name: &str, v: &Option<Vec<f64>>| -> Result<Option<Vec<f64>>> {
            match v {
                Some(v) if v.len() != n => Err(Error::new(
                    name,
                    format!(
                        "{} for {}",
                        crate::error::count(v.len(), "value"),
                        crate::error::count(n, "joint")
                    ),
                    format!("give {n} values"),
                )),
                other => Ok(other.clone()),
            }
        };
        let seed = joint_vec("initial.q_seed", &sc.initial.q_seed)?.unwrap_or_else(|| {
            plant_model
                .chain
                .links
                .iter()
                .map(|l| {
                    if l.joint.kind == crate::model::JointKind::Revolute {
                        0.3
                    } else {
                        0.0
                    }
                })
                .collect()
        });
        // The path in joint space, by IK continuation along it (the plant's
        // geometry: a path the real arm cannot reach is refused before the run).
        let path_joints = path_in_joint_space(&plant_model, &sc.trajectory, sc.duration, &seed)?;
        check_path_clear_of_stops(&plant_model, &path_joints, sc.duration)?;
        let q0 = match (&sc.initial.q, &sc.initial.task_offset) {
            (Some(_), _) => DVector::from_vec(joint_vec("initial.q", &sc.initial.q)?.expect("given")),
            (None, Some(off)) => {
                if off.len() != m {
                    return Err(Error::new(
                        "initial.task_offset",
                        format!("{} values, the task has {m}", off.len()),
                        format!("give {m} values (m)"),
                    ));
                }
                let target = sc.trajectory.at(0.0).p + DVector::from_column_slice(off);
                ik::solve(&plant_model, &target, path_joints[0].as_slice(), 1e-10).map_err(|res| {
                    Error::new(
                        "initial.task_offset",
                        format!(
                            "the start point {} m is out of reach (IK residual {res:.3e} m)",
                            point(target.as_slice())
                        ),
                        "use a smaller offset, or give initial.q",
                    )
                })?
            }
            (None, None) => unreachable!("validated"),
        };
        check_limits(&plant_model, q0.as_slice(), "initial state")?;
        // Collision geometry: the desired path's IK poses and the initial
        // pose must clear the obstacles and the arm itself (`geometry`).
        let (collisions, geometry_warnings) =
            crate::model::urdf::load_collisions(&sc.plant.urdf, &plant_model.chain)?;
        let scene = Scene::new(&plant_model, &collisions, &sc.obstacles)?;
        let times: Vec<f64> = (0..path_joints.len())
            .map(|i| sc.duration * i as f64 / (path_joints.len() - 1).max(1) as f64)
            .collect();
        scene.check_path(&plant_model, &times, &path_joints)?;
        if let Some(c) = scene.clearance(&plant_model, q0.as_slice())
            && c.distance <= 0.0
        {
            return Err(Error::new(
                "initial",
                format!("the initial pose collides: {}", c.pair),
                "start the arm clear of the obstacles",
            ));
        }
        let qd0 = DVector::from_vec(joint_vec("initial.qd", &sc.initial.qd)?.unwrap_or_else(|| vec![0.0; n]));
        let initial = JointState {
            q: q0.clone(),
            qd: qd0,
        };
        let bounds = if sc.controller.kind() == ControllerKind::FiniteTime {
            Some(finite_time_bounds(&sc, &controller_model, &path_joints, &q0)?)
        } else {
            None
        };
        Ok(Setup {
            scenario: sc,
            plant_model,
            controller_model,
            initial,
            bounds,
            path_joints,
            disturbances,
            scene,
            geometry_warnings,
        })
    }

    /// The controller of the scenario, by `controller.kind`.
    pub fn controller(&self) -> Result<Box<dyn Controller>> {
        if let Some(gains) = self.scenario.controller.baseline_gains() {
            return Ok(Box::new(BaselineController::new(
                self.controller_model.clone(),
                gains,
            )));
        }
        let config = self.scenario.finite_time_config()?;
        let bounds = self.bounds.clone().ok_or_else(|| {
            Error::new(
                "controller.kind",
                "this setup was built for a baseline, so it has no bound estimate for the finite-time law",
                "build the Setup from the scenario with kind = \"finite_time\"",
            )
        })?;
        let alpha1 = self.disturbances.rate_bound();
        let mut law = FiniteTimeController::new(self.controller_model.clone(), config, bounds, alpha1);
        if let Some(tt) = self.scenario.plant.actuator.anti_windup_time {
            law.set_anti_windup(tt);
        }
        Ok(Box::new(law))
    }

    /// The plant of the scenario (or of `kind`), at the initial state.
    pub fn plant(&self, kind: PlantKind) -> Result<Box<dyn Plant>> {
        let p = &self.scenario.plant;
        let mut plant: Box<dyn Plant> = match kind {
            PlantKind::Engine => Box::new(EnginePlant::new(&self.plant_model, p.dt, p.substeps)?),
            PlantKind::Analytic => Box::new(AnalyticPlant::new(self.plant_model.clone(), p.dt, p.substeps)),
        };
        plant.set_state(&self.initial);
        Ok(plant)
    }
}

/// The bound estimate of the finite-time law over the joint region (DESIGN
/// §3), and the checks that refuse a run it cannot guarantee: ρ < 1 (eq. 10)
/// and the nominal chain's convergence for α < 1 (DESIGN §4).
fn finite_time_bounds(
    sc: &Scenario,
    controller_model: &Model,
    path_joints: &[DVector<f64>],
    q0: &DVector<f64>,
) -> Result<BoundEstimate> {
    let n = controller_model.dof();
    // The joint region of the bound estimate (DESIGN §3).
    let b = &sc.bounds;
    let region = match (&b.region_lower, &b.region_upper) {
        (Some(lo), Some(up)) => {
            if lo.len() != n || up.len() != n || lo.iter().zip(up).any(|(l, u)| l > u) {
                return Err(Error::new(
                    "bounds.region_lower/region_upper",
                    format!("need {n} values each, lower ≤ upper"),
                    "fix the region box",
                ));
            }
            JointRegion {
                lower: lo.clone(),
                upper: up.clone(),
            }
        }
        _ => {
            let mut pts = path_joints.to_vec();
            pts.push(q0.clone());
            JointRegion::around(&pts, b.margin)
        }
    };
    let config = sc.finite_time_config()?;
    if let MHat::DampedTaskInertia { eps_d } = config.m_hat {
        // ε_d = 0 inverts J M⁻¹ Jᵀ itself: refuse it where the run's own
        // joint values (start and path) make J singular.
        let mut pts = path_joints.to_vec();
        pts.push(q0.clone());
        bounds::check_task_inertia_invertible(controller_model, &pts, eps_d)?;
    }
    let mut est = bounds::estimate(controller_model, &region, b.samples, b.safety, config.m_hat)?;
    apply_overrides(&mut est, sc);
    if est.rho >= 1.0 || est.rho.is_nan() {
        // A model that double precision cannot invert is the URDF's fault,
        // not the bounds': say so before blaming the region.
        check_conditioning(controller_model, q0.as_slice(), sc)?;
        return Err(Error::new(
            "bounds.rho",
            format!(
                "ρ = {:.4} ≥ 1 over the joint region (λ = {:.4e}, Λ = {:.4e} of J M⁻¹ Jᵀ with safety {}): eq. (10) cannot hold",
                est.rho, est.lambda, est.lambda_cap, b.safety
            ),
            "the region comes too close to a singularity or the mismatch (bounds.safety) is too large: keep the path away from det J = 0, lower bounds.safety, or choose m_hat = { damped_task_inertia = { eps_d = 0.01 } }",
        ));
    }
    let gains = config.gains;
    // The error dynamics' fastest pole is at least k3/3 (1/s) (k3 is the sum
    // of the three poles): a pole faster than the control rate 1/h cannot be
    // realised by a law sampled at h, whatever α (DESIGN §8).
    let h = sc.plant.dt;
    if gains.k3 / 3.0 * h >= 1.0 {
        return Err(Error::new(
            "controller.poles / k1, k2, k3",
            format!(
                "the error dynamics' poles (k3 = {}, so at least one pole of {} 1/s) are faster than the control rate 1/h = {} 1/s: the sampled law cannot follow them",
                gains.k3,
                gains.k3 / 3.0,
                1.0 / h
            ),
            format!(
                "choose poles well below 1/h = {} 1/s (poles = 8 needs h ≤ 0.125 s, and works best at h ≤ 1e-3 s), or shorten plant.dt",
                1.0 / h
            ),
        ));
    }
    if gains.alpha < 1.0 {
        // The chain is homogeneous: whether it converges does not depend on the
        // size of the initial error, so one start (5 cm) decides.
        let check = gains.check_chain_memo(0.05, 8.0);
        if !check.converged {
            return Err(Error::new(
                "controller.alpha",
                format!(
                    "with k1 = {}, k2 = {}, k3 = {} the nominal chain e⃛ = w does not converge for α = {}{} (checked numerically, DESIGN §4)",
                    gains.k1,
                    gains.k2,
                    gains.k3,
                    gains.alpha,
                    if check.growing {
                        ": it oscillates with growing amplitude"
                    } else {
                        ""
                    }
                ),
                "raise α towards 1 (0.9 works with a triple pole)",
            ));
        }
    }
    Ok(est)
}

/// Condition number of M(q) beyond which double precision leaves too few
/// digits for the bound estimate's eigenvalues of J M⁻¹ Jᵀ (of 16).
const MAX_MASS_CONDITION: f64 = 1e12;

/// Refuse a controller model whose mass matrix at `q` is numerically
/// singular (e.g. a link mass of 1e300 kg beside one of 2 kg), naming the
/// heaviest link of its URDF.
fn check_conditioning(model: &Model, q: &[f64], sc: &Scenario) -> Result<()> {
    let ev = model.mass_matrix(q).symmetric_eigen().eigenvalues;
    let (lo, hi) = ev
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(lo, hi), &v| (lo.min(v), hi.max(v)));
    let cond = hi / lo;
    if lo > 0.0 && cond.is_finite() && cond <= MAX_MASS_CONDITION {
        return Ok(());
    }
    let heaviest = model
        .chain
        .links
        .iter()
        .max_by(|a, b| a.inertia.mass.total_cmp(&b.inertia.mass))
        .expect("a robot has links");
    let urdf = sc.model.urdf.as_ref().unwrap_or(&sc.plant.urdf);
    Err(Error::new(
        format!("link \"{}\" <inertial><mass>", heaviest.name),
        format!(
            "the mass matrix M(q0) of {} is numerically singular (eigenvalues {lo:.3e} to {hi:.3e}; its heaviest link weighs {:e} kg in the URDF): the bound estimate cannot invert it",
            urdf.display(),
            heaviest.inertia.mass / sc.model.scale.mass
        ),
        "check the URDF's masses and inertias (kg, kg·m²): their ratios must stay well below 1e12",
    )
    .in_file(urdf))
}

fn apply_overrides(est: &mut BoundEstimate, sc: &Scenario) {
    let b = &sc.bounds;
    if let Some(v) = b.mu {
        est.mu = v;
    }
    if let Some(v) = b.rho {
        est.rho = v;
    }
    if let Some(v) = b.lambda_max {
        est.lambda_max = v;
    }
    if let Some(v) = b.c3 {
        est.c3 = v;
    }
    if let Some(v) = b.c4 {
        est.c4_dyn = v;
        est.c4_kin = 0.0;
    }
    if let Some(v) = b.c5 {
        est.c5_dyn = v;
        est.c5_kin = 0.0;
    }
    if let Some(v) = b.c6 {
        est.c6 = v;
    }
}

/// The scenario's `[plant] armature` (kg·m² | kg per joint) on the plant's
/// model; the controller's model is built apart and keeps 0.
fn set_armature(plant_model: &mut Model, armature: &Option<Vec<f64>>) -> Result<()> {
    let Some(a) = armature else { return Ok(()) };
    let n = plant_model.dof();
    if a.len() != n {
        return Err(Error::new(
            "plant.armature",
            format!("{} values for a robot with {n} joints", a.len()),
            format!("give one armature per joint ({n}), kg·m² for a revolute joint, kg for a prismatic one"),
        ));
    }
    if let Some(bad) = a.iter().find(|x| !(x.is_finite() && **x >= 0.0)) {
        return Err(Error::new(
            "plant.armature",
            format!("{bad} is not a finite number ≥ 0"),
            "give the reflected rotor inertia, ≥ 0 (0 = none)",
        ));
    }
    for (l, &v) in plant_model.chain.links.iter_mut().zip(a) {
        l.joint.armature = v;
    }
    Ok(())
}

fn check_limits(model: &Model, q: &[f64], what: &str) -> Result<()> {
    for (i, l) in model.chain.links.iter().enumerate() {
        if q[i] < l.joint.lower - 1e-9 || q[i] > l.joint.upper + 1e-9 {
            return Err(Error::new(
                what,
                format!(
                    "joint \"{}\" at {:.4} is outside its URDF limits [{}, {}]",
                    l.joint.name, q[i], l.joint.lower, l.joint.upper
                ),
                "move the path or the initial state inside the joint limits",
            ));
        }
    }
    Ok(())
}

/// A point for messages, each coordinate rounded to the micrometre:
/// "(0.45, 0.25)", not "[0.44999999999999996, 0.25]".
fn point(p: &[f64]) -> String {
    let c: Vec<String> = p.iter().map(|v| format!("{}", (v * 1e6).round() / 1e6)).collect();
    format!("({})", c.join(", "))
}

/// A path that needs a joint at one of its stops cannot be tracked by the
/// plant, which has real stops (`sim::stops`): the arm would sit against the
/// stop, and every such contact fails the run. Refuse it at set-up, with the
/// joint and the time, instead of failing the run later.
fn check_path_clear_of_stops(model: &Model, path: &[DVector<f64>], duration: f64) -> Result<()> {
    for (i, q) in path.iter().enumerate() {
        for (k, l) in model.chain.links.iter().enumerate() {
            let (lo, up) = (l.joint.lower, l.joint.upper);
            let side = if q[k] <= lo + super::stops::AT_STOP {
                Some(("lower", lo))
            } else if q[k] >= up - super::stops::AT_STOP {
                Some(("upper", up))
            } else {
                None
            };
            if let Some((side, limit)) = side {
                let t = duration * i as f64 / (path.len() - 1).max(1) as f64;
                return Err(Error::new(
                    "trajectory",
                    format!(
                        "at t = {t:.3} s the path needs joint \"{}\" at its {side} stop ({limit}): the plant's stops would hold the arm there",
                        l.joint.name
                    ),
                    "move or shrink the path so every point keeps each joint inside its URDF limits",
                ));
            }
        }
    }
    Ok(())
}

/// IK of the path at `PATH_SAMPLES` times over [0, duration], each from the
/// previous solution; an unreachable point is an error naming its time.
pub fn path_in_joint_space(
    model: &Model,
    traj: &Trajectory,
    duration: f64,
    seed: &[f64],
) -> Result<Vec<DVector<f64>>> {
    let mut out = Vec::with_capacity(PATH_SAMPLES);
    let mut q = seed.to_vec();
    for i in 0..PATH_SAMPLES {
        let t = duration * i as f64 / (PATH_SAMPLES - 1) as f64;
        let target = traj.at(t).p;
        let sol = ik::solve(model, &target, &q, 1e-9).map_err(|res| {
            Error::new(
                "trajectory",
                format!(
                    "the path leaves the workspace of robot \"{}\": at t = {t:.3} s the point {} m is out of reach (closest IK residual {res:.3e} m)",
                    model.chain.name,
                    point(target.as_slice())
                ),
                "move or shrink the path so every point is reachable within the joint limits",
            )
        })?;
        q = sol.iter().copied().collect();
        out.push(sol);
    }
    Ok(out)
}

/// One logged control instant. q, q̇, q̈ are the plant's true values (q̈ its
/// finite difference of q̇ over the last step); the `_meas` fields are what the
/// sensor gave the controller. A new field reaches log.csv by one line in
/// `report::run_report`'s column table, and the verdict through `Monitor::push`.
#[derive(Debug, Clone, PartialEq)]
pub struct LogRow {
    /// Time of the control instant (s).
    pub t: f64,
    /// True joint positions q (rad | m).
    pub q: DVector<f64>,
    /// True joint velocities q̇ (rad/s | m/s).
    pub qd: DVector<f64>,
    /// True joint accelerations q̈ (rad/s² | m/s²), the finite difference of q̇.
    pub qdd: DVector<f64>,
    /// Measured q given to the controller (rad | m).
    pub q_meas: DVector<f64>,
    /// Measured q̇ (rad/s | m/s).
    pub qd_meas: DVector<f64>,
    /// Measured q̈ (rad/s² | m/s²).
    pub qdd_meas: DVector<f64>,
    /// The stated disturbance bounds at the measurement: α0 ≥ ‖D‖ (reported),
    /// α1 ≥ ‖Ḋ‖ (what the controller used), joint space (N·m, N·m/s).
    pub alpha0: f64,
    /// α1 ≥ ‖Ḋ‖ (N·m/s), the bound the controller used in W of eq. (9).
    pub alpha1: f64,
    /// The true ‖D‖ of the disturbance forces and friction at the true state (N·m).
    pub d_norm: f64,
    /// True task position f(q) and error f(q) − p_d (plant kinematics, true q).
    pub p: DVector<f64>,
    /// Desired task position p_d(t) (m, world frame).
    pub pd: DVector<f64>,
    /// Task error e = f(q) − p_d (m), eq. (2).
    pub e: DVector<f64>,
    /// The controller's sliding variable ([`crate::control::ControlOutput::s`]): s of
    /// DESIGN §4 (m/s²) for the finite-time law, σ = ė + Λ e (m/s) for the
    /// sliding-mode and super-twisting baselines, zeros otherwise.
    pub s: DVector<f64>,
    /// The torque applied to the joints over [t, t + h) (N·m | N): the
    /// command after the drives (`plant::actuator`); the metrics use this one.
    pub tau: DVector<f64>,
    /// The controller's command (N·m | N).
    pub tau_cmd: DVector<f64>,
    /// Switching gain γ (m/s³, DESIGN §4); 0 for controllers without one.
    pub gamma: f64,
    /// The smallest distance between watched shapes at the true q (m; +∞
    /// when none are watched; 0 = contact).
    pub clearance: f64,
}

/// Where the loop sends each control instant as it goes (the streamed
/// log.csv, plot traces, a recorder in tests): nothing is kept by the loop
/// itself, so memory does not grow with the duration.
pub trait RowSink {
    /// Take one control instant; an error (e.g. writing log.csv) stops the run.
    fn row(&mut self, r: &LogRow) -> Result<()>;
}

/// A sink that keeps nothing (sweeps, gain searches).
pub struct Discard;

impl RowSink for Discard {
    fn row(&mut self, _: &LogRow) -> Result<()> {
        Ok(())
    }
}

/// A sink that keeps every row in memory: for tests and short diagnostic
/// runs only (its memory grows with the duration).
#[derive(Debug, Clone, Default)]
pub struct Recorder {
    /// Every row received, in time order.
    pub rows: Vec<LogRow>,
}

impl RowSink for Recorder {
    fn row(&mut self, r: &LogRow) -> Result<()> {
        self.rows.push(r.clone());
        Ok(())
    }
}

/// Two sinks fed the same rows.
impl<A: RowSink, B: RowSink> RowSink for (A, B) {
    fn row(&mut self, r: &LogRow) -> Result<()> {
        self.0.row(r)?;
        self.1.row(r)
    }
}

/// The outcome of a closed-loop run: what was run, its metrics and its one
/// verdict, computed online while it ran.
#[derive(Debug, Clone)]
pub struct Run {
    /// Every joint-stop contact of the run (`sim::stops`), by start time.
    pub stops: Vec<StopContact>,
    /// Every contact of a watched shape pair (`geometry`), by start time.
    pub contacts: Vec<Contact>,
    /// The smallest clearance of the run and its pair (None: no shapes watched).
    pub min_clearance: Option<MinClearance>,
    /// The plant the run ran on.
    pub plant: PlantKind,
    /// The controller's name ([`Controller::name`]).
    pub controller: String,
    /// The controller's configuration, as printed.
    pub description: Vec<(String, String)>,
    /// Error, torque and timing metrics computed online (`sim::metrics`).
    pub metrics: Metrics,
    /// The run's one verdict (DESIGN §5): ok, or the ways it failed.
    pub status: RunStatus,
    /// The largest stated bounds and true ‖D‖ over the run (N·m, N·m/s).
    pub disturbance_bounds: DisturbanceBounds,
    /// Control instants run (rows of a full log).
    pub rows: usize,
}

/// A recorded run (tests, hand-made logs): its rows and why the loop
/// stopped early, if it did.
#[derive(Debug, Clone, Default)]
pub struct RunLog {
    /// Every control instant, in time order.
    pub rows: Vec<LogRow>,
    /// Why the loop stopped early, if it did (divergence, a stop contact, …).
    pub stop: Option<Failure>,
    /// The joint-stop contacts and shape contacts the run recorded, and its
    /// smallest clearance.
    pub stops: Vec<StopContact>,
    /// Every contact of a watched shape pair (`geometry`).
    pub contacts: Vec<Contact>,
    /// The smallest clearance of the run and its pair.
    pub min_clearance: Option<MinClearance>,
}

impl Run {
    /// The run a recorded log describes (hand-made logs in tests, replays),
    /// judged by the same [`Monitor`] the loop runs online.
    pub fn replay(setup: &Setup, log: &RunLog) -> Result<Run> {
        let mut monitor = Monitor::new(setup);
        for r in &log.rows {
            monitor.push(r);
        }
        let (metrics, status) = monitor.finish(log.stop.clone(), &log.stops, &log.contacts);
        let controller = setup.controller()?;
        Ok(Run {
            stops: log.stops.clone(),
            contacts: log.contacts.clone(),
            min_clearance: log.min_clearance.clone(),
            plant: setup.scenario.plant.kind,
            controller: controller.name(),
            description: controller.describe(),
            metrics,
            status,
            disturbance_bounds: monitor.disturbance_bounds(),
            rows: log.rows.len(),
        })
    }
}

impl RunLog {
    /// The first joint-stop contact or shape contact of the run, as the
    /// status states it, for the tables that read `failure` (compare,
    /// sweeps) until they read the run's status: a run that hit its stop or
    /// an obstacle never counts as ok there either.
    pub fn limit_failure(&self) -> Option<String> {
        use super::status::Failure;
        let stop = self.stops.first().cloned().map(Failure::JointStop);
        let contact = self.contacts.first().cloned().map(Failure::Contact);
        stop.or(contact).map(|f| f.to_string())
    }
}

/// ‖e‖ beyond which a run is declared diverged (m): no arm here is 10 m long.
pub const DIVERGED_ERROR: f64 = 10.0;

/// Control instants of a run of `sc` (t = 0, h, …, duration).
pub fn instants(sc: &Scenario) -> usize {
    (sc.duration / sc.plant.dt).round() as usize + 1
}

/// Run the scenario's loop on `plant` with `controller`, sending every
/// control instant to `sink`; `progress` is called with the fraction done
/// now and then. Errors are the sink's (e.g. the disk filled up).
pub fn run(
    setup: &Setup,
    plant: &mut dyn Plant,
    controller: &mut dyn Controller,
    kind: PlantKind,
    sink: &mut dyn RowSink,
    progress: &mut dyn FnMut(f64),
) -> Result<Run> {
    let sc = &setup.scenario;
    let h = sc.plant.dt;
    let steps = instants(sc) - 1;
    let mut sensor = Sensor::new(&sc.sensor, &setup.plant_model, sc.seed);
    let dist = &setup.disturbances;
    let mut monitor = Monitor::new(setup);
    let mut stop = None;
    let mut rows = 0;
    let mut stops = StopMonitor::new(&setup.plant_model, h);
    let mut clearance = ClearanceMonitor::new(setup.scene.clone(), h);
    let mut drives = Actuators::new(
        &setup.plant_model,
        sc.plant.actuator_limits,
        &sc.plant.actuator,
        h,
    );
    let report_every = (steps / 100).max(1);
    for k in 0..=steps {
        let t = k as f64 * h;
        let state = plant.state();
        if !state.q.iter().chain(state.qd.iter()).all(|v| v.is_finite()) {
            stop = Some(Failure::Diverged {
                t,
                cause: Divergence::NonFiniteState,
            });
            break;
        }
        let meas = sensor.measure(plant, &state);
        let reference = sc.trajectory.at(t);
        let out = controller.update(t, &meas, &reference);
        let tau_applied = drives.apply(&out.tau);
        controller.applied_torque(&out.tau, &tau_applied);
        // The true task position and error, from the plant's own kinematics and
        // state (the controller's `out.e` is its view through the sensor and its model).
        let p_true = setup.plant_model.task_position(state.q.as_slice());
        let e_true = &p_true - &reference.p;
        let e_norm = e_true.norm();
        let (alpha0, alpha1) = dist.bounds(t, &meas);
        let (tau_d, forces) = dist.at(t, &state);
        let d_norm = (&tau_d + setup.plant_model.generalized_force(state.q.as_slice(), &forces)).norm();
        // ── The plant's physical limits, checked on the true state ──
        // Collision geometry: clearance and contacts, detection only (`geometry`).
        let min_clearance = clearance.observe(&setup.plant_model, t, state.q.as_slice());
        // Joint stops: every contact is recorded; a plant without stops
        // (analytic) ends the run at the first crossing, once this instant
        // is logged (`sim::stops`).
        let crossed = stops
            .observe(t, state.q.as_slice())
            .filter(|_| !plant.has_joint_stops());
        // ── end of the physical-limit checks ──
        let row = LogRow {
            t,
            q: state.q.clone(),
            qd: state.qd.clone(),
            qdd: plant.measured_qdd(),
            q_meas: meas.q.clone(),
            qd_meas: meas.qd.clone(),
            qdd_meas: meas.qdd.clone(),
            alpha0,
            alpha1,
            d_norm,
            p: p_true,
            pd: reference.p.clone(),
            e: e_true,
            s: out.s.clone(),
            tau: tau_applied.clone(),
            tau_cmd: out.tau.clone(),
            gamma: out.gamma,
            clearance: min_clearance,
        };
        monitor.push(&row);
        sink.row(&row)?;
        rows += 1;
        if let Some(joint) = crossed {
            stops.stop_run_at(&joint);
            break;
        }
        if !out.tau.iter().all(|v| v.is_finite()) {
            stop = Some(Failure::Diverged {
                t,
                cause: Divergence::NonFiniteTorque {
                    fault: controller.fault(),
                },
            });
            break;
        }
        if e_norm >= DIVERGED_ERROR || e_norm.is_nan() {
            stop = Some(Failure::Diverged {
                t,
                cause: Divergence::ErrorBeyond { error: e_norm },
            });
            break;
        }
        if k == steps {
            break;
        }
        dist.apply_payloads(t, plant);
        plant.step(&(&tau_applied + tau_d), &forces);
        if k % report_every == 0 {
            progress(k as f64 / steps as f64);
        }
    }
    progress(1.0);
    let (contacts, min_clearance) = clearance.finish();
    let stops = stops.finish();
    let (metrics, status) = monitor.finish(stop, &stops, &contacts);
    Ok(Run {
        stops,
        contacts,
        min_clearance,
        plant: kind,
        controller: controller.name(),
        description: controller.describe(),
        metrics,
        status,
        disturbance_bounds: monitor.disturbance_bounds(),
        rows,
    })
}

/// Set up and run a scenario on its own plant kind, silently, keeping no
/// rows: the entry point for comparisons, sweeps and tests of the verdict.
pub fn simulate(sc: &Scenario) -> Result<(Setup, Run)> {
    simulate_with(sc, &mut Discard, &mut |_| {})
}

/// [`simulate`] sending each row to `sink`, with a progress callback (fraction done).
pub fn simulate_with(
    sc: &Scenario,
    sink: &mut dyn RowSink,
    progress: &mut dyn FnMut(f64),
) -> Result<(Setup, Run)> {
    let setup = Setup::new(sc)?;
    let run = run_setup(&setup, sink, progress)?;
    Ok((setup, run))
}

/// Run a built setup on its scenario's plant kind.
pub fn run_setup(setup: &Setup, sink: &mut dyn RowSink, progress: &mut dyn FnMut(f64)) -> Result<Run> {
    let kind = setup.scenario.plant.kind;
    let mut plant = setup.plant(kind)?;
    let mut controller = setup.controller()?;
    run(setup, plant.as_mut(), controller.as_mut(), kind, sink, progress)
}

/// [`simulate`], keeping every row (tests; memory grows with the duration).
pub fn record(sc: &Scenario) -> Result<(Setup, Run, RunLog)> {
    let mut rec = Recorder::default();
    let (setup, run) = simulate_with(sc, &mut rec, &mut |_| {})?;
    let stop = run.status.divergence().cloned();
    let log = RunLog {
        rows: rec.rows,
        stop,
        stops: run.stops.clone(),
        contacts: run.contacts.clone(),
        min_clearance: run.min_clearance.clone(),
    };
    Ok((setup, run, log))
}
