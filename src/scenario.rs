//! Scenarios: one TOML file fixes a run — robot and plant, the controller's
//! model and mismatch, the path, the initial state, the controller and its
//! options, bounds, disturbances, seed, duration, outputs. Unknown keys are
//! errors; every value is checked before anything runs.

use crate::control::baselines::BaselineGains;
use crate::control::finite_time::{FHatMode, FiniteTimeConfig, MHatChoice};
use crate::control::gains::FiniteTimeGains;
use crate::disturbance::DisturbanceSpec;
use crate::error::{Error, Result};
use crate::model::chain::ParameterScales;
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
    #[serde(default)]
    pub description: String,
    /// Simulated time (s).
    pub duration: f64,
    /// Seed of every random quantity of the run (noise, random forces).
    #[serde(default)]
    pub seed: u64,
    pub plant: PlantSpec,
    #[serde(default)]
    pub model: ModelSpec,
    pub trajectory: Trajectory,
    pub initial: InitialSpec,
    pub controller: ControllerSpec,
    #[serde(default)]
    pub bounds: BoundsSpec,
    #[serde(default)]
    pub disturbances: Vec<DisturbanceSpec>,
    /// The sensor model (default: ideal).
    #[serde(default)]
    pub sensor: SensorSpec,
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
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum PlantKind {
    #[default]
    Engine,
    Analytic,
}

fn default_dt() -> f64 {
    1e-3
}
fn default_substeps() -> usize {
    4
}

/// What the controller believes: its URDF (default: the plant's) and scale factors.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelSpec {
    #[serde(default)]
    pub urdf: Option<PathBuf>,
    #[serde(default)]
    pub scale: ParameterScales,
}

/// The initial state: joint values, or a task-space offset from the path's
/// start solved by the model's IK from `q_seed`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InitialSpec {
    #[serde(default)]
    pub q: Option<Vec<f64>>,
    #[serde(default)]
    pub task_offset: Option<Vec<f64>>,
    /// IK start (picks the elbow branch); default: 0.3 rad on every revolute joint.
    #[serde(default)]
    pub q_seed: Option<Vec<f64>>,
    /// Initial joint velocities (default 0).
    #[serde(default)]
    pub qd: Option<Vec<f64>>,
}

/// Which controller a scenario runs (DESIGN §4, §5).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ControllerKind {
    /// The paper's finite-time law (α = 1: its exponential limit).
    #[default]
    FiniteTime,
    /// Task-space computed torque, inverse J, PD (`kp` 1/s², `kd` 1/s).
    ComputedTorque,
    /// Jacobian-transpose PD with ĥ compensation (`kp` N/m, `kd` N·s/m).
    TransposePd,
    /// Boundary-layer sliding mode, inverse J (`lambda` 1/s, `k` m/s², `phi` m/s).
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

    /// The `[controller]` keys this kind accepts besides `kind`; the first
    /// `required` of them must be given.
    pub fn keys(self) -> (&'static [&'static str], usize) {
        match self {
            ControllerKind::FiniteTime => (
                &[
                    "poles",
                    "k1",
                    "k2",
                    "k3",
                    "alpha",
                    "eta",
                    "f_hat",
                    "m_hat",
                    "eps_d",
                    "compensate_kinematics",
                    "boundary_layer",
                ],
                0,
            ),
            ControllerKind::ComputedTorque | ControllerKind::TransposePd => (&["kp", "kd"], 2),
            ControllerKind::SlidingMode => (&["lambda", "k", "phi"], 3),
            ControllerKind::PidComputedTorque => (&["kp", "kd", "ki", "i_max"], 4),
            ControllerKind::SuperTwisting => (&["lambda", "k1", "k2"], 3),
        }
    }
}

