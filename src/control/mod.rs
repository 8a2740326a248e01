//! Controllers. One [`Controller`] trait; the finite-time law of the paper
//! ([`finite_time`]), the bound estimation it needs ([`bounds`]), and the
//! asymptotic baselines it is compared with ([`baselines`], DESIGN §5).
//!
//! ```text
//!   plant ──q, q̇, q̈──▶ Measurement ──▶ Controller ──τ (held over h)──▶ plant
//!                                         ▲
//!   trajectory ──p_d, ṗ_d, p̈_d, p⃛_d──────┘
//! ```

pub mod baselines;
pub mod bounds;
pub mod finite_time;
pub mod gains;

pub use baselines::{BaselineController, BaselineGains};
pub use bounds::{BoundEstimate, JointRegion, MHat};
pub use finite_time::{FHat, FiniteTimeConfig, FiniteTimeController, Switching, Timing, TorqueHold};
pub use gains::FiniteTimeGains;

use crate::trajectory::TaskReference;
use nalgebra::DVector;

/// What the controller sees of the plant at a control instant (n-vectors).
#[derive(Debug, Clone, PartialEq)]
pub struct Measurement {
    /// q (rad | m).
    pub q: DVector<f64>,
    /// q̇ (rad/s | m/s).
    pub qd: DVector<f64>,
    /// q̈ (rad/s² | m/s²): the plant's own acceleration over the last step
    /// (finite difference of q̇), possibly filtered (DESIGN §8, "Timing of q̈").
    pub qdd: DVector<f64>,
}

impl Measurement {
    /// Overwrite with `other` (same n), in place: no allocation.
    pub fn copy_from(&mut self, other: &Measurement) {
        self.q.copy_from(&other.q);
        self.qd.copy_from(&other.qd);
        self.qdd.copy_from(&other.qdd);
    }
}

/// What a controller returns each period. The loop keeps one, sized by
/// [`ControlOutput::zeros`], and the controller overwrites it every period
/// ([`Controller::update_into`]): no allocation per step.
#[derive(Debug, Clone, PartialEq)]
pub struct ControlOutput {
    /// Joint torques to hold over the next period (N·m | N).
    pub tau: DVector<f64>,
    /// Sliding variable: s of DESIGN §4 (m/s²) for the finite-time law,
    /// σ = ė + Λ e (m/s) for the sliding-mode and super-twisting baselines,
    /// zeros for controllers without one.
    pub s: DVector<f64>,
    /// Switching gain γ (m/s³); 0 for controllers without one.
    pub gamma: f64,
    /// Task error e = f(q) − p_d (m).
    pub e: DVector<f64>,
    /// Task position p = f(q) (m).
    pub p: DVector<f64>,
}

impl ControlOutput {
    /// An output for `n` joints and a task of dimension `m`, all zeros.
    pub fn zeros(n: usize, m: usize) -> ControlOutput {
        ControlOutput {
            tau: DVector::zeros(n),
            s: DVector::zeros(m),
            gamma: 0.0,
            e: DVector::zeros(m),
            p: DVector::zeros(m),
        }
    }
}

/// A feedback law run at a fixed period.
pub trait Controller {
    /// Short name for reports, e.g. "finite-time".
    fn name(&self) -> String;
    /// The torque to hold over [t, t + h), given the measurement at t and the
    /// reference at t, written into `out` (sized by [`ControlOutput::zeros`]
    /// for n = `m.q.len()` joints and the task dimension `r.p.len()`); h is
    /// the scenario's `plant.dt` (the loop calls this at t = 0, h, 2h, …, and
    /// the first call is where a law initialises its state: the finite-time
    /// law sets s(0) = 0 there).
    ///
    /// What the loop reads: `out.tau` (N·m | N; it must keep its n entries,
    /// or the run is refused with an error naming the controller; a
    /// non-finite entry ends the run as diverged, like the shipped laws'),
    /// and `out.s`, `out.gamma` for the log and the verdict of a law that
    /// [holds a sliding band](Controller::holds_sliding_band). `out.e` and
    /// `out.p` are the controller's own view (through the sensor and its
    /// model), for its use: the loop computes the true error from the
    /// plant's state. The shipped laws write in place and allocate nothing
    /// in steady state; a controller of your own may simply assign
    /// `out.tau.copy_from(&tau)`.
    fn update_into(&mut self, t: f64, m: &Measurement, r: &TaskReference, out: &mut ControlOutput);
    /// [`Controller::update_into`] into a new output (allocates; for tests
    /// and one-off calls — the loop uses `update_into`).
    fn update(&mut self, t: f64, m: &Measurement, r: &TaskReference) -> ControlOutput {
        let mut out = ControlOutput::zeros(m.q.len(), r.p.len());
        self.update_into(t, m, r, &mut out);
        out
    }
    /// Lines describing the configuration, bounds and options (printed and
    /// saved with every run).
    fn describe(&self) -> Vec<(String, String)>;
    /// Why the law could not produce a torque (e.g. it needs J⁻¹ and J is
    /// singular), once that has happened; the loop reports it as the failure.
    fn fault(&self) -> Option<String> {
        None
    }
    /// Whether this law promises to hold its sliding variable s in a band
    /// and to converge in finite time (the finite-time law, DESIGN §4): the
    /// run's verdict then watches for sliding lost and no convergence. A
    /// baseline (or a controller of your own) promises neither: its floor is
    /// just its result.
    fn holds_sliding_band(&self) -> bool {
        false
    }
    /// The torque the drives actually applied over the period just commanded
    /// (`applied` = `commanded` for ideal, unsaturated drives; see
    /// `plant::actuator`). Called after every `update_into`. Default: ignored; the
    /// finite-time law can use it for back-calculation anti-windup on v.
    fn applied_torque(&mut self, commanded: &DVector<f64>, applied: &DVector<f64>) {
        let _ = (commanded, applied);
    }
}

/// sig(x)^a = |x|^a sign(x), element-wise (DESIGN §4).
pub fn sig(x: &DVector<f64>, a: f64) -> DVector<f64> {
    x.map(|v| sig_scalar(v, a))
}

/// sig(x)^a = |x|^a sign(x) of one number (DESIGN §4).
pub fn sig_scalar(x: f64, a: f64) -> f64 {
    x.abs().powf(a).copysign(x)
}
