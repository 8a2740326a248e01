//! Disturbances (DESIGN §1, §6): both plants receive the same generalized
//! force for the same disturbance and state; the stated bounds α0, α1 hold
//! along a run; a payload change reaches the Rapier multibody; bad entries
//! are refused with the field and the fix.

use nalgebra::{DMatrix, DVector, Vector3};
use std::path::Path;
use tsm_testbed::disturbance::{DisturbanceSpec, Disturbances, smoothstep};
use tsm_testbed::model::{Inertia, Model};
use tsm_testbed::plant::{AnalyticPlant, EnginePlant, JointState, Plant};
use tsm_testbed::scenario::Scenario;
use tsm_testbed::sim::closed_loop;

fn robot(name: &str) -> Model {
    Model::from_urdf(Path::new(&format!("robots/{name}.urdf")), None).unwrap()
}

fn spec(toml_text: &str) -> DisturbanceSpec {
    let s: DisturbanceSpec = toml::from_str(toml_text).unwrap();
    s.validate(0).unwrap();
    s
}

fn state(q: &[f64], qd: &[f64]) -> JointState {
    JointState {
        q: DVector::from_column_slice(q),
        qd: DVector::from_column_slice(qd),
    }
}

/// Every kind that acts through forces or joint torques, with its link and
/// point given where it matters (link2's origin is the elbow: a point off it).
const KINDS: &[&str] = &[
    "kind = \"viscous_friction\"\ncoefficient = 2.0",
    "kind = \"coulomb_friction\"\nforce = 0.5\nsmoothing_velocity = 0.05",
    "kind = \"constant_force\"\nforce = [3.0, -4.0, 2.0]",
    "kind = \"sinusoid_force\"\namplitude = 5.0\nfrequency = 1.3\nphase = 0.4\ndirection = [1, 1, 0.5]",
    "kind = \"ramp_force\"\ninitial = 1.0\nrate = 2.0\ndirection = [0, 1, -1]\nlink = \"link2\"\npoint = [0.1, 0.02, 0]",
    "kind = \"drag\"\ncoefficient = 10.0",
    "kind = \"random_force\"\namplitude = 3.0\nmax_frequency = 2.0",
    "kind = \"pulse_force\"\npeak = 10.0\nstart = 0.2\nduration = 0.4\ndirection = [1, 0, 0]\nlink = \"link1\"\npoint = [0.3, 0, 0]",
];

/// The joint-space force −D a disturbance puts on the plant, by hand:
/// friction torques plus Jₚᵀ F with Jₚ from finite differences of the
/// point's forward kinematics (independent of the model's Jacobian code).
fn by_hand(model: &Model, d: &Disturbances, t: f64, s: &JointState) -> DVector<f64> {
    let (tau, forces) = d.at(t, s);
    let n = model.dof();
    let mut g = tau;
    for f in &forces {
        let world = |q: &DVector<f64>| {
            let poses = tsm_testbed::model::kinematics::body_poses::<f64>(&model.chain, q.as_slice());
            poses.point(f.body, &f.point)
        };
        let h = 1e-6;
        let jp = DMatrix::from_fn(3, n, |r, c| {
            let mut qp = s.q.clone();
            let mut qm = s.q.clone();
            qp[c] += h;
            qm[c] -= h;
            (world(&qp)[r] - world(&qm)[r]) / (2.0 * h)
        });
        g += jp.transpose() * f.force;
    }
    g
}

