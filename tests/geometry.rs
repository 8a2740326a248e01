//! Collision geometry with parry3d: the SCARA's URDF shapes against hand
//! geometry, contact crossing times against the analytic time, the set-up
//! refusal of a colliding path, and contact in the closed loop.

use nalgebra::Vector3;
use std::path::Path;
use tsm_testbed::geometry::{ClearanceMonitor, ObstacleSpec, Scene};
use tsm_testbed::model::Model;
use tsm_testbed::model::kinematics::body_poses;
use tsm_testbed::model::urdf::load_collisions;
use tsm_testbed::scenario::{PlantKind, Scenario};
use tsm_testbed::sim::closed_loop::{self, Setup};
use tsm_testbed::sim::status::{Failure, RunStatus};

fn scara() -> Model {
    Model::from_urdf(Path::new("robots/scara.urdf"), None).unwrap()
}

fn sphere(radius: f64, p: [f64; 3]) -> ObstacleSpec {
    ObstacleSpec {
        shape: "sphere".into(),
        size: None,
        radius: Some(radius),
        length: None,
        position: p,
        rpy: None,
    }
}

fn scene(m: &Model, obstacles: &[ObstacleSpec]) -> Scene {
    let (links, warnings) = load_collisions(Path::new("robots/scara.urdf"), &m.chain).unwrap();
    assert!(warnings.is_empty(), "{warnings:?}");
    assert_eq!(links.len(), 3, "column, link1, link2");
    Scene::new(m, &links, obstacles).unwrap()
}

/// robots/scara.urdf at q = 0: link 2's box spans x ∈ [0.4, 0.7], |y| ≤ 0.025,
/// z ∈ 0.5 ± 0.02 (link 1's x ∈ [0, 0.4], |y| ≤ 0.03). A 5 cm sphere at
/// (0.55, 0.2, 0.5) is 0.2 − 0.025 − 0.05 = 0.125 m from link 2's side face
/// and √(0.15² + 0.17²) − 0.05 ≈ 0.177 m from link 1's corner edge, so the
/// clearance is 0.125 m, link2 vs obstacle 1; one at (0.8, 0, 0.5) is
/// 0.8 − 0.7 − 0.05 = 0.05 m from link 2's end face.
#[test]
fn clear_obstacle_matches_hand_geometry() {
    let m = scara();
    let s = scene(&m, &[sphere(0.05, [0.55, 0.2, 0.5])]);
    let c = s.clearance(&m, &[0.0, 0.0]).unwrap();
    assert!((c.distance - 0.125).abs() < 1e-9, "{c:?}");
    assert_eq!(c.pair, "link2 vs obstacle 1");
    let s = scene(&m, &[sphere(0.05, [0.8, 0.0, 0.5])]);
    let c = s.clearance(&m, &[0.0, 0.0]).unwrap();
    assert!((c.distance - 0.05).abs() < 1e-9, "{c:?}");
    // The self-collision pair (column vs link 2, non-adjacent) is watched;
    // link 1 and link 2 (adjacent) are not: with the elbow folded to 2.6 rad
    // their boxes overlap and nothing is reported.
    let alone = scene(&m, &[]);
    assert_eq!(alone.pair_count(), 1);
    assert!(alone.clearance(&m, &[0.0, 2.6]).unwrap().distance > 0.0);
}

