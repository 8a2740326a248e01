//! Open-loop comparison of the engine plant and the analytic plant
//! (`tsm-testbed compare --open-loop` / `--free-motion`): same robot, same
//! initial state, same torque sequence; the only differences left are the
//! engine's own numerics (DESIGN §6). The engine is built without its joint
//! stops here ([`EnginePlant::without_stops`]): the analytic plant has none,
//! and these comparisons measure the integrators on free motion.

use crate::error::{Error, Result};
use crate::model::numbered;
use crate::model::{JointKind, Model};
use crate::plant::{AnalyticPlant, EnginePlant, JointState, Plant};
use crate::sim::status::{Divergence, Failure};
use nalgebra::DVector;
use std::path::Path;

/// The default start of an open-loop comparison: half way to each joint's
/// upper limit (0 for a continuous joint; for a revolute joint over a turn
/// wide, of the one turn `Chain::joint_box` takes), at rest — away from the
/// SCARA's stretched singularity at q = 0 (rad | m); for a joint whose range
/// does not hold that point (e.g. [2.7, 3.6] rad), the middle of its range.
pub fn default_start(model: &Model) -> Vec<f64> {
    // Finite limits as the workspace search takes them: a revolute joint's
    // over a turn wide is one turn of them (`Chain::joint_box`), where half
    // of ±1e16 started it at 5e15 rad, an angle whose doubles lie ~1 rad
    // apart, and the comparison measured no motion at all.
    let one_turn = model.chain.joint_box(0.0);
    model
        .chain
        .links
        .iter()
        .zip(one_turn)
        .map(|(l, window)| {
            let (lo, hi) = if l.joint.lower.is_finite() && l.joint.upper.is_finite() {
                window
            } else {
                (l.joint.lower, l.joint.upper)
            };
            if !hi.is_finite() {
                0.0
            } else if (lo..=hi).contains(&(0.5 * hi)) {
                0.5 * hi
            } else {
                0.5 * (lo + hi)
            }
        })
        .collect()
}

/// Substeps of the analytic (RK4) reference: its error is ~1e-12 rad, far
/// below the engine's, so the difference measures the engine alone.
pub const ANALYTIC_SUBSTEPS: usize = 4;

/// A joint-torque sequence over time.
#[derive(Debug, Clone)]
pub enum TorqueProgram {
    /// τ_i(t) = G_i(q0) + a_i [cos(2π f_i t + φ_i) + ½ cos(2π g_i t + ψ_i)] with
    /// a_i = M_ii(q0) · 4 rad/s² (revolute) or · 0.5 m/s² (prismatic), so every
    /// joint is driven at a few rad/s² (tenths of m/s²); with the coupling
    /// the SCARA's joints travel up to ≈ 2.9 rad from q0 over the default 2 s;
    /// f_i = 0.5 + 0.2 i Hz, g_i = 1.3 + 0.6 i Hz, φ_i = 0.15 i, ψ_i = 0.1 i:
    /// smooth, several frequencies per joint, about the gravity torque of the
    /// start so a vertical prismatic joint does not simply fall (it holds
    /// gravity at q0 only: an arm that gravity pulls away from q0 falls, and
    /// a light one can spin; `--torque-csv` gives a motion of one's own). Cosines with
    /// small phases start from the peak, so the velocity they integrate to has
    /// (nearly) zero mean and the arm oscillates instead of drifting away.
    MultiSine {
        /// Amplitude a_i per joint (N·m | N).
        amplitude: Vec<f64>,
        /// Offset per joint, the gravity torque G(q0) (N·m | N).
        offset: Vec<f64>,
    },
    /// Rows (t, τ) from a CSV, zero-order hold between rows.
    Table {
        /// Row times (s), strictly increasing from 0.
        t: Vec<f64>,
        /// Torque row per time, one value per joint (N·m | N).
        tau: Vec<Vec<f64>>,
    },
    /// τ = 0.
    Zero(usize),
}

