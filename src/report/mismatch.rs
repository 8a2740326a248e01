//! What the controller does not know about the plant, stated plainly for
//! summary.json ("mismatch") and in one line for the terminal table: the two
//! URDFs and how their links differ, the scale factors, the plant's numerics,
//! joint friction and damping the model lacks, payload changes, the sensor.

use crate::disturbance::DisturbanceSpec;
use crate::model::chain::ParameterScales;
use crate::scenario::PlantKind;
use crate::sim::closed_loop::Setup;
use serde::Serialize;

/// One moving body as the plant has it and as the controller believes it.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct LinkMismatch {
    /// URDF name of the link.
    pub link: String,
    /// The plant's mass (kg).
    pub plant_mass: f64,
    /// The controller's mass (kg).
    pub model_mass: f64,
    /// The plant's centre of mass in the body frame (m).
    pub plant_com: [f64; 3],
    /// The controller's centre of mass in the body frame (m).
    pub model_com: [f64; 3],
    /// The plant's trace of the rotational inertia about the centre of mass (kg·m²).
    pub plant_inertia_trace: f64,
    /// The controller's inertia trace (kg·m²).
    pub model_inertia_trace: f64,
}

/// The "mismatch" section of summary.json.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Mismatch {
    /// One line saying all of it (also printed in the terminal table).
    pub summary: String,
    /// The plant's URDF.
    pub plant_urdf: String,
    /// The controller's URDF (the plant's unless `model.urdf` is given).
    pub controller_urdf: String,
    /// The controller's scale factors `[model.scale]` (applied to its URDF).
    pub scale: ParameterScales,
    /// Every moving body, plant against controller (after scaling).
    pub links: Vec<LinkMismatch>,
    /// The plant's integrator: kind, and substeps per control period.
    pub plant: String,
    /// URDF `<dynamics damping>` of the plant's joints (N·m·s/rad | N·s/m),
    /// which the controller's model does not contain.
    pub plant_joint_damping: Vec<f64>,
    /// URDF `<dynamics friction>` of the plant's joints, dry friction (N·m | N),
    /// which the controller's model does not contain.
    pub plant_joint_friction: Vec<f64>,
    /// `[plant] armature` (kg·m² | kg), which the controller's model does not contain.
    pub plant_armature: Vec<f64>,
    /// Joint friction in the plant only (`[[disturbances]]`).
    pub friction: Vec<String>,
    /// Payloads that change during the run, in the plant only.
    pub payload_changes: Vec<String>,
    /// The sensor between plant and controller.
    pub sensor: String,
    /// The drives' dynamics between the commanded and the applied torque
    /// (`[plant.actuator]` lag and rate limit), which the law does not model;
    /// empty for drives that apply the command at once (saturation at the
    /// URDF effort is in `plant_limits`).
    pub drives: String,
}

fn fmt3(v: &nalgebra::Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}

