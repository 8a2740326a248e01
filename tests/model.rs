//! The general model (URDF → RNEA/CRBA, generic over dual numbers) against
//! independent computations: the SCARA closed form of DESIGN §1, finite
//! differences, structural identities (Ṁ − 2N skew, CRBA vs RNEA) and physics
//! (static weight on the prismatic joint, energy conservation).

mod common;

use common::scara;
use nalgebra::{DMatrix, DVector};
use std::path::Path;
use tsm_testbed::model::Model;
use tsm_testbed::plant::{AnalyticPlant, JointState, Plant};
use tsm_testbed::rng::Rng;

fn scara() -> Model {
    Model::from_urdf(Path::new("robots/scara.urdf"), None).unwrap()
}
fn rrp() -> Model {
    Model::from_urdf(Path::new("robots/rrp.urdf"), None).unwrap()
}

struct ClosedForm {
    m: DMatrix<f64>,
    h: DVector<f64>,
    j: DMatrix<f64>,
    p: DVector<f64>,
}

/// The 2R SCARA closed form of DESIGN §1 (tests/common), as dynamic matrices.
fn closed_form(q: &[f64], qd: &[f64]) -> ClosedForm {
    let d = |m: nalgebra::Matrix2<f64>| DMatrix::from_iterator(2, 2, m.iter().copied());
    let v = |x: nalgebra::Vector2<f64>| DVector::from_column_slice(x.as_slice());
    ClosedForm {
        m: d(scara::mass(q)),
        h: v(scara::coriolis(q, qd)),
        j: d(scara::jacobian(q)),
        p: v(scara::position(q)),
    }
}

fn rel_close(a: &DMatrix<f64>, b: &DMatrix<f64>, tol: f64) -> bool {
    (a - b).norm() <= tol * b.norm().max(1e-300)
}

/// Every URDF in robots/, sorted (at least the three arm kinds: revolute,
/// prismatic, a vendor-style description).
fn shipped_robots() -> Vec<std::path::PathBuf> {
    let mut robots: Vec<_> = std::fs::read_dir("robots")
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "urdf"))
        .collect();
    robots.sort();
    assert!(robots.len() >= 3, "{robots:?}");
    robots
}

fn random_state(rng: &mut Rng, n: usize) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let q = (0..n).map(|_| rng.range(-3.0, 3.0)).collect();
    let qd = (0..n).map(|_| rng.range(-2.0, 2.0)).collect();
    let qdd = (0..n).map(|_| rng.range(-5.0, 5.0)).collect();
    (q, qd, qdd)
}

#[test]
fn design_reference_mass_matrix_at_q2_0_7() {
    let m = scara().mass_matrix(&[0.3, 0.7]);
    let expected = DMatrix::from_row_slice(2, 2, &[0.73856, 0.15678, 0.15678, 0.065]);
    // DESIGN §1 prints five significant digits.
    assert!((m - expected).abs().max() < 5e-6);
}

#[test]
fn general_model_equals_scara_closed_form_at_random_states() {
    let model = scara();
    let mut rng = Rng::new(1);
    for _ in 0..200 {
        let (q, qd, qdd) = random_state(&mut rng, 2);
        let cf = closed_form(&q, &qd);
        let m = model.mass_matrix(&q);
        let h = model.bias(&q, &qd);
        let tau = model.inverse_dynamics(&q, &qd, &qdd);
        let tau_cf = &cf.m * DVector::from_column_slice(&qdd) + &cf.h;
        assert!(rel_close(&m, &cf.m, 1e-10), "M at {q:?}: {m} vs {}", cf.m);
        // H is zero at q̇ = 0 or q2 = 0; compare against the scale of M q̇².
        let scale = cf.m.norm() * (qd[0].abs() + qd[1].abs()).powi(2) + 1e-12;
        assert!((&h - &cf.h).norm() <= 1e-10 * scale, "H at {q:?} {qd:?}");
        assert!((&tau - &tau_cf).norm() <= 1e-10 * (tau_cf.norm() + scale));
        assert!(rel_close(&model.task_jacobian(&q), &cf.j, 1e-10));
        assert!((model.task_position(&q) - &cf.p).norm() <= 1e-12);
        // det J = l1 l2 sin q2.
        assert!((model.task_jacobian(&q).determinant() - scara::L1 * scara::L2 * q[1].sin()).abs() < 1e-12);
    }
}

#[test]
fn mass_matrix_is_symmetric_positive_definite() {
    let mut rng = Rng::new(2);
    for model in [scara(), rrp()] {
        let n = model.dof();
        for _ in 0..100 {
            let (q, _, _) = random_state(&mut rng, n);
            let m = model.mass_matrix(&q);
            assert!((&m - m.transpose()).norm() <= 1e-14 * m.norm());
            let eig = m.clone().symmetric_eigen().eigenvalues;
            assert!(eig.min() > 0.0, "eigenvalues {eig}");
        }
    }
}