impl TorqueProgram {
    /// The [`TorqueProgram::MultiSine`] for `model` started at `q0` (rad | m):
    /// amplitudes from the diagonal of M(q0), offset the gravity torque G(q0).
    pub fn multi_sine(model: &Model, q0: &[f64]) -> TorqueProgram {
        let g = model.gravity_torque(q0);
        let m = model.mass_matrix(q0);
        TorqueProgram::MultiSine {
            amplitude: model
                .chain
                .links
                .iter()
                .enumerate()
                .map(|(i, l)| {
                    m[(i, i)]
                        * if l.joint.kind == JointKind::Revolute {
                            4.0
                        } else {
                            0.5
                        }
                })
                .collect(),
            offset: g.iter().copied().collect(),
        }
    }

    /// Read a torque CSV with header `t,tau1,…,taun` (s, N·m | N).
    pub fn from_csv(path: &Path, n: usize) -> Result<TorqueProgram> {
        let fix_header = format!("the first line must be t,{}", numbered("tau", n).join(","));
        let mut rdr = csv::ReaderBuilder::new()
            .trim(csv::Trim::All)
            .from_path(path)
            .map_err(|e| {
                Error::new(
                    "torque CSV",
                    format!("cannot read it: {e}"),
                    "pass an existing CSV file",
                )
                .in_file(path)
            })?;
        let header: Vec<String> = rdr
            .headers()
            .map_err(|e| Error::new("header", e.to_string(), fix_header.clone()).in_file(path))?
            .iter()
            .map(str::to_string)
            .collect();
        let mut expected = vec!["t".to_string()];
        expected.extend(numbered("tau", n));
        if header != expected {
            return Err(Error::new(
                "header",
                format!(
                    "found columns {:?}, the robot has {}",
                    header,
                    crate::error::count(n, "joint")
                ),
                fix_header,
            )
            .in_file(path));
        }
        let (mut ts, mut taus) = (Vec::new(), Vec::new());
        for (i, rec) in rdr.records().enumerate() {
            let line = i + 2;
            let rec = rec.map_err(|e| {
                Error::new(
                    format!("line {line}"),
                    e.to_string(),
                    "give n + 1 numbers per row",
                )
                .in_file(path)
            })?;
            let vals: Vec<f64> = rec
                .iter()
                .map(|s| s.parse::<f64>())
                .collect::<std::result::Result<_, _>>()
                .map_err(|e| {
                    Error::new(
                        format!("line {line}"),
                        format!("not a number: {e}"),
                        "write plain decimal numbers",
                    )
                    .in_file(path)
                })?;
            if vals.iter().any(|v| !v.is_finite()) {
                return Err(Error::new(
                    format!("line {line}"),
                    "NaN or infinite value",
                    "write finite numbers",
                )
                .in_file(path));
            }
            if let Some(&last) = ts.last()
                && vals[0] <= last
            {
                return Err(Error::new(
                    format!("line {line} column t"),
                    format!("t = {} does not increase (previous row t = {last})", vals[0]),
                    "sort the rows by strictly increasing time",
                )
                .in_file(path));
            }
            ts.push(vals[0]);
            taus.push(vals[1..].to_vec());
        }
        match ts.first() {
            None => Err(Error::new(
                "rows",
                "the file has a header but no rows",
                "add at least the row for t = 0",
            )
            .in_file(path)),
            Some(&t0) if t0 != 0.0 => Err(Error::new(
                "line 2 column t",
                format!("the first row is at t = {t0}, so the torque before it is undefined"),
                "start the table at t = 0",
            )
            .in_file(path)),
            _ => Ok(TorqueProgram::Table { t: ts, tau: taus }),
        }
    }

    /// τ(t).
    pub fn at(&self, t: f64) -> DVector<f64> {
        match self {
            TorqueProgram::MultiSine { amplitude, offset } => DVector::from_iterator(
                amplitude.len(),
                amplitude.iter().zip(offset).enumerate().map(|(i, (a, g))| {
                    let i = i as f64;
                    let tau = std::f64::consts::TAU;
                    g + a
                        * ((tau * (0.5 + 0.2 * i) * t + 0.15 * i).cos()
                            + 0.5 * (tau * (1.3 + 0.6 * i) * t + 0.1 * i).cos())
                }),
            ),
            TorqueProgram::Table { t: ts, tau } => {
                let k = ts.partition_point(|&tk| tk <= t).saturating_sub(1);
                DVector::from_column_slice(&tau[k])
            }
            TorqueProgram::Zero(n) => DVector::zeros(*n),
        }
    }
}