/// QA: a table under the SCARA, its top face at z = 0 where the base column
/// starts, made every scenario "collide at t = 0.000 s: base_link vs
/// obstacle 1", and a table 0.1 mm lower was the run's "min clearance
/// 0.0001 m (base_link vs obstacle 1)". Neither the base nor an obstacle
/// moves, so that pair is not watched: the table adds no pair, and the
/// moving links are still watched against an obstacle (a sphere in reach).
#[test]
fn the_fixed_base_is_not_watched_against_obstacles() {
    let m = scara();
    let table = ObstacleSpec {
        shape: "box".into(),
        size: Some([1.0, 1.0, 0.05]),
        radius: None,
        length: None,
        position: [0.0, 0.0, -0.025],
        rpy: None,
    };
    let without = scene(&m, &[]);
    let alone = without.pair_count();
    let with_table = scene(&m, std::slice::from_ref(&table));
    assert_eq!(
        with_table.pair_count(),
        alone + 2,
        "link1 and link2 against the table, not the column"
    );
    // The links are ≈ 0.45 m above the table: the closest pair is still the
    // column and link 2, as without it.
    let c = with_table.clearance(&m, &[0.0, 0.0]).unwrap();
    assert_eq!(Some(c), without.clearance(&m, &[0.0, 0.0]));
    let mut sc = Scenario::load(Path::new("scenarios/default.toml")).unwrap();
    sc.obstacles = vec![table.clone()];
    let (_, run) = closed_loop::simulate(&sc).expect("not refused as a collision of the path");
    assert!(run.status.is_ok(), "{}", run.status.text());
    // A moving link against an obstacle is still a pair (both links: the sphere is in reach).
    let s = scene(&m, &[table, sphere(0.05, [0.55, 0.2, 0.5])]);
    assert_eq!(s.pair_count(), alone + 4);
}

/// The shoulder turns at ω = 1 rad/s (q1 = ω t, elbow straight) towards a
/// 5 cm sphere at radius 0.55 m, angle θ0 = 0.5 rad: link 2's side face
/// (|y| = 0.025 in the link frame) touches it when 0.55 sin(θ0 − q1) = 0.075,
/// i.e. at t* = θ0 − asin(0.075/0.55). Sampled at h = 1 ms the monitor
/// reports the contact at the first instant ≥ t*, within one period.
#[test]
fn crossing_is_detected_within_one_period() {
    let m = scara();
    let theta0: f64 = 0.5;
    let s = scene(
        &m,
        &[sphere(0.05, [0.55 * theta0.cos(), 0.55 * theta0.sin(), 0.5])],
    );
    let h = 1e-3;
    let mut mon = ClearanceMonitor::new(s, h, m.dof());
    for k in 0..1000 {
        let t = k as f64 * h;
        mon.observe(&m, t, &[t, 0.0]);
    }
    let (contacts, min) = mon.finish(&m);
    let t_star = theta0 - (0.075f64 / 0.55).asin();
    let c = &contacts[0];
    assert_eq!(c.pair, "link2 vs obstacle 1");
    assert!(
        c.t >= t_star && c.t < t_star + h,
        "detected {} vs analytic {t_star}",
        c.t
    );
    assert_eq!(min.unwrap().distance, 0.0);
}

/// A fixture on the default circle: the desired path's poses collide, so the
/// scenario is refused at set-up with the time and the pair.
#[test]
fn colliding_path_is_refused_with_time_and_pair() {
    let sc = Scenario::load(Path::new("scenarios/fixture_on_path.toml")).unwrap();
    let e = Setup::new(&sc).err().expect("refused");
    let text = e.to_string();
    assert_eq!(e.field, "obstacles");
    assert!(
        text.contains("collides at t = ") && text.contains("link2 vs obstacle 1"),
        "{text}"
    );
}

/// The obstacle near the path: the run is ok, and the minimum clearance
/// recorded in the loop is the minimum of the logged clearance column and is
/// positive; it matches the scene's own distance at the logged q of that instant.
#[test]
fn near_obstacle_run_is_ok_with_its_clearance() {
    let sc = Scenario::load(Path::new("scenarios/obstacle_near_path.toml")).unwrap();
    let (setup, _, log) = closed_loop::record(&sc).unwrap();
    assert!(
        RunStatus::of(&setup, &log).is_ok(),
        "{}",
        RunStatus::of(&setup, &log).text()
    );
    let min = log.min_clearance.clone().unwrap();
    let logged = log.rows.iter().map(|r| r.clearance).fold(f64::INFINITY, f64::min);
    assert_eq!(min.distance, logged);
    assert!(min.distance > 0.0 && min.pair.contains("obstacle 1"), "{min:?}");
    let row = log.rows.iter().find(|r| r.t == min.t).unwrap();
    let again = setup
        .scene
        .clearance(&setup.plant_model, row.q.as_slice())
        .unwrap();
    assert_eq!(again.distance, min.distance);
}

