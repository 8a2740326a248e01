//! A robot's reachable workspace, and the default path in it (issue 12 item
//! 3): what `tsm-testbed --urdf ANY.urdf` runs when the robot is not the one
//! `scenarios/default.toml` was written for.
//!
//! ```text
//!   Model ──joint samples inside the limits──▶ tool positions ──▶ reach band [ρ_lo, ρ_hi]
//!        ──▶ circle at mid-reach (radius (ρ_hi − ρ_lo)/6), z held ──▶ IK along it, within the limits
//! ```
//!
//! The reach ρ is the distance of the tool point from the first moving
//! joint's origin in the task plane (the first two task coordinates: x, y
//! for a SCARA and for a 3-D task, x, z for an arm turning about y). Its 5th
//! and 95th percentiles over seeded joint samples (each joint inside its
//! limits, shrunk by [`LIMIT_MARGIN`] of its range on both sides) give the
//! band — of the widest run of reaches without a gap, where the reach is
//! two bands with a hole between (an arm whose shoulder sits off its first
//! axis reaches in front and back over its base: `widest_band`); the
//! circle's centre sits at (ρ_lo + ρ_hi)/2 and its radius is a
//! sixth of the band, so the circle stays a third of the band from either
//! edge (robots/rrp.urdf: band 0.32…0.70 m, radius 6.3 cm about 0.51 m). For
//! a 3-D task the third coordinate is held at the median tool height, and
//! only samples near that height count for the band. The centre's direction is the median direction of the
//! mid-reach samples, then directions turned from it by ±30°, ±60°, …, at
//! half the radius too, then centres at 60, 40, 70 and 30 % across the band;
//! the first circle whose every point the IK reaches inside the joint limits
//! (from one of the samples nearest its start, by the run set-up's own
//! continuation over the run) is the path.

use crate::error::{Error, Result};
use crate::model::{Model, kinematics};
use crate::rng::Rng;
use crate::scenario::Scenario;
use crate::sim::closed_loop::follow_path;
use crate::trajectory::Trajectory;
use nalgebra::{DVector, Vector3};
use std::f64::consts::PI;
use std::path::Path;

/// Fraction of each joint's range kept clear at both ends.
pub const LIMIT_MARGIN: f64 = 0.05;
/// Joint-space samples of the workspace (seeded, so the path is reproducible).
const SAMPLES: usize = 4000;

/// A joint sample and the tool position there (task coordinates, m).
type Sample = (Vec<f64>, DVector<f64>);

/// The default path of a robot and how it was found.
#[derive(Debug, Clone, PartialEq)]
pub struct DefaultPath {
    /// The path p_d(t) found for the robot (m, world frame).
    pub trajectory: Trajectory,
    /// An IK seed at the path's start (elbow branch of the checked path).
    pub q_seed: Vec<f64>,
    /// One line for the terminal: which path, and why.
    pub description: String,
}

/// The joint box the samples are drawn from: each joint's limits shrunk by
/// [`LIMIT_MARGIN`] (a revolute joint without finite limits: ±π).
fn joint_box(model: &Model) -> Vec<(f64, f64)> {
    model.chain.joint_box(LIMIT_MARGIN)
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    sorted[((sorted.len() - 1) as f64 * p).round() as usize]
}

/// A gap between consecutive sorted reaches wider than this share of their
/// whole range splits them into separate bands.
const REACH_GAP: f64 = 0.03;

/// The widest run of `sorted` reaches without a gap of more than
/// [`REACH_GAP`] of their range: the annulus a circle can go round. One run
/// for an arm whose reach is one annulus about its first joint (a SCARA,
/// `rrp.urdf`); two for an arm whose shoulder sits off that axis with a
/// forearm longer than its upper arm, which reaches a band in front and a
/// band back over its base with a hole between (their common percentiles
/// would put the circle in the hole).
fn widest_band(sorted: &[f64]) -> &[f64] {
    let n = sorted.len();
    let gap = REACH_GAP * (sorted[n - 1] - sorted[0]);
    let mut runs = Vec::new();
    let mut start = 0;
    for i in 1..=n {
        if i == n || sorted[i] - sorted[i - 1] > gap {
            runs.push((start, i));
            start = i;
        }
    }
    let width = |&(a, b): &(usize, usize)| sorted[b - 1] - sorted[a];
    runs.into_iter()
        .filter(|(a, b)| b - a >= MIN_BAND_SAMPLES)
        .max_by(|x, y| width(x).total_cmp(&width(y)))
        .map_or(sorted, |(a, b)| &sorted[a..b])
}