/// For every kind on two robots (planar SCARA; RRP with gravity and a
/// prismatic quill), from one state with q̇ ≠ 0: one tiny step of each plant
/// under the disturbance alone gives q̈ = M⁻¹(−D − h − d q̇), with −D from the
/// hand computation above (so drag's point velocity is the plant's own).
/// Engine and analytic plant receive the same generalized force.
///
/// Tolerance: one step of 1e-5 s; the engine's semi-implicit Euler and the
/// difference quotient are first order, so q̈ over the step differs from its
/// start value by O(h · dq̈/dt): measured ≤ 5.2e-5 of the disturbance's share
/// of q̈ (RRP, engine), ≤ 2e-5 on the analytic plant; asserted 1e-3.
#[test]
fn both_plants_receive_the_same_generalized_force() {
    let cases: [(&str, &[f64], &[f64]); 2] = [
        ("scara", &[0.7, 1.1], &[0.8, -1.2]),
        ("rrp", &[0.4, -0.7, -0.15], &[0.5, 0.9, -0.2]),
    ];
    for (name, q, qd) in cases {
        let model = robot(name);
        let n = model.dof();
        let s = state(q, qd);
        for k in KINDS {
            let d = Disturbances::new(&[spec(k)], &model, 7).unwrap();
            let t = 0.35;
            let gen_force = by_hand(&model, &d, t, &s);
            assert!(
                gen_force.norm() > 0.1,
                "{name}/{k}: the disturbance does nothing here"
            );
            // The library's mapping agrees with the hand computation.
            let lib = d.generalized(t, &s);
            assert!(
                (&lib - &gen_force).norm() < 1e-7 * gen_force.norm(),
                "{name}/{k}: {lib} vs {gen_force}"
            );
            let damping = DVector::from_iterator(n, model.chain.links.iter().map(|l| l.joint.damping));
            let expect = model.forward_dynamics(q, qd, &(&gen_force - damping.component_mul(&s.qd)));
            let (tau, forces) = d.at(t, &s);
            let dt = 1e-5;
            let mut engine = EnginePlant::new(&model, dt, 1).unwrap();
            let mut ana = AnalyticPlant::new(model.clone(), dt, 1);
            let mut got = Vec::new();
            for p in [&mut engine as &mut dyn Plant, &mut ana] {
                p.set_state(&s);
                p.step(&tau, &forces);
                got.push(p.measured_qdd());
            }
            // Reference: the same step without the disturbance, so the comparison
            // is on the disturbance's own share of q̈, not hidden in h(q, q̇).
            let free = model.forward_dynamics(q, qd, &(-damping.component_mul(&s.qd)));
            let share = (&expect - &free).norm();
            for (plant, a) in ["engine", "analytic"].iter().zip(&got) {
                let err = (a - &expect).norm() / share;
                assert!(
                    err < 1e-3,
                    "{name}/{k}/{plant}: q̈ {a} vs {expect} (error {err:e} of the share {share:e})"
                );
            }
            let between = (&got[0] - &got[1]).norm() / share;
            assert!(
                between < 1e-3,
                "{name}/{k}: engine {} vs analytic {}",
                got[0],
                got[1]
            );
        }
    }
}

/// The generalized force of a tool force on the SCARA is Jᵀ F with the
/// closed-form J of DESIGN §1 (an independent check of the point mapping).
#[test]
fn tool_force_maps_through_the_closed_form_jacobian() {
    let model = robot("scara");
    let (q1, q2): (f64, f64) = (0.7, 1.1);
    let (l1, l2) = (0.4, 0.3);
    let (s1, c1, s12, c12) = (q1.sin(), q1.cos(), (q1 + q2).sin(), (q1 + q2).cos());
    let j = DMatrix::from_row_slice(
        2,
        2,
        &[-l1 * s1 - l2 * s12, -l2 * s12, l1 * c1 + l2 * c12, l2 * c12],
    );
    let d = Disturbances::new(
        &[spec("kind = \"constant_force\"\nforce = [3.0, -4.0, 7.0]")],
        &model,
        0,
    )
    .unwrap();
    let g = d.generalized(0.0, &state(&[q1, q2], &[0.0, 0.0]));
    let expect = j.transpose() * DVector::from_column_slice(&[3.0, -4.0]);
    assert!((g - &expect).norm() < 1e-12, "{expect}");
}

/// Drag: F = −c v_p with v_p the plant's point velocity, so the power it
/// takes out is −c ‖v_p‖² = q̇ᵀ(−D) (a check of sign and of the velocity used).
#[test]
fn drag_dissipates_exactly_c_times_point_speed_squared() {
    let model = robot("rrp");
    let d = Disturbances::new(&[spec("kind = \"drag\"\ncoefficient = 4.0")], &model, 0).unwrap();
    let s = state(&[0.4, -0.7, -0.15], &[0.5, 0.9, -0.2]);
    let power = s.qd.dot(&d.generalized(0.0, &s));
    let jp = model.task_jacobian(s.q.as_slice()); // task = tool x, y, z here
    let v = jp * &s.qd;
    assert!(
        (power + 4.0 * v.norm_squared()).abs() < 1e-12,
        "{power} vs {}",
        -4.0 * v.norm_squared()
    );
}

