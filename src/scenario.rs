//! Scenarios: one TOML file fixes a run — robot and plant, the controller's
//! model and mismatch, the path, the initial state, the controller and its
//! options, bounds, disturbances, seed, duration, outputs. Unknown keys are
//! errors; every value is checked before anything runs.

use crate::control::baselines::BaselineGains;
use crate::control::bounds::MHat;
use crate::control::finite_time::{FHat, FiniteTimeConfig, Switching, Timing, TorqueHold};
use crate::control::gains::FiniteTimeGains;
use crate::disturbance::DisturbanceSpec;
use crate::error::{Error, Result};
use crate::geometry::ObstacleSpec;
use crate::model::chain::ParameterScales;
use crate::plant::actuator::ActuatorSpec;
use crate::trajectory::Trajectory;
use sensor::SensorSpec;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

pub mod sensor;

/// A whole scenario file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Name for reports and the default output directory `out/<name>/`.
    pub name: String,
    /// Free text for reports: what the scenario shows.
    #[serde(default)]
    pub description: String,
    /// Simulated time (s).
    pub duration: f64,
    /// Seed of every random quantity of the run (noise, random forces).
    #[serde(default)]
    pub seed: u64,
    /// The true plant (DESIGN §6): its URDF, engine or analytic, step and actuators.
    pub plant: PlantSpec,
    /// The controller's model, which may differ from the plant (DESIGN §6, "Mismatch").
    #[serde(default)]
    pub model: ModelSpec,
    /// The desired tool path p_d(t) of eq. (2), in the world frame (m).
    pub trajectory: Trajectory,
    /// The state the run starts from.
    pub initial: InitialSpec,
    /// The controller and its gains (`[controller]`, tagged by `kind`).
    pub controller: ControllerSpec,
    /// How the bounds of eq. (7) and (9) are estimated, and their overrides (DESIGN §3).
    #[serde(default)]
    pub bounds: BoundsSpec,
    /// The disturbance D of eq. (1): forces and torques on the plant, unknown
    /// to the controller except for the bound α1 they state (DESIGN §1, §3).
    #[serde(default)]
    pub disturbances: Vec<DisturbanceSpec>,
    /// Fixed shapes in the world, for clearance and contact detection only
    /// (`geometry`): no contact forces.
    #[serde(default)]
    pub obstacles: Vec<ObstacleSpec>,
    /// The sensor model (default: ideal).
    #[serde(default)]
    pub sensor: SensorSpec,
    /// Where and what the run writes (directory, plots).
    #[serde(default)]
    pub output: OutputSpec,
}

/// The "true" plant.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlantSpec {
    /// URDF of the plant (relative paths: from the working directory).
    pub urdf: PathBuf,
    /// `engine` (Rapier multibody) or `analytic` (eq. 1 by RK4).
    #[serde(default)]
    pub kind: PlantKind,
    /// Step of the plant = period of the controller (s).
    #[serde(default = "default_dt")]
    pub dt: f64,
    /// Sub-steps per step (engine: Rapier steps of dt/substeps; analytic: RK4 steps).
    #[serde(default = "default_substeps")]
    pub substeps: usize,
    /// Tool link of the plant (default: the chain's last link).
    #[serde(default)]
    pub tool: Option<String>,
    /// Saturate each joint's applied torque at its URDF `effort` (default
    /// true); false = an ideal actuator (`plant::actuator`).
    #[serde(default = "default_true")]
    pub actuator_limits: bool,
    /// Optional drive dynamics: torque rate limit, first-order lag, and the
    /// anti-windup feedback of the applied torque (`plant::actuator`).
    #[serde(default)]
    pub actuator: ActuatorSpec,
    /// Rotor inertia reflected through the gear, per joint (kg·m² | kg), added
    /// to the plant's joint-space inertia; unknown to the controller's model.
    #[serde(default)]
    pub armature: Option<Vec<f64>>,
}

fn default_true() -> bool {
    true
}

/// Which integrator plays the true plant (DESIGN §6).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PlantKind {
    /// The URDF as a Rapier multibody (`plant::engine`).
    #[default]
    Engine,
    /// Eq. (1) with the plant's own model, integrated by RK4 (`plant::analytic`).
    Analytic,
}

fn default_dt() -> f64 {
    1e-3
}
fn default_substeps() -> usize {
    4
}

/// The most plant substeps per step any run takes (`plant.substeps`, and
/// every `--substeps` flag): beyond it a run only spends time.
pub const MAX_SUBSTEPS: usize = 1000;

/// Check that a run of `duration` s steps at `dt` s (each a (field, value)
/// pair, the field naming it in the error: a scenario field or a flag; both
/// already checked positive) is at most 10⁸ steps and a whole number of them.
/// The run steps t = 0, dt, …, duration: a duration that is not a whole
/// number of periods would be rounded to one without a word (2 s at dt =
/// 0.7 ms ends at 1.9999 s, before its floor is measured). The tolerance is
/// 1e-9 of the count: the quotient's own rounding error is ~1e-16 of it, and
/// 1e-6 let 10000.1234 s at dt = 2 ms (0.3 of a period over) through.
pub fn check_duration((field, duration): (&str, f64), (dt_field, dt): (&str, f64)) -> Result<()> {
    let periods = duration / dt;
    if periods > 1e8 {
        return Err(Error::new(
            field,
            format!(
                "{} s at {dt_field} = {} s is more than 10⁸ steps",
                crate::report::number(duration),
                crate::report::number(dt)
            ),
            format!("shorten {field} or raise {dt_field}"),
        ));
    }
    if periods.round() < 1.0 {
        return Err(Error::new(
            field,
            format!("{duration} s is shorter than one step of {dt_field} = {dt} s: nothing would be stepped"),
            format!("give a {field} of at least {dt_field} (e.g. {dt} s), or a shorter {dt_field}"),
        ));
    }
    if (periods - periods.round()).abs() > 1e-9 * periods {
        return Err(Error::new(
            field,
            format!(
                "{duration} s is not a whole number of steps of {dt_field} = {dt} s ({periods:.4} steps)"
            ),
            format!(
                "give a {field} that is a whole number of steps (e.g. {} s), or a {dt_field} that divides it",
                twelve_digits(periods.round() * dt)
            ),
        ));
    }
    Ok(())
}

/// `x` rounded to 12 significant digits, for a value suggested in a fix: a
/// product such as 1011 × 0.001 s prints as 1.011, not 1.0110000000000001.
pub(crate) fn twelve_digits(x: f64) -> f64 {
    // Rounded in decimal by the formatter, not by scaling: x × 10^(11 − e)
    // loses the digits at the far exponents (3.3e299 came back as
    // 3.3333333333300015e299), and the formatter's rounding is exact.
    format!("{x:.11e}").parse().unwrap_or(x)
}

/// Check a substep count is within 1…[`MAX_SUBSTEPS`]; `field` (a scenario
/// field or a flag) names it in the error, `fix` says what to give.
pub fn check_substeps(field: &str, substeps: usize, fix: &str) -> Result<()> {
    if (1..=MAX_SUBSTEPS).contains(&substeps) {
        return Ok(());
    }
    Err(Error::new(
        field,
        format!("{substeps} is outside 1…{MAX_SUBSTEPS}"),
        fix,
    ))
}

/// What the controller believes: its URDF (default: the plant's) and scale factors.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelSpec {
    /// URDF of the controller's model; `None` uses the plant's.
    #[serde(default)]
    pub urdf: Option<PathBuf>,
    /// The tool link in `urdf`, where that file names it otherwise than the
    /// plant's (`tool0` against `tool`); default `plant.tool`. Only with `urdf`.
    #[serde(default)]
    pub tool: Option<String>,
    /// Scale factors applied to the model's masses, inertias, centres of mass
    /// and lengths (1 = the URDF's values).
    #[serde(default)]
    pub scale: ParameterScales,
}

/// The initial state: joint values, or a task-space offset from the path's
/// start solved by the model's IK from `q_seed`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InitialSpec {
    /// Initial joint positions (rad or m, one per joint). Exactly one of `q`
    /// and `task_offset` is given.
    #[serde(default)]
    pub q: Option<Vec<f64>>,
    /// Initial tool position as an offset from the path's start p_d(0), in the
    /// world frame (m, one per task coordinate), solved for q by the model's IK.
    #[serde(default)]
    pub task_offset: Option<Vec<f64>>,
    /// IK start on the path (picks the elbow branch); default: `q` when it is
    /// given, else 0.3 rad on every revolute joint.
    #[serde(default)]
    pub q_seed: Option<Vec<f64>>,
    /// Initial joint velocities (default 0).
    #[serde(default)]
    pub qd: Option<Vec<f64>>,
}