/// CRBA (composite inertias) against RNEA (Newton–Euler recursion): column k
/// of M is ID(q, q̇, e_k) − ID(q, q̇, 0).
#[test]
fn crba_columns_equal_rnea_with_unit_accelerations() {
    let mut rng = Rng::new(3);
    for model in [scara(), rrp()] {
        let n = model.dof();
        for _ in 0..50 {
            let (q, qd, _) = random_state(&mut rng, n);
            let m = model.mass_matrix(&q);
            let h = model.bias(&q, &qd);
            for k in 0..n {
                let mut e = vec![0.0; n];
                e[k] = 1.0;
                let col = model.inverse_dynamics(&q, &qd, &e) - &h;
                assert!((col - m.column(k)).norm() <= 1e-12 * m.norm());
            }
        }
    }
}

/// Ṁ − 2N skew-symmetric, with Ṁ from a central finite difference of M along
/// q̇ and N from the Christoffel symbols; and H = N q̇ equals RNEA's bias
/// (gravity removed).
#[test]
fn mdot_minus_2n_is_skew_and_christoffel_reproduces_h() {
    let mut rng = Rng::new(4);
    for model in [scara(), rrp()] {
        let n = model.dof();
        for _ in 0..50 {
            let (q, qd, _) = random_state(&mut rng, n);
            let eps = 1e-6;
            let qp: Vec<f64> = (0..n).map(|i| q[i] + eps * qd[i]).collect();
            let qm: Vec<f64> = (0..n).map(|i| q[i] - eps * qd[i]).collect();
            let mdot = (model.mass_matrix(&qp) - model.mass_matrix(&qm)) / (2.0 * eps);
            let nmat = model.coriolis_matrix(&q, &qd);
            let s = &mdot - &nmat * 2.0;
            // Central-difference error: truncation eps²‖M'''‖ ≈ 1e-12 plus round-off
            // ≈ 1e-16 ‖M‖ / eps = 1e-10 ‖M‖; the bound leaves a factor 50 over the latter.
            let sym = (&s + s.transpose()).norm();
            assert!(sym <= 5e-9 * model.mass_matrix(&q).norm(), "Ṁ − 2N not skew: {s}");
            let h = model.bias(&q, &qd) - model.gravity_torque(&q);
            let nq = &nmat * DVector::from_column_slice(&qd);
            assert!((h - &nq).norm() <= 1e-10 * nq.norm().max(1e-3));
            // The paper's B (q̇·q̇) + C (q̇²) is the same H.
            let (b, c) = model.coriolis_centrifugal(&q);
            let pairs: Vec<f64> = (0..n)
                .flat_map(|j| (j + 1..n).map(move |k| (j, k)))
                .map(|(j, k)| qd[j] * qd[k])
                .collect();
            let sq: Vec<f64> = qd.iter().map(|v| v * v).collect();
            let h_bc = b * DVector::from_vec(pairs) + c * DVector::from_vec(sq);
            assert!((h_bc - nq).norm() <= 1e-10 * (1.0 + model.bias(&q, &qd).norm()));
        }
    }
}

/// F_model (dual numbers) equals the central finite difference of
/// ID(q + t q̇, q̇ + t q̈, q̈) in t.
#[test]
fn f_model_equals_finite_difference_of_inverse_dynamics() {
    let mut rng = Rng::new(5);
    for model in [scara(), rrp()] {
        let n = model.dof();
        for _ in 0..50 {
            let (q, qd, qdd) = random_state(&mut rng, n);
            let eps = 1e-6;
            let at = |t: f64| {
                let qq: Vec<f64> = (0..n).map(|i| q[i] + t * qd[i]).collect();
                let vv: Vec<f64> = (0..n).map(|i| qd[i] + t * qdd[i]).collect();
                model.inverse_dynamics(&qq, &vv, &qdd)
            };
            let fd = (at(eps) - at(-eps)) / (2.0 * eps);
            let f = model.f_model(&q, &qd, &qdd);
            assert!((&f - &fd).norm() <= 1e-6 * fd.norm().max(1.0), "{f} vs {fd}");
        }
    }
}