fn scenario_with(disturbance: &str, seconds: f64) -> Scenario {
    let text = std::fs::read_to_string("scenarios/default.toml")
        .unwrap()
        .replace("duration = 6.0", &format!("duration = {seconds}"));
    Scenario::parse(&format!("{text}\n[[disturbances]]\n{disturbance}\n")).unwrap()
}

/// Along a closed-loop run on the engine plant (ideal sensor, bound_scale 1),
/// every kind's stated bounds hold: α0 ≥ ‖D‖ at every instant, and α1 ≥ the
/// mean rate ‖D_{k+1} − D_k‖/h over each period, against the larger of α1 at
/// its two ends (α1 is evaluated at the measured q̈, the last period's mean
/// acceleration, so a one-period lag is inherent) with 2 % slack for the
/// change of ‖Jₚ‖ within the period. Measured worst ratios ‖Ḋ‖/α1: 1 to
/// rounding for the friction terms (their bounds are attained: viscous
/// exactly, Coulomb at q̇ = 0), 0.48 sinusoid, 0.88 drag, 0.91 constant force.
#[test]
fn stated_bounds_hold_along_a_run() {
    for k in KINDS {
        let sc = scenario_with(k, 1.5);
        let (setup, run, log) = closed_loop::record(&sc).unwrap();
        assert!(run.status.divergence().is_none(), "{k}: {}", run.status.text());
        let d = &setup.disturbances;
        let h = sc.plant.dt;
        let dv: Vec<DVector<f64>> = log
            .rows
            .iter()
            .map(|r| {
                d.generalized(
                    r.t,
                    &JointState {
                        q: r.q.clone(),
                        qd: r.qd.clone(),
                    },
                )
            })
            .collect();
        let mut worst0: f64 = 0.0;
        let mut worst1: f64 = 0.0;
        for (i, r) in log.rows.iter().enumerate() {
            assert!((dv[i].norm() - r.d_norm).abs() < 1e-9 * (1.0 + r.d_norm));
            worst0 = worst0.max(r.d_norm / r.alpha0.max(1e-300));
            if i + 1 < log.rows.len() {
                let rate = (&dv[i + 1] - &dv[i]).norm() / h;
                let bound = r.alpha1.max(log.rows[i + 1].alpha1);
                worst1 = worst1.max(rate / bound.max(1e-300));
            }
        }
        assert!(worst0 <= 1.0 + 1e-12, "{k}: ‖D‖ exceeds α0 by {worst0}");
        assert!(worst1 <= 1.02, "{k}: ‖Ḋ‖ exceeds α1 by {worst1}");
    }
}

/// The random force is a function of the scenario seed: the same seed
/// gives the same force, another seed another one; ‖F‖ ≤ amplitude and it
/// stays in the plane of the given axes.
#[test]
fn random_force_is_seeded_bounded_and_in_its_axes() {
    let model = robot("scara");
    let sp = spec("kind = \"random_force\"\namplitude = 3.0\nmax_frequency = 2.0\naxes = [1, 1, 0]");
    let force = |seed: u64, t: f64| {
        let d = Disturbances::new(std::slice::from_ref(&sp), &model, seed).unwrap();
        d.at(t, &state(&[0.3, 1.0], &[0.0, 0.0])).1[0].force
    };
    let ts: Vec<f64> = (0..2000).map(|i| i as f64 * 0.005).collect();
    let a: Vec<Vector3<f64>> = ts.iter().map(|&t| force(11, t)).collect();
    let b: Vec<Vector3<f64>> = ts.iter().map(|&t| force(11, t)).collect();
    let c: Vec<Vector3<f64>> = ts.iter().map(|&t| force(12, t)).collect();
    assert_eq!(a, b);
    assert_ne!(a, c);
    let peak = a.iter().map(|f| f.norm()).fold(0.0, f64::max);
    assert!(peak <= 3.0 && peak > 0.5, "peak {peak}");
    assert!(a.iter().all(|f| f.z == 0.0));
}