/// The controller and its options. `kind` decides which of the other fields
/// belong (see [`ControllerKind::keys`]); a field of another kind is an error.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerSpec {
    /// `finite_time` (the paper's law, default), `computed_torque`, `transpose_pd`, `sliding_mode`,
    /// `pid_computed_torque`, `super_twisting`.
    #[serde(default)]
    pub kind: ControllerKind,
    /// Triple pole p (1/s) of s³ + k3 s² + k2 s + k1 (k3 = 3p, k2 = 3p², k1 = p³), unless k1..k3 given.
    /// (`super_twisting` reads `k1` (m^½/s^(3/2)) and `k2` (m/s³) as its own gains.)
    #[serde(default)]
    pub poles: Option<f64>,
    #[serde(default)]
    pub k1: Option<f64>,
    #[serde(default)]
    pub k2: Option<f64>,
    #[serde(default)]
    pub k3: Option<f64>,
    /// α ∈ (0, 1]; default 0.9.
    #[serde(default = "default_alpha")]
    pub alpha: f64,
    /// η > 0 (m/s³).
    #[serde(default = "default_eta")]
    pub eta: f64,
    /// `model_based` (default) or `model_free`.
    #[serde(default)]
    pub f_hat: FHatSpec,
    /// `scaled_identity` (default, the paper's) or `damped_task_inertia` [R].
    #[serde(default)]
    pub m_hat: MHatSpec,
    /// ε_d of the damped task inertia (1/kg).
    #[serde(default = "default_eps_d")]
    pub eps_d: f64,
    /// [R] subtract 2 J̇ q̈ + J̈ q̇ inside u.
    #[serde(default)]
    pub compensate_kinematics: bool,
    /// [R] boundary layer δ (m/s²); absent = the pure unit vector.
    #[serde(default)]
    pub boundary_layer: Option<f64>,
    /// Baselines: K_p — computed torque 1/s², transpose PD N/m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kp: Option<f64>,
    /// Baselines: K_d — computed torque 1/s, transpose PD N·s/m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kd: Option<f64>,
    /// Sliding mode: Λ of s = ė + Λ e (1/s).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lambda: Option<f64>,
    /// Sliding mode: switching gain K (m/s²).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub k: Option<f64>,
    /// Sliding mode: boundary layer φ of sat(s/φ) (m/s).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub phi: Option<f64>,
    /// PID computed torque: K_i (1/s³).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ki: Option<f64>,
    /// PID computed torque: anti-windup limit of |K_i ∫e| per axis (m/s²).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub i_max: Option<f64>,
}

impl ControllerSpec {
    /// A `[controller]` table given alone (TOML text with or without the
    /// `[controller]` header), checked like a scenario's.
    pub fn parse(text: &str) -> Result<ControllerSpec> {
        let table: toml::Table = toml::from_str(text).map_err(|e| {
            Error::new(
                "controller",
                e.message().to_string(),
                "write a TOML [controller] table",
            )
        })?;
        let table = match table.get("controller") {
            Some(toml::Value::Table(t)) if table.len() == 1 => t.clone(),
            _ => table,
        };
        check_controller_keys(&table)?;
        let spec: ControllerSpec = toml::Value::Table(table)
            .try_into()
            .map_err(|e: toml::de::Error| {
                Error::new("controller", e.message().to_string(), "fix the key or value")
            })?;
        spec.validate()?;
        Ok(spec)
    }