/// The law builds J and M̂ on the real parts of the dual RNEA's body poses
/// (`FModelData::poses_into`) instead of computing the poses again: they
/// must be the f64 poses to the bit, so J is the one `task_jacobian` gives,
/// on every shipped robot, revolute and prismatic.
#[test]
fn dual_rnea_poses_are_the_f64_poses_to_the_bit() {
    use tsm_testbed::model::dynamics::FModelData;
    use tsm_testbed::model::kinematics::{KinematicsData, body_poses};
    let mut rng = Rng::new(17);
    for path in shipped_robots() {
        let model = Model::from_urdf(&path, None).unwrap();
        let n = model.dof();
        let mut data = FModelData::new(n);
        let mut kin = KinematicsData::new(&model);
        for _ in 0..50 {
            let (q, qd, qdd) = random_state(&mut rng, n);
            model.f_model_into(&mut data, &q, &qd, &qdd);
            data.poses_into(&mut kin.poses);
            let f64_poses = body_poses(&model.chain, &q);
            let bits = |xs: &mut dyn Iterator<Item = &f64>| xs.map(|x| x.to_bits()).collect::<Vec<_>>();
            let rot = |p: &[nalgebra::Matrix3<f64>]| bits(&mut p.iter().flat_map(|m| m.iter()));
            let pos = |p: &[nalgebra::Vector3<f64>]| bits(&mut p.iter().flat_map(|v| v.iter()));
            assert_eq!(rot(&kin.poses.rot), rot(&f64_poses.rot), "{}", path.display());
            assert_eq!(pos(&kin.poses.pos), pos(&f64_poses.pos), "{}", path.display());
            model.task_jacobian_at_poses_into(&mut kin);
            let j = model.task_jacobian(&q);
            assert_eq!(
                bits(&mut kin.jacobian.iter()),
                bits(&mut j.iter()),
                "{}",
                path.display()
            );
        }
    }
}

/// The law takes the tool point's motion (p, ṗ, p̈, the known jerk) from
/// the dual RNEA's forward pass (`FModelData::task_motion_into`: the tool
/// point's acceleration and their ε parts) instead of a Taylor-mode pass of
/// the tool point (`Model::task_motion`). Two independent computations of
/// the same four vectors: they agree to rounding on every shipped robot,
/// revolute and prismatic, gravity in either.
#[test]
fn dual_rnea_task_motion_equals_the_taylor_mode_one() {
    use tsm_testbed::model::dynamics::FModelData;
    use tsm_testbed::model::kinematics::TaskMotion;
    let mut rng = Rng::new(23);
    for path in shipped_robots() {
        let model = Model::from_urdf(&path, None).unwrap();
        let (n, m) = (model.dof(), model.task_dim());
        let mut data = FModelData::new(n);
        let z = DVector::zeros(m);
        let mut dual = TaskMotion {
            p: z.clone(),
            v: z.clone(),
            a: z.clone(),
            known_jerk: z,
        };
        for _ in 0..50 {
            let (q, qd, qdd) = random_state(&mut rng, n);
            model.f_model_into(&mut data, &q, &qd, &qdd);
            data.task_motion_into(&model, &mut dual);
            let taylor = model.task_motion(&q, &qd, &qdd);
            for (what, a, b) in [
                ("p", &dual.p, &taylor.p),
                ("ṗ", &dual.v, &taylor.v),
                ("p̈", &dual.a, &taylor.a),
                ("known jerk", &dual.known_jerk, &taylor.known_jerk),
            ] {
                assert!(
                    (a - b).norm() <= 1e-12 * (1.0 + b.norm()),
                    "{}: {what} {a} vs {b}",
                    path.display()
                );
            }
        }
    }
}

#[test]
fn mass_matrix_derivatives_equal_finite_differences() {
    let mut rng = Rng::new(6);
    for model in [scara(), rrp()] {
        let n = model.dof();
        for _ in 0..30 {
            let (q, _, _) = random_state(&mut rng, n);
            let dm = model.mass_matrix_derivatives(&q);
            for k in 0..n {
                let eps = 1e-6;
                let mut qp = q.clone();
                let mut qm = q.clone();
                qp[k] += eps;
                qm[k] -= eps;
                let fd = (model.mass_matrix(&qp) - model.mass_matrix(&qm)) / (2.0 * eps);
                assert!((&dm[k] - &fd).norm() <= 1e-7 * (1.0 + fd.norm()));
            }
        }
    }
}

/// J̇q̇ and the known jerk 2J̇q̈ + J̈q̇ against finite differences of the task
/// velocity J q̇ and task acceleration J q̈ + J̇ q̇ along q(t) = q + q̇t + q̈t²/2.
#[test]
fn task_derivatives_equal_finite_differences() {
    let mut rng = Rng::new(7);
    for model in [scara(), rrp()] {
        let n = model.dof();
        for _ in 0..30 {
            let (q, qd, qdd) = random_state(&mut rng, n);
            let traj = |t: f64| -> (Vec<f64>, Vec<f64>) {
                let qq = (0..n).map(|i| q[i] + qd[i] * t + 0.5 * qdd[i] * t * t).collect();
                let vv = (0..n).map(|i| qd[i] + qdd[i] * t).collect();
                (qq, vv)
            };
            let vel = |t: f64| {
                let (qq, vv) = traj(t);
                model.task_jacobian(&qq) * DVector::from_vec(vv)
            };
            let acc = |t: f64| {
                let (qq, vv) = traj(t);
                model.task_jacobian(&qq) * DVector::from_column_slice(&qdd) + model.task_jdot_qdot(&qq, &vv)
            };
            let eps = 1e-5;
            let fd_acc = (vel(eps) - vel(-eps)) / (2.0 * eps);
            assert!((acc(0.0) - &fd_acc).norm() <= 1e-7 * (1.0 + fd_acc.norm()));
            let fd_jerk = (acc(eps) - acc(-eps)) / (2.0 * eps);
            let jerk = model.task_known_jerk(&q, &qd, &qdd);
            assert!(
                (&jerk - &fd_jerk).norm() <= 1e-6 * (1.0 + fd_jerk.norm()),
                "{jerk} vs {fd_jerk}"
            );
        }
    }
}

