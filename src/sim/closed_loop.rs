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

use super::sensor::Sensor;
use crate::control::bounds::{self, BoundEstimate, JointRegion};
use crate::control::{BaselineController, Controller, FiniteTimeController};
use crate::disturbance::Disturbances;
use crate::error::{Error, Result};
use crate::model::{Model, ik};
use crate::plant::{AnalyticPlant, EnginePlant, JointState, Plant};
use crate::scenario::{ControllerKind, PlantKind, Scenario};
use crate::trajectory::Trajectory;
use nalgebra::DVector;

/// Everything a run needs, built and checked from a scenario.
pub struct Setup {
    pub scenario: Scenario,
    /// The plant's own model (true parameters).
    pub plant_model: Model,
    /// The controller's model (scaled, possibly another URDF).
    pub controller_model: Model,
    pub initial: JointState,
    /// The DESIGN §3 bounds of the finite-time law; `None` for the baselines,
    /// which use none.
    pub bounds: Option<BoundEstimate>,
    /// Joint values along the path (IK of the path samples), for the report.
    pub path_joints: Vec<DVector<f64>>,
    /// The scenario's disturbances, resolved on the plant's model.
    pub disturbances: Disturbances,
}

/// Sample the path densely enough for IK continuation and the bound region.
const PATH_SAMPLES: usize = 400;