/// Which controller a scenario runs (DESIGN §4, §5): the `kind` of its
/// [`ControllerSpec`], without the gains.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ControllerKind {
    /// Galicki's finite-time law (DESIGN §4).
    FiniteTime,
    /// Task-space computed torque with an inverse J (a baseline, DESIGN §5).
    ComputedTorque,
    /// Jacobian-transpose PD (a baseline, DESIGN §5).
    TransposePd,
    /// Boundary-layer sliding mode with an inverse J (a baseline, DESIGN §5).
    SlidingMode,
    /// Task-space PID computed torque with anti-windup, inverse J (`kp` 1/s²,
    /// `kd` 1/s, `ki` 1/s³, `i_max` m/s²).
    PidComputedTorque,
    /// Super-twisting sliding mode, inverse J (`lambda` 1/s, `k1` m^½/s^(3/2), `k2` m/s³).
    SuperTwisting,
}

impl ControllerKind {
    /// The scenario's name of the kind.
    pub fn name(self) -> &'static str {
        match self {
            ControllerKind::FiniteTime => "finite_time",
            ControllerKind::ComputedTorque => "computed_torque",
            ControllerKind::TransposePd => "transpose_pd",
            ControllerKind::SlidingMode => "sliding_mode",
            ControllerKind::PidComputedTorque => "pid_computed_torque",
            ControllerKind::SuperTwisting => "super_twisting",
        }
    }
}

/// The `[controller]` table. `kind` selects the variant and each variant
/// takes only its own keys (an unknown or foreign key is a parse error that
/// names it and lists the kind's keys).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum ControllerSpec {
    /// The paper's finite-time law (α = 1: its exponential limit).
    FiniteTime(FiniteTimeSpec),
    /// Task-space computed torque, inverse J, PD: `kp` (1/s²), `kd` (1/s).
    ComputedTorque {
        /// Proportional gain (1/s²).
        kp: f64,
        /// Derivative gain (1/s).
        kd: f64,
    },
    /// Jacobian-transpose PD with ĥ compensation: `kp` (N/m), `kd` (N·s/m).
    TransposePd {
        /// Task-space stiffness (N/m).
        kp: f64,
        /// Task-space damping (N·s/m).
        kd: f64,
    },
    /// Boundary-layer sliding mode, inverse J: `lambda` (1/s), `k` (m/s²), `phi` (m/s).
    SlidingMode {
        /// Slope Λ of the surface σ = ė + Λ e (1/s).
        lambda: f64,
        /// Switching gain (m/s²).
        k: f64,
        /// Boundary-layer width on σ (m/s).
        phi: f64,
    },
    /// Task-space PID computed torque with anti-windup, inverse J: `kp`
    /// (1/s²), `kd` (1/s), `ki` (1/s³), `i_max` (m/s²) the limit of |K_i ∫e|.
    PidComputedTorque {
        /// Proportional gain (1/s²).
        kp: f64,
        /// Derivative gain (1/s).
        kd: f64,
        /// Integral gain (1/s³).
        ki: f64,
        /// Anti-windup limit of |K_i ∫e| (m/s²).
        i_max: f64,
    },
    /// Super-twisting sliding mode on σ = ė + Λ e, inverse J: `lambda`
    /// (1/s), `k1` (m^½/s^(3/2)), `k2` (m/s³).
    SuperTwisting {
        /// Slope Λ of σ = ė + Λ e (1/s).
        lambda: f64,
        /// Gain of the √|σ| term (m^½/s^(3/2)).
        k1: f64,
        /// Gain of the integrated sign term (m/s³).
        k2: f64,
    },
}

/// The named configurations of the finite-time law. Every option field of
/// [`FiniteTimeSpec`] left out takes the preset's value.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LawPreset {
    /// The recommended discrete-time implementation (DESIGN §8): damped task
    /// inertia (ε_d = 0.01), F̂ model-based, kinematic compensation, implicit
    /// switching with the one-step Δ̂ averaged over 4 periods, the law
    /// evaluated at mid-period, the ramp's end held.
    #[default]
    Recommended,
    /// The paper's law sampled, none of the \[R\] options: M̂ = μ I, F̂
    /// model-based, no compensation, −γ s/‖s‖, evaluated at the sample, the ramp's mean held.
    Paper,
}

/// N of the recommended `implicit_averaged` switching (a lower bound: the
/// controller lengthens it where ρ requires, `finite_time::drift_periods`):
/// the one-step drift estimate averaged over 4 periods cuts the white-noise σ
/// it passes on by √(β/(2 − β)) ≈ 0.38 (β = 1/N) while lagging only ≈ 4h
/// (4 ms at 1 kHz, short against the chain's 1/p = 125 ms and a 5 Hz
/// vibration). One constant for every scenario: the measurements behind it
/// are in README ("Discrete time").
pub const RECOMMENDED_DRIFT_PERIODS: f64 = 4.0;

impl LawPreset {
    /// The scenario's name of the preset (`recommended`, `paper`).
    pub fn name(self) -> &'static str {
        match self {
            LawPreset::Recommended => "recommended",
            LawPreset::Paper => "paper",
        }
    }
}

/// `kind = "finite_time"`: gains (`poles` or k1, k2, k3), α, η, and the
/// options, each defaulting to the `preset`'s.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FiniteTimeSpec {
    /// `recommended` (default) or `paper`.
    #[serde(default)]
    pub preset: LawPreset,
    /// Triple pole p (1/s) of s³ + k3 s² + k2 s + k1 (k3 = 3p, k2 = 3p², k1 = p³), unless k1..k3 given.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub poles: Option<f64>,
    /// Gain k1 of the chain on sig(e)^a1 (1/s³ at α = 1; DESIGN §4), overriding `poles`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub k1: Option<f64>,
    /// Gain k2 of the chain on sig(ė)^a2 (1/s² at α = 1), overriding `poles`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub k2: Option<f64>,
    /// Gain k3 of the chain on sig(ë)^a3 (1/s at α = 1), overriding `poles`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub k3: Option<f64>,
    /// α ∈ (0, 1]; default 0.9.
    #[serde(default = "default_alpha")]
    pub alpha: f64,
    /// η > 0 (m/s³); default 0.05.
    #[serde(default = "default_eta")]
    pub eta: f64,
    /// `model_based` or `model_free`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub f_hat: Option<FHat>,
    /// `scaled_identity` (the paper's) or `{ damped_task_inertia = { eps_d = … } }` \[R\].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub m_hat: Option<MHat>,
    /// \[R\] subtract 2 J̇ q̈ + J̈ q̇ inside u.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub compensate_kinematics: Option<bool>,
    /// `unit` (the paper's), `implicit`, `implicit_one_step`,
    /// `{ implicit_averaged = N }`, `gamma_h_layer`, or `{ boundary_layer = δ }` (m/s²).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub switching: Option<Switching>,
    /// `mid_period`, `sample` or `mid_period_position_difference`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub timing: Option<Timing>,
    /// `ramp_mean` or `ramp_end`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub torque_hold: Option<TorqueHold>,
}

impl FiniteTimeSpec {
    /// The law with triple pole `poles` and every other field at `preset`'s value.
    pub fn preset(preset: LawPreset, poles: f64) -> FiniteTimeSpec {
        FiniteTimeSpec {
            preset,
            poles: Some(poles),
            alpha: default_alpha(),
            eta: default_eta(),
            ..FiniteTimeSpec::default()
        }
    }

    /// The gains (from `poles` or k1..k3) and α.
    pub fn gains(&self) -> Result<FiniteTimeGains> {
        match (self.poles, self.k1, self.k2, self.k3) {
            (Some(p), None, None, None) => {
                if !(p.is_finite() && p > 0.0) {
                    return Err(Error::new(
                        "controller.poles",
                        format!("p = {p} is not > 0"),
                        "give the triple pole's magnitude, e.g. poles = 8",
                    ));
                }
                Ok(FiniteTimeGains::triple_pole(p, self.alpha))
            }
            (None, Some(k1), Some(k2), Some(k3)) => Ok(FiniteTimeGains {
                k1,
                k2,
                k3,
                alpha: self.alpha,
            }),
            _ => Err(Error::new(
                "controller.poles / k1, k2, k3",
                "give either poles or all three of k1, k2, k3",
                "e.g. poles = 8 (k3 = 24, k2 = 192, k1 = 512)",
            )),
        }
    }