/// On the RRP arm at rest the prismatic (vertical) joint holds the weight of
/// everything below it, and the vertical revolute joints hold nothing.
#[test]
fn static_torque_on_prismatic_joint_equals_weight_it_holds() {
    let model = rrp();
    let below: f64 = model.chain.links[2].inertia.mass; // the quill and its (massless) tool
    assert_eq!(below, 1.0, "robots/rrp.urdf: quill_link is 1 kg");
    let mut rng = Rng::new(8);
    for _ in 0..20 {
        let q = [rng.range(-2.0, 2.0), rng.range(-2.0, 2.0), rng.range(-0.2, 0.0)];
        let g = model.gravity_torque(&q);
        assert!((g[2] - below * 9.81).abs() < 1e-12, "{g}");
        assert!(g[0].abs() < 1e-12 && g[1].abs() < 1e-12);
    }
}

/// The rotated inertial origin of rrp.urdf's link2 (rpy = 0.1 0 π/2) must be
/// honoured: rotating the tensor diag(0.02, 0.002, 0.02) by yaw π/2 and roll 0.1
/// gives an izz that a test can compute by hand.
#[test]
fn inertial_rpy_is_applied() {
    let model = rrp();
    let i = &model.chain.links[1].inertia;
    // R = Rz(π/2) Rx(0.1); izz = Σ_k R_zk² d_k with d = (0.02, 0.002, 0.02):
    // row z of R = (0, sin 0.1, cos 0.1) → izz = 0.002 sin²0.1 + 0.02 cos²0.1.
    let izz = 0.002 * 0.1f64.sin().powi(2) + 0.02 * 0.1f64.cos().powi(2);
    // quill_mount (0.8 kg, fixed to link2 at x = 0.3 m) is merged into link2's body.
    assert!(
        (i.mass - 2.8).abs() < 1e-12,
        "link2 (2 kg) + quill_mount (0.8 kg)"
    );
    // Merged izz about the combined COM, computed by hand from the two parts.
    let c2 = nalgebra::Vector3::new(0.15, 0.01, -0.02);
    let c3 = nalgebra::Vector3::new(0.3, 0.0, 0.05);
    let c = (c2 * 2.0 + c3 * 0.8) / 2.8;
    let dz = |p: &nalgebra::Vector3<f64>| (p.x - c.x).powi(2) + (p.y - c.y).powi(2);
    let expected = izz + 2.0 * dz(&c2) + 0.0006 + 0.8 * dz(&c3);
    assert!(
        (i.inertia[(2, 2)] - expected).abs() < 1e-14,
        "{} vs {expected}",
        i.inertia[(2, 2)]
    );
    assert!((i.com - c).norm() < 1e-15);
}

/// Zero torque, no damping: total energy is conserved by the analytic plant
/// (RK4, 1 ms, 10 s) to < 1e-9 relative.
#[test]
fn analytic_plant_conserves_energy() {
    for (model, q0, qd0) in [
        (scara(), vec![0.3, 1.0], vec![1.5, -2.0]),
        (rrp(), vec![0.3, 1.0, -0.1], vec![1.5, -2.0, 0.3]),
    ] {
        let mut model = model;
        for l in &mut model.chain.links {
            l.joint.damping = 0.0; // rrp.urdf has damping; energy is conserved only without it
        }
        let energy = |q: &[f64], qd: &[f64]| model.kinetic_energy(q, qd) + model.potential_energy(q);
        let mut plant = AnalyticPlant::new(model.clone(), 1e-3, 1);
        plant.set_state(&JointState {
            q: DVector::from_vec(q0.clone()),
            qd: DVector::from_vec(qd0.clone()),
        });
        let e0 = energy(&q0, &qd0);
        let tau = DVector::zeros(model.dof());
        let mut worst: f64 = 0.0;
        for _ in 0..10_000 {
            plant.step(&tau, &[]);
            let s = plant.state();
            worst = worst.max((energy(s.q.as_slice(), s.qd.as_slice()) - e0).abs() / e0.abs());
        }
        assert!(
            worst < 1e-9,
            "{}: relative energy drift {worst:e}",
            model.chain.name
        );
    }
}

