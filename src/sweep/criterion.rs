//! The criterion of a failure boundary (`bisect.criterion` of a sweep
//! spec): `METRIC OP NUMBER` on a metric column, or the status.

use super::outcome::{Outcome, is_time_column, metric_columns};

/// A comparison.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Op {
    /// `<=`
    Le,
    /// `<`
    Lt,
    /// `>=`
    Ge,
    /// `>`
    Gt,
    /// `==`
    Eq,
    /// `!=`
    Ne,
}

impl Op {
    fn text(self) -> &'static str {
        match self {
            Op::Le => "<=",
            Op::Lt => "<",
            Op::Ge => ">=",
            Op::Gt => ">",
            Op::Eq => "==",
            Op::Ne => "!=",
        }
    }

    fn apply(self, a: f64, b: f64) -> bool {
        match self {
            Op::Le => a <= b,
            Op::Lt => a < b,
            Op::Ge => a >= b,
            Op::Gt => a > b,
            Op::Eq => a == b,
            Op::Ne => a != b,
        }
    }
}

/// What a run must satisfy: `METRIC OP NUMBER` (a metric column of the
/// CSV) or `status == ok` / `status != ok`.
#[derive(Debug, Clone, PartialEq)]
pub enum Criterion {
    /// `METRIC OP NUMBER` on one metric column of the sweep CSV.
    Metric {
        /// The metric column (e.g. a time-to-ε or the error floor), in its CSV unit.
        name: String,
        /// The comparison.
        op: Op,
        /// The number the metric is compared with (the column's unit).
        value: f64,
    },
    /// `status == ok` (`wanted` true) or `status != ok` (false), on the run's one status.
    StatusOk {
        /// Whether the criterion holds for an ok run.
        wanted: bool,
    },
}

impl std::fmt::Display for Criterion {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Criterion::Metric { name, op, value } => write!(f, "{name} {} {value:e}", op.text()),
            Criterion::StatusOk { wanted } => write!(f, "status {} ok", if *wanted { "==" } else { "!=" }),
        }
    }
}

impl Criterion {
    /// Parse `METRIC OP NUMBER`, or `status == ok` / `status != ok` (also
    /// `== failed` / `!= failed`); the error says what is wrong (no
    /// comparison, not a metric, not a number).
    pub fn parse(text: &str) -> std::result::Result<Criterion, String> {
        // Two-character operators first, so "<=" is not read as "<".
        let ops = [
            ("<=", Op::Le),
            (">=", Op::Ge),
            ("==", Op::Eq),
            ("!=", Op::Ne),
            ("<", Op::Lt),
            (">", Op::Gt),
        ];
        let Some((at, sym, op)) = ops
            .iter()
            .filter_map(|&(s, op)| text.find(s).map(|k| (k, s, op)))
            .min_by_key(|&(k, s, _)| (k, std::cmp::Reverse(s.len())))
        else {
            return Err(format!("\"{text}\" has no comparison (<=, <, >=, >, ==, !=)"));
        };
        let name = text[..at].trim();
        let rhs = text[at + sym.len()..].trim();
        if name == "status" {
            return match (op, rhs) {
                (Op::Eq, "ok") => Ok(Criterion::StatusOk { wanted: true }),
                (Op::Ne, "ok") => Ok(Criterion::StatusOk { wanted: false }),
                (Op::Eq, "failed") => Ok(Criterion::StatusOk { wanted: false }),
                (Op::Ne, "failed") => Ok(Criterion::StatusOk { wanted: true }),
                _ => Err(format!("\"{text}\": status compares only as == ok / != ok")),
            };
        }
        if !metric_columns().iter().any(|c| c == name) {
            return Err(format!("\"{name}\" is not a metric"));
        }
        let value: f64 = rhs
            .parse()
            .ok()
            .filter(|v: &f64| v.is_finite())
            .ok_or_else(|| format!("\"{rhs}\" is not a finite number"))?;
        Ok(Criterion::Metric {
            name: name.to_string(),
            op,
            value,
        })
    }

    /// Whether a run satisfies it. A failed run satisfies no metric
    /// criterion; a convergence time that never came counts as +∞; any
    /// other undefined metric fails.
    pub fn holds(&self, o: &Outcome) -> bool {
        match self {
            Criterion::StatusOk { wanted } => o.ok() == *wanted,
            Criterion::Metric { name, op, value } => {
                if !o.ok() {
                    return false;
                }
                match o.metric(name) {
                    Some(v) => op.apply(v, *value),
                    None if is_time_column(name) => op.apply(f64::INFINITY, *value),
                    None => false,
                }
            }
        }
    }

    /// The metric it reads, if any.
    pub fn metric(&self) -> Option<&str> {
        match self {
            Criterion::Metric { name, .. } => Some(name),
            Criterion::StatusOk { .. } => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn outcome(ok: bool, max_err: Option<f64>, t4: Option<f64>) -> Outcome {
        let mut metrics = vec![None; metric_columns().len()];
        metrics[1] = t4;
        metrics[3] = max_err;
        Outcome {
            metrics,
            failure: (!ok).then(|| "diverged".to_string()),
        }
    }

    #[test]
    fn criteria_parse_and_judge() {
        let c = Criterion::parse("max_error_after_2s <= 2e-5").unwrap();
        assert!(c.holds(&outcome(true, Some(1e-5), None)));
        assert!(!c.holds(&outcome(true, Some(3e-5), None)));
        assert!(!c.holds(&outcome(false, Some(1e-5), None)), "a failed run fails");
        assert!(!c.holds(&outcome(true, None, None)), "undefined fails");
        let t = Criterion::parse("convergence_time_1e-4<1.5").unwrap();
        assert!(t.holds(&outcome(true, None, Some(1.0))));
        assert!(!t.holds(&outcome(true, None, None)), "never = +inf");
        let s = Criterion::parse("status == ok").unwrap();
        assert!(s.holds(&outcome(true, None, None)) && !s.holds(&outcome(false, None, None)));
        assert_eq!(Criterion::parse("status != failed").unwrap(), s);
        for bad in [
            "max_error <= 1",
            "max_error_after_2s 2e-5",
            "max_error_after_2s <= x",
            "status < ok",
            "max_error_after_2s <= inf",
        ] {
            assert!(Criterion::parse(bad).is_err(), "{bad}");
        }
    }
}
