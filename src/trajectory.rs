//! Desired task-space paths p_d(t) ∈ Rᵐ (m = 2 or 3) with exact analytic
//! derivatives ṗ_d, p̈_d, p⃛_d.
//!
//! The control law of DESIGN §4 needs p_d ∈ C³ (paper eq. 2) and feeds p⃛_d
//! forward (`u = p⃛_d + w − γ s/‖s‖`), so every path here is C³ in t and its
//! first three derivatives are closed-form — no finite differences.
//!
//! Units: positions in metres, times in seconds, angles (phases) in radians.
//!
//! | kind             | path                                                        |
//! |------------------|-------------------------------------------------------------|
//! | `circle`         | constant-speed circle in the plane of task axes 0 and 1     |
//! | `lemniscate`     | constant-phase-rate figure eight of Gerono, same plane       |
//! | `point_to_point` | rest-to-rest line p0 → p1 over `duration` (septic law)      |
//! | `stretch_line`   | p0 → p1 → p0 over `duration`, `repeat` times (singular path) |
//! | `hold`           | a constant point (regulation)                               |
//!
//! The rest-to-rest legs use the septic time law
//! `s(τ) = 35τ⁴ − 84τ⁵ + 70τ⁶ − 20τ⁷`, whose velocity, acceleration and jerk
//! vanish at τ = 0 and τ = 1, so a path held at rest before and after a leg is
//! C³ across the leg's ends (its fourth derivative jumps there; nothing in the
//! controller needs it).
//!
//! A scenario's `[trajectory]` table deserializes straight into
//! [`Trajectory`]; call [`Trajectory::validate`] before [`Trajectory::at`].
//!
//! ```toml
//! [trajectory]
//! kind = "circle"
//! center = [0.35, 0.2]   # m
//! radius = 0.1           # m
//! period = 4.0           # s
//! phase = 0.0            # rad, optional (default 0)
//! ```

use std::f64::consts::TAU;

use nalgebra::DVector;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// The desired task-space motion at one instant (m-vectors, DESIGN §1–§4).
#[derive(Debug, Clone, PartialEq)]
pub struct TaskReference {
    /// Position p_d (m).
    pub p: DVector<f64>,
    /// Velocity ṗ_d (m/s).
    pub v: DVector<f64>,
    /// Acceleration p̈_d (m/s²).
    pub a: DVector<f64>,
    /// Jerk p⃛_d (m/s³).
    pub j: DVector<f64>,
}

impl TaskReference {
    /// Overwrite with `other` (same m), in place: no allocation.
    pub fn copy_from(&mut self, other: &TaskReference) {
        self.p.copy_from(&other.p);
        self.v.copy_from(&other.v);
        self.a.copy_from(&other.a);
        self.j.copy_from(&other.j);
    }

    /// At rest at `p`: zero velocity, acceleration and jerk.
    pub fn at_rest(p: DVector<f64>) -> Self {
        let m = p.len();
        TaskReference {
            p,
            v: DVector::zeros(m),
            a: DVector::zeros(m),
            j: DVector::zeros(m),
        }
    }

    /// Task dimension m.
    pub fn dim(&self) -> usize {
        self.p.len()
    }
}

/// A desired task-space path p_d(t). Vectors are plain `Vec<f64>` so that the
/// scenario's `[trajectory]` table maps onto the variants one to one (`kind`
/// selects the variant; unknown keys are errors).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Trajectory {
    /// Circle of `radius` about `center`, in the plane of task axes 0 and 1,
    /// at constant angular speed: φ(t) = phase + 2π t / period,
    /// p_d = center + radius (cos φ, sin φ [, 0]). Counter-clockwise.
    /// A third task coordinate (m = 3) stays at `center[2]`.
    Circle {
        /// Centre (m), 2 or 3 entries.
        center: Vec<f64>,
        /// Radius r (m), > 0.
        radius: f64,
        /// Time of one revolution T (s), > 0.
        period: f64,
        /// Phase φ0 at t = 0 (rad); default 0 (start at center + (r, 0)).
        #[serde(default)]
        phase: f64,
    },
    /// Lemniscate (figure eight) of Gerono about `center`, in the plane of
    /// task axes 0 and 1: with φ(t) = phase + 2π t / period,
    /// p_d = center + a (sin φ, sin φ cos φ [, 0]), a = `half_width`.
    /// It spans ±a along axis 0 and ±a/2 along axis 1 and passes through the
    /// centre twice per period.
    Lemniscate {
        /// Centre, the crossing point (m), 2 or 3 entries.
        center: Vec<f64>,
        /// Half width a (m), > 0.
        half_width: f64,
        /// Time of one full figure eight (s), > 0.
        period: f64,
        /// Phase φ0 at t = 0 (rad); default 0 (start at the centre).
        #[serde(default)]
        phase: f64,
    },
    /// Rest-to-rest straight line from `p0` to `p1` over `duration` with the
    /// septic time law; at `p0` for t < 0 and at `p1` for t > duration.
    PointToPoint {
        /// Start point (m), 2 or 3 entries.
        p0: Vec<f64>,
        /// End point (m), same length as `p0`.
        p1: Vec<f64>,
        /// Duration D of the motion (s), > 0.
        duration: f64,
    },
    /// Straight line out from `p0` to `p1` and back: septic rest-to-rest legs
    /// p0 → p1 over duration/2 and p1 → p0 over duration/2, the cycle done
    /// `repeat` times; at `p0` before t = 0 and after `repeat · duration`.
    /// With p1 near full stretch of a 2R arm, det J → 0 at p1 (DESIGN §5,
    /// singular-path scenario).
    StretchLine {
        /// Inner point, start and end of each cycle (m), 2 or 3 entries.
        p0: Vec<f64>,
        /// Outer turning point (m), same length as `p0`.
        p1: Vec<f64>,
        /// Duration of one out-and-back cycle (s), > 0.
        duration: f64,
        /// Number of cycles, ≥ 1; default 1.
        #[serde(default = "one_cycle")]
        repeat: u32,
    },
    /// A constant point (set-point regulation).
    Hold {
        /// The point (m), 2 or 3 entries.
        point: Vec<f64>,
    },
}