/// The pulse is a raised cosine: 0 outside its window, `peak` in the middle,
/// C¹ at both ends.
#[test]
fn pulse_is_a_raised_cosine_hit() {
    let model = robot("scara");
    let sp = spec("kind = \"pulse_force\"\npeak = 10.0\nstart = 1.0\nduration = 0.2\ndirection = [0, 2, 0]");
    let d = Disturbances::new(&[sp], &model, 0).unwrap();
    let f = |t: f64| d.at(t, &state(&[0.3, 1.0], &[0.0, 0.0])).1[0].force.y;
    assert_eq!(f(0.99), 0.0);
    assert_eq!(f(1.21), 0.0);
    assert!((f(1.1) - 10.0).abs() < 1e-12);
    // Slopes just inside and outside each end, against the largest slope
    // π peak/duration = 157 N/s: a kink would show a ratio of order 1; the
    // raised cosine's one-sided slope at ε is 2π² peak ε/duration², 3e-6 of it.
    let (eps, max_slope) = (1e-7, std::f64::consts::PI * 10.0 / 0.2);
    for t in [1.0, 1.2] {
        let slope_in = (f(t) - f(t - eps)) / eps;
        let slope_out = (f(t + eps) - f(t)) / eps;
        assert!(
            slope_in.abs().max(slope_out.abs()) < 1e-5 * max_slope,
            "kink at {t}: {slope_in}, {slope_out}"
        );
    }
}

/// The payload ramp's mass follows the C² quintic smoothstep, and the
/// body's inertia is the link's own with a point mass merged at the point.
#[test]
fn payload_ramp_is_smooth_and_merges_a_point_mass() {
    let model = robot("scara");
    let sp = spec("kind = \"payload_ramp\"\nmass_from = 0.1\nmass_to = 0.6\nstart = 1.0\nduration = 0.5");
    let d = Disturbances::new(&[sp], &model, 0).unwrap();
    let mass = |t: f64| d.payload_inertias(t)[0].1.mass - model.chain.links[1].inertia.mass;
    assert!((mass(0.5) - 0.1).abs() < 1e-12 && (mass(2.0) - 0.6).abs() < 1e-12);
    assert!((mass(1.25) - 0.35).abs() < 1e-12);
    for x in [0.0, 1.0] {
        // S'(0) = S'(1) = 0 and S''(0) = S''(1) = 0.
        let e = 1e-4;
        let d1 = (smoothstep(x + e) - smoothstep(x - e)) / (2.0 * e);
        let d2 = (smoothstep(x + e) - 2.0 * smoothstep(x) + smoothstep(x - e)) / (e * e);
        assert!(d1.abs() < 1e-6 && d2.abs() < 1e-2, "S' = {d1}, S'' = {d2} at {x}");
    }
    let (body, i) = &d.payload_inertias(2.0)[0];
    assert_eq!(*body, model.tool.body);
    let own = &model.chain.links[1].inertia;
    let com = (own.com * own.mass + model.tool.offset * 0.6) / (own.mass + 0.6);
    assert!((i.com - com).norm() < 1e-14);
}

fn heavier(model: &Model, extra: f64) -> (Model, Inertia) {
    let mut m = model.clone();
    let own = m.chain.links[1].inertia.clone();
    let i = own.combined(&Inertia {
        mass: extra,
        com: model.tool.offset,
        inertia: nalgebra::Matrix3::zeros(),
    });
    m.chain.links[1].inertia = i.clone();
    (m, i)
}