/// Samples a band needs to count (its percentiles are taken).
const MIN_BAND_SAMPLES: usize = 20;

/// The measured workspace: where the reach is measured from, the held
/// height, the samples at that height, their reach band and the median
/// direction of those at mid-reach.
struct Reach {
    /// The first moving joint's origin in the first two task coordinates
    /// (the task plane of a 2-D task, x and y of a 3-D one; m).
    base: [f64; 2],
    /// The held height of a 3-D task (m).
    z_hold: Option<f64>,
    /// The samples at the held height (all of them for a 2-D task).
    near: Vec<Sample>,
    /// 5th and 95th percentiles of the horizontal reach (m).
    lo: f64,
    hi: f64,
    /// Median direction of the samples within a sixth of the band of mid-reach (rad).
    heading: f64,
}

impl Reach {
    fn of(model: &Model) -> std::result::Result<Reach, String> {
        let bx = joint_box(model);
        let origin: Vector3<f64> = kinematics::body_poses(&model.chain, &vec![0.0; bx.len()]).pos[1];
        let base = [origin[model.task_axes[0]], origin[model.task_axes[1]]];
        // Seeded samples of the joint box and their tool positions.
        let mut rng = Rng::new(0x5eed);
        let samples: Vec<Sample> = (0..SAMPLES)
            .map(|_| {
                let q: Vec<f64> = bx.iter().map(|&(lo, hi)| rng.range(lo, hi)).collect();
                let p = model.task_position(&q);
                (q, p)
            })
            .collect();
        // The held height (3-D task) and the samples near it.
        let (z_hold, near) = if model.task_dim() == 3 {
            let mut z: Vec<f64> = samples.iter().map(|(_, p)| p[2]).collect();
            z.sort_by(f64::total_cmp);
            let (z_mid, z_span) = (percentile(&z, 0.5), percentile(&z, 0.95) - percentile(&z, 0.05));
            let slab = 0.1 * z_span.max(1e-3);
            let near = samples
                .into_iter()
                .filter(|(_, p)| (p[2] - z_mid).abs() <= slab)
                .collect();
            (Some(z_mid), near)
        } else {
            (None, samples)
        };
        let reach = |p: &DVector<f64>| (p[0] - base[0]).hypot(p[1] - base[1]);
        let mut rho: Vec<f64> = near.iter().map(|(_, p)| reach(p)).collect();
        rho.sort_by(f64::total_cmp);
        if rho.len() < MIN_BAND_SAMPLES {
            return Err("too few joint samples reach the held height to measure the workspace".into());
        }
        let rho = widest_band(&rho);
        let (lo, hi) = (percentile(rho, 0.05), percentile(rho, 0.95));
        let (mid, radius) = (0.5 * (lo + hi), (hi - lo) / 6.0);
        let mut angles: Vec<f64> = near
            .iter()
            .filter(|(_, p)| (reach(p) - mid).abs() <= radius)
            .map(|(_, p)| (p[1] - base[1]).atan2(p[0] - base[0]))
            .collect();
        angles.sort_by(f64::total_cmp);
        let heading = if angles.is_empty() {
            0.0
        } else {
            percentile(&angles, 0.5)
        };
        Ok(Reach {
            base,
            z_hold,
            near,
            lo,
            hi,
            heading,
        })
    }
}

/// The smallest radius (m) of a default circle: 1 mm (`default_circle`).
pub const MIN_RADIUS: f64 = 1e-3;

