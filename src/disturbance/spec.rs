//! The `[[disturbances]]` entries of a scenario, and their checks.
//!
//! Every entry has a `kind` and the keys of that kind (unknown keys are
//! errors). Forces act at a point of a link: `link` names a URDF link
//! (default: the tool link) and `point` a point in that link's frame (m,
//! default its origin, which for the tool link is the tool point); force
//! vectors and directions are in the world frame. Every entry also takes
//! `bound_scale` (default 1): the bounds α0, α1 the controller is told are
//! the true ones × this factor — below 1 the bound is deliberately
//! understated, above 1 overstated (DESIGN §1, §3).
//!
//! ```toml
//! [[disturbances]]
//! kind = "sinusoid_force"
//! amplitude = 5.0          # N
//! frequency = 1.0          # Hz
//! direction = [1, 0, 0]    # world frame
//! link = "link2"           # optional, default: the tool link
//! point = [0.3, 0, 0]      # optional, m in the link's frame
//! ```

use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};

fn one() -> f64 {
    1.0
}

fn default_components() -> usize {
    8
}

fn all_axes() -> [f64; 3] {
    [1.0, 1.0, 1.0]
}

/// One entry of a scenario's `[[disturbances]]` list (all contact-free).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum DisturbanceSpec {
    /// Viscous joint friction τ_f = −b q̇ on every joint (`coefficient` b in
    /// N·m·s/rad | N·s/m), unknown to the controller; globally unbounded.
    ViscousFriction {
        /// Viscous coefficient b (N·m·s/rad | N·s/m), the same on every joint.
        coefficient: f64,
        /// Factor on the bounds α0, α1 the controller is told (1: the true ones;
        /// below 1 understated, above 1 overstated; DESIGN §1, §3).
        #[serde(default = "one")]
        bound_scale: f64,
    },
    /// Smoothed Coulomb friction τ_f = −F_c tanh(q̇ / v_s) on every joint
    /// (`force` F_c in N·m | N, `smoothing_velocity` v_s in rad/s | m/s).
    CoulombFriction {
        /// Coulomb level F_c (N·m | N), the same on every joint.
        force: f64,
        /// Smoothing velocity v_s of the tanh (rad/s | m/s), > 0.
        smoothing_velocity: f64,
        /// Factor on the bounds α0, α1 the controller is told (1: the true ones;
        /// below 1 understated, above 1 overstated; DESIGN §1, §3).
        #[serde(default = "one")]
        bound_scale: f64,
    },
    /// A constant force F (N, world frame).
    ConstantForce {
        /// The force F (N, world frame).
        force: [f64; 3],
        /// URDF link the force acts on; `None`: the tool link.
        #[serde(default)]
        link: Option<String>,
        /// Point of application in the link's frame (m); `None`: the link's
        /// origin, which for the tool link is the tool point.
        #[serde(default)]
        point: Option<[f64; 3]>,
        /// Factor on the bounds α0, α1 the controller is told (1: the true ones;
        /// below 1 understated, above 1 overstated; DESIGN §1, §3).
        #[serde(default = "one")]
        bound_scale: f64,
    },
    /// F(t) = amplitude · sin(2π frequency t + phase) · direction/‖direction‖.
    SinusoidForce {
        /// Peak force (N).
        amplitude: f64,
        /// Frequency (Hz).
        frequency: f64,
        /// Phase at t = 0 (rad); default 0.
        #[serde(default)]
        phase: f64,
        /// Direction of the force in the world frame (normalized by the code).
        direction: [f64; 3],
        /// URDF link the force acts on; `None`: the tool link.
        #[serde(default)]
        link: Option<String>,
        /// Point of application in the link's frame (m); `None`: the link's
        /// origin, which for the tool link is the tool point.
        #[serde(default)]
        point: Option<[f64; 3]>,
        /// Factor on the bounds α0, α1 the controller is told (1: the true ones;
        /// below 1 understated, above 1 overstated; DESIGN §1, §3).
        #[serde(default = "one")]
        bound_scale: f64,
    },
    /// F(t) = (initial + rate · t) · direction/‖direction‖: grows without bound.
    RampForce {
        /// Force at t = 0 (N); default 0.
        #[serde(default)]
        initial: f64,
        /// Growth rate of the force (N/s).
        rate: f64,
        /// Direction of the force in the world frame (normalized by the code).
        direction: [f64; 3],
        /// URDF link the force acts on; `None`: the tool link.
        #[serde(default)]
        link: Option<String>,
        /// Point of application in the link's frame (m); `None`: the link's
        /// origin, which for the tool link is the tool point.
        #[serde(default)]
        point: Option<[f64; 3]>,
        /// Factor on the bounds α0, α1 the controller is told (1: the true ones;
        /// below 1 understated, above 1 overstated; DESIGN §1, §3).
        #[serde(default = "one")]
        bound_scale: f64,
    },
    /// Drag F = −coefficient · v_p (N·s/m), v_p the world velocity of the
    /// point: state-dependent and unbounded.
    Drag {
        /// Drag coefficient (N·s/m).
        coefficient: f64,
        /// URDF link the force acts on; `None`: the tool link.
        #[serde(default)]
        link: Option<String>,
        /// Point of application in the link's frame (m); `None`: the link's
        /// origin, which for the tool link is the tool point.
        #[serde(default)]
        point: Option<[f64; 3]>,
        /// Factor on the bounds α0, α1 the controller is told (1: the true ones;
        /// below 1 understated, above 1 overstated; DESIGN §1, §3).
        #[serde(default = "one")]
        bound_scale: f64,
    },
    /// Smooth seeded random force: a sum of `components` sinusoids of
    /// amplitude `amplitude`/`components` each, frequencies uniform in
    /// (0, `max_frequency`] Hz, random phases and random unit directions
    /// within the world `axes` (weights, default [1, 1, 1]), drawn from the
    /// scenario seed: ‖F‖ ≤ amplitude, ‖Ḟ‖ ≤ 2π · max_frequency · amplitude.
    RandomForce {
        /// Bound on ‖F‖ (N): the sum of the component amplitudes.
        amplitude: f64,
        /// Highest component frequency (Hz).
        max_frequency: f64,
        /// Number of sinusoids summed; default 8.
        #[serde(default = "default_components")]
        components: usize,
        /// Weights of the world x, y, z axes in the random directions
        /// (default [1, 1, 1]; e.g. [1, 1, 0] keeps the force horizontal).
        #[serde(default = "all_axes")]
        axes: [f64; 3],
        /// URDF link the force acts on; `None`: the tool link.
        #[serde(default)]
        link: Option<String>,
        /// Point of application in the link's frame (m); `None`: the link's
        /// origin, which for the tool link is the tool point.
        #[serde(default)]
        point: Option<[f64; 3]>,
        /// Factor on the bounds α0, α1 the controller is told (1: the true ones;
        /// below 1 understated, above 1 overstated; DESIGN §1, §3).
        #[serde(default = "one")]
        bound_scale: f64,
    },
    /// A smooth hit: F(t) = peak · ½(1 − cos(2π (t − start)/duration)) ·
    /// direction/‖direction‖ for start ≤ t ≤ start + duration, else 0 (C¹).
    PulseForce {
        /// Peak force at mid-pulse (N).
        peak: f64,
        /// Start time of the pulse (s).
        start: f64,
        /// Length of the pulse (s), > 0.
        duration: f64,
        /// Direction of the force in the world frame (normalized by the code).
        direction: [f64; 3],
        /// URDF link the force acts on; `None`: the tool link.
        #[serde(default)]
        link: Option<String>,
        /// Point of application in the link's frame (m); `None`: the link's
        /// origin, which for the tool link is the tool point.
        #[serde(default)]
        point: Option<[f64; 3]>,
        /// Factor on the bounds α0, α1 the controller is told (1: the true ones;
        /// below 1 understated, above 1 overstated; DESIGN §1, §3).
        #[serde(default = "one")]
        bound_scale: f64,
    },
    /// A point-mass payload at a point of a link (default: the tool point)
    /// whose mass ramps from `mass_from` to `mass_to` (kg) over
    /// [start, start + duration] by the quintic smoothstep (C²), in the
    /// plant only: the link's mass, centre of mass and inertia change.
    PayloadRamp {
        /// Payload mass before the ramp (kg).
        mass_from: f64,
        /// Payload mass after the ramp (kg).
        mass_to: f64,
        /// Start time of the ramp (s).
        start: f64,
        /// Length of the ramp (s).
        duration: f64,
        /// URDF link carrying the payload; `None`: the tool link.
        #[serde(default)]
        link: Option<String>,
        /// Where the point mass sits, in the link's frame (m); `None`: the
        /// link's origin, which for the tool link is the tool point.
        #[serde(default)]
        point: Option<[f64; 3]>,
        /// Factor on the bounds α0, α1 the controller is told (1: the true ones;
        /// below 1 understated, above 1 overstated; DESIGN §1, §3).
        #[serde(default = "one")]
        bound_scale: f64,
    },
}

