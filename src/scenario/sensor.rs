//! The scenario's `[sensor]` table: what the sensor of `crate::sim::sensor`
//! is told to do (noise, encoder resolution, q̈ differentiator), checked
//! before anything runs. It lives with the scenario so that the scenario
//! depends on nothing of the simulation (imports flow scenario → sim).

use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};
use std::f64::consts::TAU;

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
                        "{key} is only used with qdd_filter = \"{belongs}\", but qdd_filter is \"{}\"",
                        match filter {
                            QddFilter::None => "none",
                            QddFilter::LowPass => "low_pass",
                            QddFilter::Regression => "regression",
                        }
                    ),
                    format!("remove {key}, or set qdd_filter = \"{belongs}\""),
                ))
            }
        }
    }
}

/// β = h / (h + 1/(2π f_c)) of the backward-Euler first-order low pass.
pub fn low_pass_beta(h: f64, cutoff: f64) -> f64 {
    h / (h + 1.0 / (TAU * cutoff))
}