/// Plant::set_body_inertia on the engine: after the change, the response to
/// a torque is the heavier model's (first-step q̈ against its forward
/// dynamics, and 0.3 s against an engine built from the heavier model and
/// against the analytic plant given the same change). Without the change
/// the response differs by far more, so the test is not vacuous.
#[test]
fn engine_picks_up_a_mass_change_mid_run() {
    let model = robot("scara");
    let (heavy_model, heavy) = heavier(&model, 1.5);
    let dt = 1e-3;
    let tau = DVector::from_column_slice(&[1.5, -0.8]);
    let s0 = state(&[0.4, 1.2], &[0.3, -0.5]);

    // One step from rest: q̈ = M_heavy⁻¹ τ.
    let mut e = EnginePlant::new(&model, dt, 4).unwrap();
    e.set_body_inertia(2, &heavy);
    assert_eq!(e.body_inertia(2), heavy);
    assert_eq!(e.model().chain.links[1].inertia, heavy);
    e.set_state(&state(&[0.4, 1.2], &[0.0, 0.0]));
    e.step(&tau, &[]);
    let fd_heavy = heavy_model.forward_dynamics(&[0.4, 1.2], &[0.0, 0.0], &tau);
    let fd_light = model.forward_dynamics(&[0.4, 1.2], &[0.0, 0.0], &tau);
    let err = (e.measured_qdd() - &fd_heavy).norm() / fd_heavy.norm();
    assert!(
        err < 1e-3,
        "q̈ {} vs heavy {fd_heavy} (light {fd_light})",
        e.measured_qdd()
    );
    assert!((&fd_heavy - &fd_light).norm() > 0.1 * fd_heavy.norm());

    // Mid-run: 100 steps light, change, 300 steps heavy.
    let run = |p: &mut dyn Plant, change: bool| {
        p.set_state(&s0);
        for k in 0..400 {
            if k == 100 && change {
                p.set_body_inertia(2, &heavy);
            }
            p.step(&tau, &[]);
        }
        p.state()
    };
    let changed = run(&mut EnginePlant::new(&model, dt, 4).unwrap(), true);
    let unchanged = run(&mut EnginePlant::new(&model, dt, 4).unwrap(), false);
    let analytic = run(&mut AnalyticPlant::new(model.clone(), dt, 4), true);
    // An engine built heavy from the start, run light for the first 100 steps
    // the same way, must match the changed one to rounding.
    let mut built = EnginePlant::new(&heavy_model, dt, 4).unwrap();
    built.set_body_inertia(2, &model.chain.links[1].inertia);
    built.set_state(&s0);
    for k in 0..400 {
        if k == 100 {
            built.set_body_inertia(2, &heavy);
        }
        built.step(&tau, &[]);
    }
    let b = built.state();
    assert!((&b.q - &changed.q).amax() < 1e-12, "{} vs {}", b.q, changed.q);
    // Engine vs RK4 after 0.4 s: the engine's first-order error at 1 ms × 4
    // (DESIGN §6). It must be that of the same motion without the change:
    // a change the multibody missed would add the whole effect of the mass.
    let baseline = {
        let ana_unchanged = run(&mut AnalyticPlant::new(model.clone(), dt, 4), false);
        (&unchanged.q - &ana_unchanged.q).amax()
    };
    let diff = (&changed.q - &analytic.q).amax();
    let effect = (&changed.q - &unchanged.q).amax();
    eprintln!(
        "engine − analytic: {diff:e} with the change, {baseline:e} without; effect of the change {effect:e}"
    );
    assert!(
        diff < 2.0 * baseline,
        "engine {} vs analytic {}",
        changed.q,
        analytic.q
    );
    assert!(
        effect > 20.0 * diff,
        "the change moved q by {effect}, the plants differ by {diff}"
    );
}