    /// The controller configuration at period `period` (s), every option
    /// not given taken from the preset.
    pub fn config(&self, period: f64) -> Result<FiniteTimeConfig> {
        let (m_hat, compensate, switching, timing, hold) = match self.preset {
            LawPreset::Recommended => (
                MHat::DampedTaskInertia { eps_d: 0.01 },
                true,
                Switching::ImplicitAveraged(RECOMMENDED_DRIFT_PERIODS),
                Timing::MidPeriod,
                TorqueHold::RampEnd,
            ),
            LawPreset::Paper => (
                MHat::ScaledIdentity,
                false,
                Switching::Unit,
                Timing::Sample,
                TorqueHold::RampMean,
            ),
        };
        Ok(FiniteTimeConfig {
            gains: self.gains()?,
            eta: self.eta,
            period,
            f_hat: self.f_hat.unwrap_or(FHat::ModelBased),
            m_hat: self.m_hat.unwrap_or(m_hat),
            compensate_kinematics: self.compensate_kinematics.unwrap_or(compensate),
            switching: self.switching.unwrap_or(switching),
            timing: self.timing.unwrap_or(timing),
            torque_hold: self.torque_hold.unwrap_or(hold),
        })
    }

    /// Check what TOML's types alone do not.
    pub fn validate(&self) -> Result<()> {
        self.gains()?.validate()?;
        positive("controller.eta", self.eta, "m/s³")?;
        if let Some(Switching::BoundaryLayer(d)) = self.switching {
            positive("controller.switching.boundary_layer", d, "m/s²")?;
        }
        if let Some(Switching::ImplicitAveraged(n)) = self.switching
            && !(n.is_finite() && n >= 1.0)
        {
            return Err(Error::new(
                "controller.switching.implicit_averaged",
                format!("{n} periods is not a number ≥ 1"),
                // N is a least length, not the length: the law averages over
                // max(N, (1 + ρ)/(1 − ρ)) periods (drift_periods), so 1 is not
                // the unaveraged estimate; that is its own option.
                "give the least averaging length in periods, e.g. switching = { implicit_averaged = 4 } (the law averages over max(N, (1 + ρ)/(1 − ρ)) periods, so 1 leaves the length to the bound ρ); for the raw one-step estimate write switching = \"implicit_one_step\"",
            ));
        }
        if let Some(MHat::DampedTaskInertia { eps_d }) = self.m_hat
            && !(eps_d.is_finite() && eps_d >= 0.0)
        {
            return Err(Error::new(
                "controller.m_hat.damped_task_inertia.eps_d",
                format!("{eps_d} is not ≥ 0"),
                "use eps_d ≥ 0 (0 = the undamped task inertia, refused where J can be singular)",
            ));
        }
        Ok(())
    }
}

fn positive(field: &str, v: f64, unit: &str) -> Result<()> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(Error::new(
            field,
            format!("{} is not a positive number ({unit})", crate::report::number(v)),
            format!("give {field} > 0 in {unit}"),
        ))
    }
}

impl ControllerSpec {
    /// The kind, without the gains.
    pub fn kind(&self) -> ControllerKind {
        match self {
            ControllerSpec::FiniteTime(_) => ControllerKind::FiniteTime,
            ControllerSpec::ComputedTorque { .. } => ControllerKind::ComputedTorque,
            ControllerSpec::TransposePd { .. } => ControllerKind::TransposePd,
            ControllerSpec::SlidingMode { .. } => ControllerKind::SlidingMode,
            ControllerSpec::PidComputedTorque { .. } => ControllerKind::PidComputedTorque,
            ControllerSpec::SuperTwisting { .. } => ControllerKind::SuperTwisting,
        }
    }

    /// The finite-time law's table, if this is the finite-time law.
    pub fn finite_time(&self) -> Option<&FiniteTimeSpec> {
        match self {
            ControllerSpec::FiniteTime(f) => Some(f),
            _ => None,
        }
    }

    /// [`ControllerSpec::finite_time`], mutable (α studies change α in place).
    pub fn finite_time_mut(&mut self) -> Option<&mut FiniteTimeSpec> {
        match self {
            ControllerSpec::FiniteTime(f) => Some(f),
            _ => None,
        }
    }

    /// The baseline gains, if this is a baseline.
    pub fn baseline_gains(&self) -> Option<BaselineGains> {
        match *self {
            ControllerSpec::FiniteTime(_) => None,
            ControllerSpec::ComputedTorque { kp, kd } => Some(BaselineGains::ComputedTorque { kp, kd }),
            ControllerSpec::TransposePd { kp, kd } => Some(BaselineGains::TransposePd { kp, kd }),
            ControllerSpec::SlidingMode { lambda, k, phi } => {
                Some(BaselineGains::SlidingMode { lambda, k, phi })
            }
            ControllerSpec::PidComputedTorque { kp, kd, ki, i_max } => {
                Some(BaselineGains::PidComputedTorque { kp, kd, ki, i_max })
            }
            ControllerSpec::SuperTwisting { lambda, k1, k2 } => {
                Some(BaselineGains::SuperTwisting { lambda, k1, k2 })
            }
        }
    }

    /// A baseline with the given gains.
    pub fn baseline(gains: BaselineGains) -> ControllerSpec {
        match gains {
            BaselineGains::ComputedTorque { kp, kd } => ControllerSpec::ComputedTorque { kp, kd },
            BaselineGains::TransposePd { kp, kd } => ControllerSpec::TransposePd { kp, kd },
            BaselineGains::SlidingMode { lambda, k, phi } => ControllerSpec::SlidingMode { lambda, k, phi },
            BaselineGains::PidComputedTorque { kp, kd, ki, i_max } => {
                ControllerSpec::PidComputedTorque { kp, kd, ki, i_max }
            }
            BaselineGains::SuperTwisting { lambda, k1, k2 } => {
                ControllerSpec::SuperTwisting { lambda, k1, k2 }
            }
        }
    }

    /// Check the values of the chosen kind.
    pub fn validate(&self) -> Result<()> {
        let checks: &[(&str, f64, &str)] = match *self {
            ControllerSpec::FiniteTime(ref f) => return f.validate(),
            ControllerSpec::ComputedTorque { kp, kd } => &[("kp", kp, "1/s²"), ("kd", kd, "1/s")],
            ControllerSpec::TransposePd { kp, kd } => &[("kp", kp, "N/m"), ("kd", kd, "N·s/m")],
            ControllerSpec::SlidingMode { lambda, k, phi } => {
                &[("lambda", lambda, "1/s"), ("k", k, "m/s²"), ("phi", phi, "m/s")]
            }
            ControllerSpec::PidComputedTorque { kp, kd, ki, i_max } => &[
                ("kp", kp, "1/s²"),
                ("kd", kd, "1/s"),
                ("ki", ki, "1/s³"),
                ("i_max", i_max, "m/s²"),
            ],
            ControllerSpec::SuperTwisting { lambda, k1, k2 } => &[
                ("lambda", lambda, "1/s"),
                ("k1", k1, "m^½/s^(3/2)"),
                ("k2", k2, "m/s³"),
            ],
        };
        for &(name, v, unit) in checks {
            positive(&format!("controller.{name}"), v, unit)?;
        }
        Ok(())
    }
}

fn default_alpha() -> f64 {
    0.9
}
fn default_eta() -> f64 {
    0.05
}

/// How the DESIGN §3 bounds are estimated, and overrides.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoundsSpec {
    /// Factor s ≥ 1 by which the plant's inertia may differ from the model's.
    #[serde(default = "default_safety")]
    pub safety: f64,
    /// Number of joint-space samples.
    #[serde(default = "default_samples")]
    pub samples: usize,
    /// Margin (rad | m) added around the joint box the path sweeps.
    #[serde(default = "default_margin")]
    pub margin: f64,
    /// An explicit joint region instead of the swept one.
    #[serde(default)]
    pub region_lower: Option<Vec<f64>>,
    /// Upper corner of the explicit joint region (rad | m), with `region_lower`.
    #[serde(default)]
    pub region_upper: Option<Vec<f64>>,
    /// Overrides of the estimates.
    #[serde(default)]
    pub rho: Option<f64>,
    /// Overrides μ of the paper's M̂ = μ I (eq. 10; default 2/(λ + Λ)).
    #[serde(default)]
    pub mu: Option<f64>,
    /// Overrides Λmax ≥ ‖M⁻¹‖_F of eq. (9).
    #[serde(default)]
    pub lambda_max: Option<f64>,
    /// Overrides c3 ≥ ‖J‖_F of eq. (9).
    #[serde(default)]
    pub c3: Option<f64>,
    /// Overrides c4 of eq. (9) (the ‖q̇‖‖q̈‖ term).
    #[serde(default)]
    pub c4: Option<f64>,
    /// Overrides c5 of eq. (9) (the ‖q̇‖³ term).
    #[serde(default)]
    pub c5: Option<f64>,
    /// Overrides c6 of eq. (9) (the ‖q̇‖ term).
    #[serde(default)]
    pub c6: Option<f64>,
}