fn one_cycle() -> u32 {
    1
}

/// The septic rest-to-rest time law and its first three derivatives with
/// respect to τ, `[s, s', s'', s''']`, with τ clamped to [0, 1]:
///
/// ```text
/// s    = 35τ⁴ − 84τ⁵ + 70τ⁶ − 20τ⁷
/// s'   = 140 τ³ (1 − τ)³
/// s''  = 420 τ² (1 − τ)² (1 − 2τ)
/// s''' = 840 τ (1 − τ) (1 − 5τ + 5τ²)
/// ```
///
/// s(0) = 0, s(1) = 1 and s', s'', s''' vanish at both ends (and outside
/// [0, 1]). Peak magnitudes: |s'| ≤ 35/16, |s''| ≤ 7.52, |s'''| ≤ 52.5.
pub fn septic(tau: f64) -> [f64; 4] {
    let t = tau.clamp(0.0, 1.0);
    let u = t * (1.0 - t); // τ(1 − τ)
    let s = t * t * t * t * (35.0 + t * (-84.0 + t * (70.0 - 20.0 * t)));
    let s1 = 140.0 * u * u * u;
    let s2 = 420.0 * u * u * (1.0 - 2.0 * t);
    let s3 = 840.0 * u * (1.0 - 5.0 * u);
    [s, s1, s2, s3]
}

/// A septic rest-to-rest leg from `a` to `b` lasting `d` seconds, at time
/// `t` since the leg's start, into `r`: p = a + (b − a) s(t/d), and the chain
/// rule gives the k-th time derivative (b − a) s⁽ᵏ⁾(t/d) / dᵏ.
fn septic_leg_into(a: &[f64], b: &[f64], d: f64, t: f64, r: &mut TaskReference) {
    assert_eq!(
        a.len(),
        b.len(),
        "trajectory end points differ in length (Trajectory::validate reports this)"
    );
    let [s, s1, s2, s3] = septic(t / d);
    let (cv, ca, cj) = (s1 / d, s2 / (d * d), s3 / (d * d * d));
    for (i, (&a, &b)) in a.iter().zip(b).enumerate() {
        let delta = b - a;
        r.p[i] = a + delta * s;
        r.v[i] = delta * cv;
        r.a[i] = delta * ca;
        r.j[i] = delta * cj;
    }
}

/// `r` at rest at `p`: zero velocity, acceleration and jerk.
fn at_rest_into(p: &[f64], r: &mut TaskReference) {
    r.p.copy_from_slice(p);
    r.v.fill(0.0);
    r.a.fill(0.0);
    r.j.fill(0.0);
}

impl Trajectory {
    /// p_d, ṗ_d, p̈_d, p⃛_d at time `t` (s). Defined for every real t
    /// (rest-to-rest kinds are at rest outside their motion).
    ///
    /// # Panics
    /// If `p0` and `p1` differ in length, which [`Trajectory::validate`]
    /// reports as an error; validate first.
    pub fn at(&self, t: f64) -> TaskReference {
        let mut r = TaskReference::at_rest(DVector::zeros(self.dim()));
        self.at_into(t, &mut r);
        r
    }

    /// [`Trajectory::at`] into `r` (its vectors sized m), allocation-free.
    ///
    /// # Panics
    /// As [`Trajectory::at`], and if `r` is not of the task dimension.
    pub fn at_into(&self, t: f64, r: &mut TaskReference) {
        match self {
            Trajectory::Circle {
                center,
                radius,
                period,
                phase,
            } => {
                // φ = φ0 + ω t; p = c + r (cos φ, sin φ); each derivative
                // multiplies by ω and advances the phase by π/2.
                let w = TAU / period;
                let (sn, cs) = (phase + w * t).sin_cos();
                at_rest_into(center, r);
                let (rw, rw2, rw3) = (radius * w, radius * w * w, radius * w * w * w);
                r.p[0] += radius * cs;
                r.p[1] += radius * sn;
                r.v[0] = -rw * sn;
                r.v[1] = rw * cs;
                r.a[0] = -rw2 * cs;
                r.a[1] = -rw2 * sn;
                r.j[0] = rw3 * sn;
                r.j[1] = -rw3 * cs;
            }
            Trajectory::Lemniscate {
                center,
                half_width,
                period,
                phase,
            } => {
                // x = a sin φ, y = a sin φ cos φ = (a/2) sin 2φ.
                let (a, w) = (*half_width, TAU / period);
                let phi = phase + w * t;
                let (s1, c1) = phi.sin_cos();
                let (s2, c2) = (2.0 * phi).sin_cos();
                let (aw, aw2, aw3) = (a * w, a * w * w, a * w * w * w);
                at_rest_into(center, r);
                r.p[0] += a * s1;
                r.p[1] += 0.5 * a * s2;
                r.v[0] = aw * c1;
                r.v[1] = aw * c2;
                r.a[0] = -aw2 * s1;
                r.a[1] = -2.0 * aw2 * s2;
                r.j[0] = -aw3 * c1;
                r.j[1] = -4.0 * aw3 * c2;
            }
            Trajectory::PointToPoint { p0, p1, duration } => septic_leg_into(p0, p1, *duration, t, r),
            Trajectory::StretchLine {
                p0,
                p1,
                duration,
                repeat,
            } => {
                let d = *duration;
                if t <= 0.0 || t >= d * f64::from(*repeat) {
                    return at_rest_into(p0, r);
                }
                // Time into the current cycle; out for the first half, back
                // for the second.
                let local = t - (t / d).floor() * d;
                let half = 0.5 * d;
                if local < half {
                    septic_leg_into(p0, p1, half, local, r)
                } else {
                    septic_leg_into(p1, p0, half, local - half, r)
                }
            }
            Trajectory::Hold { point } => at_rest_into(point, r),
        }
    }