/// Settings of one open-loop comparison.
#[derive(Debug, Clone)]
pub struct OpenLoopSpec {
    /// Step of both plants (s).
    pub dt: f64,
    /// Engine substeps per step (the analytic plant always uses [`ANALYTIC_SUBSTEPS`]).
    pub substeps: usize,
    /// Simulated time (s).
    pub duration: f64,
    /// The state both plants start from.
    pub initial: JointState,
}

/// A plant of an open-loop comparison whose state became NaN or infinite:
/// which plant and when. The comparison stops there and measures nothing
/// (a NaN drops out of every max, so a number computed on it would read as
/// agreement); the reports show this instead, and the command exits as a
/// failed run (DESIGN §5).
#[derive(Debug, Clone, PartialEq)]
pub struct PlantDiverged {
    /// `engine`, `analytic`, or both.
    pub plant: String,
    /// The failure, in the one vocabulary of run statuses
    /// ([`Failure::Diverged`] with a non-finite state, at the first sample
    /// whose state is non-finite).
    pub failure: Failure,
}

impl PlantDiverged {
    /// `None` if every listed plant's state (q, q̇) is finite at `t` (s), else
    /// the divergence of those that are not.
    fn check(t: f64, states: &[(&str, &JointState)]) -> Option<PlantDiverged> {
        let bad: Vec<&str> = states
            .iter()
            .filter(|(_, s)| !s.q.iter().chain(s.qd.iter()).all(|v| v.is_finite()))
            .map(|(name, _)| *name)
            .collect();
        (!bad.is_empty()).then(|| PlantDiverged {
            plant: bad.join(" and "),
            failure: Failure::Diverged {
                t,
                cause: Divergence::NonFiniteState,
            },
        })
    }

    /// Time of the first non-finite sample (s).
    pub fn t(&self) -> f64 {
        self.failure.time()
    }
}

impl std::fmt::Display for PlantDiverged {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let plants = if self.plant.contains(" and ") {
            "plants"
        } else {
            "plant"
        };
        write!(f, "{} {plants} {}", self.plant, self.failure.headline())
    }
}

/// Steps of a comparison of `duration` at `dt` (s): the sample count less one.
pub fn steps(duration: f64, dt: f64) -> usize {
    (duration / dt).round() as usize
}

/// What one comparison measured.
#[derive(Debug, Clone)]
pub struct OpenLoopResult {
    /// The engine substeps of this comparison.
    pub substeps: usize,
    /// Times of the samples (s), one per step, starting at 0; up to the last
    /// sample at which both plants were finite.
    pub t: Vec<f64>,
    /// Engine plant state at each sample.
    pub engine: Vec<JointState>,
    /// Analytic plant state at each sample.
    pub analytic: Vec<JointState>,
    /// max over joints and time of |q_engine − q_analytic| (rad | m); only a
    /// result when [`diverged`](Self::diverged) is `None`.
    pub max_q_diff: f64,
    /// (t, max |Δq| over [0, t]) at 1/8, 1/4, 1/2 and all of the duration;
    /// empty when a plant diverged.
    pub growth: Vec<(f64, f64)>,
    /// The plant whose state became non-finite, which stopped the comparison.
    pub diverged: Option<PlantDiverged>,
}