/// A circle of period `period` (s) at mid-reach of `model`'s workspace,
/// every point of which is reachable inside the joint limits.
pub fn default_circle(model: &Model, period: f64, duration: f64) -> Result<DefaultPath> {
    let unreachable = |why: String| {
        Error::new(
            "default path",
            format!("robot \"{}\": {why}", model.chain.name),
            "give a scenario whose path suits this robot: --scenario FILE (scenarios/rrp.toml is one for a 3-joint arm)",
        )
    };
    model.check_task_rank()?;
    let w = Reach::of(model).map_err(unreachable)?;
    let (lo, hi) = (w.lo, w.hi);
    let (mid, radius) = (0.5 * (lo + hi), (hi - lo) / 6.0);
    // "horizontal reach" for a SCARA-like plane (and the x, y of a 3-D task).
    let axes = model.task_axis_names();
    let plane = if axes[..2] == ["x", "y"] {
        "horizontal reach".to_string()
    } else {
        format!("reach in the {}-{} plane", axes[0], axes[1])
    };
    if radius.is_nan() || radius <= MIN_RADIUS {
        // A smaller circle would fit, but not the default conditions: the
        // run's error levels (1e-3 … 1e-5 m) are absolute, and the largest
        // would not be small against the path.
        return Err(unreachable(format!(
            "its {plane} spans only {lo:.4}…{hi:.4} m: a sixth of it, {radius:.2e} m, is below the 1 mm smallest circle of the default conditions (the run's error levels, 1e-3 to 1e-5 m, are absolute and would not be small against a smaller path)"
        )));
    }
    // The median direction first, then turned by ±30°, ±60°, …; at
    // mid-reach first, then nearer either edge of the band: the band is
    // measured from the first joint's axis, and an arm whose shoulder sits
    // off that axis reaches the middle of it only with its elbow near a
    // limit (a 3R arm reaching forward, or back over its base).
    let turns = [0.0, 1.0, -1.0, 2.0, -2.0, 3.0, -3.0, 4.0, -4.0, 5.0, -5.0, 6.0];
    for at in [0.5, 0.6, 0.4, 0.7, 0.3] {
        let centre_reach = lo + at * (hi - lo);
        for r in [radius, 0.5 * radius] {
            if let Some(found) = circle_at(model, &w, centre_reach, r, period, duration, &turns) {
                let (trajectory, q_seed, center) = found;
                let z_text = w
                    .z_hold
                    .map_or(String::new(), |z| format!(", z held at {z:.4} m"));
                let centre: Vec<String> = center.iter().map(|c| format!("{c:.4}")).collect();
                let position = if at == 0.5 {
                    format!("mid-reach {mid:.4} m")
                } else {
                    format!(
                        "reach {centre_reach:.4} m ({:.0} % across; mid-reach {mid:.4} m has none)",
                        100.0 * at
                    )
                };
                // Say so where the sixth of the band did not fit and half of
                // it is the radius.
                let halved = if r < radius {
                    " (half a sixth of the band: the full sixth did not fit)"
                } else {
                    ""
                };
                let description = format!(
                    "no --scenario: default conditions on a circle in robot \"{}\"'s own workspace — centre ({}) m at {position} of its {plane} {lo:.4}…{hi:.4} m, radius {r:.4} m{halved}, one turn in {period} s{z_text}",
                    model.chain.name,
                    centre.join(", "),
                );
                return Ok(DefaultPath {
                    trajectory,
                    q_seed,
                    description,
                });
            }
        }
    }
    Err(unreachable(format!(
        "no circle of radius {radius:.4} m or half of it, centred at 30–70 % of its {plane} {lo:.4}…{hi:.4} m, is reachable inside the joint limits in any of 12 directions"
    )))
}

/// The first circle of radius `r` centred at reach `centre_reach` from the
/// first joint's axis, in one of the directions `turns` × 30° from the
/// workspace's heading, that the IK follows inside the limits: (the path,
/// its IK seed at the start, its centre).
fn circle_at(
    model: &Model,
    w: &Reach,
    centre_reach: f64,
    r: f64,
    period: f64,
    duration: f64,
    turns: &[f64],
) -> Option<(Trajectory, Vec<f64>, Vec<f64>)> {
    turns.iter().find_map(|&k| {
        let theta = w.heading + k * PI / 6.0;
        let mut center = vec![
            w.base[0] + centre_reach * theta.cos(),
            w.base[1] + centre_reach * theta.sin(),
        ];
        center.extend(w.z_hold);
        let trajectory = Trajectory::Circle {
            center: center.clone(),
            radius: r,
            period,
            phase: 0.0,
        };
        let q_seed = reachable(model, &trajectory, duration, &w.near)?;
        Some((trajectory, q_seed, center))
    })
}

/// Joint samples nearest the path's start tried as IK seeds, nearest first:
/// an arm reaches most points on several branches (elbow up or down, a
/// shoulder leaning back over the base), and the one the nearest sample is
/// on may run into a limit along the circle where another does not.
const SEEDS: usize = 8;

/// Smallest ratio σ_min(J) / σ_max(J) of the task Jacobian accepted along
/// a default circle. A circle that passes near a singular configuration (the
/// first joint's axis of a wall-mounted arm, 1 mm away) is reachable, but
/// its bounds degenerate (ρ → 1) and the run tracks to millimetres where
/// the next candidate tracks to micrometres: the chooser moves on.
pub const MIN_CONDITIONING: f64 = 0.02;

