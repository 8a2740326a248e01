//! The one place where the plant's state becomes the controller's
//! measurement (the q̈ it differentiates: DESIGN §8, "Timing of q̈"), as the scenario's `[sensor]`
//! table ([`SensorSpec`], in `crate::scenario::sensor`) asks. The default is the ideal sensor: q and q̇ as the plant reports
//! them, q̈ as the plant's own finite difference of q̇ over the last step.
//!
//! The measurement, in this order, at each control instant t_k:
//!
//! ```text
//!   q_meas  = Δ · round((q + σ_q n_q) / Δ)     encoder: Δ = 2π/counts_per_revolution (revolute),
//!                                              1/counts_per_metre (prismatic); no rounding if not given
//!   q̇_meas = q̇ + σ_q̇ n_q̇                       n_q, n_q̇ ~ N(0, 1), one per joint and sample
//!   a_k     = (q̇_meas,k − q̇_meas,k−1) / h      if σ_q̇ > 0 (0 at k = 0), else the plant's own
//!                                              finite difference (q̇_k − q̇_k−1) / h
//!   q̈_meas = a_k                                qdd_filter = "none"
//!          = y_k = y_k−1 + β (a_k − y_k−1)     "low_pass": first order, cut-off f_c, backward Euler,
//!                                              β = h / (h + 1/(2π f_c)), y_−1 = 0
//!          = slope of the least-squares line   "regression": through the last N samples of q̇_meas
//!            through (t_j, q̇_meas,j)          (Savitzky–Golay, order 1): exact for a linear q̇,
//!                                              it estimates q̈ at the window's centre, (N − 1) h / 2 ago
//! ```
//!
//! Noise is drawn from `Rng::derived(seed, SENSOR_STREAM)`: the same seed
//! gives a bit-identical measurement sequence. q̇ is measured by its own
//! (noisy) sensor and is not quantized; the encoder quantizes q only.

use crate::control::Measurement;
use crate::model::{JointKind, Model};
use crate::plant::{JointState, Plant};
use crate::rng::Rng;
use nalgebra::DVector;
use std::collections::VecDeque;
use std::f64::consts::TAU;

pub use crate::scenario::sensor::{QddFilter, SensorSpec, low_pass_beta};

/// Sub-stream of the scenario seed for the sensor noise.
pub const SENSOR_STREAM: u64 = 0x5E45_0000;

/// Turns plant state into measurements.
#[derive(Debug, Clone)]
pub struct Sensor {
    spec: SensorSpec,
    /// Quantization step of each joint (rad | m), None = not quantized.
    steps: Vec<Option<f64>>,
    rng: Rng,
    /// q̇_meas of the previous sample (None before the first).
    last_qd: Option<DVector<f64>>,
    /// Low-pass state y_{k−1}.
    filtered: Option<DVector<f64>>,
    /// The last `qdd_window` samples of q̇_meas (regression).
    window: VecDeque<DVector<f64>>,
}

impl Sensor {
    /// The ideal sensor.
    pub fn ideal() -> Sensor {
        Sensor {
            spec: SensorSpec::default(),
            steps: Vec::new(),
            rng: Rng::new(0),
            last_qd: None,
            filtered: None,
            window: VecDeque::new(),
        }
    }

    /// The sensor of `spec` (validated) on `model`'s joints, seeded from the scenario seed.
    pub fn new(spec: &SensorSpec, model: &Model, seed: u64) -> Sensor {
        let steps = model
            .chain
            .links
            .iter()
            .map(|l| match l.joint.kind {
                JointKind::Revolute => spec.counts_per_revolution.map(|c| TAU / c),
                JointKind::Prismatic => spec.counts_per_metre.map(|c| 1.0 / c),
            })
            .collect();
        Sensor {
            spec: spec.clone(),
            steps,
            rng: Rng::derived(seed, SENSOR_STREAM),
            ..Sensor::ideal()
        }
    }

