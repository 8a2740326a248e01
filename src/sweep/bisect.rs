//! The failure boundary: bisection of one input over [start, end] for the
//! value at which a criterion on a run's metrics first fails, going from
//! start towards end (end may be below start, to search downwards).
//!
//! The search assumes one crossing: the criterion holds on start's side of
//! the boundary and fails on end's. It checks the two ends (holds at start,
//! fails at end), then halves the bracket until it is narrower than the
//! tolerance. Every run
//! uses the base scenario's own seed, so runs differ only in the searched
//! value.

use super::case::{Outcome, is_time_column, metric_columns, run_scenario};
use super::spec::{BisectSpec, SweepSpec};
use crate::error::{Error, Result};
use crate::report::progress::Progress;

/// A comparison.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Op {
    Le,
    Lt,
    Ge,
    Gt,
    Eq,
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
    Metric { name: String, op: Op, value: f64 },
    StatusOk { wanted: bool },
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

/// One run of the search.
#[derive(Debug, Clone)]
pub struct Probe {
    pub value: f64,
    pub outcome: Outcome,
    pub holds: bool,
}

/// The result of a search.
#[derive(Debug, Clone)]
pub struct Boundary {
    /// The value nearest the boundary seen to hold, and the one seen to fail.
    pub holds_at: f64,
    pub fails_at: f64,
    /// In the order run.
    pub probes: Vec<Probe>,
}

impl Boundary {
    /// The bracket's midpoint.
    pub fn estimate(&self) -> f64 {
        0.5 * (self.holds_at + self.fails_at)
    }
}

fn probe(spec: &SweepSpec, b: &BisectSpec, value: f64) -> Probe {
    let outcome = run_scenario(spec.bisect_scenario(b, value));
    let holds = b.criterion.holds(&outcome);
    Probe {
        value,
        outcome,
        holds,
    }
}

/// Run the search of `spec`'s `[bisect]`.
pub fn search(spec: &SweepSpec, b: &BisectSpec, quiet: bool) -> Result<Boundary> {
    let expected = 2 + ((b.end - b.start).abs() / b.tolerance).log2().ceil().max(0.0) as usize;
    let mut bar = Progress::new(&format!("bisect {} ({expected} runs)", b.name), quiet);
    bar.update(0.0);
    // The two ends at once (one per core).
    let (p_lo, p_hi) = rayon::join(|| probe(spec, b, b.start), || probe(spec, b, b.end));
    let mut probes = vec![p_lo.clone(), p_hi.clone()];
    bar.update(2.0 / expected as f64);
    let describe = |p: &Probe| match &p.outcome.failure {
        Some(r) => format!("failed: {r}"),
        None => match b.criterion.metric() {
            Some(m) => format!("{m} = {}", fmt_opt(p.outcome.metric(m))),
            None => "ok".into(),
        },
    };
    if !p_lo.holds {
        bar.finish();
        return Err(Error::new(
            "bisect.interval",
            format!(
                "the criterion {} already fails at the start {} = {} ({})",
                b.criterion,
                b.name,
                b.start,
                describe(&p_lo)
            ),
            "start the interval at a value where the criterion holds",
        )
        .in_file(&spec.file));
    }
    if p_hi.holds {
        bar.finish();
        return Err(Error::new(
            "bisect.interval",
            format!(
                "the criterion {} still holds at the end {} = {} ({}): no boundary inside",
                b.criterion,
                b.name,
                b.end,
                describe(&p_hi)
            ),
            "move the interval's end further out",
        )
        .in_file(&spec.file));
    }
    // `good` holds, `bad` fails; stop at the tolerance, or when the midpoint
    // no longer moves (at most ~2100 halvings of any f64 interval).
    let (mut good, mut bad) = (b.start, b.end);
    for _ in 0..2100 {
        if (bad - good).abs() <= b.tolerance {
            break;
        }
        let mid = 0.5 * (good + bad);
        if mid == good || mid == bad {
            break;
        }
        let p = probe(spec, b, mid);
        if p.holds {
            good = mid;
        } else {
            bad = mid;
        }
        probes.push(p);
        bar.update(probes.len() as f64 / expected as f64);
    }
    bar.finish();
    Ok(Boundary {
        holds_at: good,
        fails_at: bad,
        probes,
    })
}

fn fmt_opt(v: Option<f64>) -> String {
    v.map_or("never/undefined".into(), |v| format!("{v:.4e}"))
}

/// The printed report of a search.
pub fn report(spec: &SweepSpec, b: &BisectSpec, r: &Boundary) -> String {
    let mut s = format!(
        "bisect {} of {} (base {}) over [{}, {}]: criterion {}, tolerance {}\n\n",
        b.name,
        spec.file.display(),
        spec.scenario_file.display(),
        b.start,
        b.end,
        b.criterion,
        b.tolerance
    );
    let metric = b.criterion.metric();
    s += &format!(
        "{:>4} {:>14} {:>22} {:>8}  {}\n",
        "run",
        "value",
        metric.unwrap_or("status"),
        "holds",
        "reason"
    );
    for (k, p) in r.probes.iter().enumerate() {
        let shown = match metric {
            Some(m) => fmt_opt(p.outcome.metric(m)),
            None => if p.outcome.ok() { "ok" } else { "failed" }.to_string(),
        };
        s += &format!(
            "{:>4} {:>14} {:>22} {:>8}  {}\n",
            k + 1,
            format!("{:.6}", p.value),
            shown,
            if p.holds { "yes" } else { "no" },
            p.outcome.failure.as_deref().unwrap_or("")
        );
    }
    s += &format!(
        "\nboundary: {} holds at {} = {} and fails at {} (bracket width {:.3e} ≤ tolerance {}): boundary ≈ {:.6} ({} runs)\n",
        b.criterion,
        b.name,
        r.holds_at,
        r.fails_at,
        (r.fails_at - r.holds_at).abs(),
        b.tolerance,
        r.estimate(),
        r.probes.len()
    );
    s += "(bisection assumes a single crossing in the interval)\n";
    s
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