/// Run both plants from `spec.initial` under `program`; a plant whose state
/// becomes non-finite stops the comparison ([`OpenLoopResult::diverged`]).
pub fn run(model: &Model, program: &TorqueProgram, spec: &OpenLoopSpec) -> Result<OpenLoopResult> {
    let steps = steps(spec.duration, spec.dt);
    let mut engine = EnginePlant::without_stops(model, spec.dt, spec.substeps)?;
    let mut analytic = AnalyticPlant::new(model.clone(), spec.dt, ANALYTIC_SUBSTEPS);
    engine.set_state(&spec.initial);
    analytic.set_state(&spec.initial);
    let mut res = OpenLoopResult {
        substeps: spec.substeps,
        t: Vec::with_capacity(steps + 1),
        engine: Vec::with_capacity(steps + 1),
        analytic: Vec::with_capacity(steps + 1),
        max_q_diff: 0.0,
        growth: Vec::new(),
        diverged: None,
    };
    let mut running_max = Vec::with_capacity(steps + 1);
    for k in 0..=steps {
        let t = k as f64 * spec.dt;
        let (se, sa) = (engine.state(), analytic.state());
        res.diverged = PlantDiverged::check(t, &[("engine", &se), ("analytic", &sa)]);
        if res.diverged.is_some() {
            return Ok(res);
        }
        res.max_q_diff = res.max_q_diff.max((&se.q - &sa.q).amax());
        running_max.push(res.max_q_diff);
        res.t.push(t);
        res.engine.push(se);
        res.analytic.push(sa);
        if k < steps {
            let tau = program.at(t);
            engine.step(&tau, &[]);
            analytic.step(&tau, &[]);
        }
    }
    for frac in [0.125, 0.25, 0.5, 1.0] {
        let k = ((steps as f64) * frac).round() as usize;
        res.growth.push((res.t[k], running_max[k]));
    }
    Ok(res)
}

/// Kinetic-energy drift of free motion (τ = 0) on one plant.
#[derive(Debug, Clone)]
pub struct EnergyDrift {
    /// `engine` or `analytic`.
    pub plant: &'static str,
    /// Substeps per step of that plant.
    pub substeps: usize,
    /// Initial kinetic energy K(0) (J).
    pub initial_kinetic: f64,
    /// (E(T) − E(0)) / K(0), E = kinetic + potential. Relative to the kinetic
    /// energy, so a large constant potential (the SCARA's links sit 0.5 m up)
    /// cannot make the drift look small.
    pub final_relative: f64,
    /// max over t of |E(t) − E(0)| / K(0).
    pub max_relative: f64,
    /// The plant's state became non-finite: the motion stopped there and the
    /// two drifts above are not results.
    pub diverged: Option<PlantDiverged>,
}

/// Free motion from `initial` with zero torque for `duration` on both plants;
/// energy = kinetic + potential of the model (joint damping included in the
/// plants, so a damped URDF shows its dissipation).
pub fn free_motion_drift(
    model: &Model,
    initial: &JointState,
    dt: f64,
    substeps: usize,
    duration: f64,
) -> Result<Vec<EnergyDrift>> {
    let steps = steps(duration, dt);
    let energy = |s: &JointState| {
        model.kinetic_energy(s.q.as_slice(), s.qd.as_slice()) + model.potential_energy(s.q.as_slice())
    };
    let mut out = Vec::new();
    let mut plants: Vec<(&'static str, usize, Box<dyn Plant>)> = vec![
        (
            "engine",
            substeps,
            Box::new(EnginePlant::without_stops(model, dt, substeps)?),
        ),
        (
            "analytic",
            ANALYTIC_SUBSTEPS,
            Box::new(AnalyticPlant::new(model.clone(), dt, ANALYTIC_SUBSTEPS)),
        ),
    ];
    let tau = DVector::zeros(model.dof());
    for (name, sub, plant) in plants.iter_mut() {
        plant.set_state(initial);
        let e0 = energy(initial);
        let k0 = model.kinetic_energy(initial.q.as_slice(), initial.qd.as_slice());
        let (mut max_rel, mut final_rel, mut diverged): (f64, f64, _) = (0.0, 0.0, None);
        for k in 1..=steps {
            plant.step(&tau, &[]);
            let state = plant.state();
            diverged = PlantDiverged::check(k as f64 * dt, &[(name, &state)]);
            if diverged.is_some() {
                break;
            }
            final_rel = (energy(&state) - e0) / k0;
            max_rel = max_rel.max(final_rel.abs());
        }
        out.push(EnergyDrift {
            plant: name,
            substeps: *sub,
            initial_kinetic: k0,
            final_relative: final_rel,
            max_relative: max_rel,
            diverged,
        });
    }
    Ok(out)
}