impl Setup {
    pub fn new(scenario: &Scenario) -> Result<Setup> {
        let sc = scenario.clone();
        let plant_model = Model::from_urdf(&sc.plant.urdf, sc.plant.tool.as_deref())?;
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
                    "the controller's robot has {} joints, the plant's {n}",
                    controller_model.dof()
                ),
                "use a controller URDF of the same robot",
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
                    format!("{} values for {n} joints", v.len()),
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
                            "the start point {:?} m is out of reach (IK residual {res:.3e} m)",
                            target.as_slice()
                        ),
                        "use a smaller offset, or give initial.q",
                    )
                })?
            }
            (None, None) => unreachable!("validated"),
        };
        check_limits(&plant_model, q0.as_slice(), "initial state")?;
        let qd0 = DVector::from_vec(joint_vec("initial.qd", &sc.initial.qd)?.unwrap_or_else(|| vec![0.0; n]));
        let initial = JointState {
            q: q0.clone(),
            qd: qd0,
        };
        let bounds = if sc.controller.kind == ControllerKind::FiniteTime {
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
        })
    }

    /// The controller of the scenario, by `controller.kind`.
    pub fn controller(&self) -> Result<Box<dyn Controller>> {
        if let Some(gains) = self.scenario.controller.baseline_gains()? {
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
        Ok(Box::new(FiniteTimeController::new(
            self.controller_model.clone(),
            config,
            bounds,
            alpha1,
        )))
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
    let mut est = bounds::estimate(
        controller_model,
        &region,
        b.samples,
        b.safety,
        config.m_hat.kind(),
    );
    apply_overrides(&mut est, sc);
    if est.rho >= 1.0 || est.rho.is_nan() {
        return Err(Error::new(
            "bounds.rho",
            format!(
                "ρ = {:.4} ≥ 1 over the joint region (λ = {:.4e}, Λ = {:.4e} of J M⁻¹ Jᵀ with safety {}): eq. (10) cannot hold",
                est.rho, est.lambda, est.lambda_cap, b.safety
            ),
            "the region comes too close to a singularity or the mismatch (bounds.safety) is too large: keep the path away from det J = 0, lower bounds.safety, or choose m_hat = \"damped_task_inertia\"",
        ));
    }
    let gains = config.gains;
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
                    "the path leaves the workspace of robot \"{}\": at t = {t:.3} s the point {:?} m is out of reach (closest IK residual {res:.3e} m)",
                    model.chain.name,
                    target.as_slice()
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
/// sensor gave the controller.
#[derive(Debug, Clone, PartialEq)]
pub struct LogRow {
    pub t: f64,
    pub q: DVector<f64>,
    pub qd: DVector<f64>,
    pub qdd: DVector<f64>,
    pub q_meas: DVector<f64>,
    pub qd_meas: DVector<f64>,
    pub qdd_meas: DVector<f64>,
    /// The stated disturbance bounds at the measurement: α0 ≥ ‖D‖ (reported),
    /// α1 ≥ ‖Ḋ‖ (what the controller used), joint space (N·m, N·m/s).
    pub alpha0: f64,
    pub alpha1: f64,
    /// The true ‖D‖ of the disturbance forces and friction at the true state (N·m).
    pub d_norm: f64,
    /// True task position f(q) and error f(q) − p_d (plant kinematics, true q).
    pub p: DVector<f64>,
    pub pd: DVector<f64>,
    pub e: DVector<f64>,
    pub s: DVector<f64>,
    pub tau: DVector<f64>,
    pub gamma: f64,
}

/// The outcome of a closed-loop run.
#[derive(Debug, Clone)]
pub struct RunLog {
    pub rows: Vec<LogRow>,
    /// Why the run stopped early, if it did (non-finite state, divergence).
    pub failure: Option<String>,
    pub plant: PlantKind,
    pub controller: String,
    pub description: Vec<(String, String)>,
}

/// ‖e‖ beyond which a run is declared diverged (m): no arm here is 10 m long.
pub const DIVERGED_ERROR: f64 = 10.0;

/// Run the scenario's loop on `plant` with `controller`; `progress` is called
/// with the fraction done now and then.
pub fn run(
    setup: &Setup,
    plant: &mut dyn Plant,
    controller: &mut dyn Controller,
    kind: PlantKind,
    progress: &mut dyn FnMut(f64),
) -> RunLog {
    let sc = &setup.scenario;
    let h = sc.plant.dt;
    let steps = (sc.duration / h).round() as usize;
    let mut sensor = Sensor::new(&sc.sensor, &setup.plant_model, sc.seed);
    let dist = &setup.disturbances;
    let mut rows = Vec::with_capacity(steps + 1);
    let mut failure = None;
    let report_every = (steps / 100).max(1);
    for k in 0..=steps {
        let t = k as f64 * h;
        let state = plant.state();
        if !state.q.iter().chain(state.qd.iter()).all(|v| v.is_finite()) {
            failure = Some(format!(
                "the plant state became non-finite at t = {t:.4} s: the loop diverged"
            ));
            break;
        }
        let meas = sensor.measure(plant, &state);
        let reference = sc.trajectory.at(t);
        let out = controller.update(t, &meas, &reference);
        // The true task position and error, from the plant's own kinematics and
        // state (the controller's `out.e` is its view through the sensor and its model).
        let p_true = setup.plant_model.task_position(state.q.as_slice());
        let e_true = &p_true - &reference.p;
        let e_norm = e_true.norm();
        let (alpha0, alpha1) = dist.bounds(t, &meas);
        let (tau_d, forces) = dist.at(t, &state);
        let d_norm = (&tau_d + setup.plant_model.generalized_force(state.q.as_slice(), &forces)).norm();
        rows.push(LogRow {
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
            tau: out.tau.clone(),
            gamma: out.gamma,
        });
        if !out.tau.iter().all(|v| v.is_finite()) {
            failure = Some(match controller.fault() {
                Some(why) => format!("the controller failed at t = {t:.4} s: {why}"),
                None => format!("the controller's torque became non-finite at t = {t:.4} s"),
            });
            break;
        }
        if e_norm >= DIVERGED_ERROR || e_norm.is_nan() {
            failure = Some(format!(
                "the task error reached {e_norm:.3e} m at t = {t:.4} s: the loop diverged"
            ));
            break;
        }
        if k == steps {
            break;
        }
        dist.apply_payloads(t, plant);
        plant.step(&(&out.tau + tau_d), &forces);
        if k % report_every == 0 {
            progress(k as f64 / steps as f64);
        }
    }
    progress(1.0);
    RunLog {
        rows,
        failure,
        plant: kind,
        controller: controller.name(),
        description: controller.describe(),
    }
}

/// Set up and run a scenario on its own plant kind, silently: the one entry
/// point for tests, comparisons and sweeps.
pub fn simulate(sc: &Scenario) -> Result<(Setup, RunLog)> {
    simulate_with(sc, &mut |_| {})
}

/// [`simulate`] with a progress callback (fraction done).
pub fn simulate_with(sc: &Scenario, progress: &mut dyn FnMut(f64)) -> Result<(Setup, RunLog)> {
    let setup = Setup::new(sc)?;
    let kind = sc.plant.kind;
    let mut plant = setup.plant(kind)?;
    let mut controller = setup.controller()?;
    let log = run(&setup, plant.as_mut(), controller.as_mut(), kind, progress);
    Ok((setup, log))
}