/// The model's generalized force of a force at the SCARA's tool is Jᵀ F with
/// the closed-form J (DESIGN §1), at seeded states; the force's z component
/// (along the joint axes) does no work and maps to nothing.
#[test]
fn generalized_force_of_a_tool_force_is_j_transpose_f() {
    use nalgebra::Vector3;
    use tsm_testbed::model::LinkForce;
    let model = scara();
    let mut rng = Rng::new(11);
    for _ in 0..50 {
        let q = [rng.range(-2.5, 2.5), rng.range(-2.5, 2.5)];
        let f = Vector3::new(rng.range(-5.0, 5.0), rng.range(-5.0, 5.0), rng.range(-5.0, 5.0));
        let force = LinkForce {
            body: model.tool.body,
            point: model.tool.offset,
            force: f,
        };
        let tau = model.generalized_force(&q, &[force]);
        let exact = scara::jacobian(&q).transpose() * nalgebra::Vector2::new(f.x, f.y);
        assert!(
            (tau[0] - exact[0]).abs() + (tau[1] - exact[1]).abs() < 1e-12,
            "{tau} vs {exact}"
        );
    }
    assert_eq!(model.generalized_force(&[0.3, 0.7], &[]), DVector::zeros(2));
}

/// A two-link arm: both joints revolute about `axis`, links `l1` = 0.4 m and
/// 0.3 m along `along`, and a tool link `tool` m beyond the elbow's child
/// (0 puts the tool point on the elbow's axis).
fn two_link(axis: &str, along: [f64; 3], tool: f64) -> String {
    let at = |l: f64| format!("{} {} {}", along[0] * l, along[1] * l, along[2] * l);
    format!(
        r#"<?xml version="1.0"?>
<robot name="two_link">
  <link name="base"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <origin xyz="0 0 0.5"/><axis xyz="{axis}"/><limit lower="-3" upper="3" effort="50" velocity="5"/></joint>
  <link name="l1"><inertial><origin xyz="{c1}"/><mass value="2"/><inertia ixx="0.02" iyy="0.02" izz="0.02" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="{o2}"/><axis xyz="{axis}"/><limit lower="-2.5" upper="2.5" effort="30" velocity="5"/></joint>
  <link name="l2"><inertial><origin xyz="{c2}"/><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="tool_fix" type="fixed"><parent link="l2"/><child link="tool"/><origin xyz="{t}"/></joint>
  <link name="tool"/>
</robot>"#,
        c1 = at(0.2),
        o2 = at(0.4),
        c2 = at(0.15),
        t = at(tool),
    )
}

/// The task axes are the plane the tool moves in: checked against the
/// tool's velocity by finite differences of its position (no Jacobian),
/// whose component along the axis left out is zero at random states, and
/// the chosen 2 × 2 Jacobian's determinant is the planar closed form's.
#[test]
fn planar_task_axes_are_the_plane_the_tool_moves_in() {
    let mut rng = Rng::new(41);
    for (axis, along, want) in [
        ("0 0 1", [1.0, 0.0, 0.0], [0, 1]),
        ("0 1 0", [1.0, 0.0, 0.0], [0, 2]),
        ("1 0 0", [0.0, 1.0, 0.0], [1, 2]),
        ("0 -1 0", [0.0, 0.0, 1.0], [0, 2]),
    ] {
        let model = Model::from_urdf_text(&two_link(axis, along, 0.3), None).unwrap();
        assert_eq!(model.task_axes, want, "axis {axis}");
        let left_out = 3 - want[0] - want[1];
        for _ in 0..20 {
            let q = [rng.range(-2.5, 2.5), rng.range(-2.0, 2.0)];
            let qd = [rng.range(-1.0, 1.0), rng.range(-1.0, 1.0)];
            let h = 1e-6;
            let at = |s: f64| model.tool_point(&[q[0] + s * qd[0], q[1] + s * qd[1]]);
            let v = (at(h) - at(-h)) / (2.0 * h);
            assert!(
                v[left_out].abs() <= 1e-9 * v.norm().max(1e-3),
                "axis {axis}: the tool moves along the left-out axis at {v:?}"
            );
            // The planar 2R closed form: |det J| = l1 l2 |sin q2|, l2 = 0.3 m to the tool.
            let det = model.task_jacobian(&q).determinant();
            assert!(
                (det.abs() - 0.4 * 0.3 * q[1].sin().abs()).abs() < 1e-12,
                "axis {axis}: det J = {det} at {q:?}"
            );
        }
    }
    // The shipped robots keep theirs: x, y for the SCARAs and the vendor
    // arm (vertical joint axes), x, y, z for the 3-joint arms, x, z for the
    // vertical-plane arm.
    for (file, want) in [
        ("scara", vec![0, 1]),
        ("scara_payload", vec![0, 1]),
        ("scara_small_drives", vec![0, 1]),
        ("vendor_arm", vec![0, 1]),
        ("rrp", vec![0, 1, 2]),
        ("vendor", vec![0, 1, 2]),
        ("vertical_2r", vec![0, 2]),
    ] {
        let model = Model::from_urdf(Path::new(&format!("robots/{file}.urdf")), None).unwrap();
        assert_eq!(model.task_axes, want, "{file}");
    }
}