impl DisturbanceSpec {
    /// `bound_scale` of the entry.
    pub fn bound_scale(&self) -> f64 {
        match *self {
            DisturbanceSpec::ViscousFriction { bound_scale, .. }
            | DisturbanceSpec::CoulombFriction { bound_scale, .. }
            | DisturbanceSpec::ConstantForce { bound_scale, .. }
            | DisturbanceSpec::SinusoidForce { bound_scale, .. }
            | DisturbanceSpec::RampForce { bound_scale, .. }
            | DisturbanceSpec::Drag { bound_scale, .. }
            | DisturbanceSpec::RandomForce { bound_scale, .. }
            | DisturbanceSpec::PulseForce { bound_scale, .. }
            | DisturbanceSpec::PayloadRamp { bound_scale, .. } => bound_scale,
        }
    }

    /// What a run of `duration` s with control period `dt` s makes of this
    /// entry (`disturbances[i]`) that its author may not expect, as
    /// sentences; empty when nothing. A pulse or payload ramp starting at or
    /// after the run's end never acts, or the payload keeps its initial mass
    /// (e.g. a scenario cut short by `--duration`). A force oscillating faster than half the control rate
    /// is evaluated once per period and held over it (`sim::closed_loop`),
    /// so the plant feels it aliased, not at its frequency. Neither is an
    /// error: the run is what the scenario says.
    pub fn notes(&self, i: usize, duration: f64, dt: f64) -> Vec<String> {
        let mut notes = Vec::new();
        let nyquist = 0.5 / dt;
        match *self {
            DisturbanceSpec::PulseForce { start, .. } if start >= duration => {
                notes.push(format!(
                    "disturbances[{i}] (pulse_force) starts at {start} s, at or after the run's end ({duration} s): it never acts"
                ));
            }
            // Shorter than two periods: the force, evaluated once per
            // period, is felt at one instant as a one-period step, or not
            // at all when no instant falls inside it.
            DisturbanceSpec::PulseForce {
                start,
                duration: length,
                ..
            } if length < 2.0 * dt => {
                let first = (start / dt - 1e-9).ceil().max(0.0);
                let instants = ((start + length) / dt - 1e-9).ceil() - first;
                notes.push(if instants < 1.0 {
                    format!(
                        "disturbances[{i}] (pulse_force) lasts {length} s from {start} s and no control instant (every dt = {dt} s) falls inside it: the force is evaluated once per period, so it never acts"
                    )
                } else {
                    format!(
                        "disturbances[{i}] (pulse_force) lasts {length} s, less than two control periods (dt = {dt} s): the force is evaluated once per period, so the plant feels it at {instants:.0} instant(s), as a one-period step"
                    )
                });
            }
            DisturbanceSpec::PayloadRamp { start, mass_from, .. } if start >= duration => {
                notes.push(if mass_from == 0.0 {
                    format!(
                        "disturbances[{i}] (payload_ramp) starts at {start} s, at or after the run's end ({duration} s): it never acts"
                    )
                } else {
                    format!(
                        "disturbances[{i}] (payload_ramp) starts at {start} s, at or after the run's end ({duration} s): the payload keeps mass_from = {mass_from} kg all run"
                    )
                });
            }
            DisturbanceSpec::SinusoidForce { frequency, .. } if frequency > nyquist => {
                notes.push(format!(
                    "disturbances[{i}].frequency = {} Hz is above half the control rate ({nyquist} Hz at dt = {dt} s): the force is evaluated once per period, so the plant feels it aliased",
                    crate::report::number(frequency)
                ));
            }
            DisturbanceSpec::RandomForce { max_frequency, .. } if max_frequency > nyquist => {
                notes.push(format!(
                    "disturbances[{i}].max_frequency = {} Hz is above half the control rate ({nyquist} Hz at dt = {dt} s): its faster components are evaluated once per period, so the plant feels them aliased",
                    crate::report::number(max_frequency)
                ));
            }
            _ => {}
        }
        notes
    }