    /// Task dimension m (the length of the centre / points).
    pub fn dim(&self) -> usize {
        match self {
            Trajectory::Circle { center, .. } | Trajectory::Lemniscate { center, .. } => center.len(),
            Trajectory::PointToPoint { p0, .. } | Trajectory::StretchLine { p0, .. } => p0.len(),
            Trajectory::Hold { point } => point.len(),
        }
    }

    /// The scenario's name for this kind (`kind = "..."`).
    pub fn kind(&self) -> &'static str {
        match self {
            Trajectory::Circle { .. } => "circle",
            Trajectory::Lemniscate { .. } => "lemniscate",
            Trajectory::PointToPoint { .. } => "point_to_point",
            Trajectory::StretchLine { .. } => "stretch_line",
            Trajectory::Hold { .. } => "hold",
        }
    }

    /// The time (s) from which p_d stays constant: `duration` for
    /// point-to-point, `repeat · duration` for the stretch line, 0 for hold;
    /// `None` for the periodic kinds, which never stop.
    pub fn motion_end(&self) -> Option<f64> {
        match self {
            Trajectory::Circle { .. } | Trajectory::Lemniscate { .. } => None,
            Trajectory::PointToPoint { duration, .. } => Some(*duration),
            Trajectory::StretchLine { duration, repeat, .. } => Some(duration * f64::from(*repeat)),
            Trajectory::Hold { .. } => Some(0.0),
        }
    }

    /// Check every parameter; the error names the scenario field
    /// (`trajectory.radius`, `trajectory.p1[0]`, ...) and the fix. Then the
    /// motion itself: p_d and its first three derivatives must be finite
    /// (a period of 1e-300 s is positive, but its p̈_d overflows).
    pub fn validate(&self) -> Result<()> {
        self.validate_parameters()?;
        let mut times = vec![0.0, 1e-3];
        times.extend(self.motion_end().filter(|&t| t > 0.0).map(|t| 0.5 * t));
        for t in times {
            let r = self.at(t);
            let parts = [("p_d", &r.p), ("ṗ_d", &r.v), ("p̈_d", &r.a), ("p⃛_d", &r.j)];
            if let Some((name, _)) = parts.iter().find(|(_, x)| !x.iter().all(|c| c.is_finite())) {
                return Err(Error::new(
                    "trajectory",
                    format!(
                        "the desired motion is not finite: {name} at t = {t} s overflows double precision ({} with its parameters as given)",
                        self.kind()
                    ),
                    "give a period or duration of at least a few control periods and coordinates of a real workspace (metres)",
                ));
            }
        }
        Ok(())
    }

    fn validate_parameters(&self) -> Result<()> {
        match self {
            Trajectory::Circle {
                center,
                radius,
                period,
                phase,
            } => {
                check_point("center", center)?;
                check_positive("radius", *radius, "m", "the circle's radius, e.g. radius = 0.1")?;
                check_period(*period)?;
                check_phase(*phase)
            }
            Trajectory::Lemniscate {
                center,
                half_width,
                period,
                phase,
            } => {
                check_point("center", center)?;
                check_positive(
                    "half_width",
                    *half_width,
                    "m",
                    "half the figure eight's extent along task axis 0, e.g. half_width = 0.1",
                )?;
                check_period(*period)?;
                check_phase(*phase)
            }
            Trajectory::PointToPoint { p0, p1, duration } => {
                check_points(p0, p1)?;
                check_positive(
                    "duration",
                    *duration,
                    "s",
                    "the time to move from p0 to p1, e.g. duration = 2.0",
                )
            }
            Trajectory::StretchLine {
                p0,
                p1,
                duration,
                repeat,
            } => {
                check_points(p0, p1)?;
                check_positive(
                    "duration",
                    *duration,
                    "s",
                    "the time of one p0 → p1 → p0 cycle, e.g. duration = 4.0",
                )?;
                if *repeat == 0 {
                    return Err(Error::new(
                        "trajectory.repeat",
                        "must be at least 1, got 0",
                        "give the number of out-and-back cycles, or leave it out for one",
                    ));
                }
                Ok(())
            }
            Trajectory::Hold { point } => check_point("point", point),
        }
    }

    /// Positions p_d(t_i) at `n` evenly spaced times t_i from 0 to
    /// `duration` (s) inclusive (n = 1: only t = 0). For plots and for
    /// sampling the joint region a run visits (DESIGN §3).
    pub fn samples(&self, duration: f64, n: usize) -> Vec<DVector<f64>> {
        match n {
            0 => Vec::new(),
            1 => vec![self.at(0.0).p],
            _ => (0..n)
                .map(|i| self.at(duration * i as f64 / (n - 1) as f64).p)
                .collect(),
        }
    }
}

