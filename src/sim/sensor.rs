//! The one place where the plant's state becomes the controller's
//! measurement (DESIGN §4, "Measurements"), and the scenario's `[sensor]`
//! table. The default is the ideal sensor: q and q̇ as the plant reports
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
use crate::error::{Error, Result};
use crate::model::{JointKind, Model};
use crate::plant::{JointState, Plant};
use crate::rng::Rng;
use nalgebra::DVector;
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;
use std::f64::consts::TAU;

/// Sub-stream of the scenario seed for the sensor noise.
pub const SENSOR_STREAM: u64 = 0x5E45_0000;

/// How q̈ is obtained from the differences of q̇.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum QddFilter {
    /// The raw finite difference.
    #[default]
    None,
    /// First-order low-pass filter of the finite difference (`qdd_cutoff`, Hz).
    LowPass,
    /// Least-squares slope of the last `qdd_window` samples of q̇.
    Regression,
}

/// The scenario's `[sensor]` table; every key is optional and the defaults
/// are the ideal sensor.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorSpec {
    /// σ of the Gaussian noise on q (rad | m); 0 = none.
    #[serde(default)]
    pub q_noise: f64,
    /// σ of the Gaussian noise on q̇ (rad/s | m/s); 0 = none.
    #[serde(default)]
    pub qd_noise: f64,
    /// Encoder resolution of the revolute joints (counts per revolution).
    #[serde(default)]
    pub counts_per_revolution: Option<f64>,
    /// Encoder resolution of the prismatic joints (counts per metre).
    #[serde(default)]
    pub counts_per_metre: Option<f64>,
    /// `none` (default), `low_pass` or `regression`.
    #[serde(default)]
    pub qdd_filter: QddFilter,
    /// Cut-off frequency of the `low_pass` filter (Hz), below the Nyquist frequency 1/(2h).
    #[serde(default)]
    pub qdd_cutoff: Option<f64>,
    /// Window length of the `regression` differentiator (samples, 2…1000).
    #[serde(default)]
    pub qdd_window: Option<usize>,
}

impl SensorSpec {
    /// Is this the ideal sensor (measurement = plant state)?
    pub fn is_ideal(&self) -> bool {
        *self == SensorSpec::default()
    }

    /// σ of the noise the sensor puts on each component of q̈ (rad/s² | m/s²),
    /// from σ_q̇ through the difference and the filter (no noise without q̇
    /// noise: q̈ is then the plant's own difference). With n_k white of unit
    /// variance: the raw difference σ_q̇ (n_k − n_k−1)/h has σ = √2 σ_q̇/h; the
    /// low-pass filter of it, σ = (β σ_q̇/h) √(2/(2 − β)); the regression slope
    /// over N samples, σ = (σ_q̇/h) √(12/(N (N² − 1))).
    pub fn qdd_noise_std(&self, h: f64) -> f64 {
        if self.qd_noise == 0.0 {
            return 0.0;
        }
        let s = self.qd_noise / h;
        match self.qdd_filter {
            QddFilter::None => std::f64::consts::SQRT_2 * s,
            QddFilter::LowPass => {
                let beta = low_pass_beta(h, self.qdd_cutoff.expect("validated"));
                beta * s * (2.0 / (2.0 - beta)).sqrt()
            }
            QddFilter::Regression => {
                let n = self.qdd_window.expect("validated") as f64;
                s * (12.0 / (n * (n * n - 1.0))).sqrt()
            }
        }
    }

    /// The delay the differentiator adds to q̈ beyond the difference's own
    /// (s): 0 (none), the time constant 1/(2π f_c) (low pass), the window's
    /// half length (N − 1) h/2 (regression, exact for a linear q̈).
    pub fn qdd_delay(&self, h: f64) -> f64 {
        match self.qdd_filter {
            QddFilter::None => 0.0,
            QddFilter::LowPass => 1.0 / (TAU * self.qdd_cutoff.expect("validated")),
            QddFilter::Regression => 0.5 * (self.qdd_window.expect("validated") as f64 - 1.0) * h,
        }
    }

