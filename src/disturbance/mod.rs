//! Contact-free disturbances D of eq. (1), each with the bounds the
//! controller is told: α0 ≥ ‖D‖ and α1 ≥ ‖Ḋ‖ in joint space (DESIGN §1, §3).
//! The controller receives only α1 (through the [`RateBound`] closure of the
//! finite-time law; α0 is logged and reported), never the values.
//!
//! What each kind does to the plant, and the bounds it states (‖·‖ of
//! matrices is the Frobenius norm, an upper bound of the spectral one; Jₚ and
//! J̇ₚ are the 3 × n point Jacobian and its rate at the measured (q, q̇),
//! from the plant's kinematics; q̈ is the measured acceleration):
//!
//! | kind               | plant                               | α0                    | α1                              |
//! |--------------------|-------------------------------------|-----------------------|---------------------------------|
//! | `viscous_friction` | τ_f = −b q̇                          | b ‖q̇‖                 | b ‖q̈‖                           |
//! | `coulomb_friction` | τ_f = −F_c tanh(q̇/v_s)              | F_c √n                | (F_c/v_s) ‖q̈‖                   |
//! | a force F(t)       | Jₚᵀ F                               | ‖Jₚ‖ F0               | ‖Jₚ‖ F1 + ‖J̇ₚ‖ F0               |
//! | `drag`             | F = −c Jₚ q̇                         | ‖Jₚ‖ F0, F0 = c‖Jₚ‖‖q̇‖ | ‖Jₚ‖ F1 + ‖J̇ₚ‖ F0, F1 = c ‖aₚ‖ |
//! | `payload_ramp`     | the link's inertia (point mass m(t)) | m_max P               | ṁ_max P                         |
//!
//! with F0 ≥ ‖F‖, F1 ≥ ‖Ḟ‖ the force's own stated bounds (constant: ‖F‖, 0;
//! sinusoid: A, 2πf A; ramp: |F(t)|, |rate| — it grows, and its bound with
//! it; random: A, 2π f_max A; pulse: peak, π peak/duration),
//! ‖aₚ‖ ≤ ‖Jₚ‖‖q̈‖ + ‖J̇ₚ‖‖q̇‖ the point's acceleration, and
//! P = ‖Jₚ‖ ‖aₚ‖ + ‖Jₚᵀ g‖. The pulse and the payload state envelopes, not
//! schedules: the controller is told that a hit of that size, or a payload
//! change that fast, may come, not when.
//!
//! The payload is not a force: it changes M, H and G of the plant. Its
//! constant part (the plant heavier than the model) is model mismatch, which
//! ρ and the bound constants cover through `bounds.safety` (DESIGN §3); what
//! is left for α1 is the change in time, ∂(M q̈ + H + G)/∂t =
//! ṁ Jₚᵀ(aₚ − g) for a point mass, bounded by ṁ_max P. Its α0 is the whole
//! generalized force of the payload mass, m_max P.
//!
//! Each term's bounds are multiplied by its `bound_scale` (default 1).
//!
//! In the plants (DESIGN §6): joint friction is added to the actuation
//! torque τ (the engine applies it as the same equal-and-opposite torque
//! pairs); forces become [`LinkForce`]s, which the engine applies to the link
//! bodies afresh every substep and the analytic plant maps through the point
//! Jacobians; payloads go through [`Plant::set_body_inertia`].

pub mod spec;

pub use spec::DisturbanceSpec;

use crate::control::Measurement;
use crate::control::finite_time::RateBound;
use crate::error::{Error, Result};
use crate::model::LinkForce;
use crate::model::kinematics::{BodyPoses, body_poses, body_poses_into, point_jacobian_into};
use crate::model::{BodyId, Dual, Inertia, Model};
use crate::plant::{JointState, Plant};
use crate::rng::Rng;
use nalgebra::{DMatrix, DVector, Vector3};
use std::cell::RefCell;
use std::f64::consts::{PI, TAU};

/// Sub-stream of the scenario seed from which random force `i` draws its
/// sinusoids: `Rng::derived(seed, RANDOM_FORCE_STREAM + i)`.
pub const RANDOM_FORCE_STREAM: u64 = 0xD157_0000;

/// Peak of the quintic smoothstep's slope, max S'(τ) = S'(½) = 15/8.
const SMOOTHSTEP_MAX_SLOPE: f64 = 15.0 / 8.0;

/// A point fixed to a body of the plant's chain.
#[derive(Debug, Clone, PartialEq)]
pub struct Site {
    /// The body the point moves with (0 the base, k the body of joint k).
    pub body: BodyId,
    /// In the body's frame (m).
    pub point: Vector3<f64>,
}