    /// The measurement at the plant's current state (call once per control
    /// instant, in order: the differentiators keep history).
    pub fn measure(&mut self, plant: &dyn Plant, state: &JointState) -> Measurement {
        let n = state.q.len();
        let mut out = Measurement {
            q: DVector::zeros(n),
            qd: DVector::zeros(n),
            qdd: DVector::zeros(n),
        };
        self.measure_into(plant, state, &mut out);
        out
    }

    /// [`Sensor::measure`] into `out` (its vectors sized n). In steady state
    /// it allocates nothing: the filter's history is kept in place (the
    /// first sample sizes it, the regression window reuses its oldest vector).
    pub fn measure_into(&mut self, plant: &dyn Plant, state: &JointState, out: &mut Measurement) {
        let h = plant.dt();
        let sp = &self.spec;
        let Measurement { q, qd, qdd } = out;
        q.copy_from(&state.q);
        if sp.q_noise > 0.0 {
            for v in q.iter_mut() {
                *v += sp.q_noise * self.rng.normal();
            }
        }
        for (v, step) in q.iter_mut().zip(&self.steps) {
            if let Some(d) = step {
                *v = d * (*v / d).round();
            }
        }
        qd.copy_from(&state.qd);
        if sp.qd_noise > 0.0 {
            for v in qd.iter_mut() {
                *v += sp.qd_noise * self.rng.normal();
            }
        }
        // The raw q̈ a_k (module docs), into `qdd`.
        if sp.qd_noise > 0.0 {
            match &self.last_qd {
                Some(prev) => {
                    for ((a, v), p) in qdd.iter_mut().zip(qd.iter()).zip(prev.iter()) {
                        *a = (v - p) / h;
                    }
                }
                None => qdd.fill(0.0),
            }
        } else {
            plant.measured_qdd_into(qdd);
        }
        match &mut self.last_qd {
            Some(prev) => prev.copy_from(qd),
            None => self.last_qd = Some(qd.clone()),
        }
        match sp.qdd_filter {
            QddFilter::None => {}
            QddFilter::LowPass => {
                let beta = low_pass_beta(h, sp.qdd_cutoff.expect("validated"));
                match &mut self.filtered {
                    Some(y) => {
                        for (y, a) in y.iter_mut().zip(qdd.iter()) {
                            *y += (a - *y) * beta;
                        }
                    }
                    None => self.filtered = Some(&*qdd * beta),
                }
                qdd.copy_from(self.filtered.as_ref().expect("just set"));
            }
            QddFilter::Regression => {
                let nw = sp.qdd_window.expect("validated");
                // A ring of nw vectors: once full, the oldest is overwritten.
                if self.window.len() >= nw {
                    let mut oldest = self.window.pop_front().expect("nw ≥ 2 samples");
                    oldest.copy_from(qd);
                    self.window.push_back(oldest);
                } else {
                    self.window.push_back(qd.clone());
                }
                regression_slope_into(&self.window, h, qdd);
            }
        }
    }
}

/// Least-squares slope of samples v_j taken h apart:
/// Σ (t_j − t̄)(v_j − v̄) / Σ (t_j − t̄)²; zeros for fewer than two samples.
pub fn regression_slope(samples: &VecDeque<DVector<f64>>, h: f64) -> DVector<f64> {
    let mut slope = DVector::zeros(samples.front().map_or(0, |v| v.len()));
    regression_slope_into(samples, h, &mut slope);
    slope
}

/// [`regression_slope`] into `slope` (sized as the samples), allocation-free.
pub fn regression_slope_into(samples: &VecDeque<DVector<f64>>, h: f64, slope: &mut DVector<f64>) {
    let k = samples.len();
    slope.fill(0.0);
    if k < 2 {
        return;
    }
    let mean_t = 0.5 * (k - 1) as f64;
    let denom: f64 = (0..k).map(|j| (j as f64 - mean_t).powi(2)).sum::<f64>() * h;
    for (j, v) in samples.iter().enumerate() {
        let w = j as f64 - mean_t;
        for (s, x) in slope.iter_mut().zip(v.iter()) {
            *s += x * w;
        }
    }
    // Σ (t_j − t̄) v̄ = 0, so the mean need not be subtracted from v.
    for s in slope.iter_mut() {
        *s /= denom;
    }
}