fn field(name: &str) -> String {
    format!("trajectory.{name}")
}

/// Largest |phase| (rad): beyond it φ = phase + ω t loses ω t to rounding
/// (at 1e6 rad one ulp is 1.2e-10 rad; at 1e20, 16 000 rad: the path would
/// stand still while its derivatives move).
const MAX_PHASE: f64 = 1e6;

fn check_phase(phase: f64) -> Result<()> {
    check_finite("phase", phase, "rad")?;
    if phase.abs() > MAX_PHASE {
        return Err(Error::new(
            field("phase"),
            format!("{phase:e} rad is beyond ±{MAX_PHASE:e} rad, where the phase swallows ω t in rounding"),
            format!(
                "give the phase within one turn: phase = {} (the same point of the path)",
                phase.rem_euclid(std::f64::consts::TAU)
            ),
        ));
    }
    Ok(())
}

fn check_finite(name: &str, x: f64, unit: &str) -> Result<()> {
    if x.is_finite() {
        Ok(())
    } else {
        Err(Error::new(
            field(name),
            format!("must be a finite number ({unit}), got {x}"),
            "give a finite value",
        ))
    }
}

fn check_positive(name: &str, x: f64, unit: &str, fix: &str) -> Result<()> {
    if x.is_finite() && x > 0.0 {
        Ok(())
    } else {
        Err(Error::new(
            field(name),
            format!("must be a finite number > 0 {unit}, got {x}"),
            format!("give {fix}"),
        ))
    }
}

fn check_period(period: f64) -> Result<()> {
    check_positive(
        "period",
        period,
        "s",
        "the time of one full cycle of the path, e.g. period = 4.0",
    )
}

/// A task-space point: 2 or 3 finite coordinates.
fn check_point(name: &str, p: &[f64]) -> Result<()> {
    if !(2..=3).contains(&p.len()) {
        return Err(Error::new(
            field(name),
            format!(
                "must have 2 or 3 coordinates (the task dimension m), got {}",
                p.len()
            ),
            format!("write e.g. {name} = [0.3, 0.2] for a planar task"),
        ));
    }
    for (i, x) in p.iter().enumerate() {
        if !x.is_finite() {
            return Err(Error::new(
                format!("trajectory.{name}[{i}]"),
                format!("must be a finite number (m), got {x}"),
                "give a finite coordinate in metres",
            ));
        }
    }
    Ok(())
}