/// A tool point that some joint can never move (here on the elbow's axis)
/// leaves J singular at every q: `check_task_rank` refuses it, naming the
/// joint and how to fix it, and a closed-loop setup runs that check first
/// (naming the URDF), rather than failing later as an unreachable path. The
/// model itself still loads: its dynamics need no task (open-loop runs).
#[test]
fn a_tool_point_no_joint_moves_is_refused_naming_the_joint() {
    let on_axis = two_link("0 0 1", [1.0, 0.0, 0.0], 0.0);
    let err = Model::from_urdf_text(&on_axis, None)
        .unwrap()
        .check_task_rank()
        .unwrap_err();
    assert_eq!(err.field, "tool link");
    assert!(
        err.problem.contains("joint \"j2\" never moves it"),
        "{}",
        err.problem
    );
    assert!(err.fix.contains("[plant] tool"), "{}", err.fix);
    let mut sc = tsm_testbed::scenario::Scenario::load(Path::new("scenarios/default.toml")).unwrap();
    sc.initial.q_seed = None;
    let err = tsm_testbed::sim::closed_loop::Setup::from_urdf_text(&sc, &on_axis)
        .err()
        .unwrap();
    assert_eq!(err.field, "tool link");
    // A planar 3R arm moves its tool in a plane only: no 3-D task, and the
    // fix says so rather than blaming the tool point.
    let planar_3r = two_link("0 0 1", [1.0, 0.0, 0.0], 0.3).replace(
        r#"<joint name="tool_fix""#,
        r#"<joint name="j3" type="revolute"><parent link="l2"/><child link="l3"/>
    <origin xyz="0.3 0 0"/><axis xyz="0 0 1"/><limit lower="-2" upper="2" effort="10" velocity="5"/></joint>
  <link name="l3"><inertial><mass value="0.5"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="tool_fix3" type="fixed"><parent link="l3"/><child link="tool3"/><origin xyz="0.2 0 0"/></joint>
  <link name="tool3"/>
  <joint name="tool_fix""#,
    );
    let model = Model::from_urdf_text(&planar_3r, Some("tool3")).unwrap();
    assert_eq!(model.dof(), 3);
    let err = model.check_task_rank().unwrap_err();
    assert!(
        err.problem.contains("fewer than 3 independent directions"),
        "{}",
        err.problem
    );
    assert!(err.fix.contains("type=\"fixed\""), "{}", err.fix);
    // The same arm with the tool 0.3 m out passes, as every shipped robot does.
    let off_axis = two_link("0 0 1", [1.0, 0.0, 0.0], 0.3);
    assert!(
        Model::from_urdf_text(&off_axis, None)
            .unwrap()
            .check_task_rank()
            .is_ok()
    );
    for file in [
        "scara",
        "scara_payload",
        "scara_small_drives",
        "vendor_arm",
        "rrp",
        "vendor",
        "vertical_2r",
    ] {
        let model = Model::from_urdf(Path::new(&format!("robots/{file}.urdf")), None).unwrap();
        assert!(model.check_task_rank().is_ok(), "{file}");
    }
}

/// The controller tracks in the plant's task coordinates; a controller URDF
/// whose tool cannot move in them (the SCARA, horizontal, against the
/// vertical-plane arm) is refused at set-up naming `model.urdf`, instead of
/// failing later as ρ ≥ 1 from a singular J M⁻¹ Jᵀ.
#[test]
fn a_controller_robot_that_cannot_move_in_the_plants_task_plane_is_refused() {
    use tsm_testbed::scenario::Scenario;
    use tsm_testbed::sim::closed_loop::Setup;
    let mut sc = Scenario::load(Path::new("scenarios/generalization/vertical_circle_1x.toml")).unwrap();
    sc.model.urdf = Some("robots/vertical_2r.urdf".into());
    let setup = Setup::new(&sc).unwrap();
    assert_eq!(setup.controller_model.task_axes, vec![0, 2]);
    sc.model.urdf = Some("robots/scara.urdf".into());
    let err = Setup::new(&sc).err().expect("refused");
    assert_eq!(err.field, "model.urdf");
    assert!(err.problem.contains("(x, z)"), "{}", err.problem);
    let scara = Model::from_urdf(Path::new("robots/scara.urdf"), None).unwrap();
    assert!(scara.moves_tool_in(&[0, 1]) && !scara.moves_tool_in(&[0, 2]) && !scara.moves_tool_in(&[1, 2]));
}