/// Largest `bounds.margin` (rad | m): more than any joint's travel.
pub const MAX_MARGIN: f64 = 100.0;
/// Most bound-estimate samples accepted.
pub const MAX_BOUND_SAMPLES: usize = 100_000;
/// Largest |value| of an explicit bound region (rad | m).
pub const MAX_REGION: f64 = 1e3;

fn default_safety() -> f64 {
    1.4
}
fn default_samples() -> usize {
    400
}
fn default_margin() -> f64 {
    0.1
}

impl Default for BoundsSpec {
    fn default() -> Self {
        BoundsSpec {
            safety: default_safety(),
            samples: default_samples(),
            margin: default_margin(),
            region_lower: None,
            region_upper: None,
            rho: None,
            mu: None,
            lambda_max: None,
            c3: None,
            c4: None,
            c5: None,
            c6: None,
        }
    }
}

/// What to write.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputSpec {
    /// Output directory; default `out/<name>/`.
    #[serde(default)]
    pub dir: Option<PathBuf>,
    /// Write SVG plots.
    #[serde(default = "yes")]
    pub plots: bool,
    /// Write every k-th step to log.csv (1 = all).
    #[serde(default = "one_usize")]
    pub log_every: usize,
}

fn yes() -> bool {
    true
}
fn one_usize() -> usize {
    1
}

impl Default for OutputSpec {
    fn default() -> Self {
        OutputSpec {
            dir: None,
            plots: true,
            log_every: 1,
        }
    }
}

impl Scenario {
    /// Read and check a scenario file.
    pub fn load(path: &Path) -> Result<Scenario> {
        let s = Scenario::load_unvalidated(path)?;
        s.validate().map_err(|e| e.in_file(path))?;
        Ok(s)
    }

    /// Read a scenario file, its TOML syntax, keys and types checked but
    /// not its values ([`Scenario::validate`]): for a command whose flags
    /// override fields first (`--duration` replacing a duration that is no
    /// whole number of the file's steps), and which validates after them.
    pub fn load_unvalidated(path: &Path) -> Result<Scenario> {
        let text = crate::error::read_input_text(path).map_err(|e| {
            Error::unreadable(
                path,
                "scenario file",
                &e,
                "pass an existing TOML file, e.g. --scenario scenarios/default.toml",
            )
        })?;
        Scenario::parse_unvalidated(&text).map_err(|e| e.in_file(path))
    }

    /// Parse and check scenario TOML.
    pub fn parse(text: &str) -> Result<Scenario> {
        let s = Scenario::parse_unvalidated(text)?;
        s.validate()?;
        Ok(s)
    }

    /// Parse scenario TOML without [`Scenario::validate`] (see
    /// [`Scenario::load_unvalidated`]).
    pub fn parse_unvalidated(text: &str) -> Result<Scenario> {
        crate::error::refuse_empty_toml(
            text,
            "scenario",
            "start from a copy of scenarios/default.toml; the keys are in README.md (\"Scenario fields\")",
        )?;
        let s: Scenario = toml::from_str(text).map_err(|e| parse_error(text, &e))?;
        // An unknown shape is a value serde takes (a string): refused here,
        // where the text is, so the error has its line.
        for (i, o) in s.obstacles.iter().enumerate() {
            if !crate::geometry::SHAPES.contains(&o.shape.as_str()) {
                let path = format!("obstacles[{i}].shape");
                let at = key_line(text, &path)
                    .map(|l| format!(", at {}", line_quoted(text, l, None)))
                    .unwrap_or_default();
                return Err(crate::geometry::unknown_shape(&o.shape, &path, &at));
            }
        }
        Ok(s)
    }

    /// What this (valid) scenario does that its author may not expect, as
    /// sentences for the user: today the disturbances' notes
    /// ([`DisturbanceSpec::notes`]). Empty when nothing; never an error.
    pub fn notes(&self) -> Vec<String> {
        let mut notes: Vec<String> = self
            .disturbances
            .iter()
            .enumerate()
            .flat_map(|(i, d)| d.notes(i, self.duration, self.plant.dt))
            .collect();
        // A move over fewer than 10 periods is sampled as a step: its jerk
        // p⃛_d (∝ 1/D³) is what the law feeds forward.
        let dt = self.plant.dt;
        if let Trajectory::PointToPoint { duration, .. } | Trajectory::StretchLine { duration, .. } =
            self.trajectory
            && duration < 10.0 * dt
        {
            notes.push(format!(
                "trajectory.duration = {duration} s is less than 10 control periods (dt = {dt} s): the law samples the move {} time(s), so it meets it as a step",
                (duration / dt).floor()
            ));
        }
        // log.csv is streamed (constant memory), but its size is the user's
        // disk: ≈ 550 bytes a row for a 2-joint arm.
        let rows = (self.duration / dt / self.output.log_every as f64).floor() + 1.0;
        if rows > LARGE_LOG_ROWS {
            notes.push(format!(
                "log.csv will hold {rows:.0} rows (duration / plant.dt / output.log_every), about {:.1} GB for a 2-joint arm: raise output.log_every to keep every k-th step",
                rows * 550.0 / 1e9
            ));
        }
        notes
    }