    /// The link and point of a force or payload (None for joint friction).
    pub fn site(&self) -> Option<(Option<&str>, Option<[f64; 3]>)> {
        match self {
            DisturbanceSpec::ViscousFriction { .. } | DisturbanceSpec::CoulombFriction { .. } => None,
            DisturbanceSpec::ConstantForce { link, point, .. }
            | DisturbanceSpec::SinusoidForce { link, point, .. }
            | DisturbanceSpec::RampForce { link, point, .. }
            | DisturbanceSpec::Drag { link, point, .. }
            | DisturbanceSpec::RandomForce { link, point, .. }
            | DisturbanceSpec::PulseForce { link, point, .. }
            | DisturbanceSpec::PayloadRamp { link, point, .. } => Some((link.as_deref(), *point)),
        }
    }

    /// Check every value that TOML's types alone do not (link names are
    /// checked against the robot when the run is set up).
    pub fn validate(&self, index: usize) -> Result<()> {
        let field = |name: &str| format!("disturbances[{index}].{name}");
        let check = Checker { field: &field };
        check.nonneg("bound_scale", self.bound_scale(), "1 = the true bound")?;
        if let Some((_, Some(p))) = self.site() {
            check.finite3("point", &p)?;
            // The URDF's own bound on offsets: no arm's link is this large,
            // and a force there only overflows the law's bounds.
            let limit = crate::model::urdf::MAX_OFFSET;
            let far = p.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            if far > limit {
                return Err(Error::new(
                    field("point"),
                    format!(
                        "{p:?} has a component of {far:.3e} m, more than {limit} m from the link's origin"
                    ),
                    "give the point in metres in the link's frame (e.g. point = [0.1, 0, 0]), or leave it out for the link's origin",
                ));
            }
        }
        match self {
            DisturbanceSpec::ViscousFriction { coefficient, .. } => {
                check.nonneg("coefficient", *coefficient, "N·m·s/rad, e.g. coefficient = 2")
            }
            DisturbanceSpec::CoulombFriction {
                force,
                smoothing_velocity,
                ..
            } => {
                check.nonneg("force", *force, "N·m, e.g. force = 0.5")?;
                check.positive("smoothing_velocity", *smoothing_velocity, "rad/s, e.g. 0.01")
            }
            DisturbanceSpec::ConstantForce { force, .. } => check.finite3("force", force),
            DisturbanceSpec::SinusoidForce {
                amplitude,
                frequency,
                phase,
                direction,
                ..
            } => {
                check.nonneg("amplitude", *amplitude, "N, e.g. amplitude = 5")?;
                check.nonneg("frequency", *frequency, "Hz, e.g. frequency = 1")?;
                check.finite("phase", *phase, "rad")?;
                check.direction(direction)
            }
            DisturbanceSpec::RampForce {
                initial,
                rate,
                direction,
                ..
            } => {
                check.finite("initial", *initial, "N")?;
                check.finite("rate", *rate, "N/s")?;
                check.direction(direction)
            }
            DisturbanceSpec::Drag { coefficient, .. } => {
                check.nonneg("coefficient", *coefficient, "N·s/m, e.g. coefficient = 5")
            }
            DisturbanceSpec::RandomForce {
                amplitude,
                max_frequency,
                components,
                axes,
                ..
            } => {
                check.nonneg("amplitude", *amplitude, "N, e.g. amplitude = 3")?;
                check.positive("max_frequency", *max_frequency, "Hz, e.g. max_frequency = 2")?;
                if !(1..=1000).contains(components) {
                    return Err(Error::new(
                        field("components"),
                        format!("{components} sinusoids is outside 1…1000"),
                        "use e.g. components = 8",
                    ));
                }
                if !(axes.iter().all(|a| a.is_finite() && *a >= 0.0) && axes.iter().any(|a| *a > 0.0)) {
                    return Err(Error::new(
                        field("axes"),
                        format!("{axes:?} must be weights ≥ 0, not all 0"),
                        "e.g. axes = [1, 1, 0] for forces in the world x-y plane",
                    ));
                }
                Ok(())
            }
            DisturbanceSpec::PulseForce {
                peak,
                start,
                duration,
                direction,
                ..
            } => {
                check.nonneg("peak", *peak, "N, e.g. peak = 10")?;
                check.nonneg("start", *start, "s")?;
                check.positive("duration", *duration, "s, e.g. duration = 0.2")?;
                check.direction(direction)
            }
            DisturbanceSpec::PayloadRamp {
                mass_from,
                mass_to,
                start,
                duration,
                ..
            } => {
                check.mass("mass_from", *mass_from, "kg")?;
                check.mass("mass_to", *mass_to, "kg, e.g. mass_to = 0.5")?;
                check.nonneg("start", *start, "s")?;
                check.positive("duration", *duration, "s, e.g. duration = 0.5")
            }
        }
    }
}