/// Contact in the closed loop, on the engine plant: the stop_hold scenario's
/// elbow swings from 2.45 rad to its stop at 2.6 rad; a 5 mm sphere where link
/// 2's tip is with the elbow at the stop is touched during the run (the hold
/// pose clears it by ≈ 0.29·0.15 − 0.025 − 0.005 ≈ 13 mm), so the status fails
/// with "contact at t = … (link2 vs obstacle 1)" and the log's clearance is 0 then.
#[test]
fn contact_in_the_loop_fails_the_run() {
    let mut sc = Scenario::load(Path::new("scenarios/stop_hold.toml")).unwrap();
    sc.duration = 0.5;
    let m = scara();
    let poses = body_poses::<f64>(&m.chain, &[0.3, 2.6]);
    let tip = poses.point(2, &Vector3::new(0.29, 0.0, 0.0));
    sc.obstacles = vec![sphere(0.005, [tip.x, tip.y, tip.z])];
    assert_eq!(sc.plant.kind, PlantKind::Engine);
    let (setup, _, log) = closed_loop::record(&sc).unwrap();
    let status = RunStatus::of(&setup, &log);
    let c = status
        .failures
        .iter()
        .find_map(|f| match f {
            Failure::Contact(c) => Some(c.clone()),
            _ => None,
        })
        .unwrap_or_else(|| panic!("{}", status.text()));
    assert_eq!(c.pair, "link2 vs obstacle 1");
    assert!(status.text().contains("contact at t = "), "{}", status.text());
    let first_zero = log.rows.iter().find(|r| r.clearance == 0.0).unwrap();
    assert_eq!(first_zero.t, c.t);
    assert!(
        log.rows[0].clearance > 0.01,
        "the hold pose is clear: {}",
        log.rows[0].clearance
    );
}

/// An ASCII STL of the cube [−0.05, 0.05]³ (m): one degenerate facet per
/// corner is enough, since only the vertices make the hull.
fn cube_stl() -> String {
    let mut stl = String::from("solid cube\n");
    for x in [-0.05, 0.05] {
        for y in [-0.05, 0.05] {
            for z in [-0.05, 0.05] {
                stl += &format!(
                    "facet normal 0 0 1\nouter loop\nvertex {x} {y} {z}\nvertex {x} {y} {z}\nvertex {x} {y} {z}\nendloop\nendfacet\n"
                );
            }
        }
    }
    stl + "endsolid cube\n"
}