/// A payload ramp in a closed-loop run ends with the plant's tool body
/// carrying the payload: the same mass and centre of mass as
/// robots/scara_payload.urdf (whose 0.5 kg sphere also has a small inertia
/// of its own, which the point mass lacks).
#[test]
fn payload_ramp_in_a_run_reaches_the_urdf_payload() {
    let sc = scenario_with(
        "kind = \"payload_ramp\"\nmass_from = 0.0\nmass_to = 0.5\nstart = 0.2\nduration = 0.3",
        0.6,
    );
    let setup = closed_loop::Setup::new(&sc).unwrap();
    for kind in [
        tsm_testbed::scenario::PlantKind::Engine,
        tsm_testbed::scenario::PlantKind::Analytic,
    ] {
        let mut plant = setup.plant(kind).unwrap();
        let mut ctrl = setup.controller().unwrap();
        let run = closed_loop::run(
            &setup,
            plant.as_mut(),
            ctrl.as_mut(),
            kind,
            &mut closed_loop::Discard,
            &mut |_| {},
        )
        .unwrap();
        assert!(run.status.divergence().is_none(), "{}", run.status.text());
        let urdf = robot("scara_payload");
        let want = &urdf.chain.links[1].inertia;
        let got = plant.body_inertia(2);
        assert!(
            (got.mass - want.mass).abs() < 1e-12,
            "{kind:?}: {} vs {}",
            got.mass,
            want.mass
        );
        assert!((got.com - want.com).norm() < 1e-12, "{kind:?}");
    }
}

fn parse_err(extra: &str) -> tsm_testbed::Error {
    let text = std::fs::read_to_string("scenarios/default.toml").unwrap();
    let sc = Scenario::parse(&format!("{text}\n[[disturbances]]\n{extra}\n"));
    match sc {
        Err(e) => e,
        Ok(sc) => closed_loop::Setup::new(&sc).err().expect("must be refused"),
    }
}

/// Bad entries are refused with the field, the problem and a fix.
#[test]
fn bad_disturbances_are_clear_errors() {
    let cases: &[(&str, &str, &str)] = &[
        (
            "kind = \"sinusoid_force\"\namplitude = -5.0\nfrequency = 1.0\ndirection = [1, 0, 0]",
            "disturbances[0].amplitude",
            "≥ 0",
        ),
        (
            "kind = \"sinusoid_force\"\namplitude = 5.0\nfrequency = 1.0\ndirection = [0, 0, 0]",
            "disturbances[0].direction",
            "zero vector",
        ),
        (
            "kind = \"pulse_force\"\npeak = 5.0\nstart = 1.0\nduration = 0.0\ndirection = [1, 0, 0]",
            "disturbances[0].duration",
            "> 0",
        ),
        (
            "kind = \"random_force\"\namplitude = 3.0\nmax_frequency = 2.0\ncomponents = 0",
            "disturbances[0].components",
            "1…1000",
        ),
        (
            "kind = \"random_force\"\namplitude = 3.0\nmax_frequency = 2.0\naxes = [0, 0, 0]",
            "disturbances[0].axes",
            "not all 0",
        ),
        (
            "kind = \"payload_ramp\"\nmass_from = 0.0\nmass_to = -0.5\nstart = 1.0\nduration = 0.5",
            "disturbances[0].mass_to",
            "≥ 0",
        ),
        (
            "kind = \"viscous_friction\"\ncoefficient = 2.0\nbound_scale = -1.0",
            "disturbances[0].bound_scale",
            "≥ 0",
        ),
        (
            "kind = \"coulomb_friction\"\nforce = 0.5\nsmoothing_velocity = 0.0",
            "disturbances[0].smoothing_velocity",
            "> 0",
        ),
        (
            "kind = \"constant_force\"\nforce = [1.0, 0.0, 0.0]\npoint = [0.0, nan, 0.0]",
            "disturbances[0].point",
            "non-finite",
        ),
        // QA: a point 1000 km out ran, and failed on a γ of 6e10.
        (
            "kind = \"constant_force\"\nforce = [1.0, 0.0, 0.0]\npoint = [1e6, 0.0, 0.0]",
            "disturbances[0].point",
            "more than 100 m from the link's origin",
        ),
        (
            "kind = \"drag\"\ncoefficient = 5.0\nlink = \"forearm\"",
            "disturbances[0].link",
            "no link \"forearm\"",
        ),
        (
            "kind = \"drag\"\ncoefficient = 5.0\nlink = \"base_link\"",
            "disturbances[0].link",
            "fixed to the base",
        ),
    ];
    for (entry, field, problem) in cases {
        let e = parse_err(entry);
        assert_eq!(e.field, *field, "{entry}: {e}");
        assert!(e.problem.contains(problem), "{entry}: {e}");
        assert!(!e.fix.is_empty(), "{entry}: {e}");
    }
    // Unknown keys and kinds name themselves (table[i].key, TOML's message, the line).
    let e = parse_err("kind = \"drag\"\ncoefficient = 5.0\ncoeficient = 1.0");
    assert!(
        e.field == "disturbances[0].coeficient" && e.problem.contains("line"),
        "{e}"
    );
    let e = parse_err("kind = \"wind\"\nspeed = 3.0");
    assert!(e.problem.contains("wind"), "{e}");
    // An unknown link lists the robot's links in the fix.
    let e = parse_err("kind = \"drag\"\ncoefficient = 5.0\nlink = \"forearm\"");
    assert!(e.fix.contains("link2") && e.fix.contains("tool"), "{e}");
}