impl Site {
    /// The point `point` (default the origin) of URDF link `link` (default
    /// the tool link), on the chain of `model`.
    pub fn resolve(model: &Model, link: Option<&str>, point: Option<[f64; 3]>, index: usize) -> Result<Site> {
        let name = link.unwrap_or(&model.tool.link);
        let frame = model.chain.frame(name).ok_or_else(|| {
            let names: Vec<&str> = model.chain.frames.iter().map(|f| f.name.as_str()).collect();
            Error::new(
                format!("disturbances[{index}].link"),
                format!("robot \"{}\" has no link \"{name}\"", model.chain.name),
                format!("name one of its links: {}", names.join(", ")),
            )
        })?;
        if frame.body == 0 {
            return Err(Error::new(
                format!("disturbances[{index}].link"),
                format!("link \"{name}\" is fixed to the base: nothing there can move"),
                "name a link of the moving chain",
            ));
        }
        let local = point.map_or(Vector3::zeros(), Vector3::from);
        Ok(Site {
            body: frame.body,
            point: frame.pose.transform_point(&local.into()).coords,
        })
    }

    /// Jₚ and J̇ₚ (3 × n, world frame) at (q, q̇): J̇ₚ is the dual part of Jₚ
    /// evaluated at q + ε q̇.
    pub fn jacobians(&self, model: &Model, q: &[f64], qd: &[f64]) -> (DMatrix<f64>, DMatrix<f64>) {
        let mut scratch = SiteJacobians::new(model);
        self.jacobians_into(model, q, qd, &mut scratch);
        (scratch.jp, scratch.jpd)
    }

    /// [`Site::jacobians`] into `out.jp` and `out.jpd`, allocation-free.
    pub fn jacobians_into(&self, model: &Model, q: &[f64], qd: &[f64], out: &mut SiteJacobians) {
        for ((x, &a), &b) in out.q.iter_mut().zip(q).zip(qd) {
            *x = Dual::var(a, b);
        }
        body_poses_into(&model.chain, &out.q, &mut out.poses);
        let p = out.poses.point(self.body, &self.point);
        point_jacobian_into(&model.chain, &out.poses, self.body, &p, &mut out.jac);
        for ((re, eps), d) in out.jp.iter_mut().zip(out.jpd.iter_mut()).zip(out.jac.iter()) {
            *re = d.re;
            *eps = d.eps;
        }
    }
}

/// The buffers of [`Site::jacobians_into`] for one model, sized once:
/// Jₚ and J̇ₚ, and what the stated bounds and the drag force compute from them.
#[derive(Debug, Clone)]
pub struct SiteJacobians {
    q: Vec<Dual<f64>>,
    poses: BodyPoses<Dual<f64>>,
    jac: DMatrix<Dual<f64>>,
    /// Jₚ (3 × n).
    pub jp: DMatrix<f64>,
    /// J̇ₚ (3 × n).
    pub jpd: DMatrix<f64>,
    /// Jₚᵀ (n × 3) and Jₚᵀ g (n), for a payload's bound.
    jpt: DMatrix<f64>,
    jpt_g: DVector<f64>,
    /// Jₚ q̇ (3), for the drag force.
    v: DVector<f64>,
}

impl SiteJacobians {
    /// Zeros, sized for `model`.
    pub fn new(model: &Model) -> SiteJacobians {
        let n = model.dof();
        let q = vec![Dual::var(0.0, 0.0); n];
        SiteJacobians {
            poses: body_poses(&model.chain, &q),
            q,
            jac: DMatrix::from_element(3, n, Dual::var(0.0, 0.0)),
            jp: DMatrix::zeros(3, n),
            jpd: DMatrix::zeros(3, n),
            jpt: DMatrix::zeros(n, 3),
            jpt_g: DVector::zeros(n),
            v: DVector::zeros(3),
        }
    }
}

/// A force's time profile F(t) (N, world frame).
#[derive(Debug, Clone, PartialEq)]
enum Profile {
    Constant(Vector3<f64>),
    Sinusoid {
        amplitude: f64,
        omega: f64,
        phase: f64,
        dir: Vector3<f64>,
    },
    Ramp {
        initial: f64,
        rate: f64,
        dir: Vector3<f64>,
    },
    /// Σ a (sin(ω_k t + φ_k)) u_k, a = amplitude / K.
    Random {
        amplitude: f64,
        max_omega: f64,
        parts: Vec<(f64, f64, Vector3<f64>)>,
    },
    Pulse {
        peak: f64,
        start: f64,
        duration: f64,
        dir: Vector3<f64>,
    },
}