    /// Check every value that TOML's types alone do not.
    pub fn validate(&self) -> Result<()> {
        check_output_name(&self.name, "name", "the output directory out/<name>/")?;
        if self
            .output
            .dir
            .as_ref()
            .is_some_and(|d| d.as_os_str().to_string_lossy().trim().is_empty())
        {
            return Err(Error::new(
                "output.dir",
                // "." is the working directory and is accepted: an empty
                // path is refused only as a likely slip (a value not filled in).
                "is empty (or blank): an empty path is refused as a likely mistake",
                "name a directory, e.g. dir = \"out/my_run\"; write dir = \".\" for the working directory itself, or leave the key out for out/<name>/",
            ));
        }
        let pos = |field: &str, v: f64, unit: &str| -> Result<()> {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(Error::new(
                    field,
                    format!("{} is not a positive number ({unit})", crate::report::number(v)),
                    format!("give {field} > 0 in {unit}"),
                ))
            }
        };
        pos("duration", self.duration, "s")?;
        pos("plant.dt", self.plant.dt, "s")?;
        check_duration(("duration", self.duration), ("plant.dt", self.plant.dt))?;
        check_substeps("plant.substeps", self.plant.substeps, "use e.g. substeps = 4")?;
        self.model.scale.validate("model.scale")?;
        if self.model.tool.is_some() && self.model.urdf.is_none() {
            return Err(Error::new(
                "model.tool",
                "model.tool names the tool link of model.urdf, and there is no model.urdf: the controller uses the plant's URDF and its tool",
                "remove model.tool ([plant] tool sets the tool of both), or give the controller's own URDF as model.urdf",
            ));
        }
        self.trajectory.validate()?;
        self.controller.validate()?;
        let b = &self.bounds;
        if !(b.safety.is_finite() && b.safety >= 1.0) {
            return Err(Error::new(
                "bounds.safety",
                format!("{} is below 1", b.safety),
                "use a factor ≥ 1 (1.4 = the plant's inertia may be 40 % off)",
            ));
        }
        if b.samples < 10 {
            return Err(Error::new(
                "bounds.samples",
                format!("{} samples are too few", b.samples),
                "use samples ≥ 10",
            ));
        }
        // Each sample costs nested dual-number dynamics; 9e18 of them would
        // exhaust memory before the first step.
        if b.samples > MAX_BOUND_SAMPLES {
            return Err(Error::new(
                "bounds.samples",
                format!("{} samples are more than {MAX_BOUND_SAMPLES}", b.samples),
                "use e.g. samples = 400 (the estimate's cost grows linearly with them)",
            ));
        }
        // A margin beyond any joint's travel is no region (and 1e308 overflows
        // the box's width to inf, so its samples are NaN).
        if !(b.margin.is_finite() && (0.0..=MAX_MARGIN).contains(&b.margin)) {
            return Err(Error::new(
                "bounds.margin",
                format!(
                    "{} is not in [0, {MAX_MARGIN}] (rad | m)",
                    crate::report::number(b.margin)
                ),
                "e.g. margin = 0.1",
            ));
        }
        for (name, v) in [
            ("bounds.region_lower", &b.region_lower),
            ("bounds.region_upper", &b.region_upper),
        ] {
            if let Some(v) = v
                && v.iter().any(|x| !(x.is_finite() && x.abs() <= MAX_REGION))
            {
                return Err(Error::new(
                    name,
                    format!("{v:?} holds a value that is not a finite number within ±{MAX_REGION} (rad | m)"),
                    "give the joint box in rad (revolute) and m (prismatic), e.g. region_lower = [-0.5, 0.8]",
                ));
            }
        }
        if let Some(r) = b.rho
            && !(r.is_finite() && (0.0..1.0).contains(&r))
        {
            return Err(Error::new(
                "bounds.rho",
                format!("ρ = {r} is outside [0, 1)"),
                "eq. (10) needs ρ < 1",
            ));
        }
        if let Some(mu) = b.mu {
            // M̂ = μ I with μ = 0 is no inertia: the law's torque vanishes.
            if !(mu.is_finite() && mu > 0.0) {
                return Err(Error::new(
                    "bounds.mu",
                    format!("μ = {mu} is not a finite number > 0"),
                    "remove the override (μ = 2/(λ + Λ) is estimated) or give μ > 0 (kg)",
                ));
            }
            // Only M̂ = μ I reads μ: an override under the damped task
            // inertia would be ignored in silence.
            if let Ok(cfg) = self.finite_time_config()
                && !matches!(cfg.m_hat, MHat::ScaledIdentity)
            {
                return Err(Error::new(
                    "bounds.mu",
                    "is given, but the controller's M̂ is the damped task inertia, which does not use μ",
                    "remove bounds.mu, or choose M̂ = μ I with controller.m_hat = \"scaled_identity\" (or preset = \"paper\")",
                ));
            }
        }
        for (name, v) in [
            ("lambda_max", b.lambda_max),
            ("c3", b.c3),
            ("c4", b.c4),
            ("c5", b.c5),
            ("c6", b.c6),
        ] {
            if let Some(v) = v
                && !(v.is_finite() && v >= 0.0)
            {
                return Err(Error::new(
                    format!("bounds.{name}"),
                    format!("{} is not a finite number ≥ 0", crate::report::number(v)),
                    "remove the override or give a value ≥ 0",
                ));
            }
        }
        if b.region_lower.is_some() != b.region_upper.is_some() {
            return Err(Error::new(
                "bounds.region_lower/region_upper",
                "only one of the two is given",
                "give both, or neither",
            ));
        }
        for (i, d) in self.disturbances.iter().enumerate() {
            d.validate(i)?;
        }
        for (i, o) in self.obstacles.iter().enumerate() {
            o.geometry(i)?;
        }
        self.sensor.validate(self.plant.dt)?;
        if self.output.log_every == 0 {
            return Err(Error::new(
                "output.log_every",
                "must be ≥ 1",
                "use 1 to log every step",
            ));
        }
        let i = &self.initial;
        if i.q.is_some() == i.task_offset.is_some() {
            return Err(Error::new(
                "initial",
                "give exactly one of initial.q (joint values) and initial.task_offset (m, from the path's start)",
                "e.g. task_offset = [0.03, -0.02]",
            ));
        }
        for (name, v) in [
            ("initial.q", &i.q),
            ("initial.task_offset", &i.task_offset),
            ("initial.q_seed", &i.q_seed),
            ("initial.qd", &i.qd),
        ] {
            if let Some(v) = v
                && v.iter().any(|x| !x.is_finite())
            {
                return Err(Error::new(
                    name,
                    "contains a non-finite number",
                    "write finite numbers",
                ));
            }
        }
        Ok(())
    }

    /// The finite-time law's table, or the error that this scenario runs a baseline.
    pub fn finite_time(&self) -> Result<&FiniteTimeSpec> {
        self.controller.finite_time().ok_or_else(|| {
            Error::new(
                "controller.kind",
                format!(
                    "this needs the finite-time law, the scenario runs kind = \"{}\"",
                    self.controller.kind().name()
                ),
                "use a scenario with kind = \"finite_time\"",
            )
        })
    }

    /// The gains (from `poles` or k1..k3) and α.
    pub fn gains(&self) -> Result<FiniteTimeGains> {
        self.finite_time()?.gains()
    }

    /// The controller configuration (bounds come from estimation).
    pub fn finite_time_config(&self) -> Result<FiniteTimeConfig> {
        self.finite_time()?.config(self.plant.dt)
    }

    /// The output directory.
    pub fn output_dir(&self) -> PathBuf {
        self.output
            .dir
            .clone()
            .unwrap_or_else(|| Path::new("out").join(&self.name))
    }
}

/// Rows of log.csv above which a scenario is noted (≈ 0.5 GB for a 2R arm).
const LARGE_LOG_ROWS: f64 = 1e6;

/// The longest output name (bytes): file systems take 255 bytes a path
/// component, and a run's files add their own names beside it.
pub const MAX_NAME_BYTES: usize = 200;

/// Refuse `name` (the field `field`) where it cannot name `what` (e.g.
/// "the output directory `out/<name>/`"): one path component of at most
/// [`MAX_NAME_BYTES`] ([`is_output_name`]). Its length is checked first: a
/// long name that is otherwise well formed would be told about characters
/// it already gets right. One check for a scenario's and a sweep spec's name.
pub fn check_output_name(name: &str, field: &str, what: &str) -> Result<()> {
    if name.len() > MAX_NAME_BYTES {
        let head: String = name.chars().take(40).collect();
        return Err(Error::new(
            field,
            format!(
                "\"{}…\" is {} bytes long: {what} takes a name of at most {MAX_NAME_BYTES} bytes (UTF-8)",
                head.escape_debug(),
                name.len()
            ),
            format!(
                "shorten {field} to at most {MAX_NAME_BYTES} bytes (e.g. {field} = \"my_scenario\"); a longer text can go in description = \"…\""
            ),
        ));
    }
    if !is_output_name(name) {
        return Err(Error::new(
            field,
            format!(
                "\"{}\" cannot name {what} (it must be one path component)",
                name.escape_debug()
            ),
            format!(
                "use letters, digits, '_', '-' and '.', not starting with '.' nor with or after a space, e.g. {field} = \"my_scenario\""
            ),
        ));
    }
    Ok(())
}

/// Whether `name` is one safe path component for an output directory or
/// file: not empty, no separator or control character, not starting with
/// '.' (so neither `..` nor a hidden file), no leading or trailing
/// whitespace (a directory `out/  /` no one can tell apart), at most
/// [`MAX_NAME_BYTES`] bytes.
pub fn is_output_name(name: &str) -> bool {
    !name.is_empty()
        && name.trim() == name
        && name.len() <= MAX_NAME_BYTES
        && !name.starts_with('.')
        && !name
            .chars()
            .any(|c| c == '/' || c == '\\' || c == ':' || c.is_control())
}

/// `name` made into one safe path component ([`is_output_name`]): every
/// separator, control or ':' character becomes '_', leading dots become '_',
/// and an empty name becomes "robot". For names that come from files the
/// user did not write for this tool (a URDF's `<robot name>`).
pub fn output_name_from(name: &str) -> String {
    let mut s: String = name
        .chars()
        .map(|c| {
            if c == '/' || c == '\\' || c == ':' || c.is_control() {
                '_'
            } else {
                c
            }
        })
        .collect();
    s = s.trim().to_string();
    let dots = s.len() - s.trim_start_matches('.').len();
    s.replace_range(..dots, &"_".repeat(dots));
    if s.is_empty() {
        s = "robot".into();
    }
    while s.len() > MAX_NAME_BYTES {
        s.pop();
    }
    s
}

/// The key of a type error inside an internally tagged table (a
/// `[[disturbances]]` entry, `[trajectory]`), where serde reports only the
/// table: find the entry that fails alone with `message`, then the key
/// (not `kind`) whose removal takes that error away.
fn culprit_key(text: &str, message: &str) -> Option<(String, Option<usize>)> {
    fn fails<T: serde::de::DeserializeOwned>(t: &toml::Table, message: &str) -> bool {
        toml::Value::Table(t.clone())
            .try_into::<T>()
            .err()
            .is_some_and(|e| e.message() == message)
    }
    fn key_of<T: serde::de::DeserializeOwned>(t: &toml::Table, message: &str) -> Option<String> {
        if !fails::<T>(t, message) {
            return None;
        }
        t.keys()
            .filter(|k| k.as_str() != "kind")
            .find(|k| {
                let mut less = t.clone();
                less.remove(k.as_str());
                !fails::<T>(&less, message)
            })
            .cloned()
    }
    let raw: toml::Table = toml::from_str(text).ok()?;
    if let Some(toml::Value::Array(a)) = raw.get("disturbances") {
        for (i, v) in a.iter().enumerate() {
            if let Some(k) = v.as_table().and_then(|t| key_of::<DisturbanceSpec>(t, message)) {
                let path = format!("disturbances[{i}].{k}");
                return Some((path.clone(), key_line(text, &path)));
            }
        }
    }
    if let Some(toml::Value::Table(t)) = raw.get("trajectory")
        && let Some(k) = key_of::<Trajectory>(t, message)
    {
        let path = format!("trajectory.{k}");
        return Some((path.clone(), key_line(text, &path)));
    }
    if let Some(toml::Value::Table(t)) = raw.get("controller")
        && let Some(k) = key_of::<ControllerSpec>(t, message)
    {
        let path = format!("controller.{k}");
        return Some((path.clone(), key_line(text, &path)));
    }
    None
}