/// QA: `<mesh scale="0 0 0">` was blamed on the mesh ("degenerate hull: use
/// a closed mesh"), `scale="1 1 0"` loaded a flat cube, and a NaN factor
/// became a warning with the shape dropped and the run ok. A zero or
/// non-finite factor is the URDF's error, named by its attribute; a
/// negative one mirrors the mesh, and a factor scales it: by hand, the
/// cube of edge 0.1 m scaled by 2 has its face 0.1 m from link 2's
/// (0.15, 0, 0), so a 5 cm sphere at (0.55, 0.2, 0.5) is 0.2 − 0.1 − 0.05
/// = 0.05 m away (0.1 m at scale 1, and mirrored).
#[test]
fn mesh_scale_factors_must_be_finite_and_nonzero() {
    let dir = std::env::temp_dir().join(format!("tsm-mesh-scale-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("cube.stl"), cube_stl()).unwrap();
    let scaled = |scale: &str| {
        let urdf = std::fs::read_to_string("robots/scara.urdf").unwrap().replacen(
            "<box size=\"0.3 0.05 0.04\"/>",
            &format!("<mesh filename=\"cube.stl\" scale=\"{scale}\"/>"),
            1,
        );
        let path = dir.join(format!("scale_{}.urdf", scale.replace(' ', "_")));
        std::fs::write(&path, urdf).unwrap();
        let m = Model::from_urdf(&path, None).unwrap();
        load_collisions(&path, &m.chain).map(|(links, warnings)| (m, links, warnings))
    };
    for bad in ["0 0 0", "1 1 0", "nan 1 1", "1 inf 1"] {
        let e = scaled(bad)
            .err()
            .unwrap_or_else(|| panic!("scale=\"{bad}\" loaded"));
        let text = e.to_string();
        for part in [
            "scale_",
            "link \"link2\" <collision> <geometry> <mesh scale>",
            "finite, nonzero",
            "fix:",
        ] {
            assert!(text.contains(part), "scale=\"{bad}\": no {part:?} in {text}");
        }
    }
    for (scale, distance) in [("1 1 1", 0.1), ("-1 1 1", 0.1), ("2 2 2", 0.05)] {
        let (m, links, warnings) = scaled(scale).unwrap();
        assert!(warnings.is_empty(), "{scale}: {warnings:?}");
        let s = Scene::new(&m, &links, &[sphere(0.05, [0.55, 0.2, 0.5])]).unwrap();
        let link2 = s.clearance(&m, &[0.0, 0.0]).unwrap();
        assert!((link2.distance - distance).abs() < 1e-9, "{scale}: {link2:?}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A mesh collision is its convex hull when the file can be read (an ASCII
/// STL cube of edge 0.1 m here: distance to a sphere by hand) and a warning
/// naming the file when it cannot.
#[test]
fn meshes_are_convex_hulls_or_named_warnings() {
    let dir = std::env::temp_dir().join(format!("tsm-mesh-{}", std::process::id()));
    std::fs::create_dir_all(dir.join("meshes")).unwrap();
    std::fs::write(dir.join("meshes/cube.stl"), cube_stl()).unwrap();
    let urdf = std::fs::read_to_string("robots/scara.urdf").unwrap().replacen(
        "<box size=\"0.3 0.05 0.04\"/>",
        "<mesh filename=\"package://meshes/cube.stl\"/></geometry></collision>\n    <collision><geometry><mesh filename=\"meshes/missing.stl\"/>",
        1,
    );
    let path = dir.join("mesh.urdf");
    std::fs::write(&path, urdf).unwrap();
    let m = Model::from_urdf(&path, None).unwrap();
    let (links, warnings) = load_collisions(&path, &m.chain).unwrap();
    assert_eq!(warnings.len(), 1, "{warnings:?}");
    assert!(warnings[0].contains("meshes/missing.stl"), "{}", warnings[0]);
    assert_eq!(links.len(), 3);
    // The cube sits at link 2's (0.15, 0, 0) (the <collision> origin): at q = 0,
    // world (0.55, 0, 0.5); a 5 cm sphere at (0.55, 0.2, 0.5) is 0.2 − 0.05 − 0.05 = 0.1 m away.
    let s = Scene::new(&m, &links, &[sphere(0.05, [0.55, 0.2, 0.5])]).unwrap();
    let d = s.distances(&m, &[0.0, 0.0]);
    let link2 = s.clearance(&m, &[0.0, 0.0]).unwrap();
    assert!((link2.distance - 0.1).abs() < 1e-9, "{link2:?} {d:?}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The Lipschitz constants behind skipping far pairs are bounds: over random
/// pairs of configurations of the SCARA (with obstacles) and of the RRP (a
/// prismatic joint between its links), no pair's distance changes by more
/// than Σ_j L_j |Δq_j|. Checked against parry's distances, not against the
/// bound's own arithmetic.
#[test]
fn pair_distances_change_no_faster_than_their_lipschitz_bound() {
    let mut rng = tsm_testbed::rng::Rng::new(7);
    let cases = [
        (
            "robots/scara.urdf",
            vec![sphere(0.05, [0.55, 0.2, 0.5]), sphere(0.1, [-0.3, -0.4, 0.45])],
        ),
        ("robots/rrp.urdf", vec![sphere(0.05, [0.3, 0.3, 0.2])]),
    ];
    for (urdf, obstacles) in cases {
        let m = Model::from_urdf(Path::new(urdf), None).unwrap();
        let (links, _) = load_collisions(Path::new(urdf), &m.chain).unwrap();
        let scene = Scene::new(&m, &links, &obstacles).unwrap();
        assert!(scene.pair_count() > 0, "{urdf}: pairs watched");
        let draw = |rng: &mut tsm_testbed::rng::Rng| -> Vec<f64> {
            m.chain
                .links
                .iter()
                .map(|l| l.joint.lower + (l.joint.upper - l.joint.lower) * rng.uniform())
                .collect()
        };
        let mut tightest = 0.0_f64;
        for _ in 0..400 {
            let q0 = draw(&mut rng);
            // Near pairs (one small step) and far ones.
            let scale = if rng.uniform() < 0.5 { 1e-3 } else { 1.0 };
            let q1: Vec<f64> = q0
                .iter()
                .zip(&m.chain.links)
                .map(|(q, l)| (q + scale * (rng.uniform() - 0.5)).clamp(l.joint.lower, l.joint.upper))
                .collect();
            let (d0, d1) = (scene.distances(&m, &q0), scene.distances(&m, &q1));
            for (k, l) in scene.lipschitz().iter().enumerate() {
                let bound: f64 = l
                    .iter()
                    .zip(q0.iter().zip(&q1))
                    .map(|(l, (a, b))| l * (a - b).abs())
                    .sum();
                let change = (d1[k] - d0[k]).abs();
                assert!(
                    change <= bound + 1e-9,
                    "{urdf}, pair {k}: |Δd| = {change} > bound {bound}"
                );
                if bound > 0.0 {
                    tightest = tightest.max(change / bound);
                }
            }
        }
        // A bound so loose that it never skips would be useless: it is within 10×.
        assert!(
            tightest > 0.1,
            "{urdf}: the bound is at least 10× loose everywhere ({tightest})"
        );
    }
}

/// A run that keeps no rows (the sweeps' and comparisons' `Discard`) skips
/// far pairs' distances, and its verdict, minimum clearance (value, pair,
/// time) and contacts are those of the run that computes every distance.
#[test]
fn skipping_far_pairs_changes_no_minimum_and_no_contact() {
    let mut contact = Scenario::load(Path::new("scenarios/stop_hold.toml")).unwrap();
    contact.duration = 0.5;
    let m = scara();
    let tip = body_poses::<f64>(&m.chain, &[0.3, 2.6]).point(2, &Vector3::new(0.29, 0.0, 0.0));
    contact.obstacles = vec![sphere(0.005, [tip.x, tip.y, tip.z])];
    let mut runs = vec![contact];
    for file in ["scenarios/obstacle_near_path.toml", "scenarios/default.toml"] {
        runs.push(Scenario::load(Path::new(file)).unwrap());
    }
    for sc in runs {
        let (setup, every, log) = closed_loop::record(&sc).unwrap();
        assert!(
            log.rows.iter().all(|r| !r.clearance.is_nan()),
            "{}: every row has its clearance",
            sc.name
        );
        let skipped = closed_loop::run_setup(&setup, &mut closed_loop::Discard, &mut |_| {}).unwrap();
        assert!(every.min_clearance.is_some(), "{}: pairs are watched", sc.name);
        assert_eq!(skipped.min_clearance, every.min_clearance, "{}", sc.name);
        assert_eq!(skipped.contacts, every.contacts, "{}", sc.name);
        assert_eq!(skipped.status, every.status, "{}", sc.name);
        // Debug text: a short run's after-2 s metrics are NaN, and NaN ≠ NaN.
        assert_eq!(
            format!("{:?}", skipped.metrics),
            format!("{:?}", every.metrics),
            "{}",
            sc.name
        );
    }
}

/// The deferred instants of `observe_limits` (module docs of `geometry`)
/// leave the result exact: on random walks of the SCARA among obstacles —
/// slow and fast, with approaches, minima, touches and long contacts — the
/// monitor that skips reports the same minimum (value, pair, time) and the
/// same contacts as the one that computes every distance, and computes
/// fewer of them.
#[test]
fn deferred_distances_change_no_minimum_and_no_contact() {
    let m = scara();
    let s = scene(
        &m,
        &[
            sphere(0.04, [0.5, 0.25, 0.5]),
            sphere(0.08, [-0.2, 0.45, 0.45]),
            sphere(0.03, [0.1, -0.6, 0.52]),
        ],
    );
    let mut rng = tsm_testbed::rng::Rng::new(11);
    let h = 1e-3;
    let (mut contacts_seen, mut computed, mut instants) = (0, 0usize, 0usize);
    for walk in 0..24 {
        let mut every = ClearanceMonitor::new(s.clone(), h, m.dof());
        let mut skipping = ClearanceMonitor::new(s.clone(), h, m.dof());
        // A smooth random motion: velocities that drift, at speeds from
        // creeping (0.05 rad/s) to fast (5 rad/s).
        let speed = 0.05 * 100f64.powf(rng.uniform());
        let mut q = [6.0 * rng.uniform() - 3.0, 5.0 * rng.uniform() - 2.5];
        let mut qd = [speed * (rng.uniform() - 0.5), speed * (rng.uniform() - 0.5)];
        for k in 0..3000 {
            let t = k as f64 * h;
            every.observe(&m, t, &q);
            skipping.observe_limits(&m, t, &q);
            for j in 0..2 {
                qd[j] += speed * 20.0 * h * (rng.uniform() - 0.5);
                q[j] += qd[j] * h;
            }
        }
        skipping.settle(&m);
        computed += skipping.distances_computed();
        instants += every.distances_computed();
        let (c_every, min_every) = every.finish(&m);
        let (c_skip, min_skip) = skipping.finish(&m);
        assert_eq!(min_skip, min_every, "walk {walk}: the minimum");
        assert_eq!(c_skip, c_every, "walk {walk}: the contacts");
        contacts_seen += c_every.len();
    }
    assert!(contacts_seen > 0, "the walks touch the obstacles");
    assert!(
        computed < instants,
        "skipping computes fewer distances ({computed} of {instants})"
    );
}

/// Obstacles beside a robot whose moving links have no `<collision>` shape
/// (robots/vertical_2r.urdf) would be watched by nothing: the setup refuses
/// them with the fix instead of running with clearance silently unchecked.
/// Without obstacles the same scenario runs.
#[test]
fn obstacles_beside_a_robot_without_shapes_are_refused() {
    let mut sc = Scenario::load(Path::new("scenarios/generalization/vertical_circle_1x.toml")).unwrap();
    assert!(Setup::new(&sc).is_ok());
    sc.obstacles.push(sphere(0.05, [0.55, 0.0, 0.75]));
    let err = Setup::new(&sc).err().expect("refused");
    assert_eq!(err.field, "obstacles");
    assert!(err.problem.contains("no <collision> shape"), "{}", err.problem);
    assert!(err.fix.contains("<collision>"), "{}", err.fix);
}

/// The same refusal where the moving links' shapes are meshes that cannot be
/// read names those meshes as the cause (it said only "no <collision>
/// shape" and "add <collision> elements", to a URDF that had them).
#[test]
fn obstacles_beside_unreadable_meshes_name_the_meshes() {
    let dir = std::env::temp_dir().join(format!("tsm-unreadable-mesh-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let urdf = std::fs::read_to_string("robots/scara.urdf")
        .unwrap()
        .replace(
            "<box size=\"0.3 0.05 0.04\"/>",
            "<mesh filename=\"missing.stl\"/>",
        )
        .replace(
            "<box size=\"0.4 0.06 0.05\"/>",
            "<mesh filename=\"missing.stl\"/>",
        );
    assert_eq!(
        urdf.matches("missing.stl").count(),
        2,
        "both links' boxes became meshes"
    );
    let path = dir.join("scara_meshes.urdf");
    std::fs::write(&path, urdf).unwrap();
    let mut sc = Scenario::load(Path::new("scenarios/default.toml")).unwrap();
    sc.plant.urdf = path;
    sc.obstacles.push(sphere(0.05, [0.6, -0.3, 0.0]));
    let err = Setup::new(&sc).err().expect("refused");
    assert_eq!(err.field, "obstacles");
    assert!(
        err.problem.contains("missing.stl") && err.problem.contains("cannot be read"),
        "{}",
        err.problem
    );
    assert!(err.fix.contains("make the meshes readable"), "{}", err.fix);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `package://PKG/…` resolves as in a ROS package without ROS: the URDF in
/// PKG/urdf/ finds PKG/meshes/ (it was joined onto the URDF's own
/// directory, PKG/urdf/PKG/meshes/, which no layout has, and every mesh was
/// dropped with a warning).
#[test]
fn package_mesh_paths_resolve_in_a_ros_package_layout() {
    let ws = std::env::temp_dir().join(format!("tsm-ros-{}", std::process::id()));
    let pkg = ws.join("src/my_arm_description");
    std::fs::create_dir_all(pkg.join("urdf")).unwrap();
    std::fs::create_dir_all(pkg.join("meshes")).unwrap();
    let stl = "solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 0.02 0 0\nvertex 0 0.02 0\nendloop\nendfacet\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0.02\nvertex 0.02 0 0\nvertex 0 0.02 0\nendloop\nendfacet\nendsolid t\n";
    std::fs::write(pkg.join("meshes/box.stl"), stl).unwrap();
    let urdf_dir = pkg.join("urdf");
    let found = tsm_testbed::model::urdf::mesh_path(&urdf_dir, "package://my_arm_description/meshes/box.stl");
    assert_eq!(found, pkg.join("meshes/box.stl"));
    // From a workspace directory, src/PKG is found too.
    let from_ws =
        tsm_testbed::model::urdf::mesh_path(&ws.join("src"), "package://my_arm_description/meshes/box.stl");
    assert_eq!(from_ws, pkg.join("meshes/box.stl"));
    // The whole load: the mesh is a collision shape, no warning.
    let urdf = std::fs::read_to_string("robots/scara.urdf").unwrap().replacen(
        "<box size=\"0.3 0.05 0.04\"/>",
        "<mesh filename=\"package://my_arm_description/meshes/box.stl\"/>",
        1,
    );
    let path = urdf_dir.join("arm.urdf");
    std::fs::write(&path, urdf).unwrap();
    let m = Model::from_urdf(&path, None).unwrap();
    let (_, warnings) = load_collisions(&path, &m.chain).unwrap();
    assert!(warnings.is_empty(), "{warnings:?}");
    std::fs::remove_dir_all(&ws).unwrap();
}

/// QA: two of the robot's own links whose `<collision>` shapes meet along
/// the path were refused as the scenario's `obstacles` ("move the obstacle
/// or the path"), in a scenario without obstacles. It is the URDF's
/// geometry: the error names the URDF, the pair, and both ways out. Here
/// link 2's shape is a 1 m sphere, which holds the base's column (0.45 m
/// high, 0.4 m from the elbow at most) at every pose.
#[test]
fn the_arms_own_links_meeting_are_the_urdfs_error_not_the_obstacles() {
    let dir = std::env::temp_dir().join(format!("tsm-self-collision-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let urdf = std::fs::read_to_string("robots/scara.urdf")
        .unwrap()
        .replace("<box size=\"0.3 0.05 0.04\"/>", "<sphere radius=\"1.0\"/>");
    assert!(urdf.contains("radius=\"1.0\""));
    let path = dir.join("scara_fat_link2.urdf");
    std::fs::write(&path, urdf).unwrap();
    let mut sc = Scenario::load(Path::new("scenarios/default.toml")).unwrap();
    assert!(sc.obstacles.is_empty());
    sc.plant.urdf = path.clone();
    let e = Setup::new(&sc).err().expect("refused");
    let text = e.to_string();
    assert_eq!(e.field, "<collision> shapes", "{text}");
    assert!(
        text.contains(path.to_str().unwrap())
            && text.contains("base_link vs link2")
            && text.contains("the arm's own links")
            && e.fix.contains("shrink or move them")
            && !text.contains("obstacle"),
        "{text}"
    );
    // An obstacle on the path stays the scenario's.
    let sc = Scenario::load(Path::new("scenarios/fixture_on_path.toml")).unwrap();
    assert_eq!(Setup::new(&sc).err().expect("refused").field, "obstacles");
    std::fs::remove_dir_all(&dir).unwrap();
}