impl Profile {
    fn value(&self, t: f64) -> Vector3<f64> {
        match self {
            Profile::Constant(f) => *f,
            Profile::Sinusoid {
                amplitude,
                omega,
                phase,
                dir,
            } => dir * (amplitude * (omega * t + phase).sin()),
            Profile::Ramp { initial, rate, dir } => dir * (initial + rate * t),
            Profile::Random { amplitude, parts, .. } => {
                let a = amplitude / parts.len() as f64;
                parts
                    .iter()
                    .map(|(w, phi, u)| u * (a * (w * t + phi).sin()))
                    .sum()
            }
            Profile::Pulse {
                peak,
                start,
                duration,
                dir,
            } => {
                let tau = (t - start) / duration;
                if (0.0..=1.0).contains(&tau) {
                    dir * (peak * 0.5 * (1.0 - (TAU * tau).cos()))
                } else {
                    Vector3::zeros()
                }
            }
        }
    }

    /// (F0, F1) with F0 ≥ ‖F(t)‖, F1 ≥ ‖Ḟ(t)‖ (see the module table).
    fn bound(&self, t: f64) -> (f64, f64) {
        match self {
            Profile::Constant(f) => (f.norm(), 0.0),
            Profile::Sinusoid { amplitude, omega, .. } => (*amplitude, amplitude * omega),
            Profile::Ramp { initial, rate, .. } => ((initial + rate * t).abs(), rate.abs()),
            Profile::Random {
                amplitude, max_omega, ..
            } => (*amplitude, amplitude * max_omega),
            Profile::Pulse { peak, duration, .. } => (*peak, PI * peak / duration),
        }
    }
}

/// One term of the plant's disturbance, resolved on the plant's chain.
#[derive(Debug, Clone, PartialEq)]
enum Term {
    Viscous {
        b: f64,
    },
    Coulomb {
        fc: f64,
        vs: f64,
    },
    Force {
        site: Site,
        profile: Profile,
    },
    Drag {
        site: Site,
        c: f64,
    },
    Payload {
        site: Site,
        from: f64,
        to: f64,
        start: f64,
        duration: f64,
    },
}

/// Quintic smoothstep S(τ) = 10τ³ − 15τ⁴ + 6τ⁵ on [0, 1], 0 before, 1 after (C²).
pub fn smoothstep(tau: f64) -> f64 {
    let x = tau.clamp(0.0, 1.0);
    x * x * x * (10.0 + x * (-15.0 + 6.0 * x))
}

/// The disturbances of a run on one plant model, evaluated each step.
#[derive(Debug, Clone)]
pub struct Disturbances {
    /// (term, bound_scale), one per spec.
    terms: Vec<(Term, f64)>,
    /// The plant's model: kinematics of the force points (drag needs the
    /// point velocity, computed from the plant's state) and the payload links'
    /// own inertias.
    model: Model,
    /// The force points' Jacobians, computed into these each step
    /// (`bounds` and `at_into` take `&self`: the stated bound is also the
    /// controller's shared α1 closure).
    jacobians: RefCell<SiteJacobians>,
}

fn unit(d: &[f64; 3]) -> Vector3<f64> {
    Vector3::from(*d).normalize()
}