    /// The baseline gains, if this is a baseline (checked: present, finite, > 0).
    pub fn baseline_gains(&self) -> Result<Option<BaselineGains>> {
        let need = |name: &str, v: Option<f64>, unit: &str| -> Result<f64> {
            match v {
                Some(v) if v.is_finite() && v > 0.0 => Ok(v),
                Some(v) => Err(Error::new(
                    format!("controller.{name}"),
                    format!("{v} is not a positive number ({unit})"),
                    format!("give controller.{name} > 0 in {unit}"),
                )),
                None => Err(Error::new(
                    format!("controller.{name}"),
                    format!("kind = \"{}\" needs {name} ({unit})", self.kind.name()),
                    format!(
                        "add {name} = … to [controller]; {} needs {}",
                        self.kind.name(),
                        self.kind.keys().0.join(", ")
                    ),
                )),
            }
        };
        Ok(match self.kind {
            ControllerKind::FiniteTime => None,
            ControllerKind::ComputedTorque => Some(BaselineGains::ComputedTorque {
                kp: need("kp", self.kp, "1/s²")?,
                kd: need("kd", self.kd, "1/s")?,
            }),
            ControllerKind::TransposePd => Some(BaselineGains::TransposePd {
                kp: need("kp", self.kp, "N/m")?,
                kd: need("kd", self.kd, "N·s/m")?,
            }),
            ControllerKind::SlidingMode => Some(BaselineGains::SlidingMode {
                lambda: need("lambda", self.lambda, "1/s")?,
                k: need("k", self.k, "m/s²")?,
                phi: need("phi", self.phi, "m/s")?,
            }),
            ControllerKind::PidComputedTorque => Some(BaselineGains::PidComputedTorque {
                kp: need("kp", self.kp, "1/s²")?,
                kd: need("kd", self.kd, "1/s")?,
                ki: need("ki", self.ki, "1/s³")?,
                i_max: need("i_max", self.i_max, "m/s²")?,
            }),
            ControllerKind::SuperTwisting => Some(BaselineGains::SuperTwisting {
                lambda: need("lambda", self.lambda, "1/s")?,
                k1: need("k1", self.k1, "m^½/s^(3/2)")?,
                k2: need("k2", self.k2, "m/s³")?,
            }),
        })
    }

    /// A baseline with the given gains (every finite-time field at its default).
    pub fn baseline(gains: BaselineGains) -> ControllerSpec {
        let mut spec: ControllerSpec = toml::from_str("").expect("every field has a default");
        match gains {
            BaselineGains::ComputedTorque { kp, kd } => {
                spec.kind = ControllerKind::ComputedTorque;
                (spec.kp, spec.kd) = (Some(kp), Some(kd));
            }
            BaselineGains::TransposePd { kp, kd } => {
                spec.kind = ControllerKind::TransposePd;
                (spec.kp, spec.kd) = (Some(kp), Some(kd));
            }
            BaselineGains::SlidingMode { lambda, k, phi } => {
                spec.kind = ControllerKind::SlidingMode;
                (spec.lambda, spec.k, spec.phi) = (Some(lambda), Some(k), Some(phi));
            }
            BaselineGains::PidComputedTorque { kp, kd, ki, i_max } => {
                spec.kind = ControllerKind::PidComputedTorque;
                (spec.kp, spec.kd, spec.ki, spec.i_max) = (Some(kp), Some(kd), Some(ki), Some(i_max));
            }
            BaselineGains::SuperTwisting { lambda, k1, k2 } => {
                spec.kind = ControllerKind::SuperTwisting;
                (spec.lambda, spec.k1, spec.k2) = (Some(lambda), Some(k1), Some(k2));
            }
        }
        spec
    }

    /// Check the fields of the chosen kind, and that the optional fields of
    /// the other kinds are absent (the defaulted finite-time fields can only be
    /// caught in the file, by [`check_controller_keys`]).
    pub fn validate(&self) -> Result<()> {
        let (own, _) = self.kind.keys();
        let given = [
            ("poles", self.poles.is_some()),
            ("k1", self.k1.is_some()),
            ("k2", self.k2.is_some()),
            ("k3", self.k3.is_some()),
            ("boundary_layer", self.boundary_layer.is_some()),
            ("kp", self.kp.is_some()),
            ("kd", self.kd.is_some()),
            ("lambda", self.lambda.is_some()),
            ("k", self.k.is_some()),
            ("phi", self.phi.is_some()),
            ("ki", self.ki.is_some()),
            ("i_max", self.i_max.is_some()),
        ];
        if let Some((name, _)) = given.iter().find(|(name, set)| *set && !own.contains(name)) {
            return Err(foreign_key(self.kind, name));
        }
        self.baseline_gains()?;
        Ok(())
    }
}