    /// Check the values; `dt` is the control period (s).
    pub fn validate(&self, dt: f64) -> Result<()> {
        for (name, v, unit) in [
            ("q_noise", self.q_noise, "rad"),
            ("qd_noise", self.qd_noise, "rad/s"),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(Error::new(
                    format!("sensor.{name}"),
                    format!("σ = {v} is not a finite number ≥ 0"),
                    format!("give the standard deviation in {unit} (0 = no noise)"),
                ));
            }
        }
        for (name, v) in [
            ("counts_per_revolution", self.counts_per_revolution),
            ("counts_per_metre", self.counts_per_metre),
        ] {
            if let Some(c) = v
                && !(c.is_finite() && c >= 1.0)
            {
                return Err(Error::new(
                    format!("sensor.{name}"),
                    format!("{c} counts is not a finite number ≥ 1"),
                    "give the encoder's resolution, e.g. counts_per_revolution = 131072 (17 bit), or remove the key for no quantization",
                ));
            }
        }
        let nyquist = 0.5 / dt;
        match (self.qdd_filter, self.qdd_cutoff, self.qdd_window) {
            (QddFilter::LowPass, Some(fc), None) => {
                if !(fc.is_finite() && fc > 0.0 && fc < nyquist) {
                    return Err(Error::new(
                        "sensor.qdd_cutoff",
                        format!(
                            "{fc} Hz is not in (0, {nyquist}) Hz, below the Nyquist frequency 1/(2 plant.dt)"
                        ),
                        "e.g. qdd_cutoff = 50",
                    ));
                }
                Ok(())
            }
            (QddFilter::LowPass, None, _) => Err(Error::new(
                "sensor.qdd_cutoff",
                "qdd_filter = \"low_pass\" needs a cut-off frequency",
                "add e.g. qdd_cutoff = 50 (Hz)",
            )),
            (QddFilter::Regression, None, Some(nw)) => {
                if !(2..=1000).contains(&nw) {
                    return Err(Error::new(
                        "sensor.qdd_window",
                        format!("{nw} samples is outside 2…1000"),
                        "e.g. qdd_window = 8",
                    ));
                }
                Ok(())
            }
            (QddFilter::Regression, _, None) => Err(Error::new(
                "sensor.qdd_window",
                "qdd_filter = \"regression\" needs a window length",
                "add e.g. qdd_window = 8 (samples)",
            )),
            (QddFilter::None, None, None) => Ok(()),
            (filter, cutoff, window) => {
                let (key, belongs) = if cutoff.is_some() && filter != QddFilter::LowPass {
                    ("qdd_cutoff", "low_pass")
                } else {
                    debug_assert!(window.is_some());
                    ("qdd_window", "regression")
                };
                Err(Error::new(
                    format!("sensor.{key}"),
                    format!(
                        "{key} is only used with qdd_filter = \"{belongs}\", but qdd_filter is {filter:?}"
                    ),
                    format!("remove {key}, or set qdd_filter = \"{belongs}\""),
                ))
            }
        }
    }
}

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
        let h = plant.dt();
        let sp = &self.spec;
        let mut q = state.q.clone();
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
        let mut qd = state.qd.clone();
        if sp.qd_noise > 0.0 {
            for v in qd.iter_mut() {
                *v += sp.qd_noise * self.rng.normal();
            }
        }
        let raw = if sp.qd_noise > 0.0 {
            match &self.last_qd {
                Some(prev) => (&qd - prev) / h,
                None => DVector::zeros(qd.len()),
            }
        } else {
            plant.measured_qdd()
        };
        self.last_qd = Some(qd.clone());
        let qdd = match sp.qdd_filter {
            QddFilter::None => raw,
            QddFilter::LowPass => {
                let beta = low_pass_beta(h, sp.qdd_cutoff.expect("validated"));
                let y = match self.filtered.take() {
                    Some(y) => &y + (raw - &y) * beta,
                    None => raw * beta,
                };
                self.filtered = Some(y.clone());
                y
            }
            QddFilter::Regression => {
                let nw = sp.qdd_window.expect("validated");
                self.window.push_back(qd.clone());
                if self.window.len() > nw {
                    self.window.pop_front();
                }
                regression_slope(&self.window, h)
            }
        };
        Measurement { q, qd, qdd }
    }
}

/// β = h / (h + 1/(2π f_c)) of the backward-Euler first-order low pass.
pub fn low_pass_beta(h: f64, cutoff: f64) -> f64 {
    h / (h + 1.0 / (TAU * cutoff))
}

/// Least-squares slope of samples v_j taken h apart:
/// Σ (t_j − t̄)(v_j − v̄) / Σ (t_j − t̄)²; zeros for fewer than two samples.
pub fn regression_slope(samples: &VecDeque<DVector<f64>>, h: f64) -> DVector<f64> {
    let k = samples.len();
    let n = samples.front().map_or(0, |v| v.len());
    if k < 2 {
        return DVector::zeros(n);
    }
    let mean_t = 0.5 * (k - 1) as f64;
    let denom: f64 = (0..k).map(|j| (j as f64 - mean_t).powi(2)).sum::<f64>() * h;
    let mut num = DVector::zeros(n);
    for (j, v) in samples.iter().enumerate() {
        num += v * (j as f64 - mean_t);
    }
    // Σ (t_j − t̄) v̄ = 0, so the mean need not be subtracted from v.
    num / denom
}