/// Field checks with `disturbances[i].<name>` errors.
struct Checker<'a> {
    field: &'a dyn Fn(&str) -> String,
}

impl Checker<'_> {
    fn finite(&self, name: &str, v: f64, unit: &str) -> Result<()> {
        if v.is_finite() {
            Ok(())
        } else {
            Err(Error::new(
                (self.field)(name),
                format!("{} is not a finite number", crate::report::number(v)),
                format!("give a finite value ({unit})"),
            ))
        }
    }

    fn nonneg(&self, name: &str, v: f64, hint: &str) -> Result<()> {
        if v.is_finite() && v >= 0.0 {
            Ok(())
        } else {
            Err(Error::new(
                (self.field)(name),
                format!("{} is not a finite number ≥ 0", crate::report::number(v)),
                format!("give a value ≥ 0 ({hint})"),
            ))
        }
    }

    /// A payload mass (kg): ≥ 0 and at most a URDF link's bound
    /// ([`MAX_MASS`](crate::model::urdf::MAX_MASS)): beside a link of a
    /// few kg, a point mass of 1e50 kg rounds the combined inertia to one
    /// that is not positive semi-definite.
    fn mass(&self, name: &str, v: f64, hint: &str) -> Result<()> {
        self.nonneg(name, v, hint)?;
        let max = crate::model::urdf::MAX_MASS;
        if v > max {
            return Err(Error::new(
                (self.field)(name),
                format!(
                    "{} kg is beyond the {} kg a link may weigh (URDF masses are held to it too)",
                    crate::report::number(v),
                    crate::report::number(max)
                ),
                format!("give a mass ≤ {} ({hint})", crate::report::number(max)),
            ));
        }
        Ok(())
    }

    fn positive(&self, name: &str, v: f64, hint: &str) -> Result<()> {
        if v.is_finite() && v > 0.0 {
            Ok(())
        } else {
            Err(Error::new(
                (self.field)(name),
                format!("{} is not a finite number > 0", crate::report::number(v)),
                format!("give a value > 0 ({hint})"),
            ))
        }
    }

    fn finite3(&self, name: &str, v: &[f64; 3]) -> Result<()> {
        if v.iter().all(|x| x.is_finite()) {
            Ok(())
        } else {
            Err(Error::new(
                (self.field)(name),
                format!("{v:?} has a non-finite entry"),
                "give three finite numbers (x, y, z)",
            ))
        }
    }

    fn direction(&self, d: &[f64; 3]) -> Result<()> {
        self.finite3("direction", d)?;
        if d.iter().all(|x| *x == 0.0) {
            return Err(Error::new(
                (self.field)("direction"),
                "is the zero vector",
                "give a non-zero direction (world frame), e.g. direction = [1, 0, 0]",
            ));
        }
        Ok(())
    }
}