fn foreign_key(kind: ControllerKind, key: &str) -> Error {
    Error::new(
        format!("controller.{key}"),
        format!("{key} does not belong to kind = \"{}\"", kind.name()),
        format!(
            "remove {key}, or choose the kind it belongs to; {} takes {}",
            kind.name(),
            kind.keys().0.join(", ")
        ),
    )
}

/// Every key of a raw `[controller]` table must belong to its kind.
pub fn check_controller_keys(table: &toml::Table) -> Result<()> {
    let kind: ControllerKind = match table.get("kind") {
        None => ControllerKind::FiniteTime,
        Some(v) => v.clone().try_into().map_err(|_| {
            Error::new(
                "controller.kind",
                format!("unknown controller {v}"),
                "use kind = \"finite_time\", \"computed_torque\", \"transpose_pd\", \"sliding_mode\", \"pid_computed_torque\" or \"super_twisting\"",
            )
        })?,
    };
    let (own, _) = kind.keys();
    for key in table.keys() {
        if key != "kind" && !own.contains(&key.as_str()) {
            return Err(foreign_key(kind, key));
        }
    }
    Ok(())
}

fn default_alpha() -> f64 {
    0.9
}
fn default_eta() -> f64 {
    0.05
}
fn default_eps_d() -> f64 {
    0.0
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FHatSpec {
    #[default]
    ModelBased,
    ModelFree,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MHatSpec {
    #[default]
    ScaledIdentity,
    DampedTaskInertia,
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
    #[serde(default)]
    pub region_upper: Option<Vec<f64>>,
    /// Overrides of the estimates.
    #[serde(default)]
    pub rho: Option<f64>,
    #[serde(default)]
    pub mu: Option<f64>,
    #[serde(default)]
    pub lambda_max: Option<f64>,
    #[serde(default)]
    pub c3: Option<f64>,
    #[serde(default)]
    pub c4: Option<f64>,
    #[serde(default)]
    pub c5: Option<f64>,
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
        toml::from_str("").expect("all fields have defaults")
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
        let text = std::fs::read_to_string(path).map_err(|e| {
            Error::new(
                "scenario file",
                format!("cannot read it: {e}"),
                "pass an existing TOML file, e.g. --scenario scenarios/default.toml",
            )
            .in_file(path)
        })?;
        Scenario::parse(&text).map_err(|e| e.in_file(path))
    }

    /// Parse and check scenario TOML.
    pub fn parse(text: &str) -> Result<Scenario> {
        let s: Scenario = toml::from_str(text).map_err(|e| {
            // Name the place: line number, the table it is in, and the line itself.
            let span = e
                .span()
                .map(|r| {
                    let l = line_of(text, r.start);
                    let line = text.lines().nth(l - 1).unwrap_or("").trim();
                    let table = text
                        .lines()
                        .take(l)
                        .filter(|x| x.trim_start().starts_with('['))
                        .last()
                        .map(|x| format!(" in {}", x.trim()))
                        .unwrap_or_default();
                    format!("line {l}{table} (`{line}`)")
                })
                .unwrap_or_else(|| "scenario".into());
            Error::new(
                span,
                e.message().to_string(),
                "fix the key or value; the keys of each table are listed in README.md (\"Scenario fields\")",
            )
        })?;
        // Keys of another controller kind (TOML types alone cannot tell).
        if let Ok(raw) = toml::from_str::<toml::Table>(text)
            && let Some(toml::Value::Table(c)) = raw.get("controller")
        {
            check_controller_keys(c)?;
        }
        s.validate()?;
        Ok(s)
    }

    /// Check every value that TOML's types alone do not.
    pub fn validate(&self) -> Result<()> {
        let pos = |field: &str, v: f64, unit: &str| -> Result<()> {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(Error::new(
                    field,
                    format!("{v} is not a positive number ({unit})"),
                    format!("give {field} > 0 in {unit}"),
                ))
            }
        };
        pos("duration", self.duration, "s")?;
        pos("plant.dt", self.plant.dt, "s")?;
        if self.duration / self.plant.dt > 1e8 {
            return Err(Error::new(
                "duration",
                "more than 10⁸ steps",
                "shorten duration or raise plant.dt",
            ));
        }
        if self.plant.substeps == 0 || self.plant.substeps > 1000 {
            return Err(Error::new(
                "plant.substeps",
                format!("{} is outside 1…1000", self.plant.substeps),
                "use e.g. substeps = 4",
            ));
        }
        self.model.scale.validate("model.scale")?;
        self.trajectory.validate()?;
        let c = &self.controller;
        c.validate()?;
        if c.kind == ControllerKind::FiniteTime {
            self.gains()?.validate()?;
            pos("controller.eta", c.eta, "m/s³")?;
            if let Some(d) = c.boundary_layer {
                pos("controller.boundary_layer", d, "m/s²")?;
            }
            if !(c.eps_d.is_finite() && c.eps_d >= 0.0) {
                return Err(Error::new(
                    "controller.eps_d",
                    format!("{} is not ≥ 0", c.eps_d),
                    "use eps_d ≥ 0 (0 = the undamped task inertia)",
                ));
            }
        }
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
                format!("{} is not in [0, {MAX_MARGIN}] (rad | m)", b.margin),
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
        for (name, v) in [
            ("mu", b.mu),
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
                    format!("{v} is not a finite number ≥ 0"),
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

    /// The gains (from `poles` or k1..k3) and α.
    pub fn gains(&self) -> Result<FiniteTimeGains> {
        let c = &self.controller;
        match (c.poles, c.k1, c.k2, c.k3) {
            (Some(p), None, None, None) => {
                if !(p.is_finite() && p > 0.0) {
                    return Err(Error::new(
                        "controller.poles",
                        format!("p = {p} is not > 0"),
                        "give the triple pole's magnitude, e.g. poles = 8",
                    ));
                }
                Ok(FiniteTimeGains::triple_pole(p, c.alpha))
            }
            (None, Some(k1), Some(k2), Some(k3)) => Ok(FiniteTimeGains {
                k1,
                k2,
                k3,
                alpha: c.alpha,
            }),
            _ => Err(Error::new(
                "controller.poles / k1, k2, k3",
                "give either poles or all three of k1, k2, k3",
                "e.g. poles = 8 (k3 = 24, k2 = 192, k1 = 512)",
            )),
        }
    }

    /// The controller configuration (bounds come from estimation).
    pub fn finite_time_config(&self) -> Result<FiniteTimeConfig> {
        let c = &self.controller;
        Ok(FiniteTimeConfig {
            gains: self.gains()?,
            eta: c.eta,
            period: self.plant.dt,
            f_hat: match c.f_hat {
                FHatSpec::ModelBased => FHatMode::ModelBased,
                FHatSpec::ModelFree => FHatMode::ModelFree,
            },
            m_hat: match c.m_hat {
                MHatSpec::ScaledIdentity => MHatChoice::ScaledIdentity,
                MHatSpec::DampedTaskInertia => MHatChoice::DampedTaskInertia { eps_d: c.eps_d },
            },
            compensate_kinematics: c.compensate_kinematics,
            boundary_layer: c.boundary_layer,
        })
    }

    /// The output directory.
    pub fn output_dir(&self) -> PathBuf {
        self.output
            .dir
            .clone()
            .unwrap_or_else(|| Path::new("out").join(&self.name))
    }
}

fn line_of(text: &str, offset: usize) -> usize {
    text[..offset.min(text.len())].matches('\n').count() + 1
}