impl Disturbances {
    /// Resolve `specs` (already validated) on the plant's model; random
    /// forces draw from sub-streams of `seed`. Errors name a link the robot
    /// does not have.
    pub fn new(specs: &[DisturbanceSpec], plant_model: &Model, seed: u64) -> Result<Disturbances> {
        let mut terms = Vec::with_capacity(specs.len());
        for (i, s) in specs.iter().enumerate() {
            let site = || {
                let (link, point) = s.site().expect("a force or payload");
                Site::resolve(plant_model, link, point, i)
            };
            let term = match s {
                DisturbanceSpec::ViscousFriction { coefficient, .. } => Term::Viscous { b: *coefficient },
                DisturbanceSpec::CoulombFriction {
                    force,
                    smoothing_velocity,
                    ..
                } => Term::Coulomb {
                    fc: *force,
                    vs: *smoothing_velocity,
                },
                DisturbanceSpec::ConstantForce { force, .. } => Term::Force {
                    site: site()?,
                    profile: Profile::Constant(Vector3::from(*force)),
                },
                DisturbanceSpec::SinusoidForce {
                    amplitude,
                    frequency,
                    phase,
                    direction,
                    ..
                } => Term::Force {
                    site: site()?,
                    profile: Profile::Sinusoid {
                        amplitude: *amplitude,
                        omega: TAU * frequency,
                        phase: *phase,
                        dir: unit(direction),
                    },
                },
                DisturbanceSpec::RampForce {
                    initial,
                    rate,
                    direction,
                    ..
                } => Term::Force {
                    site: site()?,
                    profile: Profile::Ramp {
                        initial: *initial,
                        rate: *rate,
                        dir: unit(direction),
                    },
                },
                DisturbanceSpec::Drag { coefficient, .. } => Term::Drag {
                    site: site()?,
                    c: *coefficient,
                },
                DisturbanceSpec::RandomForce {
                    amplitude,
                    max_frequency,
                    components,
                    axes,
                    ..
                } => {
                    let mut rng = Rng::derived(seed, RANDOM_FORCE_STREAM + i as u64);
                    let w = Vector3::from(*axes);
                    let parts = (0..*components)
                        .map(|_| {
                            let omega = TAU * max_frequency * (1.0 - rng.uniform()); // (0, ω_max]
                            let phase = rng.range(0.0, TAU);
                            // A normal 3-vector weighted by the axes, normalised: uniform on
                            // the sphere for axes = [1, 1, 1], on the circle for [1, 1, 0].
                            let dir = loop {
                                let v =
                                    Vector3::new(rng.normal(), rng.normal(), rng.normal()).component_mul(&w);
                                if v.norm() > 1e-9 {
                                    break v.normalize();
                                }
                            };
                            (omega, phase, dir)
                        })
                        .collect();
                    Term::Force {
                        site: site()?,
                        profile: Profile::Random {
                            amplitude: *amplitude,
                            max_omega: TAU * max_frequency,
                            parts,
                        },
                    }
                }
                DisturbanceSpec::PulseForce {
                    peak,
                    start,
                    duration,
                    direction,
                    ..
                } => Term::Force {
                    site: site()?,
                    profile: Profile::Pulse {
                        peak: *peak,
                        start: *start,
                        duration: *duration,
                        dir: unit(direction),
                    },
                },
                DisturbanceSpec::PayloadRamp {
                    mass_from,
                    mass_to,
                    start,
                    duration,
                    ..
                } => Term::Payload {
                    site: site()?,
                    from: *mass_from,
                    to: *mass_to,
                    start: *start,
                    duration: *duration,
                },
            };
            terms.push((term, s.bound_scale()));
        }
        Ok(Disturbances {
            terms,
            model: plant_model.clone(),
            jacobians: RefCell::new(SiteJacobians::new(plant_model)),
        })
    }

    /// True when the scenario has no disturbance: D = 0 in eq. (1).
    pub fn is_empty(&self) -> bool {
        self.terms.is_empty()
    }

    /// Joint torques (added to the actuation) and link forces at t and the
    /// plant's true state.
    pub fn at(&self, t: f64, state: &JointState) -> (DVector<f64>, Vec<LinkForce>) {
        let mut tau = DVector::zeros(self.model.dof());
        let mut forces = Vec::new();
        self.at_into(t, state, &mut tau, &mut forces);
        (tau, forces)
    }

    /// [`Disturbances::at`] into `tau` (n) and `forces` (cleared first). With
    /// `forces` reused from step to step it allocates nothing for friction
    /// and the force profiles; a drag term still builds its point Jacobian
    /// ([`Site::jacobians`]).
    pub fn at_into(&self, t: f64, state: &JointState, tau: &mut DVector<f64>, forces: &mut Vec<LinkForce>) {
        tau.fill(0.0);
        forces.clear();
        for (term, _) in &self.terms {
            match term {
                Term::Viscous { b } => {
                    for (x, v) in tau.iter_mut().zip(state.qd.iter()) {
                        *x -= v * *b;
                    }
                }
                Term::Coulomb { fc, vs } => {
                    for (x, v) in tau.iter_mut().zip(state.qd.iter()) {
                        *x -= fc * (v / vs).tanh();
                    }
                }
                Term::Force { site, profile } => forces.push(LinkForce {
                    body: site.body,
                    point: site.point,
                    force: profile.value(t),
                }),
                Term::Drag { site, c } => {
                    // v_p = Jₚ q̇ with the plant's own kinematics and state.
                    let jac = &mut *self.jacobians.borrow_mut();
                    site.jacobians_into(&self.model, state.q.as_slice(), state.qd.as_slice(), jac);
                    jac.jp.mul_to(&state.qd, &mut jac.v);
                    let v = &jac.v;
                    forces.push(LinkForce {
                        body: site.body,
                        point: site.point,
                        force: Vector3::new(v[0], v[1], v[2]) * -*c,
                    });
                }
                Term::Payload { .. } => {}
            }
        }
    }