/// A table header line without its trailing comment: `[controller]` of
/// `[controller]   # the law`.
fn table_header(line: &str) -> &str {
    line.split('#').next().unwrap_or(line).trim()
}

/// The line (1-based) of the key at `path` (`disturbances[1].coefficient`),
/// from the parser's spans ([`spanned_keys`]).
fn key_line(text: &str, path: &str) -> Option<usize> {
    spanned_keys(text)
        .iter()
        .find(|x| x.path == path)
        .map(|x| line_of(text, x.span.start))
}

/// A TOML or type error as a named error: an unknown or missing key is
/// named `table.key`, with the line it is on and the fix; any other error is
/// named by its line and table.
/// A line of the file as an error quotes it: cut to [`QUOTED_LINE_CHARS`]
/// characters with "…" (a 200 kB line of nested arrays put the reason out
/// of sight at the message's end).
fn quoted_line(line: &str) -> String {
    match line.char_indices().nth(QUOTED_LINE_CHARS) {
        Some((cut, _)) => format!("{}…", &line[..cut]),
        None => line.to_string(),
    }
}

/// The most characters of a line an error quotes ([`quoted_line`]).
const QUOTED_LINE_CHARS: usize = 120;

/// Line `l` (1-based) of `text` as an error places it: "line 17 in
/// [controller] (`epsd = 0.01`)", or without the table where `table` is
/// `None`, its text cut by [`quoted_line`].
fn line_quoted(text: &str, l: usize, table: Option<&str>) -> String {
    let quoted = quoted_line(text.lines().nth(l - 1).unwrap_or("").trim());
    match table {
        Some(t) => format!("line {l} in [{t}] (`{quoted}`)"),
        None => format!("line {l} (`{quoted}`)"),
    }
}

fn parse_error(text: &str, e: &toml::de::Error) -> Error {
    let msg = e.message().to_string();
    let Some(r) = e.span() else {
        return Error::new("scenario", msg, "fix the key or value");
    };
    let key = |prefix: &str| {
        msg.strip_prefix(prefix)
            .and_then(|rest| rest.split('`').next())
            .map(str::to_string)
    };
    let mut l = line_of(text, r.start);
    let header_at = table_at(text, l);
    let header = header_at.as_ref().map(|(_, name)| name.clone());
    // Inside a tagged table the span is the table's: find the line holding
    // an unknown variant's value, so the error names its key.
    let variant_key = match (key("unknown variant `"), &header_at) {
        (Some(v), Some((start, _))) => variant_line(text, *start, &v),
        _ => None,
    }
    .map(|(k, at)| {
        l = at;
        k
    });
    let raw_line = text.lines().nth(l - 1).unwrap_or("").trim();
    let line = quoted_line(raw_line);
    let at = line_quoted(text, l, header.as_deref());
    let table = header.clone().unwrap_or_default();
    let field = |k: &str| {
        if table.is_empty() {
            k.to_string()
        } else {
            format!("{table}.{k}")
        }
    };
    if let Some(k) = key("unknown field `") {
        return unknown_key(text, &msg, &k, r).unwrap_or_else(|| {
            Error::new(
                field(&k),
                format!("{msg}, at {at}"),
                format!(
                    "remove {k}, or use one of the keys listed; every table's keys are in README.md (\"Scenario fields\")"
                ),
            )
        });
    }
    if let Some(k) = variant_key {
        // The entry by its index (`disturbances[2].kind`), from the spans.
        let path = spanned_keys(text)
            .into_iter()
            .find(|x| x.name == k && line_of(text, x.span.start) == l)
            .map_or_else(|| field(&k), |x| x.path);
        let v = key("unknown variant `").unwrap_or_default();
        return match crate::error::suggestion(&v, &expected_names(&msg)) {
            Some(m) => Error::new(
                path,
                format!("{msg}, at {at}, did you mean `{m}`?"),
                format!("write {k} = \"{m}\"; every table's keys are in README.md (\"Scenario fields\")"),
            ),
            None => Error::new(
                path,
                format!("{msg}, at {at}"),
                format!(
                    "use one of the values listed for {k}; every table's keys are in README.md (\"Scenario fields\")"
                ),
            ),
        };
    }
    if let Some(k) = key("missing field `") {
        if table.is_empty() {
            // A top-level key: serde's span is the whole file, so no line.
            return match REQUIRED_TABLES.iter().find(|(name, _)| *name == k) {
                Some((_, example)) => Error::new(
                    format!("[{k}]"),
                    format!("the scenario has no [{k}] table, and it has no default"),
                    format!(
                        "add one, e.g. `[{k}]` followed by {example}; its keys are in README.md (\"Scenario fields\")"
                    ),
                ),
                None => Error::new(
                    k.clone(),
                    format!("the scenario does not set {k}, and it has no default"),
                    format!(
                        "add {k} = … at the top of the file, before the first [table]; the top-level keys are in README.md (\"Scenario fields\")"
                    ),
                ),
            };
        }
        return Error::new(
            field(&k),
            format!("{msg}, in the table headed at {at}"),
            format!("add {k} = … to [{table}]; every table's keys are in README.md (\"Scenario fields\")"),
        );
    }
    // In a tagged table serde points at the table's header: name the key
    // (and its own line) instead.
    let at_header = line.starts_with('[');
    let variant = key("unknown variant `");
    if let Some((key, key_at)) = culprit_key(text, &msg).filter(|_| at_header) {
        let at = match key_at {
            Some(k) => format!("line {k} (`{}`)", text.lines().nth(k - 1).unwrap_or("").trim()),
            None => at,
        };
        // An externally tagged table (`switching = { implicit = … }`):
        // its one key names the variant.
        if let Some(v) = variant
            && let Some(m) = crate::error::suggestion(&v, &expected_names(&msg))
        {
            return Error::new(
                key,
                format!("{msg}, at {at}, did you mean `{m}`?"),
                format!("rename {v} to {m}; every table's keys are in README.md (\"Scenario fields\")"),
            );
        }
        if msg.contains("expected map with a single key") {
            return one_key_table(text, &key, &at);
        }
        return Error::new(
            key,
            format!("{msg}, at {at}"),
            "fix the key or value; the keys of each table are listed in README.md (\"Scenario fields\")",
        );
    }
    if msg.starts_with("duplicate key") {
        return duplicate_key(text, r.start, &at);
    }
    // `model = { … }` and then a `[model.scale]` header: TOML closes an
    // inline table where it ends; name the line that made it.
    if msg.contains("cannot extend value of type inline table") && raw_line.starts_with('[') {
        let path = table_header(raw_line).trim_matches(['[', ']']).trim();
        if let Some((fl, how, fix)) = earlier_table(text, l, path) {
            return Error::new(
                path,
                format!("the header at {at} adds to {how} at line {fl}, which TOML closes where it ends"),
                format!("{fix}; a table is given once"),
            );
        }
    }
    // serde's type names, said in TOML's words with the TOML fix.
    if let Some((before, _)) = msg.split_once("expected struct ") {
        let k = line.split('=').next().unwrap_or("").trim();
        let sub = if table.is_empty() {
            k.to_string()
        } else {
            format!("{table}.{k}")
        };
        return Error::new(
            at,
            format!("{before}expected a table of keys"),
            format!(
                "{k} is a table: write [{sub}] on a line of its own, then its keys; every table's keys are in README.md (\"Scenario fields\")"
            ),
        );
    }
    if msg.contains("invalid type: map, expected a sequence")
        && line.starts_with('[')
        && !line.starts_with("[[")
    {
        return Error::new(
            at,
            format!("{msg}: [{table}] is a list of tables"),
            format!("write [[{table}]] (double brackets) above each entry"),
        );
    }
    Error::new(
        at,
        msg,
        "fix the key or value; the keys of each table are listed in README.md (\"Scenario fields\")",
    )
}