impl Mismatch {
    /// Everything the controller's model of `setup` lacks or gets wrong.
    pub fn of(setup: &Setup) -> Mismatch {
        let sc = &setup.scenario;
        let plant_urdf = sc.plant.urdf.display().to_string();
        let controller_urdf = sc
            .model
            .urdf
            .as_ref()
            .map_or_else(|| plant_urdf.clone(), |u| u.display().to_string());
        let links: Vec<LinkMismatch> = setup
            .plant_model
            .chain
            .links
            .iter()
            .zip(&setup.controller_model.chain.links)
            .map(|(p, c)| LinkMismatch {
                link: p.name.clone(),
                plant_mass: p.inertia.mass,
                model_mass: c.inertia.mass,
                plant_com: fmt3(&p.inertia.com),
                model_com: fmt3(&c.inertia.com),
                plant_inertia_trace: p.inertia.inertia.trace(),
                model_inertia_trace: c.inertia.inertia.trace(),
            })
            .collect();
        let plant = match sc.plant.kind {
            PlantKind::Engine => format!(
                "engine (Rapier multibody, semi-implicit Euler), {} substeps of {} s per control period",
                sc.plant.substeps,
                sc.plant.dt / sc.plant.substeps as f64
            ),
            PlantKind::Analytic => format!(
                "analytic (eq. 1 by RK4), {} substeps of {} s per control period",
                sc.plant.substeps,
                sc.plant.dt / sc.plant.substeps as f64
            ),
        };
        let plant_joint_damping: Vec<f64> = setup
            .plant_model
            .chain
            .links
            .iter()
            .map(|l| l.joint.damping)
            .collect();
        let joints = &setup.plant_model.chain.links;
        let plant_joint_friction: Vec<f64> = joints.iter().map(|l| l.joint.friction).collect();
        let plant_armature: Vec<f64> = joints.iter().map(|l| l.joint.armature).collect();
        let mut friction = Vec::new();
        let mut payload_changes = Vec::new();
        for d in &sc.disturbances {
            match d {
                DisturbanceSpec::ViscousFriction { coefficient, .. } => {
                    friction.push(format!("viscous {coefficient} N·m·s/rad per joint"))
                }
                DisturbanceSpec::CoulombFriction {
                    force,
                    smoothing_velocity,
                    ..
                } => friction.push(format!(
                    "Coulomb {force} N·m per joint, smoothed by tanh(q̇/{smoothing_velocity})"
                )),
                DisturbanceSpec::PayloadRamp {
                    mass_from,
                    mass_to,
                    start,
                    duration,
                    link,
                    ..
                } => payload_changes.push(format!(
                    "{mass_from} → {mass_to} kg at {} over [{start}, {}] s",
                    link.as_deref().unwrap_or("the tool point"),
                    start + duration
                )),
                _ => {}
            }
        }
        let sensor = describe_sensor(setup);
        let drives = describe_drives(&sc.plant.actuator);
        let mut parts = Vec::new();
        let s = &sc.model.scale;
        if controller_urdf != plant_urdf {
            // The two URDFs as written: the controller's masses before
            // `[model.scale]`, which the next part states on its own.
            let dm: f64 = links.iter().map(|l| l.plant_mass - l.model_mass / s.mass).sum();
            let geometry = geometry_difference(&setup.plant_model, &setup.controller_model, s.length)
                .map(|g| format!("; {g}"))
                .unwrap_or_default();
            parts.push(format!(
                "controller URDF {controller_urdf}, plant {plant_urdf} (plant {dm:+.3} kg{geometry})"
            ));
        }
        if !s.is_identity() {
            let mut f = Vec::new();
            for (name, v) in [
                ("masses", s.mass),
                ("inertias", s.inertia),
                ("COM offsets", s.com),
                ("lengths", s.length),
            ] {
                if v != 1.0 {
                    f.push(format!("{name} ×{v}"));
                }
            }
            parts.push(format!("controller {}", f.join(", ")));
        }
        if plant_joint_damping.iter().any(|&d| d != 0.0) {
            parts.push(format!("plant URDF joint damping {plant_joint_damping:?}"));
        }
        if plant_joint_friction.iter().any(|&f| f != 0.0) {
            parts.push(format!("plant URDF dry joint friction {plant_joint_friction:?}"));
        }
        if plant_armature.iter().any(|&a| a != 0.0) {
            parts.push(format!("plant armature {plant_armature:?}"));
        }
        if !friction.is_empty() {
            parts.push(format!("friction: {}", friction.join(", ")));
        }
        if !payload_changes.is_empty() {
            parts.push(format!("payload: {}", payload_changes.join(", ")));
        }
        if !sc.sensor.is_ideal() {
            parts.push(format!("sensor: {sensor}"));
        }
        if !drives.is_empty() {
            parts.push(format!("drives: {drives}"));
        }
        let model_part = if parts.is_empty() {
            "none in the model".to_string()
        } else {
            parts.join("; ")
        };
        // Ideal drives are a property of the plant a reader must not miss:
        // the torque is then never saturated, whatever the URDF efforts.
        let summary = format!(
            "{model_part}; plant {:?} × {} substeps{}",
            sc.plant.kind,
            sc.plant.substeps,
            if sc.plant.actuator_limits {
                ""
            } else {
                ", ideal drives (actuator_limits = false: no saturation at the URDF effort)"
            }
        );
        Mismatch {
            summary,
            plant_urdf,
            controller_urdf,
            scale: *s,
            links,
            plant,
            plant_joint_damping,
            plant_joint_friction,
            plant_armature,
            friction,
            payload_changes,
            sensor,
            drives,
        }
    }
}