/// The default scenario cut to `seconds`, with `extra` disturbance entries.
fn default_with(extra: &[&str], seconds: f64) -> Scenario {
    let mut text = std::fs::read_to_string("scenarios/default.toml")
        .unwrap()
        .replace("duration = 6.0", &format!("duration = {seconds}"));
    for d in extra {
        text += &format!("\n[[disturbances]]\n{d}\n");
    }
    Scenario::parse(&text).unwrap()
}

/// The scenario's notes say what its run does. A pulse starting at the run's
/// end never acts: the run is bit for bit the one without it (and a pulse
/// within the run changes it, with no note). A sinusoid faster than half the
/// control rate is felt aliased: at f + 1/h it gives the run of f (the same
/// force at every sample, to the rounding of the phase).
#[test]
fn scenario_notes_say_what_the_run_does() {
    let seconds = 0.5;
    let pulse = |start: f64| {
        format!("kind = \"pulse_force\"\npeak = 5.0\nstart = {start}\nduration = 0.1\ndirection = [1, 0, 0]")
    };
    let errors = |sc: &Scenario| -> Vec<f64> {
        let (_, run, log) = closed_loop::record(sc).unwrap();
        assert!(run.status.divergence().is_none(), "{}", run.status.text());
        log.rows.iter().map(|r| r.e.norm()).collect()
    };
    let bare = default_with(&[], seconds);
    assert!(bare.notes().is_empty());
    let late = default_with(&[&pulse(seconds)], seconds);
    let notes = late.notes();
    assert!(notes.len() == 1 && notes[0].contains("never acts"), "{notes:?}");
    assert_eq!(
        errors(&late),
        errors(&bare),
        "a pulse from the run's end on changes nothing"
    );
    let early = default_with(&[&pulse(0.2)], seconds);
    assert!(early.notes().is_empty());
    assert_ne!(errors(&early), errors(&bare), "a pulse within the run acts");
    // QA: a pulse between two control instants never acted, without a note.
    let between = default_with(
        &["kind = \"pulse_force\"\npeak = 500.0\nstart = 0.2005\nduration = 0.0001\ndirection = [1, 0, 0]"],
        seconds,
    );
    let notes = between.notes();
    assert!(
        notes.len() == 1 && notes[0].contains("no control instant") && notes[0].contains("never acts"),
        "{notes:?}"
    );
    assert_eq!(errors(&between), errors(&bare), "and indeed it changes nothing");

    let sine = |f: f64| {
        format!("kind = \"sinusoid_force\"\namplitude = 5.0\nfrequency = {f}\ndirection = [1, 0, 0]")
    };
    let (f, rate) = (3.0, 1.0 / bare.plant.dt);
    let slow = default_with(&[&sine(f)], seconds);
    let fast = default_with(&[&sine(f + rate)], seconds);
    assert!(slow.notes().is_empty());
    let notes = fast.notes();
    assert!(notes.len() == 1 && notes[0].contains("aliased"), "{notes:?}");
    let (a, b) = (errors(&slow), errors(&fast));
    let worst = a.iter().zip(&b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
    let scale = a.iter().copied().fold(0.0, f64::max);
    assert!(
        worst <= 1e-9 * scale,
        "aliased run differs by {worst:e} (of {scale:e})"
    );
}

/// No shipped scenario carries a disturbance its own run never feels, or
/// one it feels aliased: their notes are empty.
#[test]
fn shipped_scenarios_have_no_notes() {
    let mut dirs = vec![std::path::PathBuf::from("scenarios")];
    let mut checked = 0;
    while let Some(dir) = dirs.pop() {
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                dirs.push(path);
            } else if path.extension().is_some_and(|x| x == "toml") {
                let sc = Scenario::load(&path).unwrap();
                assert!(sc.notes().is_empty(), "{}: {:?}", path.display(), sc.notes());
                checked += 1;
            }
        }
    }
    assert!(checked > 40, "{checked} scenarios");
}