/// The error for an externally tagged table at `path` (`switching = {
/// implicit_averaged = 4, extra = 1 }`) with more than one key: serde says
/// only "expected map with a single key"; name the keys that are not a
/// variant (or, if all are, all but the first) and the variants.
fn one_key_table(text: &str, path: &str, at: &str) -> Error {
    let keys: Vec<String> = spanned_keys(text)
        .into_iter()
        .filter(|x| x.parent == path)
        .map(|x| x.name)
        .collect();
    let variants = variant_names(text, path);
    let variants: Vec<&str> = variants.iter().map(String::as_str).collect();
    let mut extra: Vec<&String> = keys.iter().filter(|k| !variants.contains(&k.as_str())).collect();
    if extra.len() == keys.len() || extra.is_empty() {
        extra = keys.iter().skip(1).collect();
    }
    let tick = |v: &[&str]| v.iter().map(|n| format!("`{n}`")).collect::<Vec<_>>().join(", ");
    let extra: Vec<&str> = extra.iter().map(|k| k.as_str()).collect();
    let name = path.rsplit('.').next().unwrap_or(path);
    let listed = if variants.is_empty() {
        String::new()
    } else {
        format!(", one of {}", tick(&variants))
    };
    Error::new(
        path,
        format!(
            "{name} takes exactly one key, its variant, but it has {}: {} too many, at {at}",
            crate::error::count(keys.len(), "key"),
            tick(&extra)
        ),
        format!(
            "remove {}: {name} = {{ … }} takes exactly one key{listed}; every table's keys are in README.md (\"Scenario fields\")",
            extra.join(", ")
        ),
    )
}

/// The variant names serde expects at `path` (`controller.switching`):
/// the scenario parsed with that value replaced by an unknown variant.
fn variant_names(text: &str, path: &str) -> Vec<String> {
    let Ok(mut raw) = toml::from_str::<toml::Table>(text) else {
        return Vec::new();
    };
    let mut parts = path.split('.').peekable();
    let mut t = &mut raw;
    while let Some(p) = parts.next() {
        let (name, index) = match p.split_once('[') {
            Some((n, i)) => (n, i.trim_end_matches(']').parse::<usize>().ok()),
            None => (p, None),
        };
        if parts.peek().is_none() {
            let mut probe = toml::Table::new();
            probe.insert("\u{1}".into(), toml::Value::Integer(0));
            t.insert(name.into(), toml::Value::Table(probe));
            break;
        }
        let next = match (t.get_mut(name), index) {
            (Some(toml::Value::Table(x)), None) => x,
            (Some(toml::Value::Array(a)), Some(i)) => match a.get_mut(i) {
                Some(toml::Value::Table(x)) => x,
                _ => return Vec::new(),
            },
            _ => return Vec::new(),
        };
        t = next;
    }
    let Err(e) = toml::Value::Table(raw).try_into::<Scenario>() else {
        return Vec::new();
    };
    if !e.message().starts_with("unknown variant `\u{1}`") {
        return Vec::new();
    }
    expected_names(e.message())
        .into_iter()
        .map(str::to_string)
        .collect()
}

/// The error for the parser's "duplicate key" at offset `at_offset`: the
/// key's (or `[table]`'s) path, and both lines.
fn duplicate_key(text: &str, at_offset: usize, at: &str) -> Error {
    let l = line_of(text, at_offset);
    let raw = text.lines().nth(l - 1).unwrap_or("").trim();
    let keys = spanned_keys(text);
    let name: String = text[at_offset.min(text.len())..]
        .chars()
        .take_while(|c| c.is_alphanumeric() || *c == '_' || *c == '-')
        .collect();
    if raw.starts_with('[') {
        // A table header given twice: the parser's tree keeps the second
        // header's span, so the first is the same header on an earlier line.
        let header = table_header(raw);
        let path = header.trim_matches(['[', ']']).trim();
        if let Some(fl) = text.lines().take(l - 1).position(|x| table_header(x) == header) {
            let fl = fl + 1;
            return Error::new(
                path,
                format!("duplicate table: {header} is given at line {fl} and again at {at}"),
                format!(
                    "remove one of the two (line {fl} or line {l}), or merge their keys under one {header}; a table is given once"
                ),
            );
        }
        // QA: the table made earlier another way, which the parser does not
        // name: by a dotted key (`plant.urdf = …` before `[plant]`), or as
        // an array of tables (`[[disturbances]]` before `[disturbances]`).
        if let Some((fl, how, fix)) = earlier_table(text, l, path) {
            return Error::new(
                path,
                format!("duplicate table: {header} is made at line {fl} by {how}, and again at {at}"),
                format!("{fix}; a table is given once"),
            );
        }
    }
    let first = if raw.starts_with('[') {
        None
    } else {
        // A key given twice: the nearest same-named key before it in the
        // same table (of an array, the same entry).
        let table = table_at(text, l).map(|(_, t)| t).unwrap_or_default();
        let strip = |p: &str| {
            let mut s = String::new();
            let mut depth = 0;
            for c in p.chars() {
                match c {
                    '[' => depth += 1,
                    ']' => depth -= 1,
                    _ if depth == 0 => s.push(c),
                    _ => {}
                }
            }
            s
        };
        let before = |x: &&KeyAt| x.name == name && x.span.start < at_offset;
        keys.iter()
            .rev()
            .find(|x| before(x) && (table.is_empty() || strip(&x.parent).starts_with(&table)))
            .or_else(|| keys.iter().rev().find(before))
    };
    let what = if raw.starts_with('[') { "table" } else { "key" };
    match first {
        Some(f) => {
            let fl = line_of(text, f.span.start);
            Error::new(
                f.path.clone(),
                format!("duplicate {what}: it is given at line {fl} and again at {at}"),
                format!("remove one of the two (line {fl} or line {l}); a {what} is given once"),
            )
        }
        None => Error::new(
            at,
            format!("duplicate {what}"),
            format!("remove one of the two; a {what} is given once"),
        ),
    }
}

/// Where the table `path` is made before line `l` (1-based) other than by
/// a `[path]` header: (its line, how, the fix). By a dotted key, at the top
/// level or in a parent table (`plant.urdf = …`, or `scale.mass = …` under
/// `[model]`), or by an `[[path]]` header (an array of tables).
fn earlier_table(text: &str, l: usize, path: &str) -> Option<(usize, String, String)> {
    for (i, x) in text.lines().enumerate().take(l - 1) {
        let code = table_header(x);
        if code.starts_with("[[") && code.trim_matches(['[', ']']).trim() == path {
            return Some((
                i + 1,
                format!("the array-of-tables header [[{path}]]"),
                format!(
                    "write every entry as [[{path}]] (an array of tables), or give the table once as [{path}] with no [[{path}]]"
                ),
            ));
        }
        if code.starts_with('[') {
            continue;
        }
        let Some((key, value)) = code.split_once('=') else {
            continue;
        };
        let key: String = key.split('.').map(str::trim).collect::<Vec<_>>().join(".");
        let full = match table_at(text, i + 1) {
            Some((_, table)) if !table.is_empty() => format!("{table}.{key}"),
            _ => key.clone(),
        };
        // An inline table is closed where it ends: no header may add to it
        // or to a table inside it.
        if value.trim_start().starts_with('{') && (full == path || path.starts_with(&format!("{full}."))) {
            let last = key.rsplit('.').next().unwrap_or(&key);
            let fix = if full == path {
                format!(
                    "write its keys under [{path}] instead of {{ … }}, or give them all in the inline table"
                )
            } else {
                format!(
                    "write {last}'s keys under a [{full}] header instead of {{ … }} (then [{path}] may follow), or give [{path}]'s keys inside the inline table"
                )
            };
            return Some((i + 1, format!("the inline table {key} = {{ … }}"), fix));
        }
        if let Some(rest) = full.strip_prefix(path).and_then(|r| r.strip_prefix('.')) {
            return Some((
                i + 1,
                format!("the dotted key {key}"),
                format!(
                    "move it under [{path}] as {rest} = …, or drop [{path}] and write its keys dotted too"
                ),
            ));
        }
    }
    None
}

/// A key of the scenario file where the TOML parser found it: its path
/// (`disturbances[1].coeficient`), the keys beside it, whether it names a
/// table (`[inital]`, `[[disturbance]]`) and the span of its name.
struct KeyAt {
    path: String,
    /// The path of the table holding it ("" at the top level).
    parent: String,
    name: String,
    siblings: Vec<String>,
    is_table: bool,
    /// Where its name stands.
    span: std::ops::Range<usize>,
    /// Where its value stands: a `[table]`'s header, an array's first one.
    value: std::ops::Range<usize>,
}