/// How the two URDFs' geometry differs, as they write it (the controller's
/// lengths before `[model.scale] length`): the largest difference between
/// corresponding joints' origins, origins rotated otherwise, joint axes
/// that differ, and the tool
/// point's offset; `None` when they agree to 1e-12 m. A controller URDF of
/// other link lengths read as a mass difference alone.
fn geometry_difference(
    plant: &crate::model::Model,
    model: &crate::model::Model,
    length_scale: f64,
) -> Option<String> {
    let mut parts = Vec::new();
    let joints = plant.chain.links.iter().zip(&model.chain.links);
    let (worst, name) = joints
        .clone()
        .map(|(p, c)| {
            let d = (p.joint.origin().translation.vector
                - c.joint.origin().translation.vector / length_scale)
                .norm();
            (d, &p.joint.name)
        })
        .fold(
            (0.0, None),
            |(w, n), (d, name)| if d > w { (d, Some(name)) } else { (w, n) },
        );
    if let Some(name) = name.filter(|_| worst > 1e-12) {
        parts.push(format!(
            "joint origins differ by up to {} m (joint \"{name}\")",
            crate::report::readable(worst, 3)
        ));
    }
    // An origin's rotation (rpy) turns everything beyond the joint.
    let turned: Vec<&str> = joints
        .clone()
        .filter(|(p, c)| p.joint.origin().rotation.angle_to(&c.joint.origin().rotation) > 1e-12)
        .map(|(p, _)| p.joint.name.as_str())
        .collect();
    if !turned.is_empty() {
        parts.push(format!(
            "joint origins are rotated otherwise ({})",
            turned.join(", ")
        ));
    }
    let axes: Vec<&str> = joints
        .filter(|(p, c)| (p.joint.axis.into_inner() - c.joint.axis.into_inner()).norm() > 1e-12)
        .map(|(p, _)| p.joint.name.as_str())
        .collect();
    if !axes.is_empty() {
        parts.push(format!("joint axes differ ({})", axes.join(", ")));
    }
    let tool = (plant.tool.offset - model.tool.offset / length_scale).norm();
    if plant.tool.body != model.tool.body || tool > 1e-12 {
        parts.push(format!(
            "the tool point differs by {} m in its body",
            crate::report::readable(tool, 3)
        ));
    }
    (!parts.is_empty()).then(|| parts.join(", "))
}

/// The drives' lag and rate limit per joint, or "" when they have neither.
fn describe_drives(a: &crate::plant::actuator::ActuatorSpec) -> String {
    let mut p = Vec::new();
    if let Some(b) = &a.bandwidth {
        p.push(format!("first-order lag {b:?} Hz"));
    }
    if let Some(r) = &a.rate_limit {
        p.push(format!("rate limit {r:?} N·m/s"));
    }
    p.join(", ")
}

fn describe_sensor(setup: &Setup) -> String {
    use crate::sim::sensor::QddFilter;
    let sp = &setup.scenario.sensor;
    if sp.is_ideal() {
        return "ideal (q, q̇ of the plant; q̈ its finite difference)".into();
    }
    let mut p = Vec::new();
    if sp.q_noise > 0.0 {
        p.push(format!("σ_q = {:e}", sp.q_noise));
    }
    if sp.qd_noise > 0.0 {
        p.push(format!("σ_q̇ = {:e}", sp.qd_noise));
    }
    if let Some(c) = sp.counts_per_revolution {
        p.push(format!("encoder {c} counts/rev"));
    }
    if let Some(c) = sp.counts_per_metre {
        p.push(format!("encoder {c} counts/m"));
    }
    match sp.qdd_filter {
        QddFilter::None => {}
        QddFilter::LowPass => p.push(format!("q̈ low-pass {} Hz", sp.qdd_cutoff.expect("validated"))),
        QddFilter::Regression => p.push(format!(
            "q̈ regression over {} samples",
            sp.qdd_window.expect("validated")
        )),
    }
    p.join(", ")
}