/// A point-to-point move shorter than 10 control periods is sampled as a
/// step (the law sees it a few times at most): noted; a 1 s move is not.
#[test]
fn a_move_shorter_than_ten_periods_is_noted() {
    let base = std::fs::read_to_string("scenarios/default.toml").unwrap();
    let with = |d: f64| {
        let text = base.replacen(
            "kind = \"circle\"\ncenter = [0.35, 0.25]\nradius = 0.1\nperiod = 4.0",
            &format!("kind = \"point_to_point\"\np0 = [0.45, 0.25]\np1 = [0.40, 0.30]\nduration = {d}"),
            1,
        );
        assert!(text.contains("point_to_point"), "the circle is replaced");
        Scenario::parse(&text).unwrap()
    };
    let notes = with(1e-4).notes();
    assert!(notes.len() == 1 && notes[0].contains("as a step"), "{notes:?}");
    assert!(with(1.0).notes().is_empty());
}

/// A run whose log.csv would hold millions of rows (dt = 1e-6 s for 2 s:
/// about a gigabyte) is noted with the fix; every tenth step kept is not.
#[test]
fn a_log_of_millions_of_rows_is_noted() {
    let base = std::fs::read_to_string("scenarios/default.toml").unwrap();
    let text = base
        .replacen("substeps = 4 ", "dt = 1e-6\nsubsteps = 4 ", 1)
        .replacen("duration = 6.0", "duration = 2.0", 1);
    assert!(text.contains("dt = 1e-6"));
    let mut sc = Scenario::parse(&text).unwrap();
    let notes = sc.notes();
    assert!(
        notes.len() == 1 && notes[0].contains("2000001 rows") && notes[0].contains("log_every"),
        "{notes:?}"
    );
    sc.output.log_every = 10;
    assert!(sc.notes().is_empty(), "{:?}", sc.notes());
}

/// QA: a payload of 1e50 kg passed the scenario's checks and panicked in
/// both plants ("unphysical inertia": beside a few-kg link the combined
/// inertia rounds to one that is not positive semi-definite). A payload is
/// held to the URDF's bound on a link's mass; at that bound, 1e9 kg, both
/// plants run (the law then asks more torque than the drives have: a
/// failed run, exit 3, not a panic).
#[test]
fn a_payload_beyond_a_links_mass_bound_is_refused_and_one_at_it_runs() {
    let ramp = |m: f64| {
        format!(
            "kind = \"payload_ramp\"\nmass_from = 0.0\nmass_to = {m:e}\nstart = 0.1\nduration = 0.2\npoint = [0.1, 0.2, 0.3]"
        )
    };
    let text = std::fs::read_to_string("scenarios/default.toml").unwrap();
    let e = Scenario::parse(&format!("{text}\n[[disturbances]]\n{}\n", ramp(1e50)))
        .unwrap_err()
        .to_string();
    assert!(e.contains("disturbances[0].mass_to") && e.contains("1e9"), "{e}");
    let max = tsm_testbed::model::urdf::MAX_MASS;
    for kind in [
        tsm_testbed::scenario::PlantKind::Analytic,
        tsm_testbed::scenario::PlantKind::Engine,
    ] {
        let mut sc = scenario_with(&ramp(max), 0.4);
        sc.plant.kind = kind;
        let (_, run) = closed_loop::simulate(&sc).unwrap();
        assert_eq!(
            run.rows,
            401,
            "{kind:?}: the run goes to its end: {}",
            run.status.text()
        );
    }
}