/// Every key of `text` with its span, in the order of the file, from the
/// parser's own spans: serde reports an unknown key of a tagged table
/// (`[[disturbances]]`, `[controller]`) at the table, and of the second
/// entry of an array at the array's first header, so the key's own line
/// and entry are found here, not by searching the text.
fn spanned_keys(text: &str) -> Vec<KeyAt> {
    use toml::de::{DeTable, DeValue};
    fn walk(t: &DeTable, parent: &str, out: &mut Vec<KeyAt>) {
        let siblings: Vec<String> = t.keys().map(|k| k.get_ref().to_string()).collect();
        for (k, v) in t.iter() {
            let name = k.get_ref().to_string();
            let path = if parent.is_empty() {
                name.clone()
            } else {
                format!("{parent}.{name}")
            };
            let is_table = match v.get_ref() {
                DeValue::Table(_) => true,
                DeValue::Array(a) => !a.is_empty() && a.iter().all(|x| x.get_ref().is_table()),
                _ => false,
            };
            out.push(KeyAt {
                path: path.clone(),
                parent: parent.to_string(),
                name: name.clone(),
                siblings: siblings.iter().filter(|s| **s != name).cloned().collect(),
                is_table,
                span: k.span(),
                value: v.span(),
            });
            match v.get_ref() {
                DeValue::Table(t) => walk(t, &path, out),
                DeValue::Array(a) => {
                    for (i, x) in a.iter().enumerate() {
                        if let DeValue::Table(t) = x.get_ref() {
                            walk(t, &format!("{path}[{i}]"), out);
                        }
                    }
                }
                _ => {}
            }
        }
    }
    let mut out = Vec::new();
    // Recoverable: of a duplicated key the tree keeps the first, which the
    // duplicate's error names.
    let (doc, _) = DeTable::parse_recoverable(text);
    walk(doc.get_ref(), "", &mut out);
    out.sort_by_key(|k| k.span.start);
    out
}

/// The names serde's message lists after "expected" (`a`, `b`, …).
fn expected_names(msg: &str) -> Vec<&str> {
    msg.split_once("expected")
        .map(|(_, rest)| rest.split('`').skip(1).step_by(2).collect())
        .unwrap_or_default()
}

/// The error for serde's "unknown field `k`" at span `r`: the key's own
/// path and line, and a "did you mean" when a valid name is close. serde
/// points at the key itself in a plain table (`[[obstacles]]`), at the
/// table in a tagged one: then the key is the first `k` under that table
/// whose neighbours are keys serde expects (so of two entries the one it
/// rejected, and a nested `m_hat = { … = { epsd = … } }` at its own line).
fn unknown_key(text: &str, msg: &str, k: &str, r: std::ops::Range<usize>) -> Option<Error> {
    let keys = spanned_keys(text);
    let expected = expected_names(msg);
    let found = keys
        .iter()
        .find(|x| x.name == k && x.span.contains(&r.start))
        .or_else(|| {
            // The table serde points at: the outermost one whose value holds
            // r (an array's span is its first header, which is also its
            // first entry's, so the entry is not known from r).
            let table = keys.iter().find(|x| x.is_table && x.value.contains(&r.start))?;
            let under = |x: &&KeyAt| {
                x.name == k
                    && x.path
                        .strip_prefix(table.path.as_str())
                        .is_some_and(|rest| rest.starts_with(['.', '[']))
            };
            let fits = |x: &&KeyAt| x.siblings.iter().all(|s| expected.contains(&s.as_str()));
            keys.iter()
                .filter(under)
                .find(fits)
                .or_else(|| keys.iter().find(under))
        })?;
    let l = line_of(text, found.span.start);
    let at = line_quoted(text, l, table_at(text, l).map(|(_, t)| t).as_deref());
    let meant = crate::error::suggestion(k, &expected);
    let raw = text.lines().nth(l - 1).unwrap_or("").trim();
    let in_table = if found.parent.is_empty() {
        "at the top level".to_string()
    } else {
        format!("in [{}]", found.parent)
    };
    if found.is_table {
        // A misspelt table name: serde's "unknown field" and the table's
        // path twice (`inital.inital`) read as a key inside it.
        let at = line_quoted(text, l, None);
        let problem = match meant {
            Some(m) => format!("unknown table `{k}` {in_table}, at {at}, did you mean `{m}`?"),
            None => format!(
                "unknown table `{k}` {in_table}, at {at}; the names there are {}",
                expected
                    .iter()
                    .map(|n| format!("`{n}`"))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        };
        let fix = match meant {
            // The header as written with the name replaced, so the fix is
            // the line to write (`[plant.actuator]`, `[[disturbances]]`).
            Some(m) if raw.starts_with('[') => {
                let header = table_header(raw);
                match header.rfind(k) {
                    Some(p) => format!(
                        "write {}{m}{} for {header}; every table's keys are in README.md (\"Scenario fields\")",
                        &header[..p],
                        &header[p + k.len()..]
                    ),
                    None => format!(
                        "rename the table {k} to {m}; every table's keys are in README.md (\"Scenario fields\")"
                    ),
                }
            }
            Some(m) => format!(
                "rename the table {k} to {m}; every table's keys are in README.md (\"Scenario fields\")"
            ),
            None => format!(
                "remove the table `{k}`, or rename it to one of the names listed; every table's keys are in README.md (\"Scenario fields\")"
            ),
        };
        return Some(Error::new(found.path.clone(), problem, fix));
    }
    let fix = match meant {
        Some(m) => format!("rename {k} to {m}; every table's keys are in README.md (\"Scenario fields\")"),
        None => format!(
            "remove {k}, or use one of the keys listed; every table's keys are in README.md (\"Scenario fields\")"
        ),
    };
    let problem = match meant {
        Some(m) => format!("{msg}, at {at}, did you mean `{m}`?"),
        None => format!("{msg}, at {at}"),
    };
    Some(Error::new(found.path.clone(), problem, fix))
}

/// The scenario's tables without a default, each with a minimal example of
/// its keys for the error that finds one missing.
const REQUIRED_TABLES: [(&str, &str); 4] = [
    ("plant", "`urdf = \"robots/scara.urdf\"`"),
    (
        "trajectory",
        "`kind = \"circle\"`, `center = [0.35, 0.25]`, `radius = 0.1`, `period = 4.0`",
    ),
    (
        "initial",
        "`task_offset = [0.0, 0.0]` (start on the path; one entry per task coordinate) or `q = […]` (one per joint)",
    ),
    ("controller", "`kind = \"finite_time\"`"),
];

/// The table holding line `l` (1-based): the index of its header line and
/// its name, without brackets or a trailing comment.
fn table_at(text: &str, l: usize) -> Option<(usize, String)> {
    let (i, x) = text
        .lines()
        .take(l)
        .enumerate()
        .filter(|(_, x)| x.trim_start().starts_with('['))
        .last()?;
    let name = x.trim_start().trim_start_matches('[');
    Some((i, name[..name.find(']').unwrap_or(name.len())].trim().to_string()))
}

/// The key and line (1-based) in the table whose header is line index
/// `header` that holds the quoted value `"value"`.
fn variant_line(text: &str, header: usize, value: &str) -> Option<(String, usize)> {
    let quoted = format!("\"{value}\"");
    for (i, x) in text.lines().enumerate().skip(header + 1) {
        if x.trim_start().starts_with('[') {
            return None;
        }
        let code = x.split('#').next().unwrap_or("");
        if code.contains(&quoted)
            && let Some((k, _)) = code.split_once('=')
        {
            return Some((k.trim().to_string(), i + 1));
        }
    }
    None
}

fn line_of(text: &str, offset: usize) -> usize {
    text[..offset.min(text.len())].matches('\n').count() + 1
}

#[cfg(test)]
mod tests {
    use super::*;

    /// QA: a parse error quoted its whole line, 200 kB of nested arrays,
    /// and the reason stood at the end of it. The line is cut, the reason
    /// follows at once.
    #[test]
    fn a_parse_error_quotes_a_long_line_cut_short() {
        let text = format!("name = \"x\"\nx = {}\n", "[".repeat(200_000));
        let e = Scenario::parse(&text).unwrap_err().to_string();
        assert!(e.len() < 600 && e.contains("line 2") && e.contains("…`)"), "{e}");
    }

    /// The duration a refused duration's fix suggests is itself accepted,
    /// and is printed in at most 12 significant digits (1011 × 0.001 s
    /// read "e.g. 1.0110000000000001 s").
    #[test]
    fn suggested_duration_is_accepted_and_short() {
        let base = Scenario::load(Path::new("scenarios/default.toml")).unwrap();
        for (duration, dt) in [
            (1.0114608979958268, 0.001),
            (2.0, 0.0007),
            (0.3333, 2.5e-4),
            (1e4 + 0.1234, 0.002),
        ] {
            let mut sc = base.clone();
            (sc.duration, sc.plant.dt) = (duration, dt);
            let e = sc.validate().expect_err("not a whole number of periods");
            assert_eq!(e.field, "duration");
            let suggested = e
                .fix
                .split("e.g. ")
                .nth(1)
                .and_then(|r| r.split(" s)").next())
                .unwrap();
            let digits = suggested.chars().filter(char::is_ascii_digit).collect::<String>();
            assert!(
                digits.trim_start_matches('0').len() <= 12,
                "{suggested} in {}",
                e.fix
            );
            sc.duration = suggested.parse().unwrap();
            assert!(
                sc.validate().is_ok(),
                "the suggested {suggested} s at dt = {dt} s is refused"
            );
        }
    }
}
