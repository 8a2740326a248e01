//! Reports: what a run or a command shows a person (terminal tables, plots)
//! and writes for tools (CSV, JSON), always through [`output`] so files are whole.

pub mod comparison;
pub mod convergence;
pub mod html;
pub mod mismatch;
pub mod model_report;
pub mod open_loop_csv;
pub mod output;
pub mod plant_limits;
pub mod plot;
pub mod progress;
pub mod robustness;
pub mod run_plots;
pub mod run_report;

pub use model_report::ModelReport;

/// `v` with `digits` decimals, or in e-notation when it is huge (a run that
/// blew up) or so small that the decimals would keep less than two
/// significant digits of it (a light robot's torques: 0.00123 N·m is not "0.001").
pub(crate) fn readable(v: f64, digits: usize) -> String {
    let tiny = v != 0.0 && v.abs() < 10f64.powi(1 - digits as i32);
    if v.abs() >= 1e5 || tiny {
        format!("{v:.3e}")
    } else {
        format!("{v:.digits$}")
    }
}

/// `v` as Rust prints it, or in e-notation from 10⁶ on and below 10⁻⁶: a
/// value echoed back in a message (`1e300` is not 301 digits).
pub fn number(v: impl std::borrow::Borrow<f64>) -> String {
    let v = *v.borrow();
    if v.abs() >= 1e6 || (v != 0.0 && v.abs() < 1e-6) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

/// The unit of τ for `model`'s robot: N·m, or "N·m | N" when it has a
/// prismatic joint (whose τ is a force).
pub(crate) fn torque_unit(model: &crate::model::Model) -> &'static str {
    let prismatic = model
        .chain
        .links
        .iter()
        .any(|l| l.joint.kind == crate::model::chain::JointKind::Prismatic);
    if prismatic { "N·m | N" } else { "N·m" }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Values echoed back in messages stay short at any size and read back
    /// exactly (`duration = 1e300` was echoed as 301 digits).
    #[test]
    fn numbers_in_messages_stay_short_and_exact() {
        for v in [1e300, -2.5e17, 1e6, 999_999.5, 0.1, -3.0, 1e-300] {
            let text = number(v);
            assert!(text.len() <= 24, "{text}");
            assert_eq!(text.parse::<f64>().unwrap(), v, "{text}");
        }
    }

    /// Whatever its size, a printed figure read back is the value to within
    /// one unit of its second significant digit (0.00123 N·m was "0.001").
    #[test]
    fn readable_keeps_two_significant_digits() {
        for v in [0.00123, -0.00987, 0.0456, 1.5, 123.456, 98765.4, 3.2e7, 4.4e-9] {
            for digits in [3, 4] {
                let text = readable(v, digits);
                let back: f64 = text.parse().unwrap_or_else(|_| panic!("{text} parses"));
                let unit = 10f64.powf(v.abs().log10().floor() - 1.0);
                assert!(
                    (back - v).abs() <= unit,
                    "{v} with {digits} decimals printed as {text}"
                );
            }
        }
        assert_eq!(readable(0.0, 3), "0.000");
    }
}