fn check_points(p0: &[f64], p1: &[f64]) -> Result<()> {
    check_point("p0", p0)?;
    check_point("p1", p1)?;
    if p0.len() != p1.len() {
        return Err(Error::new(
            field("p1"),
            format!("has {} coordinates but p0 has {}", p1.len(), p0.len()),
            "give p0 and p1 the same number of coordinates (the task dimension m)",
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Finite-difference step (s).
    const H: f64 = 1e-5;

    /// Upper bounds on the derivatives of p_d along one variant, used to
    /// bound the central-difference error (see [`fd_check`]).
    struct Bounds {
        /// m[k] ≥ sup_t ‖p_d⁽ᵏ⁾(t)‖, k = 0..=6.
        m: [f64; 7],
        /// Times where p_d⁽⁴⁾ jumps (septic leg ends); a jump is at most
        /// 2 `m[4]` in size.
        kinks: Vec<f64>,
        /// Largest |t| tested (argument rounding).
        t_max: f64,
    }

    /// Central differences of p, v, a against v, a, j at every t.
    ///
    /// For f ∈ C² with piecewise-continuous, bounded f''' the central
    /// difference (f(t+h) − f(t−h))/2h differs from f'(t) by at most
    /// h²/6 · sup‖f'''‖ (Taylor with integral remainder). Here f = p, v, a
    /// and f''' = p⁽³⁾, p⁽⁴⁾, p⁽⁵⁾. At a septic leg's ends p⁽⁴⁾ jumps, so for
    /// f = a (f'' = p⁽⁴⁾ jumps) a stencil that straddles an end has an O(h)
    /// error instead: at most h/4 · (jump of p⁽⁴⁾) ≤ h/2 · sup‖p⁽⁴⁾‖
    /// (the central difference of J (x − k)₊²/2 misses J (x − k)₊ by at most
    /// J h/4 for |x − k| < h).
    /// Rounding: evaluating f at t costs a few ulps, ≈ ε (‖f‖ + |t| ‖f'‖)
    /// per coordinate, so the difference quotient carries about
    /// ε (‖f‖ + |t| ‖f'‖)/h; allowing 4 ulps and √m ≤ 2 gives 8ε (…)/h.
    ///
    /// The tolerance is twice truncation plus rounding (plus a 4ε floor
    /// relative to ‖f'‖). It is also checked to stay below 1e-3 of the
    /// derivative's scale (it is ≈ 1e-8 of it away from the leg ends and
    /// ≤ 1.6e-4 on stencils straddling them), so a wrong factor or sign in
    /// a derivative cannot pass.
    fn fd_check(traj: &Trajectory, b: &Bounds, times: &[f64]) {
        let eps = f64::EPSILON;
        for &t in times {
            let (lo, mid, hi) = (traj.at(t - H), traj.at(t), traj.at(t + H));
            let straddles = b.kinks.iter().any(|&k| (k - t).abs() < H);
            for (k, (name, f_lo, f_hi, df)) in [
                ("v", &lo.p, &hi.p, &mid.v),
                ("a", &lo.v, &hi.v, &mid.a),
                ("j", &lo.a, &hi.a, &mid.j),
            ]
            .into_iter()
            .enumerate()
            {
                // k = 0, 1, 2: f = p⁽ᵏ⁾, f' = p⁽ᵏ⁺¹⁾, f''' = p⁽ᵏ⁺³⁾.
                let fd = (f_hi - f_lo) / (2.0 * H);
                let err = (&fd - df).norm();
                let truncation = H * H / 6.0 * b.m[k + 3]
                    + if straddles && k == 2 {
                        0.5 * H * b.m[4]
                    } else {
                        0.0
                    };
                let rounding = 8.0 * eps * (b.m[k] + b.t_max * b.m[k + 1]) / H;
                let tol = 2.0 * (truncation + rounding) + 4.0 * eps * b.m[k + 1];
                assert!(
                    tol < 1e-3 * b.m[k + 1],
                    "{} {name}: tolerance {tol:e} is not tight against scale {:e}",
                    traj.kind(),
                    b.m[k + 1]
                );
                assert!(
                    err <= tol,
                    "{} {name} at t = {t}: analytic {df:?} vs central difference {fd:?}, \
                     error {err:e} > tolerance {tol:e}",
                    traj.kind()
                );
            }
        }
    }

    /// A grid over [t0, t1] plus every kink, and points at and around each
    /// kink (inside, just past, half a step, a few steps away).
    fn times(t0: f64, t1: f64, kinks: &[f64]) -> Vec<f64> {
        let mut ts: Vec<f64> = (0..=97).map(|i| t0 + (t1 - t0) * i as f64 / 97.0).collect();
        for &k in kinks {
            for off in [0.0, 1e-9, 1e-7, 0.5 * H, H, 3.0 * H, 1e-3] {
                ts.push(k + off);
                ts.push(k - off);
            }
        }
        ts
    }

    /// sup |s⁽ᵏ⁾| for the septic law, k = 0..=6 (s⁽⁴⁾ = 840 (1−2τ)(1−10u),
    /// s⁽⁵⁾ = 840 (60u − 12), s⁽⁶⁾ = 50400 (1 − 2τ), u = τ(1−τ)), slightly
    /// rounded up.
    const SEPTIC_SUP: [f64; 7] = [1.0, 35.0 / 16.0, 7.6, 52.5, 840.0, 10080.0, 50400.0];

    fn septic_bounds(p_max: f64, delta: f64, d: f64, kinks: Vec<f64>, t_max: f64) -> Bounds {
        let mut m = [0.0; 7];
        for (k, mk) in m.iter_mut().enumerate() {
            *mk = if k == 0 {
                p_max
            } else {
                delta * SEPTIC_SUP[k] / d.powi(k as i32)
            };
        }
        Bounds { m, kinks, t_max }
    }

    fn norm(x: &[f64]) -> f64 {
        x.iter().map(|v| v * v).sum::<f64>().sqrt()
    }

    fn circle(center: Vec<f64>) -> Trajectory {
        Trajectory::Circle {
            center,
            radius: 0.12,
            period: 2.5,
            phase: 0.4,
        }
    }

    #[test]
    fn septic_boundary_values_are_exact() {
        assert_eq!(septic(0.0), [0.0, 0.0, 0.0, 0.0]);
        assert_eq!(septic(1.0), [1.0, 0.0, 0.0, 0.0]);
        // Clamped outside [0, 1]: at rest at the ends.
        assert_eq!(septic(-0.3), [0.0, 0.0, 0.0, 0.0]);
        assert_eq!(septic(7.0), [1.0, 0.0, 0.0, 0.0]);
        // Midpoint by symmetry s(τ) + s(1 − τ) = 1: s = 1/2, s' = 140/64,
        // s'' = 0, s''' = 840 · ¼ · (1 − 5/4) = −52.5.
        let [s, s1, s2, s3] = septic(0.5);
        assert!((s - 0.5).abs() < 1e-15);
        assert!((s1 - 140.0 / 64.0).abs() < 1e-14);
        assert!(s2.abs() < 1e-14);
        assert!((s3 + 52.5).abs() < 1e-13);
        // The factored derivatives agree with the expanded polynomials.
        for i in 0..=50 {
            let t = i as f64 / 50.0;
            let [s, s1, s2, s3] = septic(t);
            let poly = |c: &[f64]| c.iter().rev().fold(0.0, |acc, ci| acc * t + ci);
            assert!((s - poly(&[0., 0., 0., 0., 35., -84., 70., -20.])).abs() < 1e-13);
            assert!((s1 - poly(&[0., 0., 0., 140., -420., 420., -140.])).abs() < 1e-12);
            assert!((s2 - poly(&[0., 0., 420., -1680., 2100., -840.])).abs() < 1e-11);
            assert!((s3 - poly(&[0., 840., -5040., 8400., -4200.])).abs() < 1e-10);
            let [r, ..] = septic(1.0 - t);
            assert!((s + r - 1.0).abs() < 1e-14, "symmetry at τ = {t}");
            assert!((0.0..=1.0).contains(&s) && s1 >= 0.0, "monotone at τ = {t}");
        }
    }

    #[test]
    fn circle_derivatives_match_finite_differences() {
        for center in [vec![0.35, 0.2], vec![0.35, 0.2, 0.1]] {
            let traj = circle(center.clone());
            let w = TAU / 2.5;
            let r: f64 = 0.12;
            let mut m = [0.0; 7];
            m[0] = norm(&center) + r;
            for (k, mk) in m.iter_mut().enumerate().skip(1) {
                *mk = r * w.powi(k as i32);
            }
            let b = Bounds {
                m,
                kinks: vec![],
                t_max: 10.0,
            };
            fd_check(&traj, &b, &times(-1.0, 10.0, &[]));
        }
    }

    #[test]
    fn circle_stays_on_its_radius() {
        let center = [0.35, 0.2, -0.05];
        let traj = circle(center.to_vec());
        let (r, w) = (0.12, TAU / 2.5);
        for i in 0..400 {
            let t = -1.0 + i as f64 * 0.0371;
            let x = traj.at(t);
            let rel = &x.p - DVector::from_column_slice(&center);
            assert!((rel.norm() - r).abs() < 1e-15, "radius at t = {t}");
            assert_eq!(rel[2], 0.0, "stays in the plane z = center z");
            // Uniform circular motion: |v| = rω, v ⊥ p − c, a = −ω²(p − c),
            // j = −ω² v.
            assert!((x.v.norm() - r * w).abs() < 1e-14);
            assert!(x.v.dot(&rel).abs() < 1e-15);
            assert!((&x.a + &rel * (w * w)).norm() < 1e-14);
            assert!((&x.j + &x.v * (w * w)).norm() < 1e-13);
        }
        // Phase 0.4 at t = 0, one revolution per period.
        let p0 = traj.at(0.0).p;
        assert!((p0[0] - (0.35 + r * 0.4f64.cos())).abs() < 1e-15);
        assert!((p0[1] - (0.2 + r * 0.4f64.sin())).abs() < 1e-15);
        assert!((traj.at(2.5).p - &p0).norm() < 1e-15);
    }

    #[test]
    fn lemniscate_derivatives_match_finite_differences_and_curve() {
        let (a, w) = (0.1, TAU / 3.0);
        for center in [vec![0.3, 0.25], vec![0.3, 0.25, 0.05]] {
            let traj = Trajectory::Lemniscate {
                center: center.clone(),
                half_width: a,
                period: 3.0,
                phase: -0.7,
            };
            // ‖p⁽ᵏ⁾‖ ≤ a ωᵏ √(1 + 4^(k−1)) ≤ a ωᵏ (1 + 2^(k−1)).
            let mut m = [0.0; 7];
            m[0] = norm(&center) + a * 1.25f64.sqrt();
            for (k, mk) in m.iter_mut().enumerate().skip(1) {
                *mk = a * w.powi(k as i32) * (1.0 + 2f64.powi(k as i32 - 1));
            }
            let b = Bounds {
                m,
                kinks: vec![],
                t_max: 10.0,
            };
            fd_check(&traj, &b, &times(-1.0, 10.0, &[]));
            // On Gerono's curve x⁴ = a² (x² − y²) (relative to the centre).
            for i in 0..200 {
                let p = traj.at(i as f64 * 0.0173).p;
                let (x, y) = (p[0] - center[0], p[1] - center[1]);
                assert!((x.powi(4) - a * a * (x * x - y * y)).abs() < 1e-17);
                assert!(x.abs() <= a && y.abs() <= 0.5 * a + 1e-17);
            }
        }
        // Default phase: starts at the centre.
        let traj = Trajectory::Lemniscate {
            center: vec![0.3, 0.25],
            half_width: a,
            period: 3.0,
            phase: 0.0,
        };
        assert!((traj.at(0.0).p - DVector::from_vec(vec![0.3, 0.25])).norm() < 1e-16);
    }

    #[test]
    fn point_to_point_is_c3_and_rest_to_rest() {
        let (p0, p1, d) = (vec![0.3, -0.1, 0.2], vec![0.1, 0.4, 0.25], 1.7);
        let traj = Trajectory::PointToPoint {
            p0: p0.clone(),
            p1: p1.clone(),
            duration: d,
        };
        let delta = norm(&[p1[0] - p0[0], p1[1] - p0[1], p1[2] - p0[2]]);
        let b = septic_bounds(norm(&p0).max(norm(&p1)), delta, d, vec![0.0, d], 3.0);
        fd_check(&traj, &b, &times(-1.0, 3.0, &[0.0, d]));

        let start = DVector::from_vec(p0.clone());
        let end = DVector::from_vec(p1.clone());
        for t in [-5.0, -1e-12, 0.0] {
            assert_eq!(traj.at(t), TaskReference::at_rest(start.clone()), "t = {t}");
        }
        for t in [d, d + 1e-12, 100.0] {
            assert_eq!(traj.at(t), TaskReference::at_rest(end.clone()), "t = {t}");
        }
        // Halfway in time is halfway in space; the path stays on the segment.
        assert!((traj.at(0.5 * d).p - (&start + &end) * 0.5).norm() < 1e-15);
        for i in 0..50 {
            let x = traj.at(d * i as f64 / 49.0);
            let along = (&x.p - &start).dot(&(&end - &start)) / (delta * delta);
            let off = &x.p - (&start + (&end - &start) * along);
            assert!(off.norm() < 1e-15 && (-1e-15..=1.0 + 1e-15).contains(&along));
        }
    }

    #[test]
    fn stretch_line_goes_out_and_back_repeatedly() {
        let (p0, p1, d) = (vec![0.2, 0.1], vec![0.49, 0.24], 2.0);
        let traj = Trajectory::StretchLine {
            p0: p0.clone(),
            p1: p1.clone(),
            duration: d,
            repeat: 2,
        };
        let delta = norm(&[p1[0] - p0[0], p1[1] - p0[1]]);
        let kinks: Vec<f64> = (0..=4).map(|i| 0.5 * d * i as f64).collect();
        // Each leg lasts d/2.
        let b = septic_bounds(norm(&p0).max(norm(&p1)), delta, 0.5 * d, kinks.clone(), 5.0);
        fd_check(&traj, &b, &times(-0.5, 5.0, &kinks));

        let inner = TaskReference::at_rest(DVector::from_vec(p0));
        let outer = TaskReference::at_rest(DVector::from_vec(p1));
        for t in [-1.0, 0.0, d, 2.0 * d, 2.0 * d + 1e-9, 50.0] {
            assert_eq!(traj.at(t), inner, "at p0 at rest, t = {t}");
        }
        for t in [0.5 * d, 1.5 * d] {
            assert_eq!(traj.at(t), outer, "at p1 at rest, t = {t}");
        }
        // Out and back are mirror images in time within each cycle.
        for i in 1..20 {
            let t = 0.5 * d * i as f64 / 20.0;
            let (out, back) = (traj.at(t), traj.at(d - t));
            assert!((&out.p - &back.p).norm() < 1e-14);
            assert!((&out.v + &back.v).norm() < 1e-13);
            assert!((&out.a - &back.a).norm() < 1e-12);
            assert!((&out.j + &back.j).norm() < 1e-11);
            assert!((traj.at(t + d).p - &out.p).norm() < 1e-14, "second cycle");
        }
        assert_eq!(traj.motion_end(), Some(2.0 * d));
    }

    #[test]
    fn hold_is_constant_and_samples_are_evenly_spaced() {
        let traj = Trajectory::Hold {
            point: vec![0.3, 0.2],
        };
        let rest = TaskReference::at_rest(DVector::from_vec(vec![0.3, 0.2]));
        for t in [-1.0, 0.0, 3.3] {
            assert_eq!(traj.at(t), rest);
        }
        assert_eq!(traj.dim(), 2);

        let p2p = Trajectory::PointToPoint {
            p0: vec![0.0, 0.0],
            p1: vec![1.0, 2.0],
            duration: 2.0,
        };
        assert!(p2p.samples(2.0, 0).is_empty());
        assert_eq!(p2p.samples(2.0, 1), vec![p2p.at(0.0).p]);
        let s = p2p.samples(2.0, 5);
        assert_eq!(s.len(), 5);
        assert_eq!(s[0], p2p.at(0.0).p);
        assert_eq!(s[2], p2p.at(1.0).p);
        assert_eq!(s[4], DVector::from_vec(vec![1.0, 2.0]));
        assert_eq!(circle(vec![0.0, 0.0, 1.0]).dim(), 3);
    }

    #[test]
    fn bad_parameters_name_the_field() {
        let cases: Vec<(Trajectory, &str)> = vec![
            (
                Trajectory::Circle {
                    center: vec![0.3, 0.2],
                    radius: 0.0,
                    period: 2.0,
                    phase: 0.0,
                },
                "trajectory.radius",
            ),
            (
                Trajectory::Circle {
                    center: vec![0.3, 0.2],
                    radius: 0.1,
                    period: -2.0,
                    phase: 0.0,
                },
                "trajectory.period",
            ),
            (
                Trajectory::Circle {
                    center: vec![0.3, 0.2],
                    radius: f64::NAN,
                    period: 2.0,
                    phase: 0.0,
                },
                "trajectory.radius",
            ),
            (
                Trajectory::Circle {
                    center: vec![0.3, 0.2],
                    radius: 0.1,
                    period: 2.0,
                    phase: f64::INFINITY,
                },
                "trajectory.phase",
            ),
            (
                Trajectory::Circle {
                    center: vec![0.3],
                    radius: 0.1,
                    period: 2.0,
                    phase: 0.0,
                },
                "trajectory.center",
            ),
            (
                Trajectory::Lemniscate {
                    center: vec![0.3, 0.2, 0.1, 0.0],
                    half_width: 0.1,
                    period: 2.0,
                    phase: 0.0,
                },
                "trajectory.center",
            ),
            (
                Trajectory::Lemniscate {
                    center: vec![0.3, f64::NAN],
                    half_width: 0.1,
                    period: 2.0,
                    phase: 0.0,
                },
                "trajectory.center[1]",
            ),
            (
                Trajectory::Lemniscate {
                    center: vec![0.3, 0.2],
                    half_width: -0.1,
                    period: 2.0,
                    phase: 0.0,
                },
                "trajectory.half_width",
            ),
            (
                Trajectory::Lemniscate {
                    center: vec![0.3, 0.2],
                    half_width: 0.1,
                    period: f64::INFINITY,
                    phase: 0.0,
                },
                "trajectory.period",
            ),
            (
                Trajectory::PointToPoint {
                    p0: vec![0.3, 0.2],
                    p1: vec![0.3, 0.2, 0.0],
                    duration: 1.0,
                },
                "trajectory.p1",
            ),
            (
                Trajectory::PointToPoint {
                    p0: vec![0.3, 0.2],
                    p1: vec![f64::INFINITY, 0.2],
                    duration: 1.0,
                },
                "trajectory.p1[0]",
            ),
            (
                Trajectory::PointToPoint {
                    p0: vec![0.3, 0.2],
                    p1: vec![0.1, 0.2],
                    duration: 0.0,
                },
                "trajectory.duration",
            ),
            (
                Trajectory::StretchLine {
                    p0: vec![],
                    p1: vec![0.1, 0.2],
                    duration: 1.0,
                    repeat: 1,
                },
                "trajectory.p0",
            ),
            (
                Trajectory::StretchLine {
                    p0: vec![0.3, 0.2],
                    p1: vec![0.1, 0.2],
                    duration: f64::NAN,
                    repeat: 1,
                },
                "trajectory.duration",
            ),
            (
                Trajectory::StretchLine {
                    p0: vec![0.3, 0.2],
                    p1: vec![0.1, 0.2],
                    duration: 1.0,
                    repeat: 0,
                },
                "trajectory.repeat",
            ),
            (
                Trajectory::Hold {
                    point: vec![0.3, f64::NEG_INFINITY],
                },
                "trajectory.point[1]",
            ),
        ];
        for (traj, field) in cases {
            let err = traj.validate().expect_err(field);
            assert_eq!(err.field, field, "{traj:?}: {err}");
            assert!(!err.problem.is_empty() && !err.fix.is_empty(), "{err}");
        }
        // The good ones pass.
        circle(vec![0.3, 0.2]).validate().unwrap();
        Trajectory::StretchLine {
            p0: vec![0.2, 0.0, 0.1],
            p1: vec![0.5, 0.0, 0.1],
            duration: 2.0,
            repeat: 3,
        }
        .validate()
        .unwrap();
    }

    #[derive(Debug, Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Scenario {
        trajectory: Trajectory,
    }

    fn parse(toml_text: &str) -> std::result::Result<Trajectory, String> {
        toml::from_str::<Scenario>(toml_text)
            .map(|s| s.trajectory)
            .map_err(|e| e.to_string())
    }

    #[test]
    fn scenario_tables_parse_with_defaults() {
        let c =
            parse("[trajectory]\nkind = \"circle\"\ncenter = [0.35, 0]\nradius = 0.1\nperiod = 4\n").unwrap();
        assert_eq!(
            c,
            Trajectory::Circle {
                center: vec![0.35, 0.0],
                radius: 0.1,
                period: 4.0,
                phase: 0.0
            }
        );
        let l = parse(
            "[trajectory]\nkind = \"lemniscate\"\ncenter = [0.3, 0.2, 0.1]\n\
             half_width = 0.1\nperiod = 6.0\nphase = 1.5\n",
        )
        .unwrap();
        assert_eq!(l.dim(), 3);
        assert_eq!(l.kind(), "lemniscate");
        let p = parse(
            "[trajectory]\nkind = \"point_to_point\"\np0 = [0.3, 0.1]\np1 = [0.1, 0.4]\n\
             duration = 2.0\n",
        )
        .unwrap();
        assert_eq!(p.motion_end(), Some(2.0));
        let s = parse(
            "[trajectory]\nkind = \"stretch_line\"\np0 = [0.2, 0.0]\np1 = [0.549, 0.0]\n\
             duration = 3.0\n",
        )
        .unwrap();
        assert!(matches!(s, Trajectory::StretchLine { repeat: 1, .. }));
        let s3 = parse(
            "[trajectory]\nkind = \"stretch_line\"\np0 = [0.2, 0.0]\np1 = [0.549, 0.0]\n\
             duration = 3.0\nrepeat = 3\n",
        )
        .unwrap();
        assert_eq!(s3.motion_end(), Some(9.0));
        let h = parse("[trajectory]\nkind = \"hold\"\npoint = [0.3, 0.2]\n").unwrap();
        assert_eq!(h.motion_end(), Some(0.0));
        for t in [c, l, p, s, s3, h] {
            t.validate().unwrap();
            // Serialize → parse round trip keeps every field.
            let text = toml::to_string(&Scenario2 { trajectory: &t }).unwrap();
            assert_eq!(parse(&text).unwrap(), t, "{text}");
        }
    }

    #[derive(Serialize)]
    struct Scenario2<'a> {
        trajectory: &'a Trajectory,
    }

    #[test]
    fn unknown_or_misplaced_keys_are_rejected() {
        // A misspelt key.
        let e = parse(
            "[trajectory]\nkind = \"circle\"\ncenter = [0.35, 0]\nradius = 0.1\n\
             period = 4\nphse = 0.3\n",
        )
        .unwrap_err();
        assert!(e.contains("phse"), "{e}");
        // A key that belongs to another kind.
        let e = parse(
            "[trajectory]\nkind = \"point_to_point\"\np0 = [0.3, 0.1]\np1 = [0.1, 0.4]\n\
             duration = 2.0\nrepeat = 2\n",
        )
        .unwrap_err();
        assert!(e.contains("repeat"), "{e}");
        // An unknown kind, a missing field, a wrong type.
        let e = parse("[trajectory]\nkind = \"spiral\"\ncenter = [0.3, 0.2]\n").unwrap_err();
        assert!(e.contains("spiral"), "{e}");
        let e = parse("[trajectory]\nkind = \"circle\"\ncenter = [0.3, 0.2]\nperiod = 2.0\n").unwrap_err();
        assert!(e.contains("radius"), "{e}");
        let e = parse(
            "[trajectory]\nkind = \"stretch_line\"\np0 = [0.2, 0.0]\np1 = [0.5, 0.0]\n\
             duration = 3.0\nrepeat = -1\n",
        )
        .unwrap_err();
        assert!(e.contains("repeat") || e.contains("-1"), "{e}");
        let e = parse("[trajectory]\ncenter = [0.3, 0.2]\n").unwrap_err();
        assert!(e.contains("kind"), "{e}");
    }
}
