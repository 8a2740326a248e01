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

use super::case::run_scenario;
use super::outcome::Outcome;
use super::spec::{BisectSpec, SweepSpec};
use crate::error::{Error, Result};
use crate::report::progress::Progress;

/// One run of the search.
#[derive(Debug, Clone)]
pub struct Probe {
    /// The value tried (the bisected input's unit).
    pub value: f64,
    /// The run's outcome at that value (status and metrics).
    pub outcome: Outcome,
    /// Whether the criterion held.
    pub holds: bool,
}

/// The result of a search.
#[derive(Debug, Clone)]
pub struct Boundary {
    /// The value nearest the boundary seen to hold.
    pub holds_at: f64,
    /// The value nearest the boundary seen to fail.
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
    // A metric measured from 2 s on does not exist in a run that ends by
    // then: no value of the input could meet the criterion.
    if let (Some(m), Ok(sc)) = (b.criterion.metric(), spec.bisect_scenario(b, b.start))
        && m.ends_with("_after_2s")
        && sc.duration < crate::sim::metrics::STEADY_FROM
    {
        return Err(Error::new(
            "bisect.criterion",
            format!(
                "{m} is measured from {} s on, and the runs last {} s: it is undefined in every run, so {} can hold for no value",
                crate::sim::metrics::STEADY_FROM,
                sc.duration,
                b.criterion
            ),
            format!(
                "lengthen duration to {} s or more ([set] duration = 4.0, or the scenario's), or judge a metric the runs have (e.g. convergence_time_1e-3)",
                crate::sim::metrics::STEADY_FROM
            ),
        )
        .in_file(&spec.file));
    }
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
        crate::report::number(b.tolerance)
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
        crate::report::number(b.tolerance),
        r.estimate(),
        r.probes.len()
    );
    s += "(bisection assumes a single crossing in the interval)\n";
    s
}