/// QA: a controller URDF whose joints are prismatic where the plant's are
/// revolute (a gantry for the SCARA, radians read as metres) set up and ran,
/// the mismatch line naming only the mass; and a missing `model.urdf` was
/// an error of that URDF with the fix "pass --urdf", which sets the plant's.
#[test]
fn a_controller_robot_of_other_joint_kinds_or_missing_is_refused_naming_model_urdf() {
    use tsm_testbed::scenario::Scenario;
    use tsm_testbed::sim::closed_loop::Setup;
    let dir = std::env::temp_dir().join(format!("tsm-model-kinds-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let link = |name: &str, mass: f64| {
        format!(
            r#"<link name="{name}"><inertial><mass value="{mass}"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>"#
        )
    };
    let gantry = format!(
        r#"<robot name="gantry"><link name="base"/>{}{}<link name="tool"/>
<joint name="x" type="prismatic"><parent link="base"/><child link="cx"/><axis xyz="1 0 0"/><limit lower="0" upper="1" effort="100" velocity="1"/></joint>
<joint name="y" type="prismatic"><parent link="cx"/><child link="cy"/><axis xyz="0 1 0"/><limit lower="-0.5" upper="0.5" effort="100" velocity="1"/></joint>
<joint name="t" type="fixed"><parent link="cy"/><child link="tool"/></joint></robot>"#,
        link("cx", 5.0),
        link("cy", 2.0)
    );
    let file = dir.join("gantry.urdf");
    std::fs::write(&file, gantry).unwrap();
    let mut sc = Scenario::load(Path::new("scenarios/default.toml")).unwrap();
    sc.model.urdf = Some(file);
    let err = Setup::new(&sc).err().expect("refused");
    assert_eq!(err.field, "model.urdf", "{err}");
    assert!(
        err.problem.contains(
            r#"joint 1 is revolute in the plant ("shoulder") but prismatic in the controller's robot ("x")"#
        ),
        "{err}"
    );
    sc.model.urdf = Some(dir.join("missing.urdf"));
    let err = Setup::new(&sc).err().expect("refused");
    assert_eq!(
        (err.field.as_str(), err.file.as_ref()),
        ("model.urdf", None),
        "the scenario's field, its file named by the caller: {err}"
    );
    assert!(
        err.problem.contains("missing.urdf") && err.fix.contains("correct model.urdf"),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A 3R arm whose last joint rolls about the forearm, with the tool on that
/// roll axis: the roll never moves the tool, and the two yaw joints move it
/// in the horizontal plane only. Its Jacobian column is rounding (≈ 1e-17),
/// not 0, which the rank score once divided by its own length and counted
/// as a direction (a random arm so got through to "ρ = 1 ≥ 1"); it is
/// refused, naming the roll joint.
#[test]
fn a_tool_on_a_roll_axis_is_refused_though_its_column_is_only_rounding() {
    let link = |name: &str| {
        format!(
            r#"<link name="{name}"><inertial><origin xyz="0.1 0 0"/><mass value="1"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>"#
        )
    };
    let limit = r#"<limit lower="-2.5" upper="2.5" effort="50" velocity="5"/>"#;
    let urdf = format!(
        r#"<robot name="roll_tool"><link name="base"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><origin xyz="0 0 0.382"/><axis xyz="0 0 1"/>{limit}</joint>
  {}
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="0.309 0 0"/><axis xyz="0 0 1"/>{limit}</joint>
  {}
  <joint name="roll" type="revolute"><parent link="l2"/><child link="l3"/><origin xyz="0.286 0 0"/><axis xyz="1 0 0"/>{limit}</joint>
  {}
  <joint name="tool_fix" type="fixed"><parent link="l3"/><child link="tool"/><origin xyz="0.315 0 0"/></joint><link name="tool"/>
</robot>"#,
        link("l1"),
        link("l2"),
        link("l3")
    );
    let model = Model::from_urdf_text(&urdf, None).unwrap();
    // The roll's column is rounding, not exactly 0 (what made it slip through).
    let j = model.task_jacobian(&[0.3, 0.5, 0.7]);
    assert!(j.column(2).norm() < 1e-12, "{j}");
    let err = model.check_task_rank().unwrap_err();
    assert_eq!(err.field, "tool link");
    assert!(
        err.problem.contains("joint \"roll\" never moves it"),
        "{}",
        err.problem
    );
}

/// A joint-space vector of the wrong length is refused by name, whichever
/// algorithm it reaches first: a longer q used to be read short without a
/// word, a shorter one panicked on a bare index.
#[test]
fn wrong_length_joint_vectors_are_refused_by_name() {
    let model = scara();
    let message = |f: &dyn Fn()| -> String {
        let err = std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)).expect_err("refused");
        err.downcast_ref::<String>().cloned().unwrap_or_default()
    };
    let (two, three, one) = ([0.1, 0.2], [0.1, 0.2, 0.3], [0.1]);
    type Call<'a> = Box<dyn Fn() + 'a>;
    let cases: Vec<(&str, Call)> = vec![
        (
            "q has 3 entries",
            Box::new(|| drop(model.inverse_dynamics(&three, &two, &two))),
        ),
        (
            "q̇ has 1 entry",
            Box::new(|| drop(model.inverse_dynamics(&two, &one, &two))),
        ),
        (
            "q̈ has 3 entries",
            Box::new(|| drop(model.f_model(&two, &two, &three))),
        ),
        ("q has 1 entry", Box::new(|| drop(model.task_position(&one)))),
        ("q has 3 entries", Box::new(|| drop(model.task_jacobian(&three)))),
        (
            "q̈ has 1 entry",
            Box::new(|| drop(model.task_motion(&two, &two, &one))),
        ),
        ("q has 3 entries", Box::new(|| drop(model.mass_matrix(&three)))),
        (
            "q̇ has 3 entries",
            Box::new(|| {
                let _ = model.kinetic_energy(&two, &three);
            }),
        ),
    ];
    for (expected, f) in cases {
        let m = message(&*f);
        assert!(
            m.contains(expected) && m.contains("the chain has 2 joints"),
            "expected \"{expected}\": {m}"
        );
    }
}

/// A tool link on a body before the last moving joint: that joint cannot
/// move it, and the error says so (it said the point lay on every joint's
/// axis, and advised moving it off the last one's).
#[test]
fn a_tool_before_the_last_joint_is_refused_for_what_it_is() {
    let text = std::fs::read_to_string("robots/scara.urdf").unwrap();
    let model = Model::from_urdf_text(&text, Some("link1")).unwrap();
    let err = model.check_task_rank().unwrap_err();
    assert!(
        err.problem.contains("before joint \"elbow\"") && err.problem.contains("cannot move it"),
        "{}",
        err.problem
    );
    assert!(!err.problem.contains("axis"), "{}", err.problem);
    assert!(err.fix.contains("last moving joint"), "{}", err.fix);
}

/// A controller URDF of other link lengths, axes or tool point is named as
/// such on the mismatch line, in the URDFs' own lengths (before `[model.scale]
/// length`), with the joint where the origins differ most: vendor_arm as the
/// SCARA's model (elbow 0.35 m out against 0.40 m) read "plant -1.400 kg"
/// alone. The same URDF as the plant's, scaled in length, keeps its line.
#[test]
fn a_controller_urdf_of_other_geometry_is_named_on_the_mismatch_line() {
    use tsm_testbed::report::mismatch::Mismatch;
    use tsm_testbed::scenario::Scenario;
    use tsm_testbed::sim::closed_loop::Setup;
    let mut sc = Scenario::load(Path::new("scenarios/default.toml")).unwrap();
    sc.model.urdf = Some("robots/vendor_arm.urdf".into());
    sc.model.tool = Some("tool0".into());
    let plant = Model::from_urdf(Path::new("robots/scara.urdf"), None).unwrap();
    let ctrl = Model::from_urdf(Path::new("robots/vendor_arm.urdf"), Some("tool0")).unwrap();
    // The largest joint-origin difference, computed here from the two chains.
    let (worst, name) = plant
        .chain
        .links
        .iter()
        .zip(&ctrl.chain.links)
        .map(|(p, c)| {
            let d = p.joint.origin().translation.vector - c.joint.origin().translation.vector;
            (d.norm(), p.joint.name.clone())
        })
        .fold((0.0, String::new()), |a, b| if b.0 > a.0 { b } else { a });
    assert!(worst > 0.01, "the two arms differ in length: {worst}");
    let line = Mismatch::of(&Setup::new(&sc).unwrap()).summary;
    assert!(
        line.contains(&format!(
            "joint origins differ by up to {worst:.3} m (joint \"{name}\")"
        )),
        "{line}"
    );
    // A copy of the plant's URDF, its lengths scaled by the scenario: the
    // URDFs as written agree, so nothing is said of geometry.
    let dir = std::env::temp_dir().join(format!("tsm-model-geometry-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let copy = dir.join("scara_copy.urdf");
    std::fs::copy("robots/scara.urdf", &copy).unwrap();
    let mut same = Scenario::load(Path::new("scenarios/default.toml")).unwrap();
    same.model.urdf = Some(copy);
    same.model.scale.length = 1.1;
    let line = Mismatch::of(&Setup::new(&same).unwrap()).summary;
    assert!(
        line.contains("controller URDF") && !line.contains("differ"),
        "{line}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