    /// The joint-space generalized force of the disturbance forces and
    /// friction at (t, state): τ_d + Σ Jₚᵀ F = −D of eq. (1). Payloads are
    /// not included (they act through the plant's inertia).
    pub fn generalized(&self, t: f64, state: &JointState) -> DVector<f64> {
        let (tau, forces) = self.at(t, state);
        tau + self.model.generalized_force(state.q.as_slice(), &forces)
    }

    /// The stated bounds (α0, α1) at t and the measurement (module table).
    pub fn bounds(&self, t: f64, m: &Measurement) -> (f64, f64) {
        let (q, qd) = (m.q.as_slice(), m.qd.as_slice());
        let (vq, aq) = (m.qd.norm(), m.qdd.norm());
        let n = self.model.dof() as f64;
        let (mut a0, mut a1) = (0.0, 0.0);
        let jac = &mut *self.jacobians.borrow_mut();
        for (term, scale) in &self.terms {
            let (b0, b1) = match term {
                Term::Viscous { b } => (b * vq, b * aq),
                Term::Coulomb { fc, vs } => (fc * n.sqrt(), fc / vs * aq),
                Term::Force { site, profile } => {
                    site.jacobians_into(&self.model, q, qd, jac);
                    let (f0, f1) = profile.bound(t);
                    (jac.jp.norm() * f0, jac.jp.norm() * f1 + jac.jpd.norm() * f0)
                }
                Term::Drag { site, c } => {
                    site.jacobians_into(&self.model, q, qd, jac);
                    let (j, jd) = (jac.jp.norm(), jac.jpd.norm());
                    let f0 = c * j * vq;
                    let f1 = c * (j * aq + jd * vq);
                    (j * f0, j * f1 + jd * f0)
                }
                Term::Payload {
                    site,
                    from,
                    to,
                    duration,
                    ..
                } => {
                    site.jacobians_into(&self.model, q, qd, jac);
                    let (j, jd) = (jac.jp.norm(), jac.jpd.norm());
                    jac.jp.transpose_to(&mut jac.jpt);
                    jac.jpt.mul_to(&self.model.gravity, &mut jac.jpt_g);
                    let p = j * (j * aq + jd * vq) + jac.jpt_g.norm();
                    let m_max = from.max(*to);
                    let mdot_max = (to - from).abs() * SMOOTHSTEP_MAX_SLOPE / duration;
                    (m_max * p, mdot_max * p)
                }
            };
            a0 += scale * b0;
            a1 += scale * b1;
        }
        (a0, a1)
    }

    /// α1 alone, as the closure the finite-time controller takes.
    pub fn rate_bound(&self) -> RateBound {
        let me = self.clone();
        Box::new(move |t, m| me.bounds(t, m).1)
    }

    /// A payload ramp's mass at t (kg): m_from + (m_to − m_from) S((t − start)/duration).
    fn payload_mass(from: f64, to: f64, start: f64, duration: f64, t: f64) -> f64 {
        from + (to - from) * smoothstep((t - start) / duration)
    }

    /// The inertia of every body that carries a payload, at t: its own
    /// inertia (the plant URDF's) with each payload's point mass merged in.
    pub fn payload_inertias(&self, t: f64) -> Vec<(BodyId, Inertia)> {
        let mut out = Vec::new();
        self.payload_inertias_into(t, &mut out);
        out
    }

    /// [`Disturbances::payload_inertias`] into `out` (cleared first): no
    /// allocation once `out` has held every payload body.
    pub fn payload_inertias_into(&self, t: f64, out: &mut Vec<(BodyId, Inertia)>) {
        out.clear();
        for (term, _) in &self.terms {
            if let Term::Payload {
                site,
                from,
                to,
                start,
                duration,
            } = term
            {
                let mass = Self::payload_mass(*from, *to, *start, *duration, t);
                let point = Inertia {
                    mass,
                    com: site.point,
                    inertia: nalgebra::Matrix3::zeros(),
                };
                match out.iter_mut().find(|(b, _)| *b == site.body) {
                    Some((_, i)) => *i = i.combined(&point),
                    None => out.push((site.body, self.model.chain.inertia(site.body).combined(&point))),
                }
            }
        }
    }

    /// Set the plant's payload inertias for the step that starts at t;
    /// `scratch` holds them between steps (nothing to do, and no allocation,
    /// without payloads).
    pub fn apply_payloads(&self, t: f64, plant: &mut dyn Plant, scratch: &mut Vec<(BodyId, Inertia)>) {
        self.payload_inertias_into(t, scratch);
        for (body, inertia) in scratch.iter() {
            plant.set_body_inertia(*body, inertia);
        }
    }
}