/// Whether J at every configuration of `path` has σ_min / σ_max of at least
/// [`MIN_CONDITIONING`].
fn well_conditioned(model: &Model, path: &[DVector<f64>]) -> bool {
    path.iter().all(|q| {
        let sv = model.task_jacobian(q.as_slice()).singular_values();
        let (lo, hi) = sv
            .iter()
            .fold((f64::INFINITY, 0.0f64), |(lo, hi), &v| (lo.min(v), hi.max(v)));
        hi > 0.0 && lo / hi >= MIN_CONDITIONING
    })
}

/// The IK seed at the start if the set-up's own IK continuation of the
/// path over the run (`closed_loop::follow_path`: the same times, each from
/// the previous solution) stays inside the limits shrunk by
/// [`LIMIT_MARGIN`], from one of the [`SEEDS`] samples nearest its start,
/// and J stays away from singular along it ([`MIN_CONDITIONING`]).
/// The same continuation, so the path chosen here is one the run's set-up
/// accepts (with a coarser one of its own, a circle passed here and was
/// refused there on a branch the finer steps took).
fn reachable(model: &Model, trajectory: &Trajectory, duration: f64, samples: &[Sample]) -> Option<Vec<f64>> {
    let start = trajectory.at(0.0).p;
    let mut by_distance: Vec<(f64, &Sample)> = samples.iter().map(|s| ((&s.1 - &start).norm(), s)).collect();
    by_distance.sort_by(|a, b| a.0.total_cmp(&b.0));
    let bx = joint_box(model);
    let inside = |q: &DVector<f64>| q.iter().zip(&bx).all(|(v, (lo, hi))| *v >= *lo && *v <= *hi);
    by_distance.iter().take(SEEDS).find_map(|(_, s)| {
        let path = follow_path(model, trajectory, duration, &s.0).ok()?;
        (path.iter().all(inside) && well_conditioned(model, &path)).then(|| path[0].iter().copied().collect())
    })
}

/// Turn `sc` (the default scenario) into its conditions on the robot of
/// `urdf`: the same plant, mismatch, controller, bounds and duration, the
/// circle of [`default_circle`] with the default's period, its initial offset
/// with 0 in z for a 3-D task (scaled by the circles' radii where the new one
/// is smaller), the IK seed of the checked path, and the name
/// `<default>_<robot>` (so `out/default/` stays the SCARA's). Returns the
/// line that says which path was chosen.
pub fn adapt_default(sc: &mut Scenario, urdf: &Path) -> Result<String> {
    let model = Model::from_urdf(urdf, sc.plant.tool.as_deref())?;
    let (period, default_radius) = match sc.trajectory {
        Trajectory::Circle { period, radius, .. } => (period, radius),
        _ => (4.0, f64::INFINITY),
    };
    let mut path = default_circle(&model, period, sc.duration)?;
    let m = model.task_dim();
    // The start offset is the default's where the robot's circle is at least
    // the default's size; on a smaller robot it shrinks with the circle, so
    // the start stays as far off the path relative to it (a 4 cm arm is not
    // started 3.6 cm away).
    let radius = match path.trajectory {
        Trajectory::Circle { radius, .. } => radius,
        _ => default_radius,
    };
    let shrink = (radius / default_radius).min(1.0);
    sc.plant.urdf = urdf.to_path_buf();
    sc.model.urdf = None;
    sc.trajectory = path.trajectory.clone();
    sc.initial.q_seed = Some(path.q_seed.clone());
    if let Some(off) = &mut sc.initial.task_offset {
        off.resize(m, 0.0);
        for x in off.iter_mut() {
            *x *= shrink;
        }
        let shown: Vec<String> = off.iter().map(|x| format!("{x:.4}")).collect();
        // Every robot's description says where its run starts.
        path.description += &if shrink < 1.0 {
            format!(
                ", start offset ({}) m (the default's, scaled by {shrink:.3} with the circle)",
                shown.join(", ")
            )
        } else {
            format!(", start offset ({}) m (the default's)", shown.join(", "))
        };
    }
    sc.initial.q = None;
    sc.initial.qd = None;
    sc.bounds.region_lower = None;
    sc.bounds.region_upper = None;
    // The robot's name comes from its URDF, written for other tools: made
    // into one path component, so the output directory stays in out/.
    sc.name = format!(
        "{}_{}",
        sc.name,
        crate::scenario::output_name_from(&model.chain.name)
    );
    sc.description = format!("{} — on robot \"{}\"", path.description, model.chain.name);
    Ok(path.description)
}
